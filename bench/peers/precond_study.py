#!/usr/bin/python3
"""make bench-precond: the preconditioners the matrix-free issue asks to weigh against the kept
factor, on the projection problems that bench/peers/sparse_peer.c writes (DIR/*_projection_C.mtx
and *_projection_d0.mtx, the generic states of ../shared/anchors/peer-solves.md).

Every method solves the same projection, d = (I - C+ C) d0, to the same accuracy, |C d| / |C d0|
<= 1e-10 (the peers' btol), and reports its fill, set-up time, iterations and solve time:
  - complete factor: the regularized KKT matrix K_eps = [I C^T; C -eps I] (eps = 1e-8, as
    elastori's sparse back-end) factored by SuperLU without pivoting, minimum-degree order on
    K + K^T, then iterative refinement on K_0 (eps = 0). The same matrix elastori factors, by other
    code: a stand-in for the kept factor's work per step.
  - incomplete factors: SuperLU's ILUTP of the same K_eps (drop tolerance tau, fill_factor 30, no
    pivoting, same order), as a right preconditioner of restarted GMRES(100) on K_0.
  - smoothed-aggregation AMG: on the normal equations C C^T y = C d0 (d = d0 - C^T y), written
    here (scipy has none; pyamg is not a Debian package): strength |a_ij| >= theta sqrt(a_ii a_jj)
    with theta = 0.5, greedy aggregates, the constant vector per aggregate smoothed by one damped
    Jacobi step, V(2,2)-cycles with damped Jacobi smoothing, SuperLU on the coarsest level, as the
    preconditioner of CG.
  - Jacobi: CG on C C^T with its diagonal (what elastori's matrix-free back-end does, in C).
A run stops at a time limit (SECONDS_PER_RUN) and says so. Timings are Python-driven (scipy's
compiled kernels): compare iterations and fill across methods; times only within this table.
usage: precond_study.py DIR [SECONDS_PER_RUN]"""
import os
import sys
import time

import numpy as np
import scipy
import scipy.io
import scipy.sparse as sp
import scipy.sparse.linalg as sla

DIR = sys.argv[1]
LIMIT = float(sys.argv[2]) if len(sys.argv) > 2 else 60.0
TARGET = 1e-10
EPS = 1e-8
SCENES = ["miura8", "miura16", "miura32", "miura64", "eggbox8", "ethsim_herringbone_large",
          "ethsim_hugehuffman", "origamisim_BoxPleatPyramid"]


class OutOfTime(Exception):
    pass


class Stalled(Exception):
    pass


GAVE_UP = {}  # method -> the Miura size at which it hit the time limit (larger ones are skipped)


def skipped(label, method):
    if label.startswith("miura") and method in GAVE_UP:
        row(label, method, "-", "-", "-", "-", "-", f"skipped: time limit at {GAVE_UP[method]}")
        return True
    return False


def gave_up(scene, method):
    if scene.startswith("miura"):
        GAVE_UP[method] = scene


def kkt(C, eps):
    m, n = C.shape
    return sp.bmat([[sp.identity(n), C.T], [C, -eps * sp.identity(m) if eps else None]]).tocsc()


def refine(K0, b, solve, done, t_end):
    """x <- x + M^-1 (b - K0 x) until done(x); returns x and the steps (M^-1 applications).
    Near a singular C (sigma^2 << eps) it stalls: elastori lowers eps then (a ladder of
    refactorizations, see bench/PEERS.md for its counts); this stand-in keeps eps and gives up
    after 200 steps."""
    x = np.zeros_like(b)
    r = b.copy()
    for it in range(1, 201):
        x += solve(r)
        if done(x):
            return x, it
        if time.perf_counter() > t_end:
            raise OutOfTime(it)
        r = b - K0 @ x
    raise Stalled(200)


