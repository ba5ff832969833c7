// Float and double in one C++ program: this translation unit is the float build (its own
// implementation), tests/cpp_mixed_double.cpp the double one and main. Linked with -flto
// -Wodr: the float build's names are distinct (elastorif_), so there is no one-definition clash.
#define ELASTORI_FLOAT
#define ELASTORI_IMPLEMENTATION
#include "../elastori.h"
#include <cstring>
#include <vector>

// A Miura-ori 3x3 on 4 corner supports, corner 0 dragged up for 5 frames; its positions.
int run_float(double *xyz, int cap, int *status) {
    elastori_scene_params p;
    std::memset(&p, 0, sizeof p);
    p.kind = ELASTORI_SCENE_MIURA; p.m = 3; p.n = 3;
    int nv, nf, ni;
    if (elastori_scene_counts(&p, &nv, &nf, &ni, NULL) != ELASTORI_OK || 3 * nv > cap) return -1;
    std::vector<elastori_real> x(3 * (size_t)nv);
    std::vector<int> sizes((size_t)nf), fv((size_t)ni);
    elastori_model_desc d;
    std::memset(&d, 0, sizeof d);
    elastori_scene_generate(&p, x.data(), sizes.data(), fv.data(), &d, NULL);
    d.solver = ELASTORI_SOLVER_DENSE;
    elastori_model *m = NULL;
    if (elastori_model_create(&d, NULL, &m, NULL) != ELASTORI_OK) return -1;
    const int corners[4] = {0, 3, 12, 15};
    for (int c : corners) elastori_set_support(m, c, 1);
    elastori_get_positions(m, x.data());
    elastori_real t[3] = {x[0], x[1], x[2] + 0.5f};
    elastori_set_drag(m, 0, t);
    elastori_info info;
    for (int f = 0; f < 5; ++f) elastori_step(m, NULL, &info);
    *status = (int)info.status;
    elastori_get_positions(m, x.data());
    for (int i = 0; i < 3 * nv; ++i) xyz[i] = x[(size_t)i];
    elastori_model_destroy(m);
    return nv;
}
