${banner}
/* The ${name} controller for an embedded caller: one guarded step per sample.
 *
 *   ${real} state[${P}_NX], next[${P}_NX], diag[${P}_NDIAG], params[${P}_NP], delta_c;
 *   ${name}_controller_init(y, state);              at start-up, and to reset by hand
 *   each sample:
 *     ${name}_controller_step(state, y, ybar, y_c, params, next, &delta_c, diag);
 *     copy next into state (or swap the two buffers); send delta_c to the actuator
 *
 * The step never fails on its inputs: a non-finite or out-of-range y, ybar, y_c or
 * parameter leaves the state unchanged (bit for bit) and holds the last achievable
 * command; a corrupt state is re-initialised from y and the safe command
 * (${P}_SAFE_COMMAND) is output. diag[${P}_DIAG_STATUS] says which (${P}_STATUS_*).
 * state_next must not alias state. No heap, no static mutable state, no recursion.
 * The runtime parameters' layout is below (${P}_PARAM_*); the design's defaults as of
 * this generation are in ${name}_defaults.h (${P}_DEFAULT_PARAMS).
 */
#ifndef ${P}_CONTROLLER_H
#define ${P}_CONTROLLER_H

#include "${name}_step.h"

${controller_macros}

/* One sample of the controller. Returns 0, or the CasADi step's non-zero code (which
 * the generated step never returns). */
int ${name}_controller_step(const ${real}* state, ${real} y, const ${real}* ybar, ${real} y_c,
    const ${real}* params, ${real}* state_next, ${real}* delta_c, ${real}* diag);

/* The state at rest at output y (reference model at y, initial weights, the safe command
 * as actuator estimate): the start-up state, and what a reset writes. Returns 0. */
int ${name}_controller_init(${real} y, ${real}* state);

/* "design=${name};record=<SHA-256 of the design_record.json this code was generated with>":
 * which design a binary carries (nacgen's loader checks it after loading). */
const char* ${name}_nacgen_identity(void);

#endif
