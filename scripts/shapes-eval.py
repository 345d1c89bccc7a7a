#!/usr/bin/env python3
"""shapes-eval.py - every shape of the table against the simulator's own
recordings of it (docs/hand-shapes.md).

For each shape S of config/shapes.txt the project simulator performs S five
times between protocol shapes (a held-out recording: never trained on); the
model generates the same label sequence with its own durations; the error of
a finger is the RMS over its 9 angles of the difference between the mean
poses over the central half of the generated and recorded segments of S
(as in docs/experiment.md), averaged over the five instances.

  scripts/shapes-eval.py [--build build] [--model MODEL] [--json OUT] [--markdown OUT]
                         [--figures DIR] [--composed N] [--docs-sim]

Without --model the protocol (build/corpus/protocol) is trained first.
Exit status 1 when a shape fails to synthesize.
"""
import argparse, json, math, os, subprocess, sys, tempfile

FINGERS = ["thumb", "index", "middle", "ring", "little"]
PROTOCOL = ["p", "g", "c", "claw", "0", "bent_flat", "rest", "b", "3", "ily"]


def run(*args):
    r = subprocess.run([str(a) for a in args], capture_output=True, text=True)
    if r.returncode:
        raise RuntimeError("%s: %s" % (" ".join(map(str, args[:3])), r.stderr.strip()))
    return r


def central_mean(frames, seg):
    a, b = seg["start"], seg["end"]
    n = b - a
    lo, hi = a + n // 4, max(a + n // 4 + 1, b - n // 4)
    return [sum(frames[t][c] for t in range(lo, hi)) / (hi - lo) for c in range(45)]


def errors(gen, rec, label):
    acc = {f: [] for f in FINGERS}
    for sg, sr in zip(gen["labels"], rec["labels"]):
        assert sg["label"] == sr["label"]
        if sr["label"] != label:
            continue
        pg, pr = central_mean(gen["frames"], sg), central_mean(rec["frames"], sr)
        for f, name in enumerate(FINGERS):
            e = [pg[c] - pr[c] for c in range(9 * f, 9 * f + 9)]
            acc[name].append(math.sqrt(sum(x * x for x in e) / 9))
    return {f: sum(v) / len(v) for f, v in acc.items()}


def table(top):
    shapes = []
    for line in open(os.path.join(top, "config", "shapes.txt")):
        line = line.split("#")[0].split()
        if line:
            shapes.append(line)
    return shapes


