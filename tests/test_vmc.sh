#!/bin/sh
# test_vmc.sh - `shigusa play --vmc` against a real OSC receiver: liblo's
# oscdump (Debian liblo-tools) listening on a loopback UDP port, its lines
# stamped on arrival (#35 item 2, docs/avatar.md "A VMC receiver"):
#   - the paper request (369 frames, 12.3 s) arrives at 30 Hz within 2 %
#     measured by the arrival of its /VMC/Ext/T messages over the whole
#     span, every frame's bundle complete (15 bones, OK, T), T increasing;
#   - bone names and quaternions are the quat output's for the unity rig
#     after the handedness conversion (x, -y, -z, w), every frame, within
#     what oscdump's 6 decimals and float32 leave (2e-6); positions are the
#     bones' offsets with x turned;
#   - both hands: 30 bones a bundle, the left hand's own names and tracks;
#   - `play --from`: the frames of an ndjson stream, each at its frame's
#     time: a file (-f ndjson) at 30 Hz with the quat output's rotations,
#     and a live session of the daemon read with curl -N and piped in;
#   - a bad --vmc target is refused with the reason.
set -u
. tests/daemon_util.shinc
S="$B/shigusa"
M=${SHG_MODEL:-$B/default.shg}
pass=0
fail=0
ok() { pass=$((pass + 1)); echo "ok   vmc.$1"; }
bad() { fail=$((fail + 1)); echo "FAIL vmc.$1"; }
if ! command -v oscdump >/dev/null 2>&1; then
    echo "skip vmc: oscdump is not installed (Debian liblo-tools; scripts/install-deps.sh installs it)"
    echo "0 passed, 0 failed, 1 skipped"
    exit 0
fi
if [ ! -f "$M" ]; then
    "$S" simulate --seed 1 "$T/c" >/dev/null 2>&1 && "$S" train --quiet --corpus "$T/c/train" -o "$T/m.shg" ||
        { bad setup; echo "$pass passed, $fail failed"; exit 1; }
    M="$T/m.shg"
fi

# receive NAME PLAY ARGS...: oscdump on a free port, every line stamped
# with its arrival (monotonic seconds) into $T/NAME.osc, while shigusa play
# sends to it; with PLAY ARGS "-c COMMAND", COMMAND runs in sh with
# $VMC_TARGET set instead
receive() {
    name=$1
    shift
    python3 - "$T/$name.osc" "$S" "$@" <<'PY'
import os, socket, subprocess, sys, threading, time
out, shigusa, args = sys.argv[1], sys.argv[2], sys.argv[3:]
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind(("127.0.0.1", 0))
port = s.getsockname()[1]
s.close()
dump = subprocess.Popen(["oscdump", "-L", str(port)], stdout=subprocess.PIPE, text=True)
lines = []
def read():
    for line in dump.stdout:
        lines.append("%.6f %s" % (time.monotonic(), line.rstrip("\n")))
th = threading.Thread(target=read, daemon=True)
th.start()
time.sleep(0.5)  # oscdump binds its port
if args[0] == "-c":
    rc = subprocess.call(["sh", "-c", args[1]], env=dict(os.environ, VMC_TARGET="127.0.0.1:%d" % port))
else:
    rc = subprocess.call([shigusa, "play", "--vmc", "127.0.0.1:%d" % port] + args)
time.sleep(0.3)
dump.terminate()
dump.wait()
th.join(2)
open(out, "w").write("\n".join(lines) + "\n")
sys.exit(rc)
PY
}

# frames of NAME.osc against a quat answer Q (JSON): prints the measures,
# fails past the bounds
check() {
    python3 - "$T/$1.osc" "$2" "$3" <<'PY'
import json, sys
lines, q, nbones = open(sys.argv[1]).read().split("\n"), json.load(open(sys.argv[2])), int(sys.argv[3])
frames, cur, bad = [], [], []
for l in lines:
    if not l.strip():
        continue
    stamp, _tt, path, types, *vals = l.split(" ")
    if path == "/VMC/Ext/Bone/Pos":
        cur.append((vals[0].strip('"'), [float(v) for v in vals[1:]]))
    elif path == "/VMC/Ext/OK":
        ok_seen = vals == ["1"]
    elif path == "/VMC/Ext/T":
        frames.append((float(stamp), float(vals[0]), cur, ok_seen))
        cur = []
n = len(frames)
assert q.get("joints") is None or n == q["frames"], "%d bundles for %d frames" % (n, q["frames"])
span = frames[-1][0] - frames[0][0]
rate = (n - 1) / span
late = max(abs(f[0] - frames[0][0] - k / 30.0) for k, f in enumerate(frames))
tvals = [f[1] for f in frames]
complete = all(len(f[2]) == nbones and f[3] for f in frames)
if q.get("joints") is None:  # a live session: its own frames, not a quat answer to compare
    moving = sum(1 for a, b in zip(frames, frames[1:]) if a[2][4][1][3:] != b[2][4][1][3:])
    print("  %d bundles over %.3f s: %.3f Hz (%.2f %% from 30), worst arrival %.1f ms from its slot, "
          "%d frames with the index moving, bundles %s"
          % (n, span, rate, 100 * abs(rate - 30) / 30, 1000 * late, moving, "complete" if complete else "INCOMPLETE"))
    sys.exit(0 if abs(rate - 30) / 30 <= 0.02 and complete and moving > 30 and n == q["frames"] else 1)
names_ok = all([b[0] for b in f[2]] == q["joints"] for f in frames)
dq = 0.0
for k, f in enumerate(frames):
    row = q["quaternions"][k]
    for j, (name, v) in enumerate(f[2]):
        x, y, z, w = row[4 * j:4 * j + 4]
        want = [x, -y, -z, w]
        dq = max(dq, min(max(abs(a - b) for a, b in zip(v[3:], want)),
                         max(abs(a + b) for a, b in zip(v[3:], want))))
print("  %d bundles over %.3f s: %.3f Hz (%.2f %% from 30), worst arrival %.1f ms from its slot, "
      "T %.3f..%.3f, quaternions within %.2g of the quat output, names %s, bundles %s"
      % (n, span, rate, 100 * abs(rate - 30) / 30, 1000 * late, tvals[0], tvals[-1], dq,
         "equal" if names_ok else "DIFFER", "complete" if complete else "INCOMPLETE"))
good = (abs(rate - 30) / 30 <= 0.02 and all(b > a for a, b in zip(tvals, tvals[1:])) and names_ok
        and complete and dq < 2e-6 and (span >= 10 or n < 300))
sys.exit(0 if good else 1)
PY
}

