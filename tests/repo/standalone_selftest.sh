#!/usr/bin/env bash
# standalone.sh itself: in a scratch git repository, each kind of path it
# must reject is reported, line by line, and the paths it must accept
# (temporary-directory templates, system folders, relative paths) are not.
#   tests/repo/standalone_selftest.sh
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
command -v git >/dev/null 2>&1 || { echo "SKIP: git is not installed"; exit 77; }
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
cd "$dir"
git init -q .
# Built from pieces so that this file does not name the paths itself.
t=tmp w=work h=home r=root s=shared i=issue y=STYLE
mkdir -p .ci docs
{
    echo "bad 1: ../$s/data/meshes/cube.obj"
    echo "bad 2: /$w/$s/docs/memo.txt"
    echo "bad 3: cat /$h/someone/scene.json"
    echo "bad 4: (/$r/bake)"
    echo "bad 5: bench --scene-dir /$t/pb-sphere/bake"
    echo "bad 6: -o /$t/pq --layout perquad"
    echo "bad 7: as $i 12 asks, the level is clamped"
    echo "bad 8: see $y.md for the rule"
    echo "good: char dir[] = \"/$t/pb_bench_XXXXXX\";"
    echo "good: strstr(out, \"/$t/paintbake-bench-\")"
    echo "good: \"(resolved to '/$t/pb_scene_test_\");"
    echo "good: built in /$t) and /usr/include/tiff.h, tests/data/meshes, src/$w/x.c"
} >docs/notes.md
echo "cd /$w/checkout && make test" >.ci/run
git add -A
out=$(bash "$here/standalone.sh" "$dir" 2>&1) && { echo "FAIL: standalone.sh accepted bad paths:"; echo "$out"; exit 1; }
got=$(printf '%s\n' "$out" | grep -o '^docs/notes.md:[0-9]*' | sort -u | tr '\n' ' ')
want="docs/notes.md:1 docs/notes.md:2 docs/notes.md:3 docs/notes.md:4 docs/notes.md:5 docs/notes.md:6 docs/notes.md:7 docs/notes.md:8 "
if [ "$got" != "$want" ]; then
    echo "FAIL: standalone.sh reported lines '$got', want '$want'"
    echo "$out"
    exit 1
fi
if printf '%s\n' "$out" | grep -q '^\.ci/run'; then
    echo "FAIL: .ci/run was checked"
    exit 1
fi
# Clean once the bad lines are gone.
grep '^good' docs/notes.md >docs/clean.md && git rm -q --cached docs/notes.md && rm docs/notes.md
git add -A
bash "$here/standalone.sh" "$dir" >/dev/null || { echo "FAIL: a clean tree was rejected"; exit 1; }
# Not a git checkout: skipped with ctest's skip code.
rm -rf .git
set +e
bash "$here/standalone.sh" "$dir" >"$dir/skip.out" 2>&1
rc=$?
set -e
[ "$rc" -eq 77 ] || { echo "FAIL: outside a checkout: exit $rc, want 77"; cat "$dir/skip.out"; exit 1; }
grep -q '^SKIP: ' "$dir/skip.out" || { echo "FAIL: no SKIP message"; exit 1; }
echo "ok: 8 bad lines reported, templates and system paths accepted, .ci/run skipped, tarball skipped"
