#!/bin/sh
# test_routes.sh - the route table drives the test: for every route that
# `shigusad --print-routes` lists and every method, the real daemon answers
# 405 with exactly the route's Allow for a method it does not take, 401
# without a token for one that changes state, and 204 with Allow to OPTIONS.
# Run by scripts/run-tests.sh (SHG_BUILD names the build directory).
set -u
B=${SHG_BUILD:-build}
T=$(mktemp -d)
pid=
trap '[ -n "$pid" ] && kill "$pid" 2>/dev/null; wait 2>/dev/null; rm -rf "$T"' EXIT
pass=0
fail=0
ok() { pass=$((pass + 1)); }
bad() { fail=$((fail + 1)); echo "FAIL routes.$1"; }
"$B/shigusa" simulate --seed 1 "$T/c" >/dev/null 2>&1 &&
    "$B/shigusa" train --quiet --corpus "$T/c/train" -o "$T/m.shg" || { bad setup; echo "$pass passed, $fail failed"; exit 1; }
head -c 24 /dev/urandom | base64 >"$T/token"
"$B/shigusad" -m "$T/m.shg" -p 0 --set state_dir="$T/state" --set token_file="$T/token" \
    --set log_requests=false 2>"$T/log" &
pid=$!
port=
for _ in $(seq 200); do
    port=$(sed -n 's/.* port \([0-9][0-9]*\)$/\1/p' "$T/log" | head -n 1)
    [ -n "$port" ] && break
    sleep 0.05
done
[ -n "$port" ] || { bad start; echo "$pass passed, $fail failed"; exit 1; }
"$B/shigusad" --print-routes >"$T/routes"
n=$(wc -l <"$T/routes")
[ "$n" -ge 10 ] && ok || bad "route_count: $n"
tab=$(printf '\t')
while IFS="$tab" read -r path methods token; do
    url=$(printf '%s' "$path" | sed 's|{id}|nope-0000|')
    for m in GET HEAD POST PUT DELETE PATCH OPTIONS; do
        if [ "$m" = HEAD ]; then opt=-I; else opt="-X $m"; fi
        # shellcheck disable=SC2086
        code=$(curl -s -o /dev/null -D "$T/h" -w '%{http_code}' $opt "http://127.0.0.1:$port$url")
        allow=$(sed -n 's/^[Aa]llow: *\([^\r]*\).*/\1/p' "$T/h")
        case ", $methods, " in
        *", $m, "*)
            if [ "$m" = OPTIONS ]; then
                [ "$code" = 204 ] && [ "$allow" = "$methods" ] && ok || bad "$m $path: $code, Allow '$allow'"
            elif case ", $token, " in *", $m, "*) true ;; *) false ;; esac then
                [ "$code" = 401 ] && ok || bad "$m $path without a token: $code"
            else
                [ "$code" != 405 ] && [ "$code" != 401 ] && ok || bad "$m $path: $code"
            fi
            ;;
        *)
            [ "$code" = 405 ] && [ "$allow" = "$methods" ] && ok || bad "$m $path: $code, Allow '$allow' (want 405, '$methods')"
            ;;
        esac
    done
done <"$T/routes"
# and a path that is none of them
code=$(curl -s -o /dev/null -w '%{http_code}' "http://127.0.0.1:$port/v2/nothing")
[ "$code" = 404 ] && ok || bad "unknown path: $code"
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
