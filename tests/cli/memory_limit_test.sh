#!/bin/bash
# Out of memory is an error, never a crash: simulate and make-dataset run under address-space
# limits from 120 MB (nothing fits) to 420 MB (everything fits) end with exit 0, or exit 1 and one
# line "batvision: error: ..." last on stderr (no internal error, no signal). Usage: memory_limit_test.sh BATVISION_EXE
exe="$1"
if [ "${BV_SANITIZED:-0}" = 1 ]; then
  echo "skipped: a sanitizer build cannot run under an address-space limit (ASan's shadow memory needs terabytes of it)"
  exit 77
fi
d=$(mktemp -d)
trap 'rm -rf "$d"' EXIT
fails=0
errors=0
for mb in $(seq 120 30 420); do
  for cmd in simulate make-dataset; do
    if [ $cmd = simulate ]; then
      args=(simulate --scene preset:office --pose 1,1,0.3,0 --out "$d/s$mb")
    else
      args=(make-dataset --samples 2 --scenes "preset:office?seed=3&rooms=2" --out "$d/m$mb" --threads 2)
    fi
    (ulimit -v $((mb * 1024)); exec "$exe" -q "${args[@]}") > "$d/out" 2> "$d/err"
    rc=$?
    if [ $rc -eq 1 ]; then
      errors=$((errors + 1))
      # Progress lines may come first; the error is one line, the last.
      if [ "$(grep -c '^batvision: ' "$d/err")" -ne 1 ] || ! tail -1 "$d/err" | grep -q '^batvision: error: '; then
        echo "$cmd at $mb MB: exit 1 without one clear line:"; cat "$d/err"; fails=$((fails + 1))
      fi
    elif [ $rc -ne 0 ]; then
      echo "$cmd at $mb MB: exit $rc:"; tail -3 "$d/err"; fails=$((fails + 1))
    fi
  done
done
echo "$errors runs out of memory, each with one clear error; $fails bad"
[ $errors -gt 0 ] || { echo "no limit was tight enough to fail: the test proves nothing"; exit 1; }
[ $fails -eq 0 ]
