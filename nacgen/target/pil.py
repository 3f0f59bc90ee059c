"""Processor-in-the-loop: a host closed-loop run's step inputs replayed on the target.

* :func:`record` runs a scenario in the Python loop over the host build of the
  precision, logging every step's inputs (y, ybar, y_c; the initial state and the
  runtime parameters) and outputs (state_next, delta_c, diag);
* :func:`pil_source` writes the replay program (``templates/pil_main.in.c``): the
  inputs as exact hexadecimal constants, ``NAME_controller_step`` once per sample with
  the state fed back, every output printed as the hex of its IEEE bits;
* :func:`parse_output` reads what the target printed under QEMU, :func:`compare`
  sets it against the host's outputs.

Why the target and the host need not agree to the bit: the step's only operation that
is not correctly rounded IEEE arithmetic is the C library's ``exp`` (``sqrt`` is
correctly rounded on both sides). newlib's Cortex-M4F ``expf``/``exp`` (fdlibm) and
glibc's differ by one unit in the last place on some arguments (a trace of every call
during the prototyping of this module found the first on the committed r = 3 design's nominal run at
``expf(-0.15067841)``: newlib 0.86012423, glibc 0.86012429, the nearest float), and the
adaptive weights carry that bit to every later sample. The bit-exact mode (``exact``)
links the same portable exp (``templates/portable_exp.in.c``) on both sides with
``-Wl,--wrap``: then any difference at all fails.

The tolerance (:func:`tolerances`), per output entry ``i`` (delta_c, each diagnostic,
each state entry) and sample ``k``::

    |target_i(k) - host_i(k)| <= atol_i + rtol |host_i(k)|,
    rtol = rho eps,  atol_i = rho eps S_i,  rho = PIL_ULPS sqrt(N),

with eps the precision's machine epsilon and N the samples replayed. Its derivation:

* every operation but exp is correctly rounded on both sides, so the two builds differ
  only by what exp's results differ (at most :data:`PIL_ULPS` ulps: each libm is within
  one ulp of the exact value) and what the state carries on from earlier samples;
* the number of operations between an exp and an output is not known (so no ``n eps``
  bound of a chain of roundings); what is known is each output's sensitivity to its
  operands: ``S_i`` (:func:`operand_scales`) is, over the run, the largest first-order
  change of output i when every input of the sample (the incoming state, y, ybar, y_c)
  moves by one relative unit, ``sum_j |d out_i / d in_j| |in_j| + |out_i|`` (CasADi's
  exact Jacobian of the step at the recorded inputs). A difference of a few ulps in the
  operands moves an output by a few eps S_i, however small the output itself: a
  diagnostic that is almost always 0 (the hedge, a difference of two pseudo-controls) is
  judged against the pseudo-controls it is computed from, not its own near-zero range;
* differences of earlier samples stay in the state; summed over N samples of independent
  sign they grow as sqrt(N) (a random walk), hence ``rho = PIL_ULPS sqrt(N)`` (89 for
  a 2000-sample run; measured on the committed designs' default runs at most 1.1 eps S,
  2.0 with the r = 3 design's magnitude limit just below its nominal peak, and 60 over
  its 12,000 saturated samples of ``hold-infeasible``, whose rho is 219).

The status word is compared exactly (a flag is a decision, not a rounding). A changed
constant in the target build moves the outputs by its relative change times their
sensitivity, orders of magnitude above ``rho eps`` (tested with one perturbed literal).
"""

from __future__ import annotations

import math
import re
import string
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import casadi as ca
import numpy as np

from nacgen import pipeline
from nacgen.codegen import interface
from nacgen.codegen.generate import banner
from nacgen.codegen.precision import c_literal, template_values
from nacgen.controller.step import DIAGNOSTICS
from nacgen.errors import BuildError, NacgenError
from nacgen.native.loader import REAL_DTYPES

#: Units in the last place two faithful exps (each within one ulp of the exact value) may
#: differ by: what one sample may add to the difference of the two builds (module docstring).
PIL_ULPS = 2.0
#: The outputs compared.
OUTPUTS = ("delta_c", "diag", "state")


