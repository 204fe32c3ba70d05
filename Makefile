# gearwatch: top-level build.
#   make            build build/gearwatchd and build/gearwatch
#   make demo       the README's main job
#   make check      build, quality gates (gcc -Werror, clang, cppcheck, clang-tidy, the
#                   include rules of tests/check-layers) and every test
#   make sanitize   build and run the tests under ASan+UBSan
#   make tsan       build with ThreadSanitizer, run the threaded tests with GW_TSAN=1
#   make bench      benchmarks (figures, never assertions)
#   make signatures regenerate etc/signatures.json from the model (about 15 s; 1-2 min torsional)
#   make seed-figures  docs/img/seed-*.png, the planar model against the seed paper (20 s)
#   make eval       measure the diagnosis, write docs/evaluation.md and README's headline
#                   (about 40 minutes the first time, minutes once its recordings are cached)
#   make eval-smoke every part of make eval on the smallest grid, writing nothing (CI)
#   make install PREFIX=/usr/local DESTDIR=...
# Missing Debian packages are installed first by tools/install-deps.
# Quiet unless V=1; parallel-safe; every knob below can be set on the command line.

# The release, printed by gearwatch --version and gearwatchd --version.
VERSION    := 0.12.0

PREFIX     ?= /usr/local
BINDIR     ?= $(PREFIX)/bin
SBINDIR    ?= $(PREFIX)/sbin
MANDIR     ?= $(PREFIX)/share/man
DATADIR    ?= $(PREFIX)/share/gearwatch
SYSCONFDIR ?= /etc
UNITDIR    ?= /lib/systemd/system
DESTDIR    ?=

CC      ?= cc
BUILD   ?= build
CFLAGS  ?= -O2 -g
LDFLAGS ?=
WERROR  ?= 1
.DEFAULT_GOAL := all
PKGS    := alsa fftw3 fftw3f libzmq libsystemd inih jansson sndfile sqlite3 libmicrohttpd cmocka
# only gearwatch (its bridge command) links these, not gearwatchd
BRIDGE_PKGS := libmosquitto libpq

ifeq ($(V),1)
Q :=
say = @true
else
Q := @
say = @printf '  %-7s %s\n' '$(1)' '$(2)'
endif

WARN := -Wall -Wextra -Wshadow -Wmissing-prototypes -Wformat=2 $(if $(filter 1,$(WERROR)),-Werror)
# Include paths by layer, so that a header a layer may not use is not even found: common/
# sees only itself (its rooms include one another as "dsp/cot.h", "conf/config.h"), model/ and
# daemon/ see common/, tools/ see common/ and model/; tests see everything.
# tests/check-layers holds the whole rule (which room of common/ may use which).
INC_common := -Icommon
INC_model  := -Icommon
INC_daemon := -Icommon
INC_tools  := -Icommon -Imodel
INC_tests  := -Icommon -Imodel -Idaemon -Itools
inc_for = $(INC_$(firstword $(subst /, ,$(1))))
DEFS := -DGW_SYSCONFDIR='"$(SYSCONFDIR)"' -DGW_DATADIR='"$(DATADIR)"' -DGW_VERSION='"$(VERSION)"'
# -fno-math-errno: nothing reads errno after libm, and sqrt becomes one instruction the
# compiler can vectorise; -ffp-contract=off: no fused multiply-add where the target has one
# (MARCH), so that a vector loop and its scalar tail round alike and results do not depend
# on how a stream is cut. MARCH=native (or any -march value) tunes for a CPU; the default
# is the portable x86-64 baseline.
# -fvect-cost-model=cheap (gcc; clang vectorises at -O2 anyway, and refuses the flag: the
# fuzz targets, built with clang whatever CC is, leave it out): gcc's -O2 vectorises only
# loops that need no scalar tail; float sums are never reordered without -ffast-math, so the
# results stay the same to the bit.
MARCH   ?=
VECT_FLAG := $(shell echo 'int x;' | $(CC) -Werror -fvect-cost-model=cheap -x c -c -o /dev/null - 2>/dev/null && echo -fvect-cost-model=cheap)
OPT_FLAGS := -fno-math-errno -ffp-contract=off $(VECT_FLAG) $(if $(MARCH),-march=$(MARCH))
ALL_CFLAGS = -std=gnu17 $(WARN) $(CFLAGS) $(OPT_FLAGS) -MMD -MP $(DEFS) $(PKG_CFLAGS) $(BRIDGE_CFLAGS)
ALL_LDLIBS = $(PKG_LIBS) -lm -lpthread

