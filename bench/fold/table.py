#!/usr/bin/env python3
"""Folds every FOLD file that has edges_foldAngle from its flat state to 25/50/75/100 % with the
CLI (one process per run, each from flat) and prints the README's FOLD table as Markdown.
usage: bench/fold/table.py BUILD/elastori FOLD_DIR [--timeout S] [--percents 25,50,75,100] [--files a,b]"""
import json, os, subprocess, sys, time

def main():
    args = sys.argv[1:]
    if len(args) < 2:
        print(__doc__); return 2
    cli, fold_dir = args[0], args[1]
    timeout, percents, only = 120.0, [25, 50, 75, 100], None
    i = 2
    while i < len(args):
        if args[i] == "--timeout": timeout = float(args[i + 1]); i += 2
        elif args[i] == "--percents": percents = [float(p) for p in args[i + 1].split(",")]; i += 2
        elif args[i] == "--files": only = args[i + 1].split(","); i += 2
        else: print("unknown argument", args[i]); return 2
    if not os.path.isdir(fold_dir):
        print("FOLD table: %s is absent, skipped" % fold_dir); return 0
    files = []
    for name in sorted(os.listdir(fold_dir)):
        if not name.endswith(".fold") or (only and name[:-5] not in only): continue
        with open(os.path.join(fold_dir, name)) as f:
            d = json.load(f)
        if "edges_foldAngle" in d or "edges_foldAngles" in d: files.append(name)
    print("| file | asked % | reached % | worst angle error (deg) | wrong-sign creases | through itself | stable | time (s) | status |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in files:
        for p in percents:
            cmd = [cli, "solve", "--fold", os.path.join(fold_dir, name), "--fold-percent", "%g" % p, "--json"]
            t0 = time.monotonic()
            try:
                out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
                wall = time.monotonic() - t0
                try:
                    j = json.loads(out.stdout)
                except ValueError:
                    print("| %s | %g | error: %s |  |  |  |  | %.3g | exit %d |" % (name[:-5], p, out.stderr.strip()[:60], wall, out.returncode)); continue
                stable = j.get("negative_curvature", None)
                stable = "unknown" if stable is None or stable < 0 else ("yes" if stable == 0 else "no (%d)" % stable)
                print("| %s | %g | %.4g | %.3g | %d | %d | %s | %.3g | %s |" % (name[:-5], p, j["fold_percent_reached"], j["worst_angle_error_deg"],
                      j.get("wrong_sign", -1), j.get("through_itself", -1), stable, wall, j["status"]))
            except subprocess.TimeoutExpired:
                print("| %s | %g | (no answer in %g s) |  |  |  |  | > %g |  |" % (name[:-5], p, timeout, timeout))
            sys.stdout.flush()
    return 0

if __name__ == "__main__":
    sys.exit(main())
