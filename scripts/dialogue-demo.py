#!/usr/bin/env python3
"""dialogue-demo.py URL [MARKS] - a dialogue agent's gestures on its words.

Reads a TTS engine's word alignment (speech marks: one JSON object a line,
{"time": MS, "type": "word", "value": WORD}, as Amazon Polly writes them;
Azure's WordBoundary events and the word timings of other engines map to
the same), puts a gesture's stroke on the words that carry one, fills the
rest with the relaxed hand, asks shigusad for the motion as an NDJSON
stream and plays it as an avatar would: frame N is due N/fps seconds after
the first one arrives.  Prints the plan, then one line a second of play,
then a summary; exits 1 if a frame was late or a stroke missed its word.

    scripts/dialogue-demo.py http://127.0.0.1:8080 marks.jsonl
    scripts/dialogue-demo.py http://127.0.0.1:8080          (a built-in sentence)

docs/daemon.md ("A dialogue agent") walks through it.
"""
import http.client
import json
import sys
import time
import urllib.parse

# which words carry a gesture, and which shape (config/shapes.txt)
GESTURES = {"you": "point", "your": "point", "this": "point", "okay": "ok", "great": "ok",
            "three": "3", "two": "v", "one": "1", "stop": "flat", "no": "flat",
            "all": "spread", "grab": "fist", "small": "pinch"}

SENTENCE = [  # Polly-style speech marks of "Okay, you get three tries, and this one is small."
    (0, "Okay"), (620, "you"), (900, "get"), (1150, "three"), (1600, "tries"), (2300, "and"),
    (2500, "this"), (2800, "one"), (3100, "is"), (3350, "small")]


def marks(path):
    if not path:
        return [{"time": t, "type": "word", "value": w} for t, w in SENTENCE]
    with open(path) as f:
        return [json.loads(l) for l in f if l.strip()]


def plan(words):
    """Labels with strokes on the gesture words, rest between and after."""
    labels = []
    for m in words:
        if m.get("type") != "word":
            continue
        shape = GESTURES.get(m["value"].strip(".,!?").lower())
        if shape:
            # the stroke on the word's onset; the hold lasts while it is said
            labels.append({"label": shape, "stroke": m["time"] / 1000.0})
    labels.append("rest")
    return labels


def main():
    url = urllib.parse.urlsplit(sys.argv[1])
    words = marks(sys.argv[2] if len(sys.argv) > 2 else None)
    labels = plan(words)
    print("plan:", json.dumps(labels))
    c = http.client.HTTPConnection(url.hostname, url.port or 80, timeout=60)
    body = json.dumps({"labels": labels})
    t0 = time.monotonic()
    c.request("POST", "/v1/synthesize", body=body,
              headers={"Content-Type": "application/json", "Accept": "application/x-ndjson"})
    r = c.getresponse()
    if r.status != 200:
        print("shigusad:", r.status, r.read().decode(errors="replace"))
        return 1
    head = json.loads(r.readline())
    fps = head["fps"]
    late = 0
    first = None
    n = 0
    for line in r:
        msg = json.loads(line)
        if "frame" not in msg or "angles" not in msg:
            if msg.get("warnings"):
                print("warnings:", "; ".join(msg["warnings"]))
            continue
        now = time.monotonic()
        if first is None:
            first = now
            print("first frame after %.1f ms" % ((now - t0) * 1e3))
        due = first + msg["frame"] / fps
        late += now > due + 1.0 / fps  # arrived after the avatar needed it
        if msg["frame"] % int(fps) == 0:
            print("t=%5.2f s frame %5d  index MCP %6.1f deg, thumb CMC %6.1f deg" % (
                msg["frame"] / fps, msg["frame"], msg["angles"][10], msg["angles"][1]))
        n += 1
    # did each stroke land on its word? (the segments name the hold's start)
    missed = 0
    for seg in head["segments"]:
        if "index" not in seg or not isinstance(labels[seg["index"]], dict):
            continue
        want = labels[seg["index"]]["stroke"]
        if abs(seg["stroke"] - want) > 1.0 / fps:
            missed += 1
            print("stroke of %s at %.3f s, its word at %.3f s" % (seg["label"], seg["stroke"], want))
    print("%d frames (%.2f s), %d late, %d strokes off their words" % (n, n / fps, late, missed))
    return 1 if late or missed or n != head["frames"] else 0


if __name__ == "__main__":
    sys.exit(main())
