#!/usr/bin/env python3
"""real-data.py - docs/real-data.md's tables and figures (#16).

Imports every real recording of ../shared/data/real with `shigusa import`
(RoSeMotion and ManipNet BVH; the VirtualHandSharp CyberGlove record with
config/import/cyberglove22.glove and the label track
docs/real-data/virtualhandsharp-mock.txt), trains a model on the glove
record, generates the record's own label sequence with the record's
durations, and compares the generated g/c/p with the recorded poses.
Writes the tables between <!-- real-data --> and <!-- /real-data --> of
docs/real-data.md and the figures docs/img/real-*.svg.  The data are not
in the repository: without them the script says so and exits 0.

    scripts/real-data.py [--build build] [--real ../shared/data/real] [--print]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FINGERS = ["thumb", "index", "middle", "ring", "little"]


def sh(build, *args, ok_fail=False):
    r = subprocess.run([os.path.join(build, "shigusa")] + list(args), capture_output=True, text=True)
    if r.returncode and not ok_fail:
        sys.exit("shigusa %s failed: %s" % (" ".join(args), r.stderr.strip()))
    return r


def report_of(stderr):
    for line in stderr.splitlines():
        if line.startswith("shigusa import: {"):
            return json.loads(line[len("shigusa import: "):])
    return None


def flexion(frame, f):
    """sum of the finger's three X angles (degrees)"""
    return sum(frame[9 * f + 3 * k + 1] for k in range(3))


def polyline(xs, ys, x0, y0, w, h, xmax, ymin, ymax, colour, dash=""):
    pts = " ".join("%.1f,%.1f" % (x0 + w * x / xmax, y0 + h * (1 - (y - ymin) / (ymax - ymin)))
                   for x, y in zip(xs, ys))
    d = ' stroke-dasharray="5 3"' if dash else ""
    return '<polyline fill="none" stroke="%s" stroke-width="1.6"%s points="%s"/>' % (colour, d, pts)


