#!/bin/sh
# test_avatar.sh - retargeting onto an avatar's own rest pose (#35 item 1,
# docs/avatar.md "Any rig's rest pose"), checked by the real players.
#
# Rigs whose every bone has a random rotation at rest (tests/avatar_rig.py:
# shigusa's hand with each bone's local axes turned; an FBX-like armature
# root turned and scaled 0.01; static metacarpal bones of the rig's own; a
# mixamorig: prefix), read by `--target-skeleton`:
#   - three.js (Debian libjs-three, under node) and Blender (blender -b) load
#     the rig and apply the quat answer's tracks by name: every 10th frame
#     each fingertip within 0.1 mm of where three.js puts it playing
#     shigusa's own GLB of the same request (which tests/test_gltf.sh holds
#     to the BVH's forward kinematics); the same tracks without the skeleton
#     put it more than 10 mm off (the check can fail);
#   - the GLB written for that skeleton plays to the same fingertips, its
#     skinned mesh is the same hand (tests/glb_skin.py), the Khronos
#     glTF-Validator finds nothing in it;
#   - VRM files whose nodes have VRoid's names (J_Bip_R_Index1 ...), found
#     by their humanoid maps (VRMC_vrm 1.0, VRM 0.x facing -Z: rig vrm0);
#   - over HTTP, "skeleton" (the glTF's JSON) and "bone_prefix" give the
#     command line's bytes; a skeleton without the bones, with the wrong
#     axes, or for BVH is a 422 that says why.
set -u
. tests/daemon_util.shinc
S="$B/shigusa"
pass=0
fail=0
skip=0
ok() { pass=$((pass + 1)); echo "ok   avatar.$1"; }
bad() { fail=$((fail + 1)); echo "FAIL avatar.$1"; }
THREE_JS=/usr/share/javascript/three/build/three.js
du_start
M="$T/m.shg"

# the largest distance (mm) between two players' fingertips, and whether
# the second found every joint: "MAX FOUND FRAMES"
compare() {
    python3 - "$1" "$2" <<'PY'
import json, math, sys
a = json.load(open(sys.argv[1]))["frames"]
b = json.load(open(sys.argv[2]))
d = max(math.dist(p, q) for ra, rb in zip(a, b["frames"]) for p, q in zip(ra[1:], rb[1:]))
print("%.6g %s %d" % (d, b.get("found", "-"), min(len(a), len(b["frames"]))))
PY
}

