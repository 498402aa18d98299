# -o FILE writes exactly what stdout would get.
source "$(dirname "$0")/lib.sh"
M="$MESHES/catmark_pyramid_creases0.obj"

"$PB" dice "$M" --rate 3 >"$TMP/stdout.txt"
run 0 "$PB" dice "$M" --rate 3 -o "$TMP/o.txt"
empty "$TMP/out"
cmp -s "$TMP/stdout.txt" "$TMP/o.txt" || fail "-o output differs from stdout"
run 0 "$PB" dice "$M" --rate=3 --output="$TMP/o2.txt"
cmp -s "$TMP/stdout.txt" "$TMP/o2.txt" || fail "--output= output differs from stdout"
"$PB" dice "$M" --map >"$TMP/map1"
"$PB" dice "$M" --map -o "$TMP/map2"
cmp -s "$TMP/map1" "$TMP/map2" || fail "--map -o differs"

# An output path that cannot be created: exit 1 naming it.
run 1 "$PB" dice "$M" --rate 3 -o "$TMP/no/such/dir/x.txt"
contains "$TMP/err" "$TMP/no/such/dir/x.txt"
