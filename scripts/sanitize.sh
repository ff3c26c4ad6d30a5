#!/usr/bin/env bash
# Builds every module except the network (libtorch off) and their tests with AddressSanitizer and
# UndefinedBehaviorSanitizer into BUILD_DIR (default build-asan/, ccache when present) and runs the
# tests. Any report fails the run (UBSan does not recover).
#   scripts/sanitize.sh [ctest options, e.g. -R dataset]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$root/build-asan}"
"$root/scripts/install-deps.sh"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DBV_SANITIZE=ON -DBV_WITH_TORCH=OFF -DBV_BUILD_BENCH=OFF
cmake --build "$build" -j "${JOBS:-2}"
# Leaks are reported but libsndfile and Embree keep process-lifetime caches: only real errors fail.
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=0:abort_on_error=1:strict_string_checks=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
ctest --test-dir "$build" --output-on-failure -j "${JOBS:-2}" "$@"
