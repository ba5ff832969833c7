/* The mathematics of the core: derivatives, counts, equilibrium, invariances, the dense
   back-end. Every test asserts numbers. */
#define ELASTORI_IMPLEMENTATION
#include "test_util.h"
#include "harness.h"

HARNESS_STATE

/* Tolerances per precision. Identities of the factorization hold to a few hundred eps; least
   squares and null spaces to about eps cond(C) (cond ~ 1e4-1e5 here); solved states to the
   Newton tolerance (1e-12 double, 2e-5 float). */
#ifdef ELASTORI_FLOAT
#define TOL_EQ 1e-4
#define TOL_LEN 1e-5
#define TOL_FD 2e-2
#define FD_H 1e-3
#define TOL_SHAPE 1e-4
#define TOL_ALG 1e-5
#define TOL_LS 2e-2
#define TOL_REL 1e-6
#define TOL_SPAN 1e-3
#define TOL_NULL 5e-3
#else
#define TOL_EQ 1e-10
#define TOL_LEN 1e-12
#define TOL_FD 1e-6
#define FD_H 1e-6
#define TOL_SHAPE 1e-9
#define TOL_ALG 1e-13
#define TOL_LS 1e-10
#define TOL_REL 1e-12
#define TOL_SPAN 1e-8
#define TOL_NULL 1e-6
#endif

/* A generic state: Miura 4x4 on 6 boundary supports, two supports dragged. */
static void make_generic_miura(scene *s, int m, int n) {
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, m, n);
    int sup[6];
    scene_make(s, &p, NULL, NULL);
    grid_supports_even(s->m, m, n, 6, sup);
    drag_frames(s->m, sup[0], 0, 0, 0.3, 4, NULL, NULL);
    drag_frames(s->m, sup[2], 0.1, 0, -0.2, 4, NULL, NULL);
}

/* --- derivatives ------------------------------------------------------------------------ */

/* Bending forces equal minus the gradient of the bending energy (central differences). With
   w = 0 the equilibrium rows hold the bending forces in internal units: F = -(1/kref) dE/dx. */
static void test_bending_forces_are_energy_gradient(void) {
    scene s;
    int n, i, rows, worst = 0;
    real *z, *r;
    double maxerr = 0, maxf = 0;
    make_generic_miura(&s, 4, 4);
    n = elastori_unknown_count(s.m);
    for (i = 0; i < elastori_vertex_count(s.m); ++i) elastori_set_support(s.m, i, 0);
    rows = elastori_equation_count(s.m);
    z = (real *)malloc(sizeof(real) * n); r = (real *)malloc(sizeof(real) * rows);
    elastori_get_z(s.m, z);
    for (i = 0; i < 3 * elastori_vertex_count(s.m); ++i) z[i] += 0.02 * rnd(); /* off the manifold too */
    for (i = 3 * elastori_vertex_count(s.m); i < n; ++i) z[i] = 0;
    elastori_set_z(s.m, z);
    elastori_residual(s.m, z, r);
    for (i = 0; i < 3 * elastori_vertex_count(s.m); ++i) {
        double ep, em, g;
        real keep = z[i];
        z[i] = keep + FD_H; elastori_set_z(s.m, z); ep = elastori_bending_energy(s.m);
        z[i] = keep - FD_H; elastori_set_z(s.m, z); em = elastori_bending_energy(s.m);
        z[i] = keep; elastori_set_z(s.m, z);
        g = -(ep - em) / (2 * FD_H); /* kref = 1 for the Miura defaults */
        if (fabs(g - r[i]) > maxerr) { maxerr = fabs(g - r[i]); worst = i; }
        if (fabs(r[i]) > maxf) maxf = fabs(r[i]);
    }
    CHECK(maxf > 1e-3); /* the state is really bent */
    CHECK_LE(maxerr / maxf, TOL_FD);
    if (maxerr / maxf > TOL_FD) printf("    worst coordinate %d\n", worst);
    free(z); free(r); scene_free(&s);
}

/* C against central differences of the residual, at a state off the manifold with non-zero
   force densities, springs with rest angles, anchors and rigid hinges. */
static void fd_jacobian_check(elastori_model *m, const char *what) {
    int n = elastori_unknown_count(m), rows = elastori_equation_count(m), j, i;
    real *z = (real *)malloc(sizeof(real) * n), *C = (real *)malloc(sizeof(real) * (size_t)n * rows);
    real *rp = (real *)malloc(sizeof(real) * rows), *rm = (real *)malloc(sizeof(real) * rows);
    double maxerr = 0, maxc;
    elastori_get_z(m, z);
    for (i = 0; i < n; ++i) z[i] += 0.01 * rnd();
    elastori_set_z(m, z);
    elastori_jacobian_dense(m, z, C);
    maxc = vmaxabs(C, n * rows);
    for (j = 0; j < n; ++j) {
        real keep = z[j];
        z[j] = keep + FD_H; elastori_residual(m, z, rp);
        z[j] = keep - FD_H; elastori_residual(m, z, rm);
        z[j] = keep;
        for (i = 0; i < rows; ++i) {
            double fd = (rp[i] - rm[i]) / (2 * FD_H), err = fabs(fd - C[(size_t)j * rows + i]);
            if (err > maxerr) maxerr = err;
        }
    }
    printf("    %s: max |C - C_fd| / max |C| = %.2e\n", what, maxerr / maxc);
    CHECK_LE(maxerr / maxc, TOL_FD);
    free(z); free(C); free(rp); free(rm);
}

static void edit_springs(elastori_model_desc *d, void *ctx) { (void)ctx; d->crease_stiffness = (real)0.3; }

static void test_jacobian_matches_finite_differences(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 3, 3);
    real anchor[3];
    int e;
    make_generic_miura(&s, 4, 4);
    fd_jacobian_check(s.m, "miura 4x4, 6 supports, generic");
    scene_free(&s);
    /* springs on the creases with non-zero rest angles, an anchor, no supports */
    scene_make(&s, &p, edit_springs, NULL);
    for (e = 0; e < elastori_edge_count(s.m); ++e) elastori_set_rest_angle(s.m, e, (real)(10 * rnd()));
    elastori_get_positions(s.m, s.coords);
    anchor[0] = s.coords[15] + 0.1f; anchor[1] = s.coords[16]; anchor[2] = s.coords[17];
    elastori_set_anchor(s.m, 5, anchor);
    fd_jacobian_check(s.m, "miura 3x3, crease springs, rest angles, anchor");
    scene_free(&s);
}

static void edit_rigid(elastori_model_desc *d, void *ctx) { (void)ctx; d->diagonal_kind = ELASTORI_EDGE_RIGID; }

static void test_jacobian_rigid_hinges(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 3, 2);
    scene_make(&s, &p, edit_rigid, NULL);
    elastori_set_support(s.m, 0, 1);
    CHECK_EQ_INT(elastori_unknown_count(s.m), 3 * 12 + elastori_edge_count(s.m) + 6);
    fd_jacobian_check(s.m, "miura 3x2, rigid panels");
    scene_free(&s);
}

