#!/bin/sh
# test_http.sh - HTTP details a client trips over, with curl against the
# real daemon: X-Model-Version exactly once, HEAD on every GET route, the
# status of a request refused before its body is read (100 uploads without
# a token), and the CORS headers a browser needs to read X-Model-Version.
# Run by scripts/run-tests.sh (SHG_BUILD names the build directory).
set -u
. tests/daemon_util.shinc
pass=0
fail=0
ok() { pass=$((pass + 1)); echo "ok   http.$1"; }
bad() { fail=$((fail + 1)); echo "FAIL http.$1"; }
du_start --set cors_origins=http://app.example

# X-Model-Version exactly once: computed, cached, and in other formats
for q in 'labels=g+1+c' 'labels=g+1+c' 'labels=g+p&format=csv'; do
    curl -s -D "$T/h" -o /dev/null "$U/v1/synthesize?$q"
    n=$(grep -ci '^x-model-version:' "$T/h")
    if [ "$n" -eq 1 ]; then ok "model_version_once($q)"; else bad "model_version_once($q): $n"; fi
done
curl -s -D "$T/h" -o /dev/null -H 'Content-Type: application/json' -d '{"labels":"g c"}' "$U/v1/synthesize"
n=$(grep -ci '^x-model-version:' "$T/h")
[ "$n" -eq 1 ] && ok model_version_once_post || bad "model_version_once_post: $n"

# HEAD answers like GET without a body, on every GET route (with the
# token: the corpus is behind it)
A="Authorization: Bearer $(cat "$T/token")"
for path in /v1/synthesize?labels=g+c /v1/model /v1/recordings /healthz /readyz /metrics /; do
    get=$(curl -s -H "$A" -o "$T/body" -w '%{http_code} %{size_download}' "$U$path")
    head=$(curl -s -H "$A" -I -o "$T/hh" -w '%{http_code} %{size_download}' "$U$path")
    glen=$(grep -i '^content-length:' "$T/hh" | tr -dc 0-9)
    blen=$(wc -c <"$T/body")
    # /metrics counts the requests themselves, so only the status is compared there
    if [ "${get%% *}" = 200 ] && [ "$head" = "200 0" ] &&
        { [ "$path" = /metrics ] || [ "$glen" = "$blen" ]; }; then
        ok "head($path)"
    else
        bad "head($path): GET '$get' HEAD '$head' length '$glen' vs $blen"
    fi
done

# an upload refused before its body is read still gets its status: 100
# tries of a 4 MB body without Expect (the client sends it at once), three
# clients at a time (the old code lost 12 of 180 answers this way: curl 55)
python3 -c 'import sys; sys.stdout.write("{\"pad\": \"" + "x" * 4000000 + "\"}")' >"$T/big.json"
clients=
for k in 1 2 3; do
    (
        for i in $(seq 34); do
            [ "$k" -eq 3 ] && [ "$i" -gt 32 ] && break # 34 + 34 + 32 = 100
            code=$(curl -s -o /dev/null -w '%{http_code}' -H 'Content-Type: application/json' \
                -H 'Expect:' --data-binary @"$T/big.json" "$U/v1/recordings")
            rc=$?
            [ "$rc" -ne 0 ] || [ "$code" != 401 ] && echo "  client $k try $i: curl exit $rc, status $code"
        done
    ) >"$T/early.$k" &
    clients="$clients $!"
done
# shellcheck disable=SC2086
wait $clients
bad401=$(cat "$T"/early.* | grep -c 'curl exit')
cat "$T"/early.*
[ "$bad401" -eq 0 ] && ok early_401_always_answered || bad "early_401_always_answered ($bad401 of 100)"
# with Expect: 100-continue (curl's default for large bodies) the answer comes before the body
python3 -c 'import sys; sys.stdout.write("{\"pad\": \"" + "x" * 2000000 + "\"}")' >"$T/huge.json"
code=$(curl -s -o /dev/null -w '%{http_code}' -H 'Content-Type: application/json' \
    -H 'Expect: 100-continue' --data-binary @"$T/huge.json" "$U/v1/recordings")
[ "$code" = 401 ] && ok early_401_expect_continue || bad "early_401_expect_continue: $code"
# and the daemon still serves
code=$(curl -s -o /dev/null -w '%{http_code}' "$U/healthz")
[ "$code" = 200 ] && ok serves_after || bad "serves_after: $code"

