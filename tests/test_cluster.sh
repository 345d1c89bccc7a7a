#!/bin/sh
# test_cluster.sh - three shigusad replicas sharing a PostgreSQL store behind
# nginx (config/nginx-shigusa.conf), on loopback only, as an avatar platform
# would run them (docs/scale-out.md):
#   - requests through nginx reach every replica; a recording uploaded through
#     one is on all;
#   - POST /v1/train: one job cluster-wide (409 on every replica while it
#     runs), every replica serves the new model within 1 s of the commit;
#   - clients through a retrain and a rollback: no failed request, only the
#     old or the new version;
#   - kill -9 of the training replica: its lease expires, another replica
#     trains the job to the end; the killed one, restarted, serves it;
#   - SIGTERM of the training replica: it hands the job back at once and
#     exits 0, another replica trains it;
#   - PostgreSQL restarted under load: no failed synthesis, /readyz says
#     degraded (or 503 with store_down_ready = false) while it is down, the
#     replicas reconnect (shigusa_store_up, shigusa_store_reconnects_total).
# Skips, saying why, only when PostgreSQL's binaries are missing.
set -u
B=${SHG_BUILD:-build}
pass=0
fail=0
ok() {
    pass=$((pass + 1))
    echo "ok   cluster.$1"
}
bad() {
    fail=$((fail + 1))
    echo "FAIL cluster.$1${2:+: $2}"
}
. tests/pg_util.shinc
if ! pg_find; then
    echo "skip cluster: $PG_WHY"
    echo "0 passed, 0 failed, 1 skipped"
    exit 0
fi
if ! command -v nginx >/dev/null 2>&1 && [ ! -x /usr/sbin/nginx ]; then
    bad setup "nginx is not installed (Debian nginx-light; scripts/install-deps.sh installs it)"
    echo "$pass passed, $fail failed"
    exit 1
fi
NGINX=$(command -v nginx || echo /usr/sbin/nginx)
T=$(mktemp -d)
chmod 755 "$T"
pids=""
ngpid=""
cleanup() {
    for p in $pids; do kill -9 "$p" 2>/dev/null; done
    [ -n "$ngpid" ] && kill "$ngpid" 2>/dev/null
    [ -n "${PGDIR:-}" ] && pg_stop
    wait 2>/dev/null
    rm -rf "$T"
}
trap cleanup EXIT
free_port() {
    python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}
# the version a URL answers with ("" when it does not answer)
version_of() {
    curl -s -m 2 -o /dev/null -w '%header{x-model-version}' "$1/healthz" 2>/dev/null
}
# the replica running job LOC (r1..r3), polled for up to 20 s ("" if none)
running_on() {
    for _ in $(seq 400); do
        for u in "$R1" "$R2" "$R3"; do
            r=$(curl -s -m 2 "$u$1" | sed -n 's/.*"state":"running".*"replica":"\(r[0-9]\)".*/\1/p')
            [ -n "$r" ] && { echo "$r"; return; }
        done
        sleep 0.05
    done
}
# job LOC once it has ended, asked of URL (waits up to about 5 min)
job_end() {
    for _ in $(seq 3000); do
        j=$(curl -s -m 2 "$1$2")
        case "$j" in *'"state":"succeeded"'* | *'"state":"failed"'*) echo "$j"; return ;; esac
        sleep 0.1
    done
}
# metric NAME of replica I
metric() {
    curl -s -m 2 "http://127.0.0.1:$(eval echo "\$port$1")/metrics" | sed -n "s/^$2 //p"
}

# the model every replica starts with: the shipped one, or (a sanitizer
# build has none) one trained here
M=$B/default.shg
if [ ! -f "$M" ]; then
    M=$T/m0.shg
    "$B/shigusa" simulate --seed 1 "$T/c0" >/dev/null 2>&1 &&
        "$B/shigusa" train --quiet --corpus "$T/c0/train" -o "$M" ||
        { bad setup "cannot train a model"; echo "$pass passed, $fail failed"; exit 1; }
fi
# shigusad -t checks the store's settings without connecting
out=$("$B/shigusad" -t -m "$M" --set "store=host=/nowhere dbname=x password=secret" 2>&1)
rc=$?
out2=$("$B/shigusad" -t -m "$M" --set "store=postgresql://u@db.invalid/x" 2>&1)
if [ "$rc" -eq 1 ] && echo "$out" | grep -q "store_password_file" &&
    echo "$out2" | grep -q "store: PostgreSQL (postgresql://u@db.invalid/x)"; then
    ok check_refuses_password
