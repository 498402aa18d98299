#!/usr/bin/env bash
# hardening.disk_full_names_output: a bake onto a full file system says "No
# space left on device" and names the user's output (OUT, OUT/plane/Cs.k2.tx),
# never the staging directory (OUT.tmp-...) or a temporary file (.x.pbtmp-...),
# exits 1 and leaves nothing behind.  The file system is a 200 KiB tmpfs filled
# to different levels, so the bake runs out of space at different steps (the
# temporary directory, a file's start, its tiles).  Skipped (77) where a tmpfs
# cannot be mounted (not root, or in a container that forbids it).
#
#   disk_full.sh PAINTBAKE INPUTS_DIR
set -uo pipefail
PB="$1"
INPUTS="$2"
WORK="$(mktemp -d "${TMPDIR:-/tmp}/pb-disk-full.XXXXXX")"
MNT="$WORK/fs"
mkdir "$MNT"
cleanup() {
    mountpoint -q "$MNT" && umount "$MNT"
    rm -rf "$WORK"
}
trap cleanup EXIT
if [ "$(id -u)" != 0 ] || ! mount -t tmpfs -o size=200k tmpfs "$MNT" 2>/dev/null; then
    echo "skipped: cannot mount a tmpfs here"
    exit 77
fi
cp -R "$INPUTS/." "$WORK/in/" 2>/dev/null || { mkdir -p "$WORK/in" && cp -R "$INPUTS/." "$WORK/in/"; }
status=0
for fill in 196 192 188; do
    rm -f "$MNT/fill"
    dd if=/dev/zero of="$MNT/fill" bs=1k count=$fill 2>/dev/null
    err="$( (cd "$WORK/in" && "$PB" bake scene/good.json -o "$MNT/out" --quiet --compression none \
        --data float) 2>&1 >/dev/null)"
    rc=$?
    left="$(cd "$MNT" && ls -A | grep -v '^fill$' | tr '\n' ' ')"
    echo "fill ${fill}k: exit $rc: $err"
    if [ $rc != 1 ]; then echo "FAIL: exit $rc, expected 1"; status=1; fi
    case "$err" in *"No space left on device"*) ;; *) echo "FAIL: no 'No space left on device'"; status=1 ;; esac
    case "$err" in *".tmp-"* | *".pbtmp-"*) echo "FAIL: names a temporary path"; status=1 ;; esac
    case "$err" in "paintbake: $MNT/out: "* | "paintbake: $MNT/out/"*) ;; *) echo "FAIL: does not name OUT"; status=1 ;; esac
    if [ -n "$left" ]; then echo "FAIL: left behind: $left"; status=1; fi
done
exit $status
