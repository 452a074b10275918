# cranedyn: one non-recursive Makefile. `make` builds, `make test` tests,
# `make run` serves the reference crane, `make bench` measures.
.DELETE_ON_ERROR:
.SUFFIXES:
.DEFAULT_GOAL := all

CC      ?= gcc
B       := build
OPT     ?= -O2
CFLAGS  ?=
CPPFLAGS_ALL := -D_GNU_SOURCE
WARN    := -Wall -Wextra -Wshadow -Wstrict-prototypes -Wmissing-prototypes -Werror
CFLAGS_ALL := -std=c11 $(WARN) $(OPT) -g -MMD -MP $(CFLAGS)
ifdef SANITIZE
  CFLAGS_ALL += -fsanitize=$(SANITIZE) -fno-omit-frame-pointer -fno-sanitize-recover=all
  LDSAN := -fsanitize=$(SANITIZE)
  B := build/san
endif
# libFuzzer build (`make fuzz`): everything with clang, coverage for the
# fuzzer and ASan+UBSan; the targets under tests/fuzz/ get libFuzzer's main.
ifdef FUZZ
  CC := clang
  CFLAGS_ALL += -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all
  LDSAN := -fsanitize=fuzzer,address,undefined
  B := build/fuzz
endif

PKG_ENGINE := libcjson
PKG_RENDER := osmesa libdeflate libpng cairo freetype2 libavcodec libavformat libavutil libswscale
PKG_SERVER := libmicrohttpd sqlite3 libpq
pc = $(shell pkg-config --cflags $(1) 2>/dev/null)
pl = $(shell pkg-config --libs $(1) 2>/dev/null)

# A build on a machine without the libraries says which are missing and
# how to get them, instead of stopping at the first missing header. The
# goals that install or do not compile skip the check.
PKG_MISSING := $(if $(shell command -v pkg-config),,pkg-config) \
  $(shell for p in $(PKG_ENGINE) $(PKG_RENDER) $(PKG_SERVER); do \
    pkg-config --exists $$p 2>/dev/null || echo $$p; done)
NO_PKG_GOALS := deps run test help clean fmt fmt-check lint-duplicates
ifneq ($(strip $(PKG_MISSING)),)
ifneq ($(filter-out $(NO_PKG_GOALS),$(or $(MAKECMDGOALS),all)),)
$(error missing (pkg-config): $(strip $(PKG_MISSING)). Run `make deps` to install the \
  Debian packages of scripts/deps.txt, then make again)
endif
endif

ifeq ($(V),1)
  Q :=
else
  Q := @
endif

