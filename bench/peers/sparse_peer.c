/* make bench-peers (sparse part): the projection and the Newton step of the peers' scenes
   (peer_util.h: the Miura-ori n x n for n = 4..64, the eggbox 8 x 8, and the largest crease
   patterns of ../shared/fold; 6 supports; the generic state of ../shared/anchors/peer-solves.md:
   three frames raising supports #0 and #2 by 0.2 units; the drag raises support #4 by 0.2)
   solved by
     - SuiteSparseQR's min2norm (default ordering, default rank tolerance), which factors C^T
       on every call;
     - elastori's sparse back-end with a fresh factor (rebuilt on every call, as SPQR does) and
       with the factor kept from the previous state (its per-frame use);
     - elastori's matrix-free back-end (Jacobi-preconditioned CG / LSQR, linear tolerance 1e-10,
       the same stopping level as the scipy peers' btol);
   (not on the Miura-ori 64x64; one run each past 81 vertices)
   and writes each problem as Matrix Market files (C, the right-hand side, the reference) for
   bench/peers/scipy_peer.py, which runs scipy's lsqr and lsmr on them.
   Problems, in elastori's internal units (Euclidean metric in x / lbar, w lbar^2 / kref):
     projection   C dx = -C d0, d = d0 + dx  (accuracy |C d| / |C d0|)
     Newton step  C1 dz = -r1 at z1 = z + d   (accuracy |C1 dz + r1| / |r1|)
   The difference column is against SPQR (|d - d_spqr| / |d_spqr|, |dz - dz_spqr| / |dz_spqr|);
   built with PEER_SVD (LAPACKE present), up to 300 vertices every solver is also compared with the
   minimum-norm solution from an SVD (LAPACK dgelsd on C stored densely, rcond -1).
   usage: sparse_peer [--quick | --problems] OUT_DIR   (prints a Markdown table; --problems only
   writes the projection problems, for bench/peers/precond_study.py) */
#define _POSIX_C_SOURCE 200809L
#define ELASTORI_IMPLEMENTATION
#include "../../elastori.h"
#include <SuiteSparseQR_C.h>
/* bench/peers/spqr_shim.cpp: SuiteSparseQR_min2norm<double> with the default ordering and tolerance */
cholmod_dense *peer_spqr_min2norm(cholmod_sparse *A, cholmod_dense *B, cholmod_common *cc);
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include <time.h>

#define REPS 5

#include "peer_util.h"

typedef struct triplets { int n, rows, cnt; int *ri, *ci; double *v; } triplets;

#define SVD_MAX_VERTICES 300 /* C dense: 1667 x 1649 at Miura 16 x 16 (289 vertices) */
#ifdef PEER_SVD
#include <lapacke.h>
/* x = C+ b by dgelsd (SVD, singular values below machine precision times the largest dropped).
   Returns 0 on success. */
static int svd_solve(const triplets *t, const double *b, double *x) {
    size_t rows = (size_t)t->rows, n = (size_t)t->n, ld = rows > n ? rows : n, i;
    double *A = (double *)calloc(rows * n, sizeof(double)), *B = (double *)calloc(ld, sizeof(double));
    double *sv = (double *)malloc(sizeof(double) * (rows < n ? rows : n));
    lapack_int rank, info;
    for (i = 0; i < (size_t)t->cnt; ++i) A[(size_t)t->ci[i] * rows + (size_t)t->ri[i]] += t->v[i];
    memcpy(B, b, rows * sizeof(double));
    info = LAPACKE_dgelsd(LAPACK_COL_MAJOR, (lapack_int)rows, (lapack_int)n, 1, A, (lapack_int)rows, B, (lapack_int)ld, sv, -1, &rank);
    memcpy(x, B, n * sizeof(double));
    free(A); free(B); free(sv);
    return info != 0;
}
#else
static int svd_solve(const triplets *t, const double *b, double *x) { (void)t; (void)b; (void)x; return 1; }
#endif

