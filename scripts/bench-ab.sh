#!/usr/bin/env bash
# Side-by-side A/B of two builds on a shared, noisy host: both run at once, one thread each, in
# swapped order each round, so host load hits both alike. Prints one line per run pair.
#
#   bash scripts/bench-ab.sh render A_BIN B_BIN "GENERATED houses: stitched" [ROUNDS]
#       A_BIN/B_BIN: copies of target/release/deps/render-* (cargo bench --bench render --no-run);
#       prints each build's "1 thread" obs/s (median, then best in parentheses)
#   bash scripts/bench-ab.sh data A_GVLN B_GVLN EPISODES [ROUNDS]
#       A_GVLN/B_GVLN: copies of target/release/gvln; prints `gvln data build` samples/s and B/A
set -euo pipefail
kind=$1 a=$2 b=$3 arg=$4 rounds=${5:-4}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
render_one() { # bin label
    RENDER_BENCH_ONE_THREAD=1 RENDER_BENCH_CASE="$arg" RENDER_BENCH_RUNS=5 "$1" --bench 2>&1 |
        grep -oE "1 thread +[0-9.]+ [a-z]+/s \([0-9.]+" | sed "s/^/$2 /" > "$tmp/$2.out"
}
data_one() { # bin label
    RAYON_NUM_THREADS=1 "$1" data build --split train --episodes "$arg" --out "$tmp/$2" > "$tmp/$2.log" 2>&1
    grep -o "[0-9.]* samples/s" "$tmp/$2.log" | head -1 | cut -d' ' -f1 > "$tmp/$2.out"
    rm -rf "${tmp:?}/$2"
}
for r in $(seq "$rounds"); do
    if [ "$kind" = render ]; then run=render_one; else run=data_one; fi
    if [ $((r % 2)) = 1 ]; then
        $run "$a" A & $run "$b" B
    else
        $run "$b" B & $run "$a" A
    fi
    wait
    if [ "$kind" = render ]; then
        echo "round $r: $(cat "$tmp/A.out") | $(cat "$tmp/B.out")"
    else
        echo "round $r: A $(cat "$tmp/A.out") B $(cat "$tmp/B.out") samples/s, B/A $(python3 -c "print(round($(cat "$tmp/B.out")/$(cat "$tmp/A.out"),3))")"
    fi
done