@dataclass(frozen=True)
class Recording:
    """A closed-loop run's step inputs and the host's outputs, one row per sample."""

    state0: np.ndarray  # (NX,)
    params: np.ndarray  # (NP,)
    y: np.ndarray  # (N,)
    ybar: np.ndarray  # (N, NYBAR)
    y_c: np.ndarray  # (N,)
    delta_c: np.ndarray  # (N,)
    diag: np.ndarray  # (N, NDIAG)
    state: np.ndarray  # (N, NX): the state after each sample

    @property
    def samples(self) -> int:
        """Number of samples."""
        return int(self.y.size)

    def output(self, name: str) -> np.ndarray:
        """One of :data:`OUTPUTS`, samples in rows."""
        return np.reshape(getattr(self, name), (self.samples, -1))


class _Recorder:
    """A backend that logs every ``step`` call of the backend it forwards to."""

    def __init__(self, inner):
        self.inner, self.name = inner, inner.name
        self.calls: list[tuple] = []

    def step(self, state, y, ybar, y_c, params):
        out = self.inner.step(state, y, ybar, y_c, params)
        self.calls.append((np.array(state, dtype=float), float(y), np.array(ybar, dtype=float),
                           float(y_c), np.array(params, dtype=float), *out))
        return out


def record(prepared, backend, scenario) -> Recording:
    """Record the step's inputs and outputs over ``scenario`` in the Python loop.

    Raises
    ------
    NacgenError
        The runtime parameters change during the run (the replay holds one set).
    """
    recorder = _Recorder(backend)
    pipeline.simulate(prepared, scenario, recorder)
    calls = recorder.calls
    params = calls[0][4]
    if any(not np.array_equal(c[4], params) for c in calls):
        raise NacgenError(f"scenario {scenario.name!r} changes the runtime parameters during "
                          f"the run: the PIL replay holds one set")
    column = [np.array([c[i] for c in calls]) for i in range(len(calls[0]))]
    nybar = prepared.step.function.numel_in(2)
    return Recording(state0=calls[0][0], params=params, y=column[1],
                     ybar=column[2].reshape(len(calls), nybar), y_c=column[3],
                     state=column[5], delta_c=column[6], diag=column[7])


def _template(name: str) -> str:
    return (resources.files("nacgen.target") / "templates" / name).read_text(encoding="utf-8")


def _hex_constants(values, precision: str, per_line: int = 4) -> str:
    """Exact C constants of ``values`` (hexadecimal; rounded to float first for float)."""
    flat = np.ravel(np.asarray(values, dtype=float))
    if not np.all(np.isfinite(flat)):
        raise NacgenError("the recording holds a non-finite value: the PIL replays finite runs")
    if precision == "float":
        items = [float(v).hex() + "f" for v in flat.astype(np.float32).astype(float)]
    else:
        items = [float(v).hex() for v in flat]
    items = items or ["0"]
    return ",\n  ".join(", ".join(items[i:i + per_line]) for i in range(0, len(items), per_line))


def pil_source(design_name: str, rec: Recording, precision: str, scenario: str) -> str:
    """The replay program of ``rec`` through ``NAME_controller_step``."""
    nybar = rec.ybar.shape[1]
    ybar = rec.ybar if nybar else np.zeros((rec.samples, 1))
    values = {**template_values(precision), "name": design_name,
              "P": interface.prefix(design_name), "n": rec.samples, "scenario": scenario,
              "nybar_rows": max(nybar, 1), "hex_digits": 8 if precision == "float" else 16,
              "bits": "uint32_t" if precision == "float" else "uint64_t",
              "state0": _hex_constants(rec.state0, precision),
              "params": _hex_constants(rec.params, precision),
              "y": _hex_constants(rec.y, precision), "ybar": _hex_constants(ybar, precision),
              "y_c": _hex_constants(rec.y_c, precision)}
    return string.Template(_template("pil_main.in.c")).substitute(
        values, banner=banner("nacgen.target's template pil_main.in.c"))


def firmware_source(design_name: str, params: np.ndarray, precision: str) -> str:
    """The firmware-like main of the size and stack figures (``firmware_main.in.c``)."""
    values = {**template_values(precision), "name": design_name,
              "P": interface.prefix(design_name),
              "params": ", ".join(c_literal(v, precision) for v in params)}
    return string.Template(_template("firmware_main.in.c")).substitute(
        values, banner=banner("nacgen.target's template firmware_main.in.c"))


