#!/usr/bin/env bash
# test_vendor.sh - the library the way an engine takes it (docs/vendoring.md):
#  1. rad.h compiles as C89..C17 and C++98..C++20 under gcc and clang, warnings as errors;
#  2. a copy of rad/ + backends/*.{c,h} + backends/cpu/ builds with ONE compiler line and no
#     define, and tests/vendor/host.c runs on it (the CPU backend, its AVX2 kernel);
#  3. the same sources as ONE translation unit (a unity build);
#  4. `make install` into a temporary prefix, then a program built with pkg-config, static and
#     shared.
# Run from the repository root (scripts/run-tests.sh does). RAD_CC picks the C compiler.
set -u
CC=${RAD_CC:-cc}
BUILD=${RAD_BUILD:-build}
# Under `make test SAN=1` the installed library is instrumented: programs linked against it
# need the same sanitizer flags.
SANFLAGS=${RAD_SANFLAGS:-}
tmp=$(mktemp -d /tmp/rad_vendor_XXXXXX)
trap 'rm -rf "$tmp"' EXIT
WARN="-Wall -Wextra -Werror -pedantic"

pass() { echo "PASS $1"; }
fail() { echo "FAIL $1"; [ -f "$tmp/log" ] && sed 's/^/    /' "$tmp/log" | head -n 30; }
skip() { echo "SKIP $1: $2"; }
host() { # label, program [env...]: runs tests/vendor/host.c's build; its lines relabelled, a crash a FAIL
    local label=$1; shift
    "$@" >"$tmp/host.out" 2>&1; local rc=$?
    sed "s/^\(PASS\|FAIL\) vendor /\1 $label: /" "$tmp/host.out"
    [ $rc -eq 0 ] || echo "FAIL $label: the program exited with status $rc"
}
run() { # name, command...: PASS when it exits 0
    local name=$1; shift
    if "$@" >"$tmp/log" 2>&1; then pass "$name"; else fail "$name"; fi
}

# 1. the public header in every language mode
printf '#include "rad.h"\nint main(void) { rad_scene_desc d = {0}; (void)d; return (int)(rad_result_string(RAD_OK)[0] == 0); }\n' >"$tmp/h.c"
cp "$tmp/h.c" "$tmp/h.cpp"
for cc in gcc clang; do
    command -v $cc >/dev/null 2>&1 || { skip "header $cc" "$cc not installed"; continue; }
    for std in c89 c99 c11 c17; do
        run "header $cc -std=$std" $cc -std=$std $WARN -Irad -fsyntax-only "$tmp/h.c"
    done
done
for cxx in g++ clang++; do
    command -v $cxx >/dev/null 2>&1 || { skip "header $cxx" "$cxx not installed"; continue; }
    for std in c++98 c++11 c++14 c++17 c++20; do
        run "header $cxx -std=$std" $cxx -std=$std $WARN -Wno-missing-field-initializers -Irad -fsyntax-only "$tmp/h.cpp"
    done
done

# 2. a vendored copy, one compiler line, no define
v="$tmp/engine/third_party/rad"
mkdir -p "$v/backends"
cp -r rad "$v/rad"
cp backends/*.c backends/*.h "$v/backends/"
cp -r backends/cpu "$v/backends/cpu"
for cc in $CC clang; do
    command -v $cc >/dev/null 2>&1 || continue
    if $cc -std=c99 -O2 $WARN -I"$v/rad" -I"$v/backends" tests/vendor/host.c "$v"/rad/*.c "$v"/backends/*.c \
        "$v"/backends/cpu/*.c -lm -o "$tmp/host" >"$tmp/log" 2>&1; then
        pass "vendored one-line build ($cc)"
        host "vendored ($cc)" "$tmp/host"
    else
        fail "vendored one-line build ($cc)"
    fi
done

# 3. a unity build: every library source #included into one translation unit
u="$tmp/unity.c"
for f in "$v"/rad/*.c "$v"/backends/*.c "$v"/backends/cpu/*.c; do echo "#include \"$f\""; done >"$u"
for cc in $CC clang; do
    command -v $cc >/dev/null 2>&1 || continue
    if $cc -std=c99 -O1 $WARN -I"$v/rad" -I"$v/backends" "$u" tests/vendor/host.c -lm -o "$tmp/host_unity" >"$tmp/log" 2>&1; then
        pass "unity build ($cc)"
        host "unity ($cc)" "$tmp/host_unity"
    else
        fail "unity build ($cc)"
    fi
done

# 3b. the unity build with every GPU backend this build has (compile only: their drivers are
#     other tests' business); the generated shader/kernel headers come from $BUILD/gen
gpu_defs=""; gpu_src=""
for b in gl vk cl; do
    case " ${RAD_BACKENDS:-$(make --no-print-directory -s -f Makefile print-backends 2>/dev/null)} " in
        *" $b "*) B=$(echo $b | tr a-z A-Z); gpu_defs="$gpu_defs -DRAD_WITH_$B=1"; gpu_src="$gpu_src backends/$b/*.c";;
    esac
done
if [ -z "$gpu_defs" ]; then
    skip "unity build with the GPU backends" "no GPU backend in this build"
else
    ua="$tmp/unity_all.c"
    for f in rad/*.c backends/*.c backends/cpu/*.c $gpu_src; do echo "#include \"$PWD/$f\""; done >"$ua"
    for cc in $CC clang; do
        command -v $cc >/dev/null 2>&1 || continue
        for o in -O0 -O2; do
            run "unity build with$gpu_defs ($cc $o)" $cc -std=c99 $o $WARN $gpu_defs -Irad -Ibackends -I"$BUILD/gen" -c "$ua" -o "$tmp/unity_all.o"
        done
    done
fi

# 4. make install + pkg-config
if ! command -v pkg-config >/dev/null 2>&1; then
    skip "install" "pkg-config not installed"
elif make --no-print-directory -s install SAN="${RAD_SAN:-0}" BUILD="$BUILD" PREFIX="$tmp/prefix" >"$tmp/log" 2>&1; then
    pass "make install PREFIX=..."
    export PKG_CONFIG_PATH="$tmp/prefix/lib/pkgconfig"
    for f in rad.h librad.a librad.so pkgconfig/rad.pc; do
        d=lib; [ "$f" = rad.h ] && d=include
        [ -e "$tmp/prefix/$d/$f" ] || { echo "    missing $d/$f"; fail "installed files"; }
    done
    run "pkg-config --modversion rad" pkg-config --modversion rad
    if $CC -std=c99 $SANFLAGS tests/vendor/host.c $(pkg-config --cflags --libs rad) -lm -o "$tmp/host_shared" >"$tmp/log" 2>&1; then
        pass "link against librad.so with pkg-config"
        host shared env LD_LIBRARY_PATH="$tmp/prefix/lib" "$tmp/host_shared"
    else
        fail "link against librad.so with pkg-config"
    fi
    if $CC -std=c99 $SANFLAGS tests/vendor/host.c $(pkg-config --cflags rad) "$tmp/prefix/lib/librad.a" \
        $(pkg-config --static --libs-only-other --libs-only-L rad) $(pkg-config --static --libs rad | sed 's/-lrad//') \
        -o "$tmp/host_static" >"$tmp/log" 2>&1; then
        pass "link against librad.a with pkg-config --static"
        host static "$tmp/host_static"
    else
        fail "link against librad.a with pkg-config --static"
    fi
else
    fail "make install PREFIX=..."
fi
exit 0
