#!/usr/bin/env bash
# The size rule of the style guide: no C file under src/ or tools/ over
# MAX_FILE lines (default 800), no function over MAX_FUNCTION lines
# (default 150), unless the file says why.
#
# A function is counted from its definition line (a line at column 0 that
# is not a preprocessor line, a comment or a declaration ending in ';') to
# the '}' that closes its body, by brace matching with string, character
# and comment text left out.  That is enough for this code base's format
# (clang-format: the opening line of a function at column 0).
#
# Exceptions, written in the file itself with a one-line reason:
#   check-sizes: long file: <reason>        anywhere in the file
#   check-sizes: long function: <reason>    in the 5 lines above the
#                                           function's definition line
# An exception without a reason does not count.
#
#   scripts/check-sizes.sh [--pending FILE] [PATH...]   (default: src tools)
#
# --pending FILE lists known findings ("path:function" or "path", one a
# line, '#' comments) that are reported as pending and do not fail: files
# being reworked elsewhere, to be split or marked there.
# Exit 0 clean (pending findings allowed), 1 on any other finding.
set -uo pipefail
cd "$(dirname "$0")/.." || exit 1
MAX_FILE="${MAX_FILE:-800}"
MAX_FUNCTION="${MAX_FUNCTION:-150}"
pending_file=""
if [ "${1:-}" = "--pending" ]; then
    pending_file="$2"
    shift 2
fi
paths=("$@")
[ ${#paths[@]} -eq 0 ] && paths=(src tools)

findings=$(
    find "${paths[@]}" -name '*.c' -o -name '*.h' | sort | while read -r f; do
        awk -v file="$f" -v max_file="$MAX_FILE" -v max_fn="$MAX_FUNCTION" '
            # the text of a line with comments, strings and characters blanked
            function code(s,    out, i, c, n) {
                out = ""; n = length(s)
                for (i = 1; i <= n; i++) {
                    c = substr(s, i, 1)
                    if (in_comment) {
                        if (c == "*" && substr(s, i + 1, 1) == "/") { in_comment = 0; i++ }
                        continue
                    }
                    if (c == "/" && substr(s, i + 1, 1) == "*") { in_comment = 1; i++; continue }
                    if (c == "/" && substr(s, i + 1, 1) == "/") break
                    if (c == "\"" || c == "\047") {
                        q = c
                        for (i++; i <= n; i++) {
                            c = substr(s, i, 1)
                            if (c == "\\") { i++; continue }
                            if (c == q) break
                        }
                        continue
                    }
                    out = out c
                }
                return out
            }
            {
                line[NR] = $0
                if ($0 ~ /check-sizes: long file: [^ ]/) file_ok = 1
                was_comment = in_comment
                c = code($0)
                if (depth == 0 && !was_comment && $0 ~ /^[A-Za-z_]/ && $0 !~ /;[ \t]*$/ &&
                    $0 ~ /\(/ && $0 !~ /^(typedef|struct [A-Za-z_0-9]+ *\{|enum|union)/) {
                    start = NR; name = $0
                    sub(/\(.*/, "", name); sub(/.*[ *]/, "", name)
                }
                opens = gsub(/\{/, "{", c); closes = gsub(/\}/, "}", c)
                if (depth == 0 && opens > 0 && start > 0) in_fn = 1
                depth += opens - closes
                if (depth == 0 && in_fn) {
                    n = NR - start + 1
                    if (n > max_fn) {
                        ok = 0
                        for (k = start - 1; k >= start - 5 && k >= 1; k--)
                            if (line[k] ~ /check-sizes: long function: [^ ]/) ok = 1
                        if (!ok) printf "%s:%s: function of %d lines (over %d)\n", file, name, n, max_fn
                    }
                    in_fn = 0; start = 0
                }
                if (depth == 0 && !in_fn && $0 ~ /;[ \t]*$/) start = 0
            }
            END {
                if (NR > max_file && !file_ok) printf "%s: file of %d lines (over %d)\n", file, NR, max_file
            }' "$f"
    done
)

status=0
failed=0
pend=0
while IFS= read -r hit; do
    [ -z "$hit" ] && continue
    key="${hit%%: *}"
    if [ -n "$pending_file" ] && grep -v '^#' "$pending_file" | grep -qxF "$key"; then
        echo "pending: $hit"
        pend=$((pend + 1))
    else
        echo "$hit"
        failed=$((failed + 1))
    fi
done <<<"$findings"
if [ "$failed" -gt 0 ]; then
    echo "FAIL: $failed size findings above: split the file or function by job, or say why in" \
         "the file (check-sizes: long file|function: <reason>)" >&2
    status=1
else
    echo "ok: no file over $MAX_FILE lines, no function over $MAX_FUNCTION lines" \
         "($pend pending) under ${paths[*]}"
fi
exit $status
