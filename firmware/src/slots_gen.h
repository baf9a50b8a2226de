/* The law's parameter and state structs, from the P_/S_ declarations of artmouth/kernels/law.py, and
 * the safety parameters; generated from artmouth/firmware/wire_spec.py by python -m artmouth.firmware.wire_gen: do not edit.
 * Each struct is the float64 array of its slots, in order, so that the host fills it from the array
 * (pack_controller(), the settings frame) byte for byte. */
#ifndef AM_SLOTS_GEN_H
#define AM_SLOTS_GEN_H

#define AM_LAW_N_PARAMS 33
#define AM_LAW_N_STATE 11
#define AM_SAFETY_N_PARAMS 25

/* the controller's parameters: the P_* slots of artmouth/kernels/law.py */
typedef struct {
    double open_loop; /* P_OPEN_LOOP 0: 1: no feedback, command = feed-forward + excitation */
    double kp; /* P_KP 1: proportional gain (V/kPa) */
    double ki0; /* P_KI0 2: integral gain at the reference point (V/(kPa s)) */
    double umin; /* P_UMIN 3: lower command clamp (V) */
    double umax; /* P_UMAX 4: upper command clamp (V); the rig lowers it to its flow limit */
    double schedule; /* P_SCHEDULE 5: SCHEDULE_FIXED, _ADAPTIVE or _POLE */
    double gamma; /* P_GAMMA 6: gradient gain of the K estimator (1/(V^2 s)) */
    double v0; /* P_V0 7: opening command of K = Pm/(u - V0) (V) */
    double klp_tau; /* P_KLP_TAU 8: time constant of the low-pass on K_hat (s) */
    double kref; /* P_KREF 9: K0 at the reference point (kPa/V) */
    double kfloor; /* P_KFLOOR 10: floor of K_hat (kPa/V) */
    double beta; /* P_BETA 11: beta of eq. 27 */
    double tau_per_k; /* P_TAU_PER_K 12: tau/K of the pole-compensating schedule (s V/kPa) */
    double ki_max; /* P_KI_MAX 13: upper bound of the scheduled ki (V/(kPa s)) */
    double dither_shape; /* P_DITHER_SHAPE 14: index in DITHER_SHAPES */
    double dither_amp; /* P_DITHER_AMP 15: dither amplitude (V) */
    double dither_freq; /* P_DITHER_FREQ 16: dither frequency (Hz) */
    double coulomb; /* P_COULOMB 17: Coulomb offset (V) */
    double coulomb_thresh; /* P_COULOMB_THRESH 18: target slope below which no offset (kPa/s) */
    double ff_static; /* P_FF_STATIC 19: static feed-forward (V) */
    double ff_deriv; /* P_FF_DERIV 20: gain on the filtered target derivative (V s/kPa) */
    double ff_tau; /* P_FF_TAU 21: time constant of the derivative filter (s) */
    double dt; /* P_DT 22: control period (s) */
    double notch_on; /* P_NOTCH_ON 23: 1: notch the measured pressure at the dither frequency */
    double nb0; /* P_NB0 24: notch numerator b0 */
    double nb1; /* P_NB1 25: notch numerator b1 */
    double nb2; /* P_NB2 26: notch numerator b2 */
    double na1; /* P_NA1 27: notch denominator a1 */
    double na2; /* P_NA2 28: notch denominator a2 */
    double ff_a; /* P_FF_A 29: dt / (tau_ff + dt) */
    double klp_a; /* P_KLP_A 30: dt / (tau_K + dt), 0 when the low-pass is off */
    double rate; /* P_RATE 31: 1 / dt */
    double i_start; /* P_I_START 32: integral term at start (V) */
} am_law_params;

