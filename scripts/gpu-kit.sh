#!/usr/bin/env bash
# scripts/gpu-kit.sh DIR - what a GPU machine without -dev packages or network needs to build the
# GPU backends, gathered here from this machine's Debian packages (libgl-dev, libegl-dev,
# libvulkan-dev, glslang-tools, opencl-headers, ocl-icd-libopencl1, libglvnd0):
#   DIR/include  GL/glcorearb.h, KHR/, EGL/, vulkan/*.h, vk_video/, CL/   (headers only)
#   DIR/bin      glslangValidator (statically linked with glslang: it runs on any x86-64 glibc)
#   DIR/lib      the loaders libvulkan.so.1, libOpenCL.so.1, libEGL.so.1 (+ libGLdispatch.so.0,
#                libOpenGL.so.0); scripts/gpu-check.sh uses one only where the machine has none
# About 10 MiB. Then: scripts/gpu-check.sh --kit DIR OUT on the GPU machine (for this workplace's
# device tool: DIR inside the repo, ignored by git, named in `carry`; docs/results.md).
set -eu
DIR=${1:?usage: scripts/gpu-kit.sh DIR}
mkdir -p "$DIR/include/GL" "$DIR/include/vulkan" "$DIR/bin" "$DIR/lib"
missing=""
copy() { # copy SRC DEST: a file or folder that must exist here
    if [ -e "$1" ]; then cp -rL "$1" "$2"; else missing="$missing $1"; fi
}
copy /usr/include/GL/glcorearb.h "$DIR/include/GL/"
copy /usr/include/KHR "$DIR/include/"
copy /usr/include/EGL "$DIR/include/"
copy /usr/include/CL "$DIR/include/"
copy /usr/include/vk_video "$DIR/include/"
# vulkan/: the C headers only (the C++ ones are most of its 12 MiB)
for f in /usr/include/vulkan/*.h; do copy "$f" "$DIR/include/vulkan/"; done
g=$(command -v glslangValidator || true)
[ -n "$g" ] && cp -L "$g" "$DIR/bin/" || missing="$missing glslangValidator"
for so in libvulkan.so.1 libOpenCL.so.1 libEGL.so.1 libGLdispatch.so.0 libOpenGL.so.0; do
    p=$(ldconfig -p | awk -v s="$so" '$1 == s && /x86-64/ {print $NF; exit}')
    if [ -n "$p" ]; then cp -L "$p" "$DIR/lib/$so"; else missing="$missing $so"; fi
done
if [ -n "$missing" ]; then
    echo "gpu-kit: missing here:$missing (sudo apt-get install libgl-dev libegl-dev libvulkan-dev glslang-tools opencl-headers ocl-icd-libopencl1)" >&2
fi
echo "gpu-kit: $(du -sh "$DIR" | cut -f1) in $DIR"