else
    bad check_refuses_password "$out / $out2"
fi
pg_start "$T/pg" || { bad setup "PostgreSQL did not start"; echo "$pass passed, $fail failed"; exit 1; }
head -c 24 /dev/urandom | base64 >"$T/token"
TOK=$(cat "$T/token")
AUTH="Authorization: Bearer $TOK"

# replica I (1..3) on its port, with the shared store
start_replica() {
    i=$1
    shift
    p=$(eval echo "\$port$i")
    "$B/shigusad" -m "$M" -p "$p" --set "store=$PGCONN" --set state_dir="$T/r$i" \
        --set token_file="$T/token" --set job_lease_s=3 --set replica_name="r$i" \
        --set log_requests=false "$@" 2>>"$T/r$i.log" &
    eval "pid$i=$!"
    pids="$pids $!"
    for _ in $(seq 100); do
        curl -s -m 1 -o /dev/null "http://127.0.0.1:$p/healthz" && return 0
        sleep 0.1
    done
    bad "start r$i" "$(tail -5 "$T/r$i.log")"
    return 1
}
port1=$(free_port)
port2=$(free_port)
port3=$(free_port)
portn=$(free_port)
start_replica 1 && start_replica 2 && start_replica 3 --set store_down_ready=false || {
    echo "$pass passed, $fail failed"
    exit 1
}
R1=http://127.0.0.1:$port1
R2=http://127.0.0.1:$port2
R3=http://127.0.0.1:$port3
N=http://127.0.0.1:$portn

# nginx: the shipped example, its addresses replaced by this test's
mkdir -p "$T/nginx"
sed -e "s/127.0.0.1:8701/127.0.0.1:$port1/; s/127.0.0.1:8702/127.0.0.1:$port2/" \
    -e "s/127.0.0.1:8703/127.0.0.1:$port3/; s/listen 127.0.0.1:8700/listen 127.0.0.1:$portn/" \
    config/nginx-shigusa.conf >"$T/nginx/shigusa.conf"
cat >"$T/nginx/nginx.conf" <<EOF
worker_processes 1;
pid $T/nginx/nginx.pid;
error_log $T/nginx/error.log warn;
events { worker_connections 1024; }
http {
    access_log off;
    client_body_temp_path $T/nginx/body;
    proxy_temp_path $T/nginx/proxy;
    fastcgi_temp_path $T/nginx/fastcgi;
    uwsgi_temp_path $T/nginx/uwsgi;
    scgi_temp_path $T/nginx/scgi;
    include $T/nginx/shigusa.conf;
}
EOF
"$NGINX" -p "$T/nginx" -c "$T/nginx/nginx.conf" -g 'daemon off;' 2>"$T/nginx/stderr" &
ngpid=$!
for _ in $(seq 50); do
    curl -s -m 1 -o /dev/null "$N/healthz" && break
    sleep 0.1
done
if curl -s -m 2 "$N/readyz" | grep -q '"ready":true'; then ok nginx_in_front; else
    bad nginx_in_front "$(cat "$T/nginx/stderr" "$T/nginx/error.log" 2>/dev/null | tail -5)"
fi

# ---- a stream passes through nginx unbuffered ------------------------------
# (the shipped example's proxy_buffering off, and X-Accel-Buffering: no): its
# first bytes arrive long before the whole answer of the same labels would
sl=$(python3 -c 'import random; r = random.Random(3); print(" ".join(r.choice("g c p 1 3 4".split()) for _ in range(1000)))')
tw=$(curl -s -m 60 -o /dev/null -w '%{time_total}' -H 'Content-Type: application/json' \
    -d "{\"labels\": \"$sl\", \"format\": \"json\"}" "$N/v1/synthesize")
ts=$(curl -s -m 60 -o "$T/nginx_stream" -w '%{time_starttransfer}' -H 'Content-Type: application/json' \
    -H 'Accept: application/x-ndjson' -d "{\"labels\": \"$sl\"}" "$N/v1/synthesize")
