# rad - GNU make build. `make demo` and `make test` are all a user types.
#
#   make            build build/librad.a, build/rad and the tests
#   make demo       install missing Debian packages, build, bake + relight the Cornell box, its
#                   lightmap, and irradiance probes in it (build/demo/probes.png)
#   make test       install missing Debian packages, build, run every test
#   make test SAN=1 the same with AddressSanitizer + UndefinedBehaviorSanitizer
#   make install    PREFIX=/usr/local (DESTDIR=...): rad.h, librad.a, librad.so, rad.pc
#   make clean      removes $(BUILD) (build/ by default)
#
# Optional dependencies are detected with pkg-config (or a header check) and can be forced:
#   HAVE_EMBREE=0|1  HAVE_BLAS=0|1  HAVE_STB=0|1
#   HAVE_GL=0|1 (OSMesa/EGL)  HAVE_VK=0|1 (Vulkan + glslangValidator)  HAVE_CL=0|1 (OpenCL ICD)
#   (each backend's HAVE_<NAME> is detected in its backends/<name>/backend.mk)
#   or the whole list at once: BACKENDS="cpu gl vk cl"

# Plain `make` builds everything: the backend.mk and fuzz.mk includes below define rules of
# their own, so the default goal is fixed here rather than left to the first rule.
.DEFAULT_GOAL := all

CC ?= cc
SAN ?= 0
OPT ?= -O2
ifeq ($(SAN),1)
BUILD ?= build/san
SANFLAGS := -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
# linked into every program: libraries stay loaded, so LSan sees what their globals hold
SAN_KEEP := $(BUILD)/obj/tests/san_keep_loaded.o
else
BUILD ?= build
SANFLAGS :=
endif

# ---------------------------------------------------------------- detection
HAVE_EMBREE ?= $(shell (pkg-config --exists embree3 2>/dev/null || test -f /usr/include/embree3/rtcore.h) && echo 1 || echo 0)
HAVE_BLAS ?= $(shell pkg-config --exists openblas lapacke 2>/dev/null && echo 1 || echo 0)
HAVE_STB ?= $(shell test -f /usr/include/stb/stb_image_write.h && echo 1 || echo 0)

