${banner}
/* The true ${name} plant's side of a closed loop: see ${name}_plant_loop.h. */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "${name}_plant_loop.h"

/* The CasADi functions of the plant, called through one routine with work arrays sized
 * for the largest of them (from their generated *_SZ_* numbers; C99 has no zero-length
 * arrays, so at least one entry). */
#define ${P}_MAX2(a, b) (((a) > (b)) ? (a) : (b))
#define ${P}_PLANT_IW ${P}_MAX2(1, ${P}_MAX2(${P}_MAX2(${name}_plant_SZ_IW, ${name}_plant_output_SZ_IW), ${P}_MAX2(${name}_plant_step_SZ_IW, ${name}_plant_actuated_step_SZ_IW)))
#define ${P}_PLANT_W ${P}_MAX2(1, ${P}_MAX2(${P}_MAX2(${name}_plant_SZ_W, ${name}_plant_output_SZ_W), ${P}_MAX2(${name}_plant_step_SZ_W, ${name}_plant_actuated_step_SZ_W)))
#define ${P}_PLANT_ARG ${P}_MAX2(${P}_MAX2(${name}_plant_SZ_ARG, ${name}_plant_output_SZ_ARG), ${P}_MAX2(${name}_plant_step_SZ_ARG, ${name}_plant_actuated_step_SZ_ARG))
#define ${P}_PLANT_RES ${P}_MAX2(${P}_MAX2(${name}_plant_SZ_RES, ${name}_plant_output_SZ_RES), ${P}_MAX2(${name}_plant_step_SZ_RES, ${name}_plant_actuated_step_SZ_RES))

/* Compile-time checks of what the calls below assume about the argument tables. */
typedef char ${name}_assert_plant_tables[((${P}_PLANT_ARG >= 6) && (${P}_PLANT_RES >= 3)) ? 1 : -1];

typedef int (*${name}_casadi_function)(const casadi_real** arg, casadi_real** res,
    casadi_int* iw, casadi_real* w, int mem);

/* fn on the n_in inputs and n_out outputs given (n_in <= PLANT_ARG, n_out <= PLANT_RES). */
static int call_casadi(${name}_casadi_function fn, const casadi_real* const* inputs, size_t n_in,
    casadi_real* const* outputs, size_t n_out) {
  const casadi_real* arg[${P}_PLANT_ARG];
  casadi_real* res[${P}_PLANT_RES];
  casadi_int iw[${P}_PLANT_IW];
  casadi_real w[${P}_PLANT_W];
  size_t i;
  for (i = 0u; i < n_in; ++i) {
    arg[i] = inputs[i];
  }
  for (i = 0u; i < n_out; ++i) {
    res[i] = outputs[i];
  }
  return fn(arg, res, iw, w, 0);
}

/* fn on the arrays in and out (of inputs and outputs, in the function's order). */
#define ${P}_CALL(fn, in, out) \
  call_casadi((fn), (in), sizeof (in) / sizeof (in)[0], (out), sizeof (out) / sizeof (out)[0])

/* The real actuator: rate limit, then magnitude limit; a non-finite command holds. */
static ${real} actuator_apply(${real} command, ${real} position, ${real} magnitude, ${real} rate,
    ${real} ts) {
  ${real} achieved = position;
  const ${real} step = rate * ts;
  if (isfinite(command) != 0) {
    achieved = command;
    if (achieved < (position - step)) {
      achieved = position - step;
    }
    if (achieved > (position + step)) {
      achieved = position + step;
    }
    if (achieved < -magnitude) {
      achieved = -magnitude;
    }
    if (achieved > magnitude) {
      achieved = magnitude;
    }
  }
  return achieved;
}

/* (y, ybar) at plant state x */
static int call_output(const ${real}* x, const ${real}* p, ${real}* y, ${real}* ybar) {
  const casadi_real* const in[] = {x, p};
  casadi_real* const out[] = {y, ybar};
  return ${P}_CALL(${name}_plant_output, in, out);
}

