/* The numerics at their extremes. Each case either converges or returns a documented status
   with a finite state: never NaN or Inf in an output, never "converged" above the tolerance.
   Prints one table row per case (the README's table of what each case reaches). */
#define ELASTORI_IMPLEMENTATION
#include "test_util.h"
#include "harness.h"

HARNESS_STATE

#ifdef ELASTORI_FLOAT
#define TOL 2e-5
#else
#define TOL 1e-12
#endif

/* every output finite; a CONVERGED status backed by the residuals, an unfinished one (a limit,
   stalled or undone) near equilibrium (within sqrt(TOL)) */
static void check_honest(elastori_model *m, const elastori_info *info, const char *name) {
    int nv = elastori_vertex_count(m), ne = elastori_edge_count(m), i, finite = 1;
    real *x = (real *)malloc(sizeof(real) * 3 * (size_t)nv), *R = (real *)malloc(sizeof(real) * 3 * (size_t)nv);
    real *w = (real *)malloc(sizeof(real) * (size_t)ne), *a = (real *)malloc(sizeof(real) * (size_t)ne);
    elastori_info now;
    elastori_get_positions(m, x); elastori_get_reactions(m, R); elastori_get_force_densities(m, w); elastori_get_fold_angles(m, a);
    for (i = 0; i < 3 * nv; ++i) finite &= x[i] == x[i] && x[i] - x[i] == 0 && R[i] == R[i] && R[i] - R[i] == 0;
    for (i = 0; i < ne; ++i) finite &= w[i] == w[i] && w[i] - w[i] == 0 && a[i] == a[i] && a[i] - a[i] == 0;
    CHECK(finite);
    elastori_evaluate(m, NULL, &now);
    if (info->status == ELASTORI_STATUS_CONVERGED) {
        CHECK_LE(now.equilibrium_residual, TOL);
        CHECK_LE(now.length_residual, TOL);
    }
    if (status_unfinished(info->status)) { /* every case starts in equilibrium: a frame left far is undone */
        CHECK_LE(now.equilibrium_residual, sqrt(TOL));
        CHECK_LE(now.length_residual, sqrt(TOL));
    }
    printf("    | %-44s | %-12s | %8.1e | %8.1e | %3d |\n", name, elastori_status_string(info->status), (double)now.equilibrium_residual,
           (double)now.length_residual, info->newton_iterations);
    free(x); free(R); free(w); free(a);
}

static double g_crease_k;
static void edit_crease_k(elastori_model_desc *d, void *ctx) { (void)ctx; d->crease_stiffness = (real)g_crease_k; }
static void edit_all_free(elastori_model_desc *d, void *ctx) {
    static real zero[1] = {0};
    (void)ctx; (void)zero;
    d->crease_stiffness = 0;
}
static void edit_sparse(elastori_model_desc *d, void *ctx) { (void)ctx; d->solver = ELASTORI_SOLVER_SPARSE; d->crease_stiffness = 1; }

/* may_spend: float only, a case measured to end above float's tolerance (its status must then
   say so (unfinished), and check_honest holds it to that) */
static void run_drags(elastori_model *m, int m_, int n_, const char *name, int may_spend) {
    int sup[6], it = 0;
    elastori_info info;
    grid_supports_even(m, m_, n_, 6, sup);
    drag_frames(m, sup[0], 0, 0, 0.4, 5, &it, &info);
    drag_frames(m, sup[3], 0.1, 0.1, -0.3, 5, &it, &info);
    info.newton_iterations = it;
    check_honest(m, &info, name);
    if (may_spend && sizeof(real) == 4 && status_unfinished(info.status)) return;
    CHECK_EQ_INT(info.status, ELASTORI_STATUS_CONVERGED);
}

