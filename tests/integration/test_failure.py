"""The engine contract: a run that stops on the way comes back as data (status "failed", a message,
every history up to the failing step), is written to a file marked incomplete, fails only its own
column of a batch, and is kept — not retried — by a sweep. Unknown contact laws never run."""

from __future__ import annotations

import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

import ttbsim.pipeline as run_module
from tests.integration.conftest import BASE
from ttbsim.channels import channels_for
from ttbsim.cli.main import app
from ttbsim.errors import TtbsimError
from ttbsim.integrate.compiled import CompiledEngine
from ttbsim.io.hdf5 import write_result
from ttbsim.pipeline import ENGINES, build_system, prepare, run, run_batch
from ttbsim.scenario.load import scenario_from_dict
from ttbsim.sweep.plan import plan_sweep
from ttbsim.sweep.runner import run_sweep
from ttbsim.sweep.spec import load_sweep_spec
from ttbsim.sweep.store import SweepStore

runner = CliRunner()
BAD_STEP = 300


def small(**simulation) -> object:
    return scenario_from_dict({
        "simulation": {"duration_s": 0.08, "time_step_s": 1e-4, "discard_initial_s": 0.0,
                       "settle_after_entry_s": 0.0, "output_every": 1, **simulation},
        "train": {"start": "on-bridge", "cars": ["ICE3-motor", "ICE3-trailer"]},
        "earthquake": {"record": "synthetic", "amplitude_g": 0.3, "start_s": 0.0}})


@pytest.fixture()
def nan_at_step(monkeypatch):
    """Ground motions of amplitude >= 0.5 g get a NaN at BAD_STEP, after the scenario validated: the
    state stops being finite there, as a diverging run's does."""
    original = run_module.scaled_acceleration

    def poisoned(record, amplitude_g, start_s, times):
        a = original(record, amplitude_g, start_s, times)
        if amplitude_g >= 0.5 and len(a) > BAD_STEP:
            a = a.copy()
            a[BAD_STEP] = np.nan
        return a

    monkeypatch.setattr(run_module, "scaled_acceleration", poisoned)


def with_amplitude(sc, amplitude_g: float):
    return sc.model_copy(update={"earthquake": sc.earthquake.model_copy(update={"amplitude_g": amplitude_g})})


def test_an_unknown_contact_law_is_refused_by_both_engines() -> None:
    sc = small()
    bad = sc.model_copy(update={"contact": sc.contact.model_copy(update={"model": "hertz-quadratic"})})
    for engine in ENGINES:
        with pytest.raises(TtbsimError, match="is not a contact law ttbsim has"):
            run(bad, engine=engine)
    # and the compiled Newton runs no law for a code that names none (it does not fall back on one)
    p = prepare(sc)
    system = build_system(p)
    engine = CompiledEngine(system, p.ground_m_s2, system.pick_table(channels_for(True)))
    engine.law_args = engine.law_args._replace(code=7)
    chunk = engine.advance(0, 3)
    assert len(chunk.values) == 0 and "contact forces are not finite at step 1 " in str(chunk.failure)


@pytest.mark.parametrize("engine", ENGINES)
def test_a_failed_run_returns_its_histories_up_to_the_failing_step(engine, nan_at_step, tmp_path: Path) -> None:
    result = run(with_amplitude(small(), 0.6), engine=engine)
    assert result.status == "failed" and not result.success
    assert f"not finite at step {BAD_STEP} " in result.message
    # steps 0 .. BAD_STEP - 1 were completed and recorded (output_every = 1)
    assert len(result.time_s) == BAD_STEP
    assert result.time_s[-1] == pytest.approx((BAD_STEP - 1) * 1e-4)
    force = result.histories["train/wheel_rail_force"]
    assert force.shape == (BAD_STEP, 8) and np.all(np.isfinite(force))
    # the peaks are those of the steps integrated (the window opens at t = 0)
    np.testing.assert_array_equal(result.peaks["wheel_rail_force_max"], force.max(axis=0))
    assert result.info.steps_done == BAD_STEP - 1
    path = write_result(tmp_path / "failed.h5", result=result)
    with h5py.File(path) as f:
        assert not f.attrs["complete"] and f.attrs["status"] == "failed"
        assert f.attrs["message"] == result.message
        assert f["train/wheel_rail_force"].shape == (BAD_STEP, 8)
        assert "wheel_rail_force_max" in f["peaks"]


