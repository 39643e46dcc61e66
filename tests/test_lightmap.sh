#!/usr/bin/env bash
# rad relight --lightmap: the atlas files and their --json fields, the option errors, and the
# issue's target: a render through the lightmap (--render lightmap) within 2 % relative RMS of
# the per-pixel render on the Cornell box (indirect-only and full images).
set -u
RAD=${RAD_CLI:-build/rad}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
pass() { echo "PASS $1"; }
failt() { echo "FAIL $1: $2"; }
expect_exit() { # name, code, command...
    local name=$1 code=$2; shift 2
    "$@" >"$tmp/out" 2>"$tmp/err"; local rc=$?
    if [ $rc -eq "$code" ]; then pass "$name"; else failt "$name" "exit $rc, expected $code; stderr: $(head -c 300 "$tmp/err")"; fi
}
json() { # file, python expression on d (the parsed JSON): prints its value
    python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print($2)" "$1"
}
check_py() { # name, file, python condition on d
    if python3 -c "import json,sys; d=json.load(open(sys.argv[1])); sys.exit(0 if ($3) else 1)" "$2" 2>"$tmp/pyerr"; then
        pass "$1"
    else
        failt "$1" "$3 is false: $(head -c 400 "$2") $(head -c 200 "$tmp/pyerr")"
    fi
}

# The atlas files, the renders and `rad compare` need stb_image (HAVE_STB=1).
if ! "$RAD" --version | grep -q ' images'; then
    echo "SKIP lightmap: this build has no stb_image (HAVE_STB=0): no atlas files, no renders to compare"
    exit 0
fi

if ! "$RAD" bake cornell --patches 500 -o "$tmp/c.radb" --quiet >"$tmp/bake.out" 2>&1; then
    failt "lightmap: bake" "$(head -c 300 "$tmp/bake.out")"
    exit 1
fi
B=$tmp/c.radb

"$RAD" relight --help >"$tmp/help" 2>&1
if grep -q -- "--lightmap OUT.hdr|OUT.png" "$tmp/help" && grep -q -- "--render rays|gl|lightmap" "$tmp/help"; then
    pass "lightmap: relight --help names --lightmap and --render lightmap"
else failt "lightmap: relight --help" "no --lightmap in the help text"; fi

expect_exit "lightmap: --lightmap OUT.png and .hdr with --json" 0 "$RAD" relight "$B" --lightmap "$tmp/a.png" --json
cp "$tmp/out" "$tmp/a.json"
check_py "lightmap: --json has width, height, texel, charts, texels_covered, seconds" "$tmp/a.json" \
    "d['lightmap']['width'] == 512 and d['lightmap']['height'] == 512 and d['lightmap']['texel'] > 0 and d['lightmap']['charts'] >= 15 and 0.5 * 512 * 512 < d['lightmap']['texels_covered'] <= 512 * 512 and d['lightmap']['seconds'] > 0"
if python3 -c "import struct,sys; b=open(sys.argv[1],'rb').read(24); sys.exit(0 if b[:8]==b'\x89PNG\r\n\x1a\n' and struct.unpack('>II', b[16:24])==(512,512) else 1)" "$tmp/a.png"; then
    pass "lightmap: the PNG is the 512 x 512 atlas"