if python3 -c "import sys; sys.exit(not (float('$ts') < 0.05 * float('$tw')))" &&
    tail -n 1 "$T/nginx_stream" | grep -q '"end":true'; then
    ok "stream_through_nginx: first bytes after ${ts}s, the whole answer ${tw}s"
else
    bad stream_through_nginx "first bytes after ${ts}s, the whole answer ${tw}s; $(tail -c 200 "$T/nginx_stream")"
fi

# ---- every replica is reached, and shares the corpus ----------------------
seen=""
for _ in $(seq 30); do
    r=$(curl -s -m 2 -o /dev/null -w '%header{x-replica}' "$N/v1/synthesize?labels=g%201%20p")
    case " $seen " in *" $r "*) ;; *) seen="$seen $r" ;; esac
done
if [ "$(echo $seen | wc -w)" -eq 3 ]; then ok all_replicas_reached; else
    bad all_replicas_reached "replicas seen:$seen"
fi
# NS simulated sessions (12: a training of a few seconds, long enough to
# kill; fewer under ThreadSanitizer, which trains some 20 times slower)
NS=${CLUSTER_SESSIONS:-12}
for s in $(seq "$NS"); do
    "$B/shigusa" simulate --seed "$s" "$T/c$s" >/dev/null 2>&1
    curl -s -m 30 -o /dev/null -w '%{http_code}\n' -H "$AUTH" -H 'Content-Type: application/json' \
        --data-binary "@$T/c$s/train/train.json" "$N/v1/recordings"
done >"$T/uploads"
c1=$(curl -s -H "$AUTH" "$R1/v1/recordings" | sed -n 's/^{"count":\([0-9]*\),.*/\1/p')
c3=$(curl -s -H "$AUTH" "$R3/v1/recordings" | sed -n 's/^{"count":\([0-9]*\),.*/\1/p')
if [ "$(grep -c '^201$' "$T/uploads")" -eq "$NS" ] && [ "$c1" = "$NS" ] && [ "$c3" = "$NS" ]; then
    ok corpus_shared
else
    bad corpus_shared "uploads $(tr '\n' ' ' <"$T/uploads"), r1 sees $c1, r3 sees $c3"
fi

v0=$(version_of "$R1")

# clients: GET /v1/synthesize through nginx in K loops until $T/stop exists;
# every answer's status and version in $T/load.*
load_start() {
    rm -f "$T/stop" "$T"/load.*
    for k in 1 2 3; do
        (
            while [ ! -e "$T/stop" ]; do
                curl -s -m 10 -o /dev/null -w '%{http_code} %header{x-model-version}\n' \
                    "$N/v1/synthesize?labels=g%201%20c%203%204%20p&format=f32" || echo "000 curl-$?"
            done >"$T/load.$k"
        ) &
    done
}
load_stop() {
    touch "$T/stop"
    sleep 0.5
    cat "$T"/load.* >"$T/answers"
}

# ---- one training cluster-wide, every replica follows within 1 s -----------
load_start
sleep 0.5
loc=$(curl -s -D - -o "$T/train1" -H "$AUTH" -X POST -d '{}' "$R1/v1/train" |
    sed -n 's/^Location: \(.*\)\r$/\1/p')
c2=$(curl -s -o /dev/null -w '%{http_code}' -H "$AUTH" -X POST -d '{}' "$R2/v1/train")
c3=$(curl -s -o /dev/null -w '%{http_code}' -H "$AUTH" -X POST -d '{}' "$R3/v1/train")
cn=$(curl -s -o /dev/null -w '%{http_code}' -H "$AUTH" -X POST -d '{}' "$N/v1/train")
if [ -n "$loc" ] && [ "$c2" = 409 ] && [ "$c3" = 409 ] && [ "$cn" = 409 ]; then
    ok one_training_cluster_wide
else
    bad one_training_cluster_wide "first: $loc $(cat "$T/train1"); then r2 $c2, r3 $c3, nginx $cn"
fi
# wait for the end, noting when each replica first serves the new version
state=""
t1="" t2="" t3=""
for _ in $(seq 4000); do
    now=$(date +%s.%N)
    j=$(curl -s "$R3$loc")
    case "$j" in *'"state":"succeeded"'* | *'"state":"failed"'*) state=$j ;; esac
    if [ -n "$state" ]; then
        vnew=$(echo "$state" | sed -n 's/.*"model_version":"\([0-9a-f]*\)".*/\1/p')
        [ -z "$t1" ] && [ "$(version_of "$R1")" = "$vnew" ] && t1=$now
        [ -z "$t2" ] && [ "$(version_of "$R2")" = "$vnew" ] && t2=$now
        [ -z "$t3" ] && [ "$(version_of "$R3")" = "$vnew" ] && t3=$now
        [ -n "$t1" ] && [ -n "$t2" ] && [ -n "$t3" ] && break
    fi
    sleep 0.05
