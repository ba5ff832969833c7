/* make bench-peers: the same projection and Newton step solved by elastori's dense back-end
   and by LAPACK's dgelsy and dgelsd (LAPACKE over OpenBLAS, one thread), on the peers' scenes
   (peer_util.h) at a generic state. Euclidean metric in elastori's internal units; rank
   tolerance: elastori 1e-10 relative to |R_00|, dgelsy rcond 1e-10, dgelsd rcond -1 (machine
   precision). Reports the median of 5 timed runs after one warm-up, |C d| / |C d0| for the
   projection, |C dz + r| / |r| for the Newton step, and the difference to dgelsd. */
#define _POSIX_C_SOURCE 200809L
#define ELASTORI_IMPLEMENTATION
#include "../../elastori.h"
#include <lapacke.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include <time.h>
#ifdef ELASTORI_USE_BLAS
#define ELASTORI_LABEL "elastori dense (COD, CBLAS kernels)"
#else
#define ELASTORI_LABEL "elastori dense (COD, plain C)"
#endif

#include "peer_util.h"

/* y = C x with C dense column-major rows x n */
static void mv(const double *C, int rows, int n, const double *x, double *y) {
    int i, j;
    for (i = 0; i < rows; ++i) y[i] = 0;
    for (j = 0; j < n; ++j) for (i = 0; i < rows; ++i) y[i] += C[(size_t)j * rows + i] * x[j];
}

/* min-norm solution of C x = b by dgelsy (which = 0) or dgelsd (which = 1); returns ms */
static double lapack_solve(int which, const double *C, int rows, int n, const double *b, double *x) {
    int ld = rows > n ? rows : n, rank, i;
    double *A = (double *)malloc(sizeof(double) * (size_t)rows * n), *B = (double *)calloc((size_t)ld, sizeof(double));
    double *s = (double *)malloc(sizeof(double) * (size_t)(rows < n ? rows : n)), t0, t1;
    lapack_int *jpvt = (lapack_int *)calloc((size_t)n, sizeof(lapack_int));
    memcpy(A, C, sizeof(double) * (size_t)rows * n);
    memcpy(B, b, sizeof(double) * (size_t)rows);
    t0 = now();
    if (which == 0) LAPACKE_dgelsy(LAPACK_COL_MAJOR, rows, n, 1, A, rows, B, ld, jpvt, 1e-10, &rank);
    else LAPACKE_dgelsd(LAPACK_COL_MAJOR, rows, n, 1, A, rows, B, ld, s, -1, &rank);
    t1 = now();
    for (i = 0; i < n; ++i) x[i] = B[i];
    free(A); free(B); free(s); free(jpvt);
    return (t1 - t0) * 1e3;
}

