#!/bin/sh
# Cluster generation through scripts/slurm/.
#   slurm_test.sh by-hand BATVISION_EXE SCRIPTS_DIR
#     runs make_dataset.sbatch for the 4 tasks of an array with the Slurm variables set by hand, then
#     merge_dataset.sbatch: the bytes equal a single-process make-dataset.
#   slurm_test.sh cluster BATVISION_EXE SCRIPTS_DIR
#     starts a one-node Slurm cluster on this machine (munged with a key made for the test,
#     slurmctld and slurmd on localhost, all state in a temporary folder), submits a 4-task array
#     and its merge job with submit_dataset.sh, requeues one task while it runs (or, when it was
#     too quick, after it finished), waits, and compares with a single-process run. Exits 77
#     (skipped) when the daemons are not installed or cannot start here, saying why.
set -eu
mode="$1"
exe="$2"
scripts="$3"
d=$(mktemp -d)
pids=""
cleanup() {
  for p in $pids; do kill "$p" 2>/dev/null || true; done
  sleep 0.5
  for p in $pids; do kill -9 "$p" 2>/dev/null || true; done
  rm -rf "$d"
}
trap cleanup EXIT
echo '{"rays": 2000, "duration_s": 0.05, "camera": {"width": 32, "height": 18}, "recording": {"sensor": {"frames": 4000}}}' > "$d/c.json"
set -- --scenes shoebox 'preset:office?seed=1' 'preset:office?seed=2' --samples 48 --seed 4 --config "$d/c.json"
"$exe" -q make-dataset "$@" --out "$d/one" > /dev/null

if [ "$mode" = by-hand ]; then
  for k in 3 1 0 2; do
    SLURM_ARRAY_TASK_ID=$((k + 10)) SLURM_ARRAY_TASK_MIN=10 SLURM_ARRAY_TASK_COUNT=4 BATVISION="$exe" \
      bash "$scripts/make_dataset.sbatch" "$d/four" -q "$@" > /dev/null
  done
  # Outside the array (or a missing variable): a clear refusal, nothing made.
  if SLURM_ARRAY_TASK_ID=7 SLURM_ARRAY_TASK_MIN=0 SLURM_ARRAY_TASK_COUNT=4 bash "$scripts/make_dataset.sbatch" "$d/x" 2> "$d/err"; then
    echo "a task outside the array ran"; exit 1
  fi
  grep -q "outside the array" "$d/err"
  BATVISION="$exe" bash "$scripts/merge_dataset.sbatch" "$d/four" > /dev/null
  diff -r "$d/one" "$d/four"
  echo "4 tasks by hand + merge: the bytes of one process"
  exit 0
fi

for tool in munged slurmctld slurmd sbatch squeue scontrol sinfo; do
  command -v "$tool" > /dev/null 2>&1 || { echo "SKIP: $tool is not installed (apt-get install slurm-wlm munge)"; exit 77; }
done
skip() {
  echo "SKIP: $1"
  for f in "$d"/*.log; do [ -f "$f" ] && { echo "--- $f"; tail -5 "$f"; }; done
  exit 77
}
host=$(hostname -s)
mkdir -p "$d/state" "$d/spool" "$d/munge" "$d/logs"
dd if=/dev/urandom of="$d/munge/munge.key" bs=1024 count=1 2> /dev/null
chmod 700 "$d/munge"
chmod 400 "$d/munge/munge.key"
munged --force --key-file="$d/munge/munge.key" --socket="$d/munge/munge.sock" --pid-file="$d/munge/munged.pid" \
  --log-file="$d/munged.log" --seed-file="$d/munge/seed" > /dev/null 2>&1 || skip "munged does not start here"
sleep 0.5
pids="$(cat "$d/munge/munged.pid" 2>/dev/null || true)"
port=$((20000 + $$ % 20000))
cat > "$d/slurm.conf" <<CONF
ClusterName=bvtest
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
AuthInfo=socket=$d/munge/munge.sock
CredType=cred/munge
StateSaveLocation=$d/state
SlurmdSpoolDir=$d/spool
SlurmctldPidFile=$d/slurmctld.pid
SlurmdPidFile=$d/slurmd.pid
SlurmctldLogFile=$d/slurmctld.log
SlurmdLogFile=$d/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MpiDefault=none
SwitchType=switch/none
NodeName=$host NodeAddr=127.0.0.1 CPUs=2 RealMemory=1000 State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP OverSubscribe=YES
CONF
export SLURM_CONF="$d/slurm.conf"
slurmctld -D -i > "$d/slurmctld.out" 2>&1 &
pids="$pids $!"
slurmd -D > "$d/slurmd.out" 2>&1 &
pids="$pids $!"
up=0
for i in $(seq 1 100); do
  if sinfo -h -o '%T' 2> /dev/null | grep -q idle; then up=1; break; fi
  sleep 0.2
done
[ "$up" = 1 ] || skip "the one-node cluster did not come up in 20 s (slurmctld/slurmd cannot run in this machine)"

out=$(BATVISION="$exe" SLURM_LOG_DIR="$d/logs" SBATCH_EXTRA="--cpus-per-task=1 --chdir=$d" \
  bash "$scripts/submit_dataset.sh" 4 "$d/four" "$@")
array=$(echo "$out" | sed -n 's/^array //p')
merge=$(echo "$out" | sed -n 's/^merge //p')
# Requeue task 1 while it runs (its make-dataset is killed mid-way, then starts again and resumes).
requeued=""
for i in $(seq 1 300); do
  state=$(squeue -h -j "${array}_1" -o '%T' 2> /dev/null || true)
  if [ "$state" = RUNNING ]; then sleep 0.3; scontrol requeue "${array}_1" && requeued="while running"; break; fi
  if [ -z "$state" ]; then break; fi
  sleep 0.05
done
if [ -z "$requeued" ]; then scontrol requeue "${array}_1" 2> /dev/null && requeued="after it finished" || requeued="no (it had left the queue)"; fi
for i in $(seq 1 600); do
  [ -z "$(squeue -h 2> /dev/null)" ] && break
  # Slurm gives a requeued job a begin time in the future; make it eligible now.
  if squeue -h -j "${array}_1" -o '%r' 2> /dev/null | grep -q BeginTime; then
    scontrol update jobid="${array}_1" StartTime=now 2> /dev/null || true
  fi
  sleep 0.2
done
[ -z "$(squeue -h)" ] || { squeue; echo "jobs still queued after 120 s"; exit 1; }
test -s "$d/four/dataset.json" || { cat "$d"/logs/*; echo "the merge job $merge did not write dataset.json"; exit 1; }
diff -r -x slurm-logs "$d/one" "$d/four"
echo "slurm: array $array (task 1 requeued $requeued) + merge $merge: the bytes of one process"
