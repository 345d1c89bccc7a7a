#!/bin/sh
# test_observe.sh - what an operator reads, with curl against the real
# daemon: request ids (made or taken, returned, on cached answers too, in
# the log lines of their request), client errors logged at notice with
# their reason and rate-limited, the per-route latency histograms, queue
# wait and training metrics in /metrics, and, under a journal socket in a
# private mount namespace, the same lines as journald structured fields.
# Run by scripts/run-tests.sh (SHG_BUILD names the build directory).
set -u
. tests/daemon_util.shinc
pass=0
fail=0
skip=0
ok() { pass=$((pass + 1)); echo "ok   observe.$1"; }
bad() { fail=$((fail + 1)); echo "FAIL observe.$1"; }
J='Content-Type: application/json'
du_start --set cors_origins=http://app.example --set log_client_errors_per_s=5
A="Authorization: Bearer $(cat "$T/token")"
hdr() { sed -n "s/^$1: *//Ip" "$2" | tr -d '\r'; }

# ---- request ids -----------------------------------------------------------
curl -s -D "$T/h1" -o /dev/null "$U/v1/synthesize?labels=g+1+c"
curl -s -D "$T/h2" -o /dev/null "$U/healthz"
id1=$(hdr X-Request-Id "$T/h1")
id2=$(hdr X-Request-Id "$T/h2")
if echo "$id1" | grep -qE '^[0-9a-f]{16}$' && echo "$id2" | grep -qE '^[0-9a-f]{16}$' &&
    [ "$id1" != "$id2" ]; then
    ok made_ids_differ
else
    bad "made_ids_differ: '$id1' '$id2'"
fi
# the client's own, echoed; on a cache hit of the same request too, each
# answer with its own id, once, over the same bytes
curl -s -D "$T/h3" -o "$T/b3" -H 'X-Request-Id: trace-abc.123' "$U/v1/synthesize?labels=g+1+c"
curl -s -D "$T/h4" -o "$T/b4" -H 'X-Request-Id: trace-def.456' "$U/v1/synthesize?labels=g+1+c"
n3=$(grep -ci '^x-request-id:' "$T/h3")
n4=$(grep -ci '^x-request-id:' "$T/h4")
if [ "$(hdr X-Request-Id "$T/h3")" = trace-abc.123 ] && [ "$(hdr X-Request-Id "$T/h4")" = trace-def.456 ] &&
    [ "$n3" -eq 1 ] && [ "$n4" -eq 1 ] && cmp -s "$T/b3" "$T/b4" &&
    [ "$(hdr X-Frames "$T/h4")" = "$(hdr X-Frames "$T/h3")" ] && [ -n "$(hdr X-Frames "$T/h4")" ] &&
    [ "$(grep -ci '^x-model-version:' "$T/h4")" -eq 1 ]; then
    ok given_id_echoed_on_cache_hit
else
    bad "given_id_echoed_on_cache_hit: $(tr -d '\r' <"$T/h4" | tr '\n' '|')"
fi
hits=$(curl -s "$U/metrics" | sed -n 's/^shigusa_cache_hits_total //p')
[ "${hits:-0}" -ge 2 ] && ok cache_was_hit || bad "cache_was_hit: $hits"
# ids a log line or a header cannot carry as they are: replaced
long=$(printf '%0129d' 0)
for given in "$long" 'has"quote' 'back\slash' 'tab	in'; do
    curl -s -D "$T/h5" -o /dev/null -H "X-Request-Id: $given" "$U/healthz"
    got=$(hdr X-Request-Id "$T/h5")
    if echo "$got" | grep -qE '^[0-9a-f]{16}$'; then ok "bad_id_replaced(${given%"${given#????}"})"; else
        bad "bad_id_replaced: '$given' -> '$got'"; fi
done
max=$(printf '%0128d' 7)
curl -s -D "$T/h6" -o /dev/null -H "X-Request-Id: $max" "$U/healthz"
[ "$(hdr X-Request-Id "$T/h6")" = "$max" ] && ok id_of_128_kept || bad id_of_128_kept
# a browser may send it and read it
curl -s -D "$T/h7" -o /dev/null -X OPTIONS -H 'Origin: http://app.example' \
    -H 'Access-Control-Request-Method: POST' "$U/v1/synthesize"
curl -s -D "$T/h8" -o /dev/null -H 'Origin: http://app.example' "$U/healthz"
if hdr Access-Control-Allow-Headers "$T/h7" | grep -q X-Request-Id &&
    hdr Access-Control-Expose-Headers "$T/h8" | grep -q X-Request-Id; then
    ok cors_allows_and_exposes_id
else
    bad cors_allows_and_exposes_id
fi

# ---- client errors at notice, with their reason and the id -----------------
curl -s -o /dev/null -H 'X-Request-Id: bad-label-1' -H "$J" -d '{"labels":"g wave"}' "$U/v1/synthesize"
sleep 0.2
line=$(grep 'request=bad-label-1$' "$T/log")
case "$line" in
"<5>POST /v1/synthesize 422 "*"unknown-label: "*"'wave'"*) ok client_error_at_notice_with_reason ;;
*) bad "client_error_at_notice_with_reason: '$line'" ;;
esac
# a synthesis run by a worker: its worker-side lines and its access line
# carry its id (log_requests is off here: a 200 has no line)
curl -s -o /dev/null -H 'X-Request-Id: ok-1' "$U/v1/synthesize?labels=p+g"
sleep 0.2
grep -q 'request=ok-1' "$T/log" && bad "quiet_success: $(grep 'request=ok-1' "$T/log")" || ok quiet_success

