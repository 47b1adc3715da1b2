#!/usr/bin/env bash
# clang-format (the project's .clang-format) over every C++ file git tracks.
#   bash scripts/format.sh           rewrite the files in place
#   bash scripts/format.sh --check   list the files that differ and exit 1 if any (CI)
set -euo pipefail
cd "$(dirname "$0")/.."
FORMAT=$(command -v clang-format-14 || command -v clang-format || true)
[ -n "$FORMAT" ] || { echo "format: clang-format is not installed (scripts/setup.sh installs it)"; exit 2; }
mapfile -t files < <(git ls-files '*.cpp' '*.hpp')
if [ "${1:-}" = "--check" ]; then
  bad=0
  for f in "${files[@]}"; do
    if ! "$FORMAT" --style=file "$f" | cmp -s - "$f"; then echo "format: $f differs from clang-format's output"; bad=1; fi
  done
  [ $bad = 0 ] && echo "format: all ${#files[@]} C++ files are clang-format clean"
  exit $bad
fi
"$FORMAT" --style=file -i "${files[@]}"
echo "format: ${#files[@]} files formatted"
