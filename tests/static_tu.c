/* Compiled twice into one program (as static_a and static_b): under ELASTORI_STATIC every
   function is private to its translation unit, so two copies link without clashing. */
#define ELASTORI_STATIC
#define ELASTORI_IMPLEMENTATION
#include "../elastori.h"
#include <string.h>

double STATIC_TU_NAME(void) {
    elastori_scene_params p;
    elastori_model_desc d;
    elastori_model *m;
    elastori_error err;
    elastori_real x[48], R[48], t[3];
    int sizes[9], fv[36], i;
    elastori_info info;
    double s = 0;
    memset(&p, 0, sizeof p);
    p.kind = ELASTORI_SCENE_EGGBOX; p.m = 3; p.n = 3;
    if (elastori_scene_generate(&p, x, sizes, fv, &d, &err) || elastori_model_create(&d, NULL, &m, &err)) return -1;
    elastori_set_support(m, 0, 1); elastori_set_support(m, 3, 1); elastori_set_support(m, 12, 1); elastori_set_support(m, 15, 1);
    t[0] = x[15]; t[1] = x[16]; t[2] = x[17] + 0.3f;
    elastori_set_drag(m, 5, t);
    for (i = 0; i < 4; ++i) elastori_step(m, NULL, &info);
    elastori_get_reactions(m, R);
    for (i = 0; i < 48; ++i) s += R[i] * R[i];
    elastori_model_destroy(m);
    return info.status == ELASTORI_STATUS_CONVERGED ? s : -1;
}
