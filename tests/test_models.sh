#!/bin/sh
# test_models.sh - models as versions on the directory store, with curl
# against the real daemon: a fresh daemon lists the one model it serves
# (its -m file, not stored yet); each training adds a version whose record
# names its job and the recordings it was trained on; activate serves a
# kept version (header and body agree), survives a restart, refuses an
# unknown version (404) and a missing token (401); keep_models bounds what
# is kept.  (The PostgreSQL store and three replicas: test_cluster.sh,
# activate_cluster_wide.)
# Run by scripts/run-tests.sh (SHG_BUILD names the build directory).
set -u
. tests/daemon_util.shinc
pass=0
fail=0
ok() { pass=$((pass + 1)); echo "ok   models.$1"; }
bad() { fail=$((fail + 1)); echo "FAIL models.$1"; }
J='Content-Type: application/json'
du_start --set keep_models=1
A="Authorization: Bearer $(cat "$T/token")"
# "VERSION[*] ..." of the listed models (* the current one), in list order
listing() {
    curl -s "$U/v1/models" | python3 -c 'import json,sys
d = json.load(sys.stdin)
print(" ".join(m["version"] + ("*" if m["current"] else "") + ("" if m["stored"] else "(file)") for m in d["models"]))'
}
field() { # version field: a member of a listed model's training record
    curl -s "$U/v1/models" | python3 -c 'import json,sys
d = json.load(sys.stdin)
m = [m for m in d["models"] if m["version"] == sys.argv[1]][0]
print(json.dumps((m.get("training") or {}).get(sys.argv[2])))' "$1" "$2"
}
served() { curl -s "$U/v1/model" | sed -n 's/^{"version":"\([0-9a-f]*\)".*/\1/p'; }
train() { # -> the new version ("" when the job failed)
    loc=$(curl -s -D - -o /dev/null -H "$A" -H "$J" -d "$1" "$U/v1/train" | tr -d '\r' |
        sed -n 's/^Location: //p')
    for _ in $(seq 600); do
        j=$(curl -s "$U$loc")
        case "$j" in
        *'"state":"succeeded"'*) echo "$j" | sed -n 's/.*"model_version":"\([0-9a-f]*\)".*/\1/p'; return ;;
        *'"state":"failed"'*) return ;;
        esac
        sleep 0.1
    done
}

v0=$(served)
l=$(listing)
[ -n "$v0" ] && [ "$l" = "$v0*(file)" ] && ok fresh_daemon_lists_its_model || bad "fresh_daemon_lists_its_model: '$l' (serving $v0)"

rec=$(curl -s -H "$A" -H "$J" --data-binary @"$T/c/train/train.json" "$U/v1/recordings" |
    sed -n 's/.*"id":"\([a-z0-9-]*\)".*/\1/p')
v1=$(train '{}')
l=$(listing)
ids=$(field "$v1" recording_ids)
job=$(field "$v1" job)
if [ -n "$v1" ] && [ "$(served)" = "$v1" ] && echo "$l" | grep -q "$v1\*" && echo "$l" | grep -q "$v0" &&
    ! echo "$l" | grep -q '(file)' && [ "$ids" = "[\"$rec\"]" ] && echo "$job" | grep -q '"train-'; then
    ok "trained_version_listed_with_its_record(job $job, recordings $ids)"
else
    bad "trained_version_listed_with_its_record: '$l', v1 $v1, ids $ids, job $job"
fi

# activate the first: served, named in header and body, current in the list
curl -s -D "$T/h" -o "$T/b" -H "$A" -X POST "$U/v1/models/$v0/activate"
hv=$(sed -n 's/^X-Model-Version: //Ip' "$T/h" | tr -d '\r')
if grep -q '^HTTP/1.1 200' "$T/h" && [ "$hv" = "$v0" ] && grep -q "\"version\":\"$v0\",\"previous\":\"$v1\",\"changed\":true" "$T/b" &&
    [ "$(served)" = "$v0" ] && listing | grep -q "$v0\*"; then
    ok activate_serves_it
else
    bad "activate_serves_it: $(head -1 "$T/h") header $hv, $(cat "$T/b"), serving $(served), $(listing)"
