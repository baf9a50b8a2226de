/* One control period of the firmware: safety check, controller (or fail-safe), flow-limit
 * ceiling, DAC quantisation. The same sequence as artmouth.kernels.rig.run_block between
 * "1. sensor" and the amplifier; the ceiling (the kernel's X_CMD_CEIL: the flow-limit cap on
 * the spool at the present supply) is an input here, because the supply-pressure sensor is
 * simulated on the host for now; the armature governor (governor.h) keeps the spool under it. */
#ifndef AM_CONTROL_H
#define AM_CONTROL_H

#include "governor.h"
#include "law.h"
#include "safety.h"

/* the command before any settings arrived: -10 V, the most negative code of a +-10 V DAC */
#define AM_FAILSAFE_DEFAULT_V (-10.0)

typedef struct {
    am_law_params law;
    am_law_state law_state;
    am_safety_params safety;
    am_safety_state safety_state;
    am_governor governor; /* the flow-limit interlock's armature governor */
    uint32_t configured;
} am_control;

typedef struct {
    double command_v;    /* quantised DAC command (V) */
    double k_hat;        /* law state K_hat (kPa/V) */
    double ki;           /* law state ki (V/(kPa s)) */
    uint32_t fault;      /* AM_FAULT_* */
    uint32_t status;     /* AM_STATUS_* flags */
} am_control_out;

/* status flags (the exchange reply's status field): AM_STATUS_* in wire_gen.h */

/* Load parameters (returns 0 when invalid: nothing changes) and reset law and safety state. */
int am_control_configure(am_control *c, const am_law_params *law, const am_safety_params *safety);
/* One period. */
void am_control_step(am_control *c, double target_pa, double measured_pa, double excitation_v,
                     double ceiling_v, am_control_out *out);
uint32_t am_control_status(const am_control *c);

#endif
