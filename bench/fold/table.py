#!/usr/bin/env python3
"""Folds every FOLD file that has edges_foldAngle from its flat state to 25/50/75/100 % with the
CLI (one process per run, each from flat) and prints the README's FOLD table as Markdown.
usage: bench/fold/table.py BUILD/elastori FOLD_DIR [--timeout S] [--percents 25,50,75,100] [--files a,b] [--compact]
                          [--full FILE]
--compact: one row per file (the README's form); otherwise one row per file and percent.
--full FILE: also writes the table of one row per file and percent to FILE, with a header that
             says when, where and with which commit it was made (bench/fold/RESULTS.md)."""
import json, os, platform, subprocess, sys, time

def main():
    args = sys.argv[1:]
    if len(args) < 2:
        print(__doc__); return 2
    cli, fold_dir = args[0], args[1]
    timeout, percents, only, compact, full = 120.0, [25, 50, 75, 100], None, False, None
    i = 2
    while i < len(args):
        if args[i] == "--timeout": timeout = float(args[i + 1]); i += 2
        elif args[i] == "--percents": percents = [float(p) for p in args[i + 1].split(",")]; i += 2
        elif args[i] == "--files": only = args[i + 1].split(","); i += 2
        elif args[i] == "--compact": compact = True; i += 1
        elif args[i] == "--full": full = args[i + 1]; i += 2
        else: print("unknown argument", args[i]); return 2
    if not os.path.isdir(fold_dir):
        print("FOLD table: %s is absent, skipped" % fold_dir); return 0
    files = []
    for name in sorted(os.listdir(fold_dir)):
        if not name.endswith(".fold") or (only and name[:-5] not in only): continue
        with open(os.path.join(fold_dir, name)) as f:
            d = json.load(f)
        if "edges_foldAngle" in d or "edges_foldAngles" in d: files.append(name)
    rows = {}
    full_out = open(full, "w") if full else None
    if full_out: write_header(full_out, cli, timeout)
    for name in files:
        rows[name] = []
        for p in percents:
            cmd = [cli, "solve", "--fold", os.path.join(fold_dir, name), "--fold-percent", "%g" % p, "--json"]
            t0 = time.monotonic()
            r = {"asked": p}
            try:
                out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
                r["wall"] = time.monotonic() - t0
                try:
                    r.update(json.loads(out.stdout))
                except ValueError:
                    r["error"] = out.stderr.strip()[:60]
            except subprocess.TimeoutExpired:
                r["timeout"] = timeout
            rows[name].append(r)
            if not compact: print_row(name, r, sys.stdout)
            if full_out: print_row(name, r, full_out); full_out.flush()
            sys.stdout.flush()
    if compact: print_compact(rows, percents)
    return 0

def stable_word(r):
    s = r.get("negative_curvature", None)
    return "?" if s is None or s < 0 else ("yes" if s == 0 else "no")

def write_header(f, cli, timeout):
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip() or "?"
    except OSError:
        commit = "?"
    cpu = "?"
    try:
        with open("/proc/cpuinfo") as c:
            cpu = next((l.split(":", 1)[1].strip() for l in c if l.startswith("model name")), "?")
    except OSError:
        pass
    f.write("# FOLD files folded from flat (make bench-fold)\n\n")
    f.write("%s, %s (%s, %d cores), commit %s: one CLI run per row from the flat sheet (`%s solve --fold FILE --fold-percent P --json`), "
            "sparse back-end, stability from a dense copy up to 400 vertices (unknown above, and at flat or flat-folded states), "
            "%g s at most per run. Worst angle error: over the driven creases against P %% of their targets.\n\n" %
            (time.strftime("%Y-%m-%d", time.gmtime()), platform.node() or "this machine", cpu, os.cpu_count() or 0, commit, cli, timeout))

def print_row(name, r, f):
    if id(f) not in print_row.headed:
        f.write("| file | asked % | reached % | worst angle error (deg) | wrong-sign creases | through itself | stable | time (s)"
                " | status |\n")
        f.write("|---|---|---|---|---|---|---|---|---|\n")
        print_row.headed.add(id(f))
    if "timeout" in r:
        f.write("| %s | %g | (no answer in %g s) |  |  |  |  | > %g |  |\n" % (name[:-5], r["asked"], r["timeout"], r["timeout"]))
    elif "error" in r:
        f.write("| %s | %g | error: %s |  |  |  |  | %.3g |  |\n" % (name[:-5], r["asked"], r["error"], r["wall"]))
    else:
        s = r.get("negative_curvature", -1)
        s = "unknown" if s < 0 else ("yes" if s == 0 else "no (%d)" % s)
        f.write("| %s | %g | %.4g | %.3g | %d | %d | %s | %.3g | %s |\n" % (name[:-5], r["asked"], r["fold_percent_reached"],
                r["worst_angle_error_deg"], r.get("wrong_sign", -1), r.get("through_itself", -1), s, r["wall"], r["status"]))

print_row.headed = set()

def print_compact(rows, percents):
    head = " / ".join("%g" % p for p in percents)
    print("| file | reached %% (asked %s) | worst angle error, deg | wrong side | stable | time, s |" % head)
    print("|---|---|---|---|---|---|")
    for name, rs in rows.items():
        reached = " / ".join("-" if "fold_percent_reached" not in r else "%.3g" % r["fold_percent_reached"] for r in rs)
        worst = " / ".join("-" if "worst_angle_error_deg" not in r else "%.2g" % r["worst_angle_error_deg"] for r in rs)
        wrong = max([r.get("wrong_sign", 0) for r in rs] + [0])
        stable = " / ".join(stable_word(r) for r in rs)
        times = " / ".join((">%g" % r["timeout"]) if "timeout" in r else "%.2g" % r.get("wall", 0) for r in rs)
        print("| %s | %s | %s | %d | %s | %s |" % (name[:-5], reached, worst, wrong, stable, times))

if __name__ == "__main__":
    sys.exit(main())