# motion (#10): a continued request continues from the client's last frame
# (its first frame the pose + velocity / fps, the pose not repeated); the
# same seed gives the same bytes (and a second call is not a stale cache
# hit of another seed); a pose outside the limits is a 422 naming the angle
post() { curl -s -o "$T/$1" -w '%{http_code}' -H 'Content-Type: application/json' -d "$2" "$U/v1/synthesize"; }
code=$(post a.json '{"labels":"g 1 c"}')
python3 - "$T/a.json" >"$T/cont.json" <<'PY'
import json, sys
f = json.load(open(sys.argv[1]))["angles"]
fps = 30.0
vel = [(a - b) * fps for a, b in zip(f[-1], f[-2])]
print(json.dumps({"labels": "p 4", "start_pose": f[-1], "start_velocity": vel, "precision": 6}))
PY
code2=$(post b.json "$(cat "$T/cont.json")")
if [ "$code" = 200 ] && [ "$code2" = 200 ] && python3 - "$T/a.json" "$T/b.json" <<'PY'
import json, sys
a = json.load(open(sys.argv[1]))["angles"]
b = json.load(open(sys.argv[2]))["angles"]
step = [2 * x - y for x, y in zip(a[-1], a[-2])]  # the pose + velocity / fps
d = max(abs(x - y) for x, y in zip(step, b[0]))
sys.exit(0 if d < 2e-3 else 1)  # the first request printed 4 decimals
PY
then ok continued_request_continues_the_pose; else bad "continued_request_continues_the_pose: $code $code2"; fi
for s in 5 5 6; do post "v$s.$(date +%N).json" "{\"labels\":\"g 1 c\",\"variation\":1,\"seed\":$s}" >/dev/null; done
set -- "$T"/v5.*.json
v6=$(ls "$T"/v6.*.json)
if cmp -s "$1" "$2" && ! cmp -s "$1" "$v6"; then ok variation_same_seed_same_bytes; else bad variation_same_seed_same_bytes; fi
code=$(post bad.json '{"labels":"g","start_pose":[0,0,0,0,0,0,0,0,0,0,0,0,0,900,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0]}')
if [ "$code" = 422 ] && grep -q 'index_pip_x' "$T/bad.json" && grep -q '/start_pose/13' "$T/bad.json"; then
    ok start_pose_outside_limits_422
else
    bad "start_pose_outside_limits_422: $code $(cat "$T/bad.json")"
fi
# a start pose with the thumb inside the middle finger (the fist before
# issue 13): 422 naming the frame, the pair and the start pose; the daemon
# goes on serving
inside=$("$B/shigusa" synth -m "$T/m.shg" -f csv g 2>/dev/null | sed -n 2p |
    python3 -c 'import sys; v=sys.stdin.read().strip().split(",")[-45:]; v[0:9]=["45","-15","10","0","30","0","0","50","0"]; print(",".join(v))')
code=$(post inside.json "{\"labels\":\"p 4\",\"start_pose\":[$inside]}")
if [ "$code" = 422 ] && grep -q 'cannot be made free of interpenetration' "$T/inside.json" &&
    grep -q 'start pose is held there' "$T/inside.json" && [ "$(post ok2.json '{"labels":"g 1"}')" = 200 ]; then
    ok start_pose_inside_itself_422
else
    bad "start_pose_inside_itself_422: $code $(cat "$T/inside.json")"
fi

# the HTS label file of a request (#18)
code=$(curl -s -D "$T/h" -o "$T/lab" -w '%{http_code}' "$U/v1/synthesize?labels=g+1+c&format=lab")
if [ "$code" = 200 ] && grep -qi '^content-type: text/plain' "$T/h" && grep -q '^0 [0-9]* g-g+1/L:OFFFFT/C:OFFFFT/R:OEFFFT$' "$T/lab" &&
    [ "$(wc -l <"$T/lab")" -eq 3 ]; then
    ok format_lab
else
    bad "format_lab: $code $(head -c 200 "$T/lab")"
fi

# both hands (#33): json, csv, f32, quat answer both, each hand as it
# answers alone (the left hand's own angles); the shorter held in its last
# pose; a left start pose continues the left hand; one-hand formats and a
# left pose without both are 422
post both.json '{"labels":"g 1 c","hand":"both","left_labels":"p 4","precision":6}' >/dev/null
post left.json '{"labels":"p 4","hand":"left","precision":6}' >/dev/null
post right.json '{"labels":"g 1 c","precision":6}' >/dev/null
curl -s -D "$T/bh" -o "$T/both.csv" -H 'Content-Type: application/json' \
    -d '{"labels":"g 1 c","hand":"both","left_labels":"p 4","format":"csv","precision":6}' "$U/v1/synthesize"
