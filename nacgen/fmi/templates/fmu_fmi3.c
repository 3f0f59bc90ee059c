/* The FMI 3.0 co-simulation interface of a nacgen FMU, over fmu_core.h: Float64 and Int32
 * scalars, no Event Mode, no clocks; memory from calloc/free. Every function of the
 * standard is defined; those of Model Exchange, Scheduled Execution, clocks and the
 * types this FMU has no variables of return fmi3Error with a logged message. */
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fmu_core.h"

#define INSTANCE(c) ((fmu_instance*) (c))
#define CHECK(c) FMU_CHECK_INSTANCE(c)

/* The importer's callback, kept for the instance's life. */
typedef struct {
  fmi3LogMessageCallback log_message;
} fmi3_callbacks;

static void logger3(const fmu_instance* inst, fmu_status status, const char* category,
    const char* message) {
  const fmi3_callbacks* f = (const fmi3_callbacks*) inst->wrapper;
  if (f->log_message != NULL) {
    f->log_message(inst->environment, (fmi3Status) status, category, message);
  }
}

static void* allocate3(const fmu_instance* inst, size_t size) {
  return calloc(1u, size);
}

static void release3(const fmu_instance* inst, void* memory) {
  free(memory);
}

const char* fmi3GetVersion(void) {
  return fmi3Version;
}

static fmi3Instance instantiate(fmi3String name, fmi3String token, const char* refusal,
    fmi3Boolean loggingOn, fmi3InstanceEnvironment environment,
    fmi3LogMessageCallback logMessage) {
  fmu_instance* inst = NULL;
  fmi3_callbacks* copy = (fmi3_callbacks*) calloc(1u, sizeof(fmi3_callbacks));
  if (copy != NULL) {
    copy->log_message = logMessage;
    inst = fmu_instantiate(name, token, refusal, copy, environment, logger3, allocate3,
        release3, loggingOn ? 1 : 0);
    if (inst == NULL) {
      free(copy);
    }
  }
  return inst;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName,
    fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage) {
  return instantiate(instanceName, instantiationToken,
      "this FMU is for co-simulation only (fmi3InstantiateCoSimulation)", loggingOn,
      instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName,
    fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
    const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
  return instantiate(instanceName, instantiationToken, eventModeUsed
      ? "eventModeUsed: this FMU has no Event Mode (hasEventMode = false)"
      : ((nRequiredIntermediateVariables > 0u)
          ? "required intermediate variables: this FMU provides no intermediate update"
          : NULL), loggingOn, instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName,
    fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
  return instantiate(instanceName, instantiationToken,
      "this FMU is for co-simulation only (fmi3InstantiateCoSimulation)", loggingOn,
      instanceEnvironment, logMessage);
}

void fmi3FreeInstance(fmi3Instance instance) {
  if (instance != NULL) {
    void* copy = (void*) INSTANCE(instance)->wrapper;
    fmu_free(INSTANCE(instance));
    free(copy);
  }
}

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn,
    size_t nCategories, const fmi3String categories[]) {
  CHECK(instance);
  return (fmi3Status) fmu_set_debug_logging(INSTANCE(instance), loggingOn ? 1 : 0,
      nCategories, categories);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
    fmi3Float64 tolerance, fmi3Float64 startTime, fmi3Boolean stopTimeDefined,
    fmi3Float64 stopTime) {
  fmu_status status;
  CHECK(instance);
  status = fmu_setup_experiment(INSTANCE(instance), "fmi3EnterInitializationMode", startTime);
  if (status == FMU_OK) {
    status = fmu_enter_initialization(INSTANCE(instance), "fmi3EnterInitializationMode");
  }
  return (fmi3Status) status;
}

/* The mode changes: the core's, named. */
#define FORWARD(function, core) FMU_FORWARD(fmi3Status, fmi3Instance, function, core)

FORWARD(fmi3ExitInitializationMode, fmu_exit_initialization)

FORWARD(fmi3Terminate, fmu_terminate)

FORWARD(fmi3Reset, fmu_reset)

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
    size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
  CHECK(instance);
  return (fmi3Status) fmu_get_float64(INSTANCE(instance), "fmi3GetFloat64", valueReferences,
      nValueReferences, values, nValues);
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
    size_t nValueReferences, fmi3Int32 values[], size_t nValues) {
  CHECK(instance);
  return (fmi3Status) fmu_get_int32(INSTANCE(instance), "fmi3GetInt32", valueReferences,
      nValueReferences, values, nValues);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
    size_t nValueReferences, const fmi3Float64 values[], size_t nValues) {
  CHECK(instance);
  return (fmi3Status) fmu_set_float64(INSTANCE(instance), "fmi3SetFloat64", valueReferences,
      nValueReferences, values, nValues);
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
    size_t nValueReferences, const fmi3Int32 values[], size_t nValues) {
  CHECK(instance);
  return (fmi3Status) fmu_set_int32(INSTANCE(instance), "fmi3SetInt32", valueReferences,
      nValueReferences, values, nValues);
}

