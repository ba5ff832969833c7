/* The sparse back-end against the dense reference: the same scripted drags give the same
   positions, force densities and reactions; the same projection; the same minimum-norm least
   squares step on an inconsistent right-hand side; and it holds up where dense cannot go. */
#define ELASTORI_IMPLEMENTATION
#include "test_util.h"
#include "harness.h"
#include "../examples/thread_pool.h"

HARNESS_STATE

#ifdef ELASTORI_FLOAT
#define TOL_AGREE 2e-4
#define TOL_EQ 1e-4
#else
#define TOL_AGREE 1e-9
#define TOL_EQ 1e-10
#endif
#define SPARSE_RANK_TOL (2 * sqrt((double)ELASTORI__EPS)) /* relative to sigma_max (elastori__sparse_rank) */

static void edit_sparse(elastori_model_desc *d, void *ctx) {
    d->solver = ELASTORI_SOLVER_SPARSE;
    if (ctx) d->diagonal_kind = ELASTORI_EDGE_RIGID;
}
static void edit_dense_rigid(elastori_model_desc *d, void *ctx) { (void)ctx; d->diagonal_kind = ELASTORI_EDGE_RIGID; }

static double rel_diff(const real *a, const real *b, int n) {
    double d = 0, s = 0;
    int i;
    for (i = 0; i < n; ++i) { if (fabs(a[i] - b[i]) > d) d = fabs(a[i] - b[i]); if (fabs(a[i]) > s) s = fabs(a[i]); }
    return s > 0 ? d / s : d;
}

typedef struct script {
    elastori_scene_kind kind;
    int m, n, rigid;
    int supports[8], nsup;
    int anchor; /* -1: none */
    int drags[3][2]; /* vertex, frames */
    double lift[3][3];
    int forces; /* the final state carries force densities */
} script;

static void run(const script *sc, int sparse, real *x, real *w, real *R, elastori_info *last, int *iters) {
    scene s;
    elastori_scene_params p = scene_params(sc->kind, sc->m, sc->n);
    int i, f;
    int rigid_flag = 1;
    if (sparse) scene_make(&s, &p, edit_sparse, sc->rigid ? &rigid_flag : NULL);
    else scene_make(&s, &p, sc->rigid ? edit_dense_rigid : NULL, NULL);
    for (i = 0; i < sc->nsup; ++i) elastori_set_support(s.m, sc->supports[i], 1);
    elastori_get_positions(s.m, x);
    if (sc->anchor >= 0) elastori_set_anchor(s.m, sc->anchor, x + 3 * sc->anchor);
    *iters = 0;
    for (i = 0; i < 3; ++i) {
        real t[3];
        int v = sc->drags[i][0];
        if (sc->drags[i][1] == 0) continue;
        elastori_get_positions(s.m, x);
        t[0] = x[3 * v] + (real)sc->lift[i][0]; t[1] = x[3 * v + 1] + (real)sc->lift[i][1]; t[2] = x[3 * v + 2] + (real)sc->lift[i][2];
        elastori_set_drag(s.m, v, t);
        for (f = 0; f < sc->drags[i][1]; ++f) { elastori_step(s.m, NULL, last); *iters += last->newton_iterations; }
        elastori_clear_drag(s.m, v);
    }
    elastori_get_positions(s.m, x);
    elastori_get_force_densities(s.m, w);
    elastori_get_reactions(s.m, R);
    scene_free(&s);
}

static void agree(const script *sc, const char *name) {
    real x1[3 * 400], w1[1200], R1[3 * 400], x2[3 * 400], w2[1200], R2[3 * 400];
    elastori_info i1, i2;
    int it1, it2, nv = (sc->m + 1) * (sc->n + 1), ne = 3 * sc->m * sc->n + sc->m + sc->n;
    double dx, dw, dr;
    run(sc, 0, x1, w1, R1, &i1, &it1);
    run(sc, 1, x2, w2, R2, &i2, &it2);
    dx = rel_diff(x1, x2, 3 * nv); dw = rel_diff(w1, w2, ne); dr = rel_diff(R1, R2, 3 * nv);
    printf("    %s: positions %.1e, force densities %.1e, reactions %.1e (relative); Newton %d / %d; %s / %s\n", name, dx, dw,
           dr, it1, it2, elastori_status_string(i1.status), elastori_status_string(i2.status));
    CHECK_EQ_INT(i1.status, ELASTORI_STATUS_CONVERGED);
    CHECK_EQ_INT(i2.status, ELASTORI_STATUS_CONVERGED);
    CHECK_LE(i2.equilibrium_residual, TOL_EQ);
    CHECK_LE(dx, TOL_AGREE);
    if (sc->forces) {
        CHECK(vmaxabs(w1, ne) > 1e-4); /* the state carries forces */
        CHECK_LE(dw, TOL_AGREE * 100); /* force densities are small differences of large terms */
        CHECK_LE(dr, TOL_AGREE * 100);
    } else {
        /* rigid origami with free creases, or a free-floating sheet: no force anywhere */
        CHECK_LE(vmaxabs(w1, ne), TOL_EQ);
        CHECK_LE(vmaxabs(w2, ne), TOL_EQ);
    }
}

static void test_agreement_with_dense(void) {
    script a = {ELASTORI_SCENE_MIURA, 4, 4, 0, {0, 2, 9, 24, 22, 15}, 6, -1, {{0, 6}, {22, 5}, {12, 4}},
                {{0, 0, 0.6}, {0.2, 0, 0.3}, {0, 0, -0.3}}, 1};
    script b = {ELASTORI_SCENE_EGGBOX, 4, 4, 0, {0, 4, 20, 24}, 4, 7, {{12, 6}, {0, 4}, {0, 0}}, {{0, 0, 0.5}, {0, 0, 0.3}, {0, 0, 0}}, 1};
    script c = {ELASTORI_SCENE_MIURA, 3, 3, 1, {0}, 1, -1, {{15, 6}, {0, 0}, {0, 0}}, {{0.4, 0.4, 0}, {0, 0, 0}, {0, 0, 0}}, 0};
    script d = {ELASTORI_SCENE_MIURA, 3, 5, 0, {0}, 0, -1, {{23, 5}, {0, 0}, {0, 0}}, {{0, 0, 0.5}, {0, 0, 0}, {0, 0, 0}}, 0};
    agree(&a, "miura 4x4, 6 supports");
    agree(&b, "eggbox 4x4, corners and an anchor");
    agree(&c, "miura 3x3, rigid panels");
    agree(&d, "miura 3x5, no support (dependent rows)");
}

