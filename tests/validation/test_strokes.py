"""The secondary suspension's stroke under a harmonic base acceleration against the closed-form
frequency response of the 2-DOF car (docs/explanation/model.md §2 and §6; issue "say only what the model can know").

A symmetric car on a (nearly) rigid track–bridge under a uniform vertical ground acceleration
a_g = A sin(ωt) bounces without pitching, its wheelsets riding with the ground. In relative
coordinates the car body (Mc) and its two bogies (2 Mt, together) obey

    [Mc 0; 0 2Mt] z'' + [2cs -2cs; -2cs 2cs + 4cp] z' + [2ks -2ks; -2ks 2ks + 4kp] z = -[Mc; 2Mt] a_g,

so the steady-state secondary stroke z_c - z_t has the complex amplitude (1, -1) · Z,
Z = (K - ω²M + iωC)^-1 (-M 1 A). What the 2-DOF model leaves out stays well below 1 %:
- the track–bridge made 1e4 times stiffer than the bridge's real one (bearings, fasteners, mortar
  1e12-1e13 N/m, girder EI x 1e4): its relative motion at 1 Hz is of order (1 Hz / f1)² with f1 of
  several hundred Hz, i.e. < 1e-5 of the ground's;
- the Hertz contact (about 1.3e9 N/m an axle against kp = 2.08e6): the wheelset's own relative
  motion under the car's inertia force is of order kp/k_H ~ 2e-3 of the primary stroke, which is
  itself small against the secondary one at the car body's bounce;
- Newmark's period error at ω dt = 0.013 is (ω dt)²/12 ~ 1e-5.
The transient decays with the bounce mode's damping (about 0.3 of critical, time constant 0.6 s):
after 8 s it is below e^-13 of its start. A sign error fails by 200 %, and the car body's ground
force 5 % off fails (seen). What this test cannot see: the levers (a symmetric car does not pitch) and
the bogies' share, whose mass is an eighth of the car body's (their ground force 20 % off moves the
stroke by less than 1 %, seen); the stroke map's DOFs and levers are tests/unit/test_vehicle.py's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ttbsim import run
from ttbsim.constants import GRAVITY_M_S2
from ttbsim.scenario import builtin
from ttbsim.scenario.load import scenario_from_dict

F_HZ = 1.0        # near the car body's bounce (0.84 Hz): a large secondary stroke
AMPLITUDE_G = 0.1
DT = 2e-3         # s: 500 steps a period of the input
DURATION_S = 11.0
FIT_FROM_S = 8.0  # three whole periods after the transient has gone


def stiff_scenario(record: Path) -> dict:
    stiff = {"stiffness_n_per_m": 1e13, "damping_ns_per_m": 0.0}
    return {
        "simulation": {"time_step_s": DT, "duration_s": DURATION_S, "output_every": 1,
                       "discard_initial_s": 0.0, "settle_after_entry_s": 0.0},
        "train": {"cars": ["ICE3-motor"], "start": "on-bridge", "speed_kmh": 36.0, "bump_stops": "none"},
        "bridge": {"model": "closed-loop", "n_spans": 2, "bearing": stiff,
                   "girder": {"second_moment_m4": 12.744e4}},
        "track": {"fastener": {"stiffness_n_per_m": 1e12, "damping_ns_per_m": 0.0},
                  "mortar": {"stiffness_n_per_m2": 1e12, "damping_ns_per_m2": 0.0}},
        "irregularity": {"spectrum": "none"},
        "indicators": {"deck_lowpass_hz": 0.0},  # the stiffened girder's f1 would put its default above Nyquist
        "earthquake": {"record": str(record), "format": "two-column", "unit": "m/s2",
                       "amplitude_g": AMPLITUDE_G, "start_s": 0.0},
    }


def closed_form_stroke(omega: float) -> complex:
    """Complex amplitude of z_c - z_t per the module docstring, for a_g = A·e^{iωt}, A in m/s²
    down-positive (the record is up-positive, so a_g = -A sin ωt there: the sign is applied below)."""
    v = builtin.VEHICLES["ICE3-motor"]
    mc, mt = v["carbody_mass_kg"], 2 * v["bogie_mass_kg"]
    ks, cs = 2 * v["secondary_stiffness_n_per_m"], 2 * v["secondary_damping_ns_per_m"]
    kp, cp = 4 * v["primary_stiffness_n_per_m"], 4 * v["primary_damping_ns_per_m"]
    m = np.diag([mc, mt])
    k = np.array([[ks, -ks], [-ks, ks + kp]])
    c = np.array([[cs, -cs], [-cs, cs + cp]])
    z = np.linalg.solve(k - omega**2 * m + 1j * omega * c, -m @ np.ones(2))
    return complex(z[0] - z[1])


@pytest.mark.slow
# the step is coarse for the wheelset on its contact (179 Hz), which the test keeps out of play (the
# ground moves at 1 Hz, the wheelset follows it quasi-statically; Newmark's rule is stable at any step)
@pytest.mark.filterwarnings("ignore:simulation.time_step_s")
def test_secondary_stroke_matches_the_2dof_frequency_response(tmp_path: Path) -> None:
    t_rec = np.arange(0.0, DURATION_S + 0.5, DT)
    (tmp_path / "sine.txt").write_text("\n".join(f"{t:.4f} {np.sin(2 * np.pi * F_HZ * t):.12f}" for t in t_rec))
    result = run(scenario_from_dict(stiff_scenario(tmp_path / "sine.txt")), engine="reference")
    assert result.success, result.message
    t = result.time_s
    stroke = result.histories["train/secondary_stroke"]  # (n, 2): front and rear bogie
    a_g = result.histories["ground/acceleration"]
    amplitude = AMPLITUDE_G * GRAVITY_M_S2
    # the ground as applied: down-positive, so -A sin ωt for the up-positive record
    on = t >= 1.0
    np.testing.assert_allclose(a_g[on], -amplitude * np.sin(2 * np.pi * F_HZ * t[on]), atol=1e-6 * amplitude)
    omega = 2 * np.pi * F_HZ
    # steady state: least squares on sin and cos over whole periods
    late = t >= FIT_FROM_S
    basis = np.stack([np.sin(omega * t[late]), np.cos(omega * t[late])], axis=1)
    expected = closed_form_stroke(omega) * amplitude  # the response to A e^{iωt}; the input is -A sin ωt
    # -A sin ωt = Re(i A e^{iωt}) -> stroke = Re(i Z A e^{iωt}) = -Im(Z A) cos ωt - Re(Z A) sin ωt
    want_sin, want_cos = -expected.real, -expected.imag
    for b in range(2):
        (got_sin, got_cos), *_ = np.linalg.lstsq(basis, stroke[late, b], rcond=None)
        assert np.hypot(got_sin, got_cos) == pytest.approx(abs(expected), rel=0.01)
        # and the phase: the in-phase and quadrature parts, each within 1 % of the amplitude
        assert abs(got_sin - want_sin) < 0.01 * abs(expected)
        assert abs(got_cos - want_cos) < 0.01 * abs(expected)
    assert abs(expected) > 0.5 * amplitude / omega**2  # a stroke of the order of the ground's displacement
