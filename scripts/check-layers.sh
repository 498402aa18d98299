#!/usr/bin/env bash
# Gate: the include graph of src/ follows the room table in src/LAYERS.
#
# Every `#include "..."` of src/<room>/*.{c,h} and of the room's public
# header include/paintbake/<room>.h names a room: `room/x.h` (a private
# header), `paintbake/x.h` (a public header, owned by one room) or `x.h` (a
# header beside the file, so its own room).  An include of a room the table
# does not allow is a violation; so is a folder of src/ the table does not
# name, a public header no room owns, or an include that resolves to no
# header of the tree.  The README's "Source tree" table and the table of
# docs/architecture.md must list the same rooms, in the same order, with
# the same "may include" cells, so the three cannot drift apart.
#
#   scripts/check-layers.sh [--pending FILE]
#
# --pending FILE lists known violations, one "path include" pair a line
# (`#` comments allowed): they are reported as pending and do not fail the
# check, while any other violation does.  A pending entry that no longer
# occurs is reported so that it can be deleted.  Without --pending every
# violation fails.  Exit 0 clean, 1 on a violation, 2 on a usage error.
set -euo pipefail
shopt -s nullglob
here=$(pwd)
cd "$(dirname "$0")/.."

pending=/dev/null
while [ $# -gt 0 ]; do
    case "$1" in
    --pending)
        [ $# -ge 2 ] || { echo "check-layers: --pending needs a file" >&2; exit 2; }
        case "$2" in /*) pending="$2" ;; *) pending="$here/$2" ;; esac
        shift 2
        ;;
    -h | --help)
        sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'
        exit 0
        ;;
    *)
        echo "check-layers: unknown argument '$1' (usage: scripts/check-layers.sh [--pending FILE])" >&2
        exit 2
        ;;
    esac
done
[ -r "$pending" ] || { echo "check-layers: cannot read '$pending'" >&2; exit 2; }
[ -r src/LAYERS ] || { echo "check-layers: src/LAYERS not found" >&2; exit 2; }

# The inputs, one record a line, for one awk program:
#   F <path>                       a file to check
#   I <path> <line> <include>      one of its `#include "..."`
#   X <path>                       a header that exists in the tree
#   D <room>                       a folder of src/
table=$(mktemp)
trap 'rm -f "$table"' EXIT
status=0
sources=$(printf '%s\n' src/*/*.c src/*/*.h include/paintbake/*.h | LC_ALL=C sort)
{
    for d in src/*/; do
        d=${d%/}
        echo "D ${d#src/}"
    done
    for f in $sources; do
        echo "F $f"
        case "$f" in *.h) echo "X $f" ;; esac
    done
    # shellcheck disable=SC2086
    grep -n -E '^[[:space:]]*#[[:space:]]*include[[:space:]]*"' $sources |
        sed -E 's/^([^:]+):([0-9]+):[[:space:]]*#[[:space:]]*include[[:space:]]*"([^"]*)".*/I \1 \2 \3/'
} | LC_ALL=C awk -v pending="$pending" -v table="$table" '
function fail(msg) { print "FAIL: " msg; failed = 1 }
# The allowed set of a table entry ("-", "above" or a list of rooms).
function expand(room, spec, n,   out, w, k, i) {
    if (spec == "-") return " "
    if (spec == "above") {
        out = " "
        for (i = 1; i < n; i++) out = out order[i] " "
        return out
    }
    out = " "
    k = split(spec, w, " ")
    for (i = 1; i <= k; i++) {
        if (!(w[i] in rank)) fail("src/LAYERS: room " room " may include \"" w[i] "\", which is no room above it")
        else if (rank[w[i]] >= rank[room]) fail("src/LAYERS: room " room " may include " w[i] ", which comes after it")
        out = out w[i] " "
    }
    return out
}
# The room of a file: src/<room>/..., or the owner of a public header.
function room_of(path,   p, base) {
    if (path ~ /^src\//) { split(path, p, "/"); return p[2] }
    base = path; sub(/^include\//, "", base)
    if (base == umbrella) return ""
    if (base in owner) return owner[base]
    sub(/^paintbake\//, "", base); sub(/\.h$/, "", base)
    if (base in rank) return base
    return "?"
}
BEGIN {
    while ((getline line < "src/LAYERS") > 0) {
        sub(/#.*/, "", line)
        nf = split(line, w, " ")
        if (nf == 0) continue
        if (w[1] == "umbrella") { umbrella = w[2]; continue }
        if (w[1] == "header") { owner[w[2]] = w[3]; continue }
        if (w[1] in rank) { fail("src/LAYERS: room " w[1] " is listed twice"); continue }
        n++; order[n] = w[1]; rank[w[1]] = n
        spec = w[2]; for (i = 3; i <= nf; i++) spec = spec " " w[i]
        raw[w[1]] = spec
    }
    if (n == 0) fail("src/LAYERS lists no room")
    for (i = 1; i <= n; i++) allowed[order[i]] = expand(order[i], raw[order[i]], i)
    while ((getline line < pending) > 0) {
        sub(/#.*/, "", line)
        if (split(line, w, " ") == 2) { known[w[1] " " w[2]] = 1; nknown++ }
    }
}
$1 == "D" { if (!($2 in rank)) fail("src/" $2 "/ is a room src/LAYERS does not list"); next }
$1 == "X" { exists[$2] = 1; next }
$1 == "F" {
    r = room_of($2)
    if (r == "?") fail($2 ": a public header no room owns (name its room on a \"header\" line of src/LAYERS)")
    next
}
$1 == "I" {
    path = $2; line = $3; inc = $4; from = room_of(path)
    if (from == "" || from == "?") next
    dir = path; sub(/\/[^\/]*$/, "", dir)
    if (inc !~ /\//) {
        if (!((dir "/" inc) in exists)) { fail(path ":" line ": \"" inc "\" is no header beside it"); next }
        to = from
    } else if (inc ~ /^paintbake\//) {
        if (!(("include/" inc) in exists)) { fail(path ":" line ": \"" inc "\" is no public header"); next }
        if (inc == umbrella) { fail(path ":" line ": includes the umbrella header " inc); next }
        to = room_of("include/" inc)
        if (to == "?") next
    } else {
        split(inc, p, "/"); to = p[1]
        if (!(to in rank)) { fail(path ":" line ": \"" inc "\" is in no room of src/LAYERS"); next }
        if (!(("src/" inc) in exists)) { fail(path ":" line ": \"" inc "\" is no header of src/"); next }
    }
    edges++
    if (to == from || index(allowed[from], " " to " ")) next
    key = path " " inc
    msg = path ":" line ": room " from " includes " inc " (room " to "); " from " may include:" \
          (allowed[from] == " " ? " nothing" : allowed[from])
    if (key in known) { print "pending: " msg; seen[key] = 1; npending++ }
    else fail(msg)
    next
}
END {
    for (k in known) if (!(k in seen)) print "note: pending entry \"" k "\" no longer occurs: delete it from " pending
    printf "check-layers: %d rooms, %d includes between files checked, %d pending\n", n, edges, npending
    for (i = 1; i <= n; i++) printf "%s=%s\n", order[i], allowed[order[i]] > table
    exit failed
}' || status=1

# The tables in the docs: every row with a `src/<room>/` cell, its "may
# include" cell (the column of that name in the row above the |---| line),
# must say what src/LAYERS says: "nothing", "all above" or the rooms.
check_doc() {
    local doc="$1"
    [ -f "$doc" ] || return 0
    LC_ALL=C awk -v doc="$doc" -v table="$table" '
    function fail(msg) { print "FAIL: " doc ": " msg; failed = 1 }
    function trim(s) { gsub(/^[ \t`]+|[ \t`]+$/, "", s); return s }
    BEGIN {
        while ((getline line < table) > 0) {
            eq = index(line, "="); room = substr(line, 1, eq - 1)
            n++; order[n] = room; want[room] = substr(line, eq + 1)
        }
    }
    /^\|/ {
        k = split($0, cell, "|")
        if (prev ~ /^\|/ && $0 ~ /^\|[ :|-]+\|$/) {
            col = 0; kp = split(prev, head, "|")
            for (i = 2; i < kp; i++) if (tolower(trim(head[i])) == "may include") col = i
        }
        prev = $0
        room = ""
        for (i = 2; i < k; i++) if (match(cell[i], /`src\/[a-z_]+\/`/)) room = substr(cell[i], RSTART + 5, RLENGTH - 7)
        if (room == "") next
        if (!col) { fail("the table row of src/" room "/ has no \"may include\" column"); next }
        if (!(room in want)) { fail("the table names src/" room "/, which src/LAYERS does not list"); next }
        rows++; got_order[rows] = room
        spec = tolower(trim(cell[col])); gsub(/`/, "", spec)
        if (spec == "nothing") set = " "
        else if (spec == "all above") {
            set = " "; for (i = 1; order[i] != room; i++) set = set order[i] " "
        } else {
            set = " "; m = split(spec, w, /[ ,]+/)
            for (i = 1; i <= m; i++) if (w[i] != "") set = set w[i] " "
        }
        if (!same(set, want[room]))
            fail("src/" room "/ may include \"" trim(cell[col]) "\" in the table, but src/LAYERS says:" \
                 (want[room] == " " ? " nothing" : want[room]))
        next
    }
    { prev = $0 }
    function same(a, b,   x, y, i, na, nb, s) {
        na = split(a, x, " "); nb = split(b, y, " ")
        if (na != nb) return 0
        s = " " b " "
        for (i = 1; i <= na; i++) if (!index(s, " " x[i] " ")) return 0
        return 1
    }
    END {
        if (rows != n) { fail("the table lists " rows " rooms, src/LAYERS " n); exit 1 }
        for (i = 1; i <= n; i++)
            if (got_order[i] != order[i]) { fail("row " i " is src/" got_order[i] "/, src/LAYERS has " order[i]); break }
        exit failed
    }' "$doc" || status=1
}
check_doc README.md
check_doc docs/architecture.md
if [ "$status" -eq 0 ]; then
    echo "ok: the include graph follows src/LAYERS"
else
    echo "FAIL: includes or tables above break src/LAYERS (docs/architecture.md explains the rooms)" >&2
fi
exit "$status"
