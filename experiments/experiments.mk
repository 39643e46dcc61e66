# experiments/experiments.mk - the evaluated storage experiments (BC4 luminance + chroma; see
# experiments/README.md). Not part of librad.a: built into $(BUILD)/libradexp.a, their tests
# into $(BUILD)/tests/ next to the others, so `make` builds and `make test` runs them.
EXP_SRC := $(filter-out experiments/test_%.c,$(wildcard experiments/*.c))
EXP_OBJ := $(EXP_SRC:%.c=$(BUILD)/obj/%.o)
EXP_LIB := $(BUILD)/libradexp.a
EXP_TEST_BIN := $(patsubst experiments/%.c,$(BUILD)/tests/%,$(wildcard experiments/test_*.c))

build-all: $(EXP_LIB) $(EXP_TEST_BIN)

$(BUILD)/obj/experiments/%.o: experiments/%.c $(wildcard experiments/*.h) rad/rad.h rad/internal.h $(CONFIG_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(CORE_CFLAGS) -Iexperiments $(DEFS) -c $< -o $@

$(EXP_LIB): $(EXP_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@
	ar rcs $@ $^

$(EXP_TEST_BIN): $(BUILD)/tests/test_%: experiments/test_%.c tests/test.h $(EXP_LIB) $(TOOLLIB) $(LIB) $(CONFIG_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(TOOL_CFLAGS) $(DEFS) -Itests -Iexperiments $< $(EXP_LIB) $(TOOLLIB) $(LIB) $(LDFLAGS) $(LDLIBS) -o $@