# rate-limited: 60 unauthenticated bad requests at once, at most 5 a second
# logged, the rest counted and announced on the next line written
before=$(grep -c '^<5>' "$T/log")
urls=
for i in $(seq 60); do urls="$urls $U/nope-$i"; done
t0=$(date +%s)
# shellcheck disable=SC2086
curl -s $urls >/dev/null
t1=$(date +%s)
sleep 0.2
after=$(grep -c '^<5>' "$T/log")
logged=$((after - before))
supp=$(curl -s "$U/metrics" | sed -n 's/^shigusa_log_suppressed_total //p')
secs=$((t1 - t0 + 1))
if [ "$logged" -ge 1 ] && [ "$logged" -le $((5 * secs)) ] && [ "$((logged + supp))" -eq 60 ]; then
    ok "client_errors_rate_limited($logged logged, $supp left out in ${secs}s)"
else
    bad "client_errors_rate_limited: $logged logged, $supp left out, ${secs}s"
fi
sleep 1.1
curl -s -o /dev/null -H 'X-Request-Id: after-flood' "$U/nope"
sleep 0.2
grep 'request=after-flood$' "$T/log" | grep -q 'client-error lines left out before this one' &&
    ok suppressed_count_announced || bad "suppressed_count_announced: $(grep after-flood "$T/log")"

# ---- metrics ---------------------------------------------------------------
curl -s "$U/metrics" >"$T/m1"
syn=$(sed -n 's/^shigusa_request_duration_seconds_count{route="\/v1\/synthesize"} //p' "$T/m1")
inf=$(sed -n 's/^shigusa_request_duration_seconds_bucket{route="\/v1\/synthesize",le="+Inf"} //p' "$T/m1")
hz=$(sed -n 's/^shigusa_request_duration_seconds_count{route="\/healthz"} //p' "$T/m1")
# /v1/synthesize: 3 + the preflight + the 422 + ok-1; /healthz: 1 + 4 + 1 + 1
if [ "$syn" = 6 ] && [ "$inf" = 6 ] && [ "$hz" = 7 ]; then
    ok per_route_histograms
else
    bad "per_route_histograms: synthesize $syn (+Inf $inf), healthz $hz"
fi
# buckets never decrease and end at the count
awk -F'[ ]' '/^shigusa_request_duration_seconds_bucket\{route="\/v1\/synthesize"/ {
    if ($2 < last) bad = 1; last = $2 } END { exit bad }' "$T/m1" && ok buckets_cumulative ||
    bad buckets_cumulative
qw=$(sed -n 's/^shigusa_queue_wait_seconds_count //p' "$T/m1")
# the first g 1 c and p g went to the pool (the hits and the 422 did not)
[ "${qw:-0}" -ge 2 ] && ok "queue_wait_counted($qw)" || bad "queue_wait_counted: '$qw'"
grep -q '^shigusa_in_flight 1$' "$T/m1" && ok in_flight_gauge || bad "in_flight_gauge: $(grep '^shigusa_in_flight' "$T/m1")"

