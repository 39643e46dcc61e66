#!/usr/bin/env bash
# Bad-input catalogue of the CLI (docs/robustness.md). Every case asserts the exit
# status (1 = error, 2 = usage), exactly one line on stderr that names the problem, no crash
# or hang, and that no output file (-o, --image, --patch-csv, --dds) nor any *.tmp is left.
# Run from the repository root: RAD_CLI=build/rad bash tests/bad/test_bad_cli.sh
set -u
RAD=${RAD_CLI:-build/rad}
T=${RAD_BAD_TIMEOUT:-30}
here=$(cd "$(dirname "$0")" && pwd)
files=${RAD_BAD_FILES:-}
for d in "$files" "$here/files" "tests/bad/files"; do
    if [ -n "$d" ] && [ -f "$d/nan.obj" ]; then files=$d; break; fi
done
if [ ! -x "$RAD" ] || [ ! -f "$files/nan.obj" ]; then
    echo "SKIP bad-cli: needs $RAD and tests/bad/files (run from the repository root)"
    exit 0
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/w"
cases=0; failed=0

# run_case NAME CODE REGEX [OUTPUT...] -- COMMAND...
# OUTPUT paths must not exist afterwards, nor OUTPUT.tmp, nor any *.tmp in $tmp/w.
run_case() {
    local name=$1 code=$2 pat=$3; shift 3
    local outs=() o why="" rc n
    while [ $# -gt 0 ] && [ "$1" != "--" ]; do outs+=("$1"); shift; done
    shift
    for o in "${outs[@]}"; do rm -f "$o" "$o.tmp"; done
    timeout "$T" "$@" >"$tmp/out" 2>"$tmp/err"; rc=$?
    if [ $rc -eq 124 ]; then why="hang: killed after ${T}s"
    elif [ $rc -gt 128 ]; then why="crash: killed by signal $((rc - 128))"
    elif [ $rc -ne "$code" ]; then why="exit $rc, expected $code"
    fi
    n=$(wc -l <"$tmp/err")
    if [ -z "$why" ] && [ "$n" -ne 1 ]; then why="stderr has $n lines, expected 1"; fi
    if [ -z "$why" ] && ! grep -Eqi -- "$pat" "$tmp/err"; then why="stderr does not name the problem (/$pat/)"; fi
    for o in "${outs[@]}"; do
        [ -e "$o" ] && why="${why:+$why; }output $o left behind"
        [ -e "$o.tmp" ] && why="${why:+$why; }$o.tmp left behind"
    done
    for o in "$tmp"/w/*.tmp; do
        [ -e "$o" ] && why="${why:+$why; }$o left behind"
    done
    rm -f "$tmp"/w/*.tmp
    cases=$((cases + 1))
    echo "case $name -> exit $rc: $(head -c 200 "$tmp/err" | head -1)"
    if [ -z "$why" ]; then echo "PASS bad-cli: $name"
    else failed=$((failed + 1)); echo "FAIL bad-cli: $name: $why"; fi
}

O=$tmp/w/out.radb        # bake output
IMG=$tmp/w/out.png       # relight outputs
CSV=$tmp/w/out.csv

# ------------------------------------------------------------ scenes (exit 1)
obj() { # NAME REGEX FILE
    run_case "bake: $1" 1 "$2" "$O" -- "$RAD" bake "$3" -o "$O" --quiet
}
obj "OBJ with a NaN coordinate"          'non-finite coordinate'           "$files/nan.obj"
obj "OBJ with an Inf coordinate"         'non-finite coordinate'           "$files/inf.obj"
obj "OBJ with a huge (1e39) coordinate"  'non-finite coordinate'           "$files/huge.obj"
obj "OBJ face index 0"                   'index 0 is invalid'              "$files/index_zero.obj"
obj "OBJ face index beyond the count"    'vertex index 4 out of range'     "$files/index_beyond.obj"
obj "OBJ negative index beyond start"    'vertex index -4 out of range'    "$files/index_negative.obj"
obj "OBJ whose MTL file is missing"      "cannot open mtllib.*does_not_exist.mtl" "$files/missing_mtl.obj"
obj "MTL with a malformed Kd number"     "bad_kd.mtl:2: Kd: malformed number" "$files/bad_kd.obj"
obj "usemtl of an undefined material"    "usemtl 'nothere'.*not defined"   "$files/undefined_mtl.obj"
obj "MTL albedo Kd 1.5"                  "material 'white': albedo 1.5"    "$files/albedo_high.obj"
obj "MTL albedo Kd -0.1"                 "material 'white': albedo -0.1"   "$files/albedo_negative.obj"
obj "MTL negative emission Ke"           "material 'lamp': emission -1"    "$files/emission_negative.obj"
obj "empty OBJ file"                     'no faces|empty scene'            "$files/empty.obj"
obj "OBJ with only degenerate triangles" 'empty scene'                     "$files/degenerate.obj"
head -c 300 "$RAD" >"$tmp/garbage.obj"   # an ELF header: binary garbage
obj "binary garbage as OBJ"              'binary'                          "$tmp/garbage.obj"
obj "OBJ file that does not exist"       'nope.obj.*(cannot open|no such)' "$tmp/nope.obj"
obj "a directory as the OBJ"             'cannot (open|read)|directory|input/output' "$tmp"
run_case "viewfactor: OBJ with a NaN coordinate" 1 'non-finite coordinate' -- \
    "$RAD" viewfactor "$files/nan.obj" --from a --to b
# A failed bake must not touch an existing output file.
printf 'old contents\n' >"$tmp/w/keep.radb"
run_case "bake: failed bake keeps an existing -o file" 1 'non-finite coordinate' -- \
    "$RAD" bake "$files/nan.obj" -o "$tmp/w/keep.radb" --quiet
if [ "$(cat "$tmp/w/keep.radb")" = "old contents" ]; then echo "PASS bad-cli: the old -o file is unchanged"
else failed=$((failed + 1)); echo "FAIL bad-cli: the old -o file is unchanged: it was modified"; fi

# ------------------------------------------------------------ a valid bake to corrupt
if ! "$RAD" bake cornell --patches 60 -o "$tmp/c.radb" --quiet >/dev/null 2>"$tmp/err" ||
   ! "$RAD" bake cornell --patches 60 --format bc1 -o "$tmp/b.radb" --quiet >/dev/null 2>>"$tmp/err"; then
    echo "FAIL bad-cli: setup bake failed: $(head -c 300 "$tmp/err")"
    exit 1
fi
echo "PASS bad-cli: setup: small float and bc1 bakes"

# ------------------------------------------------------------ .radb inputs (exit 1)
rl() { # NAME REGEX FILE [extra args]
    local name=$1 pat=$2 f=$3; shift 3
    run_case "relight: $name" 1 "$pat" "$IMG" "$CSV" -- "$RAD" relight "$f" --patch-csv "$CSV" "$@"
}
rl "a .radb that does not exist"  'nope.radb: file input/output failed' "$tmp/nope.radb"
rl "a .radb that is a directory"  'input/output|directory'              "$tmp/w"
run_case "info: a .radb that is a directory" 1 'input/output|directory' -- "$RAD" info "$tmp/w"
: >"$tmp/empty.radb"
rl "an empty .radb"               'truncated'                           "$tmp/empty.radb"
head -c 1000 "$tmp/c.radb" >"$tmp/trunc.radb"
rl "a truncated .radb (1000 bytes)" 'truncated'                         "$tmp/trunc.radb"
size=$(wc -c <"$tmp/c.radb")
head -c $((size - 1)) "$tmp/c.radb" >"$tmp/trunc1.radb"
rl "a .radb 1 byte short"         'truncated'                           "$tmp/trunc1.radb"
cp "$tmp/c.radb" "$tmp/flip.radb"
printf '\xff' | dd of="$tmp/flip.radb" bs=1 seek=$((size / 2)) conv=notrunc status=none
rl "a .radb with a corrupted byte (CRC)" 'checksum'                     "$tmp/flip.radb"
cp "$tmp/c.radb" "$tmp/future.radb"
printf '\x02' | dd of="$tmp/future.radb" bs=1 seek=8 conv=notrunc status=none
rl "a .radb from a future version 2" 'version'                          "$tmp/future.radb"
run_case "info: a .radb from a future version" 1 'version' -- "$RAD" info "$tmp/future.radb"
cp "$tmp/c.radb" "$tmp/magic.radb"
printf 'X' | dd of="$tmp/magic.radb" bs=1 seek=0 conv=notrunc status=none
rl "a .radb with a bad magic"     'not a valid'                         "$tmp/magic.radb"
rl "an OBJ given as the .radb"    'not a valid'                         "$files/nan.obj"
cp "$tmp/garbage.obj" "$tmp/garbage.radb"
rl "binary garbage as the .radb"  'not a valid'                         "$tmp/garbage.radb"
# Corruptions behind valid CRCs (CRC-32 recomputed with python's zlib).
if command -v python3 >/dev/null 2>&1; then
    craft() { # IN OUT MODE
        python3 - "$1" "$2" "$3" <<'PY'
import struct, sys, zlib
src, dst, mode = sys.argv[1:4]
d = bytearray(open(src, 'rb').read())
count = struct.unpack_from('<I', d, 16)[0]
ents = [list(struct.unpack_from('<IIQQII', d, 64 + 32 * i)) for i in range(count)]
def fix():
    for i, e in enumerate(ents):
        struct.pack_into('<IIQQII', d, 64 + 32 * i, *e)
    struct.pack_into('<I', d, 36, zlib.crc32(bytes(d[64:64 + 32 * count])) & 0xffffffff)
    struct.pack_into('<I', d, 32, 0)
    struct.pack_into('<I', d, 32, zlib.crc32(bytes(d[:64])) & 0xffffffff)
scene = [e for e in ents if e[0] == 2][0]
if mode == 'zero-size':          # SCENE section of size 0 (its CRC is then 0)
    scene[3] = 0; scene[4] = 0
elif mode == 'offset-overflow':  # offset 0xFFFFFFFFFFFFFFF0
    scene[2] = 0xFFFFFFFFFFFFFFF0
elif mode == 'overlap':          # SCENE on top of INFO
    info = [e for e in ents if e[0] == 1][0]
    scene[2], scene[3], scene[4] = info[2], info[3], info[4]
elif mode == 'n31':              # INFO patch count 2^31
    info = [e for e in ents if e[0] == 1][0]
    struct.pack_into('<I', d, info[2], 0x80000000)
    info[4] = zlib.crc32(bytes(d[info[2]:info[2] + info[3]])) & 0xffffffff
elif mode == 'perm-dup':         # BC1 permutation with a duplicate entry
    perm = [e for e in ents if e[0] == 8][0]
    d[perm[2] + 4:perm[2] + 8] = d[perm[2]:perm[2] + 4]
    perm[4] = zlib.crc32(bytes(d[perm[2]:perm[2] + perm[3]])) & 0xffffffff
fix()
open(dst, 'wb').write(d)
PY
    }
    craft "$tmp/c.radb" "$tmp/off.radb" offset-overflow && rl "a section offset 0xFFFFFFFFFFFFFFF0 (CRCs fixed)" 'truncated' "$tmp/off.radb"
    craft "$tmp/c.radb" "$tmp/ovl.radb" overlap && rl "overlapping sections (CRCs fixed)" 'not a valid' "$tmp/ovl.radb"
    craft "$tmp/c.radb" "$tmp/n31.radb" n31 && rl "patch count 2^31 in INFO (CRCs fixed)" 'not a valid' "$tmp/n31.radb"
    craft "$tmp/b.radb" "$tmp/perm.radb" perm-dup && rl "a BC1 permutation with a duplicate (CRCs fixed)" 'not a valid' "$tmp/perm.radb"
    craft "$tmp/c.radb" "$tmp/zero.radb" zero-size && rl "a section of size 0 (CRCs fixed)" 'not a valid' "$tmp/zero.radb"
else
    echo "SKIP bad-cli: corruptions behind valid CRCs: no python3"
fi

# ------------------------------------------------------------ lights (exit 1 or 2)
rl "a spot light with zero direction" 'bad light' "$tmp/c.radb" --light spot:278,500,279:0,0,0:20:30:1,1,1
rl "a point light with negative intensity" 'bad light' "$tmp/c.radb" --light point:278,400,279:-1,1,1
run_case "relight: a point light with NaN intensity (usage)" 2 '--light' "$IMG" "$CSV" -- \
    "$RAD" relight "$tmp/c.radb" --patch-csv "$CSV" --light point:278,400,279:nan,1,1

# ------------------------------------------------------------ unwritable outputs (exit 1)
run_case "bake: -o in a directory that does not exist" 1 'nonexistent-dir/x.radb: cannot save' \
    /nonexistent-dir/x.radb -- "$RAD" bake cornell --patches 60 -o /nonexistent-dir/x.radb --quiet
mkdir -p "$tmp/w/adir"
run_case "bake: -o is an existing directory" 1 'adir: cannot save' "$tmp/w/adir.tmp" -- \
    "$RAD" bake cornell --patches 60 -o "$tmp/w/adir" --quiet
run_case "relight: --patch-csv in a directory that does not exist" 1 'nonexistent-dir/x.csv: cannot write' \
    /nonexistent-dir/x.csv -- "$RAD" relight "$tmp/c.radb" --patch-csv /nonexistent-dir/x.csv
if "$RAD" --version | grep -q ' images'; then
    run_case "relight: --image in a directory that does not exist" 1 'nonexistent-dir/x.png' \
        /nonexistent-dir/x.png -- "$RAD" relight "$tmp/c.radb" --image /nonexistent-dir/x.png --width 16 --height 16 --spp 1
    run_case "relight: --image unwritable, --patch-csv fine: no CSV left either" 1 'nonexistent-dir/x.png' \
        /nonexistent-dir/x.png "$CSV" -- \
        "$RAD" relight "$tmp/c.radb" --patch-csv "$CSV" --image /nonexistent-dir/x.png --width 16 --height 16 --spp 1
else
    echo "SKIP bad-cli: --image cases: this build has no image output"
fi
run_case "export: --dds in a directory that does not exist" 1 'nonexistent-dir/x.dds' /nonexistent-dir/x.dds -- \
    "$RAD" export "$tmp/b.radb" --dds /nonexistent-dir/x.dds

# ------------------------------------------------------------ usage errors (exit 2)
bu() { # NAME REGEX ARGS...
    local name=$1 pat=$2; shift 2
    run_case "bake: $name" 2 "$pat" "$O" -- "$RAD" bake cornell -o "$O" --quiet "$@"
}
bu "unknown flag --frob"       "unknown option '--frob'"   --frob
bu "--patches 0"               '--patches'                 --patches 0
bu "--patches 5000000"         '--patches'                 --patches 5000000
bu "--patches -5"              '--patches'                 --patches -5
bu "--voxel -1"                '--voxel'                   --voxel -1
bu "--voxel nan"               '--voxel'                   --voxel nan
bu "--shift 0"                 '--shift'                   --format bc1 --shift 0
bu "--shift 81"                '--shift'                   --format bc1 --shift 81
bu "--threshold entries:2"     '--threshold'               --format bc1 --threshold entries:2
bu "--threshold energy:-1"     '--threshold'               --format bc1 --threshold energy:-1
bu "--bounces 0"               '--bounces'                 --bounces 0
bu "--quality 3"               '--quality'                 --quality 3
bu "--samples 0"               '--samples'                 --samples 0
bu "--visibility rays"         '--visibility'              --visibility rays
bu "--patches and --voxel"     'not both'                  --patches 100 --voxel 10
bu "--patches without a value" '--patches'                 --patches
run_case "bake: missing -o" 2 'missing -o' -- "$RAD" bake cornell --quiet
ru() { # NAME REGEX ARGS...
    local name=$1 pat=$2; shift 2
    run_case "relight: $name" 2 "$pat" "$IMG" "$CSV" -- "$RAD" relight "$tmp/c.radb" --patch-csv "$CSV" "$@"
}
ru "unknown flag --frob"       "unknown option '--frob'"   --frob
ru "--spp 0"                   '--spp'                     --image "$IMG" --spp 0
ru "--width 100000"            '--width'                   --image "$IMG" --width 100000
ru "--height 0"                '--height'                  --image "$IMG" --height 0
ru "--repeat 0"                '--repeat'                  --repeat 0
ru "--image with a .jpg name"  '--image'                   --image "$tmp/w/out.jpg"
ru "--camera with 2 fields"    '--camera'                  --camera 1,2,3:4,5,6
ru "--matrix naive:0"          'naive'                     --matrix naive:0
ru "--backend metal"           '--backend'                 --backend metal
run_case "relight: missing BAKE.radb" 2 'missing BAKE' -- "$RAD" relight
run_case "info: unknown flag --frob" 2 "unknown option '--frob'" -- "$RAD" info "$tmp/c.radb" --frob
run_case "export: unknown flag --frob" 2 "unknown option '--frob'" "$tmp/w/x.dds" -- \
    "$RAD" export "$tmp/b.radb" --dds "$tmp/w/x.dds" --frob
run_case "viewfactor: unknown flag --frob" 2 "unknown option '--frob'" -- \
    "$RAD" viewfactor cornell --from floor --to light --frob
run_case "demo: unknown flag --frob" 2 "unknown option '--frob'" -- "$RAD" demo --out "$tmp/w/demo" --frob
[ -e "$tmp/w/demo/cornell.radb" ] && { failed=$((failed + 1)); echo "FAIL bad-cli: demo with a bad flag wrote output"; }

echo "$cases bad-input CLI cases, $failed failed"
exit 0
