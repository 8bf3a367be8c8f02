"""Nothing silent, nothing mixed, nothing lost (issue 19): a resume never reuses another record's
result, a bad first record fails only its jobs, an output never destroys an input or runs beside
another sweep through a symlink, bad input fails before any computation and leaves nothing behind."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from typer.testing import CliRunner

from tests.integration.conftest import write_at2
from ttbsim.cli.main import app
from ttbsim.sweep.file import read_sweep
from ttbsim.sweep.store import SweepStore

runner = CliRunner()


def one_sentence(result, *fragments: str) -> str:
    assert result.exit_code == 1, result.output
    assert "Traceback" not in result.output + result.stderr
    text = " ".join(result.stderr.split())
    assert text.startswith("error:"), text
    for fragment in fragments:
        assert fragment in text, text
    return text


def test_a_resume_with_a_record_replaced_under_the_same_path_is_refused(case: Path, tmp_path: Path) -> None:
    out = tmp_path / "s.h5"
    assert runner.invoke(app, ["sweep", str(case), "-o", str(out), "--amplitudes", "0.2"]).exit_code == 0
    write_at2(case.parent / "rec" / "A.AT2", 7)  # another record, same file name
    again = runner.invoke(app, ["sweep", str(case), "-o", str(out), "--amplitudes", "0.2"])
    one_sentence(again, "record 'A' is not the file the finished jobs", "content changed")
    # the finished jobs are untouched
    assert (read_sweep(out)["status"] == "done").all()


def test_a_bad_first_record_fails_its_own_jobs_and_the_others_run(case: Path, tmp_path: Path) -> None:
    records = case.parent / "rec"
    (records / "0BAD.AT2").write_text("PEER\nnot a record\n")  # sorts first in the folder
    out = tmp_path / "s.h5"
    result = runner.invoke(app, ["sweep", str(case), "-o", str(out), "--amplitudes", "0.2"])
    assert result.exit_code == 1 and "1 job(s) did not finish" in result.stdout
    table = read_sweep(out)
    assert table.loc["0BAD_0.2g", "status"] == "failed"
    assert (table.drop("0BAD_0.2g")["status"] == "done").all() and len(table) == 4  # baseline, A, B


@pytest.mark.parametrize("name, fragment", [("sw.csv", "must end in .h5"), ("sw", "must end in .h5")])
def test_an_output_that_is_not_hdf5_is_refused_before_running(case: Path, tmp_path: Path, name: str,
                                                              fragment: str) -> None:
    out = tmp_path / name
    one_sentence(runner.invoke(app, ["sweep", str(case), "-o", str(out)]), fragment)
    assert not out.exists() and list(tmp_path.glob(name + ".*")) == []


def test_an_output_that_is_an_input_is_refused(case: Path, tmp_path: Path) -> None:
    record = case.parent / "rec" / "A.AT2"
    before = record.read_bytes()
    hdf5_named = case.parent / "rec" / "A.h5"
    hdf5_named.write_bytes(before)  # a record that happens to end in .h5 is still an input
    result = runner.invoke(app, ["sweep", str(case), "-o", str(hdf5_named), "--records", str(hdf5_named),
                                 "--amplitudes", "0.2"])
    one_sentence(result, "is an input of this command")
    assert hdf5_named.read_bytes() == before
    scenario = tmp_path / "s.h5"
    scenario.write_text((case.parent / "base.toml").read_text())
    one_sentence(runner.invoke(app, ["run", str(scenario), "-o", str(scenario)]), "is an input of this command")


def test_a_symlink_to_an_output_being_written_shares_its_lock(case: Path, tmp_path: Path) -> None:
    target = tmp_path / "target.h5"
    link = tmp_path / "link.h5"
    link.symlink_to(target)
    with SweepStore(target):
        one_sentence(runner.invoke(app, ["sweep", str(case), "-o", str(link)]), "another sweep is writing")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere: no read-only folder to test with")
def test_a_read_only_output_folder_fails_before_the_run_and_leaves_nothing(case: Path, tmp_path: Path) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        one_sentence(runner.invoke(app, ["sweep", str(case), "-o", str(locked / "s.h5")]), "no permission")
        one_sentence(runner.invoke(app, ["run", "-o", str(locked / "r.h5")]), "no permission")
        assert list(locked.iterdir()) == []
    finally:
        locked.chmod(0o700)


def test_an_output_folder_without_write_permission_is_refused(tmp_path: Path, monkeypatch) -> None:
    # as root the folder above is writable anyway: the check's answer is what os.access says
    from ttbsim.errors import TtbsimError
    from ttbsim.io.atomic import check_output

    real = os.access
    monkeypatch.setattr(os, "access", lambda path, mode: False if Path(path) == tmp_path else real(path, mode))
    with pytest.raises(TtbsimError, match="no permission to write"):
        check_output(tmp_path / "s.h5")


def test_outputs_under_a_file_or_naming_a_folder_fail_before_running(tmp_path: Path) -> None:
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    one_sentence(runner.invoke(app, ["run", "-o", str(plain / "r.h5")]), "is a file, not a folder")
    one_sentence(runner.invoke(app, ["run", "-o", str(tmp_path)]), "is a folder")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plain.txt"]


@pytest.mark.parametrize("override", ["train.speed_kmh=inf", "simulation.duration_s=inf",
                                      "track.fastener.stiffness_n_per_m=inf", "damping.frequencies_hz=[1.0, inf]",
                                      "vehicles.ICE3-motor.carbody_mass_kg=nan"])
def test_inf_or_nan_in_a_float_field_is_one_sentence(override: str, tmp_path: Path) -> None:
    field = override.split("=")[0]
    one_sentence(runner.invoke(app, ["check", "--set", override]), field, "finite number")


@pytest.mark.parametrize("amplitudes, fragment", [("0.1,nan", "finite"), ("0.1:inf:0.1", "finite"),
                                                  ("0:1000:1e-6", "more than a sweep may have")])
def test_bad_amplitudes_are_one_sentence(case: Path, tmp_path: Path, amplitudes: str, fragment: str) -> None:
    one_sentence(runner.invoke(app, ["sweep", str(case), "-o", str(tmp_path / "s.h5"), "--amplitudes", amplitudes]),
                 fragment)
    assert list(tmp_path.glob("s.h5*")) == []


def test_an_amplitude_range_never_runs_past_stop() -> None:
    from ttbsim.errors import TtbsimError
    from ttbsim.sweep.spec import parse_amplitudes

    with pytest.raises(TtbsimError, match="do not land on 1: they give 0.1, 0.45, 0.8"):
        parse_amplitudes("0.1:1.0:0.35")  # once taken in silence as 0.1, 0.45, 0.8
    assert parse_amplitudes("0.1:1.0:0.1")[-1] == 1.0


def test_a_killed_assembly_leaves_no_temporary_after_the_resume(case: Path, tmp_path: Path) -> None:
    out = tmp_path / "s.h5"
    stale = [tmp_path / "s.h5.k1ll3d.tmp", tmp_path / "s.csv.k1ll3d.tmp"]
    for path in stale:
        path.write_bytes(b"\0" * 4096)  # what a SIGKILL during assembly leaves
    assert runner.invoke(app, ["sweep", str(case), "-o", str(out), "--amplitudes", "0.2"]).exit_code == 0
    assert not any(p.exists() for p in stale) and list(tmp_path.glob("*.tmp")) == []


@pytest.mark.parametrize("content", [b"\x89HDF\r\n\x1a\n\0\0binary", b"\xff\xfe\0\0"])
def test_a_binary_file_given_as_a_scenario_or_sweep_is_one_sentence(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "x.h5"
    path.write_bytes(content)
    one_sentence(runner.invoke(app, ["check", str(path)]), "is not a text file")
    one_sentence(runner.invoke(app, ["run", str(path), "-o", str(tmp_path / "r.h5")]), "is not a text file")
    one_sentence(runner.invoke(app, ["sweep", str(path), "-o", str(tmp_path / "s.h5")]), "is not a text file")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.h5"]


def test_a_run_too_long_for_memory_is_refused_before_allocating(tmp_path: Path) -> None:
    # 1e9 s at 2e-4 s: 5e12 steps, far beyond any machine; refused in milliseconds, by check too
    one_sentence(runner.invoke(app, ["check", "--set", "simulation.duration_s=1e9"]), "GiB, mostly for its histories")
    one_sentence(runner.invoke(app, ["run", "--set", "simulation.duration_s=1e9", "-o", str(tmp_path / "r.h5")]),
                 "shorten simulation.duration_s")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("overrides, fragment", [
    (["earthquake.amplitude_g=0.5", 'earthquake.record="none"'], "scales no record"),
    (['irregularity.file="x.csv"'], "is not read"),
    (["train.speed_kmh=900"], "faster than any wheel-rail train"),
    (["earthquake.amplitude_g=6"], "more than any recorded vertical"),
    (["earthquake.start_s=100"], "after the run ends"),
])
def test_legal_input_that_would_do_nothing_or_is_implausible_warns(overrides: list[str], fragment: str) -> None:
    args = ["check"] + [a for o in overrides for a in ("--set", o)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "warning:" in result.stderr and fragment in " ".join(result.stderr.split())


def _kill_and_watch(proc, workers: list[int], within_s: float = 10.0) -> list[int]:
    """SIGKILL ``proc``; the ``workers`` still alive (not zombies) ``within_s`` seconds later."""
    import signal
    import time

    proc.send_signal(signal.SIGKILL)
    proc.wait()
    gone = time.monotonic() + within_s
    while time.monotonic() < gone and any(Path(f"/proc/{pid}").exists() for pid in workers):
        time.sleep(0.1)
    return [pid for pid in workers if Path(f"/proc/{pid}/stat").exists()
            and Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"]


def _children(pid: int) -> list[tuple[int, str]]:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            if int(fields[1]) == pid:
                cmd = (stat.parent / "cmdline").read_bytes().replace(b"\0", b" ").decode()
                out.append((int(stat.parent.name), cmd))
        except (OSError, ValueError, IndexError):
            continue
    return out


@pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="finds the workers through /proc")
def test_a_killed_worker_fails_only_the_jobs_it_held(case: Path, tmp_path: Path) -> None:
    """SIGKILL one loky worker while it runs a job: that job fails with its sentence, the jobs that had
    not started run in a new pool, and every other job is done."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "k.h5"
    sweep = subprocess.Popen([sys.executable, "-m", "ttbsim", "sweep", str(case), "-o", str(out), "-j", "2",
                              "--batch-size", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    jobs_dir = tmp_path / "k.h5.jobs"
    killed = None
    deadline = time.monotonic() + 240
    while killed is None and time.monotonic() < deadline and sweep.poll() is None:
        started = list(jobs_dir.glob("*.started")) if jobs_dir.is_dir() else []
        done = list(jobs_dir.glob("*.h5")) if jobs_dir.is_dir() else []
        workers = [pid for pid, cmd in _children(sweep.pid) if "loky" in cmd and "resource_tracker" not in cmd]
        if len(started) > len(done) and workers:  # a worker is inside a job
            os.kill(workers[0], signal.SIGKILL)
            killed = workers[0]
        time.sleep(0.02)
    stdout, stderr = sweep.communicate(timeout=600)
    assert killed is not None, "no worker was caught inside a job"
    assert sweep.returncode == 1, stdout + stderr
    table = read_sweep(out)
    failed = table[table["status"] != "done"]
    assert 1 <= len(failed) <= 2, table[["status", "message"]]  # the killed worker's job (and its neighbour's)
    assert all("worker process running it died" in m for m in failed["message"])
    assert (table.drop(failed.index)["status"] == "done").all() and len(table) == 7
    assert not list(jobs_dir.glob("*.started")) if jobs_dir.is_dir() else True


def test_a_batch_gives_each_job_its_own_earthquake_warnings(tmp_path: Path) -> None:
    import warnings

    from ttbsim import load_scenario, run_batch

    record = write_at2(tmp_path / "R.AT2", 1)
    base = ["simulation.duration_s=1.2", 'train.cars=["ICE3-motor"]', 'train.start="on-bridge"',
            "earthquake.start_s=0.0", f"earthquake.record={str(record)!r}".replace("'", '"')]
    calm, strong = (load_scenario(None, overrides=[*base, f"earthquake.amplitude_g={a}"]) for a in (1.0, 6.0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a, b = run_batch([calm, strong])
    assert not any("beyond 5 g" in w for w in a.warnings)
    assert any("beyond 5 g" in w for w in b.warnings)


def test_proof_options_without_auto_are_one_sentence(case: Path, tmp_path: Path) -> None:
    one_sentence(runner.invoke(app, ["sweep", str(case), "-o", str(tmp_path / "s.h5"), "--tolerance", "0.01"]),
                 "choose the proof of --time-step auto")


@pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="finds the workers through /proc")
def test_the_workers_die_with_a_killed_sweep(case: Path, tmp_path: Path) -> None:
    """SIGKILL the sweep itself while its workers run jobs: they exit within seconds instead of finishing
    jobs nobody will read (and competing with the resumed sweep); the resume then completes."""
    import subprocess
    import sys
    import time

    out = tmp_path / "k.h5"
    args = [sys.executable, "-m", "ttbsim", "sweep", str(case), "-o", str(out), "-j", "2", "--batch-size", "1"]
    sweep = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    jobs_dir = tmp_path / "k.h5.jobs"
    workers: list[int] = []
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and sweep.poll() is None:
        started = {p.name.removesuffix(".started") for p in jobs_dir.glob("*.started")} if jobs_dir.is_dir() else set()
        done = {p.name.removesuffix(".h5") for p in jobs_dir.glob("*.h5")} if jobs_dir.is_dir() else set()
        workers = [pid for pid, cmd in _children(sweep.pid) if "loky" in cmd and "resource_tracker" not in cmd]
        if len(started - done) >= 2 and len(workers) == 2:  # both workers inside a job
            break
        time.sleep(0.02)
    assert len(workers) == 2, "the two workers were not caught inside jobs"
    alive = _kill_and_watch(sweep, workers)
    assert not alive, f"workers {alive} outlived the sweep"
    again = runner.invoke(app, ["sweep", str(case), "-o", str(out), "-j", "2", "--batch-size", "1"])
    assert again.exit_code == 0, again.output
    assert (read_sweep(out)["status"] == "done").all()


@pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="finds the workers through /proc")
def test_the_workers_of_a_time_step_proof_die_with_it(tmp_path: Path) -> None:
    """SIGKILL `ttbsim converge` while its two workers integrate their candidates (the proof of
    `--time-step auto` is the same call): they exit within seconds instead of finishing a run of minutes."""
    import subprocess
    import sys
    import time

    scenario = tmp_path / "s.toml"
    scenario.write_text('[simulation]\nduration_s = 6.0\n[train]\nstart = "on-bridge"\n'
                        'cars = ["ICE3-motor", "ICE3-trailer"]\n[earthquake]\nrecord = "synthetic"\nstart_s = 0.0\n')
    args = [sys.executable, "-m", "ttbsim", "converge", str(scenario), "--time-steps", "1e-4,2e-4", "-j", "2",
            "-o", str(tmp_path / "c.h5")]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers: list[int] = []
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None and len(workers) < 2:
        workers = [pid for pid, cmd in _children(proc.pid) if "loky" in cmd and "resource_tracker" not in cmd]
        time.sleep(0.05)
    assert len(workers) == 2, "the proof's two workers were not seen"
    time.sleep(5.0)  # both inside their candidate's run (a 6-s run at 1e-4 s takes far longer than this)
    assert proc.poll() is None, "the proof ended before it could be killed"
    alive = _kill_and_watch(proc, workers)
    assert not alive, f"workers {alive} outlived the proof"


def test_an_error_found_after_loading_names_the_file_and_the_field(tmp_path: Path) -> None:
    bad = tmp_path / "bad.AT2"
    bad.write_text("PEER\nnot a record\n")
    scenario = tmp_path / "s.toml"
    scenario.write_text(f'[earthquake]\nrecord = "{bad}"\n[train]\nstart = "on-bridge"\n'
                        '[simulation]\nduration_s = 1.5\n')
    text = one_sentence(runner.invoke(app, ["run", str(scenario), "-o", str(tmp_path / "r.h5")]),
                        str(scenario), "earthquake.record", "bad.AT2")
    assert text.index(str(scenario)) < text.index("earthquake.record")
    one_sentence(runner.invoke(app, ["check", str(scenario), "--set", "simulation.duration_s=0.5",
                                     "--set", 'earthquake.record="none"']), str(scenario), "simulation.duration_s")


def test_report_on_a_file_without_what_it_needs_is_one_sentence_and_leaves_nothing(case: Path, tmp_path: Path) -> None:
    import shutil

    import h5py

    out = tmp_path / "s.h5"
    assert runner.invoke(app, ["sweep", str(case), "-o", str(out), "--amplitudes", "0.2"]).exit_code == 0
    for what, damage in (("scenario", lambda f: f.attrs.__delitem__("scenario")),
                         ("group jobs", lambda f: f.__delitem__("jobs"))):
        broken = tmp_path / f"broken-{what.split()[-1]}.h5"
        shutil.copy(out, broken)
        with h5py.File(broken, "a") as f:
            damage(f)
        report = tmp_path / f"report-{what.split()[-1]}"
        one_sentence(runner.invoke(app, ["report", str(broken), "-o", str(report)]), f"no {what}")
        assert not report.exists() and not list(tmp_path.glob(report.name + ".*"))
    # a failure half-way (an unknown history job) leaves no partial CSV or PNG either
    report = tmp_path / "half"
    one_sentence(runner.invoke(app, ["report", str(out), "-o", str(report), "--history-job", "nope_0g"]))
    assert not report.exists() and not list(tmp_path.glob("half.*"))


def test_readers_name_a_missing_or_non_hdf5_file_in_one_sentence(tmp_path: Path) -> None:
    from ttbsim import TtbsimError, read_result, read_sweep

    text = tmp_path / "t.h5"
    text.write_text("not hdf5")
    for path, fragment in ((tmp_path / "nope.h5", "does not exist"), (text, "is not an HDF5 file")):
        for reader, command in ((read_result, "ttbsim run"), (read_sweep, "ttbsim sweep")):
            with pytest.raises(TtbsimError, match=fragment) as err:
                reader(path)
            assert command in str(err.value)
        one_sentence(runner.invoke(app, ["report", str(path), "-o", str(tmp_path / "r")]), fragment)


def test_a_job_is_matched_by_the_exact_amplitude_it_ran_with(case: Path, tmp_path: Path) -> None:
    """Job keys once kept 6 significant digits: 0.3000004 g reused the 0.3-g job and relabelled it."""
    out = tmp_path / "s.h5"
    record = str(case.parent / "rec" / "A.AT2")
    first = runner.invoke(app, ["sweep", str(case), "-o", str(out), "--records", record, "--amplitudes", "0.3"])
    assert first.exit_code == 0, first.output
    args = ["sweep", str(case), "-o", str(out), "--records", record, "--amplitudes", "0.3000004"]
    one_sentence(runner.invoke(app, args), "1 finished job(s) this sweep does not plan (A_0.3g)", "--drop-unplanned")
    assert read_sweep(out).loc["A_0.3g", "status"] == "done"  # refused: nothing dropped
    again = runner.invoke(app, [*args, "--drop-unplanned"])
    assert again.exit_code == 0, again.output
    table = read_sweep(out)
    assert list(table.index) == ["baseline_0g", "A_0.3000004g"]
    assert table.loc["A_0.3000004g", "amplitude_g"] == 0.3000004
    import json

    import h5py

    with h5py.File(out) as f:  # the job's own scenario ran at the amplitude its key and row name
        assert json.loads(f["jobs/A_0.3000004g"].attrs["scenario"])["earthquake"]["amplitude_g"] == 0.3000004
    assert "A_0.3000004g,A,Synthetic 1,0.3000004," in out.with_suffix(".csv").read_text()


def test_a_change_of_seeds_on_an_existing_output_does_not_drop_its_finished_jobs(case: Path, tmp_path: Path) -> None:
    out = tmp_path / "s.h5"
    record = str(case.parent / "rec" / "A.AT2")
    base = ["sweep", str(case), "-o", str(out), "--records", record, "--amplitudes", "0.2"]
    assert runner.invoke(app, [*base, "--seeds", "0"]).exit_code == 0
    one_sentence(runner.invoke(app, [*base, "--seeds", "1,2"]),
                 "2 finished job(s) this sweep does not plan (A_0.2g_seed0, baseline_0g_seed0)")
    assert sorted(read_sweep(out).index) == ["A_0.2g_seed0", "baseline_0g_seed0"]
    wider = runner.invoke(app, [*base, "--seeds", "0,1"])  # what adds to the plan keeps what it had
    assert wider.exit_code == 0, wider.output
    assert sorted(read_sweep(out).index) == ["A_0.2g_seed0", "A_0.2g_seed1", "baseline_0g_seed0", "baseline_0g_seed1"]


def test_a_time_step_given_after_a_proven_one_keeps_the_proof_or_refuses_to_drop_it(case: Path,
                                                                                   tmp_path: Path) -> None:
    import json

    import h5py

    out = tmp_path / "s.h5"
    records = ["--records", str(case.parent / "rec" / "A.AT2")]
    auto = runner.invoke(app, ["sweep", str(case), "-o", str(out), *records, "--amplitudes", "0.2",
                               "--time-step", "auto", "--time-steps", "2e-4,4e-4", "--tolerance", "0.5"])
    assert auto.exit_code == 0, auto.output
    with h5py.File(out) as f:
        proof = json.loads(f.attrs["time_step_proof"])
    dt = proof["recommended_s"]
    # the proven step given in seconds, on the same jobs plus an amplitude below: the proof stands
    again = runner.invoke(app, ["sweep", str(case), "-o", str(out), *records, "--amplitudes", "0.1,0.2",
                                "--time-step", f"{dt!r}"])
    assert again.exit_code == 0, again.output
    with h5py.File(out) as f:
        assert json.loads(f.attrs["time_step_proof"])["recommended_s"] == dt
    # another record's top amplitude is not what the proof ran: keeping it would claim too much
    both = ["--records", str(case.parent / "rec")]
    one_sentence(runner.invoke(app, ["sweep", str(case), "-o", str(out), *both, "--amplitudes", "0.1,0.2",
                                     "--time-step", f"{dt!r}"]),
                 "the proof of its time step, which this sweep's time step does not rest on", "--drop-unplanned")
    dropped = runner.invoke(app, ["sweep", str(case), "-o", str(out), *both, "--amplitudes", "0.1,0.2",
                                  "--time-step", f"{dt!r}", "--drop-unplanned"])
    assert dropped.exit_code == 0, dropped.output
    with h5py.File(out) as f:
        assert f.attrs["time_step_proof"] == ""