# case NAME RIG HAND LEFT_LABELS GENERATOR_ARGS PREFIX TIPS
run_case() {
    name=$1 rig=$2 hand=$3 left=$4 gen=$5 prefix=$6 tips=$7
    set -- -m "$M" --rig "$rig" --hand "$hand"
    [ -n "$left" ] && set -- "$@" --left-labels "$left"
    "$S" synth "$@" -f glb -o "$T/$name.own.glb" g 1 c 2>/dev/null || { bad "$name.synth_own"; return; }
    # shellcheck disable=SC2086
    python3 tests/avatar_rig.py "$T/$name.own.glb" "$T/$name.gltf" $gen ${prefix:+--prefix "$prefix"} ||
        { bad "$name.rig"; return; }
    [ -n "$prefix" ] && set -- "$@" --bone-prefix "$prefix"
    "$S" synth "$@" -f quat -p 9 --target-skeleton "$T/$name.gltf" -o "$T/$name.q.json" g 1 c 2>"$T/$name.err" &&
        "$S" synth "$@" -f glb --target-skeleton "$T/$name.gltf" -o "$T/$name.glb" g 1 c 2>>"$T/$name.err" &&
        "$S" synth "$@" -f quat -p 9 -o "$T/$name.naive.json" g 1 c 2>>"$T/$name.err" ||
        { bad "$name.synth: $(cat "$T/$name.err")"; return; }
    njoints=15
    [ "$hand" = both ] && njoints=30
    ptips=""
    for t in $tips; do ptips="$ptips $prefix$t"; done
    if [ -f "$THREE_JS" ] && command -v node >/dev/null 2>&1; then
        # (three.js drops the ':' of a node name: a character its property paths reserve)
        # shellcheck disable=SC2086
        node tests/three_play.js "$T/$name.own.glb" 30 $tips >"$T/$name.ref.json" 2>"$T/$name.node.err" &&
            node tests/three_tracks.js "$T/$name.gltf" "$T/$name.q.json" $ptips >"$T/$name.three.json" 2>>"$T/$name.node.err" &&
            node tests/three_tracks.js "$T/$name.gltf" "$T/$name.naive.json" $ptips >"$T/$name.naive3.json" 2>>"$T/$name.node.err" &&
            node tests/three_play.js "$T/$name.glb" 30 $(echo "$ptips" | tr -d :) >"$T/$name.glb.json" 2>>"$T/$name.node.err" ||
            { bad "$name.three_js: $(cat "$T/$name.node.err")"; return; }
        set -- $(compare "$T/$name.ref.json" "$T/$name.three.json")
        echo "  three.js, tracks by name on the $name rig: fingertips within $1 mm, $2 joints found, $3 frames"
        if [ "$2" = "$njoints" ] && [ "$3" -gt 5 ] && python3 -c "import sys; sys.exit(0 if $1 < 0.1 else 1)"; then
            ok "$name.three_js_tracks_by_name"
        else
            bad "$name.three_js_tracks_by_name"
        fi
        set -- $(compare "$T/$name.ref.json" "$T/$name.naive3.json")
        echo "  three.js, the same tracks without --target-skeleton: $1 mm off"
        if python3 -c "import sys; sys.exit(0 if $1 > 10 else 1)"; then ok "$name.without_skeleton_is_off"; else bad "$name.without_skeleton_is_off"; fi
        set -- $(compare "$T/$name.ref.json" "$T/$name.glb.json")
        echo "  three.js, the GLB in the rig's axes: fingertips within $1 mm"
        if [ "$3" -gt 5 ] && python3 -c "import sys; sys.exit(0 if $1 < 0.1 else 1)"; then ok "$name.three_js_plays_its_glb"; else bad "$name.three_js_plays_its_glb"; fi
    else
        skip=$((skip + 1))
        echo "skip avatar.$name.three_js: node or $THREE_JS missing (scripts/install-deps.sh installs libjs-three)"
    fi
    d=$(/usr/bin/python3 tests/glb_skin.py "$T/$name.own.glb" "$T/$name.glb" 0 40 80 120 160 185 2>&1)
    echo "  skinned mesh, own GLB vs the rig's: $d mm"
    if python3 -c "import sys; sys.exit(0 if float('$d') < 0.1 else 1)" 2>/dev/null; then ok "$name.same_skinned_hand"; else bad "$name.same_skinned_hand: $d"; fi
    if command -v blender >/dev/null 2>&1; then
        # shellcheck disable=SC2086
        blender -b --factory-startup --python tests/blender_tracks.py -- "$T/$name.gltf" "$T/$name.q.json" $ptips \
            >"$T/$name.bl" 2>&1
        sed -n 's/^RESULT //p' "$T/$name.bl" >"$T/$name.bl.json"
        if [ -s "$T/$name.bl.json" ] && [ -s "$T/$name.ref.json" ]; then
            set -- $(compare "$T/$name.ref.json" "$T/$name.bl.json")
            echo "  blender, tracks by name on the imported rig: fingertips within $1 mm, $2 joints found"
            if [ "$2" = "$njoints" ] && python3 -c "import sys; sys.exit(0 if $1 < 0.1 else 1)"; then
                ok "$name.blender_tracks_by_name"
            else
                bad "$name.blender_tracks_by_name"
            fi
        else
            bad "$name.blender_tracks_by_name: $(tail -3 "$T/$name.bl")"
        fi
    else
        skip=$((skip + 1))
        echo "skip avatar.$name.blender: blender is not installed (scripts/install-deps.sh installs it)"
    fi
}

