"""Sperling index against the values of PARAMETERS.md §5 (computed from the GB 5599 formula)."""

from __future__ import annotations

import numpy as np
import pytest

from ttbsim.indicators.ride import sperling_index, sperling_line


@pytest.mark.parametrize("a, f, expected", [(0.5, 1.0, 2.589), (0.3, 2.0, 2.381), (0.2, 10.0, 2.008),
                                            (1.0, 1.0, 3.188)])
def test_single_line(a: float, f: float, expected: float) -> None:
    # the table gives three decimals
    assert sperling_line(a, f) == pytest.approx(expected, abs=6e-4)


@pytest.mark.parametrize("a, f", [(0.5, 1.0), (0.3, 2.0), (0.2, 10.0), (0.4, 25.0)])
def test_the_g_form_agrees(a: float, f: float) -> None:
    # GB 5599's equivalent form W = 7.08 (A^3 F / f)^(1/10) with A in g (PARAMETERS.md §5: 0.001)
    weight = 0.325 * f**2 if f < 5.9 else (400.0 / f**2 if f < 20.0 else 1.0)
    assert sperling_line(a, f) == pytest.approx(7.08 * ((a / 9.81) ** 3 * weight / f) ** 0.1, abs=2e-3)


def test_index_of_a_sampled_sine_is_its_line_value() -> None:
    dt = 1e-3
    t = np.arange(0.0, 20.0, dt)  # an integer number of periods: the sine falls on one FFT line
    acc = np.column_stack([0.5 * np.sin(2 * np.pi * 1.0 * t), 0.2 * np.sin(2 * np.pi * 10.0 * t)])
    np.testing.assert_allclose(sperling_index(acc, dt), [2.589, 2.008], atol=1e-3)
