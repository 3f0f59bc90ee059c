"""A fixed-step FMI master over FMPy's low-level API (``FMU2Slave`` / ``FMU3Slave``), for the
FMU tests: one :class:`Slave` per instance, the same calls for FMI 2 and 3, every log message
kept; :func:`closed_loop` runs a design's controller FMU against its plant FMU as ``NAME_sim``
runs a :class:`~nacgen.simulation.setup.RunSetup`."""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi2 import defaultCallbacks as fmi2_default_callbacks
from fmpy.fmi3 import FMU3Slave

from nacgen.codegen.interface import RUN_SETTINGS_FIELDS
from nacgen.fmi.variables import DERIVED_SETTINGS, NORMED_SEGMENTS, numbered

#: FMI status numbers (the same in 2 and 3).
OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3

__all__ = ["ERROR", "FMICallException", "OK", "Slave", "WARNING", "closed_loop"]


@dataclass
class Port:
    """Some variables of an instance with a ctypes buffer for their values."""

    names: tuple[str, ...]
    refs: object
    values: object
    integer: bool = False


@dataclass
class Message:
    status: int
    category: str
    text: str


class Slave:
    """One instance of an FMU (its archive ``path``), through FMPy's low-level API.

    ``token`` overrides the model description's instantiation token (to test a wrong one).
    Every call that returns a status above Warning raises FMPy's ``FMICallException``;
    :attr:`messages` holds what the FMU logged.
    """

    def __init__(self, path: str | Path, name: str = "instance", token: str | None = None,
                 unzipped: str | None = None):
        self.md = read_model_description(str(path))
        self.version = 2 if self.md.fmiVersion == "2.0" else 3
        self.folder = unzipped or extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[Message] = []
        cls = FMU2Slave if self.version == 2 else FMU3Slave
        self.fmu = cls(guid=token or self.md.guid, unzipDirectory=self.folder,
                       modelIdentifier=self.md.coSimulation.modelIdentifier,
                       instanceName=name)

    def _log(self, env, *args):
        if self.version == 2:
            _, status, category, message = args
        else:
            status, category, message = args
        self.messages.append(Message(int(status), (category or b"").decode(),
                                     (message or b"").decode()))

    def instantiate(self, logging: bool = True) -> None:
        if self.version == 2:
            callbacks = fmi2CallbackFunctions()
            callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
            callbacks.allocateMemory = fmi2_default_callbacks.allocateMemory
            callbacks.freeMemory = fmi2_default_callbacks.freeMemory
            self.fmu.instantiate(callbacks=callbacks, loggingOn=logging)
        else:
            self.fmu.instantiate(loggingOn=logging, logMessage=self._log)

    def enter_initialization(self, start_time: float = 0.0) -> None:
        if self.version == 2:
            self.fmu.setupExperiment(startTime=start_time)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=start_time)

    def start(self, values: dict[str, float] | None = None, start_time: float = 0.0) -> None:
        """Instantiate (unless done), initialise with ``values`` set, enter Step Mode."""
        if getattr(self.fmu, "component", None) is None:
            self.instantiate()
        self.enter_initialization(start_time)
        if values:
            self.set(values)
        self.fmu.exitInitializationMode()

    def port(self, names: tuple[str, ...], integer: bool = False) -> Port:
        """Value references and a value buffer of ``names``, for :meth:`write` / :meth:`read`."""
        ctype = ctypes.c_int32 if integer else ctypes.c_double
        return Port(names, (ctypes.c_uint32 * len(names))(*[self.vr[n] for n in names]),
                    (ctype * len(names))(), integer)

    def write(self, port: Port) -> None:
        """Set the port's variables to its buffer."""
        n, c = len(port.names), self.fmu.component
        if self.version == 2:
            (self.fmu.fmi2SetInteger if port.integer else self.fmu.fmi2SetReal)(
                c, port.refs, n, port.values)
        else:
            (self.fmu.fmi3SetInt32 if port.integer else self.fmu.fmi3SetFloat64)(
                c, port.refs, n, port.values, n)

    def read(self, port: Port):
        """Get the port's variables into its buffer; the buffer."""
        n, c = len(port.names), self.fmu.component
        if self.version == 2:
            (self.fmu.fmi2GetInteger if port.integer else self.fmu.fmi2GetReal)(
                c, port.refs, n, port.values)
        else:
            (self.fmu.fmi3GetInt32 if port.integer else self.fmu.fmi3GetFloat64)(
                c, port.refs, n, port.values, n)
        return port.values

    def set(self, values: dict[str, float]) -> None:
        port = self.port(tuple(values))
        for i, name in enumerate(port.names):
            port.values[i] = values[name]
        self.write(port)

    def get(self, names: tuple[str, ...]) -> list[float]:
        return list(self.read(self.port(tuple(names))))

    def get_int(self, names: tuple[str, ...]) -> list[int]:
        return list(self.read(self.port(tuple(names), integer=True)))

    def step(self, t: float, h: float) -> int:
        """One doStep; the FMI status (OK or Warning: worse raises)."""
        if self.version == 2:
            return self.fmu.fmi2DoStep(self.fmu.component, t, h, 1)
        return self.fmu.fmi3DoStep(self.fmu.component, t, h, True, ctypes.byref(ctypes.c_bool()),
                                   ctypes.byref(ctypes.c_bool()), ctypes.byref(ctypes.c_bool()),
                                   ctypes.byref(ctypes.c_double()))

    def get_state(self):
        return self.fmu.getFMUState()

    def set_state(self, state) -> None:
        self.fmu.setFMUState(state)

    def free_state(self, state) -> None:
        self.fmu.freeFMUState(state)

    def serialize(self, state) -> bytes:
        return self.fmu.serializeFMUState(state)

    def deserialize(self, data: bytes):
        return self.fmu.deserializeFMUState(data)

    def reset(self) -> None:
        self.fmu.reset()

    def terminate(self) -> None:
        self.fmu.terminate()

    def free(self) -> None:
        self.fmu.freeInstance()

    def errors(self) -> list[str]:
        return [m.text for m in self.messages if m.status >= ERROR]

    def warnings(self) -> list[str]:
        return [m.text for m in self.messages if m.status == WARNING]


