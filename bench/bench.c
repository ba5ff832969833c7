/* make bench: per-frame cost of the back-ends on the paper's scenes during a scripted drag.

   For each scene, back-end and (in the float build) precision: median and 95th-percentile frame
   time, Newton iterations, factorizations and refinement steps per frame, the residual reached,
   memory, and the time one frame needs to reach relative residuals of 1e-4, 1e-6, 1e-9 and
   1e-12. Writes a Markdown fragment to stdout, a progress line per run to stderr, and (double
   build) the SVG of residual against time. Wall times on a shared machine are noisy: the
   medians, and ratios taken within one run, are the figures to read.

   The scripted drag (as in ../shared/anchors/peer-solves.md): 6 supports evenly spaced on the
   boundary cycle; 3 warm-up frames raising supports #0 and #2 by 0.2 each; then the timed
   frames, each moving support #0 by 0.05 along a circle and support #3 by 0.03 in z. */
#define _POSIX_C_SOURCE 200809L
#define ELASTORI_IMPLEMENTATION
#include "../elastori.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include <time.h>

typedef elastori_real real;

#include "peers/peer_util.h"
#include "../examples/thread_pool.h" /* the two-worker rows */ /* now(), and the FOLD scenes with their supports (shared with the peers) */

typedef struct run_result {
    int ok;
    double median_ms, p95_ms, mean_ms;
    double newton, factorizations, refinements; /* per frame */
    double eq, len;                              /* worst over the timed frames */
    size_t memory;
    int unknowns, vertices;
    double reach_ms[4];                          /* time to 1e-4, 1e-6, 1e-9, 1e-12 */
    double curve_t[64], curve_r[64];             /* residual against time for the SVG */
    int curve_n;
    double drift;                                /* for the linear-tolerance trade */
    int converged;                               /* timed frames that converged */
} run_result;

/* A generated scene on six boundary supports (the peers' scene, peer_util.h); sc owns its
   description and is freed by the caller. */
static tp_pool *g_pool; /* non-NULL: models are made with its workers */

static elastori_model *make_scene(elastori_scene_kind kind, int size, elastori_solver solver, int *sup, peer_scene *sc) {
    elastori_model *m;
    elastori_error err;
    if (!peer_scene_generated(sc, kind, size)) return NULL;
    sc->desc.solver = solver;
    if (g_pool && g_pool->workers > 1) {
        sc->desc.worker_count = g_pool->workers;
        sc->desc.enqueue_task = tp_enqueue; sc->desc.finish_task = tp_finish; sc->desc.user_task_context = g_pool;
    }
    if (elastori_model_create(&sc->desc, NULL, &m, &err)) { fprintf(stderr, "bench: %s\n", err.message); return NULL; }
    peer_supports(sc, m, sup);
    return m;
}

static void move(elastori_model *m, int v, double dx, double dy, double dz) {
    int nv = elastori_vertex_count(m);
    real *x = (real *)malloc(sizeof(real) * 3 * (size_t)nv), t[3];
    elastori_get_positions(m, x);
    t[0] = x[3 * v] + (real)dx; t[1] = x[3 * v + 1] + (real)dy; t[2] = x[3 * v + 2] + (real)dz;
    elastori_set_drag(m, v, t);
    free(x);
}

/* The timed frames go through this function so that `valgrind --tool=callgrind
   --toggle-collect=timed_step` counts their instructions only (bench/run.sh). */
__attribute__((noinline)) static void timed_step(elastori_model *m, const elastori_settings *s, elastori_info *info) {
    elastori_step(m, s, info);
}

static real g_tolerance = 0; /* settings.tolerance of the runs (0: the default) */

/* The scripted drag on supports sup[6], distances in `unit` (1 for the generators; the mean edge
   length for files): 3 warm-up frames, then `frames` timed ones. Fills the per-frame figures of
   out (Newton, factorizations, refinements averaged; worst residuals; medians; converged). */