/* One scene: its generic state, C there, and the two problems solved by the three solvers. */
static void peer_run_scene(peer_scene *sc) {
    int nv, n, rows, cnt, i, k, rep, sup[6];
    elastori_model *m;
    elastori_error err;
    int *ri, *ci;
    double *C, *d0, *r, *rhs, *out[3], *Cx, times[3][5], unit;
    elastori_real *v;
    sc->desc.solver = ELASTORI_SOLVER_DENSE;
    if (elastori_model_create(&sc->desc, NULL, &m, &err)) { printf("(%s refused: %s)\n", sc->label, err.message); return; }
    nv = elastori_vertex_count(m);
    unit = peer_supports(sc, m, sup);
    peer_generic_state(m, sup, unit, 3);
    n = elastori_unknown_count(m); rows = elastori_equation_count(m);
    cnt = elastori_jacobian_triplets(m, NULL, NULL, NULL, NULL, 0);
    ri = (int *)malloc(sizeof(int) * (size_t)cnt);
    ci = (int *)malloc(sizeof(int) * (size_t)cnt);
    v = (elastori_real *)malloc(sizeof *v * (size_t)cnt);
    elastori_jacobian_triplets(m, NULL, ri, ci, v, cnt);
    C = (double *)calloc((size_t)rows * n, sizeof(double));
    for (i = 0; i < cnt; ++i) C[(size_t)ci[i] * rows + ri[i]] += v[i];
    d0 = (double *)calloc((size_t)n, sizeof(double)); r = (double *)malloc(sizeof(double) * (size_t)rows);
    rhs = (double *)malloc(sizeof(double) * (size_t)rows); Cx = (double *)malloc(sizeof(double) * (size_t)rows);
    for (i = 0; i < 3; ++i) out[i] = (double *)malloc(sizeof(double) * (size_t)n);
    /* a drag of supports #0 and #2 by 0.2 units, as in the peers' anchors */
    d0[3 * sup[0] + 2] = 0.2 * unit; d0[3 * sup[2] + 2] = 0.2 * unit;
    /* a Newton right-hand side: the residual after the projected step */
    {
        elastori_real *z = (elastori_real *)malloc(sizeof *z * (size_t)n), *dd = (elastori_real *)malloc(sizeof *dd * (size_t)n);
        elastori_real *rr = (elastori_real *)malloc(sizeof *rr * (size_t)rows), *z0 = (elastori_real *)malloc(sizeof *z0 * (size_t)n);
        elastori_real *dz0 = (elastori_real *)malloc(sizeof *dz0 * (size_t)n);
        for (i = 0; i < n; ++i) dz0[i] = (elastori_real)d0[i];
        elastori_get_z(m, z0);
        elastori_project(m, NULL, dz0, dd);
        for (i = 0; i < n; ++i) z[i] = z0[i] + dd[i];
        elastori_residual(m, z, rr);
        for (i = 0; i < rows; ++i) r[i] = rr[i];
        free(z); free(dd); free(rr); free(z0); free(dz0);
    }
    for (k = 0; k < 2; ++k) { /* k = 0: projection C dx = -C d0 (d = d0 + dx); k = 1: Newton C dz = -r */
        const char *pname = k ? "Newton step" : "projection";
        double ref_norm, acc[3], diff[3];
        int s;
        if (k == 0) { mv(C, rows, n, d0, rhs); for (i = 0; i < rows; ++i) rhs[i] = -rhs[i]; }
        else for (i = 0; i < rows; ++i) rhs[i] = -r[i];
        for (s = 0; s < 3; ++s) {
            for (rep = 0; rep < 6; ++rep) {
                double t;
                if (s < 2) t = lapack_solve(s == 0 ? 1 : 0, C, rows, n, rhs, out[s]);
                else {
                    elastori_real *b = (elastori_real *)malloc(sizeof *b * (size_t)rows),
                                  *xx = (elastori_real *)malloc(sizeof *xx * (size_t)n);
                    double t0;
                    for (i = 0; i < rows; ++i) b[i] = (elastori_real)rhs[i];
                    t0 = now();
                    elastori_solve_min_norm(m, NULL, b, xx); /* factor + solve, as LAPACK does */
                    t = (now() - t0) * 1e3;
                    for (i = 0; i < n; ++i) out[s][i] = xx[i];
                    free(b); free(xx);
                }
                if (rep) times[s][rep - 1] = t; /* the first is the warm-up */
            }
            qsort(times[s], 5, sizeof(double), cmp);
            mv(C, rows, n, out[s], Cx);
            for (i = 0; i < rows; ++i) Cx[i] -= rhs[i];
            acc[s] = nrm(Cx, rows) / nrm(rhs, rows);
        }
        ref_norm = nrm(out[0], n);
        for (s = 0; s < 3; ++s) {
            double dd2 = 0;
            for (i = 0; i < n; ++i) dd2 += (out[s][i] - out[0][i]) * (out[s][i] - out[0][i]);
            if (k == 0) { /* compare the projected steps d = d0 + dx */
                double dn = 0;
                for (i = 0; i < n; ++i) dn += (d0[i] + out[0][i]) * (d0[i] + out[0][i]);
                diff[s] = sqrt(dd2 / dn);
            } else diff[s] = sqrt(dd2) / ref_norm;
        }
        for (s = 0; s < 3; ++s) {
            char dtxt[32];
            if (s == 0) snprintf(dtxt, sizeof dtxt, "(reference)");
            else snprintf(dtxt, sizeof dtxt, "%.1e", diff[s]);
            printf("| %s | %d | %d | %s | %s | %.3g | %.1e | %s |\n", sc->label, nv, n, pname,
                   s == 0 ? "LAPACK dgelsd" : s == 1 ? "LAPACK dgelsy" : ELASTORI_LABEL, times[s][2], acc[s], dtxt);
        }
    }
    fflush(stdout);
    free(ri); free(ci); free(v); free(C); free(d0); free(r); free(rhs); free(Cx);
    for (i = 0; i < 3; ++i) free(out[i]);
    elastori_model_destroy(m);
}

#ifndef FOLD_DIR
#define FOLD_DIR "../shared/fold"
#endif

/* Scenes up to 300 vertices (the dense goal): Miura 4x4, 8x8, 16x16 (289 vertices), eggbox
   8x8, and the largest FOLD pattern of that size, herringbone_large (289 vertices). */
int main(int argc, char **argv) {
    int quick = argc > 1 && !strcmp(argv[1], "--quick"), k;
    const int miura[3] = {4, 8, 16};
    printf("| scene | vertices | unknowns | problem | solver | median ms | accuracy | difference to dgelsd "
           "|\n|---|---|---|---|---|---|---|---|\n");
    for (k = 0; k < (quick ? 2 : 5); ++k) {
        peer_scene sc;
        int ok = k < 3    ? peer_scene_generated(&sc, ELASTORI_SCENE_MIURA, miura[k])
                 : k == 3 ? peer_scene_generated(&sc, ELASTORI_SCENE_EGGBOX, 8)
                          : peer_scene_fold(&sc, FOLD_DIR, "ethsim_herringbone_large");
        if (ok) peer_run_scene(&sc);
        else if (sc.why[0]) printf("\n(%s)\n\n", sc.why);
        peer_scene_free(&sc);
    }
    return 0;
}
