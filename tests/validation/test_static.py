"""Static and modal fixed points of the track–bridge model (docs/explanation/model.md §3,
docs/explanation/parameters.md §0, §6, §7)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.sparse.linalg as spl

from tests.conftest import reference_engine
from ttbsim.integrate.newmark import NewmarkCoefficients
from ttbsim.integrate.reference import ReferenceEngine
from ttbsim.model.track_bridge import GIRDER, RAIL, SLAB, build_track_bridge, dof
from ttbsim.pipeline import prepare
from ttbsim.scenario.load import scenario_from_dict

G = 9.81  # m/s^2 (docs/explanation/model.md §2)
SHORT = {"duration_s": 0.01, "discard_initial_s": 0.0, "settle_after_entry_s": 0.0}


def single(a: np.ndarray) -> np.ndarray:
    """The one run's column of a state array ((n,) or, in a batched stepper, (n, 1))."""
    a = np.asarray(a)
    return a[:, 0] if a.ndim == 2 else a


def nodal_forces(n_dofs: int, shape: np.ndarray, dofs: np.ndarray, force: np.ndarray) -> np.ndarray:
    """N^T F: each axle force spread on its rail element with the Hermite functions."""
    out = np.zeros(n_dofs)
    np.add.at(out, dofs.ravel(), (shape * force[:, None]).ravel())
    return out


def stepper_of(p, sc) -> ReferenceEngine:
    """The reference engine on the system exactly as ``ttbsim.pipeline.run`` builds it."""
    c = NewmarkCoefficients(sc.simulation.time_step_s, sc.simulation.newmark_gamma, sc.simulation.newmark_beta)
    return reference_engine(p.track_bridge, p.train, p.contact, p.profile, p.ground_m_s2, sc.speed_m_s, c,
                            sc.contact.newton_tolerance_n, sc.contact.max_iterations)


# -- DOF counts --------------------------------------------------------------------------------
@pytest.mark.parametrize(("model", "n_spans", "paper"), [("closed-loop", 9, 2834), ("conventional", 115, 35270)])
def test_dof_counts_match_the_paper(model, n_spans, paper):
    sc = scenario_from_dict({"simulation": SHORT, "train": {"start": "on-bridge"},
                             "bridge": {"model": model, "n_spans": n_spans}})
    p = prepare(sc)
    # 51 nodes per layer per span, 3 layers, (w, theta): 306 per span; 8 cars x 10 DOFs
    assert p.dofs == 306 * n_spans + 80 == paper
    assert p.track_bridge.n_dofs == 306 * n_spans
    assert p.track_bridge.stiffness.shape == (306 * n_spans,) * 2


def test_moving_force_train_adds_no_dofs():
    sc = scenario_from_dict({"simulation": SHORT, "train": {"start": "on-bridge", "model": "moving-force"}})
    assert prepare(sc).dofs == 306 * 9


# -- layer totals: every spring and every kilogram counted once --------------------------------
@pytest.mark.parametrize("model", ["closed-loop", "conventional"])
def test_springs_and_masses_add_up(model):
    """Rigid-layer probes (rotations zero, each layer moved as a whole) read the totals off the
    assembled matrices: u^T K u is the sum of the springs the probe stretches (docs/explanation/model.md §3)."""
    n_spans = 3
    tb = build_track_bridge(scenario_from_dict({"bridge": {"model": model, "n_spans": n_spans}}))
    n_st = 51 * n_spans
    st = np.arange(n_st)
    k, m = tb.stiffness, tb.mass

    def probe(*layers):
        u = np.zeros(tb.n_dofs)
        for layer in layers:
            u[dof(st, layer)] = 1.0
        return u

    abutment = 0 if model == "closed-loop" else 1
    k_fastener, k_mortar, k_bearing = 2 * 5.0e7, 2 * 1.5e9, 6.0e9
    # rail alone: every fastener pair (one per station, over the joints too) + abutment rail springs
    u = probe(RAIL)
    assert u @ k @ u == pytest.approx(k_fastener * n_st + 2 * abutment * k_bearing, rel=1e-12)
    # rail and slab together: the CA layer, k x 32 m per span (le/2 at span ends, none over joints)
    u = probe(RAIL, SLAB)
    assert u @ k @ u == pytest.approx(k_mortar * 32.0 * n_spans + 4 * abutment * k_bearing, rel=1e-12)
    # everything: the bearings, two per span, and the abutment springs of rail and slab
    u = probe(RAIL, SLAB, GIRDER)
    assert u @ k @ u == pytest.approx(k_bearing * (2 * n_spans + 4 * abutment), rel=1e-12)
    assert np.abs(tb.iota - u).max() == 0.0  # iota: vertical translations only
    # mass of a rigid translation: rail and slab over their length, girders over 32 m each
    rail_length = n_st * 0.64 if model == "closed-loop" else (n_st - 1) * 0.64
    total = (2 * 60.64 + 1.2e3) * rail_length + 2.972e4 * 32.0 * n_spans
    assert u @ m @ u == pytest.approx(total, rel=1e-12)
    for a in (k, m, tb.damping):
        assert abs(a - a.T).max() <= 1e-12 * abs(a).max()


