# tubepath build. `make` builds build/tubepath; `make test` runs the unit tests
# (normal build, then again under AddressSanitizer + UBSan); `make bench` runs
# the benchmarks (never part of `make test`).
CC      ?= gcc
PREFIX  ?= /usr/local
BUILD   ?= build
OPT     ?= -O2 -g
CFLAGS  += -std=c11 $(OPT) -fopenmp -Wall -Wextra -Wshadow -Wno-unused-parameter \
           -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE -Iinclude -Isrc -I/usr/include/suitesparse
LDLIBS  += -ldmumps_seq -lcholmod -lumfpack -lamd -lcolamd -lsuitesparseconfig -larpack \
           -llapacke -llapack -lopenblas -lfftw3 -linih -lcjson -lm
LDFLAGS += -fopenmp

LIB_SRC  := $(sort $(shell find src -name '*.c' ! -path 'src/cli/*'))
CLI_SRC  := $(sort $(wildcard src/cli/*.c))
TEST_SRC := $(sort $(wildcard tests/test_*.c))
HDRS     := $(shell find src include -name '*.h')

LIB_OBJ  := $(LIB_SRC:%.c=$(BUILD)/%.o)
CLI_OBJ  := $(CLI_SRC:%.c=$(BUILD)/%.o)
TESTS    := $(TEST_SRC:tests/%.c=$(BUILD)/tests/%)
DEPS_OK  := $(BUILD)/.deps-ok

.PHONY: all test unit-test asan-test bench fuzz install clean deps quickstart
all: $(BUILD)/tubepath

# Every package the build uses comes from tools/install-deps.sh; it runs once,
# when a header or the plotting library is missing.
$(DEPS_OK):
	@mkdir -p $(BUILD)
	@if [ -f /usr/include/suitesparse/cholmod.h ] && [ -f /usr/include/dmumps_c.h ] && [ -f /usr/include/arpack/arpack.h ] \
	   && [ -f /usr/include/lapacke.h ] && [ -f /usr/include/fftw3.h ] && [ -f /usr/include/ini.h ] \
	   && [ -f /usr/include/cjson/cJSON.h ] && [ -f /usr/include/cmocka.h ] \
	   && command -v clang >/dev/null && /usr/bin/python3 -c 'import matplotlib' 2>/dev/null; then :; \
	 else echo "tubepath: installing missing dependencies (tools/install-deps.sh)"; tools/install-deps.sh; fi
	@touch $@
deps: $(DEPS_OK)

$(BUILD)/%.o: %.c $(HDRS) | $(DEPS_OK)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -c $< -o $@

$(BUILD)/libtubepath.a: $(LIB_OBJ)
	$(AR) rcs $@ $^

$(BUILD)/tubepath: $(CLI_OBJ) $(BUILD)/libtubepath.a
	$(CC) $(LDFLAGS) -o $@ $^ $(LDLIBS)

$(BUILD)/tests/%: tests/%.c $(wildcard tests/*.h) $(wildcard fuzz/*.h) $(BUILD)/libtubepath.a $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -Itests $< -o $@ $(BUILD)/libtubepath.a $(LDFLAGS) $(LDLIBS) -lcmocka

unit-test: $(TESTS) $(BUILD)/tubepath
	@set -e; for t in $(TESTS); do echo "== $$t"; OMP_NUM_THREADS=2 OMP_WAIT_POLICY=passive OPENBLAS_NUM_THREADS=1 TP_BIN=$(BUILD)/tubepath $$t; done
	@if [ -z "$$TP_ASAN" ] && [ -x tests/test_tools.sh ]; then echo "== tests/test_tools.sh"; TP_BIN=$(BUILD)/tubepath tests/test_tools.sh; fi
	@if [ -z "$$TP_ASAN" ] && [ -x tests/test_accuracy.sh ]; then echo "== tests/test_accuracy.sh"; TP_BIN=$(BUILD)/tubepath tests/test_accuracy.sh; fi

# The same tests, rebuilt with AddressSanitizer and UBSan in a separate tree.
asan-test:
	$(MAKE) BUILD=build/asan OPT="-O1 -g -fsanitize=address,undefined -fno-omit-frame-pointer" \
	        LDFLAGS="-fopenmp -fsanitize=address,undefined" unit-test

test: unit-test
	ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 TP_ASAN=1 $(MAKE) asan-test

quickstart: $(BUILD)/tubepath
	$(BUILD)/tubepath run cases/quickstart.ini --force

$(BUILD)/bench: bench/bench.c $(BUILD)/libtubepath.a $(HDRS)
	$(CC) $(CFLAGS) $< -o $@ $(BUILD)/libtubepath.a $(LDFLAGS) $(LDLIBS)

bench: $(BUILD)/tubepath $(BUILD)/bench
	TP_BIN=$(BUILD)/tubepath TP_BENCH=$(BUILD)/bench bench/run

# Fuzzing of every reader (libFuzzer, clang); FUZZ_SECONDS per target.
FUZZ_SECONDS ?= 60
fuzz: $(DEPS_OK)
	fuzz/run.sh $(FUZZ_SECONDS)

install: $(BUILD)/tubepath
	install -d $(DESTDIR)$(PREFIX)/bin $(DESTDIR)$(PREFIX)/lib $(DESTDIR)$(PREFIX)/include $(DESTDIR)$(PREFIX)/share/tubepath
	install -m 755 $(BUILD)/tubepath $(DESTDIR)$(PREFIX)/bin/
	install -m 644 $(BUILD)/libtubepath.a $(DESTDIR)$(PREFIX)/lib/
	install -m 644 include/tubepath.h $(DESTDIR)$(PREFIX)/include/
	cp -r cases tools $(DESTDIR)$(PREFIX)/share/tubepath/

clean:
	rm -rf $(BUILD)
