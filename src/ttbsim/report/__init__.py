"""A sweep's report, ``ttbsim report``: thresholds, fragility and IDA fits, judged limit by limit.

- :mod:`ttbsim.report.spec` — :class:`~ttbsim.report.spec.ReportSpec`, what a report is asked for;
- :mod:`ttbsim.report.compute` — :func:`~ttbsim.report.compute.compute_report` and its
  :class:`~ttbsim.report.compute.Report`, in memory;
- :mod:`ttbsim.report.thresholds`, :mod:`ttbsim.report.fragility`, :mod:`ttbsim.report.ida` — each
  view's computation and its words (the fits themselves: ttbsim.fragility, ttbsim.ida);
- :mod:`ttbsim.report.markdown` — the report's text;
- :mod:`ttbsim.report.figures`, :mod:`ttbsim.report.render` — the figures and the files (md, html,
  csv, png).
"""
