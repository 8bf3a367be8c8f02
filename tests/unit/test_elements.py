"""Hermite (Euler–Bernoulli) beam element: stiffness, consistent mass, shape functions.

Every expected value is the textbook closed form, written out here: rigid-body modes, the
cantilever tip flexibility, the integrals K = ∫ EI N''^T N'' dx and M = ∫ m N^T N dx, and the
statics of a point load distributed with P·N (Przemieniecki 1968, §5 and §11).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import null_space

from ttbsim.model.elements import beam_consistent_mass, beam_stiffness, hermite_shape, spring

EI = 1.3254e7  # N m^2, both rails of docs/explanation/parameters.md §2 (any positive value would do)
MU = 121.28  # kg/m, both rails
LENGTHS = [0.64, 1.0, 3.7]  # m; 0.64 is the model's element, the others catch l-power slips

# Gauss–Legendre with 5 points integrates polynomials up to degree 9 exactly: N^T N is degree 6.
GAUSS_X, GAUSS_W = np.polynomial.legendre.leggauss(5)
XI_G = 0.5 * (GAUSS_X + 1.0)
W_G = 0.5 * GAUSS_W


def rigid_translation() -> np.ndarray:
    return np.array([1.0, 0.0, 1.0, 0.0])


def rigid_rotation(l: float) -> np.ndarray:
    """w = x * theta about node i: (w_i, th_i, w_j, th_j) = (0, 1, l, 1)."""
    return np.array([0.0, 1.0, l, 1.0])


def hermite_second_derivative(xi: np.ndarray, l: float) -> np.ndarray:
    """d^2 N / dx^2 of the cubic Hermite functions, written independently of the package."""
    return np.stack(
        [(-6.0 + 12.0 * xi) / l**2, (-4.0 + 6.0 * xi) / l, (6.0 - 12.0 * xi) / l**2, (6.0 * xi - 2.0) / l],
        axis=-1,
    )


# -- stiffness --------------------------------------------------------------------------------
@pytest.mark.parametrize("l", LENGTHS)
def test_stiffness_symmetric_with_two_rigid_body_modes(l):
    k = beam_stiffness(EI, l)
    assert k.shape == (4, 4)
    np.testing.assert_allclose(k, k.T, rtol=0, atol=1e-12 * np.abs(k).max())
    scale = np.abs(k).max()
    # rigid translation and rigid rotation store no strain energy
    np.testing.assert_allclose(k @ rigid_translation(), 0.0, atol=1e-12 * scale)
    np.testing.assert_allclose(k @ rigid_rotation(l), 0.0, atol=1e-12 * scale * l)
    # ... and they are the whole null space: rank 2, other eigenvalues positive
    ns = null_space(k, rcond=1e-10)
    assert ns.shape[1] == 2
    basis = np.column_stack([rigid_translation(), rigid_rotation(l)])
    # the null space equals span(basis): projecting the basis onto it changes nothing
    np.testing.assert_allclose(ns @ (ns.T @ basis), basis, atol=1e-10)
    assert np.sum(np.linalg.eigvalsh(k) > 1e-9 * scale) == 2


@pytest.mark.parametrize("l", LENGTHS)
def test_stiffness_gives_cantilever_tip_flexibility(l):
    """Clamp node i; a tip force P gives w = P l^3/(3EI), theta = P l^2/(2EI) (exact for EB)."""
    k = beam_stiffness(EI, l)
    p = 1.0e4
    u = np.linalg.solve(k[2:, 2:], np.array([p, 0.0]))
    np.testing.assert_allclose(u, [p * l**3 / (3 * EI), p * l**2 / (2 * EI)], rtol=1e-12)


@pytest.mark.parametrize("l", LENGTHS)
def test_stiffness_is_integral_of_curvature_energy(l):
    b = hermite_second_derivative(XI_G, l)  # (5, 4)
    expected = EI * l * np.einsum("g,ga,gb->ab", W_G, b, b)
    np.testing.assert_allclose(beam_stiffness(EI, l), expected, rtol=1e-12, atol=1e-9 * EI / l**3)


# -- mass -------------------------------------------------------------------------------------
@pytest.mark.parametrize("l", LENGTHS)
def test_consistent_mass_symmetric_with_total_mass(l):
    m = beam_consistent_mass(MU, l)
    np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-14 * np.abs(m).max())
    one = rigid_translation()
    # kinetic energy of a rigid translation at unit speed: 1^T M 1 = m l
    assert one @ m @ one == pytest.approx(MU * l, rel=1e-12)
    # the vertical inertia force of a rigid translation: nodal forces sum to m l
    assert (m @ one)[[0, 2]].sum() == pytest.approx(MU * l, rel=1e-12)
    # rigid rotation about node i: integral of m x^2 dx = m l^3 / 3
    rot = rigid_rotation(l)
    assert rot @ m @ rot == pytest.approx(MU * l**3 / 3.0, rel=1e-12)
    assert np.all(np.linalg.eigvalsh(m) > 0.0)


@pytest.mark.parametrize("l", LENGTHS)
def test_consistent_mass_is_integral_of_shape_functions(l):
    n = hermite_shape(XI_G, l)  # the package's N ...
    expected = MU * l * np.einsum("g,ga,gb->ab", W_G, n, n)
    np.testing.assert_allclose(beam_consistent_mass(MU, l), expected, rtol=1e-12, atol=1e-12 * MU * l)
    # ... and independently the classical entries (m l / 420) (156, 22 l, 54, -13 l, 4 l^2, -3 l^2)
    m = beam_consistent_mass(MU, l)
    c = MU * l / 420.0
    assert m[0, 0] == pytest.approx(156 * c)
    assert m[0, 1] == pytest.approx(22 * l * c)
    assert m[0, 2] == pytest.approx(54 * c)
    assert m[0, 3] == pytest.approx(-13 * l * c)
    assert m[1, 1] == pytest.approx(4 * l * l * c)
    assert m[1, 3] == pytest.approx(-3 * l * l * c)


# -- shape functions --------------------------------------------------------------------------
XI = np.linspace(0.0, 1.0, 23)


@pytest.mark.parametrize("l", LENGTHS)
def test_shape_partition_of_unity_and_nodal_values(l):
    n = hermite_shape(XI, l)
    assert n.shape == (len(XI), 4)
    # a rigid translation is interpolated exactly: N_wi + N_wj = 1
    np.testing.assert_allclose(n @ rigid_translation(), 1.0, atol=1e-14)
    np.testing.assert_allclose(n @ rigid_rotation(l), XI * l, atol=1e-14 * l)
    np.testing.assert_allclose(hermite_shape(0.0, l), [1.0, 0.0, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(hermite_shape(1.0, l), [0.0, 0.0, 1.0, 0.0], atol=1e-15)


@pytest.mark.parametrize("l", LENGTHS)
def test_shape_interpolates_a_cubic_exactly(l):
    a, b, c, d = 0.3, -1.7, 2.2, 0.9  # w(x) = a + b x + c x^2 + d x^3

    def w(x):
        return a + b * x + c * x**2 + d * x**3

    def dw(x):
        return b + 2 * c * x + 3 * d * x**2

    nodal = np.array([w(0.0), dw(0.0), w(l), dw(l)])
    np.testing.assert_allclose(hermite_shape(XI, l) @ nodal, w(XI * l), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("l", LENGTHS)
@pytest.mark.parametrize("xi", [0.0, 0.17, 0.5, 0.83, 1.0])
def test_point_force_distribution_is_statically_equivalent(l, xi):
    """P N(xi): vertical forces sum to P, the moment about node i is P xi l (virtual work
    of the rigid translation and the rigid rotation)."""
    p = 156.8e3
    f = p * hermite_shape(xi, l)
    assert f[0] + f[2] == pytest.approx(p, rel=1e-12)
    # moment about node i of the nodal loads: theta-moments plus w_j force times l
    assert f[1] + f[3] + l * f[2] == pytest.approx(p * xi * l, rel=1e-12, abs=1e-9 * p * l)


def test_spring_matrix():
    k = spring(2.5e7)
    np.testing.assert_array_equal(k, [[2.5e7, -2.5e7], [-2.5e7, 2.5e7]])
    np.testing.assert_array_equal(k @ np.ones(2), 0.0)