static void test_stiffness_ratios(void) {
    double ratios[5] = {1e-8, 1e-4, 1, 1e4, 1e8};
    int i;
    for (i = 0; i < 5; ++i) {
        scene s;
        elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 4, 4);
        char name[64];
        g_crease_k = ratios[i];
        scene_make(&s, &p, edit_crease_k, NULL);
        snprintf(name, sizeof name, "crease/panel stiffness %.0e", ratios[i]);
        /* float, crease/panel 1e4: measured 8e-5 after 157 Newton iterations (tolerance 2e-5) */
        run_drags(s.m, 4, 4, name, ratios[i] == 1e4);
        scene_free(&s);
    }
    {
        scene s;
        elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 4, 4);
        int e;
        scene_make(&s, &p, edit_all_free, NULL);
        for (e = 0; e < elastori_edge_count(s.m); ++e) elastori_set_stiffness(s.m, e, 0);
        CHECK_EQ_INT(elastori_active_hinge_count(s.m), 0);
        run_drags(s.m, 4, 4, "all hinges free (a bar framework)", 0);
        scene_free(&s);
    }
}

/* fold angles near 180 degrees: a Miura at tilt 89.95 (zig-zag creases 179.9 degrees) */
static void test_near_flat_folded(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 4, 4);
    real *a;
    int e;
    double mx = 0;
    p.tilt_deg = (real)89.95;
    scene_make(&s, &p, NULL, NULL);
    a = (real *)malloc(sizeof(real) * (size_t)elastori_edge_count(s.m));
    elastori_get_fold_angles(s.m, a);
    for (e = 0; e < elastori_edge_count(s.m); ++e) if (fabs(a[e]) > mx) mx = fabs(a[e]);
    CHECK_NEAR(mx, 179.9, sizeof(real) == 8 ? 1e-6 : 1e-2);
    run_drags(s.m, 4, 4, "Miura folded to 179.9 degrees", 0);
    free(a);
    scene_free(&s);
}

/* the flat sheet is a bifurcation point: whatever the drag does there, it is reported honestly */
static void test_flat_sheet(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 4, 4);
    int sup[6], it = 0;
    elastori_info info;
    p.flat = 1;
    scene_make(&s, &p, NULL, NULL);
    grid_supports_even(s.m, 4, 4, 6, sup);
    drag_frames(s.m, 12, 0, 0, 0.5, 6, &it, &info);
    info.newton_iterations = it;
    check_honest(s.m, &info, "flat Miura, centre dragged out of plane");
    scene_free(&s);
}

/* A drag off the flat sheet converges to a singular root (the sheet stays flat in places, C
   singular at the solution), where plain Newton only halves the error along the null direction
   each step: the residual falls by a quarter a step (flat Miura 10x10, supports 0 and 2 raised
   0.2: 17 Newton iterations in the first frame). The doubled step, tried after the first such
   step (float: the second), removes that error; measured in double 6 iterations in the first
   frame on both back-ends, 21 (dense) and 27 (sparse) in the six (-march=native: the sparse
   8 and 27). Asserted: every frame converges, the first within 8, the six within 30 (five a
   frame). */
static void edit_sparse_only(elastori_model_desc *d, void *ctx) { (void)ctx; d->solver = ELASTORI_SOLVER_SPARSE; }
static void test_singular_root_drag(void) {
    int k;
    for (k = 0; k < 2; ++k) {
        scene s;
        elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 10, 10);
        int sup[6], f, converged = 0, first = 0, total = 0;
        elastori_info info;
        real *x;
        p.flat = 1;
        CHECK(scene_make(&s, &p, k ? edit_sparse_only : NULL, NULL));
        grid_supports_even(s.m, 10, 10, 6, sup);
        x = (real *)malloc(sizeof(real) * 3 * (size_t)s.nv);
        for (f = 0; f < 6; ++f) {
            real t[3];
            int j;
            elastori_get_positions(s.m, x);
            for (j = 0; j <= 2; j += 2) {
                t[0] = x[3 * sup[j]]; t[1] = x[3 * sup[j] + 1]; t[2] = x[3 * sup[j] + 2] + (real)0.2;
                elastori_set_drag(s.m, sup[j], t);
            }
            CHECK_EQ_INT(elastori_step(s.m, NULL, &info), ELASTORI_OK);
            converged += info.status == ELASTORI_STATUS_CONVERGED;
            if (f == 0) first = info.newton_iterations;
            total += info.newton_iterations;
        }
        printf("    flat Miura 10x10, two supports raised (%s): %d of 6 frames converged, %d Newton iterations in the first, %d in all\n",
               k ? "sparse" : "dense", converged, first, total);
        CHECK_EQ_INT(converged, 6);
        CHECK_LE(first, 8);
        CHECK_LE(total, 30);
        check_honest(s.m, &info, k ? "flat Miura 10x10, supports raised (sparse)" : "flat Miura 10x10, supports raised");
        free(x);
        scene_free(&s);
    }
}

