"""Timing of the controller step and the closed loop in every backend, in one run.

:func:`run_bench` measures, on the same inputs:

* one controller step per call from Python: the compiled C through ctypes,
  pure with copies in and out (``ctypes_step_us``) and with the state kept in
  the C buffers (``ctypes_advance_us``, :meth:`CompiledStep.advance`), the
  CasADi Function (``casadi_step_us``) and, when the design's model has a numpy
  twin, the numpy reference step (``numpy_step_us``, :mod:`nacgen.verify.numpy_step`;
  null otherwise, with ``numpy_absent`` saying why);
* many steps in C: ``NAME_step_loop`` over N steps (``c_loop_step_us``, per step)
  and ``NAME_step_batch`` of many controllers (``batch_step_us``, per controller);
* the instruction count: CasADi's ``Function.n_instructions()`` and, when
  valgrind is on PATH, the instructions executed per step under callgrind
  (a small C program running the step loop N1 and N2 times; the difference
  over N2 - N1 removes the start-up), with the floor it implies at one
  instruction per cycle at the clock read from ``/proc/cpuinfo``;
* whole closed-loop runs of the nominal scenario: Python loops over the three
  step backends, the C closed loop (one run per call) and the C closed loop
  batched (many runs per call).

Every time is the median of ``repeats`` timed repetitions after a warm-up,
by :func:`time.perf_counter`; within each repetition the backends run in
turn, so a change of machine load affects them alike. Nothing here asserts
on a time.
"""

from __future__ import annotations

import os
import platform
import re
import shutil
import statistics
import string
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from nacgen import pipeline
from nacgen.codegen.generate import c_sources
from nacgen.controller.step import BASE_PARAMS
from nacgen.errors import NacgenError
from nacgen.native.toolchain import STRICT_FLAGS, compile_c, compiler_version

#: Keys of :func:`run_bench` that hold one positive number each (when measured).
TIMING_KEYS = ("ctypes_step_us", "ctypes_advance_us", "c_loop_step_us", "casadi_step_us",
               "numpy_step_us", "batch_step_us", "batch_over_c_loop", "n_instructions",
               "c_closed_loop_ms")
#: Consecutive NAME_step_batch calls per timing (as the step loop runs many steps per call).
BATCH_CALLS = 20
#: Keys that are null when valgrind is not available.
CALLGRIND_KEYS = ("instructions_per_step", "floor_step_us", "c_loop_over_floor", "implied_ipc")
#: Backends of ``closed_loop_runs_per_s``.
CLOSED_LOOP_BACKENDS = ("python_compiled", "python_symbolic", "python_numpy", "c", "c_batched")

_PROGRAM = string.Template("""\
#include <stdio.h>
#include <stdlib.h>

#include "${name}_sim.h"

static const double state0[${P}_NX] = {${state}};
static const double params[${P}_NP] = {${params}};
static const double ybar[${P}_NYBAR + 1] = {${ybar}};

int main(int argc, char** argv) {
  double state[${P}_NX];
  double delta_c = 0.0;
  long long n = argc > 1 ? atoll(argv[1]) : 1;
  int i;
  for (i = 0; i < ${P}_NX; ++i) state[i] = state0[i];
  if (${name}_step_loop(n, state, ${y}, ybar, ${y_c}, params, &delta_c)) return 1;
  printf("%.17g\\n", delta_c);
  return 0;
}
""")


def _interleaved(jobs: dict, repeats: int, warmup: int = 1) -> dict:
    """Median wall time, in s per unit, of each job ``name -> (fn, units)``.

    The jobs are run in turn within each repetition (after ``warmup`` rounds),
    so a change of machine load affects all of them alike.
    """
    for _ in range(warmup):
        for fn, _units in jobs.values():
            fn()
    times: dict = {name: [] for name in jobs}
    for _ in range(repeats):
        for name, (fn, units) in jobs.items():
            start = time.perf_counter()
            fn()
            times[name].append((time.perf_counter() - start) / units)
    return {name: statistics.median(t) for name, t in times.items()}