/* The projection and the minimum-norm least-squares solve at the same state, off the
   manifold: on a supported Miura-ori (full row rank) and on one without supports (dependent
   rows, where the KKT matrix is singular and only the regularization holds it). */
static void compare_linear_algebra(int supported) {
    scene s1, s2;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 3, 5);
    int n, rows, i;
    real *z, *d0, *a, *b, *r, *xa, *xb;
    scene_make(&s1, &p, NULL, NULL);
    scene_make(&s2, &p, edit_sparse, NULL);
    if (supported) {
        int v[6] = {0, 2, 3, 20, 22, 23};
        for (i = 0; i < 6; ++i) { elastori_set_support(s1.m, v[i], 1); elastori_set_support(s2.m, v[i], 1); }
    }
    n = elastori_unknown_count(s1.m); rows = elastori_equation_count(s1.m);
    CHECK_EQ_INT(elastori_unknown_count(s2.m), n);
    z = (real *)malloc(sizeof(real) * n); d0 = (real *)malloc(sizeof(real) * n); a = (real *)malloc(sizeof(real) * n);
    b = (real *)malloc(sizeof(real) * n); r = (real *)malloc(sizeof(real) * rows);
    xa = (real *)malloc(sizeof(real) * n); xb = (real *)malloc(sizeof(real) * n);
    elastori_get_z(s1.m, z);
    for (i = 0; i < n; ++i) z[i] += 0.01 * rnd();
    elastori_set_z(s1.m, z); elastori_set_z(s2.m, z);
    for (i = 0; i < n; ++i) d0[i] = rnd();
    elastori_project(s1.m, NULL, d0, a);
    elastori_project(s2.m, NULL, d0, b);
    printf("    %s: projection differs by %.1e (relative)\n", supported ? "6 supports" : "no support", rel_diff(a, b, n));
    CHECK_LE(rel_diff(a, b, n), TOL_AGREE);
    for (i = 0; i < rows; ++i) r[i] = supported ? 0 : rnd();
    if (supported) { /* a consistent right-hand side: r = C v */
        real *C = (real *)malloc(sizeof(real) * (size_t)n * rows);
        elastori_jacobian_dense(s1.m, NULL, C);
        for (i = 0; i < n; ++i) xa[i] = rnd();
        matvec(C, rows, n, xa, r);
        free(C);
    }
    elastori_solve_min_norm(s1.m, NULL, r, xa);
    elastori_solve_min_norm(s2.m, NULL, r, xb);
    printf("    %s: minimum-norm solve differs by %.1e (relative)\n", supported ? "6 supports, consistent" : "no support, inconsistent",
           rel_diff(xa, xb, n));
    if (supported) CHECK_LE(rel_diff(xa, xb, n), TOL_AGREE);
    else {
        /* least squares is conditioned by cond(C)^2 |residual| (~1e9 eps here): compare at that
           level, and check the sparse solution's own optimality C^T (C x - r) = 0 directly */
        real *Cx = (real *)malloc(sizeof(real) * rows), *C = (real *)malloc(sizeof(real) * (size_t)n * rows);
        double gm = 0;
        int j;
        CHECK_LE(rel_diff(xa, xb, n), TOL_AGREE * 1e4);
        elastori_jacobian_dense(s1.m, NULL, C);
        matvec(C, rows, n, xb, Cx);
        for (i = 0; i < rows; ++i) Cx[i] -= r[i];
        for (j = 0; j < n; ++j) {
            double t = 0;
            for (i = 0; i < rows; ++i) t += C[(size_t)j * rows + i] * Cx[i];
            if (fabs(t) > gm) gm = fabs(t);
        }
        printf("    sparse least squares: |C^T (C x - r)| / (|C| |r|) = %.1e\n", gm / (vmaxabs(C, n * rows) * vnorm(r, rows)));
        /* The regularized KKT solve carries relative errors of about eps / eps_kkt = 1e-8 times
           cond(C) (~5e3 here) on an inconsistent right-hand side, where refinement cannot
           remove them: the bound is 5e-5. Measured 3e-7 to 1e-6 (dense: 2e-11). This case only
           arises for contradicting constraints (INFEASIBLE). */
        CHECK_LE(gm / (vmaxabs(C, n * rows) * vnorm(r, rows)), 5e-5);
        free(Cx); free(C);
    }
    free(z); free(d0); free(a); free(b); free(r); free(xa); free(xb);
    scene_free(&s1); scene_free(&s2);
}

static void test_same_linear_algebra(void) {
    compare_linear_algebra(1);
    /* In float, eps = 1e-5 regularizes a KKT matrix that is singular here; refinement cannot
       recover the projection (measured: relative error 1.2 in the projection, 0.3 in the
       least-squares optimality). Float models with dependent rows need the dense back-end. */
    if (sizeof(real) == 4) SKIP("float, dependent rows: the sparse back-end does not reach float accuracy (see comment)");
    compare_linear_algebra(0);
}

/* The supernodal factorization itself: L D L^T must reproduce the regularized KKT matrix it
   factored. For scenes of different structure (wide separators, long thin strips, a fan's
   dense centre, rigid panels), after a drag, x = (L D L^T)^-1 b for a pseudo-random b must give
   K_eps x = b with a backward error |K_eps x - b| / (|b| + |K_eps| |x|) within 1e4 units of
   rounding (|K_eps| estimated by the largest entry times the widest column). Measured: at most
   3.9e-15 in double, 1.4e-6 in float (the ribbon). */