/* A flat Miura-ori dragged by small steps with the sparse back-end: each of 12 frames moves
   support #0 by `step` along a circle of radius 1 and raises support #3 by 0.6 step. Before the
   flat filter (elastori__sparse_flat_filter) the sparse steps drifted along the sheet's flexes
   and 3 and 7 of 12 frames converged at 10x10, none at 16x16; the dense back-end converges all
   12 at 10x10 in 79 (0.02) and 45 (0.05) Newton iterations. Measured with the filter: every
   frame, 37 / 38 (10x10) and 39 (16x16 by 0.05) Newton iterations in 12 frames, in every build
   (gcc and clang, -march=native or not, sanitized). The 16x16 drags by 0.02 and by 0.2 converge
   in some builds only (2 of 12 frames in others: rounding picks the branch), so they are not
   asserted here (bench/HISTORY-2026-12-25.md). Float (no filter) converges the 10x10 drags as
   it did; its 16x16 drags stop short (1 and 2 of 12 frames), an open limit of float. */
static void flat_small_drag(int n, real step) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, n, n);
    int sup[6], f, converged = 0, total = 0;
    elastori_info info;
    real *x, c0[3];
    char name[64];
    p.flat = 1;
    CHECK(scene_make(&s, &p, edit_sparse_only, NULL));
    grid_supports_even(s.m, n, n, 6, sup);
    x = (real *)malloc(sizeof(real) * 3 * (size_t)s.nv);
    elastori_get_positions(s.m, x);
    c0[0] = x[3 * sup[0]]; c0[1] = x[3 * sup[0] + 1]; c0[2] = x[3 * sup[0] + 2];
    for (f = 0; f < 12; ++f) {
        real t[3], a = (real)(f + 1) * step;
        elastori_get_positions(s.m, x);
        t[0] = c0[0] + (1 - (real)cos(a)); t[1] = c0[1] + (real)sin(a); t[2] = c0[2];
        elastori_set_drag(s.m, sup[0], t);
        t[0] = x[3 * sup[3]]; t[1] = x[3 * sup[3] + 1]; t[2] = x[3 * sup[3] + 2] + (real)0.6 * step;
        elastori_set_drag(s.m, sup[3], t);
        CHECK_EQ_INT(elastori_step(s.m, NULL, &info), ELASTORI_OK);
        converged += info.status == ELASTORI_STATUS_CONVERGED;
        total += info.newton_iterations;
    }
    printf("    flat Miura %dx%d dragged by %.2f a frame (sparse): %d of 12 frames converged, %d Newton iterations\n", n, n, (double)step,
           converged, total);
    CHECK_EQ_INT(converged, 12);
    CHECK_LE(total, 6 * 12); /* the dense back-end's 79 and 45 at 10x10 */
    snprintf(name, sizeof name, "flat Miura %dx%d, small drags (sparse)", n, n);
    check_honest(s.m, &info, name);
    free(x);
    scene_free(&s);
}

static void test_flat_small_drags(void) {
    flat_small_drag(10, (real)0.02);
    flat_small_drag(10, (real)0.05);
#ifdef ELASTORI_FLOAT
    printf("    flat Miura 16x16 by 0.05: not run in float (its frames stop short: an open limit)\n");
#else
    flat_small_drag(16, (real)0.05);
#endif
}

