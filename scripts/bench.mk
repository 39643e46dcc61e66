# scripts/bench.mk - the benchmark suite (included by the Makefile).
#
#   make bench         the paper's Fig. 5/6 on this machine: Cornell box at 2048..6656 patches
#                      (+ one scene of RAD_SCENES), every compiled backend, all BC1 settings at
#                      the smallest and (a subset at) the largest size; tables, JSON, CSV and
#                      PNG plots in $(BENCH_DIR); then the whole frame (direct light + upload +
#                      multiply + read back + output to the mesh) per stage, Cornell box and
#                      Sibenik at 1000, 4000, 8000 patches, in frame.json / frame.csv and the
#                      Markdown. Under 15 minutes on the 2-core dev machine once the bakes are
#                      cached in $(BENCH_CACHE) (a first run also bakes: the frame cases add
#                      about 10 minutes of bakes there, the 8000-patch ones most of it).
#   make bench-quick   CI smoke test (< 2 min): a small bake + a synthetic S + one frame case
#                      (Cornell, 1024 patches, the same bake), sanity checks on every row (the
#                      frame's output against one computed separately), a one-line summary;
#                      exits non-zero on failure.
#   make bench-docs    make bench, then copy the plots to docs/ and the tables into
#                      docs/results.md (between its bench markers).
#   BENCH_ARGS="..."   extra `rad bench` options (rad bench --help), e.g. --backends cpu
#   make bench-perf    only the speed bounds the unit tests used to assert with a clock
#                      (tests/perf/perf_*.c, built to $(BENCH_DIR)/): each prints its times and
#                      ratios and exits non-zero on a regression; `make bench` runs them too
#                      and fails when one does (after the full bench).

BENCH_DIR ?= $(BUILD)/bench
BENCH_CACHE ?= $(BENCH_DIR)/cache
BENCH_ARGS ?=

.PHONY: bench bench-quick bench-docs bench-perf

PERF_SRC := $(wildcard tests/perf/perf_*.c)
PERF_BIN := $(PERF_SRC:tests/perf/%.c=$(BENCH_DIR)/%)
# They run one after the other inside one recipe, never beside another job: they are timings.

bench: $(CLI) $(PERF_BIN)
	@rc=0; RAD_CLI=$(CLI) BENCH_CACHE=$(BENCH_CACHE) bash scripts/bench.sh full $(BENCH_DIR) $(BENCH_ARGS) || rc=1; \
	    for p in $(PERF_BIN); do $$p || rc=1; done; exit $$rc

bench-perf: $(PERF_BIN)
	@rc=0; for p in $(PERF_BIN); do $$p || rc=1; done; exit $$rc

# Like the tests (tests/helpers.c linked in), with -Itests for the shared headers.
$(BENCH_DIR)/perf_%: tests/perf/perf_%.c $(TEST_HELPERS) tests/helpers.h tests/numerics/common.h $(TOOLLIB) $(LIB) $(CONFIG_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(TOOL_CFLAGS) $(DEFS) -Itests $< $(TEST_HELPERS) $(TOOLLIB) $(LIB) $(LDFLAGS) $(LDLIBS) -o $@

bench-quick: $(CLI)
	@RAD_CLI=$(CLI) BENCH_CACHE=$(BENCH_CACHE) bash scripts/bench.sh quick $(BENCH_DIR)/quick $(BENCH_ARGS)

bench-docs: $(CLI)
	@RAD_CLI=$(CLI) BENCH_CACHE=$(BENCH_CACHE) BENCH_DOCS=docs bash scripts/bench.sh full $(BENCH_DIR) $(BENCH_ARGS)