done
load_stop
fin=$(echo "$state" | sed -n 's/.*"finished_unix":\([0-9.]*\).*/\1/p')
trainer=$(echo "$state" | sed -n 's/.*"replica":"\([^"]*\)".*/\1/p')
lag=$(python3 -c "import sys; f=float(sys.argv[1]); print(max(float(t)-f for t in sys.argv[2:]))" \
    "${fin:-0}" "${t1:-1e12}" "${t2:-1e12}" "${t3:-1e12}")
echo "  trained by $trainer; the last replica served $vnew ${lag}s after the commit"
if echo "$state" | grep -q '"state":"succeeded"' && [ -n "$vnew" ] && [ "$vnew" != "$v0" ] &&
    python3 -c "import sys; sys.exit(0 if float(sys.argv[1]) < 1.0 else 1)" "$lag"; then
    ok every_replica_within_1s
else
    bad every_replica_within_1s "job: $state; lag $lag s"
fi
n_ans=$(wc -l <"$T/answers")
n_bad=$(grep -cv '^200 ' "$T/answers")
n_other=$(grep '^200 ' "$T/answers" | grep -cv " \($v0\|$vnew\)$")
n_new=$(grep -c " $vnew$" "$T/answers")
echo "  during the retrain: $n_ans answers, $n_bad not 200, $n_new of the new version"
if [ "$n_ans" -gt 20 ] && [ "$n_bad" -eq 0 ] && [ "$n_other" -eq 0 ] && [ "$n_new" -gt 0 ]; then
    ok retrain_loses_no_request
else
    bad retrain_loses_no_request "$(grep -v " \($v0\|$vnew\)$" "$T/answers" | sort | uniq -c | head)"
fi

# ---- rollback on one replica: all of them, old-or-new only -----------------
load_start
sleep 0.3
rb=$(curl -s -o /dev/null -w '%{http_code}' -H "$AUTH" -X POST "$R2/v1/model/rollback")
tr=$(date +%s.%N)
t1="" t3=""
for _ in $(seq 100); do
    [ -z "$t1" ] && [ "$(version_of "$R1")" = "$v0" ] && t1=$(date +%s.%N)
    [ -z "$t3" ] && [ "$(version_of "$R3")" = "$v0" ] && t3=$(date +%s.%N)
    [ -n "$t1" ] && [ -n "$t3" ] && break
    sleep 0.05
done
lag=$(python3 -c "import sys; print(round(max(float(t) - float(sys.argv[1]) for t in sys.argv[2:]), 3))" \
    "$tr" "${t1:-1e12}" "${t3:-1e12}")
echo "  rollback on r2: r1 followed after $(python3 -c "print(round(${t1:-1e12} - $tr, 3))") s, r3 after $(python3 -c "print(round(${t3:-1e12} - $tr, 3))") s"
sleep 0.3
load_stop
if [ "$rb" = 200 ] && [ "$(version_of "$R1")" = "$v0" ] && [ "$(version_of "$R3")" = "$v0" ] &&
    python3 -c "import sys; sys.exit(0 if float(sys.argv[1]) < 1.0 else 1)" "$lag" &&
    [ "$(grep -cv "^200 \($v0\|$vnew\)$" "$T/answers")" -eq 0 ]; then
    ok rollback_cluster_wide
else
    bad rollback_cluster_wide "rollback $rb, r1 $(version_of "$R1"), r3 $(version_of "$R3"), lag $lag"
fi
curl -s -o /dev/null -H "$AUTH" -X POST "$R2/v1/model/rollback" # forward again: vnew
sleep 1.2

