${banner}
/* The true ${name} plant's side of a closed loop, one controller sample at a time: the
 * real actuator (rate limit, then magnitude limit), the input disturbance and gain, the
 * input delay line, an optional unmodelled second-order actuator and the RK4 plant, and the
 * output bias and (filtered) sinusoidal output disturbance a sensor adds.
 * ${name}_sim runs it beside the controller; the plant FMU (nacgen fmu --plant) is it.
 *
 *   ${name}_plant_loop loop;
 *   ${name}_plant_loop_start(&loop, x0, p, &settings);      loop.y, loop.ybar: the outputs at x0,
 *                                             loop.y_measured: y as measured (bias, disturbance)
 *   each sample:
 *     ${name}_plant_loop_sample(&loop, delta_c, p, &settings, &applied);
 *                                             the plant one sample on; loop.y, loop.ybar at its end
 *
 * p holds the true plant's parameters (${P}_NP_PLANT, names in design_record.json
 * "plant"."parameter_names"; a non-NULL pointer even when there are none). The settings'
 * delay_substeps, delay_fraction and unmodelled actuator must stay those of the start; the
 * limits, the disturbance and the gain may change between samples. Both functions check the
 * settings first (${P}_ERR_SETTINGS, nothing changed). No heap, no static mutable state,
 * no recursion.
 */
#ifndef ${P}_PLANT_LOOP_H
#define ${P}_PLANT_LOOP_H

#include "${name}_plant.h"

${plant_macros}

${settings_struct}

${error_enum}

typedef struct {
  ${real} x[${P}_NX_PLANT]; /* plant state */
  ${real} a[2]; /* unmodelled actuator: position, rate */
  ${real} line[${P}_MAX_DELAY + ${P}_SUBSTEPS]; /* plant inputs of the substeps to come */
  ${real} before; /* input of the substep before line[0] */
  ${real} position; /* the real actuator's achieved command */
  ${real} y; /* output y at the current sample */
  ${real} y_measured; /* y plus the output bias and disturbance: what a sensor reads, noise aside */
  ${real} filtered; /* the output disturbance's first-order filter state */
  ${real} filter_gain; /* 1 - exp(-T_s / T) of that filter (0 without one) */
  long long k; /* the current sample's index (the disturbance's time) */
  ${real} ybar[${P}_NYBAR_PLANT + 1]; /* the further outputs (C99 has no empty arrays) */
} ${name}_plant_loop;

/* The loop at plant state x0 (every other entry 0) and its outputs there. */
${name}_driver_status ${name}_plant_loop_start(${name}_plant_loop* loop, const ${real}* x0,
    const ${real}* p, const ${name}_run_settings* settings);

/* One controller sample with command delta_c held: the achieved command (into *applied,
 * unless NULL) enters the delay line, the plant advances to the next sample. */
${name}_driver_status ${name}_plant_loop_sample(${name}_plant_loop* loop, ${real} delta_c,
    const ${real}* p, const ${name}_run_settings* settings, ${real}* applied);

#endif
