# `paintbake bake --shard I/N` and `paintbake merge` on one machine: the
# merge of N shards is byte for byte the one-machine bake, for each layout,
# format, sample mode and data type; the shards split the quads (disjoint,
# covering, balanced by cost); a shard bakes the same bytes each time; and a
# merge refuses, naming them, shards that are missing, incomplete,
# mismatched or stale, without touching its output.
#   bash merge.sh PAINTBAKE SCENE_DIR CASE
source "$(dirname "$0")/lib.sh"

# shards N OPTIONS...: the N shards of SCENE into $TMP/s0 .. s(N-1).
shards() {
    local n=$1 i
    shift
    for ((i = 0; i < n; i++)); do
        run 0 "$PB" bake "$SCENE" -o "$TMP/s$i" --shard "$i/$n" --threads 1 --quiet "$@"
        contains "$TMP/out" "shard $i of $n: baked "
    done
}

# identical N OPTIONS...: plain bake, N shards, merge (shards listed in
# reverse: the order does not matter), compare.
identical() {
    local n=$1 i list=()
    shift
    run 0 "$PB" bake "$SCENE" -o "$TMP/plain" --threads 2 --quiet "$@"
    grep '^coverage ' "$TMP/out" >"$TMP/coverage.plain" || fail "the bake printed no coverage line"
    shards "$n" "$@"
    for ((i = n - 1; i >= 0; i--)); do list+=("$TMP/s$i"); done
    run 0 "$PB" merge "${list[@]}" -o "$TMP/merged" --threads 2 --quiet
    local word=shards
    [ "$n" = 1 ] && word=shard
    contains "$TMP/out" "merged $n $word: 154 quads into "
    # the merge ends with the coverage lines the plain bake printed
    grep '^coverage ' "$TMP/out" >"$TMP/coverage.merged" || true
    cmp -s "$TMP/coverage.plain" "$TMP/coverage.merged" ||
        fail "coverage lines of the merge differ from the bake's: $(head -2 "$TMP/coverage.merged")"
    same_bake "$TMP/plain" "$TMP/merged"
    # the shards split the 154 quads: disjoint and covering (their ptex
    # lists), each listing the same total
    local total=0
    for ((i = 0; i < n; i++)); do
        expect_eq "s$i shards" "$(json_field "$TMP/s$i/shard.json" shards)" "$n"
        expect_eq "s$i total_quads" "$(json_field "$TMP/s$i/shard.json" total_quads)" 154
        total=$((total + $(json_field "$TMP/s$i/shard.json" quad_count)))
        sed -n '/"ptex": \[/,/\]/p' "$TMP/s$i/shard.json" | sed 's/.*"ptex": \[//; s/\].*//' |
            tr ',' '\n' | tr -d ' ' | grep -v '^$' >>"$TMP/ptex"
    done
    expect_eq "quads over all shards" "$total" 154
    expect_eq "distinct quads over all shards" "$(sort -un "$TMP/ptex" | wc -l)" 154
    expect_eq "listed quads over all shards" "$(wc -l <"$TMP/ptex")" 154
}

# balanced N: the largest shard's cost is within 10% of the mean (the
# split's bound is the mean plus the largest quad's cost, which on this
# scene is about 1% of the total).
balanced() {
    local n=$1 i
    for ((i = 0; i < n; i++)); do json_field "$TMP/s$i/shard.json" cost; done |
        awk -v n="$n" -v total="$(json_field "$TMP/s0/shard.json" total_cost)" '
            { sum += $1; if ($1 > max) max = $1 }
            END { if (sum != total) { print "costs sum to " sum ", total_cost " total; exit 1 }
                  if (max > 1.1 * total / n) { print "largest " max " of mean " total / n; exit 1 } }' ||
        fail "shards not balanced by cost"
}

case "$CASE" in
atlas_tiff_half)
    identical 4
    balanced 4
    expect_eq "stored_data" "$(json_field "$TMP/s0/shard.json" stored_data)" half
    expect_eq "scene" "$(json_field "$TMP/s0/shard.json" scene)" "$SCENE"
    ;;
perquad_tiff) identical 4 --layout perquad ;;
exr_atlas_centers)
    identical 3 --format exr
    # the mip tail below the per-quad levels is filtered across quads from
    # the values given: shards keep them as float
    expect_eq "stored_data" "$(json_field "$TMP/s0/shard.json" stored_data)" float
    ;;
exr_vertices) identical 3 --format exr --sample vertices ;;
vertices_uint8) identical 3 --sample vertices --data uint8 ;;
float_no_compression) identical 2 --data float --compression none --max-res 16 ;;
shards_1_and_7)
    identical 1
    rm -rf "$TMP"/s* "$TMP/merged" "$TMP/ptex"
    identical 7
    balanced 7
    ;;