/* The getters and setters of the types this FMU has no variables of. */
#define NO_VARIABLES_OF(function, parameters, type_name) \
  fmi3Status function parameters { \
    CHECK(instance); \
    return (fmi3Status) fmu_no_variables(INSTANCE(instance), #function, nValueReferences, \
        type_name); \
  }
#define NO_VARIABLES(function, type_name, value_type) \
  NO_VARIABLES_OF(function, (fmi3Instance instance, \
      const fmi3ValueReference valueReferences[], size_t nValueReferences, \
      value_type values[], size_t nValues), type_name)

NO_VARIABLES(fmi3GetFloat32, "Float32", fmi3Float32)
NO_VARIABLES(fmi3GetInt8, "Int8", fmi3Int8)
NO_VARIABLES(fmi3GetUInt8, "UInt8", fmi3UInt8)
NO_VARIABLES(fmi3GetInt16, "Int16", fmi3Int16)
NO_VARIABLES(fmi3GetUInt16, "UInt16", fmi3UInt16)
NO_VARIABLES(fmi3GetUInt32, "UInt32", fmi3UInt32)
NO_VARIABLES(fmi3GetInt64, "Int64", fmi3Int64)
NO_VARIABLES(fmi3GetUInt64, "UInt64", fmi3UInt64)
NO_VARIABLES(fmi3GetBoolean, "Boolean", fmi3Boolean)
NO_VARIABLES(fmi3GetString, "String", fmi3String)
NO_VARIABLES(fmi3SetFloat32, "Float32", const fmi3Float32)
NO_VARIABLES(fmi3SetInt8, "Int8", const fmi3Int8)
NO_VARIABLES(fmi3SetUInt8, "UInt8", const fmi3UInt8)
NO_VARIABLES(fmi3SetInt16, "Int16", const fmi3Int16)
NO_VARIABLES(fmi3SetUInt16, "UInt16", const fmi3UInt16)
NO_VARIABLES(fmi3SetUInt32, "UInt32", const fmi3UInt32)
NO_VARIABLES(fmi3SetInt64, "Int64", const fmi3Int64)
NO_VARIABLES(fmi3SetUInt64, "UInt64", const fmi3UInt64)
NO_VARIABLES(fmi3SetBoolean, "Boolean", const fmi3Boolean)
NO_VARIABLES(fmi3SetString, "String", const fmi3String)

NO_VARIABLES_OF(fmi3GetBinary, (fmi3Instance instance,
    const fmi3ValueReference valueReferences[], size_t nValueReferences, size_t valueSizes[],
    fmi3Binary values[], size_t nValues), "Binary")
NO_VARIABLES_OF(fmi3SetBinary, (fmi3Instance instance,
    const fmi3ValueReference valueReferences[], size_t nValueReferences,
    const size_t valueSizes[], const fmi3Binary values[], size_t nValues), "Binary")
NO_VARIABLES_OF(fmi3GetClock, (fmi3Instance instance,
    const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Clock values[]),
    "Clock")
NO_VARIABLES_OF(fmi3SetClock, (fmi3Instance instance,
    const fmi3ValueReference valueReferences[], size_t nValueReferences,
    const fmi3Clock values[]), "Clock")

