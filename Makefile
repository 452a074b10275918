# cranedyn: one non-recursive Makefile. `make` builds, `make test` tests,
# `make run` serves the reference crane, `make bench` measures.
.DELETE_ON_ERROR:
.SUFFIXES:
.DEFAULT_GOAL := all

CC      ?= gcc
B       := build
OPT     ?= -O2
CFLAGS  ?=
CPPFLAGS_ALL := -D_GNU_SOURCE -Iengine -Irender -Iserver -Itests
CFLAGS_ALL := -std=c11 -Wall -Wextra -Werror $(OPT) -g -MMD -MP $(CFLAGS)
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
PKG_RENDER := osmesa glu libpng cairo freetype2 libavcodec libavformat libavutil libswscale
PKG_SERVER := libmicrohttpd
pc = $(shell pkg-config --cflags $(1) 2>/dev/null)
pl = $(shell pkg-config --libs $(1) 2>/dev/null)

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
SERVERBIN := $(B)/crane-server
TEST_ENGINE := $(B)/tests/test_engine
TEST_RENDER := $(B)/tests/test_render
TEST_SERVER := $(B)/tests/test_server

all: $(CLI) $(if $(wildcard server/main.c),$(SERVERBIN))

$(B)/%.o: %.c
	@mkdir -p $(@D)
	@$(if $(Q),echo "  CC    $<")
	$(Q)$(CC) $(CPPFLAGS_ALL) $(CFLAGS_ALL) $(call pc,$(PKG_ENGINE) $(PKG_RENDER) $(PKG_SERVER)) -c $< -o $@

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
ENGINE_HOT := kinematics dynamics supports newmark sample simulate stability
ifeq ($(OPT)$(SANITIZE),-O2)
$(ENGINE_HOT:%=$(B)/engine/%.o): CFLAGS_ALL += -O3
endif

$(LIB_ENGINE): $(ENGINE_OBJ) $(SRCLIST)
$(LIB_RENDER): $(RENDER_OBJ) $(SRCLIST)
$(LIB_SERVER): $(SERVER_OBJ) $(SRCLIST)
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

CLI_SRC := $(sort $(wildcard cli/*.c))
$(CLI): $(CLI_SRC:%.c=$(B)/%.o) $(if $(RENDER_SRC),$(LIB_RENDER)) $(LIB_ENGINE)
	@$(if $(Q),echo "  LD    $@")
	$(Q)$(CC) $(LDSAN) -o $@ $(filter %.o %.a,$^) $(if $(RENDER_SRC),$(LIBS_RENDER)) $(LIBS_ENGINE) -lpthread

$(SERVERBIN): $(B)/server/main.o $(LIB_SERVER) $(LIB_RENDER) $(LIB_ENGINE)
	@$(if $(Q),echo "  LD    $@")
	$(Q)$(CC) $(LDSAN) -o $@ $(filter %.o %.a,$^) $(LIBS_SERVER) $(LIBS_RENDER) $(LIBS_ENGINE) -lpthread

# the OpenAPI document is embedded with .incbin
$(B)/server/openapi.o: server/openapi.json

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

TEST_BINS := $(TEST_ENGINE) $(if $(TEST_RENDER_SRC),$(TEST_RENDER)) $(if $(TEST_SERVER_SRC),$(TEST_SERVER))

.PHONY: FORCE all deps test test-unit asan run bench clean fmt lint fuzz fuzz-bins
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

test-unit: all $(TEST_BINS)
	$(Q)bash scripts/run-tests.sh --unit

# Every fuzz target for FUZZ_SECONDS (default 60) from its committed
# corpus; the crashing inputs under tests/fuzz/regressions/ are replayed first.
FUZZ_SECONDS ?= 60
fuzz:
	$(Q)$(MAKE) --no-print-directory FUZZ=1 fuzz-bins
	$(Q)FUZZ_SECONDS=$(FUZZ_SECONDS) bash tests/fuzz/run.sh

asan:
	$(Q)$(MAKE) --no-print-directory SANITIZE=address,undefined OPT=-O1 test-bins-san
	$(Q)for t in $(subst build/,build/san/,$(TEST_BINS)); do $$t || exit 1; done

run: deps all
	$(Q)./$(SERVERBIN) --bind 127.0.0.1 --port 8080 --static static

bench: all $(BENCH_ENGINE) $(RENDER_BENCH)
	$(Q)bash bench/run.sh

# make fmt: clang-format -i with the committed .clang-format, on every C
# file or only on FMT_FILES (`make fmt FMT_FILES=engine/study.c`);
# make fmt-check lists the files fmt would change and never fails.
FMT_FILES ?= $(sort $(wildcard engine/*.[ch] render/*.[ch] server/*.[ch] cli/*.[ch] \
  tests/*.[ch] tests/*/*.[ch] bench/*.[ch]))
.PHONY: fmt-check lint-cppcheck
fmt:
	$(Q)clang-format -i --style=file $(FMT_FILES)

fmt-check:
	$(Q)n=0; for f in $(FMT_FILES); do \
	  clang-format --style=file "$$f" | cmp -s - "$$f" || { echo "fmt: $$f differs"; n=$$((n+1)); }; \
	done; echo "fmt-check: $$n of $(words $(FMT_FILES)) files differ from .clang-format (make fmt fixes them)"

# make lint: cppcheck, then clang-tidy (.clang-tidy) on every source.
# clang-tidy runs once per file: clang-tidy 14 given several files reports
# a false "vsnprintf called with an uninitialized va_list" in every file
# after the first (LLVM bug 41311); one file per run also lets `make -j lint`
# check in parallel. The "N warnings generated" count of the suppressed
# system-header warnings is dropped; the exit status is clang-tidy's.
LINT_SRC := $(ENGINE_SRC) $(RENDER_SRC) $(SERVER_SRC) $(wildcard server/main.c) $(CLI_SRC)
TIDY_FLAGS := $(CPPFLAGS_ALL) -std=c11 $(call pc,$(PKG_ENGINE) $(PKG_RENDER) $(PKG_SERVER))
lint: lint-cppcheck $(LINT_SRC:%=lint-tidy/%)

lint-cppcheck:
	$(Q)cppcheck --quiet --error-exitcode=1 --enable=warning,performance,portability --inline-suppr --suppress=missingIncludeSystem -Iengine -Irender -Iserver engine render server cli

lint-tidy/%: % FORCE
	$(Q)out=$$(clang-tidy --quiet $* -- $(TIDY_FLAGS) 2>&1); rc=$$?; \
	  printf '%s\n' "$$out" | grep -v -e 'warnings\? generated\.$$' -e '^$$' || true; exit $$rc

clean:
	rm -rf build

-include $(shell find build -name '*.d' 2>/dev/null)
