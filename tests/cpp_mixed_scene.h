// The scene both builds of tests/cpp_mixed_*.cpp run, written once against elastori_real:
// a Miura-ori 3x3 on its 4 corners, corner 0 dragged up 0.5 for 5 frames. MIXED_RUN names the
// function in each translation unit; it writes the positions and returns the vertex count.
#include <cstring>
#include <vector>

int MIXED_RUN(double *xyz, int cap, int *status) {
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
    elastori_real t[3] = {x[0], x[1], x[2] + (elastori_real)0.5};
    elastori_set_drag(m, 0, t);
    elastori_info info;
    std::memset(&info, 0, sizeof info);
    info.status = ELASTORI_STATUS_NON_FINITE;
    for (int f = 0; f < 5; ++f) elastori_step(m, NULL, &info);
    *status = (int)info.status;
    elastori_get_positions(m, x.data());
    for (int i = 0; i < 3 * nv; ++i) xyz[i] = (double)x[(size_t)i];
    elastori_model_destroy(m);
    return nv;
}
