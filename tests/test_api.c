/* The library's contract: bad input gets a code and a message, memory is the caller's, the
   per-frame call allocates nothing, models share no state. Linked with
   -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc so that every heap call is counted. */
#define ELASTORI_IMPLEMENTATION
#include "test_util.h"
#include "harness.h"
#include <pthread.h>

HARNESS_STATE

#ifdef ELASTORI_FLOAT
#define TOL 2e-5
#else
#define TOL 1e-12
#endif

/* --- counting every heap call of the process ---------------------------------------------- */
void *__real_malloc(size_t);
void *__real_calloc(size_t, size_t);
void *__real_realloc(void *, size_t);
static volatile long heap_calls;
void *__wrap_malloc(size_t n) { heap_calls++; return __real_malloc(n); }
void *__wrap_calloc(size_t a, size_t b) { heap_calls++; return __real_calloc(a, b); }
void *__wrap_realloc(void *p, size_t n) { heap_calls++; return __real_realloc(p, n); }

/* --- an allocator that fails on its k-th call and counts what is outstanding -------------- */
typedef struct faulty {
    int calls, fail_at, outstanding;
    size_t bytes;
} faulty;
static void *faulty_alloc(size_t n, void *u) {
    faulty *f = (faulty *)u;
    if (++f->calls == f->fail_at) return NULL;
    f->outstanding++; f->bytes += n;
    return malloc(n);
}
static void faulty_free(void *p, size_t n, void *u) {
    faulty *f = (faulty *)u;
    f->outstanding--; f->bytes -= n;
    free(p);
}

/* --- a tiny hand-made mesh ------------------------------------------------------------------ */
static real quad_x[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
static int quad_t[6] = {0, 1, 2, 0, 2, 3};

static elastori_model_desc quad_desc(void) {
    elastori_model_desc d;
    memset(&d, 0, sizeof d);
    d.vertex_count = 4; d.dim = 3; d.coords = quad_x; d.face_count = 2; d.face_vertices = quad_t;
    return d;
}

static void expect_error(const elastori_model_desc *d, elastori_result code, const char *needle) {
    elastori_error err;
    elastori_model *m = (elastori_model *)&err; /* must come back NULL */
    elastori_result r;
    memset(&err, 0, sizeof err);
    r = elastori_model_create(d, NULL, &m, &err);
    CHECK_EQ_INT(r, code);
    CHECK(m == NULL);
    CHECK(strstr(err.message, needle) != NULL);
    if (!strstr(err.message, needle)) printf("    message was: \"%s\", expected to contain \"%s\"\n", err.message, needle);
}

static void test_bad_meshes(void) {
    elastori_model_desc d = quad_desc();
    real x[15];
    int t[9], sizes[1] = {2};
    elastori_real kneg[1] = {-1};
    int ev[2] = {0, 2}, ev_missing[2] = {1, 3};
    expect_error(NULL, ELASTORI_ERROR_INVALID_ARGUMENT, "NULL");
    memcpy(x, quad_x, sizeof quad_x);
    x[4] = (real)NAN; d.coords = x;
    expect_error(&d, ELASTORI_ERROR_NON_FINITE, "vertex 1");
    x[4] = (real)INFINITY;
    expect_error(&d, ELASTORI_ERROR_NON_FINITE, "vertex 1");
    d = quad_desc();
    memcpy(t, quad_t, sizeof quad_t); t[5] = 9; d.face_vertices = t;
    expect_error(&d, ELASTORI_ERROR_INVALID_MESH, "face 1 corner 2 names vertex 9");
    t[5] = -1;
    expect_error(&d, ELASTORI_ERROR_INVALID_MESH, "face 1 corner 2 names vertex -1");
    memcpy(t, quad_t, sizeof quad_t); t[4] = 0; /* vertex twice in a face */
    expect_error(&d, ELASTORI_ERROR_INVALID_MESH, "face 1 names vertex 0 twice");
    memcpy(t, quad_t, sizeof quad_t); t[3] = 0; t[4] = 3; t[5] = 2; /* second triangle flipped */
    expect_error(&d, ELASTORI_ERROR_INVALID_MESH, "opposite orientation");
    /* zero-area triangle: vertex 3 on the line 0-2 */
    memcpy(x, quad_x, sizeof quad_x); x[9] = 0.5f; x[10] = 0.5f; d = quad_desc(); d.coords = x;
    expect_error(&d, ELASTORI_ERROR_INVALID_MESH, "zero area");
    /* duplicated vertices: 3 at the position of 0 */
    memcpy(x, quad_x, sizeof quad_x); x[9] = 0; x[10] = 0;
    expect_error(&d, ELASTORI_ERROR_INVALID_MESH, "zero length");
    /* non-manifold: three triangles on edge 0-2 */
    {
        real x5[15] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0.5f, 0.5f, 1};
        int t3[9] = {0, 1, 2, 0, 2, 3, 2, 0, 4};
        d = quad_desc(); d.vertex_count = 5; d.coords = x5; d.face_count = 3; d.face_vertices = t3;
        expect_error(&d, ELASTORI_ERROR_INVALID_MESH, "non-manifold");
    }
    d = quad_desc(); d.face_count = 1; d.face_sizes = sizes;
    expect_error(&d, ELASTORI_ERROR_INVALID_MESH, "face 0 has 2 corners");
    d = quad_desc(); d.dim = 4;
    expect_error(&d, ELASTORI_ERROR_INVALID_ARGUMENT, "dim = 4");
    d = quad_desc(); d.edge_count = 1; d.edge_vertices = ev; d.edge_stiffness = kneg;
    expect_error(&d, ELASTORI_ERROR_INVALID_ARGUMENT, "edge override 0: stiffness");
    d = quad_desc(); d.edge_count = 1; d.edge_vertices = ev_missing;
    expect_error(&d, ELASTORI_ERROR_INVALID_MESH, "edge override 0 (1-3) is not an edge");
    d = quad_desc(); d.crease_stiffness = -2;
    expect_error(&d, ELASTORI_ERROR_INVALID_ARGUMENT, "stiffness");
}

