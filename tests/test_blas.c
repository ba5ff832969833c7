/* The CBLAS kernels of the dense back-end agree with the plain C ones. */
#include "harness.h"
#include "../elastori.h"
#include <string.h>
HARNESS_STATE
int run_plain(elastori_real *out, elastori_real *reactions, int *iters);
int run_blas(elastori_real *out, elastori_real *reactions, int *iters);

static void test_blas_agrees_with_plain(void) {
    elastori_real a[243], b[243], ra[243], rb[243];
    int ia, ib, i;
    double dx = 0, dr = 0, rs = 0;
    CHECK_EQ_INT(run_plain(a, ra, &ia), ELASTORI_STATUS_CONVERGED);
    CHECK_EQ_INT(run_blas(b, rb, &ib), ELASTORI_STATUS_CONVERGED);
    CHECK_EQ_INT(ia, ib);
    for (i = 0; i < 243; ++i) {
        if (fabs(a[i] - b[i]) > dx) dx = fabs(a[i] - b[i]);
        if (fabs(ra[i] - rb[i]) > dr) dr = fabs(ra[i] - rb[i]);
        if (fabs(ra[i]) > rs) rs = fabs(ra[i]);
    }
    printf("    Miura 8x8: positions differ by %.1e, reactions by %.1e of %.1e; %d and %d Newton iterations\n", dx, dr, rs, ia, ib);
    CHECK(rs > 1e-3);
    CHECK_LE(dx, sizeof(elastori_real) == 8 ? 1e-11 : 1e-4);
    CHECK_LE(dr / rs, sizeof(elastori_real) == 8 ? 1e-9 : 1e-2);
}

int main(void) {
    printf("elastori BLAS agreement\n");
    RUN(test_blas_agrees_with_plain);
    return HARNESS_REPORT();
}