# training: one that fails (its labels are no shapes) and one that succeeds
sed 's/{"label":"g"/{"label":"fist_mine"/g' "$T/c/train/train.json" >"$T/odd.json"
upload() {
    curl -s -D "$T/hu" -o /dev/null -H "$A" -H "$J" --data-binary @"$1" "$U/v1/recordings"
    hdr Location "$T/hu" | sed 's|^/v1/recordings/||'
}
train() { # body -> final state
    curl -s -D "$T/ht" -o /dev/null -H "$A" -H "$J" -H "X-Request-Id: $2" -d "$1" "$U/v1/train"
    loc=$(hdr Location "$T/ht")
    [ -n "$loc" ] || { echo none; return; }
    for _ in $(seq 600); do
        st=$(curl -s "$U$loc" | sed -n 's/.*"state":"\([a-z]*\)".*/\1/p')
        case "$st" in succeeded | failed) echo "$st"; return ;; esac
        sleep 0.1
    done
    echo "$st"
}
odd=$(upload "$T/odd.json")
good=$(upload "$T/c/train/train.json")
s1=$(train "{\"recordings\":[\"$odd\"]}" train-odd)
s2=$(train "{\"recordings\":[\"$good\"]}" train-good)
curl -s "$U/metrics" >"$T/m2"
f=$(sed -n 's/^shigusa_trainings_total{result="failed"} //p' "$T/m2")
sc=$(sed -n 's/^shigusa_trainings_total{result="succeeded"} //p' "$T/m2")
dc=$(sed -n 's/^shigusa_training_duration_seconds_count //p' "$T/m2")
ds=$(sed -n 's/^shigusa_training_duration_seconds_sum //p' "$T/m2")
last=$(sed -n 's/^shigusa_training_last_success_timestamp_seconds //p' "$T/m2")
now=$(date +%s)
if [ "$s1" = failed ] && [ "$s2" = succeeded ] && [ "$f" = 1 ] && [ "$sc" = 1 ] && [ "$dc" = 2 ] &&
    awk -v d="$ds" -v l="$last" -v n="$now" 'BEGIN { exit !(d > 0 && l > n - 600 && l <= n + 1) }'; then
    ok training_metrics
else
    bad "training_metrics: jobs $s1/$s2, failed $f succeeded $sc, durations $dc sum $ds, last $last (now $now)"
fi
# the training's own lines name the request that started it
grep -q 'training .* failed.*request=train-odd$' "$T/log" &&
    grep -q 'serving the new model .*request=train-good$' "$T/log" &&
    ok training_lines_carry_request_id || bad "training_lines_carry_request_id: $(grep training "$T/log")"

# with log_requests: every request a line at info, with its id
du_serve --set log_requests=true
curl -s -o /dev/null -H 'X-Request-Id: seen-1' "$U/v1/synthesize?labels=g+p"
sleep 0.2
# the path without its query (a query holds a client's text; the id links them)
grep -q '^<6>GET /v1/synthesize 200 [0-9.]*ms frames=[1-9][0-9]* request=seen-1$' "$T/log" &&
    ok access_line_at_info ||
    bad "access_line_at_info: $(grep seen-1 "$T/log")"

