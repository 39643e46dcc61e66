#!/usr/bin/env bash
# scripts/gpu-check.sh - issue 14 §4, the GPU run: on a machine with a GPU, build, run the
# conformance suite on every backend whose driver starts (GL through EGL, Vulkan, OpenCL; the
# CPU beside them) and time the BC1, float S and naive k = 8 rows on synthetic transfer
# matrices at n = 2048, 4096, 8192, 16384 (no bake: a 16384-patch bake alone takes far longer
# than the run may), all inside one wall-clock budget (default 570 s, under the 10 minutes a
# device call may run).
#
#   scripts/gpu-check.sh [options] OUT        (make gpu-check [GPU_CHECK_OUT=dir] [GPU_CHECK_ARGS=...])
#     --quick          small sizes (256,512), 3 repeats: the local test on llvmpipe/lavapipe/PoCL
#     --sizes LIST     synthetic sizes (default 2048,4096,8192,16384)
#     --seconds S      the whole run's budget (default 570; --quick 400)
#     --kit DIR        headers, loaders and glslangValidator made by scripts/gpu-kit.sh on a
#                      machine with the Debian packages: for a GPU box that has a driver but
#                      no -dev packages and no network (it can't apt-get)
#     --build DIR      build folder (default build/gpucheck; its own config, so the normal
#                      build/ is left alone)   --no-build: use DIR as it is
#     --jobs N         make -j (default: the cores)
#     --skip LIST      backends not to build (gl,vk,cl): a driver that hung on a first try
#
# OUT receives at most 8 plain files (what a device call brings back): gpu-check.json (machine,
# drivers, each backend's conformance result, every timing row with median/min/max),
# gpu-check.md (tables to paste into docs/results.md), env.log, build.log, conformance.log,
# bench.log, bench.json (the raw `rad bench` rows). Every step runs under `timeout`; a backend
# whose headers or driver are missing is skipped and the reason written down, never waited for.
# Exit status: 0 when the build and every conformance run that started passed, else 1.
set -u

usage() { sed -n '9,19p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }

QUICK=0 SIZES="" TOTAL="" KIT="" BUILD_DIR=build/gpucheck NO_BUILD=0 JOBS="" SKIP="" OUT=""
while [ $# -gt 0 ]; do
    case "$1" in
    --quick) QUICK=1 ;;
    --sizes) SIZES="${2:?}"; shift ;;
    --seconds) TOTAL="${2:?}"; shift ;;
    --kit) KIT="${2:?}"; shift ;;
    --build) BUILD_DIR="${2:?}"; shift ;;
    --no-build) NO_BUILD=1 ;;
    --jobs) JOBS="${2:?}"; shift ;;
    --skip) SKIP="${2:?}"; shift ;;
    -h|--help) usage ;;
    -*) echo "gpu-check: unknown option $1" >&2; usage ;;
    *) [ -z "$OUT" ] || usage; OUT="$1" ;;
    esac
    shift
done
[ -n "$OUT" ] || usage
cd "$(dirname "$0")/.." || exit 2
ROOT=$(pwd)
mkdir -p "$OUT" || exit 2
OUT=$(cd "$OUT" && pwd)
rm -f "$OUT"/gpu-check.json "$OUT"/gpu-check.md "$OUT"/env.log "$OUT"/build.log "$OUT"/conformance.log \
      "$OUT"/bench.log "$OUT"/bench.json
if [ "$QUICK" = 1 ]; then
    : "${SIZES:=256,512}" "${TOTAL:=400}"; REPEAT=3
else
    : "${SIZES:=2048,4096,8192,16384}" "${TOTAL:=570}"; REPEAT=11
fi
: "${JOBS:=$(nproc 2>/dev/null || echo 2)}"
[ -n "$KIT" ] && KIT=$(cd "$KIT" 2>/dev/null && pwd || echo "$KIT")
TMP=$(mktemp -d "${TMPDIR:-/tmp}/rad-gpu-check.XXXXXX") || exit 2
trap 'rm -rf "$TMP"' EXIT
START=$(date +%s)
DEADLINE=$((START + TOTAL))
ENVLOG=$OUT/env.log STEPS=$TMP/steps.tsv
: > "$STEPS"