/* the controller's state: the S_* slots of artmouth/kernels/law.py */
typedef struct {
    double integral; /* S_INTEGRAL 0: integral term (V) */
    double k_raw; /* S_K_RAW 1: gradient estimate of K (kPa/V) */
    double k_hat; /* S_K_HAT 2: low-passed estimate used by the schedule (kPa/V) */
    double prev_target; /* S_PREV_TARGET 3: previous target (kPa); NaN before the first step */
    double deriv; /* S_DERIV 4: filtered target derivative (kPa/s) */
    double phase; /* S_PHASE 5: dither phase (cycles, in [0, 1)) */
    double ki; /* S_KI 6: integral gain in use (V/(kPa s)) */
    double u_pi; /* S_U_PI 7: last command before dither and excitation (V) */
    double notch1; /* S_NOTCH1 8: notch filter memory (transposed direct form II) */
    double notch2; /* S_NOTCH2 9: notch memory */
    double k_hold; /* S_K_HOLD 10: sign of the first error while K_hat is held >= K0 after a step from rest, 0 once released */
} am_law_state;

/* the safety layer's parameters (SETTINGS carries them as-is) */
typedef struct {
    double enabled; /* 0 Q_SAFE_ON: interlocks on (1) or off (0) */
    double p_max_pa; /* 1 Q_SAFE_PMAX: overpressure limit (Pa) */
    double rate_max_pa_s; /* 2 Q_SAFE_RATE: rate trip (Pa/s) */
    double lead_s; /* 3 Q_SAFE_LEAD: overpressure look-ahead (s) */
    double a_p; /* 4 Q_SAFE_A_P: one-pole coefficient of the pressure filter, 0.2 ms */
    double a_r; /* 5 Q_SAFE_A_R: one-pole coefficient of the rate filter, 0.5 ms */
    double a_rs; /* 6 Q_SAFE_A_RS: one-pole coefficient of the slow rate filter, 10 ms */
    double rate_hz; /* 7 Q_RATE_HZ: control rate (Hz) */
    double stuck_n; /* 8 Q_STUCK_N: periods of a frozen reading */
    double stuck_v; /* 9 Q_STUCK_V: command change that starts the stuck count of a noise-free frozen reading (V) */
    double sens_fs_pa; /* 10 Q_SENS_FS: sensor full scale (Pa) */
    double sens_lsb_pa; /* 11 Q_SENS_LSB: sensor LSB (Pa) */
    double noise_expected; /* 12 Q_NOISE: 1: a reading frozen stuck_n periods is stuck, command or not */
    double safe_cmd_v; /* 13 Q_SAFE_CMD: the fail-safe command (V; the DAC's most negative code, -10 V) */
    double ctrl_umax_v; /* 14 Q_CTRL_UMAX: the controller's own upper clamp (V) */
    double dac_lsb_v; /* 15 Q_DAC_LSB: DAC LSB (V) */
    double dac_range_v; /* 16 Q_DAC_RANGE: DAC range +- (V) */
    double link_timeout; /* 17: periods without a valid frame -> link lost; 0 = off */
    double gov_omega_lo; /* 18 Q_GOV_OMEGA_LO: armature governor: lowest declared resonance (rad/s) */
    double gov_omega_hi; /* 19 Q_GOV_OMEGA_HI: armature governor: highest declared resonance (rad/s) */
    double gov_xi_lo; /* 20 Q_GOV_XI_LO: armature governor: lowest declared damping */
    double gov_xi_hi; /* 21 Q_GOV_XI_HI: armature governor: highest declared damping */
    double play_min_v; /* 22 Q_PLAY_MIN_V: narrowest half play (V) */
    double play_max_v; /* 23 Q_PLAY_MAX_V: widest half play plus stiction (V) */
    double gov_initial_v; /* 24 Q_GOV_INITIAL_V: the armature's position at the start (V) */
} am_safety_params;

_Static_assert(sizeof(am_law_params) == AM_LAW_N_PARAMS * sizeof(double), "params layout = P_* array");
_Static_assert(sizeof(am_law_state) == AM_LAW_N_STATE * sizeof(double), "state layout = S_* array");
_Static_assert(sizeof(am_safety_params) == AM_SAFETY_N_PARAMS * sizeof(double), "safety layout");

#endif
