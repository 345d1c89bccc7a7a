#!/bin/sh
# test_stream.sh - streamed answers over HTTP (docs/daemon.md "Streams"),
# with the real daemon on the shipped default model, python3's http.client
# and curl as the clients:
#   - ndjson: a head line naming the frames (as X-Frames says), every frame
#     in order, an end line; chunked, unbuffered through a proxy
#     (X-Accel-Buffering: no); the Accept header picks it;
#   - 1 000 labels: the first frame arrives before 5 % of the whole
#     request's time (both measured here), every frame within 0.05 degrees
#     of the whole answer's (contact check on), no frame missing;
#   - sse over GET, f32-stream's header; a bad request is still a 4xx;
#   - a slow reader holds the daemon's memory to the stream's bound, and
#     clients that go away mid-stream leave it serving;
#   - timed labels streamed: the stroke lands on its frame; the dialogue
#     agent of docs/daemon.md (scripts/dialogue-demo.py) plays its words;
#   - a live session: three appends and a replacement in one continuous
#     stream on the clock, joins without a jerk, idle beats; one reader, a
#     bounded number, a timeout.
# Run by scripts/run-tests.sh.
set -u
. tests/daemon_util.shinc
pass=0
fail=0
ok() { pass=$((pass + 1)); echo "ok   stream.$1"; }
bad() { fail=$((fail + 1)); echo "FAIL stream.$1"; }
# the shipped default model (SHG_MODEL: another, e.g. the main build's
# under the sanitizers, which do not train their own)
if ! cp "${SHG_MODEL:-$B/default.shg}" "$T/m.shg"; then
    bad "setup: no ${SHG_MODEL:-$B/default.shg} (make model)"
    echo "$pass passed, $fail failed"
    exit 1
fi
head -c 24 /dev/urandom | base64 >"$T/token"
# the whole answer of 1 000 labels takes 1.5 s here, far more under the
# sanitizers: a deadline that lets it finish
du_serve --set job_timeout_ms=300000

# the python client: POST or GET, the lines with their arrival times
cat >"$T/client.py" <<'EOF'
import http.client, json, sys, time, urllib.parse
url = urllib.parse.urlsplit(sys.argv[1])
method, body, accept = sys.argv[2], sys.argv[3] if len(sys.argv) > 3 else "", \
    sys.argv[4] if len(sys.argv) > 4 else "*/*"
c = http.client.HTTPConnection(url.hostname, url.port, timeout=120)
t0 = time.monotonic()
c.request(method, url.path + ("?" + url.query if url.query else ""),
          body=body.encode() if body else None,
          headers={"Content-Type": "application/json", "Accept": accept})
r = c.getresponse()
first = None
lines = []
while True:
    line = r.readline()
    if not line:
        break
    if first is None and line.startswith(b'{"frame"'):
        first = time.monotonic() - t0
    lines.append(line)
total = time.monotonic() - t0
json.dump({"status": r.status, "headers": {k.lower(): v for k, v in r.getheaders()},
           "first": first, "total": total,
           "lines": [l.decode() for l in lines]}, sys.stdout)
EOF