def gmres_right(K0, b, solve, done, bound, t_end, restart=100):
    """restarted GMRES with right preconditioning: its residual estimate |g| is the true residual
    |b - K0 x|, which bounds |C d| (the row block), so done(x) is checked once |g| <= bound and
    at each restart. Returns x and the iterations (one M^-1 and one K0 product each)."""
    x = np.zeros_like(b)
    total = 0
    while True:
        r = b - K0 @ x
        beta = np.linalg.norm(r)
        V, Z = [r / beta], []
        H = np.zeros((restart + 1, restart))
        g = np.zeros(restart + 1)
        g[0] = beta
        cs, sn = np.zeros(restart), np.zeros(restart)
        for j in range(restart):
            Z.append(solve(V[j]))
            w = K0 @ Z[j]
            for i in range(j + 1):  # modified Gram-Schmidt
                H[i, j] = V[i] @ w
                w -= H[i, j] * V[i]
            h = np.linalg.norm(w)
            H[j + 1, j] = h
            for i in range(j):
                a, c = H[i, j], H[i + 1, j]
                H[i, j], H[i + 1, j] = cs[i] * a + sn[i] * c, -sn[i] * a + cs[i] * c
            rr = np.hypot(H[j, j], H[j + 1, j])
            cs[j], sn[j] = H[j, j] / rr, H[j + 1, j] / rr
            H[j, j], H[j + 1, j] = rr, 0.0
            g[j + 1] = -sn[j] * g[j]
            g[j] = cs[j] * g[j]
            total += 1
            last = j == restart - 1 or h == 0
            if abs(g[j + 1]) <= bound or last:
                y = np.linalg.solve(np.triu(H[:j + 1, :j + 1]), g[:j + 1])
                xt = x + np.column_stack(Z) @ y
                if done(xt):
                    return xt, total
                if last:
                    x = xt
                    break
            if time.perf_counter() > t_end:
                raise OutOfTime(total)
            V.append(w / h)


def pcg(A, b, precond, done, t_end):
    x = np.zeros_like(b)
    r = b.copy()
    z = precond(r)
    p = z.copy()
    rz = r @ z
    for it in range(1, 10 ** 7):
        q = A @ p
        a = rz / (p @ q)
        x += a * p
        r -= a * q
        if it % 5 == 0 and done(x):
            return x, it
        if time.perf_counter() > t_end:
            raise OutOfTime(it)
        z = precond(r)
        rz2 = r @ z
        p = z + (rz2 / rz) * p
        rz = rz2


def aggregates(S):
    n = S.shape[0]
    agg = -np.ones(n, dtype=np.int64)
    na = 0
    ip, ix = S.indptr, S.indices
    for i in range(n):  # a node whose whole neighbourhood is free starts an aggregate
        nb = ix[ip[i]:ip[i + 1]]
        if agg[i] < 0 and np.all(agg[nb] < 0):
            agg[i] = na
            agg[nb] = na
            na += 1
    for i in range(n):  # the rest join a neighbouring aggregate of the first pass
        if agg[i] < 0:
            a = agg[ix[ip[i]:ip[i + 1]]]
            a = a[a >= 0]
            if a.size:
                agg[i] = -2 - a[0]
    agg = np.where(agg <= -2, -2 - agg, agg)
    for i in range(n):  # and what is left stands alone
        if agg[i] < 0:
            agg[i] = na
            na += 1
    return agg, na


def sa_hierarchy(A, theta=0.5, coarsest=400):
    levels = []
    while A.shape[0] > coarsest and len(levels) < 12:
        d = A.diagonal()
        s = 1 / np.sqrt(d)
        As = (sp.diags(s) @ A @ sp.diags(s)).tocoo()
        keep = (As.row != As.col) & (np.abs(As.data) >= theta)
        S = sp.csr_matrix((np.ones(keep.sum()), (As.row[keep], As.col[keep])), shape=A.shape)
        agg, na = aggregates(S)
        if na > 0.9 * A.shape[0]:
            break
        T = sp.csr_matrix((np.ones(A.shape[0]), (np.arange(A.shape[0]), agg)), shape=(A.shape[0], na))
        Dinv = sp.diags(1 / d)
        rho = abs(sla.eigs(Dinv @ A, k=1, which="LM", return_eigenvectors=False, tol=1e-2)[0])
        P = (T - (4 / 3 / rho) * (Dinv @ (A @ T))).tocsr()
        levels.append((A, P, 1 / d, 1 / rho))
        A = (P.T @ A @ P).tocsr()
    return levels, sla.splu(A.tocsc())


def v_cycle(levels, coarse, b, k=0):
    if k == len(levels):
        return coarse.solve(b)
    A, P, dinv, w = levels[k]
    x = w * dinv * b
    x += w * dinv * (b - A @ x)
    x += P @ v_cycle(levels, coarse, P.T @ (b - A @ x), k + 1)
    for _ in range(2):
        x += w * dinv * (b - A @ x)
    return x


def row(scene, method, fill, setup, its, solve_s, reached, note=""):
    print(f"| {scene} | {method} | {fill} | {setup} | {its} | {solve_s} | {reached} | {note} |", flush=True)