static void scripted_drag(elastori_model *m, const int *sup, double unit, const elastori_settings *s, int frames, run_result *out) {
    elastori_info info;
    double *times = (double *)malloc(sizeof(double) * (size_t)frames);
    int f;
    for (f = 0; f < 3; ++f) { /* warm-up: the generic state of the peers' scene */
        move(m, sup[0], 0, 0, 0.2 * unit); move(m, sup[2], 0, 0, 0.2 * unit);
        elastori_step(m, s, &info);
    }
    elastori_clear_drags(m);
    for (f = 0; f < frames; ++f) {
        double a = 2 * 3.14159265358979 * f / 16, t0;
        move(m, sup[0], 0.05 * unit * cos(a), 0.05 * unit * sin(a), 0);
        move(m, sup[3], 0, 0, 0.03 * unit);
        t0 = now();
        timed_step(m, s, &info);
        times[f] = (now() - t0) * 1e3;
        out->newton += info.newton_iterations; out->factorizations += info.factorizations; out->refinements += info.refinements;
        if (info.equilibrium_residual > out->eq) out->eq = info.equilibrium_residual;
        if (info.length_residual > out->len) out->len = info.length_residual;
        out->converged += info.status == ELASTORI_STATUS_CONVERGED;
    }
    out->ok = out->converged == frames ? 1 : -1;
    for (f = 0; f < frames; ++f) out->mean_ms += times[f] / frames;
    out->newton /= frames; out->factorizations /= frames; out->refinements /= frames;
    qsort(times, (size_t)frames, sizeof(double), cmp);
    out->median_ms = times[frames / 2];
    out->p95_ms = times[(int)(0.95 * (frames - 1) + 0.5)];
    free(times);
}

static void run_scene(elastori_scene_kind kind, int size, elastori_solver solver, int frames, real linear_tol, run_result *out,
                      real *final_x) {
    peer_scene sc;
    int sup[6], i, k;
    elastori_model *m = make_scene(kind, size, solver, sup, &sc);
    elastori_settings s;
    elastori_info info;
    memset(out, 0, sizeof *out);
    if (!m) { peer_scene_free(&sc); return; }
    memset(&s, 0, sizeof s);
    s.linear_tolerance = linear_tol;
    s.tolerance = g_tolerance;
    out->memory = elastori_model_memory(m);
    out->unknowns = elastori_unknown_count(m);
    out->vertices = elastori_vertex_count(m);
    scripted_drag(m, sup, 1, &s, frames, out);
    if (final_x) elastori_get_positions(m, final_x);
    /* time to a tolerance: the same next frame from the same state, one Newton iteration at a
       time (max_newton = 1 per call), timing each and recording the residual reached */
    {
        int n = elastori_unknown_count(m);
        real *z0 = (real *)malloc(sizeof(real) * (size_t)n);
        double targets[4] = {1e-4, 1e-6, 1e-9, 1e-12}, t = 0;
        elastori_settings one = s;
        elastori_get_z(m, z0);
        move(m, sup[0], 0.05, 0, 0);
        one.max_newton = 1;
        for (k = 0; k < 4; ++k) out->reach_ms[k] = -1;
        for (i = 0; i < 12; ++i) {
            double t0 = now(), r;
            elastori_step(m, &one, &info);
            t += (now() - t0) * 1e3;
            if (i == 0) elastori_clear_drags(m); /* the first call projects; the rest only correct */
            r = info.equilibrium_residual > info.length_residual ? info.equilibrium_residual : info.length_residual;
            if (out->curve_n < 64) { out->curve_t[out->curve_n] = t; out->curve_r[out->curve_n] = r > 1e-17 ? r : 1e-17; out->curve_n++; }
            for (k = 0; k < 4; ++k) if (out->reach_ms[k] < 0 && r <= targets[k]) out->reach_ms[k] = t;
            if (info.status == ELASTORI_STATUS_CONVERGED) break;
        }
        elastori_set_z(m, z0);
        free(z0);
    }
    elastori_model_destroy(m);
    peer_scene_free(&sc);
}

