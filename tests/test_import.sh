#!/bin/sh
# test_import.sh - a user's own capture, as docs/import.md tells it: a
# Mixamo-style BVH (written by `shigusa synth --rig mixamo`) and an
# Audacity label file become a model in two commands, over the CLI
# (shigusa import, shigusa train) and over REST (POST /v1/recordings as
# multipart/form-data, POST /v1/train); the errors a user meets; and the
# real recordings of ../shared/data/real when present (skipped otherwise).
# Run by scripts/run-tests.sh.
set -u
. tests/daemon_util.shinc
S="$B/shigusa"
pass=0
fail=0
skip=0
ok() { pass=$((pass + 1)); echo "ok   import.$1"; }
bad() { fail=$((fail + 1)); echo "FAIL import.$1"; }
du_start # a daemon on $U with the token in $T/token

# a capture: the default model's g 1 c 3 4 p, three times (one instance of
# each is too little to tell g from 1: training refuses such a model), as a
# Mixamo BVH at 60 fps (frames doubled by the writer's own rate, 6
# decimals), and its
# labels as Audacity writes them.  The take comes from a model of the
# shape protocol, which knows every state of 4's thumb: $T/m.shg (the six
# shapes) never saw it, plays 4 with p's thumb, and whether three such
# takes tell 4 from p then turned on hundredths of a degree (#34)
TAKE="g 1 c 3 4 p g 1 c 3 4 p g 1 c 3 4 p"
"$S" train --quiet --corpus "$T/c/protocol" -o "$T/protocol.shg" || bad protocol_model
"$S" synth -m "$T/protocol.shg" -f json $TAKE >"$T/take.json" 2>/dev/null
"$S" synth -m "$T/protocol.shg" -f bvh -p 6 --rig mixamo --units cm $TAKE >"$T/take.bvh" 2>/dev/null
python3 - "$T/take.json" >"$T/take.txt" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
for s in j["segments"]:
    print("%.6f\t%.6f\t%s" % (s["first"] / j["fps"], (s["last"] + 1) / j["fps"], s["label"]))
PY

# the CLI: two commands
mkdir -p "$T/corpus"
if "$S" import --labels "$T/take.txt" "$T/take.bvh" -o "$T/corpus/take.json" 2>"$T/imp.err" &&
    "$S" train --quiet --corpus "$T/corpus" -o "$T/mine.shg" 2>"$T/train.err"; then
    ok cli_import_then_train
else
    bad cli_import_then_train
    cat "$T/imp.err" "$T/train.err"
fi
if python3 - "$T/take.json" "$T/corpus/take.json" <<'PY'; then ok cli_import_is_the_take; else bad cli_import_is_the_take; fi
import json, sys
a = json.load(open(sys.argv[1]))
b = json.load(open(sys.argv[2]))
d = max(abs(x - y) for fa, fb in zip(a["angles"], b["frames"]) for x, y in zip(fa, fb))
labels = [s["label"] for s in b["labels"]]
print("  imported %d frames, labels %s, largest difference %.4f degrees" % (len(b["frames"]), " ".join(labels), d))
# the BVH's 6 decimals in the mixamo rig's frames, turned back into this
# project's: about 1e-6 degrees, amplified where X nears 90 (the thumb;
# with 4 decimals this take's thumb came back 0.44 degrees off)
sys.exit(0 if len(b["frames"]) == a["frames"] and labels == list("g1c34p") * 3 and d < 0.02 else 1)
PY
if grep -q '"thumb_cmc":"RightHandThumb1"' "$T/imp.err" && grep -q '"hand":"right"' "$T/imp.err"; then
    ok cli_reports_the_mapping
else
    bad cli_reports_the_mapping
fi
if "$S" synth -m "$T/mine.shg" g c p >/dev/null 2>&1; then ok cli_model_synthesizes; else bad cli_model_synthesizes; fi

# CLI errors name the file and the line
printf '0\t2\tg\n2.5\t12.6\tp\n' >"$T/gap.txt"
"$S" import --labels "$T/gap.txt" "$T/take.bvh" -o "$T/x.json" 2>"$T/e1"
rc=$?
if [ "$rc" = 1 ] && grep -q "gap.txt: line 2: a gap" "$T/e1" && [ ! -e "$T/x.json" ]; then
    ok cli_label_gap
else
    bad "cli_label_gap: $rc $(cat "$T/e1")"
