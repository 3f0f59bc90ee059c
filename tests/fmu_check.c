/* A small FMI master for tests/test_fmu.py: compiled with the sources/ of a nacgen FMU
 * (controller or plant, FMI_VERSION 2 or 3) under AddressSanitizer/UndefinedBehaviorSanitizer
 * or valgrind, it calls every FMI function the FMU supports, in right and wrong ways, and
 * checks the results. One line per check ("ok ..." or "FAIL ..."), then a summary line;
 * exit code 0 when every check passed. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if FMI_VERSION == 2
#include "fmi2Functions.h"
#else
#include "fmi3Functions.h"
#endif
#include "fmu_model.h"

#ifdef FMU_VR_Y_C
#define IN FMU_VR_Y  /* the controller: its measurement in, its command out */
#define OUT FMU_VR_DELTA_C
#define CONTROLLER 1
#else
#define IN FMU_VR_DELTA_C  /* the plant: the command in, its output out */
#define OUT FMU_VR_Y
#define CONTROLLER 0
#endif

#define SAMPLES 60
#define OK_STATUS 0
#define WARNING_STATUS 1
#define ERROR_STATUS 3

static int failures = 0;
static int errors_logged = 0;
static int warnings_logged = 0;

static void check(int ok, const char* what) {
  (void) printf("%s %s\n", (ok != 0) ? "ok" : "FAIL", what);
  if (ok == 0) {
    failures += 1;
  }
}

static void count(int status) {
  if (status >= ERROR_STATUS) {
    errors_logged += 1;
  } else if (status == WARNING_STATUS) {
    warnings_logged += 1;
  } else {
    /* information */
  }
}

#if FMI_VERSION == 2
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
    fmi2String category, fmi2String message, ...) {
  (void) env;
  (void) name;
  (void) category;
  (void) message;
  count((int) status);
}
static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
typedef fmi2Component instance;
typedef fmi2FMUstate saved;

static instance make(const char* name, const char* token) {
  return fmi2Instantiate(name, fmi2CoSimulation, token, "", &callbacks, fmi2False, fmi2True);
}
static int start(instance c) {
  int s = (int) fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
  if (s == OK_STATUS) {
    s = (int) fmi2EnterInitializationMode(c);
  }
  return (s == OK_STATUS) ? (int) fmi2ExitInitializationMode(c) : s;
}
static int set_real(instance c, unsigned int vr, double v) {
  return (int) fmi2SetReal(c, &vr, 1u, &v);
}
static int get_real(instance c, unsigned int vr, double* v) {
  return (int) fmi2GetReal(c, &vr, 1u, v);
}
#if CONTROLLER
static int get_int(instance c, unsigned int vr, int* v) {
  return (int) fmi2GetInteger(c, &vr, 1u, v);
}
#endif
static int do_step(instance c, double t, double h) {
  return (int) fmi2DoStep(c, t, h, fmi2False);
}
static int get_state(instance c, saved* s) {
  return (int) fmi2GetFMUstate(c, s);
}
static int set_state(instance c, saved s) {
  return (int) fmi2SetFMUstate(c, s);
}
static int free_state(instance c, saved* s) {
  return (int) fmi2FreeFMUstate(c, s);
}
static int state_size(instance c, saved s, size_t* n) {
  return (int) fmi2SerializedFMUstateSize(c, s, n);
}
static int serialize(instance c, saved s, unsigned char* bytes, size_t n) {
  return (int) fmi2SerializeFMUstate(c, s, (fmi2Byte*) bytes, n);
}
static int deserialize(instance c, const unsigned char* bytes, size_t n, saved* s) {
  return (int) fmi2DeSerializeFMUstate(c, (const fmi2Byte*) bytes, n, s);
}
static int reset(instance c) {
  return (int) fmi2Reset(c);
}
static int terminate(instance c) {
  return (int) fmi2Terminate(c);
}
static void release(instance c) {
  fmi2FreeInstance(c);
}
#else
static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
    fmi3String message) {
  (void) env;
  (void) category;
  (void) message;
  count((int) status);
}
typedef fmi3Instance instance;
typedef fmi3FMUState saved;