static void test_bad_calls_leave_model_intact(void) {
    elastori_model_desc d = quad_desc();
    elastori_model *m;
    elastori_error err;
    real p[3] = {0, 0, (real)NAN}, ok[3] = {0, 0, 0}, before[12], after[12];
    elastori_settings s;
    elastori_info info;
    int i;
    d.max_anchors = 2;
    CHECK_EQ_INT(elastori_model_create(&d, NULL, &m, &err), ELASTORI_OK);
    elastori_get_positions(m, before);
    CHECK_EQ_INT(elastori_set_support(m, 7, 1), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(elastori_model_error(m), "vertex 7") != NULL);
    CHECK_EQ_INT(elastori_set_drag(m, 1, p), ELASTORI_ERROR_NON_FINITE);
    CHECK_EQ_INT(elastori_set_anchor(m, 1, p), ELASTORI_ERROR_NON_FINITE);
    CHECK_EQ_INT(elastori_set_anchor(m, 0, ok), ELASTORI_OK);
    CHECK_EQ_INT(elastori_set_anchor(m, 1, quad_x + 3), ELASTORI_OK);
    CHECK_EQ_INT(elastori_set_anchor(m, 2, quad_x + 6), ELASTORI_ERROR_CAPACITY);
    CHECK(strstr(elastori_model_error(m), "max_anchors") != NULL);
    CHECK_EQ_INT(elastori_set_stiffness(m, 0, -1), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_set_stiffness(m, 99, 1), ELASTORI_ERROR_INVALID_ARGUMENT);
    /* a support named twice is one support */
    CHECK_EQ_INT(elastori_set_support(m, 3, 1), ELASTORI_OK);
    CHECK_EQ_INT(elastori_set_support(m, 3, 1), ELASTORI_OK);
    CHECK_EQ_INT(elastori_equation_count(m), 3 * 3 + 5 + 6);
    memset(&s, 0, sizeof s);
    s.tolerance = -1;
    CHECK_EQ_INT(elastori_step(m, &s, &info), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(elastori_model_error(m), "settings.tolerance = -1") != NULL);
    s.tolerance = (real)NAN;
    CHECK_EQ_INT(elastori_step(m, &s, &info), ELASTORI_ERROR_INVALID_ARGUMENT);
    s.tolerance = 0;
    s.max_newton = -3;
    CHECK_EQ_INT(elastori_step(m, &s, &info), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(elastori_model_error(m), "settings.max_newton = -3") != NULL);
    s.max_newton = 0;
    s.rank_tolerance = 1;
    CHECK_EQ_INT(elastori_step(m, &s, &info), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(elastori_model_error(m), "settings.rank_tolerance") != NULL);
    s.rank_tolerance = 0;
    elastori_get_positions(m, after);
    for (i = 0; i < 12; ++i) CHECK(before[i] == after[i]);
    CHECK_EQ_INT(elastori_step(m, NULL, &info), ELASTORI_OK);
    CHECK_EQ_INT(info.status, ELASTORI_STATUS_CONVERGED);
    elastori_model_destroy(m);
}

