/* Shared by the peer drivers (after elastori.h): a monotonic clock, a comparison for qsort, a
   2-norm, and the peers' scenes (generated or read from FOLD files) with their supports and
   generic state. */
#ifndef ELASTORI_PEER_UTIL_H
#define ELASTORI_PEER_UTIL_H
#include <math.h>
#include <time.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}
static int cmp(const void *a, const void *b) { double x = *(const double *)a, y = *(const double *)b; return x < y ? -1 : x > y; }
static double nrm(const double *v, int n) { double s = 0; int i; for (i = 0; i < n; ++i) s += v[i] * v[i]; return sqrt(s); }

/* The peers' scenes: a generated Miura-ori or eggbox, or a crease pattern read from a FOLD
   file (crease and panel stiffness 1). A scene owns what its model description points at. */
typedef struct peer_scene {
    char name[64];  /* file stem: miura16, eggbox8, ethsim_herringbone_large */
    char label[64]; /* first column of the tables */
    elastori_model_desc desc;
    elastori_real *coords;
    int *sizes, *corners;
    elastori_scene_kind kind; /* generated scenes: the generator and its size */
    int size;
    elastori_fold fold;
    int is_fold;
    char why[600]; /* why a FOLD scene could not be made */
} peer_scene;

static void peer_scene_free(peer_scene *s) {
    free(s->coords); free(s->sizes); free(s->corners);
    if (s->is_fold) elastori_fold_free(&s->fold);
    memset(s, 0, sizeof *s);
}

static int peer_scene_generated(peer_scene *s, elastori_scene_kind kind, int n) {
    elastori_scene_params p;
    elastori_error err;
    int nv, nf, ni;
    memset(s, 0, sizeof *s);
    memset(&p, 0, sizeof p);
    p.kind = s->kind = kind; p.m = p.n = s->size = n;
    snprintf(s->name, sizeof s->name, "%s%d", kind == ELASTORI_SCENE_EGGBOX ? "eggbox" : "miura", n);
    snprintf(s->label, sizeof s->label, "%s %dx%d", kind == ELASTORI_SCENE_EGGBOX ? "eggbox" : "Miura", n, n);
    if (elastori_scene_counts(&p, &nv, &nf, &ni, &err)) return 0;
    s->coords = (elastori_real *)malloc(sizeof *s->coords * 3 * (size_t)nv);
    s->sizes = (int *)malloc(sizeof(int) * (size_t)nf);
    s->corners = (int *)malloc(sizeof(int) * (size_t)ni);
    return elastori_scene_generate(&p, s->coords, s->sizes, s->corners, &s->desc, &err) == ELASTORI_OK;
}

/* dir/stem.fold; 0 when it is absent or refused, with the reason in s->why */
static int peer_scene_fold(peer_scene *s, const char *dir, const char *stem) {
    char path[512], *text;
    FILE *fp;
    long len;
    elastori_error err;
    memset(s, 0, sizeof *s);
    snprintf(path, sizeof path, "%s/%s.fold", dir, stem);
    if (!(fp = fopen(path, "rb"))) { snprintf(s->why, sizeof s->why, "%s skipped: %s is absent", stem, path); return 0; }
    if (fseek(fp, 0, SEEK_END) || (len = ftell(fp)) < 0 || fseek(fp, 0, SEEK_SET)) {
        snprintf(s->why, sizeof s->why, "%s skipped: %s cannot be read", stem, path); fclose(fp); return 0;
    }
    text = (char *)malloc((size_t)len + 1);
    if (fread(text, 1, (size_t)len, fp) != (size_t)len) {
        snprintf(s->why, sizeof s->why, "%s skipped: %s cannot be read", stem, path); fclose(fp); free(text); return 0;
    }
    fclose(fp);
    if (elastori_fold_read(text, (size_t)len, 0, NULL, &s->fold, &err) != ELASTORI_OK) {
        snprintf(s->why, sizeof s->why, "%s refused: %s", stem, err.message); free(text); return 0;
    }
    free(text);
    s->is_fold = 1;
    snprintf(s->name, sizeof s->name, "%s", stem);
    snprintf(s->label, sizeof s->label, "%s", stem);
    return elastori_fold_desc(&s->fold, 1, 1, &s->desc) == ELASTORI_OK;
}