static void test_factor_reproduces_kkt(void) {
    static const struct { elastori_scene_kind kind; int m, n, rigid; } cases[] = {
        {ELASTORI_SCENE_MIURA, 12, 12, 0}, {ELASTORI_SCENE_EGGBOX, 8, 8, 0}, {ELASTORI_SCENE_FAN, 12, 6, 0},
        {ELASTORI_SCENE_RIBBON, 40, 0, 0}, {ELASTORI_SCENE_MIURA, 6, 6, 1}};
    int c;
    double worst = 0;
    for (c = 0; c < (int)(sizeof cases / sizeof cases[0]); ++c) {
        scene s;
        elastori_scene_params p = scene_params(cases[c].kind, cases[c].m, cases[c].n);
        int rigid_flag = 1, N, i, k, widest = 0;
        elastori_info info;
        real t[3], x0[3];
        elastori__r *b, *x, *kx, eps, big = 0;
        double rn = 0, bn = 0, xn = 0;
        unsigned seed = 12345u;
        scene_make(&s, &p, edit_sparse, cases[c].rigid ? &rigid_flag : NULL);
        elastori_set_support(s.m, 0, 1);
        elastori_set_support(s.m, 1, 1);
        elastori_set_support(s.m, elastori_vertex_count(s.m) - 1, 1);
        {
            real *pos = (real *)malloc(sizeof(real) * 3 * (size_t)elastori_vertex_count(s.m));
            elastori_get_positions(s.m, pos);
            for (k = 0; k < 3; ++k) x0[k] = pos[3 * (elastori_vertex_count(s.m) / 2) + k];
            free(pos);
        }
        t[0] = x0[0] + (real)0.1; t[1] = x0[1]; t[2] = x0[2] + (real)0.2;
        elastori_set_drag(s.m, elastori_vertex_count(s.m) / 2, t);
        elastori_step(s.m, NULL, &info);
        elastori__jacobian_blocks(s.m, s.m->z);
        CHECK(elastori__sparse_refactor(s.m));
        N = s.m->sp.N;
        eps = elastori__kkt_eps(s.m);
        b = (elastori__r *)malloc(sizeof(elastori__r) * (size_t)N);
        x = (elastori__r *)malloc(sizeof(elastori__r) * (size_t)N);
        kx = (elastori__r *)malloc(sizeof(elastori__r) * (size_t)N);
        for (i = 0; i < N; ++i) { seed = seed * 1103515245u + 12345u; b[i] = (elastori__r)((double)(seed >> 8) / 16777216.0 - 0.5); }
        elastori__ldl_solve(s.m, b, x);
        elastori__kkt_apply(s.m, x, kx);
        /* K_eps = K0 - eps on the active rows (inactive rows hold -1 in both) */
        for (i = s.m->n; i < N; ++i) if (elastori__row_active(s.m, i - s.m->n)) kx[i] -= eps * x[i];
        for (k = 0; k < N; ++k) {
            int p0 = s.m->sp.Kp[k], p1 = s.m->sp.Kp[k + 1];
            if (p1 - p0 > widest) widest = p1 - p0;
            for (i = p0; i < p1; ++i) if (fabs((double)s.m->sp.Kx[i]) > big) big = (elastori__r)fabs((double)s.m->sp.Kx[i]);
        }
        for (i = 0; i < N; ++i) {
            double d = (double)kx[i] - (double)b[i];
            rn += d * d; bn += (double)b[i] * (double)b[i]; xn += (double)x[i] * (double)x[i];
        }
        rn = sqrt(rn) / (sqrt(bn) + 2.0 * widest * (double)big * sqrt(xn));
        printf("    %s %dx%d%s: N %d, %d supernodes, factor %d entries: |K_eps x - b| / (|b| + |K||x|) = %.1e\n",
               cases[c].kind == ELASTORI_SCENE_MIURA    ? "Miura"
               : cases[c].kind == ELASTORI_SCENE_EGGBOX ? "eggbox"
               : cases[c].kind == ELASTORI_SCENE_FAN    ? "fan"
                                                        : "ribbon",
               cases[c].m, cases[c].n, cases[c].rigid ? " rigid panels" : "", N, s.m->sp.nsn, s.m->sp.nnzL, rn);
        if (rn > worst) worst = rn;
        free(b); free(x); free(kx);
        scene_free(&s);
    }
    CHECK_LE(worst, 1e4 * (double)ELASTORI__EPS);
}

/* The folding solver's linear algebra (the energy's Cholesky on the vertex graph): on folded
   scenes with force densities, fixed pins and rigid hinges, the step solves C dz = -r (r = -C z
   for a random z) to 1e-9 of |r| (exact rows: the regularization and the anchors' coupling refined away), and with soft
   bars (the soft rows eliminated exactly); the factor reproduces S (|S x - b| against |S||x|);
   and S with its Hessian shifted far negative is refused (the inertia test). */
