#!/bin/sh
# Install the Debian packages shigusa builds, tests and runs with.
#   scripts/install-deps.sh              install (apt-get update first)
#   scripts/install-deps.sh --if-missing do nothing when all are present
# Uses sudo when not root.  Only Debian packages are fetched.
set -eu

# build: compiler and -dev packages (liblo for shigusa play's OSC); run: systemd, and procps for the unit's
# ExecReload=/bin/kill (a minbase Debian has no procps); tests: the
# references (LAPACKE, hts_engine_API, SPTK), curl, python3, man-db and
# mandoc to render and lint the man pages, Blender (with numpy, which its
# glTF importer needs) to import the GLB and BVH output, liblo's oscdump to
# receive shigusa play's VMC bundles, three.js to play it
# (and for the viewer at GET /), Node.js for both three.js and the Khronos
# glTF-Validator (npm, below), and Chromium (with a font for its text) to run
# the viewer in a real browser; libpq for the PostgreSQL store, and for its
# tests PostgreSQL itself (started by the tests as an unprivileged user, never
# the system's cluster), nginx in front of the replicas and wrk for the
# load measurements.
PKGS="build-essential pkg-config libjansson-dev libmicrohttpd-dev libsystemd-dev
libopenblas-dev liblapacke-dev liblo-dev liblo-tools libhtsengine-dev sptk curl python3 systemd procps
man-db mandoc blender python3-numpy libjs-three chromium fonts-dejavu-core
libpq-dev postgresql postgresql-client nginx-light wrk"
# test tools from npm, installed under $NPM_PREFIX (tests set NODE_PATH)
NPM_PREFIX=/usr/local/lib/shigusa-test
# (three.js as ES modules and three-vrm's VRM Animation loader: Debian's three.js
# is r111, older than three-vrm's >= 0.137)
NPM_PKGS="gltf-validator@2.0.0-dev.3.10 three@0.180.0 @pixiv/three-vrm-animation@3.5.5"

missing=""
for p in $PKGS; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing="$missing $p"
    fi
done

# Node.js: Debian's nodejs and npm, unless a node with npm is there already
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
    missing="$missing nodejs npm"
fi
npm_missing=""
for m in gltf-validator three @pixiv/three-vrm-animation @pixiv/three-vrm-core; do
    [ -d "$NPM_PREFIX/node_modules/$m" ] || npm_missing=yes
done

if [ "${1:-}" = "--if-missing" ] && [ -z "$missing" ] && [ -z "$npm_missing" ]; then
    exit 0
fi
if [ -z "$missing" ] && [ -z "$npm_missing" ]; then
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
if [ -n "$missing" ]; then
    echo "install-deps: installing$missing"
    # the tests start their own PostgreSQL and nginx (as an unprivileged user,
    # on a unix socket and a free loopback port): the packages' own services
    # (a cluster on 5432, a site on port 80) are not started by this install
    # (systemctl start postgresql nginx starts them).  policy-rc.d is the
    # Debian way to say so; it is removed afterwards.
    if [ ! -e /usr/sbin/policy-rc.d ]; then
        printf '#!/bin/sh\n# shigusa install-deps.sh: no service starts during this install\nexit 101\n' |
            $SUDO tee /usr/sbin/policy-rc.d >/dev/null
        $SUDO chmod 0755 /usr/sbin/policy-rc.d
        trap '$SUDO rm -f /usr/sbin/policy-rc.d' EXIT
    fi
    $SUDO apt-get update -qq
    # shellcheck disable=SC2086
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing
fi
if [ -n "$npm_missing" ]; then
    echo "install-deps: installing $NPM_PKGS under $NPM_PREFIX (npm)"
    $SUDO mkdir -p "$NPM_PREFIX"
    # the system's CA store too (a TLS-inspecting proxy's CA lives there, not in node's list);
    # a registry that cannot be reached is not fatal: the tests that need the package say
    # "skip" and why
    # shellcheck disable=SC2086
    if ! $SUDO env NODE_EXTRA_CA_CERTS=/etc/ssl/certs/ca-certificates.crt \
        npm install --prefix "$NPM_PREFIX" --no-audit --no-fund --loglevel=error $NPM_PKGS; then
        echo "install-deps: warning: npm could not install $NPM_PKGS; tests/test_gltf.sh and tests/test_avatar.sh will skip the glTF-Validator and three-vrm" >&2
    fi
fi
