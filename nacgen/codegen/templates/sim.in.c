${banner}
/* Closed-loop drivers of the ${name} controller step: see ${name}_sim.h. */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "${name}_sim.h"

/* Work arrays of the CasADi functions, sized from their generated *_SZ_* numbers
 * (C99 has no zero-length arrays: at least one entry). */
#define ${P}_PLANT_IW ((${name}_plant_SZ_IW > 0) ? ${name}_plant_SZ_IW : 1)
#define ${P}_PLANT_W ((${name}_plant_SZ_W > 0) ? ${name}_plant_SZ_W : 1)
#define ${P}_OUTPUT_IW ((${name}_plant_output_SZ_IW > 0) ? ${name}_plant_output_SZ_IW : 1)
#define ${P}_OUTPUT_W ((${name}_plant_output_SZ_W > 0) ? ${name}_plant_output_SZ_W : 1)

/* Compile-time checks of what the calls below assume about the argument tables. */
typedef char ${name}_assert_plant_tables[((${name}_plant_SZ_ARG >= 2) && (${name}_plant_SZ_RES >= 3)) ? 1 : -1];
typedef char ${name}_assert_output_tables[((${name}_plant_output_SZ_ARG >= 1) && (${name}_plant_output_SZ_RES >= 2)) ? 1 : -1];
typedef char ${name}_assert_norm_columns[((${P}_W_MAX_ABS == (${P}_W_NORM + 1)) && (${P}_V_MAX_ABS == (${P}_V_NORM + 1))) ? 1 : -1];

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

static int call_output(const ${real}* x, ${real}* y, ${real}* ybar) {
  const casadi_real* arg[${name}_plant_output_SZ_ARG];
  casadi_real* res[${name}_plant_output_SZ_RES];
  casadi_int iw[${P}_OUTPUT_IW];
  casadi_real w[${P}_OUTPUT_W];
  arg[0] = x;
  res[0] = y;
  res[1] = ybar;
  return ${name}_plant_output(arg, res, iw, w, 0);
}

static int call_plant(const ${real}* x, const ${real}* inputs, ${real}* x_next, ${real}* y,
    ${real}* ybar) {
  const casadi_real* arg[${name}_plant_SZ_ARG];
  casadi_real* res[${name}_plant_SZ_RES];
  casadi_int iw[${P}_PLANT_IW];
  casadi_real w[${P}_PLANT_W];
  arg[0] = x;
  arg[1] = inputs;
  res[0] = x_next;
  res[1] = y;
  res[2] = ybar;
  return ${name}_plant(arg, res, iw, w, 0);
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
  if ((s->delay_substeps < 0) || (s->delay_substeps > ${P}_MAX_DELAY)) {
    ok = 0;
  }
  return ok;
}

static ${name}_driver_status one_run(long long n_steps, const ${real}* plant_x0,
    const ${real}* state0, const ${real}* params, const ${real}* y_c, const ${real}* noise,
    const ${name}_run_settings* settings, ${real}* out_y, ${real}* out_delta_c,
    ${real}* out_delta_applied, ${real}* out_diag, ${real}* out_norms, ${real}* out_state) {
  ${name}_driver_status status = ${P}_OK;
  if (settings_ok(settings) == 0) {
    status = ${P}_ERR_SETTINGS;
  } else {
    ${real} x[${P}_NX_PLANT];
    ${real} x_next[${P}_NX_PLANT];
    ${real} state[${P}_NX];
    ${real} state_next[${P}_NX];
    ${real} ybar[${P}_NYBAR + 1];
    ${real} ybar_meas[${P}_NYBAR + 1];
    ${real} line[${P}_MAX_DELAY + ${P}_SUBSTEPS];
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
    if (call_output(x, &y, ybar) != 0) {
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
          line[j] = applied + settings->input_disturbance;
        }
        if (call_plant(x, line, x_next, &y, ybar) != 0) {
          status = ${P}_ERR_PLANT;
        } else {
          (void) memcpy(x, x_next, sizeof x);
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
    const ${real}* plant_x0, const ${real}* state0, const ${real}* params, const ${real}* y_c,
    const ${real}* noise, const ${name}_run_settings* settings, ${real}* out_y,
    ${real}* out_delta_c, ${real}* out_delta_applied, ${real}* out_diag, ${real}* out_norms,
    ${real}* out_state) {
  long long r;
  ${name}_driver_status status = ${P}_OK;
  for (r = 0; (r < n_runs) && (status == ${P}_OK); ++r) {
    const long long rows = r * n_steps;
    const ${real}* run_noise = (noise != NULL) ? &noise[rows * (${P}_NYBAR + 1)] : NULL;
    status = one_run(n_steps, &plant_x0[r * ${P}_NX_PLANT], &state0[r * ${P}_NX],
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
  for (i = 0; (i < n) && (status == ${P}_OK); ++i) {
    if (${name}_controller_step(&state[i * ${P}_NX], y[i], &ybar[i * ${P}_NYBAR], y_c[i],
        &params[i * ${P}_NP], &state_next[i * ${P}_NX], &delta_c[i],
        &diag[i * ${P}_NDIAG]) != 0) {
      status = ${P}_ERR_STEP;
    }
  }
  return status;
}
