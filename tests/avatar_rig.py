#!/usr/bin/env python3
"""avatar_rig.py GLB OUT.gltf SEED [--prefix P] [--armature] [--metacarpal]

A user's avatar skeleton for the retargeting tests (tests/test_avatar.sh):
the hand of shigusa's own GLB (GLB, any rig: its node names, hierarchy and
rest positions), with a random rotation at rest on every bone, as rigs
exported from FBX or game engines have.  Optionally:
  --prefix P      every node name gets P in front ("mixamorig:")
  --armature      the hand hangs under an "Armature" root turned by a
                  random rotation and scaled 0.01 (an FBX in centimetres),
                  the children's transforms compensating, so that at rest
                  the joints stay where shigusa's GLB has them in the world
  --metacarpal    a bone of the rig's own between the wrist and each
                  non-thumb finger (which the motion does not move)
  --vrm-humanoid V  the nodes named as VRoid names them (J_Bip_R_Index1 ...)
                  with the file's humanoid map from the VRM bone names (the
                  source GLB's, --rig vrm or vrm0): V = 1 VRMC_vrm 1.0, V = 0
                  the VRM 0.x extension
  --rest-lines F  also write the rest rotations as a rig file's lines
                  ("rest.right POINT X Y Z W", rig.h) to F (one hand)
The world rest positions are kept; only the bones' local axes change, so
tracks that are right put every fingertip where shigusa's GLB does.
Plain Python: a glTF JSON with nodes only (no buffers).
"""
import argparse
import json
import math
import random
import re
import struct
import sys


def qmul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return [aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz]


def qconj(q):
    return [-q[0], -q[1], -q[2], q[3]]


def qrot(q, v):
    t = qmul(qmul(q, [v[0], v[1], v[2], 0.0]), qconj(q))
    return t[:3]