def _cpuinfo() -> dict:
    """Model name and clock from /proc/cpuinfo (empty where unavailable)."""
    out: dict = {}
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return out
    model = re.search(r"^model name\s*:\s*(.+)$", text, re.M)
    mhz = re.findall(r"^cpu MHz\s*:\s*([0-9.]+)$", text, re.M)
    if model:
        out["cpu_model"] = model.group(1).strip()
    if mhz:
        out["cpu_mhz"] = float(mhz[0])
    return out


def _load_average() -> float | None:
    """The 1-minute load average (other processes competing for the cores), if known."""
    try:
        return os.getloadavg()[0]
    except (AttributeError, OSError):
        return None


def machine_info() -> dict:
    """CPU model, cores, clock, OS, Python, numpy, CasADi and compiler versions."""
    info = {"cpu_model": platform.processor() or platform.machine(), "cpu_mhz": None,
            "cpu_mhz_source": None, "logical_cores": os.cpu_count(),
            "platform": platform.platform(), "python": sys.version.split()[0],
            "numpy": np.__version__, "casadi": ca.__version__}
    cpu = _cpuinfo()
    info.update(cpu)
    if "cpu_mhz" in cpu:
        info["cpu_mhz_source"] = "/proc/cpuinfo 'cpu MHz' of the first processor"
    try:
        if hasattr(os, "sched_getaffinity"):
            info["usable_cores"] = len(os.sched_getaffinity(0))
        info["compiler"] = compiler_version()
    except NacgenError:  # machine info is best effort
        info.setdefault("compiler", None)
    return info


def sample_inputs(step, base_state: np.ndarray, n: int, seed: int = 5,
                  vary_flags: bool = False):
    """n controllers around ``base_state``: perturbed states, gains, limits, estimates.

    One row per controller: ``(states, y, ybar, y_c, params)`` in realistic ranges;
    with ``vary_flags`` the network and hedging flags are drawn too (0 or 1).
    """
    rng = np.random.default_rng(seed)
    states = np.tile(base_state, (n, 1))
    scale = {"x_rm": 0.3, "eta": 0.5, "E_hat": 0.5, "V": 0.3, "W": 1.0, "v_hist": 2.0,
             "y_hist": 0.3, "ybar_hist": 1.0, "delta_c_hat": 0.0,
             # the options' state (docs/extensions.md): the timers and counter left at rest
             "command_prev": 0.3, "hold_timer": 0.0, "q_sigma": 0.5, "q_delta": 1.0,
             "cl_mu": 1.0, "cl_delta": 1.0, "cl_count": 0.0}
    for name, s in step.state_layout.slices().items():
        states[:, s] += scale[name] * rng.uniform(-1, 1, (n, s.stop - s.start))
    params = np.tile(step.default_params, (n, 1))
    pl = step.param_layout.slices()
    if vary_flags:
        for flag in ("nn_enabled", "hedging_enabled"):
            params[:, pl[flag]] = rng.integers(0, 2, (n, 1))
    for name, lo, hi in (("gamma_v", 0, 1), ("gamma_w", 0, 1), ("k", 0, 0.1),
                         ("magnitude_limit", 0.02, 0.5), ("rate_limit", 0.5, 5.0)):
        params[:, pl[name]] = rng.uniform(lo, hi, (n, 1))
    for name in step.param_layout.names:
        if name not in BASE_PARAMS:  # the model's own estimates
            params[:, pl[name]] *= rng.uniform(0.5, 1.5, (n, 1))
    # the actuator estimate within 1.5 times the drawn limit: clamped or not, never corrupt
    limit = params[:, pl["magnitude_limit"]]
    states[:, step.state_layout.slices()["delta_c_hat"]] = limit * rng.uniform(-1.5, 1.5, (n, 1))
    n_ybar = step.function.numel_in(2)
    return (states, rng.uniform(-0.3, 0.3, n), rng.uniform(-1.0, 1.0, (n, n_ybar)),
            rng.uniform(-0.3, 0.3, n), params)


def _callgrind_total(program: Path, n: int, folder: Path) -> int:
    out = folder / f"callgrind.{n}.out"
    proc = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                           str(program), str(n)], capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"valgrind exited with {proc.returncode}: {proc.stderr[-300:]}")
    match = re.search(r"^(?:summary|totals):\s*(\d+)", out.read_text(), re.M)
    if not match:
        raise RuntimeError("no instruction total in the callgrind output")
    return int(match.group(1))


