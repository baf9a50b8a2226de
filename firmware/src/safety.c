/* Port of the safety layer of artmouth.kernels.rig.run_block; see safety.h.
 * Same operand order as the kernel (bit-exact filters with -ffp-contract=off). */
#include "safety.h"

void am_safety_init(am_safety_state *s)
{
    double nan = __builtin_nan("");
    s->pf = nan;
    s->rate = 0.0;
    s->rate_slow = 0.0;
    s->stuck_count = 0.0;
    s->stuck_last = nan;
    s->stuck_cmd = nan;
    s->last_cmd = 0.0;
    s->fault_value = 0.0;
    s->fault = AM_FAULT_NONE;
    s->closed = 0;
    s->index = 0;
    s->fault_index = 0;
    s->since_frame = 0;
    s->clamped = 0;
}

static void trip(am_safety_state *s, uint32_t code, double value)
{
    s->fault = code;
    s->fault_index = s->index;
    s->fault_value = value;
}

void am_safety_check(const am_safety_params *p, am_safety_state *s, double measured)
{
    if (s->fault != AM_FAULT_NONE || !(p->enabled > 0.5))
        return;
    uint32_t code = AM_FAULT_NONE;
    double value = measured;
    if (__builtin_isnan(measured)) {
        code = AM_FAULT_NAN;
    } else if (__builtin_fabs(measured) >= p->sens_fs_pa - p->sens_lsb_pa) {
        code = AM_FAULT_SATURATION;
    } else {
        if (__builtin_isnan(s->pf))
            s->pf = measured;
        double slope = p->a_p * (measured - s->pf) * p->rate_hz;
        s->pf += p->a_p * (measured - s->pf);
        s->rate += p->a_r * (slope - s->rate);
        s->rate_slow += p->a_rs * (slope - s->rate_slow);
        if (s->pf + (s->rate > 0.0 ? s->rate : 0.0) * p->lead_s > p->p_max_pa) {
            code = AM_FAULT_OVERPRESSURE;
            value = s->pf;
        } else if (__builtin_fabs(s->rate_slow) > p->rate_max_pa_s) {
            code = AM_FAULT_RATE;
            value = s->rate_slow;
        } else if (measured == s->stuck_last) {
            if (__builtin_isnan(s->stuck_cmd))
                s->stuck_cmd = s->last_cmd;
            s->stuck_count += 1.0;
            if (p->noise_expected > 0.5 || __builtin_isinf(s->stuck_cmd)) {
                /* a noisy reading, or one frozen since the command moved */
                if (s->stuck_count >= p->stuck_n)
                    code = AM_FAULT_STUCK;
            } else if (__builtin_fabs(s->last_cmd - s->stuck_cmd) > p->stuck_v) {
                s->stuck_cmd = __builtin_inf(); /* the command moved: count from now on */
                s->stuck_count = 0.0;
            }
        } else {
            s->stuck_count = 0.0;
            s->stuck_last = measured;
            s->stuck_cmd = __builtin_nan("");
        }
    }
    if (code != AM_FAULT_NONE)
        trip(s, code, value);
}

void am_safety_link_elapsed(const am_safety_params *p, am_safety_state *s, uint32_t periods)
{
    if (!(p->link_timeout > 0.0))
        return;
    uint32_t limit = (uint32_t)p->link_timeout;
    s->since_frame = (s->since_frame > limit) ? s->since_frame : s->since_frame + periods;
    if (s->since_frame >= limit && s->fault == AM_FAULT_NONE)
        trip(s, AM_FAULT_LINK_LOST, (double)s->since_frame);
}

static int finite(double x) { return !__builtin_isnan(x) && !__builtin_isinf(x); }

int am_safety_params_valid(const am_safety_params *p)
{
    const double *v = (const double *)p;
    for (int i = 0; i < AM_SAFETY_N_PARAMS; i++)
        if (!finite(v[i]))
            return 0;
    if (!(p->dac_lsb_v > 0.0) || !(p->dac_range_v > 0.0) || p->link_timeout < 0.0 || p->link_timeout > 4.0e9)
        return 0;
    if (p->safe_cmd_v > -p->dac_range_v + p->dac_lsb_v) /* fail-safe must be the most negative code */
        return 0;
    if (!(p->gov_omega_lo > 0.0) || p->gov_omega_hi < p->gov_omega_lo || !(p->gov_xi_lo >= 0.0) ||
        p->gov_xi_hi < p->gov_xi_lo || !(p->play_min_v >= 0.0) || p->play_max_v < p->play_min_v)
        return 0;
    return 1;
}
