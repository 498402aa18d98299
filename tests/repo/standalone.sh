#!/usr/bin/env bash
# The repository stands alone: no tracked file names a folder beside the
# checkout (a sibling "shared" folder) or an absolute path of one machine
# (a home, root's home, a work or data tree, a named file or folder under
# /tmp).  Temporary-directory templates are fine: "/tmp/name_XXXXXX", and
# the prefix "/tmp/name_" or "/tmp/name-" of such a name in a string a test
# compares.  Nor does any name a note kept outside the repository: an issue
# by its number, the style guide's file name, a "brief" in parentheses or
# a memo ($notes below).  .ci/run is the CI machine's
# own entry point and is not checked.
#
#   tests/repo/standalone.sh [SOURCE_DIR]
#
# Exit 0 clean, 1 with the offending lines listed, 77 (ctest's
# SKIP_RETURN_CODE) when SOURCE_DIR is not a git checkout (a tarball): the
# check needs `git ls-files` to know what is tracked.
set -uo pipefail
src="${1:-$(dirname "$0")/../..}"
cd "$src" || exit 1

if ! command -v git >/dev/null 2>&1; then
    echo "SKIP: git is not installed; the check needs git ls-files"
    exit 77
fi
top=$(git rev-parse --show-toplevel 2>/dev/null) || top=""
if [ -z "$top" ] || [ "$(cd "$top" && pwd -P)" != "$(pwd -P)" ]; then
    echo "SKIP: $(pwd) is not the top of a git checkout (a tarball?): nothing to check"
    exit 77
fi

# The patterns are written so that this file does not match them.
sibling='\.\./shared'
absolute='(^|[^A-Za-z0-9_.~$}-])/(w[o]rk|h[o]me|r[o]ot|U[s]ers)/'
scratch='(^|[^A-Za-z0-9_.~$}-])/t[m]p/[A-Za-z0-9_.+-]*.?'
notes='(^|[^A-Za-z])[Ii][s]sue #?[0-9]|S[T]YLE\.md|\(b[r]ief\)|the m[e]mo'"'"'s'
excluded=(':!.ci/run')

hits=$(
    git grep -n -I -E -e "$sibling" -e "$absolute" -e "$notes" -- . "${excluded[@]}"
    # a /tmp name is a hit unless it is a template or a template's prefix
    git grep -n -I -o -E -e "$scratch" -- . "${excluded[@]}" |
        awk '{
            m = $0; sub(/^[^:]*:[0-9]+:/, "", m)
            sub(/^[^\/]/, "", m)              # the character before the path
            name = substr(m, 6)                # after "/tmp/"
            next_ch = ""
            if (name ~ /[^A-Za-z0-9_.+-]$/) { next_ch = substr(name, length(name)); name = substr(name, 1, length(name) - 1) }
            if (name == "" || name ~ /XXXXXX$/) next
            if (name ~ /[-_]$/ && (next_ch == "\"" || next_ch == "\047" || next_ch == "`")) next
            print
        }'
)
if [ -n "$hits" ]; then
    printf '%s\n' "$hits" | sort -u
    echo "FAIL: the tracked files above name a path or a note outside the repository" \
         "(keep test data in tests/data, refer to documents by title, say what an issue was)" >&2
    exit 1
fi
echo "ok: $(git ls-files | wc -l) tracked files name no path outside the repository"