else failt "lightmap: PNG" "not a 512x512 PNG"; fi
expect_exit "lightmap: .hdr atlas at --lightmap-size 128" 0 "$RAD" relight "$B" --lightmap "$tmp/a.hdr" --lightmap-size 128 --json
cp "$tmp/out" "$tmp/b.json"
check_py "lightmap: --lightmap-size 128 gives 128 x 128" "$tmp/b.json" "d['lightmap']['width'] == 128 and d['lightmap']['height'] == 128"
if head -c 10 "$tmp/a.hdr" | grep -q "#?RADIANCE"; then pass "lightmap: the .hdr is Radiance RGBE"; else failt "lightmap: .hdr" "no Radiance header"; fi
expect_exit "lightmap: --lightmap-texel 20" 0 "$RAD" relight "$B" --lightmap "$tmp/t.hdr" --lightmap-texel 20 --json
cp "$tmp/out" "$tmp/t.json"
check_py "lightmap: --lightmap-texel 20 is the texel size" "$tmp/t.json" "abs(d['lightmap']['texel'] - 20) < 1e-4 and d['lightmap']['width'] < 200"
expect_exit "lightmap: --lightmap-direct" 0 "$RAD" relight "$B" --lightmap "$tmp/d.hdr" --lightmap-size 128 --lightmap-direct --json
cp "$tmp/out" "$tmp/d.json"
check_py "lightmap: --lightmap-direct is reported" "$tmp/d.json" "d['lightmap']['direct'] is True"
# the direct light makes the atlas brighter: compare the two 128^2 atlases (direct + indirect vs indirect)
"$RAD" compare "$tmp/d.hdr" "$tmp/a.hdr" --json >"$tmp/cmp_d.json" 2>&1
check_py "lightmap: the atlas with direct light is brighter than the indirect one" "$tmp/cmp_d.json" "d['bias'] > 0.5"
expect_exit "lightmap: --lightmap-gather final" 0 "$RAD" relight "$B" --lightmap "$tmp/f.hdr" --lightmap-size 64 --lightmap-gather final --lightmap-rays 64 --json
cp "$tmp/out" "$tmp/f.json"
check_py "lightmap: final gather reported" "$tmp/f.json" "d['lightmap']['gather'] == 'final' and d['lightmap']['width'] == 64"
"$RAD" relight "$B" --lightmap "$tmp/i64.hdr" --lightmap-size 64 >/dev/null 2>&1
"$RAD" compare "$tmp/f.hdr" "$tmp/i64.hdr" --json >"$tmp/cmp_f.json" 2>&1
check_py "lightmap: final and interpolating gather agree within 15 %" "$tmp/cmp_f.json" "d['rel_rms'] < 0.15"

expect_exit "lightmap: --lightmap needs .png or .hdr (2)" 2 "$RAD" relight "$B" --lightmap "$tmp/a.txt"
expect_exit "lightmap: --lightmap-size out of range (2)" 2 "$RAD" relight "$B" --lightmap "$tmp/a.png" --lightmap-size 4
expect_exit "lightmap: --lightmap-texel must be positive (2)" 2 "$RAD" relight "$B" --lightmap "$tmp/a.png" --lightmap-texel -1
expect_exit "lightmap: --lightmap-size and --lightmap-texel exclude each other (2)" 2 "$RAD" relight "$B" --lightmap "$tmp/a.png" --lightmap-size 64 --lightmap-texel 5
expect_exit "lightmap: --lightmap-direct without --lightmap (2)" 2 "$RAD" relight "$B" --lightmap-direct
expect_exit "lightmap: --lightmap-gather bogus (2)" 2 "$RAD" relight "$B" --lightmap "$tmp/a.png" --lightmap-gather bogus
expect_exit "lightmap: --render lightmap without --image (2)" 2 "$RAD" relight "$B" --render lightmap
expect_exit "lightmap: --render lightmap with --direct-only (2)" 2 "$RAD" relight "$B" --render lightmap --image "$tmp/x.hdr" --direct-only
expect_exit "lightmap: unwritable --lightmap is an error (1)" 1 "$RAD" relight "$B" --lightmap /nonexistent-dir/a.png
if [ "$(wc -l <"$tmp/err")" -eq 1 ]; then pass "lightmap: one-line error"; else failt "lightmap: one-line error" "$(cat "$tmp/err")"; fi
expect_exit "lightmap: a failed command leaves no atlas" 1 "$RAD" relight "$B" --lightmap "$tmp/gone.png" --image /nonexistent-dir/x.png
if [ ! -e "$tmp/gone.png" ]; then pass "lightmap: no atlas after a failed image"; else failt "lightmap: all or nothing" "$tmp/gone.png was left"; fi

