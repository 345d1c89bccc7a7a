#!/bin/sh
# bench-http.sh - shigusad against nginx serving the same response bytes as
# a static file, with the same wrk settings, on loopback; then RSS after
# start and after 100 000 requests.  Prints Markdown; `make bench` runs it.
#   scripts/bench-http.sh [BUILD]        (needs wrk and nginx: Debian packages)
set -eu
B=${1:-build}
DUR=${BENCH_SECONDS:-8}
CONN=${BENCH_CONNECTIONS:-32}
command -v wrk >/dev/null && command -v nginx >/dev/null || {
    echo "bench-http: needs wrk and nginx (apt-get install wrk nginx-light); skipped"
    exit 0
}
T=$(mktemp -d)
pids=""
cleanup() {
    for p in $pids; do kill "$p" 2>/dev/null || true; done
    rm -rf "$T"
}
trap cleanup EXIT
port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
waitup() { for _ in $(seq 100); do curl -sf "http://127.0.0.1:$1/$2" >/dev/null 2>&1 && return 0; sleep 0.1; done; return 1; }

make -s --no-print-directory BUILD="$B" all model >/dev/null
MODEL="$B/default.shg"
P1=$(port)
"$B/shigusad" -m "$MODEL" -p "$P1" --set log_requests=false >"$T/d1.log" 2>&1 &
D1=$!
pids="$pids $D1"
P2=$(port)
"$B/shigusad" -m "$MODEL" -p "$P2" --set log_requests=false --set cache_entries=0 >"$T/d2.log" 2>&1 &
D2=$!
pids="$pids $D2"
waitup "$P1" healthz && waitup "$P2" healthz

BODY_JSON='{"labels":"g 1 c 3 4 p"}'
BODY_F32='{"labels":"g 1 c 3 4 p","format":"f32"}'
curl -sf -H 'Content-Type: application/json' -d "$BODY_JSON" "http://127.0.0.1:$P1/v1/synthesize" >"$T/resp.json"
curl -sf -H 'Content-Type: application/json' -d "$BODY_F32" "http://127.0.0.1:$P1/v1/synthesize" >"$T/resp.f32"

# nginx: the same bytes as static files at the same path and query.  The
# comparison uses GET for both: nginx's static module cannot answer a POST
# and keep the connection alive (its 405 -> 200 redirect drops keep-alive).
P3=$(port)
mkdir -p "$T/www/json/v1" "$T/www/f32/v1" "$T/ngx"
cp "$T/resp.json" "$T/www/json/v1/synthesize"
cp "$T/resp.f32" "$T/www/f32/v1/synthesize"
chmod -R a+rX "$T" # nginx workers run as an unprivileged user
cat >"$T/nginx.conf" <<NGX
worker_processes 2;
pid $T/ngx/nginx.pid;
error_log $T/ngx/error.log;
events { worker_connections 1024; }
http {
    access_log off;
    client_body_temp_path $T/ngx; proxy_temp_path $T/ngx; fastcgi_temp_path $T/ngx;
    uwsgi_temp_path $T/ngx; scgi_temp_path $T/ngx;
    server {
        listen 127.0.0.1:$P3;
        location /json/ { root $T/www; default_type application/json; }
        location /f32/ { root $T/www; default_type application/octet-stream; }
        location = /healthz { return 200 ok; }
    }
}
NGX
nginx -c "$T/nginx.conf" -g 'daemon off;' &
NG=$!
pids="$pids $NG"
waitup "$P3" healthz