"$S" synth -m "$M" -f quat -p 9 --rig unity -o "$T/paper.q.json" g 1 c 3 4 p 2>/dev/null
if receive paper -m "$M" g 1 c 3 4 p 2>"$T/paper.err"; then ok play_exits_0; else bad "play_exits_0: $(cat "$T/paper.err")"; fi
if check paper "$T/paper.q.json" 15; then ok paper_30hz_quat_equal; else bad paper_30hz_quat_equal; fi
# positions: each bone's offset from its parent, x turned (unity.rig's axes are glTF's)
if python3 - "$T/paper.osc" <<'PY'
import sys
for l in open(sys.argv[1]):
    p = l.split(" ")
    if len(p) > 4 and p[2] == "/VMC/Ext/Bone/Pos" and p[4] == '"RightIndexProximal"':
        x, y, z = (float(v) for v in p[5:8])
        print("  RightIndexProximal at (%g, %g, %g) m from RightHand" % (x, y, z))
        sys.exit(0 if x > 0.05 and abs(y) < 0.01 else 1)  # the right hand's fingers along Unity's +X
sys.exit(1)
PY
then ok positions_in_unity_axes; else bad positions_in_unity_axes; fi

"$S" synth -m "$M" -f quat -p 9 --rig unity --hand both --left-labels "p 4" -o "$T/both.q.json" g 2>/dev/null
receive both -m "$M" --hand both --left-labels "p 4" g 2>"$T/both.err"
if check both "$T/both.q.json" 30 && grep -q '"LeftIndexProximal"' "$T/both.osc"; then ok both_hands; else bad "both_hands: $(cat "$T/both.err")"; fi

# --from: an ndjson file of the same request, each frame at its time
"$S" synth -m "$M" -f ndjson -p 9 -o "$T/paper.ndjson" g 1 c 3 4 p 2>/dev/null
receive file --from "$T/paper.ndjson" 2>"$T/file.err"
if check file "$T/paper.q.json" 15; then ok from_file_30hz_quat_equal; else bad "from_file_30hz_quat_equal: $(cat "$T/file.err")"; fi

# --from -: a live session of the daemon (frames on its clock), read with curl
[ "$M" = "$T/m.shg" ] || cp "$M" "$T/m.shg"
head -c 24 /dev/urandom | base64 >"$T/token"
du_serve
sess=$(curl -s -H 'Content-Type: application/json' -d '{"labels":"g 1 c"}' "$U/v1/sessions")
id=$(printf '%s' "$sess" | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])' 2>/dev/null)
if [ -n "$id" ]; then
    # the session plays g 1 c (6.2 s) and rests; it is ended after 8 s
    (sleep 8; curl -s -X DELETE "$U/v1/sessions/$id" >/dev/null) &
    ender=$!
    receive session -c "curl -sN $U/v1/sessions/$id | tee $T/session.ndjson | $S play --vmc \$VMC_TARGET --from -" \
        2>"$T/session.err"
    wait "$ender"
    frames=$(grep -c '"angles"' "$T/session.ndjson")
    printf '{"frames": %d}\n' "$frames" >"$T/session.q.json"
    if [ "$frames" -gt 150 ] && check session "$T/session.q.json" 15; then ok from_live_session; else bad "from_live_session: $frames frames $(cat "$T/session.err")"; fi
else
    bad "from_live_session: POST /v1/sessions answered $sess"
fi
kill "$pid" 2>/dev/null
wait "$pid" 2>/dev/null
pid=

"$S" play --vmc nowhere -m "$M" g >/dev/null 2>"$T/e1"
rc=$?
if [ "$rc" -ne 0 ] && grep -q 'HOST:PORT' "$T/e1"; then ok bad_target_refused; else bad "bad_target_refused: $rc $(cat "$T/e1")"; fi
"$S" play -m "$M" g >/dev/null 2>"$T/e2"
rc=$?
if [ "$rc" = 2 ] && grep -q -- '--vmc' "$T/e2"; then ok vmc_required; else bad "vmc_required: $rc $(cat "$T/e2")"; fi
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
