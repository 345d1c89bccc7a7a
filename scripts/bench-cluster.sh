#!/bin/sh
# bench-cluster.sh - throughput through nginx (config/nginx-shigusa.conf) in
# front of 1, 2 and 3 shigusad replicas sharing a PostgreSQL store started
# here (tests/pg_util.shinc), against one replica served directly, in the
# same run with the same wrk settings; cache off, so that every request is
# synthesised (the paper request, f32).  Prints Markdown; `make bench` runs it.
#   scripts/bench-cluster.sh [BUILD]   (needs wrk, nginx and PostgreSQL: Debian packages)
set -eu
B=${1:-build}
DUR=${BENCH_SECONDS:-8}
CONN=${BENCH_CONNECTIONS:-32}
. tests/pg_util.shinc
if ! command -v wrk >/dev/null || ! command -v nginx >/dev/null; then
    echo "bench-cluster: needs wrk and nginx (apt-get install wrk nginx-light); skipped"
    exit 0
fi
if ! pg_find; then
    echo "bench-cluster: skipped: $PG_WHY"
    exit 0
fi
T=$(mktemp -d)
chmod 755 "$T"
pids=""
cleanup() {
    for p in $pids; do kill "$p" 2>/dev/null || true; done
    [ -n "${PGDIR:-}" ] && pg_stop
    wait 2>/dev/null || true
    rm -rf "$T"
}
trap cleanup EXIT
port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
make -s --no-print-directory BUILD="$B" all model >/dev/null 2>&1
pg_start "$T/pg" >/dev/null
P1=$(port)
P2=$(port)
P3=$(port)
PN=$(port)
for i in 1 2 3; do
    p=$(eval echo "\$P$i")
    "$B/shigusad" -m "$B/default.shg" -p "$p" --set "store=$PGCONN" --set state_dir="$T/r$i" \
        --set cache_entries=0 --set log_requests=false >"$T/r$i.log" 2>&1 &
    pids="$pids $!"
done
for i in 1 2 3; do
    p=$(eval echo "\$P$i")
    for _ in $(seq 100); do curl -sf "http://127.0.0.1:$p/healthz" >/dev/null 2>&1 && break; sleep 0.1; done
done
Q='/v1/synthesize?labels=g%201%20c%203%204%20p&format=f32'
rps() { wrk -t 2 -c "$CONN" -d "${DUR}s" "$1" | sed -n 's/^Requests\/sec: *\([0-9.]*\).*/\1/p'; }
mkdir -p "$T/ngx"
# nginx with the first n replicas of the shipped upstream
nginx_with() {
    n=$1
    sed -e "s/127.0.0.1:8701/127.0.0.1:$P1/; s/127.0.0.1:8702/127.0.0.1:$P2/" \
        -e "s/127.0.0.1:8703/127.0.0.1:$P3/; s/listen 127.0.0.1:8700/listen 127.0.0.1:$PN/" \
        config/nginx-shigusa.conf >"$T/ngx/shigusa.conf"
    [ "$n" -lt 3 ] && sed -i "/127.0.0.1:$P3 /d" "$T/ngx/shigusa.conf"
    [ "$n" -lt 2 ] && sed -i "/127.0.0.1:$P2 /d" "$T/ngx/shigusa.conf"
    cat >"$T/ngx/nginx.conf" <<NGX
worker_processes 1;
pid $T/ngx/nginx.pid;
error_log $T/ngx/error.log;
events { worker_connections 1024; }
http {
    access_log off;
    client_body_temp_path $T/ngx; proxy_temp_path $T/ngx; fastcgi_temp_path $T/ngx;
    uwsgi_temp_path $T/ngx; scgi_temp_path $T/ngx;
    include $T/ngx/shigusa.conf;
}
NGX
    nginx -p "$T/ngx" -c "$T/ngx/nginx.conf" -g 'daemon off;' >"$T/ngx/stderr" 2>&1 &
    NGPID=$!
    for _ in $(seq 50); do curl -sf "http://127.0.0.1:$PN/healthz" >/dev/null 2>&1 && break; sleep 0.1; done
}
direct=$(rps "http://127.0.0.1:$P1$Q")
echo "| setup (paper request, f32, cache off, wrk -c $CONN, ${DUR} s) | req/s | vs one replica direct |"
echo "|---|---:|---:|"
echo "| one replica, direct | $direct | 1.00 |"
for n in 1 2 3; do
    nginx_with "$n"
    r=$(rps "http://127.0.0.1:$PN$Q")
    kill "$NGPID"
    wait "$NGPID" 2>/dev/null || true
    echo "| nginx, $n replica$([ "$n" -gt 1 ] && echo s) | $r | $(python3 -c "print(f'{$r / $direct:.2f}')") |"
done
echo
echo "machine: $(nproc) cores shared by wrk, nginx, PostgreSQL and the replicas"
