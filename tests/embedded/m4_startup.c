/* Minimal Cortex-M4F start-up for qemu's mps2-an386 board (semihosting): vector table, FPU on,
   .data copied and .bss cleared, main, then a semihosting exit. */
extern unsigned long __stack_top, __data_load, __data_start, __data_end, __bss_start__, __bss_end__;
extern void initialise_monitor_handles(void);
int main(void);
void elastori_m4_reset(void);
void elastori_m4_fault(void);

__attribute__((section(".vectors"), used)) void (*const elastori_m4_vectors[16])(void) = {
    (void (*)(void))&__stack_top, elastori_m4_reset, elastori_m4_fault, elastori_m4_fault, elastori_m4_fault,
    elastori_m4_fault, elastori_m4_fault, elastori_m4_fault, elastori_m4_fault, elastori_m4_fault, elastori_m4_fault,
    elastori_m4_fault, elastori_m4_fault, elastori_m4_fault, elastori_m4_fault, elastori_m4_fault};

static void semihost_exit(int code) {
    /* SYS_EXIT (0x18) with ADP_Stopped_ApplicationExit, or ADP_Stopped_RunTimeErrorUnknown */
    register unsigned long r0 __asm("r0") = 0x18;
    register unsigned long r1 __asm("r1") = code ? 0x20023 : 0x20026;
    __asm volatile("bkpt 0xab" : : "r"(r0), "r"(r1) : "memory");
    for (;;) {}
}

void elastori_m4_reset(void) {
    unsigned long *src = &__data_load, *dst = &__data_start;
    *(volatile unsigned long *)0xE000ED88 |= 0xFul << 20; /* CPACR: full access to CP10, CP11 */
    __asm volatile("dsb\n isb");
    while (dst < &__data_end) *dst++ = *src++;
    for (dst = &__bss_start__; dst < &__bss_end__;) *dst++ = 0;
    initialise_monitor_handles();
    semihost_exit(main());
}

void elastori_m4_fault(void) { semihost_exit(99); }

/* newlib's init/fini hooks (no constructors here) */
void _init(void);
void _fini(void);
void _init(void) {}
void _fini(void) {}