/* The null space of C (from the projection) annihilates the finite-difference Jacobian, and
   has the dimension of the finite-difference Jacobian's null space. */
static void test_null_space_matches_finite_differences(void) {
    scene s;
    int n, rows, i, j, k = 24, r_ours, r_fd;
    real *z, *C, *rp, *rm, *V, *d0, *Cd;
    double worst = 0;
    make_generic_miura(&s, 4, 4);
    n = elastori_unknown_count(s.m); rows = elastori_equation_count(s.m);
    z = (real *)malloc(sizeof(real) * n); C = (real *)malloc(sizeof(real) * (size_t)n * rows);
    rp = (real *)malloc(sizeof(real) * rows); rm = (real *)malloc(sizeof(real) * rows);
    V = (real *)malloc(sizeof(real) * (size_t)n * k); d0 = (real *)malloc(sizeof(real) * n); Cd = (real *)malloc(sizeof(real) * rows);
    elastori_get_z(s.m, z);
    for (j = 0; j < n; ++j) {
        real keep = z[j];
        z[j] = keep + FD_H; elastori_residual(s.m, z, rp);
        z[j] = keep - FD_H; elastori_residual(s.m, z, rm);
        z[j] = keep;
        for (i = 0; i < rows; ++i) C[(size_t)j * rows + i] = (rp[i] - rm[i]) / (2 * FD_H);
    }
    for (j = 0; j < k; ++j) {
        for (i = 0; i < n; ++i) d0[i] = rnd();
        elastori_project(s.m, NULL, d0, V + (size_t)j * n);
        matvec(C, rows, n, V + (size_t)j * n, Cd);
        if (vnorm(Cd, rows) / vnorm(V + (size_t)j * n, n) > worst) worst = vnorm(Cd, rows) / vnorm(V + (size_t)j * n, n);
    }
    printf("    max |C_fd d| / |d| over %d projected vectors = %.2e\n", k, worst);
    CHECK_LE(worst, TOL_NULL);
    r_ours = span_rank(V, n, k, TOL_SPAN);
    CHECK_EQ_INT(r_ours, 18);
    /* rank of C_fd: its rows' span (Gram-Schmidt on C_fd^T). In float the finite differences
       carry noise of eps / h ~ 1e-4, above the smallest singular values (~2e-4 of the largest):
       the rank is not resolvable there, so only double asserts it. */
    if (sizeof(real) == 8) {
        real *CT = (real *)malloc(sizeof(real) * (size_t)n * rows);
        for (i = 0; i < rows; ++i)
            for (j = 0; j < n; ++j) CT[(size_t)i * n + j] = C[(size_t)j * rows + i];
        r_fd = span_rank(CT, n, rows, TOL_SPAN * 10);
        CHECK_EQ_INT(n - r_fd, 18);
        free(CT);
    }
    free(z); free(C); free(rp); free(rm); free(V); free(d0); free(Cd);
    scene_free(&s);
}

/* --- degree-of-freedom counts (docs/DESIGN.md section 9) ----------------------------------- */

static int nullity_of(elastori_model *m) {
    int r, nl;
    elastori_rank(m, NULL, &r, &nl);
    return nl;
}

static void test_counts_miura(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 4, 4);
    int corners_mid[6] = {0, 2, 4, 20, 22, 24}, i;
    scene_make(&s, &p, NULL, NULL);
    CHECK_EQ_INT(elastori_vertex_count(s.m), 25);
    CHECK_EQ_INT(elastori_edge_count(s.m), 56);
    CHECK_EQ_INT(elastori_unknown_count(s.m), 131);
    grid_supports_even(s.m, 4, 4, 6, NULL);
    CHECK_EQ_INT(elastori_equation_count(s.m), 113);
    CHECK_EQ_INT(nullity_of(s.m), 18);
    scene_free(&s);
    /* a generic state after dragging two supports */
    make_generic_miura(&s, 4, 4);
    CHECK_EQ_INT(nullity_of(s.m), 18);
    scene_free(&s);
    /* the flat sheet is a bifurcation point */
    p.flat = 1;
    scene_make(&s, &p, NULL, NULL);
    for (i = 0; i < 6; ++i) elastori_set_support(s.m, corners_mid[i], 1);
    CHECK_EQ_INT(nullity_of(s.m), 32);
    scene_free(&s);
    /* Miura 3x5 with 0 or 1 support: 7 (dependent rows) */
    p = scene_params(ELASTORI_SCENE_MIURA, 3, 5);
    scene_make(&s, &p, NULL, NULL);
    CHECK_EQ_INT(nullity_of(s.m), 7);
    elastori_set_support(s.m, 0, 1);
    CHECK_EQ_INT(nullity_of(s.m), 7);
    scene_free(&s);
}

static void test_counts_eggbox(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_EGGBOX, 4, 4);
    int corners[4] = {0, 4, 20, 24}, i;
    scene_make(&s, &p, NULL, NULL);
    for (i = 0; i < 4; ++i) elastori_set_support(s.m, corners[i], 1);
    CHECK_EQ_INT(nullity_of(s.m), 12);
    elastori_set_support(s.m, 2, 1);
    CHECK_EQ_INT(nullity_of(s.m), 15);
    elastori_set_support(s.m, 10, 1); elastori_set_support(s.m, 14, 1); elastori_set_support(s.m, 22, 1);
    CHECK_EQ_INT(nullity_of(s.m), 24);
    scene_free(&s);
}

/* A bar framework (all vertices supported: only the length rows) of a triangulated disk with
   n0 boundary edges: 3V - rank = 6 rigid motions + n0 - 3 mechanisms; every w is free. */
static void test_counts_bar_framework(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 4, 3);
    int v, n0 = 2 * (4 + 3), cyc[14];
    scene_make(&s, &p, NULL, NULL);
    CHECK_EQ_INT(elastori_scene_boundary(&p, cyc, 14), n0);
    CHECK(cyc[0] == 0 && cyc[4] == 4 && cyc[7] == 19 && cyc[13] == 5); /* corners (0,0), (4,0), (4,3); (0,1) */
    for (v = 0; v < elastori_vertex_count(s.m); ++v) elastori_set_support(s.m, v, 1);
    CHECK_EQ_INT(nullity_of(s.m), elastori_edge_count(s.m) + 6 + n0 - 3);
    scene_free(&s);
}

/* --- equilibrium after scripted drags ---------------------------------------------------- */

static void check_reactions_balance(elastori_model *m) {
    int nv = elastori_vertex_count(m), v, k;
    real *R = (real *)malloc(sizeof(real) * 3 * nv), *x = (real *)malloc(sizeof(real) * 3 * nv);
    double sum[3] = {0, 0, 0}, mom[3] = {0, 0, 0}, scale = 0, size = 0;
    elastori_get_reactions(m, R);
    elastori_get_positions(m, x);
    for (v = 0; v < nv; ++v) {
        const real *r = R + 3 * v, *p = x + 3 * v;
        for (k = 0; k < 3; ++k) sum[k] += r[k];
        mom[0] += p[1] * r[2] - p[2] * r[1]; mom[1] += p[2] * r[0] - p[0] * r[2]; mom[2] += p[0] * r[1] - p[1] * r[0];
        if (vnorm(r, 3) > scale) scale = vnorm(r, 3);
        if (vnorm(p, 3) > size) size = vnorm(p, 3);
    }
    CHECK(scale > 1e-4); /* the state carries real reactions */
    CHECK_LE(sqrt(sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]) / scale, TOL_EQ * 10);
    CHECK_LE(sqrt(mom[0] * mom[0] + mom[1] * mom[1] + mom[2] * mom[2]) / (scale * size), TOL_EQ * 10);
    free(R); free(x);
}

