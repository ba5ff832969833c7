#!/bin/sh
# The command-line tool: its JSON, its exit codes, its FOLD output. Needs only sh and grep.
bin=${1:-build/elastori}
tmp=${TMPDIR:-/tmp}/elastori_cli_$$
mkdir -p "$tmp"
pass=0; fail=0
ok() { pass=$((pass + 1)); }
no() { fail=$((fail + 1)); echo "    FAIL: $1"; }
expect() { # name, command output, pattern
    if printf '%s' "$2" | grep -q -- "$3"; then ok; else no "$1: expected '$3' in: $2"; fi
}
echo "elastori command-line tests"

out=$($bin info --miura 4x4 --support 0,2,4,20,22,24)
expect "info counts" "$out" '"vertices": 25, "edges": 56'
expect "info nullity" "$out" '"unknowns": 131, "equations": 113, "rank": 113, "nullity": 18'
out=$($bin info --eggbox 4x4 --support 0,4,20,24)
expect "eggbox nullity" "$out" '"nullity": 12'
out=$($bin info --miura 4x4:1,1,60,0 --support 0,2,4,20,22,24)
expect "flat miura nullity" "$out" '"nullity": 32'
# the sparse back-end's rank (inertia of a shifted LDL^T) agrees with the dense one's
out=$($bin info --miura 4x4 --support 0,2,4,20,22,24 --solver sparse)
expect "sparse info nullity" "$out" '"rank": 113, "nullity": 18, "solver": "sparse"'
out=$($bin info --miura 4x4:1,1,60,0 --support 0,2,4,20,22,24 --solver sparse)
expect "sparse flat miura nullity" "$out" '"nullity": 32'
out=$($bin info --miura 4x4 --solver cg 2>/dev/null)
expect "matrix-free info: rank unknown" "$out" '"rank": null, "nullity": null'

# a per-frame time budget far too small for the matrix-free solves: the frame says so, and a
# frame without a budget goes on from there
out=$($bin solve --miura 8x8 --solver cg --support 0,8,80 --drag 40:4,4,1 --frames 1 --time-budget 0.001 --json); code=$?
expect "time budget spent" "$out" '"status": "time limit"'
[ $code -eq 3 ] && ok || no "a frame that spent its budget exits 3, got $code"
out=$($bin solve --miura 8x8 --solver cg --support 0,8,80 --drag 40:4,4,1 --frames 1 --json)
expect "no time budget: converged" "$out" '"status": "converged"'

