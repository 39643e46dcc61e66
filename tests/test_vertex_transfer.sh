#!/usr/bin/env bash
# rad relight --vertex-csv: per-vertex indirect irradiance by the interpolating gather and through
# the precomputed output transfer (--vertex-transfer): the file's rows and columns, the --json
# fields, the two outputs agreeing on the Cornell box (same quantity, other estimators), pruning
# and int16 making the transfer smaller, and the option errors.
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
py_check() { # name, python code (t: the temp dir)
    if python3 -c "import csv, json, math, sys; t = sys.argv[1]
$2" "$tmp" 2>"$tmp/pyerr"; then pass "$1"; else failt "$1" "$(tail -c 400 "$tmp/pyerr")"; fi
}

if ! "$RAD" bake cornell --patches 300 -o "$tmp/c.radb" --quiet >"$tmp/bake.out" 2>&1; then
    failt "vertex transfer: bake" "$(tail -c 300 "$tmp/bake.out")"
    exit 0
fi
expect_exit "vertex transfer: --vertex-csv (interpolating gather)" 0 "$RAD" relight "$tmp/c.radb" --vertex-csv "$tmp/vi.csv" --json
cp "$tmp/out" "$tmp/vi.json"
expect_exit "vertex transfer: --vertex-csv --vertex-transfer" 0 "$RAD" relight "$tmp/c.radb" --vertex-csv "$tmp/vt.csv" \
    --vertex-transfer --vertex-rays 128 --json
cp "$tmp/out" "$tmp/vt.json"
expect_exit "vertex transfer: pruned int16 transfer" 0 "$RAD" relight "$tmp/c.radb" --vertex-csv "$tmp/vp.csv" \
    --vertex-transfer --vertex-rays 128 --vertex-prune 0.01 --vertex-i16 --json
cp "$tmp/out" "$tmp/vp.json"
py_check "vertex transfer: 3 rows per kept triangle, the columns, finite non-negative light" '
a = list(csv.DictReader(open(t + "/vi.csv")))
b = list(csv.DictReader(open(t + "/vt.csv")))
assert list(a[0].keys()) == "triangle,corner,x,y,z,nx,ny,nz,r,g,b".split(","), list(a[0].keys())
assert len(a) == len(b) and len(a) % 3 == 0 and len(a) >= 3 * 30, (len(a), len(b))
for r in a + b:
    for c in "rgb":
        assert math.isfinite(float(r[c])) and float(r[c]) >= 0, r
assert sum(float(r["g"]) for r in b) > 0
'
py_check "vertex transfer: --json fields" '
vi = json.load(open(t + "/vi.json"))["vertices"]
vt = json.load(open(t + "/vt.json"))["vertices"]
vp = json.load(open(t + "/vp.json"))["vertices"]
assert vi["gather"] == "interp" and vt["gather"] == "transfer" and vt["rays"] == 128 and vt["format"] == "f32", (vi, vt)
assert vt["count"] == vi["count"] and vt["nonzeros"] >= vt["count"] and vt["bytes"] > 16 * vt["nonzeros"], vt
assert vp["format"] == "i16" and vp["nonzeros"] < vt["nonzeros"] and vp["bytes"] < 0.7 * vt["bytes"], (vp, vt)
'
# the same indirect irradiance by two estimators: the final gather resolves visibility at the
# vertex that the patch interpolation smooths over, so they agree in the mean, not per vertex
py_check "vertex transfer: the transfer and the interpolating gather agree (mean within 15 %, RMS within 35 %)" '
a = list(csv.DictReader(open(t + "/vi.csv")))
b = list(csv.DictReader(open(t + "/vt.csv")))
p = list(csv.DictReader(open(t + "/vp.csv")))
sa = sum(float(r[c]) for r in a for c in "rgb"); sb = sum(float(r[c]) for r in b for c in "rgb")
rel = lambda x, y: math.sqrt(sum((float(u[c]) - float(v[c])) ** 2 for u, v in zip(x, y) for c in "rgb") /
                             sum(float(v[c]) ** 2 for v in y for c in "rgb"))
assert abs(sa / sb - 1) < 0.15, sa / sb
assert rel(a, b) < 0.35, rel(a, b)
assert rel(p, b) < 0.03, rel(p, b)
'
expect_exit "vertex transfer: --vertex-transfer without --vertex-csv is a usage error (2)" 2 "$RAD" relight "$tmp/c.radb" --vertex-transfer
expect_exit "vertex transfer: --vertex-rays without --vertex-transfer is a usage error (2)" 2 "$RAD" relight "$tmp/c.radb" \
    --vertex-csv "$tmp/x.csv" --vertex-rays 16
expect_exit "vertex transfer: --vertex-prune 1 is a usage error (2)" 2 "$RAD" relight "$tmp/c.radb" --vertex-csv "$tmp/x.csv" \
    --vertex-transfer --vertex-prune 1
expect_exit "vertex transfer: --vertex-rays 0 is a usage error (2)" 2 "$RAD" relight "$tmp/c.radb" --vertex-csv "$tmp/x.csv" \
    --vertex-transfer --vertex-rays 0
[ ! -e "$tmp/x.csv" ] && pass "vertex transfer: no file after a usage error" || failt "vertex transfer: no file after a usage error" "x.csv exists"
"$RAD" relight --help | grep -q -- "--vertex-transfer" && pass "vertex transfer: --help documents --vertex-transfer" ||
    failt "vertex transfer: --help documents --vertex-transfer" "not in rad relight --help"
