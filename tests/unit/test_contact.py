"""Wheel–rail contact laws (docs/explanation/model.md §4, docs/explanation/parameters.md §3): the Hertz constants,
each law of the
table ttbsim.contact.laws.LAWS, and the contract the compiled Newton relies on (slope >= 0)."""

from __future__ import annotations

import numpy as np
import pytest

from ttbsim.contact.laws import (
    LAWS,
    WHEELS_PER_AXLE,
    AxleContact,
    check_slope,
    contact_coefficient,
    hertz_axle,
    linearized_stiffness,
    select,
)
from ttbsim.errors import TtbsimError


def contact_force(compression_m, g):
    """Hertz force per wheel, (delta/G)^(3/2) for delta > 0, from the axle law (two wheels)."""
    return hertz_axle(np.asarray(compression_m, dtype=float), g, 0.0)[0] / WHEELS_PER_AXLE

R = 0.43  # m, wheel radius [S7]
P0_WHEEL = 78.4e3  # N, static wheel load of docs/explanation/parameters.md §3 (156.8 kN axle / 2)
P0_AXLE = 2 * P0_WHEEL


def g_worn(r: float) -> float:
    return 3.86 * r**-0.115 * 1e-8  # m/N^(2/3), Zhai, worn ("abrasion type") tread


def g_conical(r: float) -> float:
    return 4.57 * r**-0.149 * 1e-8  # m/N^(2/3), conical tread


def test_contact_coefficient_formulas_and_table_values():
    np.testing.assert_allclose(contact_coefficient("worn", R), g_worn(R), rtol=1e-14)
    np.testing.assert_allclose(contact_coefficient("conical", R), g_conical(R), rtol=1e-14)
    # docs/explanation/parameters.md §3 prints 4 significant digits: half a unit of the last is 1.2e-4 relative
    assert contact_coefficient("worn", R) == pytest.approx(4.253e-8, rel=1.2e-4)
    assert contact_coefficient("conical", R) == pytest.approx(5.182e-8, rel=1.2e-4)
    # vectorised over wheel radii
    np.testing.assert_allclose(contact_coefficient("worn", np.array([0.43, 0.46])),
                               [g_worn(0.43), g_worn(0.46)], rtol=1e-14)
    with pytest.raises(TtbsimError, match="worn"):
        contact_coefficient("flat", R)  # type: ignore[arg-type]


def test_static_compression_and_linearised_stiffness_per_wheel():
    g = contact_coefficient("worn", R)
    # delta0 = G P0w^(2/3): 0.0779 mm (3 significant digits: 6.4e-4 relative)
    delta0 = g * P0_WHEEL ** (2 / 3)
    assert delta0 == pytest.approx(0.0779e-3, rel=6.5e-4)
    assert contact_force(delta0, g) == pytest.approx(P0_WHEEL, rel=1e-12)
    # k_H = 1.5 P0w^(1/3) / G: 1.509e9 N/m (4 significant digits)
    assert linearized_stiffness(P0_WHEEL, g) == pytest.approx(1.5 * P0_WHEEL ** (1 / 3) / g, rel=1e-14)
    assert linearized_stiffness(P0_WHEEL, g) == pytest.approx(1.509e9, rel=3.5e-4)
    gc = contact_coefficient("conical", R)
    assert gc * P0_WHEEL ** (2 / 3) == pytest.approx(0.0949e-3, rel=6e-4)
    assert linearized_stiffness(P0_WHEEL, gc) == pytest.approx(1.239e9, rel=4.1e-4)
    # secant stiffness P0/delta0 is 2/3 of the tangent
    assert P0_WHEEL / delta0 == pytest.approx(linearized_stiffness(P0_WHEEL, g) * 2 / 3, rel=1e-12)


@pytest.mark.parametrize("model", ["hertz", "hertz-linearized"])
@pytest.mark.parametrize(("tread", "k_axle"), [("worn", 3.019e9), ("conical", 2.478e9)])
def test_axle_stiffness_is_two_wheels_not_the_axle_load_in_the_wheel_formula(model, tread, k_axle):
    g = contact_coefficient(tread, R)
    c = AxleContact.build(model, True, tread, np.array([R]), np.array([P0_AXLE]))
    k = c.tangent_stiffness_n_per_m(np.array([P0_AXLE]))[0]
    assert WHEELS_PER_AXLE == 2
    assert k == pytest.approx(2 * 1.5 * P0_WHEEL ** (1 / 3) / g, rel=1e-12)
    assert k == pytest.approx(k_axle, rel=3.5e-4)  # docs/explanation/parameters.md §3, per axle column
    # the pitfall: the wheel formula fed with the axle load is 2^(2/3) = 1.587 times too soft
    wrong = 1.5 * P0_AXLE ** (1 / 3) / g
    assert k / wrong == pytest.approx(2 ** (2 / 3), rel=1e-12)
    assert not np.isclose(k, wrong, rtol=0.1)
    # static axle compression equals one wheel's under half the axle load
    assert c.static_compression_m(np.array([P0_AXLE]))[0] == pytest.approx(
        g * P0_WHEEL ** (2 / 3) if model == "hertz" else P0_WHEEL / (1.5 * P0_WHEEL ** (1 / 3) / g), rel=1e-12)


