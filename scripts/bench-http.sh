#!/bin/sh
# bench-http.sh - shigusad against nginx serving the same response bytes as
# a static file, with the same wrk settings, on loopback; latency at half of
# the peak rate (a constant offered rate, wrk2-style: wrk with a Lua
# schedule) for the paper request and a 1000-label request; streamed and
# whole answers' first byte and total for 60, 300 and 1000 labels; then RSS after
# start, after 10^5 and after 10^6 uncached requests (BENCH_RSS_REQUESTS).
# Prints Markdown; `make bench` runs it.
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
        [ "$name" = uncachedpost ] && echo "$ratio" >"$T/ratio.$fmt"
    done
done
echo

# latency at half of the peak, wrk2-style: each wrk thread sends at a
# constant rate (its requests take the slots of a fixed schedule, as many
# connections as are free), so the server sees the offered rate whatever
# its answers' timing.  (A fixed delay after each answer, the first
# version of this bench, let the connections fall into step and arrive in
# bursts of 16.)  wrk's Lua has no clock, so LuaJIT's ffi reads
# CLOCK_MONOTONIC; delay() is in whole milliseconds.
paced() { # body rate connections -> script
    f="$T/paced-$(echo "$1$2$3" | md5sum | cut -c1-8).lua"
    cat >"$f" <<LUA
wrk.method = "POST"
wrk.body = [[$1]]
wrk.headers["Content-Type"] = "application/json"
local ffi = require("ffi")
ffi.cdef[[
typedef struct { long tv_sec; long tv_nsec; } shg_timespec;
int clock_gettime(int clk, shg_timespec *ts);
]]
local ts = ffi.new("shg_timespec")
local interval = $(awk -v r="$2" 'BEGIN { printf "%.6f", 2 * 1000 / r }') -- ms per request per thread (-t2)
local next_t = nil
function delay()
    ffi.C.clock_gettime(1, ts)
    local now = tonumber(ts.tv_sec) * 1000 + tonumber(ts.tv_nsec) / 1e6
    next_t = (next_t or now) + interval
    local d = next_t - now
    return d > 0 and math.floor(d + 0.5) or 0
end
LUA
    echo "$f"
}
BODY_1000="{\"labels\":\"$(i=0; while [ $i -lt 166 ]; do printf 'g 1 c 3 4 p '; i=$((i + 1)); done)g 1 c 3\"}"
echo "Latency at half of the peak rate (cache off, POST, a constant offered rate: each of"
echo "wrk's 2 threads sends on a fixed schedule; the paper request on 16 connections for"
echo "${DUR} s, the 1000-label one on 2 for $((3 * DUR)) s):"
echo
echo "| request | peak req/s | offered req/s | achieved req/s | p50 | p90 | p99 |"
echo "|---|---:|---:|---:|---:|---:|---:|"
for which in paper 1000; do
    body=$BODY_JSON conns=16 secs=$DUR
    [ "$which" = 1000 ] && body=$BODY_1000 conns=2 secs=$((3 * DUR))
    peak=$(wrk -t2 -c16 -d"${DUR}s" -s "$(lua "$body")" "http://127.0.0.1:$P2/v1/synthesize" 2>&1 |
        sed -n 's/^Requests\/sec: *\([0-9.]*\)/\1/p')
    half=$(awk -v p="$peak" 'BEGIN { printf "%.2f", p / 2 }')
    out=$(wrk -t2 -c"$conns" -d"${secs}s" --latency -s "$(paced "$body" "$half" "$conns")" \
        "http://127.0.0.1:$P2/v1/synthesize" 2>&1)
    got=$(echo "$out" | sed -n 's/^Requests\/sec: *\([0-9.]*\)/\1/p')
    p50=$(echo "$out" | sed -n 's/^ *50% *\([0-9.a-z]*\)/\1/p')
    p90=$(echo "$out" | sed -n 's/^ *90% *\([0-9.a-z]*\)/\1/p')
    p99=$(echo "$out" | sed -n 's/^ *99% *\([0-9.a-z]*\)/\1/p')
    label="paper (g 1 c 3 4 p, 378 frames)"
    [ "$which" = 1000 ] && label="1000 labels (about 63 000 frames)"
    echo "| $label | $peak | $half | $got | $p50 | $p90 | $p99 |"
    [ "$which" = paper ] && echo "$p99" >"$T/p99"