left() { echo $((DEADLINE - $(date +%s))); }
note() { echo "gpu-check: $*" | tee -a "$ENVLOG" >&2; }
# step NAME CAP LOG cmd...: runs cmd under timeout (CAP seconds, less when the budget is nearly
# spent: it ends by STEP_END, default the deadline, 10 s kept back for the report), appends its
# output to LOG, records
# name/status/rc/seconds in steps.tsv. status: ok, failed, timeout, no-time.
step() {
    local name=$1 cap=$2 log=$3 t rc t0 st
    shift 3
    t=$((${STEP_END:-$DEADLINE} - $(date +%s) - 10))
    [ "$t" -gt "$cap" ] && t=$cap
    if [ "$t" -lt 5 ]; then
        printf '%s\tno-time\t-1\t0\n' "$name" >> "$STEPS"
        echo "=== $name: not run, the time budget is spent" >> "$log"
        return 124
    fi
    echo "=== $name (timeout ${t}s): $*" >> "$log"
    t0=$(date +%s)
    timeout -k 10 "$t" "$@" >> "$log" 2>&1
    rc=$?
    case $rc in 0) st=ok ;; 124|137) st=timeout ;; *) st=failed ;; esac
    echo "=== $name: $st (rc $rc, $(($(date +%s) - t0)) s)" >> "$log"
    printf '%s\t%s\t%s\t%s\n' "$name" "$st" "$rc" "$(($(date +%s) - t0))" >> "$STEPS"
    return $rc
}
have_lib() { ldconfig -p 2>/dev/null | grep -q "[[:space:]]$1 " || [ -e "$TMP/lib/$1" ]; }
find_header() { # prints the include folder that holds $1, or nothing
    local d
    local inc=${C_INCLUDE_PATH:-}
    for d in ${inc//:/ } /usr/include /usr/local/include /usr/local/cuda/include; do
        [ -f "$d/$1" ] && { echo "$d"; return 0; }
    done
    return 1
}

# ------------------------------------------------------------------ machine and drivers
{
    echo "date: $(date -u +%Y-%m-%dT%H:%M:%SZ)"
    echo "uname: $(uname -a)"
    echo "cpu: $(grep -m1 'model name' /proc/cpuinfo 2>/dev/null | cut -d: -f2- | sed 's/^ //'), $(nproc) cores"
    echo "load: $(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null) (1, 5, 15 min, at the start)"
    echo "memory: $(awk '/MemTotal/ {printf "%.1f GiB", $2 / 1048576}' /proc/meminfo 2>/dev/null)"
    echo "cc: $(cc --version 2>/dev/null | head -1)"
    echo "git: $(git rev-parse --short HEAD 2>/dev/null) $(git status --porcelain 2>/dev/null | grep -q . && echo '(with local changes)')"
    if command -v nvidia-smi >/dev/null 2>&1; then
        echo "gpu: $(timeout 20 nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader 2>&1 | head -4 | paste -sd';')"
    else
        echo "gpu: (no nvidia-smi)"
    fi
    for t in vulkaninfo clinfo eglinfo; do # driver versions, where the tools are there
        command -v $t >/dev/null 2>&1 || continue
        case $t in vulkaninfo) a=--summary ;; clinfo) a=-l ;; *) a= ;; esac
        echo "$t $a:"; timeout 20 $t $a 2>&1 | grep -iE 'deviceName|driverInfo|driverVersion|apiVersion|Platform|Device|version' | head -12 | sed 's/^/  /'
    done
    echo "libraries:"
    ldconfig -p 2>/dev/null | grep -E 'libEGL\.so|libEGL_nvidia|libGLdispatch|libOpenGL\.so|libvulkan\.so|libOpenCL\.so|libnvidia-opencl|libOSMesa' | sed 's/^/  /'
    for d in /usr/share/vulkan/icd.d /etc/vulkan/icd.d /usr/share/glvnd/egl_vendor.d /etc/OpenCL/vendors \
             /usr/local/nvidia/share/vulkan/icd.d /usr/local/nvidia/share/glvnd/egl_vendor.d /usr/local/nvidia/etc/OpenCL/vendors; do
        [ -d "$d" ] && echo "$d: $(ls "$d" 2>/dev/null | paste -sd' ')"
    done
} > "$ENVLOG" 2>&1

