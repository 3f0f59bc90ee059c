"""Helpers shared by the tests (no test module imports another)."""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import io
import shutil
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nacgen import cli, pipeline
from nacgen.bench import sample_inputs
from nacgen.controller.checks import FLOAT_NEWTON_TOLERANCE
from nacgen.design.spec import DesignSpec, load_design
from nacgen.tune.space import with_sizes

ROOT = Path(__file__).resolve().parents[1]
DESIGN_DIR = ROOT / "design"
R50 = DESIGN_DIR / "r50_pitch.toml"
#: The committed designs and their relative degrees.
DESIGNS = {"r50_pitch": 3, "pendulum": 2, "roll_rate": 1}
#: Random inputs per design in the backend-against-symbolic checks.
N_RANDOM = 300


def design_path(name: str) -> Path:
    """The committed design file of ``name``."""
    return DESIGN_DIR / f"{name}.toml"


@functools.cache
def prepared(name: str) -> pipeline.PreparedDesign:
    """The committed design ``name``, prepared once per process (fixtures and collection)."""
    return pipeline.prepare(design_path(name))


class FreshProject:
    """A project folder built from the current sources: ``design/`` copied, ``generated/``
    written by a fresh generation, never the committed ``generated/``.

    Behavioural tests build their compiled steps and drivers here, so that a change of the
    controller fails them for what it does, even before ``generated/`` is regenerated (the
    committed files have their own tests, ``test_codegen.py``, and CI's first step).

    Parameters
    ----------
    root : Path
        An empty folder; ``root/design`` and ``root/generated/<name>`` are made in it.
    """

    def __init__(self, root: Path):
        self.root = Path(root)
        shutil.copytree(DESIGN_DIR, self.root / "design",
                        ignore=shutil.ignore_patterns("__pycache__"))
        (self.root / "generated").mkdir()
        self._done: set[str] = set()

    def generated(self, name: str) -> Path:
        """``generated/<name>`` of the committed design ``name``, generated on first use."""
        folder = self.root / "generated" / name
        if name not in self._done:
            pipeline.generate(prepared(name), folder)
            self._done.add(name)
        return folder

    def design_file(self, name: str) -> Path:
        """The copy of ``design/<name>.toml`` whose default generated folder is fresh."""
        self.generated(name)
        return self.root / "design" / f"{name}.toml"

    def relocated(self, design: pipeline.PreparedDesign) -> pipeline.PreparedDesign:
        """``design`` read from the copy: its default generated folder is the fresh one."""
        return dataclasses.replace(design, source=self.design_file(design.spec.name))

    def compiled(self, design: pipeline.PreparedDesign):
        """The compiled step of the fresh generation of a committed design."""
        return pipeline.backend(design, "compiled", self.generated(design.spec.name))

    def drivers(self, design: pipeline.PreparedDesign):
        """The C drivers of the fresh generation of a committed design."""
        return pipeline.drivers(design, self.generated(design.spec.name))


def with_extensions(spec: DesignSpec) -> DesignSpec:
    """A variant of a design with every extension on (and poles for the extra states)."""
    r = spec.relative_degree
    comp = dataclasses.replace(spec.compensator, integral=True, filter_time_constant=0.02,
                               feedback_poles=(*spec.compensator.feedback_poles, -3.0))
    n_e = 2 * r + 1
    obs = dataclasses.replace(spec.observer, poles=tuple(-20.0 - 2.0 * i for i in range(n_e)))
    return dataclasses.replace(
        spec, compensator=comp, observer=obs,
        lyapunov=dataclasses.replace(spec.lyapunov, q_diag=(1.0,) * n_e),
        adaptation=dataclasses.replace(spec.adaptation, projection="smooth"),
        actuator=dataclasses.replace(spec.actuator, hedge="magnitude"))


def _inversion(**changes) -> Callable[[DesignSpec], DesignSpec]:
    return lambda spec: dataclasses.replace(
        spec, inversion=dataclasses.replace(spec.inversion, **changes))


def _ybar(samples: int, scale: float) -> Callable[[DesignSpec], DesignSpec]:
    return lambda spec: dataclasses.replace(spec, network=dataclasses.replace(
        spec.network, ybar_samples=samples, ybar_scale=scale))


