"""Kalker's creepage coefficients (ttbsim.contact.kalker): the table as read, its internal consistency,
the interpolation (unit tier)."""

from __future__ import annotations

import numpy as np
import pytest

from ttbsim.contact.kalker import G_ROWS, NU_COLUMNS, kalker_coefficients, table
from ttbsim.errors import TtbsimError


@pytest.mark.parametrize("narrow", [True, False], ids=["a<=b", "a>=b"])
def test_the_table_is_reproduced_at_its_nodes(narrow) -> None:
    half = table(narrow)
    for i, g in enumerate(G_ROWS):
        for k, nu in enumerate(NU_COLUMNS):
            c = kalker_coefficients(g if narrow else 1.0 / g, nu)
            assert (c.c11, c.c22, c.c23) == pytest.approx(tuple(half[i, :, k]), rel=1e-12)


def test_the_two_halves_meet_at_the_circle_and_the_circle_is_kalkers() -> None:
    """At a = b both halves give the same row: C11 = 3.40, 4.12, 5.20; C22 = 3.40, 3.67, 3.98;
    C23 = 1.33, 1.47, 1.63 at nu = 0, 0.25, 0.5."""
    assert np.array_equal(table(True)[-1], table(False)[-1])
    assert table(True)[-1].tolist() == [[3.40, 4.12, 5.20], [3.40, 3.67, 3.98], [1.33, 1.47, 1.63]]


def test_without_poissons_effect_longitudinal_and_lateral_are_alike() -> None:
    """At nu = 0 the elastic half-spaces do not couple the two directions: C11 = C22 in every row."""
    for narrow in (True, False):
        half = table(narrow)
        assert np.array_equal(half[:, 0, 0], half[:, 1, 0])


@pytest.mark.parametrize("narrow", [True, False], ids=["a<=b", "a>=b"])
def test_every_entry_lies_near_the_mean_of_its_neighbours(narrow) -> None:
    """The columns are smooth in g: each interior entry within 0.04 of the mean of its neighbours for
    a <= b (measured: at most 0.035, C11 at nu = 0.5 between a/b = 0.5 and 0.6), and C g within 0.08
    for a >= b (C g takes out most of the growth towards a contact slender across the rail; measured:
    at most 0.073, C23 at nu = 0.5 next to b/a = 0.1, where C23 grows as g^-1.5). This is the check
    that chose 1.25 over 1.15 for C23 at a/b = 0.8, nu = 0.25 (module docstring): 1.15 is 0.10 off."""
    half = table(narrow)
    values = half if narrow else half * G_ROWS[:, None, None]
    middle = 0.5 * (values[:-2] + values[2:])
    assert np.max(np.abs(values[1:-1] - middle)) <= (0.04 if narrow else 0.08)
    typo = table(True)
    typo[7, 2, 1] = 1.15
    assert np.max(np.abs(typo[1:-1] - 0.5 * (typo[:-2] + typo[2:]))) > 0.09


def test_the_coefficients_grow_with_a_over_b_and_are_continuous_at_the_circle() -> None:
    ratios = np.geomspace(0.1, 10.0, 201)
    for nu in (0.0, 0.28, 0.5):
        c = np.array([[getattr(kalker_coefficients(r, nu), f) for f in ("c11", "c22", "c23")] for r in ratios])
        for j in (1, 2):  # C22 and C23 rise everywhere
            assert np.all(np.diff(c[:, j]) > 0), (nu, j)
        # C11 rises too, but for nu = 0.5 the table's own rows dip by 0.04 for a <= b
        assert np.all(np.diff(c[ratios >= 0.5, 0]) > 0), nu
        below, above = kalker_coefficients(1 - 1e-9, nu), kalker_coefficients(1 + 1e-9, nu)
        assert (below.c11, below.c22, below.c23) == pytest.approx((above.c11, above.c22, above.c23), rel=1e-7)


def test_between_the_poissons_ratios_the_parabola_of_1_over_c_is_near_the_straight_line() -> None:
    """For steel's nu = 0.28 the parabola through 1/C at nu = 0, 0.25, 0.5 and a straight line in C
    between 0.25 and 0.5 differ by less than 2 % in every row (measured: at most 1.65 %, C11 for
    a <= b): the choice of interpolation matters at the level of the table's third digit."""
    for narrow in (True, False):
        half = table(narrow)
        for i, g in enumerate(G_ROWS):
            c = kalker_coefficients(g if narrow else 1.0 / g, 0.28)
            line = half[i, :, 1] + (0.28 - 0.25) / 0.25 * (half[i, :, 2] - half[i, :, 1])
            assert np.array([c.c11, c.c22, c.c23]) == pytest.approx(line, rel=0.02)


@pytest.mark.parametrize("a_over_b, nu, words", [
    (0.05, 0.28, "a/b = 0.05 lies outside 0.1 .. 10"),
    (20.0, 0.28, "a/b = 20 lies outside 0.1 .. 10"),
    (float("nan"), 0.28, "a/b = nan"),
    (1.0, 0.6, "Poisson's ratio 0.6 lies outside 0 .. 0.5"),
])
def test_outside_the_table_is_one_sentence(a_over_b, nu, words) -> None:
    with pytest.raises(TtbsimError, match=words.replace(".", r"\.")):
        kalker_coefficients(a_over_b, nu)
