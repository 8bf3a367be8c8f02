"""Kalker's creepage coefficients of the linear theory of rolling contact, for elliptical contact areas.

For small creepages (xi longitudinal, eta lateral, phi spin, 1/m) the tangential forces of a Hertz
contact of semi-axes a (along the rolling direction) and b, with the combined shear modulus G, are

    F_x = -G a b C11 xi,    F_y = -G a b C22 eta - G (a b)^(3/2) C23 phi

(Kalker 1967; the form as commonly quoted, background knowledge, to be checked; the sign convention
of the forces on the wheel varies between authors). The dimensionless coefficients C_ij depend on the
ratio a/b and Poisson's ratio nu only.

**Source.** Kalker, *Three-dimensional elastic bodies in rolling contact* (Kluwer, 1990), Table E.3:
C11, C22 and C23 at g = 0.1, 0.2, ..., 1.0 and nu = 0, 0.25, 0.5, with g = a/b for a <= b and g = b/a
for a >= b. The numbers below were read from the table as the CONTACT program reproduces it
(E.A.H. Vollebregt, Vtech CMCC, Apache-2.0: its ``linrol`` routine, in two files). The two files
differ in one entry, C23 at a/b = 0.8 and nu = 0.25 (1.25 in one, 1.15 in the other). 1.25 is kept:
the column rises by 0.10-0.11 a row on either side, and ``tests/unit/test_kalker.py`` holds every
entry of the a <= b half within 0.04 of the mean of its neighbours, which 1.15 misses by 0.10. The
book itself was not read. C33, the spin coefficient of the spin moment, is not in that table and is
not given here.

Between the table's rows the coefficients are interpolated linearly in g; between its three
Poisson's ratios, 1/C_ij is interpolated by the parabola through them, as CONTACT does (its own
comment questions the choice; at the nu = 0.28 of steel the parabola and a straight line between
0.25 and 0.5 differ by up to 1.65 %: see the test). Outside 0.1 <= a/b <= 10 the coefficients follow
asymptotes that are not taken here: a ratio there is refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ttbsim.errors import TtbsimError

#: The table's rows: g = min(a/b, b/a).
G_ROWS = np.round(np.arange(1, 11) / 10.0, 1)
#: The table's Poisson's ratios.
NU_COLUMNS = np.array([0.0, 0.25, 0.5])

# Kalker (1990), Table E.3 (see the module docstring). Rows g = 0.1 .. 1.0; each row C11, C22, C23 at
# nu = 0, 0.25, 0.5.
_A_LE_B = np.array([  # a <= b, g = a/b
    [2.51, 3.31, 4.85, 2.51, 2.52, 2.53, 0.334, 0.473, 0.731],
    [2.59, 3.37, 4.81, 2.59, 2.63, 2.66, 0.483, 0.603, 0.809],
    [2.68, 3.44, 4.80, 2.68, 2.75, 2.81, 0.607, 0.715, 0.889],
    [2.78, 3.53, 4.82, 2.78, 2.88, 2.98, 0.720, 0.823, 0.977],
    [2.88, 3.62, 4.83, 2.88, 3.01, 3.14, 0.827, 0.929, 1.07],
    [2.98, 3.72, 4.91, 2.98, 3.14, 3.31, 0.930, 1.03, 1.18],
    [3.09, 3.81, 4.97, 3.09, 3.28, 3.48, 1.03, 1.14, 1.29],
    [3.19, 3.91, 5.05, 3.19, 3.41, 3.65, 1.13, 1.25, 1.40],
    [3.29, 4.01, 5.12, 3.29, 3.54, 3.82, 1.23, 1.36, 1.51],
    [3.40, 4.12, 5.20, 3.40, 3.67, 3.98, 1.33, 1.47, 1.63],
])
_A_GE_B = np.array([  # a >= b, g = b/a
    [10.7, 11.7, 12.9, 10.7, 12.8, 16.0, 12.2, 14.6, 18.0],
    [6.96, 7.78, 8.82, 6.96, 8.14, 9.79, 5.72, 6.63, 7.89],
    [5.57, 6.34, 7.34, 5.57, 6.40, 7.51, 3.79, 4.32, 5.01],
    [4.84, 5.57, 6.57, 4.84, 5.48, 6.31, 2.88, 3.24, 3.70],
    [4.37, 5.10, 6.11, 4.37, 4.90, 5.56, 2.35, 2.62, 2.96],
    [4.06, 4.78, 5.80, 4.06, 4.50, 5.04, 2.01, 2.23, 2.50],
    [3.82, 4.54, 5.58, 3.82, 4.21, 4.67, 1.76, 1.95, 2.18],
    [3.65, 4.36, 5.42, 3.65, 3.99, 4.39, 1.58, 1.75, 1.94],
    [3.51, 4.22, 5.30, 3.51, 3.81, 4.16, 1.44, 1.59, 1.77],
    [3.40, 4.12, 5.20, 3.40, 3.67, 3.98, 1.33, 1.47, 1.63],
])


def table(a_over_b_at_most_one: bool) -> np.ndarray:
    """The table's half (a <= b, or a >= b) as (10 rows g, 3 coefficients C11 C22 C23, 3 nu)."""
    half = _A_LE_B if a_over_b_at_most_one else _A_GE_B
    return half.reshape(10, 3, 3).copy()


@dataclass(frozen=True)
class KalkerCoefficients:
    c11: float
    c22: float
    c23: float


def kalker_coefficients(a_over_b: float, nu: float) -> KalkerCoefficients:
    """C11, C22 and C23 of Kalker's linear theory at the ratio a/b of the contact's semi-axes (a along
    the rolling direction) and Poisson's ratio ``nu`` (module docstring).

    Raises
    ------
    TtbsimError
        For a/b outside 0.1 .. 10 (the table's range) or nu outside 0 .. 0.5.
    """
    if not (math.isfinite(a_over_b) and 0.1 - 1e-12 <= a_over_b <= 10.0 + 1e-9):
        raise TtbsimError(f"a/b = {a_over_b:g} lies outside 0.1 .. 10, the range of Kalker's table of creepage "
                          "coefficients (the contact is more slender than the table covers)")
    if not (math.isfinite(nu) and 0.0 <= nu <= 0.5):
        raise TtbsimError(f"Poisson's ratio {nu:g} lies outside 0 .. 0.5, the range of Kalker's table")
    narrow = a_over_b <= 1.0
    g = a_over_b if narrow else 1.0 / a_over_b
    half = table(narrow)  # (g, coefficient, nu)
    at_g = np.array([[np.interp(g, G_ROWS, half[:, i, j]) for j in range(3)] for i in range(3)])
    # the parabola through 1/C at nu = 0, 0.25, 0.5 (Lagrange's form)
    n0, n1, n2 = NU_COLUMNS
    weights = np.array([(nu - n1) * (nu - n2) / ((n0 - n1) * (n0 - n2)),
                        (nu - n0) * (nu - n2) / ((n1 - n0) * (n1 - n2)),
                        (nu - n0) * (nu - n1) / ((n2 - n0) * (n2 - n1))])
    inverse = (1.0 / at_g) @ weights
    c11, c22, c23 = 1.0 / inverse
    return KalkerCoefficients(float(c11), float(c22), float(c23))
