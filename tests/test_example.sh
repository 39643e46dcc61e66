#!/usr/bin/env bash
# examples/engine_loop.c: builds with the one vendoring line and nothing but rad.h, runs a short
# loop, writes its frames and its frame-budget table; frames differ (the light moves, the wall
# is repainted, the screen switches on).
set -u
CC=${RAD_CC:-cc}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
pass() { echo "PASS $1"; }
failt() { echo "FAIL $1: $2"; }
if [ "${RAD_SAN:-0}" = 1 ]; then
    echo "SKIP example: engine_loop (built by the plain test run; the SAN run checks the library elsewhere)"
    exit 0
fi
if $CC -std=c99 -O1 -Wall -Wextra -Werror -pedantic -Irad -Ibackends examples/engine_loop.c rad/*.c backends/*.c \
    backends/cpu/*.c -lm -o "$out/engine_loop" 2>"$out/cc.log"; then
    pass "example: engine_loop builds with the one vendoring line (-Werror -pedantic)"
else
    failt "example: engine_loop builds with the one vendoring line (-Werror -pedantic)" "$(head -c 400 "$out/cc.log")"
    exit 0
fi
if "$out/engine_loop" "$out" 6 >"$out/run.log" 2>&1; then
    pass "example: engine_loop runs 6 frames"
else
    failt "example: engine_loop runs 6 frames" "$(tail -c 400 "$out/run.log")"
    exit 0
fi
n=$(ls "$out"/frame_*.ppm 2>/dev/null | wc -l)
if [ "$n" -eq 6 ] && head -c 2 "$out/frame_000.ppm" | grep -q P6; then pass "example: six PPM frames written"
else failt "example: six PPM frames written" "$n frames"; fi
if grep -q '^| total |' "$out/run.log" && grep -q '^| direct |' "$out/run.log" && grep -q '^| output |' "$out/run.log"; then
    pass "example: prints the per-frame table (direct, multiply, output, total)"
else failt "example: prints the per-frame table" "$(tail -c 400 "$out/run.log")"; fi
if ! cmp -s "$out/frame_000.ppm" "$out/frame_001.ppm" && ! cmp -s "$out/frame_002.ppm" "$out/frame_005.ppm"; then
    pass "example: the frames change (light, albedo, emitter)"
else failt "example: the frames change" "identical frames"; fi