static void tri_at(elastori_model *m, triplets *t) {
    t->n = elastori_unknown_count(m);
    t->rows = elastori_equation_count(m);
    t->cnt = elastori_jacobian_triplets(m, NULL, NULL, NULL, NULL, 0);
    t->ri = (int *)malloc(sizeof(int) * (size_t)t->cnt);
    t->ci = (int *)malloc(sizeof(int) * (size_t)t->cnt);
    t->v = (double *)malloc(sizeof(double) * (size_t)t->cnt);
    elastori_jacobian_triplets(m, NULL, t->ri, t->ci, t->v, t->cnt);
}
static void tri_free(triplets *t) { free(t->ri); free(t->ci); free(t->v); }
static void tri_mv(const triplets *t, const double *x, double *y) {
    int i;
    for (i = 0; i < t->rows; ++i) y[i] = 0;
    for (i = 0; i < t->cnt; ++i) y[t->ri[i]] += t->v[i] * x[t->ci[i]];
}
/* |C x - b| / |b| */
static double tri_acc(const triplets *t, const double *x, const double *b) {
    double *y = (double *)malloc(sizeof(double) * (size_t)t->rows), a;
    int i;
    tri_mv(t, x, y);
    for (i = 0; i < t->rows; ++i) y[i] -= b[i];
    a = nrm(y, t->rows) / nrm(b, t->rows);
    free(y);
    return a;
}

static void write_mtx(const char *dir, const char *name, const triplets *t) {
    char path[1024];
    FILE *f;
    int i;
    snprintf(path, sizeof path, "%s/%s", dir, name);
    if (!(f = fopen(path, "w"))) { fprintf(stderr, "sparse_peer: cannot write %s\n", path); exit(1); }
    fprintf(f, "%%%%MatrixMarket matrix coordinate real general\n%d %d %d\n", t->rows, t->n, t->cnt);
    for (i = 0; i < t->cnt; ++i) fprintf(f, "%d %d %.17g\n", t->ri[i] + 1, t->ci[i] + 1, t->v[i]);
    fclose(f);
}
static void write_vec(const char *dir, const char *name, const double *v, int n) {
    char path[1024];
    FILE *f;
    int i;
    snprintf(path, sizeof path, "%s/%s", dir, name);
    if (!(f = fopen(path, "w"))) { fprintf(stderr, "sparse_peer: cannot write %s\n", path); exit(1); }
    fprintf(f, "%%%%MatrixMarket matrix array real general\n%d 1\n", n);
    for (i = 0; i < n; ++i) fprintf(f, "%.17g\n", v[i]);
    fclose(f);
}

/* SPQR min2norm of C x = b; returns the median ms of REPS calls after a warm-up */
static double spqr_solve(const triplets *t, const double *b, double *x, cholmod_common *cc) {
    cholmod_triplet *T = cholmod_l_allocate_triplet((size_t)t->rows, (size_t)t->n, (size_t)t->cnt, 0, CHOLMOD_REAL, cc);
    cholmod_sparse *A;
    cholmod_dense *B = cholmod_l_zeros((size_t)t->rows, 1, CHOLMOD_REAL, cc), *X = NULL;
    SuiteSparse_long *Ti = (SuiteSparse_long *)T->i, *Tj = (SuiteSparse_long *)T->j;
    double *Tx = (double *)T->x, times[REPS];
    int i, rep;
    for (i = 0; i < t->cnt; ++i) { Ti[i] = t->ri[i]; Tj[i] = t->ci[i]; Tx[i] = t->v[i]; }
    T->nnz = (size_t)t->cnt;
    A = cholmod_l_triplet_to_sparse(T, (size_t)t->cnt, cc);
    memcpy(B->x, b, sizeof(double) * (size_t)t->rows);
    for (rep = 0; rep <= REPS; ++rep) {
        double t0 = now();
        if (X) cholmod_l_free_dense(&X, cc);
        X = peer_spqr_min2norm(A, B, cc);
        if (rep) times[rep - 1] = (now() - t0) * 1e3;
    }
    memcpy(x, X->x, sizeof(double) * (size_t)t->n);
    cholmod_l_free_dense(&X, cc);
    cholmod_l_free_dense(&B, cc);
    cholmod_l_free_sparse(&A, cc);
    cholmod_l_free_triplet(&T, cc);
    qsort(times, REPS, sizeof(double), cmp);
    return times[REPS / 2];
}