done
echo
# streamed and not (#33): the first byte and the whole answer over HTTP for
# 60, 300 and 1000 random labels, on the uncached daemon
echo "Streamed (ndjson) and whole (json) answers, POST, one request at a time, uncached:"
echo
echo "| labels | json: first byte | json: all | ndjson: first byte | ndjson: all | first byte, streamed / whole |"
echo "|---:|---:|---:|---:|---:|---:|"
for n in 60 300 1000; do
    lab=$(python3 -c "import random; r = random.Random($n); print(' '.join(r.choice('g c p 1 3 4 point ok rest v'.split()) for _ in range($n)))")
    w=$(curl -s -o /dev/null -w '%{time_starttransfer} %{time_total}' -H 'Content-Type: application/json' \
        -d "{\"labels\":\"$lab\",\"format\":\"json\"}" "http://127.0.0.1:$P2/v1/synthesize")
    st=$(curl -s -o /dev/null -w '%{time_starttransfer} %{time_total}' -H 'Content-Type: application/json' \
        -d "{\"labels\":\"$lab\",\"format\":\"ndjson\"}" "http://127.0.0.1:$P2/v1/synthesize")
    echo "$n $w $st" | awk '{ printf "| %d | %.1f ms | %.1f ms | %.1f ms | %.1f ms | %.4f |\n", $1, $2 * 1e3, $3 * 1e3, $4 * 1e3, $5 * 1e3, $4 / $3 }'
done
echo

# RSS: after start, after 10^5 and after 10^6 requests (uncached, so every
# one synthesises); BENCH_RSS_REQUESTS=N: after N/10 and N
RSS_N=${BENCH_RSS_REQUESTS:-1000000}
RSS_N1=$((RSS_N / 10))
CHUNK=$((RSS_N >= 1000000 ? 10 : 2)) # s of wrk between samples: two apart below 10^6
rss() { awk '/^VmRSS:/ { print $2 }' "/proc/$1/status"; }
P4=$(port)
"$B/shigusad" -m "$MODEL" -p "$P4" --set log_requests=false --set cache_entries=0 >"$T/d4.log" 2>&1 &
D4=$!
pids="$pids $D4"
waitup "$P4" healthz
r0=$(rss "$D4")
total=0
r5=
n5=
while [ "$total" -lt "$RSS_N" ]; do
    out=$(wrk -t2 -c16 -d"${CHUNK}s" -s "$(lua "$BODY_JSON")" "http://127.0.0.1:$P4/v1/synthesize" 2>&1)
    n=$(echo "$out" | sed -n 's/^ *\([0-9]*\) requests in.*/\1/p')
    total=$((total + n))
    if [ -z "$r5" ] && [ "$total" -ge "$RSS_N1" ]; then
        r5=$(rss "$D4")
        n5=$total
    fi
done
r1=$(rss "$D4")
echo "RSS of shigusad (cache off): $r0 kB after start, $r5 kB after $n5 requests, $r1 kB after $total requests."
echo

# the targets of #17, from this run
json=$(cat "$T/ratio.json" 2>/dev/null || echo 0)
f32=$(cat "$T/ratio.f32" 2>/dev/null || echo 0)
p99=$(cat "$T/p99" 2>/dev/null || echo "?")
p99ms=$(echo "$p99" | awk '/us$/ { sub(/us$/, ""); print $0 / 1000; next } /ms$/ { sub(/ms$/, ""); print $0 + 0; next } /s$/ { sub(/s$/, ""); print $0 * 1000; next } { print 1e9 }')
met() { awk -v a="$1" -v b="$2" "BEGIN { print (a $3 b) ? \"yes\" : \"no\" }"; }
echo "| target (#17) | this run | met |"
echo "|---|---:|---|"
echo "| uncached JSON POST vs nginx >= 0.6x | ${json}x | $(met "$json" 0.6 '>=') |"
echo "| uncached f32 POST vs nginx >= 0.9x | ${f32}x | $(met "$f32" 0.9 '>=') |"
echo "| p99 at half load, paper request <= 2 ms | $p99 | $(met "$p99ms" 2 '<=') |"
echo "| RSS growth from $n5 to $total requests <= 2 MB | $((r1 - r5)) kB | $(met "$((r1 - r5))" 2048 '<=') |"
