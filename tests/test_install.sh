#!/bin/sh
# test_install.sh - `make install PREFIX=/usr DESTDIR=...` as a packager
# would run it, then the installed programs used from outside the checkout:
# units, binaries, data and man pages agree; `shigusa train` finds its
# question sets and windows; `shigusad -t` checks the model and warns about
# IPAddressAllow=; the man pages lint clean and say what --help says; the
# sample configuration works from the checkout.
# Run by scripts/run-tests.sh (SHG_BUILD names the build directory).
set -u
B=${SHG_BUILD:-build}
SRC=$(pwd)
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
pass=0
fail=0
ok() { pass=$((pass + 1)); echo "ok   install.$1"; }
bad() { fail=$((fail + 1)); echo "FAIL install.$1"; }
has() { # name, file, text
    if grep -q -- "$3" "$2"; then ok "$1"; else bad "$1: '$3' not in $2"; sed 's/^/  /' "$2" | head -5; fi
}
D=$T/dest
# the build is up to date (make check built it), so this only copies; it
# trains $B/default.shg when it is missing
if make -s --no-print-directory install BUILD="$B" PREFIX=/usr DESTDIR="$D" >"$T/make.log" 2>&1; then
    ok make_install
else
    bad make_install
    tail -n 20 "$T/make.log"
    echo "$pass passed, $fail failed"
    exit 1
fi
U=$D/usr/lib/systemd/system

# units, binaries, docs and data agree on the prefix
has unit_execstart "$U/shigusad.service" '^ExecStart=/usr/bin/shigusad '
doc=$(sed -n 's|^Documentation=.*file://\([^ ]*\).*|\1|p' "$U/shigusad.service")
[ "$doc" = /usr/share/doc/shigusa/daemon.md ] && [ -f "$D$doc" ] && ok unit_documentation_exists ||
    bad "unit_documentation_exists: '$doc'"
doc=$(sed -n 's|^Documentation=.*file://\([^ ]*\).*|\1|p' "$U/shigusad.socket")
[ -f "$D$doc" ] && ok socket_documentation_exists || bad "socket_documentation_exists: '$doc'"
has example_dropin_execstart "$D/usr/share/doc/shigusa/examples/token.conf" '^ExecStart=/usr/bin/shigusad '
if grep -rl /usr/local "$U" "$D/usr/share/man" "$D/usr/share/doc/shigusa/examples" >"$T/local"; then
    bad "no_usr_local_left: $(tr '\n' ' ' <"$T/local")"
else
    ok no_usr_local_left
fi
for f in usr/bin/shigusa usr/bin/shigusad usr/share/shigusa/default.shg \
    usr/share/shigusa/shapes.txt usr/share/shigusa/windows/delta.win \
    usr/share/man/man1/shigusa.1 usr/share/man/man5/shigusad.conf.5 \
    usr/share/man/man8/shigusad.8 etc/shigusa/shigusad.conf; do
    [ -s "$D/$f" ] && ok "installed_$f" || bad "installed_$f"
done
if command -v systemd-analyze >/dev/null 2>&1; then
    # the installed units, pointed at the installed binary; man: links checked too
    mkdir "$T/units"
    sed "s|/usr/bin/shigusad|$D/usr/bin/shigusad|" "$U/shigusad.service" >"$T/units/shigusad.service"
    cp "$U/shigusad.socket" "$T/units/"
    out=$(cd "$T/units" && MANPATH="$D/usr/share/man" systemd-analyze verify ./shigusad.service ./shigusad.socket 2>&1)
    [ -z "$out" ] && ok installed_units_verify || { bad installed_units_verify; echo "$out" | sed 's/^/  /'; }
fi

# the installed programs, outside the checkout
mkdir "$T/work"
cd "$T/work" || exit 1
if "$D/usr/bin/shigusa" simulate --seed 2 corpus >/dev/null 2>&1 &&
    "$D/usr/bin/shigusa" train --quiet --corpus corpus/train -o m.shg 2>"$T/err"; then
    ok installed_train_finds_its_files
else
    bad installed_train_finds_its_files
    sed 's/^/  /' "$T/err"
fi
if "$D/usr/bin/shigusa" synth -m m.shg -f glb --rig vrm -o h.glb g c 2>"$T/err" && [ -s h.glb ]; then
    ok installed_synth_finds_its_rigs
else
    bad installed_synth_finds_its_rigs
    sed 's/^/  /' "$T/err"
fi
# the shipped glove map is installed where the man page says
printf '%s\n' "0 : 0 : 0 : 0 : -0,5 : 0 : 0 : -0,5 : -1 : -0,5 : 0 : -0,5 : -1 : -0,5 : 0 : -0,5 : -1 : -0,5 : 0 : 0 : 0 : 0" >glove.txt
if "$D/usr/bin/shigusa" import --glove "$D/usr/share/shigusa/import/cyberglove22.glove" glove.txt \
    -o g.json 2>"$T/err" && [ -s g.json ]; then
    ok installed_glove_map