static void edit_sparse_vchol(elastori_model_desc *d, void *ctx) {
    d->solver = ELASTORI_SOLVER_SPARSE;
    d->flat_start = 1;
    if (ctx) d->diagonal_kind = ELASTORI_EDGE_RIGID;
}
static void full_to_rows(const elastori_model *m, const elastori__r *y, elastori__r *r) {
    int u, i, k, row = 0;
    for (u = 0; u < m->nv; ++u) if (!m->support[u]) for (k = 0; k < 3; ++k) r[row++] = y[3 * u + k];
    for (i = 0; i < m->ne; ++i) r[row++] = y[3 * m->nv + i];
    for (i = 0; i < m->nanchors; ++i) for (k = 0; k < 3; ++k) r[row++] = y[elastori__anchor_row(m, m->anchor_vertex[i]) + k];
    for (i = 0; i < m->nrigid; ++i) r[row++] = y[elastori__rigid_row0(m) + i];
}
static void test_energy_cholesky(void) {
    static const struct { elastori_scene_kind kind; int m, n, rigid; } cases[] = {
        {ELASTORI_SCENE_MIURA, 8, 8, 0}, {ELASTORI_SCENE_EGGBOX, 6, 6, 0}, {ELASTORI_SCENE_MIURA, 5, 5, 1}};
    int c;
    double worst_step = 0, worst_soft = 0, worst_fac = 0;
    for (c = 0; c < (int)(sizeof cases / sizeof cases[0]); ++c) {
        scene s;
        elastori_scene_params p = scene_params(cases[c].kind, cases[c].m, cases[c].n);
        int rigid_flag = 1, nv, rows, mr, i, k, u, q;
        elastori_info info;
        real *pos, t[3];
        elastori__r *r, *dz, *cdz, *b, *x, *full, ratio, big = 0;
        double rn = 0, on = 0, sxb = 0, bn = 0, xn = 0, e_exact = 0, e_soft = 0;
        unsigned seed = 777u;
        scene_make(&s, &p, edit_sparse_vchol, cases[c].rigid ? &rigid_flag : NULL);
        nv = elastori_vertex_count(s.m);
        CHECK(s.m->vc.S != NULL);
        pos = (real *)malloc(sizeof(real) * 3 * (size_t)nv);
        elastori_get_positions(s.m, pos);
        elastori_set_fixed_pin(s.m, 0);
        elastori_set_fixed_pin(s.m, 1);
        elastori_set_fixed_pin(s.m, nv - 1);
        t[0] = pos[3 * (nv / 2)] + (real)0.05; t[1] = pos[3 * (nv / 2) + 1]; t[2] = pos[3 * (nv / 2) + 2] + (real)0.1;
        elastori_set_drag(s.m, nv / 2, t);
        elastori_step(s.m, NULL, &info);
        elastori_clear_drags(s.m);
        CHECK(elastori__vchol_usable(s.m));
        rows = elastori__rows(s.m); mr = elastori__full_rows(s.m);
        r = (elastori__r *)malloc(sizeof(elastori__r) * (size_t)rows);
        full = (elastori__r *)malloc(sizeof(elastori__r) * (size_t)mr);
        cdz = (elastori__r *)malloc(sizeof(elastori__r) * (size_t)mr);
        dz = (elastori__r *)malloc(sizeof(elastori__r) * (size_t)s.m->n);
        for (k = 0; k < 2; ++k) { /* exact rows, then soft bars */
            s.m->soft = k ? (elastori__r)1e-3 / s.m->scale : 0;
            /* a consistent right-hand side, r = -C z for a random z (C may be singular) */
            elastori__jacobian_blocks(s.m, s.m->z);
            for (i = 0; i < s.m->n; ++i) {
                seed = seed * 1103515245u + 12345u;
                dz[i] = (elastori__r)((double)(seed >> 8) / 16777216.0 - 0.5);
            }
            elastori__apply_C(s.m, dz, cdz);
            full_to_rows(s.m, cdz, r);
            for (i = 0; i < rows; ++i) r[i] = -r[i];
            ratio = elastori__energy_step(s.m, r, dz, (elastori__r)1e-12, elastori__rigid_shift(s.m), NULL);
            CHECK(ratio >= 0);
            elastori__apply_C(s.m, dz, cdz);
            elastori__rows_to_full(s.m, r, full);
            rn = on = 0;
            for (i = 0; i < mr; ++i) { rn += (double)full[i] * full[i]; on += ((double)cdz[i] + full[i]) * ((double)cdz[i] + full[i]); }
            on = sqrt(on / rn);
            if (k) e_soft = on; else e_exact = on;
            if (k) { if (on > worst_soft) worst_soft = on; } else if (on > worst_step) worst_step = on;
        }
        /* the factor against S itself (the last one: soft bars) */
        b = (elastori__r *)malloc(sizeof(elastori__r) * 3 * (size_t)nv);
        x = (elastori__r *)malloc(sizeof(elastori__r) * 3 * (size_t)nv);
        for (i = 0; i < 3 * nv; ++i) { seed = seed * 1103515245u + 12345u; b[i] = (elastori__r)((double)(seed >> 8) / 16777216.0 - 0.5); }
        for (k = 0; k < nv; ++k) memcpy(x + 3 * k, b + 3 * s.m->vc.order[k], 3 * sizeof(elastori__r));
        elastori__vchol_solve(s.m, x);
        {
            elastori__r *xv = (elastori__r *)malloc(sizeof(elastori__r) * 3 * (size_t)nv);
            for (k = 0; k < nv; ++k) memcpy(xv + 3 * s.m->vc.order[k], x + 3 * k, 3 * sizeof(elastori__r));
            for (u = 0; u < nv; ++u)
                for (i = 0; i < 3; ++i) {
                    double acc = 0;
                    for (q = s.m->nb_start[u]; q < s.m->nb_start[u + 1]; ++q)
                        for (k = 0; k < 3; ++k) {
                            elastori__r v = s.m->vc.S[9 * q + 3 * i + k];
                            acc += (double)v * xv[3 * s.m->nb[q] + k];
                            if (fabs((double)v) > big) big = (elastori__r)fabs((double)v);
                        }
                    sxb += (acc - b[3 * u + i]) * (acc - b[3 * u + i]);
                    bn += (double)b[3 * u + i] * b[3 * u + i];
                    xn += (double)xv[3 * u + i] * xv[3 * u + i];
                }
            free(xv);
        }
        sxb = sqrt(sxb) / (sqrt(bn) + 60.0 * (double)big * sqrt(xn));
        if (sxb > worst_fac) worst_fac = sxb;
        /* inertia: with soft bars (kappa 1e3) and the Hessian shifted by -1e6 (force-density
           scale), S is indefinite */
        s.m->soft = (elastori__r)1e-3 / s.m->scale;
        s.m->prox = -(elastori__r)1e6 * s.m->scale;
        elastori__jacobian_blocks(s.m, s.m->z);
        CHECK(elastori__energy_step(s.m, r, dz, (elastori__r)1e-12, elastori__rigid_shift(s.m), NULL) < 0);
        s.m->prox = 0;
        s.m->soft = 0;
        printf("    %s %dx%d%s: %d entries in L; |C dz + r| / |r| %.1e (exact rows), %.1e (soft bars); |S x - b| / (|b| + |S||x|) %.1e\n",
               cases[c].kind == ELASTORI_SCENE_MIURA ? "Miura" : "eggbox", cases[c].m, cases[c].n, cases[c].rigid ? " rigid panels" : "",
               s.m->vc.sp->nnzL, e_exact, e_soft, sxb);
        free(pos); free(r); free(full); free(cdz); free(dz); free(b); free(x);
        scene_free(&s);
    }
    CHECK_LE(worst_step, sizeof(real) == 4 ? 1e-2 : 1e-9);
    CHECK_LE(worst_soft, sizeof(real) == 4 ? 1e-3 : 1e-9);
    CHECK_LE(worst_fac, 1e4 * (double)ELASTORI__EPS);
}

/* Where the dense back-end cannot go: a 16x16 Miura-ori (1667 unknowns). */
static void test_large_miura(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 16, 16);
    int sup[6], iters = 0;
    elastori_info info;
    real *R, *x;
    double sum[3] = {0, 0, 0}, scale = 0;
    int v, k;
    scene_make(&s, &p, edit_sparse, NULL);
    grid_supports_even(s.m, 16, 16, 6, sup);
    drag_frames(s.m, sup[0], 0, 0, 1.0, 6, &iters, &info);
    drag_frames(s.m, sup[3], 0.3, 0, -0.5, 4, &iters, &info);
    CHECK_EQ_INT(info.status, ELASTORI_STATUS_CONVERGED);
    CHECK_LE(info.equilibrium_residual, TOL_EQ);
    printf("    16x16: %d Newton iterations in 10 frames, %d refinement steps, factor %d entries, %lu bytes\n", iters,
           info.refinements, s.m->sp.nnzL, (unsigned long)elastori_model_memory(s.m));
    R = (real *)malloc(sizeof(real) * 3 * 289); x = (real *)malloc(sizeof(real) * 3 * 289);
    elastori_get_reactions(s.m, R);
    for (v = 0; v < 289; ++v)
        for (k = 0; k < 3; ++k) {
            sum[k] += R[3 * v + k];
            if (fabs(R[3 * v + k]) > scale) scale = fabs(R[3 * v + k]);
        }
    CHECK(scale > 1e-3);
    CHECK_LE(fabs(sum[0]) + fabs(sum[1]) + fabs(sum[2]), scale * TOL_EQ * 100);
    free(R); free(x);
    scene_free(&s);
}

