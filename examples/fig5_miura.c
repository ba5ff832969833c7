/* Paper Fig. 5: a Miura-ori on 6 pin supports on its boundary; three form variations found by
   dragging the supports, with the supports as red circles and their reactions as segments. */
#include "common.h"

int main(int argc, char **argv) {
    example ex;
    elastori_scene_params p = {.kind = ELASTORI_SCENE_MIURA, .m = 6, .n = 6};
    const int sup[6] = {0, 6, 21, 27, 42, 48};
    elastori_model *m[3];
    render_view views[3];
    char svg[512];
    int i, frames;
    example_init(&ex, argc, argv);
    frames = ex.fast ? 4 : 12;
    printf("Fig. 5: Miura-ori 6x6 on 6 pin supports (nullity 3 x 6 = 18: 6 rigid motions, 11 elastic, 1 rigid folding)\n");
    for (i = 0; i < 3; ++i) {
        int k;
        m[i] = example_scene(&ex, p, NULL);
        for (k = 0; k < 6; ++k) elastori_set_support(m[i], sup[k], 1);
    }
    { const int v[2] = {0, 48}; const double d[6] = {0, 0, 1.2, 0, 0, 1.2}; example_drag(m[0], 2, v, d, frames); }
    { const int v[2] = {0, 48}; const double d[6] = {0, 0, 1.2, 0, 0, -1.2}; example_drag(m[1], 2, v, d, frames); }
    { const int v[2] = {21, 27}; const double d[6] = {0.7, 0, 0.6, -0.7, 0, 0.6}; example_drag(m[2], 2, v, d, frames); }
    example_check(&ex, m[0], "two opposite corners lifted", 18);
    example_check(&ex, m[1], "a twist (one corner up, one down)", 18);
    example_check(&ex, m[2], "long sides pushed in and up: saddle", 18);
    for (i = 0; i < 3; ++i) memset(&views[i], 0, sizeof views[i]);
    views[0].m = m[0]; views[0].caption = "corners lifted"; views[0].azimuth_deg = 35; views[0].elevation_deg = 35;
    views[1].m = m[1]; views[1].caption = "twisted"; views[1].azimuth_deg = 35; views[1].elevation_deg = 35;
    views[2].m = m[2]; views[2].caption = "saddle (anticlastic)"; views[2].azimuth_deg = 35; views[2].elevation_deg = 35;
    example_svg(&ex, "fig5_miura", "Fig. 5: Miura-ori on 6 pin supports, reactions as red segments", views, 3, svg, sizeof svg);
    example_save(&ex, m[2], "fig5_miura");
    for (i = 0; i < 3; ++i) elastori_model_destroy(m[i]);
    return example_finish(&ex, svg);
}
