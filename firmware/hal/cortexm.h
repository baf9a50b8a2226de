/* The few Cortex-M core registers both back-ends use (ARMv7-M architecture manual). */
#ifndef AM_CORTEXM_H
#define AM_CORTEXM_H
#include <stdint.h>

#define AM_REG(addr) (*(volatile uint32_t *)(addr))
#define SCB_CPACR AM_REG(0xE000ED88u)
#define SCB_VTOR AM_REG(0xE000ED08u)
#define SYST_CSR AM_REG(0xE000E010u)
#define SYST_RVR AM_REG(0xE000E014u)
#define SYST_CVR AM_REG(0xE000E018u)
#define NVIC_ISER(n) AM_REG(0xE000E100u + 4u * (n))
#define NVIC_IPR_BYTE(irq) (*(volatile uint8_t *)(0xE000E400u + (irq)))

static inline void am_dsb(void) { __asm volatile("dsb 0xF" ::: "memory"); }
static inline void am_isb(void) { __asm volatile("isb 0xF" ::: "memory"); }
static inline void am_wfi(void) { __asm volatile("wfi" ::: "memory"); }
static inline void am_irq_disable(void) { __asm volatile("cpsid i" ::: "memory"); }
static inline void am_irq_enable(void) { __asm volatile("cpsie i" ::: "memory"); }

/* CP10 and CP11 full access, before any floating-point instruction */
static inline void am_fpu_enable(void)
{
    SCB_CPACR |= (0xFu << 20);
    am_dsb();
    am_isb();
}

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _stack_top;

/* copy .data, clear .bss */
static inline void am_crt_init(void)
{
    uint32_t *src = &_sidata, *dst = &_sdata;
    while (dst < &_edata)
        *dst++ = *src++;
    for (dst = &_sbss; dst < &_ebss;)
        *dst++ = 0;
}
#endif
