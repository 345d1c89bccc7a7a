# shigusa - HMM-based hand-gesture synthesis daemon.
#
#   make            build everything under $(BUILD) (default build/)
#   make run        install what building and serving need, build, simulate the
#                   default corpus, train the default model, serve it on
#                   127.0.0.1:$(RUN_PORT) in the foreground (the main job)
#   make check      install the test toolchain too, build and run every test
#                   (final line: "N passed, N failed")
#   make asan       the whole suite again under ASan + UBSan in build/asan
#   make tsan       the daemon's threaded tests under ThreadSanitizer (build/tsan)
#   make bench      benchmarks (figures go to docs/)
#   make viewer-shot  the viewer's browser test, its screenshots to docs/img/viewer*.png
#   make install    PREFIX=/usr/local DESTDIR=
#
# Dependency direction is enforced by include paths: core sees only core/,
# proto sees core/ and proto/, daemon sees everything.

BUILD    ?= build
RUN_PORT ?= 8080
PREFIX   ?= /usr/local
DESTDIR  ?=
CC       ?= cc
SAN      ?=
# What the programs link (make serve, make run) and what only the tests do
# (the dense reference solve); scripts/install-deps.sh --serve installs the
# first, without --serve both and the rest of the test toolchain.
SERVE_PKGS := jansson libmicrohttpd libsystemd libpq liblo
TEST_PKGS  := openblas lapacke
PKGS       := $(SERVE_PKGS) $(TEST_PKGS)

# the goals that install first (their recipes run make again) and those that
# need no package; serve, model and install need only SERVE_PKGS
NO_PKG_GOALS    := run check asan tsan deps clean help
SERVE_ONLY_GOALS := serve model corpus install $(NO_PKG_GOALS)
ifneq ($(shell pkg-config --exists $(SERVE_PKGS) && echo yes),yes)
  ifneq ($(filter-out $(NO_PKG_GOALS),$(or $(MAKECMDGOALS),all)),)
    $(error missing development packages ($(SERVE_PKGS)); run scripts/install-deps.sh --serve (to build and serve) or 'make deps' (everything, the tests too))
  endif
endif
ifneq ($(shell pkg-config --exists $(PKGS) && echo yes),yes)
  ifneq ($(filter-out $(SERVE_ONLY_GOALS),$(or $(MAKECMDGOALS),all)),)
    $(error missing development packages for the tests ($(TEST_PKGS)); run scripts/install-deps.sh or 'make deps')
  endif
endif

WARN     := -Wall -Wextra -Wshadow -Wstrict-prototypes -Wmissing-prototypes
ifeq ($(CI),true)
  WARN   += -Werror
endif
OPT      ?= -O2
CFLAGS   ?= $(OPT) -g
SAN_ON   := -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
TSAN_ON  := -fsanitize=thread -fno-omit-frame-pointer
SANFLAGS := $(if $(TSAN),$(TSAN_ON),$(if $(SAN),$(SAN_ON)))
BASEFLAGS := -std=c11 -D_DEFAULT_SOURCE $(WARN) $(SANFLAGS) -MMD -MP
PKG_CFLAGS := $(shell pkg-config --cflags $(SERVE_PKGS) 2>/dev/null) \
              $(shell pkg-config --cflags $(TEST_PKGS) 2>/dev/null)
CORE_LIBS := $(shell pkg-config --libs jansson 2>/dev/null) -lm
LDFLAGS  += $(SANFLAGS)