/* One plant step of length h with input u; an unmodelled actuator (a: position, rate) in
 * series when its bandwidth is > 0. x (and a) are updated in place. */
static int plant_piece(${real}* x, ${real}* a, ${real} u, ${real} h, const ${real}* p,
    const ${name}_run_settings* s) {
  ${real} x_next[${P}_NX_PLANT];
  int flag;
  if (s->actuator_bandwidth > 0.0${f}) {
    ${real} a_next[2];
    const ${real} act[2] = {s->actuator_bandwidth, s->actuator_damping};
    const casadi_real* const in[] = {x, a, &u, &h, p, act};
    casadi_real* const out[] = {x_next, a_next};
    flag = ${P}_CALL(${name}_plant_actuated_step, in, out);
    (void) memcpy(a, a_next, sizeof a_next);
  } else {
    const casadi_real* const in[] = {x, &u, &h, p};
    casadi_real* const out[] = {x_next};
    flag = ${P}_CALL(${name}_plant_step, in, out);
  }
  (void) memcpy(x, x_next, sizeof x_next);
  return flag;
}

/* The plant over one sample. line[0..SUBSTEPS-1] are the inputs of its substeps, before the
 * input of the substep before. The fast path (a whole-substep delay, no actuator model) is
 * one call of NAME_plant; otherwise substep by substep, a fractional delay splitting each
 * substep at the instant the delayed input changes: the same operations, so the same
 * numbers when the fraction is 0. */
static int plant_sample(${real}* x, ${real}* a, const ${real}* line, ${real} before,
    const ${real}* p, const ${name}_run_settings* s, ${real}* y, ${real}* ybar) {
  int flag = 0;
  if ((s->delay_fraction == 0.0${f}) && (s->actuator_bandwidth == 0.0${f})) {
    ${real} x_next[${P}_NX_PLANT];
    const casadi_real* const in[] = {x, line, p};
    casadi_real* const out[] = {x_next, y, ybar};
    flag = ${P}_CALL(${name}_plant, in, out);
    (void) memcpy(x, x_next, sizeof x_next);
  } else {
    const ${real} h = s->sample_time / (${real}) ${P}_SUBSTEPS;
    const ${real} first = s->delay_fraction * h;
    const ${real} second = h - first;
    long long j;
    for (j = 0; (j < ${P}_SUBSTEPS) && (flag == 0); ++j) {
      if (s->delay_fraction > 0.0${f}) {
        flag = plant_piece(x, a, (j == 0) ? before : line[j - 1], first, p, s);
        if (flag == 0) {
          flag = plant_piece(x, a, line[j], second, p, s);
        }
      } else {
        flag = plant_piece(x, a, line[j], h, p, s);
      }
    }
    if (flag == 0) {
      flag = call_output(x, p, y, ybar);
    }
  }
  return flag;
}

/* What the measurement adds to the true output at sample k (the measurement noise aside):
 * the sinusoidal output disturbance from its start (0 before), through the first-order
 * filter 1 / (T s + 1) when its time constant T is > 0 (gain = 1 - e^(-T_s / T), *f its
 * state, f[k + 1] = f[k] + gain (d[k] - f[k])), plus the output bias. */
static ${real} output_disturbance(const ${name}_run_settings* s, long long k, ${real} gain,
    ${real}* f) {
  const ${real} since = (((${real}) k) * s->sample_time) - s->output_disturbance_start;
  ${real} d = 0.0${f};
  if ((s->output_disturbance_amplitude != 0.0${f}) && (since >= 0.0${f})) {
    d = s->output_disturbance_amplitude
        * sin${f}((s->output_disturbance_frequency * since) + s->output_disturbance_phase);
  }
  if (s->output_disturbance_time_constant > 0.0${f}) {
    const ${real} held = *f;
    *f = held + (gain * (d - held));
    d = held;
  }
  return d + s->output_bias;
}

