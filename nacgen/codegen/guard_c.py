"""The guard of the step in C: the checks of the state and the selection of the one returned.

In the symbolic step (:func:`nacgen.controller.step.build_step`) the guard selects each
state entry by arithmetic (CasADi's SX has no branches: ``if_else`` evaluates both
sides), which costs more than the rest of the guard. The generated
``NAME_controller_step`` runs the step split in two CasADi functions instead
(``ControllerStep.update`` and ``finish``) and does in C, between them, what the
symbolic step does by selection, with the same result bit for bit:

* the state intact (:func:`nacgen.controller.guard.state_intact`) and the updated
  state's 1-norm within :data:`~nacgen.limits.STATE_BOUND`
  (:func:`nacgen.controller.guard.norm_ok`): one pass of comparisons over each, the sums
  in the order of the symbolic ones (the generated C is ISO C99, so nothing is
  contracted or reassociated);
* one branch: the updated state, the incoming one (held, copied bit for bit as before),
  or the state at rest at the measurement (``NAME_initial_state``) after a reset;
  the symbolic selection adds ``0.0`` to each entry it passes (``-0.0`` comes out as
  ``+0.0``), and so does the C to the new and the reset state and to the entries the
  finish reads.

:func:`guard_values` renders the template placeholders of ``templates/controller.in.c``.
"""

from __future__ import annotations

from nacgen.codegen.precision import c_literal
from nacgen.controller import guard
from nacgen.controller.layout import Layout
from nacgen.controller.step import AUX, CHECKS, RETURNED


def _unrolled(body: str, start: int, size: int) -> list[str]:
    """``body`` (of ``i``) for each ``i`` in ``start .. start + size - 1``, in order: straight
    code, without a loop's counting (the sums stay in the symbolic order)."""
    return ["  " + body.replace("[i]", f"[{i}]") for i in range(start, start + size)]


def state_intact_body(layout: Layout, param_layout: Layout, precision: str, f: str) -> str:
    """The statements of ``state_intact(x, params, params_ok)``: 1 when the incoming state
    may be used (:func:`nacgen.controller.guard.state_intact`, the same sums in the same
    order)."""
    def lit(value: float) -> str:
        return c_literal(value, precision)

    slices = layout.slices()
    pidx = param_layout.slices()
    lines = [f"  {precision} linear = 0.0{f};", f"  {precision} ss_v = 0.0{f};",
             f"  {precision} ss_w = 0.0{f};", "  int measured = 1;"]
    for name, part in slices.items():
        size = part.stop - part.start
        if name in guard.MEASURED:
            lines += _unrolled(f"if (!(fabs{f}(x[i]) <= {lit(guard.INPUT_BOUND)})) "
                               "{ measured = 0; }", part.start, size)
        elif name not in guard.WEIGHTS:
            lines += _unrolled(f"linear += fabs{f}(x[i]);", part.start, size)
    for name, total in (("V", "ss_v"), ("W", "ss_w")):
        part = slices[name]
        lines += _unrolled(f"{total} += x[i] * x[i];", part.start, part.stop - part.start)
    bound2 = lit(guard.STATE_BOUND ** 2)
    slack = lit(guard.INTEGRITY_SLACK)
    v_b, w_b, mag = (f"(params[{pidx[n].start}] * {slack})"
                     for n in ("v_norm_bound", "w_norm_bound", "magnitude_limit"))
    lines += [
        f"  const {precision} v_bound = {v_b};",
        f"  const {precision} w_bound = {w_b};",
        "  int intact = 0;",
        f"  if ((linear <= {lit(guard.STATE_BOUND)}) && (measured != 0) && (ss_v <= {bound2})",
        f"      && (ss_w <= {bound2})) {{",
        "    /* in range; within the slack of the runtime bounds, unless those are invalid */",
        f"    if ((params_ok == 0.0{f}) || ((ss_v <= (v_bound * v_bound))",
        "        && (ss_w <= (w_bound * w_bound))",
        f"        && (fabs{f}(x[{slices['delta_c_hat'].start}]) <= {mag}))) {{",
        "      intact = 1;",
        "    }",
        "  }",
        "  return intact;"]
    return "\n".join(lines)


def guard_values(layout: Layout, param_layout: Layout, precision: str, f: str,
                 prefix: str) -> dict[str, str]:
    """Placeholders of ``templates/controller.in.c`` for the guard in C."""
    slices = layout.slices()
    macros = [f"#define {prefix}_AUX_{n.upper()} {AUX.index(n)}"
              for n in ("delta_c_unclipped", "params_ok", "inputs_ok")]
    macros += [f"#define {prefix}_NAUX {len(AUX)}", f"#define {prefix}_NCHECKS {len(CHECKS)}",
               f"#define {prefix}_NRETURNED {len(RETURNED)}"]
    returned = "\n".join(f"    returned[{i}] = state_next[{slices[n].start}] + 0.0{f};"
                         for i, n in enumerate(RETURNED))
    norm = [f"  {precision} norm = 0.0{f};",
            *_unrolled(f"norm += fabs{f}(x[i]);", 0, layout.size)]
    return {"guard_macros": "\n".join(macros), "norm_body": "\n".join(norm),
            "state_intact_body": state_intact_body(layout, param_layout, precision, f),
            "state_bound": c_literal(guard.STATE_BOUND, precision),
            "input_bound": c_literal(guard.INPUT_BOUND, precision),
            "command_bound": c_literal(guard.COMMAND_BOUND, precision),
            "returned_entries": returned}
