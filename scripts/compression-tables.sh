#!/usr/bin/env bash
# Regenerates the measured tables of docs/compression.md: one float bake of the built-in
# Cornell box per patch count, then `rad sweep` over each compression parameter around the
# defaults (shift 8, entries:0.005 outliers, chain reorder, encoder level 1).
# Usage: bash scripts/compression-tables.sh [OUTDIR]   (default build/compression)
set -euo pipefail
cd "$(dirname "$0")/.."
RAD=${RAD:-build/rad}
out=${1:-build/compression}
mkdir -p "$out"
[ -x "$RAD" ] || make build-all >/dev/null

for n in 1500 3000; do
    [ -f "$out/cornell$n.radb" ] || "$RAD" bake cornell --patches $n -o "$out/cornell$n.radb" --quiet --json >"$out/bake$n.json"
done

b=$out/cornell1500.radb
"$RAD" sweep "$b" --shift 4,6,8,12,16 --csv "$out/shift.csv" >"$out/shift.txt"
"$RAD" sweep "$b" --shift 8 --threshold none,entries:0.001,entries:0.005,entries:0.02,energy:0.5 --csv "$out/threshold.csv" >"$out/threshold.txt"
"$RAD" sweep "$b" --shift 8 --reorder none,curve,chain,sketch --csv "$out/reorder1500.csv" >"$out/reorder1500.txt"
"$RAD" sweep "$out/cornell3000.radb" --shift 8 --reorder none,curve,chain,sketch --quality 0 --csv "$out/reorder3000.csv" >"$out/reorder3000.txt"
"$RAD" sweep "$b" --shift 8 --quality 0,1,2 --csv "$out/quality.csv" >"$out/quality.txt"
"$RAD" sweep "$b" --shift 6,8,12 --threshold entries:0.002,entries:0.005,entries:0.02 --reorder curve,chain --quality 1 \
    --csv "$out/grid.csv" >"$out/grid.txt"
for f in shift threshold reorder1500 reorder3000 quality grid; do
    echo "== $f"
    cat "$out/$f.txt"
done