/* sliver triangles: a flat strip of quads of aspect 1e-3 and 1e-6 (height / edge) split into
   slivers, one end pinned, the other lifted. Measured: neither converges in 6 frames (the
   flat strip is also a bifurcation point); the status says so and the state stays finite. The
   drag is feasible (turning the strip about its pinned end keeps every length), so it must not
   be called INFEASIBLE: the 1e-6 strip was, until contradictions were confirmed on C with its
   rows scaled to unit norm (its hinge rows are 1e12 times the others). */
static void test_slivers(void) {
    double aspects[2] = {1e-3, 1e-6};
    int k;
    for (k = 0; k < 2; ++k) {
        real X[3 * 12];
        int F[4 * 5], sizes[5], i;
        elastori_model_desc d;
        elastori_model *m;
        elastori_error err;
        elastori_info info;
        char name[64];
        memset(&d, 0, sizeof d);
        d.solver = ELASTORI_SOLVER_DENSE;
        for (i = 0; i < 6; ++i) {
            X[3 * i] = (real)i; X[3 * i + 1] = 0; X[3 * i + 2] = 0;
            X[3 * (6 + i)] = (real)i; X[3 * (6 + i) + 1] = (real)aspects[k]; X[3 * (6 + i) + 2] = 0;
        }
        for (i = 0; i < 5; ++i) { sizes[i] = 4; F[4 * i] = i; F[4 * i + 1] = i + 1; F[4 * i + 2] = 7 + i; F[4 * i + 3] = 6 + i; }
        d.vertex_count = 12; d.dim = 3; d.coords = X; d.face_count = 5; d.face_sizes = sizes; d.face_vertices = F; d.crease_stiffness = 1;
        snprintf(name, sizeof name, "sliver triangles, height/edge %.0e", aspects[k]);
        if (elastori_model_create(&d, NULL, &m, &err) != ELASTORI_OK) {
            printf("    | %-44s | refused: %s |\n", name, err.message);
            CHECK(sizeof(real) == 4); /* double must take it */
            continue;
        }
        elastori_set_support(m, 0, 1); elastori_set_support(m, 6, 1);
        {
            int it = 0;
            drag_frames(m, 5, 0, 0, 0.5, 6, &it, &info);
            info.newton_iterations = it;
        }
        check_honest(m, &info, name);
        CHECK(info.status != ELASTORI_STATUS_INFEASIBLE);
        elastori_model_destroy(m);
    }
}

/* a drag a million mean edge lengths away: clamped, finite, converged each frame */
static void test_far_drag(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_EGGBOX, 4, 4);
    int it = 0;
    elastori_info info;
    scene_make(&s, &p, NULL, NULL);
    elastori_set_support(s.m, 0, 1); elastori_set_support(s.m, 4, 1); elastori_set_support(s.m, 20, 1); elastori_set_support(s.m, 24, 1);
    drag_frames(s.m, 12, 1e6, -1e6, 1e6, 10, &it, &info);
    info.newton_iterations = it;
    check_honest(s.m, &info, "drag 1e6 edge lengths away (10 frames)");
    CHECK_EQ_INT(info.status, ELASTORI_STATUS_CONVERGED);
    scene_free(&s);
}

static void test_support_counts(void) {
    const char *names[4] = {"no support", "one support", "two supports", "every vertex a support"};
    int c;
    for (c = 0; c < 4; ++c) {
        scene s;
        elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 3, 3);
        int it = 0, v;
        elastori_info info;
        scene_make(&s, &p, NULL, NULL);
        if (c == 1) elastori_set_support(s.m, 0, 1);
        if (c == 2) { elastori_set_support(s.m, 0, 1); elastori_set_support(s.m, 3, 1); }
        if (c == 3) for (v = 0; v < 16; ++v) elastori_set_support(s.m, v, 1);
        drag_frames(s.m, 15, 0, 0, 0.4, 5, &it, &info);
        info.newton_iterations = it;
        check_honest(s.m, &info, names[c]);
        CHECK_EQ_INT(info.status, ELASTORI_STATUS_CONVERGED);
        scene_free(&s);
    }
}

