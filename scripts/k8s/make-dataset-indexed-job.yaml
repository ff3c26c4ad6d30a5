# A dataset as a Kubernetes Indexed Job: pod k of N makes shard k/N (JOB_COMPLETION_INDEX is k),
# all pods write into one shared volume, and a second Job runs merge-dataset once this one has
# completed (kubectl wait --for=condition=complete job/bv-make-dataset). A failed or evicted pod is
# restarted by the Job and resumes its shard (finished samples are verified and kept); the bytes do
# not depend on N or on which node ran which shard.
#
#   kubectl apply -f scripts/k8s/make-dataset-indexed-job.yaml
#   kubectl wait --for=condition=complete --timeout=24h job/bv-make-dataset
#   kubectl run bv-merge --rm -i --restart=Never --image=IMAGE --overrides='...same volume...' \
#     -- batvision merge-dataset /data/office-1m
#
# Set the image (one with batvision built: scripts/build.sh on Debian 12), the claim, N (both
# completions and parallelism may differ; the shard count is completions) and the make-dataset options.
apiVersion: batch/v1
kind: Job
metadata:
  name: bv-make-dataset
spec:
  completionMode: Indexed
  completions: 64          # N: the number of shards
  parallelism: 16          # pods at a time
  backoffLimitPerIndex: 3  # retries of one shard (Kubernetes >= 1.28; else backoffLimit)
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: make-dataset
          image: registry.example.org/batvision:latest
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec batvision make-dataset --out /data/office-1m
              --shard "${JOB_COMPLETION_INDEX}/64" --threads 8
              --scenes 'preset:office?seed=1' 'preset:office?seed=2' 'preset:hallway?seed=3'
              --samples 1000000 --seed 1
          resources:
            requests: {cpu: "8", memory: 8Gi}
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: batvision-data}
