/* Paper Fig. 1: a twisted Miura-ori. Pinned at its four corners, two opposite corners are
   raised and the other two lowered; the panels bend along their diagonals. */
#include "common.h"

int main(int argc, char **argv) {
    example ex;
    elastori_scene_params p = {.kind = ELASTORI_SCENE_MIURA, .m = 8, .n = 6};
    const int corners[4] = {0, 8, 54, 62};
    const double d[12] = {0, 0, 1.0, 0, 0, -1.0, 0, 0, -1.0, 0, 0, 1.0};
    elastori_model *m;
    render_view views[2];
    char svg[512];
    int k;
    example_init(&ex, argc, argv);
    printf("Fig. 1: twisting a Miura-ori 8x6 pinned at its corners\n");
    m = example_scene(&ex, p, NULL);
    for (k = 0; k < 4; ++k) elastori_set_support(m, corners[k], 1);
    example_drag(m, 4, corners, d, ex.fast ? 4 : 12);
    example_check(&ex, m, "twisted", 12);
    memset(views, 0, sizeof views);
    views[0].m = m; views[0].caption = "from above"; views[0].azimuth_deg = 20; views[0].elevation_deg = 50;
    views[1].m = m; views[1].caption = "along the zig-zags"; views[1].azimuth_deg = 90; views[1].elevation_deg = 75;
    example_svg(&ex, "fig1_twist", "Fig. 1: twisted Miura-ori (creases: mountain red, valley blue)", views, 2, svg, sizeof svg);
    example_save(&ex, m, "fig1_twist");
    elastori_model_destroy(m);
    return example_finish(&ex, svg);
}