/* No output depends on an input at the same communication point: no dependency at all. */
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
    fmi3ValueReference valueReference, size_t* nDependencies) {
  fmu_status status = FMU_OK;
  CHECK(instance);
  if ((valueReference >= (fmi3ValueReference) FMU_N_VARIABLES) || (nDependencies == NULL)) {
    status = fmu_unsupported(INSTANCE(instance), "fmi3GetNumberOfVariableDependencies",
        "an unknown value reference, or nDependencies NULL");
  } else {
    *nDependencies = 0u;
  }
  return (fmi3Status) status;
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
    size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
    size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
    size_t nDependencies) {
  CHECK(instance);
  return (fmi3Status) fmu_no_variables(INSTANCE(instance), "fmi3GetVariableDependencies",
      nDependencies, "dependency");
}

/* The states: the core's, named. */
#define STATE(function, parameters, core) \
  FMU_FORWARD_ONE(fmi3Status, function, parameters, instance, core, FMUState)

STATE(fmi3GetFMUState, (fmi3Instance instance, fmi3FMUState* FMUState), fmu_get_state)
STATE(fmi3SetFMUState, (fmi3Instance instance, fmi3FMUState FMUState), fmu_set_state)
STATE(fmi3FreeFMUState, (fmi3Instance instance, fmi3FMUState* FMUState), fmu_free_state)

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState,
    size_t* size) {
  CHECK(instance);
  return (fmi3Status) fmu_serialized_size(INSTANCE(instance), "fmi3SerializedFMUStateSize",
      size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
    fmi3Byte serializedState[], size_t size) {
  CHECK(instance);
  return (fmi3Status) fmu_serialize(INSTANCE(instance), "fmi3SerializeFMUState", FMUState,
      serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
    size_t size, fmi3FMUState* FMUState) {
  CHECK(instance);
  return (fmi3Status) fmu_deserialize(INSTANCE(instance), "fmi3DeserializeFMUState",
      serializedState, size, FMUState);
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
    fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
    fmi3Boolean* eventHandlingNeeded, fmi3Boolean* terminateSimulation,
    fmi3Boolean* earlyReturn, fmi3Float64* lastSuccessfulTime) {
  fmu_status status;
  CHECK(instance);
  status = fmu_do_step(INSTANCE(instance), "fmi3DoStep", currentCommunicationPoint,
      communicationStepSize);
  if (eventHandlingNeeded != NULL) {
    *eventHandlingNeeded = fmi3False;
  }
  if (terminateSimulation != NULL) {
    *terminateSimulation = fmi3False;
  }
  if (earlyReturn != NULL) {
    *earlyReturn = fmi3False;
  }
  if (lastSuccessfulTime != NULL) {
    *lastSuccessfulTime = fmu_time(INSTANCE(instance));
  }
  return (fmi3Status) status;
}

/* What this FMU does not do: one logged error each. */
#define UNSUPPORTED(function, parameters, why) \
  FMU_UNSUPPORTED(fmi3Status, function, parameters, instance, why)

UNSUPPORTED(fmi3EnterEventMode, (fmi3Instance instance), "hasEventMode = false")

UNSUPPORTED(fmi3EnterStepMode, (fmi3Instance instance),
    "no Event Mode: exitInitializationMode enters Step Mode")

UNSUPPORTED(fmi3GetOutputDerivatives, (fmi3Instance instance,
    const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Int32 orders[],
    fmi3Float64 values[], size_t nValues), "maxOutputDerivativeOrder = 0")

UNSUPPORTED(fmi3GetDirectionalDerivative, (fmi3Instance instance,
    const fmi3ValueReference unknowns[], size_t nUnknowns, const fmi3ValueReference knowns[],
    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
    size_t nSensitivity), "providesDirectionalDerivatives = false")

UNSUPPORTED(fmi3GetAdjointDerivative, (fmi3Instance instance, const fmi3ValueReference unknowns[],
    size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity),
    "providesAdjointDerivatives = false")

UNSUPPORTED(fmi3EnterConfigurationMode, (fmi3Instance instance), "no structural parameters")

UNSUPPORTED(fmi3ExitConfigurationMode, (fmi3Instance instance), "no structural parameters")

UNSUPPORTED(fmi3GetIntervalDecimal, (fmi3Instance instance,
    const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Float64 intervals[],
    fmi3IntervalQualifier qualifiers[]), "no clocks")

UNSUPPORTED(fmi3GetIntervalFraction, (fmi3Instance instance,
    const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt64 counters[],
    fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]), "no clocks")

UNSUPPORTED(fmi3GetShiftDecimal, (fmi3Instance instance, const fmi3ValueReference valueReferences[],
    size_t nValueReferences, fmi3Float64 shifts[]), "no clocks")

UNSUPPORTED(fmi3GetShiftFraction, (fmi3Instance instance,
    const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt64 counters[],
    fmi3UInt64 resolutions[]), "no clocks")

UNSUPPORTED(fmi3SetIntervalDecimal, (fmi3Instance instance,
    const fmi3ValueReference valueReferences[], size_t nValueReferences,
    const fmi3Float64 intervals[]), "no clocks")

UNSUPPORTED(fmi3SetIntervalFraction, (fmi3Instance instance,
    const fmi3ValueReference valueReferences[], size_t nValueReferences,
    const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]), "no clocks")