static instance make(const char* name, const char* token) {
  return fmi3InstantiateCoSimulation(name, token, "", fmi3False, fmi3True, fmi3False,
      fmi3False, NULL, 0u, NULL, logger, NULL);
}
static int start(instance c) {
  int s = (int) fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0);
  return (s == OK_STATUS) ? (int) fmi3ExitInitializationMode(c) : s;
}
static int set_real(instance c, unsigned int vr, double v) {
  return (int) fmi3SetFloat64(c, &vr, 1u, &v, 1u);
}
static int get_real(instance c, unsigned int vr, double* v) {
  return (int) fmi3GetFloat64(c, &vr, 1u, v, 1u);
}
#if CONTROLLER
static int get_int(instance c, unsigned int vr, int* v) {
  fmi3Int32 value = 0;
  const int s = (int) fmi3GetInt32(c, &vr, 1u, &value, 1u);
  *v = (int) value;
  return s;
}
#endif
static int do_step(instance c, double t, double h) {
  fmi3Boolean event = fmi3False;
  fmi3Boolean stop = fmi3False;
  fmi3Boolean early = fmi3False;
  fmi3Float64 last = 0.0;
  return (int) fmi3DoStep(c, t, h, fmi3False, &event, &stop, &early, &last);
}
static int get_state(instance c, saved* s) {
  return (int) fmi3GetFMUState(c, s);
}
static int set_state(instance c, saved s) {
  return (int) fmi3SetFMUState(c, s);
}
static int free_state(instance c, saved* s) {
  return (int) fmi3FreeFMUState(c, s);
}
static int state_size(instance c, saved s, size_t* n) {
  return (int) fmi3SerializedFMUStateSize(c, s, n);
}
static int serialize(instance c, saved s, unsigned char* bytes, size_t n) {
  return (int) fmi3SerializeFMUState(c, s, bytes, n);
}
static int deserialize(instance c, const unsigned char* bytes, size_t n, saved* s) {
  return (int) fmi3DeserializeFMUState(c, bytes, n, s);
}
static int reset(instance c) {
  return (int) fmi3Reset(c);
}
static int terminate(instance c) {
  return (int) fmi3Terminate(c);
}
static void release(instance c) {
  fmi3FreeInstance(c);
}
#endif

/* The input of sample k: a command ramp (controller: y_c stays 0, y moves). */
static double input_of(int k, double scale) {
  return scale * sin(0.1 * (double) k);
}

/* Steps from sample `from` to `to` with the inputs input_of(k, scale); the outputs. */
static int run(instance c, int from, int to, double scale, double* out) {
  int k;
  int worst = OK_STATUS;
  for (k = from; k < to; ++k) {
    int s = set_real(c, IN, input_of(k, scale));
    if (s == OK_STATUS) {
      s = do_step(c, (double) k * FMU_SAMPLE_TIME, FMU_SAMPLE_TIME);
    }
    if (s == OK_STATUS) {
      s = get_real(c, OUT, &out[k]);
    }
    worst = (s > worst) ? s : worst;
  }
  return worst;
}

static int same(const double* a, const double* b, int from, int to) {
  return (memcmp(&a[from], &b[from], sizeof(double) * (size_t) (to - from)) == 0) ? 1 : 0;
}

