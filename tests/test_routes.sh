#!/bin/sh
# test_routes.sh - the route table drives the test: for every route that
# `shigusad --print-routes` lists and every method, the real daemon answers
# 405 with exactly the route's Allow for a method it does not take, 401
# without a token for one that changes state or reads the corpus (the
# daemon has a token and public_recordings is off), and 204 with Allow to
# OPTIONS.
# Run by scripts/run-tests.sh (SHG_BUILD names the build directory).
set -u
. tests/daemon_util.shinc
pass=0
fail=0
ok() { pass=$((pass + 1)); }
bad() { fail=$((fail + 1)); echo "FAIL routes.$1"; }
du_start
"$B/shigusad" --print-routes >"$T/routes"
n=$(wc -l <"$T/routes")
[ "$n" -ge 10 ] && ok || bad "route_count: $n"
tab=$(printf '\t')
while IFS="$tab" read -r path methods token reads; do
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
            elif case ", $token, $reads, " in *", $m, "*) true ;; *) false ;; esac then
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
