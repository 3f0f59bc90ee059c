/* nacgen's FMU core: the state machine, the variables and the communication steps of a
 * co-simulation FMU with a fixed sample time, shared by the FMI 2.0 and 3.0 wrappers
 * (fmu_fmi2.c, fmu_fmi3.c) over one model (fmu_model.c, fmu_model.h).
 *
 * Every value an instance holds is in one fmu_state (plain data, no pointer): the FMU
 * state that fmi2GetFMUstate / fmi3GetFMUState copy and serialize. Nothing is static and
 * mutable, so instances are independent. An instance's memory comes from the wrapper's
 * allocator (FMI 2's callbacks, or calloc) and goes back to it in fmu_free.
 */
#ifndef NACGEN_FMU_CORE_H
#define NACGEN_FMU_CORE_H

#include <stddef.h>

#include "fmu_model.h"

/* The status values of FMI 2 and 3 (the same numbers in both). */
typedef enum {
  FMU_OK = 0,
  FMU_WARNING = 1,
  FMU_DISCARD = 2,
  FMU_ERROR = 3,
  FMU_FATAL = 4
} fmu_status;

/* The phases of an instance (FMI 3's names; FMI 2's stepComplete is FMU_STEP_MODE). */
typedef enum {
  FMU_INSTANTIATED = 0,
  FMU_INITIALIZATION_MODE = 1,
  FMU_STEP_MODE = 2,
  FMU_TERMINATED = 3,
  FMU_FAILED = 4
} fmu_phase;

/* Variable types and who may set a variable when. */
enum { FMU_FLOAT64 = 0, FMU_INT32 = 1 };
enum {
  FMU_INDEPENDENT = 0,  /* time: never set */
  FMU_INPUT = 1,        /* set at any time before terminate */
  FMU_OUTPUT = 2,       /* never set */
  FMU_TUNABLE = 3,      /* a parameter set at any time before terminate */
  FMU_FIXED = 4,        /* a parameter set before exitInitializationMode only */
  FMU_CONSTANT = 5      /* a fixed parameter that takes its start value only */
};

typedef struct {
  const char* name;
  int type;
  int access;
  double start;
} fmu_variable;

/* The model's variables, by value reference (fmu_model.c). */
extern const fmu_variable fmu_variables[FMU_N_VARIABLES];

/* What a copy of the FMU state holds: every value of the instance. */
typedef struct {
  double value[FMU_N_VARIABLES];  /* every variable by value reference (Int32 ones exact) */
  double start_time;              /* time of sample 0, s */
  long long samples;              /* samples computed since the start */
  int phase;                      /* an fmu_phase */
  fmu_model_data data;            /* the model's own state */
} fmu_state;

/* The model (fmu_model.c). Each returns FMU_OK, FMU_WARNING or FMU_ERROR and, unless OK,
 * writes why into message (of size bytes). */
fmu_status fmu_model_initialise(fmu_state* s, char* message, size_t size);
fmu_status fmu_model_sample(fmu_state* s, char* message, size_t size);

typedef struct fmu_instance fmu_instance;
typedef void (*fmu_logger)(const fmu_instance* inst, fmu_status status, const char* category,
    const char* message);
typedef void* (*fmu_allocator)(const fmu_instance* inst, size_t size);
typedef void (*fmu_releaser)(const fmu_instance* inst, void* memory);

struct fmu_instance {
  fmu_state state;
  char* name;
  const void* wrapper;            /* the wrapper's callbacks, read by its logger/allocator */
  void* environment;              /* the importer's environment pointer */
  fmu_logger log;
  fmu_allocator allocate;
  fmu_releaser release;
  int log_warnings;
  int log_errors;
};

/* Serialized FMU state: this header, then the fmu_state bytes. */
#define FMU_MAGIC "nacgenFS"
#define FMU_TOKEN_BYTES 48
typedef struct {
  char magic[8];
  char token[FMU_TOKEN_BYTES];
  unsigned long long size;
} fmu_serial_header;

/* An instance, or NULL (logged) when the wrapper refuses the call (refusal: why, else
 * NULL), the token is not this FMU's or memory runs out. */