ENGINE_SRC := $(sort $(wildcard engine/*.c))
RENDER_SRC := $(sort $(wildcard render/*.c))
SERVER_SRC := $(filter-out server/main.c,$(sort $(wildcard server/*.c)))
ENGINE_OBJ := $(ENGINE_SRC:%.c=$(B)/%.o)
RENDER_OBJ := $(RENDER_SRC:%.c=$(B)/%.o)
SERVER_OBJ := $(SERVER_SRC:%.c=$(B)/%.o)

LIB_ENGINE := $(B)/libcdengine.a
LIB_RENDER := $(B)/libcdrender.a
LIB_SERVER := $(B)/libcdserver.a

LIBS_ENGINE := $(call pl,$(PKG_ENGINE)) -lm
LIBS_RENDER := $(call pl,$(PKG_RENDER)) -lm
LIBS_SERVER := $(call pl,$(PKG_SERVER)) -lpthread

CLI      := $(B)/cranesim
CLI_FULL := $(B)/cranesim-full
SERVERBIN := $(B)/crane-server
TEST_ENGINE := $(B)/tests/test_engine
TEST_RENDER := $(B)/tests/test_render
TEST_SERVER := $(B)/tests/test_server

all: $(CLI) $(CLI_FULL) $(if $(wildcard server/main.c),$(SERVERBIN))

# Each layer is compiled with its own include paths and pkg-config flags
# only, so that a wrong include fails the build: the engine sees libc, libm
# and cJSON; the renderer also the engine's public headers, OSMesa, cairo
# and libdeflate (libpng for the tests' decoding); the service also the renderer's public header and
# libmicrohttpd; the CLI the engine's and the renderer's public headers.
# A layer sees another's public headers only, through $(B)/include/<layer>/
# (links to them alone). Tests and benches see their layer's internals.
PUB_HEADERS := engine/cranedyn.h engine/cdutil.h render/cdrender.h server/cdserver.h
PUB_LINKS := $(PUB_HEADERS:%=$(B)/include/%)
$(B)/include/%.h: %.h
	@mkdir -p $(@D)
	$(Q)ln -sf $(CURDIR)/$< $@
.SECONDARY: $(PUB_LINKS)
PUB_ENGINE := -I$(B)/include/engine
PUB_RENDER := -I$(B)/include/render $(PUB_ENGINE)
PUB_SERVER := -I$(B)/include/server $(PUB_RENDER)
LAYER_ENGINE := -Iengine $(call pc,$(PKG_ENGINE))
LAYER_RENDER := -Irender $(PUB_ENGINE) $(call pc,$(PKG_ENGINE) $(PKG_RENDER))
LAYER_SERVER := -Iserver $(PUB_RENDER) $(call pc,$(PKG_ENGINE) $(PKG_SERVER))
LAYER_ALL := -Iengine -Irender -Iserver -Itests $(call pc,$(PKG_ENGINE) $(PKG_RENDER) $(PKG_SERVER))
LAYER = $(LAYER_ALL)
$(B)/engine/%.o: LAYER = $(LAYER_ENGINE)
$(B)/render/%.o: LAYER = $(LAYER_RENDER)
$(B)/server/%.o: LAYER = $(LAYER_SERVER)
$(B)/cli/%.o: LAYER = -Icli $(PUB_RENDER)
$(B)/tests/test_main.o: LAYER = -Itests $(PUB_ENGINE)
$(B)/tests/engine/%.o: LAYER = -Itests $(LAYER_ENGINE)
$(B)/tests/render/%.o: LAYER = -Itests -Iengine $(LAYER_RENDER)
$(B)/bench/engine_bench.o: LAYER = $(LAYER_ENGINE)

$(B)/%.o: %.c | $(PUB_LINKS)
	@mkdir -p $(@D)
	@$(if $(Q),echo "  CC    $<")
	$(Q)$(CC) $(CPPFLAGS_ALL) $(LAYER) $(CFLAGS_ALL) -c $< -o $@

# A stamp of the source list: deleting or adding a source relinks what
# was built from the old list.
SRCLIST := $(B)/srclist
$(SRCLIST): FORCE
	@mkdir -p $(@D)
	@echo '$(sort $(wildcard engine/*.c render/*.c server/*.c cli/*.c tests/*.c tests/*/*.c))' | cmp -s - $@ || \
	  echo '$(sort $(wildcard engine/*.c render/*.c server/*.c cli/*.c tests/*.c tests/*/*.c))' > $@

# The engine's time-step loop is compiled with -O3 (measured ~10 % faster,
# bitwise the same results: no fast-math, no -march); only with the default
# OPT, so that OPT=-O0 or the sanitizer build keep their level.
ENGINE_HOT := kinematics dynamics recursive supports evaluate newmark sample simulate stability linalg
ifeq ($(OPT)$(SANITIZE),-O2)
$(ENGINE_HOT:%=$(B)/engine/%.o): CFLAGS_ALL += -O3
# the trace form (the small-angle base), the samples and the tipping
# figures also with their short fixed loops unrolled (-290 and -18
# instructions per step of the small-angle crane, -18 of the reference)
$(B)/engine/dynamics.o $(B)/engine/sample.o $(B)/engine/stability.o: CFLAGS_ALL += -funroll-loops
endif