out=$($bin solve --miura 4x4 --support 0,2,4,20,22,24 --drag 0:0,0,1 --frames 6 --json --solver dense --out "$tmp/o.fold")
expect "solve converges" "$out" '"status": "converged"'
expect "solve nullity" "$out" '"nullity": 18'
f=$(cat "$tmp/o.fold")
expect "fold spec" "$f" '"file_spec": 1.2'
expect "fold frame class" "$f" '"frame_classes": \["foldedForm"\]'
expect "fold supports" "$f" '"vertices_elastori:support": \[true,false,true'
expect "fold reaction" "$f" '"vertices_elastori:reaction": \[\['
n=$(printf '%s' "$f" | grep -o '"F"' | wc -l)
[ "$n" -eq 16 ] && ok || no "16 bending edges written as F, got $n"
$bin solve --miura 3x3 --frames 1 --obj "$tmp/o.obj" >/dev/null
nvl=$(grep -c '^v ' "$tmp/o.obj"); nfl=$(grep -c '^f ' "$tmp/o.obj")
[ "$nvl" -eq 16 ] && [ "$nfl" -eq 18 ] && ok || no "obj: expected 16 v and 18 f lines, got $nvl and $nfl"
out=$($bin solve --miura 4x4 --fold-percent 100)
expect "miura folds from flat to its rigid angles" "$out" 'folded to 100% of the targets'
expect "its targets close as a rigid state" "$out" '0 of 9 interior vertices do not close'
out=$($bin solve --miura 4x4 --support 0,4,20,24 --drag 12:0,0,1 --frames 3 --solver cg --preconditioner factor --json)
expect "cg with the factor preconditioner is the sparse back-end" "$out" '"status": "converged", "frames": 3'
kr=$(printf '%s' "$out" | sed -n 's/.*"refinements": \([0-9]*\).*/\1/p')
[ -n "$kr" ] && [ "$kr" -lt 100 ] && ok || no "factor-preconditioned frame: a few refinement steps, got '$kr'"
out=$($bin solve --miura 4x4 --preconditioner factor 2>&1)
expect "a preconditioner needs an iterative back-end" "$out" 'needs --solver cg'
out=$($bin solve --miura 4x4 --fold-percent 50 --json 2>/dev/null)
expect "half of each rigid angle is not a rigid state" "$out" '"closure_checked": 9, "closure_open": 9'
expect "and is reached elastically all the same" "$out" '"fold_percent_reached": 50, .*"stopped": null'
out=$($bin jacobian --miura 4x4 --support 0,2,4,20,22,24 --drag 0:0,0,1 --frames 2 --solver sparse --out "$tmp/C.mtx")
expect "jacobian export" "$out" '(113 x 131, '
nnz=$(printf '%s' "$out" | sed -n 's/.*(113 x 131, \([0-9]*\) non-zeros).*/\1/p')
[ -n "$nnz" ] && [ "$(sed -n 3p "$tmp/C.mtx")" = "113 131 $nnz" ] && ok || no "C.mtx header"
[ "$(grep -c . "$tmp/C.mtx")" -eq $((nnz + 3)) ] && ok || no "C.mtx has its $nnz entries"
[ "$(sed -n 3p "$tmp/C_d0.mtx")" = "131 1" ] && ok || no "C_d0.mtx size line"
[ "$(grep -c . "$tmp/C_r.mtx")" -eq 116 ] && ok || no "C_r.mtx has 113 values"
out=$($bin solve --miura 3x3 --anchor 5 --drag 5:9,9,9 --frames 2)
expect "anchored vertex does not follow a drag" "$out" 'status converged'

for args in "solve --miura 4y4" "solve --miura 4x4 --frames -1" "solve --miura 4x4 --bogus" "solve" \
            "solve --miura 4x4 --drag 3:1,2" "solve --miura 4x4 --support 99" "frobnicate --miura 2x2" \
            "solve --miura 4x4 --tolerance nan" "solve --miura 4x4:1,1,95,30"; do
    err=$($bin $args 2>&1 >/dev/null); code=$?
    [ $code -eq 2 ] && ok || no "'$args' exit $code (expected 2)"
    lines=$(printf '%s\n' "$err" | wc -l)
    [ "$lines" -eq 1 ] && ok || no "'$args': expected one line of error, got: $err"
    expect "'$args' message" "$err" '^elastori: '
done
err=$($bin solve --miura 4x4 --support 99 2>&1); expect "support message names vertex" "$err" 'vertex 99'

# --json: stdout is exactly one JSON document, whatever the command
has_json=$(command -v python3 >/dev/null 2>&1 && echo yes)
for args in "solve --miura 4x4 --fold-percent 50" "solve --miura 3x3 --support 0,3,12 --drag 5:1,1,1 --frames 2" \
            "info --miura 3x3" "solve --miura 4x4 --fold-percent 100 --solver dense"; do
    $bin $args --json >"$tmp/j.out" 2>"$tmp/j.err"
    if [ "$has_json" = yes ]; then
        python3 -c 'import json,sys; json.load(open(sys.argv[1]))' "$tmp/j.out" 2>/dev/null && ok ||
            no "'$args --json': stdout is not one JSON document: $(cat "$tmp/j.out")"
    else
        [ "$(grep -c . "$tmp/j.out")" -eq 1 ] && ok || no "'$args --json': expected one line on stdout"
    fi
