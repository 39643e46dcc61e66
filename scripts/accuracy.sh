#!/usr/bin/env bash
# accuracy.sh - radiosity vs the path-traced reference as a function of patch count and relight
# time (docs/accuracy.md, sections 5-7): the Cornell box at 250..4000 patches, Sibenik at 1k..4k,
# the conference room and Sponza at 1k and 4k (ACC_SCENES="..." picks scenes; the rows of the
# others in accuracy.tsv are kept), float S and BC1; variants: on = the defaults (hidden-surface culling + row balancing), nobal =
# --no-balance, off = --no-cull --no-balance (neither fix); then the --target-error check.
#
#   bash scripts/accuracy.sh [OUT_DIR]      (default /tmp/rad-accuracy; RAD=path to the CLI)
#
# References are rendered once per scene and reused (delete OUT_DIR/*ref* to redo them).
# Writes OUT_DIR/accuracy.tsv, OUT_DIR/target.tsv and the plot docs/accuracy_error.png.
# Needs about 25 min on the project's 2-core VM (references 4 min, Sibenik 4k bake 4 min); bakes
# and references already in OUT_DIR are reused. relight_ms is the fastest of 21 multiplies
# (the median is at the mercy of other jobs on a shared 2-core machine); bake_s the bake's own
# stage times (voxelize + form factors + transfer + compress).
set -euo pipefail
cd "$(dirname "$0")/.."
RAD=${RAD:-build/rad}
export OUT
OUT=${1:-/tmp/rad-accuracy}
SCENES=${RAD_SCENES:-../shared/scenes}
MEM=${MEM:-6000}
CORNELL_N=${CORNELL_N:-"250 500 1000 2000 4000"}
SIBENIK_N=${SIBENIK_N:-"1000 2000 4000"}
OTHER_N=${OTHER_N:-"1000 4000"}     # conference room and Sponza
ACC_SCENES=${ACC_SCENES:-"cornell sibenik conference sponza"}
mkdir -p "$OUT"
TSV=$OUT/accuracy.tsv
HEADER="scene\tvariant\tformat\ttarget\tpatches\tvoxel\tculled\tbake_s\trelight_ms\tfull_rel_rms\tfull_denoised\tind_rel_rms\tind_denoised\tbias"
if [ -s "$TSV" ] && [ "$(head -1 "$TSV")" = "$(echo -e "$HEADER")" ]; then
    # keep the rows of the scenes not run this time
    awk -F'\t' -v run=" $ACC_SCENES " 'NR == 1 || index(run, " " $1 " ") == 0' "$TSV" > "$TSV.tmp" && mv "$TSV.tmp" "$TSV"
else
    echo -e "$HEADER" > "$TSV"
fi

jget() { python3 -c "import json,sys; d=json.load(open('$1')); print(d$2)"; }

# one scene: name, scene arg, light args, mask (--mask-above), patch counts; REF_SPP and
# REF_EXPOSURE (of the reference PNG) set by the caller
run_scene() {
    local name=$1 scene=$2 lights=$3 mask=$4 counts=$5
    local ref=$OUT/$name-ref
    if [ ! -f "$ref-full.hdr" ]; then
        nice "$RAD" reference "$scene" $lights --spp "$REF_SPP" --image "$ref-full.hdr" \
            --variance "$ref-full-var.hdr" --png "$ref-full.png" --exposure "$REF_EXPOSURE" --json > "$ref-full.json"
        nice "$RAD" reference "$scene" $lights --spp "$((2 * REF_SPP))" --indirect-only \
            --image "$ref-ind.hdr" --variance "$ref-ind-var.hdr" --json > "$ref-ind.json"
    fi
    for n in $counts; do
        for cull in $VARIANTS; do
            local b=$OUT/$name-$n-$cull
            local flag=""
            [ $cull = off ] && flag="--no-cull --no-balance"
            [ $cull = nobal ] && flag=--no-balance
            # bakes are kept (the gather and the renders change without them; delete to redo)
            if [ ! -f "$b.radb" ] || [ ! -s "$b.bake.json" ]; then
                nice "$RAD" bake "$scene" --patches "$n" -o "$b.radb" --format bc1 --keep-float \
                    --max-memory "$MEM" --quiet --json $flag > "$b.bake.json"
            fi
            local bs=$(jget "$b.bake.json" "['timings']['voxelize']+d['timings']['form_factors']+d['timings']['transfer']+d['timings']['compress']" | python3 -c "print(round(float(input()),2))")
            for fmt in float bc1; do
                nice "$RAD" relight "$b.radb" $lights --matrix $fmt --spp 16 --repeat 21 \
                    --image "$b-$fmt.hdr" --json > "$b-$fmt.relight.json"
                nice "$RAD" relight "$b.radb" $lights --matrix $fmt --spp 16 --indirect-only \
                    --image "$b-$fmt-ind.hdr" --json > /dev/null
                "$RAD" compare "$b-$fmt.hdr" "$ref-full.hdr" --variance-b "$ref-full-var.hdr" \
                    --mask-above "$mask" --json > "$b-$fmt.cmp.json"
                "$RAD" compare "$b-$fmt-ind.hdr" "$ref-ind.hdr" --variance-b "$ref-ind-var.hdr" \
                    --json > "$b-$fmt-ind.cmp.json"
                echo -e "$name\t$cull\t$fmt\t$n\t$(jget $b.bake.json "['patches']")\t$(jget $b.bake.json "['voxel_size']")\t$(jget $b.bake.json "['culled_patches']")\t$bs\t$(jget $b-$fmt.relight.json "['timings']['multiply_min']*1000")\t$(jget $b-$fmt.cmp.json "['rel_rms']")\t$(jget $b-$fmt.cmp.json "['rel_rms_denoised']")\t$(jget $b-$fmt-ind.cmp.json "['rel_rms']")\t$(jget $b-$fmt-ind.cmp.json "['rel_rms_denoised']")\t$(jget $b-$fmt.cmp.json "['bias']")" >> "$TSV"
            done
        done
    done
}