static void test_drags_reach_equilibrium(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 4, 4);
    int sup[6], iters = 0;
    elastori_info info;
    scene_make(&s, &p, NULL, NULL);
    grid_supports_even(s.m, 4, 4, 6, sup);
    CHECK_EQ_INT(drag_frames(s.m, sup[0], 0, 0, 0.5, 8, &iters, &info), ELASTORI_STATUS_CONVERGED);
    CHECK_EQ_INT(drag_frames(s.m, sup[3], -0.2, 0.1, 0.2, 6, &iters, &info), ELASTORI_STATUS_CONVERGED);
    CHECK_EQ_INT(drag_frames(s.m, 12, 0, 0, 0.3, 6, &iters, &info), ELASTORI_STATUS_CONVERGED); /* free vertex */
    CHECK_EQ_INT(drag_frames(s.m, 7, 0.1, 0, -0.2, 6, &iters, &info), ELASTORI_STATUS_CONVERGED);
    CHECK_LE(info.equilibrium_residual, TOL_EQ);
    CHECK_LE(info.length_residual, TOL_LEN);
    CHECK_EQ_INT(info.nullity, 18);
    CHECK_LE(iters, 26 * 4); /* a few Newton iterations per frame, not the budget */
    check_reactions_balance(s.m);
    CHECK(elastori_bending_energy(s.m) > 1e-4);
    scene_free(&s);
}

/* A free vertex dragged up follows the drag; the plain eq. 17 step moves it much less, and a
   smaller force-density scale lets the sheet follow the plain step more closely. */
static double eggbox_rise(int plain, double scale) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_EGGBOX, 4, 4);
    real before[75], after[75], t[3];
    int corners[4] = {0, 4, 20, 24}, i;
    elastori_settings st;
    elastori_info info;
    memset(&st, 0, sizeof st);
    st.plain_projection = plain; st.force_density_scale = (real)scale;
    scene_make(&s, &p, NULL, NULL);
    for (i = 0; i < 4; ++i) elastori_set_support(s.m, corners[i], 1);
    elastori_get_positions(s.m, before);
    t[0] = before[36]; t[1] = before[37]; t[2] = before[38] + 0.5f;
    elastori_set_drag(s.m, 12, t);
    for (i = 0; i < 10; ++i) {
        elastori_step(s.m, &st, &info);
        CHECK_EQ_INT(info.status, ELASTORI_STATUS_CONVERGED);
    }
    elastori_get_positions(s.m, after);
    scene_free(&s);
    return after[38] - before[38];
}

static void test_drag_step_length(void) {
    double follow = eggbox_rise(0, 1), plain = eggbox_rise(1, 1), plain_small = eggbox_rise(1, 0.01);
    printf("    centre of the eggbox rose %.4f (follow), %.4f (plain eq. 17), %.4f (plain, scale 0.01)\n", follow, plain, plain_small);
    CHECK(follow > 0.45);
    CHECK(plain > 0.01 && plain < follow / 4);
    CHECK(plain_small > plain * 1.5);
}

static void test_drag_moves_vertex(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_EGGBOX, 4, 4);
    real before[75], after[75];
    int corners[4] = {0, 4, 20, 24}, i;
    elastori_info info;
    scene_make(&s, &p, NULL, NULL);
    for (i = 0; i < 4; ++i) elastori_set_support(s.m, corners[i], 1);
    elastori_get_positions(s.m, before);
    drag_frames(s.m, 12, 0, 0, 0.5, 10, NULL, &info);
    elastori_get_positions(s.m, after);
    printf("    dragged vertex rose by %.4f\n", after[3 * 12 + 2] - before[3 * 12 + 2]);
    CHECK(after[3 * 12 + 2] - before[3 * 12 + 2] > 0.45);
    CHECK_EQ_INT(info.status, ELASTORI_STATUS_CONVERGED);
    CHECK_LE(info.equilibrium_residual, TOL_EQ);
    check_reactions_balance(s.m);
    scene_free(&s);
}

/* Anchors: a free vertex pinned at a new position gets there; contradicting anchors are
   reported as infeasible with a finite least-squares state. */
static void test_anchors(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 4, 4);
    real x[75], a[3], y[75];
    elastori_info info;
    int e, u, v, i;
    scene_make(&s, &p, NULL, NULL);
    grid_supports_even(s.m, 4, 4, 6, NULL);
    elastori_get_positions(s.m, x);
    a[0] = x[36]; a[1] = x[37]; a[2] = x[38] + 0.05f;
    elastori_set_anchor(s.m, 12, a);
    for (i = 0; i < 3; ++i) elastori_step(s.m, NULL, &info);
    elastori_get_positions(s.m, y);
    CHECK_EQ_INT(info.status, ELASTORI_STATUS_CONVERGED);
    CHECK_NEAR(y[38], a[2], TOL_LEN * 100);
    CHECK_LE(info.equilibrium_residual, TOL_EQ);
    elastori_clear_anchor(s.m, 12);
    /* both ends of an edge anchored twice as far apart as its length */
    e = 0;
    elastori_edge_info(s.m, e, &u, &v, NULL, NULL, NULL);
    elastori_get_positions(s.m, x);
    for (i = 0; i < 3; ++i) a[i] = x[3 * u + i] + 1.0f * (x[3 * v + i] - x[3 * u + i]) * 2;
    elastori_set_anchor(s.m, u, x + 3 * u);
    elastori_set_anchor(s.m, v, a);
    elastori_step(s.m, NULL, &info);
    CHECK_EQ_INT(info.status, ELASTORI_STATUS_INFEASIBLE);
    elastori_get_positions(s.m, y);
    for (i = 0; i < 75; ++i) CHECK(y[i] == y[i] && fabs(y[i]) < 100);
    CHECK(info.anchor_residual > 0.1);
    scene_free(&s);
}

/* --- invariances ------------------------------------------------------------------------- */

static void edit_scale(elastori_model_desc *d, void *ctx) {
    double k = *(double *)ctx;
    int i;
    for (i = 0; i < 3 * d->vertex_count; ++i) ((real *)d->coords)[i] = (real)(d->coords[i] * k + (i % 3 == 0 ? 7 * k : 0));
}

