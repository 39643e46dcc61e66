#!/usr/bin/env bash
# scripts/bench.sh MODE OUTDIR [rad bench options...] - runs `rad bench` and draws the plots.
#   MODE full : the whole suite; OUTDIR gets bench.json, bench.csv, results.md, table.txt,
#               log.txt, the plot data and (with gnuplot) bench-time.png, bench-memory.png,
#               bench-pareto-N.png. BENCH_DOCS=DIR also copies the plots to DIR and puts
#               results.md into DIR/results.md between "<!-- bench:begin -->" and
#               "<!-- bench:end -->".
#   MODE quick: the CI smoke test: rad bench --quick --check; prints the one-line summary
#               (and any failed check), exits non-zero on failure. Built with OpenBLAS, the
#               checks include its peer rows (float-blas, naive-blas: the same errors as the
#               project's float and naive rows); without, the summary says why they are absent.
# Environment: RAD_CLI (default build/rad), BENCH_CACHE (default OUTDIR/cache), RAD_SCENES.
set -u
mode=${1:-}
out=${2:-}
if [ -z "$mode" ] || [ -z "$out" ]; then
    echo "usage: scripts/bench.sh full|quick OUTDIR [rad bench options]" >&2
    exit 2
fi
shift 2
cli=${RAD_CLI:-build/rad}
cache=${BENCH_CACHE:-$out/cache}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$out" "$cache" || exit 1
if [ ! -x "$cli" ]; then
    echo "bench: $cli not found (run make first)" >&2
    exit 1
fi

case "$mode" in
quick)
    # --quick is small by design; the timeout only guards CI against a hung backend.
    timeout "${BENCH_TIMEOUT:-300}" "$cli" bench --quick --check --cache "$cache" --out "$out" "$@" \
        >"$out/table.txt" 2>"$out/log.txt"
    rc=$?
    grep "CHECK FAILED" "$out/log.txt" >&2
    if grep -q "^rad bench: \(OK\|FAILED\)" "$out/log.txt"; then
        grep "^rad bench: \(OK\|FAILED\)" "$out/log.txt" | tail -1
    else
        echo "rad bench: FAILED (exit status $rc); last lines of $out/log.txt:"
        tail -n 15 "$out/log.txt"
        [ $rc -eq 0 ] && rc=1
    fi
    exit $rc
    ;;
full)
    # 13 minutes for the measurements (non-CPU rows not started by then are reported skipped), so
    # that a first run with every bake to make still ends within 15.
    "$cli" bench --portable --budget "${BENCH_BUDGET:-780}" --cache "$cache" --out "$out" "$@" \
        >"$out/table.txt" 2> >(tee "$out/log.txt" >&2)
    rc=$?
    sleep 0.2 # let tee finish
    cat "$out/table.txt"
    if [ $rc -ne 0 ]; then
        echo "bench: rad bench failed (exit status $rc)" >&2
        exit $rc
    fi
    if command -v gnuplot >/dev/null 2>&1; then
        gnuplot -e "dir='$out'" "$here/plots.gp" || { echo "bench: gnuplot failed" >&2; exit 1; }
        echo "bench: plots in $out: $(cd "$out" && ls bench-*.png | tr '\n' ' ')"
    else
        echo "bench: gnuplot not found, no plots (Debian: apt-get install gnuplot-nox)" >&2
    fi
    if [ -n "${BENCH_DOCS:-}" ]; then
        docs=$BENCH_DOCS
        cp "$out"/bench-*.png "$docs"/ 2>/dev/null
        if grep -q "<!-- bench:begin -->" "$docs/results.md" 2>/dev/null; then
            awk -v gen="$out/results.md" '
                /<!-- bench:begin -->/ { print; while ((getline line < gen) > 0) print line; skip = 1; next }
                /<!-- bench:end -->/ { skip = 0 }
                !skip { print }' "$docs/results.md" >"$docs/results.md.tmp" && mv "$docs/results.md.tmp" "$docs/results.md"
            echo "bench: updated $docs/results.md and the plots in $docs/"
        else
            echo "bench: $docs/results.md has no <!-- bench:begin --> marker; tables left in $out/results.md" >&2
        fi
    fi
    exit 0
    ;;
*)
    echo "usage: scripts/bench.sh full|quick OUTDIR [rad bench options]" >&2
    exit 2
    ;;
esac
