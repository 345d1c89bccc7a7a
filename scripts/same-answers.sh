#!/bin/sh
# same-answers.sh - do two builds of shigusad answer the same?  For a change
# meant not to alter behaviour (a refactor of the request parser, the
# routes, the stores): both daemons serve one model from their own state
# directory, and each request below goes to both; compared are the status,
# every header but Date, and the body (md5).
#   - ~60 bad requests: every case of tests/test_daemon.c's bad-request
#     test, a bad value of every synthesis field, fields that go together;
#   - ~110 synthesis requests: POST and GET, every format, the options;
#   - the small resources (/healthz, /v1/model, /v1/recordings, 404, 405,
#     OPTIONS, a request needing the token without one).
# (/v1/model's load_seconds and loaded_at_unix, and so its length, are
# the time each daemon loaded its model, and are not compared.)
# Prints each request that differs (with the two answers' heads) and a last
# line "N compared, N differ"; exit status 1 when any differs.
#   scripts/same-answers.sh OLD_SHIGUSAD NEW_SHIGUSAD MODEL
# e.g. git clone -q . /tmp/old && git -C /tmp/old checkout -q REV && make -C /tmp/old -j2 all
#      scripts/same-answers.sh /tmp/old/build/shigusad build/shigusad build/default.shg
set -eu
[ $# -eq 3 ] || {
    echo "usage: scripts/same-answers.sh OLD_SHIGUSAD NEW_SHIGUSAD MODEL" >&2
    exit 2
}
OLD=$1 NEW=$2 MODEL=$3
for f in "$OLD" "$NEW" "$MODEL"; do
    [ -e "$f" ] || {
        echo "same-answers: $f: no such file" >&2
        exit 2
    }
done
command -v curl >/dev/null || {
    echo "same-answers: needs curl" >&2
    exit 2
}
T=$(mktemp -d)
trap 'kill "$pa" "$pb" 2>/dev/null || true; wait 2>/dev/null || true; rm -rf "$T"' EXIT
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
start() { # BINARY NAME -> prints the port; the pid in $T/NAME.pid
    port=$(free_port)
    mkdir -p "$T/$2"
    printf 'same-answers-token\n' >"$T/$2/token"
    "$1" -m "$MODEL" -p "$port" --set state_dir="$T/$2/state" --set token_file="$T/$2/token" \
        >"$T/$2.log" 2>&1 &
    echo $! >"$T/$2.pid"
    i=0
    until curl -s -o /dev/null "http://127.0.0.1:$port/healthz"; do
        i=$((i + 1))
        [ $i -lt 100 ] || {
            echo "same-answers: $1 did not start:" >&2
            cat "$T/$2.log" >&2
            exit 2
        }
        sleep 0.1
    done
    echo "$port"
}
porta=$(start "$OLD" old)
pa=$(cat "$T/old.pid")
portb=$(start "$NEW" new)
pb=$(cat "$T/new.pid")