/* A frame whose state overflows comes back NON_FINITE, with the state before it. */
static void test_non_finite_frame_is_undone(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 2, 2);
    real *z, *z2;
    int n, i;
    elastori_info info;
    scene_make(&s, &p, NULL, NULL);
    n = elastori_unknown_count(s.m);
    z = (real *)malloc(sizeof(real) * n); z2 = (real *)malloc(sizeof(real) * n);
    elastori_get_z(s.m, z);
    for (i = 3 * elastori_vertex_count(s.m); i < n; ++i) z[i] = (real)1e300 * (real)1e8; /* inf in float, huge in double */
    if (z[n - 1] - z[n - 1] != 0) for (i = 3 * elastori_vertex_count(s.m); i < n; ++i) z[i] = (real)3e38;
    CHECK_EQ_INT(elastori_set_z(s.m, z), ELASTORI_OK);
    for (i = 0; i < 3 * elastori_vertex_count(s.m); ++i) z[i] *= (real)1e300;
    elastori_set_z(s.m, z);
    elastori_get_z(s.m, z);
    CHECK_EQ_INT(elastori_step(s.m, NULL, &info), ELASTORI_OK);
    CHECK_EQ_INT(info.status, ELASTORI_STATUS_NON_FINITE);
    elastori_get_z(s.m, z2);
    for (i = 0; i < n; ++i) CHECK(z[i] == z2[i]);
    free(z); free(z2);
    scene_free(&s);
}

/* settings.time_budget with a host clock: a fake clock that advances one second per call makes
   the cut deterministic. A budget of half a second ends the frame at its first check: after the
   drag step, before any Newton iteration (dense), or after the first 64 Krylov iterations of the
   projection (CG, which needs hundreds there). The state stays finite and the next frames,
   without a budget, converge from it. */
static double fake_clock(void *user) {
    double *t = (double *)user;
    *t += 1;
    return *t;
}

static void edit_cg(elastori_model_desc *d, void *ctx) { (void)ctx; d->solver = ELASTORI_SOLVER_CG; }

static void test_time_budget(void) {
    int k;
    for (k = 0; k < 2; ++k) {
        scene s;
        elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 4, 4);
        elastori_settings st = elastori_default_settings();
        elastori_info info;
        double t = 0;
        real x[75], tg[3];
        int sup[6], f;
        scene_make(&s, &p, k ? edit_cg : NULL, NULL);
        grid_supports_even(s.m, 4, 4, 6, sup);
        elastori_get_positions(s.m, x);
        tg[0] = x[3 * sup[0]]; tg[1] = x[3 * sup[0] + 1]; tg[2] = x[3 * sup[0] + 2] + (real)0.1;
        elastori_set_drag(s.m, sup[0], tg);
        st.clock = fake_clock;
        st.clock_user = &t;
        st.time_budget = (real)0.5;
        CHECK_EQ_INT(elastori_step(s.m, &st, &info), ELASTORI_OK);
        printf(
            "    %s: with half a second on a one-second-per-call clock: %s, %d Newton iterations, %d Krylov iterations, %g clock calls\n",
            k ? "CG" : "dense", elastori_status_string(info.status), info.newton_iterations, info.refinements, t);
        CHECK_EQ_INT(info.status, ELASTORI_STATUS_TIME_LIMIT);
        CHECK_EQ_INT(info.newton_iterations, 0);
        if (k) CHECK(info.refinements <= 64);
        CHECK(t >= 2);
        elastori_get_positions(s.m, x);
        CHECK(vmaxabs(x, 75) < 100);
        for (f = 0; f < 3; ++f) elastori_step(s.m, NULL, &info); /* no budget: it goes on from there */
        CHECK_EQ_INT(info.status, ELASTORI_STATUS_CONVERGED);
        st.time_budget = (real)NAN;
        CHECK_EQ_INT(elastori_step(s.m, &st, &info), ELASTORI_ERROR_INVALID_ARGUMENT);
        scene_free(&s);
    }
}

/* --- memory --------------------------------------------------------------------------------- */

static void run_script(elastori_model *m, real *out) {
    int frame, sup[6];
    elastori_info info;
    grid_supports_even(m, 4, 4, 6, sup);
    for (frame = 0; frame < 5; ++frame) {
        real x[75], t[3];
        elastori_get_positions(m, x);
        t[0] = x[3 * sup[1]]; t[1] = x[3 * sup[1] + 1]; t[2] = x[3 * sup[1] + 2] + 0.1f;
        elastori_set_drag(m, sup[1], t);
        elastori_step(m, NULL, &info);
    }
    elastori_get_positions(m, out);
}

