"""The recorder's chunk arithmetic: block sums by slices for blocks of one or two steps, the window
as a slice, and the sampled peak's first extreme (unit tier: made-up arrays, no model)."""

from __future__ import annotations

import numpy as np
import pytest

from ttbsim.indicators.peaks import reduce_sampled
from ttbsim.integrate.recorder import _add_short_blocks


@pytest.mark.parametrize("every", [1, 2])
def test_short_blocks_add_what_reduceat_adds_to_the_bit(every) -> None:
    """Chunks that begin and end inside a block or on its boundary, values over sixteen decades:
    the sums are those of np.add.reduceat on the chunk's blocks added to the running sums."""
    rng = np.random.default_rng(7)
    for _ in range(300):
        first, k = int(rng.integers(0, 60)), int(rng.integers(1, 45))
        x = rng.standard_normal((k, 3, 2)) * 10.0 ** rng.uniform(-8, 8, (k, 3, 2))
        expected = rng.standard_normal(((first + k) // every + 2, 3, 2))
        got = expected.copy()
        blocks = (first + np.arange(k)) // every
        first_of_block = np.flatnonzero(np.r_[True, blocks[1:] != blocks[:-1]])
        expected[blocks[first_of_block]] += np.add.reduceat(x, first_of_block, axis=0)
        _add_short_blocks(got, x, first, every)
        assert np.array_equal(got, expected), (first, k)


def test_the_sampled_peak_refines_the_first_of_equal_extremes() -> None:
    """Two samples share the maximum: the vertex is the first one's, 1 + 0.5^2 / (8 * 1.5), not the
    second's, 1 + 0.9^2 / (8 * 1.1)."""
    y = np.array([0.0, 1.0, 0.5, 0.0, 1.0, 0.9, 0.0])
    assert reduce_sampled(y, "max") == pytest.approx(1.0 + 0.25 / 12.0, rel=1e-14)
    columns = np.stack([y, y[::-1]], axis=1)  # reversed, the other one comes first
    assert reduce_sampled(columns, "max") == pytest.approx([1.0 + 0.25 / 12.0, 1.0 + 0.81 / 8.8], rel=1e-14)


# --- refined segments (ttbsim.integrate.adaptive): r fine rows a step ---------------------------

R, EVERY = 5, 2  # fine rows a step, steps a recorded row


def _recorder(n_steps: int, every: int, dt: float, window: tuple[int, int]):
    from ttbsim.channels import CHANNELS, PEAKS, Context
    from ttbsim.indicators.evaluation import evaluations
    from ttbsim.integrate.recorder import Recorder
    from ttbsim.integrate.system import PickTable
    from ttbsim.scenario.load import load_scenario

    width = 2
    table = PickTable(("train/wheel_rail_force",), {"train/wheel_rail_force": slice(0, width)},
                      np.zeros(width, dtype=np.int64), np.arange(width), np.zeros(width, dtype=bool))
    names = ("ground/acceleration", "train/wheel_rail_force", "train/load_reduction_ratio")
    channels = tuple(c for c in CHANNELS if c.name in names)
    peaks = tuple(p for p in PEAKS if p.channel in names)
    return Recorder(channels, peaks, table, Context(np.full(width, 150e3)), n_steps, every, window,
                    (window[0] * dt, window[1] * dt), dt, evaluations=evaluations(load_scenario(None)))


def _force(n_rows: int, dt_f: float, seed: int = 3) -> np.ndarray:
    """(n_rows, 1, 2) axle forces about 150 kN, sums of sinusoids of 1-8 Hz (the filters' band), with two
    lift-offs (zero force) in column 0."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_rows) * dt_f
    f_hz, phase, amp = rng.uniform(1.0, 8.0, (3, 6, 2)) * np.array([[[1.0]], [[0.8]], [[2e3]]])
    force = 150e3 + np.einsum("tkc->tc", amp * np.sin(2 * np.pi * f_hz * t[:, None, None] + phase))[:, None, :]
    force[1203:1241, 0, 0] = 0.0
    force[3007:3008, 0, 0] = 0.0
    return force


def test_a_run_refined_everywhere_records_what_the_fine_step_records() -> None:
    """The same fine rows handed over as refined steps (r rows a step, dt = r dt_f, output every 2
    steps) and as steps of dt_f (output every 2 r): the same histories at the same times, the same
    raw peaks, lift-off events and time off the rail, and the same evaluated (filtered block-mean)
    peaks within 1e-4.

    Why not to the bit: a block of two refined steps holds the mean of its fine rows centred on the
    block (rows 10 j - 2 .. 10 j + 7 for the steps 2 j and 2 j + 1), where the run at dt_f puts rows
    10 J .. 10 J + 9 in its block J: the same boxcar, each at its own times, sampled 0.2 ms apart.
    On forces of 1-8 Hz under the 20 Hz low-pass the peak moves by less than
    (2 pi 8 Hz 0.2 ms)^2 / 2 = 5e-5 of the signal's swing (measured: at most 1e-7 of the peak). A
    recorder that dropped the refined rows' lift-offs or peaks fails it."""
    dt_f, steps = 1e-4, 1600
    rows = steps * R
    force = _force(rows + 1, dt_f)
    ground = np.zeros((rows + 1, 1))
    window = (40, 1500)  # in steps of dt
    coarse = _recorder(steps, EVERY, R * dt_f, window)
    fine = _recorder(rows, EVERY * R, dt_f, (window[0] * R, window[1] * R))
    coarse.add(0, force[:1], ground[:1])
    fine.add(0, force[:1], ground[:1])
    for first in range(1, steps + 1, 128):  # windows of 128 steps, as the adaptive engine hands them over
        k = min(128, steps + 1 - first)
        lo, hi = (first - 1) * R + 1, (first - 1 + k) * R + 1
        coarse.add(first, force[lo:hi], ground[lo:hi], R)
        fine.add(lo, force[lo:hi], ground[lo:hi])
    (h_c, p_c), = coarse.finish()
    (h_f, p_f), = fine.finish()
    assert np.allclose(coarse.time_s, fine.time_s, rtol=1e-12, atol=0.0)
    for name in h_c:
        assert np.array_equal(h_c[name], h_f[name]), name
    assert p_c["wheel_lift_off_count"].tolist() == p_f["wheel_lift_off_count"].tolist() == [2, 0]
    assert p_c["wheel_lift_off_time"] == pytest.approx(p_f["wheel_lift_off_time"], rel=1e-12)
    assert p_f["wheel_lift_off_time"][0] == pytest.approx(39 * dt_f, rel=1e-12)
    for name in p_f:
        if name.endswith("_evaluated"):
            assert p_c[name] == pytest.approx(p_f[name], rel=5e-5, nan_ok=True), name
        elif name != "wheel_lift_off_time":  # above, to rounding (39 / 5 * 5e-4 against 39 * 1e-4)
            assert np.array_equal(p_c[name], p_f[name], equal_nan=True), name


def test_a_refined_window_among_coarse_ones_keeps_its_fine_peaks() -> None:
    """A spike between two steps' times, in a refined window, reaches the raw peak; the histories keep
    the rows at the steps' times (the spike is not one of them), and a fine row off the rail counts
    dt / r to the time off it."""
    dt, steps = 5e-4, 300
    rec = _recorder(steps, EVERY, dt, (0, steps))
    ground = np.zeros((R * steps + 1, 1))
    base = np.full((steps + 1, 1, 2), 150e3)
    rec.add(0, base[:1], ground[:1])
    rec.add(1, base[1:129], ground[1:129])
    fine = np.full((128 * R, 1, 2), 150e3)
    fine[10 * R + 2, 0, 1] = 400e3  # between the times of steps 139 and 140
    fine[20 * R + 1:20 * R + 4, 0, 0] = 0.0  # three fine rows off the rail
    rec.add(129, fine, ground[:128 * R], R)
    rec.add(257, base[257:], ground[:steps - 256])
    (h, p), = rec.finish()
    assert p["wheel_rail_force_max"].tolist() == [150e3, 400e3]
    assert h["train/wheel_rail_force"].max() == 150e3
    assert len(h["train/wheel_rail_force"]) == steps // EVERY + 1
    assert p["wheel_lift_off_count"].tolist() == [1, 0]
    assert p["wheel_lift_off_time"][0] == pytest.approx(3 * dt / R, rel=1e-12)


@pytest.mark.parametrize("r", [2, 4, 5, 10])
def test_a_refined_steps_block_value_is_centred_on_its_time(r) -> None:
    """On a ramp x = a + b t the boxcar of one step centred on each step's time is the ramp at that
    time, for odd and even r (an off-centre mean, e.g. of the step's own r rows, is off by
    b (r - 1) / (2 r) dt); on x = t^2 it is t^2 + dt^2 (r^2 + 2) / (12 r^2) for an even r, the
    trapezoid's second moment, and t^2 + dt^2 (r^2 - 1) / (12 r^2) for an odd one."""
    from ttbsim.integrate.recorder import _centred_means

    k, dt = 7, 1.0
    t_fine = (np.arange(k * r) + 1) * dt / r  # the fine rows of steps 1 .. k (the last of each at k dt)
    t_steps = t_fine[r - 1::r]
    ramp = 3.0 + 2.0 * t_fine
    got = _centred_means(ramp[:, None], (3.0 + 2.0 * t_steps)[:, None], r)[:, 0]
    assert got == pytest.approx(3.0 + 2.0 * t_steps, rel=1e-14)
    second = (r * r + 2) / (12 * r * r) if r % 2 == 0 else (r * r - 1) / (12 * r * r)
    got = _centred_means((t_fine ** 2)[:, None], (t_steps ** 2)[:, None], r)[:, 0]
    assert got[:-1] == pytest.approx(t_steps[:-1] ** 2 + second * dt ** 2, rel=1e-13)
    assert got[-1] == t_steps[-1] ** 2  # the window's last step: its row at its time
