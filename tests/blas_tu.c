/* Compiled twice (with and without ELASTORI_USE_BLAS, each ELASTORI_STATIC) so that one program
   runs the same scripted drag through both dense kernels. */
#define ELASTORI_STATIC
#define ELASTORI_IMPLEMENTATION
#include "../elastori.h"
#include <string.h>
#include <stdlib.h>

/* Miura 8x8 on 6 supports, 6 frames of a support drag; writes positions (3 * 81) and returns
   the last status, with the Newton iterations in *iters. */
int BLAS_TU_NAME(elastori_real *out, elastori_real *reactions, int *iters) {
    elastori_scene_params p;
    elastori_model_desc d;
    elastori_model *m;
    elastori_error err;
    elastori_real x[243], t[3];
    int sizes[64], fv[256], i, sup[6] = {0, 4, 8, 72, 76, 80};
    elastori_info info;
    memset(&p, 0, sizeof p);
    p.kind = ELASTORI_SCENE_MIURA; p.m = 8; p.n = 8;
    if (elastori_scene_generate(&p, x, sizes, fv, &d, &err) || elastori_model_create(&d, NULL, &m, &err)) return -1;
    for (i = 0; i < 6; ++i) elastori_set_support(m, sup[i], 1);
    t[0] = x[0]; t[1] = x[1]; t[2] = x[2] + 1;
    elastori_set_drag(m, 0, t);
    *iters = 0;
    for (i = 0; i < 6; ++i) { elastori_step(m, NULL, &info); *iters += info.newton_iterations; }
    elastori_get_positions(m, out);
    elastori_get_reactions(m, reactions);
    elastori_model_destroy(m);
    return (int)info.status;
}
