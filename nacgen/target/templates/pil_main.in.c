${banner}
/* Processor-in-the-loop replay of the ${name} controller: the step inputs of a host
 * closed-loop run (${scenario}, ${n} samples) go through ${name}_controller_step, the
 * state fed back, as a firmware would call it. Every sample prints its outputs as the
 * hex of their IEEE bits: "o k delta_c diag..." and "x k i state[i]...". No printf of a
 * real, so the image links no double code. At the end: "ticks sum min max" (SysTick
 * ticks per step; under QEMU -icount shift=0 one instruction is one ns of the 25 MHz
 * clock), "calib instructions ticks" (a loop of known length), "stack bytes" (the most
 * the step used, painted below the stack pointer before each call) and "end". */
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "${name}_controller.h"

#define PIL_N ${n}
#define PIL_NYBAR_ROWS ${nybar_rows}
#define PIL_HEX_DIGITS ${hex_digits}
#define PIL_PER_LINE 16
/* Bytes painted below the stack pointer before each step (more than the step uses). */
#define PIL_STACK_PROBE 8192u
#define PIL_PAINT 0xC0FFEE42u
#define PIL_CALIBRATION 1000000u
#define SYST_CSR (*(volatile uint32_t*) 0xE000E010u)
#define SYST_RVR (*(volatile uint32_t*) 0xE000E014u)
#define SYST_CVR (*(volatile uint32_t*) 0xE000E018u)

typedef ${bits} pil_bits;

static const ${real} pil_state0[${P}_NX] = {
  ${state0}
};
static const ${real} pil_params[${P}_NP] = {
  ${params}
};
static const ${real} pil_y[PIL_N] = {
  ${y}
};
static const ${real} pil_ybar[PIL_N * PIL_NYBAR_ROWS] = {
  ${ybar}
};
static const ${real} pil_y_c[PIL_N] = {
  ${y_c}
};
static ${real} pil_states[2][${P}_NX];
static ${real} pil_diag[${P}_NDIAG];

/* One output line, built without printf. */
static char line[512];
static size_t line_len;

static void put_text(const char* s) {
  while ((*s != '\0') && (line_len < (sizeof line - 2u))) {
    line[line_len] = *s;
    ++line_len;
    ++s;
  }
}

static void put_uint(uint32_t v) {
  char digits[11];
  int n = 0;
  put_text(" ");
  do {
    digits[n] = (char) ('0' + (int) (v % 10u));
    v /= 10u;
    ++n;
  } while (v != 0u);
  while ((n > 0) && (line_len < (sizeof line - 2u))) {
    --n;
    line[line_len] = digits[n];
    ++line_len;
  }
}

static void put_real(${real} x) {
  static const char hex[] = "0123456789abcdef";
  pil_bits bits;
  int i;
  (void) memcpy(&bits, &x, sizeof bits);
  if ((line_len + PIL_HEX_DIGITS + 1u) < sizeof line) {
    line[line_len] = ' ';
    for (i = PIL_HEX_DIGITS; i > 0; --i) {
      line[line_len + (size_t) i] = hex[bits & 0xFu];
      bits >>= 4;
    }
    line_len += PIL_HEX_DIGITS + 1u;
  }
}

static void end_line(void) {
  line[line_len] = '\n';
  line[line_len + 1u] = '\0';
  (void) fputs(line, stdout);
  line_len = 0u;
}

/* Two instructions per iteration (subs, bne). */
static void __attribute__((noinline)) spin(uint32_t n) {
  __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
}

static uint32_t ticks_since(uint32_t start) {
  return (start - SYST_CVR) & 0x00FFFFFFu;
}

static uintptr_t stack_pointer(void) {
  uintptr_t sp;
  __asm__ volatile("mov %0, sp" : "=r"(sp));
  return sp;
}

/* Paints PIL_STACK_PROBE bytes below this function's frame; returns the lowest address. */
static uint32_t* __attribute__((noinline)) paint_stack(void) {
  uint32_t* low = (uint32_t*) (stack_pointer() - PIL_STACK_PROBE);
  uint32_t* p;
  for (p = low; p < (low + ((PIL_STACK_PROBE / 4u) - 16u)); ++p) {
    *p = PIL_PAINT;
  }
  return low;
}

int main(void) {
  uint32_t tick_sum = 0u;
  uint32_t tick_min = 0xFFFFFFFFu;
  uint32_t tick_max = 0u;
  uint32_t stack_max = 0u;
  uint32_t calibration;
  uint32_t start;
  int cur = 0;
  int k;
  int i;
  ${real} delta_c = 0.0${f};
  SYST_RVR = 0x00FFFFFFu;
  SYST_CVR = 0u;
  SYST_CSR = 5u; /* enabled, processor clock, no interrupt */
  start = SYST_CVR;
  spin(PIL_CALIBRATION);
  calibration = ticks_since(start);
  (void) memcpy(pil_states[0], pil_state0, sizeof pil_state0);
  put_text("pil");
  put_uint(PIL_N);
  put_uint(${P}_NX);
  put_uint(${P}_NDIAG);
  put_uint((uint32_t) sizeof(${real}));
  end_line();
  for (k = 0; k < PIL_N; ++k) {
    const uint32_t* low = paint_stack();
    const uintptr_t top = stack_pointer();
    const uint32_t* touched = low;
    uint32_t ticks;
    int flag;
    start = SYST_CVR;
    flag = ${name}_controller_step(pil_states[cur], pil_y[k], &pil_ybar[k * PIL_NYBAR_ROWS],
        pil_y_c[k], pil_params, pil_states[cur ^ 1], &delta_c, pil_diag);
    ticks = ticks_since(start);
    while (*touched == PIL_PAINT) {
      ++touched;
    }
    if (flag != 0) {
      put_text("error");
      put_uint((uint32_t) k);
      end_line();
      return 2;
    }
    cur ^= 1;
    tick_sum += ticks;
    tick_min = (ticks < tick_min) ? ticks : tick_min;
    tick_max = (ticks > tick_max) ? ticks : tick_max;
    if ((touched == low) || ((uint32_t) (top - (uintptr_t) touched) > stack_max)) {
      stack_max = (touched == low) ? 0xFFFFFFFFu : (uint32_t) (top - (uintptr_t) touched);
    }
    put_text("o");
    put_uint((uint32_t) k);
    put_real(delta_c);
    for (i = 0; i < ${P}_NDIAG; ++i) {
      put_real(pil_diag[i]);
    }
    end_line();
    for (i = 0; i < ${P}_NX; ++i) {
      if ((i % PIL_PER_LINE) == 0) {
        put_text("x");
        put_uint((uint32_t) k);
        put_uint((uint32_t) i);
      }
      put_real(pil_states[cur][i]);
      if (((i % PIL_PER_LINE) == (PIL_PER_LINE - 1)) || (i == (${P}_NX - 1))) {
        end_line();
      }
    }
  }
  put_text("ticks");
  put_uint(tick_sum);
  put_uint(tick_min);
  put_uint(tick_max);
  end_line();
  put_text("calib");
  put_uint(2u * PIL_CALIBRATION);
  put_uint(calibration);
  end_line();
  put_text("stack");
  put_uint(stack_max);
  end_line();
  put_text("end");
  end_line();
  return 0;
}