static void test_caller_buffer(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 4, 4);
    size_t bytes;
    void *buf;
    elastori_model *m;
    elastori_error err;
    real a[75], b[75];
    int i;
    scene_make(&s, &p, NULL, NULL);
    CHECK_EQ_INT(elastori_model_size(&s.desc, &bytes, &err), ELASTORI_OK);
    CHECK(bytes >= elastori_model_memory(s.m));
    printf("    size query %lu bytes, allocator path uses %lu bytes\n", (unsigned long)bytes, (unsigned long)elastori_model_memory(s.m));
    buf = malloc(bytes);
    CHECK_EQ_INT(elastori_model_init(&s.desc, buf, 100, &m, &err), ELASTORI_ERROR_BUFFER_TOO_SMALL);
    CHECK(strstr(err.message, "too small") != NULL);
    {
        char need[64];
        sprintf(need, "asks for %lu", (unsigned long)bytes);
        CHECK(strstr(err.message, need) != NULL); /* the bytes needed, not only the bytes given */
    }
    CHECK_EQ_INT(elastori_model_init(&s.desc, (char *)buf + 1, bytes - 8, &m, &err), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_model_init(&s.desc, buf, elastori_model_memory(s.m) - 8, &m, &err), ELASTORI_ERROR_BUFFER_TOO_SMALL);
    CHECK_EQ_INT(elastori_model_init(&s.desc, buf, elastori_model_memory(s.m), &m, &err), ELASTORI_OK);
    CHECK_EQ_INT(elastori_model_init(&s.desc, buf, bytes, &m, &err), ELASTORI_OK);
    run_script(m, a);
    run_script(s.m, b);
    for (i = 0; i < 75; ++i) CHECK(a[i] == b[i]);
    free(buf);
    scene_free(&s);
}

static void test_allocation_failures(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 3, 3);
    int k;
    scene_make(&s, &p, NULL, NULL);
    for (k = 1; k <= 3; ++k) {
        faulty f = {0, 0, 0, 0};
        elastori_allocator al;
        elastori_model *m = NULL;
        elastori_error err;
        elastori_result r;
        f.fail_at = k;
        al.alloc = faulty_alloc; al.free = faulty_free; al.user = &f;
        r = elastori_model_create(&s.desc, &al, &m, &err);
        if (k == 1) {
            CHECK_EQ_INT(r, ELASTORI_ERROR_OUT_OF_MEMORY);
            CHECK(m == NULL);
            CHECK(strstr(err.message, "allocate") != NULL);
        } else {
            /* the second allocation is the exact-size rebuild: failing it keeps the first */
            CHECK_EQ_INT(r, ELASTORI_OK);
            CHECK_EQ_INT(f.outstanding, 1);
            elastori_model_destroy(m);
        }
        CHECK_EQ_INT(f.outstanding, 0);
        CHECK_EQ_INT((long)f.bytes, 0);
    }
    scene_free(&s);
}

static void test_step_allocates_nothing(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 4, 4);
    real x[75], t[3], R[75], w[200], ang[200];
    elastori_info info;
    long before;
    int f;
    scene_make(&s, &p, NULL, NULL);
    grid_supports_even(s.m, 4, 4, 6, NULL);
    elastori_get_positions(s.m, x);
    t[0] = x[0]; t[1] = x[1]; t[2] = x[2] + 1;
    before = heap_calls;
    elastori_set_drag(s.m, 0, t);
    elastori_set_anchor(s.m, 12, x + 36);
    for (f = 0; f < 10; ++f) {
        elastori_step(s.m, NULL, &info);
        elastori_get_positions(s.m, x);
        elastori_get_reactions(s.m, R);
        elastori_get_force_densities(s.m, w);
        elastori_get_fold_angles(s.m, ang);
    }
    CHECK_EQ_INT(heap_calls - before, 0);
    CHECK_EQ_INT(info.status, ELASTORI_STATUS_CONVERGED);
    CHECK(heap_calls > 0); /* the counter works: scene_make allocated */
    scene_free(&s);
}

/* --- threads -------------------------------------------------------------------------------- */

typedef struct job {
    real out[75];
} job;
static void *thread_job(void *arg) {
    job *j = (job *)arg;
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 4, 4);
    scene_make(&s, &p, NULL, NULL);
    run_script(s.m, j->out);
    scene_free(&s);
    return NULL;
}

static void test_two_models_two_threads(void) {
    job a, b, ref;
    pthread_t ta, tb;
    int i;
    thread_job(&ref);
    pthread_create(&ta, NULL, thread_job, &a);
    pthread_create(&tb, NULL, thread_job, &b);
    pthread_join(ta, NULL);
    pthread_join(tb, NULL);
    for (i = 0; i < 75; ++i) { CHECK(a.out[i] == ref.out[i]); CHECK(b.out[i] == ref.out[i]); }
}

