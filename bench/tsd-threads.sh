#!/bin/sh
# Two threads on one TSD run: what the machine allows and what the solver gets.
#
#   bench/tsd-threads.sh ROUNDS BIN [BIN ...]
#
# BIN: a tsd_step bench binary (`cargo bench -p flutter-engine --bench tsd_step
# --no-run` prints its path; copy it aside to compare two builds). Each round runs,
# for every BIN in turn (so that before and after alternate under the same load):
#   alone  one 1-thread process (`--threads 1 --step-only`)
#   pair   two 1-thread processes at the same time (each one's ms/step): if they slow
#          each other down, the two CPUs share a bottleneck (SMT siblings on the host,
#          cache or memory bandwidth) that no threading can get around
#   two    one 2-thread process (`--threads 2 --step-only`)
# and prints one line per BIN: ms/step (median of the bench's 7 blocks of 40 steps),
# with the load average first, and the pair's wall time over the lone run's (about 1
# when the two processes did run at the same time, 2 when they took turns: then the
# pair's figures say nothing). The bench binary's own lines are kept in $OUT (default
# /tmp/tsd-threads.log).
#
# On a machine shared with other work, FIFO=1 (root) runs every bench process under
# `chrt -f 10` (real-time FIFO priority: the machine's other processes wait while it
# runs, a few seconds in all) and pins the pair to CPUs 0 and 1 (`taskset`), so that
# the figures are those of an idle machine; the load average printed is then the
# other work that was held back.
set -eu
rounds=$1
shift
out=${OUT:-/tmp/tsd-threads.log}
: >"$out"
run() { "$@"; }
pin0() { "$@"; }
pin1() { "$@"; }
if [ "${FIFO:-0}" = 1 ]; then
    run() { chrt -f 10 "$@"; }
    pin0() { chrt -f 10 taskset -c 0 "$@"; }
    pin1() { chrt -f 10 taskset -c 1 "$@"; }
fi
ms() { sed -n 's/.*thread(s): \([0-9.]*\) ms\/step.*/\1/p' "$1" | head -n 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "round bin load1 alone pair_a pair_b two alone/two pair_wall/alone_wall"
r=1
while [ "$r" -le "$rounds" ]; do
    b=0
    for bin in "$@"; do
        b=$((b + 1))
        load=$(cut -d ' ' -f 1 /proc/loadavg)
        t0=$(date +%s%N)
        pin0 "$bin" --threads 1 --step-only >"$tmp/alone"
        t1=$(date +%s%N)
        pin1 "$bin" --threads 1 --step-only >"$tmp/pa" &
        pa=$!
        pin0 "$bin" --threads 1 --step-only >"$tmp/pb"
        wait "$pa"
        t2=$(date +%s%N)
        run "$bin" --threads 2 --step-only >"$tmp/two"
        for f in alone pa pb two; do
            echo "== round $r bin $b ($bin) $f" >>"$out"
            cat "$tmp/$f" >>"$out"
        done
        a=$(ms "$tmp/alone")
        t=$(ms "$tmp/two")
        echo "$r $b $load $a $(ms "$tmp/pa") $(ms "$tmp/pb") $t $(echo "$a $t" | awk '{ printf "%.2f", $1 / $2 }') $(echo "$t0 $t1 $t2" | awk '{ printf "%.2f", ($3 - $2) / ($2 - $1) }')"
    done
    r=$((r + 1))
done
