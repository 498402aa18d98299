# Unreadable or malformed meshes: exit 1, "paintbake: FILE[:LINE]: message" on
# stderr, nothing on stdout, no -o file created.
source "$(dirname "$0")/lib.sh"

run 1 "$PB" dice "$TMP/missing.obj" --rate 2
empty "$TMP/out"
contains "$TMP/err" "paintbake: "
contains "$TMP/err" "$TMP/missing.obj"

run 1 "$PB" dice "$TMP/missing.obj" --map
empty "$TMP/out"
contains "$TMP/err" "$TMP/missing.obj"

# A directory is not a mesh.
run 1 "$PB" dice "$TMP" --rate 2
empty "$TMP/out"
contains "$TMP/err" "$TMP"

# Malformed OBJs: the error names file:line of the bad line.
bad() { # bad LINE TEXT-OF-OBJ
    local line="$1"
    printf '%b' "$2" >"$TMP/bad.obj"
    run 1 "$PB" dice "$TMP/bad.obj" --rate 2 -o "$TMP/never.txt"
    empty "$TMP/out"
    contains "$TMP/err" "paintbake: $TMP/bad.obj:$line: "
    [ ! -e "$TMP/never.txt" ] || fail "-o file written for a bad mesh"
}
bad 3 'v 0 0 0\nv 1 0 0\nv 1 abc 0\nv 0 1 0\nf 1 2 3 4\n'             # unparsable number
bad 2 'v 0 0 0\nv nan 0 0\nv 1 1 0\nf 1 2 3\n'                        # NaN coordinate
bad 4 'v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 9\n'                          # index out of range
bad 4 'v 0 0 0\nv 1 0 0\nv 1 1 0\nf 0 1 2\n'                          # index 0
bad 4 'v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2\n'                            # fewer than 3 vertices
bad 5 'v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 2 3\n'               # repeated vertex
bad 6 'v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\nt crease 2/1/0 0 2 1.0\n' # crease on a diagonal