curl -s -o "$T/both.f32" -H 'Content-Type: application/json' \
    -d '{"labels":"g 1 c","hand":"both","left_labels":"p 4","format":"f32"}' "$U/v1/synthesize"
curl -s -o "$T/both.quat" -H 'Content-Type: application/json' \
    -d '{"labels":"g 1 c","hand":"both","left_labels":"p 4","format":"quat","rig":"vrm"}' "$U/v1/synthesize"
python3 - "$T" >"$T/cont2.json" <<'PY'
import json, sys
l = json.load(open(sys.argv[1] + "/left.json"))["angles"]
vel = [(a - b) * 30.0 for a, b in zip(l[-1], l[-2])]
print(json.dumps({"labels": "g", "hand": "both", "left_labels": "rest", "precision": 6,
                  "left_start_pose": l[-1], "left_start_velocity": vel}))
PY
post cont2.out "$(cat "$T/cont2.json")" >/dev/null
if python3 - "$T" <<'PY'
import csv, json, struct, sys
T = sys.argv[1]
b = json.load(open(T + "/both.json"))
l = json.load(open(T + "/left.json"))["angles"]
r = json.load(open(T + "/right.json"))["angles"]
d = lambda A, B: max(abs(x - y) for fa, fb in zip(A, B) for x, y in zip(fa, fb))
rows = [[float(v) for v in row] for row in list(csv.reader(open(T + "/both.csv")))[1:]]
n = max(len(l), len(r))
f32 = open(T + "/both.f32", "rb").read()
q = json.load(open(T + "/both.quat"))
head = open(T + "/bh").read().lower()
c = json.load(open(T + "/cont2.out"))["left"]["angles"]
want = [2 * x - y for x, y in zip(l[-1], l[-2])]
ok = (d(b["left"]["angles"], l) < 1e-9 and d(b["angles"], r) < 1e-9 and
      len(rows) == n and d([x[45:] for x in rows[:len(l)]], l) < 1e-6 and
      d([x[:45] for x in rows[:len(r)]], r) < 1e-6 and
      all(x[45:] == rows[len(l) - 1][45:] for x in rows[len(l):]) and  # the shorter holds
      len(f32) == n * 90 * 4 and len(q["joints"]) == 30 and q["joints"][15].startswith("left") and
      len(q["quaternions"]) == n and len(q["quaternions"][0]) == 120 and
      "x-channels: 90" in head and ("x-frames: %d" % n) in head and
      max(abs(x - y) for x, y in zip(c[0], want)) < 1e-4)
sys.exit(0 if ok else 1)
PY
then ok both_hands_every_format; else bad both_hands_every_format; fi
c1=$(post b1.json '{"labels":"g","hand":"both","left_labels":"p","format":"bvh"}')
c2=$(post b2.json '{"labels":"g","left_start_pose":[0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0]}')
if [ "$c1" = 422 ] && grep -q 'one hand' "$T/b1.json" && [ "$c2" = 422 ] && grep -q 'left_start_pose' "$T/b2.json"; then
    ok both_hands_refusals
else
    bad "both_hands_refusals: $c1 $c2 $(cat "$T/b1.json" "$T/b2.json")"
fi

# CORS: a browser may read X-Model-Version (and Location, Retry-After)
curl -s -D "$T/h" -o /dev/null -H 'Origin: http://app.example' "$U/v1/synthesize?labels=g"
if grep -i '^access-control-expose-headers:' "$T/h" | grep -qi 'x-model-version'; then
    ok cors_expose_model_version
else
    bad cors_expose_model_version
    cat "$T/h"
fi
curl -s -D "$T/h" -o /dev/null -H 'Origin: http://other.example' "$U/v1/synthesize?labels=g"
grep -qi '^access-control-' "$T/h" && bad cors_other_origin_gets_none || ok cors_other_origin_gets_none

# a second daemon on the same port says how to pick another one
"$B/shigusad" -m "$T/m.shg" -p "$port" --set state_dir="$T/state2" >"$T/out2" 2>&1
rc=$?
if [ "$rc" -eq 1 ] && grep -q 'Address already in use; .*-p PORT (make run RUN_PORT=PORT)' "$T/out2"; then
    ok address_in_use_says_what_to_do
else
    bad "address_in_use_says_what_to_do (exit $rc)"
    cat "$T/out2"
fi

du_finish
