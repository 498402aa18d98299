# Shared helpers for the CLI tests.  Each test script is run by ctest as
#   bash SCRIPT PAINTBAKE_BINARY SHARED_MESH_DIR
# and sources this file.  Assertions print what was expected and what came,
# then exit 1.
set -euo pipefail

PB="$1"
case "$PB" in /*) ;; *) PB="$PWD/$PB" ;; esac
MESHES="$2"
TMP="$(mktemp -d "${TMPDIR:-/tmp}/pb-cli-test.XXXXXX")"
trap 'rm -rf "$TMP"' EXIT

fail() {
    echo "FAIL: $*" >&2
    exit 1
}

# run EXPECTED_STATUS CMD...: runs CMD with stdout in $TMP/out and stderr in
# $TMP/err, and fails unless it exits with EXPECTED_STATUS.
run() {
    local want="$1"
    shift
    local got=0
    "$@" >"$TMP/out" 2>"$TMP/err" || got=$?
    if [ "$got" != "$want" ]; then
        echo "--- stdout (first lines):" >&2
        head -5 "$TMP/out" >&2 || true
        echo "--- stderr:" >&2
        cat "$TMP/err" >&2 || true
        fail "'$*' exited $got, expected $want"
    fi
}

# contains FILE TEXT: FILE contains TEXT literally.
contains() {
    grep -qF -- "$2" "$1" || { echo "--- $1:" >&2; head -20 "$1" >&2; fail "expected '$2' in $1"; }
}

# empty FILE
empty() {
    [ ! -s "$1" ] || { echo "--- $1:" >&2; head -5 "$1" >&2; fail "expected $1 to be empty"; }
}

# data_lines FILE: lines not starting with '#'
data_lines() {
    grep -vc '^#' "$1" || true
}

# expect_eq WHAT GOT WANT
expect_eq() {
    [ "$2" = "$3" ] || fail "$1: got '$2', expected '$3'"
}

# ptex_count OBJ: the ptex face count by OpenSubdiv's rule (far/ptexIndices.cpp):
# a quad is 1 ptex face, any other n-gon is n.
ptex_count() {
    awk '$1 == "f" { n = NF - 1; total += (n == 4 ? 1 : n) } END { print total + 0 }' "$1"
}

# expected_map OBJ: the "ptexface face quad" map by the same rule.
expected_map() {
    awk '$1 == "f" { n = NF - 1; k = (n == 4 ? 1 : n);
                     for (i = 0; i < k; i++) print p++ + 0, f + 0, i; f++ }' "$1"
}

# compare_points OUTPUT EXPECTED TOL: every line "ptex u v Px Py Pz dux duy duz
# dvx dvy dvz" of EXPECTED ('-' = do not compare that field) must match the
# OUTPUT line of the same ptex face and (u,v) to within TOL (absolute).
compare_points() {
    awk -v tol="$3" '
        function abs(x) { return x < 0 ? -x : x }
        FNR == NR { if ($1 !~ /^#/) got[$1 " " $2 " " $3] = $0; next }
        /^#/ || NF == 0 { next }
        {
            key = $1 " " $2 " " $3
            if (!(key in got)) { printf "no output point for ptex %s at (%s,%s)\n", $1, $2, $3; bad = 1; next }
            split(got[key], g, " ")
            for (k = 4; k <= NF; k++) {
                if ($k == "-") continue
                if (abs(g[k] - $k) > tol) {
                    printf "ptex %s (%s,%s) field %d: got %s, expected %s\n", $1, $2, $3, k, g[k], $k
                    bad = 1
                }
            }
            n++
        }
        END { if (bad) exit 1; if (n == 0) { print "nothing compared"; exit 1 } }' "$1" "$2" ||
        fail "points differ from the reference ($2)"
}
