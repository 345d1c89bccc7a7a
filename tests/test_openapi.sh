#!/bin/sh
# test_openapi.sh - the API description (GET /v1/openapi.json) against the
# daemon that serves it: a real OpenAPI 3.1 validator passes it; its paths
# are the route table's; every bound and choice of the synthesis request it
# states is the parser's (the value at a bound is taken, one past it is a
# 422 at its pointer, every enum value is taken, another is refused); and
# every request marked <!-- api-example --> in README.md and docs/*.md is
# sent, as written, to the daemon and its answer checked against the
# description (tests/api_curl records, tests/openapi_check.mjs checks).
# Run by scripts/run-tests.sh (SHG_BUILD names the build directory).
set -u
. tests/daemon_util.shinc
pass=0
fail=0
skip=0
ok() { pass=$((pass + 1)); echo "ok   openapi.$1"; }
bad() { fail=$((fail + 1)); echo "FAIL openapi.$1"; }
J='Content-Type: application/json'
du_start

code=$(curl -s -D "$T/h" -o "$T/openapi.json" -w '%{http_code}' "$U/v1/openapi.json")
if [ "$code" = 200 ] && grep -qi '^content-type: application/json' "$T/h" &&
    python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); sys.exit(d["openapi"] != "3.1.0")' "$T/openapi.json"; then
    ok served
else
    bad "served: $code"
fi

# its paths are the route table's, each once
"$B/shigusad" --print-routes | cut -f1 | sort -u >"$T/routes"
python3 -c 'import json,sys; print("\n".join(sorted(json.load(open(sys.argv[1]))["paths"])))' \
    "$T/openapi.json" >"$T/paths"
if cmp -s "$T/routes" "$T/paths"; then ok paths_are_the_routes; else
    bad "paths_are_the_routes: $(diff "$T/routes" "$T/paths" | tr '\n' ' ')"; fi

# the request's fields are the ones the parser allows
fields=$(curl -s -H "$J" -d '{"labels":"g","nope":1}' "$U/v1/synthesize" |
    sed -n "s/.*(allowed: \([^)]*\)).*/\1/p" | head -n 1 | tr -d ' ' | tr ',' '\n' | sort | tr '\n' ' ')
described=$(python3 -c 'import json,sys; print(" ".join(sorted(json.load(open(sys.argv[1]))["components"]["schemas"]["SynthesizeRequest"]["properties"])))' "$T/openapi.json")
[ -n "$fields" ] && [ "$fields" = "$described " ] && ok fields_are_the_parsers ||
    bad "fields_are_the_parsers: parser '$fields', description '$described'"

# every bound and choice it states holds at the parser: one request each
python3 - "$T/openapi.json" >"$T/probes" <<'EOF'
import json, sys
d = json.load(open(sys.argv[1]))
props = d["components"]["schemas"]["SynthesizeRequest"]["properties"]
for k, s in sorted(props.items()):
    t = s.get("type")
    if t in ("number", "integer") and "maximum" in s:
        hi, lo = s["maximum"], s["minimum"]
        if t == "integer":
            hi, lo = int(hi), int(lo)
        step = 1 if t == "integer" else max(abs(hi) * 0.01, 0.01)
        print(f"{k}\tok\t{json.dumps(hi)}")
        print(f"{k}\tok\t{json.dumps(lo)}")
        print(f"{k}\tbad\t{json.dumps(hi + step)}")
        print(f"{k}\tbad\t{json.dumps(lo - step)}")
    if "enum" in s:
        for v in s["enum"]:
            print(f"{k}\tok\t{json.dumps(v)}")
        print(f"{k}\tbad\t\"not-a-{k}\"")
    if t == "boolean":
        print(f"{k}\tok\ttrue")
        print(f"{k}\tbad\t\"yes\"")
EOF
nprobe=0
nwrong=0
while IFS="$(printf '\t')" read -r field want value; do
    nprobe=$((nprobe + 1))
    body="{\"labels\":\"g 1\",\"$field\":$value}"
    [ "$field" = hand ] && [ "$value" = '"both"' ] && body='{"labels":"g 1","hand":"both","left_labels":"c"}'
    got=$(curl -s -o "$T/pb" -w '%{http_code}' -H "$J" -d "$body" "$U/v1/synthesize")
    if [ "$want" = ok ]; then
        [ "$got" = 200 ] || { nwrong=$((nwrong + 1)); echo "  $field=$value: $got $(head -c 200 "$T/pb")"; }
    else
        if [ "$got" != 422 ] || ! grep -q "\"pointer\":\"/$field\"" "$T/pb"; then
            nwrong=$((nwrong + 1))
            echo "  $field=$value: $got $(head -c 200 "$T/pb")"
        fi
    fi
done <"$T/probes"
[ "$nprobe" -gt 40 ] && [ "$nwrong" -eq 0 ] && ok "bounds_and_choices_hold($nprobe requests)" ||
    bad "bounds_and_choices_hold: $nwrong of $nprobe wrong"

# the problem shape it states is the one errors have
curl -s -H "$J" -d '{"labels":"g wave"}' "$U/v1/synthesize" >"$T/problem.json"
grep -q "labels\[1\] 'wave'" "$T/problem.json" && grep -q '"pointer":"/labels"' "$T/problem.json" &&
    ok messages_count_labels_like_pointers || bad "messages_count_labels_like_pointers: $(cat "$T/problem.json")"

if ! command -v node >/dev/null 2>&1 || [ ! -d "$NODE_PATH/@seriousme/openapi-schema-validator" ] ||
    [ ! -d "$NODE_PATH/ajv" ]; then
    skip=$((skip + 2))
    echo "skip openapi.validator, openapi.documented_examples: node or $NODE_PATH/@seriousme/openapi-schema-validator or ajv missing (scripts/install-deps.sh installs them)"
