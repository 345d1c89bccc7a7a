#!/usr/bin/env python3
"""motion-report.py - the motion table of docs/synthesis.md (#10).

For the default model and for models trained on other simulator seeds, run
`shigusa motion` (this project's generation) and `shigusa motion --paper`
(the paper's method as stated) and write the tables between the markers
<!-- motion-report --> and <!-- /motion-report --> of docs/synthesis.md
(--print: to standard output instead).

    scripts/motion-report.py [--build build] [--seeds 2,3] [--print]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def sh(build, *args):
    r = subprocess.run([os.path.join(build, "shigusa")] + list(args), capture_output=True, text=True)
    if r.returncode:
        sys.exit("shigusa %s failed: %s" % (" ".join(args), r.stderr.strip()))
    return r.stdout


def model_for_seed(build, seed, tmp):
    if seed == 1:
        return os.path.join(build, "default.shg"), os.path.join(build, "corpus", "protocol", "protocol.json")
    d = os.path.join(tmp, "seed%d" % seed)
    sh(build, "simulate", "--seed", str(seed), d)
    m = os.path.join(d, "model.shg")
    # the default model's kind: the shape protocol (docs/hand-shapes.md)
    sh(build, "train", "--quiet", "--corpus", os.path.join(d, "protocol"), "-o", m)
    return m, os.path.join(d, "protocol", "protocol.json")


def mode(rep, name):
    for m in rep["modes"]:
        if m["mode"] == name:
            return m
    return None


def table(rows):
    out = ["| model | method | worst dip, every pair of the labels | worst dip, 200 random | boundaries > 5° | "
           "first / last frame error | frames outside the limits: plain, GV, speed 0.5, speed 2, GV speed 2, "
           "variation 1, GV variation 1 (of all frames) | "
           "largest step plain / GV (°/frame) | GV jerk p95 (°/s³) | join jump without / with start pose "
           "(from the last frame plus its velocity), second difference across it |",
           "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for label, rep in rows:
        names = ["plain", "gv", "speed 0.5", "speed 2", "gv speed 2", "variation 1", "gv variation 1"]
        outside = " / ".join(str(mode(rep, n)["outside"]) if mode(rep, n) else "–" for n in names)
        frames = sum(m["frames"] for m in rep["modes"])
        plain, gv = mode(rep, "plain"), mode(rep, "gv")
        j = rep["join"]
        with_start = ("%.0e°, %.1f°/frame²" % (j["jump_with_start"], j["step_change_with_start"])
                      if "jump_with_start" in j else "n/a")
        out.append("| %s | %s | %.1f° (%s) | %.1f° | %d of %d | %.1f° / %.1f° | %s (%d) | %.1f / %.1f "
                   "| %.0f | %.1f° / %s |" % (
                       label, rep["method"], rep["pairs"]["worst_dip"], rep["pairs"]["at"],
                       rep["random"]["worst_dip"], rep["random"]["over_5"], rep["random"]["boundaries"],
                       rep["edges"]["first"], rep["edges"]["last"], outside, frames,
                       plain["max_step"], gv["max_step"], gv["jerk_p95"], j["jump_without_start"],
                       with_start))
    return out


def spreads(rows):
    out = ["| model | source | hold spread (°) | duration mean ± sd (frames) | duration range | "
           "rest residual (°) |",
           "|---|---|---:|---:|---:|---:|"]
    for label, rep in rows:
        for key, name in (("corpus", "training corpus"), ("variation_0", "variation 0"),
                          ("variation_1", "variation 1")):
            s = rep.get(key)
            if s:
                out.append("| %s | %s | %.2f | %.1f ± %.1f | %d–%d | %.3f |" % (
                    label, name, s["hold_spread"], s["duration_mean"], s["duration_sd"],
                    s["duration_min"], s["duration_max"], s["rest_residual"]))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default="build")
    ap.add_argument("--seeds", default="2,3", help="other simulator seeds (default 2,3)")
    ap.add_argument("--print", action="store_true", help="print instead of updating the docs")
    a = ap.parse_args()
    build = os.path.abspath(a.build)
    seeds = [1] + [int(s) for s in a.seeds.split(",") if s]
    rows, srows = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            m, corpus = model_for_seed(build, seed, tmp)
            label = "default (seed 1)" if seed == 1 else "seed %d" % seed
            for paper in (True, False):
                args = ["motion", "-m", m, "--corpus", corpus] + (["--paper"] if paper else [])
                rep = json.loads(sh(build, *args))
                rows.append((label, rep))
                if not paper:
                    srows.append((label, rep))
    cmd = "scripts/motion-report.py --seeds %s" % a.seeds
    text = ["Made by `%s` (`make motion-report`); `shigusa motion -m MODEL` prints one row's "
            "figures as JSON." % cmd, ""] + table(rows) + ["", "Variation (`variation` 1 against 0 "
            "and the model's training corpus; hold spread: the standard deviation over instances of "
            "a label of the angles at its hold frame, mean over labels and angles; rest residual: "
            "`shigusa stats`' hf_rms_still):", ""] + spreads(srows)
    block = "\n".join(text) + "\n"
    if a.print:
        sys.stdout.write(block)
        return
    doc = os.path.join(ROOT, "docs", "synthesis.md")
    s = open(doc, encoding="utf-8").read()
    b, e = "<!-- motion-report -->\n", "<!-- /motion-report -->"
    if b not in s or e not in s:
        sys.exit("docs/synthesis.md has no %s ... %s markers" % (b.strip(), e))
    s = s[:s.index(b) + len(b)] + block + s[s.index(e):]
    tmpf = doc + ".tmp"
    open(tmpf, "w", encoding="utf-8").write(s)
    os.replace(tmpf, doc)
    print("motion-report: wrote the tables into docs/synthesis.md")


if __name__ == "__main__":
    main()
