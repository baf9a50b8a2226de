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
 * am_safety_params: 25 float64 in this order (the settings frame carries them as-is).
 */
#ifndef AM_SAFETY_H
#define AM_SAFETY_H

#include <stdint.h>

#define AM_SAFETY_N_PARAMS 25

typedef struct {
    double enabled;         /*  0 Q_SAFE_ON: 1 = interlocks active */
    double p_max_pa;        /*  1 Q_SAFE_PMAX */
    double rate_max_pa_s;   /*  2 Q_SAFE_RATE */
    double lead_s;          /*  3 Q_SAFE_LEAD */
    double a_p;             /*  4 Q_SAFE_A_P: one-pole coefficient, 0.2 ms */
    double a_r;             /*  5 Q_SAFE_A_R: 0.5 ms */
    double a_rs;            /*  6 Q_SAFE_A_RS: 10 ms */
    double rate_hz;         /*  7 Q_RATE_HZ */
    double stuck_n;         /*  8 Q_STUCK_N (periods) */
    double stuck_v;         /*  9 Q_STUCK_V (V) */
    double sens_fs_pa;      /* 10 Q_SENS_FS */
    double sens_lsb_pa;     /* 11 Q_SENS_LSB */
    double noise_expected;  /* 12 Q_NOISE: 1 = a frozen reading is stuck whatever the command */
    double safe_cmd_v;      /* 13 Q_SAFE_CMD: the fail-safe command */
    double ctrl_umax_v;     /* 14 Q_CTRL_UMAX: the controller's own upper clamp */
    double dac_lsb_v;       /* 15 Q_DAC_LSB */
    double dac_range_v;     /* 16 Q_DAC_RANGE */
    double link_timeout;    /* 17 periods without a valid frame -> link lost; 0 = off */
    double gov_omega_lo;    /* 18 Q_GOV_OMEGA_LO: armature governor (governor.h), rad/s */
    double gov_omega_hi;    /* 19 Q_GOV_OMEGA_HI */
    double gov_xi_lo;       /* 20 Q_GOV_XI_LO */
    double gov_xi_hi;       /* 21 Q_GOV_XI_HI */
    double play_min_v;      /* 22 Q_PLAY_MIN_V: narrowest half play (V) */
    double play_max_v;      /* 23 Q_PLAY_MAX_V: widest half play plus stiction (V) */
    double gov_initial_v;   /* 24 Q_GOV_INITIAL_V: the armature's position at the start (V) */
} am_safety_params;

_Static_assert(sizeof(am_safety_params) == AM_SAFETY_N_PARAMS * sizeof(double), "safety layout");

/* fault codes: the kernel's FAULT_* plus the link watchdog */
enum {
    AM_FAULT_NONE = 0,
    AM_FAULT_OVERPRESSURE = 1,
    AM_FAULT_RATE = 2,
    AM_FAULT_NAN = 3,
    AM_FAULT_STUCK = 4,
    AM_FAULT_SATURATION = 5,
    AM_FAULT_LINK_LOST = 6,
    AM_FAULT_UNDERRUN = 7, /* board streaming: the target ring stayed empty for link_timeout periods */
};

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