run_case vrm vrm right "" "1 --armature --metacarpal" "" \
    "right_thumb_tip right_index_tip right_middle_tip right_ring_tip right_little_tip"
run_case mixamo mixamo left "" "2 --armature" "mixamorig:" \
    "LeftHandThumb4 LeftHandIndex4 LeftHandMiddle4 LeftHandRing4 LeftHandPinky4"
run_case unity unity both "p 4 4" "3 --metacarpal" "" \
    "right_thumb_tip right_index_tip right_little_tip left_thumb_tip left_ring_tip left_little_tip"
# VRM files: the nodes named as VRoid names them, found by the humanoid map
# (VRMC_vrm 1.0; VRM 0.x's extension, its model facing -Z: rig vrm0)
run_case vroid1 vrm right "" "4 --armature --metacarpal --vrm-humanoid 1" "" \
    "right_thumb_tip right_index_tip right_middle_tip right_ring_tip right_little_tip"
run_case vroid0 vrm0 left "" "5 --armature --vrm-humanoid 0" "" \
    "left_thumb_tip left_index_tip left_middle_tip left_ring_tip left_little_tip"

# validate NAME FILE...: the Khronos glTF-Validator finds no error and no
# warning in any of the files
validate() {
    what=$1
    shift
    if command -v node >/dev/null 2>&1 && [ -d "$NODE_PATH/gltf-validator" ]; then
        node tests/gltf_validate.js "$@" >"$T/val" 2>&1
        for f in "$@"; do
            line=$(grep "^$f errors" "$T/val")
            case "$line" in
            *" errors 0 warnings 0 "*) ok "$what($(basename "$f"))" ;;
            *) bad "$what($(basename "$f")): $line $(cat "$T/val")" ;;
            esac
        done
    else
        skip=$((skip + 1))
        echo "skip avatar.$what: node or $NODE_PATH/gltf-validator missing (scripts/install-deps.sh installs them)"
    fi
}

# the GLBs in the rigs' axes
validate validator_clean "$T/vrm.glb" "$T/mixamo.glb" "$T/unity.glb"

# VRM Animation (-f vrma): the Khronos glTF-Validator, the extension's
# humanoid map, three-vrm's loader playing it onto random-rest avatars
"$S" synth -m "$M" -f vrma -o "$T/r.vrma" g 1 c 2>/dev/null || bad synth_vrma
"$S" synth -m "$M" -f vrma --hand both --left-labels "p 4 4" -o "$T/b.vrma" g 1 c 2>/dev/null || bad synth_vrma_both
"$S" synth -m "$M" -f vrma --target-skeleton "$T/vrm.gltf" -o "$T/s.vrma" g 1 c 2>/dev/null || bad synth_vrma_skeleton
if python3 - "$T/r.vrma" "$T/b.vrma" <<'PY'
import json, struct, sys
for path, sides in ((sys.argv[1], ("right",)), (sys.argv[2], ("right", "left"))):
    d = open(path, "rb").read()
    j = json.loads(d[20:20 + struct.unpack("<I", d[12:16])[0]])
    ext = j["extensions"]["VRMC_vrm_animation"]
    hb = ext["humanoid"]["humanBones"]
    want = {"hips"}
    for s in sides:
        want |= {s + "Hand"} | {s + f + b for f, bs in (("Thumb", ("Metacarpal", "Proximal", "Distal")),
                                                       ("Index", ("Proximal", "Intermediate", "Distal")),
                                                       ("Middle", ("Proximal", "Intermediate", "Distal")),
                                                       ("Ring", ("Proximal", "Intermediate", "Distal")),
                                                       ("Little", ("Proximal", "Intermediate", "Distal")))
                               for b in bs}
    animated = {c["target"]["node"] for c in j["animations"][0]["channels"]}
    fingers = {k for k in want if k != "hips" and not k.endswith("Hand")}
    ok = (ext["specVersion"] == "1.0" and "VRMC_vrm_animation" in j["extensionsUsed"] and set(hb) == want
          and all(j["nodes"][hb[k]["node"]]["name"] == k for k in want - {"hips"})
          and {hb[k]["node"] for k in fingers} == animated)
    print("  %s: %d humanoid bones, every finger bone's node animated: %s" % (path.split("/")[-1], len(hb), ok))
    if not ok:
        sys.exit(1)
