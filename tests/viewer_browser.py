#!/usr/bin/env python3
"""viewer_browser.py URL OUTDIR - the viewer (GET /) in headless Chromium.

Drives Debian's chromium through the DevTools protocol over a pipe
(--remote-debugging-pipe: NUL-separated JSON on fds 3 and 4; no WebSocket
library, no npm package) and checks what a user would see:

  - the page loads with no console error, no exception, no failed request;
  - the canvas is not blank (pixel spread of a screenshot) and animates
    (two screenshots at different times differ), pause stops it;
  - typing an unknown label shows the server's problem detail and stops
    the old animation; a speed of "abc" is refused by the page itself;
  - scrubbing to a frame shows that frame's label (as the JSON of the
    same request, fetched here independently, says);
  - the download buttons save BVH, GLB and CSV of what is shown;
  - hand "both" shows two timelines; a phone-sized window has no
    horizontal scrolling and a visible canvas;
  - the page's own EventSource reads a streamed answer (format sse): every
    frame, in order, as many as the stream's head and end say.

Screenshots go to OUTDIR (viewer-1280x800.png, viewer-390x844.png).
Prints "ok NAME" / "FAIL NAME" lines; exit status 1 if anything failed.
"""
import base64
import json
import os
import struct
import subprocess
import sys
import tempfile
import time
import urllib.request
import zlib

URL, OUT = sys.argv[1].rstrip("/"), sys.argv[2]
CHROMIUM = os.environ.get("SHG_CHROMIUM", "chromium")
failed = 0


def check(name, good, detail=""):
    global failed
    print(("ok   " if good else "FAIL ") + "viewer." + name + (": " + detail if detail else ""))
    sys.stdout.flush()
    if not good:
        failed += 1


