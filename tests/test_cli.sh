#!/bin/sh
# test_cli.sh - the command-line tool end to end: exit statuses, --help,
# every synth format, and the pdf output checked with SPTK's exact mlpg.
# Run by scripts/run-tests.sh (SHG_BUILD names the build directory).
set -u
B=${SHG_BUILD:-build}
S="$B/shigusa"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
pass=0
fail=0
skip=0
ok() { pass=$((pass + 1)); echo "ok   cli.$1"; }
bad() { fail=$((fail + 1)); echo "FAIL cli.$1"; }
check() { # name, then a command that must succeed
    name=$1
    shift
    if "$@" >"$T/out" 2>"$T/err"; then ok "$name"; else bad "$name"; sed 's/^/  /' "$T/err" | head -5; fi
}
status() { # name, expected status, command...
    name=$1
    want=$2
    shift 2
    "$@" >"$T/out" 2>"$T/err"
    got=$?
    if [ "$got" -eq "$want" ]; then ok "$name"; else bad "$name (exit $got, expected $want)"; fi
}
has() { # name, file, text
    if grep -q -- "$3" "$2"; then ok "$1"; else bad "$1: '$3' not in $2"; sed 's/^/  /' "$2" | head -3; fi
}

# usage and help
status usage_no_args 2 "$S"
status unknown_command 2 "$S" frobnicate
for c in simulate render convert inspect stats train info synth motion export; do
    status "help_$c" 0 "$S" "$c" --help
done
status bad_option 2 "$S" synth --nope

# a corpus and a model
check simulate "$S" simulate --seed 3 "$T/c"
check train "$S" train --quiet --corpus "$T/c/train" -o "$T/m.shg"
check info "$S" info "$T/m.shg"
has info_labels "$T/out" '"labels_reachable":\['

# synthesis in every format
for f in json csv bvh f32 pdf recording; do
    check "synth_$f" "$S" synth -m "$T/m.shg" -f "$f" -o "$T/g.$f" g 1 c 3 4 p
done
check recording_reads_back "$S" inspect "$T/g.recording"
has recording_labels "$T/out" '"3":1'
# no frame of the generated hand passes through itself; the simulated
# corpus neither
check contact_stats "$S" stats --contact "$T/g.recording"
has no_penetration "$T/out" '"penetrating_frames":0,'
has contact_pairs_listed "$T/out" '"pair":"thumb-middle"'
check corpus_contact "$S" stats --contact "$T/c/train/train.json"
has corpus_no_penetration "$T/out" '"penetrating_frames":0,'
check plain_contact "$S" synth -m "$T/m.shg" --allow-penetration -f recording -o "$T/plain.recording" g 1 c 3 4 p
check plain_contact_stats "$S" stats --contact "$T/plain.recording"
check bvh_reads_back "$S" convert --format csv -o "$T/g.csv2" "$T/g.bvh"
# --clean: the unconstrained take moved out of the hand, as training does
check clean_convert "$S" convert --clean --format json -o "$T/cleaned.json" "$T/plain.recording"
has clean_reports "$T/err" '"moved_frames":'
if grep -q '"penetrating_frames":[1-9]' "$T/err"; then ok clean_had_work; else bad "clean_had_work: $(cat "$T/err")"; fi
check cleaned_contact_stats "$S" stats --contact "$T/cleaned.json"
has cleaned_no_penetration "$T/out" '"penetrating_frames":0,'
status unknown_label 1 "$S" synth -m "$T/m.shg" g wave p
has unknown_label_names_it "$T/err" "labels\[1\] 'wave' is not known"
for l in g c p 1 3 4; do
    if sed -n 's/.*known labels: //p' "$T/err" | tr ' ' '\n' | grep -qx "$l"; then
        ok "unknown_label_lists_$l"
    else
        bad "unknown_label_lists_$l"
    fi
