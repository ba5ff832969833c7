# elastori: `make demo` runs the paper's Fig. 5 scene, `make test` runs every test.
# Needs a C compiler and make; a C++ compiler and OpenBLAS are used when present.
CC ?= cc
CXX ?= c++
CFLAGS ?= -O2 -g
WARN = -std=c99 -Wall -Wextra -pedantic -Werror
CXXWARN = -std=c++11 -Wall -Wextra -pedantic -Werror
LDLIBS = -lm
B = build
HDR = elastori.h
FOLD_DIR ?= $(abspath ../shared/fold)

HAVE_CXX := $(shell command -v $(CXX) >/dev/null 2>&1 && echo yes)
HAVE_BLAS := $(shell $(CC) tests/probe_blas.c -o /dev/null -lopenblas 2>/dev/null && echo yes)

.PHONY: bench-kkt all demo examples pictures test check-style check-builds check-embedded bench bench-quick bench-peers bench-precond bench-fold fuzz web test-web test-interop clean

all: $(B)/elastori examples

$(B):
	mkdir -p $(B)

$(B)/elastori: cli/elastori.c examples/thread_pool.h $(HDR) | $(B)
	$(CC) $(WARN) -D_POSIX_C_SOURCE=200809L $(CFLAGS) $< -o $@ $(LDLIBS) -lpthread

FIGURES = fig1_twist fig5_miura fig6_eggbox fig7_kinematic fig8_fan fig9_ribbon
EXAMPLES = $(B)/demo_fig5 $(B)/host_loop $(addprefix $(B)/,$(FIGURES))
examples: $(EXAMPLES)
$(B)/%: examples/%.c examples/common.h examples/render.h $(HDR) | $(B)
	$(CC) $(WARN) $(CFLAGS) $< -o $@ $(LDLIBS)

# the pictures under docs/ (SVG, with each state as FOLD and OBJ)
pictures: $(addprefix $(B)/,$(FIGURES))
	for f in $(FIGURES); do ./$(B)/$$f || exit 1; done

demo: $(B)/demo_fig5
	./$(B)/demo_fig5

# --- tests ---------------------------------------------------------------------------------
WRAP = -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc
$(B)/test_core: tests/test_core.c tests/test_util.h tests/harness.h $(HDR) | $(B)
	$(CC) $(WARN) $(CFLAGS) $< -o $@ $(LDLIBS)
$(B)/test_core_float: tests/test_core.c tests/test_util.h tests/harness.h $(HDR) | $(B)
	$(CC) $(WARN) $(CFLAGS) -DELASTORI_FLOAT $< -o $@ $(LDLIBS)
$(B)/test_api: tests/test_api.c tests/test_util.h tests/harness.h $(HDR) | $(B)
	$(CC) $(WARN) $(CFLAGS) $< -o $@ $(LDLIBS) -lpthread $(WRAP)
$(B)/test_api_float: tests/test_api.c tests/test_util.h tests/harness.h $(HDR) | $(B)
	$(CC) $(WARN) $(CFLAGS) -DELASTORI_FLOAT $< -o $@ $(LDLIBS) -lpthread $(WRAP)
$(B)/test_sparse: tests/test_sparse.c tests/test_util.h tests/harness.h examples/thread_pool.h $(HDR) | $(B)
	$(CC) $(WARN) $(CFLAGS) $< -o $@ $(LDLIBS) -lpthread
$(B)/test_sparse_float: tests/test_sparse.c tests/test_util.h tests/harness.h examples/thread_pool.h $(HDR) | $(B)
	$(CC) $(WARN) $(CFLAGS) -DELASTORI_FLOAT $< -o $@ $(LDLIBS) -lpthread
$(B)/test_fold: tests/test_fold.c tests/test_util.h tests/harness.h $(HDR) | $(B)
	$(CC) $(WARN) -D_DEFAULT_SOURCE $(CFLAGS) -DFOLD_DIR='"$(FOLD_DIR)"' $< -o $@ $(LDLIBS)
