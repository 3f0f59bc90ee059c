"""Every bound nacgen enforces, in one place: sizes, counts and the guard's ranges.

A size or a count beyond its bound is refused up front, before anything is built,
allocated or run, with one line naming the option or argument; the guard's bounds
decide what the controller step accepts (:mod:`nacgen.controller.guard`). The README
states each of them: :data:`STATED` renders the phrase it states it with, and
``tests/test_limits.py`` checks that the README holds every phrase, so the two cannot
disagree.
"""

from __future__ import annotations

import re

#: Design sizes (the design file): refused before anything is built.
DESIGN = {
    "sample_time_min": 1e-5,  # s
    "sample_time_max": 10.0,  # s
    "plant_substeps": 1000,
    "n1": 100,
    "n2": 500,
    "weights": 20_000,  # entries of V and W together
    "delay_line": 10_000,  # samples held in the network's delay lines
    "newton_iterations": 50,
    "q_window": 1000,  # samples of the Q-modification's window
    "cl_points": 50,  # recorded points of concurrent learning
}
#: Longest run, in controller samples (its histories are held in memory).
MAX_RUN_STEPS = 2_000_000
#: Longest input delay the generated C driver holds, in RK4 substeps.
MAX_DELAY_SUBSTEPS = 1024

#: The guard: inputs y, ybar, y_c (and each entry of the y history) beyond this magnitude.
INPUT_BOUND = 1e6
#: The guard: runtime parameters beyond this magnitude.
PARAM_BOUND = 1e12
#: The guard: an updated state beyond this 1-norm counts as diverged (and an incoming one).
STATE_BOUND = 1e12
#: The guard: a command beyond this magnitude counts as diverged (it fits a float too).
COMMAND_BOUND = 1e12
#: The guard: an incoming state is intact with its weights within this factor of their
#: norm bounds and its actuator estimate within this factor of the magnitude limit.
INTEGRITY_SLACK = 2.0

#: Monte Carlo: runs of one campaign (the merge holds the table in memory).
MAX_RUNS = 10_000_000
#: Monte Carlo: runs of one chunk (one C call).
MAX_CHUNK_SIZE = 10_000
#: Monte Carlo: samples of one chunk (runs x samples a run; about 150 B each in memory).
MAX_CHUNK_SAMPLES = 4_000_000
#: Monte Carlo: chunks of one campaign (one task each on the cluster).
MAX_CHUNKS = 100_000
#: ``nacgen tune``: evaluations of one search.
MAX_BUDGET = 100_000
#: ``nacgen margin``: the finest delay resolution, a share of the sample time.
MIN_RESOLUTION_SHARE = 1e-6

#: Python API: samples (runs x steps) of one call of the C closed loop.
MAX_CALL_SAMPLES = 20_000_000
#: Python API: controllers of one call of the C step batch.
MAX_BATCH = 1_000_000
#: Python API: steps of one step loop (about 2.8 hours of steps at 100 Hz).
MAX_LOOP_STEPS = 1_000_000_000
#: Python API: steps of the step loop per C call (a Ctrl-C is seen between calls).
LOOP_CHUNK = 100_000



def stated_number(x: float) -> str:
    """A number as the README writes it: ``1e6``, ``1e-5``, ``10`` (``%g`` without ``+0``)."""
    return re.sub(r"e\+?(-?)0*(\d)", r"e\1\2", f"{x:g}")


#: How docs/reliability.md states each bound: a phrase it must hold (whitespace-insensitive).
STATED = {
    "n1": f"n1 <= {DESIGN['n1']}",
    "n2": f"n2 <= {DESIGN['n2']}",
    "weights": f"{DESIGN['weights']:,} weights",
    "sample_time": f"sample time {stated_number(DESIGN['sample_time_min'])}.."
                   f"{stated_number(DESIGN['sample_time_max'])} s",
    "plant_substeps": f"at most {DESIGN['plant_substeps']} RK4 substeps a sample",
    "delay_line": f"{DESIGN['delay_line']:,} samples in the network's delay lines",
    "newton_iterations": f"{DESIGN['newton_iterations']} Newton iterations",
    "q_window": f"a Q-modification window of at most {DESIGN['q_window']:,} samples",
    "cl_points": f"at most {DESIGN['cl_points']} recorded points of concurrent learning",
    "run_steps": f"runs of at most {MAX_RUN_STEPS:,} samples",
    "delay_substeps": f"input delays of at most {MAX_DELAY_SUBSTEPS} RK4 substeps",
    "input_bound": f"|y|, |ybar|, |y_c| > {stated_number(INPUT_BOUND)}",
    "history_bound": f"the y history beyond {stated_number(INPUT_BOUND)} per entry",
    "param_bound": f"(non-finite, > {stated_number(PARAM_BOUND)}, a negative gain",
    "state_bound": f"1-norm is not finite and within {stated_number(STATE_BOUND)}",
    "command_bound": f"a command beyond {stated_number(COMMAND_BOUND)}",
    "slack": "`||V||`, `||W||` beyond twice their bounds, `|delta_c_hat|` beyond twice the "
             "magnitude limit" if INTEGRITY_SLACK == 2.0 else f"{INTEGRITY_SLACK:g} times",
    "runs": f"`--runs` at most {MAX_RUNS:,}",
    "chunk_size": f"`--chunk-size` at most {MAX_CHUNK_SIZE:,}",
    "chunk_samples": f"{MAX_CHUNK_SAMPLES:,} samples a chunk",
    "chunks": f"{MAX_CHUNKS:,} chunks a campaign",
    "budget": f"`--budget` at most {MAX_BUDGET:,}",
    "resolution": f"`--resolution` at least {stated_number(MIN_RESOLUTION_SHARE)} T_s",
    "call_samples": f"{MAX_CALL_SAMPLES:,} samples a call of the closed loop",
    "batch": f"{MAX_BATCH:,} controllers a call of the step batch",
    "loop_steps": f"{MAX_LOOP_STEPS:,} steps of the step loop",
    "workers": "`--workers` at most the usable cores",
}