/* The largest crease patterns of ../shared/fold (FOLD_DIR), sparse back-end, creases and panels
   of stiffness 1: a flat sheet, so the drag starts at a bifurcation point. Supports: the
   vertices nearest to the corners of the bounding box and the midpoints of two sides; three
   warm-up frames raise supports #0 and #2 by 0.2 mean edge lengths, then each timed frame moves
   support #0 by 0.05 along a circle and raises support #3 by 0.03 (as for the Miura-ori). */
#ifndef FOLD_DIR
#define FOLD_DIR "../shared/fold"
#endif
static void bench_fold(const char *name, int frames) {
    peer_scene sc;
    elastori_model *m;
    elastori_error err;
    elastori_settings s;
    run_result r;
    int nv, sup[6];
    double unit;
    if (!peer_scene_fold(&sc, FOLD_DIR, name)) { printf("| %s | (%s) |\n", name, sc.why); peer_scene_free(&sc); return; }
    sc.desc.solver = ELASTORI_SOLVER_SPARSE;
    if (elastori_model_create(&sc.desc, NULL, &m, &err) != ELASTORI_OK) {
        printf("| %s | (refused: %s) |\n", name, err.message); peer_scene_free(&sc); return;
    }
    nv = elastori_vertex_count(m);
    unit = peer_supports(&sc, m, sup);
    memset(&s, 0, sizeof s);
    memset(&r, 0, sizeof r);
    scripted_drag(m, sup, unit, &s, frames, &r);
    printf("| %s | %d | %d | %.3g | %.3g | %.2f | %.2f | %.1f | %.1e | %d of %d | %.0f |\n", name, nv, elastori_unknown_count(m),
           r.median_ms, r.p95_ms, r.newton, r.factorizations, r.refinements, r.eq > r.len ? r.eq : r.len, r.converged, frames,
           (double)elastori_model_memory(m) / nv);
    elastori_model_destroy(m);
    peer_scene_free(&sc);
}

static void fmt_reach(char *buf, size_t n, double v) {
    if (v < 0) snprintf(buf, n, "-");
    else snprintf(buf, n, "%.3g", v);
}

/* least-squares slope of log(time) against log(unknowns) */
static double growth(const double *t, const int *u, int n) {
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    int i, c = 0;
    for (i = 0; i < n; ++i) {
        double x, y;
        if (!(t[i] > 0)) continue;
        x = log((double)u[i]); y = log(t[i]);
        sx += x; sy += y; sxx += x * x; sxy += x * y; c++;
    }
    if (c < 2) return 0;
    return (c * sxy - sx * sy) / (c * sxx - sx * sx);
}

typedef struct series {
    const char *name;
    run_result r;
} series;

