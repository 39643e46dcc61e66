#!/usr/bin/env bash
# Duplicate geometry through the CLI: `rad info SCENE`, `rad bake --json`, `rad info BAKE`,
# `rad reference --json` all report the same count, and --duplicates / --duplicate-win /
# --duplicate-distance change it as documented. The scene: a closed 1 m box lit from the
# ceiling, with its floor modelled twice (a carpet over it, later in the file).
set -u
RAD=${RAD_CLI:-build/rad}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
pass() { echo "PASS $1"; }
failt() { echo "FAIL $1: $2"; }
check() { local name=$1; shift; if "$@"; then pass "$name"; else failt "$name" "command failed: $*"; fi; }
expect_exit() {
    local name=$1 code=$2; shift 2
    "$@" >"$tmp/out" 2>"$tmp/err"; local rc=$?
    if [ $rc -eq "$code" ]; then pass "$name"; else failt "$name" "exit $rc, expected $code; stderr: $(head -c 300 "$tmp/err")"; fi
}
cat > "$tmp/d.mtl" <<'M'
newmtl wall
Kd 0.5 0.5 0.5
newmtl floor
Kd 0.2 0.2 0.2
newmtl carpet
Kd 0.7 0.1 0.1
newmtl light
Kd 0 0 0
Ke 5 5 5
M
cat > "$tmp/d.obj" <<'O'
mtllib d.mtl
v 0 0 0
v 1 0 0
v 1 0 1
v 0 0 1
v 0 1 0
v 1 1 0
v 1 1 1
v 0 1 1
v 0.4 0.999 0.4
v 0.6 0.999 0.4
v 0.6 0.999 0.6
v 0.4 0.999 0.6
usemtl floor
f 1 4 3
f 1 3 2
usemtl wall
f 5 6 7
f 5 7 8
f 1 2 6
f 1 6 5
f 4 8 7
f 4 7 3
f 1 5 8
f 1 8 4
f 2 3 7
f 2 7 6
usemtl light
f 9 10 11
f 9 11 12
usemtl carpet
f 1 4 3
f 1 3 2
O
j() { python3 -c "import json,sys; d=json.load(open('$tmp/out')); print(d$1)"; }
expect_exit "duplicates: rad info SCENE --json" 0 "$RAD" info "$tmp/d.obj" --json
check "duplicates: info finds the carpet twins (2, area 1)" test "$(j "['duplicate_triangles']") $(j "['duplicate_area']")" = "2 1"
check "duplicates: info keeps 14 of 16" test "$(j "['triangles']") $(j "['input_triangles']")" = "14 16"
expect_exit "duplicates: --duplicates keep" 0 "$RAD" info "$tmp/d.obj" --json --duplicates keep
check "duplicates: keep drops none" test "$(j "['duplicate_triangles']")" = "0"
expect_exit "duplicates: --duplicate-distance" 0 "$RAD" info "$tmp/d.obj" --json --duplicate-distance 0.01
check "duplicates: 0.01 finds the same twins; the light 0.001 below the ceiling stays (emitters win)" test "$(j "['duplicate_triangles']") $(j "['emissive_triangles']")" = "2 2"
expect_exit "duplicates: bake --json" 0 "$RAD" bake "$tmp/d.obj" --patches 60 -o "$tmp/d.radb" --json --quiet
check "duplicates: bake --json reports them" test "$(j "['duplicate_triangles']")" = "2"
expect_exit "duplicates: rad info BAKE --json" 0 "$RAD" info "$tmp/d.radb" --json
check "duplicates: the .radb keeps the count" test "$(j "['duplicate_triangles']")" = "2"
expect_exit "duplicates: rad info BAKE (text)" 0 "$RAD" info "$tmp/d.radb"
check "duplicates: info text says what was dropped" grep -q '2 duplicate triangles' "$tmp/out"
expect_exit "duplicates: reference --json" 0 "$RAD" reference "$tmp/d.obj" --spp 1 --width 8 --height 8 --image "$tmp/r.hdr" --json
check "duplicates: the reference drops the same twins" test "$(j "['duplicate_triangles']")" = "2"
# Which material wins shows in the relit floor: the carpet (albedo 0.7 red) or the floor (0.2).
expect_exit "duplicates: bake --duplicate-win carpet" 0 "$RAD" bake "$tmp/d.obj" --patches 60 -o "$tmp/w.radb" --duplicate-win carpet,floor --quiet
"$RAD" relight "$tmp/d.radb" --patch-csv "$tmp/p1.csv" >/dev/null 2>&1
"$RAD" relight "$tmp/w.radb" --patch-csv "$tmp/p2.csv" >/dev/null 2>&1
check "duplicates: --duplicate-win carpet makes the floor red (more red indirect light on the walls)" python3 -c "
import csv
def red(p):
    rows=list(csv.DictReader(open(p)))
    k=[c for c in rows[0] if 'indirect' in c and (c.endswith('r') or c.endswith('_r'))]
    return sum(float(r[k[0]]) for r in rows)
assert red('$tmp/p2.csv') > 1.3*red('$tmp/p1.csv'), (red('$tmp/p1.csv'), red('$tmp/p2.csv'))"
expect_exit "duplicates: an unknown --duplicate-win material is an error" 1 "$RAD" info "$tmp/d.obj" --duplicate-win nothing
check "duplicates: the error names it" grep -q "no material 'nothing'" "$tmp/err"
expect_exit "duplicates: a bad --duplicates value is a usage error" 2 "$RAD" bake "$tmp/d.obj" -o "$tmp/x.radb" --duplicates maybe
expect_exit "duplicates: a bad --duplicate-distance is a usage error" 2 "$RAD" info "$tmp/d.obj" --duplicate-distance -1
