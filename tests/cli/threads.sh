# The output does not depend on --threads, including quads large enough to be
# cut into bands of rows (rate > 256) and meshes with holes.
source "$(dirname "$0")/lib.sh"

same() { # same ARGS...: --threads 1, 2 and 3 give byte-identical output
    "$PB" dice "$@" --threads 1 >"$TMP/t1" || fail "dice $* --threads 1"
    for t in 2 3; do
        "$PB" dice "$@" --threads $t >"$TMP/t$t" || fail "dice $* --threads $t"
        cmp -s "$TMP/t1" "$TMP/t$t" || fail "dice $*: --threads $t differs from --threads 1"
    done
}
same "$MESHES/catmark_smoothtris0.obj" --level 3
same "$MESHES/catmark_torus.obj" --rate 7 --vertices
same "$MESHES/catmark_fan.obj" --level 2 --boundary none
printf 'v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\nf 1 2 3 4\nf 2 5 6 3\nt hole 1/0/0 0\n' >"$TMP/two.obj"
same "$TMP/two.obj" --rate 300
expect_eq "rate 300 lines" "$(data_lines "$TMP/t1")" $((300 * 300))
same "$TMP/two.obj" --rate 300 --vertices
expect_eq "rate 300 vertex lines" "$(data_lines "$TMP/t1")" $((301 * 301))