enum { FRESH, KEPT };
/* elastori: projection d = (I - C+ C) d0 (problem 0) or x = C+ b (problem 1) on model m at state
   z, timed around the factorization and the solve (the library's internal calls, so that the
   steps can be counted). Sparse: mode FRESH rebuilds the factor in every call (as SPQR does);
   KEPT starts every call from the factor of state zk (the previous frame's, or the
   projection's), which the library refreshes only if refinement needs it. */
static double elastori_time(elastori_model *m, int problem, int mode, const elastori_real *zk, const elastori_real *z,
                            const double *in, double *out, int reps, int *factorizations, int *steps) {
    elastori_settings s = elastori_default_settings();
    int n = elastori_unknown_count(m), rows = elastori_equation_count(m), rep, i;
    elastori_real *a = (elastori_real *)malloc(sizeof *a * (size_t)(n > rows ? n : rows)),
                  *b = (elastori_real *)malloc(sizeof *b * (size_t)n);
    double times[REPS];
    s.linear_tolerance = m->solver == ELASTORI_SOLVER_CG ? 1e-10 : 1e-12;
    s.max_iterations = 1000000;
    elastori__apply_scale(m, s.force_density_scale);
    m->cg.iterations_cap = s.max_iterations;
    for (i = 0; i < (problem ? rows : n); ++i) a[i] = (elastori_real)in[i];
    if (reps < 1) reps = 1;
    for (rep = 0; rep <= reps; ++rep) {
        elastori_info info;
        double t0;
        memset(&info, 0, sizeof info);
        if (m->solver == ELASTORI_SOLVER_SPARSE) {
            if (mode == KEPT) {
                elastori_set_z(m, zk);
                m->sp.valid = 0;
                elastori__factor(m, m->z, s.rank_tolerance);
            }
            m->sp.valid = mode == KEPT;
        }
        elastori_set_z(m, z);
        if (m->solver == ELASTORI_SOLVER_CG) memset(m->cg.y, 0, sizeof(elastori__r) * (size_t)elastori__full_rows(m));
        m->factor_count = 0;
        t0 = now();
        elastori__factor(m, m->z, s.rank_tolerance);
        if (problem == 0) elastori__project(m, a, b, s.linear_tolerance, &info);
        else {
            for (i = 0; i < rows; ++i) m->r_trial[i] = -a[i];
            elastori__min_norm(m, m->r_trial, b, s.linear_tolerance, s.linear_tolerance, &info);
        }
        if (rep) times[rep - 1] = (now() - t0) * 1e3; /* the first is the warm-up */
        *factorizations = m->factor_count;
        *steps = info.refinements;
        if (reps == 1 && m->solver == ELASTORI_SOLVER_CG && rep == 0) { times[0] = (now() - t0) * 1e3; break; } /* long runs: once */
    }
    for (i = 0; i < n; ++i) out[i] = b[i];
    free(a); free(b);
    qsort(times, (size_t)reps, sizeof(double), cmp);
    return times[reps / 2];
}

static double rel_diff(const double *a, const double *b, int n) {
    double d = 0;
    int i;
    for (i = 0; i < n; ++i) d += (a[i] - b[i]) * (a[i] - b[i]);
    return sqrt(d) / nrm(b, n);
}

/* One scene: the generic state (sparse back-end, copied to the matrix-free model), the two
   problems written for scipy and solved by SPQR and by elastori. The matrix-free back-end runs
   on every scene but the Miura-ori 64x64 (minutes per solve); the SVD reference up to 300. */
