"""The paper's case: parameters (23) and (25), reference (24), and the figures it reports.

Mendes, Kraus and de Pieri (2002), section "Simulation" and "Experiment". Everything here is
data restated from the paper; the shipped scenario ``paper`` (``load_scenario("paper")``, see
:func:`scara_pin.scenario.load_scenario`) runs it.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = [
    "EXPERIMENT_BOUNDARY_LAYER",
    "HOLD_TIME",
    "PAPER_GAINS",
    "PAPER_REFERENCE",
    "REPORTED",
    "PaperFigures",
]

PAPER_GAINS = {
    "k1": [10.0, 10.0],
    "k2": [1.0, 1.0],
    "switching_gain": [70.0, 50.0],
    "boundary_layer": [0.05, 0.15],
}
"""Parameters (23) of the simulated VS controller (u0 in N m, eps in units of sigma)."""

EXPERIMENT_BOUNDARY_LAYER = [0.10, 0.30]
"""Boundary layers (25) of the experiment on the real SCARA."""

PAPER_REFERENCE = {
    "kind": "lspb",
    "start": [0.0, 0.0],
    "goal": [2.0, 1.5],
    "max_velocity": [3.0, 3.0],
    "acceleration": [4.0, 4.0],
}
"""Reference (24): LSPB from theta_b to theta_e [rad], 3.0 rad/s, 4.0 rad/s^2 for both joints."""

HOLD_TIME = 0.5
"""Time the goal is held after the reference ends [s] (ours: the paper plots the settling)."""


class PaperFigures(NamedTuple):
    """Magnitudes the paper reports (it gives no per-joint split)."""

    max_abs_position_error: float
    max_abs_velocity_error: float
    chattering: str


REPORTED = {
    "simulation": PaperFigures(2.0e-3, 2.0e-2, "significant only at the beginning"),
    "experiment": PaperFigures(2.0e-2, 1.0e-1, "noisier torques throughout"),
}
