#!/usr/bin/env bash
# rooms-table.sh - block-sparse vs dense BC1 storage of S on the multi-room scene (docs/sparse.md).
#
# For R rooms in a row (rad scene rooms --count R) at a fixed patch density, bakes S twice with
# the same settings (--format bc1, defaults otherwise): block-sparse (the default; --keep-float so
# the float S is there for the error) and --dense. Relights both with the scene's own ceiling
# lights on the CPU backend and, when it starts, OpenCL (--repeat N, median multiply), and
# compares the patch indirect light: sparse vs dense (should be float rounding) and vs float S.
# Times are the median and the minimum of the multiplies: on a shared machine the minimum is the
# steadier figure.
#
# usage: bash scripts/rooms-table.sh [OUTDIR]          (default build/rooms)
#   RAD_CLI=build/rad  ROOMS="1 2 4 8"  PER_ROOM=500  REPEAT=21  BACKENDS="cpu cl"
# Prints a Markdown table and writes it to OUTDIR/table.md (raw JSON/CSV next to it).
#
# Tiles stored: `rad info` does not print the tile index, so the count is recovered from the
# stored bytes: bytes = tiles (tile/4)^2 8 + 4 tiles + 4 (T + 1) + 20 outliers + 16 n
# (blocks, tile columns, row starts, outliers, permutation + row scales), T = ceil(n4 / 64).
set -eu
cli=${RAD_CLI:-build/rad}
out=${1:-build/rooms}
rooms=${ROOMS:-"1 2 4 8"}
per=${PER_ROOM:-500}
repeat=${REPEAT:-21}
backends=${BACKENDS:-"cpu cl"}
[ -x "$cli" ] || { echo "rooms-table: $cli not found (make, or set RAD_CLI)" >&2; exit 1; }
command -v python3 >/dev/null || { echo "rooms-table: needs python3" >&2; exit 1; }
mkdir -p "$out"
t0=$(date +%s)

for R in $rooms; do
    p=$((R * per))
    "$cli" scene rooms --count "$R" --out "$out/rooms$R.obj" >/dev/null
    for v in sparse dense; do
        extra="--keep-float"
        [ "$v" = dense ] && extra="--dense"
        echo "rooms-table: R=$R $v bake (~$p patches)" >&2
        nice "$cli" bake "$out/rooms$R.obj" --patches "$p" --format bc1 --no-form-factors $extra \
            -o "$out/r$R-$v.radb" --json --quiet >"$out/r$R-$v.bake.json"
        for b in $backends; do
            if nice "$cli" relight "$out/r$R-$v.radb" --backend "$b" --repeat "$repeat" --json \
                --patch-csv "$out/r$R-$v-$b.csv" >"$out/r$R-$v-$b.json" 2>"$out/r$R-$v-$b.log"; then :; else
                echo "rooms-table: relight R=$R $v on $b failed (see $out/r$R-$v-$b.log)" >&2
                rm -f "$out/r$R-$v-$b.json"
            fi
        done
    done
    nice "$cli" relight "$out/r$R-sparse.radb" --matrix float --json --patch-csv "$out/r$R-float.csv" \
        >"$out/r$R-float.json"
done

python3 - "$out" "$rooms" "$backends" "$(( $(date +%s) - t0 ))" <<'EOF'
import csv, json, math, os, sys
out, rooms, backends, secs = sys.argv[1], sys.argv[2].split(), sys.argv[3].split(), sys.argv[4]

def load_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None

def indirect(path):
    try:
        rows = list(csv.reader(open(path)))
    except OSError:
        return None
    head = rows[0]
    idx = [i for i, h in enumerate(head) if h.startswith("indirect")]
    return [float(r[i]) for r in rows[1:] for i in idx]

def rel(a, b):
    if a is None or b is None or len(a) != len(b):
        return None
    num = sum((x - y) ** 2 for x, y in zip(a, b))
    den = sum(y * y for y in b)
    return math.sqrt(num / den) if den > 0 else math.sqrt(num)

def fmt(v, f="%.2e"):
    return "n/a" if v is None else f % v

lines = []
hdr = ["rooms", "n", "tiles stored / total", "bytes dense", "bytes sparse", "sparse/dense"]
for b in backends:
    hdr += ["%s ms dense" % b, "%s ms sparse" % b]
hdr += ["err sparse vs dense", "err sparse vs float S", "err dense vs float S"]
lines.append("| " + " | ".join(hdr) + " |")
lines.append("|" + "---|" * len(hdr))
for R in rooms:
    bs, bd = load_json(f"{out}/r{R}-sparse.bake.json"), load_json(f"{out}/r{R}-dense.bake.json")
    n = bs["patches"]
    n4 = (n + 3) // 4 * 4
    T = (n4 + 63) // 64
    per_tile = 16 * 16 * 8
    o = bs["outliers"]
    rest = bs["bytes_matrix"] - 20 * o - 16 * n - 4 * (T + 1)
    if bs["bytes_matrix"] == bd["bytes_matrix"]:
        tiles = "dense (%d)" % (T * T)
    elif rest % (per_tile + 4) == 0:
        tiles = "%d / %d" % (rest // (per_tile + 4), T * T)
    else:
        tiles = "? / %d" % (T * T)
    row = [R, n, tiles, bd["bytes_matrix"], bs["bytes_matrix"], "%.3f" % (bs["bytes_matrix"] / bd["bytes_matrix"])]
    for b in backends:
        for v in ("dense", "sparse"):
            j = load_json(f"{out}/r{R}-{v}-{b}.json")
            row.append("%.3f (%.3f)" % (j["timings"]["multiply"] * 1e3, j["timings"]["multiply_min"] * 1e3) if j else "n/a")
    s, d, f = indirect(f"{out}/r{R}-sparse-cpu.csv"), indirect(f"{out}/r{R}-dense-cpu.csv"), indirect(f"{out}/r{R}-float.csv")
    row += [fmt(rel(s, d)), fmt(rel(s, f)), fmt(rel(d, f))]
    lines.append("| " + " | ".join(str(x) for x in row) + " |")
dev = None
for b in backends:
    j = load_json(f"{out}/r{rooms[0]}-sparse-{b}.json")
    if j:
        lines.append(f"\n{b}: {j['device']}")
lines.append(f"(tiles of 64 texels; ms: median (min) of the multiplies; {len(rooms)} scenes baked twice and relit in {secs} s)")
text = "\n".join(lines)
print(text)
with open(f"{out}/table.md", "w") as fh:
    fh.write(text + "\n")
EOF