shard_idempotent)
    run 0 "$PB" bake "$SCENE" -o "$TMP/a" --shard 2/4 --threads 1 --quiet
    run 0 "$PB" bake "$SCENE" -o "$TMP/b" --shard 2/4 --threads 2 --quiet
    same_bake "$TMP/a" "$TMP/b"
    # again into the same directory: replaced, the same bytes
    cp -r "$TMP/a" "$TMP/a0"
    run 0 "$PB" bake "$SCENE" -o "$TMP/a" --shard 2/4 --threads 2 --quiet
    same_bake "$TMP/a0" "$TMP/a"
    expect_eq "leftovers" "$(ls "$TMP" | grep -c tmp- || true)" 0
    ;;
missing_shard)
    shards 4
    # a previous bake in OUT stays as it was
    run 0 "$PB" bake "$SCENE" -o "$TMP/out_dir" --max-res 4 --quiet
    cp -r "$TMP/out_dir" "$TMP/before"
    run 1 "$PB" merge "$TMP/s0" "$TMP/s1" "$TMP/s3" -o "$TMP/out_dir"
    contains "$TMP/err" "merge: 1 of the 4 shards missing: 2 (shards are numbered 0 to 3)"
    run 1 "$PB" merge "$TMP/s3" -o "$TMP/out_dir"
    contains "$TMP/err" "merge: 3 of the 4 shards missing: 0, 1, 2"
    same_bake "$TMP/before" "$TMP/out_dir"
    run 1 "$PB" merge "$TMP/s0" "$TMP/s1" "$TMP/s2" -o "$TMP/new"
    [ ! -e "$TMP/new" ] || fail "a failed merge created its output"
    ;;
mismatched_shards)
    shards 4
    run 0 "$PB" bake "$SCENE" -o "$TMP/n3" --shard 1/3 --quiet
    run 1 "$PB" merge "$TMP/s0" "$TMP/s1" "$TMP/n3" "$TMP/s2" "$TMP/s3" -o "$TMP/m"
    contains "$TMP/err" "merge: $TMP/n3 is a shard of 3 but $TMP/s0 of 4"
    run 0 "$PB" bake "$SCENE" -o "$TMP/float1" --shard 1/4 --data float --quiet
    run 1 "$PB" merge "$TMP/s0" "$TMP/float1" "$TMP/s2" "$TMP/s3" -o "$TMP/m"
    contains "$TMP/err" "merge: $TMP/s0 and $TMP/float1 were baked with different options (data)"
    run 1 "$PB" merge "$TMP/s0" "$TMP/s1" "$TMP/s1" "$TMP/s3" -o "$TMP/m"
    contains "$TMP/err" "merge: $TMP/s1 and $TMP/s1 are both shard 1 of 4"
    # the same scene under another name is another scene: the manifest
    # records the path, so the bytes would differ
    cp "$SCENE" "$SCENE_DIR/copy-$$.json"
    trap 'rm -rf "$TMP" "$SCENE_DIR/copy-$$.json"' EXIT
    run 0 "$PB" bake "$SCENE_DIR/copy-$$.json" -o "$TMP/other" --shard 3/4 --quiet
    run 1 "$PB" merge "$TMP/s0" "$TMP/s1" "$TMP/s2" "$TMP/other" -o "$TMP/m"
    contains "$TMP/err" "are shards of different scenes"
    [ ! -e "$TMP/m" ] || fail "a failed merge created its output"
    ;;
incomplete_shard)
    shards 2
    mkdir "$TMP/empty"
    run 1 "$PB" merge "$TMP/s0" "$TMP/empty" "$TMP/absent" "$TMP/s1" -o "$TMP/m"
    contains "$TMP/err" "merge: 2 shards are incomplete or unreadable: $TMP/empty, $TMP/absent"
    contains "$TMP/err" "this shard was not baked, or its bake did not finish"
    # a plain bake is not a shard
    run 0 "$PB" bake "$SCENE" -o "$TMP/plain" --quiet
    run 1 "$PB" merge "$TMP/plain" -o "$TMP/m"
    contains "$TMP/err" "$TMP/plain/shard.json"
    [ ! -e "$TMP/m" ] || fail "a failed merge created its output"
    ;;
scene_changed)
    cp -r "$SCENE_DIR" "$TMP/scene"
    run 0 "$PB" bake "$TMP/scene/scene.json" -o "$TMP/s0" --shard 0/2 --quiet
    run 0 "$PB" bake "$TMP/scene/scene.json" -o "$TMP/s1" --shard 1/2 --quiet
    # a painter touched up one view after the shards were baked
    paint=$(ls "$TMP/scene/paint/"*_Cs.png | head -1)
    other=$(ls "$TMP/scene/paint/"*_Cs.png | tail -1)
    cp "$other" "$paint"
    run 1 "$PB" merge "$TMP/s0" "$TMP/s1" -o "$TMP/m"
    contains "$TMP/err" "was baked from other inputs than the scene"
    contains "$TMP/err" "bake the shards again"
    [ ! -e "$TMP/m" ] || fail "a failed merge created its output"
    ;;
*) fail "unknown case $CASE" ;;
esac