PY
then ok vrma_humanoid_names_every_finger_bone; else bad vrma_humanoid_names_every_finger_bone; fi
validate vrma_validator_clean "$T/r.vrma" "$T/b.vrma" "$T/s.vrma"
if command -v node >/dev/null 2>&1 && [ -d "$NODE_PATH/@pixiv/three-vrm-animation" ] && [ -d "$NODE_PATH/three" ] &&
    [ -s "$T/vrm.ref.json" ]; then
    # the avatars: shigusa's hand with every bone turned at rest, an armature,
    # metacarpals; names are VRM's (the vrm rig's), as three-vrm maps them
    python3 tests/avatar_rig.py "$T/vrm.own.glb" "$T/vav.gltf" 11 --armature --metacarpal
    "$S" synth -m "$M" --rig vrm --hand both --left-labels "p 4 4" -f glb -o "$T/vb.own.glb" g 1 c 2>/dev/null
    python3 tests/avatar_rig.py "$T/vb.own.glb" "$T/vbav.gltf" 12 --metacarpal
    tips="right_thumb_tip right_index_tip right_middle_tip right_ring_tip right_little_tip"
    btips="right_thumb_tip right_little_tip left_thumb_tip left_index_tip left_little_tip"
    # shellcheck disable=SC2086
    node tests/three_play.js "$T/vb.own.glb" 30 $btips >"$T/vb.ref.json" 2>"$T/vrma.err"
    # docs/avatar.md's three.js + VRM recipe: the quat answer on the normalized bones
    if node tests/vrma_play.mjs "$T/vrm.naive.json" "$T/vav.gltf" 30 $tips >"$T/q.vplay.json" 2>>"$T/vrma.err"; then
        set -- $(compare "$T/vrm.ref.json" "$T/q.vplay.json")
        echo "  three-vrm, the quat answer on the normalized bones of the vav avatar: fingertips within $1 mm, $2 joints found"
        if [ "$2" = 15 ] && python3 -c "import sys; sys.exit(0 if $1 < 0.1 else 1)"; then
            ok three_vrm_quat_on_normalized_bones
        else
            bad three_vrm_quat_on_normalized_bones
        fi
    else
        bad "three_vrm_quat_on_normalized_bones: $(tail -5 "$T/vrma.err")"
    fi
    for c in "r vav $tips" "s vav $tips" "b vbav $btips"; do
        # shellcheck disable=SC2086
        set -- $c
        f=$1 av=$2
        shift 2
        ref="$T/vrm.ref.json"
        [ "$f" = b ] && ref="$T/vb.ref.json"
        if node tests/vrma_play.mjs "$T/$f.vrma" "$T/$av.gltf" 30 "$@" >"$T/$f.vplay.json" 2>>"$T/vrma.err"; then
            set -- $(compare "$ref" "$T/$f.vplay.json")
            echo "  three-vrm plays $f.vrma on the $av avatar: fingertips within $1 mm over $3 frames"
            if [ "$3" -gt 5 ] && python3 -c "import sys; sys.exit(0 if $1 < 0.1 else 1)"; then
                ok "three_vrm_plays_vrma($f)"
            else
                bad "three_vrm_plays_vrma($f)"
            fi
        else
            bad "three_vrm_plays_vrma($f): $(tail -5 "$T/vrma.err")"
        fi
    done
else
    skip=$((skip + 1))
    echo "skip avatar.three_vrm: node, $NODE_PATH/three or $NODE_PATH/@pixiv/three-vrm-animation missing (scripts/install-deps.sh installs them from npm)"
