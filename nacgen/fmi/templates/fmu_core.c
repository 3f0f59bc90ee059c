/* nacgen's FMU core: see fmu_core.h. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmu_core.h"

#define FMU_MESSAGE_BYTES 512

/* A communication step is a whole number of samples within this share of one sample; the
 * communication point the FMU's time within this share (a master's accumulated t += h). */
#define FMU_STEP_TOLERANCE 1e-6
#define FMU_TIME_TOLERANCE 1e-3
/* The most samples one doStep may ask for (beyond it the count would not be exact). */
#define FMU_MAX_SAMPLES 1e15

static const char* const phase_names[] = {
  "Instantiated", "Initialization Mode", "Step Mode", "Terminated",
  "the error state (only reset, free, or set a saved FMU state)"
};
static const char* const type_names[] = {"Float64", "Int32"};

static void log_list(const fmu_instance* inst, fmu_status status, const char* format,
    va_list args) {
  char message[FMU_MESSAGE_BYTES];
  size_t i;
  const int on = (status >= FMU_ERROR) ? inst->log_errors
      : ((status == FMU_WARNING) ? inst->log_warnings : 0);
  if ((on != 0) && (inst->log != NULL)) {
    (void) vsnprintf(message, sizeof message, format, args);
    /* the message may reach a printf-style logger as its format */
    for (i = 0; message[i] != '\0'; ++i) {
      if (message[i] == '%') {
        message[i] = ' ';
      }
    }
    inst->log(inst, status, (status >= FMU_ERROR) ? "logStatusError" : "logStatusWarning",
        message);
  }
}

void fmu_log(const fmu_instance* inst, fmu_status status, const char* format, ...) {
  va_list args;
  va_start(args, format);
  log_list(inst, status, format, args);
  va_end(args);
}

/* Log an error, enter the error state, return FMU_ERROR. */
static fmu_status fail(fmu_instance* inst, const char* format, ...) {
  va_list args;
  va_start(args, format);
  log_list(inst, FMU_ERROR, format, args);
  va_end(args);
  inst->state.phase = (int) FMU_FAILED;
  return FMU_ERROR;
}

static const char* phase_name(const fmu_instance* inst) {
  const int phase = inst->state.phase;
  return ((phase >= 0) && (phase <= (int) FMU_FAILED)) ? phase_names[phase] : "an unknown phase";
}

/* FMU_OK when the instance is in one of the phases of mask (bit 1 << phase). */
static fmu_status require(fmu_instance* inst, const char* function, unsigned int mask,
    const char* allowed) {
  fmu_status status = FMU_OK;
  if ((mask & (1u << (unsigned int) inst->state.phase)) == 0u) {
    status = fail(inst, "%s called in %s: allowed in %s only", function, phase_name(inst),
        allowed);
  }
  return status;
}

#define IN_INSTANTIATED (1u << FMU_INSTANTIATED)
#define IN_INITIALIZATION (1u << FMU_INITIALIZATION_MODE)
#define IN_STEP (1u << FMU_STEP_MODE)
#define IN_TERMINATED (1u << FMU_TERMINATED)
#define IN_FAILED (1u << FMU_FAILED)

double fmu_time(const fmu_instance* inst) {
  return inst->state.start_time + ((double) inst->state.samples * FMU_SAMPLE_TIME);
}

static void set_defaults(fmu_state* s) {
  size_t i;
  for (i = 0; i < (size_t) FMU_N_VARIABLES; ++i) {
    s->value[i] = fmu_variables[i].start;
  }
  s->start_time = 0.0;
  s->samples = 0;
  s->phase = (int) FMU_INSTANTIATED;
  (void) memset(&s->data, 0, sizeof s->data);
}

