# paintbake demo: builds its mesh in code, dices it, writes DIR/mesh.obj and
# DIR/dice.txt, prints a summary.  dice.txt is what `paintbake dice` prints for
# mesh.obj (the in-code mesh and the OBJ reader agree).
source "$(dirname "$0")/lib.sh"

# Default directory: ./paintbake-demo
(cd "$TMP" && "$PB" demo --level 3 >"$TMP/summary") || fail "demo failed"
for word in "16 quads" micropolygons ms "dice.txt"; do contains "$TMP/summary" "$word"; done
[ -s "$TMP/paintbake-demo/dice.txt" ] || fail "no ./paintbake-demo/dice.txt"
[ -s "$TMP/paintbake-demo/mesh.obj" ] || fail "no ./paintbake-demo/mesh.obj"
# 8 faces: 5 quads, a pentagon, 2 triangles = 5 + 5 + 3 + 3 = 16 ptex faces.
expect_eq "demo mesh ptex faces" "$(ptex_count "$TMP/paintbake-demo/mesh.obj")" 16
expect_eq "dice.txt data lines" "$(data_lines "$TMP/paintbake-demo/dice.txt")" $((16 * 64))
"$PB" dice "$TMP/paintbake-demo/mesh.obj" --level 3 >"$TMP/redice.txt" || fail "dice mesh.obj"
cmp -s "$TMP/redice.txt" "$TMP/paintbake-demo/dice.txt" || fail "dice.txt differs from 'paintbake dice mesh.obj'"

# An explicit directory, created if missing; the default level is 6.
run 0 "$PB" demo "$TMP/elsewhere" --threads 2
expect_eq "level 6 lines" "$(data_lines "$TMP/elsewhere/dice.txt")" $((16 * 64 * 64))
head -1 "$TMP/elsewhere/dice.txt" | grep -q 'rate=64 mode=centers$' || fail "demo header"

# Errors: a usage error exits 2; a directory that cannot be made exits 1.
run 2 "$PB" demo --level 99
contains "$TMP/err" "paintbake demo: "
touch "$TMP/file"
run 1 "$PB" demo "$TMP/file"
contains "$TMP/err" "$TMP/file"
