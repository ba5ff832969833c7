// The double build and main of the float-and-double program (see tests/cpp_mixed_float.cpp):
// the same scene in both precisions, which must agree to float's accuracy.
#define ELASTORI_IMPLEMENTATION
#include "../elastori.h"
#define MIXED_RUN run_double
#include "cpp_mixed_scene.h"
#include <cmath>
#include <cstdio>

int run_float(double *xyz, int cap, int *status);

int main() {
    double x[3 * 64], xf[3 * 64], worst = 0;
    int sd = -1, sf = -1, nv = run_double(x, 3 * 64, &sd), nvf = run_float(xf, 3 * 64, &sf), fails = 0;
    for (int i = 0; i < 3 * nv; ++i) worst = std::fmax(worst, std::fabs(x[i] - xf[i]));
    std::printf("float and double in one program: %d and %d vertices, statuses %d and %d, largest position difference %.2g\n", nv, nvf, sd,
                sf, worst);
    fails += nv <= 0 || nvf != nv;
    fails += sd != ELASTORI_STATUS_CONVERGED || sf != ELASTORI_STATUS_CONVERGED;
    fails += !(worst < 1e-3);
    std::printf("%d passed, %d failed, 0 skipped\n", fails ? 0 : 1, fails ? 1 : 0);
    return fails ? 1 : 0;
}
