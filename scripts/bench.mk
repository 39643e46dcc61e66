# scripts/bench.mk - the benchmark suite (included by the Makefile).
#
#   make bench         the paper's Fig. 5/6 on this machine: Cornell box at 2048..6656 patches
#                      (+ one scene of RAD_SCENES), every compiled backend, all BC1 settings at
#                      the smallest and (a subset at) the largest size; tables, JSON, CSV and
#                      PNG plots in $(BENCH_DIR). Under 15 minutes on the 2-core dev machine
#                      (bakes are cached in $(BENCH_CACHE): reruns take a few minutes).
#   make bench-quick   CI smoke test (< 2 min): a small bake + a synthetic S, sanity checks on
#                      every row, a one-line summary; exits non-zero on failure.
#   make bench-docs    make bench, then copy the plots to docs/ and the tables into
#                      docs/results.md (between its bench markers).
#   BENCH_ARGS="..."   extra `rad bench` options (rad bench --help), e.g. --backends cpu

BENCH_DIR ?= $(BUILD)/bench
BENCH_CACHE ?= $(BENCH_DIR)/cache
BENCH_ARGS ?=

.PHONY: bench bench-quick bench-docs

bench: $(CLI)
	@RAD_CLI=$(CLI) BENCH_CACHE=$(BENCH_CACHE) bash scripts/bench.sh full $(BENCH_DIR) $(BENCH_ARGS)

bench-quick: $(CLI)
	@RAD_CLI=$(CLI) BENCH_CACHE=$(BENCH_CACHE) bash scripts/bench.sh quick $(BENCH_DIR)/quick $(BENCH_ARGS)

bench-docs: $(CLI)
	@RAD_CLI=$(CLI) BENCH_CACHE=$(BENCH_CACHE) BENCH_DOCS=docs bash scripts/bench.sh full $(BENCH_DIR) $(BENCH_ARGS)