# The system headers each layer may include (the compiler finds all of
# /usr/include whatever the -I flags): scripts/check-layers.sh, before the
# libraries are made.
LAYERS_OK := $(B)/layers.ok
$(LAYERS_OK): scripts/check-layers.sh $(wildcard engine/*.[ch] render/*.[ch] server/*.[ch] cli/*.[ch])
	@mkdir -p $(@D)
	$(Q)bash scripts/check-layers.sh && touch $@

$(LIB_ENGINE): $(ENGINE_OBJ) $(SRCLIST) $(LAYERS_OK)
$(LIB_RENDER): $(RENDER_OBJ) $(SRCLIST) $(LAYERS_OK)
$(LIB_SERVER): $(SERVER_OBJ) $(SRCLIST) $(LAYERS_OK)
$(B)/%.a:
	@mkdir -p $(@D)
	@$(if $(Q),echo "  AR    $@")
	$(Q)rm -f $@ && ar rcs $@ $(filter %.o,$^)

# The build every result names (engine/result.c): git describe; result.o is
# rebuilt when it changes.
CD_BUILD := $(shell git describe --always --dirty --tags 2>/dev/null || echo unknown)
$(B)/engine/result.o: CPPFLAGS_ALL += -DCD_BUILD='"$(CD_BUILD)"'
$(B)/engine/result.o: $(B)/build-id
$(B)/build-id: FORCE
	@mkdir -p $(@D)
	@echo '$(CD_BUILD)' | cmp -s - $@ || echo '$(CD_BUILD)' > $@
FORCE:

# Two programs: cranesim links the engine alone (run, validate, modes,
# study, example start without loading OSMesa, LLVM and cairo), and hands
# the commands that draw to cranesim-full beside it, which also links the
# renderer (and the service's layer): the same cranesim.c with CD_CLI_FULL,
# and the cli/ sources that include the renderer's or the service's header.
CLI_SRC := $(sort $(wildcard cli/*.c))
CLI_DRAW_SRC := $(sort $(shell grep -l -e '"cdrender.h"' -e '"cdserver.h"' $(CLI_SRC) 2>/dev/null))
CLI_ENGINE_SRC := $(filter-out $(CLI_DRAW_SRC),$(CLI_SRC))
$(CLI): $(CLI_ENGINE_SRC:%.c=$(B)/%.o) $(LIB_ENGINE)
	@$(if $(Q),echo "  LD    $@")
	$(Q)$(CC) $(LDSAN) -o $@ $(filter %.o %.a,$^) $(LIBS_ENGINE) -lpthread
$(B)/cli/cranesim_full.o: cli/cranesim.c | $(PUB_LINKS)
	@mkdir -p $(@D)
	@$(if $(Q),echo "  CC    $< (full)")
	$(Q)$(CC) $(CPPFLAGS_ALL) -DCD_CLI_FULL $(LAYER) $(CFLAGS_ALL) -c $< -o $@
# cranesim worker (cli_worker.c) joins a fleet with the server layer's store
# and pool: it sees the server's public header and cranesim-full links it
$(B)/cli/cli_worker.o: LAYER = -Icli $(PUB_SERVER)
$(CLI_FULL): $(B)/cli/cranesim_full.o $(filter-out $(B)/cli/cranesim.o,$(CLI_SRC:%.c=$(B)/%.o)) \
  $(LIB_SERVER) $(LIB_RENDER) $(LIB_ENGINE)
	@$(if $(Q),echo "  LD    $@")
	$(Q)$(CC) $(LDSAN) -o $@ $(filter %.o %.a,$^) $(LIBS_SERVER) $(LIBS_RENDER) $(LIBS_ENGINE) -lpthread

$(SERVERBIN): $(B)/server/main.o $(LIB_SERVER) $(LIB_RENDER) $(LIB_ENGINE)
	@$(if $(Q),echo "  LD    $@")
	$(Q)$(CC) $(LDSAN) -o $@ $(filter %.o %.a,$^) $(LIBS_SERVER) $(LIBS_RENDER) $(LIBS_ENGINE) -lpthread

# the OpenAPI document is embedded with .incbin
$(B)/server/openapi.o: server/openapi.json
$(B)/server/schemas.o: $(wildcard schemas/*.json)

TEST_ENGINE_SRC := $(sort $(wildcard tests/engine/*.c))
TEST_RENDER_SRC := $(sort $(wildcard tests/render/*.c))
TEST_SERVER_SRC := $(sort $(wildcard tests/server/*.c))

# the engine tests count allocations through these wrappers
# (tests/engine/test_physics_alloc.c defines __wrap_malloc etc.)
TEST_ENGINE_LDFLAGS := -Wl,--wrap=malloc -Wl,--wrap=calloc -Wl,--wrap=realloc
$(TEST_ENGINE): $(TEST_ENGINE_SRC:%.c=$(B)/%.o) $(B)/tests/test_main.o $(LIB_ENGINE) $(SRCLIST)
	$(Q)$(CC) $(LDSAN) $(TEST_ENGINE_LDFLAGS) -o $@ $(filter %.o %.a,$^) $(LIBS_ENGINE) -lpthread
$(TEST_RENDER): $(TEST_RENDER_SRC:%.c=$(B)/%.o) $(B)/tests/test_main.o $(LIB_RENDER) $(LIB_ENGINE) $(SRCLIST)
	$(Q)$(CC) $(LDSAN) -o $@ $(filter %.o %.a,$^) $(LIBS_RENDER) $(LIBS_ENGINE) -lpthread
$(TEST_SERVER): $(TEST_SERVER_SRC:%.c=$(B)/%.o) $(B)/tests/test_main.o $(LIB_SERVER) $(LIB_RENDER) $(LIB_ENGINE) $(SRCLIST)
	$(Q)$(CC) $(LDSAN) -o $@ $(filter %.o %.a,$^) $(LIBS_SERVER) $(LIBS_RENDER) $(LIBS_ENGINE) -lpthread

BENCH_ENGINE := $(B)/bench/engine_bench
$(BENCH_ENGINE): $(B)/bench/engine_bench.o $(LIB_ENGINE)
	@$(if $(Q),echo "  LD    $@")
	$(Q)$(CC) $(LDSAN) -o $@ $^ $(LIBS_ENGINE)
RESULT_BENCH := $(B)/bench/result_bench
$(RESULT_BENCH): $(B)/bench/result_bench.o $(LIB_ENGINE)
	@$(if $(Q),echo "  LD    $@")
	$(Q)$(CC) $(LDSAN) -o $@ $^ $(LIBS_ENGINE)
RENDER_BENCH := $(B)/bench/render_bench
$(RENDER_BENCH): $(B)/bench/render_bench.o $(LIB_RENDER) $(LIB_ENGINE)
	@$(if $(Q),echo "  LD    $@")
	$(Q)$(CC) $(LDSAN) -o $@ $^ $(LIBS_RENDER) $(LIBS_ENGINE) -lpthread

# libFuzzer targets: tests/fuzz/fuzz_<name>.c -> build/fuzz/fuzz_<name>
FUZZ_SRC := $(sort $(wildcard tests/fuzz/fuzz_*.c))
FUZZ_BINS := $(FUZZ_SRC:tests/fuzz/%.c=build/fuzz/%)
build/fuzz/fuzz_%: build/fuzz/tests/fuzz/fuzz_%.o $(LIB_SERVER) $(LIB_RENDER) $(LIB_ENGINE)
	@$(if $(Q),echo "  LD    $@")
	$(Q)$(CC) $(LDSAN) -o $@ $(filter %.o %.a,$^) $(LIBS_SERVER) $(LIBS_RENDER) $(LIBS_ENGINE) -lpthread
fuzz-bins: $(FUZZ_BINS)
.SECONDARY: $(FUZZ_SRC:tests/fuzz/%.c=build/fuzz/tests/fuzz/%.o)

# The service as valgrind runs it (tests/integration/valgrind.py): without
# libav, whose libhwy start-up valgrind cannot run (tests/memcheck/video_none.c).
MEMCHECK_SERVER := $(B)/tests/crane-server-memcheck
LIBS_RENDER_NOAV := $(call pl,$(filter-out libav% libswscale,$(PKG_RENDER))) -lm
$(B)/tests/memcheck/%.o: LAYER = -Itests -Iengine $(LAYER_RENDER)
$(MEMCHECK_SERVER): $(B)/server/main.o $(B)/tests/memcheck/video_none.o $(LIB_SERVER) $(LIB_RENDER) $(LIB_ENGINE)
	@$(if $(Q),echo "  LD    $@")
	$(Q)$(CC) $(LDSAN) -o $@ $(filter %.o %.a,$^) $(LIBS_SERVER) $(LIBS_RENDER_NOAV) $(LIBS_ENGINE) -lpthread

TEST_BINS := $(TEST_ENGINE) $(if $(TEST_RENDER_SRC),$(TEST_RENDER)) $(if $(TEST_SERVER_SRC),$(TEST_SERVER)) \
  $(if $(wildcard server/main.c),$(MEMCHECK_SERVER))

.PHONY: FORCE all deps test test-unit test-engine test-render test-server help asan run bench \
  clean fmt lint fuzz fuzz-bins
deps:
	$(Q)bash scripts/install-deps.sh

# Every test: unit suites, sanitizer build of the same suites, integration
# and browser tests. The last line is the total "N passed, N failed".
test: deps
	$(Q)$(MAKE) --no-print-directory all $(TEST_BINS)
	$(Q)$(MAKE) --no-print-directory SANITIZE=address,undefined OPT=-O1 test-bins-san
	$(Q)$(MAKE) --no-print-directory FUZZ=1 fuzz-bins
	$(Q)bash scripts/run-tests.sh

test-bins-san: $(TEST_BINS) $(if $(wildcard server/main.c),$(SERVERBIN))

# The fast inner loop: `make test-unit` runs the unit suites of the normal
# build side by side; `make test-engine`, `test-render`, `test-server` one
# layer's suite; T=NAME (any of them) only the tests whose name contains
# NAME, e.g. `make test-engine T=study_run`.
test-unit: all $(TEST_BINS)
	$(Q)T='$(T)' bash scripts/run-tests.sh --unit
test-engine: $(TEST_ENGINE)
	$(Q)$(TEST_ENGINE) $(T)
test-render: $(TEST_RENDER)
	$(Q)$(TEST_RENDER) $(T)
test-server: $(TEST_SERVER)
	$(Q)$(TEST_SERVER) $(T)

# make help: the targets and the variables they take.
help:
	@echo 'make [all]        build/cranesim and build/crane-server (checks the packages first)'
	@echo 'make deps         install the missing Debian packages (scripts/deps.txt, all kinds)'
	@echo 'make run          serve the page and the API (PORT=8080 BIND=127.0.0.1); installs'
	@echo '                  only the build and runtime packages'
	@echo 'make test         every suite: unit, sanitizers, fuzz replay, integration, browser'
	@echo '                  (installs every package first; about 7 min on 2 cores)'
	@echo 'make test-unit    the unit suites side by side (T=NAME: tests whose name contains NAME)'
	@echo 'make test-engine  the engine unit suite (also test-render, test-server; T=NAME)'
	@echo 'make asan         the unit suites under AddressSanitizer and UBSan'
	@echo 'make fuzz         every fuzz target for FUZZ_SECONDS (default 60)'
	@echo 'make bench        the benchmarks (engine, renderer, service)'
	@echo 'make lint         cppcheck, clang-tidy and the repeated-code check'
	@echo 'make fmt          clang-format -i (FMT_FILES=... for some files); fmt-check lists'
	@echo 'make clean        remove build/'
	@echo 'V=1 shows the commands; OPT=-O0, SANITIZE=address, CC=clang change the build.'

# Every fuzz target for FUZZ_SECONDS (default 60) from its committed
# corpus; the crashing inputs under tests/fuzz/regressions/ are replayed first.
FUZZ_SECONDS ?= 60
fuzz:
	$(Q)$(MAKE) --no-print-directory FUZZ=1 fuzz-bins
	$(Q)FUZZ_SECONDS=$(FUZZ_SECONDS) bash tests/fuzz/run.sh

asan:
	$(Q)$(MAKE) --no-print-directory SANITIZE=address,undefined OPT=-O1 test-bins-san
	$(Q)for t in $(subst build/,build/san/,$(TEST_BINS)); do $$t || exit 1; done

# make run keeps its jobs and results in var/cranedyn.db (git-ignored), so
# they survive a restart; RUN_DATA= (empty) runs in memory only.
RUN_DATA ?= var
# make run installs only what building and running need (make test and
# make deps install the test tools too); PORT= and BIND= choose the socket.
PORT ?= 8080
BIND ?= 127.0.0.1
run:
	$(Q)bash scripts/install-deps.sh build runtime
	$(Q)$(MAKE) --no-print-directory all
	$(Q)./$(SERVERBIN) --bind $(BIND) --port $(PORT) --static static $(if $(RUN_DATA),--data $(RUN_DATA))

bench: all $(BENCH_ENGINE) $(RESULT_BENCH) $(RENDER_BENCH) $(MEMCHECK_SERVER)
	$(Q)bash bench/run.sh

# make fmt: clang-format -i with the committed .clang-format, on every C
# file or only on FMT_FILES (`make fmt FMT_FILES=engine/study.c`);
# make fmt-check lists the files fmt would change and never fails.
FMT_FILES ?= $(sort $(wildcard engine/*.[ch] render/*.[ch] server/*.[ch] cli/*.[ch] \
  tests/*.[ch] tests/*/*.[ch] bench/*.[ch]))
.PHONY: fmt-check lint-cppcheck lint-duplicates
fmt:
	$(Q)clang-format -i --style=file $(FMT_FILES)

fmt-check:
	$(Q)n=0; for f in $(FMT_FILES); do \
	  clang-format --style=file "$$f" | cmp -s - "$$f" || { echo "fmt: $$f differs"; n=$$((n+1)); }; \
	done; echo "fmt-check: $$n of $(words $(FMT_FILES)) files differ from .clang-format (make fmt fixes them)"

# make lint: cppcheck, the repeated-code check, then clang-tidy (.clang-tidy)
# on every source.
# clang-tidy runs once per file: clang-tidy 14 given several files reports
# a false "vsnprintf called with an uninitialized va_list" in every file
# after the first (LLVM bug 41311); one file per run also lets `make -j lint`
# check in parallel. The "N warnings generated" count of the suppressed
# system-header warnings is dropped; the exit status is clang-tidy's.
LINT_SRC := $(ENGINE_SRC) $(RENDER_SRC) $(SERVER_SRC) $(wildcard server/main.c) $(CLI_SRC)
TIDY_FLAGS := $(CPPFLAGS_ALL) $(LAYER_ALL) -std=c11
lint: lint-cppcheck lint-duplicates $(LINT_SRC:%=lint-tidy/%)

# no identical twins in the product code (scripts/check-duplicates.sh;
# skipped where the `duplicates` tool is not installed)
lint-duplicates:
	$(Q)bash scripts/check-duplicates.sh

lint-cppcheck:
	$(Q)cppcheck --quiet --error-exitcode=1 --enable=warning,performance,portability --inline-suppr --suppress=missingIncludeSystem -Iengine -Irender -Iserver engine render server cli

lint-tidy/%: % FORCE
	$(Q)out=$$(clang-tidy --quiet $* -- $(TIDY_FLAGS) 2>&1); rc=$$?; \
	  printf '%s\n' "$$out" | grep -v -e 'warnings\? generated\.$$' -e '^$$' || true; exit $$rc

clean:
	rm -rf build

-include $(shell find build -name '*.d' 2>/dev/null)