# the target: through the lightmap vs per pixel, 256 x 256, 4 spp, the same sample positions
for kind in full indirect; do
    extra=""
    [ $kind = indirect ] && extra="--indirect-only"
    "$RAD" relight "$B" --image "$tmp/pp_$kind.hdr" $extra >/dev/null 2>"$tmp/err1"
    "$RAD" relight "$B" --image "$tmp/lm_$kind.hdr" --render lightmap $extra --json >"$tmp/lm_$kind.json" 2>"$tmp/err2"
    "$RAD" compare "$tmp/lm_$kind.hdr" "$tmp/pp_$kind.hdr" --json >"$tmp/cmp_$kind.json" 2>&1
    check_py "lightmap: --render lightmap within 2 % of the per-pixel render ($kind image, $(json "$tmp/cmp_$kind.json" "'%.3f %%' % (100 * d['rel_rms'])" 2>/dev/null))" \
        "$tmp/cmp_$kind.json" "d['rel_rms'] < 0.02"
done
check_py "lightmap: --render lightmap reports its atlas" "$tmp/lm_indirect.json" "d['lightmap']['render'] is True and d['lightmap']['path'] is None"

# --lightmap-uvs: the OBJ's vt as the atlas. The Cornell box with one grid cell of UVs per face
# (tests/lightmap/obj_with_vt.py prints their area and perimeter in UV units).
# (make test runs the copy in build/tests from the repo root)
src=$(pwd)
gen="$src/tests/lightmap/obj_with_vt.py"
obj="$src/scenes/cornell_box/cornell_box_holed_ceiling.obj"
if [ ! -f "$gen" ] || [ ! -f "$obj" ]; then
    echo "SKIP lightmap: --lightmap-uvs: no tests/lightmap/obj_with_vt.py or Cornell OBJ under $src"
    exit 0
fi
cp "$src/scenes/cornell_box/cornell_box.mtl" "$tmp/"
read -r uv_area uv_perim < <(python3 "$gen" "$obj" "$tmp/uv.obj")
read -r half_area half_perim < <(python3 "$gen" "$obj" "$tmp/half.obj" half)
python3 "$gen" "$obj" "$tmp/missing.obj" missing >/dev/null
python3 "$gen" "$obj" "$tmp/outside.obj" outside >/dev/null
sed 's#^f 1/1 2/2 3/3 4/4$#f 1/1 2/2 3/3 4/99#' "$tmp/uv.obj" >"$tmp/range.obj"
if ! "$RAD" bake "$tmp/uv.obj" --patches 500 -o "$tmp/uv.radb" --quiet >"$tmp/bake.out" 2>&1; then
    failt "lightmap: bake of the OBJ with vt" "$(head -c 300 "$tmp/bake.out")"
    exit 1
fi
U=$tmp/uv.radb
# covered texels follow the vt: at least their area, at most area + one texel along the edges
for v in uv half; do
    expect_exit "lightmap: --lightmap-uvs ($v)" 0 "$RAD" relight "$U" --lightmap "$tmp/$v.hdr" --lightmap-uvs "$tmp/$v.obj" --lightmap-size 256 --json
    cp "$tmp/out" "$tmp/$v.json"
done
check_py "lightmap: --lightmap-uvs texels are the vt's (area $uv_area of [0,1]^2, no charts, 256^2)" "$tmp/uv.json" \
    "d['lightmap']['uvs'].endswith('uv.obj') and d['lightmap']['charts'] == 0 and d['lightmap']['width'] == 256 and $uv_area * 65536 <= d['lightmap']['texels_covered'] <= $uv_area * 65536 + $uv_perim * 256 + 4 * 19"
check_py "lightmap: halved vt cover a quarter of the texels" "$tmp/half.json" \
    "$half_area * 65536 <= d['lightmap']['texels_covered'] <= $half_area * 65536 + $half_perim * 256 + 4 * 19"