static void peer_run_scene(peer_scene *sc, const char *dir, FILE *tsv, cholmod_common *cc, int problems_only) {
    int nv, n, rows, i, k, sup[6], solver;
    elastori_model *m[2];
    elastori_error err;
    elastori_real *zprev, *z, *z1, *tmp;
    double *d0, *rhs, *ref, *out, *dproj, *svd, *svd_full, unit;
    triplets C, C1;
    char name[96];
    memset(&C1, 0, sizeof C1); /* --problems: never filled */
    for (solver = 0; solver < 2; ++solver) {
        sc->desc.solver = solver ? ELASTORI_SOLVER_CG : ELASTORI_SOLVER_SPARSE;
        if (elastori_model_create(&sc->desc, NULL, &m[solver], &err)) { printf("(%s refused: %s)\n", sc->label, err.message); exit(1); }
    }
    nv = elastori_vertex_count(m[0]);
    unit = peer_supports(sc, m[0], sup);
    peer_supports(sc, m[1], sup);
    n = elastori_unknown_count(m[0]); rows = elastori_equation_count(m[0]);
    zprev = (elastori_real *)malloc(sizeof *zprev * (size_t)n); z = (elastori_real *)malloc(sizeof *z * (size_t)n);
    z1 = (elastori_real *)malloc(sizeof *z1 * (size_t)n); tmp = (elastori_real *)malloc(sizeof *tmp * (size_t)(n > rows ? n : rows));
    /* the generic state; zprev: the state one frame before it (the kept factor's) */
    peer_generic_state(m[0], sup, unit, 2);
    elastori_get_z(m[0], zprev);
    peer_generic_state(m[0], sup, unit, 1);
    elastori_get_z(m[0], z);
    elastori_set_z(m[1], z);
    fprintf(tsv, "#scene\t%s\t%s\t%d\n", sc->name, sc->label, nv);
    tri_at(m[0], &C);
    d0 = (double *)calloc((size_t)n, sizeof(double)); rhs = (double *)malloc(sizeof(double) * (size_t)rows);
    ref = (double *)malloc(sizeof(double) * (size_t)n); out = (double *)malloc(sizeof(double) * (size_t)n);
    dproj = (double *)malloc(sizeof(double) * (size_t)n);
    svd = (double *)malloc(sizeof(double) * (size_t)n); svd_full = (double *)malloc(sizeof(double) * (size_t)n);
    d0[3 * sup[4] + 2] = 0.2 * unit;
    for (k = 0; k < 2; ++k) {
        const triplets *A = k ? &C1 : &C;
        const char *pname = k ? "Newton step" : "projection", *pkey = k ? "newton" : "projection";
        double t_spqr, acc, t;
        int mode, have_svd;
        char svd_diff[32];
        if (k == 0) { tri_mv(&C, d0, rhs); for (i = 0; i < rows; ++i) rhs[i] = -rhs[i]; }
        else {
            /* z1 = z + d (the reference projection), C1 and r1 there */
            for (i = 0; i < n; ++i) z1[i] = z[i] + (elastori_real)dproj[i];
            elastori_set_z(m[0], z1);
            tri_at(m[0], &C1);
            elastori_residual(m[0], NULL, tmp);
            for (i = 0; i < rows; ++i) rhs[i] = -tmp[i];
            elastori_set_z(m[1], z1);
        }
        snprintf(name, sizeof name, "%s_%s_C.mtx", sc->name, pkey);
        write_mtx(dir, name, A);
        snprintf(name, sizeof name, "%s_%s_b.mtx", sc->name, pkey);
        write_vec(dir, name, rhs, rows);
        if (problems_only) {
            snprintf(name, sizeof name, "%s_projection_d0.mtx", sc->name);
            write_vec(dir, name, d0, n);
            break;
        }
        t_spqr = spqr_solve(A, rhs, ref, cc);
        if (k == 0) for (i = 0; i < n; ++i) dproj[i] = d0[i] + ref[i];
        snprintf(name, sizeof name, "%s_%s_ref.mtx", sc->name, pkey);
        write_vec(dir, name, ref, n);
        if (k == 0) { snprintf(name, sizeof name, "%s_projection_d0.mtx", sc->name); write_vec(dir, name, d0, n); }
        /* the SVD reference, compared as the solvers' outputs are: d (projection), dz (Newton) */
        have_svd = nv <= SVD_MAX_VERTICES && !svd_solve(A, rhs, svd);
        if (have_svd) for (i = 0; i < n; ++i) svd_full[i] = svd[i] + (k ? 0 : d0[i]);
        for (i = 0; i < n; ++i) out[i] = ref[i] + (k ? 0 : d0[i]);
        if (have_svd)
            snprintf(svd_diff, sizeof svd_diff, "%.1e", rel_diff(out, svd_full, n));
        else
            snprintf(svd_diff, sizeof svd_diff, "-");
        printf("| %s | %d | %d | %s | SPQR min2norm | %.3g | - | %.1e | (reference) | %s | |\n", sc->label, nv, n, pname, t_spqr,
               tri_acc(A, ref, rhs), svd_diff);
        fprintf(tsv, "%s\t%s\tspqr\t%.6g\t%.3g\n", sc->name, pkey, t_spqr, tri_acc(A, ref, rhs));
        for (mode = FRESH; mode <= KEPT + 1; ++mode) {
            int cg = mode > KEPT, fz, st;
            if (cg && nv > 1100 && sc->kind == ELASTORI_SCENE_MIURA) continue; /* Miura past 32 x 32: minutes per solve */
            t = elastori_time(m[cg], k, cg ? FRESH : mode, k ? z : zprev, k ? z1 : z, k ? rhs : d0, out, cg && nv > 81 ? 1 : REPS, &fz,
                              &st);
            if (k == 0) for (i = 0; i < n; ++i) out[i] -= d0[i]; /* dx = d - d0 */
            acc = tri_acc(A, out, rhs);
            if (k == 0) for (i = 0; i < n; ++i) out[i] += d0[i];
            if (cg) snprintf(name, sizeof name, "%d Krylov iterations", st);
            else snprintf(name, sizeof name, "%d factor., %d refinement steps", fz, st);
            fprintf(tsv, "%s\t%s\t%s\t%.6g\t%.3g\n", sc->name, pkey,
                    cg              ? "matrix-free"
                    : mode == FRESH ? "sparse-fresh"
                                    : "sparse-kept",
                    t, acc);
            if (have_svd) snprintf(svd_diff, sizeof svd_diff, "%.1e", rel_diff(out, svd_full, n));
            printf("| %s | %d | %d | %s | elastori %s | %.3g | %s | %.1e | %.1e | %s | %.2f |\n", sc->label, nv, n, pname,
                   cg ? "matrix-free (Jacobi CG / LSQR to 1e-10)" : mode == FRESH ? "sparse, fresh factor" :
                   k ? "sparse, factor of the projection's state" : "sparse, factor of the previous frame's state",
                   t, name, acc, rel_diff(out, k ? ref : dproj, n), svd_diff, t / t_spqr);
        }
        fflush(stdout);
    }
    tri_free(&C); tri_free(&C1);
    free(zprev); free(z); free(z1); free(tmp);
    free(d0); free(rhs); free(ref); free(out); free(dproj); free(svd); free(svd_full);
    elastori_model_destroy(m[0]); elastori_model_destroy(m[1]);
}