n=0 bad=0
# one request: METHOD PATH CONTENT-TYPE ACCEPT BODYFILE ("-" for none)
ask() { # PORT OUTPREFIX METHOD PATH CT ACCEPT BODYFILE
    set -- "$@"
    port=$1 out=$2 method=$3 path=$4 ct=$5 acc=$6 body=$7
    set -- -s -o "$out.body" -D "$out.head" -X "$method" --max-time 60
    [ "$ct" = "-" ] || set -- "$@" -H "Content-Type: $ct"
    [ "$acc" = "-" ] || set -- "$@" -H "Accept: $acc"
    [ "$body" = "-" ] || set -- "$@" --data-binary "@$body"
    if [ "$method" = HEAD ]; then
        set -- "$@" -I
    fi
    curl "$@" "http://127.0.0.1:$port$path" || true
    # the head without Date (and its line ends)
    tr -d '\r' <"$out.head" | grep -iv '^date:' >"$out.h" || true
}
same() { # METHOD PATH CT ACCEPT BODY (BODY: text, "-" none, or @FILE)
    method=$1 path=$2 ct=$3 acc=$4 body=$5
    bf=-
    case "$body" in
    -) ;;
    @*) bf=${body#@} ;;
    *)
        printf '%s' "$body" >"$T/body"
        bf=$T/body
        ;;
    esac
    ask "$porta" "$T/a" "$method" "$path" "$ct" "$acc" "$bf"
    ask "$portb" "$T/b" "$method" "$path" "$ct" "$acc" "$bf"
    if [ "$path" = /v1/model ]; then # when and how fast each loaded its model
        for s in a b; do
            sed -E 's/"(load_seconds|loaded_at_unix)":[0-9.]+/"\1":T/g' "$T/$s.body" >"$T/$s.n"
            mv "$T/$s.n" "$T/$s.body"
        done
        sed -i '/^[Cc]ontent-[Ll]ength:/d' "$T/a.h" "$T/b.h"
    fi
    n=$((n + 1))
    if ! cmp -s "$T/a.h" "$T/b.h" || ! cmp -s "$T/a.body" "$T/b.body"; then
        bad=$((bad + 1))
        echo "differs: $method $path $(printf '%.120s' "$body")"
        diff "$T/a.h" "$T/b.h" | sed 's/^/    /' | head -8
        cmp "$T/a.body" "$T/b.body" | sed 's/^/    /' | head -2
        head -c 300 "$T/a.body" | sed 's/^/    old: /'
        echo
        head -c 300 "$T/b.body" | sed 's/^/    new: /'
        echo
    fi
}
J=application/json
post() { same POST /v1/synthesize "$J" - "$1"; }

# ---- bad requests (tests/test_daemon.c's, and a bad value of every field)
for b in '{' '{"labels":[1,' 'nul' '{"labels":"g"}x' '' '{"labels":"g","labels":"p"}' \
    '{"labels":"g","speed":1e999}' '[]' '"g 1"' '{"speed":1}' '{"labels":5}' '{"labels":""}' \
    '{"labels":"   "}' '{"labels":[]}' '{"labels":[["g"]]}' '{"labels":"g 7 p"}' \
    '{"labels":["g","zz"]}' '{"labels":"g a-b"}' \
    '{"labels":[{"label":"g","duration":-1}]}' '{"labels":[{"label":"g","duration":1e9}]}' \
    '{"labels":[{"label":"g","duration":"x"}]}' '{"labels":[{"duration":1}]}' \
    '{"labels":[{"label":"g","x":1}]}' '{"labels":"g","foo":1}' \
    '{"labels":"g","speed":"fast"}' '{"labels":"g","speed":0}' '{"labels":"g","speed":100}' \
    '{"labels":"g","gv":"yes"}' '{"labels":"g","precision":2.5}' '{"labels":"g","precision":12}' \
    '{"labels":"g","format":"wav"}' '{"labels":"g","format":3}' \
    '{"labels":"g","gv_weight":11}' '{"labels":"g","gv_weight":null}' \
    '{"labels":"g","variation":2.5}' '{"labels":"g","variation":-0.1}' \
    '{"labels":"g","seed":-1}' '{"labels":"g","seed":1.5}' '{"labels":"g","seed":9007199254740992}' \
    '{"labels":"g","rig":"Bad Rig"}' '{"labels":"g","rig":7}' '{"labels":"g","hand":"up"}' \
    '{"labels":"g","units":"km"}' '{"labels":"g","hold_edges":1}' \
    '{"labels":"g","start_pose":[1,2]}' '{"labels":"g","start_velocity":[1]}' \
    '{"labels":"g","start_velocity":[0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0]}' \
    '{"labels":"g","start_pose":[0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,900]}' \
    '{"labels":"g","hand":"both"}' '{"labels":"g","left_labels":"p"}' \
    '{"labels":"g","hand":"both","left_labels":"p"}' \
    '{"labels":"g","hand":"both","left_labels":"zz","format":"glb"}' \
    '{"labels":"g","hand":"both","left_labels":"p 7","format":"glb"}' \
    '{"labels":"g","speed":0,"gv":3,"seed":-1}' '{"labels":"g","units":"km","hand":"up"}' \
    '{"labels":"g","rig":"nosuchrig"}' '{"labels":"g","rig":"nosuchrig","format":"bvh"}'; do
    post "$b"
