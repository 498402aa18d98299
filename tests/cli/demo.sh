# paintbake demo --fast: the whole pipeline on its built-in scene.  Checks
# what it wrote (meshes with the features it claims, a scene the other
# commands read, a bake that agrees with live paint, PNGs of the requested
# sizes), its summary line against bounds, and its directory rules.
source "$(dirname "$0")/lib.sh"

# png_size FILE: "W H" from the IHDR chunk, after checking the signature and
# that the file ends with an IEND chunk; with OpenImageIO's iinfo (a test
# dependency) the file must also decode.
png_size() {
    [ "$(od -An -tx1 -N8 "$1" | tr -d ' \n')" = 89504e470d0a1a0a ] || fail "$1: not a PNG"
    [ "$(od -An -c -j12 -N4 "$1" | tr -d ' \n')" = IHDR ] || fail "$1: no IHDR first"
    [ "$(tail -c 8 "$1" | od -An -c -N4 | tr -d ' \n')" = IEND ] || fail "$1: does not end in IEND"
    if command -v iinfo >/dev/null; then
        iinfo -v "$1" >"$TMP/iinfo" 2>&1 || { cat "$TMP/iinfo" >&2; fail "$1: iinfo cannot read it"; }
    fi
    od -An -tu1 -j16 -N8 "$1" | awk '{ print $1 * 16777216 + $2 * 65536 + $3 * 256 + $4,
                                              $5 * 16777216 + $6 * 65536 + $7 * 256 + $8 }'
}

# field NAME: the value of NAME=... in the summary's last line.
field() {
    tail -1 "$TMP/out" | tr ' ' '\n' | sed -n "s/^$1=//p"
}

# The default directory is ./paintbake-demo.
(cd "$TMP" && run 0 "$PB" demo --fast --threads 2 --quiet) || exit 1
D="$TMP/paintbake-demo"
cp "$TMP/out" "$TMP/summary"
tail -1 "$TMP/out" | grep -Eq '^demo: live_shade_s=[0-9.]+ baked_shade_s=[0-9.]+ ratio=[0-9.]+ psnr_db=[0-9.]+ bake_files=[0-9]+ bake_bytes=[0-9]+ baked_warm_shade_s=[0-9.]+ ratio_warm=[0-9.]+$' ||
    fail "last line is not the demo: summary: $(tail -1 "$TMP/out")"

# PSNR of baked against live paint in the render: the images do not depend on
# timing or threads, so this is a fixed figure of the code (34.9 dB when
# written); a bake that misplaced quads or texels, or lost a level, falls far
# below 30 dB.
psnr=$(field psnr_db)
awk -v p="$psnr" 'BEGIN { exit !(p >= 33) }' || fail "psnr_db=$psnr, expected >= 33"
# Shading-time ratio live / baked, a measurement: 5-12x on 2 shared cores when
# written (the live shader projects 12 pose-view pairs per point with
# occlusion and filtered lookups, the baked one interpolates one block).  The
# bound only says baked shading is faster, with room for a loaded machine.
# Sanitizers change the costs unevenly (TSan instruments the sampler's
# mutex), so their builds skip it.
ratio=$(field ratio)
if [ -z "${PB_SANITIZE:-}" ]; then
    awk -v r="$ratio" 'BEGIN { exit !(r >= 1.5) }' || fail "ratio=$ratio, expected >= 1.5"
    # The next frame, with the tile cache warm: about 200x when written (its
    # shading takes under a millisecond, so load moves it most); the loose
    # bound only says the second frame is not slower than live paint by far.
    ratio_warm=$(field ratio_warm)
    awk -v r="$ratio_warm" 'BEGIN { exit !(r >= 3) }' ||
        fail "ratio_warm=$ratio_warm, expected >= 3"
fi
files=$(field bake_files)
bytes=$(field bake_bytes)
[ "$files" -ge 2 ] || fail "bake_files=$files"
# The bake's bytes are its files plus the manifest, as on disk.
disk=$(find "$D/bake" -type f -printf '%s\n' | awk '{ s += $1 } END { print s }')
expect_eq "bake_bytes vs the bake directory" "$bytes" "$disk"
expect_eq "bake_files vs the texture files" "$files" "$(find "$D/bake" -type f ! -name manifest.json | wc -l)"

# The mesh: quads, triangles, a pentagon, creases; poses of the same topology.
obj="$D/character.obj"
awk '$1 == "f" { n[NF - 1]++ } END { exit !(n[3] > 0 && n[4] > 0 && n[5] > 0) }' "$obj" ||
    fail "character.obj lacks triangles, quads or a pentagon"
