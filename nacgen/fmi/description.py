"""``modelDescription.xml`` (FMI 2.0 and 3.0) and ``buildDescription.xml`` of an FMU.

Both are rendered from an :class:`~nacgen.fmi.variables.Interface` with deterministic
text (attributes in a fixed order, numbers as Python's shortest round-trip ``repr``, no
date), so the same design gives the same bytes.

Co-simulation only, with a fixed communication grid: ``canHandleVariableCommunicationStepSize
= false``, the sample time as ``DefaultExperiment stepSize`` (and FMI 3's
``fixedInternalStepSize``). A ``doStep`` computes the samples of its interval from the inputs
set before it, so no output depends on an input at the same communication point
(``dependencies=""``): the loop controller FMU -> plant FMU has no algebraic loop.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence

from nacgen import __version__
from nacgen.fmi.variables import Interface, Variable

#: The log categories the wrapper writes to (an error is always logged, a warning when
#: logging is on; fmi2SetDebugLogging / fmi3SetDebugLogging switch each).
LOG_CATEGORIES = (("logStatusWarning", "a sample the step's guard rejected or reset"),
                  ("logStatusError", "a call that failed: wrong state, step size, value, token"))
#: FMI 2 type element of each variable type.
FMI2_TYPES = {"Float64": "Real", "Int32": "Integer"}


def number(value: float | int) -> str:
    """A number as XML text: Python's shortest round-trip representation."""
    return str(int(value)) if isinstance(value, int) else repr(float(value))


def _attributes(element: ET.Element, pairs: Sequence[tuple[str, object]]) -> ET.Element:
    for key, value in pairs:
        if value is not None:
            element.set(key, value if isinstance(value, str) else number(value))
    return element


def _bool(value: bool) -> str:
    return "true" if value else "false"


def _start(v: Variable):
    if v.start is None:
        return None
    return int(v.start) if v.type == "Int32" else float(v.start)


def _type_attributes(v: Variable) -> list[tuple[str, object]]:
    display = v.unit.display[0] if v.unit is not None and v.unit.display else None
    return [("start", _start(v)), ("min", v.low), ("max", v.high),
            ("unit", v.unit.name if v.unit is not None else None), ("displayUnit", display)]


def _units(parent: ET.Element, interface: Interface) -> None:
    if not interface.units:
        return
    defs = ET.SubElement(parent, "UnitDefinitions")
    for unit, displays in interface.units:
        u = ET.SubElement(defs, "Unit", name=unit.name)
        if unit.base:
            _attributes(ET.SubElement(u, "BaseUnit"), [(k, e) for k, e in unit.base])
        for name, factor in displays:
            ET.SubElement(u, "DisplayUnit", name=name, factor=number(factor))


def _common(root: ET.Element, sample_time: float, stop_time: float) -> None:
    cats = ET.SubElement(root, "LogCategories")
    for name, description in LOG_CATEGORIES:
        ET.SubElement(cats, "Category", name=name, description=description)
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stopTime=number(stop_time),
                  stepSize=number(sample_time))


def _root(attrs: list[tuple[str, object]]) -> ET.Element:
    return _attributes(ET.Element("fmiModelDescription"), attrs)


def _text(root: ET.Element) -> bytes:
    ET.indent(root, space="  ")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") \
        + b"\n"


def _variable_attributes(v: Variable, vr: int) -> list[tuple[str, object]]:
    return [("name", v.name), ("valueReference", vr), ("description", v.description),
            ("causality", v.causality), ("variability", v.variability), ("initial", v.initial)]


