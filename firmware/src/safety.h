/* The safety layer: a port of section "2. safety layer" of artmouth.kernels.rig.run_block,
 * plus the host's "close" latch and a link watchdog.
 *
 * Trips (latched, first one wins, checked on every reading while enabled):
 *   NaN reading, ADC at full scale, overpressure (0.2 ms-filtered pressure extrapolated
 *   by its positive 0.5 ms-filtered rate over `lead_s`), pressure rate (10 ms-filtered
 *   rate), stuck reading (unchanged for stuck_n periods when sensor noise is expected; without
 *   noise, unchanged for stuck_n periods counted from when the command moved by more than
 *   stuck_v while the reading stayed frozen), and the link watchdog (no
 *   valid host frame for link_timeout periods).
 * After a trip or a close, the command is the fail-safe command (the DAC's most negative
 * code, -10 V: the amplifier's minimum current, the valve closed at any supply pressure).
 *
 * am_safety_params: float64 in the declared order (artmouth/firmware/wire_spec.py SAFETY, generated into
 * slots_gen.h; the settings frame carries them as-is).
 */
#ifndef AM_SAFETY_H
#define AM_SAFETY_H

#include <stdint.h>

#include "slots_gen.h" /* am_safety_params */
#include "wire_gen.h"  /* AM_FAULT_* */

typedef struct {
    double pf;          /* X_PF: filtered pressure (Pa), NaN before the first reading */
    double rate;        /* X_RATE (Pa/s) */
    double rate_slow;   /* X_RATE_SLOW (Pa/s) */
    double stuck_count; /* X_STUCK_COUNT */
    double stuck_last;  /* X_STUCK_LAST, NaN at start */
    double stuck_cmd;   /* X_STUCK_CMD, NaN at start; +inf once the command moved during a freeze */
    double last_cmd;    /* X_LAST_CMD: last command before the DAC (V) */
    double fault_value; /* X_FAULT_VALUE */
    uint32_t fault;     /* X_FAULT (AM_FAULT_*) */
    uint32_t closed;    /* X_SAFE: the host's close, latched */
    uint32_t index;     /* periods since the start */
    uint32_t fault_index;
    uint32_t since_frame; /* periods since the last valid frame (link watchdog) */
    uint32_t clamped;     /* 1 when the flow-limit ceiling cut the last command */
} am_safety_state;

void am_safety_init(am_safety_state *s);
/* Check one reading (the kernel's safety block); latches s->fault on a trip. */
void am_safety_check(const am_safety_params *p, am_safety_state *s, double measured_pa);
/* Link watchdog: `periods` control periods passed without a valid frame. */
void am_safety_link_elapsed(const am_safety_params *p, am_safety_state *s, uint32_t periods);
/* A valid frame arrived. */
static inline void am_safety_link_ok(am_safety_state *s) { s->since_frame = 0; }
/* The host's close: fail-safe from the next period on, latched. */
static inline void am_safety_close(am_safety_state *s) { s->closed = 1; }
int am_safety_params_valid(const am_safety_params *p);

#endif
