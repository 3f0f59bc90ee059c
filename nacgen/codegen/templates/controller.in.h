${banner}
/* The ${name} controller for an embedded caller: one guarded step per sample.
 *
 *   ${real} state[${P}_NX], next[${P}_NX], diag[${P}_NDIAG], params[${P}_NP], delta_c;
 *   ${name}_controller_init(y, state);              at start-up, and to reset by hand
 *   each sample:
 *     ${name}_controller_step(state, y, ybar, y_c, params, next, &delta_c, diag);
 *     copy next into state (or swap the two buffers); send delta_c to the actuator
 *
 * delta_c is the command for the actuator: whatever the inputs and the state, it lies
 * within +-params[${P}_PARAM_MAGNITUDE_LIMIT] (the design file's [actuator] magnitude_limit
 * when that parameter is not a valid limit), and it moves at most
 * params[${P}_PARAM_RATE_LIMIT] * ${P}_SAMPLE_TIME from the last command, except after a
 * reset. It is the actuator estimate of the
 * state returned (diag[${P}_DIAG_DELTA_C_HAT]); the inversion's command before the
 * limits, which the hedge compares with it, is diag[${P}_DIAG_DELTA_C_UNCLIPPED] (for
 * analysis only: never send it).
 *
 * The step never fails on its inputs: a non-finite or out-of-range y, ybar, y_c or
 * parameter leaves the state unchanged (bit for bit) and holds the last achievable
 * command; a corrupt state is re-initialised from y and the safe command
 * (${P}_SAFE_COMMAND) is output. diag[${P}_DIAG_STATUS] says which (${P}_STATUS_*).
 * state_next must not alias state. No heap, no static mutable state, no recursion.
 * Every pointer must be non-NULL (ybar may be NULL when ${P}_NYBAR is 0): a NULL one is
 * refused, nothing is read or written but the safe command into *delta_c (when delta_c
 * itself is not NULL), and the call returns ${P}_CONTROLLER_NULL_ARGUMENT.
 * The runtime parameters' layout is below (${P}_PARAM_*); the design's defaults as of
 * this generation are in ${name}_defaults.h (${P}_DEFAULT_PARAMS).
 */
#ifndef ${P}_CONTROLLER_H
#define ${P}_CONTROLLER_H

#include "${name}_step.h"

${controller_macros}

/* What ${name}_controller_step and ${name}_controller_init return for a NULL pointer. */
#define ${P}_CONTROLLER_NULL_ARGUMENT (-1)

/* One sample of the controller. Returns 0, ${P}_CONTROLLER_NULL_ARGUMENT, or the CasADi
 * step's non-zero code (which the generated step never returns). */
int ${name}_controller_step(const ${real}* state, ${real} y, const ${real}* ybar, ${real} y_c,
    const ${real}* params, ${real}* state_next, ${real}* delta_c, ${real}* diag);

/* The state at rest at output y (reference model at y, initial weights, the safe command
 * as actuator estimate): the start-up state, and what a reset writes. Returns 0 (or
 * ${P}_CONTROLLER_NULL_ARGUMENT for a NULL state). */
int ${name}_controller_init(${real} y, ${real}* state);

/* "design=${name};record=<SHA-256 of the design_record.json this code was generated with>":
 * which design a binary carries (nacgen's loader checks it after loading). */
const char* ${name}_nacgen_identity(void);

#endif
