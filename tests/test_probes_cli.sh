#!/usr/bin/env bash
# rad relight --probe / --probes and rad reference --probe: the "probes" JSON shape (position,
# indirect and direct per axis direction, W/m^2), the automatic set's CSV (columns as
# docs/probes.md), refused points (outside the scene, inside a solid: exit 1, one line), and the
# relight's probes against the path tracer at the Cornell box's centre (a loose bound: the
# reference here has few samples; docs/probes.md has the measured table).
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
one_line_error() { # name, word the message must hold
    local n; n=$(wc -l <"$tmp/err")
    if [ "$n" -eq 1 ] && grep -qi "$2" "$tmp/err"; then pass "$1"; else failt "$1" "stderr ($n lines): $(head -c 300 "$tmp/err")"; fi
}
py_check() { # name, python program (reads files itself; exit 0 = pass)
    if python3 -c "$2" >"$tmp/py" 2>&1; then pass "$1"; else failt "$1" "$(head -c 600 "$tmp/py")"; fi
}

C=278,274.4,279.6 # the Cornell box's centre
expect_exit "probes cli: bake the Cornell box" 0 "$RAD" bake cornell -o "$tmp/c.radb" --quiet
expect_exit "probes cli: relight --probe (2 points) --json" 0 "$RAD" relight "$tmp/c.radb" --probe $C --probe 150,250,420 --json
cp "$tmp/out" "$tmp/rel.json"
SHAPE='
import json, math, sys
d = json.load(open(sys.argv[1])); n = int(sys.argv[2]); pts = sys.argv[3:]
keys = ["+x", "-x", "+y", "-y", "+z", "-z"]
P = d["probes"]
assert isinstance(P, list) and len(P) == n, P
for p, want in zip(P, pts):
    assert set(p) == {"position", "indirect", "direct"}, p.keys()
    assert all(abs(a - float(b)) < 1e-3 for a, b in zip(p["position"], want.split(","))), (p["position"], want)
    for part in ("indirect", "direct"):
        assert sorted(p[part]) == sorted(keys), p[part].keys()
        for k in keys:
            v = p[part][k]
            assert len(v) == 3 and all(math.isfinite(x) and x >= 0 for x in v), (part, k, v)
    assert all(p["indirect"][k][0] > 0.01 for k in keys), p["indirect"]
c = P[0]
# the light is in the ceiling: facing up sees it, facing down does not
assert c["direct"]["+y"][0] > 1.0 and c["direct"]["-y"] == [0, 0, 0], c["direct"]
# the red (left) wall is at x = 556, the green one at x = 0: facing +x gets redder light
assert c["indirect"]["+x"][0] / c["indirect"]["+x"][1] > 1.5 * c["indirect"]["-x"][0] / c["indirect"]["-x"][1], c["indirect"]
'
py_check "probes cli: relight \"probes\": position, indirect and direct with +x..-z, 3 finite values each" \
    "import sys; sys.argv = ['', '$tmp/rel.json', '2', '$C', '150,250,420']; exec('''$SHAPE''')"

expect_exit "probes cli: reference --probe --json (16384 paths per direction)" 0 \
    "$RAD" reference "$tmp/c.radb" --probe $C --probe-samples 16384 --json
cp "$tmp/out" "$tmp/ref.json"
py_check "probes cli: reference \"probes\" has the relight's shape" \
    "import sys; sys.argv = ['', '$tmp/ref.json', '1', '$C']; exec('''$SHAPE''')"
py_check "probes cli: relight probe at the centre within 6 % of the reference per direction (luminance)" "
import json
a = json.load(open('$tmp/rel.json'))['probes'][0]; b = json.load(open('$tmp/ref.json'))['probes'][0]
lum = lambda v: 0.2126 * v[0] + 0.7152 * v[1] + 0.0722 * v[2]
for part in ('indirect', 'direct'):
    for k in a[part]:
        x, y = lum(a[part][k]), lum(b[part][k])
        assert abs(x - y) <= 0.06 * y + 1e-6, (part, k, x, y)
"

expect_exit "probes cli: relight --probes OUT.csv" 0 "$RAD" relight "$tmp/c.radb" --probes "$tmp/p.csv" --json
cp "$tmp/out" "$tmp/set.json"
py_check "probes cli: --probes CSV: x,y,z + 9 SH coefficients x rgb, probes in the box, JSON probe_set" "
import csv, json, math
rows = list(csv.reader(open('$tmp/p.csv')))
head = rows[0]
want = ['x', 'y', 'z'] + ['sh%d_%s' % (k, c) for k in range(9) for c in 'rgb']
assert head == want, head
body = rows[1:]
s = json.load(open('$tmp/set.json'))['probe_set']
assert len(body) == s['count'] and len(body) >= 20 and s['basis'] == 'sh2', (len(body), s)
for r in body:
    v = [float(x) for x in r]
    assert len(v) == 30 and all(math.isfinite(x) for x in v), r
    assert 0 < v[0] < 556 and 0 < v[1] < 548.8 and 0 < v[2] < 559.2, v[:3]
    assert v[3] > 0, r  # the l = 0 term: some light everywhere in the box
# none inside the tall block (its footprint, the quad (423,247) (265,296) (314,456) (472,406), up to y 330)
def inside(x, z):
    q = [(423, 247), (265, 296), (314, 456), (472, 406)]
    s = [((q[(i+1)%4][0]-q[i][0])*(z-q[i][1]) - (q[(i+1)%4][1]-q[i][1])*(x-q[i][0])) > 0 for i in range(4)]
    return all(s) or not any(s)
assert not any(inside(float(r[0]), float(r[2])) and float(r[1]) < 330 for r in body)
"
expect_exit "probes cli: --probes with --probe-basis cube" 0 "$RAD" relight "$tmp/c.radb" --probes "$tmp/q.csv" --probe-basis cube \
    --probe-spacing 140 --probe-rays 256
py_check "probes cli: cube CSV columns x,y,z,cube0_r..cube5_b" "
import csv
h = next(csv.reader(open('$tmp/q.csv')))
assert h == ['x', 'y', 'z'] + ['cube%d_%s' % (k, c) for k in range(6) for c in 'rgb'], h
"

expect_exit "probes cli: relight --probe outside the scene: exit 1" 1 "$RAD" relight "$tmp/c.radb" --probe 278,274,-500 --json
one_line_error "probes cli: outside the scene: one line naming it" "outside"
expect_exit "probes cli: relight --probe inside the tall block: exit 1" 1 "$RAD" relight "$tmp/c.radb" --probe 370,150,350 --json
one_line_error "probes cli: inside a solid: one line naming it" "inside"
expect_exit "probes cli: reference --probe outside the scene: exit 1" 1 "$RAD" reference "$tmp/c.radb" --probe 278,274,-500
one_line_error "probes cli: reference outside: one line" "outside"
expect_exit "probes cli: --probe-basis bad is a usage error (2)" 2 "$RAD" relight "$tmp/c.radb" --probes "$tmp/x.csv" --probe-basis sh3
expect_exit "probes cli: --probe without X,Y,Z is a usage error (2)" 2 "$RAD" relight "$tmp/c.radb" --probe 1,2
[ ! -e "$tmp/x.csv" ] && pass "probes cli: a refused command writes no CSV" || failt "probes cli: a refused command writes no CSV" "x.csv exists"