def qrand(rng):
    # uniform on the sphere of unit quaternions (Shoemake)
    u1, u2, u3 = rng.random(), rng.random(), rng.random()
    a, b = math.sqrt(1 - u1), math.sqrt(u1)
    return [a * math.sin(2 * math.pi * u2), a * math.cos(2 * math.pi * u2),
            b * math.sin(2 * math.pi * u3), b * math.cos(2 * math.pi * u3)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("glb")
    ap.add_argument("out")
    ap.add_argument("seed", type=int)
    ap.add_argument("--prefix", default="")
    ap.add_argument("--armature", action="store_true")
    ap.add_argument("--metacarpal", action="store_true")
    ap.add_argument("--rest-lines", dest="rest_lines")
    ap.add_argument("--vrm-humanoid", dest="vrm_humanoid", type=int, choices=(0, 1))
    a = ap.parse_args()
    glb, out, seed, prefix = a.glb, a.out, a.seed, a.prefix
    armature, metacarpal, rest_lines = a.armature, a.metacarpal, a.rest_lines
    rng = random.Random(seed)
    d = open(glb, 'rb').read()
    n = struct.unpack('<I', d[12:16])[0]
    src = json.loads(d[20:20 + n])['nodes']
    # world rest positions of shigusa's hand (its rest rotations are the identity)
    parent = {}
    for i, nd in enumerate(src):
        for c in nd.get('children', []):
            parent[c] = i
    hand_nodes = [i for i, nd in enumerate(src) if 'mesh' not in nd]
    pos = {}

    def world(i):
        if i not in pos:
            t = src[i].get('translation', [0, 0, 0])
            p = world(parent[i]) if i in parent else [0.0, 0.0, 0.0]
            pos[i] = [p[k] + t[k] for k in range(3)]
        return pos[i]

    for i in hand_nodes:
        world(i)
    # the new skeleton: (name, parent index in the new list, world rot, world pos)
    new = []
    idx = {}
    root_rot, scale = [0, 0, 0, 1], 1.0
    top = -1
    if armature:
        root_rot, scale = qrand(rng), 0.01
        new.append({'name': 'Armature', 'parent': -1, 'rot': root_rot, 'pos': [0, 0, 0]})
        top = 0
    for i in hand_nodes:
        par = idx[parent[i]] if i in parent else top
        if metacarpal and i in parent and parent[i] not in parent and \
                'humb' not in src[i]['name'] and 'thumb' not in src[i]['name']:
            # a static bone of the rig's own, half way from the wrist
            w, p = pos[parent[i]], pos[i]
            new.append({'name': prefix + src[i]['name'] + 'Metacarpal', 'parent': par,
                        'rot': qrand(rng), 'pos': [(w[k] + p[k]) / 2 for k in range(3)]})
            par = len(new) - 1
        new.append({'name': prefix + src[i]['name'], 'parent': par, 'rot': qrand(rng),
                    'pos': pos[i]})
        idx[i] = len(new) - 1
    nodes = []
    for k, nd in enumerate(new):
        if nd['parent'] < 0:
            rot, tr, sc = nd['rot'], nd['pos'], [scale] * 3
        else:
            pa = new[nd['parent']]
            rot = qmul(qconj(pa['rot']), nd['rot'])
            off = [nd['pos'][j] - pa['pos'][j] for j in range(3)]
            # below the armature every length is in its unit: 1 / scale
            tr = [x / scale for x in qrot(qconj(pa['rot']), off)]
            sc = None
        o = {'name': nd['name'], 'rotation': rot, 'translation': tr}
        if sc and armature:
            o['scale'] = sc
        kids = [j for j, m in enumerate(new) if m['parent'] == k]
        if kids:
            o['children'] = kids
        nodes.append(o)
    if rest_lines:
        # shigusa's GLB: the wrist, the 15 joints, the 5 tips, then the mesh (core/gltf.c)
        pts = ['wrist'] + ['%s_%s' % (f, j) for f, js in
                           (('thumb', ('cmc', 'mcp', 'ip')), ('index', ('mcp', 'pip', 'dip')),
                            ('middle', ('mcp', 'pip', 'dip')), ('ring', ('mcp', 'pip', 'dip')),
                            ('little', ('mcp', 'pip', 'dip'))) for j in js] + \
              ['%s_tip' % f for f in ('thumb', 'index', 'middle', 'ring', 'little')]
        side = 'left' if any(src[i]['name'].lower().startswith('left') for i in hand_nodes) else 'right'
        with open(rest_lines, 'w') as f:
            for k, i in enumerate(hand_nodes[:21]):
                f.write('rest.%s %s %.17g %.17g %.17g %.17g\n' % ((side, pts[k]) + tuple(new[idx[i]]['rot'])))
    ext = None
    if a.vrm_humanoid is not None:
        bones = {}
        for k, nd in enumerate(nodes):
            m = re.fullmatch(r"(right|left)(Hand|(Thumb|Index|Middle|Ring|Little)"
                             r"(Metacarpal|Proximal|Intermediate|Distal))", nd['name'])
            if not m:
                continue
            bones[nd['name']] = k
            side = "R" if m.group(1) == "right" else "L"
            if m.group(2) == "Hand":
                nd['name'] = "J_Bip_%s_Hand" % side
            else:
                order = (("Metacarpal", "Proximal", "Distal") if a.vrm_humanoid and m.group(3) == "Thumb"
                         else ("Proximal", "Intermediate", "Distal"))
                nd['name'] = "J_Bip_%s_%s%d" % (side, m.group(3), order.index(m.group(4)) + 1)
        if a.vrm_humanoid:
            ext = {"VRMC_vrm": {"specVersion": "1.0",
                                "humanoid": {"humanBones": {b: {"node": k} for b, k in bones.items()}}}}
        else:
            ext = {"VRM": {"humanoid": {"humanBones": [{"bone": b, "node": k} for b, k in bones.items()]}}}
    roots = [k for k, nd in enumerate(new) if nd['parent'] < 0]
    doc = {'asset': {'version': '2.0', 'generator': 'tests/avatar_rig.py'},
           'scene': 0, 'scenes': [{'nodes': roots}], 'nodes': nodes}
    if ext:
        doc['extensions'] = ext
        doc['extensionsUsed'] = list(ext)
    with open(out, 'w') as f:
        json.dump(doc, f)


main()
