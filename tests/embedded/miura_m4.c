/* The microcontroller build: elastori in float, with no heap, no stdio and no FOLD, running a
   3x3 Miura-ori on 4 corner supports in a static buffer, with the matrix-free back-end. The same file builds on the host
   (make check-embedded compares the two). It reports through its exit code and, on the host,
   a printed checksum. */
#define ELASTORI_FLOAT
#define ELASTORI_NO_STDIO
#define ELASTORI_NO_MALLOC
#define ELASTORI_STATIC
#define ELASTORI_IMPLEMENTATION
#include "../../elastori.h"

#define M 3
#define N 3
#define NV ((M + 1) * (N + 1))

static unsigned long long arena[26624 / 8]; /* the scene's whole memory: model_size (below) asks 25,360 bytes */
static elastori_real coords[3 * NV], x[3 * NV];
static int sizes[M * N], fv[4 * M * N];
volatile float elastori_m4_checksum; /* read by a debugger or semihosting */
volatile unsigned elastori_m4_bytes;

int elastori_m4_run(void) {
    elastori_scene_params p;
    elastori_model_desc d;
    elastori_model *m;
    elastori_info info;
    elastori_real t[3];
    size_t bytes = 0;
    int f, i;
    float sum = 0;
    memset(&p, 0, sizeof p);
    p.kind = ELASTORI_SCENE_MIURA; p.m = M; p.n = N;
    if (elastori_scene_generate(&p, coords, sizes, fv, &d, NULL) != ELASTORI_OK) return 1;
    d.solver = ELASTORI_SOLVER_CG; /* no n x m matrix: the small-memory back-end */
    if (elastori_model_size(&d, &bytes, NULL) != ELASTORI_OK) return 2;
    elastori_m4_bytes = (unsigned)bytes; /* the upper bound the buffer must hold */
    if (bytes > sizeof arena) return 5;
    if (elastori_model_init(&d, arena, sizeof arena, &m, NULL) != ELASTORI_OK) return 3;
    elastori_m4_bytes = (unsigned)elastori_model_memory(m);
    elastori_set_support(m, 0, 1); elastori_set_support(m, M, 1);
    elastori_set_support(m, N * (M + 1), 1); elastori_set_support(m, NV - 1, 1);
    elastori_get_positions(m, x);
    t[0] = x[0]; t[1] = x[1]; t[2] = x[2] + 0.5f;
    elastori_set_drag(m, 0, t);
    for (f = 0; f < 6; ++f) elastori_step(m, NULL, &info);
    elastori_get_positions(m, x);
    for (i = 0; i < 3 * NV; ++i) sum += x[i] * (float)(i % 7 + 1);
    elastori_m4_checksum = sum;
    return info.status == ELASTORI_STATUS_CONVERGED ? 0 : 4;
}

#if defined(ELASTORI_M4_QEMU)
/* main is in m4_qemu_main.c */
#elif defined(ELASTORI_M4_HOST)
#include <stdio.h>
int main(void) {
    int r = elastori_m4_run();
    printf("embedded scene on the host: status %d, %u bytes of model memory, checksum %.6f\n", r, elastori_m4_bytes, (double)elastori_m4_checksum);
    return r;
}
#else
int main(void) { return elastori_m4_run(); }
#endif