# Backends: every backends/<name>/backend.mk sets HAVE_<NAME> (its detection), DEBIAN_PACKAGES_<name>
# (read by scripts/install-deps.sh), and BACKEND_CFLAGS_<name>, BACKEND_LIBS_<name> and
# BACKEND_GEN_<name> (generated sources) with their rules; those of the backends in BACKENDS are
# used. A new backend is a new folder: nothing to add here. The CPU backend comes first.
BACKEND_ALL := cpu $(filter-out cpu,$(sort $(patsubst backends/%/backend.mk,%,$(wildcard backends/*/backend.mk))))
include $(foreach b,$(BACKEND_ALL),backends/$(b)/backend.mk)
BACKENDS ?= $(foreach b,$(BACKEND_ALL),$(if $(filter 1,$(HAVE_$(shell echo $(b) | tr a-z A-Z))),$(b)))
BACKENDS := $(strip $(BACKENDS))

EMBREE_LIBS := $(shell pkg-config --libs embree3 2>/dev/null || echo -lembree3)
BLAS_CFLAGS := $(shell pkg-config --cflags openblas lapacke 2>/dev/null)
BLAS_LIBS := $(shell pkg-config --libs lapacke openblas 2>/dev/null)

WARN := -Wall -Wextra -Werror
# Header dependencies: every object (and test program) gets a .d file of the headers it read.
DEPFLAGS := -MMD -MP
# -fPIC: the same objects make librad.a and librad.so (`make install`).
CORE_CFLAGS := -std=c99 $(WARN) -pedantic $(OPT) -g -fPIC $(SANFLAGS) $(DEPFLAGS) -Irad
TOOL_CFLAGS := -std=c99 $(WARN) $(OPT) -g $(SANFLAGS) $(DEPFLAGS) -D_POSIX_C_SOURCE=200809L -Irad -Ibackends -Iext/embree -Itools/lib -Itools/cli -Itools/bench
LDFLAGS += $(SANFLAGS)
LDLIBS := -lm -lpthread

DEFS :=
ifeq ($(HAVE_BLAS),1)
DEFS += -DRAD_HAVE_BLAS=1
CORE_CFLAGS += $(BLAS_CFLAGS)
# rad bench and rad demo call cblas_sgemv/sgemm as a peer baseline (tools/bench/blas.c).
TOOL_CFLAGS += $(BLAS_CFLAGS)
LDLIBS += $(BLAS_LIBS)
endif
ifeq ($(HAVE_EMBREE),1)
DEFS += -DRAD_HAVE_EMBREE=1
LDLIBS += $(EMBREE_LIBS)
endif
ifeq ($(HAVE_STB),1)
DEFS += -DRAD_HAVE_STB=1
endif
# RAD_WITH_<NAME>=1 compiles a backend in; the CPU backend is in by default (RAD_WITH_CPU=0: out).
DEFS += $(foreach b,$(BACKENDS),-DRAD_WITH_$(shell echo $(b) | tr a-z A-Z)=1) $(if $(filter cpu,$(BACKENDS)),,-DRAD_WITH_CPU=0)
BACKEND_LIBS := $(foreach b,$(BACKENDS),$(BACKEND_LIBS_$(b)))
BACKEND_GEN := $(foreach b,$(BACKENDS),$(BACKEND_GEN_$(b)))
LDLIBS += $(BACKEND_LIBS)

# ---------------------------------------------------------------- sources
CORE_SRC := $(wildcard rad/*.c)
BACKEND_SRC := $(wildcard backends/*.c) $(foreach b,$(BACKENDS),$(wildcard backends/$(b)/*.c))
EXT_SRC :=
ifeq ($(HAVE_EMBREE),1)
EXT_SRC += $(wildcard ext/embree/*.c)
endif
# tools/: lib/ (tool library), cli/ (the commands; main.c is the program), bench/ (rad bench).
# libradtools.a holds all of it but main.c (tests call commands too); embed.c is a build tool.
TOOL_SRC := $(filter-out tools/cli/main.c tools/lib/embed.c,$(wildcard tools/*/*.c))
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
CONFIG_LINE := $(CC) SAN=$(SAN) $(strip $(BACKENDS)) E$(HAVE_EMBREE) B$(HAVE_BLAS) S$(HAVE_STB) $(CORE_CFLAGS) $(TOOL_CFLAGS)
ifeq ($(filter clean deps,$(MAKECMDGOALS)),)
$(shell mkdir -p $(BUILD) && { test "`cat $(CONFIG_STAMP) 2>/dev/null`" = "$(CONFIG_LINE)" || echo "$(CONFIG_LINE)" > $(CONFIG_STAMP); })
endif
CLI := $(BUILD)/rad

.PHONY: all build-all deps demo test test-run bench clean config valgrind install shared print-backends
all: build-all

build-all: config $(LIB) $(CLI) $(TEST_BIN)

print-backends:
	@echo $(BACKENDS)

config:
	@echo "rad build: CC=$(CC) SAN=$(SAN) BACKENDS=\"$(strip $(BACKENDS))\" HAVE_EMBREE=$(HAVE_EMBREE) HAVE_BLAS=$(HAVE_BLAS) HAVE_STB=$(HAVE_STB)"

deps:
	@bash scripts/install-deps.sh

# The probe picture of `make demo` (docs/probes.md): irradiance probes in the Cornell box drawn as
# spheres shaded by their SH (and the direct light).
DEMO_PROBES := --probe 278,274.4,279.6 --probe 130,350,150 --probe 430,120,150 --probe 150,250,420 \
    --probe 400,450,450 --probe 150,80,420

# The user-facing entry points install what is missing first, then build in a fresh make
# so that detection sees the newly installed packages.
demo: deps
	@$(MAKE) --no-print-directory build-all
	@mkdir -p $(BUILD)/demo
	$(CLI) demo --out $(BUILD)/demo
	$(CLI) relight $(BUILD)/demo/cornell.radb --lightmap $(BUILD)/demo/lightmap_cornell.png --lightmap-size 512
	$(CLI) relight $(BUILD)/demo/cornell.radb --lightmap $(BUILD)/demo/lightmap_cornell.hdr --lightmap-size 512
	$(CLI) relight $(BUILD)/demo/cornell.radb $(DEMO_PROBES) --probe-basis sh2 --probe-spheres 40 \
	    --image $(BUILD)/demo/probes.png

test: deps
	@$(MAKE) --no-print-directory build-all
	@$(MAKE) --no-print-directory test-run

test-run:
	@LSAN_OPTIONS=suppressions=$(CURDIR)/tests/lsan.supp:print_suppressions=0 \
	    RAD_CLI=$(CLI) RAD_BUILD=$(BUILD) RAD_CC=$(CC) RAD_BACKENDS="$(BACKENDS)" RAD_SAN=$(SAN) RAD_SANFLAGS="$(SANFLAGS)" bash scripts/run-tests.sh $(BUILD)/tests

# One run of the demo (small) under valgrind memcheck: any error or leaked block fails it.
valgrind: deps
	@$(MAKE) --no-print-directory build-all
	@mkdir -p $(BUILD)/valgrind
	valgrind --leak-check=full --show-leak-kinds=definite,indirect --errors-for-leak-kinds=definite,indirect \
	    --error-exitcode=3 $(CLI) demo --patches 300 --spp 1 --out $(BUILD)/valgrind --quiet

clean:
	rm -rf $(BUILD)

# ---------------------------------------------------------------- install
#   make install [PREFIX=/usr/local] [DESTDIR=]   headers, librad.a, librad.so, rad.pc, the CLI
PREFIX ?= /usr/local
LIBDIR ?= $(PREFIX)/lib
INCLUDEDIR ?= $(PREFIX)/include
RAD_VERSION := $(shell sed -n 's/^\#define RAD_VERSION_\(MAJOR\|MINOR\|PATCH\) \([0-9]*\).*/\2/p' rad/rad.h | paste -sd.)
RAD_SOMAJOR := $(firstword $(subst ., ,$(RAD_VERSION)))
SHLIB := $(BUILD)/librad.so.$(RAD_VERSION)
INSTALL_HEADERS := rad/rad.h $(if $(filter gl,$(BACKENDS)),backends/gl/rad_gl.h)

shared: $(SHLIB)

$(SHLIB): $(CORE_OBJ) $(BACKEND_OBJ) $(EXT_OBJ)
	$(CC) -shared -Wl,-soname,librad.so.$(RAD_SOMAJOR) $(LDFLAGS) $^ $(LDLIBS) -o $@

# rad.pc is written at install time: it holds PREFIX, which may differ from one install to the next.
install: $(LIB) $(SHLIB) $(CLI)
	install -d $(DESTDIR)$(INCLUDEDIR) $(DESTDIR)$(LIBDIR)/pkgconfig $(DESTDIR)$(PREFIX)/bin
	install -m 644 $(INSTALL_HEADERS) $(DESTDIR)$(INCLUDEDIR)/
	install -m 644 $(LIB) $(DESTDIR)$(LIBDIR)/
	install -m 755 $(SHLIB) $(DESTDIR)$(LIBDIR)/
	ln -sf librad.so.$(RAD_VERSION) $(DESTDIR)$(LIBDIR)/librad.so.$(RAD_SOMAJOR)
	ln -sf librad.so.$(RAD_SOMAJOR) $(DESTDIR)$(LIBDIR)/librad.so
	@printf '%s\n' 'prefix=$(PREFIX)' 'libdir=$(LIBDIR)' 'includedir=$(INCLUDEDIR)' '' \
	    'Name: rad' 'Description: real-time radiosity with a precomputed, compressed transfer matrix' \
	    'Version: $(RAD_VERSION)' 'Cflags: -I$${includedir}' 'Libs: -L$${libdir} -lrad' \
	    'Libs.private: $(strip $(LDLIBS))' > $(DESTDIR)$(LIBDIR)/pkgconfig/rad.pc
	install -m 755 $(CLI) $(DESTDIR)$(PREFIX)/bin/

# ---------------------------------------------------------------- rules
$(BUILD)/obj/rad/%.o: rad/%.c rad/rad.h rad/internal.h $(CONFIG_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(CORE_CFLAGS) $(DEFS) -c $< -o $@

$(BUILD)/obj/backends/%.o: backends/%.c rad/rad.h rad/internal.h $(CONFIG_STAMP) $(wildcard backends/*.h backends/*/*.h) $(BACKEND_GEN)
	@mkdir -p $(dir $@)
	$(CC) $(CORE_CFLAGS) -Ibackends -I$(BUILD)/gen $(BACKEND_CFLAGS_$(firstword $(subst /, ,$*))) $(DEFS) -c $< -o $@

# Embree's headers are not -pedantic clean; the extension is C99 otherwise.
$(BUILD)/obj/ext/%.o: ext/%.c rad/rad.h rad/internal.h $(wildcard ext/*/*.h) $(CONFIG_STAMP)
	@mkdir -p $(dir $@)
	$(CC) -std=c99 $(WARN) $(OPT) -g -fPIC $(SANFLAGS) $(DEPFLAGS) -Irad $(DEFS) -c $< -o $@

# stb_image_write is third-party: compiled on its own, warnings off.
$(BUILD)/obj/tools/lib/stb_impl.o: tools/lib/stb_impl.c $(CONFIG_STAMP)
	@mkdir -p $(dir $@)
	$(CC) -std=c99 $(OPT) -g $(SANFLAGS) $(DEPFLAGS) $(DEFS) -w -c $< -o $@

$(BUILD)/obj/tools/%.o: tools/%.c rad/rad.h $(wildcard tools/*/*.h) $(CONFIG_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(TOOL_CFLAGS) $(DEFS) -c $< -o $@

# The built-in Cornell box: OBJ + MTL text embedded as C strings.
$(BUILD)/embed: tools/lib/embed.c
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

$(CLI): $(BUILD)/obj/tools/cli/main.o $(TOOLLIB) $(LIB) $(SAN_KEEP)
	$(CC) $(LDFLAGS) $^ $(LDLIBS) -o $@

# Test programs live in tests/ or one folder below (tests/numerics/, tests/bad/, ...);
# each builds to build/tests/<name>. Scripts are copied there and run from the repo root.
vpath test_%.c tests $(wildcard tests/*/)
vpath test_%.sh tests $(wildcard tests/*/)
# tests/helpers.c (shared clock, error norms, scene builders) is linked into each one; compiled
# on its own so that each program's .d file lists that program's own headers.
TEST_HELPERS := $(BUILD)/obj/tests/helpers.o
$(TEST_HELPERS): tests/helpers.c $(CONFIG_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(TOOL_CFLAGS) $(DEFS) -Itests -c $< -o $@
ifeq ($(SAN),1)
$(SAN_KEEP): tests/san_keep_loaded.c $(CONFIG_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(TOOL_CFLAGS) -c $< -o $@
TEST_HELPERS += $(SAN_KEEP)
endif

$(BUILD)/tests/test_%: test_%.c $(TEST_HELPERS) $(TOOLLIB) $(LIB) $(CONFIG_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(TOOL_CFLAGS) $(DEFS) -Itests $< $(TEST_HELPERS) $(TOOLLIB) $(LIB) $(LDFLAGS) $(LDLIBS) -o $@

$(BUILD)/tests/test_%.sh: test_%.sh
	@mkdir -p $(dir $@)
	cp $< $@
	chmod +x $@

# The headers each object read (from -MMD): touching rad/bc1.h rebuilds what includes it.
-include $(shell find $(BUILD)/obj $(BUILD)/tests -name '*.d' 2>/dev/null)

# ---------------------------------------------------------------- experiments (not in librad.a)
#   experiments/experiments.mk: build/libradexp.a and its tests in build/tests/
include experiments/experiments.mk

# ---------------------------------------------------------------- fuzzing (clang libFuzzer)
#   make fuzz FUZZ_SECONDS=N   (tests/fuzz/fuzz.mk; make fuzz-quick is the CI variant)
include tests/fuzz/fuzz.mk

# ---------------------------------------------------------------- benchmarks
#   make bench (full, < 15 min), make bench-quick (CI smoke test, < 2 min): scripts/bench.mk
-include scripts/bench.mk

# ---------------------------------------------------------------- the GPU run (issue 14 §4)
#   make gpu-check [GPU_CHECK_OUT=dir] [GPU_CHECK_ARGS="--quick" / "--kit .gpu-kit"]: builds in
#   $(BUILD)/gpucheck, conformance on every backend whose driver starts, BC1 / float S / naive
#   timings at n = 2048..16384 (synthetic S), < 10 min; gpu-check.json + gpu-check.md in OUT
GPU_CHECK_OUT ?= $(BUILD)/gpu-check
GPU_CHECK_ARGS ?=
.PHONY: gpu-check
gpu-check:
	bash scripts/gpu-check.sh --build $(BUILD)/gpucheck $(GPU_CHECK_ARGS) $(GPU_CHECK_OUT)

# The engine loop of examples/ (issue 13): built as an engine vendors the library, with one
# compiler line and nothing but rad.h, then run; `make example-anim` turns its frames into
# docs/engine_loop.webp (img2webp, Debian's webp package).
EXAMPLE_FRAMES ?= 48
.PHONY: example example-anim
example:
	@mkdir -p $(BUILD)/example
	$(CC) -std=c99 -O2 -Irad -Ibackends examples/engine_loop.c rad/*.c backends/*.c backends/cpu/*.c -lm \
	    -o $(BUILD)/engine_loop
	$(BUILD)/engine_loop $(BUILD)/example $(EXAMPLE_FRAMES)

example-anim: example
	@command -v img2webp >/dev/null || apt-get install -y -q webp
	img2webp -loop 0 -lossy -q 60 -m 6 -d 100 $(BUILD)/example/frame_*.ppm -o docs/engine_loop.webp
