${banner}
/* Closed-loop drivers of the ${name} controller step.
 *
 * ${name}_sim         n independent closed-loop runs (controller, RK4 plant,
 *                     zero-order hold, input delay, actuator limits) in one call;
 * ${name}_step_loop   n steps of the controller alone, state fed back;
 * ${name}_step_batch  one step of n independent controllers;
 * ${name}_bound_step  one step of one controller on buffers bound once (${name}_binding).
 *
 * Arrays are row-major: run (or controller) index first. Per run and step:
 * plant_p holds the true plant's parameters of each run (${P}_NP_PLANT, names in
 * design_record.json "plant"."parameter_names"; a non-NULL pointer even when there are none).
 * out_y (the true plant's output before the step; the controller measures it plus the
 * output bias and disturbance of the settings and the noise), out_delta_c,
 * out_delta_applied (1), out_diag (${P}_NDIAG, indices ${P}_DIAG_*), out_norms
 * (${P}_NNORMS, indices ${P}_W_NORM...); out_state is the final state. settings holds one
 * ${name}_run_settings per run (${name}_plant_loop.h, which runs the plant's side of each
 * run). noise may be NULL, else (1 + ${P}_NYBAR) values per step. The return value is a
 * ${name}_driver_status (${P}_OK = 0 on success; ${P}_ERR_ARGUMENT, with nothing
 * written, for a NULL array other than noise, and ybar when ${P}_NYBAR is 0, or a
 * negative count).
 * No heap, no static mutable state, no recursion.
 */
#ifndef ${P}_SIM_H
#define ${P}_SIM_H

#include "${name}_controller.h"
#include "${name}_plant_loop.h"

${sim_macros}

/* The buffers of one controller for ${name}_bound_step: the caller sets the
 * pointers once, then each sample y, y_c and the contents of ybar (params when they change). */
${binding_struct}

${name}_driver_status ${name}_sim(long long n_runs, long long n_steps,
    const ${real}* plant_x0, const ${real}* plant_p, const ${real}* state0, const ${real}* params,
    const ${real}* y_c, const ${real}* noise, const ${name}_run_settings* settings,
    ${real}* out_y, ${real}* out_delta_c, ${real}* out_delta_applied, ${real}* out_diag,
    ${real}* out_norms, ${real}* out_state);

${name}_driver_status ${name}_step_loop(long long n_steps, ${real}* state, ${real} y,
    const ${real}* ybar, ${real} y_c, const ${real}* params, ${real}* delta_c);

${name}_driver_status ${name}_step_batch(long long n, const ${real}* state,
    const ${real}* y, const ${real}* ybar, const ${real}* y_c, const ${real}* params,
    ${real}* state_next, ${real}* delta_c, ${real}* diag);

/* One ${name}_controller_step on b's buffers (its contract: state_next
 * must not alias state), then the new state copied into b->state, ready for the next sample.
 * Returns ${P}_OK; ${P}_ERR_ARGUMENT, with nothing written, for a NULL b or a
 * NULL pointer in it (ybar may be NULL when ${P}_NYBAR is 0); ${P}_ERR_STEP, with
 * b->state unchanged, when the step returns an error. */
${name}_driver_status ${name}_bound_step(${name}_binding* b);

#endif
