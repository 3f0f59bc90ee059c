${banner}
/* The ${name} controller for an embedded caller: see ${name}_controller.h. */
#include <stddef.h>
#include <string.h>

#include "${name}_controller.h"

/* Work arrays of the CasADi functions, sized from their generated *_SZ_* numbers
 * (C99 has no zero-length arrays: at least one entry). */
#define ${P}_STEP_IW ((${name}_step_SZ_IW > 0) ? ${name}_step_SZ_IW : 1)
#define ${P}_STEP_W ((${name}_step_SZ_W > 0) ? ${name}_step_SZ_W : 1)
#define ${P}_INIT_IW ((${name}_initial_state_SZ_IW > 0) ? ${name}_initial_state_SZ_IW : 1)
#define ${P}_INIT_W ((${name}_initial_state_SZ_W > 0) ? ${name}_initial_state_SZ_W : 1)

/* Compile-time checks of what the calls below assume about the argument tables. */
typedef char ${name}_assert_step_tables[((${name}_step_SZ_ARG >= 5) && (${name}_step_SZ_RES >= 3)) ? 1 : -1];
typedef char ${name}_assert_init_tables[((${name}_initial_state_SZ_ARG >= 1) && (${name}_initial_state_SZ_RES >= 1)) ? 1 : -1];

/* Whether a status value means the step held its input state (rejected, not reset). */
static int held(${real} status) {
  int result = 0;
  if ((status >= 0.0${f}) && (status < 65536.0${f})) {
    const long bits = (long) status;
    if (((bits & ${P}_STATUS_HELD) != 0L) && ((bits & ${P}_STATUS_STATE_RESET) == 0L)) {
      result = 1;
    }
  }
  return result;
}

int ${name}_controller_step(const ${real}* state, ${real} y, const ${real}* ybar, ${real} y_c,
    const ${real}* params, ${real}* state_next, ${real}* delta_c, ${real}* diag) {
  int flag = ${P}_CONTROLLER_NULL_ARGUMENT;
  if ((state == NULL) || (params == NULL) || (state_next == NULL) || (delta_c == NULL)
      || (diag == NULL)${ybar_null}) {
    if (delta_c != NULL) {
      *delta_c = ${P}_SAFE_COMMAND;
    }
  } else {
    const casadi_real* arg[${name}_step_SZ_ARG];
    casadi_real* res[${name}_step_SZ_RES];
    casadi_int iw[${P}_STEP_IW];
    casadi_real w[${P}_STEP_W];
    arg[0] = state;
    arg[1] = &y;
    arg[2] = ybar;
    arg[3] = &y_c;
    arg[4] = params;
    res[0] = state_next;
    res[1] = delta_c;
    res[2] = diag;
    flag = ${name}_step(arg, res, iw, w, 0);
    if ((flag == 0) && (held(diag[${P}_DIAG_STATUS]) != 0)) {
      /* the held state bit for bit: CasADi selects by arithmetic (-0.0 -> +0.0) */
      (void) memcpy(state_next, state, sizeof(${real}) * (size_t) ${P}_NX);
    }
  }
  return flag;
}

const char* ${name}_nacgen_identity(void) {
  return "design=${name};record=${record_digest}";
}

int ${name}_controller_init(${real} y, ${real}* state) {
  int flag = ${P}_CONTROLLER_NULL_ARGUMENT;
  if (state != NULL) {
    const casadi_real* arg[${name}_initial_state_SZ_ARG];
    casadi_real* res[${name}_initial_state_SZ_RES];
    casadi_int iw[${P}_INIT_IW];
    casadi_real w[${P}_INIT_W];
    arg[0] = &y;
    res[0] = state;
    flag = ${name}_initial_state(arg, res, iw, w, 0);
  }
  return flag;
}
