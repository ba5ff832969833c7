/* Shared by the figure examples: build a scene, drag vertices frame by frame, check the state,
   write picture and state. `--fast` (used by make test) runs fewer frames and writes to build/. */
#ifndef ELASTORI_EXAMPLES_COMMON_H
#define ELASTORI_EXAMPLES_COMMON_H
#define ELASTORI_IMPLEMENTATION
#include "render.h"

typedef struct example {
    int fast, failed;
    const char *outdir;
    elastori_real *coords;
    int *sizes, *fv;
} example;

static inline void example_init(example *ex, int argc, char **argv) {
    memset(ex, 0, sizeof *ex);
    ex->fast = argc > 1 && !strcmp(argv[1], "--fast");
    ex->outdir = argc > 2 ? argv[2] : (ex->fast ? "build" : "docs");
}

static inline elastori_model *example_scene(example *ex, elastori_scene_params p, void (*edit)(elastori_model_desc *)) {
    int nv, nf, ni;
    elastori_model_desc d;
    elastori_model *m;
    elastori_error err;
    if (elastori_scene_counts(&p, &nv, &nf, &ni, &err)) { fprintf(stderr, "%s\n", err.message); exit(1); }
    ex->coords = (elastori_real *)realloc(ex->coords, sizeof(elastori_real) * 3 * (size_t)nv);
    ex->sizes = (int *)realloc(ex->sizes, sizeof(int) * (size_t)nf);
    ex->fv = (int *)realloc(ex->fv, sizeof(int) * (size_t)ni);
    if (elastori_scene_generate(&p, ex->coords, ex->sizes, ex->fv, &d, &err)) { fprintf(stderr, "%s\n", err.message); exit(1); }
    d.solver = ELASTORI_SOLVER_DENSE; /* the figures print the paper's nullities: the dense rank's */
    if (edit) edit(&d);
    if (elastori_model_create(&d, NULL, &m, &err)) { fprintf(stderr, "%s\n", err.message); exit(1); }
    return m;
}

/* Moves vertex v by (dx, dy, dz) over `frames` frames (the drag target walks with the frames). */
static inline elastori_info example_drag(elastori_model *m, int nd, const int *v, const double *delta, int frames) {
    int nv = elastori_vertex_count(m), f, i;
    elastori_real *x0 = (elastori_real *)malloc(sizeof(elastori_real) * 3 * (size_t)nv);
    elastori_info info;
    memset(&info, 0, sizeof info);
    elastori_get_positions(m, x0);
    for (f = 1; f <= frames; ++f) {
        for (i = 0; i < nd; ++i) {
            elastori_real t[3];
            int k;
            for (k = 0; k < 3; ++k) t[k] = x0[3 * v[i] + k] + (elastori_real)(delta[3 * i + k] * f / frames);
            elastori_set_drag(m, v[i], t);
        }
        elastori_step(m, NULL, &info);
    }
    for (f = 0; f < 8 && info.status == ELASTORI_STATUS_CONVERGED; ++f) elastori_step(m, NULL, &info); /* let the drags arrive */
    elastori_clear_drags(m);
    elastori_step(m, NULL, &info);
    free(x0);
    return info;
}

/* Equilibrium, lengths and the balance of the reactions; prints and records failures. */
static inline void example_check(example *ex, elastori_model *m, const char *what, int expect_nullity) {
    int nv = elastori_vertex_count(m), v, k, rank, nullity = -1;
    elastori_real *R = (elastori_real *)malloc(sizeof(elastori_real) * 3 * (size_t)nv);
    elastori_real *x = (elastori_real *)malloc(sizeof(elastori_real) * 3 * (size_t)nv);
    double sum[3] = {0, 0, 0}, mom[3] = {0, 0, 0}, scale = 0;
    elastori_info info;
    elastori_evaluate(m, NULL, &info);
    elastori_get_reactions(m, R);
    elastori_get_positions(m, x);
    for (v = 0; v < nv; ++v) {
        const elastori_real *r = R + 3 * v, *p = x + 3 * v;
        for (k = 0; k < 3; ++k) sum[k] += r[k];
        mom[0] += p[1] * r[2] - p[2] * r[1]; mom[1] += p[2] * r[0] - p[0] * r[2]; mom[2] += p[0] * r[1] - p[1] * r[0];
        scale += fabs(r[0]) + fabs(r[1]) + fabs(r[2]);
    }
    if (expect_nullity >= 0) elastori_rank(m, NULL, &rank, &nullity);
    printf("  %-38s equilibrium %.1e, lengths %.1e, |sum R| %.1e, |moment| %.1e, energy %.4f", what, (double)info.equilibrium_residual,
           (double)info.length_residual, fabs(sum[0]) + fabs(sum[1]) + fabs(sum[2]), fabs(mom[0]) + fabs(mom[1]) + fabs(mom[2]),
           (double)elastori_bending_energy(m));
    if (expect_nullity >= 0) printf(", nullity %d", nullity);
    printf("\n");
    if (info.status != ELASTORI_STATUS_CONVERGED || info.equilibrium_residual > 1e-10 || info.length_residual > 1e-10 ||
        fabs(sum[0]) + fabs(sum[1]) + fabs(sum[2]) > 1e-9 * (scale + 1e-30) + 1e-14 || (expect_nullity >= 0 && nullity != expect_nullity)) {
        printf("  FAILED: %s\n", what);
        ex->failed = 1;
    }
    free(R); free(x);
}

static inline void example_save(example *ex, elastori_model *m, const char *name) {
    char stem[400];
    snprintf(stem, sizeof stem, "%s/%s", ex->outdir, name);
    if (render_save_state(m, stem)) { printf("  FAILED: cannot write %s.fold / .obj\n", stem); ex->failed = 1; }
}

static inline int example_finish(example *ex, const char *svg) {
    printf("%s %s\n", ex->failed ? "FAILED, picture" : "ok, picture", svg);
    free(ex->coords); free(ex->sizes); free(ex->fv);
    return ex->failed;
}

static inline void example_svg(example *ex, const char *name, const char *title, const render_view *views, int n, char *out, size_t cap) {
    snprintf(out, cap, "%s/%s.svg", ex->outdir, name);
    if (render_svg(out, title, views, n, 340, 300)) { printf("  FAILED: cannot write %s\n", out); ex->failed = 1; }
}
#endif