else
    bad installed_glove_map
    sed 's/^/  /' "$T/err"
fi
mv "$D/usr/share/shigusa" "$D/usr/share/shigusa.away"
"$D/usr/bin/shigusa" train --quiet --corpus corpus/train -o m2.shg 2>"$T/err"
[ $? -eq 1 ] && ok missing_data_fails || bad missing_data_fails
has missing_data_says_where "$T/err" "$D/usr/share/shigusa"
mv "$D/usr/share/shigusa.away" "$D/usr/share/shigusa"
"$D/usr/bin/shigusad" -t >"$T/out" 2>&1 && ok installed_t_default_model || { bad installed_t_default_model; cat "$T/out"; }
has installed_t_names_model "$T/out" "model $D/usr/share/shigusa/default.shg is valid"
"$D/usr/bin/shigusad" -t -c "$D/etc/shigusa/shigusad.conf" >"$T/out" 2>&1 &&
    ok installed_t_installed_config || { bad installed_t_installed_config; cat "$T/out"; }
"$D/usr/bin/shigusad" -t -m "$T/nonexistent.shg" >"$T/out" 2>&1
[ $? -eq 1 ] && ok t_missing_model_exit_1 || bad t_missing_model_exit_1
has t_missing_model_named "$T/out" "$T/nonexistent.shg"
"$D/usr/bin/shigusad" -t -m "$SRC/README.md" >"$T/out" 2>&1
[ $? -eq 1 ] && ok t_corrupt_model_exit_1 || bad t_corrupt_model_exit_1
has t_corrupt_model_named "$T/out" "README.md: not a shigusa model"
head -c 3000 m.shg >cut.shg
"$D/usr/bin/shigusad" -t -m cut.shg >"$T/out" 2>&1
[ $? -eq 1 ] && ok t_truncated_model_exit_1 || bad t_truncated_model_exit_1
"$D/usr/bin/shigusad" -t -l 0.0.0.0 >"$T/out" 2>&1
has t_warns_ipaddressallow "$T/out" "warning: listen_address is 0.0.0.0, but .*shigusad.service allows only localhost"
"$D/usr/bin/shigusad" -t -l 127.0.0.1 >"$T/out" 2>&1
grep -q warning "$T/out" && bad t_no_warning_on_loopback || ok t_no_warning_on_loopback
# -t refuses what the start refuses (#31.12): it passed both of these, and
# under Restart=on-failure the start then failed in a loop
printf 'short1\n' >"$T/short.token"
"$D/usr/bin/shigusad" -t --set token_file="$T/short.token" >"$T/out" 2>&1
[ $? -eq 1 ] && ok t_short_token_exit_1 || bad t_short_token_exit_1
has t_short_token_says "$T/out" "at least 16 characters"
"$D/usr/bin/shigusad" -t -l localhost >"$T/out" 2>&1
[ $? -eq 1 ] && ok t_host_name_exit_1 || bad t_host_name_exit_1
has t_host_name_says "$T/out" "not an IPv4 or IPv6 address literal"
cd "$SRC" || exit 1

# man pages: lint clean, render, and say what --help says
M=$D/usr/share/man
for p in man1/shigusa.1 man5/shigusad.conf.5 man8/shigusad.8; do
    if command -v mandoc >/dev/null 2>&1; then
        out=$(mandoc -Tlint "$M/$p" 2>&1)
        [ -z "$out" ] && ok "mandoc_lint_$p" || { bad "mandoc_lint_$p"; echo "$out" | sed 's/^/  /'; }
    fi
    if command -v groff >/dev/null 2>&1; then
        out=$(groff -man -ww -z -Tutf8 "$M/$p" 2>&1)
        [ -z "$out" ] && ok "groff_ww_$p" || { bad "groff_ww_$p"; echo "$out" | sed 's/^/  /'; }
    fi
    if command -v man >/dev/null 2>&1; then
        MANWIDTH=80 man -l "$M/$p" >"$T/page" 2>"$T/err"
        [ -s "$T/page" ] && [ ! -s "$T/err" ] && ok "man_renders_$p" || { bad "man_renders_$p"; sed 's/^/  /' "$T/err"; }
    fi