$(B)/test_extremes: tests/test_extremes.c tests/test_util.h tests/harness.h $(HDR) | $(B)
	$(CC) $(WARN) $(CFLAGS) $< -o $@ $(LDLIBS)
$(B)/test_extremes_float: tests/test_extremes.c tests/test_util.h tests/harness.h $(HDR) | $(B)
	$(CC) $(WARN) $(CFLAGS) -DELASTORI_FLOAT $< -o $@ $(LDLIBS)
$(B)/test_static: tests/static_tu.c tests/static_main.c $(HDR) | $(B)
	$(CC) $(WARN) $(CFLAGS) -DSTATIC_TU_NAME=static_a -c tests/static_tu.c -o $(B)/static_a.o
	$(CC) $(WARN) $(CFLAGS) -DSTATIC_TU_NAME=static_b -c tests/static_tu.c -o $(B)/static_b.o
	$(CC) $(WARN) $(CFLAGS) tests/static_main.c $(B)/static_a.o $(B)/static_b.o -o $@ $(LDLIBS)
# float and double builds in one C++ program, with link-time one-definition checks
$(B)/test_cpp_mixed: tests/cpp_mixed_float.cpp tests/cpp_mixed_double.cpp tests/cpp_mixed_scene.h $(HDR) | $(B)
	$(CXX) $(CXXWARN) $(CFLAGS) -flto -Wodr tests/cpp_mixed_float.cpp tests/cpp_mixed_double.cpp -o $@ $(LDLIBS)
$(B)/test_cpp: tests/cpp_impl.cpp tests/cpp_use.cpp $(HDR) | $(B)
	$(CXX) $(CXXWARN) $(CFLAGS) tests/cpp_impl.cpp tests/cpp_use.cpp -o $@ $(LDLIBS)
$(B)/test_blas: tests/blas_tu.c tests/test_blas.c $(HDR) | $(B)
	$(CC) $(WARN) $(CFLAGS) -DBLAS_TU_NAME=run_plain -c tests/blas_tu.c -o $(B)/blas_plain.o
	$(CC) $(WARN) $(CFLAGS) -DELASTORI_USE_BLAS -DBLAS_TU_NAME=run_blas -c tests/blas_tu.c -o $(B)/blas_blas.o
	$(CC) $(WARN) $(CFLAGS) tests/test_blas.c $(B)/blas_plain.o $(B)/blas_blas.o -o $@ -lopenblas $(LDLIBS)

TESTS = $(B)/test_core $(B)/test_core_float $(B)/test_api $(B)/test_api_float $(B)/test_sparse $(B)/test_sparse_float $(B)/test_fold $(B)/test_extremes $(B)/test_extremes_float $(B)/test_static
RUNS = ./$(B)/test_core ./$(B)/test_core_float ./$(B)/test_api ./$(B)/test_api_float ./$(B)/test_sparse ./$(B)/test_sparse_float ./$(B)/test_fold ./$(B)/test_extremes ./$(B)/test_extremes_float ./$(B)/test_static \
       "sh tests/test_cli.sh $(B)/elastori $(FOLD_DIR)" ./$(B)/demo_fig5 ./$(B)/host_loop \
       $(foreach f,$(FIGURES),"./$(B)/$(f) --fast $(B)")
ifeq ($(HAVE_CXX),yes)
TESTS += $(B)/test_cpp $(B)/test_cpp_mixed
RUNS += ./$(B)/test_cpp ./$(B)/test_cpp_mixed
else
RUNS += "echo 'C++ build: no C++ compiler ($(CXX)), skipped'; echo '0 passed, 0 failed, 1 skipped'"
endif
ifeq ($(HAVE_BLAS),yes)
TESTS += $(B)/test_blas
RUNS += "OPENBLAS_NUM_THREADS=1 ./$(B)/test_blas"
else
RUNS += "echo 'BLAS agreement: no cblas.h / -lopenblas (apt-get install libopenblas-dev), skipped'; echo '0 passed, 0 failed, 1 skipped'"
endif

test: $(TESTS) all
	sh tests/run.sh $(RUNS)

