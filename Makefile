# rad - GNU make build. `make demo` and `make test` are all a user types.
#
#   make            build build/librad.a, build/rad and the tests
#   make demo       install missing Debian packages, build, bake + relight the Cornell box
#   make test       install missing Debian packages, build, run every test
#   make test SAN=1 the same with AddressSanitizer + UndefinedBehaviorSanitizer
#
# Optional dependencies are detected with pkg-config (or a header check) and can be forced:
#   HAVE_EMBREE=0|1  HAVE_BLAS=0|1  HAVE_STB=0|1
#   HAVE_GL=0|1 (OSMesa/EGL)  HAVE_VK=0|1 (Vulkan + glslangValidator)  HAVE_CL=0|1 (OpenCL ICD)
#   or the whole list at once: BACKENDS="cpu gl vk cl"

CC ?= cc
SAN ?= 0
OPT ?= -O2
ifeq ($(SAN),1)
BUILD ?= build/san
SANFLAGS := -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
else
BUILD ?= build
SANFLAGS :=
endif

# ---------------------------------------------------------------- detection
HAVE_EMBREE ?= $(shell (pkg-config --exists embree3 2>/dev/null || test -f /usr/include/embree3/rtcore.h) && echo 1 || echo 0)
HAVE_BLAS ?= $(shell pkg-config --exists openblas lapacke 2>/dev/null && echo 1 || echo 0)
HAVE_STB ?= $(shell test -f /usr/include/stb/stb_image_write.h && echo 1 || echo 0)
HAVE_GL ?= $(shell pkg-config --exists osmesa 2>/dev/null && test -f /usr/include/GL/glcorearb.h && echo 1 || echo 0)
HAVE_VK ?= $(shell pkg-config --exists vulkan 2>/dev/null && command -v glslangValidator >/dev/null 2>&1 && echo 1 || echo 0)
HAVE_CL ?= $(shell pkg-config --exists OpenCL 2>/dev/null && test -f /usr/include/CL/cl.h && echo 1 || echo 0)
BACKENDS ?= cpu $(if $(filter 1,$(HAVE_GL)),gl) $(if $(filter 1,$(HAVE_VK)),vk) $(if $(filter 1,$(HAVE_CL)),cl)

EMBREE_LIBS := $(shell pkg-config --libs embree3 2>/dev/null || echo -lembree3)
BLAS_CFLAGS := $(shell pkg-config --cflags openblas lapacke 2>/dev/null)
BLAS_LIBS := $(shell pkg-config --libs lapacke openblas 2>/dev/null)

WARN := -Wall -Wextra -Werror
CORE_CFLAGS := -std=c99 $(WARN) -pedantic $(OPT) -g $(SANFLAGS) -Irad
TOOL_CFLAGS := -std=c99 $(WARN) $(OPT) -g $(SANFLAGS) -D_POSIX_C_SOURCE=200809L -Irad -Ibackends -Iext/embree -Itools
LDFLAGS += $(SANFLAGS)
LDLIBS := -lm -lpthread

DEFS :=
ifeq ($(HAVE_BLAS),1)
DEFS += -DRAD_HAVE_BLAS=1
CORE_CFLAGS += $(BLAS_CFLAGS)
LDLIBS += $(BLAS_LIBS)
endif
ifeq ($(HAVE_EMBREE),1)
DEFS += -DRAD_HAVE_EMBREE=1
LDLIBS += $(EMBREE_LIBS)
endif
ifeq ($(HAVE_STB),1)
DEFS += -DRAD_HAVE_STB=1
endif
DEFS += $(foreach b,$(BACKENDS),-DRAD_WITH_$(shell echo $(b) | tr a-z A-Z)=1)

# Each GPU backend brings its own flags, libraries and generated sources in
# backends/<name>/backend.mk (read only when the backend is in BACKENDS).
BACKEND_LIBS :=
BACKEND_GEN :=
include $(foreach b,$(filter-out cpu,$(BACKENDS)),$(wildcard backends/$(b)/backend.mk))
LDLIBS += $(BACKEND_LIBS)