def callgrind_instructions(prepared, state, y, ybar, y_c, params, n1: int = 1000,
                           n2: int = 6000, generated: str | Path | None = None) -> dict:
    """Instructions per step of ``NAME_step_loop`` under callgrind, start-up removed.

    A small C program (the generated step and drivers, compiled with the
    library's flags minus ``-shared``) runs the loop n1 and n2 times;
    ``(I(n2) - I(n1)) / (n2 - n1)``, of the generated C in ``generated`` (default: the
    design's generated folder). Returns ``instructions_per_step`` (None with a ``reason``
    when valgrind is missing or fails).
    """
    if shutil.which("valgrind") is None:
        return {"instructions_per_step": None, "reason": "valgrind not on PATH"}
    name = prepared.spec.name
    gen = Path(generated) if generated is not None else pipeline.generated_dir(prepared)

    def numbers(values) -> str:
        return ", ".join(repr(float(v)) for v in values) or "0.0"

    source = _PROGRAM.substitute(name=name, P=name.upper(), y=repr(float(y)), y_c=repr(float(y_c)),
                                 state=numbers(state), params=numbers(params),
                                 ybar=numbers(np.atleast_1d(ybar)))
    try:
        with tempfile.TemporaryDirectory(prefix="nacgen-bench-") as tmp:
            folder = Path(tmp)
            (folder / "bench_main.c").write_text(source)
            program = folder / "bench_step_loop"
            flags = [f for f in STRICT_FLAGS if f != "-shared"]
            compile_c([folder / "bench_main.c", *(gen / f for f in c_sources(name))], program,
                      (*flags, f"-I{gen}"), "compiling the callgrind program")
            totals = {n: _callgrind_total(program, n, folder) for n in (n1, n2)}
        version = subprocess.run(["valgrind", "--version"], capture_output=True, text=True,
                                 check=False).stdout.strip()
    except (OSError, RuntimeError, NacgenError) as exc:
        return {"instructions_per_step": None, "reason": str(exc)}
    return {"instructions_per_step": (totals[n2] - totals[n1]) / (n2 - n1),
            "callgrind_totals": {str(k): v for k, v in totals.items()}, "valgrind": version,
            "reason": None}


def _closed_loop(prepared, backends: dict, drivers, duration: float, repeats: int,
                 batched_runs: int) -> dict:
    """Runs per second of the nominal scenario: loop only (History.wall_s) and end to end.

    Each repetition runs every backend once, in turn; medians over the repetitions.
    """
    scenario = prepared.scenario("nominal", duration=duration)
    warm = prepared.scenario("nominal", duration=min(duration, 1.0))
    runners = {k: pipeline.python_runner(prepared, b) for k, b in backends.items()}
    c_runner = pipeline.c_runner(prepared, drivers)
    runs = {**{k: (lambda r=r, sc=scenario: r.run([sc]), 1) for k, r in runners.items()},
            "c": (lambda sc=scenario: c_runner.run([sc]), 1),
            "c_batched": (lambda sc=scenario: c_runner.run([sc] * batched_runs), batched_runs)}
    for runner in (*runners.values(), c_runner):  # warm-up on a short run
        runner.run([warm])
    loop: dict = {k: [] for k in runs}
    whole: dict = {k: [] for k in runs}
    for _ in range(repeats):
        for key, (run, n_runs) in runs.items():
            start = time.perf_counter()
            histories = run()
            whole[key].append((time.perf_counter() - start) / n_runs)
            loop[key].append(histories[0].wall_s)  # the loop (or the C call), per run
    loop = {k: statistics.median(v) for k, v in loop.items()}
    whole = {k: statistics.median(v) for k, v in whole.items()}
    return {"closed_loop_runs_per_s": {k: 1.0 / loop[k] if k in loop else None
                                       for k in CLOSED_LOOP_BACKENDS},
            "closed_loop_end_to_end_runs_per_s": {k: 1.0 / whole[k] if k in whole else None
                                                  for k in CLOSED_LOOP_BACKENDS},
            "c_closed_loop_ms": 1e3 * loop["c"],
            "closed_loop_steps": scenario_steps(prepared, duration)}


