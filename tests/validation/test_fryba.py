"""A constant force crossing a simply supported girder: the model against Fryba's closed form
(docs/explanation/parameters.md §6a; Fryba, Vibration of Solids and Structures under Moving Loads, §1.3.2).

The model is the package's own three-layer track–bridge, reduced to a bare girder: one
conventional span whose rail and slab carry 1e-6 kg/m and EI = 1 N m^2 (2e-12 of the girder's),
tied to the girder by 1e12 N/m fasteners and mortar, on 1e13 N/m bearings. The rail's EI/mu is
kept at 1e6 m^4/s^2 so that the track layers' own bending modes sit at kHz (EI/mu ~ 1 would put
spurious rail-rotation modes near 4 Hz, right on top of the girder's). One force P = 156.8 kN
enters at x = 0, t = 0 and crosses at speed v; the stepper is built by hand with a one-wheelset
moving-force train (no vehicle DOFs, contact=None).

Time step 2e-4 s: the first mode (5.9 Hz) gets 850 steps per period and the third (53 Hz) 94;
the Newmark average-acceleration period error (w dt)^2/12 is below 1e-4 for mode 3, and a run at
1e-4 s changes the peak by less than 5e-5 relative.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import reference_engine
from ttbsim.excitation.irregularity import build_profile
from ttbsim.integrate.newmark import NewmarkCoefficients
from ttbsim.model.track_bridge import build_track_bridge, rayleigh_coefficients
from ttbsim.model.vehicle import Train
from ttbsim.scenario.load import scenario_from_dict

# [S1] girder, docs/explanation/parameters.md §2 and §6a
E_GIRDER, I_GIRDER, MU = 3.45e10, 12.744, 2.972e4
EI = E_GIRDER * I_GIRDER  # 4.397e11 N m^2
L = 32.0  # m, 50 x 0.64 m
P = 156.8e3  # N
W_ST = P * L**3 / (48 * EI)  # static midspan deflection, 0.2435 mm
W0 = 2 * P * L**3 / (np.pi**4 * EI)  # Fryba's reference deflection, (96/pi^4) w_st
OMEGA_1 = (np.pi / L) ** 2 * np.sqrt(EI / MU)  # rad/s
F1_HZ = OMEGA_1 / (2 * np.pi)  # 5.900 Hz
DT = 2e-4  # s, see the module docstring
MODES = 41  # odd modes up to 41: the series is converged (docs/explanation/parameters.md §6a)


def girder_only(speed_kmh: float, ratio: float = 0.0, frequencies_hz=None) -> dict:
    track_layer = {"elastic_modulus_pa": 1.0e6, "second_moment_m4": 1.0e-6, "mass_kg_per_m": 1.0e-6}
    damping: dict = {"ratio": ratio}
    if frequencies_hz is not None:
        damping["frequencies_hz"] = list(frequencies_hz)
    return {
        "simulation": {"time_step_s": DT},
        "train": {"model": "moving-force", "speed_kmh": speed_kmh},
        "bridge": {"model": "conventional", "n_spans": 1,
                   "bearing": {"stiffness_n_per_m": 1e13, "damping_ns_per_m": 0.0}},
        "track": {"rail": track_layer, "slab": track_layer,
                  "fastener": {"stiffness_n_per_m": 1e12, "damping_ns_per_m": 0.0},
                  "mortar": {"stiffness_n_per_m2": 1e12, "damping_ns_per_m2": 0.0}},
        "damping": damping,
        "irregularity": {"spectrum": "none"},
    }


def one_moving_force(load_n: float) -> Train:
    empty = np.zeros((0, 0))
    return Train(mass=empty, damping=empty, stiffness=empty, iota=np.zeros(0),
                 wheelset_x0_m=np.array([0.0]), wheelset_mass_kg=np.array([0.0]),
                 wheel_radius_m=np.array([0.43]), static_axle_load_n=np.array([load_n]),
                 carbody_dofs=np.zeros(0, dtype=np.int64), wheelset_dofs=np.zeros(0, dtype=np.int64),
                 length_m=0.0)


def single(a: np.ndarray) -> np.ndarray:
    """The one run's column of a state array ((n,) or, in a batched stepper, (n, 1))."""
    a = np.asarray(a)
    return a[:, 0] if a.ndim == 2 else a


