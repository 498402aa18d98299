#!/usr/bin/env bash
# Runs the same commands with two paintbake binaries and compares every file
# they write and every line they print, byte for byte. For refactors that
# must not change behaviour: build the old commit in a worktree, then
#   scripts/compare-outputs.sh OLD/paintbake NEW/paintbake [WORKDIR]
# Lines that report wall or CPU time ("... s", "ns_per_mp", ratios) differ
# from run to run and are left out of the comparison of printed text, and
# so is the demo's sheet.png, whose captions print them.
set -euo pipefail
[ $# -ge 2 ] || { echo "usage: $0 OLD_PAINTBAKE NEW_PAINTBAKE [WORKDIR]" >&2; exit 2; }
old=$(realpath "$1")
new=$(realpath "$2")
work=${3:-$(mktemp -d)}
top=$(cd "$(dirname "$0")/.." && pwd)
meshes=("$top"/tests/data/subdiv/*.obj)

run_all() { # BINARY OUTDIR
    local pb=$1 out=$2
    set +e
    rm -rf "$out" && mkdir -p "$out" && cd "$out"
    "$pb" demo --fast demo --threads 2 >demo.txt 2>&1
    local scene=demo/scene.json
    local variants=("--layout atlas" "--layout perquad" "--format exr" "--format exr --layout perquad"
                    "--sample vertices" "--data float" "--data uint8" "--data uint16 --compression none"
                    "--format exr --compression piz" "--max-res 8" "--threads 1")
    local i=0
    for v in "${variants[@]}"; do
        # shellcheck disable=SC2086
        "$pb" bake "$scene" -o "bake$i" $v -q >"bake$i.txt" 2>&1 || echo "exit $?" >>"bake$i.txt"
        i=$((i + 1))
    done
    # A rebake with nothing changed, then one after a paint change.
    "$pb" bake "$scene" -o incr -q >incr0.txt 2>&1
    "$pb" bake "$scene" -o incr --incremental -q >incr1.txt 2>&1
    "$pb" views "$scene" -o views >views.txt 2>&1
    cp demo/paint/arms_front_Cs.png demo/paint/rest_front_Cs.png
    "$pb" bake "$scene" -o incr --incremental -q >incr2.txt 2>&1
    "$pb" sample bake0 --subdiv character --var Cs --level 2 >sample_atlas.txt 2>&1
    "$pb" sample bake1 --subdiv character --var mask --rate 5 >sample_perquad.txt 2>&1
    "$pb" sample bake4 --subdiv character --var Cs --level 1 >sample_vertices.txt 2>&1
    "$pb" eval "$scene" --subdiv character --var Cs --level 2 >eval.txt 2>&1
    "$pb" info bake0 >info_bake.txt 2>&1
    "$pb" render "$scene" --subdiv character --var Cs --baked bake0 --mesh demo/frame.obj \
        --camera -1.9,1.7,3.7,0,0.95,0,0,1,0,30 --width 160 --height 120 -o render_baked.png >render_baked.txt 2>&1
    "$pb" render "$scene" --subdiv character --var Cs --live --mesh demo/frame.obj \
        --camera -1.9,1.7,3.7,0,0.95,0,0,1,0,30 --width 160 --height 120 -o render_live.exr >render_live.txt 2>&1
    local m
    for m in "${meshes[@]}"; do
        local name
        name=$(basename "$m" .obj)
        "$pb" dice "$m" --level 1 >"dice_$name.txt" 2>&1 || true
        "$pb" dice "$m" --rate 3 --vertices >"dice_${name}_v.txt" 2>&1 || true
        "$pb" dice "$m" --map >"map_$name.txt" 2>&1 || true
    done
    # The scene path is printed and stored as given, so both runs use the same
    # relative one; times are filtered below.
}

run_all "$old" "$work/old"; set -e
run_all "$new" "$work/new"; set -e

strip_times() { sed -E 's/[0-9]+(\.[0-9]+)? ?(s|ms|ns|Mmp\/s)\b/T/g; s/(_s|_ns_per_mp|ratio[a-z_]*)=[0-9.e+-]+/\1=T/g; s/[0-9.]+x\b/Nx/g'; }
status=0
cd "$work"
while IFS= read -r f; do
    case "$f" in
    ./demo/sheet.png) ;; # its captions print the measured times
    *.txt)
        if ! cmp -s <(strip_times <"old/$f") <(strip_times <"new/$f"); then
            echo "differs (text): $f"; status=1
        fi ;;
    *)
        if ! cmp -s "old/$f" "new/$f"; then echo "differs: $f"; status=1; fi ;;
    esac
done < <(cd old && find . -type f | sort)
if ! diff -q <(cd old && find . | sort) <(cd new && find . | sort) >/dev/null; then
    echo "the two runs wrote different sets of files:"
    diff <(cd old && find . | sort) <(cd new && find . | sort) || true
    status=1
fi
count=$(cd old && find . -type f | wc -l)
[ $status -eq 0 ] && echo "compare-outputs: $count files identical (texts compared without times) in $work"
exit $status
