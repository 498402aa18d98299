#!/usr/bin/env bash
# Gate: every C/C++ source and header of the project is formatted as
# .clang-format says (clang-format --dry-run --Werror).  `make format`
# (scripts/check-format.sh --fix) formats them in place.
#   scripts/check-format.sh [--fix]
set -euo pipefail
cd "$(dirname "$0")/.."
CLANG_FORMAT="${CLANG_FORMAT:-clang-format}"
# The project's own sources: tracked or new files (git), else every file
# under the source folders (a tarball).
if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
    mapfile -t files < <(git ls-files --cached --others --exclude-standard -- \
        'include/*.h' 'src/*.[ch]' 'tools/*.[ch]' 'tests/*.[ch]' 'tests/*.cpp' 'tests/*.hpp' \
        'bench/*.[ch]' 'bench/*.cpp' 'fuzz/*.[ch]' 'python/*.[ch]' | sort -u)
else
    mapfile -t files < <(find include src tools tests bench fuzz python -type f \
        \( -name '*.[ch]' -o -name '*.cpp' -o -name '*.hpp' \) | sort)
fi
[ ${#files[@]} -gt 0 ] || { echo "check-format: no files found" >&2; exit 1; }
if [ "${1:-}" = --fix ]; then
    "$CLANG_FORMAT" -i "${files[@]}"
    echo "formatted ${#files[@]} files with $("$CLANG_FORMAT" --version)"
    exit 0
fi
# One clang-format run over all files; its diagnostics name each file that
# would change ("FILE:LINE:COL: error: code should be clang-formatted").
mapfile -t bad < <("$CLANG_FORMAT" --dry-run --Werror "${files[@]}" 2>&1 |
    sed -n 's/^\(.*\):[0-9]*:[0-9]*: error: code should be clang-formatted.*/\1/p' | sort -u)
if [ ${#bad[@]} -gt 0 ]; then
    printf '  %s\n' "${bad[@]}" >&2
    echo "FAIL: ${#bad[@]} of ${#files[@]} files are not clang-formatted; run 'make format'" >&2
    exit 1
fi
echo "ok: ${#files[@]} files clang-formatted"
