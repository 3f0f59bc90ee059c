${banner}
/* The controller FMU's model: one guarded ${name}_controller_step per sample, the inputs
 * held over the communication step; outputs the command, the diagnostics and the weights'
 * norms of the last sample. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmu_core.h"

/* Compile-time checks: the variable groups are the step's vectors. */
typedef char fmu_assert_groups[((FMU_N_YBAR == ${P}_NYBAR) && (FMU_N_PARAMS == ${P}_NP)
    && (FMU_N_DIAG == ${P}_NDIAG)) ? 1 : -1];

const fmu_variable fmu_variables[FMU_N_VARIABLES] = {
${variable_table}
};

/* The status bits after which a sample is logged, and what each means. */
typedef struct {
  long bit;
  const char* meaning;
} fmu_status_bit;
static const fmu_status_bit logged_bits[] = {
${status_bits}
};

/* ||x||_F: the square root of the sum of squares in index order, as ${name}_sim's norms. */
static double frobenius(const ${real}* x, long long n) {
  ${real} sum = 0.0${f};
  long long i;
  for (i = 0; i < n; ++i) {
    sum += x[i] * x[i];
  }
  return (double) sqrt${f}(sum);
}

static void write_norms(fmu_state* s) {
${norms}
}

/* FMU_WARNING, and what happened in message, when the status word has a logged bit. */
static fmu_status explain(${real} word, char* message, size_t size) {
  fmu_status status = FMU_OK;
  const long bits = ((word >= 0.0${f}) && (word < 65536.0${f})) ? (long) word : 0L;
  size_t i;
  size_t used = 0u;
  for (i = 0; i < (sizeof logged_bits / sizeof logged_bits[0]); ++i) {
    if (((bits & logged_bits[i].bit) != 0L) && (used < size)) {
      const int n = snprintf(&message[used], size - used, "%s%s", (used == 0u)
          ? "the step's guard: " : "; ", logged_bits[i].meaning);
      used += (n > 0) ? (size_t) n : 0u;
      status = FMU_WARNING;
    }
  }
  if ((status == FMU_WARNING) && (used < size)) {
    (void) snprintf(&message[used], size - used, " (status %ld)", bits);
  }
  return status;
}

fmu_status fmu_model_initialise(fmu_state* s, char* message, size_t size) {
  fmu_status status = FMU_OK;
  long long i;
  if (${name}_controller_init((${real}) s->value[FMU_VR_Y], s->data.state) != 0) {
    (void) snprintf(message, size, "the controller's initialisation returned an error code");
    status = FMU_ERROR;
  } else {
    s->value[FMU_VR_DELTA_C] = (double) s->data.state[${P}_STATE_DELTA_C_HAT_OFFSET];
    for (i = 0; i < FMU_N_DIAG; ++i) {
      s->value[FMU_VR_DIAG + i] = 0.0;
    }
    write_norms(s);
  }
  return status;
}

fmu_status fmu_model_sample(fmu_state* s, char* message, size_t size) {
  ${real} ybar[${P}_NYBAR + 1];
  ${real} params[${P}_NP];
  ${real} next[${P}_NX];
  ${real} diag[${P}_NDIAG];
  ${real} delta_c = 0.0${f};
  fmu_status status = FMU_OK;
  long long i;
  for (i = 0; i < ${P}_NYBAR; ++i) {
    ybar[i] = (${real}) s->value[FMU_VR_YBAR + i];
  }
  ybar[${P}_NYBAR] = 0.0${f};
  for (i = 0; i < ${P}_NP; ++i) {
    params[i] = (${real}) s->value[FMU_VR_PARAMS + i];
  }
  if (${name}_controller_step(s->data.state, (${real}) s->value[FMU_VR_Y], ybar,
      (${real}) s->value[FMU_VR_Y_C], params, next, &delta_c, diag) != 0) {
    (void) snprintf(message, size, "the controller step returned an error code");
    status = FMU_ERROR;
  } else {
    (void) memcpy(s->data.state, next, sizeof next);
    s->value[FMU_VR_DELTA_C] = (double) delta_c;
    for (i = 0; i < ${P}_NDIAG; ++i) {
      s->value[FMU_VR_DIAG + i] = (double) diag[i];
    }
    write_norms(s);
    status = explain(diag[${P}_DIAG_STATUS], message, size);
  }
  return status;
}