done
status bad_duration 1 "$S" synth -m "$T/m.shg" "g:abc"
status missing_model 1 "$S" synth -m "$T/none.shg" g
has missing_model_named "$T/err" "none.shg"
status bad_speed 2 "$S" synth -m "$T/m.shg" --speed 0 g
status too_long 1 "$S" synth -m "$T/m.shg" --max-frames 10 g c p
has too_long_message "$T/err" "over the limit of 10"
# bounded by default, as the daemon is: a label of a million seconds is refused at once
status default_bound 1 "$S" synth -m "$T/m.shg" g c:1e6 p
has default_bound_names_option "$T/err" "over the limit of 108000 frames (--max-frames N raises it)"

# motion (#10): continuing from a recording, variation by seed, measuring
check synth_first "$S" synth -m "$T/m.shg" -f recording -o "$T/a.json" -p 6 g 1 c
check synth_continue "$S" synth -m "$T/m.shg" -f recording -o "$T/b.json" -p 6 --continue "$T/a.json" p 4
if python3 - "$T/a.json" "$T/b.json" <<'PY'
import json, sys
a = json.load(open(sys.argv[1]))["frames"]
b = json.load(open(sys.argv[2]))["frames"]
step = [2 * x - y for x, y in zip(a[-1], a[-2])]  # the last frame + its velocity / fps
sys.exit(0 if max(abs(x - y) for x, y in zip(step, b[0])) < 1e-5 else 1)
PY
then ok continue_continues_the_last_frame; else bad continue_continues_the_last_frame; fi
check variation_1 "$S" synth -m "$T/m.shg" -f csv -o "$T/v1.csv" --variation 1 --seed 9 g 1 c
check variation_2 "$S" synth -m "$T/m.shg" -f csv -o "$T/v2.csv" --variation 1 --seed 9 g 1 c
check variation_3 "$S" synth -m "$T/m.shg" -f csv -o "$T/v3.csv" --variation 1 --seed 10 g 1 c
if cmp -s "$T/v1.csv" "$T/v2.csv" && ! cmp -s "$T/v1.csv" "$T/v3.csv"; then
    ok variation_by_seed
else
    bad variation_by_seed
fi
status bad_start_pose 2 "$S" synth -m "$T/m.shg" --start-pose 1,2,3 g
has bad_start_pose_says "$T/err" "45 comma-separated angles"
status start_pose_outside 1 "$S" synth -m "$T/m.shg" \
    --start-pose "$(python3 -c 'print(",".join("900" if c == 13 else "0" for c in range(45)))')" g
has start_pose_outside_names "$T/err" "index_pip_x"
status bad_variation 2 "$S" synth -m "$T/m.shg" --variation 5 g
check motion_report "$S" motion -m "$T/m.shg" --random 40
# every ordered pair of the model's labels (the shapes of the table)
"$S" info "$T/m.shg" >"$T/info.json"
if python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); n=len(json.load(open(sys.argv[2]))["labels_known"]); sys.exit(0 if n >= 30 and d["pairs"]["boundaries"] == n * n and d["pairs"]["worst_dip"] <= 5 and all(m["outside"] == 0 for m in d["modes"]) else 1)' "$T/out" "$T/info.json"; then
    ok motion_report_figures
else
    bad motion_report_figures
    head -c 600 "$T/out"
fi

