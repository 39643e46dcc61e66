#!/usr/bin/env bash
# scenes.sh - bake and relight the real scenes of $RAD_SCENES (default ../shared/scenes) at
# several patch budgets with the lights and cameras of scenes/lights/ (docs/scenes.md):
# bake time and peak memory (/usr/bin/time -v), culling, relight time (float S and BC1, CPU
# backend, median of 21), and an image per scene and budget. Absent scenes are SKIPped.
#
#   bash scripts/scenes.sh [OUT_DIR]    (default /tmp/rad-scenes; RAD = the CLI, default build/rad)
#   N="1000 4000" selects the budgets (16000: MEM=12000 and ~30 min per scene, docs/scenes.md);
#   DOCS=1 also copies the 4000-patch images to docs/scene_<name>.png; SCENE_LIST="sibenik"
#   runs only the scenes named.
set -euo pipefail
cd "$(dirname "$0")/.."
RAD=${RAD:-build/rad}
OUT=${1:-/tmp/rad-scenes}
SCENES=${RAD_SCENES:-../shared/scenes}
N=${N:-"1000 4000"}
MEM=${MEM:-6000}
mkdir -p "$OUT"
TSV=$OUT/scenes.tsv
echo -e "scene\ttriangles\ttarget\tpatches\tvoxel\tculled_patches\tculled_area_pct\tbake_s\tvoxelize_s\tform_factors_s\ttransfer_s\tcompress_s\tpeak_mb\tfloat_ms\tbc1_ms\tbc1_bytes_per_el\tdirect_ms\trender_s" > "$TSV"
jget() { python3 -c "import json,sys; d=json.load(open('$1')); print(d$2)"; }
for s in ${SCENE_LIST:-sibenik conference sponza}; do
    obj=$SCENES/$s/$s.obj
    if [ ! -f "$obj" ]; then echo "SKIP $s: $obj not found (set RAD_SCENES)"; continue; fi
    args=$(cat scenes/lights/$s.txt scenes/lights/$s.camera | grep -v '^#' | tr '\n' ' ')
    for n in $N; do
        b=$OUT/$s-$n
        /usr/bin/time -v nice "$RAD" bake "$obj" --patches "$n" -o "$b.radb" --format bc1 --keep-float \
            --max-memory "$MEM" --quiet --json > "$b.bake.json" 2> "$b.time"
        wall=$(grep "Elapsed (wall clock)" "$b.time" | awk '{print $NF}' | awk -F: '{ if (NF==3) print $1*3600+$2*60+$3; else print $1*60+$2 }')
        peak=$(grep "Maximum resident set size" "$b.time" | awk '{print int($NF/1024)}')
        for fmt in float bc1; do
            nice "$RAD" relight "$b.radb" $args --matrix $fmt --repeat 21 --width 384 --height 256 --spp 4 \
                --image "$b-$fmt.png" --json > "$b-$fmt.json"
        done
        echo -e "$s\t$(jget $b.bake.json "['triangles']")\t$n\t$(jget $b.bake.json "['patches']")\t$(jget $b.bake.json "['voxel_size']")\t$(jget $b.bake.json "['culled_patches']")\t$(jget $b.bake.json "['culled_area_fraction']*100")\t$wall\t$(jget $b.bake.json "['timings']['voxelize']")\t$(jget $b.bake.json "['timings']['form_factors']")\t$(jget $b.bake.json "['timings']['transfer']")\t$(jget $b.bake.json "['timings']['compress']")\t$peak\t$(jget $b-float.json "['timings']['multiply']*1e3")\t$(jget $b-bc1.json "['timings']['multiply']*1e3")\t$(jget $b.bake.json "['bytes_per_element']")\t$(jget $b-bc1.json "['timings']['direct']*1e3")\t$(jget $b-bc1.json "['timings']['render']")" >> "$TSV"
        if [ "${DOCS:-0}" = 1 ] && [ "$n" = 4000 ]; then cp "$b-bc1.png" "docs/scene_$s.png"; fi
    done
done
column -t "$TSV"
