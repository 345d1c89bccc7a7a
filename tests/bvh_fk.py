#!/usr/bin/env python3
"""bvh_fk.py BVH NAME... - pose a BVH by its own hierarchy and channels (any
rotation order) and print one JSON list: every 10th frame, [frame, [x, y, z]
per named joint or end site, in the order given ("NAME_end" for the end site under NAME)], in the
file's units.  An independent reading of the motion for tests/test_gltf.sh."""
import json
import math
import sys


def rot(axis, deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    if axis == "X":
        return [[1, 0, 0], [0, c, -s], [0, s, c]]
    if axis == "Y":
        return [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def main():
    toks = open(sys.argv[1]).read().split()
    want = sys.argv[2:]
    joints, stack, i = [], [], 0
    while toks[i] != "MOTION":
        t = toks[i]
        if t in ("ROOT", "JOINT"):
            joints.append({"name": toks[i + 1], "parent": stack[-1] if stack else -1, "ch": []})
            i += 2
        elif t == "End":
            joints.append({"name": joints[stack[-1]]["name"] + "_end", "parent": stack[-1], "ch": []})
            i += 2
        elif t == "{":
            stack.append(len(joints) - 1)
            i += 1
        elif t == "}":
            stack.pop()
            i += 1
        elif t == "OFFSET":
            joints[-1]["off"] = [float(x) for x in toks[i + 1:i + 4]]
            i += 4
        elif t == "CHANNELS":
            n = int(toks[i + 1])
            joints[-1]["ch"] = toks[i + 2:i + 2 + n]
            i += 2 + n
        else:
            i += 1
    nframes = int(toks[i + 2])
    data = [float(x) for x in toks[i + 6:]]
    ncols = sum(len(j["ch"]) for j in joints)
    out = []
    for f in range(0, nframes, 10):
        row, col, pos, R = data[f * ncols:(f + 1) * ncols], 0, {}, {}
        for k, j in enumerate(joints):
            m = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
            for c in j["ch"]:
                if c.endswith("rotation"):
                    m = mul(m, rot(c[0], row[col]))
                col += 1
            if j["parent"] < 0:
                pos[k], R[k] = j["off"], m
            else:
                p, pr = j["parent"], R[j["parent"]]
                pos[k] = [pos[p][a] + sum(pr[a][b] * j["off"][b] for b in range(3)) for a in range(3)]
                R[k] = mul(pr, m)
        by_name = {j["name"]: pos[k] for k, j in enumerate(joints)}
        out.append([f] + [by_name[n] for n in want])
    print(json.dumps(out))


main()