static void write_svg(const char *path, series *s, int ns) {
    FILE *f = fopen(path, "w");
    int i, k;
    double tmin = 1e9, tmax = 0;
    const char *colors[6] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};
    if (!f) return;
    for (i = 0; i < ns; ++i)
        for (k = 0; k < s[i].r.curve_n; ++k) {
            if (s[i].r.curve_t[k] < tmin) tmin = s[i].r.curve_t[k];
            if (s[i].r.curve_t[k] > tmax) tmax = s[i].r.curve_t[k];
        }
    if (!(tmin > 0)) tmin = 1e-3;
    tmin = pow(10, floor(log10(tmin))); tmax = pow(10, ceil(log10(tmax)));
    fprintf(f, "<svg xmlns='http://www.w3.org/2000/svg' width='640' height='420' font-family='sans-serif' font-size='12'>\n");
    fprintf(f, "<rect width='640' height='420' fill='white'/>\n<text x='320' y='20' text-anchor='middle' font-size='14'>"
               "One frame of the scripted drag: residual reached against time (Newton iterations as points)</text>\n");
    fprintf(f, "<rect x='70' y='40' width='400' height='330' fill='none' stroke='black'/>\n");
    for (k = 0; k <= 16; k += 4) {
        double y = 40 + 330.0 * k / 16;
        fprintf(f, "<text x='64' y='%.0f' text-anchor='end'>1e-%d</text><line x1='70' x2='470' y1='%.0f' y2='%.0f' stroke='#ddd'/>\n",
                y + 4, k, y, y);
    }
    for (k = (int)floor(log10(tmin)); k <= (int)ceil(log10(tmax)); ++k) {
        double x = 70 + 400.0 * (k - log10(tmin)) / (log10(tmax) - log10(tmin));
        fprintf(f, "<text x='%.0f' y='388' text-anchor='middle'>1e%d ms</text><line y1='40' y2='370' x1='%.0f' x2='%.0f' stroke='#ddd'/>\n",
                x, k, x, x);
    }
    fprintf(f, "<text x='270' y='410' text-anchor='middle'>time within the frame (ms, log)</text>\n");
    fprintf(f, "<text x='18' y='205' transform='rotate(-90 18 205)' text-anchor='middle'>relative residual (log)</text>\n");
    for (i = 0; i < ns; ++i) {
        const char *c = colors[i % 6];
        fprintf(f, "<polyline fill='none' stroke='%s' stroke-width='2' points='", c);
        for (k = 0; k < s[i].r.curve_n; ++k) {
            double x = 70 + 400.0 * (log10(s[i].r.curve_t[k]) - log10(tmin)) / (log10(tmax) - log10(tmin));
            double y = 40 + 330.0 * (-log10(s[i].r.curve_r[k])) / 16;
            fprintf(f, "%.1f,%.1f ", x, y > 370 ? 370 : y);
        }
        fprintf(f, "'/>\n");
        for (k = 0; k < s[i].r.curve_n; ++k) {
            double x = 70 + 400.0 * (log10(s[i].r.curve_t[k]) - log10(tmin)) / (log10(tmax) - log10(tmin));
            double y = 40 + 330.0 * (-log10(s[i].r.curve_r[k])) / 16;
            fprintf(f, "<circle cx='%.1f' cy='%.1f' r='3' fill='%s'/>\n", x, y > 370 ? 370 : y, c);
        }
        fprintf(f, "<rect x='485' y='%d' width='14' height='4' fill='%s'/><text x='505' y='%d'>%s</text>\n", 52 + 18 * i, c, 57 + 18 * i,
                s[i].name);
    }
    fprintf(f, "</svg>\n");
    fclose(f);
}

