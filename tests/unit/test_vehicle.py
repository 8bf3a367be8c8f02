"""The 10-DOF car and the train layout (docs/explanation/model.md §2, docs/explanation/parameters.md §1)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sl
from scipy.linalg import null_space

from ttbsim.contact.laws import contact_coefficient, linearized_stiffness
from ttbsim.model.vehicle import WHEELSET_Z, build_train, car_matrices, translation_vector
from ttbsim.scenario import builtin
from ttbsim.scenario.schema import Vehicle

G = 9.81  # m/s^2, docs/explanation/model.md §2 ("g = 9.81 throughout"); docs/explanation/parameters.md uses 9.8 for
          # its kN values
NAMES = ["ICE3-motor", "ICE3-trailer"]


def vehicle(name: str) -> Vehicle:
    return Vehicle(**builtin.VEHICLES[name])


@pytest.mark.parametrize("name", NAMES)
def test_car_matrices_symmetric_and_definite_where_they_should_be(name):
    car = car_matrices(vehicle(name))
    for a in (car.mass, car.damping, car.stiffness):
        assert a.shape == (10, 10)
        np.testing.assert_allclose(a, a.T, rtol=0, atol=0)
    assert np.all(np.linalg.eigvalsh(car.mass) > 0)
    # with the wheelsets held, the sprung part (car body + bogies) is stable: K_ss positive definite
    free = np.setdiff1d(np.arange(10), WHEELSET_Z)
    assert np.all(np.linalg.eigvalsh(car.stiffness[np.ix_(free, free)]) > 0)
    assert np.all(np.linalg.eigvalsh(car.damping[np.ix_(free, free)]) > 0)


@pytest.mark.parametrize("name", NAMES)
def test_free_car_zero_energy_modes(name):
    """A free car (no contact) has 10 DOFs and 6 springs, so K has a 4-dimensional null space:
    the whole car's bounce and pitch, and each bogie pitching about its centre with its two
    wheelsets following (the planar wheelset has no pitch DOF, so nothing resists that)."""
    v = vehicle(name)
    k = car_matrices(v).stiffness
    lc, lt = v.bogie_half_distance_m, v.wheelbase_half_m
    # order: Zc, bc, Zt1, bt1, Zt2, bt2, Zw1..Zw4; a point at lever a ahead moves z + a*beta
    bounce = np.array([1, 0, 1, 0, 1, 0, 1, 1, 1, 1], dtype=float)
    pitch = np.array([0, 1, lc, 1, -lc, 1, lc + lt, lc - lt, -lc + lt, -lc - lt])
    bogie1 = np.array([0, 0, 0, 1, 0, 0, lt, -lt, 0, 0], dtype=float)
    bogie2 = np.array([0, 0, 0, 0, 0, 1, 0, 0, lt, -lt], dtype=float)
    scale = np.abs(k).max()
    for mode in (bounce, pitch, bogie1, bogie2):
        np.testing.assert_allclose(k @ mode, 0.0, atol=1e-12 * scale * 10)
    ns = null_space(k, rcond=1e-10)
    assert ns.shape[1] == 4
    basis = np.column_stack([bounce, pitch, bogie1, bogie2])
    np.testing.assert_allclose(ns @ (ns.T @ basis), basis, atol=1e-9 * np.abs(basis).max())
    # the car-body bounce alone (bogies and wheelsets still) does stretch the secondary springs
    e0 = np.zeros(10)
    e0[0] = 1.0
    assert e0 @ k @ e0 == pytest.approx(2 * v.secondary_stiffness_n_per_m)


@pytest.mark.parametrize("name", NAMES)
def test_static_wheelset_loads(name):
    v = vehicle(name)
    p0 = (v.carbody_mass_kg / 4 + v.bogie_mass_kg / 2 + v.wheelset_mass_kg) * G
    np.testing.assert_allclose(car_matrices(v).static_axle_load_n, p0, rtol=1e-9)
    # and the sum is the car's weight
    total = (v.carbody_mass_kg + 2 * v.bogie_mass_kg + 4 * v.wheelset_mass_kg) * G
    assert car_matrices(v).static_axle_load_n.sum() == pytest.approx(total, rel=1e-12)


def test_static_load_of_the_motor_car_is_the_papers_axle_load():
    # (48000/4 + 3200/2 + 2400) kg = 16 t: 156.96 kN with g = 9.81 (156.8 kN with the paper's 9.8)
    np.testing.assert_allclose(car_matrices(vehicle("ICE3-motor")).static_axle_load_n, 16_000.0 * G, rtol=1e-12)


def test_static_loads_have_no_moment_about_the_car_centre():
    """The car's masses are all centred, so the wheelset reactions have zero moment about it."""
    v = vehicle("ICE3-trailer")
    car = car_matrices(v)
    lc, lt = v.bogie_half_distance_m, v.wheelbase_half_m
    x = np.array([lc + lt, lc - lt, -lc + lt, -lc - lt])
    assert np.dot(car.static_axle_load_n, x) == pytest.approx(0.0, abs=1e-9 * car.static_axle_load_n.sum())


