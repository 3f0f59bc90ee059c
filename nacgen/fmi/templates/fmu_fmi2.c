/* The FMI 2.0 co-simulation interface of a nacgen FMU, over fmu_core.h. Memory comes from
 * the importer's allocateMemory/freeMemory (calloc/free when it gives none); the callbacks
 * are copied at instantiation. */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu_core.h"

#define INSTANCE(c) ((fmu_instance*) (c))
#define CHECK(c) FMU_CHECK_INSTANCE(c)

static int own_memory(const fmi2CallbackFunctions* f) {
  return ((f->allocateMemory != NULL) && (f->freeMemory != NULL)) ? 1 : 0;
}

static void logger2(const fmu_instance* inst, fmu_status status, const char* category,
    const char* message) {
  const fmi2CallbackFunctions* f = (const fmi2CallbackFunctions*) inst->wrapper;
  if (f->logger != NULL) {
    f->logger(f->componentEnvironment, inst->name, (fmi2Status) status, category, message);
  }
}

static void* allocate2(const fmu_instance* inst, size_t size) {
  const fmi2CallbackFunctions* f = (const fmi2CallbackFunctions*) inst->wrapper;
  return (own_memory(f) != 0) ? f->allocateMemory(1u, size) : calloc(1u, size);
}

static void release2(const fmu_instance* inst, void* memory) {
  const fmi2CallbackFunctions* f = (const fmi2CallbackFunctions*) inst->wrapper;
  if (own_memory(f) != 0) {
    f->freeMemory(memory);
  } else {
    free(memory);
  }
}

const char* fmi2GetTypesPlatform(void) {
  return fmi2TypesPlatform;
}

const char* fmi2GetVersion(void) {
  return fmi2Version;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
    fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions,
    fmi2Boolean visible, fmi2Boolean loggingOn) {
  fmu_instance* inst = NULL;
  fmi2CallbackFunctions* copy = NULL;
  if (functions != NULL) {
    copy = (fmi2CallbackFunctions*) ((own_memory(functions) != 0)
        ? functions->allocateMemory(1u, sizeof *copy) : calloc(1u, sizeof *copy));
  }
  if (copy != NULL) {
    *copy = *functions;
    inst = fmu_instantiate(instanceName, fmuGUID, (fmuType != fmi2CoSimulation)
        ? "this FMU is for co-simulation only (fmi2CoSimulation)" : NULL, copy,
        copy->componentEnvironment, logger2, allocate2, release2, (loggingOn != fmi2False));
    if (inst == NULL) {
      if (own_memory(functions) != 0) {
        functions->freeMemory(copy);
      } else {
        free(copy);
      }
    }
  }
  return inst;
}

void fmi2FreeInstance(fmi2Component c) {
  if (c != NULL) {
    fmi2CallbackFunctions* copy = (fmi2CallbackFunctions*) INSTANCE(c)->wrapper;
    const fmi2CallbackFunctions callbacks = *copy;
    fmu_free(INSTANCE(c));
    if (own_memory(&callbacks) != 0) {
      callbacks.freeMemory(copy);
    } else {
      free(copy);
    }
  }
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
    const fmi2String categories[]) {
  CHECK(c);
  return (fmi2Status) fmu_set_debug_logging(INSTANCE(c), (loggingOn != fmi2False),
      nCategories, categories);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
    fmi2Real tolerance, fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
  CHECK(c);
  return (fmi2Status) fmu_setup_experiment(INSTANCE(c), "fmi2SetupExperiment", startTime);
}

/* The mode changes: the core's, named. */
#define FORWARD(function, core) FMU_FORWARD(fmi2Status, fmi2Component, function, core)

FORWARD(fmi2EnterInitializationMode, fmu_enter_initialization)

FORWARD(fmi2ExitInitializationMode, fmu_exit_initialization)

FORWARD(fmi2Terminate, fmu_terminate)