/* every public function on NULL pointers: a code, or 0 for counts, never a crash */
static void test_null_everywhere(void) {
    elastori_model_desc d = quad_desc();
    elastori_model *m = NULL;
    elastori_error err;
    elastori_info info;
    elastori_closure cl;
    elastori_scene_params sp;
    size_t bytes = 0;
    int a, b, nv = 0, nf = 0, ni = 0;
    real p[3] = {0, 0, 0}, buf[64];
    memset(&sp, 0, sizeof sp);
    /* counts and getters on a NULL model */
    CHECK_EQ_INT(elastori_vertex_count(NULL), 0);
    CHECK_EQ_INT(elastori_edge_count(NULL), 0);
    CHECK_EQ_INT(elastori_triangle_count(NULL), 0);
    CHECK_EQ_INT(elastori_hinge_count(NULL), 0);
    CHECK_EQ_INT(elastori_active_hinge_count(NULL), 0);
    CHECK_EQ_INT(elastori_unknown_count(NULL), 0);
    CHECK_EQ_INT(elastori_equation_count(NULL), 0);
    CHECK(elastori_triangles(NULL) == NULL);
    CHECK_EQ_INT(elastori_find_edge(NULL, 0, 1), -1);
    CHECK_EQ_INT(elastori_model_memory(NULL), 0);
    CHECK(elastori_model_error(NULL) != NULL);
    CHECK_EQ_INT(elastori_is_support(NULL, 0), 0);
    CHECK_EQ_INT(elastori_is_anchor(NULL, 0), 0);
    CHECK(elastori_bending_energy(NULL) == 0);
    elastori_get_positions(NULL, buf); elastori_get_force_densities(NULL, buf); elastori_get_axial_forces(NULL, buf);
    elastori_get_reactions(NULL, buf); elastori_get_fold_angles(NULL, buf); elastori_get_z(NULL, buf);
    elastori_clear_drags(NULL); elastori_model_destroy(NULL);
    CHECK_EQ_INT(elastori_edge_info(NULL, 0, &a, &b, NULL, NULL, NULL), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_set_support(NULL, 0, 1), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_set_anchor(NULL, 0, p), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_clear_anchor(NULL, 0), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_set_drag(NULL, 0, p), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_clear_drag(NULL, 0), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_set_stiffness(NULL, 0, 1), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_set_rest_angle(NULL, 0, 1), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_step(NULL, NULL, &info), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_evaluate(NULL, NULL, &info), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_rank(NULL, NULL, &a, &b), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_set_positions(NULL, buf), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_set_z(NULL, buf), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_residual(NULL, NULL, buf), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_jacobian_dense(NULL, NULL, buf), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_jacobian_triplets(NULL, NULL, NULL, NULL, NULL, 0), 0);
    CHECK_EQ_INT(elastori_drag_vector(NULL, NULL, buf), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_project(NULL, NULL, buf, buf), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_solve_min_norm(NULL, NULL, buf, buf), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_newton_step(NULL, NULL, buf), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_actuate(NULL, buf, NULL, 0, 50, 0, NULL, NULL, NULL), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_check_target_closure(NULL, buf, NULL, 50, 0, &cl), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_scene_counts(NULL, &nv, &nf, &ni, &err), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_scene_generate(NULL, buf, &a, &b, &d, &err), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_scene_boundary(NULL, &a, 1), -1);
    CHECK_EQ_INT(elastori_model_size(NULL, &bytes, &err), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_model_size(&d, NULL, &err), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_model_create(NULL, NULL, &m, &err), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_model_create(&d, NULL, NULL, &err), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_model_init(&d, NULL, 0, &m, &err), ELASTORI_ERROR_INVALID_ARGUMENT);
#ifndef ELASTORI_NO_FOLD
    {
        elastori_fold fold;
        CHECK_EQ_INT(elastori_fold_read(NULL, 10, 0, NULL, &fold, &err), ELASTORI_ERROR_INVALID_ARGUMENT);
        CHECK_EQ_INT(elastori_fold_read("{}", 2, 0, NULL, NULL, &err), ELASTORI_ERROR_INVALID_ARGUMENT);
        elastori_fold_free(NULL);
        CHECK_EQ_INT(elastori_fold_desc(NULL, 0, 1, &d), ELASTORI_ERROR_INVALID_ARGUMENT);
        CHECK_EQ_INT(elastori_fold_apply(NULL, NULL), ELASTORI_ERROR_INVALID_ARGUMENT);
        CHECK_EQ_INT(elastori_fold_targets(NULL, NULL, buf, NULL), ELASTORI_ERROR_INVALID_ARGUMENT);
        CHECK_EQ_INT(elastori_fold_write(NULL, NULL, NULL, NULL), ELASTORI_ERROR_INVALID_ARGUMENT);
        CHECK_EQ_INT(elastori_obj_write(NULL, NULL, NULL), ELASTORI_ERROR_INVALID_ARGUMENT);
    }
#endif
    /* a real model with NULL arrays: a code and a message that names the argument */
    d = quad_desc();
    CHECK_EQ_INT(elastori_model_create(&d, NULL, &m, &err), ELASTORI_OK);
    CHECK_EQ_INT(elastori_set_positions(m, NULL), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(elastori_model_error(m), "set_positions") != NULL);
    CHECK_EQ_INT(elastori_set_z(m, NULL), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_set_anchor(m, 0, NULL), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_set_drag(m, 0, NULL), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_residual(m, NULL, NULL), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_project(m, NULL, NULL, buf), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_solve_min_norm(m, NULL, buf, NULL), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_newton_step(m, NULL, NULL), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_drag_vector(m, NULL, NULL), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_actuate(m, NULL, NULL, 0, 50, 0, NULL, NULL, NULL), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_check_target_closure(m, NULL, NULL, 50, 0, &cl), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_check_target_closure(m, buf, NULL, 50, 0, NULL), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_rank(m, NULL, NULL, NULL), ELASTORI_OK);
    elastori_get_positions(m, NULL); elastori_get_reactions(m, NULL); elastori_get_fold_angles(m, NULL);
    elastori_get_force_densities(m, NULL); elastori_get_axial_forces(m, NULL); elastori_get_z(m, NULL);
#ifndef ELASTORI_NO_FOLD
    CHECK_EQ_INT(elastori_fold_write(m, NULL, NULL, NULL), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_obj_write(m, NULL, NULL), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK_EQ_INT(elastori_write_fold(m, NULL, NULL, NULL), ELASTORI_ERROR_INVALID_ARGUMENT); /* the 0.5.0 names */
    CHECK_EQ_INT(elastori_write_obj(m, NULL, NULL), ELASTORI_ERROR_INVALID_ARGUMENT);
#endif
    /* supports are set and cleared as anchors are */
    CHECK_EQ_INT(elastori_set_support(m, 1, 1), ELASTORI_OK);
    CHECK_EQ_INT(elastori_is_support(m, 1), 1);
    CHECK_EQ_INT(elastori_clear_support(m, 1), ELASTORI_OK);
    CHECK_EQ_INT(elastori_is_support(m, 1), 0);
    CHECK_EQ_INT(elastori_clear_support(m, 99), ELASTORI_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(elastori_model_error(m), "vertex 99") != NULL);
    CHECK_EQ_INT(elastori_clear_support(NULL, 0), ELASTORI_ERROR_INVALID_ARGUMENT);
    elastori_model_destroy(m);
}

/* The newcomer's scene: a folded Miura-ori with stiff creases (the rest angles are the start's,
   so it starts in equilibrium), three corners held by fixed pins, the fourth dragged. As a free
   vertex it cannot move (3 x 3 support freedoms - 3 x 3 anchored: nullity 0), and the frame
   says so (drag_projected ~ 0); as a support (the hand that pulls it) it follows the drag,
   while the pins stay where they were and every frame converges. */
static void test_fixed_pins_and_rest_from_start(void) {
    scene s;
    elastori_scene_params p = scene_params(ELASTORI_SCENE_MIURA, 4, 4);
    elastori_info info;
    real x0[75], x[75], target[3];
    int frame, k, pins[3] = {0, 4, 20}, converged = 0;
    double moved = 0;
    scene_make(&s, &p, NULL, NULL);
    for (k = 0; k < elastori_edge_count(s.m); ++k) {
        elastori_edge_kind kind = ELASTORI_EDGE_DEFAULT;
        elastori_edge_info(s.m, k, NULL, NULL, &kind, NULL, NULL);
        if (kind == ELASTORI_EDGE_CREASE) elastori_set_stiffness(s.m, k, 1);
    }
    CHECK_EQ_INT(elastori_evaluate(s.m, NULL, &info), ELASTORI_OK);
    CHECK_EQ_INT(info.status, ELASTORI_STATUS_CONVERGED); /* at rest: no moment anywhere */
    for (k = 0; k < 3; ++k) CHECK_EQ_INT(elastori_set_fixed_pin(s.m, pins[k]), ELASTORI_OK);
    CHECK(elastori_is_support(s.m, 0) && elastori_is_anchor(s.m, 0));
    CHECK_EQ_INT(elastori_set_fixed_pin(s.m, 99), ELASTORI_ERROR_INVALID_ARGUMENT);
    elastori_get_positions(s.m, x0);
    target[0] = x0[72] - (real)0.3; target[1] = x0[73] - (real)0.3; target[2] = x0[74] + (real)0.5;
    CHECK_EQ_INT(elastori_set_drag(s.m, 24, target), ELASTORI_OK);
    CHECK_EQ_INT(elastori_step(s.m, NULL, &info), ELASTORI_OK);
    CHECK_EQ_INT(info.status, ELASTORI_STATUS_CONVERGED);
    CHECK(info.drag_applied > 0);
    CHECK_LE(info.drag_projected, 1e-6 * info.drag_applied);
    CHECK_EQ_INT(elastori_set_support(s.m, 24, 1), ELASTORI_OK);
    for (frame = 0; frame < 20; ++frame) {
        CHECK_EQ_INT(elastori_step(s.m, NULL, &info), ELASTORI_OK);
        converged += info.status == ELASTORI_STATUS_CONVERGED;
    }
    elastori_get_positions(s.m, x);
    CHECK_EQ_INT(converged, 20);
    for (k = 0; k < 3; ++k) {
        int v = pins[k], c;
        for (c = 0; c < 3; ++c) if (fabs(x[3 * v + c] - x0[3 * v + c]) > moved) moved = fabs(x[3 * v + c] - x0[3 * v + c]);
    }
    printf("    fixed pins moved %.1e; the dragged corner is %.3f from its target (%.3f at the start)\n", moved,
           sqrt((x[72] - target[0]) * (x[72] - target[0]) + (x[73] - target[1]) * (x[73] - target[1]) +
                (x[74] - target[2]) * (x[74] - target[2])),
           sqrt(0.09 + 0.09 + 0.25));
    CHECK_LE(moved, 100 * TOL);
    CHECK_LE(sqrt((x[72] - target[0]) * (x[72] - target[0]) + (x[73] - target[1]) * (x[73] - target[1]) +
                  (x[74] - target[2]) * (x[74] - target[2])),
             0.8 * sqrt(0.43)); /* it follows (the pins bound how far) */
    CHECK_EQ_INT(elastori_clear_fixed_pin(s.m, 0), ELASTORI_OK);
    CHECK(!elastori_is_support(s.m, 0) && !elastori_is_anchor(s.m, 0));
    scene_free(&s);
}

/* Meshes that the loader must refuse with the right words, or take in linear time. */
static void test_mesh_checks(void) {
    static real tx[15] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 5, 5, 0};
    static const int twice_same[6] = {0, 1, 2, 0, 1, 2}, twice_flipped[6] = {0, 1, 2, 0, 2, 1}, two[6] = {0, 1, 2, 0, 2, 3};
    static const int repeat[5] = {0, 1, 2, 0, 3}, sizes5[1] = {5};
    elastori_model_desc d = quad_desc();
    faulty counter = {0, 0, 0, 0};
    elastori_allocator al;
    d.vertex_count = 3; /* the unit square's first three corners */
    d.face_vertices = twice_same;
    expect_error(&d, ELASTORI_ERROR_INVALID_MESH, "faces 0 and 1 are the same triangle (0, 1, 2) twice");
    d.face_vertices = twice_flipped;
    expect_error(&d, ELASTORI_ERROR_INVALID_MESH, "faces 0 and 1 are the same triangle");
    d.face_vertices = two; d.coords = tx; d.vertex_count = 5; /* vertex 4 is in no face */
    expect_error(&d, ELASTORI_ERROR_INVALID_MESH, "vertex 4 is in no face");
    d = quad_desc(); d.vertex_count = 5; d.coords = tx; d.face_count = 1; d.face_sizes = sizes5; d.face_vertices = repeat;
    expect_error(&d, ELASTORI_ERROR_INVALID_MESH, "face 0 names vertex 0 twice");
    {   /* two triangles that touch at one vertex only: a bow-tie */
        static real bx[15] = {0, 0, 0, 1, 0, 0, 0, 1, 0, -1, 0, 0, 0, -1, 0};
        static const int bt[6] = {0, 1, 2, 0, 3, 4};
        d = quad_desc(); d.vertex_count = 5; d.coords = bx; d.face_vertices = bt;
        expect_error(&d, ELASTORI_ERROR_INVALID_MESH, "vertex 0 joins two fans of triangles (a bow-tie");
    }
    /* a huge vertex count with one small face is refused before anything is allocated */
    d = quad_desc(); d.vertex_count = 10000000; d.face_count = 1;
    al.alloc = faulty_alloc; al.free = faulty_free; al.user = &counter;
    {
        elastori_model *m = NULL;
        elastori_error err;
        CHECK_EQ_INT(elastori_model_create(&d, &al, &m, &err), ELASTORI_ERROR_INVALID_MESH);
        CHECK_EQ_INT(counter.calls, 0);
        CHECK(strstr(err.message, "in no face") != NULL);
    }
    /* one polygon of 10^6 corners (matrix-free: the least memory; about 1.1 GB): linear-time checks and edge
       numbering (they were quadratic in a face's size) */
    {
        /* (float: 10^4, since a polygon of 10^6 corners on a unit circle has triangles too thin for float) */
        int n = sizeof(real) == 4 ? 10000 : 1000000, i, *fv = (int *)malloc(sizeof(int) * (size_t)n), sz = n;
        real *x = (real *)malloc(sizeof(real) * 3 * (size_t)n);
        elastori_model *m = NULL;
        elastori_error err;
        for (i = 0; i < n; ++i) {
            x[3 * i] = (real)cos(6.283185307179586 * i / n); x[3 * i + 1] = (real)sin(6.283185307179586 * i / n); x[3 * i + 2] = 0;
            fv[i] = i;
        }
        d = quad_desc(); d.vertex_count = n; d.coords = x; d.face_count = 1; d.face_sizes = &sz; d.face_vertices = fv;
        d.solver = ELASTORI_SOLVER_CG;
        CHECK_EQ_INT(elastori_model_create(&d, NULL, &m, &err), ELASTORI_OK);
        CHECK_EQ_INT(elastori_vertex_count(m), n);
        CHECK_EQ_INT(elastori_triangle_count(m), n - 2);
        CHECK_EQ_INT(elastori_edge_count(m), 2 * n - 3);
        CHECK_EQ_INT(elastori_hinge_count(m), n - 3);
        elastori_model_destroy(m);
        fv[n / 2] = 3; /* a corner far from the other 3 */
        m = NULL;
        CHECK_EQ_INT(elastori_model_create(&d, NULL, &m, &err), ELASTORI_ERROR_INVALID_MESH);
        CHECK(strstr(err.message, "face 0 names vertex 3 twice") != NULL);
        free(fv); free(x);
    }
}