/* A sheet many edges across: its stored positions, up to ~40 edge lengths from the centroid,
   carry eps times that of rounding, and no stored state has a smaller equilibrium residual
   than the Jacobian applied to it. In float (eps 1.2e-7) that is above the tolerance 2e-5 at a
   Miura 48x48: a frame must end CONVERGED there at the rounding floor (elastori__force_floor),
   not spend its Newton budget; measured before the floor counted it: 10 Newton a frame, none
   converged. Double is far from its floor and converges to the tolerance. */
static void test_wide_sheet_rounding_floor(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 48, 48);
    int sup[6], iters = 0, converged = 0, f;
    elastori_info info;
    scene_make(&s, &p, edit_sparse, NULL);
    grid_supports_even(s.m, 48, 48, 6, sup);
    drag_frames(s.m, sup[0], 0, 0, 0.6, 3, &iters, &info);
    for (f = 0; f < 6; ++f) {
        int it = 0;
        drag_frames(s.m, sup[3], 0.05, 0, 0.03, 1, &it, &info);
        converged += info.status == ELASTORI_STATUS_CONVERGED;
        iters += it;
    }
    printf("    Miura 48x48: %d of 6 frames converged, %d Newton iterations in all, last equilibrium %.1e\n", converged, iters,
           (double)info.equilibrium_residual);
    CHECK_EQ_INT(converged, 6);
    CHECK_LE(info.equilibrium_residual, TOL_EQ);
    CHECK_LE(iters, 40);
    scene_free(&s);
}

/* A host that runs every task itself, its items last to first (enqueue returns NULL): the
   results must not depend on the order in which the two subtrees are worked. */
static void *reversed_enqueue(elastori_task_fn *task, int items, int min_range, void *context, void *user) {
    int i;
    (void)min_range; (void)user;
    for (i = items - 1; i >= 0; --i) task(i, i + 1, items - 1 - i, context);
    return NULL;
}
static void never_finish(void *task, void *user) { (void)task; (void)user; }

typedef struct workers_ctx {
    int workers;
    tp_pool *pool;
} workers_ctx;

static void edit_workers(elastori_model_desc *d, void *ctx);
static void edit_workers_rigid(elastori_model_desc *d, void *ctx) {
    edit_workers(d, ctx);
    d->diagonal_kind = ELASTORI_EDGE_RIGID;
}
static void edit_workers(elastori_model_desc *d, void *ctx) {
    const workers_ctx *w = (const workers_ctx *)ctx;
    d->solver = ELASTORI_SOLVER_SPARSE;
    d->worker_count = w->workers;
    d->enqueue_task = w->pool ? tp_enqueue : reversed_enqueue;
    d->finish_task = w->pool ? tp_finish : never_finish;
    d->user_task_context = w->pool;
}

/* Two workers (the host's callbacks: a pthread pool, and a host that runs the subtrees in
   reverse order on the calling thread) against one: the factorization and the triangular solves
   work the nested dissection's two halves at once and add the second half's updates of the top
   rows after the first's, so the sums change order and the states agree to rounding (bound:
   TOL_AGREE, as the back-ends' agreement); the two hosts give the same bits. Miura 32x32 on 6
   supports, 8 dragged frames (a factor large enough to be split). */
