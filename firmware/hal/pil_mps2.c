/* Processor-in-the-loop back-end: QEMU mps2-an500 (Cortex-M7, fpv5-d16).
 *
 * Transport: CMSDK APB UART0 at 0x40004000, QEMU `-serial stdio`. Received bytes are taken by
 * the UART0 RX interrupt (IRQ 0) into a ring buffer; the main loop sleeps with WFI while the
 * ring is empty (2-4x faster lockstep than busy polling, and no host core burnt) and runs the
 * protocol engine (src/app.c) in lockstep: one EXCHANGE frame = one control period.
 * SysTick (CPU clock, 1 ms) is the link watchdog's clock: 25 control periods per tick.
 * A banner frame is sent once at boot: the host waits for it before its HELLO.
 *
 * AM_PIL_POLL=1 (make pil-poll) busy-polls UART0 STATE instead, for comparison: measured slower.
 * Build with AM_PIL_SEMIHOSTING=1 for the Arm semihosting transport instead (two host FIFOs,
 * QEMU `-semihosting-config enable=on,target=native`): same engine, only the byte I/O changes.
 */
#include <stdint.h>

#include "../src/app.h"
#include "cortexm.h"

#define UART0_BASE 0x40004000u
#define UART0_DATA AM_REG(UART0_BASE + 0x00u)
#define UART0_STATE AM_REG(UART0_BASE + 0x04u)
#define UART0_CTRL AM_REG(UART0_BASE + 0x08u)
#define UART0_INTSTATUS AM_REG(UART0_BASE + 0x0Cu)
#define UART0_BAUDDIV AM_REG(UART0_BASE + 0x10u)
#define UART_STATE_TXFULL 1u
#define UART_STATE_RXFULL 2u
#define UART_CTRL_TXEN 1u
#define UART_CTRL_RXEN 2u
#define UART_CTRL_RXIRQ 8u
#define UART_INT_RX 2u

#define CPU_HZ 25000000u        /* QEMU's mps2 system clock */
#define TICK_HZ 1000u
#define PERIODS_PER_TICK 25u    /* 25 kHz control periods per 1 ms tick */

static am_app app;
static volatile uint32_t ticks;

/* The emulated DAC register: the command the board outputs (V), written after every frame and tick. The
 * host reads it through QEMU's monitor (artmouth.firmware.board_output) to observe the board's own
 * fail-safe state after a link fault, without the link. */
volatile double am_dac_output_v = AM_FAILSAFE_DEFAULT_V;

#if AM_PIL_SEMIHOSTING
/* ---- Arm semihosting: SYS_OPEN / SYS_READ / SYS_WRITE on two host FIFOs ---- */
static int sh_call(int op, void *arg)
{
    register int r0 __asm("r0") = op;
    register void *r1 __asm("r1") = arg;
    __asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}
static int sh_open(const char *path, int len, int mode)
{
    uint32_t a[3] = {(uint32_t)path, (uint32_t)mode, (uint32_t)len};
    return sh_call(0x01, a);
}
static int fd_in, fd_out;
static void io_write(const uint8_t *d, size_t n)
{
    uint32_t a[3] = {(uint32_t)fd_out, (uint32_t)d, (uint32_t)n};
    sh_call(0x05, a);
}
static void sh_exit(void)
{
    uint32_t a[2] = {0x20026u, 0}; /* ADP_Stopped_ApplicationExit */
    sh_call(0x18, a);
}
#define BOARD "mps2-an500-sh"
#else
static void io_write(const uint8_t *d, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        while (UART0_STATE & UART_STATE_TXFULL)
            ;
        UART0_DATA = d[i];
    }
}
#if AM_PIL_POLL
#define BOARD "mps2-an500-poll"
#else
#define BOARD "mps2-an500"
#endif
#endif

void Default_Handler(void);
void SysTick_Handler(void) { ticks++; }

#if !AM_PIL_SEMIHOSTING
/* ---- RX ring (UART interrupt -> main loop) ---- */
#define RING 1024u
static volatile uint8_t ring[RING];
static volatile uint32_t ring_head, ring_tail;