class Chromium:
    """One headless browser; one page attached in flat mode."""

    def __init__(self, width, height, profile):
        r_cmd, w_cmd = os.pipe()  # we write, chromium reads (its fd 3)
        r_ev, w_ev = os.pipe()    # chromium writes (its fd 4), we read
        args = [CHROMIUM, "--headless=new", "--remote-debugging-pipe", "--no-sandbox",
                "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                "--no-first-run", "--no-default-browser-check", "--disable-extensions",
                "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--mute-audio", "--hide-scrollbars",
                "--user-data-dir=" + profile, "--window-size=%d,%d" % (width, height),
                "about:blank"]
        # a shell puts the pipe ends on fds 3 and 4, then execs chromium
        self.proc = subprocess.Popen(
            ["sh", "-c", 'exec "$@" 3<&%d 4>&%d' % (r_cmd, w_ev), "sh"] + args,
            pass_fds=(r_cmd, w_ev), stdout=subprocess.DEVNULL,
            stderr=open(os.path.join(OUT, "chromium.log"), "ab"))
        os.close(r_cmd)
        os.close(w_ev)
        self.wr, self.rd = w_cmd, r_ev
        self.buf = b""
        self.next_id = 0
        self.events = []
        self.session = None

    def _read_message(self, deadline):
        while b"\0" not in self.buf:
            if time.time() > deadline:
                raise TimeoutError("no message from chromium")
            chunk = os.read(self.rd, 1 << 20)
            if not chunk:
                raise EOFError("chromium closed its pipe")
            self.buf += chunk
        msg, self.buf = self.buf.split(b"\0", 1)
        return json.loads(msg)

    def send(self, method, params=None, session=True, timeout=60):
        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params or {}}
        if session and self.session:
            msg["sessionId"] = self.session
        os.write(self.wr, json.dumps(msg).encode() + b"\0")
        deadline = time.time() + timeout
        while True:
            m = self._read_message(deadline)
            if m.get("id") == self.next_id:
                if "error" in m:
                    raise RuntimeError("%s: %s" % (method, m["error"]))
                return m.get("result", {})
            self.events.append(m)

    def pump(self, seconds):
        """Read events for a while (the page runs on its own meanwhile)."""
        deadline = time.time() + seconds
        import select
        while time.time() < deadline:
            if b"\0" in self.buf:
                self.events.append(self._read_message(deadline + 1))
                continue
            r, _, _ = select.select([self.rd], [], [], max(0, deadline - time.time()))
            if r:
                chunk = os.read(self.rd, 1 << 20)
                if not chunk:
                    raise EOFError("chromium closed its pipe")
                self.buf += chunk

    def open_page(self, width, height, mobile=False):
        t = self.send("Target.createTarget", {"url": "about:blank"}, session=False)
        a = self.send("Target.attachToTarget", {"targetId": t["targetId"], "flatten": True},
                      session=False)
        self.session = a["sessionId"]
        for m in ("Page.enable", "Runtime.enable", "Log.enable", "Network.enable"):
            self.send(m)
        self.send("Emulation.setDeviceMetricsOverride",
                  {"width": width, "height": height, "deviceScaleFactor": 2 if mobile else 1,
                   "mobile": mobile})
        if mobile:
            self.send("Emulation.setTouchEmulationEnabled", {"enabled": True})

    def eval(self, expr):
        r = self.send("Runtime.evaluate", {"expression": expr, "returnByValue": True,
                                           "awaitPromise": True})
        if "exceptionDetails" in r:
            raise RuntimeError("page: %s" % r["exceptionDetails"].get("text"))
        return r["result"].get("value")

    def wait_for(self, expr, timeout=60):
        deadline = time.time() + timeout
        while time.time() < deadline:
            v = self.eval(expr)
            if v:
                return v
            self.pump(0.1)
        return None

    def screenshot(self, clip=None, scale=1):
        p = {"format": "png", "captureBeyondViewport": False}
        if clip:
            p["clip"] = dict(clip, scale=scale)
        return base64.b64decode(self.send("Page.captureScreenshot", p)["data"])

    def click(self, selector):
        r = self.eval("(() => { const e = document.querySelector(%s); const b = "
                      "e.getBoundingClientRect(); return [b.x + b.width / 2, b.y + b.height / 2]; })()"
                      % json.dumps(selector))
        for kind in ("mousePressed", "mouseReleased"):
            self.send("Input.dispatchMouseEvent", {"type": kind, "x": r[0], "y": r[1],
                                                   "button": "left", "clickCount": 1})

    def type_into(self, selector, text):
        self.click(selector)
        self.eval("document.querySelector(%s).select()" % json.dumps(selector))
        self.send("Input.insertText", {"text": text})

    def press_enter(self):
        for kind in ("keyDown", "keyUp"):
            self.send("Input.dispatchKeyEvent", {"type": kind, "key": "Enter", "code": "Enter",
                                                 "windowsVirtualKeyCode": 13, "text": "\r"})

    def problems(self, since=0):
        """Console errors, exceptions and failed requests seen (from event
        number since on)."""
        out = []
        for m in self.events[since:]:
            meth, p = m.get("method"), m.get("params", {})
            if meth == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                out.append("console.%s: %s" % (p["type"], " ".join(
                    str(a.get("value", a.get("description", ""))) for a in p.get("args", []))))
            elif meth == "Runtime.exceptionThrown":
                d = p.get("exceptionDetails", {})
                out.append("exception: %s %s" % (d.get("text"), d.get("exception", {}).get("description", "")))
            elif meth == "Log.entryAdded" and p["entry"].get("level") == "error":
                out.append("log: %s (%s)" % (p["entry"].get("text"), p["entry"].get("url", "")))
            elif meth == "Network.loadingFailed":
                out.append("request failed: %s" % p.get("errorText"))
        return out

    def close(self):
        try:
            self.send("Browser.close", session=False, timeout=10)
        except Exception:
            pass
        try:
            self.proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


