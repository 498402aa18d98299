# dice --map: one "ptexface face quad" line per ptex face, numbered as
# OpenSubdiv's Far::PtexIndices numbers them (a quad is one ptex face, an
# n-gon n consecutive ones; far/ptexIndices.cpp), holes included.
source "$(dirname "$0")/lib.sh"

for obj in "$MESHES"/*.obj; do
    run 0 "$PB" dice "$obj" --map
    empty "$TMP/err"
    head -1 "$TMP/out" | grep -q '^# paintbake dice: .* mode=map$' || fail "$obj: bad map header"
    grep -v '^#' "$TMP/out" >"$TMP/map"
    expected_map "$obj" >"$TMP/want"
    expect_eq "$(basename "$obj") ptex faces" "$(wc -l <"$TMP/map")" "$(ptex_count "$obj")"
    cmp -s "$TMP/map" "$TMP/want" || { diff "$TMP/want" "$TMP/map" | head >&2; fail "$obj: map differs"; }
    awk 'NF != 3 { exit 1 }' "$TMP/map" || fail "$obj: a map line without exactly 3 fields"
done
# The counts, spelled out for the shared meshes.
count() { run 0 "$PB" dice "$MESHES/$1" --map; expect_eq "$1" "$(data_lines "$TMP/out")" "$2"; }
count catmark_cube.obj 6
count catmark_fan.obj 13
count catmark_pyramid_creases0.obj 13
count catmark_smoothtris0.obj 240
count catmark_tent.obj 9
count catmark_torus.obj 32

# A quad, a pentagon and a triangle: ptex 0 | 1..5 | 6..8.
cat >"$TMP/mixed.obj" <<'OBJ'
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 2 0 0
v 2.5 1 0
v 1.5 2 0
v 0 2 0
f 1 2 3 4
f 2 5 6 7 3
f 4 3 8
OBJ
run 0 "$PB" dice "$TMP/mixed.obj" --map
grep -v '^#' "$TMP/out" >"$TMP/map"
printf '%s\n' "0 0 0" "1 1 0" "2 1 1" "3 1 2" "4 1 3" "5 1 4" "6 2 0" "7 2 1" "8 2 2" >"$TMP/want"
cmp -s "$TMP/map" "$TMP/want" || { diff "$TMP/want" "$TMP/map" >&2; fail "mixed mesh map"; }

# Holes keep their ids and stay in the map: hole the pentagon.
{ cat "$TMP/mixed.obj"; echo "t hole 1/0/0 1"; } >"$TMP/holed.obj"
run 0 "$PB" dice "$TMP/holed.obj" --map
grep -v '^#' "$TMP/out" >"$TMP/map"
cmp -s "$TMP/map" "$TMP/want" || { diff "$TMP/want" "$TMP/map" >&2; fail "holed mesh map"; }