fi
# again: nothing changes
curl -s -o "$T/b" -H "$A" -X POST "$U/v1/models/$v0/activate"
grep -q '"changed":false' "$T/b" && ok activate_twice_changes_nothing || bad "activate_twice_changes_nothing: $(cat "$T/b")"
# refused: unknown, malformed, without the token
c1=$(curl -s -o "$T/b1" -w '%{http_code}' -H "$A" -X POST "$U/v1/models/0123456789abcdef/activate")
c2=$(curl -s -o /dev/null -w '%{http_code}' -H "$A" -X POST "$U/v1/models/..%2Fetc/activate")
c3=$(curl -s -o /dev/null -w '%{http_code}' -X POST "$U/v1/models/$v1/activate")
c4=$(curl -s -o /dev/null -w '%{http_code}' -H "$A" "$U/v1/models/$v1/activate")
if [ "$c1" = 404 ] && grep -q 'no-such-model' "$T/b1" && [ "$c2" = 404 ] && [ "$c3" = 401 ] && [ "$c4" = 405 ] &&
    [ "$(served)" = "$v0" ]; then
    ok activate_refuses_unknown_and_untokened
else
    bad "activate_refuses_unknown_and_untokened: $c1 $c2 $c3 $c4, serving $(served)"
fi

# a restart serves the activated version (the store's current)
du_serve --set keep_models=1
[ "$(served)" = "$v0" ] && ok activation_survives_restart || bad "activation_survives_restart: $(served)"
curl -s -o /dev/null -H "$A" -X POST "$U/v1/models/$v1/activate"

# keep_models=1: besides the current and the previous, one more is kept
v2=$(train '{"mdl":0.8}')
v3=$(train '{"mdl":0.6}')
n=$(listing | wc -w)
l=$(listing)
if [ -n "$v2" ] && [ -n "$v3" ] && [ "$n" -le 3 ] && echo "$l" | grep -q "$v3\*" && echo "$l" | grep -q "$v2"; then
    ok "keep_models_bounds_the_list($n kept: $l)"
else
    bad "keep_models_bounds_the_list: $n: $l (v2 $v2 v3 $v3)"
fi

# seed_corpus: the shipped corpus starts an empty corpus once, so that an
# upload extends it and a training over the API trains on both
count() { curl -s -H "$A" "$U/v1/recordings" | sed -n 's/^{"count":\([0-9]*\).*/\1/p'; }
nseed=$(ls "$T/c/protocol"/*.json | wc -l)
du_serve --set state_dir="$T/seeded" --set seed_corpus="$T/c/protocol"
c1=$(count)
du_serve --set state_dir="$T/seeded" --set seed_corpus="$T/c/protocol"
c2=$(count)
up=$(curl -s -H "$A" -H "$J" --data-binary @"$T/c/train/train.json" "$U/v1/recordings" |
    sed -n 's/.*"id":"\([a-z0-9-]*\)".*/\1/p')
vs=$(train '{}')
trained=$(field "$vs" recordings)
if [ "$nseed" -ge 1 ] && [ "$c1" = "$nseed" ] && [ "$c2" = "$nseed" ] && [ -n "$up" ] &&
    [ "$trained" = "$((nseed + 1))" ]; then
    ok "seed_corpus_once_then_extended($nseed seeded, trained on $trained)"
else
    bad "seed_corpus_once_then_extended: $nseed files, $c1 then $c2 listed, upload '$up', trained on '$trained'"
fi
# emptied by its user, it stays empty on the next start
for id in $(curl -s -H "$A" "$U/v1/recordings" | grep -o '"id":"rec-[0-9a-f]*"' | cut -d'"' -f4); do
    curl -s -o /dev/null -H "$A" -X DELETE "$U/v1/recordings/$id"
done
du_serve --set state_dir="$T/seeded" --set seed_corpus="$T/c/protocol"
[ "$(count)" = 0 ] && ok seed_corpus_not_again_after_emptying || bad "seed_corpus_not_again_after_emptying: $(count)"
# a shared store refuses it (replicas starting together would each add it)
out=$("$B/shigusad" -m "$T/m.shg" -p 0 --set state_dir="$T/pgcache" \
    --set store='host=127.0.0.1 port=1 dbname=none connect_timeout=1' \
    --set seed_corpus="$T/c/protocol" 2>&1 </dev/null)
rc=$?
[ "$rc" -ne 0 ] && echo "$out" | grep -q 'seed_corpus works with the directory store only' &&
    ok seed_corpus_refused_for_a_shared_store || bad "seed_corpus_refused_for_a_shared_store: exit $rc: $out"

du_finish