CORE_SRC  := $(wildcard core/*.c)
PROTO_SRC := $(wildcard proto/*.c)
CONF_SRC  := $(wildcard config/*.c)
CORE_OBJ  := $(CORE_SRC:%.c=$(BUILD)/%.o) $(BUILD)/core/shapes_builtin.o
PROTO_OBJ := $(PROTO_SRC:%.c=$(BUILD)/%.o)
CONF_OBJ  := $(CONF_SRC:%.c=$(BUILD)/%.o)
LIBCORE   := $(BUILD)/libshgcore.a
LIBPROTO  := $(BUILD)/libshgproto.a
LIBCONF   := $(BUILD)/libshgconf.a

TEST_SRC  := $(wildcard tests/test_*.c)
TEST_BIN  := $(TEST_SRC:tests/%.c=$(BUILD)/tests/%)

CLI       := $(BUILD)/shigusa
CLI_SRC   := $(wildcard daemon/cli/*.c)
CLI_OBJ   := $(CLI_SRC:%.c=$(BUILD)/%.o)
DAEMON    := $(BUILD)/shigusad
STORE_SRC := $(wildcard daemon/store/*.c)
STORE_OBJ := $(STORE_SRC:%.c=$(BUILD)/%.o)
DAEMON_OBJ := $(BUILD)/daemon/shigusad.o $(BUILD)/daemon/server.o $(BUILD)/daemon/pool.o \
              $(BUILD)/daemon/metrics.o $(BUILD)/daemon/cluster.o $(BUILD)/daemon/viewer.o \
              $(BUILD)/daemon/paths.o $(BUILD)/daemon/http.o $(BUILD)/daemon/cache.o \
              $(BUILD)/daemon/holder.o $(BUILD)/daemon/routes.o $(BUILD)/daemon/synthesis.o \
              $(BUILD)/daemon/stream.o $(BUILD)/daemon/session.o $(BUILD)/daemon/training.o \
              $(BUILD)/daemon/recordings.o $(BUILD)/daemon/openapi.o $(BUILD)/daemon/models.o \
              $(BUILD)/daemon/www.o \
              $(BUILD)/daemon/log.o $(STORE_OBJ)
DAEMON_LIBS := $(shell pkg-config --libs libmicrohttpd libsystemd jansson libpq 2>/dev/null) -lpthread -lm
BENCH_SRC := $(wildcard tests/bench_*.c)
BENCH_BIN := $(BENCH_SRC:tests/%.c=$(BUILD)/tests/%)
HTS_ANGLES := $(BUILD)/tests/hts-angles
MODEL     := $(BUILD)/default.shg

MAN_PAGES := $(BUILD)/man/shigusa.1 $(BUILD)/man/shigusad.8 $(BUILD)/man/shigusad.conf.5

.PHONY: all serve run check asan tsan bench clean install deps corpus model calibration figures experiment motion-report viewer-shot real-data profile fuzz help
all: $(CLI) $(DAEMON) $(TEST_BIN) $(BENCH_BIN) $(HTS_ANGLES) $(MAN_PAGES)
# the programs and their man pages, without the tests (make run builds this)
serve: $(CLI) $(DAEMON) $(MAN_PAGES)
.SECONDARY:

# The MLPG inner loops run over the 45 contiguous dimensions; -O3 lets GCC
# vectorise them (GCC 12 at -O2 vectorises none).  Measured in make bench.
# The contact check's geometry (FK, clearances, the scan, the nearest pose
# and its QP) gains 9 % from it too (docs/hand-volume.md); the same bits (no
# contraction in -std=c11).
$(BUILD)/core/mlpg.o: OPT := -O3
$(BUILD)/core/hand.o: OPT := -O3
$(BUILD)/core/hand_volume.o: OPT := -O3
$(BUILD)/core/hand_separate.o: OPT := -O3
$(BUILD)/core/nnqp.o: OPT := -O3

$(BUILD)/core/%.o: core/%.c
	@mkdir -p $(@D)
	$(CC) $(BASEFLAGS) $(CFLAGS) $(PKG_CFLAGS) -Icore -c $< -o $@
$(BUILD)/proto/%.o: proto/%.c
	@mkdir -p $(@D)
	$(CC) $(BASEFLAGS) $(CFLAGS) $(PKG_CFLAGS) -Icore -Iproto -c $< -o $@
$(BUILD)/config/%.o: config/%.c
	@mkdir -p $(@D)
	$(CC) $(BASEFLAGS) $(CFLAGS) $(PKG_CFLAGS) -Icore -Iconfig -c $< -o $@
$(BUILD)/daemon/%.o: daemon/%.c
	@mkdir -p $(@D)
	$(CC) $(BASEFLAGS) $(CFLAGS) $(PKG_CFLAGS) -DSHG_DATADIR='"$(PREFIX)/share/shigusa"' \
	    -Icore -Iproto -Iconfig -Idaemon -Idaemon/store -c $< -o $@
# The viewer's page, script and style, compiled into the daemon (viewer.h).
WWW_FILES := daemon/www/index.html daemon/www/viewer.js daemon/www/viewer.css
$(BUILD)/daemon/www.c: $(WWW_FILES) scripts/embed.sh
	@mkdir -p $(@D)
	scripts/embed.sh $(WWW_FILES) > $@.tmp && mv $@.tmp $@
$(BUILD)/daemon/www.o: $(BUILD)/daemon/www.c
	$(CC) $(BASEFLAGS) $(CFLAGS) -Icore -Idaemon -c $< -o $@
# The shape table (config/shapes.txt), compiled into the core as the
# built-in table of the simulator and the trainer (shapes.h).
$(BUILD)/core/shapes_builtin.c: config/shapes.txt
	@mkdir -p $(@D)
	{ echo '/* generated from config/shapes.txt - do not edit */'; \
	  echo '#include <stddef.h>'; \
	  echo 'extern const unsigned char shg_shapes_builtin_text[];'; \
	  echo 'extern const size_t shg_shapes_builtin_len;'; \
	  echo 'const unsigned char shg_shapes_builtin_text[] = {'; \
	  od -An -v -tx1 config/shapes.txt | sed -e 's/\([0-9a-f][0-9a-f]\)/0x\1,/g' -e 's/ //g'; \
	  echo '0};'; \
	  echo 'const size_t shg_shapes_builtin_len = sizeof shg_shapes_builtin_text - 1;'; } > $@.tmp && mv $@.tmp $@
