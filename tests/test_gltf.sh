#!/bin/sh
# test_gltf.sh - GLB output checked by the real clients: the Khronos
# glTF-Validator (npm gltf-validator, installed by scripts/install-deps.sh
# under /usr/local/lib/shigusa-test) reports no error and no warning, and
# Blender (blender -b) imports it with the hand's 21 bones and one key a
# frame at the file's fps.  Also the daemon's format=glb and Accept:
# model/gltf-binary.  Run by scripts/run-tests.sh.
set -u
. tests/daemon_util.shinc
S="$B/shigusa"
pass=0
fail=0
skip=0
ok() { pass=$((pass + 1)); echo "ok   gltf.$1"; }
bad() { fail=$((fail + 1)); echo "FAIL gltf.$1"; }
du_start # trains $T/m.shg and serves it on $U
frames() { sed -n 's/.*, \([0-9]*\) frames .*/\1/p' "$1"; }
for case in "g" "g 1 c 3 4 p" "p 4 4 3"; do
    name=$(echo "$case" | tr ' ' '_')
    # shellcheck disable=SC2086
    if "$S" synth -m "$T/m.shg" -f glb -o "$T/$name.glb" $case 2>"$T/$name.err"; then
        ok "synth_glb($case)"
    else
        bad "synth_glb($case)"
    fi
    frames "$T/$name.err" >"$T/$name.frames"
done
"$S" synth -m "$T/m.shg" -f glb --variation 1 --seed 4 -o "$T/var.glb" g c p 2>"$T/var.err"
frames "$T/var.err" >"$T/var.frames"
for rig in shigusa vrm vrm0 mixamo unity webxr; do
    for hand in right left; do
        "$S" synth -m "$T/m.shg" -f glb --rig "$rig" --hand "$hand" -o "$T/rig_${rig}_$hand.glb" g 1 c \
            2>/dev/null || bad "synth_glb_rig($rig $hand)"
    done
done
"$S" synth -m "$T/m.shg" -f glb --hand both --left-labels "p 4 4" --rig vrm -o "$T/both.glb" g 1 c \
    2>/dev/null || bad synth_glb_both
"$S" synth -m "$T/m.shg" -f bvh -o "$T/m.bvh" g 1 c 3 4 p 2>"$T/bvh.err"
"$S" synth -m "$T/m.shg" -f bvh --units cm --rig mixamo -o "$T/cm.bvh" g 1 c 3 4 p 2>/dev/null

