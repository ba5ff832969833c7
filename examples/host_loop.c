/* The smallest complete host: build a model, mark supports, then a fixed-rate loop that calls
   elastori_step once per frame with a moving drag and reads positions and reactions. After
   setup nothing is allocated. Copy from here. */
#define ELASTORI_IMPLEMENTATION
#include "../elastori.h"
#include <stdio.h>
#include <math.h>

enum { PANELS = 4, NV = (PANELS + 1) * (PANELS + 1) };

int main(void) {
    static elastori_real coords[3 * NV], xyz[3 * NV], reactions[3 * NV];
    static int sizes[PANELS * PANELS], corners[4 * PANELS * PANELS];
    elastori_scene_params scene = {.kind = ELASTORI_SCENE_MIURA, .m = PANELS, .n = PANELS}; /* rest: defaults */
    elastori_model_desc desc;
    elastori_model *model;
    elastori_error err;
    elastori_info info;
    int frame;

    if (elastori_scene_generate(&scene, coords, sizes, corners, &desc, &err) != ELASTORI_OK ||
        elastori_model_create(&desc, NULL, &model, &err) != ELASTORI_OK) {
        fprintf(stderr, "%s\n", err.message);
        return 1;
    }
    elastori_set_support(model, 0, 1);           /* corner (0, 0) */
    elastori_set_support(model, PANELS, 1);      /* corner (m, 0) */
    elastori_set_support(model, NV - 1, 1);      /* corner (m, n) */
    for (frame = 0; frame < 120; ++frame) {      /* 2 s at 60 Hz */
        elastori_real target[3];
        elastori_get_positions(model, xyz);
        target[0] = coords[0]; target[1] = coords[1];
        target[2] = (elastori_real)(0.8 * sin(frame / 30.0));  /* the cursor bobs corner 0 */
        elastori_set_drag(model, 0, target);
        elastori_step(model, NULL, &info);
        elastori_get_reactions(model, reactions);
        if (frame % 20 == 0)
            printf("frame %3d  %-9s  z0 = % .3f  R0 = (% .4f, % .4f, % .4f)  residual %.1e\n", frame,
                   elastori_status_string(info.status), (double)xyz[2], (double)reactions[0],
                   (double)reactions[1], (double)reactions[2], (double)info.equilibrium_residual);
    }
    elastori_model_destroy(model);
    return info.status == ELASTORI_STATUS_CONVERGED ? 0 : 1;
}
