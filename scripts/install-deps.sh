#!/usr/bin/env bash
# Installs the Debian 12 packages the build and tests use, when they are missing.
# As root it runs apt-get; otherwise it prints the exact command to run.
set -u
PKGS="build-essential clang libclang-rt-14-dev pkg-config python3 libembree-dev libstb-dev libopenblas-dev liblapacke-dev gnuplot-nox valgrind"
# each backend names its own packages: DEBIAN_PACKAGES_<name> := ... in backends/<name>/backend.mk
for mk in "$(dirname "$0")"/../backends/*/backend.mk; do
    PKGS="$PKGS $(sed -n 's/^DEBIAN_PACKAGES_[A-Za-z0-9_]* *:*= *//p' "$mk")"
done
missing=""
for p in $PKGS; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
echo "rad: installing missing Debian packages:$missing"
if [ "$(id -u)" = 0 ]; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq || true
    apt-get install -y -qq --no-install-recommends $missing || {
        echo "rad: apt-get failed; the build continues with what is present (optional parts off)"; exit 0; }
elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
    sudo apt-get update -qq || true
    sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $missing || true
else
    echo "rad: not root; to install them run:"
    echo "    sudo apt-get install -y$missing"
    echo "rad: continuing; optional parts whose packages are missing are built without them"
fi
exit 0