fmu_instance* fmu_instantiate(const char* name, const char* token, const char* refusal,
    const void* wrapper, void* environment, fmu_logger log, fmu_allocator allocate,
    fmu_releaser release, int logging_on) {
  static const char* const unnamed = "(unnamed)";
  fmu_instance probe;
  fmu_instance* inst = NULL;
  const char* shown = (name != NULL) ? name : unnamed;
  (void) memset(&probe, 0, sizeof probe);
  probe.name = (char*) shown;
  probe.wrapper = wrapper;
  probe.environment = environment;
  probe.log = log;
  probe.log_errors = 1;
  probe.log_warnings = logging_on;
  if (refusal != NULL) {
    fmu_log(&probe, FMU_ERROR, "%s not instantiated: %s", shown, refusal);
  } else if ((token == NULL) || (strcmp(token, FMU_TOKEN) != 0)) {
    fmu_log(&probe, FMU_ERROR, "instantiation token %s is not this FMU's %s: the model "
        "description and the binary are of different builds (%s)",
        (token != NULL) ? token : "NULL", FMU_TOKEN, FMU_MODEL_IDENTIFIER);
  } else if ((allocate == NULL) || (release == NULL)) {
    fmu_log(&probe, FMU_ERROR, "no memory allocation functions given");
  } else {
    inst = (fmu_instance*) allocate(&probe, sizeof *inst);
    if (inst != NULL) {
      const size_t length = strlen(shown) + 1u;
      (void) memset(inst, 0, sizeof *inst);
      inst->wrapper = wrapper;
      inst->environment = environment;
      inst->log = log;
      inst->allocate = allocate;
      inst->release = release;
      inst->log_errors = 1;
      inst->log_warnings = logging_on;
      inst->name = (char*) allocate(&probe, length);
      if (inst->name == NULL) {
        release(&probe, inst);
        inst = NULL;
      } else {
        (void) memcpy(inst->name, shown, length);
        set_defaults(&inst->state);
      }
    }
    if (inst == NULL) {
      fmu_log(&probe, FMU_ERROR, "out of memory: instance %s not created", shown);
    }
  }
  return inst;
}

void fmu_free(fmu_instance* inst) {
  if (inst != NULL) {
    const fmu_releaser release = inst->release;
    release(inst, inst->name);
    inst->name = NULL;
    release(inst, inst);
  }
}

fmu_status fmu_set_debug_logging(fmu_instance* inst, int on, size_t n,
    const char* const* names) {
  fmu_status status = FMU_OK;
  size_t i;
  if (n == 0u) {
    inst->log_warnings = on;
    inst->log_errors = on;
  } else if (names == NULL) {
    status = fail(inst, "setDebugLogging: %u categories but no names", (unsigned int) n);
  } else {
    for (i = 0; (i < n) && (status == FMU_OK); ++i) {
      if ((names[i] != NULL) && (strcmp(names[i], "logStatusWarning") == 0)) {
        inst->log_warnings = on;
      } else if ((names[i] != NULL) && (strcmp(names[i], "logStatusError") == 0)) {
        inst->log_errors = on;
      } else {
        status = fail(inst, "setDebugLogging: unknown log category %s (logStatusWarning, "
            "logStatusError)", (names[i] != NULL) ? names[i] : "NULL");
      }
    }
  }
  return status;
}

fmu_status fmu_setup_experiment(fmu_instance* inst, const char* function, double start_time) {
  fmu_status status = require(inst, function, IN_INSTANTIATED, "Instantiated");
  if ((status == FMU_OK) && (isfinite(start_time) == 0)) {
    status = fail(inst, "%s: start time %g is not finite", function, start_time);
  }
  if (status == FMU_OK) {
    inst->state.start_time = start_time;
    inst->state.value[0] = start_time;
  }
  return status;
}

fmu_status fmu_enter_initialization(fmu_instance* inst, const char* function) {
  fmu_status status = require(inst, function, IN_INSTANTIATED, "Instantiated");
  if (status == FMU_OK) {
    inst->state.phase = (int) FMU_INITIALIZATION_MODE;
  }
  return status;
}

/* The model's initial state and outputs from the values set so far. */
static fmu_status initialise(fmu_instance* inst, const char* function) {
  char message[FMU_MESSAGE_BYTES];
  fmu_status status;
  message[0] = '\0';
  status = fmu_model_initialise(&inst->state, message, sizeof message);
  if (status >= FMU_ERROR) {
    status = fail(inst, "%s: %s", function, message);
  } else if (status == FMU_WARNING) {
    fmu_log(inst, FMU_WARNING, "%s: %s", function, message);
  } else {
    /* initialised */
  }
  return status;
}

fmu_status fmu_exit_initialization(fmu_instance* inst, const char* function) {
  fmu_status status = require(inst, function, IN_INITIALIZATION, "Initialization Mode");
  if (status == FMU_OK) {
    status = initialise(inst, function);
  }
  if (status <= FMU_WARNING) {
    inst->state.samples = 0;
    inst->state.value[0] = inst->state.start_time;
    inst->state.phase = (int) FMU_STEP_MODE;
  }
  return status;
}