done
long=$(printf 'g c p %.0s' $(seq 1 20))
post "{\"labels\":\"$long\"}"
printf '{"labels":"%s"}' "$(printf 'a%.0s' $(seq 1 100))" >"$T/long_label"
post "@$T/long_label"
python3 -c 'import sys; sys.stdout.write("{\"labels\":\"" + "g " * 100000 + "\"}")' >"$T/many"
post "@$T/many"
same POST /v1/synthesize text/plain - '{"labels":"g"}'
same POST /v1/synthesize - - '{"labels":"g"}'
same POST /v1/synthesize "$J" image/png '{"labels":"g"}'
same PATCH /v1/synthesize - - -
for q in '' '?labels=g+7' '?labels=g&speed=fast' '?labels=g&precision=x' '?labels=g&gv=maybe' \
    '?labels=g&format=wav' '?labels=%ff'; do
    same GET "/v1/synthesize$q" - - -
done

# ---- synthesis: every format, POST and GET, the options
for f in json csv bvh f32 pdf recording lab glb quat quat-f32; do
    post "{\"labels\":\"g 1 c 3 4 p\",\"format\":\"$f\"}"
    post "{\"labels\":\"c p\",\"format\":\"$f\",\"gv\":true}"
    post "{\"labels\":[\"g\",{\"label\":\"c\",\"duration\":0.8},\"p\"],\"format\":\"$f\",\"variation\":1,\"seed\":7}"
    same GET "/v1/synthesize?labels=g+1+c&format=$f" - - -
    same GET "/v1/synthesize?labels=p+3&format=$f&speed=1.5&precision=2" - - -
done
for a in application/json text/csv application/x-bvh application/octet-stream model/gltf-binary \
    '*/*' 'text/csv;q=0.5, application/json'; do
    same POST /v1/synthesize "$J" "$a" '{"labels":"g 1 c"}'
done
for o in '"speed":2' '"speed":0.5' '"gv":true,"gv_weight":0.5' '"precision":0' '"precision":9' \
    '"variation":0.5,"seed":3' '"variation":2,"seed":9007199254740991' '"hold_edges":false' \
    '"rig":"vrm","format":"bvh"' '"rig":"mixamo","format":"glb"' '"rig":"unity","format":"quat"' \
    '"rig":"webxr","format":"glb"' '"hand":"left","format":"bvh"' '"units":"cm","format":"bvh"' \
    '"units":"mm","format":"bvh","hand":"left"' '"hand":"both","left_labels":"p c","format":"glb"' \
    '"hand":"both","left_labels":["p",{"label":"g","duration":0.5}],"format":"glb"' \
    '"start_pose":[0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0]' \
    '"start_pose":[0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0],"start_velocity":[0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,10]' \
    '"format":"csv","speed":3,"gv":true,"variation":1,"seed":11,"precision":3'; do
    post "{\"labels\":\"g 1 c 3 4 p\",$o}"
    post "{\"labels\":\"p g\",$o}"
done
for l in g c p 1 3 4 'g g g' 'c:2 p:0.2' '4 3 1 p c g'; do
    post "{\"labels\":\"$l\"}"
done

# ---- the small resources
same GET /healthz - - -
same HEAD /healthz - - -
same GET /v1/model - - -
same GET /v1/recordings - - -
same GET /v1/recordings/rec-0000000000000000 - - -
same POST /v1/recordings "$J" - '{}'
same POST /v1/train "$J" - '{}'
same POST /v1/model/rollback - - -
same OPTIONS /v1/synthesize - - -
same DELETE /healthz - - -
same PUT /v1/model "$J" - '{}'
same GET /nope - - -
same POST /v1/synthesize/x "$J" - '{}'
same GET / - - -

echo "$n compared, $bad differ"
[ "$bad" -eq 0 ]
