/* The 25 kHz mouth-pressure control law: a port of controller_step (artmouth/kernels/law.py, re-exported by
 * artmouth.regulate.law with pack_controller and the named P_ and S_ slots).
 *
 * Float64 throughout, evaluated in the same order as the Python/numba reference, and
 * compiled with -ffp-contract=off (no fused multiply-add): the result is the numba
 * result bit for bit on any IEEE-754 double FPU (x86-64 SSE2, Cortex-M7 fpv5-d16).
 *
 * am_law_params mirrors the P_* indices of law.py field for field and in order, so the
 * host can fill it from the array pack_controller() returns (float64, little-endian);
 * am_law_state mirrors the S_* indices. Both are generated from law.py's declarations
 * into slots_gen.h (python -m artmouth.firmware.wire_gen).
 */
#ifndef AM_LAW_H
#define AM_LAW_H

#include "slots_gen.h" /* am_law_params (the P_* slots), am_law_state (the S_* slots) */

enum { AM_SCHEDULE_FIXED = 0, AM_SCHEDULE_ADAPTIVE = 1, AM_SCHEDULE_POLE = 2 };

/* initial_controller_state(): integral at its (clamped) start, K_hat at its floor. */
void am_law_init_state(const am_law_params *p, am_law_state *s);
/* prime_notch(): notch memory at its steady state for a constant input. */
void am_law_prime_notch(const am_law_params *p, am_law_state *s, double measured_pa);
/* _scheduled_ki() */
double am_law_scheduled_ki(const am_law_params *p, double k_hat);
/* controller_step(): one control period; returns the command (V) before the DAC. */
double am_law_step(const am_law_params *p, am_law_state *s, double target_pa, double measured_pa,
                   double excitation_v);
/* kernel._quantise(): clamp to +-full_scale, round to the DAC's LSB. */
double am_quantise(double x, double lsb, double full_scale);
/* 1 when the parameters are usable (finite, umin < umax, dt > 0, known schedule). */
int am_law_params_valid(const am_law_params *p);

#endif