static void test_strings(void) {
    int r;
    for (r = ELASTORI_OK; r <= ELASTORI_ERROR_CAPACITY; ++r)
        CHECK(strcmp(elastori_result_string((elastori_result)r), "unknown result") != 0);
    for (r = ELASTORI_STATUS_CONVERGED; r <= ELASTORI_STATUS_NON_FINITE; ++r)
        CHECK(strcmp(elastori_status_string((elastori_status)r), "unknown status") != 0);
}

/* The zero solver is AUTO: dense up to 6 vertices, sparse above; sizing and building agree. */
static void test_auto_backend(void) {
    static const struct { elastori_scene_kind kind; int m, n; elastori_solver want; } cases[] = {
        {ELASTORI_SCENE_MIURA, 1, 2, ELASTORI_SOLVER_DENSE}, {ELASTORI_SCENE_MIURA, 1, 3, ELASTORI_SOLVER_SPARSE},
        {ELASTORI_SCENE_MIURA, 3, 3, ELASTORI_SOLVER_SPARSE}};
    int c;
    elastori_model_desc d = quad_desc();
    elastori_model *m = NULL;
    elastori_error err;
    CHECK_EQ_INT(ELASTORI_SOLVER_AUTO, 0);
    CHECK_EQ_INT(elastori_model_create(&d, NULL, &m, &err), ELASTORI_OK);
    CHECK_EQ_INT(elastori_model_solver(m), ELASTORI_SOLVER_DENSE); /* 4 vertices */
    elastori_model_destroy(m);
    CHECK_EQ_INT(elastori_model_solver(NULL), ELASTORI_SOLVER_AUTO);
    for (c = 0; c < 3; ++c) {
        elastori_scene_params p;
        real x[3 * 64];
        int sizes[32], fv[128];
        size_t auto_bytes = 0, explicit_bytes = 0;
        void *buf;
        memset(&p, 0, sizeof p);
        p.kind = cases[c].kind; p.m = cases[c].m; p.n = cases[c].n;
        CHECK_EQ_INT(elastori_scene_generate(&p, x, sizes, fv, &d, &err), ELASTORI_OK);
        CHECK_EQ_INT(d.solver, ELASTORI_SOLVER_AUTO);
        CHECK_EQ_INT(elastori_model_size(&d, &auto_bytes, &err), ELASTORI_OK);
        buf = malloc(auto_bytes);
        CHECK_EQ_INT(elastori_model_init(&d, buf, auto_bytes, &m, &err), ELASTORI_OK);
        CHECK_EQ_INT(elastori_model_solver(m), cases[c].want);
        d.solver = cases[c].want;
        CHECK_EQ_INT(elastori_model_size(&d, &explicit_bytes, &err), ELASTORI_OK);
        CHECK(auto_bytes == explicit_bytes);
        printf("    Miura %dx%d (%d vertices): AUTO picks %s, %lu bytes as the explicit choice\n", p.m, p.n, d.vertex_count,
               cases[c].want == ELASTORI_SOLVER_DENSE ? "dense" : "sparse", (unsigned long)auto_bytes);
        free(buf);
    }
}

int main(void) {
    printf("elastori API tests (%s)\n", sizeof(real) == 4 ? "float" : "double");
    RUN(test_bad_meshes);
    RUN(test_bad_calls_leave_model_intact);
    RUN(test_non_finite_frame_is_undone);
    RUN(test_time_budget);
    RUN(test_caller_buffer);
    RUN(test_allocation_failures);
    RUN(test_step_allocates_nothing);
    RUN(test_two_models_two_threads);
    RUN(test_strings);
    RUN(test_null_everywhere);
    RUN(test_fixed_pins_and_rest_from_start);
    RUN(test_mesh_checks);
    RUN(test_auto_backend);
    return HARNESS_REPORT();
}
