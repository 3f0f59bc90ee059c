${banner}
/* The ${kind} FMU of the ${name} design: its identity, sample time, the value references of
 * its variable groups and the model's own state (what fmu_core.h keeps in every fmu_state). */
#ifndef NACGEN_FMU_MODEL_H
#define NACGEN_FMU_MODEL_H

#include "${header}"

#define FMU_MODEL_IDENTIFIER "${identifier}"
#define FMU_TOKEN "${token}"
#define FMU_SAMPLE_TIME ${sample_time}
#define FMU_N_VARIABLES ${n_variables}

/* value reference of the first variable of each group (FMU_VR_*), and its size (FMU_N_*) */
${groups}

typedef struct {
${data}
} fmu_model_data;

#endif
