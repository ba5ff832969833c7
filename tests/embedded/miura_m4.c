/* The microcontroller build: elastori in float, with no heap, no stdio and no FOLD, running a
   Miura-ori 4x4 on 6 supports (evenly spaced on the boundary) in one static buffer of 108 KiB,
   one support dragged upwards for F frames, with the sparse back-end and then the matrix-free
   one (the dense back-end's model needs 145 KB here). The same file builds on the host (make
   check-embedded compares the two). It reports through its exit code and, on the host, a
   printed checksum per back-end; under qemu (ELASTORI_M4_QEMU) it also keeps each frame's
   SysTick count for m4_qemu_main.c. */
#define ELASTORI_FLOAT
#define ELASTORI_NO_STDIO
#define ELASTORI_NO_MALLOC
#define ELASTORI_STATIC
#define ELASTORI_IMPLEMENTATION
#include "../../elastori.h"

#define M 4
#define N 4
#define NV ((M + 1) * (N + 1))
#define SUPPORTS 6
#define F 8

static unsigned long long arena[110592 / 8]; /* the scene's whole memory (the sparse model: 109,424 bytes on x86-64) */
static elastori_real coords[3 * NV], x[3 * NV];
static int sizes[M * N], fv[4 * M * N];
volatile float elastori_m4_checksum; /* read by a debugger or semihosting */
volatile unsigned elastori_m4_bytes;
volatile unsigned elastori_m4_frame_ticks[F], elastori_m4_frames = F;
const char *elastori_m4_solver_name(int solver) { return solver == ELASTORI_SOLVER_SPARSE ? "sparse" : "matrix-free"; }

#if defined(ELASTORI_M4_QEMU)
#define SYST_CVR (*(volatile unsigned *)0xE000E018) /* SysTick's current value: counts down, 24 bits */
static unsigned ticks_now(void) { return SYST_CVR; }
static unsigned ticks_since(unsigned a) { return (a - SYST_CVR) & 0xFFFFFFu; }
#else
static unsigned ticks_now(void) { return 0; }
static unsigned ticks_since(unsigned a) { return a; }
#endif

int elastori_m4_run(int solver) {
    elastori_scene_params p;
    elastori_model_desc d;
    elastori_model *m;
    elastori_info info;
    elastori_real t[3];
    size_t bytes = 0;
    int f, i, cycle[4 * (M + N)], nc, sup[SUPPORTS], all_converged = 1;
    float sum = 0;
    memset(&p, 0, sizeof p);
    p.kind = ELASTORI_SCENE_MIURA; p.m = M; p.n = N;
    if (elastori_scene_generate(&p, coords, sizes, fv, &d, NULL) != ELASTORI_OK) return 1;
    d.solver = (elastori_solver)solver;
    /* (model_size needs a heap for the sparse back-end, whose factor's size is known only after
       its ordering: the build tells whether the buffer suffices) */
    if (solver == ELASTORI_SOLVER_CG) {
        if (elastori_model_size(&d, &bytes, NULL) != ELASTORI_OK) return 2;
        if (bytes > sizeof arena) return 5;
    }
    if (elastori_model_init(&d, arena, sizeof arena, &m, NULL) != ELASTORI_OK) return 3;
    elastori_m4_bytes = (unsigned)elastori_model_memory(m);
    nc = elastori_scene_boundary(&p, cycle, 4 * (M + N));
    for (i = 0; i < SUPPORTS; ++i) {
        sup[i] = cycle[i * nc / SUPPORTS];
        elastori_set_support(m, sup[i], 1);
    }
    elastori_get_positions(m, x);
    for (i = 0; i < 3; ++i) t[i] = x[3 * sup[0] + i];
    for (f = 0; f < F; ++f) {
        unsigned a;
        t[2] += 0.05f;
        elastori_set_drag(m, sup[0], t);
        a = ticks_now();
        elastori_step(m, NULL, &info);
        elastori_m4_frame_ticks[f] = ticks_since(a);
        all_converged &= info.status == ELASTORI_STATUS_CONVERGED;
    }
    elastori_get_positions(m, x);
    for (i = 0; i < 3 * NV; ++i) sum += x[i] * (float)(i % 7 + 1);
    elastori_m4_checksum = sum;
    return all_converged ? 0 : 4;
}

#if defined(ELASTORI_M4_QEMU)
/* main is in m4_qemu_main.c */
#elif defined(ELASTORI_M4_HOST)
#include <stdio.h>
int main(void) {
    int solvers[2] = {ELASTORI_SOLVER_SPARSE, ELASTORI_SOLVER_CG}, i, r, worst = 0;
    for (i = 0; i < 2; ++i) {
        r = elastori_m4_run(solvers[i]);
        printf("embedded scene, %s: status %d, %u bytes of model memory, checksum %.6f\n", elastori_m4_solver_name(solvers[i]), r,
               elastori_m4_bytes, (double)elastori_m4_checksum);
        if (r) worst = r;
    }
    return worst;
}
#else
int main(void) { return elastori_m4_run(ELASTORI_SOLVER_SPARSE) || elastori_m4_run(ELASTORI_SOLVER_CG); }
#endif
