#!/bin/sh
# profile-http.sh - where the uncached synthesis path spends its time: one
# shigusad (cache off) under `perf record` while wrk posts the paper
# request ("g 1 c 3 4 p") for SECONDS; prints the top entries of the
# profile (self time, by symbol) and wrk's request rate, as Markdown.
#   scripts/profile-http.sh [BUILD [FORMAT [SECONDS]]]   FORMAT json or f32
# Needs perf (linux-perf), wrk and curl.  `make profile` runs it for json
# and f32; docs/synthesis.md ("Speed") carries its output.
set -eu
B=${1:-build}
FMT=${2:-json}
SEC=${3:-6}
for c in perf wrk curl; do
    command -v $c >/dev/null || { echo "profile-http: needs $c"; exit 0; }
done
T=$(mktemp -d)
pid=
trap '[ -n "$pid" ] && kill "$pid" 2>/dev/null; rm -rf "$T"' EXIT
"$B/shigusad" -m "$B/default.shg" -p 0 --set log_requests=false --set cache_entries=0 \
    --set state_dir="$T/state" 2>"$T/log" &
pid=$!
port=
for _ in $(seq 100); do
    port=$(sed -n 's/.* port \([0-9][0-9]*\)$/\1/p' "$T/log" | head -n 1)
    [ -n "$port" ] && break
    sleep 0.1
done
cat >"$T/post.lua" <<LUA
wrk.method = "POST"
wrk.body = '{"labels":"g 1 c 3 4 p","format":"$FMT"}'
wrk.headers["Content-Type"] = "application/json"
LUA
wrk -t 1 -c 16 -d 1s -s "$T/post.lua" "http://127.0.0.1:$port/v1/synthesize" >/dev/null # warm
perf record -q -F 999 -p "$pid" -o "$T/perf.data" -- sleep "$SEC" >/dev/null 2>&1 &
rec=$!
wrk -t 1 -c 16 -d "${SEC}s" -s "$T/post.lua" "http://127.0.0.1:$port/v1/synthesize" >"$T/wrk"
wait $rec
rate=$(sed -n 's/^Requests\/sec: *//p' "$T/wrk")
echo "uncached $FMT, $B: $rate requests/s (wrk -t1 -c16, perf -F 999)"
echo
echo "| self % | object | symbol |"
echo "|---:|---|---|"
perf report -i "$T/perf.data" --stdio --sort dso,symbol 2>/dev/null |
    awk '/^ *[0-9.]+%/ { pct = $1; sub(/%$/, "", pct); dso = $2; $1 = ""; $2 = ""; $3 = "";
         sub(/^ +/, ""); printf "| %s | %s | `%s` |\n", pct, dso, $0 }' | head -n 12
