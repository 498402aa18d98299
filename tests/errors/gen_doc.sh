#!/usr/bin/env bash
# Writes docs/errors.md from tests/errors/catalogue.txt (to stdout), or with
# --check FILE, fails (showing the difference) unless FILE is up to date.
#   bash tests/errors/gen_doc.sh > docs/errors.md
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
CATALOGUE="$HERE/catalogue.txt"

generate() {
    local count
    count="$(grep -c '^\[' "$CATALOGUE")"
    cat <<HEAD
# Bad-input catalogue

<!-- Generated from tests/errors/catalogue.txt by tests/errors/gen_doc.sh:
     edit the catalogue, then run  bash tests/errors/gen_doc.sh > docs/errors.md  -->

What \`paintbake\` says, and how it exits, for each of $count malformed inputs
and command lines. Every entry is a test (\`ctest -R '^errors\\.'\`, see
docs/testing.md): it runs the command in a scratch copy of
[tests/errors/inputs/](../tests/errors/inputs/) and checks the exact
message on stderr, the exit status, that stdout is empty, and that no file
was created, changed or removed (an existing output file \`out.txt\` and
output directory \`out/\` are in place for every command and must survive
untouched).

Exit status: **1** bad input (a file that cannot be read, is malformed or
too large; an unknown name), **2** bad usage (the command line itself).
Messages have the form \`paintbake: FILE[:LINE]: [JSON.PATH: ]message\`;
an error inside a file that another file names keeps both places
(\`paintbake: scene.json: subdivs[0].mesh: mesh.obj:3: ...\`). Usage errors
read \`paintbake CMD: message\` and then \`Try 'paintbake CMD --help'.\`.
Inputs marked *generated* are made by
[make_inputs.c](../tests/errors/make_inputs.c) (hostile headers), or by the
entry's setup line (sparse files that use no disk). The out-of-memory
entries make every allocation over a size fail, so the same allocation
fails on every build; each must say out of memory, never that a file is
damaged.

Baked texture files get a section when a command reads them (the sampler);
until then their reader is covered by the \`fuzz_texture\` fuzzer and its
corpus (docs/testing.md). Manifests are covered through \`paintbake bake\`
as far as the command exposes them. Add entries to the catalogue; this
document follows.
HEAD
    awk '
        function flush() {
            if (id == "") return
            printf "\n### `%s`: %s\n\n", id, about
            if (setup != "") printf "Setup: `%s`\n\n", setup
            if (skip) printf "(Skipped when the tests run as root.)\n\n"
            if (over != "") printf "Out of memory: every allocation of more than %s bytes fails ([fail_alloc.c](../tests/sampler/fail_alloc.c), preloaded; not in sanitized builds).\n\n", over
            printf "```\n$ %s\n", run
            printf "%s", err
            if (head) printf "...\n"
            printf "[exit %s]\n```\n", code
            id = ""; about = ""; setup = ""; run = ""; err = ""; code = ""; head = 0; skip = 0; over = ""
        }
        /^#/ { next }
        /^== / { flush(); sub(/^== [a-z]+: /, ""); printf "\n## %s\n", $0; next }
        /^\[/ { flush(); id = substr($0, 2, length($0) - 2); next }
        /^about: / { sub(/^about: /, ""); about = $0; next }
        /^setup: / { sub(/^setup: /, ""); setup = (setup == "" ? $0 : setup "; " $0); next }
        /^skip-if-root: yes/ { skip = 1; next }
        /^fail-alloc-over: / { sub(/^fail-alloc-over: /, ""); over = $0; next }
        /^run: / { sub(/^run: /, ""); run = $0; next }
        /^exit: / { sub(/^exit: /, ""); code = $0; next }
        /^stderr:/ { sub(/^stderr: ?/, ""); err = err $0 "\n"; next }
        /^stderr-head:/ { sub(/^stderr-head: ?/, ""); err = err $0 "\n"; head = 1; next }
        END { flush() }' "$CATALOGUE"
}

if [ "${1:-}" = --check ]; then
    [ -n "${2:-}" ] || { echo "usage: gen_doc.sh --check FILE" >&2; exit 2; }
    if ! diff -u "$2" <(generate) >&2; then
        echo "FAIL: $2 is out of date: run  bash tests/errors/gen_doc.sh > $2" >&2
        exit 1
    fi
    echo "ok: $2 matches the catalogue"
else
    generate
fi