# ---- models as versions: one list everywhere, activate on one, all follow ----
versions() { # the stored versions a replica lists, and which is current
    curl -s -m 5 "$1/v1/models" | python3 -c 'import json,sys
d = json.load(sys.stdin)
print(" ".join(sorted(m["version"] + ("*" if m["current"] else "") for m in d["models"] if m["stored"])))'
}
l1=$(versions "$R1")
l3=$(versions "$R3")
ah=$(curl -s -D - -o "$T/act" -H "$AUTH" -X POST "$R3/v1/models/$v0/activate" | tr -d '\r' |
    sed -n 's/^X-Model-Version: //Ip')
ta=$(date +%s.%N)
t1="" t2=""
for _ in $(seq 100); do
    [ -z "$t1" ] && [ "$(version_of "$R1")" = "$v0" ] && t1=$(date +%s.%N)
    [ -z "$t2" ] && [ "$(version_of "$R2")" = "$v0" ] && t2=$(date +%s.%N)
    [ -n "$t1" ] && [ -n "$t2" ] && break
    sleep 0.05
done
lag=$(python3 -c "import sys; print(round(max(float(t) - float(sys.argv[1]) for t in sys.argv[2:]), 3))" \
    "$ta" "${t1:-1e12}" "${t2:-1e12}")
echo "  models on r1: $l1; activate $v0 on r3: r1 and r2 followed within $lag s"
l2=$(versions "$R2")
if [ -n "$l1" ] && [ "$l1" = "$l3" ] && echo "$l1" | grep -q "$v0" && echo "$l1" | grep -q "$vnew\*" &&
    [ "$ah" = "$v0" ] && grep -q '"changed":true' "$T/act" && echo "$l2" | grep -q "$v0\*" &&
    python3 -c "import sys; sys.exit(0 if float(sys.argv[1]) < 1.0 else 1)" "$lag"; then
    ok activate_cluster_wide
else
    bad activate_cluster_wide "r1 '$l1' r3 '$l3' r2 after '$l2'; header '$ah' $(cat "$T/act"); lag $lag"
fi
curl -s -o /dev/null -H "$AUTH" -X POST "$R1/v1/models/$vnew/activate" # forward again: vnew
sleep 1.2

# ---- kill -9 of the training replica: another one finishes the job ---------
loc=$(curl -s -D - -o /dev/null -H "$AUTH" -X POST -d '{"mdl":0.9}' "$N/v1/train" |
    sed -n 's/^Location: \(.*\)\r$/\1/p')
