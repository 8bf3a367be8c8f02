"""Each study's result writes itself, reads back as what was written, and opens in xarray.

The results are made up (no run): the file layers need none, and what is checked is that every field
of the typed result survives the round trip, including the keys of a proof of several scenarios
("LABEL/column", nested groups in the file) and the NaN of a failed candidate.
"""

from __future__ import annotations

import math
from pathlib import Path

import h5py
import numpy as np
import pytest

from ttbsim.calibrate import Calibration, read_calibration
from ttbsim.calibrate.rules import Comparison, DecayBound
from ttbsim.convergence import CandidateRun, Convergence, read_convergence
from ttbsim.errors import TtbsimError
from ttbsim.scenario.load import load_scenario


def made_up_convergence(labels: tuple[str, ...] = ()) -> Convergence:
    keys = [f"{label}/carbody_acceleration_max_m_s2" for label in labels] or ["carbody_acceleration_max_m_s2"]
    runs = tuple(CandidateRun(dt, every, status, message, {k: v for k in keys}, wall, steps, caught)
                 for dt, every, status, message, v, wall, steps, caught in (
                     (1e-4, 10, "done", "", 0.50, 12.5, 20000, []),
                     (2e-4, 5, "done", "", 0.501, 6.25, 10000, ["a warning"]),
                     (1e-3, 1, "failed", "diverged", math.nan, 1.5, 700, [])))
    changes = {k: [0.0, 0.002, math.nan] for k in keys}
    agrees = {k: [True, True, False] for k in keys}
    return Convergence(runs, 0.005, changes, agrees, 2e-4, 2.0, True, load_scenario().model_dump_json(), labels,
                       1.6e5)


def same(a: Convergence, b: Convergence) -> None:
    assert a.time_steps_s == b.time_steps_s and a.labels == b.labels
    assert (a.tolerance, a.recommended_s, a.duration_s, a.shortened, a.force_scale_n, a.scenario_json) == \
           (b.tolerance, b.recommended_s, b.duration_s, b.shortened, b.force_scale_n, b.scenario_json)
    np.testing.assert_array_equal(np.array(list(a.changes.values())), np.array(list(b.changes.values())))
    assert a.agrees == b.agrees and list(a.changes) == list(b.changes)
    for ra, rb in zip(a.runs, b.runs):
        assert (ra.time_step_s, ra.output_every, ra.status, ra.message, ra.wall_time_s, ra.steps, ra.warnings) == \
               (rb.time_step_s, rb.output_every, rb.status, rb.message, rb.wall_time_s, rb.steps, rb.warnings)
        np.testing.assert_array_equal(list(ra.values.values()), list(rb.values.values()))
        assert list(ra.values) == list(rb.values)


@pytest.mark.parametrize("labels", [(), ("A_0.6g", "B_0.6g")])
def test_a_convergence_reads_back_as_written(tmp_path: Path, labels) -> None:
    conv = made_up_convergence(labels)
    path = conv.write(tmp_path / "c.h5")
    back = Convergence.read(path)
    same(conv, back)
    assert back.passes() == [True, True, False] and back.worst(1) == conv.worst(1)


def test_a_convergence_opens_in_xarray_on_the_candidates(tmp_path: Path) -> None:
    pytest.importorskip("xarray")
    ds = made_up_convergence(("A_0.6g",)).to_xarray()
    assert ds.sizes == {"time_step": 3}
    np.testing.assert_array_equal(ds["time_step"].values, [1e-4, 2e-4, 1e-3])
    assert ds["A_0.6g__carbody_acceleration_max_m_s2"].attrs["units"] == "m/s^2"
    assert ds["agrees"].values.tolist() == [True, True, False]
    assert ds.attrs["recommended_time_step_s"] == 2e-4


def made_up_calibration() -> Calibration:
    t = np.linspace(0.0, 1.0, 11)
    comparisons = [Comparison(n, 100 * n, 2.0 * n, 1e-3, 1.1e-3, -0.09 / n, 0.02, 0.01 / n, 0.0, [0, 1],
                              np.sin(t * n), np.cos(t * n), n < 3) for n in (1, 3)]
    return Calibration(load_scenario(), 12, 5000, 30.5, t, comparisons, DecayBound(48.6, 300.0, 2, 12), 0.05)


def test_a_calibration_reads_back_as_written(tmp_path: Path) -> None:
    cal = made_up_calibration()
    back = read_calibration(cal.write(tmp_path / "s.h5"))
    assert back.base == cal.base and back.bound == cal.bound
    assert (back.reference_spans, back.reference_dofs, back.reference_wall_time_s, back.tolerance) == (12, 5000, 30.5,
                                                                                                      0.05)
    np.testing.assert_array_equal(back.time_s, cal.time_s)
    for a, b in zip(cal.comparisons, back.comparisons):
        for name in ("n_spans", "dofs", "wall_time_s", "peak_loop_m", "peak_reference_m", "peak_error", "rms_error",
                     "force_error", "carbody_error", "laps", "shorter_than_train"):
            assert getattr(a, name) == getattr(b, name), name
        np.testing.assert_array_equal(a.loop_history_m, b.loop_history_m)
        np.testing.assert_array_equal(a.equivalent_history_m, b.equivalent_history_m)
    assert back.best is not None and back.best.n_spans == 3  # 1 span is shorter than the train
    with h5py.File(tmp_path / "s.h5") as f:
        assert f.attrs["recommended_spans"] == 3


def test_a_calibration_opens_in_xarray_on_loops_and_time() -> None:
    pytest.importorskip("xarray")
    ds = made_up_calibration().to_xarray()
    assert ds.sizes == {"spans": 2, "time": 11}
    assert ds["span1_midspan_displacement"].dims == ("time", "spans")
    np.testing.assert_allclose(ds["peak_error"].values, [-0.09, -0.03])


@pytest.mark.parametrize("reader", [read_convergence, read_calibration])
def test_a_file_of_another_kind_is_one_sentence(tmp_path: Path, reader) -> None:
    text = tmp_path / "x.h5"
    text.write_text("not hdf5")
    with pytest.raises(TtbsimError, match="is not an HDF5 file"):
        reader(text)
    other = tmp_path / "o.h5"
    with h5py.File(other, "w") as f:
        f["x"] = 1
    with pytest.raises(TtbsimError, match="is not a file of `ttbsim"):
        reader(other)