/* 1 when the settings are usable: every ${real} finite, limits and sample time > 0, the
 * unmodelled actuator's bandwidth and damping >= 0, the delay within the line. */
static int settings_ok(const ${name}_run_settings* s) {
  int ok = 1;
  if (${settings_not_finite}) {
    ok = 0;
  }
  if ((s->magnitude_limit <= 0.0${f}) || (s->rate_limit <= 0.0${f}) || (s->sample_time <= 0.0${f})) {
    ok = 0;
  }
  if ((s->actuator_bandwidth < 0.0${f}) || (s->actuator_damping < 0.0${f})) {
    ok = 0;
  }
  if (!((s->delay_fraction >= 0.0${f}) && (s->delay_fraction < 1.0${f}))) {
    ok = 0;
  }
  if ((s->delay_substeps < 0) || (s->delay_substeps > ${P}_MAX_DELAY)) {
    ok = 0;
  }
  return ok;
}

${name}_driver_status ${name}_plant_loop_start(${name}_plant_loop* loop, const ${real}* x0,
    const ${real}* p, const ${name}_run_settings* settings) {
  ${name}_driver_status status = ${P}_OK;
  if (settings_ok(settings) == 0) {
    status = ${P}_ERR_SETTINGS;
  } else {
    long long j;
    (void) memcpy(loop->x, x0, sizeof loop->x);
    loop->a[0] = 0.0${f};
    loop->a[1] = 0.0${f};
    for (j = 0; j < (${P}_MAX_DELAY + ${P}_SUBSTEPS); ++j) {
      loop->line[j] = 0.0${f};
    }
    loop->before = 0.0${f};
    loop->position = 0.0${f};
    loop->y = 0.0${f};
    for (j = 0; j <= ${P}_NYBAR_PLANT; ++j) {
      loop->ybar[j] = 0.0${f};
    }
    loop->filtered = 0.0${f};
    loop->filter_gain = (settings->output_disturbance_time_constant > 0.0${f})
        ? -expm1${f}(-settings->sample_time / settings->output_disturbance_time_constant)
        : 0.0${f};
    loop->k = 0;
    if (call_output(loop->x, p, &loop->y, loop->ybar) != 0) {
      status = ${P}_ERR_PLANT;
    }
    loop->y_measured = loop->y + output_disturbance(settings, loop->k, loop->filter_gain,
        &loop->filtered);
  }
  return status;
}

${name}_driver_status ${name}_plant_loop_sample(${name}_plant_loop* loop, ${real} delta_c,
    const ${real}* p, const ${name}_run_settings* settings, ${real}* applied) {
  ${name}_driver_status status = ${P}_OK;
  if (settings_ok(settings) == 0) {
    status = ${P}_ERR_SETTINGS;
  } else {
    const long long delay = settings->delay_substeps;
    const long long len = delay + ${P}_SUBSTEPS;
    const ${real} achieved = actuator_apply(delta_c, loop->position, settings->magnitude_limit,
        settings->rate_limit, settings->sample_time);
    long long j;
    loop->position = achieved;
    if (applied != NULL) {
      *applied = achieved;
    }
    /* this sample's inputs are the SUBSTEPS entries after the delay */
    for (j = delay; j < len; ++j) {
      loop->line[j] = settings->input_gain * (achieved + settings->input_disturbance);
    }
    if (plant_sample(loop->x, loop->a, loop->line, loop->before, p, settings, &loop->y,
        loop->ybar) != 0) {
      status = ${P}_ERR_PLANT;
    } else {
      loop->before = loop->line[${P}_SUBSTEPS - 1];
      for (j = 0; (j + ${P}_SUBSTEPS) < len; ++j) {
        loop->line[j] = loop->line[j + ${P}_SUBSTEPS];
      }
      loop->k += 1;
      loop->y_measured = loop->y + output_disturbance(settings, loop->k, loop->filter_gain,
          &loop->filtered);
    }
  }
  return status;
}
