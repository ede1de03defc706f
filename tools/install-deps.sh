#!/bin/sh
# Installs the Debian packages tubepath builds and runs with. Called by the
# Makefile when a dependency is missing; safe to run again (apt skips what is
# already there). Needs root (or sudo) and Debian's package archive.
set -eu
PKGS="build-essential pkg-config libsuitesparse-dev libmumps-seq-dev libarpack2-dev liblapacke-dev
libopenblas-dev libfftw3-dev libinih-dev libcjson-dev libcmocka-dev python3-matplotlib
clang libclang-rt-14-dev"
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
# shellcheck disable=SC2086
$SUDO apt-get install -y -qq --no-install-recommends $PKGS
