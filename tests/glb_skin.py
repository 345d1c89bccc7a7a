#!/usr/bin/env python3
"""glb_skin.py A.glb B.glb FRAME... - skin both GLBs' meshes as a player does
(each vertex by its joints' world matrices at that animation key times their
inverse bind matrices, the weights applied) and print the largest distance
(mm) between the two files' vertices over the frames given.  Two files of
the same request, one in shigusa's own axes and one in an avatar's rest axes
(--target-skeleton), must give the same hand.  numpy; tests/test_avatar.sh."""
import json
import struct
import sys

import numpy as np


def load(path):
    d = open(path, "rb").read()
    n = struct.unpack("<I", d[12:16])[0]
    j = json.loads(d[20:20 + n])
    return j, d[20 + n + 8:]


def accessor(j, b, k):
    a = j["accessors"][k]
    v = j["bufferViews"][a["bufferView"]]
    comps = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}[a["type"]]
    dt = {5126: np.float32, 5121: np.uint8, 5123: np.uint16, 5125: np.uint32}[a["componentType"]]
    off = v.get("byteOffset", 0) + a.get("byteOffset", 0)
    return np.frombuffer(b, dt, a["count"] * comps, off).reshape(a["count"], comps).astype(float)


def trs(node, rot=None):
    m = np.eye(4)
    x, y, z, w = rot if rot is not None else node.get("rotation", [0, 0, 0, 1])
    m[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    m[:3, 3] = node.get("translation", [0, 0, 0])
    return m


def skinned(path, t):
    j, b = load(path)
    keys = {}
    for ch in j["animations"][0]["channels"]:
        s = j["animations"][0]["samplers"][ch["sampler"]]
        keys[ch["target"]["node"]] = accessor(j, b, s["output"])
    parent = {}
    for i, nd in enumerate(j["nodes"]):
        for c in nd.get("children", []):
            parent[c] = i
    world = {}

    def w(i):
        if i not in world:
            loc = trs(j["nodes"][i], keys[i][t] if i in keys else None)
            world[i] = (w(parent[i]) if i in parent else np.eye(4)) @ loc
        return world[i]

    out = []
    for i, nd in enumerate(j["nodes"]):
        if "mesh" not in nd:
            continue
        sk = j["skins"][nd["skin"]]
        ibm = accessor(j, b, sk["inverseBindMatrices"]).reshape(-1, 4, 4).transpose(0, 2, 1)
        prim = j["meshes"][nd["mesh"]]["primitives"][0]["attributes"]
        pos = accessor(j, b, prim["POSITION"])
        jn = accessor(j, b, prim["JOINTS_0"]).astype(int)
        wt = accessor(j, b, prim["WEIGHTS_0"])
        mats = np.array([w(n) @ ibm[k] for k, n in enumerate(sk["joints"])])
        ph = np.c_[pos, np.ones(len(pos))]
        v = np.zeros((len(pos), 4))
        for c in range(4):
            v += wt[:, c:c + 1] * np.einsum("nij,nj->ni", mats[jn[:, c]], ph)
        out.append(v[:, :3])
    return np.vstack(out)


a, b = sys.argv[1], sys.argv[2]
print("%.9g" % max(np.abs(np.linalg.norm(skinned(a, int(t)) - skinned(b, int(t)), axis=1)).max() * 1000
                  for t in sys.argv[3:]))
