# Usage errors: exit 2, a message on stderr prefixed "paintbake dice: ", nothing on stdout.
source "$(dirname "$0")/lib.sh"
M="$MESHES/catmark_cube.obj"

usage() { # usage MESSAGE-FRAGMENT ARGS...
    local want="$1"
    shift
    run 2 "$PB" dice "$@"
    empty "$TMP/out"
    contains "$TMP/err" "paintbake dice: "
    contains "$TMP/err" "$want"
    contains "$TMP/err" "paintbake dice --help"
}

usage "no mesh given"
usage "no mesh given" --rate 2
usage "give --level K or --rate N" "$M"
usage "not both" "$M" --level 2 --rate 4
usage "unknown option '--bogus'" "$M" --rate 2 --bogus
usage "unknown option '-x'" "$M" --rate 2 -x
usage "--rate needs a value" "$M" --rate
usage "--level needs a value" "$M" --level
usage "--threads needs a value" "$M" --rate 2 --threads
usage "'abc' is not a whole number" "$M" --rate abc
usage "'8x' is not a whole number" "$M" --rate 8x
usage "' 8' is not a whole number" "$M" --rate " 8"
usage "'' is not a whole number" "$M" --rate=
usage "'-1' is not a whole number" "$M" --rate -1
usage "'0x10' is not a whole number" "$M" --rate 0x10
usage "'2.0' is not a whole number" "$M" --rate 2.0
usage "'0' is out of range 1..4096" "$M" --rate 0
usage "'4097' is out of range 1..4096" "$M" --rate 4097
usage "out of range 1..4096" "$M" --rate 99999999999999999999999
usage "'13' is out of range 0..12" "$M" --level 13
usage "'0' is out of range 1..1024" "$M" --rate 2 --threads 0
usage "--vertices takes no value" "$M" --rate 2 --vertices=yes
usage "'diagonal' is not one of none|edge-and-corner|edge-only" "$M" --rate 2 --boundary diagonal
usage "is not one of normal|chaikin" "$M" --rate 2 --crease-method=fast
usage "is not one of catmark|smooth" "$M" --rate 2 --triangles loop
usage "--map takes no --level, --rate or --vertices" "$M" --map --rate 2
usage "--map takes no --level, --rate or --vertices" "$M" --map --vertices
usage "one mesh only" "$M" "$M" --rate 2

# The tool itself.
run 2 "$PB"
empty "$TMP/out"
contains "$TMP/err" "usage: paintbake"
run 2 "$PB" frobnicate
empty "$TMP/out"
contains "$TMP/err" "paintbake: unknown command 'frobnicate'"

# Both option spellings are accepted ("--opt value" and "--opt=value").
run 0 "$PB" dice "$M" --rate=2 --threads=1 --boundary=edge-only
run 0 "$PB" dice "$M" --level 1 --threads 1 --boundary edge-only
# "--" ends the options: a mesh whose name starts with "-".
cp "$M" "$TMP/-cube.obj"
(cd "$TMP" && "$PB" dice --rate 1 -- -cube.obj >/dev/null) || fail "dice -- -cube.obj failed"
