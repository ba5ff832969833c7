/* Shared helpers for the tests: scene construction, vector arithmetic, a small Gram-Schmidt. */
#ifndef ELASTORI_TEST_UTIL_H
#define ELASTORI_TEST_UTIL_H
#include "../elastori.h"
#include <stdlib.h>
#include <string.h>
#include <math.h>

typedef elastori_real real;

typedef struct scene {
    elastori_model *m;
    elastori_model_desc desc;
    real *coords;
    int *sizes, *fv;
    int nv;
} scene;

static inline elastori_scene_params scene_params(elastori_scene_kind kind, int m, int n) {
    elastori_scene_params p;
    memset(&p, 0, sizeof p);
    p.kind = kind; p.m = m; p.n = n;
    return p;
}

/* Builds a scene; edits (may be NULL) can change the desc before creation. */
static inline int scene_make(scene *s, const elastori_scene_params *p, void (*edit)(elastori_model_desc *, void *), void *ctx) {
    int nf, ni;
    elastori_error err;
    memset(s, 0, sizeof *s);
    if (elastori_scene_counts(p, &s->nv, &nf, &ni, &err) != ELASTORI_OK) return 0;
    s->coords = (real *)malloc(sizeof(real) * 3 * (size_t)s->nv);
    s->sizes = (int *)malloc(sizeof(int) * (size_t)nf);
    s->fv = (int *)malloc(sizeof(int) * (size_t)ni);
    if (elastori_scene_generate(p, s->coords, s->sizes, s->fv, &s->desc, &err) != ELASTORI_OK) return 0;
    s->desc.solver = ELASTORI_SOLVER_DENSE; /* the tests' reference unless an edit says otherwise */
    if (edit) edit(&s->desc, ctx);
    if (elastori_model_create(&s->desc, NULL, &s->m, &err) != ELASTORI_OK) {
        printf("    scene_make: %s\n", err.message);
        return 0;
    }
    return 1;
}

/* A frame that ended short of equilibrium without a verdict on the model: a limit reached,
   stalled, or undone (the statuses that 0.5.0 called BUDGET_SPENT). */
static inline int status_unfinished(elastori_status st) {
    return st == ELASTORI_STATUS_MAX_NEWTON || st == ELASTORI_STATUS_MAX_ITERATIONS || st == ELASTORI_STATUS_TIME_LIMIT ||
           st == ELASTORI_STATUS_STALLED || st == ELASTORI_STATUS_UNDONE;
}

static inline void scene_free(scene *s) {
    elastori_model_destroy(s->m);
    free(s->coords); free(s->sizes); free(s->fv);
    memset(s, 0, sizeof *s);
}

/* k supports evenly spaced on the boundary cycle (as in anchors/peer-solves.md). */
static inline void grid_supports_even(elastori_model *mod, int m, int n, int k, int *chosen) {
    elastori_scene_params p;
    int cyc[4096], c, i;
    memset(&p, 0, sizeof p);
    p.kind = ELASTORI_SCENE_MIURA; p.m = m; p.n = n;
    c = elastori_scene_boundary(&p, cyc, 4096);
    for (i = 0; i < k; ++i) {
        int v = cyc[(long)i * c / k];
        elastori_set_support(mod, v, 1);
        if (chosen) chosen[i] = v;
    }
}

static inline double vdot(const real *a, const real *b, int n) {
    double s = 0;
    int i;
    for (i = 0; i < n; ++i) s += (double)a[i] * b[i];
    return s;
}
static inline double vnorm(const real *a, int n) { return sqrt(vdot(a, a, n)); }
static inline double vmaxabs(const real *a, int n) {
    double s = 0;
    int i;
    for (i = 0; i < n; ++i) if (fabs(a[i]) > s) s = fabs(a[i]);
    return s;
}

/* Deterministic pseudo-random numbers in [-1, 1). */
static unsigned long long rng_state = 88172645463325252ULL;
static inline double rnd(void) {
    rng_state ^= rng_state << 13; rng_state ^= rng_state >> 7; rng_state ^= rng_state << 17;
    return (double)(rng_state >> 11) / 9007199254740992.0 * 2 - 1;
}

/* y = A x, A rows x cols column-major */
static inline void matvec(const real *A, int rows, int cols, const real *x, real *y) {
    int i, j;
    for (i = 0; i < rows; ++i) y[i] = 0;
    for (j = 0; j < cols; ++j)
        for (i = 0; i < rows; ++i) y[i] += A[(size_t)j * rows + i] * x[j];
}

/* Numerical rank of the k vectors (length n) by modified Gram-Schmidt with a relative tolerance. */
static inline int span_rank(real *V, int n, int k, double tol) {
    int r = 0, i, j;
    double first = 0;
    for (j = 0; j < k; ++j) {
        real *v = V + (size_t)j * n;
        double nv;
        for (i = 0; i < r; ++i) {
            real *q = V + (size_t)i * n;
            double d = vdot(q, v, n);
            int t;
            for (t = 0; t < n; ++t) v[t] -= d * q[t];
        }
        nv = vnorm(v, n);
        if (j == 0) first = nv;
        if (nv > tol * (first > 0 ? first : 1)) {
            int t;
            for (t = 0; t < n; ++t) v[t] /= nv;
            if (r != j) memcpy(V + (size_t)r * n, v, sizeof(real) * (size_t)n);
            r++;
        }
    }
    return r;
}

/* Runs frames dragging vertex v by (dx, dy, dz) from its current position. Returns the last
   status; iterations are summed into *iters when non-NULL. */
static inline elastori_status drag_frames(elastori_model *m, int v, double dx, double dy, double dz, int frames, int *iters,
                                   elastori_info *last) {
    real *x = (real *)malloc(sizeof(real) * 3 * (size_t)elastori_vertex_count(m)), t[3];
    elastori_info info;
    int f;
    memset(&info, 0, sizeof info);
    elastori_get_positions(m, x);
    t[0] = x[3 * v] + dx; t[1] = x[3 * v + 1] + dy; t[2] = x[3 * v + 2] + dz;
    elastori_set_drag(m, v, t);
    for (f = 0; f < frames; ++f) {
        elastori_step(m, NULL, &info);
        if (iters) *iters += info.newton_iterations;
    }
    elastori_clear_drag(m, v);
    free(x);
    if (last) *last = info;
    return info.status;
}

#endif