fmu_status fmu_terminate(fmu_instance* inst, const char* function) {
  fmu_status status = require(inst, function, IN_STEP, "Step Mode");
  if (status == FMU_OK) {
    inst->state.phase = (int) FMU_TERMINATED;
  }
  return status;
}

fmu_status fmu_reset(fmu_instance* inst, const char* function) {
  (void) function;
  set_defaults(&inst->state);
  return FMU_OK;
}

/* The variable behind value reference vr, checked to be of the type asked for. */
static fmu_status variable_of(fmu_instance* inst, const char* function, int type,
    unsigned int vr) {
  fmu_status status = FMU_OK;
  if (vr >= (unsigned int) FMU_N_VARIABLES) {
    status = fail(inst, "%s: value reference %u is not a variable of this FMU (0..%u)",
        function, vr, (unsigned int) FMU_N_VARIABLES - 1u);
  } else if (fmu_variables[vr].type != type) {
    status = fail(inst, "%s: %s (value reference %u) is a %s variable, not a %s", function,
        fmu_variables[vr].name, vr, type_names[fmu_variables[vr].type], type_names[type]);
  } else {
    /* a variable of that type */
  }
  return status;
}

static fmu_status get_begin(fmu_instance* inst, const char* function) {
  fmu_status status = require(inst, function,
      IN_INITIALIZATION | IN_STEP | IN_TERMINATED | IN_FAILED,
      "Initialization Mode, Step Mode, Terminated (and the error state, for debugging)");
  if ((status == FMU_OK) && (inst->state.phase == (int) FMU_INITIALIZATION_MODE)) {
    status = initialise(inst, function);
  }
  return status;
}

static fmu_status get_value(fmu_instance* inst, const char* function, int type,
    unsigned int vr, double* value) {
  fmu_status status = variable_of(inst, function, type, vr);
  if (status == FMU_OK) {
    *value = (vr == 0u) ? fmu_time(inst) : inst->state.value[vr];
  }
  return status;
}

static fmu_status set_begin(fmu_instance* inst, const char* function) {
  return require(inst, function, IN_INSTANTIATED | IN_INITIALIZATION | IN_STEP,
      "Instantiated, Initialization Mode and Step Mode");
}

static fmu_status set_value(fmu_instance* inst, const char* function, int type,
    unsigned int vr, double value) {
  fmu_status status = variable_of(inst, function, type, vr);
  if (status == FMU_OK) {
    const fmu_variable* v = &fmu_variables[vr];
    const int stepping = (inst->state.phase == (int) FMU_STEP_MODE) ? 1 : 0;
    if ((v->access == FMU_INDEPENDENT) || (v->access == FMU_OUTPUT)) {
      status = fail(inst, "%s: %s is %s: it cannot be set", function, v->name,
          (v->access == FMU_OUTPUT) ? "an output" : "the independent variable");
    } else if ((stepping != 0) && ((v->access == FMU_FIXED) || (v->access == FMU_CONSTANT))) {
      status = fail(inst, "%s: %s is a fixed parameter: set it before exitInitializationMode "
          "(or reset the FMU)", function, v->name);
    } else if ((v->access == FMU_CONSTANT) && (value != v->start)) {
      status = fail(inst, "%s: %s is fixed at %.17g by the generated code, got %.17g "
          "(regenerate the design for another)", function, v->name, v->start, value);
    } else {
      inst->state.value[vr] = value;
    }
  }
  return status;
}

/* The arguments of a get or set: a value for every reference, the arrays unless empty. */
static fmu_status arguments(fmu_instance* inst, const char* function, size_t n,
    const void* vr, const void* values, size_t n_values) {
  fmu_status status = FMU_OK;
  if (n_values != n) {
    status = fail(inst, "%s: %u values for %u value references: every variable of this FMU "
        "is a scalar", function, (unsigned int) n_values, (unsigned int) n);
  } else if ((n > 0u) && ((vr == NULL) || (values == NULL))) {
    status = fail(inst, "%s: a NULL value reference or value array", function);
  } else {
    /* usable */
  }
  return status;
}

/* n values into reals (Float64) or ints (Int32), the other NULL. */
static fmu_status get_values(fmu_instance* inst, const char* function, const unsigned int* vr,
    size_t n, double* reals, int* ints, size_t n_values) {
  fmu_status status = arguments(inst, function, n, vr,
      (reals != NULL) ? (const void*) reals : (const void*) ints, n_values);
  size_t i;
  if (status == FMU_OK) {
    status = get_begin(inst, function);
  }
  for (i = 0; (i < n) && (status <= FMU_WARNING); ++i) {
    double number = 0.0;
    status = get_value(inst, function, (reals != NULL) ? FMU_FLOAT64 : FMU_INT32, vr[i],
        &number);
    if (reals != NULL) {
      reals[i] = number;
    } else {
      ints[i] = (int) number;
    }
  }
  return status;
}