else
    node tests/openapi_check.mjs "$T/openapi.json" >"$T/v" 2>&1
    if grep -q '^ok description_is_valid_openapi_3_1$' "$T/v"; then ok validator; else
        bad "validator: $(head -c 2000 "$T/v")"; fi

    # the documented examples, in a directory of their own with what they
    # name (build/token, build/corpus/train/train.json), sent to this daemon
    W=$T/work
    mkdir -p "$W/build/corpus/train" "$T/bin" "$T/calls"
    cp "$T/token" "$W/build/token"
    cp "$T/c/train/train.json" "$W/build/corpus/train/train.json"
    # docs/import.md's capture: a BVH and its labels as Audacity writes them
    "$B/shigusa" synth -m "$T/m.shg" -f bvh -p 6 --rig mixamo --units cm g 1 c p g 1 c p \
        >"$W/take.bvh" 2>/dev/null
    "$B/shigusa" synth -m "$T/m.shg" -f json g 1 c p g 1 c p 2>/dev/null | python3 -c '
import json, sys
j = json.load(sys.stdin)
for s in j["segments"]:
    print("%.6f\t%.6f\t%s" % (s["first"] / j["fps"], (s["last"] + 1) / j["fps"], s["label"]))' >"$W/take.txt"
    API_REAL_CURL=$(command -v curl)
    API_CALLS=$T/calls
    export API_REAL_CURL API_CALLS
    printf '#!/bin/sh\nexec sh "%s/tests/api_curl" "$@"\n' "$(pwd)" >"$T/bin/curl"
    chmod +x "$T/bin/curl"
    python3 - "$U" README.md docs/*.md >"$T/examples" <<'EOF'
import re, shlex, sys
url = sys.argv[1]
for path in sys.argv[2:]:
    lines = open(path).read().split("\n")
    i = 0
    while i < len(lines):
        if lines[i].strip() != "<!-- api-example -->":
            i += 1
            continue
        j = i + 1
        while j < len(lines) and not lines[j].strip():
            j += 1
        block, fenced = [], lines[j].startswith("```") if j < len(lines) else False
        if fenced:
            j += 1
            while j < len(lines) and not lines[j].startswith("```"):
                block.append((j + 1, lines[j]))
                j += 1
        else:
            while j < len(lines) and (lines[j].startswith("    ") or not lines[j].strip()):
                if lines[j].strip():
                    block.append((j + 1, lines[j][4:]))
                j += 1
        cmd, start = "", 0
        for no, text in block:
            if not cmd:
                if not text.lstrip().startswith("curl "):
                    continue
                start = no
            cmd += text.rstrip("\\").rstrip() + (" " if text.rstrip().endswith("\\") else "\n")
            try:
                shlex.split(cmd)
            except ValueError:  # a quote still open: the command goes on
                continue
            if text.rstrip().endswith("\\"):
                continue
            c = cmd.strip().replace("http://127.0.0.1:8080", url).replace("localhost:8080", url)
            c = c.replace("JOB_ID", "$JOB_ID").replace("RECORDING_ID", "$RECORDING_ID")
            c = c.replace("MODEL_VERSION", "$MODEL_VERSION")
            print(f"{path}:{start}\t{' '.join(c.split(chr(10)))}")
            cmd = ""
        i = j
EOF
    nex=$(wc -l <"$T/examples")
    : >"$T/calls/count"
    TOKEN=$(cat "$T/token")
    JOB_ID=none
    RECORDING_ID=none
    export TOKEN
    while IFS="$(printf '\t')" read -r src cmd; do
        API_SOURCE=$src
        MODEL_VERSION=$("$API_REAL_CURL" -s "$U/v1/model" | sed -n 's/^{"version":"\([0-9a-f]*\)".*/\1/p')
        export API_SOURCE JOB_ID RECORDING_ID MODEL_VERSION
        (cd "$W" && PATH="$T/bin:$PATH" sh -c "$cmd" >/dev/null 2>"$T/ex.err")
        k=$(cat "$T/calls/count")
        # the ids later examples name: the last recording, the last job (a
        # job is waited for, as its reader would)
        r=$(sed -n 's/.*"id":"\(rec-[0-9a-f]*\)".*/\1/p' "$T/calls/$k.body" 2>/dev/null | head -n 1)
        [ -n "$r" ] && RECORDING_ID=$r
        jb=$(sed -n 's/.*"id":"\(train-[0-9-]*\)".*/\1/p' "$T/calls/$k.body" 2>/dev/null | head -n 1)
        if [ -n "$jb" ] && [ "$jb" != "$JOB_ID" ]; then
            JOB_ID=$jb
            for _ in $(seq 600); do
                "$API_REAL_CURL" -s "$U/v1/train/$JOB_ID" | grep -Eq '"state":"(succeeded|failed)"' && break
                sleep 0.1
            done
        fi
    done <"$T/examples"
    ncalls=$(cat "$T/calls/count")
    node tests/openapi_check.mjs "$T/openapi.json" "$T/calls" >"$T/v" 2>&1
    nok=$(grep -c '^ok .* [A-Z]* /' "$T/v")
    nfail=$(grep -c '^FAIL ' "$T/v")
    grep '^FAIL ' "$T/v" | head -n 10 | sed 's/^/  /'
    if [ "$nex" -ge 15 ] && [ "$ncalls" -eq "$nex" ] && [ "$nok" -eq "$ncalls" ] && [ "$nfail" -eq 0 ]; then
        ok "documented_examples($nex examples, each answer valid against the description)"
    else
        bad "documented_examples: $nex examples, $ncalls calls, $nok valid, $nfail not"
        tail -n 5 "$T/v"
    fi
fi

du_finish
