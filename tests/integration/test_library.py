"""ttbsim as a library: the public API, files that xarray opens with named dimensions, BLAS held to one
thread inside a run (the README's and the documentation's examples: tests/integration/test_docs.py)."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def test_the_public_names_are_functions_not_modules() -> None:
    import ttbsim

    for name in ("run", "run_batch", "read_result", "write_result", "read_sweep", "run_sweep_file",
                 "build_report", "converge", "load_scenario", "scenario_modes", "read_record"):
        assert callable(getattr(ttbsim, name)), name
        assert not isinstance(getattr(ttbsim, name), type(ttbsim)), f"ttbsim.{name} is a module"


def test_dir_lists_the_public_api_before_it_is_loaded() -> None:
    """``dir(ttbsim)`` shows the names ``__getattr__`` loads lazily (in a fresh interpreter, where none
    is loaded yet), and every name of ``__all__`` resolves."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", "import ttbsim; print(' '.join(dir(ttbsim)))"],
                          capture_output=True, text=True, check=True)
    listed = set(done.stdout.split())
    assert {"run", "Scenario", "converge", "run_sweep_file", "build_report", "__version__"} <= listed
    import ttbsim

    assert set(ttbsim.__all__) <= listed
    assert all(getattr(ttbsim, name) is not None for name in ttbsim.__all__)


def test_the_public_functions_take_keywords_after_their_first_parameter() -> None:
    """Every function of the public API takes its first parameter by position and every other by name (so
    that a parameter can be added or reordered without silently changing what a call means)."""
    import inspect

    import ttbsim

    functions = [name for name in ttbsim.__all__ if inspect.isfunction(getattr(ttbsim, name, None))]
    assert len(functions) >= 15
    for name in functions:
        params = list(inspect.signature(getattr(ttbsim, name)).parameters.values())[1:]
        positional = [p.name for p in params
                      if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD, p.VAR_POSITIONAL)]
        assert not positional, f"ttbsim.{name} takes {positional} by position"


def test_the_public_names_have_numpydoc_sections() -> None:
    """Every public function documents its parameters and what it returns (numpydoc sections)."""
    import inspect

    import ttbsim

    for name in ttbsim.__all__:
        obj = getattr(ttbsim, name, None)
        if not inspect.isfunction(obj):
            continue
        doc = inspect.getdoc(obj) or ""
        assert "Parameters\n----------" in doc and "Returns\n-------" in doc, f"ttbsim.{name}"


def test_a_run_file_opens_in_xarray_with_named_dimensions_and_its_time(tmp_path: Path) -> None:
    import xarray as xr

    import ttbsim

    sc = ttbsim.load_scenario(None, overrides=["simulation.duration_s=1.2", 'train.cars=["ICE3-motor","ICE3-trailer"]'])
    result = ttbsim.run(sc)
    path = ttbsim.write_result(tmp_path / "r.h5", result=result)
    train = xr.open_dataset(path, engine="h5netcdf", group="train")
    assert train["wheel_rail_force"].dims == ("time", "wheelset")
    assert train["carbody_acceleration"].dims == ("time", "car")
    np.testing.assert_array_equal(train["time"].values, result.time_s)
    np.testing.assert_array_equal(train["wheelset"].values, np.arange(1, 9))
    np.testing.assert_array_equal(train["wheel_rail_force"].values, result.histories["train/wheel_rail_force"])
    assert train["wheel_rail_force"].attrs["units"] == "N" and train["wheel_rail_force"].attrs["positive"]
    bridge = xr.open_dataset(path, engine="h5netcdf", group="bridge")
    assert bridge["midspan_displacement"].dims == ("time", "span")
    peaks = xr.open_dataset(path, engine="h5netcdf", group="peaks")
    assert peaks["wheel_rail_force_max_evaluated"].dims == ("wheelset",)
    # the in-memory form has the same names and values
    ds = result.to_xarray()
    assert ds["train_wheel_rail_force"].dims == ("time", "wheelset")
    np.testing.assert_array_equal(ds["time"].values, train["time"].values)
    np.testing.assert_array_equal(ds["peaks_wheel_rail_force_max_evaluated"].values,
                                  peaks["wheel_rail_force_max_evaluated"].values)
    # and the scales are links, not copies: one time dataset in the file
    with h5py.File(path) as f:
        assert f["time"].id == f["train/time"].id == f["bridge/time"].id


def test_blas_is_held_to_one_thread_inside_a_run_and_restored_after() -> None:
    from threadpoolctl import threadpool_info, threadpool_limits

    import ttbsim

    seen: list[int] = []

    def progress(done: int, total: int) -> None:
        seen.extend(lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas")

    sc = ttbsim.load_scenario(None, overrides=["simulation.duration_s=0.4", 'train.cars=["ICE3-motor"]',
                                     "simulation.discard_initial_s=0.1", "simulation.settle_after_entry_s=0.1"])
    with threadpool_limits(limits=2, user_api="blas"):
        before = [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]
        ttbsim.run(sc, progress=progress)
        after = [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]
    assert seen and set(seen) == {1}
    assert after == before


