"""Hertz's elliptical contact from the two bodies' curvatures: the semi-axes, the pressure and the approach.

The first piece of the lateral model's normal contact: a wheel and a rail touching at a point whose
principal curvatures are aligned (x along the rolling direction, y across the rail). Each body's
curvature is 1/R in the plane of each axis, positive where the surface is convex at the contact and
negative where it is concave (a worn wheel's flange root, say). The relative curvatures are

    A = (1/R_wheel,x + 1/R_rail,x) / 2,    B = (1/R_wheel,y + 1/R_rail,y) / 2,

both > 0 for a contact of finite size. With the contact modulus 1/E* = (1 - nu_1^2)/E_1 + (1 - nu_2^2)/E_2,
the pressure is p = p0 sqrt(1 - x^2/a^2 - y^2/b^2) over the ellipse of semi-axes a (along x) and b,
P = (2/3) pi a b p0, and with e the ellipse's eccentricity (e^2 = 1 - (minor/major)^2) and K, E the
complete elliptic integrals of the first and second kind of modulus e, for a >= b (A <= B):

    A = p0 b (K - E) / (E* a^2 e^2),    B = p0 b ((a/b)^2 E - K) / (E* a^2 e^2),    delta = p0 b K / E*

(Johnson, Contact Mechanics, 1985, §4.2, in the form quoted from memory: background knowledge, to be
checked against the book; the ratio B/A = ((a/b)^2 E - K)/(K - E) is the one a contact-stress handbook's
table of these parameters gives, read in a public excerpt). The ratio fixes e; A then
fixes a^3 = 3 P (K - E) / (2 pi E* e^2 A). For A > B the axes swap. As e -> 0 they are the circle of
radius (3 P R / (4 E*))^(1/3), R = 1/(2A), with the approach a^2 / R (tests/unit/test_hertz.py holds
the circle, the inversion, and Greenwood's 1985 estimate a/b ≈ (B/A)^(2/3) at moderate ratios).
K and E come from scipy.special (``ellipk``, ``ellipe``, which take the
parameter m = e^2).

SI units: curvatures in 1/m, forces in N, moduli in Pa; the results in m and Pa.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy import optimize, special

from ttbsim.errors import TtbsimError


@dataclass(frozen=True)
class HertzContact:
    """A Hertz contact: the semi-axes along the rolling direction (``a_m``) and across it (``b_m``), the
    peak pressure, the approach of the two bodies and the contact modulus E*."""

    a_m: float
    b_m: float
    max_pressure_pa: float
    approach_m: float
    contact_modulus_pa: float


def contact_modulus_pa(e1_pa: float, nu1: float, e2_pa: float, nu2: float) -> float:
    """E* with 1/E* = (1 - nu_1^2)/E_1 + (1 - nu_2^2)/E_2."""
    for e, nu in ((e1_pa, nu1), (e2_pa, nu2)):
        if not (math.isfinite(e) and e > 0 and 0 <= nu < 0.5):
            raise TtbsimError(f"a Young's modulus of {e:g} Pa and Poisson's ratio {nu:g} are not an elastic "
                              "material (E > 0, 0 <= nu < 0.5)")
    return 1.0 / ((1 - nu1**2) / e1_pa + (1 - nu2**2) / e2_pa)


def _ratio(m: float) -> float:
    """B/A of an ellipse of parameter m = e^2 (the major axis along x): ((a/b)^2 E - K) / (K - E)."""
    k, e = special.ellipk(m), special.ellipe(m)
    return (e / (1.0 - m) - k) / (k - e)


def hertz_contact(normal_force_n: float, curvature_x_per_m: float, curvature_y_per_m: float,
                  contact_modulus: float) -> HertzContact:
    """The Hertz contact of a normal force under the relative curvatures A (x) and B (y), 1/m.

    ``curvature_x_per_m`` and ``curvature_y_per_m`` are the sums of the two bodies' curvatures in each
    plane, halved (A and B of the module docstring); both must be > 0.
    """
    a_c, b_c = float(curvature_x_per_m), float(curvature_y_per_m)
    if not (math.isfinite(a_c) and math.isfinite(b_c) and a_c > 0 and b_c > 0):
        raise TtbsimError(f"the relative curvatures A = {a_c:g} and B = {b_c:g} 1/m must both be > 0 for a "
                          "Hertz contact (a flat or conformal contact is not an ellipse)")
    if not (math.isfinite(normal_force_n) and normal_force_n >= 0):
        raise TtbsimError(f"the normal force {normal_force_n:g} N must be >= 0")
    if normal_force_n == 0:
        return HertzContact(0.0, 0.0, 0.0, 0.0, contact_modulus)
    swap = a_c > b_c  # the major axis lies along the smaller curvature
    small, large = (b_c, a_c) if swap else (a_c, b_c)
    ratio = large / small
    if ratio - 1.0 < 1e-8:  # B/A = 1 + 3 m / 4 + O(m^2): the circle, to within 1e-8 of the semi-axes
        m = 0.0
    else:  # _ratio grows from 1 at m = 0 to infinity as m -> 1
        lo, hi = 1e-10, 1.0 - 1e-16
        if _ratio(hi) < ratio:  # beyond double precision: the ellipse is a strip
            raise TtbsimError(f"the curvature ratio {ratio:.3g} is beyond what double precision resolves")
        m = optimize.brentq(lambda x: _ratio(x) - ratio, lo, hi, xtol=1e-15, rtol=8 * 2.2205e-16)
    k, e = special.ellipk(m), special.ellipe(m)
    if m == 0.0:
        major = (3.0 * normal_force_n / (8.0 * contact_modulus * small)) ** (1.0 / 3.0)  # the circle
    else:
        major = (3.0 * normal_force_n * (k - e) / (2.0 * math.pi * contact_modulus * m * small)) ** (1.0 / 3.0)
    minor = major * math.sqrt(1.0 - m)
    p0 = 3.0 * normal_force_n / (2.0 * math.pi * major * minor)
    approach = p0 * minor * k / contact_modulus
    a_m, b_m = (minor, major) if swap else (major, minor)
    return HertzContact(a_m, b_m, p0, approach, contact_modulus)
