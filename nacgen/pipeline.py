"""The staged pipeline behind every command, as a Python API.

design file -> plant and model -> linear design -> symbolic step -> generated C
-> compiled library -> closed-loop simulation::

    from nacgen import pipeline

    design = pipeline.prepare("design/my_plant.toml")
    pipeline.generate(design)                       # generated/my_plant/
    controller = pipeline.backend(design, "compiled")
    history, summary = pipeline.simulate(design, design.scenario("nominal"), controller)

Each stage takes what it needs (a spec, a plant, a step); :class:`PreparedDesign`
only holds the stages' results together for the functions below.

The precision of the generated C is the design file's (``[codegen] precision``,
double by default); ``generate``, ``check``, ``backend`` and ``drivers`` take a
``precision`` that overrides it. The symbolic step is always double.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import importlib.util
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

import numpy as np

from nacgen import codegen, compat, preparation
from nacgen.choices import BACKENDS as BACKENDS  # noqa: F401  (re-exported)
from nacgen.choices import check_kind
from nacgen.codegen.generate import GenerationInputs
from nacgen.controller import checks, inversion
from nacgen.controller.step import ControllerStep, build_step
from nacgen.design import run_quantities
from nacgen.design.linear import LinearDesign, linear_design
from nacgen.design.spec import DesignSpec, closest, load_design
from nacgen.errors import DesignCheckError, DesignFileError, GenerationError, NacgenError
from nacgen.fileio import scratch
from nacgen.native.backends import CompiledStep, make_backend
from nacgen.native.drivers import CompiledDrivers
from nacgen.plant import checks as plant_checks
from nacgen.plant.checks import InputMap
from nacgen.plant.discrete import delay_substeps
from nacgen.plant.model import ApproximateModel, Plant, Signal, relative_degree
from nacgen.simulation.batch import CRunner
from nacgen.simulation.closed_loop import PythonRunner
from nacgen.simulation.feasibility import dc_reach
from nacgen.simulation.health import Reach
from nacgen.simulation.history import History
from nacgen.simulation.metrics import metrics
from nacgen.simulation.operation import Sizing, operating_scenarios, sizing
from nacgen.simulation.scenarios import Scenario, get_scenario, library
from nacgen.simulation.setup import run_setup

#: Backends of the controller step: the generated C through ctypes, or CasADi's VM.
BackendKind = Literal["compiled", "symbolic"]


@dataclass(frozen=True)
class PreparedDesign:
    """Everything derived from one design file, ready for generation and simulation."""

    spec: DesignSpec
    plant: Plant
    model: ApproximateModel
    linear: LinearDesign
    step: ControllerStep
    source: Path
    scenarios: dict[str, Scenario]
    output: Signal
    input_map: InputMap | None = None  # the model's pseudo-control over u (non-affine models)
    sizing: Sizing | None = None  # what the classes of operation were sized from

    def scenario(self, name: str, nn: bool = True, duration: float | None = None) -> Scenario:
        """The design's scenario ``name`` (network off if ``nn`` is False)."""
        return get_scenario(self.scenarios, name, nn=nn, duration=duration)

    @functools.cached_property
    def reach(self) -> Reach:
        """What the true plant can hold and how fast the reference settles (the latch-up
        reason of a run's health, :func:`nacgen.simulation.health.latch_up`)."""
        limits = {self.spec.actuator.magnitude_limit} | {
            float(s.actuator[0]) for s in self.scenarios.values() if s.actuator is not None}
        return Reach({m: dc_reach(self.plant, m) for m in sorted(limits)},
                     self.linear.reference_model.settling_time)

    @property
    def precision(self) -> str:
        """The precision of the design's generated C (``[codegen] precision``)."""
        return self.spec.codegen.precision

    @property
    def generation_inputs(self) -> GenerationInputs:
        """What code generation needs of this design (in the design's precision)."""
        nominal = self.scenarios["nominal"]
        t = np.arange(int(round(nominal.duration / self.spec.sample_time))) \
            * self.spec.sample_time
        command = float(np.max(np.abs(nominal.command.sample(t, self.output)), initial=0.0))
        return GenerationInputs(self.spec, self.plant, self.linear, self.step, self.output,
                                command, self.precision)


