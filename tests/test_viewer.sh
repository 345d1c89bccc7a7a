#!/bin/sh
# test_viewer.sh - the viewer (GET /) in a real browser: headless Chromium
# driven over the DevTools protocol by tests/viewer_browser.py (WebGL by
# SwiftShader), against the real daemon with a model trained here.  Also
# the daemon's side: the static files, the 404 of an unknown one, and the
# page that says what to install when three.js is missing (while /readyz
# stays ready).  Screenshots: $B/tests/viewer/ (SHG_VIEWER_SHOT=DIR also
# copies them to DIR/viewer.png and DIR/viewer-phone.png when every check
# passed, as `make viewer-shot` does for the docs).
# Run by scripts/run-tests.sh.
set -u
. tests/daemon_util.shinc
pass=0
fail=0
skip=0
ok() { pass=$((pass + 1)); echo "ok   viewer.$1"; }
bad() { fail=$((fail + 1)); echo "FAIL viewer.$1"; }
THREE=/usr/share/javascript/three
du_start # trains $T/m.shg and serves it on $U

code() { curl -s -o "$T/body" -D "$T/head" -w '%{http_code}' "$@"; }
if [ "$(code "$U/")" = 200 ] && grep -qi '^content-type: text/html' "$T/head" &&
    grep -q 'src="/static/three.min.js"' "$T/body"; then ok page; else bad page; fi
if [ -r "$THREE/three.min.js" ]; then
    for f in three.min.js GLTFLoader.js OrbitControls.js viewer.js viewer.css; do
        c=$(code "$U/static/$f")
        case $f in
        *.js) want=text/javascript ;;
        *) want=text/css ;;
        esac
        if [ "$c" = 200 ] && grep -qi "^content-type: $want" "$T/head" && [ -s "$T/body" ]; then
            ok "static($f)"
        else
            bad "static($f): $c"
        fi
    done
    if cmp -s "$T/body" daemon/www/viewer.css; then ok static_is_the_source; else bad static_is_the_source; fi
    code "$U/static/three.min.js" >/dev/null
    if cmp -s "$T/body" "$THREE/three.min.js"; then ok three_from_libjs_three; else bad three_from_libjs_three; fi
else
    skip=$((skip + 1))
    echo "skip viewer.static: $THREE is missing (scripts/install-deps.sh installs libjs-three)"
fi
for p in "/static/../../etc/passwd" "/static/%2e%2e%2fetc%2fpasswd" "/static/index.html" "/static/nope.js"; do
    c=$(code "$U$p")
    if [ "$c" = 404 ] && ! grep -q root: "$T/body"; then ok "static_404($p)"; else bad "static_404($p): $c"; fi
done
if grep -q 'there are: viewer.js' "$T/body"; then ok static_404_lists_the_files; else bad static_404_lists_the_files; fi

# three.js missing: GET / says what to install; the API is unaffected
du_serve --set viewer_three_dir="$T/no-three"
c=$(code "$U/")
if [ "$c" = 503 ] && grep -q 'apt-get install libjs-three' "$T/body" &&
    grep -q "$T/no-three/three.min.js" "$T/body" && grep -q viewer_three_dir "$T/body"; then
    ok missing_three_page
else
    bad "missing_three_page: $c"
fi
c=$(code "$U/static/GLTFLoader.js")
if [ "$c" = 404 ] && grep -q 'libjs-three' "$T/body"; then ok missing_three_file_404; else bad "missing_three_file_404: $c"; fi
if [ "$(code "$U/readyz")" = 200 ] &&
    [ "$(code -H 'Content-Type: application/json' -d '{"labels":"g 1"}' "$U/v1/synthesize")" = 200 ]; then
    ok missing_three_api_unaffected
else
    bad missing_three_api_unaffected
fi
du_serve

# the browser
OUT=$B/tests/viewer
if command -v "${SHG_CHROMIUM:-chromium}" >/dev/null 2>&1 && [ -r "$THREE/three.min.js" ]; then
    rm -rf "$OUT"
    mkdir -p "$OUT"
    python3 tests/viewer_browser.py "$U" "$OUT" >"$T/browser" 2>&1
    rc=$?
    cat "$T/browser"
    n_ok=$(grep -c '^ok ' "$T/browser")
    n_bad=$(grep -c '^FAIL ' "$T/browser")
    pass=$((pass + n_ok))
    fail=$((fail + n_bad))
    if [ "$rc" != 0 ] && [ "$n_bad" = 0 ]; then bad "browser_driver(exit $rc)"; tail -20 "$OUT/chromium.log"; fi
    if [ "$n_ok" -lt 15 ]; then bad "browser_ran_every_check($n_ok)"; fi
    if [ -n "${SHG_VIEWER_SHOT:-}" ] && [ "$n_bad" = 0 ] && [ -f "$OUT/viewer-1280x800.png" ]; then
        cp "$OUT/viewer-1280x800.png" "$SHG_VIEWER_SHOT/viewer.png"
        cp "$OUT/viewer-390x844.png" "$SHG_VIEWER_SHOT/viewer-phone.png"
    fi
else
    skip=$((skip + 1))
    echo "skip viewer.browser: chromium or three.js missing (scripts/install-deps.sh installs chromium and libjs-three)"
fi
if [ "$skip" -gt 0 ]; then
    echo "$pass passed, $fail failed, $skip skipped"
else
    echo "$pass passed, $fail failed"
fi
[ "$fail" = 0 ]
