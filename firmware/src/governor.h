/* The armature governor of the flow-limit interlock: a port of artmouth.kernels.governor.
 *
 * Four models of the armature (its declared resonance and damping, each at both ends of
 * its tolerance), in normalised coordinates (position y in command volts, w = ydot / omega),
 * advanced on the very commands sent. A model held at u from now on never rises above
 * u + sqrt((y - u)^2 + w^2), so the governor allows the largest u for which that stays at or
 * below the cap of every model: u <= (c + y) / 2 - w^2 / (2 (c - y)). The spool bound zb
 * follows the friction play (pushed up to the armature less the narrowest half play, never
 * more than the widest half play plus stiction above it). Same operand order as the Python
 * kernel (bit-exact with -ffp-contract=off). */
#ifndef AM_GOVERNOR_H
#define AM_GOVERNOR_H

#define AM_GOV_MODELS 4
#define AM_GOV_TAYLOR_TERMS 12

typedef struct {
    double phi[AM_GOV_MODELS][4]; /* exact zero-order-hold transitions, by a 12-term Taylor series */
    double y[AM_GOV_MODELS];      /* positions (V) */
    double w[AM_GOV_MODELS];      /* normalised velocities (V) */
    double zb;                    /* bound on the spool position (V) */
} am_governor;

/* Transitions of the corner models (omega in rad/s, h the control period in s); models at rest at `at_v`. */
void am_governor_configure(am_governor *g, double omega_lo, double omega_hi, double xi_lo, double xi_hi, double h,
                           double at_v, double play_max_v);
/* Models at rest at `at_v` (V), the spool anywhere within the play. */
void am_governor_settle(am_governor *g, double at_v, double play_max_v);
/* Highest command allowed this period (V), zb updated; `spool_cap_v` is the flow-limit ceiling. */
double am_governor_allowed(am_governor *g, double spool_cap_v, double play_min_v, double play_max_v,
                           double safe_cmd_v);
/* Advance every model by one period on the command sent (V). */
void am_governor_advance(am_governor *g, double command_v);

#endif
