"""How good a velocity estimate is against the true velocity: its lag and its noise."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..errors import InvalidArgument

__all__ = ["EstimateQuality", "estimate_quality"]


class EstimateQuality(NamedTuple):
    """Per joint (arrays of size nv).

    Attributes:
        lag: the delay ``d`` [s] minimising ``rms(v_est(t) - v(t - d))`` over the window.
        rms_error: ``rms(v_est - v)`` [rad/s or m/s], the lag included.
        noise: the rms of the high-passed remainder ``v_est(t) - v(t - lag)`` (its moving mean
            over ``smoothing`` removed) [rad/s or m/s]: what the estimate adds that no delay explains.
    """

    lag: np.ndarray
    rms_error: np.ndarray
    noise: np.ndarray


def estimate_quality(
    estimate: np.ndarray, truth: np.ndarray, period: float, *, max_lag: float = 0.01, smoothing: float = 0.02
) -> EstimateQuality:
    """The lag and noise of ``estimate`` against ``truth``, (N, nv) arrays sampled every ``period`` [s].

    The lag is searched on a grid of ``period / 20`` over ``[-max_lag, max_lag]``, the truth
    delayed by linear interpolation between samples; the first and last ``max_lag`` are left out.

    Raises:
        InvalidArgument: other shapes, too few samples for the window, or a period/window <= 0.
    """
    estimate, truth = np.asarray(estimate, dtype=float), np.asarray(truth, dtype=float)
    if estimate.shape != truth.shape or estimate.ndim != 2:
        raise InvalidArgument(f"estimate and truth must be (N, nv) of one shape, got {estimate.shape}, {truth.shape}")
    if not (period > 0 and max_lag > 0 and smoothing > 0):
        raise InvalidArgument("period, max_lag and smoothing must be > 0 [s]")
    margin = int(np.ceil(max_lag / period)) + 1
    if estimate.shape[0] <= 2 * margin + 2:
        raise InvalidArgument(f"{estimate.shape[0]} samples are too few for a lag search of +-{max_lag} s")
    ticks = np.arange(estimate.shape[0], dtype=float)
    inside = slice(margin, estimate.shape[0] - margin)
    shifts = np.arange(-max_lag, max_lag + period / 40, period / 20)
    nv = estimate.shape[1]
    lag, noise = np.empty(nv), np.empty(nv)
    width = max(1, round(smoothing / period))
    kernel = np.ones(width) / width
    for j in range(nv):
        delayed = [np.interp(ticks - shift / period, ticks, truth[:, j])[inside] for shift in shifts]
        errors = [float(np.mean((estimate[inside, j] - d) ** 2)) for d in delayed]
        best = int(np.argmin(errors))
        lag[j] = shifts[best]
        remainder = estimate[inside, j] - delayed[best]
        noise[j] = float(np.sqrt(np.mean((remainder - np.convolve(remainder, kernel, mode="same"))[width:-width] ** 2)))
    rms_error = np.sqrt(np.mean((estimate[inside] - truth[inside]) ** 2, axis=0))
    return EstimateQuality(lag=lag, rms_error=rms_error, noise=noise)