#ifndef FOLD_DIR
#define FOLD_DIR "../shared/fold"
#endif

int main(int argc, char **argv) {
    const int sizes[5] = {4, 8, 16, 32, 64};
    const char *files[3] = {"ethsim_herringbone_large", "ethsim_hugehuffman", "origamisim_BoxPleatPyramid"};
    int quick = argc > 2 && !strcmp(argv[1], "--quick"), problems = argc > 2 && !strcmp(argv[1], "--problems"), k;
    const char *dir = argv[argc - 1];
    cholmod_common cc;
    FILE *tsv;
    char tsvpath[1024];
    if (argc < 2) { fprintf(stderr, "usage: sparse_peer [--quick | --problems] OUT_DIR\n"); return 2; }
    snprintf(tsvpath, sizeof tsvpath, "%s/elastori_times.tsv", dir);
    if (!(tsv = fopen(tsvpath, "w"))) { fprintf(stderr, "sparse_peer: cannot write %s\n", tsvpath); return 1; }
    cholmod_l_start(&cc);
    printf("| scene | vertices | unknowns | problem | solver | median ms | work | accuracy | difference to SPQR | difference to the SVD | "
           "elastori / SPQR |\n");
    printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (k = 0; k < (quick ? 2 : 9); ++k) {
        peer_scene sc;
        int ok = k < 5 ? peer_scene_generated(&sc, ELASTORI_SCENE_MIURA, sizes[k])
                 : k == 5 ? peer_scene_generated(&sc, ELASTORI_SCENE_EGGBOX, 8) : peer_scene_fold(&sc, FOLD_DIR, files[k - 6]);
        fprintf(stderr, "sparse_peer: %s...\n", sc.label);
        if (ok) peer_run_scene(&sc, dir, tsv, &cc, problems);
        else if (sc.why[0]) printf("\n(%s)\n\n", sc.why);
        peer_scene_free(&sc);
    }
    cholmod_l_finish(&cc);
    fclose(tsv);
    return 0;
}