/* Six supports: generated scenes, evenly along the boundary; FOLD sheets, the vertices nearest
   to the corners of the bounding box and the midpoints of two sides. Returns the unit of the
   drags: 1 for the generated scenes (edges of about 1), the mean edge length of a FOLD sheet. */
static double peer_supports(const peer_scene *s, elastori_model *m, int *sup) {
    int nv = elastori_vertex_count(m), ne = elastori_edge_count(m), i, k;
    double lbar = 1;
    if (!s->is_fold) {
        elastori_scene_params p;
        int cyc[1024], c;
        memset(&p, 0, sizeof p);
        p.kind = s->kind; p.m = p.n = s->size;
        c = elastori_scene_boundary(&p, cyc, 1024);
        for (k = 0; k < 6; ++k) sup[k] = cyc[(long)k * c / 6];
    } else {
        elastori_real *x = (elastori_real *)malloc(sizeof *x * 3 * (size_t)nv);
        double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
        elastori_get_positions(m, x);
        lbar = 0;
        for (i = 0; i < ne; ++i) {
            int u = 0, v = 0;
            double l2 = 0;
            elastori_edge_info(m, i, &u, &v, NULL, NULL, NULL);
            for (k = 0; k < 3; ++k) l2 += ((double)x[3 * u + k] - x[3 * v + k]) * ((double)x[3 * u + k] - x[3 * v + k]);
            lbar += sqrt(l2) / ne;
        }
        for (i = 0; i < nv; ++i)
            for (k = 0; k < 2; ++k) { if (x[3 * i + k] < lo[k]) lo[k] = x[3 * i + k]; if (x[3 * i + k] > hi[k]) hi[k] = x[3 * i + k]; }
        for (k = 0; k < 6; ++k) {
            const double px[6] = {0, 1, 1, 0, 0.5, 0.5}, py[6] = {0, 0, 1, 1, 0, 1};
            double tx = lo[0] + px[k] * (hi[0] - lo[0]), ty = lo[1] + py[k] * (hi[1] - lo[1]), best = 1e300;
            for (i = 0; i < nv; ++i) {
                double dd = (x[3 * i] - tx) * (x[3 * i] - tx) + (x[3 * i + 1] - ty) * (x[3 * i + 1] - ty);
                if (dd < best) { best = dd; sup[k] = i; }
            }
        }
        free(x);
    }
    for (k = 0; k < 6; ++k) elastori_set_support(m, sup[k], 1);
    return lbar;
}

/* The generic state of the peers' scene: three frames (called for `frames` of them) each
   raising supports #0 and #2 by 0.2 units. Returns the frames converged. */
static int peer_generic_state(elastori_model *m, const int *sup, double unit, int frames) {
    int nv = elastori_vertex_count(m), i, k, ok = 0;
    elastori_real *x = (elastori_real *)malloc(sizeof *x * 3 * (size_t)nv);
    for (k = 0; k < frames; ++k) {
        elastori_info info;
        elastori_get_positions(m, x);
        for (i = 0; i < 2; ++i) {
            elastori_real t[3];
            t[0] = x[3 * sup[2 * i]]; t[1] = x[3 * sup[2 * i] + 1]; t[2] = (elastori_real)(x[3 * sup[2 * i] + 2] + 0.2 * unit);
            elastori_set_drag(m, sup[2 * i], t);
        }
        elastori_step(m, NULL, &info);
        ok += info.status == ELASTORI_STATUS_CONVERGED;
    }
    elastori_clear_drags(m);
    free(x);
    return ok;
}
#endif
