#!/usr/bin/env bash
# CLI contracts: exit codes, --help, --json fields, CSV columns, error messages.
set -u
RAD=${RAD_CLI:-build/rad}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
pass() { echo "PASS $1"; }
failt() { echo "FAIL $1: $2"; }
check() { # name, condition-command...
    local name=$1; shift
    if "$@"; then pass "$name"; else failt "$name" "command failed: $*"; fi
}
expect_exit() { # name, code, command...
    local name=$1 code=$2; shift 2
    "$@" >"$tmp/out" 2>"$tmp/err"; local rc=$?
    if [ $rc -eq "$code" ]; then pass "$name"; else failt "$name" "exit $rc, expected $code; stderr: $(head -c 300 "$tmp/err")"; fi
}
one_line_error() { # name: stderr of the last expect_exit is exactly one line
    local n; n=$(wc -l <"$tmp/err")
    if [ "$n" -eq 1 ]; then pass "$1"; else failt "$1" "stderr has $n lines: $(head -c 300 "$tmp/err")"; fi
}

for c in bake relight viewfactor info demo; do
    expect_exit "cli: rad $c --help exits 0" 0 "$RAD" "$c" --help
done
expect_exit "cli: no command is a usage error (2)" 2 "$RAD"
expect_exit "cli: unknown command is a usage error (2)" 2 "$RAD" frobnicate
expect_exit "cli: unknown flag is a usage error (2)" 2 "$RAD" bake cornell -o "$tmp/x.radb" --frob
expect_exit "cli: bad --patches value is a usage error (2)" 2 "$RAD" bake cornell -o "$tmp/x.radb" --patches -5
expect_exit "cli: bad --bounces value is a usage error (2)" 2 "$RAD" bake cornell -o "$tmp/x.radb" --bounces 0
expect_exit "cli: missing scene file is an error (1)" 1 "$RAD" bake "$tmp/nope.obj" -o "$tmp/x.radb"
one_line_error "cli: missing scene file gives a one-line message"
expect_exit "cli: missing bake file is an error (1)" 1 "$RAD" relight "$tmp/nope.radb"
one_line_error "cli: missing bake file gives a one-line message"
expect_exit "cli: unwritable output is an error (1)" 1 "$RAD" bake cornell --patches 100 -o /nonexistent-dir/x.radb --quiet
check "cli: failed bake leaves no file" test ! -e /nonexistent-dir/x.radb
printf 'v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n' >"$tmp/nan.obj"
expect_exit "cli: NaN coordinates are an error (1)" 1 "$RAD" bake "$tmp/nan.obj" -o "$tmp/nan.radb"
one_line_error "cli: NaN coordinates give a one-line message"
check "cli: no output after a failed bake" test ! -e "$tmp/nan.radb"
printf 'garbage\n' >"$tmp/bad.radb"
expect_exit "cli: a non-radb file is an error (1)" 1 "$RAD" info "$tmp/bad.radb"

# A real bake, relight and info with --json.
expect_exit "cli: bake cornell --json" 0 "$RAD" bake cornell --patches 300 -o "$tmp/c.radb" --json --quiet
cp "$tmp/out" "$tmp/bake.json"
for f in '"patches":' '"bytes_s":' '"timings":' '"form_factors":' '"bounces":"inf"'; do
    check "cli: bake --json has $f" grep -q "$f" "$tmp/bake.json"
done
check "cli: bake --json is one valid JSON object" python3 -c "import json,sys; json.load(open('$tmp/bake.json'))"
check "cli: bake --json reports row balancing (closure of the open-front box ~0.84, rows raised to it)" python3 -c "
import json; d=json.load(open('$tmp/bake.json'))
assert d['balance'] is True and 0.75 < d['closure'] < 0.92, d
assert d['row_sum_traced'] <= d['row_sum'] + 1e-6 and abs(d['row_sum'] - d['closure']) < 0.02, d"
expect_exit "cli: bake --no-balance" 0 "$RAD" bake cornell --patches 300 -o "$tmp/nb.radb" --json --quiet --no-balance
check "cli: --no-balance keeps the traced rows (balance false, closure 0)" python3 -c "
import json; d=json.load(open('$tmp/out')); b=json.load(open('$tmp/bake.json'))
assert d['balance'] is False and d['closure'] == 0 and d['rows_raised'] == 0, d
assert abs(d['row_sum'] - b['row_sum_traced']) < 1e-3, (d['row_sum'], b['row_sum_traced'])"
if "$RAD" --version | grep -q ' images'; then
    images=(--image "$tmp/i.png" --image "$tmp/i.hdr")
