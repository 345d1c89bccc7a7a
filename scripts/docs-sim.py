#!/usr/bin/env python3
"""docs-sim.py - a second simulator, written from docs/hand-shapes.md and
docs/simulator.md alone (no shigusa code), to check that the docs say
enough to simulate the shapes: the state tables' base poses and abduction
rules, per-instance offsets, minimum-jerk transitions with per-finger
onsets and the distal lag, sensor noise.  Deliberately simpler than
core/sim.c: no coupling, drift, tremor, contact or pinch holding.

    scripts/docs-sim.py TABLE SEED "LABELS" OUT.json
(scripts/shapes-eval.py --docs-sim uses it for the protocol and the
held-out recordings.)"""
import json, math, random, sys

THUMB = {"side": [-20,-5,0, 0,8,0, 0,5,0], "along": [5,0,0, 0,8,0, 0,5,0],
         "over": [48,39,5, 6,25,6, 2,30,1], "palm": [43,8,2, 12,-13,2, 8,-2,0],
         "opposed": [35,45,0, 0,20,0, 0,20,0], "pinch": [49,10,10, 0,40,0, 0,57,0]}
THUMB_SD = {"pinch": 3}
FING = {"ext": (5,6,4), "bent": (85,8,5), "hooked": (5,95,65), "curved": (50,65,45),
        "relaxed": (22,35,18), "folded": (82,98,62)}
FING_SD = {"relaxed": 6}
Z_SPREAD, Z_TOG, Z_FOLD = [-12,0,8,18], [-1,0,1,2], [2,0,-2,-4]

def table(path):
    t = {}
    for line in open(path):
        f = line.split("#")[0].split()
        if f:
            t[f[0]] = f[1:]
    return t

def base(st):
    p = list(THUMB[st[0]])
    for fi in range(1, 5):
        s = st[fi]
        x = FING[s]
        roll = (2.0 * (fi - 2) if fi >= 3 else 0) if s == "folded" else 0
        if len(st) > 6:
            z = float(st[6].split(",")[fi - 1])
        else:
            z = (Z_FOLD if s == "folded" else Z_SPREAD if st[5] == "spread" else Z_TOG)[fi - 1]
        p += [z, x[0], roll, 0, x[1], roll, 0, x[2], roll]
    return p

def perform(tab, labels, seed, fps=30):
    rnd = random.Random(seed)
    n = len(labels)
    tgt = []
    for l in labels:
        st = tab[l]
        p = base(st)
        for f in range(5):
            name = st[f]
            sd = (THUMB_SD if f == 0 else FING_SD).get(name, 4)
            df = rnd.gauss(0, sd)
            ds = rnd.gauss(0, 2)
            for k in range(3):
                for a in range(3):
                    v = rnd.gauss(0, 1.5)
                    if a == 1:
                        v += df * (1 if k == 0 else 0.8)
                    if a == 0 and k == 0:
                        v += ds
                    if a == 2:
                        v *= 0.5
                    p[9 * f + 3 * k + a] += v
        tgt.append(p)
    hold = [min(2.6, max(0.9, rnd.gauss(1.65, 0.35))) for _ in range(n)]
    trans = [min(0.75, max(0.25, rnd.gauss(0.42, 0.10))) for _ in range(n)]
    onset = [0.0] * n
    t = hold[0]
    for k in range(1, n):
        onset[k] = t
        t += trans[k] + hold[k]
    T = int(round(t * fps))
    fon = [[rnd.gauss(0, 0.035) for _ in range(5)] for _ in range(n)]
    def mj(u):
        return 0 if u <= 0 else 1 if u >= 1 else u ** 3 * (10 - 15 * u + 6 * u * u)
    frames = []
    for ti in range(T):
        tt = ti / fps
        x = list(tgt[0])
        for k in range(1, n):
            for c in range(45):
                f, level = c // 9, (c // 3) % 3
                on = onset[k] + fon[k][f] + level * 0.02
                x[c] += (tgt[k][c] - tgt[k - 1][c]) * mj((tt - on) / trans[k])
        frames.append([v + rnd.gauss(0, 0.08) for v in x])
    segs, prev = [], 0
    for k in range(n):
        b = T if k + 1 == n else int(round((onset[k + 1] + 0.45 * trans[k + 1]) * fps))
        b = max(b, prev + 8)
        segs.append({"label": labels[k], "start": prev, "end": b})
        prev = b
    segs[-1]["end"] = T
    return {"format": "shigusa-recording-1", "fps": fps, "frames": frames, "labels": segs}

if __name__ == "__main__":
    tab = table(sys.argv[1])
    labels = sys.argv[3].split()
    json.dump(perform(tab, labels, int(sys.argv[2])), open(sys.argv[4], "w"))
