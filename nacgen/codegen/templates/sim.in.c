${banner}
/* Closed-loop drivers of the ${name} controller step: see ${name}_sim.h. */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "${name}_sim.h"

/* Compile-time checks: the norm columns in pairs, one ybar for controller and plant. */
typedef char ${name}_assert_norm_columns[((${P}_W_MAX_ABS == (${P}_W_NORM + 1)) && (${P}_V_MAX_ABS == (${P}_V_NORM + 1))) ? 1 : -1];
typedef char ${name}_assert_ybar[(${P}_NYBAR == ${P}_NYBAR_PLANT) ? 1 : -1];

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

static ${name}_driver_status one_run(long long n_steps, const ${real}* plant_x0,
    const ${real}* plant_p, const ${real}* state0, const ${real}* params, const ${real}* y_c,
    const ${real}* noise, const ${name}_run_settings* settings, ${real}* out_y,
    ${real}* out_delta_c, ${real}* out_delta_applied, ${real}* out_diag, ${real}* out_norms,
    ${real}* out_state) {
  ${name}_plant_loop plant;
  ${name}_driver_status status = ${name}_plant_loop_start(&plant, plant_x0, plant_p, settings);
  if (status == ${P}_OK) {
    ${real} state[${P}_NX];
    ${real} state_next[${P}_NX];
    ${real} ybar_meas[${P}_NYBAR + 1];
    ${real} delta_c = 0.0${f};
    long long k;
    long long j;
    (void) memcpy(state, state0, sizeof state);
    for (k = 0; (k < n_steps) && (status == ${P}_OK); ++k) {
      ${real}* diag = &out_diag[k * ${P}_NDIAG];
      const ${real}* nk = (noise != NULL) ? &noise[k * (${P}_NYBAR + 1)] : NULL;
      const ${real} y_meas = plant.y_measured + ((nk != NULL) ? nk[0] : 0.0${f});
      for (j = 0; j < ${P}_NYBAR; ++j) {
        ybar_meas[j] = plant.ybar[j] + ((nk != NULL) ? nk[1 + j] : 0.0${f});
      }
      if (${name}_controller_step(state, y_meas, ybar_meas, y_c[k], params, state_next, &delta_c,
          diag) != 0) {
        status = ${P}_ERR_STEP;
      } else {
        (void) memcpy(state, state_next, sizeof state);
        out_y[k] = plant.y;
        out_delta_c[k] = delta_c;
        norms_of(&state[${P}_STATE_W_OFFSET], ${P}_STATE_W_SIZE,
            &out_norms[(k * ${P}_NNORMS) + ${P}_W_NORM]);
        norms_of(&state[${P}_STATE_V_OFFSET], ${P}_STATE_V_SIZE,
            &out_norms[(k * ${P}_NNORMS) + ${P}_V_NORM]);
        status = ${name}_plant_loop_sample(&plant, delta_c, plant_p, settings,
            &out_delta_applied[k]);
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

${name}_driver_status ${name}_bound_step(${name}_binding* b) {
  ${name}_driver_status status = ${P}_OK;
  const ${real}* ybar = (b != NULL) ? b->ybar : NULL;
  if ((b == NULL) || (b->state == NULL) || (b->params == NULL) || (b->state_next == NULL)
      || (b->delta_c == NULL) || (b->diag == NULL)${ybar_null}) {
    status = ${P}_ERR_ARGUMENT;
  } else if (${name}_controller_step(b->state, b->y, ybar, b->y_c, b->params, b->state_next,
      b->delta_c, b->diag) != 0) {
    status = ${P}_ERR_STEP;
  } else {
    (void) memcpy(b->state, b->state_next, sizeof(${real}) * (size_t) ${P}_NX);
  }
  return status;
}
