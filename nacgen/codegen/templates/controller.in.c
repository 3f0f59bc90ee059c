${banner}
/* The ${name} controller for an embedded caller: see ${name}_controller.h. */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "${name}_controller.h"

/* The step runs split in two CasADi functions, ${name}_step_update (the update of the
 * state before the guard's selection) and ${name}_step_finish (the command and the
 * diagnostics); between them, this file checks the state and selects the one returned:
 * one pass of comparisons and a branch, where ${name}_step (the whole step, which computes
 * the same thing) selects each entry by arithmetic. */
${guard_macros}

#define ${P}_MAX2(a, b) (((a) > (b)) ? (a) : (b))
#define ${P}_MAX3(a, b, c) ${P}_MAX2(${P}_MAX2((a), (b)), (c))
/* Work arrays of the CasADi functions, sized from their generated *_SZ_* numbers
 * (C99 has no zero-length arrays: at least one entry). */
#define ${P}_STEP_IW ${P}_MAX3(1, ${name}_step_update_SZ_IW, ${P}_MAX2(${name}_step_finish_SZ_IW, ${name}_initial_state_SZ_IW))
#define ${P}_STEP_W ${P}_MAX3(1, ${name}_step_update_SZ_W, ${P}_MAX2(${name}_step_finish_SZ_W, ${name}_initial_state_SZ_W))
#define ${P}_STEP_ARG ${P}_MAX3(${name}_step_update_SZ_ARG, ${name}_step_finish_SZ_ARG, ${name}_initial_state_SZ_ARG)
#define ${P}_STEP_RES ${P}_MAX3(${name}_step_update_SZ_RES, ${name}_step_finish_SZ_RES, ${name}_initial_state_SZ_RES)
#define ${P}_INIT_IW ((${name}_initial_state_SZ_IW > 0) ? ${name}_initial_state_SZ_IW : 1)
#define ${P}_INIT_W ((${name}_initial_state_SZ_W > 0) ? ${name}_initial_state_SZ_W : 1)

/* Compile-time checks of what the calls below assume about the argument tables. */
typedef char ${name}_assert_step_tables[((${P}_STEP_ARG >= 5) && (${P}_STEP_RES >= 2)) ? 1 : -1];
typedef char ${name}_assert_init_tables[((${name}_initial_state_SZ_ARG >= 1) && (${name}_initial_state_SZ_RES >= 1)) ? 1 : -1];

/* 1 when the incoming state may be used (finite, every entry within its range): the checks
 * of the symbolic guard, its sums in the same order. */
static int state_intact(const ${real}* x, const ${real}* params, ${real} params_ok) {
${state_intact_body}
}

/* 1 when the updated state is finite, its 1-norm within the state bound (the symbolic sum's
 * order). */
static int norm_ok(const ${real}* x) {
  int within = 0;
${norm_body}
  if (norm <= ${state_bound}) {
    within = 1;
  }
  return within;
}

/* The entries plus 0.0, as the symbolic selection returns them (-0.0 -> +0.0). */
static void as_selected(${real}* x) {
  int i;
  for (i = 0; i < ${P}_NX; ++i) {
    x[i] = x[i] + 0.0${f};
  }
}

/* The state at rest at y (at 0 for y non-finite or beyond the input bound), as the
 * symbolic reset returns it (each entry plus 0.0). */
static int reset_state(${real} y, ${real}* state_next, casadi_int* iw, ${real}* w) {
  const casadi_real* arg[${P}_STEP_ARG];
  casadi_real* res[${P}_STEP_RES];
  const ${real} y_rest = (fabs${f}(y) <= ${input_bound}) ? y : 0.0${f};
  int flag;
  arg[0] = &y_rest;
  res[0] = state_next;
  flag = ${name}_initial_state(arg, res, iw, w, 0);
  as_selected(state_next);
  return flag;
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
    const casadi_real* arg[${P}_STEP_ARG];
    casadi_real* res[${P}_STEP_RES];
    casadi_int iw[${P}_STEP_IW];
    casadi_real w[${P}_STEP_W];
    ${real} aux[${P}_NAUX];
    ${real} checks[${P}_NCHECKS];
    ${real} returned[${P}_NRETURNED];
    arg[0] = state;
    arg[1] = &y;
    arg[2] = ybar;
    arg[3] = &y_c;
    arg[4] = params;
    res[0] = state_next;
    res[1] = aux;
    flag = ${name}_step_update(arg, res, iw, w, 0);
    if (flag == 0) {
      const int intact = state_intact(state, params, aux[${P}_AUX_PARAMS_OK]);
      const int norm_within = norm_ok(state_next);
      if (intact == 0) {
        flag = reset_state(y, state_next, iw, w);
      } else if ((norm_within != 0) && (aux[${P}_AUX_INPUTS_OK] != 0.0${f})
          && (fabs${f}(aux[${P}_AUX_DELTA_C_UNCLIPPED]) <= ${command_bound})) {
        as_selected(state_next);  /* accepted: the updated state */
      } else {
        /* held: the incoming state bit for bit */
        (void) memcpy(state_next, state, sizeof(${real}) * (size_t) ${P}_NX);
      }
${returned_entries}
      checks[0] = (${real}) intact;
      checks[1] = (${real}) norm_within;
      arg[0] = aux;
      arg[1] = checks;
      arg[2] = returned;
      res[0] = delta_c;
      res[1] = diag;
      if (flag == 0) {
        flag = ${name}_step_finish(arg, res, iw, w, 0);
      }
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
