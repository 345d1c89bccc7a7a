#!/bin/sh
# api_curl.sh - stands in for curl while tests/test_openapi.sh runs the
# documented examples (it is linked as "curl" in a directory put first on
# PATH): runs the real curl with the example's own arguments and records
# the call for tests/openapi_check.mjs under $API_CALLS/N.*: meta (method,
# URL, status), hdr (the response headers), body, req (the JSON body sent,
# when there is one) and src (where the example is written).  The body is
# still written where the example wants it (stdout, or its -o file), so
# pipes such as "| head -c 300" work as documented.  -i is dropped (the
# headers are recorded apart).
set -u
n=$(($(cat "$API_CALLS/count" 2>/dev/null || echo 0) + 1))
echo "$n" >"$API_CALLS/count"
out=
prev=
data=
set -- "$@" --end--
while [ "$1" != --end-- ]; do
    a=$1
    shift
    case "$prev" in
    -o | --output) out=$a ;;
    -d | --data | --data-binary | --data-raw) data=$a ;;
    esac
    prev=$a
    [ "$a" = -i ] || [ "$a" = --include ] || set -- "$@" "$a"
done
shift
case "$data" in
@*) cp "${data#@}" "$API_CALLS/$n.req" 2>/dev/null ;;
?*) printf '%s' "$data" >"$API_CALLS/$n.req" ;;
esac
printf '%s\n' "${API_SOURCE:-?}" >"$API_CALLS/$n.src"
body=$API_CALLS/$n.body
if [ -n "$out" ]; then
    "$API_REAL_CURL" "$@" -D "$API_CALLS/$n.hdr" -w '%{method} %{url_effective} %{http_code}\n' \
        >"$API_CALLS/$n.meta"
    rc=$?
    cp "$out" "$body" 2>/dev/null || : >"$body"
else
    "$API_REAL_CURL" "$@" -D "$API_CALLS/$n.hdr" -o "$body" \
        -w '%{method} %{url_effective} %{http_code}\n' >"$API_CALLS/$n.meta"
    rc=$?
    cat "$body"
fi
exit "$rc"