# -- static axle load from the model's own static solution -----------------------------------------
def on_bridge(**extra) -> dict:
    data = {"simulation": SHORT, "train": {"start": "on-bridge"}, "irregularity": {"spectrum": "none"}}
    for key, value in extra.items():
        data[key] = {**data.get(key, {}), **value}
    return data


def test_static_axle_load_of_the_motor_car():
    sc = scenario_from_dict(on_bridge())
    p = prepare(sc)
    force = single(stepper_of(p, sc).state.force_n)
    motor = (48_000 / 4 + 3_200 / 2 + 2_400) * G  # (Mc/4 + Mt/2 + Mw) g, [S1] motor car
    trailer = (44_000 / 4 + 2_400 / 2 + 2_400) * G
    np.testing.assert_allclose(force[:4], motor, rtol=1e-3)
    np.testing.assert_allclose(force[-4:], motor, rtol=1e-3)
    np.testing.assert_allclose(force[4:28], trailer, rtol=1e-3)
    # the whole train's weight is carried: sum of axle loads = sum of masses * g
    masses = 2 * (48_000 + 2 * 3_200 + 4 * 2_400) + 6 * (44_000 + 2 * 2_400 + 4 * 2_400)
    assert force.sum() == pytest.approx(masses * G, rel=1e-9)


def test_static_state_is_in_equilibrium_on_the_elastic_bridge():
    """The track–bridge displacement balances the axle loads: K u = N^T F, N the Hermite functions
    of the rail element under each wheel. (The cars' own balance is checked by stepping, below:
    the stepper integrates them about their static position, so their state starts at zero.)"""
    sc = scenario_from_dict(on_bridge())
    p = prepare(sc)
    st = stepper_of(p, sc)
    s = st.state
    u_b, force = single(s.u_b), single(s.force_n)
    shape, dofs, _, on, _, _ = st.system.contact_geometry(0.0)
    residual_b = p.track_bridge.stiffness @ u_b - nodal_forces(p.track_bridge.n_dofs, shape, dofs, force)
    assert np.abs(residual_b).max() < 1e-9 * force.max()
    # the rail under an axle deflects about like a rail on a rigid slab (0.65 mm) plus the slab
    # and girder: more than 0.5 mm
    u_rail = np.sum(shape * u_b[dofs], axis=1)
    assert np.all(u_rail[on] > 0.5e-3)


def standing_still(shift_m: float = 0.0):
    """The 8-car train on the 9-span ring at 1e-6 km/h (3e-14 m per step), optionally moved on."""
    sc = scenario_from_dict(on_bridge(train={"speed_kmh": 1e-6}))
    p = prepare(sc)
    if shift_m:
        p = dataclasses.replace(p, train=dataclasses.replace(p.train, wheelset_x0_m=p.train.wheelset_x0_m + shift_m))
    return p, stepper_of(p, sc)


def assert_fixed_point(st: ReferenceEngine, steps: int = 5) -> None:
    s0 = st.state
    s = s0
    for n in range(steps):
        s = st.step(s, n)
        change = np.abs(single(s.force_n) - single(s0.force_n)).max()
        assert change < 1.0, f"step {n + 1}: an axle force changed by {change:.0f} N"
    assert np.abs(single(s.u_b) - single(s0.u_b)).max() < 1e-9  # m, of a 1 mm deflection
    assert np.abs(single(s.u_v) - single(s0.u_v)).max() < 1e-9


