/* make demo: the paper's Fig. 5 scene. A Miura-ori (6 x 6 panels, sector 60 deg, tilt 30 deg)
   pin-supported at 6 vertices of its boundary is dragged by its supports through a few form
   variations; each phase prints the frames' residuals, and the end prints the reactions. */
#define ELASTORI_IMPLEMENTATION
#include "../elastori.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>

#define M 6
#define N 6
#define NV ((M + 1) * (N + 1))

int main(void) {
    elastori_scene_params sp;
    elastori_model_desc desc;
    elastori_model *m;
    elastori_error err;
    elastori_info info;
    elastori_real coords[3 * NV], x[3 * NV], R[3 * NV];
    int sizes[M * N], fv[4 * M * N], nv, nf, ni, i, phase, f, rank, nullity;
    /* six supports: the four corners and the middles of the two long sides */
    const int supports[6] = {0, M, N * (M + 1), N * (M + 1) + M, (N / 2) * (M + 1), (N / 2) * (M + 1) + M};
    /* phases: which support moves, and by how much (x, y, z), over 8 frames each */
    const struct { int s; double d[3]; const char *what; } phases[4] = {
        {0, {0, 0, 1.2}, "lift corner 0"},
        {3, {0, 0, 1.2}, "lift the opposite corner: a twist"},
        {4, {0.8, 0, 0}, "push the middle of one side inwards"},
        {5, {-0.8, 0, -0.5}, "and the other: an anticlastic saddle"}};
    double sum[3], mom[3], scale;
    elastori_result res;

    memset(&sp, 0, sizeof sp);
    sp.kind = ELASTORI_SCENE_MIURA; sp.m = M; sp.n = N;
    res = elastori_scene_counts(&sp, &nv, &nf, &ni, &err);
    if (res == ELASTORI_OK) res = elastori_scene_generate(&sp, coords, sizes, fv, &desc, &err);
    desc.solver = ELASTORI_SOLVER_DENSE; /* the reference: it reports each frame's nullity */
    if (res == ELASTORI_OK) res = elastori_model_create(&desc, NULL, &m, &err);
    if (res != ELASTORI_OK) {
        fprintf(stderr, "demo: %s\n", err.message);
        return 1;
    }
    for (i = 0; i < 6; ++i) elastori_set_support(m, supports[i], 1);
    elastori_rank(m, NULL, &rank, &nullity);
    printf("Miura-ori %dx%d: %d vertices, %d edges, %d unknowns, %d equations\n", M, N, elastori_vertex_count(m),
           elastori_edge_count(m), elastori_unknown_count(m), elastori_equation_count(m));
    printf("6 pin supports: nullity %d = 3 x 6 (6 rigid motions + 11 elastic + 1 rigid-origami)\n\n", nullity);
    for (phase = 0; phase < 4; ++phase) {
        int v = supports[phases[phase].s], iters = 0;
        elastori_real t[3];
        elastori_get_positions(m, x);
        for (i = 0; i < 3; ++i) t[i] = x[3 * v + i] + (elastori_real)phases[phase].d[i];
        elastori_set_drag(m, v, t);
        for (f = 0; f < 8; ++f) {
            elastori_step(m, NULL, &info);
            iters += info.newton_iterations;
        }
        elastori_clear_drag(m, v);
        printf("%-40s %s, %2d Newton iterations in 8 frames, equilibrium %.1e, lengths %.1e, nullity %d\n",
               phases[phase].what, elastori_status_string(info.status), iters, (double)info.equilibrium_residual,
               (double)info.length_residual, info.nullity);
    }
    elastori_get_positions(m, x);
    elastori_get_reactions(m, R);
    printf("\nreactions at the supports (bending stiffness 1, unit panels):\n");
    sum[0] = sum[1] = sum[2] = mom[0] = mom[1] = mom[2] = 0;
    scale = 0;
    for (i = 0; i < 6; ++i) {
        int v = supports[i];
        const elastori_real *r = R + 3 * v, *p = x + 3 * v;
        printf("  vertex %2d at (% .4f, % .4f, % .4f)  R = (% .6f, % .6f, % .6f)\n", v, (double)p[0], (double)p[1], (double)p[2],
               (double)r[0], (double)r[1], (double)r[2]);
        sum[0] += r[0]; sum[1] += r[1]; sum[2] += r[2];
        mom[0] += p[1] * r[2] - p[2] * r[1]; mom[1] += p[2] * r[0] - p[0] * r[2]; mom[2] += p[0] * r[1] - p[1] * r[0];
        scale += sqrt((double)(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]));
    }
    printf("sum of reactions   (% .1e, % .1e, % .1e)\n", sum[0], sum[1], sum[2]);
    printf("moment of reactions (% .1e, % .1e, % .1e)\n", mom[0], mom[1], mom[2]);
    printf("bending energy %.6f\n", (double)elastori_bending_energy(m));
    elastori_model_destroy(m);
    /* the demo checks itself: a broken solver must not print a pretty table and exit 0 */
    if (info.status != ELASTORI_STATUS_CONVERGED || fabs(sum[0]) + fabs(sum[1]) + fabs(sum[2]) > 1e-9 * scale) {
        fprintf(stderr, "demo: did not reach a balanced equilibrium\n");
        return 1;
    }
    return 0;
}