def test_train_layout_as_model_md_states_it():
    vehicles = [vehicle(n) for n in builtin.ICE3_TRAIN]
    assert builtin.ICE3_TRAIN == ["ICE3-motor"] + ["ICE3-trailer"] * 6 + ["ICE3-motor"]
    front = -200.0
    train = build_train(vehicles, front)
    lc, lt, length = 8.6875, 1.25, 24.275  # docs/explanation/parameters.md §1, [S1]; length 2*(lc + 3.45)
    assert train.n_cars == 8 and train.n_wheelsets == 32 and train.n_dofs == 80
    assert train.wheelset_x0_m[0] == pytest.approx(front, abs=1e-12)
    centres = front - (lc + lt) - length * np.arange(8)  # equal cars: spacing (L_k + L_k+1)/2 = L
    expected = (centres[:, None] + np.array([lc + lt, lc - lt, -lc + lt, -lc - lt])[None, :]).ravel()
    np.testing.assert_allclose(train.wheelset_x0_m, expected, rtol=0, atol=1e-9)
    assert np.all(np.diff(train.wheelset_x0_m) < 0)  # numbered front to back
    # adjacent axles of two coupled cars: L - 2 (lc + lt) = 4.40 m (docs/explanation/parameters.md §1)
    assert train.wheelset_x0_m[3] - train.wheelset_x0_m[4] == pytest.approx(4.40, abs=1e-9)
    assert train.length_m == pytest.approx(8 * 24.275, abs=1e-9)  # 194.2 m
    assert train.length_m == pytest.approx(194.2, abs=1e-9)
    # DOF maps: car body bounce is DOF 0 of each car, wheelsets 6..9
    np.testing.assert_array_equal(train.carbody_dofs, np.arange(8) * 10)
    np.testing.assert_array_equal(train.wheelset_dofs, (np.arange(8)[:, None] * 10 + np.arange(6, 10)).ravel())
    np.testing.assert_array_equal(train.iota, np.tile(translation_vector(), 8))
    np.testing.assert_array_equal(translation_vector(), [1, 0, 1, 0, 1, 0, 1, 1, 1, 1])
    motor = (48_000 / 4 + 3_200 / 2 + 2_400) * G
    trailer = (44_000 / 4 + 2_400 / 2 + 2_400) * G
    np.testing.assert_allclose(train.static_axle_load_n,
                               [motor] * 4 + [trailer] * 24 + [motor] * 4, rtol=1e-9)


def test_car_spacing_with_cars_of_different_length():
    """Centre of car k+1 is (L_k + L_k+1)/2 behind car k."""
    short = Vehicle(**{**builtin.ICE3_MOTOR, "length_m": 22.0})
    long = Vehicle(**{**builtin.ICE3_TRAILER, "length_m": 26.0})
    train = build_train([short, long, short], 0.0)
    lc, lt = 8.6875, 1.25
    c0 = -(lc + lt)
    centres = np.array([c0, c0 - (22 + 26) / 2, c0 - (22 + 26) / 2 - (26 + 22) / 2])
    np.testing.assert_allclose(train.wheelset_x0_m[[0, 4, 8]], centres + lc + lt, atol=1e-12)
    assert train.length_m == pytest.approx(22 + 26 + 22, abs=1e-9)