def test_static_state_is_a_fixed_point_of_the_stepper():
    """Standing still, stepping from the static state must not move anything: no step may change
    an axle force by more than 1 N (of 143-157 kN), nor a displacement by 1e-9 m. The train is
    moved 0.3 m on from the on-bridge start so that no wheelset sits on the bridge's first node."""
    _, st = standing_still(shift_m=0.3)
    assert_fixed_point(st)


def test_on_bridge_start_puts_the_last_wheelset_at_the_bridge_start():
    """docs/explanation/model.md §7: with ``train.start = "on-bridge"`` the last wheelset starts at x = 0, the whole
    train on the bridge. Fails while ``prepare`` computes it as front - wheel span = -7.1e-15 m,
    which ``Layout.locate`` puts on the rigid approach (x < 0)."""
    sc = scenario_from_dict(on_bridge())
    p = prepare(sc)
    _, _, _, on, _, _ = stepper_of(p, sc).system.contact_geometry(0.0)
    assert p.train.wheelset_x0_m[-1] >= 0.0
    assert p.train.wheelset_x0_m[-1] == pytest.approx(0.0, abs=1e-9)
    assert np.all(on), f"wheelsets off the bridge at t = 0: x = {p.train.wheelset_x0_m[~on]}"


def test_on_bridge_start_has_no_entry_impact():
    """The symptom of the misplaced last wheelset: it is on the rigid approach in the static solve
    and on the rail one step later, an impact of ~70 kN that no physics asked for (docs/explanation/model.md §7:
    'no entry impact'). Same check as the fixed point above, from the start ``prepare`` builds."""
    _, st = standing_still()
    assert_fixed_point(st)


# -- Winkler: rail on discrete fasteners over a rigid slab ---------------------------------------
RIGID = {
    "bridge": {"model": "conventional", "n_spans": 3,
               "girder": {"elastic_modulus_pa": 1e18}, "bearing": {"stiffness_n_per_m": 1e16}},
    "track": {"slab": {"elastic_modulus_pa": 1e18}, "mortar": {"stiffness_n_per_m2": 1e16}},
}


def rail_deflection_under_point_load(xi: float, load_n: float) -> tuple[float, float, np.ndarray]:
    sc = scenario_from_dict(RIGID)
    tb = build_track_bridge(sc)
    element = 76  # rail element starting over the middle span's midspan station: 48.6 m from either end
    n = tb.shape(np.array(xi))
    f = np.zeros(tb.n_dofs)
    np.add.at(f, tb.rail_element_dofs()[element], load_n * n)
    u = spl.spsolve(tb.stiffness.tocsc(), f)
    return float(n @ u[tb.rail_element_dofs()[element]]), float(np.abs(u[dof(np.arange(153), SLAB)]).max()), u


def test_rail_on_discrete_fasteners_matches_zimmermann():
    p = 156.8e3  # N, one axle on both rails
    ei = 2.06e11 * 2 * 3.217e-5  # N m^2, both rails
    le = 0.64  # m, fastener spacing
    k = 2 * 5.0e7 / le  # N/m^2, foundation modulus of the fastener pairs
    beta = (k / (4 * ei)) ** 0.25
    w0_continuous = p * beta / (2 * k)  # Zimmermann, infinite beam on a continuous Winkler bed
    assert w0_continuous == pytest.approx(0.657e-3, rel=1e-3)  # docs/explanation/parameters.md §6c

    w_support, slab_max, u = rail_deflection_under_point_load(0.0, p)
    assert slab_max < 1e-9  # the slab is effectively rigid
    # discrete supports, load over a fastener: 0.654 mm (docs/explanation/parameters.md §6c; 1.5 % as quoted there)
    assert w_support == pytest.approx(0.654e-3, rel=0.015)
    assert w_support == pytest.approx(w0_continuous, rel=0.015)
    # the nodes are the fasteners: the deflection decays like e^(-beta x)(cos + sin) on both sides
    x = le * np.arange(1, 6)
    w_x = w0_continuous * np.exp(-beta * x) * (np.cos(beta * x) + np.sin(beta * x))
    np.testing.assert_allclose(u[dof(76 + np.arange(1, 6), RAIL)], w_x, rtol=0, atol=0.02 * w0_continuous)
    np.testing.assert_allclose(u[dof(76 - np.arange(1, 6), RAIL)], w_x, rtol=0, atol=0.02 * w0_continuous)


