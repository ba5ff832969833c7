/* Paper Fig. 6: an eggbox on 4 pin supports, form variations from different initial rigid
   states. Bending an eggbox is synclastic (a dome), a Miura-ori anticlastic (Schenk and
   Guest); twisting the eggbox's corners gives an anticlastic form. The example measures the
   sign of the two principal bendings of the mid-lines and checks it. */
#include "common.h"

/* bending along the two diagonals through the centre: the centre's height above the average
   of the diagonal's two corners (same signs: synclastic; opposite: anticlastic) */
static void bendings(elastori_model *m, int n, double *b1, double *b2) {
    elastori_real x[3 * 121];
    int c = (n / 2) * (n + 1) + n / 2;
    elastori_get_positions(m, x);
    *b1 = x[3 * c + 2] - (x[2] + x[3 * (n * (n + 1) + n) + 2]) / 2;
    *b2 = x[3 * c + 2] - (x[3 * n + 2] + x[3 * (n * (n + 1)) + 2]) / 2;
}

int main(int argc, char **argv) {
    example ex;
    const int n = 8;
    elastori_scene_params p1 = {.kind = ELASTORI_SCENE_EGGBOX, .m = n, .n = n, .height = 0.3f};
    elastori_scene_params p2 = {.kind = ELASTORI_SCENE_EGGBOX, .m = n, .n = n, .height = 0.5f};
    const int corners[4] = {0, n, n * (n + 1), n * (n + 1) + n};
    const double in[12] = {0.7, 0.7, 0, -0.7, 0.7, 0, 0.7, -0.7, 0, -0.7, -0.7, 0};
    const double twist[12] = {0, 0, 1.0, 0, 0, -1.0, 0, 0, -1.0, 0, 0, 1.0};
    elastori_model *a, *b;
    render_view views[2];
    char svg[512];
    double ax, ay, bx, by, a0x, a0y, b0x, b0y;
    int k;
    example_init(&ex, argc, argv);
    printf("Fig. 6: eggbox %dx%d on its 4 corners (nullity 3 x 4 = 12)\n", n, n);
    a = example_scene(&ex, p1, NULL);
    b = example_scene(&ex, p2, NULL);
    for (k = 0; k < 4; ++k) { elastori_set_support(a, corners[k], 1); elastori_set_support(b, corners[k], 1); }
    bendings(a, n, &a0x, &a0y);
    bendings(b, n, &b0x, &b0y);
    example_drag(a, 4, corners, in, ex.fast ? 4 : 12);
    example_drag(b, 4, corners, twist, ex.fast ? 4 : 12);
    example_check(&ex, a, "height 0.3, corners pulled in", 12);
    example_check(&ex, b, "height 0.5, corners twisted", 12);
    bendings(a, n, &ax, &ay);
    bendings(b, n, &bx, &by);
    ax -= a0x; ay -= a0y; bx -= b0x; by -= b0y;
    printf("  diagonal bendings: pulled in (%+.3f, %+.3f) %s; twisted (%+.3f, %+.3f) %s\n", ax, ay,
           ax * ay > 0 ? "same sign: synclastic" : "opposite", bx, by, bx * by < 0 ? "opposite signs: anticlastic" : "same sign");
    if (!(ax * ay > 0)) { printf("  FAILED: the pulled-in eggbox is not synclastic\n"); ex.failed = 1; }
    if (!(bx * by < 0)) { printf("  FAILED: the twisted eggbox is not anticlastic\n"); ex.failed = 1; }
    memset(views, 0, sizeof views);
    views[0].m = a; views[0].caption = "synclastic (corners pulled in)"; views[0].azimuth_deg = 30; views[0].elevation_deg = 28;
    views[1].m = b; views[1].caption = "anticlastic (corners twisted)"; views[1].azimuth_deg = 30; views[1].elevation_deg = 28;
    example_svg(&ex, "fig6_eggbox", "Fig. 6: eggbox on 4 pin supports", views, 2, svg, sizeof svg);
    example_save(&ex, a, "fig6_eggbox_synclastic");
    example_save(&ex, b, "fig6_eggbox_anticlastic");
    elastori_model_destroy(a); elastori_model_destroy(b);
    return example_finish(&ex, svg);
}
