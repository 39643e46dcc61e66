# backends/cl/backend.mk - the OpenCL backend (the Makefile reads every backend.mk and uses the
# flags of those in BACKENDS). OpenCL 1.2 host API through the ICD loader (pkg-config OpenCL, else
# plain -lOpenCL); PoCL runs it on the CPU.
# The kernels in backends/cl/kernels.cl are embedded as an array of string literals, one per
# source line (clCreateProgramWithSource takes such an array; one long literal would trip
# -pedantic's 4095-character limit), so nothing is read from disk at run time.

HAVE_CL ?= $(shell pkg-config --exists OpenCL 2>/dev/null && test -f /usr/include/CL/cl.h && echo 1 || echo 0)
DEBIAN_PACKAGES_cl := ocl-icd-opencl-dev opencl-headers pocl-opencl-icd
BACKEND_CFLAGS_cl = $(shell pkg-config --cflags OpenCL 2>/dev/null)
BACKEND_LIBS_cl = $(shell pkg-config --libs OpenCL 2>/dev/null || echo -lOpenCL)
BACKEND_GEN_cl := $(BUILD)/gen/cl/rad_cl_kernels.h

$(BUILD)/gen/cl/rad_cl_kernels.h: backends/cl/kernels.cl backends/cl/backend.mk
	@mkdir -p $(dir $@)
	{ echo '/* generated from backends/cl/kernels.cl by backends/cl/backend.mk - do not edit */'; \
	  echo 'static const char *const rad__cl_source[] = {'; \
	  sed -e 's/\\/\\\\/g' -e 's/"/\\"/g' -e 's/^/    "/' -e 's/$$/\\n",/' $<; \
	  echo '};'; } > $@.tmp
	mv $@.tmp $@