fi
sed 's/RightHandRing/RightHandRink/g' "$T/take.bvh" >"$T/noring.bvh"
"$S" import "$T/noring.bvh" -o "$T/x.json" 2>"$T/e2"
if grep -q "noring.bvh: the right ring finger has 0 joints" "$T/e2"; then ok cli_missing_finger; else bad "cli_missing_finger: $(cat "$T/e2")"; fi
"$S" import --map /dev/null "$T/take.bvh" -o "$T/x.json" 2>"$T/e3"
if grep -q "no joint for thumb_cmc" "$T/e3"; then ok cli_empty_map; else bad "cli_empty_map: $(cat "$T/e3")"; fi
"$S" import --hand middle "$T/take.bvh" 2>"$T/e4"
[ $? = 2 ] && ok cli_bad_usage || bad cli_bad_usage
# rotations of 1e308 (#31.4): they turned into NaN angles on the way and
# were stored; every value of the 10th frame now is one
python3 - "$T/take.bvh" >"$T/poison.bvh" <<'PY'
import sys
lines = open(sys.argv[1]).read().split("\n")
m = lines.index("MOTION")
row = m + 3 + 9
lines[row] = " ".join("1e308" for _ in lines[row].split())
print("\n".join(lines), end="")
PY
"$S" import --labels "$T/take.txt" "$T/poison.bvh" -o "$T/poison.json" 2>"$T/e6"
rc=$?
if [ "$rc" = 1 ] && [ ! -e "$T/poison.json" ] && grep -q "poison.bvh" "$T/e6"; then
    ok cli_poisoned_bvh
else
    bad "cli_poisoned_bvh: exit $rc $(cat "$T/e6") $(head -c 200 "$T/poison.json" 2>/dev/null)"
fi

# glove rows through the shipped CyberGlove map
python3 - >"$T/glove.txt" <<'PY'
import math
for t in range(48):  # 2 s at 24 fps: a hand closing, radians, decimal commas
    a = -1.2 * (1 - math.cos(math.pi * t / 47)) / 2
    v = [0.0] * 22
    for c in (4, 7, 8, 11, 12, 15, 16):
        v[c] = a
    print(" : ".join(("%.6f" % x).replace(".", ",") for x in v))
PY
printf '0\t1\tp\n1\t2\tg\n' >"$T/glove-labels.txt"
if "$S" import --glove config/import/cyberglove22.glove --labels "$T/glove-labels.txt" \
    "$T/glove.txt" -o "$T/glove.json" 2>"$T/e5" &&
    python3 - "$T/glove.json" <<'PY'; then ok cli_glove; else bad cli_glove; cat "$T/e5"; fi
import json, sys
r = json.load(open(sys.argv[1]))
f = r["frames"]
ch = r.get("channels") or []
mid = 22  # middle_pip_x in the channel order
print("  glove: %d frames at %g fps, middle PIP %.1f -> %.1f degrees" % (len(f), r["fps"], f[0][mid], f[-1][mid]))
sys.exit(0 if len(f) == 59 and r["fps"] == 30 and abs(f[-1][mid] - 68.75) < 0.05 and [s["label"] for s in r["labels"]] == ["p", "g"] else 1)
PY

# REST: the same two steps with curl
AUTH="Authorization: Bearer $(cat "$T/token")"
code=$(curl -s -o "$T/r1" -w '%{http_code}' -H "$AUTH" -F bvh=@"$T/take.bvh" -F labels=@"$T/take.txt" "$U/v1/recordings")
id=$(sed -n 's/.*"id":"\([^"]*\)".*/\1/p' "$T/r1")
if [ "$code" = 201 ] && [ -n "$id" ] && grep -q '"segments":18' "$T/r1" && grep -q '"by":"names"' "$T/r1"; then
    ok rest_upload
else
    bad "rest_upload: $code $(cat "$T/r1")"
fi
curl -s -H "$AUTH" -o "$T/r2" "$U/v1/recordings/$id"
if python3 - "$T/r2" "$T/corpus/take.json" <<'PY'; then ok rest_upload_equals_cli; else bad rest_upload_equals_cli; fi
import json, sys
a, b = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
d = max(abs(x - y) for fa, fb in zip(a["frames"], b["frames"]) for x, y in zip(fa, fb))
sys.exit(0 if len(a["frames"]) == len(b["frames"]) and a["labels"] == b["labels"] and d < 1e-3 else 1)
PY
code=$(curl -s -o "$T/r3" -w '%{http_code}' -H "$AUTH" -X POST "$U/v1/train")
job=$(sed -n 's/.*"id":"\([^"]*\)".*/\1/p' "$T/r3")
state=
for _ in $(seq 600); do
    state=$(curl -s "$U/v1/train/$job" | sed -n 's/.*"state":"\([a-z]*\)".*/\1/p')
    case $state in succeeded | failed) break ;; esac
    sleep 0.1
done
if [ "$code" = 202 ] && [ "$state" = succeeded ] &&
    curl -s "$U/v1/synthesize?labels=g+c+p" -o /dev/null -w '%{http_code}' | grep -q 200; then
    ok rest_train_from_upload