labels=$(python3 -c '
import random
r = random.Random(7)
L = "g c p 1 3 4 point ok rest v".split()
print(" ".join(r.choice(L) for _ in range(1000)))')
python3 "$T/client.py" "$U/v1/synthesize" POST "{\"labels\": \"$labels\", \"format\": \"json\"}" \
    >"$T/whole.json"
python3 "$T/client.py" "$U/v1/synthesize" POST "{\"labels\": \"$labels\"}" application/x-ndjson \
    >"$T/stream.json"
python3 - "$T/whole.json" "$T/stream.json" >"$T/cmp" <<'EOF'
import json, sys
w = json.load(open(sys.argv[1]))
s = json.load(open(sys.argv[2]))
whole = json.loads("".join(w["lines"]))
lines = [json.loads(l) for l in s["lines"]]
head, frames, end = lines[0], lines[1:-1], lines[-1]
h = s["headers"]
n = whole["frames"]
print("format", h.get("content-type") == "application/x-ndjson" and
      h.get("transfer-encoding") == "chunked" and h.get("x-accel-buffering") == "no" and
      h.get("x-frames") == str(n) and h.get("x-frame-rate") == "30" and
      w["headers"].get("x-frames") == str(n), h)
print("order", head["frames"] == n and end.get("end") is True and end["frames"] == n and
      [f["frame"] for f in frames] == list(range(n)) and
      all(len(f["angles"]) == 45 for f in frames) and head["segments"] == whole["segments"],
      "%d frames of %d" % (len(frames), n))
ratio = s["first"] / w["total"]
print("first_frame", ratio < 0.05,
      "first frame after %.1f ms, the whole request %.0f ms: %.4f" % (s["first"] * 1e3,
                                                                   w["total"] * 1e3, ratio))
over = worst = 0
for f, a in zip(frames, whole["angles"]):
    d = max(abs(x - y) for x, y in zip(f["angles"], a))
    worst = max(worst, d)
    over += d > 0.05
print("angles", over == 0 and len(frames) == n,
      "%d of %d frames more than 0.05 deg from the whole answer (largest %.2f)" % (over, n, worst))
EOF
[ -s "$T/cmp" ] || bad "ndjson: no comparison ($(head -c 300 "$T/whole.json"))"
while read -r name good detail; do
    if [ "$good" = True ]; then ok "ndjson_$name: $detail"; else bad "ndjson_$name: $detail"; fi
done <"$T/cmp"

# sse over GET (EventSource cannot POST), chosen by Accept; f32-stream
python3 "$T/client.py" "$U/v1/synthesize?labels=g+1+c+p" GET "" text/event-stream >"$T/sse.json"
python3 - "$T/sse.json" >"$T/cmp" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
text = "".join(s["lines"])
events = [e for e in text.split("\n\n") if e.strip()]
meta = json.loads(events[0].split("data: ", 1)[1])
frames = [json.loads(e[len("data: "):]) for e in events[1:-1]]
print(s["headers"].get("content-type") == "text/event-stream" and
      events[0].startswith("event: meta\n") and events[-1].startswith("event: end\n") and
      [f["frame"] for f in frames] == list(range(meta["frames"])),
      "%d events, %d frames" % (len(events), meta["frames"]))
EOF
read -r good detail <"$T/cmp"
if [ "$good" = True ]; then ok "sse_get: $detail"; else bad "sse_get: $detail"; fi
curl -s -D "$T/h" -o "$T/f32" -H 'Content-Type: application/json' \
    -d '{"labels": "g c p", "format": "f32-stream"}' "$U/v1/synthesize"
good=$(python3 - "$T/f32" "$T/h" <<'EOF'
import struct, sys
b = open(sys.argv[1], "rb").read()
h = open(sys.argv[2]).read().lower()
magic, ver, frames, chans = b[:4], *struct.unpack("<III", b[4:16])
fps, = struct.unpack("<f", b[16:20])
print(magic == b"SHGF" and ver == 1 and chans == 45 and fps == 30 and
      len(b) == 20 + frames * 45 * 4 and ("x-frames: %d" % frames) in h, frames)
EOF
)
case $good in True*) ok "f32_stream: ${good#True }" ;; *) bad "f32_stream: $good" ;; esac

# a bad request is a problem, not a 200 stream
code=$(curl -s -o "$T/body" -w '%{http_code}' -H 'Content-Type: application/json' \
    -H 'Accept: application/x-ndjson' -d '{"labels": "g wave"}' "$U/v1/synthesize")
if [ "$code" = 422 ] && grep -q 'unknown-label\|invalid-labels' "$T/body"; then
    ok "bad_request_422"
else
    bad "bad_request_422: $code $(cat "$T/body")"
fi

# a slow reader: the daemon's memory stays bounded by one contact window
# (the stream holds at most 512 frames of it and its margins: +13 MB here
# however long the request, docs/synthesis.md "Streaming"; the whole
# answer of these labels is 23 MB of JSON and 90 MB of frames)
rss() { sed -n 's/^VmRSS:[[:space:]]*\([0-9]*\).*/\1/p' "/proc/$pid/status"; }
du_serve --set job_timeout_ms=300000 # a fresh daemon: nothing of the whole answers above in its heap
curl -s -o /dev/null "$U/v1/synthesize?labels=g+p&format=ndjson"
before=$(rss)
curl -s -o /dev/null --limit-rate 300k -H 'Content-Type: application/json' \
    -d "{\"labels\": \"$labels\", \"format\": \"ndjson\"}" "$U/v1/synthesize" &