/* a ribbon meshed a hundred times finer than Fig. 9 (2400 segments: triangles of aspect 1/200),
   with the sparse back-end. Measured: it does not converge; the sparse solves stall, and the
   frames say so, unfinished (until the second round they said INFEASIBLE, at a residual of 1e8: a
   wrong label, and a state that ran away). Asserted: finite, not mislabelled, and kept near. */
static void test_fine_ribbon(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_RIBBON, 2400, 0);
    int it = 0;
    elastori_info info;
    if (sizeof(real) == 4) SKIP("float: the sparse back-end is not used for this size in float");
    p.length = 12; p.width = 1;
    scene_make(&s, &p, edit_sparse, NULL);
    elastori_set_support(s.m, 0, 1); elastori_set_support(s.m, 2401, 1);
    drag_frames(s.m, 2400, -0.5, 0, 1.0, 8, &it, &info);
    info.newton_iterations = it;
    check_honest(s.m, &info, "ribbon of 2400 segments (sparse)");
    CHECK(info.status != ELASTORI_STATUS_INFEASIBLE); /* the ribbon can bend: nothing contradicts */
    {
        elastori_info now;
        elastori_evaluate(s.m, NULL, &now);
        CHECK_LE(now.equilibrium_residual, 1); /* the sheet did not run away */
    }
    scene_free(&s);
}

/* the fan of Fig. 8 meshed a hundred times finer (120 rulings x 60 rings: 100 times the panels,
   7261 vertices), with the sparse back-end, from the exact cone of half-angle 60 degrees, pinned
   at the centre and at the arc's ends, the ends anchored: the start of Fig. 8. Measured: the
   equilibrium is nearly singular at this resolution (the dense back-end on the 24 x 12 fan
   stalls at 1.4e-5 too; the 12 x 6 fan converges to 2e-13), and the first frame ends with the
   budget spent at about 1e-1, the state kept (it started far). Asserted: finite, not
   mislabelled, no farther from equilibrium than it started. (Before the supernodal
   factorization this one frame took 292 s; it is ~20 s now.) */
static void test_fine_fan(void) {
    enum { RULINGS = 120, RINGS = 60 };
    const int nv = 1 + RINGS * (RULINGS + 1), outer0 = 1 + (RINGS - 1) * (RULINGS + 1), pins[3] = {0, outer0, outer0 + RULINGS};
    const double alpha = 60 * 3.14159265358979323846 / 180, dtheta = 3.14159265358979323846 / RULINGS;
    const double dphi = acos((cos(dtheta) - cos(alpha) * cos(alpha)) / (sin(alpha) * sin(alpha)));
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_FAN, RULINGS, RINGS);
    elastori_info info, start, now;
    real *x;
    int r, k, finite = 1;
    if (sizeof(real) == 4) SKIP("float: the sparse back-end is not used for this size in float");
    scene_make(&s, &p, edit_sparse, NULL);
    CHECK_EQ_INT(elastori_vertex_count(s.m), nv);
    x = (real *)malloc(sizeof(real) * 3 * (size_t)nv);
    x[0] = x[1] = x[2] = 0;
    for (r = 1; r <= RINGS; ++r)
        for (k = 0; k <= RULINGS; ++k) {
            double rad = (double)r / RINGS, phi = (k - RULINGS / 2.0) * dphi;
            real *q = x + 3 * (1 + (r - 1) * (RULINGS + 1) + k);
            q[0] = (real)(rad * sin(alpha) * cos(phi)); q[1] = (real)(rad * sin(alpha) * sin(phi)); q[2] = (real)(-rad * cos(alpha));
        }
    CHECK_EQ_INT(elastori_set_positions(s.m, x), ELASTORI_OK);
    for (k = 0; k < 3; ++k) elastori_set_support(s.m, pins[k], 1);
    for (k = 1; k < 3; ++k) elastori_set_anchor(s.m, pins[k], x + 3 * pins[k]);
    elastori_evaluate(s.m, NULL, &start);
    elastori_step(s.m, NULL, &info);
    elastori_evaluate(s.m, NULL, &now);
    elastori_get_positions(s.m, x);
    for (k = 0; k < 3 * nv; ++k) finite &= x[k] == x[k] && x[k] - x[k] == 0;
    CHECK(finite);
    CHECK(info.status == ELASTORI_STATUS_CONVERGED || status_unfinished(info.status));
    if (info.status == ELASTORI_STATUS_CONVERGED) CHECK_LE(now.equilibrium_residual, TOL);
    CHECK_LE(now.equilibrium_residual, start.equilibrium_residual);
    printf("    | %-44s | %-12s | %8.1e | %8.1e | %3d |\n", "fan 120 x 60 from the cone (sparse, 1 frame)",
           elastori_status_string(info.status), (double)now.equilibrium_residual, (double)now.length_residual, info.newton_iterations);
    printf("      (it started at equilibrium %.1e, lengths %.1e; %d factorizations, %d refinement steps)\n",
           (double)start.equilibrium_residual, (double)start.length_residual, info.factorizations, info.refinements);
    free(x);
    scene_free(&s);
}