# Package flags are computed once, after the dependencies are installed. GNU make rebuilds an
# included makefile before reading the rest, so a fresh machine gets its packages on the first
# 'make' of any kind (except clean).
NODEPS_GOALS := clean distclean
ifeq ($(filter-out $(NODEPS_GOALS),$(or $(MAKECMDGOALS),all)),)
else
-include $(BUILD)/config.mk
endif
$(BUILD)/config.mk: tools/debian-packages.txt tools/install-deps Makefile
	$(call say,DEPS,$@)
	$(Q)tools/install-deps
	$(Q)mkdir -p $(@D)
	$(Q){ echo "PKG_CFLAGS := $$(pkg-config --cflags $(PKGS))"; \
	     echo "PKG_LIBS := $$(pkg-config --libs $(PKGS))"; \
	     echo "BRIDGE_CFLAGS := $$(pkg-config --cflags $(BRIDGE_PKGS))"; \
	     echo "BRIDGE_LIBS := $$(pkg-config --libs $(BRIDGE_PKGS))"; } > $@.tmp && mv $@.tmp $@

COMMON_SRC := $(sort $(wildcard common/*/*.c))
MODEL_SRC  := $(sort $(wildcard model/*.c))
DAEMON_SRC := $(filter-out daemon/main.c,$(sort $(wildcard daemon/*.c)))
TOOLS_SRC  := $(sort $(wildcard tools/*.c tools/plot/*.c))
UNIT_SRC   := $(sort $(wildcard tests/unit/test_*.c))
BENCH_SRC  := $(sort $(wildcard tests/bench/bench_*.c))

obj = $(patsubst %.c,$(BUILD)/obj/%.o,$(1))
LIBCOMMON := $(BUILD)/libgwcommon.a
LIBMODEL  := $(BUILD)/libgwmodel.a
LIBDAEMON := $(BUILD)/libgwdaemon.a
LIBS      := $(LIBDAEMON) $(LIBMODEL) $(LIBCOMMON)
DAEMON_LIBS := $(LIBDAEMON) $(LIBCOMMON)
TOOLS_LIBS  := $(LIBMODEL) $(LIBCOMMON)
UNIT_BIN  := $(patsubst tests/unit/%.c,$(BUILD)/tests/%,$(UNIT_SRC))
BENCH_BIN := $(patsubst tests/bench/%.c,$(BUILD)/bench/%,$(BENCH_SRC))
ALL_OBJ   := $(call obj,$(COMMON_SRC) $(MODEL_SRC) $(DAEMON_SRC) daemon/main.c $(TOOLS_SRC) $(UNIT_SRC) $(BENCH_SRC))

.PHONY: signatures eval eval-smoke
.PHONY: all demo check check-clang check-cppcheck check-tidy check-layers test tests sanitize bench install clean distclean
all: $(BUILD)/gearwatchd $(BUILD)/gearwatch

$(BUILD)/obj/%.o: %.c | $(BUILD)/config.mk
	$(call say,CC,$<)
	$(Q)mkdir -p $(@D)
	$(Q)$(CC) $(ALL_CFLAGS) $(call inc_for,$<) -c $< -o $@

define archive
	$(call say,AR,$@)
	$(Q)rm -f $@
	$(Q)$(AR) rcs $@ $^
endef
$(LIBCOMMON): $(call obj,$(COMMON_SRC)) ; $(archive)
$(LIBMODEL): $(call obj,$(MODEL_SRC)) ; $(archive)
$(LIBDAEMON): $(call obj,$(DAEMON_SRC)) ; $(archive)

define link
	$(call say,LD,$@)
	$(Q)mkdir -p $(@D)
	$(Q)$(CC) $(CFLAGS) $(LDFLAGS) -o $@ $(filter %.o,$^) $(filter %.a,$^) $(ALL_LDLIBS)
endef
$(BUILD)/gearwatchd: $(call obj,daemon/main.c) $(DAEMON_LIBS) ; $(link)
$(BUILD)/gearwatch: $(call obj,$(TOOLS_SRC)) $(TOOLS_LIBS)
	$(call say,LD,$@)
	$(Q)mkdir -p $(@D)
	$(Q)$(CC) $(CFLAGS) $(LDFLAGS) -o $@ $(filter %.o,$^) $(filter %.a,$^) $(BRIDGE_LIBS) $(ALL_LDLIBS)
$(BUILD)/tests/%: $(BUILD)/obj/tests/unit/%.o $(LIBS) ; $(link)
$(BUILD)/bench/%: $(BUILD)/obj/tests/bench/%.o $(LIBS) ; $(link)

tests: all $(UNIT_BIN)

test: tests
	$(Q)GW_BUILD=$(BUILD) tests/run-tests

demo: all
	$(Q)GW_BUILD=$(BUILD) tools/demo

# Quality gates: gcc with -Werror (the default build), clang, cppcheck, clang-tidy, the
# include rules between the rooms, then every test.
check: check-layers tests check-clang check-cppcheck check-tidy
	$(Q)GW_BUILD=$(BUILD) tests/run-tests

check-layers:
	$(call say,LAYERS,tests/check-layers)
	$(Q)tests/check-layers

check-clang: | $(BUILD)/config.mk
	$(Q)$(MAKE) --no-print-directory BUILD=$(BUILD)/clang CC=clang tests

check-cppcheck: | $(BUILD)/config.mk
	$(call say,CPPCHK,common model daemon tools)
	$(Q)cppcheck -q --error-exitcode=1 --std=c11 --enable=warning,performance,portability \
		--inline-suppr --suppress=missingIncludeSystem $(INC_tests) -itools/examples \
		common model daemon tools

# clang-tidy with the checks of .clang-tidy (every warning an error) on the shipped sources;
# one stamp per file, so that it runs in parallel and again only for what changed.
TIDY_SRC   := $(COMMON_SRC) $(MODEL_SRC) $(DAEMON_SRC) daemon/main.c $(TOOLS_SRC)
TIDY_STAMP := $(patsubst %.c,$(BUILD)/tidy/%.ok,$(TIDY_SRC))
TIDY_FLAGS  = -std=gnu17 $(DEFS) $(PKG_CFLAGS) $(BRIDGE_CFLAGS)
check-tidy: $(TIDY_STAMP)
$(BUILD)/tidy/%.ok: %.c .clang-tidy $(wildcard common/*/*.h model/*.h daemon/*.h tools/*.h tools/*/*.h) | $(BUILD)/config.mk
	$(call say,TIDY,$<)
	$(Q)mkdir -p $(@D)
	$(Q)clang-tidy --quiet $< -- $(TIDY_FLAGS) $(call inc_for,$<) 2>/dev/null || { \
		clang-tidy --quiet $< -- $(TIDY_FLAGS) $(call inc_for,$<); exit 1; }
	$(Q)touch $@

SAN_FLAGS := -O1 -g -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
sanitize: | $(BUILD)/config.mk
	$(Q)$(MAKE) --no-print-directory BUILD=$(BUILD)/sanitize CFLAGS="$(SAN_FLAGS)" LDFLAGS="$(SAN_FLAGS)" tests
	$(Q)GW_BUILD=$(BUILD)/sanitize GW_SANITIZE=1 ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
		UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 tests/run-tests

# ThreadSanitizer where our code runs in more than one thread: gearwatchd (main loop,
# acquisition, publisher, history writer, ZAP handler) under the integration tests that
# start it, and the unit tests of the ring and of the ALSA driver's reopen; there the tests
# run the plain build's gearwatch (GW_CLI): the simulator under TSan would take most of the
# time. Then the commands of gearwatch that run threads of ours, web (libmicrohttpd's and
# the live stream's) and bridge (receiver, MQTT, PostgreSQL), under their tests with the
# TSan build of gearwatch (TSAN_CLI_TESTS). Every report fails its test (tests/run-tests);
# tests/tsan.supp says why each of its entries is not a race of ours.
TSAN_FLAGS := -O1 -g -fsanitize=thread -fno-omit-frame-pointer
TSAN_TESTS ?= test_ring test_source_alsa daemon_* fault_* history_* diagnosis_daemon \
	      bad_input_audio bad_input_candump cli_subscribe people_*
TSAN_CLI_TESTS ?= web_api web_flood bridge_mqtt bridge_postgres bridge_spool bridge_tls
TSAN_RUN = GW_BUILD=$(BUILD)/tsan GW_TSAN=1 \
	TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$(CURDIR)/tests/tsan.supp" \
	tests/run-tests
.PHONY: tsan
tsan: $(BUILD)/gearwatch
	$(Q)$(MAKE) --no-print-directory BUILD=$(BUILD)/tsan CFLAGS="$(TSAN_FLAGS)" LDFLAGS="$(TSAN_FLAGS)" tests
	$(Q)GW_CLI=$(abspath $(BUILD))/gearwatch GW_TESTS="$(or $(GW_TESTS),$(TSAN_TESTS))" $(TSAN_RUN)
	$(Q)$(if $(GW_TESTS),:,GW_CLI=$(abspath $(BUILD))/tsan/gearwatch GW_TESTS="$(TSAN_CLI_TESTS)" $(TSAN_RUN))

bench: all $(BENCH_BIN)
	$(Q)GW_BUILD=$(BUILD) tests/bench/run-bench

# The model's reference fault signatures for the shipped rig, from the model [model] kind
# names. Generation takes about 15 s (planar; one to two minutes with the torsional model),
# so the result is shipped in etc/ and this target only remakes it.
signatures: $(BUILD)/gearwatch
	$(call say,SIG,etc/signatures.json)
	$(Q)$(BUILD)/gearwatch signatures -c etc/gearwatch.conf -o etc/signatures.json

# The pictures of docs/seed-comparison.md (docs/img/seed-*.png): the planar model against the
# seed paper's results, about 20 s; build/seed-figures/numbers.txt holds the numbers it quotes.
.PHONY: seed-figures
seed-figures: $(BUILD)/gearwatch
	$(Q)GW_BUILD=$(BUILD) timeout 300 tools/seed-figures

# The measured detection performance (never part of make check).
eval: all
	$(Q)GW_BUILD=$(BUILD) tests/eval/run-eval

eval-smoke: all
	$(Q)GW_BUILD=$(BUILD) tests/eval/run-eval --smoke

install: all
	install -d $(DESTDIR)$(BINDIR) $(DESTDIR)$(SBINDIR) $(DESTDIR)$(UNITDIR) \
		$(DESTDIR)$(SYSCONFDIR)/gearwatch $(DESTDIR)$(MANDIR)/man1 $(DESTDIR)$(MANDIR)/man5 \
		$(DESTDIR)$(MANDIR)/man8 $(DESTDIR)$(DATADIR)
	install -m 755 $(BUILD)/gearwatch $(DESTDIR)$(BINDIR)/gearwatch
	install -m 755 $(BUILD)/gearwatchd $(DESTDIR)$(SBINDIR)/gearwatchd
	install -m 644 etc/gearwatch.conf $(DESTDIR)$(SYSCONFDIR)/gearwatch/gearwatch.conf
	install -m 644 etc/signatures.json $(DESTDIR)$(SYSCONFDIR)/gearwatch/signatures.json
	install -m 644 etc/model-planar.conf $(DESTDIR)$(SYSCONFDIR)/gearwatch/model-planar.conf
	sed -e 's|@SBINDIR@|$(SBINDIR)|g' -e 's|@SYSCONFDIR@|$(SYSCONFDIR)|g' systemd/gearwatchd.service.in \
		> $(DESTDIR)$(UNITDIR)/gearwatchd.service
	chmod 644 $(DESTDIR)$(UNITDIR)/gearwatchd.service
	sed -e 's|@BINDIR@|$(BINDIR)|g' -e 's|@SYSCONFDIR@|$(SYSCONFDIR)|g' -e 's|@DATADIR@|$(DATADIR)|g' \
		systemd/gearwatch-web.service.in > $(DESTDIR)$(UNITDIR)/gearwatch-web.service
	chmod 644 $(DESTDIR)$(UNITDIR)/gearwatch-web.service
	install -d $(DESTDIR)$(DATADIR)/web
	install -m 644 web/index.html web/app.js web/style.css $(DESTDIR)$(DATADIR)/web/
	sed -e 's|@BINDIR@|$(BINDIR)|g' -e 's|@SYSCONFDIR@|$(SYSCONFDIR)|g' systemd/gearwatch-bridge.service.in \
		> $(DESTDIR)$(UNITDIR)/gearwatch-bridge.service
	chmod 644 $(DESTDIR)$(UNITDIR)/gearwatch-bridge.service
	install -m 644 man/gearwatch.1 $(DESTDIR)$(MANDIR)/man1/gearwatch.1
	install -m 644 man/gearwatch.conf.5 $(DESTDIR)$(MANDIR)/man5/gearwatch.conf.5
	install -m 644 man/gearwatchd.8 $(DESTDIR)$(MANDIR)/man8/gearwatchd.8
	install -D -m 644 man/gearwatch-messages.7 $(DESTDIR)$(MANDIR)/man7/gearwatch-messages.7

clean:
	rm -rf $(BUILD)
distclean: clean

-include $(ALL_OBJ:.o=.d)
.SECONDARY:

# --- Reliability (issue 8): fuzzing ----------------------------------------------------------
#   make fuzz              every libFuzzer target of tests/fuzz for FUZZ_SECONDS (default 60)
#   make fuzz-smoke        every target for FUZZ_SMOKE_SECONDS (default 10), for CI
#   make fuzz-crashes      re-run the committed reproducers of tests/fuzz/crashes/
# The libraries are rebuilt with clang, coverage instrumentation and ASan+UBSan into
# $(BUILD)/fuzz/lib; each tests/fuzz/fuzz_NAME.c becomes $(BUILD)/fuzz/fuzz_NAME.
FUZZ_SECONDS       ?= 60
FUZZ_SMOKE_SECONDS ?= 10
FUZZ_SRC  := $(sort $(wildcard tests/fuzz/fuzz_*.c))
FUZZ_BIN  := $(patsubst tests/fuzz/%.c,$(BUILD)/fuzz/%,$(FUZZ_SRC))
FUZZ_SAN  := -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=undefined
FUZZ_LIBS := $(BUILD)/fuzz/lib/libgwdaemon.a $(BUILD)/fuzz/lib/libgwmodel.a $(BUILD)/fuzz/lib/libgwcommon.a
.PHONY: fuzz fuzz-smoke fuzz-build fuzz-crashes

fuzz-build: | $(BUILD)/config.mk
	$(Q)$(MAKE) --no-print-directory BUILD=$(BUILD)/fuzz/lib CC=clang \
		CFLAGS="$(FUZZ_SAN) -fsanitize=fuzzer-no-link" $(FUZZ_LIBS)
	$(Q)$(MAKE) --no-print-directory $(FUZZ_BIN)

$(BUILD)/fuzz/fuzz_%: tests/fuzz/fuzz_%.c $(FUZZ_LIBS) | $(BUILD)/config.mk
	$(call say,FUZZ,$@)
	$(Q)mkdir -p $(@D)
	$(Q)clang $(filter-out -fvect-cost-model=cheap,$(ALL_CFLAGS)) $(INC_tests) $(FUZZ_SAN) -fsanitize=fuzzer \
		-o $@ $< $(FUZZ_LIBS) $(ALL_LDLIBS)

fuzz: fuzz-build
	$(Q)GW_BUILD=$(BUILD) FUZZ_SECONDS=$(FUZZ_SECONDS) tests/fuzz/run-fuzz

fuzz-smoke: fuzz-build
	$(Q)GW_BUILD=$(BUILD) FUZZ_SECONDS=$(FUZZ_SMOKE_SECONDS) tests/fuzz/run-fuzz

fuzz-crashes: fuzz-build
	$(Q)GW_BUILD=$(BUILD) tests/fuzz/replay-crashes

# --- Reliability (issue 8): soak, valgrind, unit exposure -------------------------------------
#   make soak          SOAK_SECONDS (default 3600) of simulated data through gearwatchd at full
#                      speed with a subscriber: RSS at start and end, nothing lost
#   make soak-smoke    the same for 600 s of stream (a few seconds)
#   make valgrind      every unit test under valgrind --leak-check=full --error-exitcode=1
#   make security      systemd-analyze security --offline=yes of the unit (limit EXPOSURE_MAX)
SOAK_SECONDS ?= 3600
.PHONY: soak soak-smoke valgrind security
soak: all
	$(Q)GW_BUILD=$(BUILD) SOAK_SECONDS=$(SOAK_SECONDS) tests/soak/run-soak
soak-smoke: all
	$(Q)GW_BUILD=$(BUILD) SOAK_SECONDS=600 tests/soak/run-soak
valgrind: tests
	$(Q)GW_BUILD=$(BUILD) tests/run-valgrind
security:
	$(Q)tests/security/exposure