def test_hertz_force_zero_without_compression():
    g = contact_coefficient("worn", R)
    d = np.array([-1e-3, -1e-9, 0.0])
    np.testing.assert_array_equal(contact_force(d, g), 0.0)
    c = AxleContact.build("hertz", True, "worn", np.full(3, R), np.full(3, P0_AXLE))
    f, k = c.force_and_slope(d)
    np.testing.assert_array_equal(f, 0.0)
    np.testing.assert_array_equal(k, 0.0)
    # a compressed axle: 2 (delta/G)^1.5
    delta = np.array([2e-5, 7.8e-5, 3e-4])
    f, _ = c.force_and_slope(delta)
    np.testing.assert_allclose(f, 2 * (delta / g) ** 1.5, rtol=1e-12)


def test_linearised_law_with_and_without_separation():
    g = contact_coefficient("worn", R)
    k_axle = 2 * 1.5 * P0_WHEEL ** (1 / 3) / g
    d = np.array([-2e-5, 0.0, 3e-5, 7.8e-5])
    sep = AxleContact.build("hertz-linearized", True, "worn", np.full(4, R), np.full(4, P0_AXLE))
    glued = AxleContact.build("hertz-linearized", False, "worn", np.full(4, R), np.full(4, P0_AXLE))
    f, k = sep.force_and_slope(d)
    np.testing.assert_allclose(f, [0.0, 0.0, k_axle * 3e-5, k_axle * 7.8e-5], rtol=1e-12)
    np.testing.assert_allclose(k, [0.0, 0.0, k_axle, k_axle], rtol=1e-12)
    f, k = glued.force_and_slope(d)
    np.testing.assert_allclose(f, k_axle * d, rtol=1e-12)  # may pull (negative force)
    assert f[0] < 0
    np.testing.assert_allclose(k, k_axle, rtol=1e-12)
    # the linearised static compression carries the static load
    d0 = sep.static_compression_m(np.full(4, P0_AXLE))
    np.testing.assert_allclose(sep.force_and_slope(d0)[0], P0_AXLE, rtol=1e-12)


@pytest.mark.parametrize("model", ["hertz", "hertz-linearized"])
def test_slope_equals_finite_difference(model):
    c = AxleContact.build(model, True, "conical", np.full(5, R), np.full(5, P0_AXLE))
    d = np.array([1e-6, 1e-5, 5e-5, 9.49e-5, 3e-4])
    h = 1e-10  # m; central difference error ~ h^2 f''' / 6, far below 1e-6 relative here
    f_plus, _ = c.force_and_slope(d + h)
    f_minus, _ = c.force_and_slope(d - h)
    _, slope = c.force_and_slope(d)
    np.testing.assert_allclose(slope, (f_plus - f_minus) / (2 * h), rtol=1e-6)


def test_hertz_slope_matches_analytic_derivative():
    g = contact_coefficient("worn", R)
    c = AxleContact.build("hertz", True, "worn", np.array([R]), np.array([P0_AXLE]))
    d = np.array([7.8e-5])
    _, k = c.force_and_slope(d)
    # d/d delta of 2 (delta/G)^1.5 = 3 sqrt(delta)/G^1.5
    np.testing.assert_allclose(k, 3 * np.sqrt(d) / g**1.5, rtol=1e-12)


def test_the_table_selects_each_law_once_and_refuses_others():
    assert len({(law.model, law.separation) for law in LAWS}) == len(LAWS)
    assert [law.code for law in LAWS] == list(range(len(LAWS)))
    assert select("hertz", True).axle is hertz_axle
    for model, separation in (("hertz", False), ("hertz-quadratic", True), ("", False)):
        with pytest.raises(TtbsimError, match="is not a contact law ttbsim has; use one of"):
            select(model, separation)


@pytest.mark.parametrize("law", LAWS, ids=lambda law: f"{law.model}-{'separating' if law.separation else 'tension'}")
def test_every_law_meets_the_newton_contract_and_inverts_its_static_load(law):
    """The compiled Newton takes sqrt(slope): every law's slope must be finite and >= 0 over
    compressions and tensions alike, equal the derivative of the force (central differences,
    h = 1e-10 m: truncation ~ h^2 times the third derivative / 6, far below 1e-6 relative away
    from d = 0), and ``static`` must invert the force at the static load."""
    g = contact_coefficient("worn", R)
    k = linearized_stiffness(P0_WHEEL, g)
    d = np.linspace(-3e-4, 3e-4, 61)
    force, slope = law.axle(d, g, k)
    assert check_slope(slope)
    assert np.all(np.diff(force) >= 0)  # non-decreasing in compression
    away = np.abs(d) > 1e-8  # the kink at d = 0 of the separating laws
    h = 1e-10
    fd = (law.axle(d + h, g, k)[0] - law.axle(d - h, g, k)[0]) / (2 * h)
    np.testing.assert_allclose(slope[away], fd[away], rtol=1e-6, atol=1e-6 * np.max(np.abs(slope)))
    d0 = law.static(P0_AXLE, g, k)
    assert law.axle(d0, g, k)[0] == pytest.approx(P0_AXLE, rel=1e-12)
    if law.separation:
        assert np.all(force[d <= 0] == 0.0)
    else:
        assert np.all(force[d < 0] < 0.0)  # the wheel pulls the rail


def test_check_slope_refuses_negative_and_non_finite_slopes():
    assert check_slope(np.array([0.0, 1e9]))
    assert not check_slope(np.array([1e9, -1.0]))
    assert not check_slope(np.array([np.nan]))
    assert not check_slope(np.array([np.inf]))