# Coupled 10-DOF frequencies on a rigid rail with linearised Hertz springs at the wheelsets,
# docs/explanation/parameters.md §1 (two decimals): body bounce, body pitch, then the two bogies' pairs.
FREQUENCIES_HZ = {
    "ICE3-trailer": [0.75, 0.83, 6.00, 6.00, 7.10, 7.10],  # bogie bounce 6.00, bogie pitch 7.10
    "ICE3-motor": [0.84, 0.97, 4.78, 4.78, 6.27, 6.27],  # bogie pitch 4.78, bogie bounce 6.27
}


@pytest.mark.parametrize("name", NAMES)
def test_coupled_frequencies_on_rigid_rail(name):
    v = vehicle(name)
    car = car_matrices(v)
    # per wheelset: two wheels, each the tangent k_H = 1.5 P0w^(1/3)/G at its static wheel load
    g = contact_coefficient("worn", v.wheel_radius_m)
    k_axle = 2 * linearized_stiffness(car.static_axle_load_n / 2, g)
    k = car.stiffness.copy()
    k[WHEELSET_Z, WHEELSET_Z] += k_axle
    f = np.sqrt(sl.eigh(k, car.mass, eigvals_only=True)) / (2 * np.pi)
    # PARAMETERS quotes two decimals (0.75 may be 0.7549...), so 1 % covers its rounding
    np.testing.assert_allclose(f[:6], FREQUENCIES_HZ[name], rtol=0.01)
    # the four wheelset modes: a wheelset between its contact spring and the (nearly still) bogie,
    # f = sqrt((k_axle + kp)/Mw)/2pi; 0.1 %: the bogie mass takes part a little
    f_w = np.sqrt((k_axle[0] + v.primary_stiffness_n_per_m) / v.wheelset_mass_kg) / (2 * np.pi)
    np.testing.assert_allclose(f[6:], f_w, rtol=1e-3)


def test_simplified_frequency_formulas_of_parameters_md():
    """docs/explanation/parameters.md §0: trailer body bounce sqrt(2 k_eq/Mc)/2pi, k_eq = ks 2kp/(ks + 2kp) = 0.754 Hz;
    bogie bounce sqrt((ks + 2kp)/Mt)/2pi = 5.99 Hz; bogie pitch sqrt(2 kp lt^2/Jt)/2pi = 7.10 Hz.
    The eigenvalues of the car on a rigid rail (wheelsets held) must agree to 1 %."""
    v = vehicle("ICE3-trailer")
    car = car_matrices(v)
    free = np.setdiff1d(np.arange(10), WHEELSET_Z)
    f = np.sqrt(sl.eigh(car.stiffness[np.ix_(free, free)], car.mass[np.ix_(free, free)],
                        eigvals_only=True)) / (2 * np.pi)
    ks, kp, mc, mt, jt, lt = 6.0e5, 1.40e6, 44_000.0, 2_400.0, 2_200.0, 1.25
    k_eq = ks * 2 * kp / (ks + 2 * kp)
    bounce = np.sqrt(2 * k_eq / mc) / (2 * np.pi)
    bogie_bounce = np.sqrt((ks + 2 * kp) / mt) / (2 * np.pi)
    bogie_pitch = np.sqrt(2 * kp * lt**2 / jt) / (2 * np.pi)
    assert bounce == pytest.approx(0.754, abs=5e-4)
    # the simplified body-bounce formula ignores the bogie mass: 1 %
    assert f[0] == pytest.approx(bounce, rel=0.01)
    assert f[2] == pytest.approx(bogie_bounce, rel=0.01)
    assert f[4] == pytest.approx(bogie_pitch, rel=1e-9)  # bogie pitch decouples exactly


