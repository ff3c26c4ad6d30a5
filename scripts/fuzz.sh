#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz) with clang, ASan and UBSan into BUILD_DIR (default
# build-fuzz/, libtorch off) and runs each for SECONDS (default 10) from a seed corpus of valid
# files (tests' shipped scenes, a generated wav, npy and CSV). Prints the executions per target;
# a crash stops with libFuzzer's report and the input saved as BUILD_DIR/crash-*.
#   scripts/fuzz.sh [SECONDS] [TARGET ...]        (targets: npy csv wav config plan mesh obj gltf glb)
# The CI test runs every target for a few seconds with a fixed seed; a longer run, e.g.
#   scripts/fuzz.sh 3600 config plan
# is what to do before a release.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$root/build-fuzz}"
seconds="${1:-10}"
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(npy csv wav config plan mesh obj gltf glb)
mkdir -p "$build"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
  -DBV_FUZZ=ON -DBV_SANITIZE=ON -DBV_WITH_TORCH=OFF -DBV_BUILD_TESTS=OFF -DBV_BUILD_BENCH=OFF > "$build/configure.log" 2>&1 ||
  { cat "$build/configure.log"; exit 1; }
cmake --build "$build" -j "${JOBS:-2}" --target $(printf 'fuzz_%s ' "${targets[@]}")
corpus="$build/corpus"
mkdir -p "$corpus"
seed() {  # seed <target> <files...>
  mkdir -p "$corpus/$1"
  shift_target="$1"
  shift
  for f in "$@"; do [ -f "$f" ] && cp "$f" "$corpus/$shift_target/" || true; done
}
seed plan "$root"/scenes/data/scenes/*.plan.json
seed mesh "$root"/tests/fuzz/seeds/triangle.gltf
seed obj "$root"/tests/fuzz/seeds/triangle.obj "$root"/scenes/data/scenes/plate.obj
seed gltf "$root"/tests/fuzz/seeds/triangle.gltf
seed glb "$root"/tests/fuzz/seeds/triangle.glb
seed config "$root"/scripts/configs/*.json
printf 'audio path,audio file name,depth path,depth file name,camera path,camera file name\naudio,0.wav,depth,0.npy,camera,0.jpeg\n' > "$corpus/csv.seed"
seed csv "$corpus/csv.seed"
/usr/bin/python3 - "$corpus" <<'PY'
import struct, sys, os
d = sys.argv[1]
# a 2 x 3 uint16 npy and a tiny stereo 16-bit wav
hdr = "{'descr': '<u2', 'fortran_order': False, 'shape': (2, 3), }"
hdr += " " * (63 - len(hdr) % 64) + "\n"
os.makedirs(f"{d}/npy", exist_ok=True); os.makedirs(f"{d}/wav", exist_ok=True)
open(f"{d}/npy/a.npy", "wb").write(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(hdr)) + hdr.encode() + struct.pack("<6H", *range(6)))
frames = b"".join(struct.pack("<hh", i * 100, -i * 100) for i in range(32))
fmt = struct.pack("<4sIHHIIHH", b"fmt ", 16, 1, 2, 44100, 44100 * 4, 4, 16)
data = struct.pack("<4sI", b"data", len(frames)) + frames
open(f"{d}/wav/a.wav", "wb").write(b"RIFF" + struct.pack("<I", 4 + len(fmt) + len(data)) + b"WAVE" + fmt + data)
PY
# The targets that read a path (mesh, plan, wav) write each input to a file: in memory (tmpfs) where the
# machine has one, not on a disk (4 x the rate of the mesh target measured on the development VM).
if [ -z "${TMPDIR:-}" ] && [ -d /dev/shm ] && [ -w /dev/shm ]; then export TMPDIR=/dev/shm; fi
status=0
for t in "${targets[@]}"; do
  mkdir -p "$corpus/$t"
  log="$build/fuzz_$t.log"
  if ASAN_OPTIONS=detect_leaks=0 "$build/tests/fuzz/fuzz_$t" -seed=1 -max_total_time="$seconds" -max_len=65536 -rss_limit_mb=2048 \
       -timeout=10 -artifact_prefix="$build/crash-$t-" "$corpus/$t" > "$log" 2>&1; then
    runs=$(grep -o 'Done [0-9]* runs' "$log" | tail -1 | cut -d' ' -f2)
    echo "fuzz_$t: $runs executions in ${seconds} s ($((runs * 60 / seconds)) a minute), no crash"
  else
    echo "fuzz_$t: FOUND A CRASH (input: $(ls "$build"/crash-$t-* 2>/dev/null | head -1)); log: $log"
    tail -30 "$log"
    status=1
  fi
done
exit $status