# ---------------------------------------------------------------- sources
CORE_SRC := $(wildcard rad/*.c)
BACKEND_SRC := backends/backends.c backends/tiles.c $(foreach b,$(BACKENDS),$(wildcard backends/$(b)/*.c))
EXT_SRC :=
ifeq ($(HAVE_EMBREE),1)
EXT_SRC += $(wildcard ext/embree/*.c)
endif
TOOL_SRC := $(filter-out tools/main.c tools/embed.c,$(wildcard tools/*.c))
TEST_SRC := $(wildcard tests/test_*.c tests/*/test_*.c)
TEST_SH := $(wildcard tests/test_*.sh tests/*/test_*.sh)

CORE_OBJ := $(CORE_SRC:%.c=$(BUILD)/obj/%.o)
BACKEND_OBJ := $(BACKEND_SRC:%.c=$(BUILD)/obj/%.o)
EXT_OBJ := $(EXT_SRC:%.c=$(BUILD)/obj/%.o)
TOOL_OBJ := $(TOOL_SRC:%.c=$(BUILD)/obj/%.o) $(BUILD)/obj/cornell_data.o
TEST_BIN := $(foreach t,$(TEST_SRC),$(BUILD)/tests/$(basename $(notdir $(t)))) \
            $(foreach t,$(TEST_SH),$(BUILD)/tests/$(notdir $(t)))

LIB := $(BUILD)/librad.a
TOOLLIB := $(BUILD)/libradtools.a

# Objects depend on the configuration: after `make deps` installs Embree or a GPU package
# (or after HAVE_x=0), everything is rebuilt rather than linked from stale objects.
CONFIG_STAMP := $(BUILD)/config.flags
CONFIG_LINE := $(CC) SAN=$(SAN) $(OPT) $(strip $(BACKENDS)) E$(HAVE_EMBREE) B$(HAVE_BLAS) S$(HAVE_STB)
ifeq ($(filter clean deps,$(MAKECMDGOALS)),)
$(shell mkdir -p $(BUILD) && { test "`cat $(CONFIG_STAMP) 2>/dev/null`" = "$(CONFIG_LINE)" || echo "$(CONFIG_LINE)" > $(CONFIG_STAMP); })
endif
CLI := $(BUILD)/rad

.PHONY: all build-all deps demo test test-run bench clean config valgrind
all: build-all

build-all: config $(LIB) $(CLI) $(TEST_BIN)

config:
	@echo "rad build: CC=$(CC) SAN=$(SAN) BACKENDS=\"$(strip $(BACKENDS))\" HAVE_EMBREE=$(HAVE_EMBREE) HAVE_BLAS=$(HAVE_BLAS) HAVE_STB=$(HAVE_STB)"

deps:
	@bash scripts/install-deps.sh

# The user-facing entry points install what is missing first, then build in a fresh make
# so that detection sees the newly installed packages.
demo: deps
	@$(MAKE) --no-print-directory build-all
	@mkdir -p $(BUILD)/demo
	$(CLI) demo --out $(BUILD)/demo

test: deps
	@$(MAKE) --no-print-directory build-all
	@$(MAKE) --no-print-directory test-run

test-run:
	@LSAN_OPTIONS=suppressions=$(CURDIR)/tests/lsan.supp:print_suppressions=0 \
	    RAD_CLI=$(CLI) RAD_BUILD=$(BUILD) RAD_CC=$(CC) bash scripts/run-tests.sh $(BUILD)/tests

# One run of the demo (small) under valgrind memcheck: any error or leaked block fails it.
valgrind: deps
	@$(MAKE) --no-print-directory build-all
	@mkdir -p $(BUILD)/valgrind
	valgrind --leak-check=full --show-leak-kinds=definite,indirect --errors-for-leak-kinds=definite,indirect \
	    --error-exitcode=3 $(CLI) demo --patches 300 --spp 1 --out $(BUILD)/valgrind --quiet

clean:
	rm -rf build

# ---------------------------------------------------------------- rules
$(BUILD)/obj/rad/%.o: rad/%.c rad/rad.h rad/internal.h $(CONFIG_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(CORE_CFLAGS) $(DEFS) -c $< -o $@

$(BUILD)/obj/backends/%.o: backends/%.c rad/rad.h rad/internal.h $(CONFIG_STAMP) $(wildcard backends/*.h backends/*/*.h) $(BACKEND_GEN)
	@mkdir -p $(dir $@)
	$(CC) $(CORE_CFLAGS) -Ibackends -I$(BUILD)/gen $(BACKEND_CFLAGS_$(firstword $(subst /, ,$*))) $(DEFS) -c $< -o $@

