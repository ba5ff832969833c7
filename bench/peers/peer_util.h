/* Shared by the peer drivers (after elastori.h): a monotonic clock, a comparison for qsort, a
   2-norm, and the Miura-ori n x n of the peers' scene. */
#ifndef ELASTORI_PEER_UTIL_H
#define ELASTORI_PEER_UTIL_H
#include <math.h>
#include <time.h>

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}
static int cmp(const void *a, const void *b) { double x = *(const double *)a, y = *(const double *)b; return x < y ? -1 : x > y; }
static double nrm(const double *v, int n) { double s = 0; int i; for (i = 0; i < n; ++i) s += v[i] * v[i]; return sqrt(s); }

/* The generated Miura-ori n x n: fills desc (pointing at *coords, *sizes, *corners, which the
   caller frees) and returns the vertex count. */
static int peer_miura(int n, elastori_model_desc *desc, elastori_real **coords, int **sizes, int **corners) {
    elastori_scene_params p;
    elastori_error err;
    int nv, nf, ni;
    memset(&p, 0, sizeof p);
    p.kind = ELASTORI_SCENE_MIURA; p.m = n; p.n = n;
    elastori_scene_counts(&p, &nv, &nf, &ni, &err);
    *coords = (elastori_real *)malloc(sizeof **coords * 3 * (size_t)nv);
    *sizes = (int *)malloc(sizeof(int) * (size_t)nf);
    *corners = (int *)malloc(sizeof(int) * (size_t)ni);
    elastori_scene_generate(&p, *coords, *sizes, *corners, desc, &err);
    return nv;
}
#endif