else
    bad "rest_train_from_upload: $code $state"
fi
# REST errors
t() { curl -s -o "$T/rb" -w '%{http_code}' -H "$AUTH" "$@" "$U/v1/recordings"; }
c=$(t -F bvh=@"$T/take.bvh")
if [ "$c" = 422 ] && grep -q "add a 'labels' part" "$T/rb"; then ok rest_needs_labels; else bad "rest_needs_labels: $c"; fi
c=$(t -F bvh=@"$T/take.bvh" -F labels=@"$T/gap.txt")
if [ "$c" = 422 ] && grep -q 'gap.txt: line 2: a gap' "$T/rb"; then ok rest_label_error_names_the_file; else bad "rest_label_error_names_the_file: $c $(cat "$T/rb")"; fi
c=$(t -F bvh=@"$T/take.bvh" -F labels=@"$T/take.txt" -F extra=1)
if [ "$c" = 400 ] && grep -q "unknown part 'extra'" "$T/rb"; then ok rest_unknown_part; else bad "rest_unknown_part: $c"; fi
c=$(t -F bvh=@"$T/noring.bvh" -F labels=@"$T/take.txt")
if [ "$c" = 422 ] && grep -q 'noring.bvh: the right ring finger' "$T/rb"; then ok rest_bad_bvh; else bad "rest_bad_bvh: $c $(cat "$T/rb")"; fi
c=$(t -H 'Content-Type: model/x-bvh' --data-binary @"$T/take.bvh")
if [ "$c" = 422 ] && grep -q 'multipart/form-data' "$T/rb"; then ok rest_raw_bvh_says_how; else bad "rest_raw_bvh_says_how: $c"; fi
c=$(t -H 'Content-Type: multipart/form-data' --data-binary @"$T/take.bvh")
if [ "$c" = 400 ] && grep -q 'boundary' "$T/rb"; then ok rest_no_boundary; else bad "rest_no_boundary: $c $(cat "$T/rb")"; fi
c=$(t -F bvh=@"$T/poison.bvh" -F labels=@"$T/take.txt")
if [ "$c" = 422 ] && grep -q 'poison.bvh' "$T/rb"; then ok rest_poisoned_bvh; else bad "rest_poisoned_bvh: $c $(cat "$T/rb")"; fi
c=$(curl -s -o "$T/rb" -w '%{http_code}' -F bvh=@"$T/take.bvh" -F labels=@"$T/take.txt" "$U/v1/recordings")
[ "$c" = 401 ] && ok rest_needs_the_token || bad "rest_needs_the_token: $c"
n=$(curl -s -H "$AUTH" "$U/v1/recordings" | sed -n 's/.*"count":\([0-9]*\).*/\1/p')
[ "$n" = 1 ] && ok rest_refused_uploads_store_nothing || bad "rest_refused_uploads_store_nothing: $n"
if curl -s "$U/healthz" | grep -q ok; then ok still_serving; else bad still_serving; fi

# the real recordings, when present
REAL=${SHG_REAL_DATA:-../shared/data/real}
if [ -d "$REAL/rosemotion_bvh" ]; then
    for f in "$REAL"/rosemotion_bvh/*.bvh "$REAL"/manipnet_zxy30/*.bvh; do
        n=$(basename "$f")
        "$S" import "$f" -o "$T/real.json" 2>"$T/real.err"
        rc=$?
        if [ "$n" = brekel01.bvh ]; then
            if [ "$rc" = 1 ] && grep -q 'brekel01.bvh: line 210: frame 0 has 112 values' "$T/real.err"; then
                ok "real_malformed($n)"
            else
                bad "real_malformed($n): $(cat "$T/real.err")"
            fi
        elif [ "$rc" = 0 ]; then
            ok "real_import($n)"
        else
            bad "real_import($n): $(cat "$T/real.err")"
        fi
    done
    if "$S" import --glove config/import/cyberglove22.glove --labels docs/real-data/virtualhandsharp-mock.txt \
        "$REAL/virtualhandsharp/mock.txt" -o "$T/vhs.json" 2>"$T/vhs.err" &&
        mkdir -p "$T/vhs" && cp "$T/vhs.json" "$T/vhs/" &&
        "$S" train --quiet --corpus "$T/vhs" -o "$T/vhs.shg" 2>>"$T/vhs.err"; then
        ok real_glove_record_trains
    else
        bad real_glove_record_trains
        cat "$T/vhs.err"
    fi
else
    skip=$((skip + 1))
    echo "skip import.real: $REAL is absent"
fi
if [ "$skip" -gt 0 ]; then echo "$pass passed, $fail failed, $skip skipped"; else echo "$pass passed, $fail failed"; fi
[ "$fail" = 0 ]