void UART0RX_Handler(void)
{
    /* clear first, then drain: a byte that lands after the drain raises the interrupt again
       (clearing after the drain could swallow that byte's interrupt and stall the link) */
    UART0_INTSTATUS = UART_INT_RX;
    while (UART0_STATE & UART_STATE_RXFULL) {
        uint8_t b = (uint8_t)UART0_DATA;
        uint32_t h = ring_head;
        if (h - ring_tail < RING) {
            ring[h % RING] = b;
            ring_head = h + 1;
        }
    }
}


static void uart_init(void)
{
    UART0_BAUDDIV = 16;
#if AM_PIL_POLL
    UART0_CTRL = UART_CTRL_TXEN | UART_CTRL_RXEN;
    (void)UART0_DATA;
#else
    UART0_CTRL = UART_CTRL_TXEN | UART_CTRL_RXEN | UART_CTRL_RXIRQ;
    (void)UART0_DATA; /* QEMU: wakes the host-side watch after enabling RX (else ~1 s stall) */
    NVIC_ISER(0) = 1u << 0;
#endif
}
#else
#define UART0RX_Handler Default_Handler
#endif

static void systick_init(void)
{
    SYST_RVR = CPU_HZ / TICK_HZ - 1u;
    SYST_CVR = 0;
    SYST_CSR = 7u; /* CPU clock, interrupt, enable */
}

int main(void)
{
    uint32_t ticks_seen = 0;
    (void)ticks_seen;
#if AM_PIL_SEMIHOSTING
    static const char in_path[] = "fw.in", out_path[] = "fw.out";
    fd_in = sh_open(in_path, sizeof in_path - 1, 0);   /* "r" */
    fd_out = sh_open(out_path, sizeof out_path - 1, 4); /* "w" */
#else
    uart_init();
#endif
    am_app_init(&app, BOARD, io_write, 1);
    systick_init();
    am_app_send_banner(&app, 0);
    for (;;) {
#if AM_PIL_SEMIHOSTING
        static uint8_t buf[64];
        /* SYS_READ blocks in the host until bytes arrive; returns the count NOT read */
        uint32_t a[3] = {(uint32_t)fd_in, (uint32_t)buf, sizeof buf};
        int left = sh_call(0x06, a);
        if (left < 0 || left >= (int)sizeof buf) /* end of file: the host closed its side */
            sh_exit();
        for (int i = 0; i < (int)sizeof buf - left; i++)
            am_app_rx_byte(&app, buf[i]);
        if (app.stop_requested)
            sh_exit();
#elif AM_PIL_POLL
        /* busy-polling variant, for comparison (make pil-poll): burns a host core */
        while (!(UART0_STATE & UART_STATE_RXFULL) && ticks == ticks_seen)
            ;
        while (UART0_STATE & UART_STATE_RXFULL)
            am_app_rx_byte(&app, (uint8_t)UART0_DATA);
#else
        am_irq_disable();
        while (ring_head == ring_tail && ticks == ticks_seen) {
            am_wfi(); /* wakes on a pending interrupt even with PRIMASK set */
            am_irq_enable();
            am_irq_disable();
        }
        am_irq_enable();
        while (ring_tail != ring_head) {
            uint8_t b = ring[ring_tail % RING];
            ring_tail = ring_tail + 1;
            am_app_rx_byte(&app, b);
        }
#endif
        uint32_t t = ticks;
        if (t != ticks_seen) {
            am_app_tick(&app, (t - ticks_seen) * PERIODS_PER_TICK);
            ticks_seen = t;
        }
        am_dac_output_v = app.out.command_v;
    }
}

/* ---- vector table and reset ---- */
void Reset_Handler(void)
{
    am_fpu_enable(); /* before any floating-point instruction */
    am_crt_init();
    main();
    for (;;)
        ;
}

void Default_Handler(void)
{
    for (;;)
        ;
}

typedef void (*vector_fn)(void);
__attribute__((section(".vectors"), used)) const vector_fn am_vectors[16 + 2] = {
    (vector_fn)&_stack_top, Reset_Handler, Default_Handler, Default_Handler, /* NMI, HardFault */
    Default_Handler, Default_Handler, Default_Handler, 0, 0, 0, 0,            /* MemManage..reserved */
    Default_Handler, Default_Handler, 0, Default_Handler, SysTick_Handler,    /* SVC, Debug, PendSV, SysTick */
    UART0RX_Handler, Default_Handler,                                        /* IRQ 0 UART0 RX, IRQ 1 UART0 TX */
};
