${banner}
/* The plant FMU's model: the true ${name} plant one sample at a time (${name}_plant_loop.h:
 * the real actuator, the input delay, an unmodelled actuator, RK4), the command held over
 * the communication step; outputs the plant's outputs at its end. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmu_core.h"

/* Compile-time checks: the variable groups are the plant loop's vectors. */
typedef char fmu_assert_groups[((FMU_N_YBAR == ${P}_NYBAR_PLANT)
    && (FMU_N_PLANT_PARAMS == ${P}_NP_PLANT) && (FMU_N_X0 == ${P}_NX_PLANT)) ? 1 : -1];

const fmu_variable fmu_variables[FMU_N_VARIABLES] = {
${variable_table}
};

/* What each ${name}_driver_status means. */
static const char* const driver_errors[] = {
${driver_errors}
};

/* The input delay in whole RK4 substeps and a fraction of one, in [0, 1), as
 * nacgen.plant.discrete.split_delay computes it: 1 when it fits the delay line. */
static int split_delay(double delay, long long* whole, double* fraction) {
  const double ratio = delay / (FMU_SAMPLE_TIME / (double) ${P}_SUBSTEPS);
  int ok = 0;
  if ((isfinite(delay) != 0) && (delay >= 0.0) && (ratio <= ((double) ${P}_MAX_DELAY + 1.0))) {
    const double nearest = floor(ratio + 0.5);
    if (fabs(ratio - nearest) <= 1e-9) {
      *whole = (long long) nearest;
      *fraction = 0.0;
    } else {
      *whole = (long long) floor(ratio);
      *fraction = ratio - floor(ratio);
    }
    ok = ((*whole + ((*fraction > 0.0) ? 1 : 0)) <= ${P}_MAX_DELAY) ? 1 : 0;
  }
  return ok;
}

static void settings_of(const fmu_state* s, ${name}_run_settings* out) {
  (void) memset(out, 0, sizeof *out);
${settings}
}

static void parameters_of(const fmu_state* s, ${real}* p) {
  long long i;
  for (i = 0; i < ${P}_NP_PLANT; ++i) {
    p[i] = (${real}) s->value[FMU_VR_PLANT_PARAMS + i];
  }
  p[${P}_NP_PLANT] = 0.0${f};
}

static void write_outputs(fmu_state* s) {
  long long i;
  s->value[FMU_VR_Y] = (double) s->data.loop.y_measured;
  for (i = 0; i < ${P}_NYBAR_PLANT; ++i) {
    s->value[FMU_VR_YBAR + i] = (double) s->data.loop.ybar[i];
  }
  s->value[FMU_VR_DELTA_APPLIED] = (double) s->data.loop.position;
}

static fmu_status failed(${name}_driver_status code, char* message, size_t size) {
  const size_t n = sizeof driver_errors / sizeof driver_errors[0];
  (void) snprintf(message, size, "the plant loop returned %s",
      (((int) code >= 0) && ((size_t) code < n)) ? driver_errors[code] : "an unknown error");
  return FMU_ERROR;
}

fmu_status fmu_model_initialise(fmu_state* s, char* message, size_t size) {
  fmu_status status = FMU_OK;
  ${real} x0[${P}_NX_PLANT];
  ${real} p[${P}_NP_PLANT + 1];
  ${name}_run_settings settings;
  long long i;
  if (split_delay(s->value[FMU_VR_INPUT_DELAY], &s->data.delay_substeps,
      &s->data.delay_fraction) == 0) {
    (void) snprintf(message, size, "input_delay %.17g s is not finite and >= 0, or longer than "
        "the plant's delay line (%d RK4 substeps of %.17g s)", s->value[FMU_VR_INPUT_DELAY],
        ${P}_MAX_DELAY, FMU_SAMPLE_TIME / (double) ${P}_SUBSTEPS);
    status = FMU_ERROR;
  } else {
    ${name}_driver_status code;
    for (i = 0; i < ${P}_NX_PLANT; ++i) {
      x0[i] = (${real}) s->value[FMU_VR_X0 + i];
    }
    parameters_of(s, p);
    settings_of(s, &settings);
    code = ${name}_plant_loop_start(&s->data.loop, x0, p, &settings);
    if (code != ${P}_OK) {
      status = failed(code, message, size);
    } else {
      write_outputs(s);
    }
  }
  return status;
}

fmu_status fmu_model_sample(fmu_state* s, char* message, size_t size) {
  fmu_status status = FMU_OK;
  ${real} p[${P}_NP_PLANT + 1];
  ${name}_run_settings settings;
  ${name}_driver_status code;
  parameters_of(s, p);
  settings_of(s, &settings);
  code = ${name}_plant_loop_sample(&s->data.loop, (${real}) s->value[FMU_VR_DELTA_C], p,
      &settings, NULL);
  if (code != ${P}_OK) {
    status = failed(code, message, size);
  } else {
    write_outputs(s);
  }
  return status;
}
