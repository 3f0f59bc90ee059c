"""What decides a campaign's table: the task (design, library, model), N, the seed, the chunks.

Plain frozen data: hashable, picklable, and with a canonical JSON form whose
SHA-256 identifies a campaign in its manifest (a resume must match it).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from nacgen import limits
from nacgen.montecarlo.errors import CampaignError

#: Runs per chunk by default: one C call each (about 75 MB of histories at 2000 steps).
CHUNK_SIZE = 250
#: The worker-side task of a nacgen design (:class:`nacgen.montecarlo.task.DesignTask`).
DESIGN_TASK = "nacgen.montecarlo.task:DesignTask"


def canonical_json(obj: Any) -> str:
    """The canonical JSON text of ``obj`` (sorted keys, no spaces), for hashing."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def sha256_text(text: str) -> str:
    """Hex SHA-256 of a UTF-8 text."""
    return hashlib.sha256(text.encode()).hexdigest()


def file_sha256(path: str | Path) -> str:
    """Hex SHA-256 of a file's bytes.

    Raises
    ------
    CampaignError
        The file cannot be read.
    """
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError as exc:
        raise CampaignError(f"cannot read {path} ({exc.strerror})") from None


@dataclass(frozen=True)
class TaskSpec:
    """How a worker builds the task of a campaign (built once per worker process).

    Attributes
    ----------
    design : str
        The design file (the client's path; a worker with an uploaded copy uses it).
    library : str
        The compiled library of the design (checked current by the client).
    files : tuple of (str, str)
        ``(path, sha256)`` of every file the task reads: the design file, the
        plant modules beside it, the library. Workers check what they load
        against these digests; ``ship="upload"`` sends these files.
    fingerprint : str
        The design record's fingerprint the library must carry.
    model_sha256 : str
        :meth:`~nacgen.montecarlo.model.CampaignModel.digest` of the client's
        model; a worker whose design samples other runs refuses to start.
    factory : str
        ``"module:callable"`` building the task (tests wrap the design task).
    options : tuple of (str, value)
        Further keyword options of the factory.
    """

    design: str
    library: str
    files: tuple[tuple[str, str], ...]
    fingerprint: str
    model_sha256: str
    factory: str = DESIGN_TASK
    options: tuple[tuple[str, Any], ...] = ()

    def digest(self) -> str:
        """SHA-256 of what decides the runs: factory, options, model, file contents."""
        return sha256_text(canonical_json({
            "factory": self.factory, "options": [list(o) for o in self.options],
            "model": self.model_sha256, "fingerprint": self.fingerprint,
            "files": sorted([Path(p).name, d] for p, d in self.files)}))


@dataclass(frozen=True)
class ChunkSpec:
    """A block of runs ``start .. start + count - 1`` of a campaign of seed ``seed``."""

    index: int
    start: int
    count: int
    seed: int

    @property
    def indices(self) -> range:
        """The run indices of the chunk."""
        return range(self.start, self.start + self.count)


def check_sizes(n_runs: int, seed: int, chunk_size: int, run_steps: int | None = None) -> None:
    """The sizes of a campaign, before anything is built (:mod:`nacgen.limits`).

    Raises
    ------
    CampaignError
        ``n_runs`` or ``chunk_size`` not an integer in range, ``seed`` not an integer
        >= 0, too many chunks, or (given the samples a run) too many samples a chunk.
    """
    for value, option, high in ((n_runs, "--runs", limits.MAX_RUNS),
                                (chunk_size, "--chunk-size", limits.MAX_CHUNK_SIZE)):
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= high:
            raise CampaignError(f"{option} must be an integer in 1..{high:,}, got {value!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise CampaignError(f"--seed must be an integer >= 0, got {seed!r}")
    chunks = -(-n_runs // chunk_size)
    if chunks > limits.MAX_CHUNKS:
        raise CampaignError(f"--runs {n_runs} in chunks of {chunk_size} are {chunks:,} chunks, "
                            f"above {limits.MAX_CHUNKS:,}: use --chunk-size "
                            f"{-(-n_runs // limits.MAX_CHUNKS)} or more")
    size = min(chunk_size, n_runs)
    if run_steps is not None and size * run_steps > limits.MAX_CHUNK_SAMPLES:
        raise CampaignError(f"--chunk-size {chunk_size}: {size} runs of {run_steps} samples "
                            f"are more than {limits.MAX_CHUNK_SAMPLES:,} samples a chunk (held "
                            f"in memory): use --chunk-size "
                            f"{max(1, limits.MAX_CHUNK_SAMPLES // run_steps)} or less")


@dataclass(frozen=True)
class CampaignSpec:
    """A campaign: its task, N runs, the seed S and the chunk size.

    The chunk size does not change the table, but it fixes the chunk files, so
    a resume uses the campaign's own.
    """

    task: TaskSpec
    n_runs: int
    seed: int
    chunk_size: int = CHUNK_SIZE

    def __post_init__(self) -> None:
        check_sizes(self.n_runs, self.seed, self.chunk_size)

    @property
    def n_chunks(self) -> int:
        """Number of chunks (the last may be shorter)."""
        return -(-self.n_runs // self.chunk_size)

    def chunk(self, index: int) -> ChunkSpec:
        """Chunk number ``index``."""
        start = index * self.chunk_size
        return ChunkSpec(index, start, min(self.chunk_size, self.n_runs - start), self.seed)

    def chunks(self) -> Iterator[ChunkSpec]:
        """Every chunk, in order."""
        return (self.chunk(i) for i in range(self.n_chunks))

    def identity(self) -> dict[str, Any]:
        """What a resume must match (the manifest's identity)."""
        return {"seed": self.seed, "n_runs": self.n_runs, "chunk_size": self.chunk_size,
                "task_sha256": self.task.digest()}

    def campaign_id(self) -> str:
        """A short hash of :meth:`identity`, stamped into every chunk file."""
        return campaign_id(self.identity())


def campaign_id(identity: dict[str, Any]) -> str:
    """The campaign id of an identity (seed, N, chunk size, task digest): a short hash."""
    return sha256_text(canonical_json(identity))[:16]