static void test_scale_invariance(void) {
    double scales[3] = {1e-6, 1.0, 1e6};
    real ref[75];
    int ref_iters = -1, si;
    double ref_eq = 0;
    for (si = 0; si < 3; ++si) {
        scene s;
        elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 4, 4);
        double k = scales[si], worst = 0;
        int sup[6], iters = 0, i;
        real x[75];
        elastori_info info;
        scene_make(&s, &p, edit_scale, &k);
        grid_supports_even(s.m, 4, 4, 6, sup);
        drag_frames(s.m, sup[0], 0, 0, 0.4 * k, 5, &iters, &info);
        drag_frames(s.m, 12, 0.1 * k, 0, 0.2 * k, 5, &iters, &info);
        elastori_get_positions(s.m, x);
        for (i = 0; i < 75; ++i) x[i] = (real)(x[i] / k - (i % 3 == 0 ? 7 : 0));
        if (si == 0) { memcpy(ref, x, sizeof ref); ref_iters = iters; ref_eq = info.equilibrium_residual; }
        for (i = 0; i < 75; ++i) if (fabs(x[i] - ref[i]) > worst) worst = fabs(x[i] - ref[i]);
        printf("    scale %.0e: %d Newton iterations, eq %.1e, len %.1e, shape difference %.1e\n", k, iters,
               info.equilibrium_residual, info.length_residual, worst);
        CHECK_LE(worst, TOL_SHAPE);
        CHECK_EQ_INT(iters, ref_iters);
        CHECK_LE(info.equilibrium_residual, TOL_EQ);
        CHECK_LE(info.length_residual, TOL_LEN);
        CHECK_LE(fabs(log10(info.equilibrium_residual + 1e-17) - log10(ref_eq + 1e-17)), 2.0);
        scene_free(&s);
    }
}

/* Paper Fig. 3, splitting: a bending edge split into two collinear pieces carries the same
   moment (the same energy and the same forces on the wings). Scaling: the same energy. */
static void split_model(int split, double fold_deg, double scale, double *energy, real *fwing) {
    /* diamond a=(0,0) b=(2,0) c=(0.7,1) d=(1.2,-0.8); split: m = (0.6, 0) on the edge */
    real X[15];
    int tris[12], nv = split ? 5 : 4, i, nt = split ? 4 : 2, rows;
    elastori_model_desc d;
    elastori_model *m;
    elastori_error err;
    double ang = fold_deg * 3.14159265358979323846 / 180 / 2;
    real *r;
    memset(&d, 0, sizeof d);
    X[0] = 0; X[1] = 0; X[2] = 0;
    X[3] = 2; X[4] = 0; X[5] = 0;
    X[6] = 0.7f; X[7] = (real)cos(ang); X[8] = (real)sin(ang);      /* valley: wings up */
    X[9] = 1.2f; X[10] = (real)(-0.8 * cos(ang)); X[11] = (real)(0.8 * sin(ang));
    X[12] = 0.6f; X[13] = 0; X[14] = 0;
    for (i = 0; i < 15; ++i) X[i] = (real)(X[i] * scale);
    if (!split) { int t[6] = {0, 1, 2, 1, 0, 3}; memcpy(tris, t, sizeof t); }
    else { int t[12] = {0, 4, 2, 4, 1, 2, 4, 0, 3, 1, 4, 3}; memcpy(tris, t, sizeof t); }
    d.vertex_count = nv; d.dim = 3; d.coords = X; d.face_count = nt; d.face_vertices = tris;
    d.crease_stiffness = 1; /* input triangles: interior sides are creases; give them k = 1 */
    if (elastori_model_create(&d, NULL, &m, &err) != ELASTORI_OK) { printf("    %s\n", err.message); CHECK(0); return; }
    /* the rest geometry is the folded one (lengths and heights are the same as flat); the
       rest angle is set to 0 (by default it would be the folded angle), so the fold carries a moment */
    for (i = 0; i < elastori_edge_count(m); ++i) elastori_set_rest_angle(m, i, 0);
    *energy = elastori_bending_energy(m);
    rows = elastori_equation_count(m);
    r = (real *)malloc(sizeof(real) * rows);
    elastori_residual(m, NULL, r);
    /* internal forces at the wings c (vertex 2) and d (vertex 3): rows 6..11 (no supports) */
    for (i = 0; i < 6; ++i) fwing[i] = r[6 + i];
    free(r);
    elastori_model_destroy(m);
}

static void test_splitting_and_scaling_consistency(void) {
    double e1, e2, e3;
    real f1[6], f2[6], f3[6];
    int i;
    split_model(0, 30, 1, &e1, f1);
    split_model(1, 30, 1, &e2, f2);
    split_model(0, 30, 1e4, &e3, f3);
    printf("    energy whole %.15g, split %.15g, scaled 1e4 %.15g\n", e1, e2, e3);
    CHECK(e1 > 1e-3);
    CHECK_LE(fabs(e1 - e2) / e1, TOL_REL);
    CHECK_LE(fabs(e1 - e3) / e1, TOL_REL * 10);
    /* forces at the wings in internal units (mean edge length differs between the meshes:
       compare the ratio of the two wing forces, which is mesh independent) */
    for (i = 0; i < 3; ++i) {
        double s1 = f1[i] / vnorm(f1, 3), s2 = f2[i] / vnorm(f2, 3);
        CHECK_NEAR(s1, s2, TOL_REL);
    }
    CHECK_NEAR(vnorm(f1, 3) / vnorm(f1 + 3, 3), vnorm(f2, 3) / vnorm(f2 + 3, 3), TOL_REL);
}

/* --- rigid origami: the Miura fold-angle relation (docs/DESIGN.md section 9) --------------- */

static void test_rigid_miura_relation(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 4, 4);
    double g = 60 * 3.14159265358979323846 / 180, worst = 0;
    real *ang;
    int frame, e, u, v;
    elastori_info info;
    p.tilt_deg = 45;
    scene_make(&s, &p, edit_rigid, NULL);
    ang = (real *)malloc(sizeof(real) * elastori_edge_count(s.m));
    /* at t = 45, g = 60: zig-zag creases 90, straight creases 53.130102 degrees */
    elastori_get_fold_angles(s.m, ang);
    e = elastori_find_edge(s.m, 6, 7);  /* (1,1)-(2,1): along the zig-zag */
    CHECK_NEAR(fabs(ang[e]), 90, TOL_REL * 1000);
    e = elastori_find_edge(s.m, 7, 12); /* (2,1)-(2,2): along the straight line */
    CHECK_NEAR(fabs(ang[e]), 53.130102354156, TOL_REL * 1000);
    for (frame = 0; frame < 4; ++frame) {
        real x[75], t[3];
        elastori_get_positions(s.m, x);
        t[0] = x[3 * 24] + 0.3f; t[1] = x[3 * 24 + 1] + 0.3f; t[2] = x[3 * 24 + 2];
        elastori_set_drag(s.m, 24, t);
        elastori_step(s.m, NULL, &info);
        CHECK_EQ_INT(info.status, ELASTORI_STATUS_CONVERGED);
    }
    elastori_get_fold_angles(s.m, ang);
    for (e = 0; e < elastori_edge_count(s.m); ++e) {
        int i0, j0, i1, j1;
        elastori_edge_kind kind;
        elastori_edge_info(s.m, e, &u, &v, &kind, NULL, NULL);
        if (kind != ELASTORI_EDGE_CREASE) continue;
        i0 = u % 5; j0 = u / 5; i1 = v % 5; j1 = v / 5;
        if (j0 == j1 && j0 > 0 && j0 < 4) {
            /* zig-zag crease between columns i0 and i1; the straight crease at column max(i) */
            int col = i0 > i1 ? i0 : i1, e2 = elastori_find_edge(s.m, j0 * 5 + col, (j0 + 1) * 5 + col);
            if (col == 0 || col == 4 || e2 < 0) continue;
            {
                double rb = fabs(ang[e]) * 3.14159265358979323846 / 180, ra = fabs(ang[e2]) * 3.14159265358979323846 / 180;
                double err = fabs(tan(ra / 2) - cos(g) * tan(rb / 2));
                if (err > worst) worst = err;
            }
        }
    }
    {
        e = elastori_find_edge(s.m, 6, 7);
        printf("    after the drag: zig-zag %.6f deg, relation error %.2e\n", fabs(ang[e]), worst);
        CHECK(fabs(fabs(ang[e]) - 90) > 5); /* it really moved */
    }
    CHECK_LE(worst, TOL_REL * 1000);
    CHECK_LE(info.rigid_residual, TOL_LEN);
    free(ang);
    scene_free(&s);
}

