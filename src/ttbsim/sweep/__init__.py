"""A sweep, ``ttbsim sweep``: records × amplitudes (× irregularity seeds × speeds) on one scenario.

- :mod:`ttbsim.sweep.spec` — :class:`~ttbsim.sweep.spec.SweepSpec`, a sweep file's typed form, and the records it names;
- :mod:`ttbsim.sweep.plan` — the plan: its jobs, their keys, how they batch, what a resume must match;
- :mod:`ttbsim.sweep.time_step` — ``time_step_s = "auto"``, the step proven on the sweep's own jobs;
- :mod:`ttbsim.sweep.runner` — :func:`~ttbsim.sweep.runner.sweep`: plan, prove, run in workers, assemble;
- :mod:`ttbsim.sweep.store` — the jobs folder beside the output, a resume's memory;
- :mod:`ttbsim.sweep.records` — each record's header, event and intensity measures;
- :mod:`ttbsim.sweep.file` — the sweep file's format, its writer and its readers side by side.
"""