def test_rail_deflection_mid_bay():
    """Load mid-bay: 0.663 mm (docs/explanation/parameters.md §6c). The FE nodal values are exact for an EB beam
    loaded with work-equivalent nodal forces, but the cubic interpolation inside the loaded element
    misses the element's own bending under the load, the fixed-fixed deflection P le^3/(192 EI)
    (0.016 mm here). The beam's deflection under the load is the interpolation plus that term."""
    p = 156.8e3
    ei = 2.06e11 * 2 * 3.217e-5
    le = 0.64
    k = 2 * 5.0e7 / le
    beta = (k / (4 * ei)) ** 0.25
    w_interp, _, _ = rail_deflection_under_point_load(0.5, p)
    w_beam = w_interp + p * le**3 / (192 * ei)
    assert w_beam == pytest.approx(0.663e-3, rel=0.015)
    assert w_beam == pytest.approx(p * beta / (2 * k), rel=0.015)
    # the mid-bay value exceeds the over-support value (the rail spans between fasteners)
    w_support, _, _ = rail_deflection_under_point_load(0.0, p)
    assert w_beam > w_support


# -- girder frequencies --------------------------------------------------------------------------
def lowest_frequencies_hz(data: dict, k: int, sigma_hz: float = 0.0) -> tuple[np.ndarray, np.ndarray, object]:
    tb = build_track_bridge(scenario_from_dict(data))
    w2, modes = spl.eigsh(tb.stiffness.tocsc(), k=k, M=tb.mass.tocsc(), sigma=(2 * np.pi * sigma_hz) ** 2)
    order = np.argsort(w2)
    return np.sqrt(w2[order]) / (2 * np.pi), modes[:, order], tb


def test_simply_supported_girder_frequencies():
    """f_n = n^2 pi/(2 L^2) sqrt(EI/mu): 5.900 / 23.60 / 53.10 Hz for the [S1] girder, L = 32 m.
    Rail and slab carry 1e-6 kg/m and EI = 1 N m^2 (their EI/mu = 1e6 puts their own modes at kHz)."""
    track_layer = {"elastic_modulus_pa": 1.0e6, "second_moment_m4": 1.0e-6, "mass_kg_per_m": 1.0e-6}
    data = {"bridge": {"model": "conventional", "n_spans": 1, "bearing": {"stiffness_n_per_m": 1e13}},
            "track": {"rail": track_layer, "slab": track_layer}}
    f, modes, tb = lowest_frequencies_hz(data, k=4)
    ei, mu, span = 3.45e10 * 12.744, 2.972e4, 32.0
    exact = np.array([n * n * np.pi / (2 * span**2) * np.sqrt(ei / mu) for n in (1, 2, 3)])
    np.testing.assert_allclose(exact, [5.900, 23.60, 53.10], rtol=1e-3)
    # 50 Hermite elements with consistent mass: 3 decimals (docs/explanation/parameters.md §6b); 0.1 %
    np.testing.assert_allclose(f[:3], exact, rtol=1e-3)
    # they are girder modes: the girder layer holds all of the modal mass
    girder = np.zeros(tb.n_dofs, dtype=bool)
    girder[dof(np.arange(51), GIRDER)] = girder[dof(np.arange(51), GIRDER, True)] = True
    for i in range(3):
        m_phi = tb.mass @ modes[:, i]
        assert modes[girder, i] @ m_phi[girder] / (modes[:, i] @ m_phi) > 0.999
    # mode n has n half-waves: n - 1 interior sign changes of the girder's w
    for i in range(3):
        w = modes[dof(np.arange(1, 50), GIRDER), i]
        assert np.sum(np.diff(np.sign(w)) != 0) == i


def test_closed_loop_three_layer_first_frequency():
    """9-span ring, [S1] values, bearings 6e9 N/m: 9 clustered modes 5.535-5.537 Hz, the next
    cluster from 19.37 Hz (docs/explanation/parameters.md §7, computed). 0.5 %: their number came from an
    independent FE of the same layout."""
    f, modes, tb = lowest_frequencies_hz({}, k=12, sigma_hz=5.0)
    assert f[0] == pytest.approx(5.535, rel=5e-3)
    np.testing.assert_allclose(f[:9], 5.536, rtol=5e-3)
    assert f[8] - f[0] < 0.01  # one mode per span, weakly coupled through the track
    assert f[9] == pytest.approx(19.37, rel=5e-3)
    # the flexible bearings and the track mass lower f1 from the bare 5.90 Hz by about 6 %
    assert 5.4 < f[0] < 5.65