def png_pixels(data):
    """(width, height, rows of RGB(A) bytes) of an 8-bit non-interlaced PNG."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, w = 8, b"", 0
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert depth == 8 and interlace == 0 and ctype in (2, 6), (depth, ctype, interlace)
            bpp = 3 if ctype == 2 else 4
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    stride = w * bpp
    rows, prev = [], bytearray(stride)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + ((a + b) >> 1)) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(line)
        prev = line
    return w, h, bpp, rows


def pixels(data):
    w, h, bpp, rows = png_pixels(data)
    return [tuple(r[i:i + 3]) for r in rows for i in range(0, w * bpp, bpp)]


def grey(data):
    return [(r * 299 + g * 587 + b * 114) // 1000 for r, g, b in pixels(data)]


def spread(data):
    """Standard deviation of the grey levels, and the share of pixels whose
    colour is more than 24 levels (in some channel) from the most common
    one (the background)."""
    px = pixels(data)
    g = [(r * 299 + gg * 587 + b * 114) // 1000 for r, gg, b in px]
    mean = sum(g) / len(g)
    sd = (sum((x - mean) ** 2 for x in g) / len(g)) ** 0.5
    counts = {}
    for p in px:
        counts[p] = counts.get(p, 0) + 1
    bg = max(counts, key=counts.get)
    off = sum(1 for p in px if max(abs(p[0] - bg[0]), abs(p[1] - bg[1]), abs(p[2] - bg[2])) > 24)
    return sd, off / len(px)


def mean_abs_diff(a, b):
    ga, gb = grey(a), grey(b)
    return sum(abs(x - y) for x, y in zip(ga, gb)) / len(ga)


def post(body):
    req = urllib.request.Request(URL + "/v1/synthesize", json.dumps(body).encode(),
                                 {"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.read()


def canvas_clip(br):
    r = br.eval("JSON.stringify(document.getElementById('view').getBoundingClientRect())")
    r = json.loads(r)
    return {"x": r["x"], "y": r["y"], "width": r["width"], "height": r["height"]}


def desktop(profile):
    br = Chromium(1280, 800, profile)
    try:
        br.open_page(1280, 800)
        br.send("Browser.setDownloadBehavior", {"behavior": "allow", "downloadPath": dl,
                                                "eventsEnabled": True}, session=False)
        br.send("Page.navigate", {"url": URL + "/"})
        st = br.wait_for("window.shigusa && ['playing', 'error'].includes(window.shigusa.status)"
                         " && window.shigusa.status")
        check("loads_and_plays", st == "playing", "status %s, error %r" % (
            st, br.eval("window.shigusa && window.shigusa.error")))
        if st != "playing":
            return
        br.pump(0.5)
        probs = br.problems()
        check("no_console_errors", not probs, "; ".join(probs))
        model = br.eval("window.shigusa.model")
        shown = br.eval("document.getElementById('model').textContent")
        check("shows_model_version", len(model) == 16 and model in shown, shown)
        frames = br.eval("window.shigusa.frames")
        body = br.eval("window.shigusa.body")
        st_json, js = post(dict(body, format="json", precision=2))
        ref = json.loads(js) if st_json == 200 else {}
        check("frames_as_the_server_says", frames == ref.get("frames"),
              "page %s, server %s" % (frames, ref.get("frames")))
        ntl = br.eval("document.querySelectorAll('#timeline .seg').length")
        check("timeline_has_a_block_per_label", ntl == len(ref.get("segments", [])) == 6, str(ntl))

        clip = canvas_clip(br)
        a = br.screenshot(clip, 0.25)
        sd, share = spread(a)
        check("canvas_not_blank", sd > 8 and share > 0.03,
              "grey level sd %.1f, %.1f %% of pixels off the background" % (sd, 100 * share))
        f0 = br.eval("window.shigusa.frame")
        # a hold is still by design: play on until another label's frames
        # are showing (at least 0.7 s, at most 4 s), so that the two shots
        # are not two moments of one still hold
        segs = ref.get("segments", [])

        def seg_of(f):
            return next((i for i, g in enumerate(segs) if g["first"] <= f <= g["last"]), -1)

        br.pump(0.7)
        for _ in range(17):
            if seg_of(br.eval("window.shigusa.frame")) != seg_of(f0):
                break
            br.pump(0.2)
        b = br.screenshot(clip, 0.25)
        f1 = br.eval("window.shigusa.frame")
        d = mean_abs_diff(a, b)
        check("it_animates", d > 0.3 and f1 != f0,
              "frames %d -> %d, mean grey difference %.2f" % (f0, f1, d))
        shot = br.screenshot()
        with open(os.path.join(OUT, "viewer-1280x800.png"), "wb") as f:
            f.write(shot)

        # pause: the frame and the picture stay
        br.click("#play")
        br.pump(0.3)
        p0, s0 = br.eval("window.shigusa.frame"), br.screenshot(clip, 0.25)
        br.pump(0.6)
        p1, s1 = br.eval("window.shigusa.frame"), br.screenshot(clip, 0.25)
        check("pause_stops_it", br.eval("window.shigusa.status") == "paused" and p0 == p1
              and mean_abs_diff(s0, s1) < 0.05, "frames %d, %d" % (p0, p1))

        # scrubbing: each frame shows the label the server's JSON gives it
        segs = ref.get("segments", [])
        probes = sorted({0, frames - 1} | {s["first"] for s in segs} | {s["last"] for s in segs}
                        | {(s["first"] + s["last"]) // 2 for s in segs})
        wrong = []
        for f in probes:
            br.eval("(() => { const s = document.getElementById('scrub'); s.value = %d; "
                    "s.dispatchEvent(new Event('input')); })()" % f)
            want = next(s["label"] for s in segs if s["first"] <= f <= s["last"])
            got = br.eval("document.getElementById('now').textContent")
            hi = br.eval("[...document.querySelectorAll('#timeline .seg')].findIndex("
                         "b => b.classList.contains('now'))")
            k = next(i for i, s in enumerate(segs) if s["first"] <= f <= s["last"])
            counter = br.eval("document.getElementById('counter').textContent")
            if got != want or hi != k or not counter.startswith("frame %d /" % f):
                wrong.append("frame %d: shows %r (block %s, %r), want %r (block %d)"
                             % (f, got, hi, counter, want, k))
        check("scrubbing_shows_the_frames_label", not wrong and len(probes) > 10,
              "%d frames probed; %s" % (len(probes), "; ".join(wrong[:3])))
        # a click on a timeline block goes to its first frame
        br.click("#timeline .seg:nth-child(4)")
        check("timeline_click_seeks", br.eval("window.shigusa.frame") == segs[3]["first"],
              "frame %s, want %d" % (br.eval("window.shigusa.frame"), segs[3]["first"]))

        # downloads of what is shown
        before = set(os.listdir(dl))
        for fmt in ("bvh", "glb", "csv"):
            br.click("#downloads button[data-format=%s]" % fmt)
            br.pump(0.2)
        deadline = time.time() + 30
        while time.time() < deadline and len(set(os.listdir(dl)) - before) < 3:
            br.pump(0.2)
        got = {n.rsplit(".", 1)[-1]: os.path.join(dl, n) for n in set(os.listdir(dl)) - before
               if not n.endswith(".crdownload")}
        ok_dl = set(got) == {"bvh", "glb", "csv"}
        if ok_dl:
            bvh = open(got["bvh"]).read()
            glb = open(got["glb"], "rb").read()
            csv = open(got["csv"]).read().strip().splitlines()
            _, ref_csv = post(dict(body, format="csv"))
            ok_dl = (bvh.startswith("HIERARCHY") and ("Frames: %d" % frames) in bvh and
                     glb[:4] == b"glTF" and csv == ref_csv.decode().strip().splitlines())
        check("downloads_bvh_glb_csv", ok_dl, ", ".join(sorted(os.path.basename(v) for v in got.values())))

        # a speed the server would refuse is refused here first, with the range
        br.click("#play")
        br.type_into("#speed", "abc")
        br.press_enter()
        br.wait_for("window.shigusa.status == 'error'", 10)
        err = br.eval("document.getElementById('error').textContent")
        check("bad_speed_is_refused", "speed" in err and "0.1 to 10" in err and
              br.eval("window.shigusa.frames") == 0, err)
        br.type_into("#speed", "1")

        # an unknown label: the server's detail, and the old animation stops
        br.click("#generate")
        br.wait_for("window.shigusa.status == 'playing'", 30)
        nev = len(br.events)
        br.type_into("#labels", "g zz p")
        br.press_enter()
        st = br.wait_for("window.shigusa.status != 'playing' && window.shigusa.status != 'loading'"
                         " && window.shigusa.status", 30)
        err = br.eval("document.getElementById('error').textContent")
        code, pj = post(dict(body, labels="g zz p", format="glb"))
        detail = json.loads(pj).get("detail", "") if code >= 400 else ""
        check("unknown_label_shows_the_servers_detail",
              st == "error" and code in (400, 422) and detail and err == detail,
              "%d: %r vs %r" % (code, err, detail))
        # (the error's box above the stage pushes it down: where it is now)
        c = br.screenshot(canvas_clip(br), 0.25)
        sd, share = spread(c)
        check("error_stops_the_old_animation", br.eval("window.shigusa.frames") == 0 and share < 0.01,
              "%.2f %% of the canvas off the background" % (100 * share))
        # the only console entry since is the browser's own line about the 4xx
        new = br.problems(nev)
        check("error_logs_only_the_4xx", all("status of %d" % code in p for p in new),
              "; ".join(new))

        # both hands: two timelines, two hands on the canvas
        br.type_into("#labels", "g 1 c")
        br.eval("(() => { const h = document.getElementById('hand'); h.value = 'both'; "
                "h.dispatchEvent(new Event('change')); })()")
        br.type_into("#left-labels", "p 4 4")
        br.click("#generate")
        st = br.wait_for("window.shigusa.status == 'playing'", 30)
        rows = br.eval("[...document.querySelectorAll('#timeline .row')].map(r => r.dataset.side"
                       " + ':' + r.querySelectorAll('.seg').length).join(' ')")
        sd, share = spread(br.screenshot(clip, 0.25))
        check("both_hands", st and rows == "right:3 left:3" and share > 0.04,
              "%s, %.1f %% of pixels" % (rows, 100 * share))
        # a browser's own stream reader: EventSource on GET (it cannot POST)
        br.eval("""(() => { const s = window.__sse = {frames: 0, inorder: true, meta: null,
                                                     end: null, errors: 0};
            const es = new EventSource('/v1/synthesize?labels=g+1+c+3+4+p&format=sse');
            es.addEventListener('meta', e => { s.meta = JSON.parse(e.data); });
            es.onmessage = e => { const f = JSON.parse(e.data);
                                  s.inorder = s.inorder && f.frame === s.frames &&
                                              f.angles.length === 45;
                                  s.frames++; };
            es.addEventListener('end', e => { s.end = JSON.parse(e.data); es.close(); });
            es.onerror = () => { if (!s.end) { s.errors++; es.close(); } };
        })()""")
        sse = br.wait_for("(window.__sse.end || window.__sse.errors) && window.__sse", 30)
        check("event_source_stream", bool(sse) and not sse["errors"] and sse["inorder"] and
              sse["meta"] and sse["frames"] == sse["meta"]["frames"] == sse["end"]["frames"],
              "%r" % ({k: sse[k] for k in ("frames", "inorder", "errors")} if sse else None))
    finally:
        br.close()


def phone(profile):
    br = Chromium(390, 844, profile)
    try:
        br.open_page(390, 844, mobile=True)
        br.send("Page.navigate", {"url": URL + "/"})
        st = br.wait_for("window.shigusa && window.shigusa.status == 'playing'")
        clip = canvas_clip(br)
        sw = br.eval("document.documentElement.scrollWidth")
        sd, share = spread(br.screenshot(clip, 0.25))
        check("phone_sized_window", st and sw <= 390 and clip["width"] > 300 and share > 0.03,
              "scrollWidth %s, canvas %dx%d, %.1f %% of pixels" % (sw, clip["width"], clip["height"],
                                                                  100 * share))
        with open(os.path.join(OUT, "viewer-390x844.png"), "wb") as f:
            f.write(br.screenshot())
        probs = br.problems()
        check("phone_no_console_errors", not probs, "; ".join(probs))
    finally:
        br.close()


os.makedirs(OUT, exist_ok=True)
dl = tempfile.mkdtemp(dir=OUT, prefix="downloads.")
for run in (desktop, phone):
    with tempfile.TemporaryDirectory(dir=OUT, prefix="profile.") as prof:
        try:
            run(prof)
        except Exception as e:  # a broken driver is a failure, not a skip
            check(run.__name__ + "_ran", False, "%s: %s" % (type(e).__name__, e))
sys.exit(1 if failed else 0)