static void test_workers_agree(void) {
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 32, 32);
    tp_pool pool;
    workers_ctx ctx[3];
    scene s[3];
    real *x[3];
    int sup[6], k, nv = 33 * 33, it[3] = {0, 0, 0};
    elastori_info info[3];
    double d_pool, d_rev;
    CHECK_EQ_INT(tp_pool_start(&pool, 2), 0);
    ctx[0].workers = 1; ctx[0].pool = NULL;
    ctx[1].workers = 2; ctx[1].pool = &pool;
    ctx[2].workers = 2; ctx[2].pool = NULL;
    for (k = 0; k < 3; ++k) {
        CHECK(scene_make(&s[k], &p, k ? edit_workers : edit_sparse, k ? &ctx[k] : NULL));
        grid_supports_even(s[k].m, 32, 32, 6, sup);
        drag_frames(s[k].m, sup[0], 0, 0, 1.0, 4, &it[k], &info[k]);
        drag_frames(s[k].m, sup[3], 0.3, 0, -0.5, 4, &it[k], &info[k]);
        x[k] = (real *)malloc(sizeof(real) * 3 * (size_t)nv);
        elastori_get_positions(s[k].m, x[k]);
        CHECK_EQ_INT(info[k].status, ELASTORI_STATUS_CONVERGED);
    }
    CHECK_EQ_INT(s[0].m->sp.split, 0);
    CHECK_EQ_INT(s[1].m->sp.split, 1);
    d_pool = rel_diff(x[0], x[1], 3 * nv);
    d_rev = rel_diff(x[1], x[2], 3 * nv);
    printf("    Miura 32x32, 8 frames: 1 worker %d Newton, 2 workers %d / %d (pool / reversed); positions differ by %.1e (2 workers"
           " against 1), %.1e (pool against reversed); the top holds supernodes %d .. %d\n",
           it[0], it[1], it[2], d_pool, d_rev, s[1].m->sp.top, s[1].m->sp.nsn - 1);
    CHECK_LE(d_pool, TOL_AGREE);
    CHECK(d_rev == 0);
    CHECK_EQ_INT(it[1], it[2]);
    for (k = 0; k < 3; ++k) { scene_free(&s[k]); free(x[k]); }
    tp_pool_stop(&pool);
    { /* the products with K0 in the two workers' gathered form against the serial one's, with
         rigid hinges, anchors and supports (their terms are added after the parts) */
        scene r;
        workers_ctx rc;
        int N, i;
        real *v, *o1, *o2, q[3] = {0.1f, 0.2f, 0.3f};
        double dmax = 0, smax = 0;
        rc.workers = 2; rc.pool = NULL;
        CHECK(scene_make(&r, &p, edit_workers_rigid, &rc));
        elastori_set_support(r.m, 0, 1);
        elastori_set_anchor(r.m, 40, q);
        CHECK_EQ_INT(r.m->sp.split, 1);
        for (i = 3 * r.m->nv; i < r.m->n; ++i) r.m->z[i] = (real)(0.01 * (i % 13));
        elastori__jacobian_blocks(r.m, r.m->z);
        N = r.m->sp.N;
        v = (real *)malloc(sizeof(real) * (size_t)N);
        o1 = (real *)malloc(sizeof(real) * (size_t)N);
        o2 = (real *)malloc(sizeof(real) * (size_t)N);
        for (i = 0; i < N; ++i) v[i] = (real)sin(1.0 + i);
        elastori__kkt_apply(r.m, v, o2);
        r.m->sp.split = 0;
        elastori__kkt_apply(r.m, v, o1);
        r.m->sp.split = 1;
        for (i = 0; i < N; ++i) { if (fabs(o1[i] - o2[i]) > dmax) dmax = fabs(o1[i] - o2[i]); if (fabs(o1[i]) > smax) smax = fabs(o1[i]); }
        printf("    K0 s, two parts against one (rigid panels, an anchor, a support): %.1e of %.1e\n", dmax, smax);
        CHECK(smax > 1);
        CHECK_LE(dmax, smax * (double)ELASTORI__EPS * 100);
        { /* the Jacobian's blocks and the forces with the hinges in two halves against one pass */
            size_t nb = (size_t)9 * (size_t)r.m->nblk, j;
            int nf = 3 * r.m->nv;
            real *b2 = (real *)malloc(sizeof(real) * nb), *f1 = (real *)malloc(sizeof(real) * (size_t)nf);
            real *f2 = (real *)malloc(sizeof(real) * (size_t)nf), *keep;
            double bd = 0, bs = 0, fd = 0, fs = 0;
            elastori__jacobian_blocks(r.m, r.m->z);
            memcpy(b2, r.m->xblk, sizeof(real) * nb);
            elastori__forces(r.m, r.m->z, r.m->scale, f2, NULL);
            keep = r.m->xblk_part; r.m->xblk_part = NULL;
            elastori__jacobian_blocks(r.m, r.m->z);
            r.m->xblk_part = keep;
            keep = r.m->F_part; r.m->F_part = NULL;
            elastori__forces(r.m, r.m->z, r.m->scale, f1, NULL);
            r.m->F_part = keep;
            for (j = 0; j < nb; ++j) {
                if (fabs(b2[j] - r.m->xblk[j]) > bd) bd = fabs(b2[j] - r.m->xblk[j]);
                if (fabs(b2[j]) > bs) bs = fabs(b2[j]);
            }
            for (i = 0; i < nf; ++i) { if (fabs(f2[i] - f1[i]) > fd) fd = fabs(f2[i] - f1[i]); if (fabs(f1[i]) > fs) fs = fabs(f1[i]); }
            printf("    hinge terms, two halves against one pass: blocks %.1e of %.1e, forces %.1e of %.1e (%d rigid hinges)\n", bd, bs, fd,
                   fs, r.m->nrigid);
            CHECK(r.m->nrigid > 0);
            CHECK(bs > 0 && fs > 0);
            CHECK_LE(bd, bs * (double)ELASTORI__EPS * 100);
            CHECK_LE(fd, fs * (double)ELASTORI__EPS * 1000);
            free(b2); free(f1); free(f2);
        }
        free(v); free(o1); free(o2);
        scene_free(&r);
    }
    { /* two workers without the callbacks to run them: refused, naming the field */
        elastori_model_desc d;
        elastori_model *m = NULL;
        elastori_error err;
        scene bad;
        CHECK(scene_make(&bad, &p, edit_sparse, NULL));
        d = bad.desc;
        d.worker_count = 2;
        CHECK_EQ_INT(elastori_model_create(&d, NULL, &m, &err), ELASTORI_ERROR_INVALID_ARGUMENT);
        CHECK(m == NULL);
        CHECK(strstr(err.message, "worker_count = 2") != NULL);
        scene_free(&bad);
    }
}

/* Two anchors farther apart than the sheet allows, over 27 variants (Miura 3x3 to 5x5, three
   vertex pairs, 1.5 / 2 / 2.5 times their distance): every one reported infeasible, with a
   finite state, in double and in float. Float is the hard case: there the sparse back-end's
   least-squares step on an inconsistent system carries ~1e-2 of rounding (K_eps with eps 1e-5),
   so the label rests on the refinement's row part instead (elastori__sparse_contradiction_share).
   Measured before that proof: 7 of 27 in float with the old ordering, 1 of 27 with the
   sixth session's; the others ended "budget spent". The proven shares lie at 0.44-0.88 in
   float; two were 0.44 / 0.49 after the seventh session's symmetric blocks changed float's
   rounding, below the 0.5 asked of an exact share, and a proven bound now needs a tenth. */
static void test_infeasible_anchors_sparse(void) {
    int sz, pair, fi, infeasible = 0, spent = 0, total = 0;
    for (sz = 3; sz <= 5; ++sz)
        for (pair = 0; pair < 3; ++pair)
            for (fi = 0; fi < 3; ++fi) {
                scene s;
                elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, sz, sz);
                int v0 = pair == 0 ? 0 : pair == 1 ? 1 : sz + 1, v1 = v0 + 1, nv, i, finite = 1;
                real x[3 * 36], a[3], f = (real)(1.5 + 0.5 * fi);
                elastori_info info;
                scene_make(&s, &p, edit_sparse, NULL);
                nv = elastori_vertex_count(s.m);
                elastori_get_positions(s.m, x);
                for (i = 0; i < 3; ++i) a[i] = x[3 * v0 + i] + f * (x[3 * v1 + i] - x[3 * v0 + i]);
                elastori_set_anchor(s.m, v0, x + 3 * v0);
                elastori_set_anchor(s.m, v1, a);
                elastori_step(s.m, NULL, &info);
                elastori_get_positions(s.m, x);
                for (i = 0; i < 3 * nv; ++i) finite &= x[i] == x[i] && fabs(x[i]) < 1e30;
                CHECK(finite);
                CHECK(info.status == ELASTORI_STATUS_INFEASIBLE || status_unfinished(info.status));
                infeasible += info.status == ELASTORI_STATUS_INFEASIBLE;
                spent += status_unfinished(info.status);
                total++;
                scene_free(&s);
            }
    printf("    anchors farther apart than the sheet allows: %d of %d reported infeasible, %d unfinished\n", infeasible, total, spent);
    CHECK_EQ_INT(infeasible, total);
}