@dataclass
class LoopResult:
    """The histories of a closed loop of the two FMUs (one row per sample, as History)."""

    y: np.ndarray
    delta_c: np.ndarray
    delta_applied: np.ndarray
    diag: np.ndarray
    w_norm: np.ndarray
    v_norm: np.ndarray


def closed_loop(controller: Slave, plant: Slave, run, sample_time: float, input_delay: float,
                diagnostics, param_names, plant_param_names, state_names, real=np.float64
                ) -> LoopResult:
    """Run ``run`` (a RunSetup) with the controller FMU and the plant FMU, in the order of
    ``NAME_sim``: the controller steps on the plant's outputs at t_k (plus the run's noise),
    then the plant steps with the controller's command (Gauss-Seidel).

    ``real`` is the C's precision: a float run adds the noise in float, as the float driver.
    """
    n, ts = run.steps, sample_time
    n_ybar = run.noise.shape[1] - 1
    ybar = tuple(numbered("ybar", n_ybar)) if n_ybar else ()
    settings = {f: getattr(run, f) for f, _, _ in RUN_SETTINGS_FIELDS if f not in DERIVED_SETTINGS}
    plant.start({**dict(zip(plant_param_names, run.plant_params, strict=True)), **settings,
                 "input_delay": input_delay,
                 **{f"x0_{s}": x for s, x in zip(state_names, run.plant_x0, strict=True)}})
    measured = plant.port(("y", *ybar, "delta_applied"))
    y = list(plant.read(measured))
    controller.start({"y": y[0], **dict(zip(ybar, y[1:1 + n_ybar], strict=True)),
                      "y_c": float(run.y_c[0]), **dict(zip(param_names, run.params, strict=True))})
    diag_names = tuple(d for d in diagnostics if d != "status")
    inputs = controller.port(("y", *ybar, "y_c"))
    results = controller.port(("delta_c", *diag_names, *(f"{s}_norm" for s in NORMED_SEGMENTS)))
    status = controller.port(("status",), integer=True)
    command = plant.port(("delta_c",))
    noise, y_c = run.noise.astype(real).tolist(), run.y_c.tolist()
    rows, statuses, applied, ys = [], [], [], []
    for k in range(n):
        t = k * ts
        for j in range(1 + n_ybar):
            inputs.values[j] = float(real(y[j]) + real(noise[k][j]))
        inputs.values[1 + n_ybar] = y_c[k]
        controller.write(inputs)
        controller.step(t, ts)
        rows.append(list(controller.read(results)))
        statuses.append(controller.read(status)[0])
        ys.append(y[0])
        command.values[0] = rows[-1][0]
        plant.write(command)
        plant.step(t, ts)
        y = list(plant.read(measured))
        applied.append(y[-1])
    table = np.array(rows).reshape(n, len(results.names))
    diag = np.zeros((n, len(diagnostics)))
    diag[:, [i for i, d in enumerate(diagnostics) if d != "status"]] = \
        table[:, 1:1 + len(diag_names)]
    diag[:, list(diagnostics).index("status")] = statuses
    norms = table[:, 1 + len(diag_names):]
    return LoopResult(np.array(ys), table[:, 0], np.array(applied), diag,
                      norms[:, NORMED_SEGMENTS.index("W")], norms[:, NORMED_SEGMENTS.index("V")])