fmu_instance* fmu_instantiate(const char* name, const char* token, const char* refusal,
    const void* wrapper, void* environment, fmu_logger log, fmu_allocator allocate,
    fmu_releaser release, int logging_on);
void fmu_free(fmu_instance* inst);
void fmu_log(const fmu_instance* inst, fmu_status status, const char* format, ...);

fmu_status fmu_set_debug_logging(fmu_instance* inst, int on, size_t n, const char* const* names);
fmu_status fmu_setup_experiment(fmu_instance* inst, const char* function, double start_time);
fmu_status fmu_enter_initialization(fmu_instance* inst, const char* function);
fmu_status fmu_exit_initialization(fmu_instance* inst, const char* function);
fmu_status fmu_terminate(fmu_instance* inst, const char* function);
fmu_status fmu_reset(fmu_instance* inst, const char* function);
/* Getting and setting n values of a type (the phase checked first; in Initialization Mode
 * the initial outputs are computed from the values set so far). n_values is the count of
 * values the caller's array holds: FMI 3's nValues, FMI 2's n; every variable is a scalar. */
fmu_status fmu_get_float64(fmu_instance* inst, const char* function, const unsigned int* vr,
    size_t n, double* values, size_t n_values);
fmu_status fmu_get_int32(fmu_instance* inst, const char* function, const unsigned int* vr,
    size_t n, int* values, size_t n_values);
fmu_status fmu_set_float64(fmu_instance* inst, const char* function, const unsigned int* vr,
    size_t n, const double* values, size_t n_values);
fmu_status fmu_set_int32(fmu_instance* inst, const char* function, const unsigned int* vr,
    size_t n, const int* values, size_t n_values);
fmu_status fmu_do_step(fmu_instance* inst, const char* function, double t, double h);
fmu_status fmu_unsupported(fmu_instance* inst, const char* function, const char* what);
fmu_status fmu_no_variables(fmu_instance* inst, const char* function, size_t n,
    const char* type);
double fmu_time(const fmu_instance* inst);

fmu_status fmu_get_state(fmu_instance* inst, const char* function, void** state);
fmu_status fmu_set_state(fmu_instance* inst, const char* function, const void* state);
fmu_status fmu_free_state(fmu_instance* inst, const char* function, void** state);
/* The size of a serialized state into *size (size NULL: a logged error). */
fmu_status fmu_serialized_size(fmu_instance* inst, const char* function, size_t* size);
fmu_status fmu_serialize(fmu_instance* inst, const char* function, const void* state,
    unsigned char* bytes, size_t size);
fmu_status fmu_deserialize(fmu_instance* inst, const char* function,
    const unsigned char* bytes, size_t size, void** state);

/* A null instance pointer: logged nowhere, FMU_ERROR. */
#define FMU_CHECK_INSTANCE(inst) do { if ((inst) == NULL) { return (int) FMU_ERROR; } } while (0)

/* Defines a function of the FMI standard whose one parameter is the instance as the core's
 * function core, given the instance and the function's name (the mode changes). */
#define FMU_FORWARD(status_type, instance_type, function, core) \
  status_type function(instance_type instance) { \
    FMU_CHECK_INSTANCE(instance); \
    return (status_type) core((fmu_instance*) (instance), #function); \
  }

/* Defines a function of the FMI standard (parameters: the instance, then argument) as the
 * core's function core, given the instance, the function's name and argument (the states). */
#define FMU_FORWARD_ONE(status_type, function, parameters, instance, core, argument) \
  status_type function parameters { \
    FMU_CHECK_INSTANCE(instance); \
    return (status_type) core((fmu_instance*) (instance), #function, argument); \
  }

/* Defines a function of the FMI standard this FMU does not do (the standard fixes its
 * parameters; the first is the instance): a logged error naming the function and why. */
#define FMU_UNSUPPORTED(status_type, function, parameters, instance, why) \
  status_type function parameters { \
    FMU_CHECK_INSTANCE(instance); \
    return (status_type) fmu_unsupported((fmu_instance*) (instance), #function, why); \
  }

#endif