/* n values from reals (Float64) or ints (Int32), the other NULL. */
static fmu_status set_values(fmu_instance* inst, const char* function, const unsigned int* vr,
    size_t n, const double* reals, const int* ints, size_t n_values) {
  fmu_status status = arguments(inst, function, n, vr,
      (reals != NULL) ? (const void*) reals : (const void*) ints, n_values);
  size_t i;
  if (status == FMU_OK) {
    status = set_begin(inst, function);
  }
  for (i = 0; (i < n) && (status == FMU_OK); ++i) {
    status = (reals != NULL) ? set_value(inst, function, FMU_FLOAT64, vr[i], reals[i])
        : set_value(inst, function, FMU_INT32, vr[i], (double) ints[i]);
  }
  return status;
}

fmu_status fmu_get_float64(fmu_instance* inst, const char* function, const unsigned int* vr,
    size_t n, double* values, size_t n_values) {
  return get_values(inst, function, vr, n, values, NULL, n_values);
}

fmu_status fmu_get_int32(fmu_instance* inst, const char* function, const unsigned int* vr,
    size_t n, int* values, size_t n_values) {
  return get_values(inst, function, vr, n, NULL, values, n_values);
}

fmu_status fmu_set_float64(fmu_instance* inst, const char* function, const unsigned int* vr,
    size_t n, const double* values, size_t n_values) {
  return set_values(inst, function, vr, n, values, NULL, n_values);
}

fmu_status fmu_set_int32(fmu_instance* inst, const char* function, const unsigned int* vr,
    size_t n, const int* values, size_t n_values) {
  return set_values(inst, function, vr, n, NULL, values, n_values);
}

fmu_status fmu_do_step(fmu_instance* inst, const char* function, double t, double h) {
  fmu_status status = require(inst, function, IN_STEP, "Step Mode");
  const double now = fmu_time(inst);
  if (status != FMU_OK) {
    /* logged */
  } else if ((isfinite(t) == 0) || (isfinite(h) == 0) || (h <= 0.0)) {
    status = fail(inst, "%s: communication point %.17g s and step size %.17g s must be "
        "finite, the step size > 0", function, t, h);
  } else if ((h / FMU_SAMPLE_TIME) > FMU_MAX_SAMPLES) {
    status = fail(inst, "%s: step size %.17g s is too many samples of %.17g s", function, h,
        FMU_SAMPLE_TIME);
  } else {
    const double count = floor((h / FMU_SAMPLE_TIME) + 0.5);
    if ((count < 1.0) || (fabs(h - (count * FMU_SAMPLE_TIME))
        > (FMU_STEP_TOLERANCE * FMU_SAMPLE_TIME))) {
      status = fail(inst, "%s: communication step size %.17g s is not a whole number of "
          "sample times (%.17g s); this FMU takes no other steps "
          "(canHandleVariableCommunicationStepSize = false)", function, h, FMU_SAMPLE_TIME);
    } else if (fabs(t - now) > (FMU_TIME_TOLERANCE * FMU_SAMPLE_TIME)) {
      status = fail(inst, "%s: communication point %.17g s is not the FMU's time %.17g s "
          "(sample %lld of %.17g s from %.17g s)", function, t, now, inst->state.samples,
          FMU_SAMPLE_TIME, inst->state.start_time);
    } else {
      const long long samples = (long long) count;
      long long k;
      char message[FMU_MESSAGE_BYTES];
      for (k = 0; (k < samples) && (status <= FMU_WARNING); ++k) {
        fmu_status sample;
        const double at = fmu_time(inst);
        message[0] = '\0';
        sample = fmu_model_sample(&inst->state, message, sizeof message);
        if (sample >= FMU_ERROR) {
          status = fail(inst, "%s: at t = %.17g s: %s", function, at, message);
        } else {
          inst->state.samples += 1;
          inst->state.value[0] = fmu_time(inst);
          if (sample == FMU_WARNING) {
            fmu_log(inst, FMU_WARNING, "%s: at t = %.17g s: %s", function, at, message);
            status = FMU_WARNING;
          }
        }
      }
    }
  }
  return status;
}