# an HTS voice (#18): hts_engine_API alone (build/tests/hts-angles) on the
# exported voice and the label file generates shigusa's angles
check export_voice "$S" export --htsvoice -o "$T/hand.htsvoice" "$T/m.shg"
has voice_header "$T/hand.htsvoice" '^STREAM_TYPE:THUMB,INDEX,MIDDLE,RING,LITTLE$'
check synth_lab "$S" synth -m "$T/m.shg" --mode paper -f lab -o "$T/seq.lab" g 1 c 3 4 p 4
has lab_context "$T/seq.lab" '^0 [0-9]* g-g+1/L:OFFFFT/C:OFFFFT/R:'
check synth_paper_csv "$S" synth -m "$T/m.shg" --mode paper -f csv -p 6 -o "$T/paper.csv" g 1 c 3 4 p 4
check hts_angles "$B/tests/hts-angles" "$T/hand.htsvoice" "$T/seq.lab"
cp "$T/out" "$T/hts.csv"
if python3 - "$T/hts.csv" "$T/paper.csv" <<'PY'
import sys
a = [list(map(float, l.split(","))) for l in open(sys.argv[1])]
b = [list(map(float, l.split(","))) for l in open(sys.argv[2]).read().splitlines()[1:]]
d = max(abs(x - y) for r, s in zip(a, b) for x, y in zip(r, s)) if len(a) == len(b) else 1e9
print("  hts_engine vs shigusa --mode paper: %d frames, largest difference %.2g deg" % (len(a), d))
sys.exit(0 if len(a) == len(b) and len(a[0]) == 45 and d < 2e-5 else 1)
PY
then ok hts_engine_generates_the_same_angles; else bad hts_engine_generates_the_same_angles; fi
status export_needs_format 2 "$S" export -o "$T/x" "$T/m.shg"
status export_missing_model 1 "$S" export --htsvoice -o "$T/x" "$T/none.shg"
has export_missing_named "$T/err" "none.shg"

