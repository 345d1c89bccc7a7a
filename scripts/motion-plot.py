#!/usr/bin/env python3
"""motion-plot.py - docs/img/motion.svg: flexion channels before and after
the motion work of docs/synthesis.md ("Motion an animator accepts").

    scripts/motion-plot.py [--build build] [-o docs/img/motion.svg]

Panels: the paper's method on `g g 1 c 3 4 p p`; the default generation on
the same labels; `--gv p`, the paper's and the default; two requests, the
second continued from the last frame of the first.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CHANNELS = [(13, "index PIP", "#c0392b"), (22, "middle PIP", "#27ae60"), (31, "ring PIP", "#2e4fc7"),
            (40, "little PIP", "#9b38b0"), (7, "thumb IP", "#e08a00")]
LO, HI = -90.0, 190.0
W, PH, LEFT = 1100, 150, 60


def synth(build, model, args, labels, tmp):
    out = os.path.join(tmp, "r%d.json" % len(os.listdir(tmp)))
    r = subprocess.run([os.path.join(build, "shigusa"), "synth", "-m", model, "-f", "recording",
                        "-o", out] + args + labels.split(), capture_output=True, text=True)
    if r.returncode:
        sys.exit("shigusa synth failed: " + r.stderr.strip())
    return out, json.load(open(out))["frames"]


def panel(svg, y0, title, parts, total):
    """parts: [(frames, first_frame)], drawn on one time axis of total frames"""
    sx = (W - LEFT - 20) / max(total - 1, 1)
    svg.append('<text x="%d" y="%d" font-size="14" font-family="sans-serif">%s</text>' % (LEFT, y0 + 14, title))
    svg.append('<rect x="%d" y="%d" width="%d" height="%d" fill="none" stroke="#bbb"/>' % (
        LEFT, y0 + 20, W - LEFT - 20, PH))
    for deg in (0, 90, 180):
        y = y0 + 20 + PH - (deg - LO) / (HI - LO) * PH
        svg.append('<text x="%d" y="%.1f" font-size="10" text-anchor="end" font-family="sans-serif">%d°</text>'
                   % (LEFT - 4, y + 3, deg))
        svg.append('<line x1="%d" x2="%d" y1="%.1f" y2="%.1f" stroke="#eee"/>' % (LEFT, W - 20, y, y))
    for frames, t0 in parts:
        if t0 > 0:
            x = LEFT + t0 * sx
            svg.append('<line x1="%.1f" x2="%.1f" y1="%d" y2="%d" stroke="#888" stroke-dasharray="4 3"/>'
                       % (x, x, y0 + 20, y0 + 20 + PH))
        for c, _, col in CHANNELS:
            pts = " ".join("%.1f,%.1f" % (LEFT + (t0 + t) * sx,
                                          y0 + 20 + PH - (min(max(f[c], LO), HI) - LO) / (HI - LO) * PH)
                           for t, f in enumerate(frames))
            svg.append('<polyline points="%s" fill="none" stroke="%s" stroke-width="1.6"/>' % (pts, col))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default="build")
    ap.add_argument("-o", "--output", default=os.path.join(ROOT, "docs", "img", "motion.svg"))
    a = ap.parse_args()
    build = os.path.abspath(a.build)
    model = os.path.join(build, "default.shg")
    seq = "g g 1 c 3 4 p p"
    with tempfile.TemporaryDirectory() as tmp:
        _, paper = synth(build, model, ["--mode", "paper"], seq, tmp)
        _, ours = synth(build, model, [], seq, tmp)
        _, gvp = synth(build, model, ["--mode", "paper", "--gv"], "p", tmp)
        _, gvo = synth(build, model, ["--gv"], "p", tmp)
        first, f1 = synth(build, model, [], "g 1 c", tmp)
        _, f2 = synth(build, model, ["--continue", first], "p 4", tmp)
    rows = [("paper's method: " + seq + " (dips at g g, 1, 4, p p)", [(paper, 0)], len(paper)),
            ("shigusa: " + seq + " (posture continuity, edges at rest)", [(ours, 0)], len(ours)),
            ("paper's method --gv p (leaves the joint limits; clipped here at -90..190°)", [(gvp, 0)], len(gvp)),
            ("shigusa --gv p (bounded GV target, limits kept)", [(gvo, 0)], len(gvo)),
            ("request 'g 1 c', then 'p 4' with --continue (dashed: the join)", [(f1, 0), (f2, len(f1))],
             len(f1) + len(f2))]
    H = len(rows) * (PH + 40) + 40
    svg = ['<svg xmlns="http://www.w3.org/2000/svg" width="%d" height="%d" viewBox="0 0 %d %d">' % (W, H, W, H),
           '<rect width="100%" height="100%" fill="#fff"/>']
    for i, (title, parts, total) in enumerate(rows):
        panel(svg, 10 + i * (PH + 40), title, parts, total)
    x = LEFT
    for _, name, col in CHANNELS:
        svg.append('<rect x="%d" y="%d" width="14" height="4" fill="%s"/>' % (x, H - 22, col))
        svg.append('<text x="%d" y="%d" font-size="12" font-family="sans-serif">%s</text>' % (x + 18, H - 17, name))
        x += 120
    svg.append("</svg>")
    tmpf = a.output + ".tmp"
    open(tmpf, "w").write("\n".join(svg) + "\n")
    os.replace(tmpf, a.output)
    print("motion-plot: wrote " + os.path.relpath(a.output, ROOT))


if __name__ == "__main__":
    main()