# ---- journald fields ----------------------------------------------------------
# systemd tells a service its stderr is the journal with JOURNAL_STREAM
# (DEVICE:INODE); sd_journal_sendv then writes datagrams to
# /run/systemd/journal/socket.  In a private mount namespace a tmpfs over
# /run holds a reader of that socket, so nothing of the host's is touched.
journal_test() {
    cat >"$T/jreader.py" <<'EOF'
import json, socket, struct, sys
sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
sock.bind("/run/systemd/journal/socket")
open(sys.argv[2], "w").close()
out = open(sys.argv[1], "a")
while True:
    d = sock.recv(1 << 20)
    f, i = {}, 0
    while i < len(d):
        j = d.index(b"\n", i)
        line = d[i:j]
        if b"=" in line:
            k, v = line.split(b"=", 1)
            i = j + 1
        else:  # binary-safe: NAME \n le64 length, data \n
            k = line
            n = struct.unpack("<Q", d[j + 1:j + 9])[0]
            v = d[j + 9:j + 9 + n]
            i = j + 10 + n
        f[k.decode()] = v.decode("utf-8", "replace")
    out.write(json.dumps(f) + "\n")
    out.flush()
EOF
    cat >"$T/jrun.sh" <<EOF
set -u
mount -t tmpfs none /run || exit 3
mkdir -p /run/systemd/journal
python3 "$T/jreader.py" "$T/journal" "$T/jready" & r=\$!
for _ in \$(seq 100); do [ -e "$T/jready" ] && break; sleep 0.05; done
: >"$T/jerr"
JOURNAL_STREAM=\$(stat -c '%d:%i' "$T/jerr") "$B/shigusad" -m "$T/m.shg" -p 0 \
    --set state_dir="$T/jstate" --set log_requests=true 2>>"$T/jerr" & d=\$!
port=
for _ in \$(seq 200); do
    port=\$(sed -n 's/.*"MESSAGE": "serving model .* port \([0-9]*\)".*/\1/p' "$T/journal" | head -n 1)
    [ -n "\$port" ] && break
    sleep 0.05
done
if [ -n "\$port" ]; then
    curl -s -o /dev/null -H 'X-Request-Id: jr-1' "http://127.0.0.1:\$port/v1/synthesize?labels=g+1"
    curl -s -o /dev/null -H 'X-Request-Id: jr-2' "http://127.0.0.1:\$port/v1/synthesize?labels=g+nope"
    sleep 0.3
fi
kill \$d; wait \$d; echo "exit \$?" >"$T/jexit"
kill \$r
EOF
    unshare -m sh "$T/jrun.sh"
    rc=$?
    [ "$rc" -eq 3 ] && return 3
    python3 - "$T/journal" <<'EOF' >"$T/jcheck"
import json, sys
lines = [json.loads(l) for l in open(sys.argv[1])]
def find(rid):
    return [l for l in lines if l.get("REQUEST_ID") == rid]
a, b = find("jr-1"), find("jr-2")
ok = (len(a) == 1 and a[0]["PRIORITY"] == "6" and a[0]["HTTP_STATUS"] == "200"
      and a[0]["ROUTE"] == "/v1/synthesize" and a[0]["SYSLOG_IDENTIFIER"] == "shigusad"
      and float(a[0]["DURATION_MS"]) > 0 and a[0]["MESSAGE"].startswith("GET /v1/synthesize 200 ")
      and "request=" not in a[0]["MESSAGE"]
      and len(b) == 1 and b[0]["PRIORITY"] == "5" and b[0]["HTTP_STATUS"] == "422"
      and "'nope'" in b[0]["REASON"] and b[0]["REASON"].startswith("unknown-label: "))
start = [l for l in lines if l.get("MESSAGE", "").startswith("serving model")]
print("fields" if ok else "no", "start" if start and "REQUEST_ID" not in start[0] else "no-start",
      len(lines))
EOF
    return 0
}
if [ "$(id -u)" -ne 0 ] || ! command -v unshare >/dev/null || ! unshare -m true 2>/dev/null; then
    skip=$((skip + 1))
    echo "skip observe.journal_fields: needs root and unshare -m for a private /run (not here)"
else
    journal_test
    jr=$?
    if [ "$jr" -eq 3 ]; then
        skip=$((skip + 1))
        echo "skip observe.journal_fields: cannot mount a tmpfs over /run in a mount namespace"
    else
        read -r fields start n <"$T/jcheck"
        [ "$fields" = fields ] && ok "journal_fields($n datagrams)" ||
            bad "journal_fields: $(cat "$T/jcheck"); $(grep jr- "$T/journal")"
        [ "$start" = start ] && ok journal_startup_line || bad journal_startup_line
        # nothing went to stderr but what the journal could not take
        if ! grep -q 'jr-' "$T/jerr" && grep -q 'exit 0' "$T/jexit"; then ok journal_not_stderr; else
            bad "journal_not_stderr: $(cat "$T/jerr" "$T/jexit")"; fi
    fi
fi

# without JOURNAL_STREAM, or with one naming another file than stderr (a
# redirect in between): plain lines
grep -q '^<6>serving model' "$T/log" && ok plain_lines_without_journal_stream ||
    bad plain_lines_without_journal_stream
JOURNAL_STREAM=$(stat -c '%d:%i' "$T/token")
export JOURNAL_STREAM
du_serve
unset JOURNAL_STREAM
curl -s -o /dev/null -H 'X-Request-Id: plain-1' "$U/nope"
sleep 0.2
grep -q '^<5>GET /nope 404 .* request=plain-1$' "$T/log" && ok plain_lines_when_stream_is_another ||
    bad "plain_lines_when_stream_is_another: $(cat "$T/log")"

du_finish