cpid=$!
most=0
for _ in $(seq 20); do
    sleep 0.2
    r=$(rss)
    [ "$r" -gt "$most" ] && most=$r
done
kill "$cpid" 2>/dev/null
wait "$cpid" 2>/dev/null
grow=$(((most - before) / 1024))
# the same labels as one answer, for comparison
curl -s -o /dev/null -H 'Content-Type: application/json' \
    -d "{\"labels\": \"$labels\", \"format\": \"json\"}" "$U/v1/synthesize"
whole=$((($(rss) - before) / 1024))
# (relative, so that it holds under the sanitizers' shadow memory too)
if [ "$grow" -lt 48 ] && [ $((grow * 4)) -lt "$whole" ]; then
    ok "slow_reader_bounded: +$grow MB streamed, +$whole MB for the whole answer"
else
    bad "slow_reader_bounded: +$grow MB streamed, +$whole MB for the whole answer"
fi

# clients that go away mid-stream
for i in 1 2 3 4 5 6; do
    curl -s -o /dev/null --max-time 0.$i -H 'Content-Type: application/json' \
        -d "{\"labels\": \"$labels\", \"format\": \"ndjson\"}" "$U/v1/synthesize"
done
sleep 1
if [ "$(curl -s -o /dev/null -w '%{http_code}' "$U/healthz")" = 200 ] &&
    [ "$(curl -s -o /dev/null -w '%{http_code}' "$U/v1/synthesize?labels=g+p&format=ndjson")" = 200 ] &&
    kill -0 "$pid"; then
    ok "clients_gone_still_serving"
else
    bad "clients_gone_still_serving"
fi

# timed labels streamed: the hold of p begins on its stroke (3.0 s, frame 90)
python3 "$T/client.py" "$U/v1/synthesize" POST \
    '{"labels": ["rest", {"label": "p", "stroke": 3.0}, {"label": "g", "start": 6.0, "end": 7.5}, "rest"], "format": "ndjson"}' \
    >"$T/timed.json"
good=$(python3 - "$T/timed.json" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
head = json.loads(s["lines"][0])
segs = {g.get("index"): g for g in head["segments"] if "index" in g}
p, g = segs[1], segs[2]
print(abs(p["stroke"] - 3.0) <= 1 / 30 and g["first"] == 180 and g["last"] == 224 and
      len(s["lines"]) == head["frames"] + 2, p["stroke"], g["first"], g["last"])
EOF
)
case $good in True*) ok "timed_stroke: ${good#True }" ;; *) bad "timed_stroke: $good" ;; esac

# the dialogue agent of docs/daemon.md: word times to strokes, streamed, played
if python3 scripts/dialogue-demo.py "$U" >"$T/demo" 2>&1 && grep -q ', 0 late, 0 strokes off' "$T/demo"; then
    ok "dialogue_demo: $(tail -n 1 "$T/demo")"
else
    bad "dialogue_demo: $(tail -n 3 "$T/demo" | tr '\n' ' ')"
fi

# ---- live sessions ------------------------------------------------------
# one continuous stream on the clock: three appends, one replacement; no
# token is needed (the daemon has one); frames numbered without a gap, at
# 30 per second; no joint's second difference above 15 deg/frame^2 (one
# request's own motion stays under 10)
du_serve --set session_timeout_s=2 --set max_sessions=2 --set job_timeout_ms=300000
cat >"$T/session.py" <<'EOF'
import http.client, json, sys, threading, time, urllib.parse
U = urllib.parse.urlsplit(sys.argv[1])
def call(method, path, body=None):
    c = http.client.HTTPConnection(U.hostname, U.port, timeout=30)
    c.request(method, path, body=json.dumps(body) if body is not None else None,
              headers={"Content-Type": "application/json"})
    r = c.getresponse()
    return r.status, r.read()
st, b = call("POST", "/v1/sessions", {"labels": "rest point"})
sid = json.loads(b)["id"]
lines, times = [], []
def read():
    c = http.client.HTTPConnection(U.hostname, U.port, timeout=60)
    c.request("GET", "/v1/sessions/" + sid, headers={"Accept": "application/x-ndjson"})
    r = c.getresponse()
    lines.append(r.status)
    times.append(time.monotonic())
    while True:
        l = r.readline()
        if not l:
            break
        lines.append(json.loads(l))
        times.append(time.monotonic())
