# Makes the scene every farm test bakes: `paintbake demo --fast` into DIR
# (a character with creases, extraordinary vertices, a pentagon and
# triangles, 6 painted views of 2 poses; 154 quads in several K groups).
#   bash make_scene.sh PAINTBAKE DIR
set -euo pipefail
rm -rf "$2"
"$1" demo --fast --threads 2 --quiet "$2" >/dev/null
test -f "$2/scene.json"