def test_strokes_are_the_differences_of_the_dofs_they_span():
    """Secondary stroke of bogie b = car body at the pivot (Zc ± lc·βc, front +) − bogie centre Zt;
    primary stroke of wheelset w = bogie at the axle (Zt ± lt·βt) − Zw; compression positive (z down),
    written out here DOF by DOF against the train's stroke maps."""
    cars = [vehicle("ICE3-motor"), vehicle("ICE3-trailer"), vehicle("ICE3-motor")]
    train = build_train(cars, 0.0)
    u = np.random.default_rng(3).normal(size=(5, 2, train.n_dofs))  # (time, batch, DOFs)
    secondary, primary = [], []
    for i, v in enumerate(cars):
        zc, bc, zt1, bt1, zt2, bt2, *zw = np.moveaxis(u[..., 10 * i:10 * i + 10], -1, 0)
        lc, lt = v.bogie_half_distance_m, v.wheelbase_half_m
        secondary += [zc + lc * bc - zt1, zc - lc * bc - zt2]
        primary += [zt1 + lt * bt1 - zw[0], zt1 - lt * bt1 - zw[1], zt2 + lt * bt2 - zw[2], zt2 - lt * bt2 - zw[3]]
    np.testing.assert_allclose(train.secondary.of(u), np.stack(secondary, axis=-1), rtol=0, atol=1e-15)
    np.testing.assert_allclose(train.primary.of(u), np.stack(primary, axis=-1), rtol=0, atol=1e-15)
    # and the same suspensions, stretched, give the spring forces K u of the car's matrices: the sum of
    # k·stroke·(dstroke/du) over the suspensions is K u (the strokes span exactly what the springs do)
    car = car_matrices(cars[0])
    u1 = u[0, 0, :10]
    force = np.zeros(10)
    for strokes, k in ((train.secondary, cars[0].secondary_stiffness_n_per_m),
                       (train.primary, cars[0].primary_stiffness_n_per_m)):
        for j in range(len(strokes)):
            if strokes.upper_z[j] >= 10:
                continue
            grad = np.zeros(10)
            grad[strokes.upper_z[j]] += 1.0
            grad[strokes.upper_pitch[j]] += strokes.lever_m[j]
            grad[strokes.lower_z[j]] -= 1.0
            force += k * (grad @ u1) * grad
    np.testing.assert_allclose(force, car.stiffness @ u1, rtol=1e-12, atol=1e-6)


def test_the_stop_law_is_zero_inside_the_travel_continuous_and_non_decreasing() -> None:
    """S = k e (1 + (e/e_h)^2) past either clearance, 0 between; its slope is dS/ds (a central difference
    within 1e-6) and never negative: the contract the compiled Newton needs (ttbsim.contact.laws)."""
    from ttbsim.model.stops import stop_force

    cc, ce, k, eh = 0.04, 0.06, 5e6, 0.02
    s = np.linspace(-0.12, 0.12, 2401)
    f, slope = stop_force(s, cc, ce, k, eh)
    inside = (s <= cc) & (s >= -ce)
    assert np.all(f[inside] == 0.0) and np.all(slope[inside] == 0.0)
    assert np.all(np.diff(f) >= 0.0) and np.all(slope >= 0.0)
    e = 0.03  # 30 mm past the compression clearance, and past the extension one
    assert stop_force(cc + e, cc, ce, k, eh)[0] == pytest.approx(k * e * (1 + (e / eh) ** 2), rel=1e-12)
    assert stop_force(-ce - e, cc, ce, k, eh)[0] == pytest.approx(-k * e * (1 + (e / eh) ** 2), rel=1e-12)
    h = 1e-7
    away = ~inside & (np.abs(np.abs(s) - np.where(s > 0, cc, ce)) > 2 * h)
    numeric = (stop_force(s + h, cc, ce, k, eh)[0] - stop_force(s - h, cc, ce, k, eh)[0]) / (2 * h)
    np.testing.assert_allclose(slope[away], numeric[away], rtol=1e-6)