int main(int argc, char **argv) {
    const char *prec = sizeof(real) == 4 ? "float" : "double";
    if ((argc == 5 || argc == 6) && !strcmp(argv[1], "--frames")) { /* bench --frames SIZE dense|sparse|cg FRAMES [WORKERS] */
        run_result r;
        tp_pool pool;
        if (argc == 6 && atoi(argv[5]) > 1) { tp_pool_start(&pool, atoi(argv[5])); g_pool = &pool; }
        elastori_solver solver = !strcmp(argv[3], "cg")       ? ELASTORI_SOLVER_CG
                                 : !strcmp(argv[3], "sparse") ? ELASTORI_SOLVER_SPARSE
                                                              : ELASTORI_SOLVER_DENSE;
        run_scene(ELASTORI_SCENE_MIURA, atoi(argv[2]), solver, atoi(argv[4]), 0, &r, NULL);
        printf("%d %.3g %.3g %.3g %.4g %.4g\n", r.ok, r.newton, r.factorizations, r.refinements, r.median_ms, r.mean_ms);
        if (g_pool) tp_pool_stop(g_pool);
        return r.ok == 1 ? 0 : 1;
    }
    if (argc == 4 && !strcmp(argv[1], "--fold")) { /* bench --fold NAME FRAMES: one crease pattern's drag row */
        bench_fold(argv[2], atoi(argv[3]));
        return 0;
    }
    int quick = argc > 1 && !strcmp(argv[1], "--quick");
    int dense_only = argc > 1 && !strcmp(argv[argc - 1], "--dense-only");
    int sizes[5] = {4, 8, 16, 32, 64}, i;
    series svg[8];
    int nsvg = 0;
    double tsp[5];
    int usp[5];
#ifdef ELASTORI_USE_BLAS
    printf("\n## %s, dense back-end with CBLAS (OpenBLAS, OPENBLAS_NUM_THREADS=1)\n\n", prec);
#else
    printf("\n## %s\n\n", prec);
#endif
    printf("| scene | back-end | unknowns | frame median ms | p95 ms | Newton / frame | factorizations / frame | refinement (sparse) or "
           "Krylov (CG) steps / frame | worst equilibrium | worst length | to 1e-4 ms | 1e-6 | 1e-9 | 1e-12 | memory KiB | bytes / vertex "
           "|\n");
    printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (i = 0; i < 5; ++i) {
        int b;
        for (b = 0; b < 3; ++b) {
            elastori_solver solver = b == 2 ? ELASTORI_SOLVER_CG : b ? ELASTORI_SOLVER_SPARSE : ELASTORI_SOLVER_DENSE;
            const char *bname = b == 2 ? "matrix-free (CG, Jacobi)" : b ? "sparse" : "dense";
            int frames = quick ? 5 : (sizes[i] >= 64 ? 12 : 40);
            run_result r;
            char a[4][32];
            int k;
            if (solver == ELASTORI_SOLVER_DENSE && sizes[i] > (quick ? 8 : 16)) continue;
            if (dense_only && solver != ELASTORI_SOLVER_DENSE) continue;
            if (solver == ELASTORI_SOLVER_CG && sizes[i] > 8) continue; /* 1e4-1e5 iterations per solve beyond */
            if (solver == ELASTORI_SOLVER_CG) frames = quick ? 2 : 5;
            if (solver == ELASTORI_SOLVER_DENSE && sizes[i] == 16) frames = 3;
            if (quick && sizes[i] > 16) continue;
            fprintf(stderr, "bench (%s): miura %dx%d, %s, %d frames...\n", prec, sizes[i], sizes[i], bname, frames);
            run_scene(ELASTORI_SCENE_MIURA, sizes[i], solver, frames, 0, &r, NULL);
            for (k = 0; k < 4; ++k) fmt_reach(a[k], sizeof a[k], r.reach_ms[k]);
            printf("| miura %dx%d | %s | %d | %.3g | %.3g | %.2f | %.2f | %.1f | %.1e | %.1e | %s | %s | %s | %s | %.0f | %.0f |%s\n",
                   sizes[i], sizes[i], bname, r.unknowns, r.median_ms, r.p95_ms, r.newton, r.factorizations, r.refinements, r.eq, r.len,
                   a[0], a[1], a[2], a[3], r.memory / 1024.0, (double)r.memory / r.vertices,
                   r.ok == 1 ? "" : " (not all frames converged)");
            if (b == 1) { tsp[i] = r.median_ms; usp[i] = r.unknowns; }
            if (nsvg < 8 && ((b && (sizes[i] == 8 || (b == 1 && sizes[i] == 32))) || (!b && sizes[i] == 8))) {
                static char names[8][48];
                snprintf(names[nsvg], sizeof names[nsvg], "miura %dx%d %s", sizes[i], sizes[i],
                         b == 2 ? "matrix-free"
                         : b    ? "sparse"
                                : "dense");
                svg[nsvg].name = names[nsvg]; svg[nsvg].r = r; nsvg++;
            }
            fflush(stdout);
        }
    }
    {
        run_result r;
        char a[4][32];
        int k, b;
        for (b = 0; b < (dense_only ? 1 : 2); ++b) {
            fprintf(stderr, "bench (%s): eggbox 8x8, %s...\n", prec, b ? "sparse" : "dense");
            run_scene(ELASTORI_SCENE_EGGBOX, 8, b ? ELASTORI_SOLVER_SPARSE : ELASTORI_SOLVER_DENSE, quick ? 5 : 40, 0, &r, NULL);
            for (k = 0; k < 4; ++k) fmt_reach(a[k], sizeof a[k], r.reach_ms[k]);
            printf("| eggbox 8x8 | %s | %d | %.3g | %.3g | %.2f | %.2f | %.1f | %.1e | %.1e | %s | %s | %s | %s | %.0f | %.0f |%s\n",
                   b ? "sparse" : "dense", r.unknowns, r.median_ms, r.p95_ms, r.newton, r.factorizations, r.refinements, r.eq, r.len, a[0],
                   a[1], a[2], a[3], r.memory / 1024.0, (double)r.memory / r.vertices, r.ok == 1 ? "" : " (not all frames converged)");
        }
    }
    if (dense_only) return 0;
    {
        int n = quick ? 3 : 5;
        printf("\nGrowth of the sparse back-end's median frame time with the unknowns (Miura n = 4..%d): "
               "exponent %.2f over all sizes, %.2f over the largest three.\n", sizes[n - 1], growth(tsp, usp, n),
               growth(tsp + n - 3, usp + n - 3, 3));
    }
    /* the speed/accuracy trade of the sparse back-end's linear tolerance */
    if (!quick || 1) {
        int size = quick ? 8 : 32, nv = (size + 1) * (size + 1), k;
        real *x_ref = (real *)malloc(sizeof(real) * 3 * (size_t)nv), *x = (real *)malloc(sizeof(real) * 3 * (size_t)nv);
        real tols[3] = {0, (real)1e-9, (real)1e-6};
        run_result r;
        printf("\nSparse back-end, Miura %dx%d, the linear tolerance traded for speed (same scripted drag, %d frames):\n\n", size, size,
               quick ? 5 : 40);
        printf("| linear_tolerance | frame median ms | refinement steps / frame | factorizations / frame | max position difference to the "
               "default (mean edge lengths) |\n|---|---|---|---|---|\n");
        for (k = 0; k < 3; ++k) {
            double d = 0;
            int j;
            if (sizeof(real) == 4 && k > 0) break;
            fprintf(stderr, "bench (%s): miura %dx%d sparse, linear tolerance %g...\n", prec, size, size, (double)tols[k]);
            run_scene(ELASTORI_SCENE_MIURA, size, ELASTORI_SOLVER_SPARSE, quick ? 5 : 40, tols[k], &r, k ? x : x_ref);
            if (k) for (j = 0; j < 3 * nv; ++j) if (fabs(x[j] - x_ref[j]) > d) d = fabs(x[j] - x_ref[j]);
            printf("| %s | %.3g | %.1f | %.2f | %s%.1e |\n", k ? (k == 1 ? "1e-9" : "1e-6") : "default (1e-12)", r.median_ms, r.refinements,
                   r.factorizations, k ? "" : "(reference) ", d);
        }
        free(x_ref); free(x);
    }
    /* the matrix-free issue's targets are stated for frames corrected to a relative residual of
       1e-9: the same drag at tolerance 1e-9, with the projection solved to 1e-6 */
    if (sizeof(real) == 8) {
        int n = quick ? 2 : 3, k;
        int tsz[3] = {16, 32, 64};
        double tt[3];
        int tu[3];
        run_result r;
        printf("\nSparse back-end at the matrix-free issue's setting (tolerance 1e-9, linear_tolerance 1e-6; targets: 32x32 <= 16 ms, "
               "64x64 <= 50 ms, growth <= 1.2):\n\n");
        printf("| scene | frame median ms | p95 ms | Newton / frame | refinement steps / frame | factorizations / frame | worst "
               "equilibrium | memory bytes / vertex |\n|---|---|---|---|---|---|---|---|\n");
        g_tolerance = (real)1e-9;
        for (k = 0; k < n; ++k) {
            fprintf(stderr, "bench (%s): miura %dx%d sparse at tolerance 1e-9...\n", prec, tsz[k], tsz[k]);
            run_scene(ELASTORI_SCENE_MIURA, tsz[k], ELASTORI_SOLVER_SPARSE, quick ? 5 : (tsz[k] >= 64 ? 12 : 40), (real)1e-6, &r, NULL);
            printf("| miura %dx%d | %.3g | %.3g | %.2f | %.1f | %.2f | %.1e | %.0f |%s\n", tsz[k], tsz[k], r.median_ms, r.p95_ms, r.newton,
                   r.refinements, r.factorizations, r.eq, (double)r.memory / r.vertices, r.ok == 1 ? "" : " (not all frames converged)");
            tt[k] = r.median_ms; tu[k] = r.unknowns;
        }
        g_tolerance = 0;
        printf("\nGrowth exponent over these sizes: %.2f.\n", growth(tt, tu, n));
    }
    /* two workers through the host's task callbacks (examples/thread_pool.h) against one, the
       runs interleaved so that the machine's drift falls on both */
    if (sizeof(real) == 8) {
        int k, setting, w, rep;
        int wsz[3] = {16, 32, 64};
        tp_pool pool;
        printf("\nWorkers: desc.worker_count 2 with examples/thread_pool.h against 1, the sparse back-end, the same scripted drag; "
               "runs interleaved (1, 2, 1, 2 workers), each run's median frame, the better of a worker count's two runs; the speed-up "
               "is their ratio:\n\n");
        printf("| scene | setting | 1 worker ms | 2 workers ms | speed-up | Newton / frame (1, 2) | converged |\n");
        printf("|---|---|---|---|---|---|---|\n");
        tp_pool_start(&pool, 2);
        for (setting = 0; setting < 2; ++setting)
            for (k = quick ? 1 : 0; k < (quick ? 2 : 3); ++k) {
                double med[2][2];
                run_result r[2];
                fprintf(stderr, "bench (%s): miura %dx%d, 1 and 2 workers...\n", prec, wsz[k], wsz[k]);
                g_tolerance = setting ? (real)1e-9 : 0;
                for (rep = 0; rep < 2; ++rep)
                    for (w = 0; w < 2; ++w) {
                        g_pool = w ? &pool : NULL;
                        run_scene(ELASTORI_SCENE_MIURA, wsz[k], ELASTORI_SOLVER_SPARSE, quick ? 5 : (wsz[k] >= 64 ? 12 : 40),
                                  setting ? (real)1e-6 : 0, &r[w], NULL);
                        med[w][rep] = r[w].median_ms;
                    }
                g_pool = NULL;
                g_tolerance = 0;
                {
                    double m1 = med[0][0] < med[0][1] ? med[0][0] : med[0][1], m2 = med[1][0] < med[1][1] ? med[1][0] : med[1][1];
                    printf("| miura %dx%d | %s | %.3g | %.3g | %.2f | %.2f, %.2f | %s |\n", wsz[k], wsz[k],
                           setting ? "tolerance 1e-9, linear 1e-6" : "default", m1, m2, m1 / m2, r[0].newton, r[1].newton,
                           r[0].ok == 1 && r[1].ok == 1 ? "all" : "not all");
                }
                fflush(stdout);
            }
        tp_pool_stop(&pool);
    }
    if (sizeof(real) == 8) {
        const char *files[3] = {"ethsim_herringbone_large", "ethsim_hugehuffman", "origamisim_BoxPleatPyramid"};
        int k;
        printf("\nThe largest crease patterns of ../shared/fold, sparse back-end, default settings (flat sheets: the drag starts at a "
               "bifurcation point; supports at the bounding box's corners and two side midpoints, the Miura-ori's drag in mean edge "
               "lengths):\n\n");
        printf("| pattern | vertices | unknowns | frame median ms | p95 ms | Newton / frame | factorizations / frame | refinement steps / "
               "frame | worst residual | converged frames | memory bytes / vertex |\n");
        printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
        for (k = 0; k < (quick ? 1 : 3); ++k) {
            fprintf(stderr, "bench (%s): %s, sparse...\n", prec, files[k]);
            bench_fold(files[k], quick ? 3 : (k == 2 ? 8 : 16));
            fflush(stdout);
        }
    }
    if (sizeof(real) == 8) write_svg("bench/residual_vs_time.svg", svg, nsvg);
    return 0;
}