def _ratio(a: float | None, b: float | None) -> float | None:
    return a / b if a is not None and b else None


def project_baselines(prepared) -> dict:
    """The numpy baseline: :class:`~nacgen.verify.numpy_step.ReferenceStep` of ``prepared``.

    ``{"numpy": step}``, or ``{"numpy_absent": why}`` when the design has none (a model
    not affine in u, or without a numpy twin): the report says why the figure is missing.
    """
    from nacgen.verify.numpy_step import ReferenceStep

    try:
        return {"numpy": ReferenceStep(prepared)}
    except NacgenError as exc:
        return {"numpy_absent": str(exc)}


def scenario_steps(prepared, duration: float) -> int:
    """Controller samples of a run of ``duration`` seconds."""
    return int(round(duration / prepared.spec.sample_time))


def run_bench(prepared, repeats: int = 5, calls: int = 2000, loop_steps: int = 20000,
              batch: int = 1000, duration: float = 20.0, closed_loop_repeats: int = 5,
              batched_runs: int = 50, callgrind: bool = True,
              baselines: dict | None = None, generated: str | Path | None = None) -> dict:
    """Time the step and the closed loop of ``prepared`` in every backend; one JSON-ready dict.

    Parameters
    ----------
    repeats : int
        Timed repetitions of each step measurement (the median is reported).
    calls : int
        Step calls from Python per repetition.
    loop_steps : int
        Steps of one ``NAME_step_loop`` call.
    batch : int
        Controllers of one ``NAME_step_batch`` call.
    duration : float
        Length of the nominal closed-loop run, s.
    closed_loop_repeats, batched_runs : int
        Repetitions of each closed-loop run; runs per batched C call.
    callgrind : bool
        Count instructions under valgrind (when on PATH).
    baselines : dict, optional
        Further step backends to time, by name; ``"numpy"`` is reported as
        ``numpy_step_us`` (see :func:`project_baselines`).
    generated : path, optional
        The generated folder of the compiled backends (default: the design's).
    """
    counts = {"repeats": repeats, "calls": calls, "loop_steps": loop_steps, "batch": batch,
              "closed_loop_repeats": closed_loop_repeats, "batched_runs": batched_runs}
    bad = [k for k, v in counts.items() if v < 1]
    if bad or not duration > 0:
        raise NacgenError(f"bench: {', '.join(bad) or 'duration'} must be positive")
    started = time.perf_counter()
    load_before = _load_average()
    compiled = pipeline.backend(prepared, "compiled", generated)
    symbolic = pipeline.backend(prepared, "symbolic")
    reference = (baselines or {}).get("numpy")
    drivers = pipeline.drivers(prepared, generated)
    inputs = _representative_inputs(prepared, drivers)
    others = {"casadi": symbolic, **({"numpy": reference} if reference else {})}
    medians = _interleaved(_step_jobs(prepared.step, compiled, others, drivers, inputs, calls,
                                      loop_steps, batch), repeats)
    result: dict = {"design": prepared.spec.name, "numpy_step_us": None,
                    **({"numpy_absent": baselines["numpy_absent"]}
                       if "numpy_absent" in (baselines or {}) else {})}
    result.update({key: 1e6 * t for key, t in medians.items()})
    result["batch_over_c_loop"] = result["batch_step_us"] / result["c_loop_step_us"]
    result["n_instructions"] = int(prepared.step.function.n_instructions())

    machine = machine_info()
    grind = (callgrind_instructions(prepared, *inputs, generated=generated) if callgrind
             else {"instructions_per_step": None, "reason": "callgrind=False"})
    result.update(_instruction_fields(result["c_loop_step_us"], grind, machine.get("cpu_mhz")))
    python_backends = {"python_compiled": compiled, "python_symbolic": symbolic,
                       **({"python_numpy": reference} if reference else {})}
    result.update(_closed_loop(prepared, python_backends, drivers, duration,
                               closed_loop_repeats, batched_runs))
    result["ratios"] = _ratios(result)
    result["agreement"] = _agreement(compiled, others, inputs)
    machine["load_average_1min"] = {"start": load_before, "end": _load_average()}
    result["machine"] = machine
    result["settings"] = {**counts, "duration_s": duration,
                          "statistic": "median, backends interleaved within each repeat",
                          "timer": "time.perf_counter"}
    result["bench_wall_s"] = time.perf_counter() - started
    return result


