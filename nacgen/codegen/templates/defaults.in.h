${banner}
/* The runtime parameters' defaults of the ${name} design as of this generation: the
 * design file's gains and limits, the model's and the plant's nominal values. Data, not
 * code: the library never reads it (nacgen reads the design file at load time), so a
 * changed gain does not make the generated code stale; 'nacgen generate' rewrites it.
 * ${name}_main.c, the stand-alone run, uses it. Layouts: ${name}_controller.h. */
#ifndef ${P}_DEFAULTS_H
#define ${P}_DEFAULTS_H

#define ${P}_DEFAULT_PARAMS {${params}}
#define ${P}_DEFAULT_PLANT_PARAMS {${plant_params}}
#define ${P}_DEFAULT_MAGNITUDE_LIMIT ${magnitude}
#define ${P}_DEFAULT_RATE_LIMIT ${rate}

#endif