def portable_exp_source(precision: str) -> str:
    """The portable exp of the bit-exact mode, in ``precision`` (``portable_exp.in.c``)."""
    single = precision == "float"

    def literal(value: float) -> str:
        return c_literal(value, precision)

    terms = 8 if single else 14  # Taylor terms: remainder below 0.1 ulp on |r| <= ln2/2
    values = {**template_values(precision), "F": "F" if single else "",
              "bits": "uint32_t" if single else "uint64_t", "bias": 127 if single else 1023,
              "mantissa": 23 if single else 52,
              "coefficients": ", ".join(literal(1.0 / math.factorial(n)) for n in range(terms)),
              "high": literal(88.72 if single else 709.78),
              "low": literal(-103.97 if single else -745.13),
              "log2e": literal(1.0 / math.log(2.0)),
              "ln2_high": literal(0.693145751953125 if single else 6.93147180369123816490e-01),
              "ln2_low": literal(1.428606765330187e-06 if single
                                 else 1.90821492927058770002e-10)}
    return string.Template(_template("portable_exp.in.c")).substitute(
        values, banner=banner("nacgen.target's template portable_exp.in.c"))


def exp_symbol(precision: str) -> str:
    """The C library's exp of ``precision``: ``expf`` or ``exp``."""
    return "expf" if precision == "float" else "exp"


@dataclass(frozen=True)
class PilRun:
    """What the target printed, decoded: outputs in the precision's dtype, samples in rows."""

    delta_c: np.ndarray  # (N, 1)
    diag: np.ndarray  # (N, NDIAG)
    state: np.ndarray  # (N, NX)
    ticks: tuple[int, int, int]  # sum, min, max of SysTick ticks per step
    calibration: tuple[int, int]  # instructions, ticks of the calibration loop
    stack_bytes: int | None  # the most the step used (None: beyond the probe)

    @property
    def samples(self) -> int:
        """Number of samples."""
        return int(self.delta_c.shape[0])

    def output(self, name: str) -> np.ndarray:
        """One of :data:`OUTPUTS`."""
        return getattr(self, name)


_HEADER = re.compile(r"^pil (\d+) (\d+) (\d+) (\d+)$", re.MULTILINE)


def parse_output(text: str) -> PilRun:
    """Decode the replay program's output.

    Raises
    ------
    BuildError
        The output is incomplete (no header, a missing sample, no ``end``) or reports
        an error of the step.
    """
    header = _HEADER.search(text)
    lines = text.splitlines()
    if header is None or not lines or lines[-1] != "end":
        error = next((ln for ln in lines if ln.startswith("error")), "")
        raise BuildError(f"PIL output incomplete ({error or 'no header or no end line'}): the "
                         f"image did not run to its end")
    n, nx, ndiag, real_bytes = (int(v) for v in header.groups())
    utype, dtype = (np.uint32, np.float32) if real_bytes == 4 else (np.uint64, np.float64)
    outputs = np.zeros((n, 1 + ndiag), dtype=utype)
    state = np.zeros((n, nx), dtype=utype)
    seen_o, seen_x, extra = set(), 0, {}
    for ln in lines:
        tag, *fields = ln.split()
        if tag == "o":
            k = int(fields[0])
            outputs[k] = [int(v, 16) for v in fields[1:]]
            seen_o.add(k)
        elif tag == "x":
            k, i = int(fields[0]), int(fields[1])
            words = [int(v, 16) for v in fields[2:]]
            state[k, i:i + len(words)] = words
            seen_x += len(words)
        elif tag in ("ticks", "calib", "stack"):
            extra[tag] = tuple(int(v) for v in fields)
    if len(seen_o) != n or seen_x != n * nx or set(extra) != {"ticks", "calib", "stack"}:
        raise BuildError(f"PIL output incomplete: {len(seen_o)} of {n} samples, {seen_x} of "
                         f"{n * nx} state entries")
    values = outputs.view(dtype)
    stack = extra["stack"][0]
    return PilRun(values[:, :1], values[:, 1:], state.view(dtype), extra["ticks"],
                  extra["calib"], None if stack == 0xFFFFFFFF else stack)


def entry_names(state_layout, diagnostics: tuple[str, ...] = DIAGNOSTICS) -> list[str]:
    """Names of the compared entries, in the order of :meth:`Recording.entries`:
    ``delta_c``, ``diag <name>`` of each diagnostic, ``state <segment>[i]`` of each state
    entry (``state W[3]``)."""
    return (["delta_c"] + [f"diag {name}" for name in diagnostics]
            + [f"state {segment}[{i}]" for segment, n in state_layout.entries
               for i in range(n)])


