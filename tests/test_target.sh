#!/usr/bin/env bash
# rad bake --target-error E and --no-cull: the flag works, reports what it chose, refuses bad
# values with exit 2 and a one-line message; culling counts appear in --json. Also a real-scene
# smoke test (Sibenik at 1000 patches, culling on) when $RAD_SCENES has it, else SKIP.
set -u
RAD=${RAD_CLI:-build/rad}
# run from the repository root (as make test does): scenes default to ../shared/scenes
SCENES=${RAD_SCENES:-../shared/scenes}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
pass() { echo "PASS $1"; }
failt() { echo "FAIL $1: $2"; }
expect_exit() { # name, code, command...
    local name=$1 code=$2; shift 2
    "$@" >"$tmp/out" 2>"$tmp/err"; local rc=$?
    if [ $rc -eq "$code" ]; then pass "$name"; else failt "$name" "exit $rc, expected $code; stderr: $(head -c 300 "$tmp/err")"; fi
}
one_line_error() {
    local n; n=$(wc -l <"$tmp/err")
    if [ "$n" -eq 1 ]; then pass "$1"; else failt "$1" "stderr has $n lines: $(head -c 300 "$tmp/err")"; fi
}
json_has() { # name, file, python expression on d
    if python3 -c "import json,sys; d=json.load(open('$2')); sys.exit(0 if ($3) else 1)" 2>"$tmp/pyerr"; then
        pass "$1"; else failt "$1" "$3 is false: $(head -c 300 "$2") $(cat "$tmp/pyerr")"; fi
}

for bad in 0 -0.1 nan NaN inf 1.5 abc ""; do
    expect_exit "target: --target-error '$bad' is a usage error (2)" 2 "$RAD" bake cornell -o "$tmp/x.radb" --target-error "$bad"
    one_line_error "target: --target-error '$bad' gives a one-line message"
done
expect_exit "target: --target-error without a value is a usage error (2)" 2 "$RAD" bake cornell -o "$tmp/x.radb" --target-error
expect_exit "target: --target-error with --patches is a usage error (2)" 2 "$RAD" bake cornell -o "$tmp/x.radb" --target-error 0.05 --patches 500
one_line_error "target: --target-error with --patches gives a one-line message"
[ ! -e "$tmp/x.radb" ] && pass "target: refused bakes write no file" || failt "target: refused bakes write no file" "found x.radb"

expect_exit "target: --target-error 0.1 bakes (exit 0)" 0 "$RAD" bake cornell -o "$tmp/t.radb" --target-error 0.1 --quiet --json --max-memory 2000
cp "$tmp/out" "$tmp/t.json"
json_has "target: JSON reports target, estimate, voxel and probes" "$tmp/t.json" \
    "d['target_error']['target'] == 0.1 and 0 < d['target_error']['estimated_error'] <= 0.1 + 1e-9 and abs(d['target_error']['voxel_size'] - d['voxel_size']) < 1e-3 * d['voxel_size'] and len(d['target_error']['probe_patches']) == 3"
expect_exit "target: --target-error 0.03 bakes (exit 0)" 0 "$RAD" bake cornell -o "$tmp/t2.radb" --target-error 0.03 --quiet --json --max-memory 2000
cp "$tmp/out" "$tmp/t2.json"
python3 -c "import json; a=json.load(open('$tmp/t.json')); b=json.load(open('$tmp/t2.json')); exit(0 if b['patches'] > a['patches'] else 1)" \
    && pass "target: a tighter target gives more patches" || failt "target: a tighter target gives more patches" "$(cat "$tmp/t.json" "$tmp/t2.json" | head -c 400)"
expect_exit "target: text summary names the chosen voxel and estimate" 0 "$RAD" bake cornell -o "$tmp/t3.radb" --target-error 0.1 --quiet --max-memory 2000
grep -q "target error 0.1: voxel" "$tmp/out" && grep -q "estimated error" "$tmp/out" && pass "target: summary line" || failt "target: summary line" "$(cat "$tmp/out")"
# a memory limit too small for the target: the voxel grows and the summary says so
expect_exit "target: tight --max-memory clamps the choice" 0 "$RAD" bake cornell -o "$tmp/t4.radb" --target-error 0.001 --max-memory 20 --quiet --json
cp "$tmp/out" "$tmp/t4.json"
json_has "target: JSON says memory_clamped" "$tmp/t4.json" "d['target_error']['memory_clamped'] is True and d['patches'] < 1000"

# culling: on by default, counted; --no-cull keeps everything
expect_exit "cull: default bake (exit 0)" 0 "$RAD" bake cornell -o "$tmp/c.radb" --patches 600 --quiet --json
cp "$tmp/out" "$tmp/c.json"
expect_exit "cull: --no-cull bake (exit 0)" 0 "$RAD" bake cornell -o "$tmp/n.radb" --patches 600 --quiet --json --no-cull
cp "$tmp/out" "$tmp/n.json"
# the Cornell floor under the two blocks: 27633.0 + 27626.5 mm^2 (scenes/cornell_box README)
json_has "cull: Cornell hides the block footprints (55260 mm^2 within 3 %)" "$tmp/c.json" \
    "d['cull'] is True and abs(d['culled_area'] - 55259.5) < 0.03 * 55259.5 and d['culled_partial'] > 0"
json_has "cull: --no-cull culls nothing" "$tmp/n.json" "d['cull'] is False and d['culled_area'] == 0 and d['culled_patches'] == 0"
python3 -c "import json; a=json.load(open('$tmp/c.json')); b=json.load(open('$tmp/n.json')); exit(0 if a['patches'] + a['culled_patches'] == b['patches'] else 1)" \
    && pass "cull: patches + culled = patches without culling" || failt "cull: patches + culled = patches without culling" "$(cat "$tmp/c.json" "$tmp/n.json" | head -c 600)"
expect_exit "cull: text summary (exit 0)" 0 "$RAD" bake cornell -o "$tmp/c2.radb" --patches 300 --quiet
grep -q "culled hidden surface: " "$tmp/out" && pass "cull: summary line" || failt "cull: summary line" "$(cat "$tmp/out")"
grep -q -- "--target-error" <("$RAD" bake --help) && grep -q -- "--no-cull" <("$RAD" bake --help) \
    && pass "target: bake --help lists --target-error and --no-cull" || failt "target: bake --help lists --target-error and --no-cull" "missing"

SIB=$SCENES/sibenik/sibenik.obj
if [ -f "$SIB" ]; then
    expect_exit "scenes: Sibenik bakes at 300 patches with culling (exit 0)" 0 "$RAD" bake "$SIB" -o "$tmp/s.radb" --patches 300 --quiet --json --max-memory 2000
    cp "$tmp/out" "$tmp/s.json"
    json_has "scenes: Sibenik culls a little, not a lot (< 10 % of the area)" "$tmp/s.json" "d['culled_area_fraction'] < 0.1"
    expect_exit "scenes: Sibenik relights with the documented lights (exit 0)" 0 "$RAD" relight "$tmp/s.radb" \
        $(grep -v '^#' scenes/lights/sibenik.txt | tr '\n' ' ') --width 32 --height 32 --image "$tmp/s.hdr"
else
    echo "SKIP scenes: $SIB not found (set RAD_SCENES)"
fi
