#!/usr/bin/env bash
# Formats every C++ source of the repo with clang-format 14 and the repo's .clang-format:
#   scripts/format.sh           rewrites the files in place
#   scripts/format.sh --check   changes nothing; lists the files that are not formatted (with the
#                               first differing lines) and exits 1 if there is one (the CI test
#                               format.clang_format); exits 77 (skipped) without clang-format-14
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
tool="$(command -v clang-format-14 || true)"
if [ -z "$tool" ]; then
  echo "format: clang-format-14 not found (apt-get install clang-format-14, or scripts/install-deps.sh)" >&2
  exit 77
fi
if [ -d .git ] || git rev-parse --git-dir > /dev/null 2>&1; then
  mapfile -t files < <(git ls-files '*.cpp' '*.h')
else  # an unpacked source tree without git
  mapfile -t files < <(find apps bench core dataset experiments hrtf io model scenes sim simreal tests \
    \( -name '*.cpp' -o -name '*.h' \) -not -path 'tests/data/*' | sort)
fi
if [ "${1:-}" != "--check" ]; then
  "$tool" -i "${files[@]}"
  echo "format: ${#files[@]} files formatted"
  exit 0
fi
bad=0
for f in "${files[@]}"; do
  if ! "$tool" "$f" | cmp -s - "$f"; then
    echo "format: $f is not formatted (scripts/format.sh fixes it):"
    "$tool" "$f" | diff "$f" - | head -8 || true
    bad=$((bad + 1))
  fi
done
if [ $bad -gt 0 ]; then
  echo "format: $bad of ${#files[@]} files differ from clang-format-14's output"
  exit 1
fi
echo "format: all ${#files[@]} files formatted"
