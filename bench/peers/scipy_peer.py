#!/usr/bin/python3
"""make bench-peers (scipy part): scipy.sparse.linalg.lsqr and lsmr on the problems that
bench/peers/sparse_peer.c wrote (Matrix Market files in DIR), with the stopping rule of
../shared/anchors/peer-solves.md: atol = 0, btol = 1e-10, conlim = 1e12, x0 = 0, and a time limit
per run (an iteration cap from a short probe). Prints a Markdown table, then the ratios
elastori / peer measured in this run (elastori's times are in DIR/elastori_times.tsv, written by
sparse_peer in the same `make bench-peers`).
usage: scipy_peer.py DIR [SECONDS_PER_RUN]"""
import os
import statistics
import sys
import time

import numpy as np
import scipy
import scipy.io
import scipy.sparse.linalg as sla

DIR = sys.argv[1]
LIMIT = float(sys.argv[2]) if len(sys.argv) > 2 else 40.0


def load(name):
    return scipy.io.mmread(os.path.join(DIR, name))


def run(solver, C, b, cap):
    t0 = time.perf_counter()
    cap_arg = {"iter_lim": cap} if solver is sla.lsqr else {"maxiter": cap}
    out = solver(C, b, atol=0.0, btol=1e-10, conlim=1e12, **cap_arg)
    return time.perf_counter() - t0, out[0], out[1], out[2]


def main():
    # the scenes, in order, from the header lines sparse_peer wrote: "#scene<TAB>name<TAB>label<TAB>vertices"
    ours, scenes = {}, []
    with open(os.path.join(DIR, "elastori_times.tsv")) as f:
        for line in f:
            parts = line.rstrip("\n").split("\t")
            if parts[0] == "#scene":
                scenes.append((parts[1], parts[2]))
            else:
                name, problem, solver, ms, acc = parts
                ours[(name, problem, solver)] = (float(ms), float(acc))
    print(f"scipy {scipy.__version__}, numpy {np.__version__}; time limit {LIMIT:g} s per run\n")
    print("| scene | unknowns | problem | solver | median ms | iterations (istop) | accuracy | difference to SPQR |")
    print("|---|---|---|---|---|---|---|---|")
    peers = {}
    for name, label in scenes:
        for problem in ("projection", "newton"):
            C = load(f"{name}_{problem}_C.mtx").tocsr()
            b = load(f"{name}_{problem}_b.mtx").ravel()
            ref = load(f"{name}_{problem}_ref.mtx").ravel()
            d0 = load(f"{name}_projection_d0.mtx").ravel() if problem == "projection" else None
            for sname, solver in (("lsqr", sla.lsqr), ("lsmr", sla.lsmr)):
                # probe: the cost per iteration, so that the cap fits the time limit
                t, _, _, _ = run(solver, C, b, 50)
                cap = max(100, int(LIMIT / max(t / 50, 1e-7)))
                t, x, istop, iters = run(solver, C, b, cap)
                times = [t]
                if t < 2.0:  # short runs: the median of three
                    times += [run(solver, C, b, cap)[0] for _ in range(2)]
                ms = 1e3 * statistics.median(times)
                acc = np.linalg.norm(C @ x - b) / np.linalg.norm(b)
                if d0 is not None:
                    diff = np.linalg.norm(x - ref) / np.linalg.norm(d0 + ref)
                else:
                    diff = np.linalg.norm(x - ref) / np.linalg.norm(ref)
                capped = " cap hit" if iters >= cap else ""
                plabel = "projection" if problem == "projection" else "Newton step"
                print(f"| {label} | {C.shape[1]} | {plabel} | scipy {sname} | {ms:.4g} | {iters} ({istop}{capped}) | {acc:.1e} "
                      f"| {diff:.1e} |",
                      flush=True)
                peers[(name, problem, sname)] = (ms, acc, iters >= cap)
    print("\nRatios elastori / peer, same run (below 1: elastori is faster). Accuracy reached: elastori sparse and SPQR"
          " about 1e-15, the Krylov solvers (elastori matrix-free, lsqr, lsmr) about 1e-10.\n")
    print("| scene | problem | elastori sparse (kept factor) / SPQR | elastori sparse (kept) / lsqr | elastori sparse (fresh) / SPQR |"
          " elastori matrix-free / lsqr | elastori matrix-free / lsmr |")
    print("|---|---|---|---|---|---|---|")

    def ratio(a, b):
        if a is None or b is None:
            return "-"
        return f"{a[0] / b[0]:.3g}" + (" (peer capped)" if len(b) > 2 and b[2] else "")

    for name, label in scenes:
        for problem in ("projection", "newton"):
            g = lambda s: ours.get((name, problem, s))
            print(f"| {label} | {'projection' if problem == 'projection' else 'Newton step'} | {ratio(g('sparse-kept'), g('spqr'))} |"
                  f" {ratio(g('sparse-kept'), peers.get((name, problem, 'lsqr')))} | {ratio(g('sparse-fresh'), g('spqr'))} |"
                  f" {ratio(g('matrix-free'), peers.get((name, problem, 'lsqr')))} |"
                  f" {ratio(g('matrix-free'), peers.get((name, problem, 'lsmr')))} |")


if __name__ == "__main__":
    main()