grep -q '^t crease 2/1/0 ' "$obj" || fail "character.obj has no crease"
for pose in pose_rest pose_arms frame; do
    expect_eq "$pose faces" "$(grep -c '^f' "$D/$pose.obj")" "$(grep -c '^f' "$obj")"
    expect_eq "$pose vertices" "$(grep -c '^v ' "$D/$pose.obj")" "$(grep -c '^v ' "$obj")"
done
contains "$TMP/summary" "$(ptex_count "$obj") ptex quads"

# Pictures: every PNG is valid and of the requested size.
expect_eq "render_live.png size" "$(png_size "$D/render_live.png")" "320 240"
expect_eq "render_baked.png size" "$(png_size "$D/render_baked.png")" "320 240"
expect_eq "heatmap.png size" "$(png_size "$D/heatmap.png")" "320 240"
read -r sw sh <<<"$(png_size "$D/sheet.png")"
[ "$sw" -gt $((3 * 320)) ] && [ "$sh" -gt 240 ] || fail "sheet.png is ${sw}x$sh, not three 320x240 panels"
n=0
for view in front back left right top bottom; do
    for pose in rest arms; do
        expect_eq "$pose $view paint" "$(png_size "$D/paint/${pose}_${view}_Cs.png")" "128 128"
        [ -s "$D/paint/${pose}_${view}_mask.exr" ] || fail "no ${pose}_${view}_mask.exr"
        n=$((n + 1))
    done
done
expect_eq "paint images" "$(find "$D/paint" -name '*_Cs.png' | wc -l)" "$n"

# The scene is an ordinary scene: the other commands read it, and the demo's
# bake holds what live paint evaluates (level 2 is a baked level of every
# quad, copied exactly, so only half-float rounding separates them).
run 0 "$PB" eval "$D/scene.json" --subdiv character --var Cs --level 2 -o "$TMP/live.txt"
run 0 "$PB" sample "$D/bake" --subdiv character --var Cs --level 2 -o "$TMP/baked.txt"
head -1 "$TMP/live.txt" | grep -q 'subdiv=character var=Cs channels=3 rate=4' ||
    fail "eval header: $(head -1 "$TMP/live.txt")"
expect_eq "eval lines" "$(data_lines "$TMP/live.txt")" $(($(ptex_count "$obj") * 16))
awk 'function abs(x) { return x < 0 ? -x : x }
     FNR == NR { if ($1 !~ /^#/) live[FNR] = $0; next }
     $1 !~ /^#/ { split(live[FNR], l, " "); n++
                  for (k = 4; k <= 7; k++) if (abs(l[k] - $k) > 1e-3 * (1 + abs(l[k]))) {
                      print "line " FNR ": live " live[FNR] " baked " $0; exit 1 } }
     END { if (n == 0) { print "nothing compared"; exit 1 } }' "$TMP/live.txt" "$TMP/baked.txt" ||
    fail "the demo's bake differs from live paint at level 2"
run 0 "$PB" bake "$D/scene.json" -o "$TMP/rebake" --max-res 4 --quiet
contains "$TMP/out" "baked $(ptex_count "$obj") quads"

# Running again over its own output is fine, and on one thread instead of two
# gives the same pictures and PSNR; a directory it did not make is refused,
# untouched.
[ -f "$D/.paintbake-demo" ] || fail "no marker in $D"
mkdir "$TMP/first"
cp "$D/render_live.png" "$D/render_baked.png" "$D/heatmap.png" "$D/paint/rest_front_Cs.png" \
    "$D/paint/arms_top_mask.exr" "$TMP/first/"
run 0 "$PB" demo "$D" --fast --quiet --threads 1
for f in render_live.png render_baked.png heatmap.png paint/rest_front_Cs.png paint/arms_top_mask.exr; do
    cmp -s "$D/$f" "$TMP/first/$(basename "$f")" || fail "$f differs between 2 threads and 1"
done
# (The bake's bytes may differ: its manifest records the scene path as given.)
expect_eq "same PSNR twice" "$(field psnr_db)" "$(tail -1 "$TMP/summary" | tr ' ' '\n' | sed -n 's/^psnr_db=//p')"
mkdir "$TMP/mine"
echo precious >"$TMP/mine/notes.txt"
run 1 "$PB" demo "$TMP/mine" --fast
contains "$TMP/err" "$TMP/mine"
contains "$TMP/err" "notes.txt"
expect_eq "foreign directory untouched" "$(ls -A "$TMP/mine")" "notes.txt"
touch "$TMP/file"
run 1 "$PB" demo "$TMP/file" --fast
contains "$TMP/err" "$TMP/file"

# Usage errors exit 2 and write nothing.
run 2 "$PB" demo "$TMP/u" --size 10x10
contains "$TMP/err" "paintbake demo: "
run 2 "$PB" demo "$TMP/u" --max-res 3
run 2 "$PB" demo "$TMP/u" "$TMP/v"
[ ! -e "$TMP/u" ] || fail "a usage error created $TMP/u"
