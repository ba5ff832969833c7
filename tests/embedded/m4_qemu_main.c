/* Under qemu with semihosting: run the embedded scene, print what the host build prints, then
   what a frame costs. qemu runs with -icount shift=0, so its virtual clock advances a fixed time
   per instruction and SysTick counts instructions (a calibration loop of known length gives the
   instructions per tick). Cycles on a real Cortex-M4F are at least the instructions (loads,
   branches and divisions take more), so frames per second at 168 MHz from one instruction a
   cycle are an upper bound. RAM: the model's bytes (in the one static buffer both back-ends use
   in turn; arm-none-eabi-size's bss counts it) and the stack's high-water mark (the stack is
   painted before each run). */
#include <stdio.h>
int elastori_m4_run(int solver);
const char *elastori_m4_solver_name(int solver);
extern volatile float elastori_m4_checksum;
extern volatile unsigned elastori_m4_bytes, elastori_m4_frame_ticks[], elastori_m4_frames;

#define SYST_CSR (*(volatile unsigned *)0xE000E010)
#define SYST_RVR (*(volatile unsigned *)0xE000E014)
#define SYST_CVR (*(volatile unsigned *)0xE000E018)
#define PAINT 0x5EA5EA5Eu
#define PAINTED_WORDS 4096 /* 16 KiB below the current stack pointer */

static unsigned calibration_ticks(unsigned loops) { /* 2 instructions a loop */
    unsigned a = SYST_CVR, b;
    __asm volatile("mov r0, %0\n1: subs r0, r0, #1\n bne 1b" : : "r"(loops) : "r0", "cc");
    b = SYST_CVR;
    return (a - b) & 0xFFFFFFu;
}

static void paint_stack(volatile unsigned *below, int words) {
    int i;
    for (i = 1; i <= words; ++i) below[-i] = PAINT;
}

static int stack_used(volatile unsigned *below, int words) {
    int i;
    for (i = words; i >= 1; --i)
        if (below[-i] != PAINT) return i * 4;
    return 0;
}

static double median_frame(double per_tick, double *fewest, double *most) {
    unsigned k, f, n = elastori_m4_frames < 64 ? elastori_m4_frames : 64, sorted[64];
    for (f = 0; f < n; ++f) { /* insertion sort */
        unsigned v = elastori_m4_frame_ticks[f];
        for (k = f; k > 0 && sorted[k - 1] > v; --k) sorted[k] = sorted[k - 1];
        sorted[k] = v;
    }
    *fewest = sorted[0] * per_tick;
    *most = sorted[n - 1] * per_tick;
    return (n % 2 ? sorted[n / 2] : 0.5 * (sorted[n / 2 - 1] + sorted[n / 2])) * per_tick;
}

int main(void) {
    int solvers[2] = {2, 3}, i, r, worst = 0, stack[2]; /* ELASTORI_SOLVER_SPARSE, ELASTORI_SOLVER_CG */
    unsigned sp_word, bytes[2], cal;
    volatile unsigned *below;
    double per_tick, median[2], fewest[2], most[2];
    __asm volatile("mov %0, sp" : "=r"(sp_word));
    below = (volatile unsigned *)(sp_word - 256); /* main's own frame stays above */
    SYST_RVR = 0xFFFFFFu; SYST_CVR = 0; SYST_CSR = 5; /* enabled, processor clock, no interrupt */
    cal = calibration_ticks(1000000);
    per_tick = cal ? 2e6 / cal : 0;
    for (i = 0; i < 2; ++i) {
        paint_stack(below, PAINTED_WORDS);
        r = elastori_m4_run(solvers[i]);
        stack[i] = stack_used(below, PAINTED_WORDS);
        bytes[i] = elastori_m4_bytes;
        median[i] = median_frame(per_tick, &fewest[i], &most[i]);
        printf("embedded scene, %s: status %d, %u bytes of model memory, checksum %.6f\n", elastori_m4_solver_name(solvers[i]), r,
               elastori_m4_bytes, (double)elastori_m4_checksum);
        if (r) worst = r;
    }
    printf("Cortex-M4F under qemu -icount shift=0, %.1f instructions a SysTick tick (calibrated), %u dragged frames each:\n", per_tick,
           elastori_m4_frames);
    for (i = 0; i < 2; ++i)
        printf("  %-11s median %.4g instructions a frame (fewest %.4g, most %.4g); model %u bytes, stack %d bytes; "
               "at 168 MHz, one instruction a cycle: %.3g frames/s (an upper bound)\n",
               elastori_m4_solver_name(solvers[i]), median[i], fewest[i], most[i], bytes[i], stack[i],
               median[i] > 0 ? 168e6 / median[i] : 0.0);
    return worst;
}