/* --- the dense back-end ------------------------------------------------------------------ */

/* Projection: C d = 0, idempotent, symmetric; Newton step: minimum norm and least squares,
   also when the rows are dependent and the right-hand side inconsistent. */
static void test_dense_projection_and_min_norm(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 3, 5);
    int n, rows, i;
    real *C, *a, *b, *pa, *pb, *ppa, *Ca, *dz, *r, *res;
    double cnorm;
    scene_make(&s, &p, NULL, NULL); /* no supports: rows are dependent (nullity 7) */
    n = elastori_unknown_count(s.m); rows = elastori_equation_count(s.m);
    C = (real *)malloc(sizeof(real) * (size_t)n * rows);
    a = (real *)malloc(sizeof(real) * n); b = (real *)malloc(sizeof(real) * n);
    pa = (real *)malloc(sizeof(real) * n); pb = (real *)malloc(sizeof(real) * n); ppa = (real *)malloc(sizeof(real) * n);
    dz = (real *)malloc(sizeof(real) * n);
    Ca = (real *)malloc(sizeof(real) * rows); r = (real *)malloc(sizeof(real) * rows); res = (real *)malloc(sizeof(real) * rows);
    /* move off the manifold so that the residual is non-zero and (generically) inconsistent */
    elastori_get_z(s.m, a);
    for (i = 0; i < n; ++i) a[i] += 0.01 * rnd();
    elastori_set_z(s.m, a);
    elastori_jacobian_dense(s.m, NULL, C);
    cnorm = vmaxabs(C, n * rows);
    for (i = 0; i < n; ++i) { a[i] = rnd(); b[i] = rnd(); }
    elastori_project(s.m, NULL, a, pa);
    elastori_project(s.m, NULL, b, pb);
    elastori_project(s.m, NULL, pa, ppa);
    matvec(C, rows, n, pa, Ca);
    CHECK_LE(vnorm(Ca, rows) / (cnorm * vnorm(a, n)), TOL_ALG);
    for (i = 0; i < n; ++i) ppa[i] -= pa[i];
    CHECK_LE(vnorm(ppa, n) / vnorm(pa, n), TOL_ALG);
    CHECK_LE(fabs(vdot(pa, b, n) - vdot(a, pb, n)) / (vnorm(a, n) * vnorm(b, n)), TOL_ALG);
    /* minimum-norm least squares on a random (inconsistent) right-hand side: dz is orthogonal
       to the null space and C^T (C dz + r) = 0. (The residual itself is always consistent here:
       global equilibrium holds identically.) */
    for (i = 0; i < rows; ++i) r[i] = rnd();
    for (i = 0; i < rows; ++i) res[i] = -r[i];
    elastori_solve_min_norm(s.m, NULL, res, dz);
    CHECK_LE(fabs(vdot(dz, pa, n)) / (vnorm(dz, n) * vnorm(pa, n)), TOL_ALG * 10);
    matvec(C, rows, n, dz, res);
    for (i = 0; i < rows; ++i) res[i] += r[i];
    {
        double g = 0, gmax = 0;
        int j;
        for (j = 0; j < n; ++j) {
            double t = 0;
            for (i = 0; i < rows; ++i) t += C[(size_t)j * rows + i] * res[i];
            if (fabs(t) > gmax) gmax = fabs(t);
        }
        g = gmax / (cnorm * vnorm(r, rows));
        printf("    |C^T (C dz + r)| / (|C| |r|) = %.2e, inconsistent part |C dz + r| / |r| = %.2e\n", g,
               vnorm(res, rows) / vnorm(r, rows));
        CHECK_LE(g, TOL_LS); /* backward stable: of order eps cond(C) */
        CHECK(vnorm(res, rows) / vnorm(r, rows) > 1e-6); /* the right-hand side really was inconsistent */
    }
    free(C); free(a); free(b); free(pa); free(pb); free(ppa); free(dz); free(Ca); free(r); free(res);
    scene_free(&s);
}

/* The blocked, unpivoted QR (kept when cond(C) is well below 1 / rank_tolerance) and the
   pivoted QR give the same minimum-norm step and projection; a dependent row is deferred by
   the blocked QR to the same rank, an ill-conditioned one is left to the pivoted QR, which
   decides the rank (white box: the factorizations are called directly). */
