#!/bin/sh
# test_units.sh - the systemd units: `systemd-analyze verify` prints
# nothing, and the service's offline security exposure is at most 1.5.
# The units name /usr/local/bin/shigusad; verify needs the binary to
# exist, so a copy of each unit points at the build's.
set -u
B=${SHG_BUILD:-build}
pass=0
fail=0
ok() { pass=$((pass + 1)); echo "ok   units.$1"; }
bad() { fail=$((fail + 1)); echo "FAIL units.$1"; }
if ! command -v systemd-analyze >/dev/null 2>&1; then
    echo "skip units (systemd-analyze not installed)"
    echo "0 passed, 0 failed, 1 skipped"
    exit 0
fi
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
exe=$(cd "$B" && pwd)/shigusad
for u in shigusad.service shigusad.socket; do
    sed "s|/usr/local/bin/shigusad|$exe|" "systemd/$u" >"$T/$u"
done
# Documentation=man:shigusad(8) is checked too: the build's page, by MANPATH
mkdir -p "$T/man/man8"
cp "$B/man/shigusad.8" "$T/man/man8/" 2>/dev/null
export MANPATH="$T/man"
out=$(cd "$T" && systemd-analyze verify ./shigusad.service ./shigusad.socket 2>&1)
if [ -z "$out" ]; then ok verify_silent; else bad verify_silent; echo "$out" | sed 's/^/  /'; fi
# with the token drop-in
mkdir -p "$T/shigusad.service.d"
sed "s|/usr/local/bin/shigusad|$exe|" systemd/shigusad.service.d/token.conf.example \
    >"$T/shigusad.service.d/token.conf"
out=$(cd "$T" && systemd-analyze verify ./shigusad.service 2>&1)
if [ -z "$out" ]; then ok verify_with_token_dropin; else bad verify_with_token_dropin; echo "$out" | sed 's/^/  /'; fi
rm -r "$T/shigusad.service.d"
# with the replica drop-in (a shared PostgreSQL store)
mkdir -p "$T/shigusad.service.d"
sed "s|/usr/local/bin/shigusad|$exe|" systemd/shigusad.service.d/replica.conf.example \
    >"$T/shigusad.service.d/replica.conf"
out=$(cd "$T" && systemd-analyze verify ./shigusad.service 2>&1)
if [ -z "$out" ]; then ok verify_with_replica_dropin; else bad verify_with_replica_dropin; echo "$out" | sed 's/^/  /'; fi
rm -r "$T/shigusad.service.d"
score=$(systemd-analyze security --offline=true "$T/shigusad.service" 2>/dev/null |
    sed -n 's/.*Overall exposure level for shigusad.service: \([0-9.]*\).*/\1/p')
echo "  exposure: ${score:-none}"
if [ -n "$score" ] && awk -v s="$score" 'BEGIN { exit !(s <= 1.5) }'; then
    ok security_score
else
    bad security_score
fi
# the hardening that matters is really there
for k in Type=notify WatchdogSec= DynamicUser=yes StateDirectory=shigusa NoNewPrivileges=yes \
    ProtectSystem=strict SystemCallFilter=@system-service MemoryMax= LimitNOFILE=; do
    if grep -q "^$k" systemd/shigusad.service; then ok "has_$k"; else bad "has_$k"; fi
done
grep -q '^ListenStream=127.0.0.1:' systemd/shigusad.socket && ok socket_loopback || bad socket_loopback
# an OpenBLAS setting only in a unit whose daemon links OpenBLAS
if ldd "$B/shigusad" 2>/dev/null | grep -q openblas || ! grep -q OPENBLAS systemd/shigusad.service; then
    ok no_openblas_setting_without_openblas
else
    bad no_openblas_setting_without_openblas
fi
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