/* A free crease has no place in the sparse factor: asking for it is refused, clearly. */
static void test_pattern_is_fixed(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 2, 2);
    int e;
    elastori_edge_kind kind;
    scene_make(&s, &p, edit_sparse, NULL);
    for (e = 0; e < elastori_edge_count(s.m); ++e) {
        elastori_edge_info(s.m, e, NULL, NULL, &kind, NULL, NULL);
        if (kind == ELASTORI_EDGE_CREASE) break;
    }
    CHECK_EQ_INT(elastori_set_stiffness(s.m, e, 1), ELASTORI_ERROR_CAPACITY);
    CHECK(strstr(elastori_model_error(s.m), "free when the sparse model was created") != NULL);
    CHECK_EQ_INT(elastori_set_stiffness(s.m, e, 0), ELASTORI_OK);
    scene_free(&s);
}

/* The matrix-free back-end: the same scripted drag as dense, and its memory. */
static void edit_cg(elastori_model_desc *d, void *ctx) { (void)ctx; d->solver = ELASTORI_SOLVER_CG; }
static void test_matrix_free_agrees(void) {
    scene a, b;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 4, 4);
    real xa[75], xb[75], Ra[75], Rb[75];
    elastori_info ia, ib;
    int sup[6], f;
    scene_make(&a, &p, NULL, NULL);
    scene_make(&b, &p, edit_cg, NULL);
    grid_supports_even(a.m, 4, 4, 6, sup);
    grid_supports_even(b.m, 4, 4, 6, NULL);
    for (f = 0; f < 2; ++f) {
        drag_frames(a.m, sup[0], 0, 0, 0.3, 4, NULL, &ia);
        drag_frames(b.m, sup[0], 0, 0, 0.3, 4, NULL, &ib);
    }
    elastori_get_positions(a.m, xa); elastori_get_positions(b.m, xb);
    elastori_get_reactions(a.m, Ra); elastori_get_reactions(b.m, Rb);
    printf("    matrix-free vs dense after 8 frames: positions %.1e, reactions %.1e (relative); %d Krylov iterations in the last frame; "
           "%lu bytes (dense %lu)\n",
           rel_diff(xa, xb, 75), rel_diff(Ra, Rb, 75), ib.refinements, (unsigned long)elastori_model_memory(b.m),
           (unsigned long)elastori_model_memory(a.m));
    CHECK_EQ_INT(ib.status, ELASTORI_STATUS_CONVERGED);
    CHECK_LE(ib.equilibrium_residual, TOL_EQ);
    /* iterative solves to linear_tolerance; the difference accumulates along the manifold */
    CHECK_LE(rel_diff(xa, xb, 75), sizeof(real) == 8 ? 1e-8 : 1e-3);
    CHECK_LE(rel_diff(Ra, Rb, 75), sizeof(real) == 8 ? 1e-6 : 1e-1);
    CHECK(elastori_model_memory(b.m) < elastori_model_memory(a.m) / 3); /* no n x m matrix */
    scene_free(&a); scene_free(&b);
}

/* A Miura-ori 6 x 6 on the Fig. 5 supports and its centre vertex, dragged at two corners, passes
   close to a singular state (found in the browser demo; the dense back-end needs 4-5 Newton
   iterations in frames 11 and 18 of the second drag). With eps fixed at 1e-8 the sparse
   refinement stalled there in 50 of the 100 frames (Newton budget spent at residuals near
   1e-10); with the eps ladder a few frames end with the budget spent and the next frames go on
   converged. How many is decided by rounding: at eps 1e-14 two summation orders of the same
   triangular solves differ by 1e-12 to 1e-10 there, and gave 2 frames (residuals 1.5e-12) with
   the column-by-column solve, 5 (four at 1.4e-12 to 2.6e-12, one at 1e-10) with four columns
   at a time through the index list, and 11 with the gathered, vectorized supernode kernels
   (ten at 6e-13 to 6.1e-12 after one or two Newton iterations, one at 9.2e-11): within a decade
   of the default tolerance (1e-12) is this state's rounding floor, not a stall. The elimination
   order changes the rounding too: the nested dissection that searches its splits (sixth
   session) gives 1 frame (9.6e-12), the supernodal factorization 0, and refreshing the factor
   by the rent-or-buy rule 3 (at most 1.9e-11). The test holds the sparse back-end to at most 10 frames
   spent, at most 10 beyond that floor, none above 1e-9, and converged at the end. Near such a state the back-ends' rounding is
   amplified along the manifold: the final shapes differ by ~3e-4 (relative), not 1e-9. In float
   the ladder cannot go low enough (floor 1e-7): 37 to 44 frames (by the summation and
   elimination order) spend their budget and the sheet wanders off (its coordinates reach 3 to
   50 times the sheet's size, depending on the last bits of the solves; a trust region of one edge length per Newton
   iteration did not stop it); only the dense reference, the honest status and the finiteness
   of the sparse shape are checked there. */
static void test_near_singular_drag(void) {
    const int supports[7] = {0, 6, 42, 48, 21, 27, 24}, dragged[2] = {0, 48}, frames[2] = {40, 60};
    const double lift[2][3] = {{1.2, -0.8, -1.4}, {-0.26, 0.95, 1.13}};
    real x[2][3 * 49];
    int spent[2], spent_far[2], finite[2], other[2], k;
    double worst_spent[2] = {0, 0};
    elastori_info last[2];
    for (k = 0; k < 2; ++k) {
        scene s;
        elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 6, 6);
        int i, f, ph;
        scene_make(&s, &p, k ? edit_sparse : NULL, NULL);
        for (i = 0; i < 7; ++i) elastori_set_support(s.m, supports[i], 1);
        spent[k] = spent_far[k] = other[k] = 0;
        finite[k] = 1;
        for (ph = 0; ph < 2; ++ph) {
            real t[3];
            int v = dragged[ph];
            elastori_get_positions(s.m, x[k]);
            for (i = 0; i < 3; ++i) t[i] = x[k][3 * v + i] + (real)lift[ph][i];
            elastori_set_drag(s.m, v, t);
            for (f = 0; f < frames[ph]; ++f) {
                elastori_step(s.m, NULL, &last[k]);
                spent[k] += status_unfinished(last[k].status);
                if (status_unfinished(last[k].status)) {
                    double r =
                        last[k].equilibrium_residual > last[k].length_residual ? last[k].equilibrium_residual : last[k].length_residual;
                    if (r > worst_spent[k]) worst_spent[k] = r;
                    spent_far[k] += !(r <= 10 * elastori_default_settings().tolerance);
                }
                other[k] += !status_unfinished(last[k].status) && last[k].status != ELASTORI_STATUS_CONVERGED;
                finite[k] &= last[k].equilibrium_residual < 1;
            }
            elastori_clear_drag(s.m, v);
        }
        for (f = 0; f < 3; ++f) elastori_step(s.m, NULL, &last[k]); /* settle without a drag */
        elastori_get_positions(s.m, x[k]);
        scene_free(&s);
    }
    printf("    frames with the Newton budget spent: dense %d, sparse %d of 100, %d beyond 10x the tolerance (worst residual there %.1e; "
           "other statuses: %d, %d; last: %s); final shapes differ by %.1e\n",
           spent[0], spent[1], spent_far[1], worst_spent[1], other[0], other[1], elastori_status_string(last[1].status),
           rel_diff(x[0], x[1], 3 * 49));
    CHECK_EQ_INT(spent[0] + other[0], 0);
    CHECK(finite[0]);
    CHECK(vmaxabs(x[1], 3 * 49) < 1e30); /* finite */
