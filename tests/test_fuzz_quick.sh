#!/usr/bin/env bash
# test_fuzz_quick.sh - builds the libFuzzer harnesses (tests/fuzz/) and runs each for a few
# seconds: `make fuzz-quick` through tests/fuzz/fuzz.mk (so it works whether or not the top
# Makefile includes it). Run from the repo root.
#   RAD_FUZZ_SECONDS  seconds per harness (default 5)
#   FUZZ_CC           the clang to use (default clang)
# Prints PASS fuzz <name>: N executions per harness, FAIL ... on a crash or a build error, or
# SKIP fuzz: ... when clang with libFuzzer is not available.
set -u
cc=${FUZZ_CC:-clang}
secs=${RAD_FUZZ_SECONDS:-5}
names="radb obj bc1"

if ! command -v "$cc" >/dev/null 2>&1; then
    echo "SKIP fuzz: $cc not found (apt-get install clang)"
    exit 0
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf '#include <stddef.h>\n#include <stdint.h>\nint LLVMFuzzerTestOneInput(const uint8_t *d, size_t n);\nint LLVMFuzzerTestOneInput(const uint8_t *d, size_t n) { (void)d; (void)n; return 0; }\n' >"$tmp/probe.c"
if ! "$cc" -fsanitize=fuzzer,address,undefined "$tmp/probe.c" -o "$tmp/probe" >"$tmp/probe.log" 2>&1 ||
    ! "$tmp/probe" -runs=1 >>"$tmp/probe.log" 2>&1; then
    echo "SKIP fuzz: $cc cannot build or run a libFuzzer program ($(head -n 1 "$tmp/probe.log"))"
    exit 0
fi

jobs=$(nproc 2>/dev/null || echo 2)
make -s -k --no-print-directory -f tests/fuzz/fuzz.mk -j"$jobs" fuzz-quick FUZZ_CC="$cc" FUZZ_SECONDS="$secs" \
    >"$tmp/out" 2>&1
rc=$?
sed 's/^/  /' "$tmp/out"
status=0
for n in $names; do
    line=$(grep "^fuzz $n: " "$tmp/out" | tail -n 1)
    case "$line" in
    *" executions in "*)
        echo "PASS fuzz $n: $(echo "$line" | sed 's/^fuzz [a-z0-9]*: \([0-9]*\) executions in \(.*\)$/\1 executions (\2)/')"
        ;;
    *FAILED*)
        echo "FAIL fuzz $n: ${line#fuzz $n: }"
        status=1
        ;;
    *)
        echo "FAIL fuzz $n: not run (make exited with $rc; build error?)"
        status=1
        ;;
    esac
done
exit $status
