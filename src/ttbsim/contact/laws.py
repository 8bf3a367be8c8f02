"""Vertical wheel–rail contact laws (docs/explanation/model.md §4): each defined once, here, for both engines.

Compression delta = Zw - u_r(x) - r(x) (m, positive = wheel pressed into the rail); forces are
positive in compression. Per wheel, Hertz: P = (delta / G)^(3/2) for delta > 0, else 0. A planar
wheelset carries two wheels in parallel, so the axle force is 2 P. The linearised law (the paper's)
is a spring of stiffness k_H = (3/2) P0w^(1/3) / G per wheel, the tangent of the Hertz law at the
static wheel load P0w: P = k_H * delta, clipped at 0 with separation, pulling without it.

G (m/N^(2/3)) after Zhai, Vehicle–Track Coupled Dynamics: worn ("abrasion type") tread
G = 3.86 R^-0.115 1e-8, conical tread G = 4.57 R^-0.149 1e-8, R the wheel radius in m.

Every law is a :class:`ContactLaw` in :data:`LAWS`, chosen by :func:`select` (which raises on a
combination it does not know). Its ``axle`` function is the law: written with numpy ufuncs only, so
that the reference engine evaluates it on arrays and the compiled loop compiles the very same
function for scalars (``ttbsim.integrate.kernel.newton``). A new law is one entry here plus its
functions; the compiled loop refuses to import if its dispatch does not cover every entry.

The contact Newton of the compiled loop needs the slope d(axle force)/d(compression) to be
non-negative and finite: it factors I + S D S with S = diag(slope)^(1/2) (the Woodbury form of
the Newton update). Every law here is non-decreasing in compression; :func:`check_slope`
states the requirement as code, the unit tests hold every law to it, and the compiled Newton
reports a negative or non-finite slope as a failure rather than taking its square root.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ttbsim.errors import TtbsimError

WHEELS_PER_AXLE = 2


def contact_coefficient(tread: Literal["worn", "conical"], radius_m: np.ndarray | float) -> np.ndarray:
    """Hertz contact constant G, m/N^(2/3), per wheel."""
    r = np.asarray(radius_m, dtype=float)
    if tread == "worn":
        return 3.86 * r**-0.115 * 1e-8
    if tread == "conical":
        return 4.57 * r**-0.149 * 1e-8
    raise TtbsimError(f"contact.tread '{tread}' is unknown; use 'worn' or 'conical'")


def linearized_stiffness(static_wheel_load_n: np.ndarray, g_coeff: np.ndarray) -> np.ndarray:
    """k_H = (3/2) P0w^(1/3) / G per wheel, N/m."""
    return 1.5 * np.cbrt(static_wheel_load_n) / g_coeff


# -- the laws: axle force (N) and slope (N/m) of a compression d (m), per wheelset -------------------
# g: Hertz constant G per wheel (m/N^(2/3)); k: the linearised stiffness k_H per wheel (N/m).
# Arguments may be numpy arrays (broadcast) or scalars (the compiled loop).

def hertz_axle(d, g, k):
    """Hertz, separating: 2 (d/G)^(3/2) and its slope 2 (3/2) (d/G)^(1/2) / G; zero for d <= 0."""
    root = np.sqrt(np.maximum(d, 0.0) / g)
    return WHEELS_PER_AXLE * root**3, WHEELS_PER_AXLE * 1.5 * root / g


def linear_separating_axle(d, g, k):
    """The paper's linearised spring 2 k_H d for d > 0; zero (lifted off) for d <= 0."""
    kk = WHEELS_PER_AXLE * k
    return kk * np.maximum(d, 0.0), kk * (d > 0.0)


def linear_axle(d, g, k):
    """The linearised spring 2 k_H d in compression and in tension (the wheel never lifts)."""
    kk = WHEELS_PER_AXLE * k
    return kk * d, kk + 0.0 * d


def hertz_static(load_n, g, k):
    """Compression of a wheelset carrying axle load ``load_n`` under the Hertz law (its inverse)."""
    return g * (load_n / WHEELS_PER_AXLE) ** (2.0 / 3.0)


def linear_static(load_n, g, k):
    """Compression of a wheelset carrying axle load ``load_n`` on the linearised spring."""
    return (load_n / WHEELS_PER_AXLE) / k


@dataclass(frozen=True)
class ContactLaw:
    """One law: its scenario name (``contact.model`` and ``contact.separation``) and its functions.

    ``axle(d, g, k) -> (force, slope)``, ``static(load, g, k) -> d`` (the compression that carries
    a load). ``code`` is the law's position in :data:`LAWS`, what the compiled loop branches on.
    """

    model: str
    separation: bool
    axle: Callable
    static: Callable
    description: str

    @property
    def code(self) -> int:
        return LAWS.index(self)


LAWS: tuple[ContactLaw, ...] = (
    ContactLaw("hertz", True, hertz_axle, hertz_static, "nonlinear Hertz, the wheel lifts off"),
    ContactLaw("hertz-linearized", True, linear_separating_axle, linear_static,
               "linearised Hertz spring (tangent at the static load), the wheel lifts off"),
    ContactLaw("hertz-linearized", False, linear_axle, linear_static,
               "linearised Hertz spring (tangent at the static load), holding in tension too"),
)


def select(model: str, separation: bool) -> ContactLaw:
    """The law of ``contact.model`` and ``contact.separation``; one sentence if there is none."""
    for law in LAWS:
        if law.model == model and law.separation == bool(separation):
            return law
    known = "; ".join(f'model = "{law.model}", separation = {str(law.separation).lower()}' for law in LAWS)
    raise TtbsimError(f'contact.model = "{model}" with contact.separation = {str(bool(separation)).lower()} '
                      f"is not a contact law ttbsim has; use one of: {known}")


def check_slope(slope: np.ndarray) -> bool:
    """True if every slope is finite and >= 0, what the compiled contact Newton requires."""
    s = np.asarray(slope, dtype=float)
    return bool(np.all(np.isfinite(s) & (s >= 0.0)))


@dataclass(frozen=True)
class AxleContact:
    """The contact of every wheelset of a train: its law and the law's constants per wheelset."""

    law: ContactLaw
    g_coeff: np.ndarray            # per wheelset, m/N^(2/3)
    stiffness_n_per_m: np.ndarray  # the linearised stiffness per wheel, N/m (used by the linear laws)

    @classmethod
    def build(cls, model: str, separation: bool, tread: Literal["worn", "conical"], radius_m: np.ndarray,
              static_axle_load_n: np.ndarray) -> AxleContact:
        g = contact_coefficient(tread, radius_m)
        k = linearized_stiffness(np.asarray(static_axle_load_n) / WHEELS_PER_AXLE, g)
        return cls(select(model, separation), g, k)

    def force_and_slope(self, compression_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Axle force (N) and slope (N/m) of compressions (n_w,) or (n_w, B)."""
        extra = (1,) * (np.ndim(compression_m) - 1)
        return self.law.axle(compression_m, self.g_coeff.reshape(-1, *extra),
                             self.stiffness_n_per_m.reshape(-1, *extra))

    def static_compression_m(self, axle_load_n: np.ndarray) -> np.ndarray:
        """Compression that carries ``axle_load_n`` per wheelset (the inverse of the law)."""
        return self.law.static(np.asarray(axle_load_n, dtype=float), self.g_coeff, self.stiffness_n_per_m)

    def tangent_stiffness_n_per_m(self, axle_load_n: np.ndarray) -> np.ndarray:
        """Axle contact stiffness at the given load (N/m)."""
        return self.force_and_slope(self.static_compression_m(axle_load_n))[1]