int main(void) {
  double first[SAMPLES];
  double second[SAMPLES];
  double other[SAMPLES];
  double value = 0.0;
  int errors_before;
  saved state = NULL;
  saved restored = NULL;
  size_t size = 0u;
  unsigned char* bytes = NULL;
  instance a;
  instance b;
  const double scale = (CONTROLLER != 0) ? 0.01 : 0.02;

  errors_before = errors_logged;
  check(make("wrong", "{00000000-0000-0000-0000-000000000000}") == NULL,
      "a wrong token instantiates nothing");
  check(errors_logged == errors_before + 1, "and logs an error");

  a = make("a", FMU_TOKEN);
  b = make("b", FMU_TOKEN);
  check((a != NULL) && (b != NULL), "two instances");

  errors_before = errors_logged;
  check(do_step(a, 0.0, FMU_SAMPLE_TIME) == ERROR_STATUS, "doStep before initialisation fails");
  check(errors_logged == errors_before + 1, "and logs an error");
  check(do_step(a, 0.0, FMU_SAMPLE_TIME) == ERROR_STATUS, "the error state holds");
  check(reset(a) == OK_STATUS, "reset leaves the error state");
  check(start(a) == OK_STATUS && start(b) == OK_STATUS, "both initialise");
  check(set_real(a, FMU_VR_SAMPLE_TIME, 2.0 * FMU_SAMPLE_TIME) == ERROR_STATUS,
      "the sample time cannot be changed");
  check(reset(a) == OK_STATUS && start(a) == OK_STATUS, "reset and initialise again");

  /* two instances, different inputs: each as alone */
  check(run(a, 0, SAMPLES, scale, first) == OK_STATUS, "instance a runs");
  check(reset(a) == OK_STATUS && start(a) == OK_STATUS, "reset a");
  check(run(b, 0, SAMPLES / 2, -2.0 * scale, other) == OK_STATUS, "instance b runs, other inputs");
  check(run(a, 0, SAMPLES / 2, scale, second) == OK_STATUS, "a runs again, interleaved with b");
  check(same(first, second, 0, SAMPLES / 2), "a's outputs do not depend on b's run");
  check(get_state(a, &state) == OK_STATUS, "get the FMU state");
  check(state_size(a, state, &size) == OK_STATUS && size > 0u, "its serialized size");
  bytes = (unsigned char*) malloc(size);
  check((bytes != NULL) && (serialize(a, state, bytes, size) == OK_STATUS), "serialize it");
  check(run(a, SAMPLES / 2, SAMPLES, scale, second) == OK_STATUS, "a runs to the end");
  check(same(first, second, SAMPLES / 2, SAMPLES), "and equals its first run");
  check(set_state(a, state) == OK_STATUS, "restore the state");
  check(run(a, SAMPLES / 2, SAMPLES, scale, second) == OK_STATUS
      && same(first, second, SAMPLES / 2, SAMPLES), "the restored run is the same");
  check(deserialize(a, bytes, size, &restored) == OK_STATUS
      && set_state(a, restored) == OK_STATUS, "deserialize and restore");
  check(run(a, SAMPLES / 2, SAMPLES, scale, second) == OK_STATUS
      && same(first, second, SAMPLES / 2, SAMPLES), "the deserialized run is the same");
  bytes[0] ^= 0xFF;
  errors_before = errors_logged;
  check(deserialize(a, bytes, size, &restored) == ERROR_STATUS, "corrupt bytes are refused");
  check(errors_logged == errors_before + 1, "and logged");
  check(set_state(a, state) == OK_STATUS, "a saved state leaves the error state");
  check(free_state(a, &state) == OK_STATUS && free_state(a, &restored) == OK_STATUS
      && (state == NULL) && (restored == NULL), "free the states");
  free(bytes);

  /* a doStep of three samples is three steps */
  check(reset(a) == OK_STATUS && start(a) == OK_STATUS && reset(b) == OK_STATUS
      && start(b) == OK_STATUS, "reset both");
  check(set_real(a, IN, 0.05) == OK_STATUS && set_real(b, IN, 0.05) == OK_STATUS, "inputs");
  check(do_step(a, 0.0, 3.0 * FMU_SAMPLE_TIME) == OK_STATUS, "a doStep of 3 samples");
  check(do_step(b, 0.0, FMU_SAMPLE_TIME) == OK_STATUS
      && do_step(b, FMU_SAMPLE_TIME, FMU_SAMPLE_TIME) == OK_STATUS
      && do_step(b, 2.0 * FMU_SAMPLE_TIME, FMU_SAMPLE_TIME) == OK_STATUS, "3 doSteps of one");
  check(get_real(a, OUT, &first[0]) == OK_STATUS && get_real(b, OUT, &second[0]) == OK_STATUS
      && same(first, second, 0, 1), "the same output");

  /* NaN and infinite inputs: through the step's guard, never a crash */
  check(set_real(a, IN, (double) NAN) == OK_STATUS, "a NaN input is accepted");
  value = 0.0;
#if CONTROLLER
  {
    int status_word = 0;
    errors_before = warnings_logged;
    check(do_step(a, 3.0 * FMU_SAMPLE_TIME, FMU_SAMPLE_TIME) == WARNING_STATUS,
        "the sample warns");
    check(warnings_logged == errors_before + 1, "and logs why");
    check(get_int(a, FMU_VR_STATUS, &status_word) == OK_STATUS
        && (status_word & 1) != 0, "the status word says: input rejected");
    check(get_real(a, OUT, &value) == OK_STATUS && isfinite(value), "the command is finite");
    check(set_real(a, IN, (double) INFINITY) == OK_STATUS
        && do_step(a, 4.0 * FMU_SAMPLE_TIME, FMU_SAMPLE_TIME) == WARNING_STATUS,
        "an infinite input warns");
  }
#else
  {
    check(do_step(a, 3.0 * FMU_SAMPLE_TIME, FMU_SAMPLE_TIME) == OK_STATUS
        && get_real(a, FMU_VR_DELTA_APPLIED, &value) == OK_STATUS && isfinite(value),
        "the actuator holds a NaN command");
    check(set_real(a, IN, (double) INFINITY) == OK_STATUS
        && do_step(a, 4.0 * FMU_SAMPLE_TIME, FMU_SAMPLE_TIME) == OK_STATUS
        && get_real(a, OUT, &value) == OK_STATUS && isfinite(value),
        "and an infinite one");
  }
#endif

  /* wrong step size, wrong time, wrong state */
  errors_before = errors_logged;
  check(do_step(b, 3.0 * FMU_SAMPLE_TIME, 1.5 * FMU_SAMPLE_TIME) == ERROR_STATUS,
      "a step of 1.5 samples fails");
  check(errors_logged == errors_before + 1, "and logs an error");
  check(reset(b) == OK_STATUS && start(b) == OK_STATUS, "reset b");
  check(do_step(b, FMU_SAMPLE_TIME, FMU_SAMPLE_TIME) == ERROR_STATUS,
      "a communication point that is not the FMU's time fails");
  check(reset(b) == OK_STATUS && start(b) == OK_STATUS, "reset b");
  check(set_real(b, OUT, 1.0) == ERROR_STATUS, "an output cannot be set");
  check(reset(b) == OK_STATUS && start(b) == OK_STATUS, "reset b");
  check(terminate(b) == OK_STATUS && do_step(b, 0.0, FMU_SAMPLE_TIME) == ERROR_STATUS,
      "no doStep after terminate");
  check(get_real(b, OUT, &value) == OK_STATUS, "outputs are read after terminate");
  check(terminate(a) == OK_STATUS, "terminate a");
  release(a);
  release(b);
  (void) printf("failures %d errors_logged %d warnings_logged %d\n", failures, errors_logged,
      warnings_logged);
  return (failures == 0) ? 0 : 1;
}