$(BUILD)/core/shapes_builtin.o: $(BUILD)/core/shapes_builtin.c
	$(CC) $(BASEFLAGS) $(CFLAGS) -c $< -o $@
# SHG_SRCDIR: the tests change to the checkout first (tests/check.h), so
# they find its files from any working directory.
$(BUILD)/tests/%.o: tests/%.c
	@mkdir -p $(@D)
	$(CC) $(BASEFLAGS) $(CFLAGS) $(PKG_CFLAGS) -DSHG_SRCDIR='"$(CURDIR)"' \
	    -Icore -Iproto -Iconfig -Idaemon -Idaemon/store -Itests -c $< -o $@

$(LIBCORE): $(CORE_OBJ)
	@rm -f $@
	ar rcs $@ $^
$(LIBPROTO): $(PROTO_OBJ)
	@rm -f $@
	ar rcs $@ $^
$(LIBCONF): $(CONF_OBJ)
	@rm -f $@
	ar rcs $@ $^

$(CLI): $(CLI_OBJ) $(BUILD)/daemon/paths.o $(LIBPROTO) $(LIBCORE)
	$(CC) $(LDFLAGS) -o $@ $^ $(CORE_LIBS) $(shell pkg-config --libs liblo 2>/dev/null)

$(DAEMON): $(DAEMON_OBJ) $(LIBPROTO) $(LIBCONF) $(LIBCORE)
	$(CC) $(LDFLAGS) -o $@ $^ $(DAEMON_LIBS)

# Man pages: two written by hand, shigusad.conf(5) generated from the key
# table (config/config.c), the same table as --print-config.
$(BUILD)/man/%: docs/man/%
	@mkdir -p $(@D)
	cp $< $@
$(BUILD)/man/shigusad.conf.5: $(DAEMON)
	@mkdir -p $(@D)
	$(DAEMON) --print-config=man > $@.tmp && mv $@.tmp $@

# Tests and benches that compare against outside references link them too.
REF_LIBS  := $(shell pkg-config --libs lapacke 2>/dev/null) -lHTSEngine
# the store contract links the daemon's stores themselves (and their log)
$(BUILD)/tests/test_store: $(BUILD)/tests/test_store.o $(STORE_OBJ) $(BUILD)/daemon/log.o $(LIBCORE)
	$(CC) $(LDFLAGS) -o $@ $^ $(CORE_LIBS) $(shell pkg-config --libs libpq libsystemd 2>/dev/null) -lpthread
# the pool's rules on the daemon's pool itself
$(BUILD)/tests/test_pool: $(BUILD)/tests/test_pool.o $(BUILD)/daemon/pool.o $(BUILD)/daemon/log.o
	$(CC) $(LDFLAGS) -o $@ $^ $(shell pkg-config --libs libsystemd 2>/dev/null) -lpthread