fi
"$S" synth -m "$M" --rig webxr -f vrma g >/dev/null 2>"$T/e6"
rc=$?
if [ "$rc" -ne 0 ] && grep -q "VRM's T-pose axes" "$T/e6"; then ok vrma_needs_vrm_axes; else bad "vrma_needs_vrm_axes: $rc $(cat "$T/e6")"; fi
code=$(curl -s -D "$T/vh" -o "$T/h.vrma" -w '%{http_code}' -H 'Content-Type: application/json' \
    -d '{"labels":"g 1","format":"vrma"}' "$U/v1/synthesize")
if [ "$code" = 200 ] && [ "$(head -c 4 "$T/h.vrma")" = glTF ] && grep -q VRMC_vrm_animation "$T/h.vrma" &&
    grep -qi '^content-type: model/gltf-binary' "$T/vh"; then ok http_vrma; else bad "http_vrma: $code"; fi
code=$(curl -s -o "$T/h6.json" -w '%{http_code}' -H 'Content-Type: application/json' \
    -d '{"labels":"g","format":"vrma","rig":"webxr"}' "$U/v1/synthesize")
if [ "$code" = 422 ] && grep -q '"pointer":"/rig"' "$T/h6.json"; then ok http_vrma_rig_422; else bad "http_vrma_rig_422: $code $(cat "$T/h6.json")"; fi

# the same rest rotations as a rig file's rest lines (no metacarpals: a
# rig file has no bones of its own between the points)
python3 tests/avatar_rig.py "$T/mixamo.own.glb" "$T/lines.gltf" 2 --armature --rest-lines "$T/lines.txt"
cat config/rigs/mixamo.rig "$T/lines.txt" >"$T/rest.rig"
"$S" synth -m "$M" --rig "$T/rest.rig" --hand left -f quat -p 9 -o "$T/lines.q.json" g 1 c 2>/dev/null
"$S" synth -m "$M" --rig mixamo --hand left -f quat -p 9 --target-skeleton "$T/lines.gltf" -o "$T/lines.s.json" g 1 c 2>/dev/null
if python3 - "$T/lines.q.json" "$T/lines.s.json" <<'PY'
import json, sys
a, b = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
# q and -q are one rotation (the file's rest quaternion may have either sign)
d = max(min(max(abs(x - y) for x, y in zip(ra[k:k + 4], rb[k:k + 4])),
            max(abs(x + y) for x, y in zip(ra[k:k + 4], rb[k:k + 4])))
        for ra, rb in zip(a["quaternions"], b["quaternions"]) for k in range(0, len(ra), 4))
print("  rig file rest lines vs the skeleton: rotations within %.3g (quaternion components)" % d)
sys.exit(0 if len(a["quaternions"]) > 100 and d < 1e-8 else 1)
PY
then ok rig_file_rest_lines_as_the_skeleton; else bad rig_file_rest_lines_as_the_skeleton; fi

# the command line's errors
"$S" synth -m "$M" --rig shigusa -f quat --target-skeleton "$T/vrm.gltf" g >/dev/null 2>"$T/e1"
rc=$?
if [ "$rc" -ne 0 ] && grep -q "no node named 'wrist'" "$T/e1"; then ok cli_names_the_missing_bone; else bad "cli_names_the_missing_bone: $rc $(cat "$T/e1")"; fi
sed -e 's/^name .*/name vrm-axes-wrong/' -e 's/^right.fingers .*/right.fingers +y/' \
    -e 's/^right.palm .*/right.palm +z/' config/rigs/vrm.rig >"$T/wrong.rig"
