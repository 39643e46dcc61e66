#!/usr/bin/env bash
# Runs every test program in build/tests (and the CLI tests), counts PASS/FAIL/SKIP lines,
# prints the summary line "N passed, N failed" that CI reads (last line; skips on the line before), exits non-zero on failure.
set -u
dir=${1:-build/tests}
pass=0; fail=0; skip=0
log=$(mktemp)
for t in "$dir"/test_*; do
    [ -e "$t" ] || continue
    [ -x "$t" ] || continue
    echo "== $(basename "$t")"
    if [ "${t##*.}" = sh ]; then runner=(bash "$t"); else runner=("$t"); fi
    timeout "${RAD_TEST_TIMEOUT:-900}" "${runner[@]}" >"$log" 2>&1
    rc=$?
    cat "$log"
    p=$(grep -c '^PASS ' "$log"); f=$(grep -c '^FAIL ' "$log"); s=$(grep -c '^SKIP ' "$log")
    pass=$((pass + p)); fail=$((fail + f)); skip=$((skip + s))
    if [ $rc -ne 0 ] && [ "$f" -eq 0 ]; then
        echo "FAIL $(basename "$t"): exited with status $rc"
        fail=$((fail + 1))
    fi
done
rm -f "$log"
echo "($skip skipped)"
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
