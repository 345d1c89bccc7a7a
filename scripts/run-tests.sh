#!/bin/sh
# Run every test binary under BUILD/tests (and every tests/*.sh script) and
# print the total as the closing line "N passed, N failed".
#   scripts/run-tests.sh [BUILD]
set -u
BUILD=${1:-build}
export SHG_BUILD="$BUILD"
passed=0
failed=0
skipped=0
broken=""
log=$(mktemp)
for t in "$BUILD"/tests/test_* tests/*.sh; do
    [ -x "$t" ] || [ "${t%.sh}" != "$t" ] || continue
    case "$t" in *.o|*.d) continue ;; esac
    [ -e "$t" ] || continue
    echo "== $t"
    if [ "${t%.sh}" != "$t" ]; then
        sh "$t" >"$log" 2>&1
    else
        "$t" >"$log" 2>&1
    fi
    rc=$?
    cat "$log"
    line=$(grep -E '^[0-9]+ passed, [0-9]+ failed(, [0-9]+ skipped)?$' "$log" | tail -n 1)
    if [ -z "$line" ]; then
        echo "FAIL $t: exited $rc without a summary line"
        failed=$((failed + 1))
        broken="$broken $t"
        continue
    fi
    p=${line%% passed*}
    f=${line#*, }
    f=${f%% failed*}
    case "$line" in
    *skipped) s=${line##*failed, }; s=${s%% skipped}; skipped=$((skipped + s)) ;;
    esac
    passed=$((passed + p))
    failed=$((failed + f))
    if [ "$rc" -ne 0 ] && [ "$f" -eq 0 ]; then
        echo "FAIL $t: exited $rc"
        failed=$((failed + 1))
        broken="$broken $t"
    fi
done
rm -f "$log"
[ -n "$broken" ] && echo "broken:$broken"
if [ "$skipped" -gt 0 ]; then
    echo "$passed passed, $failed failed, $skipped skipped"
else
    echo "$passed passed, $failed failed"
fi
[ "$failed" -eq 0 ]