def test_one_failing_column_fails_only_itself(nan_at_step) -> None:
    base = small()
    amplitudes = [0.2, 0.6, 0.4]
    together = run_batch([with_amplitude(base, a) for a in amplitudes])
    assert [r.status for r in together] == ["done", "failed", "done"]
    for result, a in zip(together, amplitudes):
        alone = run(with_amplitude(base, a))
        assert alone.status == result.status and alone.message == result.message
        for name, values in alone.histories.items():  # a batch column is the run alone, to the bit
            assert np.array_equal(result.histories[name], values), (a, name)
        assert result.peaks.keys() == alone.peaks.keys()
        for name, values in alone.peaks.items():  # the raw and the evaluated (filtered) peaks too (NaN: the
            # MTVV of a window shorter than its 1-s integration)
            assert np.array_equal(result.peaks[name], values, equal_nan=True), (a, name)
        assert result.info.newton_iterations_total == alone.info.newton_iterations_total


def test_cli_run_that_fails_writes_an_incomplete_file_and_exits_1(tmp_path: Path) -> None:
    scenario = tmp_path / "s.toml"
    scenario.write_text(BASE + "[contact]\nmax_iterations = 1\n")
    out = tmp_path / "s.h5"
    result = runner.invoke(app, ["run", str(scenario), "-o", str(out)])
    assert result.exit_code == 1
    assert "error: the wheel–rail contact did not converge in 1 Newton iterations at step 1 " in result.stderr
    assert "Traceback" not in result.stdout + result.stderr
    with h5py.File(out) as f:
        assert not f.attrs["complete"] and f.attrs["status"] == "failed"
        assert f["time"].shape == (1,)  # the static state only


def test_a_sweep_keeps_a_failed_job_with_its_partial_peaks_and_does_not_rerun_it(
        case: Path, tmp_path: Path, nan_at_step, monkeypatch) -> None:
    out = tmp_path / "s.h5"
    # the case's 1.2-s jobs at dt = 2e-4, 0.2, 0.4, 0.6 g; its analysis window opens at 1 s (step
    # 5000): the 0.6-g jobs fail inside it, at step 5500, with peaks over 1.0-1.1 s
    monkeypatch.setattr(sys.modules[__name__], "BAD_STEP", 5500)
    plan = plan_sweep(load_sweep_spec(case), case)
    with SweepStore(out) as store:
        rows = run_sweep(plan, store, n_jobs=1)
    failed = [r for r in rows if r.status == "failed"]
    assert sorted(r.key for r in failed) == ["A_0.6g", "B_0.6g"]
    assert all("not finite at step 5500 " in r.message for r in failed)
    assert all(np.isnan(v) for r in failed for v in r.peaks.values())  # never a value in the summary
    with h5py.File(out) as f:
        g = f["jobs/A_0.6g"]
        assert g.attrs["status"] == "failed" and not g.attrs["complete"]
        assert g["time"].shape[0] > 0 and "load_reduction_ratio_max" in g["peaks"]
    assert not Path(str(out) + ".jobs").exists()  # nothing left to retry
    calls = []
    monkeypatch.setattr("ttbsim.sweep.runner.run_batch", lambda scenarios: calls.append(scenarios))
    with SweepStore(out) as store:
        again = run_sweep(plan_sweep(load_sweep_spec(case), case), store, n_jobs=1)
    assert calls == [] and [r.status for r in again] == [r.status for r in rows]
