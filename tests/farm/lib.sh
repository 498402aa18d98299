# Shared by the farm tests: run as  bash SCRIPT PAINTBAKE SCENE_DIR CASE ...
# (SCENE_DIR from make_scene.sh).  Reuses the CLI tests' helpers (run, fail,
# contains, expect_eq) and adds the comparisons of whole bakes.
source "$(dirname "${BASH_SOURCE[0]}")/../cli/lib.sh" "$1" ""
SCENE_DIR="$2"
SCENE="$SCENE_DIR/scene.json"
CASE="$3"

# same_bake A B: every file of bake A has the bytes of B's, and nothing more.
same_bake() {
    diff -r "$1" "$2" >"$TMP/diff" 2>&1 || { head -20 "$TMP/diff" >&2; fail "bakes $1 and $2 differ"; }
    local files
    files=$(find "$1" -type f | wc -l)
    [ "$files" -gt 1 ] || fail "$1 has $files files"
}

# json_field FILE KEY: the value of a top-level "KEY": value line of a
# shard.json (one key per line).
json_field() {
    sed -n "s/^\"$2\": \\(.*\\),\$/\\1/p" "$1" | tr -d '"'
}