"$S" synth -m "$M" --rig "$T/wrong.rig" -f quat --target-skeleton "$T/vrm.gltf" g >/dev/null 2>"$T/e2"
rc=$?
if [ "$rc" -ne 0 ] && grep -q "fingers point along" "$T/e2"; then ok cli_wrong_axes_named; else bad "cli_wrong_axes_named: $rc $(cat "$T/e2")"; fi
"$S" synth -m "$M" --rig vrm -f bvh --target-skeleton "$T/vrm.gltf" g >/dev/null 2>"$T/e3"
rc=$?
if [ "$rc" = 2 ] && grep -q "BVH has no rest rotations" "$T/e3"; then ok cli_bvh_refused; else bad "cli_bvh_refused: $rc $(cat "$T/e3")"; fi
printf 'glTF\002\000\000\000\377\377\377\377' >"$T/short.glb"
"$S" synth -m "$M" --rig vrm -f quat --target-skeleton "$T/short.glb" g >/dev/null 2>"$T/e4"
rc=$?
if [ "$rc" -ne 0 ] && grep -q "binary glTF" "$T/e4"; then ok cli_truncated_glb; else bad "cli_truncated_glb: $rc $(cat "$T/e4")"; fi
printf '{"asset":{"version":"2.0"}}' >"$T/nonodes.gltf"
"$S" inspect --skeleton "$T/nonodes.gltf" >"$T/o7" 2>"$T/e7"
rc=$?
if [ "$rc" = 1 ] && [ ! -s "$T/o7" ] && grep -q "no 'nodes' array" "$T/e7"; then ok inspect_skeleton_without_nodes; else bad "inspect_skeleton_without_nodes: $rc $(cat "$T/e7")"; fi
"$S" synth -m "$M" --rig vrm -f bvh --bone-prefix 'a b' g >/dev/null 2>"$T/e5"
rc=$?
if [ "$rc" = 2 ] && grep -q "bone-prefix" "$T/e5"; then ok cli_bad_prefix; else bad "cli_bad_prefix: $rc $(cat "$T/e5")"; fi
"$S" synth -m "$M" --rig mixamo -f bvh --bone-prefix 'mixamorig:' -o "$T/p.bvh" g 2>/dev/null
if grep -q 'JOINT mixamorig:RightHandIndex1' "$T/p.bvh"; then ok bvh_has_the_prefix; else bad bvh_has_the_prefix; fi

# over HTTP: the glTF's JSON as "skeleton"
python3 - "$T/mixamo.gltf" >"$T/body.json" <<'PY'
import json, sys
print(json.dumps({"labels": "g 1 c", "format": "quat", "precision": 9, "rig": "mixamo", "hand": "left",
                  "bone_prefix": "mixamorig:", "skeleton": json.load(open(sys.argv[1]))}))
PY
code=$(curl -s -o "$T/h.json" -w '%{http_code}' -H 'Content-Type: application/json' --data-binary @"$T/body.json" "$U/v1/synthesize")
if [ "$code" = 200 ] && python3 - "$T/h.json" "$T/mixamo.q.json" <<'PY'
import json, sys
a, b = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
sys.exit(0 if a["joints"] == b["joints"] and a["quaternions"] == b["quaternions"] else 1)
PY
then ok http_skeleton_as_the_cli; else bad "http_skeleton_as_the_cli: $code $(head -c 300 "$T/h.json")"; fi
# a .glb avatar (the vrm rig's skeleton with a mesh-sized BIN chunk beside
# it): `shigusa inspect --skeleton` gives its "skeleton" field, which gives
# the bytes of --target-skeleton on the .glb itself
python3 - "$T/vrm.gltf" "$T/avatar.glb" <<'PY'
import json, struct, sys
js = json.dumps(dict(json.load(open(sys.argv[1])), buffers=[{"byteLength": 65536}])).encode()
js += b" " * (-len(js) % 4)
binc = bytes(65536)
open(sys.argv[2], "wb").write(struct.pack("<III", 0x46546C67, 2, 28 + len(js) + len(binc)) +
                              struct.pack("<II", len(js), 0x4E4F534A) + js +
                              struct.pack("<II", len(binc), 0x004E4942) + binc)
