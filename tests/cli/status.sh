# paintbake status: whether a bake matches its scene and what changed, with
# its exit codes; the stale warning of render --baked and sample --scene.
# The count of quads to re-shade is checked against what bake --incremental
# then shades; the count of changed paint tiles against an image edited by
# OpenImageIO's oiiotool in a known rectangle.
source "$(dirname "$0")/lib.sh"

D="$TMP/d"
(cd "$TMP" && "$PB" demo --fast --threads 2 --quiet d >/dev/null)
B="$D/bake"
S="$D/scene.json"
QUADS=154
cd "$TMP" # the demo's manifest records the scene as given, d/scene.json

# reshade: N of "an incremental bake would re-shade N of M quads".
reshade() {
    sed -n 's/^an incremental bake would re-shade \([0-9]*\) of \([0-9]*\) quads$/\1 \2/p' "$TMP/out"
}
# shaded: the shaded count of a bake's summary line.
shaded() {
    sed -n 's/.*(\([0-9]*\) shaded, .*/\1/p' "$TMP/out"
}
rebake() {
    run 0 "$PB" bake "$S" -o "$B" --incremental --max-res 32 --threads 2 --quiet
}

# Up to date, with the scene the manifest records and with one given.
run 0 "$PB" status d/bake --threads 2
expect_eq "first line" "$(head -1 "$TMP/out")" "up to date"
expect_eq "re-shade" "$(reshade)" "0 $QUADS"
run 0 "$PB" status "$B/manifest.json" "$S"
expect_eq "first line" "$(head -1 "$TMP/out")" "up to date"
# ... the recorded path is relative to where the bake ran
(cd "$D" && run 1 "$PB" status bake) || exit 1
contains "$TMP/err" "d/scene.json"

# No warning from render --baked and sample --scene while it is.
run 0 "$PB" render "$S" --subdiv character --var Cs --baked "$B" --pose rest --view front \
    --width 64 --height 48 -o "$TMP/r.png"
empty "$TMP/err"
run 0 "$PB" sample "$B" --subdiv character --var Cs --level 0 --scene "$S"
empty "$TMP/err"

# A paint change in a known rectangle: 4x2 pixels at (30, 5) lie in the
# tiles (0, 0) and (1, 0) of 32x32.
oiiotool --pattern constant:color=0.5,0.4,0.3 128x128 3 -d uint8 -o "$D/paint/rest_front_Cs.png"
rebake
run 0 "$PB" status d/bake
oiiotool "$D/paint/rest_front_Cs.png" --fill:color=1,0,0 4x2+30+5 -d uint8 -o "$TMP/edit.png"
mv "$TMP/edit.png" "$D/paint/rest_front_Cs.png" # as painters' tools save: write, rename
run 3 "$PB" status d/bake
expect_eq "first line" "$(head -1 "$TMP/out")" "stale: 1 view changed"
expect_eq "change" "$(sed -n 2p "$TMP/out")" \
    "view 'front' of pose 'rest': paint of variable Cs changed in 2 tiles"
expect_eq "lines" "$(wc -l <"$TMP/out")" 3
read -r N M <<<"$(reshade)"
expect_eq "quads" "$M" "$QUADS"
[ "$N" -gt 0 ] && [ "$N" -lt "$QUADS" ] || fail "re-shade $N of $M: expected a few"

# Stale: render --baked and sample --scene warn once and still succeed.
run 0 "$PB" render "$S" --subdiv character --var Cs --baked "$B" --pose rest --view front \
    --width 64 --height 48 -o "$TMP/r.png"
expect_eq "render warnings" "$(grep -c 'older than its scene' "$TMP/err")" 1
contains "$TMP/err" "paintbake render: warning: the bake in $B is older than its scene: view 'front' of pose 'rest': paint of variable Cs changed in 2 tiles (run paintbake bake --incremental)"
run 0 "$PB" sample "$B" --subdiv character --var Cs --level 0 --scene "$S"
expect_eq "sample warnings" "$(grep -c 'older than its scene' "$TMP/err")" 1
run 0 "$PB" sample "$B" --subdiv character --var Cs --level 0
empty "$TMP/err"

# What status counted is what the incremental bake shades.
rebake
expect_eq "shaded by bake --incremental" "$(shaded)" "$N"
run 0 "$PB" status d/bake

# A file touched but not changed: no warning (the hashes are compared).
touch "$D/paint/rest_front_Cs.png" "$D/character.obj"
run 0 "$PB" render "$S" --subdiv character --var Cs --baked "$B" --pose rest --view front \
    --width 64 --height 48 -o "$TMP/r.png"
empty "$TMP/err"

# The control mesh: every quad.
cp "$D/character.obj" "$TMP/character.obj"
awk '!done && $1 == "v" { $2 = $2 + 0.01; done = 1 } { print }' "$TMP/character.obj" >"$D/character.obj"
run 3 "$PB" status d/bake
expect_eq "mesh" "$(sed -n 2p "$TMP/out")" "mesh 'character.obj' changed"
expect_eq "lines" "$(wc -l <"$TMP/out")" 3
expect_eq "re-shade" "$(reshade)" "$QUADS $QUADS"
cp "$TMP/character.obj" "$D/character.obj"

# A camera: that view.
cp "$S" "$TMP/scene.json"
awk '/paint\/rest_front_Cs/ { sub(/"fov_y_deg": 30/, "\"fov_y_deg\": 31", prev) }
     NR > 1 { print prev } { prev = $0 } END { print prev }' "$TMP/scene.json" >"$S"
run 3 "$PB" status d/bake
contains "$TMP/out" "view 'front' of pose 'rest': camera, image size, pose or images changed"
expect_eq "lines" "$(wc -l <"$TMP/out")" 3

# A view removed (its two lines), a variable renamed: every quad.
awk '/paint\/rest_top_Cs/ { held = 0; next } { if (held) print prev; prev = $0; held = 1 }
     END { if (held) print prev }' "$TMP/scene.json" | sed 's/"mask"/"spec"/g' >"$S"
run 3 "$PB" status d/bake
expect_eq "first line" "$(head -1 "$TMP/out")" "stale: 2 variables, 1 view changed"
contains "$TMP/out" "variable 'spec' added"
contains "$TMP/out" "variable 'mask' removed"
contains "$TMP/out" "view 'top' of pose 'rest' removed"
expect_eq "re-shade" "$(reshade)" "$QUADS $QUADS"
cp "$TMP/scene.json" "$S"
run 0 "$PB" status d/bake

# Errors name the file: no bake, a bad manifest, a scene that cannot be read.
run 1 "$PB" status "$TMP/none" "$S"
contains "$TMP/err" "$TMP/none/manifest.json"
mkdir "$TMP/bad"
sed 's/"settings_hash": "[0-9a-f]*"/"settings_hash": 7/' "$B/manifest.json" >"$TMP/bad/manifest.json"
run 1 "$PB" status "$TMP/bad" "$S"
contains "$TMP/err" "settings_hash"
run 1 "$PB" status d/bake "$TMP/missing.json"
contains "$TMP/err" "missing.json"
run 2 "$PB" status
run 2 "$PB" status a b c
echo ok