def entries(outputs) -> np.ndarray:
    """``delta_c``, ``diag`` and ``state`` of a :class:`Recording` or :class:`PilRun` side by
    side: samples in rows, the entries of :func:`entry_names` in columns."""
    return np.hstack([outputs.output(name) for name in OUTPUTS])


def operand_scales(function, rec: Recording) -> np.ndarray:
    """``S_i``: over the run, the largest ``sum_j |d out_i / d in_j| |in_j| + |out_i|`` of
    every entry (module docstring), at the recorded inputs, in model units.

    ``in`` are the sample's incoming state (``state0``, then the state after the sample
    before), y, ybar and y_c; ``out`` the entries of :func:`entries`. A sample where the
    Jacobian is not finite (a norm's derivative at exactly zero) does not count; the
    entry's own largest ``|host value|`` is the least its scale can be.
    """
    x = ca.SX.sym("x", function.size1_in(0))
    y, y_c = ca.SX.sym("y"), ca.SX.sym("y_c")
    ybar, params = ca.SX.sym("ybar", function.size1_in(2)), ca.SX.sym("p", function.size1_in(4))
    state_next, delta_c, diag = function(x, y, ybar, y_c, params)
    out, inputs = ca.vertcat(delta_c, diag, state_next), ca.vertcat(x, y, ybar, y_c)
    scale = ca.mtimes(ca.fabs(ca.jacobian(out, inputs)), ca.fabs(inputs)) + ca.fabs(out)
    batch = ca.Function("pil_scale", [x, y, ybar, y_c, params], [scale]).map(rec.samples)
    incoming = np.vstack([rec.state0[None, :], rec.state[:-1]])
    values = np.array(batch(incoming.T, rec.y[None, :], rec.ybar.T, rec.y_c[None, :],
                            np.repeat(rec.params[:, None], rec.samples, axis=1))).T
    values = np.where(np.isfinite(values), values, 0.0)
    return np.maximum(np.max(values, axis=0), np.max(np.abs(entries(rec)), axis=0))


def tolerance_ulps(samples: int) -> float:
    """``rho = PIL_ULPS sqrt(N)``: the tolerance in eps of each entry's scale (docstring)."""
    return PIL_ULPS * math.sqrt(samples)


@dataclass(frozen=True)
class Mismatch:
    """One entry at one sample: the two values, their difference and its tolerance."""

    entry: str
    sample: int
    target: float
    host: float
    diff: float
    tolerance: float
    scale: float
    eps_of_scale: float
    precision: str

    def to_record(self) -> dict:
        """JSON-ready."""
        return dict(vars(self))


def describe(mismatch: dict, sample_time: float | None = None) -> str:
    """A :class:`Mismatch` record in words: ``state W[3] at sample 148 (t = 1.48 s): target
    0.12345679, host 0.12345678, |diff| 7.5e-09 > tolerance 3.7e-10 (...)``."""
    digits = 9 if mismatch["precision"] == "float" else 17
    at = f" (t = {mismatch['sample'] * sample_time:.6g} s)" if sample_time else ""
    return (f"{mismatch['entry']} at sample {mismatch['sample']}{at}: target "
            f"{mismatch['target']:.{digits}g}, host {mismatch['host']:.{digits}g}, |diff| "
            f"{mismatch['diff']:.3g} against a tolerance of {mismatch['tolerance']:.3g} "
            f"({mismatch['eps_of_scale']:.3g} eps of the entry's scale {mismatch['scale']:.3g})")