done
# every long option of every command's --help is in shigusa(1)
for c in simulate render convert import inspect stats train info synth play motion export; do
    grep -q "^\.B.* $c\|^\.BI \"$c" "$M/man1/shigusa.1" && ok "man1_has_$c" || bad "man1_has_$c"
    "$B/shigusa" "$c" --help | grep -o -- '--[a-z][a-z-]*' | sort -u | while read -r o; do
        r=$(printf '%s' "$o" | sed 's/-/\\\\-/g')
        grep -q -- "$r" "$M/man1/shigusa.1" || echo "$c $o"
    done >"$T/missing"
    [ -s "$T/missing" ] && bad "man1_options_$c: $(tr '\n' ' ' <"$T/missing")" || ok "man1_options_$c"
done
"$B/shigusad" --help | grep -o -- '--[a-z][a-z-]*' | sort -u | while read -r o; do
    r=$(printf '%s' "$o" | sed 's/-/\\\\-/g')
    grep -q -- "$r" "$M/man8/shigusad.8" || echo "$o"
done >"$T/missing"
[ -s "$T/missing" ] && bad "man8_options: $(tr '\n' ' ' <"$T/missing")" || ok man8_options
# every key of --print-config is documented in shigusad.conf(5)
"$B/shigusad" --print-config | sed -n 's/^\([a-z_]*\) = .*/\1/p' | while read -r k; do
    grep -q "^\.B $k\$" "$M/man5/shigusad.conf.5" || echo "$k"
done >"$T/missing"
[ -s "$T/missing" ] && bad "man5_keys: $(tr '\n' ' ' <"$T/missing")" || ok man5_keys

# the sample configuration is what --print-config writes (docs/daemon.md
# says it is generated: it had drifted, three keys short), and it works
# from the checkout as documented
"$B/shigusad" --print-config | cmp -s - config/shigusad.conf && ok sample_config_is_generated ||
    bad "sample_config_is_generated: regenerate it with shigusad --print-config > config/shigusad.conf"
"$B/shigusad" -t -c config/shigusad.conf >"$T/out" 2>&1 && ok sample_config_from_checkout ||
    { bad sample_config_from_checkout; cat "$T/out"; }

# the lean install (#37 item 4): make run installs what building and serving
# need and no test tool; everything it installs is in the full set, and the
# full set has every test tool; make run asks for the serve set
scripts/install-deps.sh --serve --list >"$T/serve.pkgs" && scripts/install-deps.sh --list >"$T/all.pkgs" ||
    bad install_deps_list
heavy=$(grep -x -E 'blender|chromium|postgresql|postgresql-client|nginx-light|wrk|nodejs|npm|python3|liblo-tools|libhtsengine-dev|sptk|gltf-validator@.*' "$T/serve.pkgs" | tr '\n' ' ')
[ -z "$heavy" ] && [ -s "$T/serve.pkgs" ] && ok serve_set_has_no_test_tool || bad "serve_set_has_no_test_tool: $heavy"
extra=$(grep -vxF -f "$T/all.pkgs" "$T/serve.pkgs" | tr '\n' ' ')
[ -z "$extra" ] && ok serve_set_within_full || bad "serve_set_within_full: $extra"
for p in blender chromium postgresql nginx-light wrk liblo-tools libhtsengine-dev sptk nodejs; do
    grep -qx "$p" "$T/all.pkgs" || echo "$p"
done >"$T/absent"
[ -s "$T/absent" ] && bad "full_set_has_test_tools: $(tr '\n' ' ' <"$T/absent")" || ok full_set_has_test_tools
# make run installs the serve set and builds no test
sed -n '/^run:/,/^$/p' Makefile | grep -q 'install-deps.sh --serve --if-missing' && ok make_run_installs_serve_set ||
    bad make_run_installs_serve_set
sed -n '/^run:/,/^$/p' Makefile | grep -q 'MAKE.*serve model' && ok make_run_builds_no_test ||
    bad make_run_builds_no_test
# the serve build needs none of the test libraries: 'make serve' with pkg-config told that
# LAPACKE is absent still builds (the check is in the Makefile, before any rule)
mkdir -p "$T/bin"
printf '#!/bin/sh\nfor a in "$@"; do case "$a" in lapacke|openblas) exit 1;; esac; done\nexec /usr/bin/pkg-config "$@"\n' >"$T/bin/pkg-config"
chmod +x "$T/bin/pkg-config"
if PATH="$T/bin:$PATH" make -s -n --no-print-directory serve BUILD="$B" >"$T/serve.log" 2>&1; then
    ok serve_without_test_libraries
else
    bad serve_without_test_libraries; head -3 "$T/serve.log"
fi
if PATH="$T/bin:$PATH" make -s -n --no-print-directory all BUILD="$B" >"$T/all.log" 2>&1; then
    bad "all_without_test_libraries_refused: make all went on without LAPACKE"
else
    grep -q 'install-deps.sh' "$T/all.log" && ok all_without_test_libraries_refused ||
        { bad all_without_test_libraries_refused; head -3 "$T/all.log"; }
fi

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
