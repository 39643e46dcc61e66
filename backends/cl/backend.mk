# backends/cl/backend.mk - the OpenCL backend (read by the Makefile when "cl" is in BACKENDS).
# OpenCL 1.2 host API through the ICD loader (pkg-config OpenCL, else plain -lOpenCL).
# The kernels in backends/cl/kernels.cl are embedded as an array of string literals, one per
# source line (clCreateProgramWithSource takes such an array; one long literal would trip
# -pedantic's 4095-character limit), so nothing is read from disk at run time.

BACKEND_CFLAGS_cl := $(shell pkg-config --cflags OpenCL 2>/dev/null)
BACKEND_LIBS += $(shell pkg-config --libs OpenCL 2>/dev/null || echo -lOpenCL)
BACKEND_GEN += $(BUILD)/gen/cl/rad_cl_kernels.h

$(BUILD)/gen/cl/rad_cl_kernels.h: backends/cl/kernels.cl backends/cl/backend.mk
	@mkdir -p $(dir $@)
	{ echo '/* generated from backends/cl/kernels.cl by backends/cl/backend.mk - do not edit */'; \
	  echo 'static const char *const rad__cl_source[] = {'; \
	  sed -e 's/\\/\\\\/g' -e 's/"/\\"/g' -e 's/^/    "/' -e 's/$$/\\n",/' $<; \
	  echo '};'; } > $@.tmp
	mv $@.tmp $@
