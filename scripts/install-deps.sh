#!/usr/bin/env bash
# Installs the Debian 12 packages paintbake needs, when missing.
# Usage: scripts/install-deps.sh [build|test]   (test also installs the reference tools)
# As root it runs apt-get; otherwise it prints the exact line to run and fails.
set -eu
# python3-dev and python3-numpy build the Python module (without them CMake turns
# PB_PYTHON off and the rest builds); pytest runs its tests, pip installs it.
build_pkgs="cmake make gcc g++ pkg-config zlib1g-dev libpng-dev libtiff-dev libdeflate-dev libopenexr-dev libcjson-dev python3-dev python3-numpy"
test_pkgs="libosd-dev openimageio-tools libopenimageio-dev libtiff-tools openexr clang libclang-rt-14-dev cppcheck clang-tidy clang-format python3-pytest python3-pip python3-setuptools slurm-wlm munge"
want="$build_pkgs"
[ "${1:-build}" = test ] && want="$want $test_pkgs"
missing=""
for p in $want; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
if [ "$(id -u)" -ne 0 ]; then
  echo "paintbake: missing Debian packages. Run:" >&2
  echo "  sudo apt-get update && sudo apt-get install -y$missing" >&2
  exit 1
fi
echo "paintbake: installing$missing" >&2
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends $missing