"$RAD" relight "$U" --image "$tmp/uvpp.hdr" --indirect-only >/dev/null 2>"$tmp/err1"
"$RAD" relight "$U" --image "$tmp/uvlm.hdr" --indirect-only --render lightmap --lightmap-uvs "$tmp/uv.obj" --lightmap-size 256 >/dev/null 2>"$tmp/err2"
"$RAD" compare "$tmp/uvlm.hdr" "$tmp/uvpp.hdr" --json >"$tmp/cmp_uv.json" 2>&1
check_py "lightmap: --render lightmap through the OBJ's vt within 2 % of the per-pixel render ($(json "$tmp/cmp_uv.json" "'%.3f %%' % (100 * d['rel_rms'])" 2>/dev/null))" \
    "$tmp/cmp_uv.json" "d['rel_rms'] < 0.02"
one_line_has() { # name, text the one-line message must hold
    if [ "$(wc -l <"$tmp/err")" -eq 1 ] && grep -q -- "$2" "$tmp/err"; then pass "$1"; else failt "$1" "$(head -c 300 "$tmp/err")"; fi
}
expect_exit "lightmap: --lightmap-uvs, a face without vt (1)" 1 "$RAD" relight "$U" --lightmap "$tmp/x.hdr" --lightmap-uvs "$tmp/missing.obj"
one_line_has "lightmap: a face without vt is named" "triangle 37 .* without vt"
expect_exit "lightmap: --lightmap-uvs, a vt outside [0,1] (1)" 1 "$RAD" relight "$U" --lightmap "$tmp/x.hdr" --lightmap-uvs "$tmp/outside.obj"
one_line_has "lightmap: the vt outside [0,1] is named" "vt 1 (1.5 .*outside \\[0,1\\]"
expect_exit "lightmap: --lightmap-uvs, a vt index out of range (1)" 1 "$RAD" relight "$U" --lightmap "$tmp/x.hdr" --lightmap-uvs "$tmp/range.obj"
one_line_has "lightmap: the vt index out of range is named with its line" "range.obj:[0-9]*: texture coordinate index 99 out of range"
expect_exit "lightmap: --lightmap-uvs, an OBJ without vt (1)" 1 "$RAD" relight "$U" --lightmap "$tmp/x.hdr" --lightmap-uvs "$obj"
one_line_has "lightmap: an OBJ without vt is named" "has no vt"
cp "$src/scenes/cornell_box/cornell_box.obj" "$tmp/other.obj"
expect_exit "lightmap: --lightmap-uvs, not the bake's OBJ (1)" 1 "$RAD" relight "$U" --lightmap "$tmp/x.hdr" --lightmap-uvs "$tmp/other.obj"
one_line_has "lightmap: another OBJ is refused" "not the OBJ it was made from"
if [ ! -e "$tmp/x.hdr" ]; then pass "lightmap: no atlas after a --lightmap-uvs error"; else failt "lightmap: --lightmap-uvs error" "x.hdr was written"; fi
expect_exit "lightmap: --lightmap-uvs with --lightmap-texel (2)" 2 "$RAD" relight "$U" --lightmap "$tmp/x.hdr" --lightmap-uvs "$tmp/uv.obj" --lightmap-texel 5

