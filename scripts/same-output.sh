#!/bin/sh
# same-output.sh - do two builds of shigusa write the same bytes?  For a
# change meant not to alter any result (a faster kernel, a compiler flag):
# `shigusa synth` of both binaries on one model, compared by md5 over
#   - 235 requests through the contact check: 36 label pairs, 8 sequences,
#     20/60/200 random labels (seeded), each plain, -g, --variation 1
#     --seed 3, --mode paper and -s 1.7, as CSV at 9 decimals;
#   - 640 text outputs: 4 sequences x json, csv, bvh, recording, quat x
#     precision 0-6 and 9 x plain, -g, --variation 1 --seed 3, --mode paper.
# Prints each request that differs and a last line "N compared, N differ";
# exit status 1 when any differs.
#   scripts/same-output.sh OLD_SHIGUSA NEW_SHIGUSA MODEL
#   scripts/same-output.sh --requests   (the 235 contact requests, one a line:
#                                         options TAB labels; scripts/same-motion.py)
# e.g. a clone at the old commit built beside this one:
#   git clone -q . /tmp/old && git -C /tmp/old checkout -q REV && make -C /tmp/old -j2 all
#   scripts/same-output.sh /tmp/old/build/shigusa build/shigusa build/default.shg
set -eu
list=
[ "${1:-}" = --requests ] && [ $# -eq 1 ] && list=1
[ -n "$list" ] || [ $# -eq 3 ] || {
    echo "usage: scripts/same-output.sh OLD_SHIGUSA NEW_SHIGUSA MODEL" >&2
    exit 2
}
OLD=${1:-} NEW=${2:-} MODEL=${3:-}
for f in "$OLD" "$NEW" "$MODEL"; do
    [ -n "$list" ] || [ -e "$f" ] || {
        echo "same-output: $f: no such file" >&2
        exit 2
    }
done
n=0 bad=0
# one request: its options (word-split) and its labels (one argument each)
same() {
    a=$("$OLD" synth -m "$MODEL" "$@" 2>&1 | md5sum)
    b=$("$NEW" synth -m "$MODEL" "$@" 2>&1 | md5sum)
    n=$((n + 1))
    if [ "$a" != "$b" ]; then
        bad=$((bad + 1))
        echo "differs: shigusa synth $*"
    fi
}
random_labels() { # N SEED: N labels of the six, from a fixed generator
    awk -v n="$1" -v s="$2" 'BEGIN { split("g c p 1 3 4", l, " "); srand(s);
        for (i = 0; i < n; i++) printf "%s%s", (i ? " " : ""), l[int(rand() * 6) + 1]; print "" }'
}
seqs="p|c p c|g 1 c 3 4 p|g g g|1 3 4 1 3 4|c c p p g g|4 p 3 c 1 g|g:0.5 1 c:2 3 4 p"
for k in 20 60 200; do
    seqs="$seqs|$(random_labels "$k" "$k")"
done
for a in g c p 1 3 4; do
    for b in g c p 1 3 4; do
        seqs="$seqs|$a $b"
    done
done
IFS='|'
for L in $seqs; do
    unset IFS
    # shellcheck disable=SC2086 # the labels are words
    for ex in "" "-g" "--variation 1 --seed 3" "--mode paper" "-s 1.7"; do
        if [ -n "$list" ]; then
            printf '%s\t%s\n' "$ex" "$L"
        else
            same -f csv -p 9 $ex $L
        fi
    done
    IFS='|'
done
unset IFS
[ -z "$list" ] || exit 0
for L in "g 1 c 3 4 p" "c p c" "p" "g g 1 1 2 3 4 5 c p"; do
    for f in json csv bvh recording quat; do
        for p in 0 1 2 3 4 5 6 9; do
            for ex in "" "-g" "--variation 1 --seed 3" "--mode paper"; do
                # shellcheck disable=SC2086
                same -f "$f" -p "$p" $ex $L
            done
        done
    done
done
echo "$n compared, $bad differ"
[ "$bad" -eq 0 ]
