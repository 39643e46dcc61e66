# tests/fuzz/fuzz.mk - libFuzzer harnesses for the .radb reader, the OBJ/MTL loader and the BC1
# decoder (docs/robustness.md, "Fuzzing"). Works included from the top Makefile or on its own:
#
#   make fuzz [FUZZ_SECONDS=60]           build, then run each harness FUZZ_SECONDS seconds
#   make fuzz-quick [FUZZ_SECONDS=10]     the same, 10 s each by default (what CI runs)
#   make fuzz-build                       only build build/fuzz/fuzz_{radb,obj,bc1}
#   make fuzz-seeds                       regenerate the seeds in tests/fuzz/corpus/
#   make -f tests/fuzz/fuzz.mk fuzz-quick (the same without the include)
#   FUZZ_ARGS=...                         extra libFuzzer flags (-jobs=4, -dict=FILE, ...)
#   FUZZ_HARNESS_DEFS=-D...               extra defines for the harnesses only
#
# Everything is built with clang -fsanitize=fuzzer,address,undefined into build/fuzz/ (own
# objects of the library: never build/librad.a). Each harness runs on a copy of its seed
# corpus in build/fuzz/corpus-<name>/ (it grows there between runs); a crash, leak, sanitizer
# report, timeout or out-of-memory fails the target and leaves build/fuzz/crash-<name>-*
# (reproduce: build/fuzz/fuzz_<name> FILE). Per harness the target prints one line
#   fuzz <name>: N executions in S s, corpus C files
# and keeps the full libFuzzer log in build/fuzz/<name>.log.
#
# Every variable and rule name starts with FUZZ/fuzz so that it cannot clash with the includer.

ifeq ($(words $(MAKEFILE_LIST)),1)
fuzz__standalone := 1
endif
fuzz__prev_goal := $(.DEFAULT_GOAL)

FUZZ_CC ?= clang
FUZZ_SECONDS ?= 60
# fuzz-quick: 10 s each, unless FUZZ_SECONDS is given on the command line.
ifeq ($(origin FUZZ_SECONDS),command line)
FUZZ_QUICK_SECONDS ?= $(FUZZ_SECONDS)
else
FUZZ_QUICK_SECONDS ?= 10
endif
FUZZ_DIR ?= build/fuzz
# Extra libFuzzer flags for every run (e.g. FUZZ_ARGS=-jobs=2, -dict=...).
FUZZ_ARGS ?=
# Extra defines for the harnesses only.
FUZZ_HARNESS_DEFS ?=

FUZZ_SAN := -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
FUZZ_LIBSAN := -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
FUZZ_CFLAGS ?= -std=c99 -O1 -g -Wall -Wextra
FUZZ_DEFS := -DRAD_WITH_CPU=1
FUZZ_INC := -Irad -Ibackends -Itools/lib