static void test_dense_blocked_qr(void) {
    scene s;
    elastori_model *m;
    int n, rows, i, k, dep, rank[3];
    elastori__r *rhs, *x[3], *d0, *d[2], *b;
    /* tol: a rank tolerance at which this C is well-conditioned in both precisions; the
       dependent row is judged at the precision's default rank tolerance */
    const elastori__r tol = (elastori__r)1e-10, tol_rank = (elastori__r)(sizeof(real) == 4 ? 1e-5 : 1e-10);
    const double agree = sizeof(real) == 4 ? 1e-3 : 1e-10; /* eps cond(C), cond ~1e4-1e5 */
    make_generic_miura(&s, 6, 6);
    m = s.m;
    n = m->n; rows = elastori__rows(m);
    CHECK(rows >= 2 * ELASTORI__QR_NB && rows <= n); /* a few panels and a partial one */
    rhs = (elastori__r *)malloc(sizeof *rhs * (size_t)rows); b = (elastori__r *)malloc(sizeof *b * (size_t)rows);
    d0 = (elastori__r *)malloc(sizeof *d0 * (size_t)n);
    for (k = 0; k < 2; ++k) {
        x[k] = (elastori__r *)malloc(sizeof *x[k] * (size_t)n);
        d[k] = (elastori__r *)malloc(sizeof *d[k] * (size_t)n);
    }
    x[2] = (elastori__r *)malloc(sizeof *x[2] * (size_t)n);
    for (i = 0; i < rows; ++i) rhs[i] = (elastori__r)rnd();
    for (i = 0; i < n; ++i) d0[i] = (elastori__r)rnd();
    elastori__jacobian_blocks(m, m->z);
    for (k = 0; k < 2; ++k) {
        elastori__dense_from_blocks(m, m->qr.CT, m->qr.perm);
        rank[k] = k ? elastori__qr_factor(m, rows, tol) : elastori__qr_factor_blocked(m, rows, tol);
        memcpy(b, rhs, sizeof *b * (size_t)rows);
        elastori__dense_min_norm(m, b, x[k]);
        elastori__dense_project(m, d0, d[k]);
    }
    CHECK_EQ_INT(rank[0], rows);
    CHECK_EQ_INT(rank[1], rows);
    {
        double ex = 0, ed = 0;
        for (i = 0; i < n; ++i) {
            ex += (double)(x[0][i] - x[1][i]) * (x[0][i] - x[1][i]);
            ed += (double)(d[0][i] - d[1][i]) * (d[0][i] - d[1][i]);
        }
        ex = sqrt(ex) / vnorm(x[1], n); ed = sqrt(ed) / vnorm(d[1], n);
        printf("    blocked against pivoted QR (Miura 6x6, %d x %d): step %.1e, projection %.1e\n", n, rows, ex, ed);
        CHECK_LE(ex, agree);
        CHECK_LE(ed, agree);
    }
    /* row 5 of C made a copy of row 0, then row rows - 3 (in the last, partial panel): the
       blocked QR defers it and finds rank rows - 1 at level-3 speed; the pivoted QR, with
       panels and column by column (no panel workspace), finds the same rank and step */
    for (dep = 5; dep < rows; dep = dep == 5 ? rows - 3 : rows) {
        for (k = 0; k < 3; ++k) {
            elastori__r *panels = m->qr.blk;
            if (k == 2) m->qr.blk = NULL;
            elastori__dense_from_blocks(m, m->qr.CT, m->qr.perm);
            memcpy(m->qr.CT + (size_t)dep * (size_t)n, m->qr.CT, sizeof(elastori__r) * (size_t)n);
            rank[k] = k ? elastori__qr_factor(m, rows, tol_rank) : elastori__qr_factor_blocked(m, rows, tol_rank);
            memcpy(b, rhs, sizeof *b * (size_t)rows);
            elastori__dense_min_norm(m, b, x[k]);
            m->qr.blk = panels;
        }
        /* in float the rank tolerance 1e-5 is within ten of 1 / cond(C) (~1e4-1e5): no gap, so
           the blocked QR leaves the decision to the pivoted one */
        CHECK_EQ_INT(rank[0], sizeof(real) == 4 ? -1 : rows - 1);
        CHECK_EQ_INT(rank[1], rows - 1);
        CHECK_EQ_INT(rank[2], rows - 1);
        if (rank[0] > 0) {
            double e[2] = {0, 0};
            for (i = 0; i < n; ++i) {
                e[0] += (double)(x[0][i] - x[1][i]) * (x[0][i] - x[1][i]);
                e[1] += (double)(x[2][i] - x[1][i]) * (x[2][i] - x[1][i]);
            }
            e[0] = sqrt(e[0]) / vnorm(x[1], n); e[1] = sqrt(e[1]) / vnorm(x[1], n);
            printf("    dependent row %d (rank %d of %d): blocked with deferral against pivoted QR, step %.1e; column by column %.1e\n",
                   dep, rank[1], rows, e[0], e[1]);
            CHECK_LE(e[0], agree);
            CHECK_LE(e[1], agree);
        }
    }
    /* row 5 scaled so that its distance to the others' span is 3 rank_tolerance |C|_max: full
       rank at that tolerance, but only just. The blocked QR defers it (within sqrt(tol) of
       dependence) and the pivoted QR of the deferred rest keeps it: the rank and the step of
       the pivoted QR alone. The distance is the last |R_kk| with row 5 moved last. */
    {
        elastori__r *last = m->qr.CT + (size_t)(rows - 1) * (size_t)n, dist, cmax = 0, sc = 1;
        double ex = 0;
        elastori__dense_from_blocks(m, m->qr.CT, m->qr.perm);
        for (i = 0; i < n; ++i) {
            elastori__r t = last[i];
            last[i] = m->qr.CT[(size_t)5 * (size_t)n + (size_t)i];
            m->qr.CT[(size_t)5 * (size_t)n + (size_t)i] = t;
        }
        CHECK_EQ_INT(elastori__qr_factor(m, rows, 0), rows);
        dist = (elastori__r)fabs((double)last[rows - 1]);
        elastori__dense_from_blocks(m, m->qr.CT, m->qr.perm);
        for (k = 0; k < rows; ++k) { elastori__r c = (elastori__r)vnorm(m->qr.CT + (size_t)k * (size_t)n, n); if (c > cmax) cmax = c; }
        sc = 3 * tol * cmax / dist;
        for (k = 0; k < 2; ++k) {
            elastori__dense_from_blocks(m, m->qr.CT, m->qr.perm);
            for (i = 0; i < n; ++i) m->qr.CT[(size_t)5 * (size_t)n + (size_t)i] *= sc;
            rank[k] = k ? elastori__qr_factor(m, rows, tol) : elastori__qr_factor_blocked(m, rows, tol);
            memcpy(b, rhs, sizeof *b * (size_t)rows);
            elastori__dense_min_norm(m, b, x[k]);
        }
        for (i = 0; i < n; ++i) ex += (double)(x[0][i] - x[1][i]) * (x[0][i] - x[1][i]);
        ex = sqrt(ex) / vnorm(x[1], n);
        printf("    row 5 scaled by %.1e (distance to the others 3e-10 |C|_max): rank %d / %d, blocked against pivoted step %.1e\n",
               (double)sc, rank[0], rank[1], ex);
        CHECK_EQ_INT(rank[0], rows);
        CHECK_EQ_INT(rank[1], rows);
        CHECK_LE(ex, agree);
    }
    free(rhs); free(b); free(d0);
    for (k = 0; k < 2; ++k) { free(x[k]); free(d[k]); }
    free(x[2]);
    scene_free(&s);
}

/* --- fold angles ------------------------------------------------------------------------- */

static void test_fold_angles_extremes(void) {
    real X[12] = {0, 0, 0, 1, 0, 0, 0.5f, 1, 0, 0.5f, -1, 0};
    int t[6] = {0, 1, 2, 1, 0, 3};
    double deg[6] = {1e-7, 30, 179.9, 180.1, 190, -179.95};
    elastori_model_desc d;
    elastori_model *m;
    elastori_error err;
    int i, e;
    memset(&d, 0, sizeof d);
    d.vertex_count = 4; d.dim = 3; d.coords = X; d.face_count = 2; d.face_vertices = t; d.crease_stiffness = 1;
    CHECK_EQ_INT(elastori_model_create(&d, NULL, &m, &err), ELASTORI_OK);
    e = elastori_find_edge(m, 0, 1);
    for (i = 0; i < 6; ++i) {
        /* a valley of angle A: each wing rises by A/2 */
        double h = deg[i] * 3.14159265358979323846 / 360;
        real P[12] = {0, 0, 0, 1, 0, 0, 0.5f, 0, 0, 0.5f, 0, 0}, ang[5];
        P[7] = (real)cos(h); P[8] = (real)sin(h); P[10] = (real)(-cos(h)); P[11] = (real)sin(h);
        elastori_set_positions(m, P);
        elastori_get_fold_angles(m, ang);
        /* -179.95 reached from 190 continues past 180 (unwrapped): 180.05 */
        CHECK_NEAR(ang[e], i == 5 ? 180.05 : deg[i], fabs(deg[i]) * TOL_REL * 1000 + 1e-12);
    }
    elastori_model_destroy(m);
}