# The bake keeps the OBJ's vt (rad_scene_desc.uvs, the .radb's UVS section): relight --lightmap
# uses them without --lightmap-uvs, texel for texel the same atlas; --lightmap-atlas overrides.
"$RAD" info "$U" --json >"$tmp/info_u.json" 2>&1
check_py "lightmap: rad info reports the bake's lightmap UVs" "$tmp/info_u.json" "d['lightmap_uvs'] is True"
"$RAD" info "$B" --json >"$tmp/info_b.json" 2>&1
check_py "lightmap: a bake without vt has no lightmap UVs" "$tmp/info_b.json" "d['lightmap_uvs'] is False"
if "$RAD" info "$U" | grep -q "lightmap UVs: kept"; then pass "lightmap: rad info text names the UVs"; else failt "lightmap: rad info text" "no 'lightmap UVs: kept' line"; fi
expect_exit "lightmap: --lightmap on a bake with UVs (no --lightmap-uvs)" 0 "$RAD" relight "$U" --lightmap "$tmp/scene.hdr" --lightmap-size 256 --json
cp "$tmp/out" "$tmp/scene.json"
check_py "lightmap: the bake's UVs are the default layout, the same texels as --lightmap-uvs ($(json "$tmp/uv.json" "d['lightmap']['texels_covered']"))" "$tmp/scene.json" \
    "d['lightmap']['uv_source'] == 'bake' and d['lightmap']['uvs'] is None and d['lightmap']['charts'] == 0 and d['lightmap']['texels_covered'] == $(json "$tmp/uv.json" "d['lightmap']['texels_covered']")"
check_py "lightmap: --lightmap-uvs reports its source" "$tmp/uv.json" "d['lightmap']['uv_source'] == 'obj'"
if cmp -s "$tmp/scene.hdr" "$tmp/uv.hdr"; then pass "lightmap: the bake's UVs and --lightmap-uvs write the same atlas file"
else failt "lightmap: bake UVs vs --lightmap-uvs" "the .hdr files differ"; fi
expect_exit "lightmap: --lightmap-atlas on a bake with UVs" 0 "$RAD" relight "$U" --lightmap "$tmp/forced.hdr" --lightmap-size 256 --lightmap-atlas --json
cp "$tmp/out" "$tmp/forced.json"
check_py "lightmap: --lightmap-atlas makes the automatic atlas" "$tmp/forced.json" "d['lightmap']['uv_source'] == 'atlas' and d['lightmap']['charts'] >= 15"
expect_exit "lightmap: --lightmap-texel on a bake with UVs, no --lightmap-atlas (1)" 1 "$RAD" relight "$U" --lightmap "$tmp/x.hdr" --lightmap-texel 20
one_line_has "lightmap: the texel size against the bake's UVs is explained" "add --lightmap-atlas"
expect_exit "lightmap: --lightmap-texel with --lightmap-atlas on a bake with UVs" 0 "$RAD" relight "$U" --lightmap "$tmp/x.hdr" --lightmap-texel 20 --lightmap-atlas
expect_exit "lightmap: --lightmap-atlas with --lightmap-uvs (2)" 2 "$RAD" relight "$U" --lightmap "$tmp/x.hdr" --lightmap-atlas --lightmap-uvs "$tmp/uv.obj"
# partial vt are not lightmap UVs: the bake says so in one line and keeps none
if "$RAD" bake "$tmp/missing.obj" --patches 100 -o "$tmp/missing.radb" --json >"$tmp/mbake.json" 2>"$tmp/err"; then
    check_py "lightmap: a bake of an OBJ with a face without vt keeps no UVs and notes why" "$tmp/mbake.json" \
        "d['lightmap_uvs'] is False and 'triangle 37' in d['lightmap_uvs_note']"
    "$RAD" bake "$tmp/missing.obj" --patches 100 -o "$tmp/missing.radb" >"$tmp/mbake.txt" 2>&1
    if [ "$(grep -c '^note: .*not used as lightmap UVs' "$tmp/mbake.txt")" -eq 1 ]; then pass "lightmap: the bake's one-line note on partial vt"
    else failt "lightmap: partial vt note" "$(head -c 400 "$tmp/mbake.txt")"; fi
    expect_exit "lightmap: --lightmap on that bake (automatic atlas)" 0 "$RAD" relight "$tmp/missing.radb" --lightmap "$tmp/m.hdr" --lightmap-size 128 --json
    cp "$tmp/out" "$tmp/m.json"
    check_py "lightmap: a bake without UVs gets the automatic atlas" "$tmp/m.json" "d['lightmap']['uv_source'] == 'atlas'"
else
    failt "lightmap: bake of the OBJ with a face without vt" "$(head -c 300 "$tmp/err")"
fi
