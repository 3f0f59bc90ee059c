${banner}
/* The ${name} controller as a firmware holds it, for the size and stack of a real image:
 * start-up, ${name}_controller_init once, then ${name}_controller_step each sample on
 * measurements read from (volatile) sensor registers, the command written to an actuator
 * register, the two state buffers swapped. Not run; linked without any I/O library. */
#include "${name}_controller.h"

static const ${real} params[${P}_NP] = {
  ${params}
};
static ${real} states[2][${P}_NX];
static ${real} diag[${P}_NDIAG];
static ${real} ybar[${P}_NYBAR + 1];
static volatile ${real} sensor_y;
static volatile ${real} sensor_ybar[${P}_NYBAR + 1];
static volatile ${real} command;
volatile ${real} actuator;

int main(void) {
  ${real} delta_c = 0.0${f};
  int cur = 0;
  int i;
  (void) ${name}_controller_init(sensor_y, states[0]);
  for (;;) {
    for (i = 0; i < ${P}_NYBAR; ++i) {
      ybar[i] = sensor_ybar[i];
    }
    (void) ${name}_controller_step(states[cur], sensor_y, ybar, command, params,
        states[cur ^ 1], &delta_c, diag);
    actuator = delta_c;
    cur ^= 1;
  }
}