lua() { # body -> script path
    f="$T/post-$(echo "$1" | md5sum | cut -c1-8).lua"
    printf 'wrk.method = "POST"\nwrk.body = [[%s]]\nwrk.headers["Content-Type"] = "application/json"\n' "$1" >"$f"
    echo "$f"
}
run() { # name url [body]: POST with the body, else GET
    if [ -n "${3:-}" ]; then
        out=$(wrk -t2 -c"$CONN" -d"${DUR}s" --latency -s "$(lua "$3")" "$2" 2>&1)
    else
        out=$(wrk -t2 -c"$CONN" -d"${DUR}s" --latency "$2" 2>&1)
    fi
    rps=$(echo "$out" | sed -n 's/^Requests\/sec: *\([0-9.]*\)/\1/p')
    p50=$(echo "$out" | sed -n 's/^ *50% *\([0-9.a-z]*\)/\1/p')
    p99=$(echo "$out" | sed -n 's/^ *99% *\([0-9.a-z]*\)/\1/p')
    non2xx=$(echo "$out" | sed -n 's/.*Non-2xx or 3xx responses: *\([0-9]*\)/\1/p')
    echo "$1|$rps|$p50|$p99|${non2xx:-0}"
}
echo "wrk -t2 -c$CONN -d${DUR}s --latency; the paper's request (g 1 c 3 4 p, 378 frames x 45);"
echo "nginx and shigusad on GET /v1/synthesize?labels=g+1+c+3+4+p[&format=f32], shigusad also on POST"
echo "with the JSON body {\"labels\":\"g 1 c 3 4 p\"[,\"format\":\"f32\"]};"
echo "servers and wrk share this machine's 2 cores."
echo
echo "| server | method | format | bytes | req/s | p50 | p99 | non-2xx | vs nginx |"
echo "|---|---|---|---:|---:|---:|---:|---:|---:|"
for fmt in json f32; do
    body=$BODY_JSON
    [ "$fmt" = f32 ] && body=$BODY_F32
    q="labels=g+1+c+3+4+p"
    [ "$fmt" = f32 ] && q="$q&format=f32"
    size=$(stat -c %s "$T/resp.$fmt")
    n=$(run nginx "http://127.0.0.1:$P3/$fmt/v1/synthesize?$q")
    nr=$(echo "$n" | cut -d'|' -f2)
    for line in "$n" \
        "$(run cached "http://127.0.0.1:$P1/v1/synthesize?$q")" \
        "$(run uncached "http://127.0.0.1:$P2/v1/synthesize?$q")" \
        "$(run cachedpost "http://127.0.0.1:$P1/v1/synthesize" "$body")" \
        "$(run uncachedpost "http://127.0.0.1:$P2/v1/synthesize" "$body")"; do
        name=$(echo "$line" | cut -d'|' -f1)
        rps=$(echo "$line" | cut -d'|' -f2)
        ratio=$(awk -v a="$rps" -v b="$nr" 'BEGIN { printf "%.2f", a / b }')
        case $name in
        nginx) label="nginx (static file, same bytes)"; m=GET ;;
        cached) label="shigusad, response cache on (default)"; m=GET ;;
        uncached) label="shigusad, cache off (synthesis every time)"; m=GET ;;
        cachedpost) label="shigusad, response cache on (default)"; m=POST ;;
        uncachedpost) label="shigusad, cache off (synthesis every time)"; m=POST ;;
        esac
        echo "| $label | $m | $fmt | $size | $rps | $(echo "$line" | cut -d'|' -f3) | $(echo "$line" | cut -d'|' -f4) | $(echo "$line" | cut -d'|' -f5) | $ratio |"
    done
done
echo
# RSS: after start, after 100 000 requests (uncached, so every one synthesises)
rss() { awk '/^VmRSS:/ { print $2 }' "/proc/$1/status"; }
P4=$(port)
"$B/shigusad" -m "$MODEL" -p "$P4" --set log_requests=false --set cache_entries=0 >"$T/d4.log" 2>&1 &
D4=$!
pids="$pids $D4"
waitup "$P4" healthz
r0=$(rss "$D4")
total=0
rounds=""
while [ "$total" -lt 100000 ]; do
    out=$(wrk -t2 -c16 -d4s -s "$(lua "$BODY_JSON")" "http://127.0.0.1:$P4/v1/synthesize" 2>&1)
    n=$(echo "$out" | sed -n 's/^ *\([0-9]*\) requests in.*/\1/p')
    total=$((total + n))
    rounds="$rounds $(rss "$D4")"
done
r1=$(rss "$D4")
echo "RSS of shigusad (cache off): $r0 kB after start, $r1 kB after $total requests (after each 4 s round:$rounds kB)."
