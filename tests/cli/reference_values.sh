# dice values against references that do not come from paintbake: analytic
# limit surfaces, and OpenSubdiv 3.5's own values for a pentagon and a triangle
# (computed with Bfr::Surface; docs/subdiv-conventions.md gives the rules
# they follow).  These pin the (u,v) orientation and derivative scaling.
source "$(dirname "$0")/lib.sh"

# 1. A unit square quad, corners interpolated (edge-and-corner): Catmull-Clark
#    reproduces linear functions, so the limit surface is P = (u, v, 0),
#    dP/du = (1,0,0), dP/dv = (0,1,0) everywhere.
printf 'v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n' >"$TMP/square.obj"
for mode in "" --vertices; do
    run 0 "$PB" dice "$TMP/square.obj" --rate 5 $mode
    grep -v '^#' "$TMP/out" | awk '{ print $1, $2, $3, $2, $3, 0, 1, 0, 0, 0, 1, 0 }' >"$TMP/want"
    compare_points "$TMP/out" "$TMP/want" 1e-9
done

# 2. catmark_cube (a cube centred at the origin): the limit of every valence-3
#    corner is half the control vertex (Catmull-Clark limit mask), and the
#    surface faces outward: (dP/du x dP/dv) . P > 0 at every micropolygon centre.
C="$MESHES/catmark_cube.obj"
run 0 "$PB" dice "$C" --rate 1 --vertices
awk '$1 == "v" { n++; x[n] = $2; y[n] = $3; z[n] = $4 }
     $1 == "f" { for (i = 2; i <= 5; i++) { split($i, a, "/"); c[i - 1] = a[1] }
                 # grid vertices in row order: (0,0)=c1 (1,0)=c2 (0,1)=c4 (1,1)=c3
                 split("1 2 4 3", order, " "); split("0 1 0 1", us, " "); split("0 0 1 1", vs, " ")
                 for (k = 1; k <= 4; k++) { v = c[order[k]]
                     print f + 0, us[k], vs[k], 0.5 * x[v], 0.5 * y[v], 0.5 * z[v], "- - - - - -" }
                 f++ }' "$C" >"$TMP/want"
compare_points "$TMP/out" "$TMP/want" 1e-7
run 0 "$PB" dice "$C" --level 3
grep -v '^#' "$TMP/out" | awk '{ nx = $8 * $12 - $9 * $11; ny = $9 * $10 - $7 * $12; nz = $7 * $11 - $8 * $10
    if (nx * $4 + ny * $5 + nz * $6 <= 0) { print "inward at", $0; exit 1 } }' || fail "cube faces inward"

# 3. The pentagon v0..v4 = (0,0) (4,0) (5,3) (2,5) (-1,3): sub-quad k has
#    (0,0) = v_k, (1,0) = mid(v_k, v_k+1), (0,1) = mid(v_k, v_k-1),
#    (1,1) = the centroid (2, 2.2); at (0,0) dP/du = (v_k+1 - v_k)/2 and
#    dP/dv = (v_k-1 - v_k)/2.  Derivatives at (1,1) (valence 5) are not defined.
printf 'v 0 0 0\nv 4 0 0\nv 5 3 0\nv 2 5 0\nv -1 3 0\nf 1 2 3 4 5\n' >"$TMP/pentagon.obj"
run 0 "$PB" dice "$TMP/pentagon.obj" --rate 1 --vertices
cat >"$TMP/want" <<'WANT'
0 0 0   0 0 0       2 0 0      -0.5 1.5 0
0 1 0   2 0 0       - - -      - - -
0 0 1   -0.5 1.5 0  - - -      - - -
0 1 1   2 2.2 0     - - -      - - -
1 0 0   4 0 0       0.5 1.5 0  -2 0 0
1 1 0   4.5 1.5 0   - - -      - - -
1 0 1   2 0 0       - - -      - - -
1 1 1   2 2.2 0     - - -      - - -
2 0 0   5 3 0       -1.5 1 0   -0.5 -1.5 0
2 1 0   3.5 4 0     - - -      - - -
2 0 1   4.5 1.5 0   - - -      - - -
2 1 1   2 2.2 0     - - -      - - -
3 0 0   2 5 0       -1.5 -1 0  1.5 -1 0
3 1 0   0.5 4 0     - - -      - - -
3 0 1   3.5 4 0     - - -      - - -
3 1 1   2 2.2 0     - - -      - - -
4 0 0   -1 3 0      0.5 -1.5 0 1.5 1 0
4 1 0   -0.5 1.5 0  - - -      - - -
4 0 1   0.5 4 0     - - -      - - -
4 1 1   2 2.2 0     - - -      - - -
WANT
compare_points "$TMP/out" "$TMP/want" 1e-6
# Boundary points of sub-quad k on v=0 lie on the straight edge v_k -> v_k+1,
# and (dP/du x dP/dv) . z > 0 at every centre (right-handed (u,v)).
run 0 "$PB" dice "$TMP/pentagon.obj" --rate 4 --vertices
grep -v '^#' "$TMP/out" | awk 'BEGIN { split("0 4 5 2 -1", X, " "); split("0 0 3 5 3", Y, " ") }
    $3 == 0 { k = $1 + 1; k1 = k % 5 + 1
              cross = (X[k1] - X[k]) * ($5 - Y[k]) - (Y[k1] - Y[k]) * ($4 - X[k])
              if (cross > 1e-6 || cross < -1e-6 || $6 != 0) { print "off the edge:", $0; exit 1 } }' ||
    fail "pentagon boundary not on the control edge"
run 0 "$PB" dice "$TMP/pentagon.obj" --rate 4
grep -v '^#' "$TMP/out" | awk '($7 * $11 - $8 * $10) <= 0 { print "left-handed:", $0; exit 1 }' ||
    fail "pentagon (u,v) not right-handed"

# 4. The triangle (0,0) (4,0) (1,3): (0,0) = v_k, dP/du = (v_k+1 - v_k)/2,
#    dP/dv = (v_k-1 - v_k)/2 there, (1,1) = the centroid (5/3, 1).
printf 'v 0 0 0\nv 4 0 0\nv 1 3 0\nf 1 2 3\n' >"$TMP/triangle.obj"
run 0 "$PB" dice "$TMP/triangle.obj" --rate 1 --vertices
cat >"$TMP/want" <<'WANT'
0 0 0  0 0 0  2 0 0  0.5 1.5 0
0 1 1  1.66666667 1 0  - - -  - - -
1 0 0  4 0 0  -1.5 1.5 0  -2 0 0
1 1 1  1.66666667 1 0  - - -  - - -
2 0 0  1 3 0  -0.5 -1.5 0  1.5 -1.5 0
2 1 1  1.66666667 1 0  - - -  - - -
WANT
compare_points "$TMP/out" "$TMP/want" 1e-6
