/* Paper Fig. 7: a kinematic surface. A Miura-ori tessellation held by 9 supports (a 3x3 grid of
   its vertices) is steered by moving the supports; their trajectories are drawn in red and the
   reactions in blue. The supports' paths are what a physical model's actuators would follow.
   With 9 supports the nullity is 27: the supports' positions are the surface's controls. */
#include "common.h"

#define FRAMES_FULL 50

int main(int argc, char **argv) {
    example ex;
    const int n = 8;
    elastori_scene_params p = {.kind = ELASTORI_SCENE_MIURA, .m = n, .n = n};
    int sup[9], i, j, f, frames;
    double *paths;
    elastori_real x0[3 * 81], x[3 * 81], x_mid[3 * 81];
    double rise = 0;
    elastori_model *m;
    elastori_info info;
    render_view view;
    char svg[512];
    example_init(&ex, argc, argv);
    frames = ex.fast ? 6 : FRAMES_FULL;
    printf("Fig. 7: Miura-ori %dx%d actuated by 9 supports (nullity 27)\n", n, n);
    m = example_scene(&ex, p, NULL);
    for (j = 0; j < 3; ++j)
        for (i = 0; i < 3; ++i) { sup[3 * j + i] = (4 * j) * (n + 1) + 4 * i; elastori_set_support(m, sup[3 * j + i], 1); }
    paths = (double *)malloc(sizeof(double) * 3 * 9 * (size_t)(frames + 1));
    elastori_get_positions(m, x0);
    /* two phases: the centre support is driven up, then two opposite corners down; a drag moves
       its vertex toward the target by at most max_step per frame and the rest of the sheet and
       the other supports follow as the equilibrium asks */
    for (f = 0; f <= frames; ++f) {
        if (f == 1) {
            elastori_real t[3] = {x0[3 * sup[4]], x0[3 * sup[4] + 1], x0[3 * sup[4] + 2] + 1.2f};
            elastori_set_drag(m, sup[4], t);
        }
        if (f == frames * 2 / 5 + 1) {
            elastori_real a[3], b[3];
            elastori_get_positions(m, x);
            rise = x[3 * sup[4] + 2] - x0[3 * sup[4] + 2];
            memcpy(x_mid, x, sizeof x_mid);
            a[0] = x[3 * sup[0]]; a[1] = x[3 * sup[0] + 1]; a[2] = x[3 * sup[0] + 2] - 0.8f;
            b[0] = x[3 * sup[8]]; b[1] = x[3 * sup[8] + 1]; b[2] = x[3 * sup[8] + 2] - 0.8f;
            elastori_clear_drags(m);
            elastori_set_drag(m, sup[0], a);
            elastori_set_drag(m, sup[8], b);
        }
        if (f) {
            elastori_step(m, NULL, &info);
            if (info.status != ELASTORI_STATUS_CONVERGED) {
                printf("  FAILED: frame %d %s\n", f, elastori_status_string(info.status));
                ex.failed = 1;
            }
        }
        elastori_get_positions(m, x);
        for (i = 0; i < 9; ++i)
            for (j = 0; j < 3; ++j) paths[3 * ((size_t)i * (frames + 1) + f) + j] = x[3 * sup[i] + j];
    }
    elastori_clear_drags(m);
    elastori_step(m, NULL, &info);
    printf("  phase 1: centre support up by %.3f (dragged 1.2); phase 2: corners down by %.3f and %.3f (dragged 0.8)\n", rise,
           x_mid[3 * sup[0] + 2] - x[3 * sup[0] + 2], x_mid[3 * sup[8] + 2] - x[3 * sup[8] + 2]);
    if (!ex.fast && (fabs(rise - 1.2) > 0.012 || fabs(x_mid[3 * sup[0] + 2] - x[3 * sup[0] + 2] - 0.8) > 0.008)) { /* arrived within 1% */
        printf("  FAILED: the supports did not follow their drags\n");
        ex.failed = 1;
    }
    example_check(&ex, m, "after the actuation", 27);
    memset(&view, 0, sizeof view);
    view.m = m; view.caption = "supports' trajectories (red), reactions (blue)"; view.azimuth_deg = 30; view.elevation_deg = 35;
    view.paths = paths; view.npaths = 9; view.path_len = frames + 1; view.reaction_color = "#1f5fd0";
    {
        char path[512];
        snprintf(path, sizeof path, "%s/fig7_kinematic.svg", ex.outdir);
        if (render_svg(path, "Fig. 7: kinematic surface actuated by 9 supports", &view, 1, 520, 380)) ex.failed = 1;
        snprintf(svg, sizeof svg, "%s", path);
    }
    example_save(&ex, m, "fig7_kinematic");
    free(paths);
    elastori_model_destroy(m);
    return example_finish(&ex, svg);
}