UNSUPPORTED(fmi3SetShiftDecimal, (fmi3Instance instance, const fmi3ValueReference valueReferences[],
    size_t nValueReferences, const fmi3Float64 shifts[]), "no clocks")

UNSUPPORTED(fmi3SetShiftFraction, (fmi3Instance instance,
    const fmi3ValueReference valueReferences[], size_t nValueReferences,
    const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]), "no clocks")

UNSUPPORTED(fmi3EvaluateDiscreteStates, (fmi3Instance instance), "no Event Mode")

UNSUPPORTED(fmi3UpdateDiscreteStates, (fmi3Instance instance, fmi3Boolean* discreteStatesNeedUpdate,
    fmi3Boolean* terminateSimulation, fmi3Boolean* nominalsOfContinuousStatesChanged,
    fmi3Boolean* valuesOfContinuousStatesChanged, fmi3Boolean* nextEventTimeDefined,
    fmi3Float64* nextEventTime), "no Event Mode")

UNSUPPORTED(fmi3EnterContinuousTimeMode, (fmi3Instance instance), "co-simulation only")

UNSUPPORTED(fmi3CompletedIntegratorStep, (fmi3Instance instance,
    fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean* enterEventMode,
    fmi3Boolean* terminateSimulation), "co-simulation only")

UNSUPPORTED(fmi3SetTime, (fmi3Instance instance, fmi3Float64 time), "co-simulation only")

UNSUPPORTED(fmi3SetContinuousStates, (fmi3Instance instance, const fmi3Float64 continuousStates[],
    size_t nContinuousStates), "co-simulation only")

UNSUPPORTED(fmi3GetContinuousStateDerivatives, (fmi3Instance instance, fmi3Float64 derivatives[],
    size_t nContinuousStates), "co-simulation only")

UNSUPPORTED(fmi3GetEventIndicators, (fmi3Instance instance, fmi3Float64 eventIndicators[],
    size_t nEventIndicators), "co-simulation only")

UNSUPPORTED(fmi3GetContinuousStates, (fmi3Instance instance, fmi3Float64 continuousStates[],
    size_t nContinuousStates), "co-simulation only")

UNSUPPORTED(fmi3GetNominalsOfContinuousStates, (fmi3Instance instance, fmi3Float64 nominals[],
    size_t nContinuousStates), "co-simulation only")

UNSUPPORTED(fmi3GetNumberOfEventIndicators, (fmi3Instance instance, size_t* nEventIndicators),
    "co-simulation only")

UNSUPPORTED(fmi3GetNumberOfContinuousStates, (fmi3Instance instance, size_t* nContinuousStates),
    "co-simulation only")

UNSUPPORTED(fmi3ActivateModelPartition, (fmi3Instance instance, fmi3ValueReference clockReference,
    fmi3Float64 activationTime), "co-simulation only")
