# dice output shape: one header, rate^2 (centres) or (rate+1)^2 (vertices)
# lines per quad in ptex order, 12 fields each, (u,v) on the grid row by row
# (v outer, u inner), for powers of two and other rates.
source "$(dirname "$0")/lib.sh"

check() { # check OBJ RATE-OPTION RATE MODE
    local obj="$1" opt="$2" rate="$3" mode="$4"
    local extra=""
    [ "$mode" = vertices ] && extra="--vertices"
    run 0 "$PB" dice "$obj" $opt $extra
    local quads side
    quads="$(ptex_count "$obj")"
    side=$rate
    [ "$mode" = vertices ] && side=$((rate + 1))
    local name
    name="$(basename "$obj") $opt $mode"
    head -1 "$TMP/out" | grep -q "^# paintbake dice: boundary=[a-z-]*([a-z-]*) creasemethod=[a-z]*([a-z-]*) triangles=[a-z]*([a-z-]*) rate=$rate mode=$mode\$" ||
        fail "$name: header '$(head -1 "$TMP/out")'"
    expect_eq "$name: comment lines" "$(grep -c '^#' "$TMP/out")" 1
    expect_eq "$name: data lines" "$(data_lines "$TMP/out")" $((quads * side * side))
    # Every data line: 12 fields, ptex ids in order, (u,v) exactly the grid point.
    grep -v '^#' "$TMP/out" | awk -v side="$side" -v rate="$rate" -v mode="$mode" -v name="$name" '
        NF != 12 { printf "%s: line %d has %d fields\n", name, NR, NF; bad = 1; exit 1 }
        {
            i = (NR - 1) % (side * side); p = int((NR - 1) / (side * side))
            if ($1 != p) { printf "%s: line %d ptex %s, expected %d\n", name, NR, $1, p; bad = 1; exit 1 }
            off = (mode == "vertices") ? 0 : 0.5
            u = (i % side + off) / rate; v = (int(i / side) + off) / rate
            if (sprintf("%.9g", u) != $2 || sprintf("%.9g", v) != $3) {
                printf "%s: line %d (u,v) = (%s,%s), expected (%.9g,%.9g)\n", name, NR, $2, $3, u, v
                bad = 1; exit 1
            }
            for (k = 4; k <= 12; k++) if ($k !~ /^-?[0-9.]+(e[-+][0-9]+)?$/) {
                printf "%s: line %d field %d is %s\n", name, NR, k, $k; bad = 1; exit 1 }
        }' || fail "$name: bad data line"
}

for obj in "$MESHES"/*.obj; do
    check "$obj" "--level 0" 1 centers
    check "$obj" "--level 2" 4 centers
    check "$obj" "--rate 3" 3 centers
    check "$obj" "--rate 3" 3 vertices
done
check "$MESHES/catmark_pyramid_creases0.obj" "--level 3" 8 vertices
check "$MESHES/catmark_cube.obj" "--rate 5" 5 vertices
check "$MESHES/catmark_cube.obj" "--rate=7" 7 centers

# The example header of the issue, exactly, on an untagged mesh.
run 0 "$PB" dice "$MESHES/catmark_cube.obj" --level 3
expect_eq "header" "$(head -1 "$TMP/out")" \
    "# paintbake dice: boundary=edge-and-corner(default) creasemethod=normal(default) triangles=catmark(default) rate=8 mode=centers"