def _representative_inputs(prepared, drivers) -> tuple:
    """``(state, y, ybar, y_c, params)``: the state after 300 steps towards a command of 10
    in the output's unit shown, with y = 0.02 and ybar = 0.05 in model units."""
    step = prepared.step
    params = step.params()
    y, ybar = 0.02, np.full(step.function.numel_in(2), 0.05)
    y_c = float(prepared.output.model(10.0))
    state, _ = drivers.step_loop(300, step.initial_state(), y, ybar, y_c, params)
    return state, y, ybar, y_c, params


def _agreement(compiled, others: dict, inputs: tuple) -> dict:
    """The largest difference of each other backend's outputs from the compiled step's."""
    ref = compiled.step(*inputs)
    return {f"{k}_vs_ctypes_max_abs_diff": float(max(
        np.max(np.abs(out[0] - ref[0])), abs(out[1] - ref[1]), np.max(np.abs(out[2] - ref[2]))))
        for k, out in ((k, b.step(*inputs)) for k, b in others.items())}


def _step_jobs(step, compiled, others: dict, drivers, inputs: tuple, calls: int,
               loop_steps: int, batch: int) -> dict:
    """The timed jobs of the step, ``key -> (function, steps it runs)``."""
    state, y, ybar, y_c, params = inputs

    def calls_of(backend):
        def run():
            for _ in range(calls):
                backend.step(state, y, ybar, y_c, params)
        return run, calls

    def advances():
        compiled.reset(state)
        compiled.set_params(params)
        for _ in range(calls):
            compiled.advance(y, ybar, y_c)

    b_state, b_y, b_ybar, b_yc, b_params = sample_inputs(step, state, batch)
    b_out = drivers.step_batch(b_state, b_y, b_ybar, b_yc, b_params)  # buffers, reused

    def batches():
        for _ in range(BATCH_CALLS):
            drivers.step_batch(b_state, b_y, b_ybar, b_yc, b_params, out=b_out)
    return {
        "ctypes_step_us": calls_of(compiled),
        "ctypes_advance_us": (advances, calls),
        "casadi_step_us": calls_of(others["casadi"]),
        **({"numpy_step_us": calls_of(others["numpy"])} if "numpy" in others else {}),
        "c_loop_step_us": (lambda: drivers.step_loop(loop_steps, state, y, ybar, y_c, params),
                           loop_steps),
        "batch_step_us": (batches, batch * BATCH_CALLS),
    }


def _instruction_fields(c_loop_step_us: float, grind: dict, mhz: float | None) -> dict:
    """Instructions per step (callgrind), the floor they imply at one per cycle, the loop
    over that floor and the instructions per cycle it implies."""
    ips = grind["instructions_per_step"]
    floor = ips / mhz if ips is not None and mhz else None
    over = c_loop_step_us / floor if floor else None
    # instructions retired per cycle in the C loop, if the clock read is the one it ran at
    return {"instructions_per_step": ips, "floor_step_us": floor, "c_loop_over_floor": over,
            "implied_ipc": 1.0 / over if over else None, "callgrind": grind}


def _ratios(r: dict) -> dict:
    """The ratios of the report (``ratios`` in the JSON)."""
    runs = r["closed_loop_runs_per_s"]
    return {
        "casadi_over_ctypes": _ratio(r["casadi_step_us"], r["ctypes_step_us"]),
        "numpy_over_ctypes": _ratio(r["numpy_step_us"], r["ctypes_step_us"]),
        "casadi_over_ctypes_advance": _ratio(r["casadi_step_us"], r["ctypes_advance_us"]),
        "numpy_over_ctypes_advance": _ratio(r["numpy_step_us"], r["ctypes_advance_us"]),
        "ctypes_over_c_loop": _ratio(r["ctypes_step_us"], r["c_loop_step_us"]),
        "ctypes_advance_over_c_loop": _ratio(r["ctypes_advance_us"], r["c_loop_step_us"]),
        "c_loop_over_floor": r["c_loop_over_floor"],
        "batch_over_c_loop": r["batch_over_c_loop"],
        "c_closed_loop_over_python_numpy": _ratio(runs["c"], runs["python_numpy"]),
        "c_closed_loop_over_python_compiled": _ratio(runs["c"], runs["python_compiled"]),
        "c_batched_over_c": _ratio(runs["c_batched"], runs["c"]),
    }


