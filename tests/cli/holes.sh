# Faces without surface (hole tags; faces touching the boundary under
# --boundary none) keep their ptex ids, print "# hole ptexface P controlface F
# subquad k" in ptex order and no points.
source "$(dirname "$0")/lib.sh"

# A 3 x 3 grid of unit quads, and the same with a pentagon as face 1.
grid() {
    for j in 0 1 2 3; do for i in 0 1 2 3; do echo "v $i $j 0"; done; done
    for j in 0 1 2; do for i in 0 1 2; do
        a=$((j * 4 + i + 1))
        echo "f $a $((a + 1)) $((a + 5)) $((a + 4))"
    done; done
}
grid >"$TMP/grid.obj"
{ grid; echo "t hole 2/0/0 1 4"; } >"$TMP/grid_holes.obj"

run 0 "$PB" dice "$TMP/grid_holes.obj" --rate 2
grep '^# hole' "$TMP/out" >"$TMP/holes" || true
printf '%s\n' "# hole ptexface 1 controlface 1 subquad 0" "# hole ptexface 4 controlface 4 subquad 0" >"$TMP/want"
cmp -s "$TMP/holes" "$TMP/want" || { diff "$TMP/want" "$TMP/holes" >&2; fail "hole lines"; }
expect_eq "data lines with 2 holes" "$(data_lines "$TMP/out")" $((7 * 4))
# In ptex order: the hole line for ptex 1 comes after ptex 0's points and before ptex 2's.
grep -v '^# paintbake' "$TMP/out" | awk '{ print ($1 == "#") ? "hole" $4 : $1 }' | uniq | tr '\n' ' ' >"$TMP/order"
expect_eq "order" "$(cat "$TMP/order")" "0 hole1 2 3 hole4 5 6 7 8 "
awk '$1 == "1" || $1 == "4" { exit 1 }' "$TMP/out" || fail "points printed for a hole"

# A hole pentagon: five hole lines, one per sub-quad.
cat >"$TMP/penta.obj" <<'OBJ'
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 2 0 0
v 2.5 1 0
v 1.5 2 0
f 1 2 3 4
f 2 5 6 7 3
t hole 1/0/0 1
OBJ
run 0 "$PB" dice "$TMP/penta.obj" --rate 3 --vertices
grep '^# hole' "$TMP/out" >"$TMP/holes" || true
for k in 0 1 2 3 4; do echo "# hole ptexface $((k + 1)) controlface 1 subquad $k"; done >"$TMP/want"
cmp -s "$TMP/holes" "$TMP/want" || { diff "$TMP/want" "$TMP/holes" >&2; fail "pentagon hole lines"; }
expect_eq "data lines" "$(data_lines "$TMP/out")" 16

# The map is unchanged by holes (checked in map.sh); --boundary none on the
# grid: only the centre quad (ptex 4) has no boundary vertex, so the other
# eight have no surface (OpenSubdiv's VTX_BOUNDARY_NONE).
run 0 "$PB" dice "$TMP/grid.obj" --rate 2 --boundary none
expect_eq "boundary none: hole lines" "$(grep -c '^# hole' "$TMP/out")" 8
expect_eq "boundary none: data lines" "$(data_lines "$TMP/out")" 4
grep -v '^#' "$TMP/out" | awk '$1 != 4 { exit 1 }' || fail "boundary none: points outside ptex 4"
# ...and a closed mesh has no boundary: nothing changes.
run 0 "$PB" dice "$MESHES/catmark_cube.obj" --rate 2 --boundary none
expect_eq "closed mesh under none" "$(data_lines "$TMP/out")" 24
