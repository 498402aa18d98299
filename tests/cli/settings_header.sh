# The header names each setting in effect and its source: default, tag (the
# mesh's t lines) or command-line (--boundary, --crease-method, --triangles).
source "$(dirname "$0")/lib.sh"

header() { # header EXPECTED OBJ ARGS...
    local want="$1" obj="$2"
    shift 2
    run 0 "$PB" dice "$obj" --level 1 "$@"
    expect_eq "header of $(basename "$obj") $*" "$(head -1 "$TMP/out")" "$want"
}
P="# paintbake dice:"

header "$P boundary=edge-and-corner(default) creasemethod=normal(default) triangles=catmark(default) rate=2 mode=centers" \
    "$MESHES/catmark_cube.obj"
# catmark_tent carries "t interpolateboundary 1/0/0 2".
header "$P boundary=edge-only(tag) creasemethod=normal(default) triangles=catmark(default) rate=2 mode=centers" \
    "$MESHES/catmark_tent.obj"
header "$P boundary=edge-and-corner(command-line) creasemethod=normal(default) triangles=catmark(default) rate=2 mode=centers" \
    "$MESHES/catmark_tent.obj" --boundary edge-and-corner
# catmark_fan carries "t interpolateboundary 1/0/0 1".
header "$P boundary=edge-and-corner(tag) creasemethod=normal(default) triangles=catmark(default) rate=2 mode=centers" \
    "$MESHES/catmark_fan.obj"
# catmark_smoothtris0 carries "t smoothtriangles 0/0/1 catmark".
header "$P boundary=edge-and-corner(default) creasemethod=normal(default) triangles=catmark(tag) rate=2 mode=centers" \
    "$MESHES/catmark_smoothtris0.obj"
header "$P boundary=edge-and-corner(default) creasemethod=normal(default) triangles=smooth(command-line) rate=2 mode=vertices" \
    "$MESHES/catmark_smoothtris0.obj" --triangles smooth --vertices
header "$P boundary=none(command-line) creasemethod=chaikin(command-line) triangles=catmark(default) rate=2 mode=centers" \
    "$MESHES/catmark_cube.obj" --crease-method=chaikin --boundary=none

# A creasemethod tag.
{ grep -v '^t' "$MESHES/catmark_pyramid_creases0.obj"; echo "t creasemethod 0/0/1 chaikin"; } >"$TMP/chaikin.obj"
header "$P boundary=edge-and-corner(default) creasemethod=chaikin(tag) triangles=catmark(default) rate=2 mode=centers" \
    "$TMP/chaikin.obj"
header "$P boundary=edge-and-corner(default) creasemethod=normal(command-line) triangles=catmark(default) rate=2 mode=centers" \
    "$TMP/chaikin.obj" --crease-method normal

# Overriding a setting changes the surface: catmark_tent's valence-1 corners
# are smooth under edge-only and interpolated under edge-and-corner.
run 0 "$PB" dice "$MESHES/catmark_tent.obj" --rate 1 --vertices
grep -v '^#' "$TMP/out" | cut -d' ' -f1-6 >"$TMP/edge_only"
run 0 "$PB" dice "$MESHES/catmark_tent.obj" --rate 1 --vertices --boundary edge-and-corner
grep -v '^#' "$TMP/out" | cut -d' ' -f1-6 >"$TMP/edge_and_corner"
! cmp -s "$TMP/edge_only" "$TMP/edge_and_corner" || fail "--boundary did not change the surface"