want() { case " $ACC_SCENES " in *" $1 "*) return 0 ;; *) return 1 ;; esac; }
scene_args() { cat "scenes/lights/$1.txt" "scenes/lights/$1.camera" | grep -v '^#' | tr '\n' ' '; }
if want cornell; then
    REF_SPP=1024
    REF_EXPOSURE=8.6
    VARIANTS="on nobal off"
    run_scene cornell cornell "" 1 "$CORNELL_N"
fi
SIB=$SCENES/sibenik/sibenik.obj
if want sibenik && [ -f "$SIB" ]; then
    REF_SPP=256
    REF_EXPOSURE=1.2
    VARIANTS=${SIBENIK_VARIANTS:-on nobal}
    run_scene sibenik "$SIB" "$(scene_args sibenik)" 1e30 "$SIBENIK_N"
elif want sibenik; then
    echo "SKIP sibenik: $SIB not found (set RAD_SCENES)"
fi
# the other two real scenes: a coarser check (128 spp references, 1k and 4k patches)
for s in conference sponza; do
    obj=$SCENES/$s/$s.obj
    want $s || continue
    if [ ! -f "$obj" ]; then echo "SKIP $s: $obj not found (set RAD_SCENES)"; continue; fi
    REF_SPP=128
    REF_EXPOSURE=$([ $s = conference ] && echo 1.5 || echo 0.6)
    VARIANTS="on nobal"
    run_scene $s "$obj" "$(scene_args $s)" 1e30 "$OTHER_N"
done

# --target-error on the Cornell box: the estimate against the measured error
if want cornell; then
TT=$OUT/target.tsv
echo -e "target\tpatches\tvoxel\testimated\tfull_denoised\tind_denoised\tvs_fine" > "$TT"
fine=$OUT/cornell-4000-on.radb
nice "$RAD" relight "$fine" --matrix float --spp 16 --image "$OUT/fine.hdr" > /dev/null
for e in 0.1 0.05 0.03 0.02; do
    b=$OUT/cornell-target-$e
    [ -s "$b.bake.json" ] || nice "$RAD" bake cornell --target-error $e -o "$b.radb" --max-memory "$MEM" --quiet --json > "$b.bake.json"
    nice "$RAD" relight "$b.radb" --spp 16 --image "$b.hdr" > /dev/null
    nice "$RAD" relight "$b.radb" --spp 16 --indirect-only --image "$b-ind.hdr" > /dev/null
    "$RAD" compare "$b.hdr" "$OUT/cornell-ref-full.hdr" --variance-b "$OUT/cornell-ref-full-var.hdr" --mask-above 1 --json > "$b.cmp.json"
    "$RAD" compare "$b-ind.hdr" "$OUT/cornell-ref-ind.hdr" --variance-b "$OUT/cornell-ref-ind-var.hdr" --json > "$b-ind.cmp.json"
    # against the finest Cornell bake: the full images differ only by the indirect light
    "$RAD" compare "$b.hdr" "$OUT/fine.hdr" --mask-above 1 --json > "$b.fine.json"
    echo -e "$e\t$(jget $b.bake.json "['patches']")\t$(jget $b.bake.json "['voxel_size']")\t$(jget $b.bake.json "['target_error']['estimated_error']")\t$(jget $b.cmp.json "['rel_rms_denoised']")\t$(jget $b-ind.cmp.json "['rel_rms_denoised']")\t$(jget $b.fine.json "['rel_rms']")" >> "$TT"
done
fi

# the figures of docs/accuracy.md: radiosity / reference / signed difference (4x4 blocks, +-30 %)
fig() { # name bake lights exposure mask
    nice "$RAD" relight "$OUT/$2.radb" $3 --matrix float --spp 16 --image "docs/accuracy_$1_radiosity.png" --exposure "$4" > /dev/null
    "$RAD" compare "$OUT/$2-float.hdr" "$OUT/$1-ref-full.hdr" --mask-above "$5" --block 4 --signed --diff-max 0.3 \
        --diff "docs/accuracy_$1_diff.png" > /dev/null
}
if want cornell; then
    fig cornell cornell-2000-on "" 8.6 1
    cp "$OUT/cornell-ref-full.png" docs/accuracy_cornell_reference.png
fi
if want sibenik && [ -f "$SIB" ]; then
    SL=$(scene_args sibenik)
    fig sibenik sibenik-2000-on "$SL" 1.2 1e30
    # the reference PNG at the same exposure (64 spp is enough for the picture)
    [ -f docs/accuracy_sibenik_reference.png ] || nice "$RAD" reference "$SIB" $SL --spp 64 \
        --image "$OUT/sibenik-ref-64.hdr" --png docs/accuracy_sibenik_reference.png --exposure 1.2 > /dev/null
fi
for s in conference sponza; do
    if want $s && [ -f "$OUT/$s-4000-on.radb" ]; then
        fig $s $s-4000-on "$(scene_args $s)" "$([ $s = conference ] && echo 1.5 || echo 0.6)" 1e30
        cp "$OUT/$s-ref-full.png" "docs/accuracy_${s}_reference.png"
    fi
done

OUT="$OUT" gnuplot scripts/accuracy.gp 2>/dev/null || echo "gnuplot failed or missing: no plot"
column -t "$TSV"
column -t "$TT"