def plot(rec, gen, segs, fps, path):
    """flexion of each finger over time: recorded (solid) and generated (dashed)"""
    W, H, left, top, ph, gap = 900, 640, 70, 30, 100, 18
    T = min(len(rec), len(gen))
    xs = [t / fps for t in range(T)]
    xmax = xs[-1] if xs else 1
    out = ['<svg xmlns="http://www.w3.org/2000/svg" width="%d" height="%d" font-family="sans-serif" '
           'font-size="12"><rect width="100%%" height="100%%" fill="#fbfaf7"/>' % (W, H)]
    colours = {"g": "#c8553d", "c": "#2e86ab", "p": "#3c9d5d"}
    for k, f in enumerate(FINGERS):
        y0 = top + k * (ph + gap)
        a = [flexion(rec[t], k) for t in range(T)]
        b = [flexion(gen[t], k) for t in range(T)]
        lo, hi = min(a + b + [0]), max(a + b + [10])
        for s in segs:
            x1 = left + (W - left - 20) * s["start"] / fps / xmax
            x2 = left + (W - left - 20) * min(s["end"], T) / fps / xmax
            out.append('<rect x="%.1f" y="%d" width="%.1f" height="%d" fill="%s" opacity="0.10"/>'
                       % (x1, y0, x2 - x1, ph, colours.get(s["label"], "#999")))
            if k == 0:
                out.append('<text x="%.1f" y="%d" text-anchor="middle">%s</text>'
                           % ((x1 + x2) / 2, top - 8, s["label"]))
        out.append('<rect x="%d" y="%d" width="%d" height="%d" fill="none" stroke="#bbb"/>'
                   % (left, y0, W - left - 20, ph))
        out.append('<text x="8" y="%d">%s</text>' % (y0 + ph / 2, f))
        out.append('<text x="8" y="%d" fill="#777">%.0f..%.0f°</text>' % (y0 + ph / 2 + 14, lo, hi))
        out.append(polyline(xs, a, left, y0, W - left - 20, ph, xmax, lo, hi, "#333"))
        out.append(polyline(xs, b, left, y0, W - left - 20, ph, xmax, lo, hi, "#c8553d", dash=True))
    y = top + 5 * (ph + gap)
    out.append('<text x="%d" y="%d">seconds 0 .. %.1f; flexion = the sum of the finger\'s three X '
               'angles. Black: the glove record; red dashed: the model trained on it, same labels '
               'and durations.</text>' % (left, y + 4, xmax))
    out.append("</svg>")
    with open(path, "w") as fh:
        fh.write("\n".join(out) + "\n")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--real", default=os.environ.get("SHG_REAL_DATA",
                                                     os.path.join(ROOT, "..", "shared", "data", "real")))
    ap.add_argument("--print", action="store_true")
    a = ap.parse_args()
    real = a.real
    if not os.path.isdir(real):
        print("real-data: %s is absent; nothing to do" % real)
        return 0
    tmp = tempfile.mkdtemp(prefix="shg-real.")
    lines = ["| file | source | frames in | → at 30 fps | hand joint | joints mapped (first finger) | dropped | frames beyond shigusa's limits |",
             "|---|---|---:|---:|---|---|---|---|"]
    bvhs = sorted(os.path.join(real, d, f) for d in ("rosemotion_bvh", "manipnet_zxy30")
                  if os.path.isdir(os.path.join(real, d))
                  for f in os.listdir(os.path.join(real, d)) if f.endswith(".bvh"))
    for p in bvhs:
        out = os.path.join(tmp, os.path.basename(p) + ".json")
        r = sh(a.build, "import", p, "-o", out, ok_fail=True)
        name = os.path.basename(p)
        if r.returncode:
            msg = r.stderr.strip().replace(p, name).split(": ", 2)[-1]
            lines.append("| `%s` | %s | – | – | refused: %s | | | |" % (name, os.path.basename(os.path.dirname(p)),
                                                                     msg.replace("|", "/")))
            continue
        rep = report_of(r.stderr)
        m = rep["mapping"]
        j = m["joints"]
        lim = rep.get("outside_limits", {})
        worst = sorted(lim.items(), key=lambda kv: -kv[1])[:3]
        lines.append("| `%s` | %s, %.2f fps | %d | %d | `%s` (%s%s) | `%s` `%s` `%s` | %s | %s |" % (
            name, os.path.basename(os.path.dirname(p)), rep["source_fps"], rep["source_frames"],
            rep["frames"], m["hand_joint"], m["hand"], ", both hands in the file" if m["both_hands_in_file"] else "",
            j["index_mcp"], j["index_pip"], j["index_dip"],
            ", ".join("`%s`" % d for d in m["dropped"]) or "–",
            ", ".join("%s %d" % kv for kv in worst) or "none"))
    # a look at two imports
    figs = []
    for p, tag in ((os.path.join(real, "rosemotion_bvh", "test_output.bvh"), "leap"),
                   (os.path.join(real, "manipnet_zxy30", "manipnet_cup1_rightHand_zxy30.bvh"), "manipnet")):
        j = os.path.join(tmp, os.path.basename(p) + ".json")
        if os.path.exists(j):
            svg = os.path.join(ROOT, "docs", "img", "real-import-%s.svg" % tag)
            sh(a.build, "render", "-n", "6", "-c", "6", "-t",
               "%s imported (shigusa import), 6 frames evenly spaced" % os.path.basename(p), "-o", svg, j)
            figs.append(svg)
    # the glove record: import, train, generate, compare
    glove = os.path.join(real, "virtualhandsharp", "mock.txt")
    labels = os.path.join(ROOT, "docs", "real-data", "virtualhandsharp-mock.txt")
    rec_json = os.path.join(tmp, "vhs", "mock.json")
    os.makedirs(os.path.dirname(rec_json))
    r = sh(a.build, "import", "--glove", os.path.join(ROOT, "config", "import", "cyberglove22.glove"),
           "--labels", labels, glove, "-o", rec_json)
    rec = json.load(open(rec_json))
    model = os.path.join(tmp, "vhs.shg")
    sh(a.build, "train", "--quiet", "--corpus", os.path.dirname(rec_json), "-o", model)
    fps = rec["fps"]
    seq = ["%s:%.4f" % (s["label"], (s["end"] - s["start"]) / fps) for s in rec["labels"]]
    gen = json.loads(sh(a.build, "synth", "-m", model, "-f", "json", *seq).stdout)
    R, G = rec["frames"], gen["angles"]
    T = min(len(R), len(G))
    # hold poses: the middle half of every segment, per label, per finger
    hold = {}
    for s in rec["labels"]:
        n = s["end"] - s["start"]
        a0, a1 = s["start"] + n // 4, s["end"] - n // 4
        for t in range(a0, min(a1, T)):
            hold.setdefault(s["label"], []).append(t)
    glines = ["| label | frames held | " + " | ".join("%s rec / gen" % f for f in FINGERS) + " | worst |",
              "|---|---:|" + "---:|" * 5 + "---:|"]
    for lab in ("g", "c", "p"):
        ts = hold.get(lab, [])
        if not ts:
            continue
        cells, worst = [], 0
        for k in range(5):
            fr = sum(flexion(R[t], k) for t in ts) / len(ts)
            fg = sum(flexion(G[t], k) for t in ts) / len(ts)
            worst = max(worst, abs(fr - fg))
            cells.append("%.0f / %.0f" % (fr, fg))
        glines.append("| %s | %d | %s | %.1f° |" % (lab, len(ts), " | ".join(cells), worst))
    rms = (sum((R[t][c] - G[t][c]) ** 2 for t in range(T) for c in range(45)) / (45 * T)) ** 0.5
    plot(R, G, rec["labels"], fps, os.path.join(ROOT, "docs", "img", "real-glove-flexion.svg"))
    # the three poses, recorded and generated, at the middle of their first hold
    cells = []
    for lab in ("g", "c", "p"):
        s = next(x for x in rec["labels"] if x["label"] == lab and x["start"] > 0)
        cells.append((s["start"] + s["end"]) // 2)
    frames = ",".join(str(t) for t in cells)
    sh(a.build, "render", "-f", frames, "-c", "3", "-t", "recorded (CyberGlove record): g, c, p",
       "-o", os.path.join(ROOT, "docs", "img", "real-glove-recorded.svg"), rec_json)
    gen_rec = os.path.join(tmp, "gen.json")
    sh(a.build, "synth", "-m", model, "-f", "recording", "-o", gen_rec, *seq)
    sh(a.build, "render", "-f", frames, "-c", "3", "-t", "generated by the model trained on it: g, c, p",
       "-o", os.path.join(ROOT, "docs", "img", "real-glove-generated.svg"), gen_rec)
    text = ["<!-- real-data -->",
            "Made by `make real-data` (scripts/real-data.py) from `%s`." % os.path.relpath(real, ROOT), "",
            "**BVH imports** (`shigusa import FILE -o OUT.json`, names recognised, no map):", ""] + lines + [
            "", "**The glove record** (`shigusa import --glove config/import/cyberglove22.glove --labels "
            "docs/real-data/virtualhandsharp-mock.txt mock.txt`): %d rows at 24 fps → %d frames at 30 fps, "
            "%d segments; a model trained on it alone (`shigusa train`), then `shigusa synth` of the record's "
            "own %d labels with the record's durations (`g:0.9167 ...`)." % (
                len(open(glove).read().strip().splitlines()), len(R), len(rec["labels"]), len(seq)), "",
            "Finger flexion (sum of the three X angles, degrees) in the middle half of every hold, "
            "recorded / generated:", ""] + glines + [
            "", "Over all %d frames and 45 channels the generated trajectory is %.1f° RMS from the record." % (T, rms),
            "<!-- /real-data -->"]
    block = "\n".join(text) + "\n"
    if a.print:
        print(block)
        return 0
    doc = os.path.join(ROOT, "docs", "real-data.md")
    s = open(doc).read()
    i, j = s.index("<!-- real-data -->"), s.index("<!-- /real-data -->") + len("<!-- /real-data -->\n")
    open(doc, "w").write(s[:i] + block + s[j:])
    print("real-data: wrote docs/real-data.md and docs/img/real-*.svg")
    return 0


if __name__ == "__main__":
    sys.exit(main())