def _fmt(value, digits: int = 4) -> str:
    return "n/a" if value is None else f"{value:.{digits}g}"


def format_report(result: dict) -> str:
    """A readable table of :func:`run_bench`'s result, with the ratios."""
    r, ratios, m = result, result["ratios"], result["machine"]
    runs, e2e = result["closed_loop_runs_per_s"], result["closed_loop_end_to_end_runs_per_s"]
    st, grind = result["settings"], result["callgrind"]

    def row(label: str, *values) -> str:
        return f"  {label:<44}" + "".join(f"{v:>14}" for v in values)

    lines = [
        f"nacgen bench: {r['design']} on {m.get('cpu_model')}, {m.get('logical_cores')} "
        f"logical cores, {_fmt(m.get('cpu_mhz'))} MHz ({m.get('cpu_mhz_source')})",
        "", row("controller step, same inputs", "us per step"),
        row("compiled C via ctypes, pure step()", _fmt(r["ctypes_step_us"])),
        row("compiled C via ctypes, state in C: advance()", _fmt(r["ctypes_advance_us"])),
        row("CasADi Function from Python", _fmt(r["casadi_step_us"])),
        row("numpy reference", _fmt(r["numpy_step_us"])),
        *([f"    ({r['numpy_absent']})"] if r.get("numpy_absent") else []),
        row(f"C step loop, {st['loop_steps']} steps per call", _fmt(r["c_loop_step_us"])),
        row(f"C step batch, {st['batch']} controllers per call", _fmt(r["batch_step_us"])),
        row("floor: callgrind instructions / clock", _fmt(r["floor_step_us"])),
        "", row("instructions", "per step"),
        row("CasADi Function.n_instructions()", str(r["n_instructions"])),
        row("executed, callgrind (loop difference)", _fmt(r["instructions_per_step"], 6)),
    ]
    if grind.get("reason"):
        lines.append(f"  ({grind['reason']})")
    lines += [
        "", row("ratios", ""),
        row("casadi / ctypes step()", _fmt(ratios["casadi_over_ctypes"], 3)),
        row("numpy / ctypes step()", _fmt(ratios["numpy_over_ctypes"], 3)),
        row("casadi / ctypes advance()", _fmt(ratios["casadi_over_ctypes_advance"], 3)),
        row("numpy / ctypes advance()", _fmt(ratios["numpy_over_ctypes_advance"], 3)),
        row("ctypes / C loop", _fmt(ratios["ctypes_over_c_loop"], 3)),
        row("ctypes advance() / C loop", _fmt(ratios["ctypes_advance_over_c_loop"], 3)),
        row("C loop / instruction floor", _fmt(ratios["c_loop_over_floor"], 3)),
        row("  (implied instructions per cycle)", _fmt(r["implied_ipc"], 3)),
        row("batch / C loop", _fmt(ratios["batch_over_c_loop"], 3)),
        row("C closed loop / numpy Python loop (runs/s)",
            _fmt(ratios["c_closed_loop_over_python_numpy"], 3)),
        "", row(f"closed loop, nominal {st['duration_s']:g} s ({r['closed_loop_steps']} steps)",
                "runs/s loop", "end to end"),
    ]
    for key in CLOSED_LOOP_BACKENDS:
        lines.append(row(key, _fmt(runs[key]), _fmt(e2e[key])))
    lines += [row("one C run, ms", _fmt(r["c_closed_loop_ms"])), "",
              f"medians of {st['repeats']} repeats (closed loop: {st['closed_loop_repeats']}); "
              f"bench wall time {r['bench_wall_s']:.1f} s; 1-min load average "
              f"{_fmt(m['load_average_1min']['start'], 3)} at start, "
              f"{_fmt(m['load_average_1min']['end'], 3)} at end "
              f"({m.get('usable_cores')} usable cores)"]
    return "\n".join(lines)