def measure(scene, label, method, fill, setup_ms, run, accuracy, note=""):
    """one method's row: run() returns (solution, iterations) or raises OutOfTime"""
    t0 = time.perf_counter()
    try:
        x, its = run(t0 + LIMIT)
        row(label, method, fill, setup_ms, its, f"{(time.perf_counter() - t0) * 1e3:.0f}", f"{accuracy(x):.1e}", note)
    except OutOfTime as e:
        row(label, method, fill, setup_ms, f">{e.args[0]}", f">{LIMIT * 1e3:.0f}", "-", ("time limit; " + note).rstrip("; "))
        gave_up(scene, method)
    except Stalled as e:
        row(label, method, fill, setup_ms, f">{e.args[0]}", "-", "-", "stalled at eps = 1e-8 (C nearly singular)")


def study(scene):
    C = sp.csr_matrix(scipy.io.mmread(os.path.join(DIR, scene + "_projection_C.mtx")))
    d0 = np.asarray(scipy.io.mmread(os.path.join(DIR, scene + "_projection_d0.mtx"))).ravel()
    m, n = C.shape
    Cd0 = np.linalg.norm(C @ d0)
    b = np.concatenate([d0, np.zeros(m)])
    K0, Ke = kkt(C, 0), kkt(C, EPS)
    acc_kkt = lambda x: np.linalg.norm(C @ x[:n]) / Cd0
    done_kkt = lambda x: acc_kkt(x) <= TARGET
    label = f"{scene} ({n} unknowns)"

    t0 = time.perf_counter()
    lu = sla.splu(Ke, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0)
    setup = f"{(time.perf_counter() - t0) * 1e3:.0f}"
    full = lu.L.nnz + lu.U.nnz
    measure(scene, label, "complete factor + refinement", f"{full} (1.00)", setup,
            lambda t_end: refine(K0, b, lu.solve, done_kkt, t_end), acc_kkt)
    del lu

    for tau in (1e-2, 1e-4, 1e-6):
        method = f"ILUTP tau {tau:g} + GMRES(100)"
        if skipped(label, method):
            continue
        t0 = time.perf_counter()
        try:
            ilu = sla.spilu(Ke, drop_tol=tau, fill_factor=30, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0)
        except RuntimeError as e:
            row(label, method, "-", "-", "-", "-", "-", f"factorization failed: {e}")
            continue
        setup = f"{(time.perf_counter() - t0) * 1e3:.0f}"
        fill = ilu.L.nnz + ilu.U.nnz
        measure(scene, label, method, f"{fill} ({fill / full:.2f})", setup,
                lambda t_end: gmres_right(K0, b, ilu.solve, done_kkt, TARGET * Cd0, t_end), acc_kkt)
        del ilu

    A = (C @ C.T).tocsr()
    rhs = C @ d0
    acc_ne = lambda y: np.linalg.norm(C @ (d0 - C.T @ y)) / Cd0
    done_ne = lambda y: acc_ne(y) <= TARGET
    method = "SA-AMG V(2,2) + CG on C C^T"
    if not skipped(label, method):
        t0 = time.perf_counter()
        levels, coarse = sa_hierarchy(A)
        setup = f"{(time.perf_counter() - t0) * 1e3:.0f}"
        sizes = "/".join(str(lv[0].shape[0]) for lv in levels) + f"/{coarse.shape[0]}"
        opc = (sum(lv[0].nnz for lv in levels) + coarse.L.nnz + coarse.U.nnz) / A.nnz
        measure(scene, label, method, "-", setup, lambda t_end: pcg(A, rhs, lambda r: v_cycle(levels, coarse, r), done_ne, t_end),
                acc_ne, f"levels {sizes}, operator complexity {opc:.2f}")
    method = "Jacobi + CG on C C^T"
    if not skipped(label, method):
        dinv = 1 / A.diagonal()
        measure(scene, label, method, "-", "0", lambda t_end: pcg(A, rhs, lambda r: dinv * r, done_ne, t_end), acc_ne)


def main():
    print(f"Projection |C d| / |C d0| <= {TARGET:g} on the problems in {DIR}; a run stops after {LIMIT:g} s. scipy {scipy.__version__}.")
    print("Fill: stored entries of L and U (and their ratio to the complete factor's).")
    print()
    print("| scene | method | fill | set-up ms | iterations | solve ms | reached | note |")
    print("|---|---|---|---|---|---|---|---|")
    for s in SCENES:
        if os.path.exists(os.path.join(DIR, s + "_projection_C.mtx")):
            study(s)
        else:
            print(f"| {s} | (no problem file in {DIR}: its scene was skipped) | | | | | | |")


if __name__ == "__main__":
    main()
