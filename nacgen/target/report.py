"""``nacgen target``: the controller built for a Cortex-M core, measured, and run in the loop.

:func:`target_report` renders the design's C in the precision, builds it for the host
(the reference) and for the target, and reports:

* the size (``.text/.rodata/.data/.bss``) of the controller's objects
  (``NAME_step.o``, ``NAME_controller.o``), of a firmware-like image and of the PIL
  image, the maths and double-precision symbols linked (``nm``);
* the worst-case stack of ``NAME_controller_step`` over the whole call graph
  (:mod:`nacgen.target.stack`), and the most the PIL run used;
* PIL (:mod:`nacgen.target.pil`): the scenario's step inputs replayed under QEMU
  against the host build of the same precision, the largest difference per output,
  instructions per step;
* the closed loop on the host in float against double (Python loop over both builds,
  the plant in double): the difference in rms tracking error, in delta_c.

Every file it keeps goes to the output folder through :func:`nacgen.fileio.write_folder`.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nacgen import codegen, pipeline
from nacgen.codegen.generate import c_sources, controller_sources
from nacgen.errors import DesignCheckError
from nacgen.fileio import json_text, write_folder
from nacgen.native.backends import CompiledStep, load_step, make_backend
from nacgen.native.library import compile_library
from nacgen.native.toolchain import compiler_version, run_checked
from nacgen.outputs import TARGET
from nacgen.target import cross, pil, size, stack
from nacgen.target.mcu import CROSS, Mcu, mcu, require_tools

#: The stack of ``NAME_controller_step`` must stay below this, bytes.
STACK_LIMIT = 3072
#: Seconds a PIL run may take under QEMU.
QEMU_TIMEOUT = 600.0


def host_backend(prepared, folder: Path, precision: str, exact: bool) -> CompiledStep:
    """The host build of the generated C in ``folder`` (the PIL's reference): the library
    of every design, or (``exact``) one with the portable exp wrapped over the C library's."""
    if not exact:
        return make_backend("compiled", prepared.step.function, folder, precision)
    name = prepared.spec.name
    sources = [folder / f for f in c_sources(name)] + [folder / "portable_exp.c"]
    library = compile_library(sources, f"{name}_exact",
                              extra=(f"-Wl,--wrap={pil.exp_symbol(precision)}",))
    return load_step(prepared.step.function, library, precision)


def float_vs_double(prepared, scenario, backends: dict) -> dict:
    """The Python closed loop over the float and the double host builds (``backends``)."""
    runs = {p: pipeline.simulate(prepared, scenario, b) for p, b in backends.items()}
    (h_f, s_f), (h_d, s_d) = runs["float"], runs["double"]
    return {"scenario": scenario.name, "unit": prepared.output.unit,
            "rms_error_float": s_f["rms_error"], "rms_error_double": s_d["rms_error"],
            "rms_error_diff": s_f["rms_error"] - s_d["rms_error"],
            "max_abs_delta_c_diff": float(np.max(np.abs(h_f.delta_c - h_d.delta_c))),
            "max_abs_y_diff": float(np.max(np.abs(h_f.y - h_d.y))),
            "healthy_float": s_f["healthy"], "healthy_double": s_d["healthy"]}


def _explanation(precision: str, comparison: dict, exact: bool, sample_time: float) -> str:
    if comparison["bit_identical"]:
        return "the target computes the host's bits: every output bit for bit equal"
    if exact:
        return ("exp is the same portable C on both sides, yet the bits differ: a real "
                f"mismatch, first {pil.describe(comparison['first_difference'], sample_time)}")
    first = comparison["first_beyond"]
    if first is not None:
        return (f"the target differs from the host beyond what rounding explains: first "
                f"{pil.describe(first, sample_time)}; {comparison['entries_beyond']} entries "
                f"beyond their tolerance at {comparison['samples_beyond']} samples")
    worst = comparison["worst"]
    return (f"not bit for bit: the largest difference, {worst['entry']} at sample "
            f"{worst['sample']}, is {worst['eps_of_scale']:.3g} eps of its scale, within the "
            f"tolerance of {comparison['tolerance_eps']:.3g} (nacgen/target/pil.py: "
            f"{pil.PIL_ULPS:g} ulps of exp summed over sqrt(samples)); the target's "
            f"{pil.exp_symbol(precision)} (newlib) and the host's differ in the last place on "
            f"some arguments, and the adaptive state carries the bit on (--exact links one "
            f"portable exp on both sides: bit for bit)")


@dataclass(frozen=True)
class Images:
    """The target build: the controller's objects and the two images."""

    objects: tuple[Path, ...]
    firmware: Path
    pil: Path


def build_images(name: str, core: Mcu, src: Path, programs: Path, build: Path,
                 wrap_exp: str | None) -> Images:
    """Compile the controller, the firmware main and the PIL program; link both images.

    ``wrap_exp`` (the bit-exact mode) links ``src/portable_exp.c`` over that function.
    """
    build.mkdir(parents=True, exist_ok=True)

    def obj(folder: Path, file: str, includes=()) -> Path:
        return cross.compile_object(folder / file, build / file.replace(".c", ".o"), core,
                                    includes)

    objects = tuple(obj(src, f) for f in controller_sources(name))
    firmware = cross.link([*objects, obj(programs, f"{name}_firmware.c", [src])],
                          build / f"{name}_firmware.elf", core, semihosting=False)
    pil_objects = [obj(programs, f"{name}_pil.c", [src])]
    if wrap_exp:
        pil_objects.append(obj(src, "portable_exp.c"))
    pil_elf = cross.link([*objects, *pil_objects], build / f"{name}_pil.elf", core,
                         semihosting=True, extra=(f"-Wl,--wrap={wrap_exp}",) if wrap_exp else ())
    return Images(objects, firmware, pil_elf)


def stack_report(name: str, images: Images) -> dict:
    """Worst-case stack of ``NAME_controller_step`` and ``NAME_controller_init``."""
    graph = stack.parse_ci([o.with_suffix(".ci").read_text(encoding="utf-8")
                            for o in images.objects])
    library = stack.library_frames(
        cross.binutil("objdump", "-d", "--no-show-raw-insn", images.firmware),
        cross.binutil("nm", images.firmware))
    return {entry: stack.worst_case(graph, f"{name}_{entry}", library).to_record()
            for entry in ("controller_step", "controller_init")}


def closed_loop_report(prepared, scenario, precision: str, host) -> dict:
    """:func:`float_vs_double` over fresh host builds (``host`` for ``precision``); the
    reason instead when the design has no float generation."""
    backends = {precision: host} if host is not None else {}
    try:
        for p in ("float", "double"):
            backends[p] = backends.get(p) or pipeline.fresh_backend(prepared, p)
    except DesignCheckError as exc:
        return {"rms_error_diff": None, "reason": str(exc)}
    return float_vs_double(prepared, scenario, backends)


def _pil_fields(samples: int, comparison: dict, precision: str, exact: bool,
                sample_time: float) -> dict:
    """The ``pil_*`` entries of the report: the target's run against the host's."""
    within = comparison["bit_identical"] if exact else comparison["within_tolerance"]
    return {
        "pil_samples": samples, "pil_exp": "portable" if exact else "libm",
        "pil_max_abs_diff": max(comparison["max_abs_diff"].values()),
        "pil_max_abs_diff_per_output": comparison["max_abs_diff"],
        "pil_max_eps_of_scale": comparison["max_eps_of_scale"],
        "pil_max_eps_of_range": comparison["max_eps_of_range"],
        "pil_bound_eps": 0.0 if exact else comparison["tolerance_eps"],
        "pil_within_bound": within, "pil_bit_identical": comparison["bit_identical"],
        **{f"pil_{key}": comparison[key] for key in (
            "differing_samples", "first_differing_sample", "first_difference",
            "first_beyond", "worst", "entries_beyond", "samples_beyond")},
        "pil_explanation": _explanation(precision, comparison, exact, sample_time),
    }


def target_report(prepared, mcu_name: str = "cortex-m4f", precision: str | None = None,
                  scenario: str = "nominal", exact: bool = False) -> tuple[dict, dict]:
    """Build, measure and run the controller on ``mcu_name``: the report and the files
    to keep (name -> content).

    Raises
    ------
    BuildError
        A tool is missing (the message names the packages), a build or the QEMU run fails.
    DesignCheckError
        The design cannot be generated in ``precision``.
    """
    require_tools()
    core = mcu(mcu_name)
    precision = precision or prepared.precision
    inputs = pipeline.generation_inputs(prepared, precision)
    name, run_scenario = prepared.spec.name, prepared.scenario(scenario)
    wrap_exp = pil.exp_symbol(precision) if exact else None
    with tempfile.TemporaryDirectory(prefix="nacgen-target-") as tmp:
        work = Path(tmp)
        extra = {"portable_exp.c": pil.portable_exp_source(precision)} if exact else {}
        src = write_folder(work / "src", {**codegen.render(inputs), **extra})
        host = host_backend(prepared, src, precision, exact)
        recording = pil.record(prepared, host, run_scenario)
        programs = {f"{name}_pil.c": pil.pil_source(name, recording, precision, scenario),
                    f"{name}_firmware.c": pil.firmware_source(name, recording.params,
                                                              precision)}
        images = build_images(name, core, src, write_folder(work / "programs", programs),
                              work / "build", wrap_exp)
        stacks = stack_report(name, images)
        output = run_checked(pil.qemu_command(images.pil, core.machine),
                             f"qemu-system-arm -M {core.machine} on {images.pil.name}",
                             timeout=QEMU_TIMEOUT).stdout
        run = pil.parse_output(output)
        comparison = pil.compare(run, recording, precision,
                                 pil.operand_scales(prepared.step.function, recording),
                                 pil.entry_names(prepared.step.state_layout))
        instructions, instructions_note = pil.instructions_per_step(run)
        closed_loop = closed_loop_report(prepared, run_scenario, precision,
                                         None if exact else host)
        names = size.symbol_names(images.firmware) | size.symbol_names(images.pil)
        report = {
            "design": name, "mcu": core.name, "board": core.machine,
            "description": core.description, "precision": precision, "scenario": scenario,
            "compiler": compiler_version(f"{CROSS}gcc"),
            "flags": [*core.cflags, *cross.TARGET_FLAGS],
            **{f"{k}_bytes": v for k, v in size.sizes(*images.objects).items()},
            "objects": {o.name: size.sizes(o) for o in images.objects},
            "image": size.sizes(images.firmware), "pil_image": size.sizes(images.pil),
            "maths_symbols": size.maths_symbols(names),
            "double_symbols": size.double_symbols(names),
            "stack_bytes": stacks["controller_step"]["bytes"], "stack_limit_bytes": STACK_LIMIT,
            "stack": {**stacks, "measured_bytes": run.stack_bytes},
            **_pil_fields(run.samples, comparison, precision, exact, prepared.spec.sample_time),
            "float_vs_double_rms_error_diff": closed_loop["rms_error_diff"],
            "float_vs_double": closed_loop,
            "instructions_per_step": instructions["mean"] if instructions else None,
            "instructions_per_step_detail": instructions,
            "instructions_note": instructions_note,
        }
        keep = {**programs, "report.json": json_text(report, indent=1) + "\n"}
        for path in (images.firmware, images.pil):
            keep[path.name] = path.read_bytes()
            keep[f"{path.stem}.map"] = Path(f"{path}.map").read_bytes()
    return report, keep


def failures(report: dict) -> list[str]:
    """The checks a report fails: PIL beyond its bound, double code in a float image, a
    stack above the limit or not bounded."""
    out = []
    if not report["pil_within_bound"]:
        out.append(f"PIL: {report['pil_explanation']}")
    if report["precision"] == "float" and report["double_symbols"]:
        out.append(f"double routines in the float image: {', '.join(report['double_symbols'])}")
    if report["stack_bytes"] >= STACK_LIMIT:
        out.append(f"stack {report['stack_bytes']} B is not below {STACK_LIMIT} B")
    if report["stack"]["controller_step"]["unbounded"]:
        out.append("stack not bounded: "
                   + ", ".join(report["stack"]["controller_step"]["unbounded"]))
    return out


def summary(report: dict) -> str:
    """The report as the lines ``nacgen target`` prints without ``--json``."""
    loop = report["float_vs_double"]
    instructions = report["instructions_per_step"]
    lines = [
        f"{report['design']} on {report['mcu']} ({report['board']}), {report['precision']}",
        f"controller objects: text {report['text_bytes']} B, rodata {report['rodata_bytes']} B, "
        f"data {report['data_bytes']} B, bss {report['bss_bytes']} B",
        "firmware image: " + ", ".join(f"{k} {v} B" for k, v in report["image"].items()),
        f"maths linked: {', '.join(report['maths_symbols']) or 'none'}; double routines: "
        f"{', '.join(report['double_symbols']) or 'none'}",
        f"stack, worst case of {report['design']}_controller_step: {report['stack_bytes']} B "
        f"(measured {report['stack']['measured_bytes']} B)",
        f"PIL ({report['pil_samples']} samples of {report['scenario']}, exp: "
        f"{report['pil_exp']}): max |target - host| "
        + ", ".join(f"{k} {v:.3g}" for k, v in report["pil_max_abs_diff_per_output"].items())
        + f"; {report['pil_explanation']}",
        f"instructions per step: {instructions if instructions is not None else 'n/a'} "
        f"({report['instructions_note']})",
    ]
    if loop.get("rms_error_diff") is not None:
        lines.append(f"closed loop float - double: rms error {loop['rms_error_diff']:.3g} "
                     f"{loop['unit']}, max |delta_c| difference {loop['max_abs_delta_c_diff']:.3g}")
    else:
        lines.append(f"closed loop float - double: n/a ({loop['reason']})")
    return "\n".join(lines)


def write(out_dir: str | Path, files: dict, force: bool = False) -> Path:
    """Write the kept files into ``out_dir`` (atomically, as every nacgen folder; anything
    but a target folder nacgen wrote is refused, unless ``force``)."""
    return write_folder(out_dir, files, TARGET, force)

