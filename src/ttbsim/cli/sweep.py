"""``ttbsim sweep``: records × amplitudes, resumable, on two cores or a dask cluster."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ttbsim.cli import render
from ttbsim.cli.common import handle_errors
from ttbsim.sweep.plan import DEFAULT_BATCH_SIZE
from ttbsim.sweep.runner import sweep
from ttbsim.sweep.spec import load_sweep_spec


@handle_errors
def sweep_command(
    sweep_file: Path = typer.Argument(..., metavar="SWEEP", help="Sweep file (TOML with a 'scenario' key) or a "
                                                                 "scenario file."),
    records: Optional[list[Path]] = typer.Option(None, "--records", help="Record files or folders (repeatable)."),
    amplitudes: Optional[str] = typer.Option(None, "--amplitudes", help="START:STOP:STEP or a comma list, in g."),
    jobs: int = typer.Option(2, "-j", "--jobs", min=1, help="Worker processes (loky)."),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="HDF5 file (default: SWEEP.h5)."),
    backend: str = typer.Option("loky", "--backend", help="loky (this machine) or dask (a cluster)."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="dask scheduler, e.g. tcp://HOST:8786."),
    histories: Optional[str] = typer.Option(None, "--histories", help="full | decimated | none"),
    batch_size: int = typer.Option(DEFAULT_BATCH_SIZE, "--batch-size", min=1,
                                   help="Jobs integrated together at most (8: one vector lane group)."),
    skip_missing: bool = typer.Option(False, "--skip-missing", help="Run the records that are on disk."),
    set_: list[str] = typer.Option([], "--set", help="Override a field of the base scenario: PATH=VALUE."),
    time_step: Optional[str] = typer.Option(None, "--time-step", help="Every job's time step in s, or 'auto': proven "
                                            "first by ttbsim converge on the highest amplitude of each record."),
    time_steps: Optional[str] = typer.Option(None, "--time-steps", help="The candidates of --time-step auto, finest "
                                             "first (default 1e-4,2e-4,4e-4,5e-4,1e-3)."),
    tolerance: Optional[float] = typer.Option(None, "--tolerance", help="The tolerance of --time-step auto "
                                              "(default 0.005)."),
    refine: Optional[bool] = typer.Option(None, "--refine/--no-refine", help="--time-step auto proves the candidates "
                                          "coarser than the finest refined at the finest where the contact needs it "
                                          "(simulation.fine_time_step_s); the jobs run at the proven pair."),
    seeds: Optional[str] = typer.Option(None, "--seeds", help="Irregularity seeds, a comma list or FIRST:LAST (an "
                                        "axis of the sweep, e.g. 1:10)."),
    samples: Optional[int] = typer.Option(None, "--samples", min=1, help="Irregularity samples: the seeds 1..N "
                                          "(as --seeds 1:N)."),
    speeds: Optional[str] = typer.Option(None, "--speeds", help="Train speeds in km/h, a comma list (an axis of the "
                                         "sweep, e.g. 250,300,350)."),
    search: Optional[str] = typer.Option(None, "--search", help="grid (every amplitude) or bracket (each record and "
                                         "seed at the amplitudes that bracket its first crossing of each "
                                         "running-safety limit)."),
    durations: Optional[str] = typer.Option(None, "--durations", help="full (every job to the scenario's end) or "
                                            "settled (each job with earthquake ends once its record's significant "
                                            "duration is over and its own running-safety values have not grown for "
                                            "settle_margin_s, 10 s; a job whose evaluated LRR had not settled by "
                                            "then runs again for longer)."),
    drop_unplanned: bool = typer.Option(False, "--drop-unplanned", help="Drop the finished jobs (and a time-step "
                                        "proof) an existing output holds that this sweep does not plan."),
) -> None:
    """Run every record × amplitude (× seed × speed) on the base scenario; re-running resumes where it stopped."""
    spec = load_sweep_spec(sweep_file, records=records, amplitudes_g=amplitudes, histories=histories, set=set_ or None,
                      skip_missing=skip_missing or None, time_step_s=time_step, convergence_time_steps_s=time_steps,
                      convergence_tolerance=tolerance, convergence_refine=refine, seeds=seeds,
                      irregularity_samples=samples, speeds_kmh=speeds, amplitude_search=search, durations=durations)
    view = render.SweepView(jobs, batch_size)
    try:
        result = sweep(spec, output=output, source=sweep_file, n_jobs=jobs, backend=backend, scheduler=scheduler,
                       batch_size=batch_size, on_plan=view.plan, on_proof_status=view.proof_status,
                       on_proof=view.proof, on_progress=view.progress, drop_unplanned=drop_unplanned)
    finally:
        view.close()
    render.sweep_summary(result)