# the Khronos glTF-Validator
if command -v node >/dev/null 2>&1 && [ -d "$NODE_PATH/gltf-validator" ]; then
    node tests/gltf_validate.js "$T"/*.glb >"$T/val" 2>&1
    cat "$T/val"
    for f in "$T"/*.glb; do
        line=$(grep "^$f errors" "$T/val")
        case "$line" in
        *" errors 0 warnings 0 "*) ok "validator_clean($(basename "$f"))" ;;
        *) bad "validator_clean($(basename "$f")): $line" ;;
        esac
    done
else
    skip=$((skip + 1))
    echo "skip gltf.validator: node or $NODE_PATH/gltf-validator missing (scripts/install-deps.sh installs them)"
fi

# three.js (Debian libjs-three) loads the GLB with its GLTFLoader and plays it:
# every 10th frame its fingertips are where the BVH of the same request,
# posed by an independent reader (tests/bvh_fk.py), puts them
THREE_JS=/usr/share/javascript/three/build/three.js
if command -v node >/dev/null 2>&1 && [ -f "$THREE_JS" ]; then
    for rig in shigusa vrm; do
        "$S" synth -m "$T/m.shg" -f glb --rig $rig --variation 1 --seed 2 -o "$T/three_$rig.glb" g 1 c 3 2>/dev/null
        "$S" synth -m "$T/m.shg" -f bvh --rig $rig --variation 1 --seed 2 --units mm -p 6 -o "$T/three_$rig.bvh" g 1 c 3 2>/dev/null
        if [ $rig = vrm ]; then tips="right_thumb_tip right_index_tip right_little_tip"; ends="rightThumbDistal_end rightIndexDistal_end rightLittleDistal_end"
        else tips="thumb_tip index_tip little_tip"; ends="thumb_ip_end index_dip_end little_dip_end"; fi
        # shellcheck disable=SC2086
        node tests/three_play.js "$T/three_$rig.glb" 30 $tips >"$T/three_$rig.json" 2>"$T/three.err"
        # shellcheck disable=SC2086
        python3 tests/bvh_fk.py "$T/three_$rig.bvh" $ends >"$T/bvh_$rig.json"
        if python3 - "$T/three_$rig.json" "$T/bvh_$rig.json" <<'PY'
import json, sys
a = json.load(open(sys.argv[1]))
b = json.load(open(sys.argv[2]))
d = max(abs(x - y) for ra, rb in zip(a["frames"], b) for pa, pb in zip(ra[1:], rb[1:]) for x, y in zip(pa, pb))
n = min(len(a["frames"]), len(b))
print("  three.js: %d bones, %d sampled frames, fingertips %.5f mm from the BVH's" % (a["bones"], n, d))
sys.exit(0 if a["bones"] == 21 and n == len(b) and n > 5 and d < 0.01 else 1)
PY
        then ok "three_js_plays_the_glb($rig)"; else bad "three_js_plays_the_glb($rig)"; cat "$T/three.err"; fi
    done
else
    skip=$((skip + 1))
    echo "skip gltf.three_js: node or $THREE_JS missing (scripts/install-deps.sh installs libjs-three)"
fi

# Blender imports it: 21 bones, the action spans the frames at 30 fps
if command -v blender >/dev/null 2>&1; then
    for f in "$T/g_1_c_3_4_p.glb" "$T/g.glb" "$T/var.glb"; do
        base=${f%.glb}
        blender -b --factory-startup --python tests/blender_import.py -- "$f" 30 >"$base.bl" 2>&1
        want=$(($(cat "$base.frames") - 1))
        if python3 - "$base.bl" "$want" <<'PY'
import json, sys
line = [l for l in open(sys.argv[1]) if l.startswith("RESULT ")]
r = json.loads(line[0][7:]) if line else {}
want = float(sys.argv[2])
good = (r.get("armatures") == 1 and r.get("bones") == 21 and r.get("fps") == 30 and
        r.get("actions") and abs(r["actions"][0][0]) < 1e-3 and abs(r["actions"][0][1] - want) < 1e-3
        and r.get("meshes") == ["right_hand_mesh"])  # key times are float32
print("  blender: %s" % (json.dumps({k: r.get(k) for k in ("bones", "fps", "actions", "meshes")})))
sys.exit(0 if good else 1)
PY
        then ok "blender_imports($(basename "$f"))"; else bad "blender_imports($(basename "$f"))"; tail -5 "$base.bl"; fi
    done
    blender -b --factory-startup --python tests/blender_import.py -- "$T/both.glb" 30 >"$T/both.bl" 2>&1
    if grep -q '^RESULT .*"bones": 42' "$T/both.bl" && grep -q leftIndexProximal "$T/both.bl"; then
        ok blender_imports_both_hands
    else
        bad blender_imports_both_hands
    fi
    # BVH at Blender's default import settings: metres by default (a hand of
    # about 0.19 m, not 188 m), mixamo names in cm scaled by 0.01
    for f in "$T/m.bvh" "$T/cm.bvh"; do
        blender -b --factory-startup --python tests/blender_import.py -- "$f" 30 >"$f.bl" 2>&1
        if python3 - "$f.bl" "$f" <<'PY'
import json, sys
line = [l for l in open(sys.argv[1]) if l.startswith("RESULT ")]
r = json.loads(line[0][7:]) if line else {}
names = r.get("bone_names", [])
cm = sys.argv[2].endswith("cm.bvh")
frames = int([l for l in open(sys.argv[2]) if l.startswith("Frames:")][0].split()[1])
height = r.get("height", 0) * (0.01 if cm else 1)
want_name = "RightHandIndex2" if cm else "index_pip"
good = (r.get("bones") == 16 and want_name in names and 0.12 < height < 0.3 and
        r.get("actions") and abs(r["actions"][0][1] - r["actions"][0][0] + 1 - frames) < 1e-3)
print("  blender bvh: bones %s, hand %.3f m, frames %s" % (r.get("bones"), height, r.get("actions")))
sys.exit(0 if good else 1)
PY
        then ok "blender_imports_bvh($(basename "$f"))"; else bad "blender_imports_bvh($(basename "$f"))"; tail -5 "$f.bl"; fi
    done
else
    skip=$((skip + 1))
    echo "skip gltf.blender: blender is not installed (scripts/install-deps.sh installs it)"
fi

# the daemon: format=glb and Accept: model/gltf-binary
code=$(curl -s -D "$T/h" -o "$T/d.glb" -w '%{http_code}' "$U/v1/synthesize?labels=g+1+c&format=glb")
if [ "$code" = 200 ] && grep -qi '^content-type: model/gltf-binary' "$T/h" && [ "$(head -c 4 "$T/d.glb")" = glTF ]; then
    ok daemon_format_glb
else
    bad "daemon_format_glb: $code"
fi
code=$(curl -s -o "$T/e.glb" -w '%{http_code}' -H 'Accept: model/gltf-binary' -H 'Content-Type: application/json' \
    -d '{"labels":"p 4"}' "$U/v1/synthesize")
if [ "$code" = 200 ] && [ "$(head -c 4 "$T/e.glb")" = glTF ]; then ok daemon_accept_glb; else bad "daemon_accept_glb: $code"; fi
code=$(curl -s -o "$T/v.glb" -w '%{http_code}' -H 'Content-Type: application/json' \
    -d '{"labels":"g 1","format":"glb","rig":"vrm","hand":"left"}' "$U/v1/synthesize")
if [ "$code" = 200 ] && grep -q leftIndexProximal "$T/v.glb"; then ok daemon_rig_hand; else bad "daemon_rig_hand: $code"; fi
code=$(curl -s -o "$T/bad" -w '%{http_code}' -H 'Content-Type: application/json' \
    -d '{"labels":"g","format":"glb","rig":"nosuch"}' "$U/v1/synthesize")
if [ "$code" = 422 ] && grep -q "no rig 'nosuch'" "$T/bad"; then ok daemon_unknown_rig_422; else bad "daemon_unknown_rig_422: $code $(cat "$T/bad")"; fi
code=$(curl -s -o "$T/b2.glb" -w '%{http_code}' -H 'Content-Type: application/json' \
    -d '{"labels":"g 1","left_labels":["p","4"],"hand":"both","format":"glb"}' "$U/v1/synthesize")
if [ "$code" = 200 ] && grep -q left_hand_mesh "$T/b2.glb"; then ok daemon_both_hands; else bad "daemon_both_hands: $code"; fi
code=$(curl -s -o "$T/bad" -w '%{http_code}' -H 'Content-Type: application/json' \
    -d '{"labels":"g 1","left_labels":"p","hand":"both","format":"bvh"}' "$U/v1/synthesize")
if [ "$code" = 422 ] && grep -q 'are one' "$T/bad"; then ok daemon_both_not_bvh; else bad "daemon_both_not_bvh: $code"; fi
kill "$pid"
wait "$pid" 2>/dev/null
pid=
if [ "$skip" -gt 0 ]; then
    echo "$pass passed, $fail failed, $skip skipped"
else
    echo "$pass passed, $fail failed"
fi
[ "$fail" -eq 0 ]