def compare(run: PilRun, rec: Recording, precision: str, scales: np.ndarray,
            names: list[str]) -> dict:
    """The target's outputs against the host's, entry by entry, within :func:`tolerance_ulps`
    eps of each entry's scale (``scales``, :func:`operand_scales`; ``names``,
    :func:`entry_names`); the status word exactly.

    Returns per output the largest absolute difference and the largest in eps of the
    entries' scales, bit identity, the first differing sample, ``within_tolerance`` and
    ``first_beyond`` (the first sample where an entry is beyond its tolerance, that
    entry: a :meth:`Mismatch.to_record`, or None) and ``worst`` (the largest difference
    relative to its tolerance) and ``first_difference`` (the first sample that is not bit for
    bit, its largest difference).

    Raises
    ------
    BuildError
        The two are not of the same run (samples or sizes differ).
    """
    dtype = REAL_DTYPES[precision]
    eps = float(np.finfo(dtype).eps)
    for name in OUTPUTS:
        if run.output(name).shape != rec.output(name).shape:
            raise BuildError(f"PIL: target {name} is {run.output(name).shape}, host "
                             f"{rec.output(name).shape}")
    target, host = entries(run), entries(rec).astype(dtype)
    bits = f"u{dtype.itemsize}"
    same = target.view(bits) == host.view(bits)
    with np.errstate(invalid="ignore", over="ignore"):
        diff = np.where(same, 0.0, np.abs(target.astype(float) - host.astype(float)))
    diff = np.where(np.isnan(diff), np.inf, diff)  # a NaN of one side is beyond any tolerance
    rho = tolerance_ulps(rec.samples)
    exact = np.array([name == "diag status" for name in names])
    tolerance = np.where(exact, 0.0, rho * eps * (scales[None, :] + np.abs(host.astype(float))))
    with np.errstate(divide="ignore", invalid="ignore"):
        of_scale = np.where(diff > 0, diff / (eps * scales[None, :]), 0.0)
        over = np.where(diff > 0, diff / tolerance, 0.0)
    own = eps * np.max(np.abs(host.astype(float)), axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        of_range = np.where(diff > 0, diff / own[None, :], 0.0)
    columns = np.cumsum([0] + [rec.output(name).shape[1] for name in OUTPUTS])

    def mismatch(k: int, i: int) -> dict:
        return Mismatch(names[i], k, float(target[k, i]), float(host[k, i]),
                        float(diff[k, i]), float(tolerance[k, i]), float(scales[i]),
                        float(of_scale[k, i]), precision).to_record()

    beyond = diff > tolerance
    first_k = np.flatnonzero(np.any(beyond, axis=1))
    first = None
    if first_k.size:
        k = int(first_k[0])
        first = mismatch(k, int(np.argmax(over[k])))
    worst_k, worst_i = np.unravel_index(int(np.argmax(over)), over.shape)
    differing = np.flatnonzero(~np.all(same, axis=1))
    section = {name: slice(columns[j], columns[j + 1]) for j, name in enumerate(OUTPUTS)}
    return {
        "max_abs_diff": {n: float(np.max(diff[:, c], initial=0.0)) for n, c in section.items()},
        "max_eps_of_scale": {n: float(np.max(of_scale[:, c], initial=0.0))
                             for n, c in section.items()},
        "max_eps_of_range": {n: float(np.max(of_range[:, c], initial=0.0))
                             for n, c in section.items()},
        "tolerance_eps": rho, "within_tolerance": first is None,
        "entries_beyond": int(np.count_nonzero(np.any(beyond, axis=0))),
        "samples_beyond": int(first_k.size), "first_beyond": first,
        "worst": mismatch(int(worst_k), int(worst_i)) if differing.size else None,
        "first_difference": (mismatch(int(differing[0]), int(np.argmax(diff[differing[0]])))
                             if differing.size else None),
        "bit_identical": not differing.size, "differing_samples": int(differing.size),
        "first_differing_sample": int(differing[0]) if differing.size else None,
    }


def instructions_per_step(run: PilRun) -> tuple[dict | None, str]:
    """Instructions per step from the SysTick ticks (QEMU ``-icount shift=0``), with the
    calibration loop's instructions per tick; None and the reason when not measurable."""
    instructions, ticks = run.calibration
    if ticks == 0:
        return None, "SysTick did not count during the calibration loop (QEMU without -icount?)"
    per_tick = instructions / ticks
    total, low, high = run.ticks
    return ({"mean": round(total / run.samples * per_tick), "min": round(low * per_tick),
             "max": round(high * per_tick), "instructions_per_tick": per_tick},
            f"SysTick ticks per call under QEMU -icount shift=0, {per_tick:g} instructions per "
            f"tick (the resolution); instructions, not cycles")


def qemu_command(elf: Path, machine: str) -> list[str]:
    """QEMU running ``elf`` on ``machine`` with semihosting, one instruction per ns."""
    return ["qemu-system-arm", "-M", machine, "-icount", "shift=0", "-nographic",
            "-monitor", "none", "-serial", "none", "-semihosting-config",
            "enable=on,target=native", "-kernel", str(elf)]