# The AVX2 kernel is built for AVX2 + FMA and only called when the CPU has them.
SIMD_FLAGS ?= $(shell echo | $(CC) -mavx2 -mfma -E - >/dev/null 2>&1 && echo -mavx2 -mfma)
$(BUILD)/obj/backends/cpu/cpu_avx2.o: backends/cpu/cpu_avx2.c backends/cpu/cpu_kernels.h $(CONFIG_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(CORE_CFLAGS) $(SIMD_FLAGS) -Ibackends $(DEFS) -c $< -o $@

# Embree's headers are not -pedantic clean; the extension is C99 otherwise.
$(BUILD)/obj/ext/%.o: ext/%.c rad/rad.h rad/internal.h $(wildcard ext/*/*.h) $(CONFIG_STAMP)
	@mkdir -p $(dir $@)
	$(CC) -std=c99 $(WARN) $(OPT) -g $(SANFLAGS) -Irad $(DEFS) -c $< -o $@

# stb_image_write is third-party: compiled on its own, warnings off.
$(BUILD)/obj/tools/stb_impl.o: tools/stb_impl.c $(CONFIG_STAMP)
	@mkdir -p $(dir $@)
	$(CC) -std=c99 $(OPT) -g $(SANFLAGS) $(DEFS) -w -c $< -o $@

$(BUILD)/obj/tools/%.o: tools/%.c rad/rad.h $(wildcard tools/*.h) $(CONFIG_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(TOOL_CFLAGS) $(DEFS) -c $< -o $@

# The built-in Cornell box: OBJ + MTL text embedded as C strings.
$(BUILD)/embed: tools/embed.c
	@mkdir -p $(dir $@)
	$(CC) -std=c99 $(WARN) -O1 $< -o $@

$(BUILD)/gen/cornell_data.c: $(BUILD)/embed scenes/cornell_box/cornell_box_holed_ceiling.obj scenes/cornell_box/cornell_box.mtl
	@mkdir -p $(dir $@)
	$(BUILD)/embed rad_cornell_obj scenes/cornell_box/cornell_box_holed_ceiling.obj rad_cornell_mtl scenes/cornell_box/cornell_box.mtl > $@

$(BUILD)/obj/cornell_data.o: $(BUILD)/gen/cornell_data.c
	$(CC) -std=c99 $(WARN) $(OPT) -c $< -o $@

$(LIB): $(CORE_OBJ) $(BACKEND_OBJ) $(EXT_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@
	ar rcs $@ $^

$(TOOLLIB): $(TOOL_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@
	ar rcs $@ $^

$(CLI): $(BUILD)/obj/tools/main.o $(TOOLLIB) $(LIB)
	$(CC) $(LDFLAGS) $^ $(LDLIBS) -o $@

# Test programs live in tests/ or one folder below (tests/numerics/, tests/bad/, ...);
# each builds to build/tests/<name>. Scripts are copied there and run from the repo root.
vpath test_%.c tests $(wildcard tests/*/)
vpath test_%.sh tests $(wildcard tests/*/)
$(BUILD)/tests/test_%: test_%.c tests/test.h $(TOOLLIB) $(LIB) $(CONFIG_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(TOOL_CFLAGS) $(DEFS) -Itests $< $(TOOLLIB) $(LIB) $(LDFLAGS) $(LDLIBS) -o $@

$(BUILD)/tests/test_%.sh: test_%.sh
	@mkdir -p $(dir $@)
	cp $< $@
	chmod +x $@

# ---------------------------------------------------------------- experiments (not in librad.a)
#   experiments/experiments.mk: build/libradexp.a and its tests in build/tests/
include experiments/experiments.mk

# ---------------------------------------------------------------- fuzzing (clang libFuzzer)
#   make fuzz FUZZ_SECONDS=N   (tests/fuzz/fuzz.mk; make fuzz-quick is the CI variant)
include tests/fuzz/fuzz.mk

# ---------------------------------------------------------------- benchmarks
#   make bench (full, < 15 min), make bench-quick (CI smoke test, < 2 min): scripts/bench.mk
-include scripts/bench.mk