/* The triplet export equals the dense Jacobian entry for entry. */
static void test_jacobian_triplets(void) {
    scene s;
    int n, rows, cnt, i, *ri, *ci;
    real *C, *v, *D;
    double worst = 0;
    make_generic_miura(&s, 3, 3);
    n = elastori_unknown_count(s.m); rows = elastori_equation_count(s.m);
    cnt = elastori_jacobian_triplets(s.m, NULL, NULL, NULL, NULL, 0);
    ri = (int *)malloc(sizeof(int) * (size_t)cnt);
    ci = (int *)malloc(sizeof(int) * (size_t)cnt);
    v = (real *)malloc(sizeof(real) * (size_t)cnt);
    C = (real *)calloc((size_t)n * rows, sizeof(real)); D = (real *)malloc(sizeof(real) * (size_t)n * rows);
    CHECK_EQ_INT(elastori_jacobian_triplets(s.m, NULL, ri, ci, v, cnt), cnt);
    for (i = 0; i < cnt; ++i) { CHECK(ri[i] >= 0 && ri[i] < rows && ci[i] >= 0 && ci[i] < n); C[(size_t)ci[i] * rows + ri[i]] += v[i]; }
    elastori_jacobian_dense(s.m, NULL, D);
    for (i = 0; i < n * rows; ++i) if (fabs(C[i] - D[i]) > worst) worst = fabs(C[i] - D[i]);
    printf("    %d non-zeros, max difference to the dense Jacobian %.1e\n", cnt, worst);
    CHECK(worst == 0);
    free(ri); free(ci); free(v); free(C); free(D);
    scene_free(&s);
}

/* The inertia behind elastori_stability: Bunch-Kaufman LDL^T's negative pivots equal the
   negative eigenvalues of A = Q diag(lambda) Q^T (Q a product of Householder reflections),
   also with a 2x2 pivot forced by a zero diagonal and with eigenvalues of both signs close to
   zero (above the zero tolerance). */
static void test_inertia_counts(void) {
    enum { N = 24 };
    static real A[N * N], Q[N * N];
    int trial, bad = 0;
    for (trial = 0; trial < 60; ++trial) {
        double lam[N];
        int i, j, k, negs = 0, got;
        for (i = 0; i < N * N; ++i) Q[i] = 0;
        for (i = 0; i < N; ++i) Q[i * N + i] = 1;
        for (k = 0; k < 4; ++k) {
            double v[N], nn = 0;
            for (i = 0; i < N; ++i) { v[i] = rnd() - 0.5; nn += v[i] * v[i]; }
            for (j = 0; j < N; ++j) {
                double d = 0;
                for (i = 0; i < N; ++i) d += v[i] * Q[i * N + j];
                for (i = 0; i < N; ++i) Q[i * N + j] -= (real)(2 * v[i] * d / nn);
            }
        }
        for (i = 0; i < N; ++i) {
            lam[i] = (rnd() < 0.5 ? -1 : 1) * (0.05 + rnd());
            if (trial % 3 == 0 && i < 3) lam[i] = (i % 2 ? -1 : 1) * 1e-3; /* small, of both signs */
            negs += lam[i] < 0;
        }
        for (i = 0; i < N; ++i)
            for (j = 0; j < N; ++j) {
                double sum = 0;
                for (k = 0; k < N; ++k) sum += Q[i * N + k] * lam[k] * Q[j * N + k];
                A[i * N + j] = (real)sum;
            }
        if (trial == 1) { /* a zero diagonal with a large off-diagonal: the 2x2 pivot, eigenvalues +-1 */
            for (i = 0; i < N * N; ++i) A[i] = 0;
            for (i = 0; i < N; i += 2) { A[i * N + i + 1] = A[(i + 1) * N + i] = 1; }
            negs = N / 2;
        }
        got = elastori__negative_pivots(A, N, (real)(100 * ELASTORI__EPS));
        if (got != negs) { bad++; printf("    trial %d: %d negative pivots, %d negative eigenvalues\n", trial, got, negs); }
    }
    CHECK_EQ_INT(bad, 0);
}

/* The second-order start of a fold off the flat sheet (docs/DESIGN.md, folding): a flat Miura
   3x3 (16 vertices, 4 interior) with random rest angles, once with bending and once with rigid
   diagonals. The self-stresses of the flat bars number the interior vertices (E - (2V - 3)); the
   augmented Lagrangian's gradient and Hessian match central differences of its value; at the
   shape it finds the constraints hold and the Lagrangian is stationary; and the start is a
   second-order one: the largest residual row of the state it builds shrinks about fourfold
   when the rest angles halve, where the flat sheet's own shrinks twofold. */
static void rigid_diagonals(elastori_model_desc *d, void *ctx) { (void)ctx; d->diagonal_kind = ELASTORI_EDGE_RIGID; }

static double flat_start_residual(elastori_model *m, const real *theta, double s, int predict) {
    elastori__flat_start fs;
    int e, rows;
    double big = 0;
    for (e = 0; e < m->ne; ++e) m->edge_rest[e] = (elastori__r)(s * theta[e]);
    memset(m->z + 3 * m->nv, 0, (size_t)(m->n - 3 * m->nv) * sizeof(elastori__r));
    if (predict) {
        CHECK(elastori__flat_start_setup(m, &fs) && elastori__flat_start_shape(m, &fs));
        elastori__flat_start_state(m, &fs);
    }
    rows = elastori__rows(m);
    elastori__residual_at(m, m->z, m->r, m->d0);
    for (e = 0; e < rows; ++e) if (fabs((double)m->r[e]) > big) big = fabs((double)m->r[e]);
    return big;
}

