#!/bin/sh
# Writes bench/RESULTS.md to stdout: the machine, the command, then both precisions' tables.
B=${1:-build}
echo "# elastori benchmark results"
echo
echo "Made by \`make bench\` on $(date -u '+%Y-%m-%d %H:%M UTC'), one thread, \`$(${CC:-cc} --version | head -n 1)\`, flags -O2 -march=native."
echo "Machine: $(grep -m1 'model name' /proc/cpuinfo 2>/dev/null | sed 's/.*: //'), $(nproc 2>/dev/null) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2/1048576}' /proc/meminfo 2>/dev/null)."
echo "Shared and noisy: read the medians, and ratios within one run."
echo
echo "Scripted drag: Miura-ori n x n (a = b = 1, sector 60, tilt 30), 6 supports evenly spaced on the boundary; three"
echo "warm-up frames raise supports #0 and #2 by 0.2; each timed frame moves support #0 along a circle of radius 0.05"
echo "and raises support #3 by 0.03, then projects and corrects to the default tolerance (1e-12 relative). \"to 1e-4 ms\""
echo "etc.: one more frame, one Newton iteration per call, the time until the residual reached each level."
echo "Dense: blocked Householder QR of C^T (unpivoted when cond(C) allows, else column-pivoted) plus RZ (plain C, no BLAS). Sparse: LDL^T of the quasi-definite"
echo "KKT matrix in nested-dissection order, kept across frames and refreshed when refinement slows."
"./$B/bench"
"./$B/bench_float"
if [ -x "./$B/bench_blas" ]; then OPENBLAS_NUM_THREADS=1 "./$B/bench_blas" --dense-only; else echo; echo "(dense with CBLAS: not measured, OpenBLAS absent: apt-get install libopenblas-dev)"; fi
echo
echo "![residual against time](residual_vs_time.svg)"
echo
echo "## Instructions per frame (valgrind --tool=callgrind)"
echo
if command -v valgrind >/dev/null 2>&1 && [ -x "./$B/bench_count" ]; then
    echo "The same scripted drag, double (and float where marked), built with -O2 for generic x86-64 (valgrind does not decode the AVX-512 that"
    echo "-march=native emits here); instructions counted inside the timed frames only (\`--toggle-collect=timed_step\`),"
    echo "3 frames after the warm-up, per frame. These repeat exactly from run to run, unlike the times."
    echo
    echo "| scene | back-end | instructions per frame |"
    echo "|---|---|---|"
    for cfg in "4 dense" "8 dense" "4 sparse" "8 sparse" "16 sparse" "32 sparse" "64 sparse" "4 cg" "8 cg" \
               "4 sparse float" "16 sparse float" "32 sparse float"; do
        set -- $cfg
        bin=bench_count; label=$2
        if [ "$3" = float ]; then bin=bench_count_float; label="$2, float"; fi
        out="./$B/callgrind.$1.$2${3:+.$3}"
        if valgrind --tool=callgrind --callgrind-out-file="$out" --toggle-collect=timed_step "./$B/$bin" --frames "$1" "$2" 3 >/dev/null 2>&1; then
            ir=$(sed -n 's/^summary: //p' "$out")
            echo "| miura ${1}x${1} | $label | $(awk -v ir="$ir" 'BEGIN { printf "%.4g", ir / 3 }') |"
        else echo "| miura ${1}x${1} | $label | (the run failed) |"; fi
    done
else echo "(not measured: valgrind absent, apt-get install valgrind)"; fi
