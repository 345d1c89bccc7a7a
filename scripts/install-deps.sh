#!/bin/sh
# Install the Debian packages shigusa builds, serves and tests with.
#   scripts/install-deps.sh [--serve] [--if-missing] [--list]
#     (none)        everything: building, serving and the whole test toolchain
#     --serve       only what building and serving need (make run): no test tool
#     --if-missing  do nothing when all of the chosen set are present
#     --list        print the chosen set's Debian packages (and npm ones), install nothing
# Uses sudo when not root.  Only Debian packages (and, for the tests, the npm
# registry) are fetched.
set -eu

serve_only=""
if_missing=""
list=""
for a in "$@"; do
    case "$a" in
    --serve) serve_only=yes ;;
    --if-missing) if_missing=yes ;;
    --list) list=yes ;;
    *)
        echo "install-deps: unknown option '$a' (--serve, --if-missing, --list)" >&2
        exit 2
        ;;
    esac
done

# Building and serving (make run): the compiler and pkg-config; the -dev
# packages of the libraries the programs link (jansson, libmicrohttpd,
# libsystemd, libpq for the PostgreSQL store, liblo for shigusa play's OSC);
# systemd for the units, and procps for their ExecReload=/bin/kill (a
# minbase Debian has no procps); three.js for the viewer at GET /; curl, the
# client the README's first requests use.
SERVE_PKGS="build-essential pkg-config libjansson-dev libmicrohttpd-dev libsystemd-dev
libpq-dev liblo-dev systemd procps libjs-three curl"
# The tests (make check), each there for a reason (README, "Tests"):
#   libopenblas-dev liblapacke-dev  the dense reference solve of MLPG
#   libhtsengine-dev                hts_engine_API, the judge of the .htsvoice export
#   sptk                            SPTK's mlpg, a second reference
#   python3 python3-numpy           the test and report scripts; numpy for Blender's glTF importer
#   man-db mandoc                   render and lint the man pages
#   blender                         imports the GLB, BVH and rest-pose tracks
#   liblo-tools                     oscdump, the OSC receiver of shigusa play --vmc
#   chromium fonts-dejavu-core      the viewer in a real browser (and a font for its text)
#   postgresql postgresql-client    the shared store, started by the tests as an
#                                   unprivileged user (never the system's cluster)
#   nginx-light wrk                 in front of the replicas; the load measurements
#   nodejs npm                      three.js, the glTF-Validator and three-vrm (npm, below)
TEST_PKGS="libopenblas-dev liblapacke-dev libhtsengine-dev sptk python3 python3-numpy
man-db mandoc blender liblo-tools chromium fonts-dejavu-core postgresql postgresql-client
nginx-light wrk"
# test tools from npm, installed under $NPM_PREFIX (tests set NODE_PATH)
NPM_PREFIX=/usr/local/lib/shigusa-test
# (three.js as ES modules and three-vrm's VRM Animation loader: Debian's three.js
# is r111, older than three-vrm's >= 0.137)
# (and the OpenAPI 3.1 validator with ajv, which checks answers against the
# description's schemas: tests/test_openapi.sh)
NPM_PKGS="gltf-validator@2.0.0-dev.3.10 three@0.180.0 @pixiv/three-vrm-animation@3.5.5
@seriousme/openapi-schema-validator@2.11.0 ajv@8.20.0"

if [ -n "$serve_only" ]; then
    PKGS=$SERVE_PKGS
else
    PKGS="$SERVE_PKGS $TEST_PKGS"
fi
if [ -n "$list" ]; then
    # shellcheck disable=SC2086
    printf '%s\n' $PKGS
    [ -n "$serve_only" ] || printf '%s\n' nodejs npm $NPM_PKGS
    exit 0
fi

missing=""
for p in $PKGS; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing="$missing $p"
    fi
done

npm_missing=""
if [ -z "$serve_only" ]; then
    # Node.js: Debian's nodejs and npm, unless a node with npm is there already
    if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
        missing="$missing nodejs npm"
    fi
    for m in gltf-validator three @pixiv/three-vrm-animation @pixiv/three-vrm-core \
        @seriousme/openapi-schema-validator ajv; do
        [ -d "$NPM_PREFIX/node_modules/$m" ] || npm_missing=yes
    done
fi

if [ -n "$if_missing" ] && [ -z "$missing" ] && [ -z "$npm_missing" ]; then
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
        echo "install-deps: warning: npm could not install $NPM_PKGS; tests/test_gltf.sh, tests/test_avatar.sh and tests/test_openapi.sh will skip the glTF-Validator, three-vrm and the OpenAPI validator" >&2
    fi
fi
