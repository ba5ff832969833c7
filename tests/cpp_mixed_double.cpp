// The double build and main of the float-and-double program (see tests/cpp_mixed_float.cpp):
// the same scene in both precisions, which must agree to float's accuracy.
#define ELASTORI_IMPLEMENTATION
#include "../elastori.h"
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

int run_float(double *xyz, int cap, int *status);

int main() {
    elastori_scene_params p;
    std::memset(&p, 0, sizeof p);
    p.kind = ELASTORI_SCENE_MIURA; p.m = 3; p.n = 3;
    int nv, nf, ni, fails = 0, fstatus = -1;
    elastori_scene_counts(&p, &nv, &nf, &ni, NULL);
    std::vector<double> x(3 * (size_t)nv), xf(3 * (size_t)nv);
    std::vector<int> sizes((size_t)nf), fv((size_t)ni);
    elastori_model_desc d;
    std::memset(&d, 0, sizeof d);
    elastori_scene_generate(&p, x.data(), sizes.data(), fv.data(), &d, NULL);
    d.solver = ELASTORI_SOLVER_DENSE;
    elastori_model *m = NULL;
    if (elastori_model_create(&d, NULL, &m, NULL) != ELASTORI_OK) { std::puts("create failed"); return 1; }
    const int corners[4] = {0, 3, 12, 15};
    for (int c : corners) elastori_set_support(m, c, 1);
    elastori_get_positions(m, x.data());
    double t[3] = {x[0], x[1], x[2] + 0.5};
    elastori_set_drag(m, 0, t);
    elastori_info info;
    for (int f = 0; f < 5; ++f) elastori_step(m, NULL, &info);
    elastori_get_positions(m, x.data());
    elastori_model_destroy(m);
    int nvf = run_float(xf.data(), 3 * nv, &fstatus);
    double worst = 0;
    for (int i = 0; i < 3 * nv; ++i) worst = std::fmax(worst, std::fabs(x[(size_t)i] - xf[(size_t)i]));
    std::printf("float and double in one program: %d vertices each, statuses %d and %d, largest position difference %.2g\n", nvf, (int)info.status,
                fstatus, worst);
    fails += nvf != nv;
    fails += info.status != ELASTORI_STATUS_CONVERGED || fstatus != ELASTORI_STATUS_CONVERGED;
    fails += !(worst < 1e-3);
    std::printf("%d passed, %d failed, 0 skipped\n", fails ? 0 : 1, fails ? 1 : 0);
    return fails ? 1 : 0;
}
