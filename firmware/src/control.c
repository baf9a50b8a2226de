#include "control.h"

int am_control_configure(am_control *c, const am_law_params *law, const am_safety_params *safety)
{
    if (!am_law_params_valid(law) || !am_safety_params_valid(safety))
        return 0;
    c->law = *law;
    c->safety = *safety;
    am_law_init_state(&c->law, &c->law_state);
    am_safety_init(&c->safety_state);
    am_governor_configure(&c->governor, safety->gov_omega_lo, safety->gov_omega_hi, safety->gov_xi_lo,
                          safety->gov_xi_hi, 1.0 / safety->rate_hz, safety->gov_initial_v, safety->play_max_v);
    c->configured = 1;
    return 1;
}

uint32_t am_control_status(const am_control *c)
{
    const am_safety_state *s = &c->safety_state;
    uint32_t st = 0;
    if (c->configured)
        st |= AM_STATUS_CONFIGURED;
    if (c->configured && s->fault == AM_FAULT_NONE && !s->closed)
        st |= AM_STATUS_RUNNING;
    if (s->fault != AM_FAULT_NONE)
        st |= AM_STATUS_FAULT;
    if (s->fault == AM_FAULT_LINK_LOST)
        st |= AM_STATUS_LINK_LOST;
    if (s->closed)
        st |= AM_STATUS_CLOSED;
    if (s->clamped)
        st |= AM_STATUS_CEILING;
    return st;
}

void am_control_step(am_control *c, double target_pa, double measured_pa, double excitation_v,
                     double ceiling_v, am_control_out *out)
{
    const am_safety_params *sp = &c->safety;
    am_safety_state *ss = &c->safety_state;
    int safe_on = sp->enabled > 0.5;
    double command;

    double allowed = __builtin_inf();

    if (c->configured)
        am_safety_check(sp, ss, measured_pa);
    if (safe_on) { /* flow limit; no wind-up against it: the kernel's cp[P_UMAX] = min(ctrl_umax, allowed) */
        allowed = am_governor_allowed(&c->governor, ceiling_v, sp->play_min_v, sp->play_max_v, sp->safe_cmd_v);
        if (ceiling_v >= sp->dac_range_v) /* even the most adverse valve fully open holds the maximum: no cap */
            allowed = __builtin_inf();
        c->law.umax = (allowed < sp->ctrl_umax_v) ? allowed : sp->ctrl_umax_v;
    }
    if (c->configured && ss->fault == AM_FAULT_NONE && !ss->closed)
        command = am_law_step(&c->law, &c->law_state, target_pa, measured_pa, excitation_v);
    else
        command = c->configured ? sp->safe_cmd_v : AM_FAILSAFE_DEFAULT_V;
    ss->clamped = 0;
    if (command > allowed) {
        command = allowed;
        ss->clamped = 1;
    }
    ss->last_cmd = command;
    if (c->configured)
        command = am_quantise(command, sp->dac_lsb_v, sp->dac_range_v);
    if (safe_on)
        am_governor_advance(&c->governor, command);
    ss->index += 1;
    out->command_v = command;
    out->k_hat = c->law_state.k_hat;
    out->ki = c->law_state.ki;
    out->fault = ss->fault;
    out->status = am_control_status(c);
}
