#!/usr/bin/env bash
# rad bench's frame rows (issue 14 section 3, tools/bench/frame.c): one small Cornell frame case
# on the CPU backend with --check (which asserts that each frame's output equals gather(direct +
# S direct) computed separately, and that the OpenBLAS float S frame equals the float S frame),
# then the files: frame.json / frame.csv with every stage, the relight rows' files unchanged in
# form, a missing scene reported SKIPPED, and bad options refused with exit 2.
set -u
RAD=${RAD_CLI:-build/rad}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
pass() { echo "PASS $1"; }
failt() { echo "FAIL $1: $2"; }
expect_exit() { # name, code, command...
    local name=$1 code=$2; shift 2
    "$@" >"$tmp/out" 2>"$tmp/err"; local rc=$?
    if [ $rc -eq "$code" ]; then pass "$name"; else failt "$name" "exit $rc, expected $code; stderr: $(tail -c 600 "$tmp/err")"; fi
}
py_check() { # name, python code (reads $tmp/o), exits 0 when true
    if python3 - "$tmp/o" 2>"$tmp/pyerr" <<EOF
import csv, json, math, sys
o = sys.argv[1]
$2
EOF
    then pass "$1"; else failt "$1" "$(tail -c 600 "$tmp/pyerr")"; fi
}

expect_exit "bench frame: --frame-sizes abc is a usage error (2)" 2 "$RAD" bench --frame-sizes abc
expect_exit "bench frame: --frame-scenes a/b is a usage error (2)" 2 "$RAD" bench --frame-scenes a/b
expect_exit "bench frame: --frame-only with --frame-sizes none is a usage error (2)" 2 "$RAD" bench --frame-only --frame-sizes none
"$RAD" bench --help | grep -q -- "--frame-sizes" && pass "bench frame: --help documents --frame-sizes" ||
    failt "bench frame: --help documents --frame-sizes" "not in rad bench --help"

# a small bake (about 300 patches), the frames timed and checked; a scene that does not exist is SKIPPED
expect_exit "bench frame: --frame-only --check on Cornell (exit 0)" 0 "$RAD" bench --quick --frame-only --frame-sizes 300 \
    --frame-scenes cornell,no_such_scene --backends cpu --repeat 3 --check --cache "$tmp/cache" --out "$tmp/o" --frame-transfer 16 --frame-transfer-points 5000
grep -q "CHECK FAILED" "$tmp/err" && failt "bench frame: no check failed" "$(grep "CHECK FAILED" "$tmp/err")" ||
    pass "bench frame: no check failed"

py_check "bench frame: frame.json has the CPU frames with every stage" '
rows = json.load(open(o + "/frame.json"))
ok = [r for r in rows if r["status"] == "ok" and r["scene"] == "cornell" and r["backend"] == "cpu"]
want = {"bc1", "float"}
assert want <= {r["matrix"] for r in ok}, [r["matrix"] for r in ok]
for r in ok:
    assert 250 <= r["n"] <= 350 and r["vertices"] > 0 and r["lightmap_points"] == 65536, r
    for s in ("direct", "multiply", "output", "lightmap", "total"):
        assert r[s + "_ms"] > 0 and r[s + "_ms_min"] <= r[s + "_ms"] <= r[s + "_ms_max"], (s, r)
    blas = r["matrix"] == "float-blas"
    for s in ("upload", "read_back"):
        assert (r[s + "_ms"] is None) == blas, (s, r)
    # the total is a per-frame sum: at least the smallest stages, at most the largest
    stages = [x for x in ("direct", "upload", "multiply", "read_back", "output") if r[x + "_ms"] is not None]
    assert r["total_ms_max"] >= 0.999 * sum(r[x + "_ms_min"] for x in stages), r
    assert r["total_ms_min"] <= 1.001 * sum(r[x + "_ms_max"] for x in stages), r
    assert r["rel_error_output"] < (2e-3 if r["matrix"] == "bc1" else 1e-4), r
    assert r["out_mean"] > 0 and r["repeat"] >= 3, r
'
py_check "bench frame: --frame-transfer adds the output transfer stage and its size" '
rows = json.load(open(o + "/frame.json"))
ok = [r for r in rows if r["status"] == "ok" and r["scene"] == "cornell" and r["backend"] == "cpu"]
assert ok
for r in ok:
    assert r["transfer_receivers"] == 5000 and r["transfer_rays"] == 16, r
    assert r["transfer_ms"] > 0 and r["transfer_ms_min"] <= r["transfer_ms"] <= r["transfer_ms_max"], r
    assert r["transfer_nonzeros"] >= 5000 and r["transfer_bytes"] > 16 * r["transfer_nonzeros"], r
    assert r["transfer_create_s"] > 0, r
'
py_check "bench frame: the missing scene is SKIPPED with a reason" '
rows = json.load(open(o + "/frame.json"))
sk = [r for r in rows if r["scene"] == "no_such_scene"]
assert sk and all(r["status"] == "skipped" and "scene not found" in r["reason"] and r["total_ms"] is None for r in sk), sk
'
py_check "bench frame: frame.csv has the same columns as frame.json" '
rows = json.load(open(o + "/frame.json"))
with open(o + "/frame.csv") as f:
    c = list(csv.DictReader(f))
assert len(c) == len(rows) and list(c[0].keys()) == list(rows[0].keys()), (list(c[0].keys()), list(rows[0].keys()))
'
py_check "bench frame: bench.json stays the relight rows (none with --frame-only)" '
assert json.load(open(o + "/bench.json")) == []
'
grep -q "### The whole frame" "$tmp/o/results.md" && pass "bench frame: results.md has the frame section" ||
    failt "bench frame: results.md has the frame section" "$(tail -c 400 "$tmp/o/results.md")"