def model_description(interface: Interface, version: int, identifier: str, token: str,
                      description: str, sample_time: float, stop_time: float,
                      sources: Sequence[str]) -> bytes:
    """The ``modelDescription.xml`` of FMI ``version`` (2 or 3).

    ``sources`` are the C files of ``sources/`` (FMI 2 lists them in the description; FMI
    3 in ``buildDescription.xml``).
    """
    head = [("fmiVersion", "2.0" if version == 2 else "3.0"), ("modelName", identifier),
            ("description", description), ("generationTool", f"nacgen {__version__}")]
    if version == 2:
        root = _root([*head, ("guid", token), ("variableNamingConvention", "flat"),
                      ("numberOfEventIndicators", 0)])
        cs = _attributes(ET.SubElement(root, "CoSimulation"), [
            ("modelIdentifier", identifier), ("needsExecutionTool", "false"),
            ("canHandleVariableCommunicationStepSize", "false"),
            ("canInterpolateInputs", "false"), ("maxOutputDerivativeOrder", 0),
            ("canRunAsynchronuously", "false"), ("canBeInstantiatedOnlyOncePerProcess", "false"),
            ("canNotUseMemoryManagementFunctions", "false"), ("canGetAndSetFMUstate", "true"),
            ("canSerializeFMUstate", "true"), ("providesDirectionalDerivative", "false")])
        files = ET.SubElement(cs, "SourceFiles")
        for name in sources:
            if name.endswith(".c"):
                ET.SubElement(files, "File", name=name)
    else:
        root = _root([*head, ("instantiationToken", token), ("variableNamingConvention", "flat")])
        _attributes(ET.SubElement(root, "CoSimulation"), [
            ("modelIdentifier", identifier), ("canBeInstantiatedOnlyOncePerProcess", "false"),
            ("canGetAndSetFMUState", "true"), ("canSerializeFMUState", "true"),
            ("providesDirectionalDerivatives", "false"),
            ("providesAdjointDerivatives", "false"),
            ("canHandleVariableCommunicationStepSize", "false"),
            ("fixedInternalStepSize", float(sample_time)), ("maxOutputDerivativeOrder", 0),
            ("hasEventMode", "false"), ("providesIntermediateUpdate", "false"),
            ("mightReturnEarlyFromDoStep", "false")])
    _units(root, interface)
    _common(root, sample_time, stop_time)
    variables = ET.SubElement(root, "ModelVariables")
    for vr, v in enumerate(interface.variables):
        if version == 2:
            sv = _attributes(ET.SubElement(variables, "ScalarVariable"),
                             _variable_attributes(v, vr))
            _attributes(ET.SubElement(sv, FMI2_TYPES[v.type]), _type_attributes(v))
        else:
            _attributes(ET.SubElement(variables, v.type),
                        [*_variable_attributes(v, vr), *_type_attributes(v)])
    _structure(root, interface, version)
    return _text(root)


def _structure(root: ET.Element, interface: Interface, version: int) -> None:
    structure = ET.SubElement(root, "ModelStructure")
    outputs = [i for i, v in enumerate(interface.variables) if v.causality == "output"]
    initial = [i for i, v in enumerate(interface.variables)
               if v.causality == "output" and v.initial == "calculated"]
    if version == 2:
        out = ET.SubElement(structure, "Outputs")
        for i in outputs:
            ET.SubElement(out, "Unknown", index=str(i + 1), dependencies="")
        init = ET.SubElement(structure, "InitialUnknowns")
        for i in initial:
            ET.SubElement(init, "Unknown", index=str(i + 1))
    else:
        for i in outputs:
            ET.SubElement(structure, "Output", valueReference=str(i), dependencies="")
        for i in initial:
            ET.SubElement(structure, "InitialUnknown", valueReference=str(i))


def build_description(identifier: str, sources: Sequence[str]) -> bytes:
    """FMI 3's ``sources/buildDescription.xml``: the C99 files and the maths library."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    config = ET.SubElement(root, "BuildConfiguration", modelIdentifier=identifier)
    files = ET.SubElement(config, "SourceFileSet", language="C99")
    for name in sources:
        if name.endswith(".c"):
            ET.SubElement(files, "SourceFile", name=name)
    ET.SubElement(config, "Library", name="m", external="true",
                  description="the C maths library (-lm)")
    return _text(root)