def with_options(compensator: dict | None = None, **adaptation
                 ) -> Callable[[DesignSpec], DesignSpec]:
    """A change of a design that sets options of the weight laws (``[adaptation]`` keys) and
    of integral action (``compensator``), with the poles and Q entries they need."""
    def change(spec: DesignSpec) -> DesignSpec:
        spec = dataclasses.replace(
            spec, adaptation=dataclasses.replace(spec.adaptation, **adaptation),
            compensator=dataclasses.replace(spec.compensator, **(compensator or {})))
        return with_sizes(spec)
    return change


#: Every option of the weight laws and of integral action on (docs/extensions.md).
ALL_OPTIONS = with_options({"integral": True, "integral_freeze": True, "integral_bound": 0.5},
                           limited="leak", hold_time=2.0, hold_ramp=0.5, damping="e",
                           q_window=0.05, cl_points=3, cl_spacing=0.02)
#: Variants of the committed designs that cover the step's other branches: name ->
#: (committed design, change of its spec). Newton with few iterations falls back often.
VARIANTS: dict[str, tuple[str, Callable[[DesignSpec], DesignSpec]]] = {
    "pendulum-newton2-best": ("pendulum", _inversion(newton_iterations=2)),
    "pendulum-newton2-hold": ("pendulum", _inversion(newton_iterations=2, fallback="hold")),
    "r50_pitch-ybar2": ("r50_pitch", _ybar(2, 0.5)),
    "pendulum-ybar3": ("pendulum", _ybar(3, 2.0)),
    **{f"{name}-extensions": (name, with_extensions) for name in DESIGNS},
    # the options of the weight laws and of integral action, alone and together
    "r50_pitch-freeze": ("r50_pitch", with_options(limited="freeze")),
    "roll_rate-leak-e": ("roll_rate", with_options(limited="leak", damping="e")),
    "pendulum-hold-q": ("pendulum", with_options(hold_time=2.0, hold_ramp=0.5, q_window=0.05)),
    "r50_pitch-q-cl": ("r50_pitch", with_options(q_window=0.05, cl_points=3, cl_spacing=0.02)),
    "roll_rate-integral-bound": ("roll_rate", with_options(
        {"integral": True, "integral_freeze": True, "integral_bound": 0.5})),
    "r50_pitch-options": ("r50_pitch", ALL_OPTIONS),
}
#: The variants whose every runtime parameter and state segment the guard pins cover
#: (with the committed designs): every option's parameters and state.
GUARD_VARIANTS = ("r50_pitch-options",)


@functools.cache
def fresh_compiled(name: str):
    """The compiled step of a fresh generation of :func:`variant` ``name``, built once."""
    return pipeline.fresh_backend(variant(name))


@functools.cache
def variant(name: str) -> pipeline.PreparedDesign:
    """The prepared design of a committed design (its name) or of one of :data:`VARIANTS`."""
    if name in DESIGNS:
        return prepared(name)
    base, change = VARIANTS[name]
    return pipeline.prepare_spec(change(load_design(design_path(base))),
                                 design_path(base).resolve())


def float_capable(design: pipeline.PreparedDesign) -> pipeline.PreparedDesign:
    """``design``, or for a Newton inversion tighter than float reaches, a copy with
    the tolerance float can meet (``checks.FLOAT_NEWTON_TOLERANCE``)."""
    spec = design.spec
    if spec.inversion.tolerance >= FLOAT_NEWTON_TOLERANCE:
        return design
    return pipeline.prepare_spec(dataclasses.replace(spec, inversion=dataclasses.replace(
        spec.inversion, tolerance=1e-6)), design.source)


def replace_keys(text: str, changes: dict[str, str]) -> str:
    """``text`` (a design file) with the first line ``key = ...`` of each key replaced.

    Raises
    ------
    KeyError
        A key that no line sets.
    """
    lines = text.splitlines()
    for key, value in changes.items():
        for i, line in enumerate(lines):
            if line.split("=")[0].strip() == key:
                lines[i] = f"{key} = {value}"
                break
        else:
            raise KeyError(key)
    return "\n".join(lines) + "\n"