# every loader names the place of an error one way: FILE:LINE[:COL]: message
mkdir -p "$T/q"
cp tests/fixtures/questions/*.hed "$T/q/"
printf 'QS "a" {*-g+*}\nQS x\n' >"$T/q/middle.hed"
status bad_questions 1 "$S" train --quiet --corpus "$T/c/train" -q "$T/q" -o "$T/x.shg"
has bad_questions_place "$T/err" "middle.hed:2: the question name must be in double quotes"
printf '{"fps":30,\n"frames":[[1,\n2,x]]}' >"$T/bad.json"
status bad_json 1 "$S" inspect "$T/bad.json"
has bad_json_place "$T/err" "bad.json:3:3: invalid JSON"
printf 'HIERARCHY\nROOT a\n{\n  OFFSET 0 0 0\n  CHANNELS 9 Xrotation\n}\n' >"$T/bad.bvh"
status bad_bvh 1 "$S" inspect "$T/bad.bvh"
has bad_bvh_place "$T/err" "bad.bvh:5:"
printf '1 2 3\n' >"$T/bad.txt"
status bad_matrix 1 "$S" inspect "$T/bad.txt"
has bad_matrix_place "$T/err" "bad.txt:1: value 4 is missing"
mkdir -p "$T/cw/windows"
printf '4 1 2 3 4\n' >"$T/cw/windows/delta.win"
cp config/windows/accel.win "$T/cw/windows/"
status bad_window 1 "$S" train --quiet --corpus "$T/c/train" -C "$T/cw" -o "$T/x.shg"
has bad_window_place "$T/err" "delta.win: "

# training reads shapes.txt from the data search list (here SHIGUSA_DATADIR,
# first in it): a table without c refuses the corpus, naming c; --shapes
# a table of one's own; a bad one names its line
mkdir -p "$T/sd"
grep -v '^c ' config/shapes.txt >"$T/sd/shapes.txt"
SHIGUSA_DATADIR="$T/sd" "$S" train --quiet --corpus "$T/c/train" -o "$T/x.shg" 2>"$T/err"
[ $? = 1 ] && ok shapes_from_search_list || bad shapes_from_search_list
has shapes_from_search_list_names "$T/err" "label 'c' is not in the shape table"
status shapes_file 0 "$S" train --quiet --corpus "$T/c/train" --shapes config/shapes.txt -o "$T/x.shg"
printf 'g over folded folded folded fist together\n' >"$T/bad-shapes.txt"
status bad_shapes 1 "$S" train --quiet --corpus "$T/c/train" --shapes "$T/bad-shapes.txt" -o "$T/x.shg"
has bad_shapes_place "$T/err" "bad-shapes.txt: line 1: shape 'g': little state 'fist' is unknown"
status shapes_and_questions 2 "$S" train --quiet --corpus "$T/c/train" --shapes config/shapes.txt -q tests/fixtures/questions -o "$T/x.shg"

# a corrupt model is refused with a reason
head -c 1000 "$T/m.shg" >"$T/cut.shg"
status truncated_model 1 "$S" info "$T/cut.shg"
has truncated_model_message "$T/err" "truncated"

# the pdf output is the solver's exact input: SPTK's mlpg in exact mode
# (-s T-1) on it reproduces the f32 angles to float32 precision (the plain
# MLPG solution: the contact constraints are off for this comparison)
MLPG=/usr/libexec/sptk/bin/mlpg
if [ -x "$MLPG" ]; then
    "$S" synth -m "$T/m.shg" --allow-penetration -f f32 -o "$T/g-plain.f32" g 1 c 3 4 p 2>/dev/null
    frames=$(($(stat -c %s "$T/g-plain.f32") / 180))
    "$MLPG" -l 45 -d -0.5 0 0.5 -d 1 -2 1 -s $((frames - 1)) -i 0 "$T/g.pdf" >"$T/sptk.f32" 2>"$T/err"
    if python3 - "$T/g-plain.f32" "$T/sptk.f32" <<'PY'
import struct, sys
a, b = open(sys.argv[1], "rb").read(), open(sys.argv[2], "rb").read()
assert len(a) == len(b) and len(a) > 0, (len(a), len(b))
x = struct.unpack("<%df" % (len(a) // 4), a)
y = struct.unpack("<%df" % (len(b) // 4), b)
big = max(abs(v) for v in x)
diff = max(abs(p - q) for p, q in zip(x, y))
# tolerance: float32 input and output, 1e-6 of the largest angle
print("max |shigusa - SPTK| = %.3g (largest angle %.1f)" % (diff, big))
sys.exit(0 if diff <= 1e-6 * big else 1)
PY
    then ok sptk_mlpg_agrees; else bad sptk_mlpg_agrees; fi
else
    skip=$((skip + 1))
    echo "skip cli.sptk_mlpg_agrees (SPTK not installed)"
fi

# -o onto what is not a regular file writes into it, never renames over it
# (#31: 'synth -o /dev/null' as root made /dev/null a regular file).  On a
# FIFO and, as root, on a private null device node here, not the real one.
mkfifo "$T/fifo"
timeout 20 cat "$T/fifo" >"$T/fifo.out" &
reader=$!
check o_fifo "$S" synth -m "$T/m.shg" -f csv -o "$T/fifo" g
wait "$reader"
if [ -p "$T/fifo" ] && [ -s "$T/fifo.out" ] && head -c 20 "$T/fifo.out" | grep -q thumb_cmc_z; then
    ok o_fifo_kept
else
    bad "o_fifo_kept (the FIFO was replaced or got nothing)"
fi
if [ "$(id -u)" -eq 0 ] && mknod "$T/null" c 1 3 2>/dev/null; then
    check o_device "$S" synth -m "$T/m.shg" -o "$T/null" g
    if [ -c "$T/null" ]; then ok o_device_kept; else bad "o_device_kept (the device became a file)"; fi
else
    skip=$((skip + 1))
    echo "skip cli.o_device_kept (not root, or no mknod here)"
fi
mkdir "$T/adir"
status o_directory 1 "$S" synth -m "$T/m.shg" -o "$T/adir" g
has o_directory_says "$T/err" "is a directory"

# real BVH files: readable ones inspected, the malformed one refused with its line
R=../shared/data/real/rosemotion_bvh
if [ -d "$R" ]; then
    check real_bvh "$S" inspect "$R/test_output.bvh"
    status malformed_bvh 1 "$S" inspect "$R/brekel01.bvh"
    has malformed_bvh_line "$T/err" "brekel01.bvh:210:"
else
    skip=$((skip + 1))
    echo "skip cli.real_bvh (../shared/data/real not present)"
fi

if [ "$skip" -gt 0 ]; then
    echo "$pass passed, $fail failed, $skip skipped"
else
    echo "$pass passed, $fail failed"
fi
[ "$fail" -eq 0 ]
