/* Port of artmouth.kernels.governor; see governor.h. */
#include "governor.h"

static void transition(double omega, double xi, double h, double out[4])
{
    double a00 = 0.0, a01 = omega * h, a10 = -(omega * h), a11 = -(2.0 * xi * omega * h);
    double t00 = 1.0, t01 = 0.0, t10 = 0.0, t11 = 1.0;
    double s00 = 1.0, s01 = 0.0, s10 = 0.0, s11 = 1.0;
    for (int k = 1; k <= AM_GOV_TAYLOR_TERMS; k++) {
        double n00 = (t00 * a00 + t01 * a10) / (double)k;
        double n01 = (t00 * a01 + t01 * a11) / (double)k;
        double n10 = (t10 * a00 + t11 * a10) / (double)k;
        double n11 = (t10 * a01 + t11 * a11) / (double)k;
        t00 = n00;
        t01 = n01;
        t10 = n10;
        t11 = n11;
        s00 += t00;
        s01 += t01;
        s10 += t10;
        s11 += t11;
    }
    out[0] = s00;
    out[1] = s01;
    out[2] = s10;
    out[3] = s11;
}

void am_governor_settle(am_governor *g, double at_v, double play_max_v)
{
    for (int m = 0; m < AM_GOV_MODELS; m++) {
        g->y[m] = at_v;
        g->w[m] = 0.0;
    }
    g->zb = at_v + play_max_v;
}

void am_governor_configure(am_governor *g, double omega_lo, double omega_hi, double xi_lo, double xi_hi, double h,
                           double at_v, double play_max_v)
{
    transition(omega_lo, xi_lo, h, g->phi[0]);
    transition(omega_lo, xi_hi, h, g->phi[1]);
    transition(omega_hi, xi_lo, h, g->phi[2]);
    transition(omega_hi, xi_hi, h, g->phi[3]);
    am_governor_settle(g, at_v, play_max_v);
}

double am_governor_allowed(am_governor *g, double spool_cap_v, double play_min_v, double play_max_v,
                           double safe_cmd_v)
{
    double y_top = g->y[0];
    for (int m = 1; m < AM_GOV_MODELS; m++)
        if (g->y[m] > y_top)
            y_top = g->y[m];
    if (y_top - play_min_v > g->zb)
        g->zb = y_top - play_min_v;
    if (y_top + play_max_v < g->zb)
        g->zb = y_top + play_max_v;
    double cap = (g->zb <= spool_cap_v) ? spool_cap_v + play_min_v : spool_cap_v - play_max_v;
    double allowed = __builtin_inf();
    for (int m = 0; m < AM_GOV_MODELS; m++) {
        double d = cap - g->y[m];
        if (d <= 0.0)
            return safe_cmd_v;
        double u = 0.5 * (cap + g->y[m]) - g->w[m] * g->w[m] / (2.0 * d);
        if (u < allowed)
            allowed = u;
    }
    if (allowed < safe_cmd_v)
        allowed = safe_cmd_v;
    return allowed;
}

void am_governor_advance(am_governor *g, double command_v)
{
    for (int m = 0; m < AM_GOV_MODELS; m++) {
        double e = g->y[m] - command_v;
        double w = g->w[m];
        g->y[m] = command_v + (g->phi[m][0] * e + g->phi[m][1] * w);
        g->w[m] = g->phi[m][2] * e + g->phi[m][3] * w;
    }
}
