"""The test bogie's linear stability (ttbsim.lateral.bogie) against the equations of
docs/explanation/lateral.md written out here on their own, and a free wheelset's kinematic (Klingel)
wavelength in a time-domain run (unit tier)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from typer.testing import CliRunner

from ttbsim.cli.main import app
from ttbsim.lateral.bogie import critical_speed, free_wheelset_run, klingel_wavelength_m, matrices
from ttbsim.lateral.spec import LinearBogie

# the test bogie, as its table gives it
M_W, I_W, R0, B, LAM, F11, F22 = 1800.0, 1100.0, 0.46, 0.7465, 0.15, 1.0e7, 1.0e7
K_X, K_Y, D, A, M_B, I_B, K_SY, K_SPSI = 1.2e7, 4.0e6, 1.0, 1.25, 2500.0, 2000.0, 3.0e5, 1.0e6


def stated_equations(v: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M, C, K of the four equations as stated, term by term, q = (y1, psi1, y2, psi2, y_b, psi_b)."""
    m = np.diag([M_W, I_W, M_W, I_W, M_B, I_B])
    c = np.zeros((6, 6))
    k = np.zeros((6, 6))
    for i, x in ((0, A), (1, -A)):
        y, p = 2 * i, 2 * i + 1
        # m_w y'' + 2 f22 (y'/V - psi) + 2 k_y (y - y_b - x psi_b) = 0
        c[y, y] = 2 * F22 / v
        k[y, p] = -2 * F22
        k[y, y] += 2 * K_Y
        k[y, 4] += -2 * K_Y
        k[y, 5] += -2 * K_Y * x
        # I_w psi'' + 2 f11 b (b psi'/V + lam y / r0) + 2 k_x d^2 (psi - psi_b) = 0
        c[p, p] = 2 * F11 * B * B / v
        k[p, y] = 2 * F11 * B * LAM / R0
        k[p, p] += 2 * K_X * D * D
        k[p, 5] += -2 * K_X * D * D
        # m_b y_b'' - sum 2 k_y (y - y_b - x psi_b) + k_sy y_b = 0
        k[4, y] += -2 * K_Y
        k[4, 4] += 2 * K_Y
        k[4, 5] += 2 * K_Y * x
        # I_b psi_b'' - sum [2 k_y x (y - y_b - x psi_b) + 2 k_x d^2 (psi - psi_b)] + k_spsi psi_b = 0
        k[5, y] += -2 * K_Y * x
        k[5, 4] += 2 * K_Y * x
        k[5, 5] += 2 * K_Y * x * x
        k[5, p] += -2 * K_X * D * D
        k[5, 5] += 2 * K_X * D * D
    k[4, 4] += K_SY
    k[5, 5] += K_SPSI
    return m, c, k


def stated_growth(v: float) -> float:
    m, c, k = stated_equations(v)
    a = np.block([[np.zeros((6, 6)), np.eye(6)], [-np.linalg.solve(m, k), -np.linalg.solve(m, c)]])
    return float(np.max(np.linalg.eigvals(a).real))


def stated_critical_speed() -> float:
    """The lowest speed with a growing mode: a scan every 0.5 m/s, then 60 bisections."""
    speeds = np.arange(1.0, 200.0, 0.5)
    j = next(i for i, v in enumerate(speeds) if stated_growth(v) > 0)
    lo, hi = speeds[j - 1], speeds[j]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stated_growth(mid) < 0 else (lo, mid)
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("v", [5.0, 50.0, 150.0])
def test_the_assembled_matrices_are_the_stated_equations(v) -> None:
    for got, stated in zip(matrices(LinearBogie(), v), stated_equations(v)):
        np.testing.assert_allclose(got, stated, rtol=1e-14, atol=0.0)


def test_the_linear_critical_speed_is_that_of_the_stated_equations() -> None:
    """To 1e-8 relative: both locate the same crossing of the same eigenvalue (brentq against
    bisection). The value itself, 76.55 m/s (275.6 km/h), is this test case's, not a real bogie's."""
    result = critical_speed(LinearBogie())
    expected = stated_critical_speed()
    assert result.critical_speed_m_s == pytest.approx(expected, rel=1e-8)
    assert 70.0 < expected < 80.0
    assert result.frequency_hz > 0 and result.wavelength_m == pytest.approx(expected / result.frequency_hz)


def test_lower_conicity_raises_the_critical_speed() -> None:
    """A smaller conicity stiffens the wheelset's kinematic coupling less: the bogie hunts later."""
    low = critical_speed(LinearBogie(conicity=0.075), 1.0, 400.0, n=400).critical_speed_m_s
    assert low > critical_speed(LinearBogie()).critical_speed_m_s * 1.2


def test_a_free_wheelset_traces_klingels_wavelength() -> None:
    """A free wheelset (no suspension) at 5 m/s, started 1 mm off centre: the spacing of its upward zero
    crossings is 2 pi sqrt(r0 b / lam) = 9.507 m within 1 % (the creep forces make it the kinematic
    motion as the speed falls; measured within 0.1 %)."""
    x, y = free_wheelset_run(LinearBogie(), 5.0, 1e-3, 100.0)
    up = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    # the crossing between the two samples, linearly
    xs = x[up] - y[up] * (x[up + 1] - x[up]) / (y[up + 1] - y[up])
    wavelengths = np.diff(xs)
    assert len(wavelengths) >= 8
    klingel = 2 * math.pi * math.sqrt(R0 * B / LAM)
    assert klingel == pytest.approx(9.507, abs=1e-3)
    assert wavelengths == pytest.approx(np.full(len(wavelengths), klingel), rel=0.01)
    assert klingel_wavelength_m(LinearBogie()) == pytest.approx(klingel, rel=1e-14)


def test_ttbsim_stability_prints_the_critical_speed_with_its_unit(tmp_path) -> None:
    runner = CliRunner()
    result = runner.invoke(app, ["stability", "configs/test-bogie.toml"])
    assert result.exit_code == 0, result.output
    text = " ".join(result.output.split())
    v = stated_critical_speed()
    assert f"linear critical speed: {3.6 * v:.1f} km/h ({v:.2f} m/s)" in text
    assert "no spin creep, no gravitational stiffness" in text
    bad = tmp_path / "bad.toml"
    bad.write_text("[bogie]\nconicty = 0.2\n")
    result = runner.invoke(app, ["stability", str(bad)])
    assert result.exit_code == 1 and "unknown key 'bogie.conicty'" in result.output
    bad.write_text("[stability]\nlowest_speed_kmh = 300\nhighest_speed_kmh = 200\n")
    result = runner.invoke(app, ["stability", str(bad)])
    assert result.exit_code == 1 and "must be below highest_speed_kmh = 200" in " ".join(result.output.split())
    assert "Traceback" not in result.output