def midspan_history(data: dict, duration_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Midspan girder deflection under the single force, every step from t = 0 to duration_s.

    The track–bridge is the one ``prepare`` builds (``build_track_bridge``); the train and the
    (zero) profile are made here for the single force, which ``prepare``'s 4-axle car is not."""
    sc = scenario_from_dict(data)
    tb = build_track_bridge(sc)
    n = int(np.ceil(duration_s / DT))
    profile = build_profile(sc.irregularity, -1.0, sc.speed_m_s * duration_s + 1.0)
    stepper = reference_engine(tb, one_moving_force(P), None, profile, np.zeros(n + 1), sc.speed_m_s,
                             NewmarkCoefficients(DT, 0.5, 0.25))
    mid = tb.midspan_dofs()[0]
    state = stepper.state
    w = [single(state.u_b)[mid]]
    for k in range(n):
        state = stepper.step(state, k)
        w.append(single(state.u_b)[mid])
    return np.arange(n + 1) * DT, np.array(w)


def fryba_undamped(v: float, t: np.ndarray) -> np.ndarray:
    """Midspan w(L/2, t): during the passage Fryba's series
        w = w0 sum_j 1/(j^2 (j^2 - a^2)) [sin(j w t) - (a/j) sin(j^2 w1 t)] sin(j pi/2),  w = pi v/L,
    with the resonant limit (w0/2j^4)[sin(j w t) - j w t cos(j w t)] at a = j; after the exit
    (t > L/v) each mode vibrates freely from its exit state."""
    alpha = np.pi * v / L / OMEGA_1
    om = np.pi * v / L
    t_exit = L / v
    out = np.zeros_like(t)
    for j in range(1, MODES + 1, 2):
        wj = j * j * OMEGA_1

        def q(tt):
            if abs(j - alpha) < 1e-9:
                return (np.sin(j * om * tt) - j * om * tt * np.cos(j * om * tt)) / (2 * j**4)
            return (np.sin(j * om * tt) - alpha / j * np.sin(wj * tt)) / (j * j * (j * j - alpha**2))

        h = 1e-7 * t_exit
        q_e, qd_e = q(t_exit), (q(t_exit + h) - q(t_exit - h)) / (2 * h)
        tau = t - t_exit
        free = q_e * np.cos(wj * tau) + qd_e / wj * np.sin(wj * tau)
        out += np.where(t <= t_exit, q(np.minimum(t, t_exit)), free) * np.sin(j * np.pi / 2)
    return W0 * out


def fryba_damped(v: float, t: np.ndarray, ratio_of) -> np.ndarray:
    """Midspan deflection during the passage, modal damping ratio xi_j = ratio_of(w_j), from rest:
        q = (F/D)[(w^2 - W^2) sin Wt - 2 xi w W cos Wt] + e^(-xi w t)[C cos wd t + E sin wd t],
    F = 2P/(mu L), D = (w^2 - W^2)^2 + (2 xi w W)^2, C = 2 xi w W F/D,
    E = (F W/(D wd))(2 xi^2 w^2 - w^2 + W^2) (docs/explanation/parameters.md §6a). Only under-damped modes are
    summed (Rayleigh damping over-damps j >= 11, whose static share is below 1e-4 of mode 1)."""
    f = 2 * P / (MU * L)
    out = np.zeros_like(t)
    for j in range(1, MODES + 1, 2):
        w = j * j * OMEGA_1
        big_w = j * np.pi * v / L
        xi = ratio_of(w)
        if xi >= 1.0:
            continue
        wd = w * np.sqrt(1 - xi**2)
        d = (w * w - big_w * big_w) ** 2 + (2 * xi * w * big_w) ** 2
        c = 2 * xi * w * big_w * f / d
        e = f * big_w / (d * wd) * (2 * xi**2 * w**2 - w**2 + big_w**2)
        q = (f / d) * ((w * w - big_w * big_w) * np.sin(big_w * t) - 2 * xi * w * big_w * np.cos(big_w * t)) \
            + np.exp(-xi * w * t) * (c * np.cos(wd * t) + e * np.sin(wd * t))
        out += q * np.sin(j * np.pi / 2)
    return out


def test_oracle_constants():
    assert W_ST == pytest.approx(0.2435e-3, rel=2e-4)  # docs/explanation/parameters.md: 0.2435 mm
    assert F1_HZ == pytest.approx(5.900, abs=5e-4)
    assert W0 / W_ST == pytest.approx(96 / np.pi**4, rel=1e-12)
    # a static check of the series: a force crawling across (v -> 0) gives w_st at midspan
    v = 1e-3
    t = np.array([0.5 * L / v])
    assert fryba_undamped(v, t)[0] == pytest.approx(W_ST, rel=1e-4)  # 41 modes: 1e-5 truncation


# (speed parameter alpha = v / (2 f1 L), undamped DAF of the docs/explanation/parameters.md table)
CASES = [
    pytest.param(300.0, 1.150, id="300kmh-alpha0.2207"),
    pytest.param(0.5 * 2 * F1_HZ * L * 3.6, 1.705, id="alpha0.5"),
    pytest.param(1.0 * 2 * F1_HZ * L * 3.6, 1.548, id="alpha1.0"),
]


@pytest.mark.parametrize(("speed_kmh", "daf_table"), CASES)
def test_undamped_daf_against_fryba(speed_kmh, daf_table):
    v = speed_kmh / 3.6
    t_exit = L / v
    t, w = midspan_history(girder_only(speed_kmh), 1.02 * t_exit)
    during = t <= t_exit
    daf = w[during].max() / W_ST
    grid = np.linspace(0.0, t_exit, 20_001)
    daf_series = fryba_undamped(v, grid).max() / W_ST
    # the table (docs/explanation/parameters.md §6a, 3 decimals, computed from the same series): 1 %
    assert daf == pytest.approx(daf_table, rel=0.01)
    # the series itself: the FE girder's f1 is within 3e-5 of the analytic one and the Newmark
    # period error is 1e-4 for mode 3; measured 2e-4 of the peak, so 0.1 % (a 1 % slip fails)
    assert daf == pytest.approx(daf_series, rel=1e-3)
    # the whole passage, not just the peak: within 0.2 % of the peak at every step
    np.testing.assert_allclose(w[during], fryba_undamped(v, t[during]), rtol=0, atol=2e-3 * daf * W_ST)


def test_free_vibration_after_exit_at_alpha_half():
    """After the force leaves, mode 1 rings with amplitude 2 w0 a |cos(pi/(2a))| / (1 - a^2)
    (docs/explanation/parameters.md §6a): 1.333 w0 at a = 0.5. The higher modes add at most 0.3 % of that."""
    alpha = 0.5
    v = alpha * 2 * F1_HZ * L
    t_exit = L / v
    t, w = midspan_history(girder_only(v * 3.6), t_exit + 0.2)  # more than one period after exit
    amplitude = 2 * W0 * alpha * abs(np.cos(np.pi / (2 * alpha))) / (1 - alpha**2)
    after = t > t_exit
    assert np.abs(w[after]).max() == pytest.approx(amplitude, rel=0.01)
    np.testing.assert_allclose(w, fryba_undamped(v, t), rtol=0, atol=0.01 * amplitude)


def test_damped_daf_at_alpha_half():
    """Rayleigh damping 0.05 at f1 and f2 = 4 f1 on the girder: modes 1 and 2 get exactly 0.05,
    mode 3 gets 0.094. The midspan DAF is dominated by mode 1, so the table value for 0.05 in
    every mode (1.595) holds to 1.5 %; the series with the Rayleigh ratio of each mode to 0.3 %."""
    alpha = 0.5
    v = alpha * 2 * F1_HZ * L
    t_exit = L / v
    f_pair = (F1_HZ, 4 * F1_HZ)
    a_r, b_r = rayleigh_coefficients(0.05, *f_pair)

    def rayleigh_ratio(w):
        return a_r / (2 * w) + b_r * w / 2

    assert rayleigh_ratio(OMEGA_1) == pytest.approx(0.05, rel=1e-12)
    t, w = midspan_history(girder_only(v * 3.6, ratio=0.05, frequencies_hz=f_pair), 1.02 * t_exit)
    during = t <= t_exit
    daf = w[during].max() / W_ST
    grid = np.linspace(0.0, t_exit, 20_001)
    assert daf == pytest.approx(1.595, rel=0.015)
    assert daf == pytest.approx(fryba_damped(v, grid, rayleigh_ratio).max() / W_ST, rel=3e-3)
    # the damping really acts: the undamped value at this speed is 1.705
    assert daf < 1.705 * 0.96