FORWARD(fmi2Reset, fmu_reset)

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
    fmi2Real value[]) {
  CHECK(c);
  return (fmi2Status) fmu_get_float64(INSTANCE(c), "fmi2GetReal", vr, nvr, value, nvr);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
    fmi2Integer value[]) {
  CHECK(c);
  return (fmi2Status) fmu_get_int32(INSTANCE(c), "fmi2GetInteger", vr, nvr, value, nvr);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
    fmi2Boolean value[]) {
  CHECK(c);
  return (fmi2Status) fmu_no_variables(INSTANCE(c), "fmi2GetBoolean", nvr, "Boolean");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
    fmi2String value[]) {
  CHECK(c);
  return (fmi2Status) fmu_no_variables(INSTANCE(c), "fmi2GetString", nvr, "String");
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
    const fmi2Real value[]) {
  CHECK(c);
  return (fmi2Status) fmu_set_float64(INSTANCE(c), "fmi2SetReal", vr, nvr, value, nvr);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
    const fmi2Integer value[]) {
  CHECK(c);
  return (fmi2Status) fmu_set_int32(INSTANCE(c), "fmi2SetInteger", vr, nvr, value, nvr);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
    const fmi2Boolean value[]) {
  CHECK(c);
  return (fmi2Status) fmu_no_variables(INSTANCE(c), "fmi2SetBoolean", nvr, "Boolean");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
    const fmi2String value[]) {
  CHECK(c);
  return (fmi2Status) fmu_no_variables(INSTANCE(c), "fmi2SetString", nvr, "String");
}

/* The states: the core's, named. */
#define STATE(function, parameters, core) \
  FMU_FORWARD_ONE(fmi2Status, function, parameters, c, core, FMUstate)

STATE(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate* FMUstate), fmu_get_state)
STATE(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate FMUstate), fmu_set_state)
STATE(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate* FMUstate), fmu_free_state)

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t* size) {
  CHECK(c);
  return (fmi2Status) fmu_serialized_size(INSTANCE(c), "fmi2SerializedFMUstateSize", size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
    fmi2Byte serializedState[], size_t size) {
  CHECK(c);
  return (fmi2Status) fmu_serialize(INSTANCE(c), "fmi2SerializeFMUstate", FMUstate,
      (unsigned char*) serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
    size_t size, fmi2FMUstate* FMUstate) {
  CHECK(c);
  return (fmi2Status) fmu_deserialize(INSTANCE(c), "fmi2DeSerializeFMUstate",
      (const unsigned char*) serializedState, size, FMUstate);
}

/* What this FMU does not do: one logged error each. */
#define UNSUPPORTED(function, parameters, why) \
  FMU_UNSUPPORTED(fmi2Status, function, parameters, c, why)

UNSUPPORTED(fmi2GetDirectionalDerivative, (fmi2Component c,
    const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
    const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[],
    fmi2Real dvUnknown[]), "providesDirectionalDerivative = false")
UNSUPPORTED(fmi2SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[],
    size_t nvr, const fmi2Integer order[], const fmi2Real value[]),
    "canInterpolateInputs = false")
UNSUPPORTED(fmi2GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[],
    size_t nvr, const fmi2Integer order[], fmi2Real value[]), "maxOutputDerivativeOrder = 0")

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
    fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
  CHECK(c);
  return (fmi2Status) fmu_do_step(INSTANCE(c), "fmi2DoStep", currentCommunicationPoint,
      communicationStepSize);
}

UNSUPPORTED(fmi2CancelStep, (fmi2Component c),
    "canRunAsynchronuously = false: no step is ever pending")

/* The status getters: a step is never pending (fmi2DoStepStatus, fmi2PendingStatus:
 * fmi2Discard); the one status of a kind this FMU has, answered. */
#define STATUS(function, value_type, kind, answer) \
  fmi2Status function(fmi2Component c, const fmi2StatusKind s, value_type* value) { \
    fmi2Status status = fmi2Discard; \
    CHECK(c); \
    if ((s == (kind)) && (value != NULL)) { \
      *value = (answer); \
      status = fmi2OK; \
    } \
    return status; \
  }
/* A getter of a type no status of this FMU has: fmi2Discard. */
#define NO_STATUS(function, value_type) \
  fmi2Status function(fmi2Component c, const fmi2StatusKind s, value_type* value) { \
    CHECK(c); \
    return fmi2Discard; \
  }

NO_STATUS(fmi2GetStatus, fmi2Status)
STATUS(fmi2GetRealStatus, fmi2Real, fmi2LastSuccessfulTime, fmu_time(INSTANCE(c)))
NO_STATUS(fmi2GetIntegerStatus, fmi2Integer)
/* the FMU never asks to end the simulation */
STATUS(fmi2GetBooleanStatus, fmi2Boolean, fmi2Terminated, fmi2False)
NO_STATUS(fmi2GetStringStatus, fmi2String)