/* A frame cut short by its budget is kept, far from equilibrium as it may be, and the next
   frames go on from there; only a frame that got stuck is undone (the slivers, the ribbon). */
static void test_budget_goes_on(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 4, 4);
    elastori_settings st = elastori_default_settings();
    elastori_info info, now;
    real x0[75], x1[75], t[3];
    int sup[6], f, moved = 0, i;
    scene_make(&s, &p, NULL, NULL);
    grid_supports_even(s.m, 4, 4, 6, sup);
    elastori_get_positions(s.m, x0);
    for (i = 0; i < 3; ++i) t[i] = x0[3 * sup[0] + i];
    t[2] += 4;
    elastori_set_drag(s.m, sup[0], t);
    st.max_newton = 1;
    st.max_step = 2; /* one long step, which one Newton iteration cannot correct */
    elastori_step(s.m, &st, &info);
    elastori_evaluate(s.m, NULL, &now);
    elastori_get_positions(s.m, x1);
    for (i = 0; i < 75; ++i) moved |= x1[i] != x0[i];
    printf("    one Newton iteration for a drag of 4: %s at %.1e, state kept (%d); ", elastori_status_string(info.status),
           (double)now.equilibrium_residual, moved);
    CHECK_EQ_INT(info.status, ELASTORI_STATUS_MAX_NEWTON);
    CHECK(now.equilibrium_residual > sqrt(TOL) || now.length_residual > sqrt(TOL)); /* far: a stuck frame would be undone */
    CHECK(moved);
    elastori_clear_drag(s.m, sup[0]);
    for (f = 0; f < 5 && info.status != ELASTORI_STATUS_CONVERGED; ++f) elastori_step(s.m, NULL, &info);
    printf("converged %d frames later\n", f);
    CHECK_EQ_INT(info.status, ELASTORI_STATUS_CONVERGED);
    scene_free(&s);
}

int main(void) {
    printf("elastori extremes (%s)\n", sizeof(real) == 4 ? "float" : "double");
    printf("    | case                                         | status       | equilibrium | lengths | Newton |\n");
    RUN(test_stiffness_ratios);
    RUN(test_near_flat_folded);
    RUN(test_flat_sheet);
    RUN(test_singular_root_drag);
    RUN(test_flat_small_drags);
    RUN(test_slivers);
    RUN(test_far_drag);
    RUN(test_support_counts);
    RUN(test_fine_ribbon);
    RUN(test_fine_fan);
    RUN(test_budget_goes_on);
    return HARNESS_REPORT();
}
