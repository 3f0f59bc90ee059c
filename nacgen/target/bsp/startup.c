/* Bare-metal start-up of nacgen's target builds, Cortex-M4F / M7 (QEMU mps2-an386,
 * mps2-an500): vector table, reset handler (copy .data, zero .bss, enable the FPU, run
 * the static constructors, call main). With NACGEN_SEMIHOSTING the handler opens the
 * semihosting handles first and ends the run with exit(main()) (newlib's SYS_EXIT_EXTENDED
 * carries the status to QEMU's exit code), and a fault exits with status 126; without it
 * (the firmware image) main is not expected to return and a fault stops the core. */
#include <stdint.h>
#include <stdlib.h>

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
extern int main(void);
extern void __libc_init_array(void);
#if defined(NACGEN_SEMIHOSTING)
extern void initialise_monitor_handles(void);
#endif

void Reset_Handler(void);
void Fault_Handler(void);
void _init(void);
void _fini(void);

#define CPACR (*(volatile uint32_t *)0xE000ED88u)

__attribute__((section(".isr_vector"), used))
void (*const vector_table[16])(void) = {
    (void (*)(void))(uintptr_t)&_estack, /* initial SP */
    Reset_Handler,
    Fault_Handler, /* NMI */
    Fault_Handler, /* HardFault */
    Fault_Handler, /* MemManage */
    Fault_Handler, /* BusFault */
    Fault_Handler, /* UsageFault */
    0, 0, 0, 0,
    Fault_Handler, /* SVCall */
    Fault_Handler, /* DebugMonitor */
    0,
    Fault_Handler, /* PendSV */
    Fault_Handler, /* SysTick */
};

void Reset_Handler(void)
{
    const uint32_t *src = &_sidata;
    uint32_t *dst;
    for (dst = &_sdata; dst < &_edata; ++dst) {
        *dst = *src;
        ++src;
    }
    for (dst = &_sbss; dst < &_ebss; ++dst) {
        *dst = 0u;
    }
    CPACR |= 0xFu << 20; /* CP10 and CP11 (the FPU): full access */
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    __libc_init_array();
#if defined(NACGEN_SEMIHOSTING)
    initialise_monitor_handles();
    exit(main());
#else
    (void) main();
    for (;;) {
    }
#endif
}

/* -nostartfiles drops crti.o/crtn.o; __libc_init_array and __libc_fini_array call these. */
void _init(void) {}
void _fini(void) {}

void Fault_Handler(void)
{
#if defined(NACGEN_SEMIHOSTING)
    _Exit(126);
#else
    for (;;) {
    }
#endif
}
