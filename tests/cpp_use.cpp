// C++ translation unit 2 of 2: the declarations only; runs a small scene through the C++ build.
#include "../elastori.h"
#include <cstdio>
#include <vector>

int main() {
    elastori_scene_params p = elastori_scene_params();
    p.kind = ELASTORI_SCENE_MIURA; p.m = 3; p.n = 3;
    int nv, nf, ni;
    elastori_error err;
    if (elastori_scene_counts(&p, &nv, &nf, &ni, &err) != ELASTORI_OK) return 1;
    std::vector<elastori_real> x(3 * nv), R(3 * nv);
    std::vector<int> sizes(nf), fv(ni);
    elastori_model_desc d;
    elastori_model *m = 0;
    if (elastori_scene_generate(&p, &x[0], &sizes[0], &fv[0], &d, &err) != ELASTORI_OK) return 1;
    if (elastori_model_create(&d, 0, &m, &err) != ELASTORI_OK) return 1;
    elastori_set_support(m, 0, 1); elastori_set_support(m, 3, 1); elastori_set_support(m, 15, 1);
    elastori_real t[3] = {x[0], x[1], x[2] + 0.5f};
    elastori_set_drag(m, 0, t);
    elastori_info info;
    for (int f = 0; f < 5; ++f) elastori_step(m, 0, &info);
    elastori_get_reactions(m, &R[0]);
    double s = 0;
    for (int i = 0; i < 3 * nv; ++i) s += R[i];
    std::printf("c++ build: %s, equilibrium %.1e, sum of reaction components %.1e\n", elastori_status_string(info.status),
                (double)info.equilibrium_residual, s);
    elastori_model_destroy(m);
    return info.status == ELASTORI_STATUS_CONVERGED && s < 1e-9 && s > -1e-9 ? 0 : 1;
}