else
    images=()
    echo "SKIP cli: image output: this build has no stb_image_write (HAVE_STB=0)"
    expect_exit "cli: --image without image support is an error (1)" 1 "$RAD" relight "$tmp/c.radb" --image "$tmp/x.png"
    one_line_error "cli: --image without image support gives a one-line message"
fi
expect_exit "cli: relight with a point light, CSV and images" 0 "$RAD" relight "$tmp/c.radb" \
    --light point:278,400,279:50000,50000,50000 --patch-csv "$tmp/p.csv" "${images[@]}" \
    --width 64 --height 64 --spp 1 --json
cp "$tmp/out" "$tmp/relight.json"
check "cli: relight --json is valid JSON with timings and patches" python3 -c "
import json; d=json.load(open('$tmp/relight.json')); assert d['patches']>0 and 'multiply' in d['timings'] and d['bytes_s']>0"
check "cli: patch CSV header is the contract" bash -c "head -1 '$tmp/p.csv' | grep -qx 'patch,x,y,z,nx,ny,nz,area,direct_r,direct_g,direct_b,indirect_r,indirect_g,indirect_b'"
check "cli: patch CSV has one row per patch" python3 -c "
import json,csv; n=json.load(open('$tmp/relight.json'))['patches']; rows=list(csv.reader(open('$tmp/p.csv')))[1:]
assert len(rows)==n, (len(rows), n); assert all(len(r)==14 for r in rows)
assert sum(float(r[8]) for r in rows) > 0 and sum(float(r[11]) for r in rows) > 0"
if [ ${#images[@]} -gt 0 ]; then
    check "cli: PNG written" bash -c "head -c 8 '$tmp/i.png' | od -An -tx1 | grep -q '89 50 4e 47'"
    check "cli: HDR written" bash -c "head -c 10 '$tmp/i.hdr' | grep -q '#?RADIANCE'"
fi
expect_exit "cli: bad light spec is a usage error (2)" 2 "$RAD" relight "$tmp/c.radb" --light point:1,2:3
expect_exit "cli: negative light intensity is an error (1)" 1 "$RAD" relight "$tmp/c.radb" --light point:1,2,3:-1,1,1
# new light types and runtime emitters (issue 13)
for L in "sun:0.1,-0.3,1:2,2,2" "rect:278,540,280:0,-1,0:100,80:5,5,5" "rect:278,540,280:0,-1,0:1,0,0:100,80:5,5,5" \
         "disk:278,540,280:0,-1,0:60:5,5,5" "point:278,400,280:2e4,2e4,2e4:range=300"; do
    expect_exit "cli: --light ${L%%:*} (${L}) relights (0)" 0 "$RAD" relight "$tmp/c.radb" --no-emitters --light "$L" --json
done
# --shadows map: CPU shadow maps for the patches' direct light; near the rays' light (docs/dynamic.md)
"$RAD" relight "$tmp/c.radb" --no-emitters --light point:278,400,280:2e5,2e5,2e5 --json > "$tmp/sr.json" 2>/dev/null
expect_exit "cli: relight --shadows map:128:2 (0)" 0 "$RAD" relight "$tmp/c.radb" --no-emitters \
    --light point:278,400,280:2e5,2e5,2e5 --shadows map:128:2 --json
cp "$tmp/out" "$tmp/sm.json"
check "cli: --shadows map's direct light is within 5 % of the rays' (mean)" python3 -c "
import json; a=json.load(open('$tmp/sr.json'))['direct_mean']; b=json.load(open('$tmp/sm.json'))['direct_mean']
assert all(abs(x-y) <= 0.05*x for x, y in zip(a, b)) and a[0] > 0, (a, b)"
expect_exit "cli: --shadows map:5000 is a usage error (2)" 2 "$RAD" relight "$tmp/c.radb" --shadows map:5000
expect_exit "cli: --shadows bogus is a usage error (2)" 2 "$RAD" relight "$tmp/c.radb" --shadows bogus
expect_exit "cli: a sun with a range is a usage error (2)" 2 "$RAD" relight "$tmp/c.radb" --light "sun:0,-1,0:1,1,1:range=5"
expect_exit "cli: a disk of radius 0 is an error (1)" 1 "$RAD" relight "$tmp/c.radb" --light "disk:0,0,0:0,1,0:0:1,1,1"
expect_exit "cli: relight with the lamp's own radiance through --emitter" 0 "$RAD" relight "$tmp/c.radb" --json \
    --emitter light:20.7467,10.8234,2.7646
cp "$tmp/out" "$tmp/em.json"
expect_exit "cli: relight without --emitter" 0 "$RAD" relight "$tmp/c.radb" --json
check "cli: --emitter NAME with the scene's radiance gives the traced direct and indirect light (1e-5)" python3 -c "
import json; a=json.load(open('$tmp/em.json')); b=json.load(open('$tmp/out'))
assert a['emitter_bases']['count']==1 and a['emitter_bases']['bytes']==4*a['patches']
for k in ('direct_mean','indirect_mean'):
    assert all(abs(x-y)<=1e-5*abs(y) for x,y in zip(a[k],b[k])), (k,a[k],b[k])"
cp "$tmp/out" "$tmp/plain.json"
expect_exit "cli: relight --first-bounce 64 (rad_bounce)" 0 "$RAD" relight "$tmp/c.radb" --json --first-bounce 64:3
check "cli: --first-bounce reports its set and keeps the direct light, moves the indirect a little" python3 -c "
import json; a=json.load(open('$tmp/out')); b=json.load(open('$tmp/plain.json')); f=a['first_bounce']
assert f['rays']==64 and f['nonzeros']>0 and f['bytes']>=8*f['nonzeros'] and f['create_s']>=0
assert a['direct_mean']==b['direct_mean']
d=[abs(x-y)/y for x,y in zip(a['indirect_mean'],b['indirect_mean'])]
assert 0<max(d)<0.2, d"
expect_exit "cli: --first-bounce x is a usage error (2)" 2 "$RAD" relight "$tmp/c.radb" --first-bounce x
expect_exit "cli: --first-bounce with --emitter is a usage error (2)" 2 "$RAD" relight "$tmp/c.radb" --first-bounce 64 \
    --emitter light:1,1,1
expect_exit "cli: --emitter switches the lamp off and a block on" 0 "$RAD" relight "$tmp/c.radb" --json \
    --emitter light:0,0,0 --emitter shortBlock:2,2,2
check "cli: the block lights the room instead (grey direct light, two bases)" python3 -c "
import json; a=json.load(open('$tmp/out')); d=a['direct_mean']
assert a['emitter_bases']['count']==2 and d[0]>0 and abs(d[0]-d[1])<1e-6*d[0] and abs(d[1]-d[2])<1e-6*d[0]"
expect_exit "cli: --emitter of an unknown material is an error (1)" 1 "$RAD" relight "$tmp/c.radb" --emitter nope:1,1,1
check "cli: the error lists the bake's materials" grep -q "no material 'nope'.*'light'" "$tmp/err"
one_line_error "cli: unknown --emitter gives a one-line message"
expect_exit "cli: a negative --emitter radiance is an error (1)" 1 "$RAD" relight "$tmp/c.radb" --emitter light:-1,1,1
expect_exit "cli: --emitter with --no-emitters is a usage error (2)" 2 "$RAD" relight "$tmp/c.radb" --emitter light:1,1,1 --no-emitters
expect_exit "cli: a malformed --emitter is a usage error (2)" 2 "$RAD" relight "$tmp/c.radb" --emitter light
# runtime albedo (issue 13): the contract; the match with re-bakes is tests/test_albedo.c
expect_exit "cli: --albedo repaints the left wall" 0 "$RAD" relight "$tmp/c.radb" --json --albedo leftWall:0.2,0.5,0.7
cp "$tmp/out" "$tmp/alb.json"
expect_exit "cli: relight without --albedo" 0 "$RAD" relight "$tmp/c.radb" --json
check "cli: --albedo reports the update and changes the indirect light (blue up, red down)" python3 -c "
import json; a=json.load(open('$tmp/alb.json')); b=json.load(open('$tmp/out')); u=a['albedo_update']
assert 0 < u['patches'] < a['patches'] and u['bytes'] > 0 and u['apply_s'] >= 0
assert a['indirect_mean'][2] > b['indirect_mean'][2] and a['indirect_mean'][0] < b['indirect_mean'][0]
assert a['direct_mean'] == b['direct_mean']"
"$RAD" info "$tmp/c.radb" --json > "$tmp/info.json"
check "cli: info --json lists the materials by name (albedo, emission)" python3 -c "
import json; m={x['name']:x for x in json.load(open('$tmp/info.json'))['materials']}
assert 'floor' in m and 'light' in m and m['light']['emission'][0] > 0 and 0 < m['floor']['albedo'][0] < 1"
floor_albedo=$(python3 -c "
import json; m={x['name']:x for x in json.load(open('$tmp/info.json'))['materials']}; print(','.join('%.9g' % v for v in m['floor']['albedo']))")
expect_exit "cli: --albedo with the material's own albedo" 0 "$RAD" relight "$tmp/c.radb" --json --albedo "floor:$floor_albedo"
check "cli: the same albedo changes nothing (no patch to correct)" python3 -c "
import json; a=json.load(open('$tmp/out')); assert a['albedo_update']['patches'] == 0, a['albedo_update']"
expect_exit "cli: --albedo of an unknown material is an error (1)" 1 "$RAD" relight "$tmp/c.radb" --albedo nope:0.5,0.5,0.5
expect_exit "cli: --albedo of 1 is an error (1)" 1 "$RAD" relight "$tmp/c.radb" --albedo floor:1,0.5,0.5
expect_exit "cli: a malformed --albedo is a usage error (2)" 2 "$RAD" relight "$tmp/c.radb" --albedo floor:0.5
# probes (issue 12's contract): --probe X,Y,Z adds "probes" to --json
expect_exit "cli: relight with two probes" 0 "$RAD" relight "$tmp/c.radb" --json --probe 278,274,280 --probe 400,400,400
check "cli: probes have position, indirect and direct with the six axis keys, finite and >= 0" python3 -c "
import json,math; j=json.load(open('$tmp/out')); p=j['probes']
assert len(p) == 2 and p[0]['position'] == [278, 274, 280]
for q in p:
    for part in ('indirect', 'direct'):
        assert sorted(q[part]) == sorted(['+x','-x','+y','-y','+z','-z']), q[part].keys()
        for v in q[part].values(): assert len(v) == 3 and all(math.isfinite(x) and x >= 0 for x in v)
c=p[0]
assert c['direct']['+y'][0] > 0 and c['direct']['-y'] == [0, 0, 0]   # the lamp is above the centre
assert all(c['indirect'][k][0] > 0 for k in c['indirect'])             # light comes back from every side
assert c['indirect']['+x'][0] > c['indirect']['-x'][0] and c['indirect']['-x'][1] > c['indirect']['+x'][1]  # red +x, green -x"
expect_exit "cli: a probe outside the scene is an error (1)" 1 "$RAD" relight "$tmp/c.radb" --probe 0,0,-5000
expect_exit "cli: a malformed --probe is a usage error (2)" 2 "$RAD" relight "$tmp/c.radb" --probe 1,2
expect_exit "cli: --probe with --emitter is a usage error (2)" 2 "$RAD" relight "$tmp/c.radb" --probe 278,274,280 --emitter light:1,1,1
# no Vulkan driver (an ICD list that does not exist): the vk backend must refuse, not fall back
expect_exit "cli: unavailable backend is an error (1)" 1 env VK_ICD_FILENAMES=/nonexistent.json VK_DRIVER_FILES=/nonexistent.json "$RAD" relight "$tmp/c.radb" --backend vk
one_line_error "cli: unavailable backend gives a one-line message"
expect_exit "cli: info --json" 0 "$RAD" info "$tmp/c.radb" --json
check "cli: info --json valid" python3 -c "import json; d=json.load(open('$tmp/out')); assert d['patches']>0"
check "cli: info --json file and library versions" python3 -c "import json; d=json.load(open('$tmp/out')); assert d['file_version']==1 and d['library_version'].count('.')==2"
expect_exit "cli: info prints the .radb format version" 0 "$RAD" info "$tmp/c.radb"
check "cli: info text names the format version" grep -q 'radb format version 1' "$tmp/out"

# The compressed format: bake, info, relight, export; CSV rows stay in patch order.
expect_exit "cli: bake --format bc1" 0 "$RAD" bake cornell --patches 300 --format bc1 -o "$tmp/b.radb" --json --quiet
# 300 patches: the default 1 % relit-error target keeps up to 16 % of the entries exact (20 bytes each)
check "cli: bc1 bake --json reports bytes per element < 4 and the setting chosen for its 1 % target" python3 -c "
import json; d=json.load(open('$tmp/out')); assert d['format']=='bc1' and 0 < d['bytes_per_element'] < 4.0, d
assert d['compress_target'] == 0.01 and 1 <= d['compress_candidates'] <= 8 and d['compress_probe_error'] > 0, d
assert d['compress_probe_error'] <= 0.01 or d['compress_candidates'] == 8, d
assert d['shift'] in (6, 8, 11), d
assert any(abs(d['outlier_fraction'] - x) < 0.001 for x in (0.005, 0.01, 0.02, 0.04, 0.08, 0.16)), d"
expect_exit "cli: bc1 bake --compress-target 0.05" 0 "$RAD" bake cornell --patches 300 --format bc1 --compress-target 0.05 -o "$tmp/bt.radb" --json --quiet
check "cli: a looser --compress-target keeps fewer entries exact and meets it" python3 -c "
import json; d=json.load(open('$tmp/out')); assert d['compress_target'] == 0.05 and d['compress_probe_error'] <= 0.05, d"
expect_exit "cli: bc1 bake --compress-target off" 0 "$RAD" bake cornell --patches 300 --format bc1 --compress-target off -o "$tmp/bo.radb" --json --quiet
check "cli: --compress-target off keeps the paper's setting (shift 8, 0.5 % exact), not measured" python3 -c "
import json; d=json.load(open('$tmp/out')); assert d['compress_target'] == 0 and d['compress_candidates'] == 0, d
assert d['shift'] == 8 and abs(d['outlier_fraction'] - 0.005) < 0.0005, d"
expect_exit "cli: --compress-target 1.5 is refused" 2 "$RAD" bake cornell --patches 300 --format bc1 --compress-target 1.5 -o "$tmp/bx.radb" --quiet
expect_exit "cli: info on a bc1 bake" 0 "$RAD" info "$tmp/b.radb"
check "cli: info shows bytes/element against float F and S" grep -q "bytes/element (float F: 4, float RGB S: 12)" "$tmp/out"
expect_exit "cli: relight a bc1 bake" 0 "$RAD" relight "$tmp/b.radb" --patch-csv "$tmp/pb.csv" --json
check "cli: relight uses the bc1 matrix" grep -q '"matrix":"bc1"' "$tmp/out"
expect_exit "cli: relight the float bake with emitters" 0 "$RAD" relight "$tmp/c.radb" --patch-csv "$tmp/pf.csv"
check "cli: bc1 CSV rows are in the original patch order, values within 5% of float" python3 -c "
import csv, math
a=list(csv.reader(open('$tmp/pf.csv')))[1:]; b=list(csv.reader(open('$tmp/pb.csv')))[1:]
assert len(a)==len(b)
for x,y in zip(a,b): assert x[:8]==y[:8], (x[:8], y[:8])
num=sum((float(x[k])-float(y[k]))**2 for x,y in zip(a,b) for k in (11,12,13)); den=sum(float(x[k])**2 for x in a for k in (11,12,13))
assert math.sqrt(num/den) < 0.05, math.sqrt(num/den)"
expect_exit "cli: export --dds" 0 "$RAD" export "$tmp/b.radb" --dds "$tmp/b.dds"
check "cli: DDS has the DXT1 header" python3 -c "
d=open('$tmp/b.dds','rb').read(); import struct
assert d[:4]==b'DDS ' and d[84:88]==b'DXT1'; h,w=struct.unpack('<II', d[12:20]); assert h==w and h%4==0 and len(d)==128+(h//4)*(w//4)*8"
expect_exit "cli: export --png without the float S is an error (1)" 1 "$RAD" export "$tmp/b.radb" --png "$tmp/b.png"
if "$RAD" --version | grep -q ' images'; then
    expect_exit "cli: export --png --decoded" 0 "$RAD" export "$tmp/b.radb" --png "$tmp/b.png" --decoded
fi
expect_exit "cli: export of a float bake is an error (1)" 1 "$RAD" export "$tmp/c.radb" --dds "$tmp/c.dds"
expect_exit "cli: bad --format is a usage error (2)" 2 "$RAD" bake cornell -o "$tmp/x.radb" --format jpeg

# rad demo --json: the float S, the compressed S (BC1) and the OpenBLAS peer side by side.
# Measured at 821 patches: BC1 1/19.3 of float S's bytes, 1.19 % from float S (and from the
# exact solve), its image 0.07 % from the float S image; cblas_sgemv 7e-8 from float S.
# The demo writes PNG images: it needs stb_image_write.
if [ ${#images[@]} -eq 0 ]; then
    echo "SKIP cli: demo: this build has no stb_image_write (HAVE_STB=0)"
else
expect_exit "cli: demo --json (821 patches, 1 spp)" 0 "$RAD" demo --out "$tmp/demo" --patches 800 --spp 1 --json --quiet
cp "$tmp/out" "$tmp/demo.json"
check "cli: demo --json keeps its fields (float S 1e-6 from exact, naive 8 bounces ~2.7 %)" python3 -c "
import json; d=json.load(open('$tmp/demo.json'))
assert d['command'] == 'demo' and d['patches'] > 700 and d['bytes_s'] == 12 * d['patches'] ** 2, d
assert d['error_vs_exact']['float_s'] < 1e-6 and 0.01 < d['error_vs_exact']['naive8'] < 0.05, d['error_vs_exact']
assert d['timings']['multiply'] > 0 and len(d['images']) == 2, d"
# 821 patches: to meet the default 1 % relit-error target the bake keeps 16 % of the entries
# exact (20 bytes each), so BC1 is 1/3.2 of float S here (1/9 at the demo's 1526 patches)
check "cli: demo --json bc1: < 1/3 of float S's bytes, < 2 % from float S and exact, image < 1 %" python3 -c "
import json, os; d=json.load(open('$tmp/demo.json')); b=d['bc1']; f=d['float_s']
assert 0 < b['bytes'] < f['bytes'] / 3 and f['bytes'] == d['bytes_s'], (b['bytes'], f['bytes'])
assert abs(b['bytes_per_element'] - b['bytes'] / d['patches'] ** 2) < 1e-4 and b['outliers'] > 0, b
assert 1e-4 < b['rel_error_vs_float_s'] < 0.02 and 1e-4 < b['rel_error_vs_exact'] < 0.02, b
assert b['relight_ms'] > 0 and b['relight_min_ms'] <= b['relight_ms'] <= b['relight_max_ms'], b
assert f['relight_min_ms'] > 0 and f['relight_min_ms'] <= f['relight_ms'] <= f['relight_max_ms'], f
assert abs(b['speedup_vs_float_s'] - f['relight_ms'] / b['relight_ms']) < 1e-3 * b['speedup_vs_float_s'], b
assert 0 < b['image_rel_error_vs_float_s'] < 0.01 and b['compress_s'] > 0, b
assert b['image'].endswith('/cornell_bc1.png') and open(b['image'], 'rb').read(8) == b'\\x89PNG\\r\\n\\x1a\\n', b"
if "$RAD" --version | grep -q ' blas'; then
    check "cli: demo --json float_blas (cblas_sgemv on float S) agrees with float S to 1e-5" python3 -c "
import json; d=json.load(open('$tmp/demo.json')); f=d['float_blas']
assert f['available'] is True and (f['device'].startswith('OpenBLAS') or f['device'].startswith('CBLAS')), f
assert f['rel_error_vs_float_s'] < 1e-5 and f['rel_error_vs_exact'] < 1e-5 and f['bytes'] == d['bytes_s'], f
assert f['relight_min_ms'] > 0 and f['relight_min_ms'] <= f['relight_ms'] <= f['relight_max_ms'], f
assert abs(f['bc1_speedup'] - f['relight_ms'] / d['bc1']['relight_ms']) < 1e-3 * f['bc1_speedup'], f"
else
    check "cli: demo --json float_blas says why it is absent (no BLAS in this build)" python3 -c "
import json; d=json.load(open('$tmp/demo.json')); f=d['float_blas']
assert f['available'] is False and 'BLAS' in f['reason'], f"
fi
expect_exit "cli: demo text table (312 patches)" 0 "$RAD" demo --out "$tmp/demo2" --patches 300 --spp 1 --quiet
for row in 'relight: indirect = S \* direct' 'compress S to BC1' 'relight through BC1 S' 'relight, OpenBLAS on float S' \
    'render, BC1 S .*cornell_bc1.png' 'relative RMS error of BC1 S' 'memory: BC1 S'; do
    check "cli: demo table has the row '$row'" grep -q "$row" "$tmp/out"
done
fi

# viewfactor on an OBJ of two parallel unit squares one unit apart: F = 0.19982.
cat >"$tmp/sq.obj" <<'OBJ'
o bottom
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
f 1 2 3 4
o top
v 0 0 1
v 0 1 1
v 1 1 1
v 1 0 1
f 5 6 7 8
OBJ
expect_exit "cli: viewfactor --json" 0 "$RAD" viewfactor "$tmp/sq.obj" --from bottom --to top --json
check "cli: viewfactor F(bottom->top) = 0.19982 within 1%" python3 -c "
import json; d=json.load(open('$tmp/out')); assert d['from']=='bottom' and d['to']=='top'; assert abs(d['F']-0.199825)/0.199825 < 0.01, d"
expect_exit "cli: viewfactor unknown group is an error (1)" 1 "$RAD" viewfactor "$tmp/sq.obj" --from bottom --to nothing
expect_exit "cli: viewfactor on the Cornell box (floor -> light)" 0 "$RAD" viewfactor cornell --from floor --to light --json
# F(floor -> light) ~ A_light/(pi h^2) ~ 0.0144 at the centre, less on average, minus the blocks' shadow.
check "cli: Cornell floor->light F is plausible, reciprocity holds" python3 -c "
import json; d=json.load(open('$tmp/out')); assert 0.003 < d['F'] < 0.0144, d; assert abs(d['reciprocity_error']) < 5e-3, d"

# A truncated bake is refused with a one-line message.
head -c 1000 "$tmp/c.radb" >"$tmp/t.radb"
expect_exit "cli: truncated .radb is an error (1)" 1 "$RAD" relight "$tmp/t.radb"
one_line_error "cli: truncated .radb gives a one-line message"
exit 0
