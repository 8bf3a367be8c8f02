"""A report, typed: what ``ttbsim report`` is asked for, validated in one place. The command's flags
load into :class:`ReportSpec` (the text forms ``"0.2,0.4"`` are read by its validators), and
:func:`ttbsim.report.render.build_report` takes :meth:`ReportSpec.options`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import ClassVar, Literal

from pydantic import Field, field_validator

from ttbsim.excitation.intensity import MEASURES
from ttbsim.fragility import N_BOOTSTRAP
from ttbsim.spec import StudySpec


def _pgas(value: object, name: str) -> object:
    """``"0.2,0.4"`` -> [0.2, 0.4] (a list is kept): PGAs in g, each finite and > 0."""
    if isinstance(value, str):
        try:
            value = [float(x) for x in value.split(",") if x.strip()]
        except ValueError:
            raise ValueError(f"{name} '{value}' is not a comma list of PGAs in g, e.g. 0.2,0.4") from None
    if isinstance(value, list) and (not value or any(not (math.isfinite(a) and a > 0) for a in value)):
        raise ValueError(f"{name} needs one or more finite PGAs > 0 in g, e.g. 0.2,0.4")
    return value


class ReportSpec(StudySpec):
    """The options of a report of a sweep file."""

    COMMAND: ClassVar[str] = "ttbsim report"
    FLAGS: ClassVar[dict[str, str]] = {}

    limits_file: Path | None = Field(None, description=(
        "A TOML file of [[limit]] tables (key, value in SI units, source) replacing the built-in limits."))
    lrr_limit: float | None = Field(None, gt=0, description=(
        "One wheel load reduction ratio limit instead of the ladder."))
    raw: bool = Field(False, description=(
        "Apply every limit to the raw peaks only (by default the unloading limits go on the evaluated and the raw)."))
    history_jobs: list[str] | None = Field(None, description="Jobs whose time histories to plot.")
    at_g: list[float] | None = Field(None, description=(
        "Vertical PGAs, g, at which to give the fragility's probability (default: each tested amplitude)."))
    at_ag_g: list[float] | None = Field(None, description=(
        "Horizontal design ground accelerations a_g, g (EN 1998-1), converted to vertical PGAs by spectrum_type."))
    spectrum_type: Literal[1, 2] = Field(1, description="EN 1998-1 spectrum type of at_ag_g: a_vg = 0.90 a_g (1) "
                                                        "or 0.45 a_g (2).")
    im: str | None = Field(None, description=(
        "The intensity measure of the IDA's second view, a key of ttbsim.excitation.intensity.MEASURES "
        "(default: the most efficient per limit)."))
    n_bootstrap: int = Field(N_BOOTSTRAP, ge=20, description="Resamples of the cluster bootstrap over the events.")

    @field_validator("at_g", mode="before")
    @classmethod
    def _at(cls, v: object) -> object:
        return _pgas(v, "--at")

    @field_validator("im")
    @classmethod
    def _measure(cls, v: str | None) -> str | None:
        if v is not None and v not in MEASURES:
            raise ValueError(f"--im '{v}' is not an intensity measure ttbsim computes; use one of "
                             f"{', '.join(MEASURES)}")
        return v

    @field_validator("at_ag_g", mode="before")
    @classmethod
    def _at_ag(cls, v: object) -> object:
        return _pgas(v, "--at-ag")

    def limits(self) -> list:
        """The limits to judge: the registry or the file's, the LRR one replaced, on the evaluated and the raw
        peaks side by side (``raw``: all on the raw)."""
        from ttbsim.indicators.limits import load_limits, on_raw, with_raw_unloading

        chosen = load_limits(self.limits_file, self.lrr_limit)
        return on_raw(chosen) if self.raw else with_raw_unloading(chosen)

    def options(self) -> dict[str, object]:
        """The keywords of :func:`ttbsim.report.render.build_report` (and of its compute and write steps)."""
        return {"limits": self.limits(), "history_jobs": self.history_jobs, "at_g": self.at_g, "im": self.im,
                "at_ag_g": self.at_ag_g, "spectrum_type": self.spectrum_type, "n_bootstrap": self.n_bootstrap,
                "inputs": [self.limits_file] if self.limits_file else []}


#: ``report_spec(**fields)``: :meth:`ReportSpec.of`, the spec of a command's flags.
report_spec = ReportSpec.of
