#!/usr/bin/env bash
# Lightmap error against atlas size (docs/lightmaps.md): for each --lightmap-size, the render
# through the atlas (--render lightmap) against the per-pixel render, indirect-only and full
# images, and the atlas's time (create + evaluate) and memory (the lightmap's bytes).
#   scripts/lightmap-sweep.sh BAKE.radb [SIZES...] (default 64 128 256 512 1024)
#   RAD=build/rad W=384 H=384 SPP=4 EXTRA="--camera ..."
set -eu
RAD=${RAD:-build/rad}
B=$1; shift
sizes=${*:-64 128 256 512 1024}
W=${W:-384}; H=${H:-384}; SPP=${SPP:-4}; EXTRA=${EXTRA:-}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
common="--width $W --height $H --spp $SPP $EXTRA"
"$RAD" relight "$B" --image "$tmp/pp_i.hdr" --indirect-only $common --json >"$tmp/pp_i.json"
"$RAD" relight "$B" --image "$tmp/pp_f.hdr" $common --json >"$tmp/pp_f.json"
echo "| atlas | texel | charts | covered | indirect image | full image | atlas time | atlas bytes |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- |"
for n in $sizes; do
    "$RAD" relight "$B" --image "$tmp/lm_i.hdr" --indirect-only --render lightmap --lightmap-size "$n" $common --json >"$tmp/lm_i.json"
    "$RAD" relight "$B" --image "$tmp/lm_f.hdr" --render lightmap --lightmap-size "$n" $common --json >"$tmp/lm_f.json"
    ei=$("$RAD" compare "$tmp/lm_i.hdr" "$tmp/pp_i.hdr" --json | python3 -c "import json,sys; print('%.3f %%' % (100*json.load(sys.stdin)['rel_rms']))")
    ef=$("$RAD" compare "$tmp/lm_f.hdr" "$tmp/pp_f.hdr" --json | python3 -c "import json,sys; print('%.3f %%' % (100*json.load(sys.stdin)['rel_rms']))")
    python3 - "$tmp/lm_i.json" "$n" "$ei" "$ef" <<'PY'
import json, sys
l = json.load(open(sys.argv[1]))['lightmap']
print("| %s^2 | %.4g | %d | %.1f %% | %s | %s | %.3f s | %.1f MB |" % (sys.argv[2], l['texel'], l['charts'],
      100.0 * l['texels_covered'] / (l['width'] * l['height']), sys.argv[3], sys.argv[4], l['create_s'] + l['evaluate_s'],
      l['bytes'] / 1e6))
PY
done
