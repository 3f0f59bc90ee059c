"""Statistics of a campaign: the exact binomial interval and percentiles."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.stats import beta

from nacgen.montecarlo.errors import CampaignError


def clopper_pearson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The exact (Clopper-Pearson) interval of a binomial proportion k / n.

    Parameters
    ----------
    k : int
        Successes (healthy runs), ``0 <= k <= n``.
    n : int
        Trials (runs), ``n >= 1``.
    confidence : float
        Coverage, in (0, 1).

    Returns
    -------
    (float, float)
        ``Beta(a/2; k, n-k+1)`` and ``Beta(1-a/2; k+1, n-k)`` quantiles, with
        a = 1 - confidence; lower = 0 at k = 0 and upper = 1 at k = n.
    """
    if n < 1 or not 0 <= k <= n:
        raise CampaignError(f"clopper_pearson needs 0 <= k <= n, n >= 1; got k={k}, n={n}")
    if not 0 < confidence < 1:
        raise CampaignError(f"confidence must be in (0, 1), got {confidence}")
    alpha = 1.0 - confidence
    lower = 0.0 if k == 0 else float(beta.ppf(alpha / 2, k, n - k + 1))
    upper = 1.0 if k == n else float(beta.ppf(1 - alpha / 2, k + 1, n - k))
    return lower, upper


def describe(values: Sequence[float]) -> dict[str, float | int | None]:
    """p50, p95, p99, max and mean of the finite values; counts of finite and non-finite."""
    arr = np.asarray(values, dtype=float)
    finite = arr[np.isfinite(arr)]
    out: dict[str, float | int | None] = {"n_finite": int(finite.size),
                                          "n_nonfinite": int(arr.size - finite.size)}
    if finite.size == 0:
        return {**out, "p50": None, "p95": None, "p99": None, "max": None, "mean": None}
    p50, p95, p99 = np.percentile(finite, [50, 95, 99])
    return {**out, "p50": float(p50), "p95": float(p95), "p99": float(p99),
            "max": float(finite.max()), "mean": float(finite.mean())}
