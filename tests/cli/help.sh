# --help on the tool and on each subcommand: exit 0, on stdout, every option named.
source "$(dirname "$0")/lib.sh"

run 0 "$PB" --help
empty "$TMP/err"
for word in dice demo --help --version; do contains "$TMP/out" "$word"; done

run 0 "$PB" -h
contains "$TMP/out" "usage: paintbake"

run 0 "$PB" --version
contains "$TMP/out" "paintbake "

run 0 "$PB" dice --help
empty "$TMP/err"
for opt in --level --rate --vertices --map --boundary none edge-and-corner edge-only \
           --crease-method normal chaikin --triangles catmark smooth --threads --output -o \
           --help "ptexface u v Px Py Pz dPdu_x dPdu_y dPdu_z dPdv_x dPdv_y dPdv_z" \
           "ptexface face quad" "# hole ptexface"; do
    contains "$TMP/out" "$opt"
done

# --help wins over everything else on the line, even a mesh that does not exist.
run 0 "$PB" dice /nonexistent.obj --rate 2 --help
contains "$TMP/out" "usage: paintbake dice"

run 0 "$PB" demo --help
for opt in --fast --views --size --max-res --threads --help DIR; do contains "$TMP/out" "$opt"; done

run 0 "$PB" status --help
for opt in BAKE SCENE --threads "up to date" "stale:" "re-shade" "Exit status: 0" " 3 "; do
    contains "$TMP/out" "$opt"
done
run 0 "$PB" bake --help
contains "$TMP/out" "--watch"
run 0 "$PB" sample --help
contains "$TMP/out" "--scene"
run 0 "$PB" --help
contains "$TMP/out" "status"
