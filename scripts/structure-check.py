#!/usr/bin/env python3
"""structure-check.py - does the tree keep its structural rules?

  scripts/structure-check.py [BUILD]

Checks, each printed as "ok   NAME" or "FAIL NAME: why", and a closing
line "N passed, N failed" (exit 1 when any failed):

  cycles      no dependency cycle between compilation units: unit A
              depends on unit B when A's object uses a function or
              variable that B's object defines (nm), whatever header
              declares it; the programs' mains and the test-only code
              are not units
  layers      core uses nothing of proto, config or daemon; proto nothing
              of config or daemon; config nothing of proto or daemon
              (daemon -> proto -> core, daemon -> config -> core)
  private     no file includes another module's private header (NAME_impl.h
              belongs to NAME.c and the files its own comment names;
              server_impl.h to daemon/, daemon/store/backend.h, common.h,
              pg.h to daemon/store/)
  length      no C file over 800 lines unless a "long-file: REASON"
              comment in its first 30 lines says why
"""
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BUILD = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "build"))
FOLDERS = ["core", "proto", "config", "daemon"]
# the programs' entry points: they use everything and nothing uses them
MAINS = {"daemon/cli.o", "daemon/shigusad.o"}
results = []


def check(name, problems):
    results.append((name, problems))
    if problems:
        print("FAIL %s: %d problem(s)" % (name, len(problems)))
        for p in problems[:40]:
            print("  " + p)
    else:
        print("ok   %s" % name)


def objects():
    objs = []
    for folder in FOLDERS:
        base = os.path.join(BUILD, folder)
        for dirpath, _, files in os.walk(base):
            for f in files:
                if f.endswith(".o"):
                    path = os.path.join(dirpath, f)
                    rel = os.path.relpath(path, BUILD)
                    src = os.path.join(ROOT, rel[:-2] + ".c")
                    if os.path.exists(src):  # not a stale object of a removed file
                        objs.append(rel)
    return sorted(objs)


def symbols(obj):
    out = subprocess.run(["nm", os.path.join(BUILD, obj)], capture_output=True, text=True,
                         check=True).stdout
    defined, used = set(), set()
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[1] in "TDBRCGSV" and parts[1].isupper():
            defined.add(parts[2])
        elif len(parts) == 2 and parts[0] == "U":
            used.add(parts[1])
    return defined, used


def graph(objs):
    defs, uses = {}, {}
    for o in objs:
        d, u = symbols(o)
        uses[o] = u
        for s in d:
            defs.setdefault(s, o)
    edges = {o: set() for o in objs}
    why = {}
    for o in objs:
        for s in uses[o]:
            t = defs.get(s)
            if t and t != o:
                edges[o].add(t)
                why.setdefault((o, t), s)
    return edges, why


def sccs(edges):
    """Tarjan's strongly connected components."""
    index, low, onstack, stack, out = {}, {}, set(), [], []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        onstack.add(v)
        for w in sorted(edges[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in onstack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                onstack.discard(w)
                comp.append(w)
                if w == v:
                    break
            out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def layer_rules(edges, why):
    allowed = {"core": {"core"}, "proto": {"proto", "core"}, "config": {"config", "core"},
               "daemon": {"daemon", "proto", "config", "core"}}
    problems = []
    for a, targets in sorted(edges.items()):
        la = a.split("/")[0]
        for b in sorted(targets):
            lb = b.split("/")[0]
            if lb not in allowed[la]:
                problems.append("%s uses %s of %s" % (a[:-2] + ".c", why[(a, b)], b[:-2] + ".c"))
    return problems


def c_files():
    for folder in FOLDERS + ["tests"]:
        for dirpath, _, files in os.walk(os.path.join(ROOT, folder)):
            for f in sorted(files):
                if f.endswith((".c", ".h")):
                    yield os.path.relpath(os.path.join(dirpath, f), ROOT)


def private_rules():
    problems = []
    # the private headers and who may include them
    owners = {
        "core/model_impl.h": {"core/model.c", "core/train.c"},
        "core/hand_volume_impl.h": {"core/hand_volume.c", "core/hand_separate.c"},
        "core/synth_impl.h": {"core/synth.c", "core/synth_stages.c", "core/synth_timed.c",
                              "core/synth_stream.c"},
    }
    inc = re.compile(r'^\s*#\s*include\s+"([^"]+)"')
    for path in c_files():
        folder = os.path.dirname(path)
        with open(os.path.join(ROOT, path), encoding="utf-8", errors="replace") as f:
            for line in f:
                m = inc.match(line)
                if not m:
                    continue
                h = m.group(1)
                if h == "server_impl.h" and not path.startswith("daemon/"):
                    problems.append("%s includes daemon/server_impl.h" % path)
                if h in ("backend.h", "common.h", "pg.h") and folder != "daemon/store":
                    if os.path.exists(os.path.join(ROOT, "daemon/store", h)) and \
                            not os.path.exists(os.path.join(ROOT, folder, h)):
                        problems.append("%s includes daemon/store/%s" % (path, h))
                for hdr, allowed in owners.items():
                    if h == os.path.basename(hdr) and path != hdr and path not in allowed:
                        problems.append("%s includes %s" % (path, hdr))
    return problems


def length_rules():
    problems = []
    for path in c_files():
        if not path.endswith(".c") or path.startswith("tests/"):
            continue
        with open(os.path.join(ROOT, path), encoding="utf-8", errors="replace") as f:
            lines = f.readlines()
        if len(lines) > 800 and not any("long-file:" in l for l in lines[:30]):
            problems.append("%s: %d lines and no 'long-file: REASON' comment" % (path, len(lines)))
    return problems


def main():
    objs = [o for o in objects() if o not in MAINS]
    if not objs:
        print("structure-check: no objects under %s (build first)" % BUILD)
        print("0 passed, 1 failed")
        return 1
    edges, why = graph(objs)
    cyc = []
    for comp in sccs(edges):
        if len(comp) > 1:
            detail = []
            for a in comp:
                for b in sorted(edges[a]):
                    if b in comp:
                        detail.append("%s -> %s (%s)" % (a[:-2], b[:-2], why[(a, b)]))
            cyc.append("cycle: " + "; ".join(detail))
    check("cycles (%d units)" % len(objs), cyc)
    check("layers", layer_rules(edges, why))
    check("private", private_rules())
    check("length", length_rules())
    failed = sum(1 for _, p in results if p)
    print("%d passed, %d failed" % (len(results) - failed, failed))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