# The library as the harnesses need it: the core, the backend table with the CPU backend (a
# loaded bake is relit through it) and the OBJ loader. No BLAS, Embree or stb: plain C.
FUZZ_LIB_SRC := $(wildcard rad/*.c) $(wildcard backends/*.c) $(wildcard backends/cpu/*.c) tools/lib/obj.c
FUZZ_LIB_OBJ := $(FUZZ_LIB_SRC:%.c=$(FUZZ_DIR)/obj/%.o)
FUZZ_LIB := $(FUZZ_DIR)/librad-fuzz.a
FUZZ_NAMES := radb obj bc1
FUZZ_BINS := $(FUZZ_NAMES:%=$(FUZZ_DIR)/fuzz_%)
FUZZ_HDRS := $(wildcard rad/*.h backends/*.h tools/lib/obj.h)

# Per harness: the largest input libFuzzer builds (the seeds are smaller).
FUZZ_MAXLEN_radb := 16384
FUZZ_MAXLEN_obj := 8192
FUZZ_MAXLEN_bc1 := 64

.PHONY: fuzz fuzz-quick fuzz-build fuzz-seeds fuzz-clean $(FUZZ_NAMES:%=fuzz-run-%)

# The run length reaches the fuzz-run-* prerequisites as a target-specific variable.
fuzz: FUZZ_RUN_SECONDS = $(FUZZ_SECONDS)
fuzz: $(FUZZ_NAMES:%=fuzz-run-%)
fuzz-quick: FUZZ_RUN_SECONDS = $(FUZZ_QUICK_SECONDS)
fuzz-quick: $(FUZZ_NAMES:%=fuzz-run-%)

fuzz-build: $(FUZZ_BINS)

# One harness: the seeds copied into the working corpus, run, summarised. libFuzzer exits
# non-zero on any finding; the log's last lines are shown then.
FUZZ_RUN_SECONDS ?= $(FUZZ_SECONDS)
$(FUZZ_NAMES:%=fuzz-run-%): fuzz-run-%: $(FUZZ_DIR)/fuzz_%
	@mkdir -p $(FUZZ_DIR)/corpus-$*
	@cp tests/fuzz/corpus/$*/* $(FUZZ_DIR)/corpus-$*/
	@t0=$$(date +%s); \
	if $(FUZZ_DIR)/fuzz_$* -max_total_time=$(FUZZ_RUN_SECONDS) -timeout=10 -rss_limit_mb=2048 \
	    -max_len=$(FUZZ_MAXLEN_$*) -print_final_stats=1 -artifact_prefix=$(FUZZ_DIR)/crash-$*- \
	    $(FUZZ_ARGS) $(FUZZ_DIR)/corpus-$* >$(FUZZ_DIR)/$*.log 2>&1; then \
	    n=$$(sed -n 's/^stat::number_of_executed_units: *//p' $(FUZZ_DIR)/$*.log | tail -n 1); \
	    echo "fuzz $*: $${n:-0} executions in $$(( $$(date +%s) - t0 )) s, corpus $$(ls $(FUZZ_DIR)/corpus-$* | wc -l) files"; \
	else \
	    tail -n 60 $(FUZZ_DIR)/$*.log; \
	    echo "fuzz $*: FAILED (log $(FUZZ_DIR)/$*.log, input $$(ls -t $(FUZZ_DIR)/crash-$*-* 2>/dev/null | head -n 1))"; \
	    exit 1; \
	fi

# tools/lib/obj.c is POSIX (like the normal build's TOOL_CFLAGS); the core is plain C99.
$(FUZZ_DIR)/obj/tools/%.o: tools/%.c $(FUZZ_HDRS)
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_CFLAGS) $(FUZZ_LIBSAN) -D_POSIX_C_SOURCE=200809L $(FUZZ_DEFS) $(FUZZ_INC) -c $< -o $@

$(FUZZ_DIR)/obj/%.o: %.c $(FUZZ_HDRS)
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_CFLAGS) -pedantic $(FUZZ_LIBSAN) $(FUZZ_DEFS) $(FUZZ_INC) -c $< -o $@

$(FUZZ_LIB): $(FUZZ_LIB_OBJ)
	@rm -f $@
	ar rcs $@ $^

# The harnesses are rebuilt when FUZZ_HARNESS_DEFS changes (a stamp holds the last value).
ifneq ($(fuzz__standalone)$(filter fuzz%,$(MAKECMDGOALS)),)
fuzz__stamp := $(shell mkdir -p $(FUZZ_DIR) && echo '$(FUZZ_HARNESS_DEFS)' | cmp -s - $(FUZZ_DIR)/harness-defs || \
    echo '$(FUZZ_HARNESS_DEFS)' > $(FUZZ_DIR)/harness-defs)
endif

$(FUZZ_DIR)/fuzz_%: tests/fuzz/fuzz_%.c $(FUZZ_LIB) $(FUZZ_HDRS) $(FUZZ_DIR)/harness-defs
	$(FUZZ_CC) $(FUZZ_CFLAGS) $(FUZZ_SAN) $(FUZZ_DEFS) $(FUZZ_HARNESS_DEFS) $(FUZZ_INC) $< $(FUZZ_LIB) -lm -lpthread -o $@

# Seed generator: the library sources compiled into it directly (ASan + UBSan, no libFuzzer);
# writes tests/fuzz/corpus/{radb,obj,bc1}/.
$(FUZZ_DIR)/make_seeds: tests/fuzz/make_seeds.c $(FUZZ_LIB_SRC) $(FUZZ_HDRS)
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_CFLAGS) -fsanitize=address,undefined -fno-sanitize-recover=all -D_POSIX_C_SOURCE=200809L \
	    $(FUZZ_DEFS) $(FUZZ_INC) $< $(FUZZ_LIB_SRC) -lm -lpthread -o $@

$(FUZZ_DIR)/harness-defs:
	@mkdir -p $(dir $@)
	@echo '$(FUZZ_HARNESS_DEFS)' > $@

fuzz-seeds: $(FUZZ_DIR)/make_seeds
	@mkdir -p $(FUZZ_NAMES:%=tests/fuzz/corpus/%)
	$(FUZZ_DIR)/make_seeds tests/fuzz/corpus scenes/cornell_box

fuzz-clean:
	rm -rf $(FUZZ_DIR)

ifdef fuzz__standalone
.DEFAULT_GOAL := fuzz
else
.DEFAULT_GOAL := $(fuzz__prev_goal)
endif
