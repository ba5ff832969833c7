#!/bin/sh
# Runs each test program given as an argument, shows its output, and ends with one line that
# sums the "N passed, M failed, K skipped" lines they print. A program that exits non-zero
# without such a line counts as one failed test.
total_pass=0; total_fail=0; total_skip=0
for t in "$@"; do
    out=$(eval "$t" 2>&1); code=$?
    printf '%s\n' "$out"
    line=$(printf '%s\n' "$out" | grep -E '^[0-9]+ passed, [0-9]+ failed' | tail -n 1)
    if [ -n "$line" ]; then
        p=$(echo "$line" | sed -E 's/^([0-9]+) passed.*/\1/')
        f=$(echo "$line" | sed -E 's/^[0-9]+ passed, ([0-9]+) failed.*/\1/')
        s=$(echo "$line" | sed -nE 's/.* ([0-9]+) skipped.*/\1/p'); [ -n "$s" ] || s=0
        if [ $code -ne 0 ] && [ "$f" -eq 0 ]; then f=1; echo "  ($t exited $code)"; fi
    elif [ $code -eq 0 ]; then p=1; f=0; s=0
    else p=0; f=1; s=0; echo "  FAIL: $t exited $code"
    fi
    total_pass=$((total_pass + p)); total_fail=$((total_fail + f)); total_skip=$((total_skip + s))
done
echo "==== $total_pass passed, $total_fail failed, $total_skip skipped"
[ $total_fail -eq 0 ]
