${banner}
/* A portable exp${f} for the PIL's bit-exact mode: range reduction, a polynomial and 2^k
 * built from its bits, nothing but IEEE + - * and conversions, so host and target compute
 * the same bits. Linked over the library's with -Wl,--wrap=exp${f} on both sides (the
 * libraries' own exp${f} differ in the last bit: newlib's fdlibm routine on the
 * Cortex-M4F, glibc's on the host). Not for production. */
#include <math.h>
#include <stdint.h>
#include <string.h>

${real} __wrap_exp${f}(${real} x);

/* 2^e for e in the normal range. */
static ${real} power_of_two(int e) {
  const ${bits} bits = (${bits}) (e + ${bias}) << ${mantissa};
  ${real} r;
  (void) memcpy(&r, &bits, sizeof r);
  return r;
}

${real} __wrap_exp${f}(${real} x) {
  static const ${real} c[] = {${coefficients}};
  ${real} result;
  if (x != x) {
    result = x;
  } else if (x > ${high}) {
    result = HUGE_VAL${F};
  } else if (x < ${low}) {
    result = 0.0${f};
  } else {
    const ${real} t = x * ${log2e};
    const int k = (int) ((t < 0.0${f}) ? (t - 0.5${f}) : (t + 0.5${f}));
    const ${real} r = (x - ((${real}) k * ${ln2_high})) - ((${real}) k * ${ln2_low});
    ${real} p = c[(sizeof c / sizeof c[0]) - 1u];
    int i;
    for (i = (int) (sizeof c / sizeof c[0]) - 2; i >= 0; --i) {
      p = (p * r) + c[i];
    }
    result = (p * power_of_two(k / 2)) * power_of_two(k - (k / 2));
  }
  return result;
}