trainer=$(running_on "$loc")
if [ -n "$trainer" ]; then
    victim=${trainer#r}
    kill -9 "$(eval echo "\$pid$victim")"
    tk=$(date +%s)
    other=1
    [ "$victim" = 1 ] && other=2
    Ro=http://127.0.0.1:$(eval echo "\$port$other")
    state=$(job_end "$Ro" "$loc")
    v2=$(echo "$state" | sed -n 's/.*"model_version":"\([0-9a-f]*\)".*/\1/p')
    by=$(echo "$state" | sed -n 's/.*"replica":"\([^"]*\)".*/\1/p')
    echo "  $trainer killed mid-job; $by finished it after $(($(date +%s) - tk)) s: $v2"
    if echo "$state" | grep -q '"state":"succeeded"' && [ "$by" != "$trainer" ] && [ -n "$v2" ] &&
        [ "$(version_of "$Ro")" = "$v2" ]; then
        ok killed_trainer_job_finished_elsewhere
    else
        bad killed_trainer_job_finished_elsewhere "$state"
    fi
    # restarted, the killed replica serves the store's current model
    if [ "$victim" = 3 ]; then start_replica 3 --set store_down_ready=false; else start_replica "$victim"; fi
    Rv=http://127.0.0.1:$(eval echo "\$port$victim")
    if [ -n "$v2" ] && [ "$(version_of "$Rv")" = "$v2" ]; then ok restarted_replica_serves_current; else
        bad restarted_replica_serves_current "$(version_of "$Rv") vs $v2"
    fi
else
    bad killed_trainer_job_finished_elsewhere "the job never ran: $(curl -s "$R1$loc")"
fi

# ---- SIGTERM of the training replica: the job goes back to the queue at once ----
loc=$(curl -s -D - -o /dev/null -H "$AUTH" -X POST -d '{"mdl":0.8}' "$N/v1/train" |
    sed -n 's/^Location: \(.*\)\r$/\1/p')
trainer=$(running_on "$loc")
if [ -n "$trainer" ]; then
    victim=${trainer#r}
    vp=$(eval echo "\$pid$victim")
    kill -TERM "$vp"
    wait "$vp"
    vrc=$?
    other=1
    [ "$victim" = 1 ] && other=2
    Ro=http://127.0.0.1:$(eval echo "\$port$other")
    state=$(job_end "$Ro" "$loc")
    by=$(echo "$state" | sed -n 's/.*"replica":"\([^"]*\)".*/\1/p')
    if [ "$vrc" -eq 0 ] && grep -q "handed back to the queue" "$T/r$victim.log" &&
        echo "$state" | grep -q '"state":"succeeded"' && [ "$by" != "$trainer" ]; then
        ok stopped_trainer_hands_job_back
    else
        bad stopped_trainer_hands_job_back "exit $vrc; $(grep -c 'handed back' "$T/r$victim.log") hand-backs logged; $state"
    fi
    if [ "$victim" = 3 ]; then start_replica 3 --set store_down_ready=false; else start_replica "$victim"; fi
else
    bad stopped_trainer_hands_job_back "the job never ran: $(curl -s "$R1$loc")"
fi

# ---- PostgreSQL restarted under load ------------------------------------
load_start
sleep 0.5
pg_stop
sleep 1.5
rd1=$(curl -s -w ' %{http_code}' "$R1/readyz")
rd3=$(curl -s -w ' %{http_code}' "$R3/readyz")
up1=$(metric 1 shigusa_store_up)
tc=$(curl -s -o /dev/null -w '%{http_code}' -H "$AUTH" -X POST -d '{}' "$R1/v1/train")
pg_up
for _ in $(seq 100); do
    [ "$(metric 1 shigusa_store_up)" = 1 ] && [ "$(metric 2 shigusa_store_up)" = 1 ] &&
        [ "$(metric 3 shigusa_store_up)" = 1 ] && break
    sleep 0.1
done
sleep 0.5
load_stop
n_ans=$(wc -l <"$T/answers")
n_bad=$(grep -cv '^200 ' "$T/answers")
echo "  PostgreSQL restarted: $n_ans answers, $n_bad not 200; r1 /readyz while down: $rd1"
if [ "$n_ans" -gt 20 ] && [ "$n_bad" -eq 0 ]; then ok pg_restart_no_failed_synthesis; else
    bad pg_restart_no_failed_synthesis "$(grep -v '^200 ' "$T/answers" | sort | uniq -c | head)"
fi
case "$rd1" in *'"degraded":true'*' 200') d1=yes ;; *) d1=no ;; esac
case "$rd3" in *' 503') d3=yes ;; *) d3=no ;; esac
if [ "$d1" = yes ] && [ "$d3" = yes ] && [ "$up1" = 0 ] && [ "$tc" = 503 ]; then
    ok readyz_degraded_while_down
else
    bad readyz_degraded_while_down "r1: $rd1; r3: $rd3; store_up $up1; POST /v1/train $tc"
fi
rc1=$(metric 1 shigusa_store_reconnects_total)
if [ "$(metric 1 shigusa_store_up)" = 1 ] && [ "$(metric 2 shigusa_store_up)" = 1 ] &&
    [ "$(metric 3 shigusa_store_up)" = 1 ] && [ "${rc1:-0}" -ge 1 ] &&
    curl -s "$R3/readyz" | grep -q '^{"ready":true}$' &&
    [ "$(curl -s -H "$AUTH" -o /dev/null -w '%{http_code}' "$R2/v1/recordings")" = 200 ]; then
    ok replicas_reconnect
else
    bad replicas_reconnect "store_up $(metric 1 shigusa_store_up)/$(metric 2 shigusa_store_up)/$(metric 3 shigusa_store_up), reconnects $rc1"
fi

# ---- every replica stops cleanly (under ASan: no leak; under TSan: no race) ----
codes=""
for i in 1 2 3; do
    p=$(eval echo "\$pid$i")
    kill -TERM "$p" 2>/dev/null
    wait "$p"
    codes="$codes $?"
done
pids=""
reports=$(grep -l 'Sanitizer' "$T"/r[123].log 2>/dev/null)
if [ "$codes" = " 0 0 0" ] && [ -z "$reports" ]; then ok replicas_stop_cleanly; else
    bad replicas_stop_cleanly "exit codes$codes; $(for f in $reports; do grep -m 3 -A 6 Sanitizer "$f"; done)"
fi

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
