"""Element matrices and shape functions of the 2-node Euler–Bernoulli (Hermite) beam.

DOFs per node: (w, theta) with theta = dw/dx; w is positive downward (docs/explanation/model.md §1), x along the
track. Units: EI in N m^2, length in m, mass per length in kg/m; matrices in N/m, N, N m (stiffness)
and kg, kg m, kg m^2 (mass). Reference: Przemieniecki, Theory of Matrix Structural Analysis (1968),
§5 and §11; the consistent mass matrix is the textbook m*l/420 form.
"""

from __future__ import annotations

import numpy as np


def beam_stiffness(ei_n_m2: float, length_m: float) -> np.ndarray:
    """Bending stiffness matrix, shape (4, 4), of an EB beam element."""
    l = length_m
    return (ei_n_m2 / l**3) * np.array(
        [
            [12.0, 6.0 * l, -12.0, 6.0 * l],
            [6.0 * l, 4.0 * l * l, -6.0 * l, 2.0 * l * l],
            [-12.0, -6.0 * l, 12.0, -6.0 * l],
            [6.0 * l, 2.0 * l * l, -6.0 * l, 4.0 * l * l],
        ]
    )


def beam_consistent_mass(mass_kg_per_m: float, length_m: float) -> np.ndarray:
    """Consistent mass matrix, shape (4, 4), of an EB beam element."""
    l = length_m
    return (mass_kg_per_m * l / 420.0) * np.array(
        [
            [156.0, 22.0 * l, 54.0, -13.0 * l],
            [22.0 * l, 4.0 * l * l, 13.0 * l, -3.0 * l * l],
            [54.0, 13.0 * l, 156.0, -22.0 * l],
            [-13.0 * l, -3.0 * l * l, -22.0 * l, 4.0 * l * l],
        ]
    )


def hermite_shape(xi: np.ndarray, length_m: float) -> np.ndarray:
    """Cubic Hermite shape functions at local coordinates ``xi`` in [0, 1], shape (..., 4).

    w(xi) = N @ (w_i, theta_i, w_j, theta_j). The same vector distributes a point force P at xi
    onto the element's nodal forces (P * N), which is work-consistent.
    """
    xi = np.asarray(xi, dtype=float)
    xi2 = xi * xi
    xi3 = xi2 * xi
    return np.stack(
        [
            1.0 - 3.0 * xi2 + 2.0 * xi3,
            length_m * (xi - 2.0 * xi2 + xi3),
            3.0 * xi2 - 2.0 * xi3,
            length_m * (xi3 - xi2),
        ],
        axis=-1,
    )


def hermite_shape_derivative(xi: np.ndarray, length_m: float) -> np.ndarray:
    """d N / d x of :func:`hermite_shape` (1/m for the w terms, 1 for the theta terms), shape (..., 4)."""
    xi = np.asarray(xi, dtype=float)
    xi2 = xi * xi
    return np.stack(
        [
            (-6.0 * xi + 6.0 * xi2) / length_m,
            1.0 - 4.0 * xi + 3.0 * xi2,
            (6.0 * xi - 6.0 * xi2) / length_m,
            3.0 * xi2 - 2.0 * xi,
        ],
        axis=-1,
    )


def spring(k: float) -> np.ndarray:
    """Two-point spring (or damper) between two DOFs, shape (2, 2)."""
    return k * np.array([[1.0, -1.0], [-1.0, 1.0]])
