"""The statistics the project reports: sample std, standard error and 95 % intervals of a
mean (normal approximation), for `evaluate`'s summaries, `plot`'s figures and tables and
`compare`'s paired difference."""

from __future__ import annotations

import math

import numpy as np

Z95 = 1.959963984540054  # the normal distribution's 97.5 % quantile


def sample_std(x: np.ndarray) -> float:
    """The sample standard deviation (ddof 1) of `x[n]`; 0 for n < 2."""
    return float(x.std(ddof=1)) if x.shape[0] > 1 else 0.0


def ci95_half_width(std: float, n: int) -> float:
    """Half the width of the normal-approximation 95 % CI of a mean; NaN for n < 2."""
    return Z95 * std / math.sqrt(n) if n > 1 else float("nan")


def mean_ci95(x: np.ndarray) -> tuple[float, float, float]:
    """(mean, low, high): the mean of `x[n]` and its 95 % CI (NaN bounds for n < 2)."""
    mean = float(np.mean(x))
    half = ci95_half_width(sample_std(x), x.shape[0])
    return mean, mean - half, mean + half


def summary(name: str, x: np.ndarray) -> dict[str, float]:
    """`{name}_mean`, `{name}_std` and `{name}_stderr` of `x[n]`."""
    n = x.shape[0]
    std = sample_std(x)
    return {f"{name}_mean": float(x.mean()), f"{name}_std": std,
            f"{name}_stderr": std / math.sqrt(n) if n else float("nan")}
