# backends/gl/backend.mk - the OpenGL 4.3 compute backend (the Makefile reads every backend.mk
# and uses those in BACKENDS). libEGL and libOSMesa are opened at run time (dlopen), so neither
# is a link-time dependency and a machine with only one of them works. Only headers are needed
# to build: GL/glcorearb.h, and EGL/egl.h + EGL/eglext.h for the EGL path (compiled out without
# them).
#   RAD_GL_NO_EGL=1 / RAD_GL_NO_OSMESA=1   compile a context path out (to test the other one)
#   RAD_GL_CONTEXT=auto|egl|osmesa (environment, at run time): which context path to try
# Detected when GL/glcorearb.h is there with OSMesa or the EGL headers: a GPU machine with EGL and
# no OSMesa builds the backend too (scripts/gpu-check.sh).
RAD_GL_HAVE_EGL_HEADERS := $(shell test -f /usr/include/EGL/egl.h -a -f /usr/include/EGL/eglext.h && echo 1 || echo 0)
HAVE_GL ?= $(shell test -f /usr/include/GL/glcorearb.h && { pkg-config --exists osmesa 2>/dev/null || test $(RAD_GL_HAVE_EGL_HEADERS) = 1; } && echo 1 || echo 0)
DEBIAN_PACKAGES_gl := libosmesa6-dev libgl-dev libegl-dev
RAD_GL_NO_EGL ?= $(if $(filter 1,$(RAD_GL_HAVE_EGL_HEADERS)),0,1)
RAD_GL_NO_OSMESA ?= 0
BACKEND_CFLAGS_gl := $(if $(filter 1,$(RAD_GL_NO_EGL)),-DRAD__GL_NO_EGL=1) $(if $(filter 1,$(RAD_GL_NO_OSMESA)),-DRAD__GL_NO_OSMESA=1)
BACKEND_LIBS_gl := -ldl
