${banner}
/* A self-contained closed-loop run of the ${name} controller.
 *
 * Runs ${n_steps} samples of ${P}_SAMPLE_TIME s (${duration} s) with a step command of
 * ${step} (model units of ${output}) from sample ${step_start}, with the design's initial
 * state and default runtime parameters, and prints the final ${output}, command and a
 * checksum of the histories. Used to run the generated C under valgrind and sanitizers
 * without Python.
 */
#include <math.h>
#include <stddef.h>
#include <stdio.h>

#include "${name}_defaults.h"
#include "${name}_sim.h"

#define N_STEPS ${n_steps}
#define STEP_START ${step_start}

int main(void) {
  const ${real} state0[${P}_NX] = {${state0}};
  const ${real} params[${P}_NP] = ${P}_DEFAULT_PARAMS;
  const ${real} plant_p[${P}_NP_PLANT + 1] = ${P}_DEFAULT_PLANT_PARAMS;
  ${real} plant_x0[${P}_NX_PLANT];
  ${real} y_c[N_STEPS];
  ${real} out_y[N_STEPS];
  ${real} out_delta_c[N_STEPS];
  ${real} out_applied[N_STEPS];
  ${real} out_diag[N_STEPS * ${P}_NDIAG];
  ${real} out_norms[N_STEPS * ${P}_NNORMS];
  ${real} out_state[${P}_NX];
  ${name}_run_settings settings;
  long long k;
  ${name}_driver_status status;
  int exit_code = 0;
${settings_init}
  for (k = 0; k < ${P}_NX_PLANT; ++k) {
    plant_x0[k] = 0.0${f};
  }
  for (k = 0; k < N_STEPS; ++k) {
    y_c[k] = (k >= STEP_START) ? ${step} : 0.0${f};
  }
  status = ${name}_sim(1, N_STEPS, plant_x0, plant_p, state0, params, y_c, NULL, &settings,
      out_y,
      out_delta_c, out_applied, out_diag, out_norms, out_state);
  if (status != ${P}_OK) {
    (void) printf("error %d\n", status);
    exit_code = 1;
  } else {
    ${real} checksum = 0.0${f};
    for (k = 0; k < N_STEPS; ++k) {
      checksum += fabs${f}(out_y[k]) + fabs${f}(out_delta_c[k]);
    }
    (void) printf("${output} %.17g delta_c %.17g checksum %.17g\n", ${to_double}out_y[N_STEPS - 1],
        ${to_double}out_delta_c[N_STEPS - 1], ${to_double}checksum);
    if (isfinite(checksum) == 0) {
      exit_code = 2;
    }
  }
  return exit_code;
}
