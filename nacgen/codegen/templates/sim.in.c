${banner}
/* Closed-loop drivers of the ${name} controller step: see ${name}_sim.h. */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "${name}_sim.h"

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
typedef char ${name}_assert_norm_columns[((${P}_W_MAX_ABS == (${P}_W_NORM + 1)) && (${P}_V_MAX_ABS == (${P}_V_NORM + 1))) ? 1 : -1];

typedef int (*${name}_casadi_function)(const casadi_real** arg, casadi_real** res,
    casadi_int* iw, casadi_real* w, int mem);

static int call_casadi(${name}_casadi_function fn, const casadi_real** arg, casadi_real** res) {
  casadi_int iw[${P}_PLANT_IW];
  casadi_real w[${P}_PLANT_W];
  return fn(arg, res, iw, w, 0);
}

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
  const casadi_real* arg[${P}_PLANT_ARG];
  casadi_real* res[${P}_PLANT_RES];
  arg[0] = x;
  arg[1] = p;
  res[0] = y;
  res[1] = ybar;
  return call_casadi(${name}_plant_output, arg, res);
}

/* One plant step of length h with input u; an unmodelled actuator (a: position, rate) in
 * series when its bandwidth is > 0. x (and a) are updated in place. */
static int plant_piece(${real}* x, ${real}* a, ${real} u, ${real} h, const ${real}* p,
    const ${name}_run_settings* s) {
  const casadi_real* arg[${P}_PLANT_ARG];
  casadi_real* res[${P}_PLANT_RES];
  ${real} x_next[${P}_NX_PLANT];
  ${real} a_next[2];
  ${real} act[2];
  int flag;
  act[0] = s->actuator_bandwidth;
  act[1] = s->actuator_damping;
  if (s->actuator_bandwidth > 0.0${f}) {
    arg[0] = x;
    arg[1] = a;
    arg[2] = &u;
    arg[3] = &h;
    arg[4] = p;
    arg[5] = act;
    res[0] = x_next;
    res[1] = a_next;
    flag = call_casadi(${name}_plant_actuated_step, arg, res);
    (void) memcpy(a, a_next, sizeof a_next);
  } else {
    arg[0] = x;
    arg[1] = &u;
    arg[2] = &h;
    arg[3] = p;
    res[0] = x_next;
    flag = call_casadi(${name}_plant_step, arg, res);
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
    const casadi_real* arg[${P}_PLANT_ARG];
    casadi_real* res[${P}_PLANT_RES];
    ${real} x_next[${P}_NX_PLANT];
    arg[0] = x;
    arg[1] = line;
    arg[2] = p;
    res[0] = x_next;
    res[1] = y;
    res[2] = ybar;
    flag = call_casadi(${name}_plant, arg, res);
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

/* out[0] = ||x||_2, out[1] = max |x_i| (NaN if an entry is NaN) */
static void norms_of(const ${real}* x, long long n, ${real}* out) {
  ${real} s = 0.0${f};
  ${real} m = 0.0${f};
  long long i;
  for (i = 0; i < n; ++i) {
    const ${real} a = fabs${f}(x[i]);
    s += x[i] * x[i];
    if ((a > m) || (x[i] != x[i])) {
      m = a;
    }
  }
  out[0] = sqrt${f}(s);
  out[1] = m;
}

/* 1 when the settings are usable: every ${real} finite, limits and sample time > 0,
 * the delay within the line. */
static int settings_ok(const ${name}_run_settings* s) {
  int ok = 1;
  if ((isfinite(s->magnitude_limit) == 0) || (isfinite(s->rate_limit) == 0)
      || (isfinite(s->sample_time) == 0) || (isfinite(s->input_disturbance) == 0)) {
    ok = 0;
  }
  if ((s->magnitude_limit <= 0.0${f}) || (s->rate_limit <= 0.0${f}) || (s->sample_time <= 0.0${f})) {
    ok = 0;
  }
  if ((isfinite(s->input_gain) == 0) || (isfinite(s->actuator_bandwidth) == 0)
      || (isfinite(s->actuator_damping) == 0) || (s->actuator_bandwidth < 0.0${f})
      || (s->actuator_damping < 0.0${f})) {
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

static ${name}_driver_status one_run(long long n_steps, const ${real}* plant_x0,
    const ${real}* plant_p, const ${real}* state0, const ${real}* params, const ${real}* y_c,
    const ${real}* noise, const ${name}_run_settings* settings, ${real}* out_y,
    ${real}* out_delta_c, ${real}* out_delta_applied, ${real}* out_diag, ${real}* out_norms,
    ${real}* out_state) {
  ${name}_driver_status status = ${P}_OK;
  if (settings_ok(settings) == 0) {
    status = ${P}_ERR_SETTINGS;
  } else {
    ${real} x[${P}_NX_PLANT];
    ${real} a[2] = {0.0${f}, 0.0${f}};
    ${real} state[${P}_NX];
    ${real} state_next[${P}_NX];
    ${real} ybar[${P}_NYBAR + 1];
    ${real} ybar_meas[${P}_NYBAR + 1];
    ${real} line[${P}_MAX_DELAY + ${P}_SUBSTEPS];
    ${real} before = 0.0${f};
    ${real} y = 0.0${f};
    ${real} delta_c = 0.0${f};
    ${real} position = 0.0${f};
    long long k;
    long long j;
    const long long delay = settings->delay_substeps;
    const long long len = delay + ${P}_SUBSTEPS;
    (void) memcpy(x, plant_x0, sizeof x);
    (void) memcpy(state, state0, sizeof state);
    for (j = 0; j < len; ++j) {
      line[j] = 0.0${f};
    }
    for (j = 0; j <= ${P}_NYBAR; ++j) {
      ybar[j] = 0.0${f};
    }
    /* the first measurement: the outputs at the initial plant state */
    if (call_output(x, plant_p, &y, ybar) != 0) {
      status = ${P}_ERR_PLANT;
    }
    for (k = 0; (k < n_steps) && (status == ${P}_OK); ++k) {
      ${real}* diag = &out_diag[k * ${P}_NDIAG];
      const ${real}* nk = (noise != NULL) ? &noise[k * (${P}_NYBAR + 1)] : NULL;
      const ${real} y_meas = y + ((nk != NULL) ? nk[0] : 0.0${f});
      for (j = 0; j < ${P}_NYBAR; ++j) {
        ybar_meas[j] = ybar[j] + ((nk != NULL) ? nk[1 + j] : 0.0${f});
      }
      if (${name}_controller_step(state, y_meas, ybar_meas, y_c[k], params, state_next, &delta_c,
          diag) != 0) {
        status = ${P}_ERR_STEP;
      } else {
        const ${real} applied = actuator_apply(delta_c, position, settings->magnitude_limit,
            settings->rate_limit, settings->sample_time);
        (void) memcpy(state, state_next, sizeof state);
        position = applied;
        out_y[k] = y;
        out_delta_c[k] = delta_c;
        out_delta_applied[k] = applied;
        norms_of(&state[${P}_STATE_W_OFFSET], ${P}_STATE_W_SIZE,
            &out_norms[(k * ${P}_NNORMS) + ${P}_W_NORM]);
        norms_of(&state[${P}_STATE_V_OFFSET], ${P}_STATE_V_SIZE,
            &out_norms[(k * ${P}_NNORMS) + ${P}_V_NORM]);
        /* delay line: this sample's inputs are the first SUBSTEPS entries */
        for (j = delay; j < len; ++j) {
          line[j] = settings->input_gain * (applied + settings->input_disturbance);
        }
        if (plant_sample(x, a, line, before, plant_p, settings, &y, ybar) != 0) {
          status = ${P}_ERR_PLANT;
        } else {
          before = line[${P}_SUBSTEPS - 1];
          for (j = 0; (j + ${P}_SUBSTEPS) < len; ++j) {
            line[j] = line[j + ${P}_SUBSTEPS];
          }
        }
      }
    }
    if (status == ${P}_OK) {
      (void) memcpy(out_state, state, sizeof state);
    }
  }
  return status;
}

${name}_driver_status ${name}_sim(long long n_runs, long long n_steps,
    const ${real}* plant_x0, const ${real}* plant_p, const ${real}* state0, const ${real}* params,
    const ${real}* y_c, const ${real}* noise, const ${name}_run_settings* settings,
    ${real}* out_y, ${real}* out_delta_c, ${real}* out_delta_applied, ${real}* out_diag,
    ${real}* out_norms, ${real}* out_state) {
  long long r;
  ${name}_driver_status status = ${P}_OK;
  if ((n_runs < 0) || (n_steps < 0) || (plant_x0 == NULL) || (plant_p == NULL)
      || (state0 == NULL) || (params == NULL) || (y_c == NULL) || (settings == NULL)
      || (out_y == NULL) || (out_delta_c == NULL) || (out_delta_applied == NULL)
      || (out_diag == NULL) || (out_norms == NULL) || (out_state == NULL)) {
    status = ${P}_ERR_ARGUMENT;
  }
  for (r = 0; (r < n_runs) && (status == ${P}_OK); ++r) {
    const long long rows = r * n_steps;
    const ${real}* run_noise = (noise != NULL) ? &noise[rows * (${P}_NYBAR + 1)] : NULL;
    status = one_run(n_steps, &plant_x0[r * ${P}_NX_PLANT], &plant_p[r * ${P}_NP_PLANT],
        &state0[r * ${P}_NX],
        &params[r * ${P}_NP], &y_c[rows], run_noise, &settings[r], &out_y[rows],
        &out_delta_c[rows], &out_delta_applied[rows], &out_diag[rows * ${P}_NDIAG],
        &out_norms[rows * ${P}_NNORMS], &out_state[r * ${P}_NX]);
  }
  return status;
}

${name}_driver_status ${name}_step_loop(long long n_steps, ${real}* state, ${real} y,
    const ${real}* ybar, ${real} y_c, const ${real}* params, ${real}* delta_c) {
  ${real} next[${P}_NX];
  ${real} diag[${P}_NDIAG];
  long long k;
  ${name}_driver_status status = ${P}_OK;
  if ((n_steps < 0) || (state == NULL) || (params == NULL) || (delta_c == NULL)${ybar_null}) {
    status = ${P}_ERR_ARGUMENT;
  }
  for (k = 0; (k < n_steps) && (status == ${P}_OK); ++k) {
    if (${name}_controller_step(state, y, ybar, y_c, params, next, delta_c, diag) != 0) {
      status = ${P}_ERR_STEP;
    } else {
      (void) memcpy(state, next, sizeof next);
    }
  }
  return status;
}

${name}_driver_status ${name}_step_batch(long long n, const ${real}* state,
    const ${real}* y, const ${real}* ybar, const ${real}* y_c, const ${real}* params,
    ${real}* state_next, ${real}* delta_c, ${real}* diag) {
  long long i;
  ${name}_driver_status status = ${P}_OK;
  if ((n < 0) || (state == NULL) || (y == NULL) || (y_c == NULL) || (params == NULL)
      || (state_next == NULL) || (delta_c == NULL) || (diag == NULL)${ybar_null}) {
    status = ${P}_ERR_ARGUMENT;
  }
  for (i = 0; (i < n) && (status == ${P}_OK); ++i) {
    if (${name}_controller_step(&state[i * ${P}_NX], y[i], ${ybar_row}, y_c[i],
        &params[i * ${P}_NP], &state_next[i * ${P}_NX], &delta_c[i],
        &diag[i * ${P}_NDIAG]) != 0) {
      status = ${P}_ERR_STEP;
    }
  }
  return status;
}