$(BUILD)/tests/test_%: $(BUILD)/tests/test_%.o $(LIBPROTO) $(LIBCONF) $(LIBCORE)
	$(CC) $(LDFLAGS) -o $@ $^ $(CORE_LIBS) $(REF_LIBS) -lpthread
$(BUILD)/tests/bench_%: $(BUILD)/tests/bench_%.o $(LIBPROTO) $(LIBCONF) $(LIBCORE)
	$(CC) $(LDFLAGS) -o $@ $^ $(CORE_LIBS) $(REF_LIBS)
# hts_engine_API alone on an exported voice (docs/htsvoice.md): no shigusa code
$(HTS_ANGLES): $(BUILD)/tests/hts_angles.o
	$(CC) $(LDFLAGS) -o $@ $^ -lHTSEngine -lm

# The default corpus: deterministic, regenerated when the simulator changes.
CORPUS := $(BUILD)/corpus
$(CORPUS)/.stamp: $(CLI)
	$(CLI) simulate --seed 1 $(CORPUS)
	@touch $@
corpus: $(CORPUS)/.stamp

# The default model: the shape protocol (docs/hand-shapes.md), ten shapes
# that show every finger state, so that every shape of config/shapes.txt is
# generated from its states; retrained when the corpus, the trainer or the
# shipped configuration changes.
$(MODEL): $(CORPUS)/.stamp $(CLI) config/shapes.txt $(wildcard config/windows/*.win)
	$(CLI) train --corpus $(CORPUS)/protocol -o $@
model: $(MODEL)

# docs/calibration.md: simulated corpus vs ../shared/data/real (not shipped)
calibration: $(CORPUS)/.stamp
	scripts/calibrate.py --corpus $(CORPUS) --shigusa $(CLI)

# README figures, from the simulated held-out recording of g 1 c 3 4 p
figures: $(CORPUS)/.stamp
	$(CLI) render --title "simulated recording of g 1 c 3 4 p (held-out)" \
	    -o docs/img/heldout-g1c34p.svg $(CORPUS)/heldout/heldout-g1c34p.json
	$(CLI) render --frames 96 -o docs/img/pose-1.svg $(CORPUS)/heldout/heldout-g1c34p.json

# docs/experiment.md and docs/img/exp-*.svg: the paper's experiment
experiment: all
	scripts/experiment.py --build $(BUILD)

# docs/synthesis.md's motion tables (shigusa motion on the default model and
# on models of other simulator seeds) and docs/img/motion.svg
# docs/real-data.md from ../shared/data/real (skips without it).
real-data: all
	scripts/real-data.py --build $(BUILD)

motion-report: all $(MODEL)
	scripts/motion-report.py --build $(BUILD)
	scripts/motion-plot.py --build $(BUILD)

# libFuzzer (clang) on every parser, one binary per target, each with its
# seed corpus in tests/fuzz/NAME: make fuzz FUZZ_SECONDS=60 (time per
# target), FUZZ_RUNS=10000000 (executions per target, within the time),
# FUZZ_TARGETS="bvh model" (a subset).  A finding stops the run and leaves
# its input in $(BUILD)/fuzz/ (crash-*); the figures: docs/daemon.md.
FUZZ_SECONDS ?= 30
FUZZ_RUNS ?=
FUZZ_TARGETS ?= proto recording bvh model config questions windows matrix labels query accept train rig \
                audacity htk elan importmap glove import shapes shapesjson avatar
FUZZ_CC := clang -std=c11 -D_DEFAULT_SOURCE -DSHG_LIBFUZZER -g -O1 -fsanitize=fuzzer,address,undefined \
	$(PKG_CFLAGS) -Icore -Iproto -Iconfig -Itests
FUZZ_LIMIT = $(if $(FUZZ_RUNS),-runs=$(FUZZ_RUNS)) -max_total_time=$(FUZZ_SECONDS)
fuzz: $(BUILD)/core/shapes_builtin.c
	@mkdir -p $(BUILD)/fuzz
	@for t in $(FUZZ_TARGETS); do \
	    echo "== fuzz_$$t"; \
	    $(FUZZ_CC) -DSHG_FUZZ_TARGET=$$t tests/test_fuzz_parsers.c proto/*.c core/*.c config/*.c \
	        $(BUILD)/core/shapes_builtin.c \
	        -o $(BUILD)/fuzz/fuzz_$$t $(CORE_LIBS) || exit 1; \
	    mkdir -p $(BUILD)/fuzz/corpus-$$t; \
	    (cd $(BUILD)/fuzz && ./fuzz_$$t $(FUZZ_LIMIT) -max_len=131072 -print_final_stats=1 \
	        corpus-$$t $(CURDIR)/tests/fuzz/$$t >fuzz_$$t.log 2>&1); rc=$$?; \
	    grep -E '^Done|number_of_executed_units|ERROR|SUMMARY' $(BUILD)/fuzz/fuzz_$$t.log; \
	    [ $$rc -eq 0 ] || { tail -n 40 $(BUILD)/fuzz/fuzz_$$t.log; exit 1; }; \
	done

deps:
	scripts/install-deps.sh

run:
	@scripts/install-deps.sh --serve --if-missing
	@$(MAKE) --no-print-directory serve model
	@echo "corpus in $(CORPUS) (train/, heldout/); model in $(MODEL)"
	@test -s $(BUILD)/token || (umask 077; head -c 24 /dev/urandom | base64 > $(BUILD)/token)
	@echo "serving on http://127.0.0.1:$(RUN_PORT) (Ctrl-C stops); the API token is in $(BUILD)/token; try:"
	@echo "  curl -s -H 'Content-Type: application/json' -d '{\"labels\": \"g 1 c 3 4 p\"}' http://127.0.0.1:$(RUN_PORT)/v1/synthesize | head -c 300"
	@exec $(DAEMON) -m $(MODEL) -p $(RUN_PORT) --set state_dir=$(BUILD)/state \
	    --set token_file=$(BUILD)/token --set seed_corpus=$(CORPUS)/protocol

check:
	@scripts/install-deps.sh --if-missing
	@$(MAKE) --no-print-directory all
	@scripts/run-tests.sh $(BUILD)

bench: all
	@for b in $(BENCH_BIN); do echo "== $$b"; $$b || exit 1; done
	@echo "== scripts/bench-http.sh"; scripts/bench-http.sh $(BUILD)
	@echo "== scripts/bench-cluster.sh"; scripts/bench-cluster.sh $(BUILD)

asan:
	@$(MAKE) --no-print-directory BUILD=build/asan SAN=1 OPT=-O1 check

# ThreadSanitizer on the tests that run the daemon's threads (I/O, workers,
# training, reload; the replicas' agents; streams and live sessions): a data race
# fails them (halt_on_error).
TSAN_TESTS := test_daemon test_retrain test_hardening
tsan:
	@$(MAKE) --no-print-directory BUILD=build/tsan TSAN=1 OPT=-O1 all
	@for t in $(TSAN_TESTS); do echo "== build/tsan/tests/$$t"; \
	    SHG_BUILD=build/tsan TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1" \
	    build/tsan/tests/$$t || exit 1; done
	@echo "== tests/test_cluster.sh (build/tsan)"; SHG_BUILD=build/tsan CLUSTER_SESSIONS=3 \
	    TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1" sh tests/test_cluster.sh
	@echo "== tests/test_stream.sh (build/tsan: streams, live sessions)"; SHG_BUILD=build/tsan \
	    SHG_MODEL=$(MODEL) TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1" \
	    sh tests/test_stream.sh

# Where the uncached path spends its time (perf + wrk; docs/synthesis.md).
profile: all $(MODEL)
	scripts/profile-http.sh $(BUILD) json
	scripts/profile-http.sh $(BUILD) f32

# The screenshot in docs/daemon.md, made by the viewer's browser test.
viewer-shot: all
	SHG_BUILD=$(BUILD) SHG_VIEWER_SHOT=docs/img tests/test_viewer.sh

clean:
	rm -rf build

# Installed paths agree with PREFIX: the units name PREFIX/bin and
# PREFIX/share/doc; the programs find PREFIX/share/shigusa next to
# themselves at run time (daemon/paths.h), whatever PREFIX they were built
# with.  The configuration stays in /etc/shigusa (the unit's -c).
UNIT_SED := -e 's|/usr/local/bin/|$(PREFIX)/bin/|g' -e 's|/usr/local/share/|$(PREFIX)/share/|g'
install: $(CLI) $(DAEMON) $(MODEL) $(MAN_PAGES)
	install -d $(DESTDIR)$(PREFIX)/bin $(DESTDIR)$(PREFIX)/lib/systemd/system \
	    $(DESTDIR)$(PREFIX)/share/doc/shigusa/examples $(DESTDIR)/etc/shigusa \
	    $(DESTDIR)$(PREFIX)/share/shigusa/windows \
	    $(DESTDIR)$(PREFIX)/share/man/man1 $(DESTDIR)$(PREFIX)/share/man/man5 \
	    $(DESTDIR)$(PREFIX)/share/man/man8
	install -m 0755 $(CLI) $(DESTDIR)$(PREFIX)/bin/shigusa
	install -m 0755 $(DAEMON) $(DESTDIR)$(PREFIX)/bin/shigusad
	sed $(UNIT_SED) systemd/shigusad.service > $(DESTDIR)$(PREFIX)/lib/systemd/system/shigusad.service
	sed $(UNIT_SED) systemd/shigusad.socket > $(DESTDIR)$(PREFIX)/lib/systemd/system/shigusad.socket
	chmod 0644 $(DESTDIR)$(PREFIX)/lib/systemd/system/shigusad.service \
	    $(DESTDIR)$(PREFIX)/lib/systemd/system/shigusad.socket
	sed $(UNIT_SED) systemd/shigusad.service.d/token.conf.example \
	    > $(DESTDIR)$(PREFIX)/share/doc/shigusa/examples/token.conf
	sed $(UNIT_SED) systemd/shigusad.service.d/replica.conf.example \
	    > $(DESTDIR)$(PREFIX)/share/doc/shigusa/examples/replica.conf
	install -m 0644 config/nginx-shigusa.conf $(DESTDIR)$(PREFIX)/share/doc/shigusa/examples/
	install -d $(DESTDIR)$(PREFIX)/share/doc/shigusa/img
	install -m 0644 docs/*.md $(DESTDIR)$(PREFIX)/share/doc/shigusa/
	install -m 0644 docs/img/* $(DESTDIR)$(PREFIX)/share/doc/shigusa/img/
	test -e $(DESTDIR)/etc/shigusa/shigusad.conf || \
	    install -m 0644 config/shigusad.conf $(DESTDIR)/etc/shigusa/shigusad.conf
	install -m 0644 config/shapes.txt $(DESTDIR)$(PREFIX)/share/shigusa/shapes.txt
	install -m 0644 config/windows/*.win $(DESTDIR)$(PREFIX)/share/shigusa/windows
	install -d $(DESTDIR)$(PREFIX)/share/shigusa/rigs
	install -m 0644 config/rigs/*.rig $(DESTDIR)$(PREFIX)/share/shigusa/rigs
	install -d $(DESTDIR)$(PREFIX)/share/shigusa/import
	install -m 0644 config/import/*.glove $(DESTDIR)$(PREFIX)/share/shigusa/import
	install -m 0644 $(MODEL) $(DESTDIR)$(PREFIX)/share/shigusa/default.shg
	sed $(UNIT_SED) $(BUILD)/man/shigusa.1 > $(DESTDIR)$(PREFIX)/share/man/man1/shigusa.1
	sed $(UNIT_SED) $(BUILD)/man/shigusad.conf.5 > $(DESTDIR)$(PREFIX)/share/man/man5/shigusad.conf.5
	sed $(UNIT_SED) $(BUILD)/man/shigusad.8 > $(DESTDIR)$(PREFIX)/share/man/man8/shigusad.8
	chmod 0644 $(DESTDIR)$(PREFIX)/share/man/man1/shigusa.1 \
	    $(DESTDIR)$(PREFIX)/share/man/man5/shigusad.conf.5 $(DESTDIR)$(PREFIX)/share/man/man8/shigusad.8

help:
	@sed -n '2,/make install /p' Makefile

-include $(CORE_OBJ:.o=.d) $(PROTO_OBJ:.o=.d) $(CONF_OBJ:.o=.d) $(CLI_OBJ:.o=.d) $(DAEMON_OBJ:.o=.d) $(TEST_BIN:=.d) $(BENCH_BIN:=.d)
