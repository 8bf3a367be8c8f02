"""Vertical wheel–rail contact (MODEL.md §4).

Compression delta = Zw - u_r(x) - r(x) (m, positive = wheel pressed into the rail); the force is
positive in compression. Per wheel, Hertz: P = (delta / G)^(3/2) for delta > 0, else 0. A planar
wheelset carries two wheels in parallel, so the axle force is 2 P. The linearised law (the paper's)
is a spring of stiffness k_H = (3/2) P0w^(1/3) / G per wheel, the tangent of the Hertz law at the
static wheel load P0w, acting on the compression: P = k_H * delta (clipped at 0 with separation).

G (m/N^(2/3)) after Zhai, Vehicle–Track Coupled Dynamics: worn ("abrasion type") tread
G = 3.86 R^-0.115 1e-8, conical tread G = 4.57 R^-0.149 1e-8, R the wheel radius in m.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

WHEELS_PER_AXLE = 2


def contact_coefficient(tread: Literal["worn", "conical"], radius_m: np.ndarray | float) -> np.ndarray:
    """Hertz contact constant G, m/N^(2/3), per wheel."""
    r = np.asarray(radius_m, dtype=float)
    if tread == "worn":
        return 3.86 * r**-0.115 * 1e-8
    if tread == "conical":
        return 4.57 * r**-0.149 * 1e-8
    raise ValueError(f"unknown tread '{tread}'; use 'worn' or 'conical'")


def contact_force(compression_m: np.ndarray, g_coeff: np.ndarray) -> np.ndarray:
    """Hertz force per wheel, N: (delta/G)^(3/2) for delta > 0, else 0."""
    d = np.maximum(np.asarray(compression_m, dtype=float), 0.0)
    return (d / g_coeff) ** 1.5


def linearized_stiffness(static_wheel_load_n: np.ndarray, g_coeff: np.ndarray) -> np.ndarray:
    """k_H = (3/2) P0w^(1/3) / G per wheel, N/m."""
    return 1.5 * np.cbrt(static_wheel_load_n) / g_coeff


@dataclass(frozen=True)
class AxleContact:
    """The contact law of every wheelset, as axle forces (two wheels per axle)."""

    model: Literal["hertz", "hertz-linearized"]
    separation: bool
    g_coeff: np.ndarray          # per wheelset, m/N^(2/3)
    stiffness_n_per_m: np.ndarray  # linearised per wheel (used by "hertz-linearized")

    @classmethod
    def build(cls, model, separation, tread, radius_m, static_axle_load_n) -> "AxleContact":
        g = contact_coefficient(tread, radius_m)
        k = linearized_stiffness(np.asarray(static_axle_load_n) / WHEELS_PER_AXLE, g)
        return cls(model, bool(separation), g, k)

    def force_and_slope(self, compression_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Axle force (N) and its derivative d force / d compression (N/m)."""
        d = compression_m
        extra = (1,) * (np.ndim(d) - 1)  # compression may carry batch columns: (n_w, B)
        if self.model == "hertz":
            g = self.g_coeff.reshape(-1, *extra)
            root = np.sqrt(np.maximum(d, 0.0) / g)
            return WHEELS_PER_AXLE * root**3, WHEELS_PER_AXLE * 1.5 * root / g
        k = (WHEELS_PER_AXLE * self.stiffness_n_per_m).reshape(-1, *extra)
        force = k * d
        if self.separation:
            lifted = d <= 0.0
            return np.where(lifted, 0.0, force), np.where(lifted, 0.0, k)
        return force, np.broadcast_to(k, np.shape(d))

    def static_compression_m(self, axle_load_n: np.ndarray) -> np.ndarray:
        """Compression that carries ``axle_load_n`` (inverse of the law)."""
        p = np.asarray(axle_load_n) / WHEELS_PER_AXLE
        if self.model == "hertz":
            return self.g_coeff * p ** (2.0 / 3.0)
        return p / self.stiffness_n_per_m

    def tangent_stiffness_n_per_m(self, axle_load_n: np.ndarray) -> np.ndarray:
        """Axle contact stiffness at the given load (N/m)."""
        return self.force_and_slope(self.static_compression_m(axle_load_n))[1]