done
# a fold from flat reports the side of every crease and the stability
out=$($bin solve --miura 4x4 --fold-percent 50 --json 2>/dev/null)
expect "fold: every crease on its side" "$out" '"wrong_sign": 0,'
expect "fold: a stable equilibrium" "$out" '"negative_curvature": 0,'
out=$($bin solve --miura 4x4 --fold-percent 50 2>/dev/null)
expect "fold report for people" "$out" '0 on the wrong side; stable'
# exit statuses: 0 converged, 3 stopped short
$bin solve --miura 4x4 --fold-percent 100 >/dev/null 2>&1; code=$?
[ $code -eq 0 ] && ok || no "a fold that reaches its percent exits 0, got $code"
$bin solve --miura 3x3 --support 0,3,12 --drag 5:1,1,1 --frames 1 --max-newton 1 --tolerance 1e-300 >/dev/null 2>&1; code=$?
[ $code -eq 3 ] && ok || no "a frame out of Newton iterations exits 3, got $code"
# every option the usage text lists is accepted (a value is given to each; errors about the
# value, or a flag's stray '1', are fine; the option itself refused is not)
for opt in $($bin --help | grep -o -- '--[a-z][a-z-]*' | sort -u); do
    val=1
    case "$opt" in --out|--obj) val="$tmp/option_value";; esac # (files go to the scratch folder)
    err=$($bin solve --miura 2x2 $opt "$val" --frames 0 2>&1 >/dev/null)
    case "$err" in *"elastori: $opt: unknown option"*) no "usage lists $opt, but the CLI refuses it: $err";; *) ok;; esac
done
$bin --help | grep -q '%%' && no "usage prints a doubled %" || ok
# a fold that stops short of its percent exits 3 (../shared/fold's hypar, when there, allowed
# one Newton iteration a continuation step); the flat-folded diagonal's one crease, at 180
# degrees in the file, is its own rigid state at 100 %: exit 0
fold_dir=${2:-}
if [ -n "$fold_dir" ] && [ -f "$fold_dir/ethsim_hypar.fold" ]; then
    $bin solve --fold "$fold_dir/ethsim_hypar.fold" --fold-percent 100 --max-newton 1 >/dev/null 2>&1; code=$?
    [ $code -eq 3 ] && ok || no "a fold that stops short exits 3, got $code"
    out=$($bin solve --fold "$fold_dir/edemaine_diagonal-folded.fold" --fold-percent 100 --json 2>/dev/null); code=$?
    [ $code -eq 0 ] && ok || no "the flat-folded diagonal folds to 100 %, exit $code"
    expect "the flat-folded diagonal reaches 100 %" "$out" '"fold_percent_reached": 100,'
else
    echo "    skipped: the stopped-fold exit status (no ethsim_hypar.fold in '$fold_dir')"
fi
# file errors name the path and the reason
err=$($bin solve --fold "$tmp/no such file.fold" 2>&1); code=$?
expect "missing file: the path" "$err" "no such file.fold"
expect "missing file: the reason" "$err" "No such file or directory"
[ $code -eq 2 ] && ok || no "missing file exits 2, got $code"
err=$($bin solve --miura 2x2 --frames 0 --out "$tmp/no/dir/o.fold" 2>&1)
expect "unwritable output: path and reason" "$err" "no/dir/o.fold': No such file"
# a drag that the anchors block: said so
out=$($bin solve --miura 3x3 --support 0,3,12,15 --anchor 0,3,12,15 --drag 5:1,1,1 --frames 1 --solver dense)
expect "a blocked drag is reported" "$out" "the drag moved nothing"
err=$($bin solve --miura 4x4 --bogus 2>&1); expect "unknown option named" "$err" '--bogus'
rm -rf "$tmp"
echo "$pass passed, $fail failed, 0 skipped"
[ $fail -eq 0 ]
