"""The benchmark runs and reports every number; no timing is asserted (CI does not time)."""

import json
import math
import shutil

import pytest

from nacgen import bench
from nacgen.errors import NacgenError


def _positive(value) -> bool:
    return isinstance(value, int | float) and math.isfinite(value) and value > 0


def test_run_bench_reports_every_key(r50, fresh):
    """(On the generated code of a fresh project: ``--generated``.)"""
    result = bench.run_bench(r50, repeats=1, calls=3, loop_steps=10, batch=4,
                             duration=0.2,
                             closed_loop_repeats=1, batched_runs=2,
                             baselines=bench.project_baselines(r50),
                             generated=fresh.generated(r50.spec.name))
    for key in bench.TIMING_KEYS:
        assert _positive(result[key]), key
    for key in bench.CALLGRIND_KEYS:
        if shutil.which("valgrind"):
            assert _positive(result[key]), (key, result["callgrind"])
        else:
            assert result[key] is None and result["callgrind"]["reason"]
    for what in ("closed_loop_runs_per_s", "closed_loop_end_to_end_runs_per_s"):
        assert set(result[what]) == set(bench.CLOSED_LOOP_BACKENDS)
        assert all(_positive(v) for v in result[what].values()), result[what]
    assert all(_positive(v) for v in result["ratios"].values() if v is not None)
    assert result["machine"]["logical_cores"] >= 1 and result["machine"]["cpu_model"]
    # the three Python step backends compute the same step on the bench's input
    assert result["agreement"]["numpy_vs_ctypes_max_abs_diff"] < 1e-10
    assert result["agreement"]["casadi_vs_ctypes_max_abs_diff"] < 1e-10
    json.dumps(result)
    assert "casadi / ctypes" in bench.format_report(result)


def test_run_bench_refuses_zero_repeats(r50):
    with pytest.raises(NacgenError, match="repeats must be positive"):
        bench.run_bench(r50, repeats=0)
