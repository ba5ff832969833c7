/* Paper Fig. 9: a bending-active ribbon. A strip meshed along its rulings (rulings and
   diagonals bend) is pinned at both ends; one end is lifted and pushed towards the other, and
   the strip arches. */
#include "common.h"

int main(int argc, char **argv) {
    example ex;
    const int n = 24;
    elastori_scene_params p = {.kind = ELASTORI_SCENE_RIBBON, .m = n, .length = 12, .width = 1.2f, .skew_deg = 15};
    elastori_model *m;
    render_view views[2];
    char svg[512];
    const int ends[4] = {0, n + 1, n, 2 * n + 1};
    example_init(&ex, argc, argv);
    printf("Fig. 9: ribbon of %d segments, skewed rulings, pinned at both ends\n", n);
    m = example_scene(&ex, p, NULL);
    for (int k = 0; k < 4; ++k) elastori_set_support(m, ends[k], 1);
    {
        const int v[2] = {n, 2 * n + 1};
        const double d[6] = {-3.0, 0, 2.5, -3.0, 0, 2.5};
        example_drag(m, 2, v, d, ex.fast ? 6 : 20);
    }
    example_check(&ex, m, "one end lifted and pushed in", 12);
    memset(views, 0, sizeof views);
    views[0].m = m; views[0].caption = "from the side"; views[0].azimuth_deg = 0; views[0].elevation_deg = 10;
    views[1].m = m; views[1].caption = "from above"; views[1].azimuth_deg = 20; views[1].elevation_deg = 55;
    example_svg(&ex, "fig9_ribbon", "Fig. 9: bending-active ribbon", views, 2, svg, sizeof svg);
    example_save(&ex, m, "fig9_ribbon");
    elastori_model_destroy(m);
    return example_finish(&ex, svg);
}
