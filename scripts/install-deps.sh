#!/bin/sh
# Install the Debian packages shigusa builds, tests and runs with.
#   scripts/install-deps.sh              install (apt-get update first)
#   scripts/install-deps.sh --if-missing do nothing when all are present
# Uses sudo when not root.  Only Debian packages are fetched.
set -eu

# build: compiler and -dev packages; run: systemd, and procps for the unit's
# ExecReload=/bin/kill (a minbase Debian has no procps); tests: the
# references (LAPACKE, hts_engine_API, SPTK), curl, python3, and man-db and
# mandoc to render and lint the man pages.
PKGS="build-essential pkg-config libjansson-dev libmicrohttpd-dev libsystemd-dev
libopenblas-dev liblapacke-dev libhtsengine-dev sptk curl python3 systemd procps
man-db mandoc"

missing=""
for p in $PKGS; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing="$missing $p"
    fi
done

if [ "${1:-}" = "--if-missing" ] && [ -z "$missing" ]; then
    exit 0
fi
if [ -z "$missing" ]; then
    echo "install-deps: all packages present"
    exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then
        SUDO=sudo
    else
        echo "install-deps: need root or sudo to install:$missing" >&2
        exit 1
    fi
fi
echo "install-deps: installing$missing"
$SUDO apt-get update -qq
# shellcheck disable=SC2086
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing
