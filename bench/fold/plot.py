#!/usr/bin/env python3
"""Folds FOLD files from flat to 5, 10, ..., 100 % with the CLI (one run from flat per percent)
and draws, per file, the time each run took against the percent asked (how far a fold gets in
how long) and the bending energy against the percent reached, as one SVG.
usage: bench/fold/plot.py BUILD/elastori FOLD_DIR OUT.svg NAME [NAME ...] [--timeout S]"""
import json, math, os, subprocess, sys

COLORS = ["#1f5fa8", "#c0392b", "#2e8b57", "#8e44ad"]


def runs(cli, path, timeout):
    out = []
    for p in range(5, 101, 5):
        try:
            r = subprocess.run([cli, "solve", "--fold", path, "--fold-percent", str(p), "--json"], capture_output=True, text=True,
                               timeout=timeout)
            d = json.loads(r.stdout)
            out.append((p, d["fold_percent_reached"], d["seconds"], d["energy"]))
        except (subprocess.TimeoutExpired, ValueError, KeyError):
            out.append((p, None, None, None))
    return out


def panel(x0, y0, w, h, series, xlabel, ylabel, title, log_y=False):
    """series: [(name, color, [(x, y)])]; x linear from 0, y linear from 0 or (log_y) by decades."""
    pts = [pt for _, _, s in series for pt in s]
    xmax = max([p[0] for p in pts] + [1e-9]) * 1.05
    sx = lambda v: x0 + v / xmax * w
    if log_y:
        pos = [p[1] for p in pts if p[1] > 0] or [1.0]
        lo, hi = math.floor(math.log10(min(pos))), math.ceil(math.log10(max(pos)))
        hi = hi if hi > lo else lo + 1
        sy = lambda v: y0 + h - (math.log10(max(v, 10.0 ** lo)) - lo) / (hi - lo) * h
    else:
        ymax = max([p[1] for p in pts] + [1e-9]) * 1.05
        sy = lambda v: y0 + h - v / ymax * h
    g = ['<rect x="%g" y="%g" width="%g" height="%g" fill="none" stroke="#444"/>' % (x0, y0, w, h),
         '<text x="%g" y="%g" font-size="13" text-anchor="middle">%s</text>' % (x0 + w / 2, y0 - 8, title),
         '<text x="%g" y="%g" font-size="11" text-anchor="middle">%s</text>' % (x0 + w / 2, y0 + h + 30, xlabel),
         '<text x="%g" y="%g" font-size="11" text-anchor="middle" transform="rotate(-90 %g %g)">%s</text>' %
         (x0 - 42, y0 + h / 2, x0 - 42, y0 + h / 2, ylabel)]
    for k in range(5):
        xv = xmax / 1.05 * k / 4
        g.append('<text x="%g" y="%g" font-size="10" text-anchor="middle">%.3g</text>' % (sx(xv), y0 + h + 14, xv))
    for yv in ([10.0 ** d for d in range(lo, hi + 1)] if log_y else [ymax / 1.05 * k / 4 for k in range(5)]):
        g.append('<text x="%g" y="%g" font-size="10" text-anchor="end">%.3g</text>' % (x0 - 4, sy(yv) + 3, yv))
    for name, color, s in series:
        if not s: continue
        points = " ".join("%.1f,%.1f" % (sx(a), sy(b)) for a, b in s)
        g.append('<polyline fill="none" stroke="%s" stroke-width="1.5" points="%s"/>' % (color, points))
        for a, b in s: g.append('<circle cx="%.1f" cy="%.1f" r="2.5" fill="%s"/>' % (sx(a), sy(b), color))
    return g


def main():
    args = sys.argv[1:]
    timeout = 60.0
    if "--timeout" in args:
        i = args.index("--timeout"); timeout = float(args[i + 1]); del args[i:i + 2]
    if len(args) < 4:
        print(__doc__); return 2
    cli, fold_dir, out, names = args[0], args[1], args[2], args[3:]
    if not os.path.isdir(fold_dir):
        print("fold plot: %s is absent, skipped" % fold_dir); return 0
    data = {n: runs(cli, os.path.join(fold_dir, n + ".fold"), timeout) for n in names}
    time_series, energy_series, legend = [], [], []
    for k, n in enumerate(names):
        c = COLORS[k % len(COLORS)]
        done = [r for r in data[n] if r[1] is not None and r[1] >= r[0] - 1e-9]
        time_series.append((n, c, [(r[2], r[0]) for r in done]))
        energy_series.append((n, c, [(r[1], r[3]) for r in done]))
        short = [r[0] for r in data[n] if r[1] is None or r[1] < r[0] - 1e-9]
        missed = "" if not short else "; not %s" % ", ".join("%g" % p for p in short)
        legend.append((n, c, "%d of 20 percents reached%s" % (len(done), missed)))
        for r in data[n]:
            print("%s %g%%: reached %s, %s s, energy %s" % (n, r[0], r[1], r[2], r[3]))
    W, H = 760, 330
    g = ['<svg xmlns="http://www.w3.org/2000/svg" width="%d" height="%d" font-family="sans-serif">' % (W, H),
         '<rect width="100%" height="100%" fill="white"/>']
    g += panel(70, 40, 280, 200, time_series, "seconds (one CLI run from flat)", "percent folded", "time to fold from flat")
    g += panel(450, 40, 280, 200, energy_series, "percent folded", "bending energy (log scale)", "energy along the fold", log_y=True)
    for k, (n, c, text) in enumerate(legend):
        g.append('<rect x="70" y="%d" width="12" height="12" fill="%s"/>' % (285 + 18 * k, c))
        g.append('<text x="88" y="%d" font-size="12">%s: %s</text>' % (295 + 18 * k, n, text))
    g.append("</svg>")
    with open(out, "w") as f:
        f.write("\n".join(g) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