def write_design(tmp_path: Path, replace: dict[str, str] | None = None, extra: str = "",
                 source: Path = R50) -> Path:
    """A copy of a design file with lines ``key = ...`` replaced (first match).

    File references of the copy (``"x.py:plant"``) point back at the original's folder.
    """
    lines = source.read_text().splitlines()
    text = replace_keys(source.read_text(), replace or {}) + extra
    for line in lines:
        key, _, value = line.partition("=")
        ref = value.split("#")[0].strip().strip('"').strip("'")
        if key.strip() in ("plant", "model", "scenarios") and key.strip() not in (replace or {}) \
                and ".py:" in ref and not Path(ref.split(":")[0]).is_absolute():
            text = text.replace(f'"{ref}"', f'"{(source.parent / ref).as_posix()}"')
    path = tmp_path / "design" / "d.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def short_r50(folder: Path) -> pipeline.PreparedDesign:
    """The R-50 design with 1 s runs (for campaigns), generated into its own project folder."""
    prepared_design = pipeline.prepare(write_design(folder, {"scenario": '"nominal"\n'
                                                                         'duration = 1.0'}))
    pipeline.generate(prepared_design)
    return prepared_design


def random_inputs(step, n: int, seed: int = 7):
    """n random states, measurements, commands and parameters, one column per sample.

    The generator of the benchmark (``nacgen.bench.sample_inputs``) around the
    initial state, with the network and hedging flags drawn too.
    """
    states, y, ybar, y_c, params = sample_inputs(step, step.initial_state(), n, seed=seed,
                                                 vary_flags=True)
    return states.T.copy(), y, ybar.T.copy(), y_c, params.T.copy()


def assert_close(value, expected, what: str, rtol: float = 1e-12, atol: float = 1e-14):
    """Every entry within ``rtol * |expected| + atol`` (NaN where NaN)."""
    value, expected = np.asarray(value), np.asarray(expected)
    both_nan = np.isnan(value) & np.isnan(expected)
    bad = ~both_nan & ~(np.abs(value - expected) <= rtol * np.abs(expected) + atol)
    assert not bad.any(), f"{what}: {bad.sum()} entries differ beyond {rtol:g} relative"


def assert_matches_symbolic(step, backend, n: int = N_RANDOM, seed: int = 7) -> set[int]:
    """``backend.step`` against the symbolic step (mapped) on n random inputs, to 1e-12.

    Returns the status values seen, so a caller can check which branches ran.
    """
    states, y, ybar, y_c, params = random_inputs(step, n, seed)
    sym = [np.array(s) for s in step.function.map(n)(states, y[None, :], ybar, y_c[None, :],
                                                      params)]
    statuses = set()
    for i in range(n):
        out = backend.step(states[:, i], y[i], ybar[:, i], y_c[i], params[:, i])
        for j, name in enumerate(("state_next", "delta_c", "diag")):
            assert_close(out[j], sym[j][:, i], f"{step.name} {name}, sample {i}")
        statuses.add(int(out[2][-1]))
    return statuses


@dataclass
class CliResult:
    """Exit code and output of one ``nacgen`` command."""

    returncode: int
    stdout: str
    stderr: str


def run_cli(*args) -> CliResult:
    """``nacgen ARGS`` in this process (``cli.main``), its output captured."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = cli.main([str(a) for a in args])
        except SystemExit as exc:  # argparse errors
            code = exc.code if isinstance(exc.code, int) else 2
    return CliResult(code, out.getvalue(), err.getvalue())


def run_cli_process(*args, env=None, cwd=ROOT) -> subprocess.CompletedProcess:
    """``python -m nacgen.cli ARGS`` in a child process (for what needs a real process)."""
    return subprocess.run([sys.executable, "-m", "nacgen.cli", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, env=env, check=False)


def assert_one_line_error(result, match: str) -> None:
    """A CLI result that is exactly one ``nacgen: error:`` line containing ``match``, exit 2."""
    assert result.returncode == 2, result.stderr
    lines = [ln for ln in result.stderr.strip().splitlines()
             if not ln.startswith("nacgen: warning:")]
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("nacgen: error: ")
    assert match in lines[0], lines[0]
    assert "Traceback" not in result.stderr


def design_module(name: str):
    """The plant module ``design/<name>_plant.py`` (plant, model, scenarios)."""
    import importlib.util

    path = DESIGN_DIR / f"{name}_plant.py"
    spec = importlib.util.spec_from_file_location(f"tests_design_{name}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
