"""What every study's spec shares: a frozen pydantic model that its command's flags load into.

A study's spec (``ConvergeSpec``, ``CalibrateSpec``, ``ReportSpec``; the sweep's ``SweepSpec`` loads a
file) is built by :meth:`StudySpec.of` from keyword fields, None standing for "not given"; a field that
does not validate is one sentence naming its flag (``FLAGS``) or the command (``COMMAND``) and field.
"""

from __future__ import annotations

from typing import ClassVar, Self

from pydantic import BaseModel, ConfigDict


class StudySpec(BaseModel):
    """The base of the studies' specs (the class names its command and the flags of its fields)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    COMMAND: ClassVar[str] = ""
    FLAGS: ClassVar[dict[str, str]] = {}

    @classmethod
    def of(cls, **fields: object) -> Self:
        """The spec of ``fields`` (None: not given, the default holds), or one sentence on what does not
        validate (:func:`ttbsim.scenario.load.validated`)."""
        from ttbsim.scenario.load import validated

        return validated(cls, cls.COMMAND, cls.FLAGS, **fields)  # type: ignore[return-value]