@functools.lru_cache(maxsize=32)
def _load_file(path: Path, mtime_ns: int):
    """A plant module given by file, loaded once per version of the file."""
    spec = importlib.util.spec_from_file_location(f"nacgen_user_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _describe(exc: BaseException) -> str:
    """``Type: message`` of a user module's exception, with its line for a syntax error."""
    if isinstance(exc, SyntaxError):
        return f"SyntaxError at line {exc.lineno}: {exc.msg}"
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def _module(reference: str, module_name: str, base: Path):
    moved = compat.moved_reference(reference)
    if moved is not None:
        path, _ = moved
    elif module_name.endswith(".py"):
        path = (base / module_name).resolve()
        if not path.is_file():
            raise DesignFileError(f"reference {reference!r}: no file {module_name} beside the "
                                  f"design file ({base})")
    else:
        try:
            return importlib.import_module(module_name)
        except Exception as exc:  # noqa: BLE001 - user code: any error is the user's
            raise DesignFileError(f"reference {reference!r}: cannot import {module_name} "
                                  f"({_describe(exc)}); a file is written 'name.py:attr'"
                                  ) from exc
    try:
        return _load_file(path, path.stat().st_mtime_ns)
    except Exception as exc:  # noqa: BLE001 - user code: any error is the user's
        raise DesignFileError(f"plant module {path.name} failed to load: {_describe(exc)} "
                              f"(NACGEN_DEBUG=1 or --debug shows the traceback)") from exc


def resolve(reference: str, base: Path):
    """The object named by ``"package.module:attr"`` or ``"file.py:attr"`` (relative to base).

    Raises
    ------
    DesignFileError
        A malformed reference, a missing file or attribute, or a module that does
        not import (its exception is the ``__cause__``).
    """
    module_name, sep, attr = reference.partition(":")
    if not sep or not attr or not module_name:
        raise DesignFileError(f"reference {reference!r} is not of the form 'module:function' "
                              "or 'file.py:function'")
    moved = compat.moved_reference(reference)
    attr = moved[1] if moved is not None else attr
    module = _module(reference, module_name, base)
    try:
        return getattr(module, attr)
    except AttributeError:
        raise DesignFileError(f"reference {reference!r}: {module_name} has no attribute "
                              f"{attr!r}") from None


def call_user(reference: str, base: Path, expected: type):
    """Call the user function named by ``reference``; its result must be an ``expected``.

    Raises
    ------
    DesignFileError
        The function raises (its exception is the ``__cause__``) or returns
        something else.
    """
    fn = resolve(reference, base)
    try:
        result = fn()
    except Exception as exc:  # noqa: BLE001 - user code: any error is the user's
        raise DesignFileError(f"{reference}() raised {_describe(exc)} (NACGEN_DEBUG=1 or "
                              f"--debug shows the traceback)") from exc
    if not isinstance(result, expected):
        kinds = expected if isinstance(expected, tuple) else (expected,)
        name = " or ".join(k.__name__ for k in kinds)
        raise DesignFileError(f"{reference}() returned {type(result).__name__}, expected "
                              f"{name}")
    return result


def check_plant(spec: DesignSpec, plant: Plant) -> None:
    """Plant facts the design relies on: the declared relative degree and n1 >= n."""
    r = relative_degree(plant)
    if r != spec.relative_degree:
        raise DesignCheckError(f"plant '{plant.name}' has relative degree {r}, "
                               f"the design declares relative_degree = {spec.relative_degree}; "
                               "dynamics the controller does not know (an unmodelled actuator, "
                               "a delay) belong in the design file's [true_plant] section "
                               "(actuator_bandwidth, actuator_damping, input_delay), not in "
                               "the plant module, and do not count")
    if spec.network.n1 < plant.n:
        raise DesignCheckError(f"network.n1 = {spec.network.n1} is below the plant order "
                               f"n = {plant.n} (8)")


def operation_sizing(design: PreparedDesign) -> Sizing:
    """What the classes of operation are sized from (:func:`nacgen.simulation.operation.sizing`):
    the true plant, the loop's critical crossover (the linear loop of the nominal run with the
    network off, :func:`nacgen.margins.loop.critical_crossover`) and the nominal run's
    unmodelled actuator."""
    from nacgen.margins.loop import critical_crossover  # the analysis, only when sizing

    nominal = design.scenarios["nominal"]
    run = run_setup(design.spec, design.plant, design.step, nominal)
    actuator = ((run.actuator_bandwidth, run.actuator_damping) if run.actuator_bandwidth > 0
                else None)
    return sizing(design.spec, design.plant, design.linear.reference_model,
                  critical_crossover(design, run), actuator)


#: The design-file sections :func:`operation_sizing` does not read: the weight laws (27)
#: act only through the network, which its linear loop leaves off, and ``[tune]`` is no
#: part of the design.
SIZING_FREE = ("adaptation", "tune")


def same_sizing(spec: DesignSpec, other: DesignSpec) -> bool:
    """Whether ``spec`` and ``other`` differ at most in :data:`SIZING_FREE` sections (and
    their names): the classes of operation of one are sized as the other's."""
    free = {name: getattr(other, name) for name in SIZING_FREE}
    return replace(spec, name=other.name, **free) == other


def with_operation(spec: DesignSpec, plant: Plant, lin, scenarios: dict[str, Scenario],
                   size: Sizing | None = None) -> dict[str, Scenario]:
    """The library with the scenario classes of operation (:mod:`nacgen.simulation.operation`).

    Raises
    ------
    NacgenError
        A scenario of the library has the name of one of the classes.
    """
    classes = operating_scenarios(spec, plant, lin.reference_model, scenarios["nominal"], size)
    clash = [s.name for s in classes if s.name in scenarios]
    if clash:
        raise NacgenError(f"scenario {clash[0]!r} of the library has the name of a scenario "
                          "class of [operation] (nacgen.simulation.operation): rename it")
    return {**scenarios, **{s.name: s for s in classes}}


def _input_map(spec: DesignSpec, model: ApproximateModel, lin: LinearDesign) -> InputMap | None:
    """The model's pseudo-control over the input range (None: affine in u, exact inversion)."""
    if inversion.is_affine(model):
        return None
    return plant_checks.input_map(inversion.pseudo_control_map(model, lin.b0, lin.a),
                                  int(model.ybar.numel()),
                                  np.array(model.parameter_nominal, dtype=float),
                                  spec.actuator.magnitude_limit)


def prepare_spec(spec: DesignSpec, source: Path, cache: bool = False,
                 sizing: Sizing | None = None) -> PreparedDesign:
    """Run the design stages on an already loaded spec.

    With ``cache``, the linear design, the input map, the sizing of the scenario classes
    and the reach come from the preparation cache when an entry of exactly these inputs is
    there (:mod:`nacgen.preparation`; the plant module's functions are called either way),
    and are stored there when not. ``sizing`` is the classes' sizing of a design of the
    same plant module that :func:`same_sizing` finds equal (``nacgen tune``'s start for its
    candidates of other gains): used as it is, not computed again.
    """
    base = source.parent
    plant = call_user(spec.plant, base, Plant)
    model = call_user(spec.model, base, ApproximateModel)
    plant_checks.check_finite(plant, model)
    check_plant(spec, plant)
    own = library(call_user(spec.scenarios, base, (list, tuple)))
    key = None
    if cache:
        functions = [resolve(ref, base) for ref in (spec.plant, spec.model, spec.scenarios)]
        key = preparation.key(spec, functions, base, plant, model, own)
    derived = preparation.load(spec.name, key) if key else None
    lin = derived.linear if derived else linear_design(spec)
    model.check()
    mapping = derived.input_map if derived else _input_map(spec, model, lin)
    step = build_step(spec, lin, model)
    checks.check_defaults(step)
    y0, _ = plant.outputs_at(np.zeros(plant.n))
    checks.check_first_sample(step, y0, plant.n_ybar)
    delay_substeps(plant.input_delay, spec.sample_time, spec.plant_substeps,
                   f"plant {plant.name!r}: input_delay")
    output = plant.output_signal
    design = PreparedDesign(spec, plant, model, lin, step, source, own, output, mapping)
    size = derived.sizing if derived else sizing or operation_sizing(design)
    design = replace(design, scenarios=with_operation(spec, plant, lin, own, size), sizing=size)
    if derived:
        vars(design)["reach"] = derived.reach  # what the cached property would compute
    elif key:
        preparation.store(spec.name, key, preparation.Derived(lin, mapping, size, design.reach))
    return design


def prepare(path: str | Path, cache: bool = False) -> PreparedDesign:
    """Load the design file at ``path`` and run every design stage (``cache``: see
    :func:`prepare_spec`; every command of the CLI uses it)."""
    path = Path(path)
    return prepare_spec(load_design(path), path, cache)


def project_root(prepared: PreparedDesign) -> Path:
    """The folder holding the design file's folder (``design/NAME.toml`` in a project)."""
    return prepared.source.resolve().parent.parent


def default_generated_dir(source: Path, name: str) -> Path:
    """Where the generated files of a design go by default.

    ``<project>/generated/<name>`` when the design file sits in a folder named
    ``design`` whose parent holds a ``generated`` folder (the layout of this
    repository), otherwise ``generated/<name>`` next to the design file.
    """
    folder = Path(source).resolve().parent
    project = folder.parent / "generated"
    if folder.name == "design" and project.is_dir():
        return project / name
    return folder / "generated" / name


def generated_dir(prepared: PreparedDesign) -> Path:
    """Default folder of the generated files (:func:`default_generated_dir`)."""
    return default_generated_dir(prepared.source, prepared.spec.name)


def generation_inputs(prepared: PreparedDesign, precision: str | None = None
                      ) -> GenerationInputs:
    """What generation needs, in ``precision`` (default: the design's).

    Raises
    ------
    DesignCheckError
        The design cannot be generated in that precision (:func:`checks.check_precision`).
    """
    inputs = prepared.generation_inputs
    inputs = inputs if precision is None else replace(inputs, precision=precision)
    checks.check_precision(prepared.spec, prepared.model, inputs.precision)
    return inputs


def generate(prepared: PreparedDesign, out_dir: str | Path | None = None,
             precision: str | None = None, force: bool = False) -> Path:
    """Write the generated files (atomically) and return their folder.

    Raises
    ------
    GenerationError
        The folder holds something other than generated files (unless ``force``).
    """
    return codegen.write(generation_inputs(prepared, precision),
                         out_dir or generated_dir(prepared), force)


def check(prepared: PreparedDesign, out_dir: str | Path | None = None,
          precision: str | None = None) -> list[str]:
    """Generated files that differ from what :func:`generate` would write."""
    return codegen.check(generation_inputs(prepared, precision),
                         out_dir or generated_dir(prepared))


def backend(prepared: PreparedDesign, kind: BackendKind = "compiled",
            out_dir: str | Path | None = None, precision: str | None = None):
    """A controller backend; ``compiled`` requires the generated files (of ``precision``,
    default the design's) to be current.

    Raises
    ------
    NacgenError
        An unknown kind.
    GenerationError
        (compiled) The generated files are missing or stale.
    """
    check_kind(kind)  # before the staleness check: an unknown kind is the error
    out = Path(out_dir or generated_dir(prepared))
    precision = precision or prepared.precision
    if kind == "compiled":
        stale = check(prepared, out, precision)
        if stale:
            option = "" if precision == prepared.precision else f" --precision {precision}"
            raise GenerationError(f"generated files are missing or stale ({stale[0]}): "
                                  f"run 'nacgen generate {prepared.source}{option}'")
    return make_backend(kind, prepared.step.function, out, precision)


def drivers(prepared: PreparedDesign, out_dir: str | Path | None = None,
            precision: str | None = None) -> CompiledDrivers:
    """The compiled C drivers (whole closed-loop runs, step loops, batches) of the design."""
    step = backend(prepared, "compiled", out_dir, precision)
    return CompiledDrivers(step.compiled, prepared.spec.name, prepared.plant.n,
                           prepared.plant.n_parameters)


def with_overrides(prepared: PreparedDesign, overrides: dict[str, float]) -> PreparedDesign:
    """The design with other defaults of runtime parameters (no regeneration needed).

    A name is a runtime parameter of the step (``gamma_w``, ``M_q_hat``...), a
    physical parameter of the true plant (``M_q``...) or a run quantity of the true
    plant (``input_gain``, ``actuator_bandwidth``...: :mod:`nacgen.design.run_quantities`,
    as in ``[true_plant]``); every scenario then starts from these defaults (a ``Scale``
    in a scenario scales the new value; a scenario's own run quantity stays).

    Raises
    ------
    NacgenError
        An unknown name (with the closest known one), a name of two kinds, or a value
        the guard (or the quantity's domain) would reject.
    """
    step, plant = prepared.step, prepared.plant
    kinds = {"a runtime parameter of the step": step.param_layout.names,
             "a parameter of the plant": plant.parameter_names,
             "a run quantity of the true plant": tuple(
                 q.name for q in run_quantities.own_fields("set"))}
    params, nominal = step.default_params.copy(), list(plant.parameter_nominal)
    true_plant = {}
    for name, value in overrides.items():
        found = [kind for kind, names in kinds.items() if name in names]
        if len(found) > 1:
            raise NacgenError(f"--set {name}: both {' and '.join(found)}")
        if not found:
            known = [n for names in kinds.values() for n in names]
            raise NacgenError(f"--set {name}: no runtime parameter of that name"
                              f"{closest(name, known)}; known: {', '.join(known)}")
        if name in step.param_layout.names:
            params[step.param_layout.slices()[name]] = value
        elif name in plant.parameter_names:
            nominal[plant.parameter_names.index(name)] = value
        else:
            true_plant[name] = run_quantities.check_value(name, value, f"--set {name}")
    new_step = dataclasses.replace(step, default_params=params)
    checks.check_defaults(new_step)
    new_plant = dataclasses.replace(plant, parameter_nominal=tuple(nominal))
    new_spec = dataclasses.replace(
        prepared.spec, true_plant=dataclasses.replace(prepared.spec.true_plant, **true_plant))
    return dataclasses.replace(prepared, spec=new_spec, step=new_step, plant=new_plant)


def fresh_backend(prepared: PreparedDesign, precision: str | None = None) -> CompiledStep:
    """The compiled step of a fresh generation in ``precision``, without a generated folder.

    The files are rendered into a temporary folder and compiled into the library
    cache; for comparing precisions (a float design against its double C, or the
    other way round) whatever ``generated/`` holds.
    """
    precision = precision or prepared.precision
    with scratch("fresh") as tmp:
        folder = codegen.write(generation_inputs(prepared, precision), tmp / "generated")
        return make_backend("compiled", prepared.step.function, folder, precision)


def fresh_drivers(prepared: PreparedDesign, precision: str | None = None) -> CompiledDrivers:
    """The C drivers of a fresh generation in ``precision`` (see :func:`fresh_backend`)."""
    step = fresh_backend(prepared, precision)
    return CompiledDrivers(step.compiled, prepared.spec.name, prepared.plant.n,
                           prepared.plant.n_parameters)


def fmu(prepared: PreparedDesign, kind: Literal["controller", "plant"] = "controller",
        version: int = 2, precision: str | None = None):
    """A co-simulation FMU (FMI ``version`` 2 or 3) of the design's controller step or of its
    true plant, built from the generated C in ``precision`` (:func:`nacgen.fmi.build`);
    ``nacgen.fmi.write(fmu, path)`` writes it.

    Raises
    ------
    GenerationError
        An unknown kind or version, or a design that cannot be generated in ``precision``.
    CompileError
        The compiler fails.
    """
    from nacgen import fmi

    return fmi.build(prepared, kind, version, precision)


def python_runner(prepared: PreparedDesign, controller) -> PythonRunner:
    """The Python closed loop over a backend (one ``step`` call per sample)."""
    return PythonRunner(prepared.spec, prepared.plant, prepared.step, controller)


def c_runner(prepared: PreparedDesign, c_drivers: CompiledDrivers | None = None) -> CRunner:
    """The generated C closed loop (whole runs in one call)."""
    return CRunner(prepared.spec, prepared.plant, prepared.step,
                   c_drivers if c_drivers is not None else drivers(prepared))


def summarise(prepared: PreparedDesign, scenario: Scenario, runner_name: str,
              history: History, y_ideal: np.ndarray | None = None) -> dict:
    """The ``simulate --json`` object of one run (``y_ideal``: see :func:`metrics`)."""
    return {"scenario": scenario.name, "backend": runner_name, "nn": scenario.nn,
            "hedging": scenario.hedging,
            **metrics(history, prepared.output, prepared.linear.reference_model,
                      scenario.window, y_ideal, prepared.reach)}


def run(prepared: PreparedDesign, runner, scenarios: list[Scenario]
        ) -> list[tuple[History, dict]]:
    """Run ``scenarios`` with any runner; histories and summaries, in order."""
    histories = runner.run(scenarios)
    return [(h, summarise(prepared, s, runner.name, h))
            for s, h in zip(scenarios, histories, strict=True)]


def simulate_many(prepared: PreparedDesign, scenarios: list[Scenario],
                  c_drivers: CompiledDrivers) -> list[tuple[History, dict]]:
    """Run ``scenarios`` in compiled code (``NAME_sim``); histories and summaries, in order."""
    return run(prepared, c_runner(prepared, c_drivers), scenarios)


def simulate(prepared: PreparedDesign, scenario: Scenario, controller) -> tuple[History, dict]:
    """Run ``scenario`` with the backend ``controller``; return the history and its summary."""
    return run(prepared, python_runner(prepared, controller), [scenario])[0]