fmu_status fmu_unsupported(fmu_instance* inst, const char* function, const char* what) {
  return fail(inst, "%s: not supported by this FMU (%s)", function, what);
}

fmu_status fmu_no_variables(fmu_instance* inst, const char* function, size_t n,
    const char* type) {
  fmu_status status = FMU_OK;
  if (n != 0u) {
    status = fail(inst, "%s: this FMU has no %s variables", function, type);
  }
  return status;
}

fmu_status fmu_get_state(fmu_instance* inst, const char* function, void** state) {
  fmu_status status = FMU_OK;
  if (state == NULL) {
    status = fail(inst, "%s: no place for the state (NULL)", function);
  } else {
    if (*state == NULL) {
      *state = inst->allocate(inst, sizeof(fmu_state));
    }
    if (*state == NULL) {
      status = fail(inst, "%s: out of memory", function);
    } else {
      (void) memcpy(*state, &inst->state, sizeof(fmu_state));
    }
  }
  return status;
}

fmu_status fmu_set_state(fmu_instance* inst, const char* function, const void* state) {
  fmu_status status = FMU_OK;
  if (state == NULL) {
    status = fail(inst, "%s: no state given (NULL)", function);
  } else {
    (void) memcpy(&inst->state, state, sizeof(fmu_state));
  }
  return status;
}

fmu_status fmu_free_state(fmu_instance* inst, const char* function, void** state) {
  (void) function;
  if ((state != NULL) && (*state != NULL)) {
    inst->release(inst, *state);
    *state = NULL;
  }
  return FMU_OK;
}

static size_t serialized_bytes(void) {
  return sizeof(fmu_serial_header) + sizeof(fmu_state);
}

fmu_status fmu_serialized_size(fmu_instance* inst, const char* function, size_t* size) {
  fmu_status status = FMU_OK;
  if (size == NULL) {
    status = fmu_unsupported(inst, function, "size is NULL");
  } else {
    *size = serialized_bytes();
  }
  return status;
}

static void header_of(fmu_serial_header* header) {
  (void) memset(header, 0, sizeof *header);
  (void) memcpy(header->magic, FMU_MAGIC, sizeof header->magic);
  (void) strncpy(header->token, FMU_TOKEN, sizeof header->token - 1u);
  header->size = (unsigned long long) sizeof(fmu_state);
}

fmu_status fmu_serialize(fmu_instance* inst, const char* function, const void* state,
    unsigned char* bytes, size_t size) {
  fmu_status status = FMU_OK;
  if ((state == NULL) || (bytes == NULL) || (size != serialized_bytes())) {
    status = fail(inst, "%s: needs a state and %u bytes, got %u", function,
        (unsigned int) serialized_bytes(), (unsigned int) size);
  } else {
    fmu_serial_header header;
    header_of(&header);
    (void) memcpy(bytes, &header, sizeof header);
    (void) memcpy(&bytes[sizeof header], state, sizeof(fmu_state));
  }
  return status;
}

fmu_status fmu_deserialize(fmu_instance* inst, const char* function,
    const unsigned char* bytes, size_t size, void** state) {
  fmu_status status = FMU_OK;
  fmu_serial_header expected;
  header_of(&expected);
  if ((bytes == NULL) || (state == NULL) || (size != serialized_bytes())) {
    status = fail(inst, "%s: a serialized state of this FMU has %u bytes, got %u", function,
        (unsigned int) serialized_bytes(), (unsigned int) size);
  } else if (memcmp(bytes, &expected, sizeof expected) != 0) {
    status = fail(inst, "%s: the bytes are not a serialized state of this FMU (%s, token %s)",
        function, FMU_MODEL_IDENTIFIER, FMU_TOKEN);
  } else {
    fmu_state copy;
    (void) memcpy(&copy, &bytes[sizeof expected], sizeof copy);
    if ((copy.phase < 0) || (copy.phase > (int) FMU_FAILED) || (copy.samples < 0)) {
      status = fail(inst, "%s: the serialized state is corrupt (phase %d, sample %lld)",
          function, copy.phase, copy.samples);
    } else {
      if (*state == NULL) {
        *state = inst->allocate(inst, sizeof(fmu_state));
      }
      if (*state == NULL) {
        status = fail(inst, "%s: out of memory", function);
      } else {
        (void) memcpy(*state, &copy, sizeof copy);
      }
    }
  }
  return status;
}