# --- the same suite under other compilers and sanitizers ------------------------------------
SAN = -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
STRICT = -std=c99 -Wall -Wextra -pedantic -Wconversion -Wshadow -Werror -O2 -c -x c -DELASTORI_IMPLEMENTATION
# the written layout rule (docs/DESIGN.md, "Conventions"); .clang-format formats new code to it
STYLE_FILES = elastori.h $(wildcard cli/*.c tests/*.c tests/*.h tests/*.cpp tests/*.sh tests/embedded/*.c tests/fuzz/*.c \
              tests/interop/*.mjs examples/*.c examples/*.h web/*.c web/*.js web/*.html web/test/*.mjs bench/*.c bench/*.py \
              bench/peers/*.c bench/peers/*.h bench/peers/*.py bench/fold/*.py)
check-style:
	@awk 'length($$0) > 140 { print FILENAME ":" FNR ": " length($$0) " columns (at most 140)"; bad = 1 } \
	     /\t/ { print FILENAME ":" FNR ": a tab"; bad = 1 } /[ \r]$$/ { print FILENAME ":" FNR ": a blank or CR at the end"; bad = 1 } \
	     END { exit bad }' $(STYLE_FILES) && echo "check-style: $(words $(STYLE_FILES)) files within 140 columns, no tabs, no trailing blanks"

check-builds: check-style check-embedded | $(B)
	gcc $(STRICT) elastori.h -o $(B)/strict_gcc.o && gcc $(STRICT) -DELASTORI_FLOAT elastori.h -o $(B)/strict_gcc_float.o
	clang $(STRICT) elastori.h -o $(B)/strict_clang.o && clang $(STRICT) -DELASTORI_FLOAT elastori.h -o $(B)/strict_clang_float.o
	@echo "check-builds: the header is clean under -Wconversion -Wshadow (gcc, clang; double, float)"
	$(MAKE) --no-print-directory B=$(B)/gcc-san CC=gcc CFLAGS="-O1 -g $(SAN)" test
	$(MAKE) --no-print-directory B=$(B)/clang CC=clang CXX=clang++ CFLAGS="-O2 -g" test
	@# this machine's vector width: the dense QR's register tiles (AVX) instead of x86-64's baseline
	$(MAKE) --no-print-directory B=$(B)/native CFLAGS="-O2 -g -march=native" test

# the microcontroller build: float, no heap, no stdio, no FOLD; Cortex-M4F with newlib's libm
ARMCC = arm-none-eabi-gcc
ARMFLAGS = -std=c99 -Wall -Wextra -Werror -Os -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 \
           -ffunction-sections -fdata-sections -Wl,--gc-sections --specs=nosys.specs
check-embedded: | $(B)
	$(CC) $(WARN) -O2 -DELASTORI_M4_HOST tests/embedded/miura_m4.c -o $(B)/miura_m4_host $(LDLIBS)
	./$(B)/miura_m4_host
	@if command -v $(ARMCC) >/dev/null 2>&1; then \
	    $(ARMCC) $(ARMFLAGS) tests/embedded/miura_m4.c -o $(B)/miura_m4.elf -lm && arm-none-eabi-size $(B)/miura_m4.elf && \
	    if arm-none-eabi-nm $(B)/miura_m4.elf | grep -q -E ' (malloc|printf|vsnprintf)$$'; then echo "check-embedded: heap or stdio linked"; exit 1; fi; \
	    if command -v qemu-system-arm >/dev/null 2>&1; then \
	        $(ARMCC) -std=c99 -Os -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -DELASTORI_M4_QEMU -T tests/embedded/m4.ld \
	            --specs=rdimon.specs -nostartfiles tests/embedded/miura_m4.c tests/embedded/m4_qemu_main.c tests/embedded/m4_startup.c \
	            -o $(B)/miura_m4_qemu.elf -lm -lrdimon -lc && \
	        timeout 300 qemu-system-arm -M mps2-an386 -cpu cortex-m4 -nographic -semihosting-config enable=on,target=native -icount shift=0 \
	            -kernel $(B)/miura_m4_qemu.elf > $(B)/miura_m4_qemu.txt && cat $(B)/miura_m4_qemu.txt && \
	        ./$(B)/miura_m4_host | sed 's/[0-9]* bytes/N bytes/' > $(B)/m4_host.cmp && head -2 $(B)/miura_m4_qemu.txt | sed 's/[0-9]* bytes/N bytes/' > $(B)/m4_qemu.cmp && \
	        cmp -s $(B)/m4_host.cmp $(B)/m4_qemu.cmp && echo "check-embedded: Cortex-M4F under qemu gives the host's status and checksum" || \
	        { echo "check-embedded: the Cortex-M4F run differs from the host"; exit 1; }; \
	    else echo "check-embedded: qemu-system-arm absent, the Cortex-M4F binary was built but not run"; fi; \
	else echo "check-embedded: $(ARMCC) absent (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi), Cortex-M4F build skipped"; fi

# --- the browser demo: clang's wasm32-wasi target with Debian's wasi-libc -------------------
# build/web/ is the whole site (index.html, app.js, elastori.wasm): serve it with any static server.
WASMCC ?= clang
WASMFLAGS = --target=wasm32-wasi -std=c99 -Wall -Wextra -Werror -O2 -nostartfiles -Wl,--no-entry -Wl,--strip-all
web: $(B)/web/elastori.wasm $(B)/web/index.html $(B)/web/app.js
$(B)/web/elastori.wasm: web/elastori_web.c $(HDR)
	@mkdir -p $(B)/web
	@$(WASMCC) --target=wasm32-wasi -print-libgcc-file-name >/dev/null 2>&1 && test -f /usr/lib/wasm32-wasi/libc.a || \
	    { echo "web: needs clang, lld, wasi-libc and libclang-rt-14-dev-wasm32 (apt-get install clang lld wasi-libc libclang-rt-14-dev-wasm32)"; exit 1; }
	$(WASMCC) $(WASMFLAGS) web/elastori_web.c -o $@ -lm
$(B)/web/%: web/%
	@mkdir -p $(B)/web
	cp $< $@
$(B)/replay: web/replay.c web/elastori_web.c $(HDR) | $(B)
	$(CC) $(WARN) $(CFLAGS) $< -o $@ $(LDLIBS)

# drives the page in headless Chromium (Debian's chromium, playwright-core from npm)
test-web: web $(B)/replay
	cd web/test && npm ci --no-audit --no-fund --silent
	node web/test/test_web.mjs $(B)/web $(B)/replay docs/web_demo.png "$(FOLD_DIR)"

# our FOLD output read by the FOLD project's JavaScript library (npm "fold", pinned in
# tests/interop/package.json): the figures' files, and crease patterns of ../shared/fold loaded,
# folded half way and written again
INTEROP_FILES = ethsim_hat.fold ethsim_squarebase.fold ethsim_caterpillar.fold
test-interop: $(B)/elastori
	@mkdir -p $(B)/interop
	./$(B)/elastori solve --miura 4x4 --support 0,4,20 --drag 24:4,4,1 --frames 5 --out $(B)/interop/miura.fold
	./$(B)/elastori solve --eggbox 4x4 --support 0,4,20,24 --drag 12:2,2,1 --frames 5 --out $(B)/interop/eggbox.fold
	@for f in $(INTEROP_FILES); do \
	    if [ -f "$(FOLD_DIR)/$$f" ]; then ./$(B)/elastori solve --fold "$(FOLD_DIR)/$$f" --fold-percent 50 --out "$(B)/interop/$$f" || exit 1; \
	    else echo "test-interop: $(FOLD_DIR)/$$f absent, skipped"; fi; done
	cd tests/interop && npm ci --no-audit --no-fund --silent
	node tests/interop/check_fold.mjs $(B)/interop/*.fold docs/*.fold

# --- fuzzing the FOLD reader (clang's libFuzzer): FUZZ_SECONDS of it, seeds from ../shared/fold --
FUZZ_SECONDS ?= 60
$(B)/fuzz_fold: tests/fuzz/fuzz_fold.c $(HDR) | $(B)
	clang -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined $< -o $@ -lm
fuzz: $(B)/fuzz_fold
	mkdir -p $(B)/fuzz-corpus
	if [ -d "$(FOLD_DIR)" ]; then cp $(FOLD_DIR)/*.fold $(B)/fuzz-corpus/ 2>/dev/null || true; else echo "fuzz: $(FOLD_DIR) absent, starting from an empty corpus"; fi
	./$(B)/fuzz_fold -seed=1 -max_total_time=$(FUZZ_SECONDS) -max_len=65536 -timeout=10 -rss_limit_mb=2048 $(B)/fuzz-corpus
	@echo "fuzz: $(FUZZ_SECONDS) s without a crash, leak or hang"

# --- benchmark: writes bench/RESULTS.md and bench/residual_vs_time.svg ---------------------
BENCHFLAGS = -O2 -march=native -DNDEBUG
$(B)/bench: bench/bench.c examples/thread_pool.h $(HDR) | $(B)
	$(CC) $(WARN) -Wno-unused-function $(BENCHFLAGS) -DFOLD_DIR='"$(FOLD_DIR)"' $< -o $@ $(LDLIBS) -lpthread
$(B)/bench_float: bench/bench.c examples/thread_pool.h $(HDR) | $(B)
	$(CC) $(WARN) -Wno-unused-function $(BENCHFLAGS) -DELASTORI_FLOAT $< -o $@ $(LDLIBS) -lpthread
$(B)/bench_blas: bench/bench.c examples/thread_pool.h $(HDR) | $(B)
	$(CC) $(WARN) -Wno-unused-function $(BENCHFLAGS) -DELASTORI_USE_BLAS $< -o $@ -lopenblas $(LDLIBS) -lpthread
# for callgrind: valgrind does not decode the AVX-512 that -march=native emits on this machine
$(B)/bench_count: bench/bench.c examples/thread_pool.h $(HDR) | $(B)
	$(CC) -std=c99 -Wall -Wextra -pedantic -Werror -Wno-unused-function -O2 -DNDEBUG $< -o $@ $(LDLIBS) -lpthread
$(B)/bench_count_float: bench/bench.c examples/thread_pool.h $(HDR) | $(B)
	$(CC) -std=c99 -Wall -Wextra -pedantic -Werror -Wno-unused-function -O2 -DNDEBUG -DELASTORI_FLOAT $< -o $@ $(LDLIBS) -lpthread
BENCH_BINS = $(B)/bench $(B)/bench_float $(B)/bench_count $(B)/bench_count_float
ifeq ($(HAVE_BLAS),yes)
BENCH_BINS += $(B)/bench_blas
endif
bench: $(BENCH_BINS)
	sh bench/run.sh $(B) > bench/RESULTS.md.tmp && mv bench/RESULTS.md.tmp bench/RESULTS.md
	@echo "wrote bench/RESULTS.md and bench/residual_vs_time.svg"
HAVE_LAPACKE := $(shell printf '' | $(CC) -x c -E -include lapacke.h - >/dev/null 2>&1 && echo yes)
# LAPACK (dense) and SuiteSparseQR, scipy (sparse) on the same problems; see bench/README.md.
# The sparse peers run with glibc's malloc kept from returning memory (SPQR at its best).
HAVE_SPQR := $(shell test -f /usr/include/suitesparse/SuiteSparseQR.hpp && echo yes)
HAVE_SCIPY := $(shell /usr/bin/python3 -c "import scipy.sparse.linalg" 2>/dev/null && echo yes)
PEER_MALLOC = GLIBC_TUNABLES=glibc.malloc.mmap_threshold=1073741824:glibc.malloc.trim_threshold=1073741824
PEER_SECONDS ?= 40
bench-peers: | $(B)
	@{ echo "# elastori against the peers on the same projection and Newton step"; echo; \
	  echo "Made by \`make bench-peers\` on $$(date -u '+%Y-%m-%d %H:%M UTC'), one thread (OPENBLAS_NUM_THREADS=1), $$(grep -m1 'model name' /proc/cpuinfo | sed 's/.*: //'); see bench/peers/ for the scenes and metrics."; echo; } > $(B)/PEERS.md
	@if [ "$(HAVE_LAPACKE)" = yes ] && [ "$(HAVE_BLAS)" = yes ]; then \
	  $(CC) -std=c99 $(BENCHFLAGS) -Wno-unused-function -DFOLD_DIR='"$(FOLD_DIR)"' bench/peers/lapack_peer.c -o $(B)/lapack_peer -llapacke -lopenblas $(LDLIBS) && \
	  $(CC) -std=c99 $(BENCHFLAGS) -Wno-unused-function -DFOLD_DIR='"$(FOLD_DIR)"' -DELASTORI_USE_BLAS bench/peers/lapack_peer.c -o $(B)/lapack_peer_blas -llapacke -lopenblas $(LDLIBS) && \
	  { echo "## Dense: LAPACK dgelsy and dgelsd (LAPACKE over OpenBLAS) against the dense back-end"; echo; \
	    OPENBLAS_NUM_THREADS=1 ./$(B)/lapack_peer; echo; echo "With CBLAS kernels (dgelsy again, in the same process):"; echo; OPENBLAS_NUM_THREADS=1 ./$(B)/lapack_peer_blas | grep -E "elastori|dgelsy"; echo; } >> $(B)/PEERS.md; \
	else echo "bench-peers: LAPACKE or OpenBLAS missing (apt-get install liblapacke-dev libopenblas-dev): dense peers skipped" | tee -a $(B)/PEERS.md; fi
	@if [ "$(HAVE_SPQR)" = yes ]; then \
	  mkdir -p $(B)/peers && $(MAKE) --no-print-directory $(B)/sparse_peer && \
	  { echo "## Sparse: SuiteSparseQR min2norm against the sparse and matrix-free back-ends"; echo; \
	    echo "glibc malloc tunables for this part: $(PEER_MALLOC) (SPQR allocates per call)."; echo; \
	    $(PEER_MALLOC) OPENBLAS_NUM_THREADS=1 ./$(B)/sparse_peer $(B)/peers; echo; } >> $(B)/PEERS.md; \
	  if [ "$(HAVE_SCIPY)" = yes ]; then \
	    { echo "## Sparse: scipy.sparse.linalg lsqr and lsmr on the same problems"; echo; \
	      OPENBLAS_NUM_THREADS=1 /usr/bin/python3 bench/peers/scipy_peer.py $(B)/peers $(PEER_SECONDS); echo; } >> $(B)/PEERS.md; \
	  else echo "bench-peers: scipy missing (apt-get install python3-scipy): lsqr and lsmr skipped" | tee -a $(B)/PEERS.md; fi; \
	else echo "bench-peers: SuiteSparseQR missing (apt-get install libsuitesparse-dev): sparse peers skipped" | tee -a $(B)/PEERS.md; fi
	@cp $(B)/PEERS.md bench/PEERS.md && cat bench/PEERS.md

# the sparse back-end's KKT factorization against MUMPS (sequential, LDL^T, no pivoting) and CHOLMOD
# (simplicial LDL^T) on the same matrix, in elastori's, AMD's and METIS's orders: bench/KKT.md
HAVE_MUMPS := $(shell test -f /usr/include/dmumps_c.h && test -f /usr/include/mumps_seq/mpi.h && echo yes)
bench-kkt: | $(B)
	@if [ "$(HAVE_MUMPS)" = yes ] && [ "$(HAVE_SPQR)" = yes ]; then \
	  $(CC) -std=c99 $(BENCHFLAGS) -Wno-unused-function -DFOLD_DIR='"$(FOLD_DIR)"' -I/usr/include/suitesparse -I/usr/include/mumps_seq \
	      bench/peers/kkt_peer.c -o $(B)/kkt_peer -ldmumps_seq -lmumps_common_seq -lmpiseq_seq -lpord_seq -lcholmod -lsuitesparseconfig -lopenblas -lpthread $(LDLIBS) && \
	  { echo "# The KKT factorization against MUMPS and CHOLMOD"; echo; \
	    echo "Made by \`make bench-kkt\` on $$(date -u '+%Y-%m-%d %H:%M UTC'), one thread (OPENBLAS_NUM_THREADS=1), $$(grep -m1 'model name' /proc/cpuinfo | sed 's/.*: //'); the method is described in bench/peers/kkt_peer.c."; echo; \
	    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 ./$(B)/kkt_peer; } > $(B)/KKT.md && cp $(B)/KKT.md bench/KKT.md && cat bench/KKT.md; \
	else echo "bench-kkt: needs MUMPS and SuiteSparse (apt-get install libmumps-seq-dev libsuitesparse-dev)"; fi

# bench/peers/sparse_peer.c: SPQR against the sparse and matrix-free back-ends; also writes the
# problems the preconditioner study reads
$(B)/sparse_peer: bench/peers/sparse_peer.c bench/peers/peer_util.h bench/peers/spqr_shim.cpp elastori.h | $(B)
	$(CXX) -O2 -I/usr/include/suitesparse -c bench/peers/spqr_shim.cpp -o $(B)/spqr_shim.o
	$(CC) -std=c99 $(BENCHFLAGS) -Wno-unused-function -DFOLD_DIR='"$(FOLD_DIR)"' -I/usr/include/suitesparse $(if $(filter yes,$(HAVE_LAPACKE)),-DPEER_SVD) \
	    bench/peers/sparse_peer.c $(B)/spqr_shim.o -o $@ \
	    -lspqr -lcholmod -lsuitesparseconfig -lstdc++ $(if $(filter yes,$(HAVE_LAPACKE)),-llapacke -lopenblas) $(LDLIBS)

# The matrix-free issue's alternatives to the kept factor (incomplete factorizations, algebraic
# multigrid) on the peers' projection problems: bench/PRECOND.md. See bench/peers/precond_study.py.
PRECOND_SECONDS ?= 60
# the README's FOLD table: every file of FOLD_DIR with edges_foldAngle folded from flat to 25/50/75/100 %
# (one CLI run each; FOLD_TIMEOUT seconds at most per run); the full table in bench/fold/RESULTS.md; the plot
# of time and energy along the fold of the hypar and the waterbomb in docs/fold_hypar.svg
FOLD_TIMEOUT ?= 60
bench-fold: $(B)/elastori
	python3 bench/fold/table.py $(B)/elastori $(FOLD_DIR) --timeout $(FOLD_TIMEOUT) --compact --full bench/fold/RESULTS.md
	python3 bench/fold/plot.py $(B)/elastori $(FOLD_DIR) docs/fold_hypar.svg ethsim_hypar origamisim_BoxPleatPyramid --timeout $(FOLD_TIMEOUT)

bench-precond: | $(B)
	@if [ "$(HAVE_SPQR)" = yes ] && [ "$(HAVE_SCIPY)" = yes ]; then \
	  $(MAKE) --no-print-directory $(B)/sparse_peer && mkdir -p $(B)/precond && ./$(B)/sparse_peer --problems $(B)/precond > /dev/null && \
	  { echo "# Preconditioners for the projection: the kept factor's alternatives"; echo; \
	    echo "Made by \`make bench-precond\` on $$(date -u '+%Y-%m-%d %H:%M UTC'), one thread, $$(grep -m1 'model name' /proc/cpuinfo | sed 's/.*: //'); the methods are described in bench/peers/precond_study.py."; echo; \
	    OPENBLAS_NUM_THREADS=1 /usr/bin/python3 bench/peers/precond_study.py $(B)/precond $(PRECOND_SECONDS); } > $(B)/PRECOND.md && \
	  cp $(B)/PRECOND.md bench/PRECOND.md && cat bench/PRECOND.md; \
	else echo "bench-precond: needs SuiteSparse (apt-get install libsuitesparse-dev: sparse_peer writes the problems) and scipy (apt-get install python3-scipy)"; fi

bench-quick: $(B)/bench
	./$(B)/bench --quick

clean:
	rm -rf $(B)