mkdir -p "$TMP/lib" "$TMP/icd"
# The kit: headers and glslangValidator always; a loader only where the machine has none (a
# machine's own libEGL/libvulkan/libOpenCL goes with its driver and wins).
if [ -n "$KIT" ]; then
    if [ -d "$KIT/include" ]; then
        export C_INCLUDE_PATH="$KIT/include${C_INCLUDE_PATH:+:$C_INCLUDE_PATH}"
        export PATH="$KIT/bin:$PATH"
        for f in "$KIT"/lib/*.so.*; do
            [ -e "$f" ] || continue
            so=$(basename "$f")
            have_lib "$so" || { ln -sf "$f" "$TMP/lib/$so"; note "kit: $so (the machine has none)"; }
        done
    else
        note "kit: $KIT has no include/ folder (make one with scripts/gpu-kit.sh); ignored"
    fi
fi
NV=${RAD_NVIDIA_DIR:-/usr/local/nvidia} # the driver folder the device machine mounts (override: tests)
for d in "$NV/lib64" "$NV/lib"; do
    [ -d "$d" ] && case ":${LD_LIBRARY_PATH:-}:" in *":$d:"*) ;; *) export LD_LIBRARY_PATH="${LD_LIBRARY_PATH:+$LD_LIBRARY_PATH:}$d" ;; esac
done
# Vulkan and EGL: a driver mounted under /usr/local/nvidia is not in the loaders' search
# folders; name its manifest unless the caller or the system already does.
if [ -z "${VK_DRIVER_FILES:-}${VK_ICD_FILENAMES:-}" ] && [ -f "$NV/share/vulkan/icd.d/nvidia_icd.json" ] &&
   ! ls /usr/share/vulkan/icd.d /etc/vulkan/icd.d 2>/dev/null | grep -qi nvidia; then
    export VK_DRIVER_FILES="$NV/share/vulkan/icd.d/nvidia_icd.json" VK_ICD_FILENAMES="$NV/share/vulkan/icd.d/nvidia_icd.json"
    note "vulkan: VK_DRIVER_FILES=$VK_DRIVER_FILES"
fi
if [ -z "${__EGL_VENDOR_LIBRARY_FILENAMES:-}${__EGL_VENDOR_LIBRARY_DIRS:-}" ] && [ -f "$NV/share/glvnd/egl_vendor.d/10_nvidia.json" ] &&
   ! ls /usr/share/glvnd/egl_vendor.d /etc/glvnd/egl_vendor.d 2>/dev/null | grep -qi nvidia; then
    export __EGL_VENDOR_LIBRARY_FILENAMES="$NV/share/glvnd/egl_vendor.d/10_nvidia.json"
    note "egl: __EGL_VENDOR_LIBRARY_FILENAMES=$__EGL_VENDOR_LIBRARY_FILENAMES"
fi
# OpenCL: the ICD loader reads /etc/OpenCL/vendors; NVIDIA's ICD library elsewhere gets a
# vendors folder of its own, beside the system's (OCL_ICD_VENDORS: ocl-icd; OCL_ICD_FILENAMES:
# the Khronos loader).
if [ -z "${OCL_ICD_VENDORS:-}${OCL_ICD_FILENAMES:-}" ] && ! grep -qil nvidia /etc/OpenCL/vendors/*.icd 2>/dev/null; then
    cp /etc/OpenCL/vendors/*.icd "$TMP/icd/" 2>/dev/null
    icd=$(ls "$NV"/etc/OpenCL/vendors/*.icd 2>/dev/null | head -1)
    if [ -n "$icd" ]; then
        cp "$icd" "$TMP/icd/"
        export OCL_ICD_VENDORS="$TMP/icd" OCL_ICD_FILENAMES=$(head -1 "$icd")
    else
        lib=$(ldconfig -p 2>/dev/null | awk '/libnvidia-opencl\.so\.1 / {print $NF; exit}')
        [ -z "$lib" ] && lib=$(find "$NV" /usr/lib/x86_64-linux-gnu /usr/lib64 -maxdepth 2 -name 'libnvidia-opencl.so.1' 2>/dev/null | head -1)
        if [ -n "$lib" ]; then
            echo "$lib" > "$TMP/icd/nvidia.icd"
            export OCL_ICD_VENDORS="$TMP/icd" OCL_ICD_FILENAMES="$lib"
        fi
    fi
    [ -n "${OCL_ICD_VENDORS:-}" ] && note "opencl: OCL_ICD_VENDORS=$OCL_ICD_VENDORS ($OCL_ICD_FILENAMES)"
fi
# Link names: a machine with only the runtime (libvulkan.so.1, no libvulkan.so) still links.
for pair in libvulkan.so.1:libvulkan.so libOpenCL.so.1:libOpenCL.so; do
    so=${pair%%:*} dev=${pair#*:}
    ldconfig -p 2>/dev/null | grep -q "[[:space:]]$dev " && continue
    src=$(ldconfig -p 2>/dev/null | awk -v s="$so" '$1 == s {print $NF; exit}')
    [ -z "$src" ] && [ -e "$TMP/lib/$so" ] && src=$TMP/lib/$so
    [ -z "$src" ] && [ -e "/usr/local/cuda/lib64/$so" ] && src=/usr/local/cuda/lib64/$so
    [ -n "$src" ] && ln -sf "$src" "$TMP/lib/$dev"
done
export LIBRARY_PATH="$TMP/lib${LIBRARY_PATH:+:$LIBRARY_PATH}"
export LD_LIBRARY_PATH="$TMP/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"

# ------------------------------------------------------------------ what can be built
# Each GPU backend: its headers (and for Vulkan the shader compiler) and a loader to link;
# what is missing is the skip reason.
declare -A WHY
GL_EGL=0
if ! find_header GL/glcorearb.h >/dev/null || ! find_header KHR/khrplatform.h >/dev/null; then
    WHY[gl]="no GL/glcorearb.h + KHR/khrplatform.h (libgl-dev; or --kit)"
elif find_header EGL/egl.h >/dev/null && find_header EGL/eglext.h >/dev/null; then
    GL_EGL=1
elif ldconfig -p 2>/dev/null | grep -q libOSMesa; then
    note "gl: no EGL headers: built with OSMesa only (software rendering, not the GPU)"
else
    WHY[gl]="no EGL/egl.h + EGL/eglext.h (libegl-dev; or --kit) and no OSMesa"
fi
if ! find_header vulkan/vulkan.h >/dev/null; then WHY[vk]="no vulkan/vulkan.h (libvulkan-dev; or --kit)"
elif ! command -v "${GLSLANG:-glslangValidator}" >/dev/null 2>&1; then WHY[vk]="no glslangValidator (glslang-tools; or --kit)"
elif ! have_lib libvulkan.so.1; then WHY[vk]="no libvulkan.so.1 (the Vulkan loader)"
fi
clinc=$(find_header CL/cl.h)
if [ -z "$clinc" ]; then WHY[cl]="no CL/cl.h (opencl-headers; CUDA's include/ has one too; or --kit)"
elif ! have_lib libOpenCL.so.1; then WHY[cl]="no libOpenCL.so.1 (the OpenCL ICD loader)"
elif [ "$clinc" = /usr/local/cuda/include ]; then
    # only CL/ from CUDA's folder: the rest of it must not shadow the system headers
    mkdir -p "$TMP/include" && ln -sf "$clinc/CL" "$TMP/include/CL"
    export C_INCLUDE_PATH="${C_INCLUDE_PATH:+$C_INCLUDE_PATH:}$TMP/include"
fi
for b in ${SKIP//,/ }; do WHY[$b]="--skip $b"; done
BACKENDS="cpu"
for b in gl vk cl; do
    if [ -z "${WHY[$b]:-}" ]; then BACKENDS="$BACKENDS $b"; else note "$b: not built: ${WHY[$b]}"; fi
done

MAKEVARS=(BUILD="$BUILD_DIR" RAD_GL_NO_EGL=$((1 - GL_EGL)))
build_with() { # build_with "cpu gl ..." -> 0 when the library, CLI and tests built
    step "build [$1]" 300 "$OUT/build.log" make --no-print-directory -j"$JOBS" "${MAKEVARS[@]}" BACKENDS="$1" \
        "$BUILD_DIR/rad" "$BUILD_DIR/tests/test_conformance" "$BUILD_DIR/tests/test_gl_frame"
}
if ! command -v make >/dev/null 2>&1 || ! command -v cc >/dev/null 2>&1; then
    note "build: no make or cc on this machine: nothing can be built"
    printf 'build\tfailed\t127\t0\n' >> "$STEPS"
    BACKENDS=""
elif [ "$NO_BUILD" = 1 ]; then
    built=$(make --no-print-directory -s BUILD="$BUILD_DIR" print-backends 2>/dev/null)
    BACKENDS=$(for b in $built; do [ -n "${WHY[$b]:-}" ] || echo "$b"; done | paste -sd' ')
    printf 'build\tok\t0\t0\n' >> "$STEPS"
    note "build: --no-build, using $BUILD_DIR ($BACKENDS)"
elif ! build_with "$BACKENDS"; then
    # one backend's build failing must not cost the others: the CPU with each in turn
    ok="cpu"
    for b in $BACKENDS; do
        [ "$b" = cpu ] && continue
        if build_with "cpu $b"; then ok="$ok $b"; else WHY[$b]="build failed (build.log)"; note "$b: build failed"; fi
    done
    BACKENDS=$ok
    build_with "$BACKENDS" || { note "build: failed even with [$BACKENDS]"; BACKENDS=""; }
fi
echo "backends built: ${BACKENDS:-none}" >> "$ENVLOG"
for b in gl vk cl; do [ -n "${WHY[$b]:-}" ] && echo "skip $b: ${WHY[$b]}" >> "$ENVLOG"; done
has() { case " $BACKENDS " in *" $1 "*) return 0 ;; esac; return 1; }

# ------------------------------------------------------------------ conformance
CONF=$OUT/conformance.log
# the conformance runs leave the timings at least a third of the budget (a hung driver must
# not take it all); on a GPU each takes seconds, on llvmpipe half a minute
STEP_END=$((DEADLINE - TOTAL / 3))
if [ -n "$BACKENDS" ]; then
    nongl=$(echo "$BACKENDS" | tr ' ' '\n' | grep -v '^gl$' | paste -sd' ')
    RAD_TEST_BACKENDS="$nongl" step "conformance [$nongl]" 180 "$CONF" "$BUILD_DIR/tests/test_conformance"
    if has gl; then
        # the GL backend once per context path: EGL (the GPU) and, where Mesa has it, OSMesa
        ctxs=""
        [ "$GL_EGL" = 1 ] && ctxs="egl"
        ldconfig -p 2>/dev/null | grep -q 'libOSMesa\.so' && ctxs="$ctxs osmesa"
        for c in $ctxs; do
            RAD_TEST_BACKENDS=gl RAD_GL_CONTEXT=$c step "conformance [gl $c]" 150 "$CONF" "$BUILD_DIR/tests/test_conformance"
            RAD_GL_CONTEXT=$c step "gl frame [gl $c]" 90 "$CONF" "$BUILD_DIR/tests/test_gl_frame"
        done
        case "$ctxs" in *osmesa*) ;; *) echo "=== conformance [gl osmesa]: not run, no libOSMesa on this machine" >> "$CONF" ;; esac
    fi
fi

# ------------------------------------------------------------------ timings
# One `rad bench` per size, smallest first: a size that runs out of time costs only itself.
# Synthetic S (tools/bench/synthetic.c), naive k = 8, float S and BC1 with the default
# setting on every backend built; GL through EGL so that its rows are the GPU's.
BLOG=$OUT/bench.log
unset STEP_END
if [ -n "$BACKENDS" ]; then
    bl=$(echo "$BACKENDS" | tr ' ' ',')
    [ "$GL_EGL" = 1 ] && export RAD_GL_CONTEXT=egl
    for n in ${SIZES//,/ }; do
        budget=$(($(left) - 20))
        [ "$budget" -lt 1 ] && budget=1
        step "bench n=$n" 600 "$BLOG" "$BUILD_DIR/rad" bench --synthetic "$n" --sweep none --bounces 8 \
            --backends "$bl" --repeat "$REPEAT" --budget "$budget" --json="$TMP/bench-$n.json"
    done
fi

# ------------------------------------------------------------------ report
printf 'total\tok\t0\t%s\n' "$(($(date +%s) - START))" >> "$STEPS"
if command -v python3 >/dev/null 2>&1; then
    python3 "$ROOT/scripts/gpu-report.py" --out "$OUT" --steps "$STEPS" --tmp "$TMP" --sizes "$SIZES" \
        --backends "$BACKENDS" --quick "$QUICK" --budget "$TOTAL" \
        --skips "$(for b in gl vk cl; do [ -n "${WHY[$b]:-}" ] && printf '%s=%s\n' "$b" "${WHY[$b]}"; done)" \
        || note "report: gpu-report.py failed"
else
    note "report: no python3: gpu-check.json and gpu-check.md not written (the logs hold the results)"
    cat "$TMP"/bench-*.json > "$OUT/bench.json" 2>/dev/null
fi
note "done in $(($(date +%s) - START)) s: $OUT"
[ -f "$OUT/gpu-check.md" ] && sed -n '1,60p' "$OUT/gpu-check.md"
[ -n "$BACKENDS" ] || exit 1
awk -F'\t' '($1 ~ /^(conformance|gl frame)/) && $2 != "ok" {bad = 1} END {exit bad}' "$STEPS"