def main():
    top = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default=os.path.join(top, "build"))
    ap.add_argument("--model")
    ap.add_argument("--json")
    ap.add_argument("--markdown")
    ap.add_argument("--instances", type=int, default=5)
    ap.add_argument("--composed", type=int, default=12)
    ap.add_argument("--figures", help="write DIR/shapes-recorded.svg and DIR/shapes-generated.svg")
    ap.add_argument("--docs-sim", action="store_true",
                    help="record the protocol and the held-out shapes with scripts/docs-sim.py "
                         "(written from the docs alone) instead of shigusa simulate")
    a = ap.parse_args()
    sh = os.path.join(a.build, "shigusa")
    tmp = tempfile.mkdtemp(prefix="shapes-eval.")
    docsim = os.path.join(top, "scripts", "docs-sim.py")
    shapes_txt = os.path.join(top, "config", "shapes.txt")

    def record(seed, labels, out):
        if a.docs_sim:
            run(sys.executable, docsim, shapes_txt, seed, " ".join(labels), out)
        else:
            run(sh, "simulate", "--seed", str(seed), "--perform", " ".join(labels), "-o", out)

    model = a.model
    if not model:
        model = os.path.join(tmp, "protocol.shg")
        corpus = os.path.join(a.build, "corpus", "protocol")
        if a.docs_sim:
            import random
            rnd, seq, prev = random.Random(5), [], None
            for _ in range(200):
                prev = rnd.choice([p for p in PROTOCOL if p != prev])
                seq.append(prev)
            seq[0] = seq[-1] = "rest"
            corpus = os.path.join(tmp, "docs-corpus")
            os.makedirs(corpus)
            record(77, seq, os.path.join(corpus, "protocol.json"))
        run(sh, "train", "--quiet", "--corpus", corpus, "-o", model)
    info = json.loads(run(sh, "info", model).stdout)
    seen = set(info["labels_seen"])
    rows = []
    bad = 0
    for i, s in enumerate(table(top)):
        name = s[0]
        others = [p for p in PROTOCOL if p != name]
        seq = ["rest"]
        for k in range(a.instances):
            seq += [name, others[(i + 3 * k) % len(others)]]
        seq[-1] = "rest" if name != "rest" else "p"
        rec_path = os.path.join(tmp, "rec-%s.json" % name)
        gen_path = os.path.join(tmp, "gen-%s.json" % name)
        record(101 + i, seq, rec_path)
        try:
            run(sh, "synth", "-m", model, "-f", "recording", "-o", gen_path, " ".join(seq))
        except RuntimeError as e:
            print("%s: does not synthesize: %s" % (name, e), file=sys.stderr)
            bad += 1
            continue
        e = errors(json.load(open(gen_path)), json.load(open(rec_path)), name)
        rows.append({"shape": name, "states": s[1:7], "trained": name in seen, "error": e,
                     "worst": max(e.values())})
    # composed shapes: the thumb, middle, ring, little and spread of A with
    # the index of B, defined in the request (--shapes); each finger's hold
    # against the hold of its source shape, both generated by the model
    tab = {t[0]: t for t in table(top)}
    names = sorted(tab)
    comp = []
    holds = {}

    def hold(label, shapes_file=None):
        if (label, shapes_file) in holds:
            return holds[(label, shapes_file)]
        out = os.path.join(tmp, "hold.json")
        args = [sh, "synth", "-m", model, "-f", "recording", "-o", out]
        if shapes_file:
            args += ["--shapes", shapes_file]
        run(*(args + ["rest %s rest" % label]))
        g = json.load(open(out))
        pose = central_mean(g["frames"], g["labels"][1])
        holds[(label, shapes_file)] = pose
        return pose

    for k in range(a.composed):
        A = names[(7 * k + 3) % len(names)]
        B = names[(11 * k + 5) % len(names)]
        if tab[A][2] == tab[B][2]:
            B = names[(11 * k + 6) % len(names)]
        st = list(tab[A][1:7])
        st[1] = tab[B][2]
        f = os.path.join(tmp, "comp%d.txt" % k)
        open(f, "w").write("composed %s\n" % " ".join(st))
        pc, pa, pb = hold("composed", f), hold(A), hold(B)
        e = {}
        for i, name in enumerate(FINGERS):
            src = pb if name == "index" else pa
            d = [pc[c] - src[c] for c in range(9 * i, 9 * i + 9)]
            e[name] = math.sqrt(sum(x * x for x in d) / 9)
        comp.append({"thumb_and_others_of": A, "index_of": B, "states": st, "error": e,
                     "worst": max(e.values())})
    if a.json:
        json.dump({"model": info["version"], "shapes": rows, "composed": comp}, open(a.json, "w"),
                  indent=1)
    L = ["| shape | thumb | index | middle | ring | little | spread | trained | " +
         " | ".join("%s °" % f for f in FINGERS) + " | worst ° |",
         "|---|---|---|---|---|---|---|---|" + "---:|" * 6]
    for r in rows:
        L.append("| `%s` | %s | %s | %s | %s |" % (
            r["shape"], " | ".join(r["states"]), "yes" if r["trained"] else "",
            " | ".join("%.1f" % r["error"][f] for f in FINGERS), "%.1f" % r["worst"], ))
        L[-1] = L[-1].replace(" | |", " |")
    held = [r["worst"] for r in rows if not r["trained"]]
    L.append("")
    L.append("Held-out shapes: %d, worst finger median %.1f°, largest %.1f°; trained shapes: %d." % (
        len(held), sorted(held)[len(held) // 2] if held else 0, max(held) if held else 0,
        len(rows) - len(held)))
    L.append("")
    L.append("| composed: thumb, middle, ring, little, spread of | index of | " +
             " | ".join("%s °" % f for f in FINGERS) + " | worst ° |")
    L.append("|---|---|" + "---:|" * 6)
    for c in comp:
        L.append("| `%s` | `%s` | %s | %.1f |" % (c["thumb_and_others_of"], c["index_of"],
                 " | ".join("%.1f" % c["error"][f] for f in FINGERS), c["worst"]))
    if comp:
        L.append("")
        L.append("Composed shapes: %d, largest finger difference from its source %.1f°." % (
            len(comp), max(c["worst"] for c in comp)))
    text = "\n".join(L) + "\n"
    if a.figures:
        every = " ".join(t[0] for t in table(top))
        rec = os.path.join(tmp, "all-rec.json")
        gen = os.path.join(tmp, "all-gen.json")
        run(sh, "simulate", "--seed", "7", "--perform", every, "-o", rec)
        run(sh, "synth", "-m", model, "-f", "recording", "-o", gen, every)
        run(sh, "render", "--columns", "9", "--title",
            "the simulator's recording of every shape (config/shapes.txt), one frame a shape",
            "-o", os.path.join(a.figures, "shapes-recorded.svg"), rec)
        run(sh, "render", "--columns", "9", "--title",
            "generated by the default model (trained on the ten protocol shapes)",
            "-o", os.path.join(a.figures, "shapes-generated.svg"), gen)
    if a.markdown:
        open(a.markdown, "w").write(text)
    print(text)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