static void test_flat_start(void) {
    int pass;
    for (pass = 0; pass < 2; ++pass) {
        scene sc;
        elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 3, 3);
        elastori__flat_start fs;
        elastori_model *m;
        static real theta[256], z0[1024];
        static double g0[64], H0[64 * 64];
        /* (float: the start is as accurate as its rounding, about 1e-5 of the shape, so the ratios
           are measured at larger angles, where the O(s^2) residual is well above that) */
        double s1 = sizeof(real) == 4 ? 0.4 : 0.1;
        double gerr = 0, herr = 0, gbig = 0, hbig = 0, h = sizeof(real) == 4 ? 3e-3 : 1e-6, mu = 3, stat = 0, viol = 0, r1, r2, f1, f2;
        int e, i, j, k, nf, interior = 4;
        p.flat = 1;
        CHECK(scene_make(&sc, &p, pass ? rigid_diagonals : NULL, NULL));
        m = sc.m;
        CHECK(m->fs != NULL);
        for (e = 0; e < m->ne; ++e) {
            if (m->edge_kind[e] == ELASTORI_EDGE_CREASE) elastori_set_stiffness(m, e, 1);
            theta[e] = m->edge_kind[e] == ELASTORI_EDGE_BOUNDARY ? 0 : (real)(0.6 * (rnd() - 0.5));
            if (m->edge_kind[e] == ELASTORI_EDGE_RIGID) theta[e] = 0;
            m->edge_rest[e] = theta[e];
        }
        memcpy(z0, m->z, sizeof(real) * (size_t)m->n);
        CHECK(elastori__flat_start_setup(m, &fs));
        CHECK_EQ_INT(fs.nw, m->ne - (2 * m->nv - 3));
        CHECK_EQ_INT(fs.nw, interior);
        nf = fs.nf;
        fs.held = 1; /* no pin of the rigid motions: it is not part of the value */
        for (i = 0; i < nf; ++i) fs.y[i] = (elastori__r)(rnd() - 0.5);
        for (k = 0; k < fs.nw; ++k) fs.lam[k] = (elastori__r)(rnd() - 0.5);
        for (k = 0; k < m->nrigid; ++k) fs.nu[k] = (elastori__r)(rnd() - 0.5);
        elastori__flat_start_eval(m, &fs, fs.y);
        elastori__flat_start_derivatives(m, &fs, fs.y, (elastori__r)mu);
        for (i = 0; i < nf; ++i) { g0[i] = fs.g[i]; for (j = i; j < nf; ++j) H0[i * nf + j] = fs.H[(size_t)i * (size_t)nf + (size_t)j]; }
        for (i = 0; i < nf; ++i) {
            double lp, lm, yi = fs.y[i];
            static double gp[64];
            fs.y[i] = (elastori__r)(yi + h); lp = elastori__flat_start_merit(m, &fs, fs.y, (elastori__r)mu);
            elastori__flat_start_eval(m, &fs, fs.y); elastori__flat_start_derivatives(m, &fs, fs.y, (elastori__r)mu);
            for (j = 0; j < nf; ++j) gp[j] = fs.g[j];
            fs.y[i] = (elastori__r)(yi - h); lm = elastori__flat_start_merit(m, &fs, fs.y, (elastori__r)mu);
            elastori__flat_start_eval(m, &fs, fs.y); elastori__flat_start_derivatives(m, &fs, fs.y, (elastori__r)mu);
            fs.y[i] = (elastori__r)yi;
            if (fabs((lp - lm) / (2 * h) - g0[i]) > gerr) gerr = fabs((lp - lm) / (2 * h) - g0[i]);
            if (fabs(g0[i]) > gbig) gbig = fabs(g0[i]);
            for (j = 0; j < nf; ++j) {
                double fd = (gp[j] - fs.g[j]) / (2 * h), an = H0[(i < j ? i : j) * nf + (i < j ? j : i)];
                if (fabs(fd - an) > herr) herr = fabs(fd - an);
                if (fabs(an) > hbig) hbig = fabs(an);
            }
        }
        printf("    %s diagonals: %d self-stresses, gradient error %.1e of %.1e, Hessian error %.1e of %.1e\n", pass ? "rigid" : "bending",
               fs.nw, gerr, gbig, herr, hbig);
        CHECK_LE(gerr, (sizeof(real) == 4 ? 1e-2 : 1e-7) * gbig);
        CHECK_LE(herr, (sizeof(real) == 4 ? 1e-2 : 1e-6) * hbig);
        /* the shape: constraints hold, grad f + A^T lambda + B_rigid^T nu = 0 */
        CHECK(elastori__flat_start_setup(m, &fs) && elastori__flat_start_shape(m, &fs));
        fs.held = 1;
        elastori__flat_start_eval(m, &fs, fs.y);
        for (k = 0; k < fs.nw; ++k) if (fabs((double)fs.c[k]) > viol) viol = fabs((double)fs.c[k]);
        for (k = 0; k < m->nrigid; ++k) if (fabs((double)fs.cr[k]) > viol) viol = fabs((double)fs.cr[k]);
        elastori__flat_start_derivatives(m, &fs, fs.y, 0);
        for (i = 0; i < nf; ++i) if (fabs((double)fs.g[i]) > stat) stat = fabs((double)fs.g[i]);
        printf("    shape: constraints %.1e, Lagrangian gradient %.1e\n", viol, stat);
        CHECK_LE(viol, sizeof(real) == 4 ? 1e-4 : 1e-11);
        CHECK_LE(stat, (sizeof(real) == 4 ? 1e-4 : 1e-10) * gbig);
        /* second order: residual of the start against the flat sheet's, at s and s / 2 */
        memcpy(m->z, z0, sizeof(real) * (size_t)m->n); elastori__accept_angles(m);
        f1 = flat_start_residual(m, theta, s1, 0);
        f2 = flat_start_residual(m, theta, s1 / 2, 0);
        r1 = flat_start_residual(m, theta, s1, 1);
        memcpy(m->z, z0, sizeof(real) * (size_t)m->n); elastori__accept_angles(m);
        r2 = flat_start_residual(m, theta, s1 / 2, 1);
        memcpy(m->z, z0, sizeof(real) * (size_t)m->n); elastori__accept_angles(m);
        printf("    largest residual row, rest angles x %g / x %g: flat %.2e / %.2e (ratio %.2f), start %.2e / %.2e (ratio %.2f)\n", s1,
               s1 / 2, f1, f2, f1 / f2, r1, r2, r1 / r2);
        CHECK_NEAR(f1 / f2, 2, 0.2);
        CHECK(r1 / r2 > 3.5);
        CHECK(r1 < 0.2 * f1);
        scene_free(&sc);
    }
}

int main(void) {
    printf("elastori core tests (%s)\n", sizeof(real) == 4 ? "float" : "double");
    RUN(test_bending_forces_are_energy_gradient);
    RUN(test_jacobian_matches_finite_differences);
    RUN(test_jacobian_rigid_hinges);
    RUN(test_null_space_matches_finite_differences);
    RUN(test_counts_miura);
    RUN(test_counts_eggbox);
    RUN(test_counts_bar_framework);
    RUN(test_drags_reach_equilibrium);
    RUN(test_drag_moves_vertex);
    RUN(test_drag_step_length);
    RUN(test_anchors);
    RUN(test_scale_invariance);
    RUN(test_splitting_and_scaling_consistency);
    RUN(test_rigid_miura_relation);
    RUN(test_dense_projection_and_min_norm);
    RUN(test_dense_blocked_qr);
    RUN(test_fold_angles_extremes);
    RUN(test_jacobian_triplets);
    RUN(test_inertia_counts);
    RUN(test_flat_start);
    return HARNESS_REPORT();
}
