#!/usr/bin/env bash
# test_backends_cli.sh - `rad relight BAKE --backend X --patch-csv` gives the same patch results
# on every compiled backend as on the CPU reference, within the stated tolerances
# (docs/backends.md):
#   float S and naive F: |d| <= 1e-5 * max(|value|, 1e-3 * max over patches) per channel;
#   BC1: every known decoder (CPU/OpenCL Intel-style rounding, llvmpipe/lavapipe, AMD) is
#   within 2 8-bit levels of the CPU's on each texel, and the log decode turns a level into a
#   factor exp(shift / (255 - z)), so each patch value (a sum of non-negative terms) may differ
#   by at most exp(2 * shift / (255 - z)) - 1 relative; unknown GPU decoders (up to 6 levels
#   for NVIDIA's green) get the 6-level bound. Direct light is computed on the host: identical.
# A backend that is compiled in but cannot start is SKIPPED (FAIL if in RAD_REQUIRE_BACKENDS).
set -u
cli=${RAD_CLI:-build/rad}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
backends=$("$cli" --version | sed -n 's/^backends: *//p')

"$cli" bake cornell --patches 400 --format bc1 --keep-float -o "$tmp/c.radb" --quiet >"$tmp/bake.log" 2>&1 ||
    { echo "FAIL backends cli: bake: $(tail -1 "$tmp/bake.log")"; exit 1; }
shift_z=$("$cli" info "$tmp/c.radb" --json | python3 -c 'import json,sys; d=json.load(sys.stdin); print(d.get("shift", 8), d.get("zero_level", 8))')

compare() { # name ref.csv got.csv kind(float|bc1) levels
    python3 - "$@" "$shift_z" <<'EOF'
import csv, math, sys
name, ref, got, kind, levels, sz = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4], float(sys.argv[5]), sys.argv[6]
shift, z = (float(v) for v in sz.split())
def load(p):
    with open(p) as f:
        return [[float(r[k]) for k in ("indirect_r", "indirect_g", "indirect_b")] for r in csv.DictReader(f)]
a, b = load(ref), load(got)
if len(a) != len(b) or not a:
    print(f"FAIL {name}: {len(b)} patches, reference {len(a)}"); sys.exit(1)
top = max(max(v) for v in a)
rel = math.exp(levels * shift / (255 - z)) - 1 if kind == "bc1" else 1e-5
worst, num, den, bad = 0.0, 0.0, 0.0, None
for i, (ra, rb) in enumerate(zip(a, b)):
    for c in range(3):
        tol = rel * max(abs(ra[c]), 1e-3 * top) if kind == "bc1" else 1e-5 * max(abs(ra[c]), 1e-3 * top)
        d = abs(ra[c] - rb[c])
        if ra[c] == 0 and rb[c] != 0 or not d <= tol:
            bad = bad or f"patch {i} channel {c}: {rb[c]:.9g} vs cpu {ra[c]:.9g}, |d| {d:.3g} > {tol:.3g}"
        worst = max(worst, d / tol if tol else 0)
        num += d * d; den += ra[c] * ra[c]
if bad:
    print(f"FAIL {name}: {bad}"); sys.exit(1)
print(f"  {name}: rel RMS vs cpu {math.sqrt(num / den) if den else 0:.2e}, worst {worst:.2f} of the tolerance ({rel:.3g} rel)")
print(f"PASS {name}")
EOF
}

# the backends the CLI knows (its --backend help lists them all, from rad.h's list)
known=$("$cli" relight --help 2>&1 | sed -n 's/^ *--backend B *\([a-z0-9|]*\).*/\1/p' | tr '|' ' ')
for b in $(printf '%s\n' $known ${RAD_REQUIRE_BACKENDS:-} | sort -u); do
    [ "$b" = auto ] && continue
    [[ " $backends " == *" $b "* ]] && continue
    if [[ " ${RAD_REQUIRE_BACKENDS:-} " == *" $b "* ]]; then echo "FAIL backends cli: $b is required but not compiled in"
    elif [[ " $known " == *" $b "* ]]; then echo "SKIP backends cli: $b: not compiled into this build"; fi
done
for m in bc1 float naive:8; do
    src="$tmp/c.radb"
    "$cli" relight "$src" --backend cpu --matrix "$m" --patch-csv "$tmp/cpu_$m.csv" >/dev/null 2>"$tmp/err" ||
        { echo "FAIL backends cli: cpu --matrix $m: $(tail -1 "$tmp/err")"; continue; }
    for b in $backends; do
        [ "$b" = cpu ] && continue
        name="backends cli: relight --backend $b --matrix $m --patch-csv matches cpu"
        if ! "$cli" relight "$src" --backend "$b" --matrix "$m" --patch-csv "$tmp/${b}_$m.csv" --json >"$tmp/out.json" 2>"$tmp/err"; then
            why=$(tail -1 "$tmp/err")
            if [[ " ${RAD_REQUIRE_BACKENDS:-} " == *" $b "* ]]; then echo "FAIL $name: $why"
            else echo "SKIP $name: $why"; fi
            continue
        fi
        kind=float; levels=0
        # an unknown decoder gets 6 levels; OpenCL decodes in software like the CPU (2)
        if [ "$m" = bc1 ]; then kind=bc1; levels=6; [ "$b" = cl ] && levels=2; fi
        if [ "$m" = bc1 ] && [ "$b" != cl ] && grep -qE 'llvmpipe|lavapipe' "$tmp/out.json"; then levels=2; fi
        compare "$name" "$tmp/cpu_$m.csv" "$tmp/${b}_$m.csv" "$kind" "$levels"
    done
done