t0 = time.monotonic()
t = threading.Thread(target=read)
t.start()
time.sleep(1.5)
second = call("GET", "/v1/sessions/" + sid)[0]     # a second reader: 409
a1 = call("POST", "/v1/sessions/" + sid, {"labels": "ok 3"})[0]
time.sleep(1.0)
a2 = call("POST", "/v1/sessions/" + sid, {"labels": "v"})[0]
time.sleep(2.3)
r1 = call("POST", "/v1/sessions/" + sid + "?replace=true", {"labels": "g"})[0]
time.sleep(1.5)
a3 = call("POST", "/v1/sessions/" + sid, {"labels": ["c", {"label": "4", "duration": 1.2}]})[0]
time.sleep(7)                                     # played out: the hand rests, beats
d = call("DELETE", "/v1/sessions/" + sid)[0]
t.join(10)
gone = call("POST", "/v1/sessions/" + sid, {"labels": "g"})[0]
frames = [(times[i], l) for i, l in enumerate(lines) if isinstance(l, dict) and "angles" in l]
A = [f["angles"] for _, f in frames]
worst = max((abs(A[i + 1][c] - 2 * A[i][c] + A[i - 1][c]), i) for i in range(1, len(A) - 1)
            for c in range(45))
# on the clock: frame k arrives no more than the lead before k/30 s after the first
tf = frames[0][0]
ahead = max(f["frame"] / 30.0 - (tm - tf) for tm, f in frames)
beats = sum(1 for l in lines[1:] if isinstance(l, dict) and l.get("idle"))
end = lines[-1] if lines and isinstance(lines[-1], dict) else {}
print("status", lines[0] == 200 and second == 409 and [a1, a2, r1, a3] == [202] * 4 and d == 204
      and gone == 404, lines[0], second, a1, a2, r1, a3, d, gone)
print("continuous", [f["frame"] for _, f in frames] == list(range(len(frames))) and
      end.get("end") is True and end.get("frames") == len(frames), len(frames), "frames")
print("smooth_joins", worst[0] <= 15, "largest second difference %.1f deg/frame^2 at frame %d"
      % worst)
print("on_the_clock", ahead < 0.6 and beats >= 2,
      "at most %.2f s ahead of the clock; %d idle beats" % (ahead, beats))
EOF
python3 "$T/session.py" "$U" >"$T/cmp" 2>"$T/err" || cat "$T/err"
while read -r name good detail; do
    if [ "$good" = True ]; then ok "session_$name: $detail"; else bad "session_$name: $detail"; fi
done <"$T/cmp"
[ -s "$T/cmp" ] || bad "session: $(tail -3 "$T/err")"

# bounded: max_sessions, then 503; an unread session ends after
# session_timeout_s (404 after)
s1=$(curl -s -H 'Content-Type: application/json' -d '{}' "$U/v1/sessions" | sed -n 's/.*"id":"\([0-9a-f]*\)".*/\1/p')
s2=$(curl -s -o /dev/null -w '%{http_code}' -H 'Content-Type: application/json' -d '{}' "$U/v1/sessions")
s3=$(curl -s -o "$T/body" -w '%{http_code}' -H 'Content-Type: application/json' -d '{}' "$U/v1/sessions")
if [ -n "$s1" ] && [ "$s2" = 201 ] && [ "$s3" = 503 ] && grep -q max_sessions "$T/body"; then
    ok "sessions_bounded"
else
    bad "sessions_bounded: $s1 $s2 $s3 $(cat "$T/body")"
fi
sleep 3.5
c=$(curl -s -o /dev/null -w '%{http_code}' "$U/v1/sessions/$s1")
c2=$(curl -s -o /dev/null -w '%{http_code}' -H 'Content-Type: application/json' -d '{}' "$U/v1/sessions")
if [ "$c" = 404 ] && [ "$c2" = 201 ]; then ok "session_timeout"; else bad "session_timeout: $c $c2"; fi
c=$(curl -s -o "$T/body" -w '%{http_code}' -H 'Content-Type: application/json' \
    -d '{"labels": "g wave"}' "$U/v1/sessions")
if [ "$c" = 422 ]; then ok "session_bad_labels_422"; else bad "session_bad_labels_422: $c"; fi

du_finish