PY
"$S" inspect --skeleton "$T/avatar.glb" >"$T/skel.json" 2>"$T/skel.err"
"$S" synth -m "$M" --rig vrm -f quat -p 9 --target-skeleton "$T/avatar.glb" -o "$T/avatar.q.json" g 1 c 2>/dev/null
python3 - "$T/skel.json" >"$T/body3.json" <<'PY'
import json, sys
print(json.dumps({"labels": "g 1 c", "format": "quat", "precision": 9, "rig": "vrm",
                  "skeleton": json.load(open(sys.argv[1]))}))
PY
code=$(curl -s -o "$T/h7.json" -w '%{http_code}' -H 'Content-Type: application/json' --data-binary @"$T/body3.json" "$U/v1/synthesize")
if [ "$code" = 200 ] && [ "$(wc -c <"$T/skel.json")" -lt 20000 ] && python3 - "$T/h7.json" "$T/avatar.q.json" "$T/vrm.q.json" <<'PY'
import json, sys
a, b, c = (json.load(open(p)) for p in sys.argv[1:4])
sys.exit(0 if a["quaternions"] == b["quaternions"] == c["quaternions"] else 1)
PY
then ok inspect_skeleton_for_http; else bad "inspect_skeleton_for_http: $code $(cat "$T/skel.err") $(head -c 300 "$T/h7.json")"; fi
python3 - "$T/vrm.gltf" >"$T/body2.json" <<'PY'
import json, sys
print(json.dumps({"labels": "g", "format": "quat", "rig": "unity", "skeleton": json.load(open(sys.argv[1]))}))
PY
code=$(curl -s -o "$T/h2.json" -w '%{http_code}' -H 'Content-Type: application/json' --data-binary @"$T/body2.json" "$U/v1/synthesize")
if [ "$code" = 422 ] && grep -q '"pointer":"/skeleton"' "$T/h2.json" && grep -q "no node named 'RightHand'" "$T/h2.json"; then
    ok http_skeleton_without_the_bones_422
else
    bad "http_skeleton_without_the_bones_422: $code $(cat "$T/h2.json")"
fi
code=$(curl -s -o "$T/h3.json" -w '%{http_code}' -H 'Content-Type: application/json' \
    -d '{"labels":"g","format":"bvh","skeleton":{"nodes":[]}}' "$U/v1/synthesize")
if [ "$code" = 422 ] && grep -q 'BVH has no rest rotations' "$T/h3.json"; then ok http_skeleton_bvh_422; else bad "http_skeleton_bvh_422: $code $(cat "$T/h3.json")"; fi
code=$(curl -s -o "$T/h4.json" -w '%{http_code}' -H 'Content-Type: application/json' \
    -d '{"labels":"g","format":"quat","skeleton":{"nodes":[{"children":[1]},{"children":[0]}]}}' "$U/v1/synthesize")
if [ "$code" = 422 ] && grep -q 'cycle' "$T/h4.json"; then ok http_skeleton_cycle_422; else bad "http_skeleton_cycle_422: $code $(cat "$T/h4.json")"; fi
code=$(curl -s -o "$T/h5.json" -w '%{http_code}' -H 'Content-Type: application/json' \
    -d '{"labels":"g","format":"quat","bone_prefix":"a\"b"}' "$U/v1/synthesize")
if [ "$code" = 422 ] && grep -q '"pointer":"/bone_prefix"' "$T/h5.json"; then ok http_bad_prefix_422; else bad "http_bad_prefix_422: $code $(cat "$T/h5.json")"; fi
code=$(curl -s -o /dev/null -w '%{http_code}' "$U/healthz")
if [ "$code" = 200 ]; then ok still_serving; else bad "still_serving: $code"; fi
if [ "$skip" -gt 0 ]; then
    kill "$pid"
    wait "$pid"
    rc=$?
    pid=
    [ "$rc" -eq 0 ] && ok stops_clean || bad "stops_clean: exit $rc"
    echo "$pass passed, $fail failed, $skip skipped"
    [ "$fail" -eq 0 ]
else
    du_finish
fi