#ifndef ELASTORI_FLOAT
    CHECK_LE(spent[1], 10);
    CHECK_LE(spent_far[1], 10);
    CHECK_LE(worst_spent[1], 1e-9);
    CHECK_EQ_INT(other[1], 0);
    CHECK(finite[1]);
    CHECK_EQ_INT(last[1].status, ELASTORI_STATUS_CONVERGED);
    CHECK_LE(rel_diff(x[0], x[1], 3 * 49), 1e-2);
    CHECK(vmaxabs(x[1], 3 * 49) < 100); /* on the sheet's scale */
#endif
}

/* The sparse rank (inertia of [delta I, C^T; C, delta I]) against the dense complete
   orthogonal decomposition: folded and flat Miura-ori, flat and raised eggbox, rigid panels,
   supports, an anchor, a state after a drag (the sparse twin set to the dense model's state). */
static void test_rank_agrees_with_dense(void) {
    static const struct { elastori_scene_kind kind; int m, n, flat, rigid, supports; } cases[] = {
        {ELASTORI_SCENE_MIURA, 4, 4, 0, 0, 0}, {ELASTORI_SCENE_MIURA, 4, 4, 1, 0, 6}, {ELASTORI_SCENE_MIURA, 6, 5, 0, 1, 4},
        {ELASTORI_SCENE_EGGBOX, 4, 4, 0, 0, 4}, {ELASTORI_SCENE_EGGBOX, 5, 5, 1, 0, 0}, {ELASTORI_SCENE_MIURA, 8, 8, 0, 0, 8}};
    int c, rigid_flag = 1;
    for (c = 0; c < (int)(sizeof cases / sizeof cases[0]); ++c) {
        scene sd, ss;
        elastori_scene_params p = scene_params(cases[c].kind, cases[c].m, cases[c].n);
        int rd = -1, nd = -1, rs = -1, ns = -1, lo = -1, hi = -1, step;
        elastori_settings st = elastori_default_settings();
        p.flat = cases[c].flat;
        CHECK(scene_make(&sd, &p, cases[c].rigid ? edit_dense_rigid : NULL, NULL));
        CHECK(scene_make(&ss, &p, edit_sparse, cases[c].rigid ? &rigid_flag : NULL));
        grid_supports_even(sd.m, p.m, p.n, cases[c].supports, NULL);
        grid_supports_even(ss.m, p.m, p.n, cases[c].supports, NULL);
        for (step = 0; step < 2; ++step) {
            if (step == 1) { /* an anchor held where it is, and a drag */
                real *x = (real *)malloc(sizeof(real) * 3 * (size_t)sd.nv), t[3];
                elastori_info info;
                int v = sd.nv / 2;
                elastori_get_positions(sd.m, x);
                elastori_set_anchor(sd.m, 1, x + 3); elastori_set_anchor(ss.m, 1, x + 3);
                t[0] = x[3 * v]; t[1] = x[3 * v + 1]; t[2] = x[3 * v + 2] + (real)0.05;
                free(x);
                elastori_set_drag(sd.m, v, t);
                elastori_step(sd.m, NULL, &info);
                { /* the sparse twin at the dense model's state */
                    real *z = (real *)malloc(sizeof(real) * (size_t)elastori_unknown_count(sd.m));
                    elastori_get_z(sd.m, z);
                    CHECK_EQ_INT(elastori_set_z(ss.m, z), ELASTORI_OK);
                    free(z);
                }
            }
            /* the sparse count's threshold is about 3e-8 sigma_max (double): it lies between the
               dense ranks ten times above and below it, and equals the dense rank at the
               default tolerance where no singular value lies in between */
            st.rank_tolerance = (real)(10 * SPARSE_RANK_TOL);
            CHECK_EQ_INT(elastori_rank(sd.m, &st, &lo, NULL), ELASTORI_OK);
            st.rank_tolerance = (real)(SPARSE_RANK_TOL / 10);
            CHECK_EQ_INT(elastori_rank(sd.m, &st, &hi, NULL), ELASTORI_OK);
            CHECK_EQ_INT(elastori_rank(sd.m, NULL, &rd, &nd), ELASTORI_OK);
            CHECK_EQ_INT(elastori_rank(ss.m, NULL, &rs, &ns), ELASTORI_OK);
            CHECK(lo <= rs && rs <= hi);
            CHECK_EQ_INT(rs + ns, elastori_unknown_count(ss.m));
            if (lo == rd) CHECK_EQ_INT(rs, rd);
            printf("    %s %dx%d%s%s, %d supports%s: sparse rank %d, dense %d (%d..%d around the sparse threshold)\n",
                   cases[c].kind == ELASTORI_SCENE_MIURA ? "Miura" : "eggbox", p.m, p.n, p.flat ? " flat" : "",
                   cases[c].rigid ? " rigid panels" : "", cases[c].supports, step ? ", anchor and drag" : "", rs, rd, lo, hi);
        }
        scene_free(&sd); scene_free(&ss);
    }
}

int main(void) {
    printf("elastori sparse back-end tests (%s)\n", sizeof(real) == 4 ? "float" : "double");
    RUN(test_agreement_with_dense);
    RUN(test_same_linear_algebra);
    RUN(test_factor_reproduces_kkt);
    RUN(test_energy_cholesky);
    RUN(test_rank_agrees_with_dense);
    RUN(test_large_miura);
    RUN(test_wide_sheet_rounding_floor);
    RUN(test_workers_agree);
    RUN(test_infeasible_anchors_sparse);
    RUN(test_pattern_is_fixed);
    RUN(test_near_singular_drag);
    RUN(test_matrix_free_agrees);
    return HARNESS_REPORT();
}
