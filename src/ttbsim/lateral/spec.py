"""``ttbsim stability``'s input: a bogie's parameters and the speed range, validated by pydantic (the
numerics: :mod:`ttbsim.lateral.bogie`). SI units, the unit in each field's name."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, PositiveFloat

from ttbsim.errors import TtbsimError

#: The speed range ``ttbsim stability`` scans by default, km/h.
SPEED_RANGE_KMH = (10.0, 720.0)


class LinearBogie(BaseModel):
    """The bogie's parameters. Defaults: the test bogie of docs/explanation/lateral.md (a test case,
    not a real bogie)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    wheelset_mass_kg: PositiveFloat = Field(1800.0, description="m_w, a wheelset's mass.")
    wheelset_yaw_inertia_kg_m2: PositiveFloat = Field(1100.0, description="I_w, a wheelset's yaw inertia.")
    rolling_radius_m: PositiveFloat = Field(0.46, description="r0, the rolling radius in the centred position.")
    half_contact_spacing_m: PositiveFloat = Field(0.7465, description="b, half the lateral spacing of the contacts.")
    conicity: PositiveFloat = Field(0.15, le=1.0, description="λ, the treads' conicity (equivalent conicity).")
    creep_longitudinal_n: PositiveFloat = Field(1.0e7, description="f11, Kalker's longitudinal creep coefficient, a "
                                                "wheel.")
    creep_lateral_n: PositiveFloat = Field(1.0e7, description="f22, Kalker's lateral creep coefficient, a wheel.")
    axlebox_longitudinal_n_per_m: PositiveFloat = Field(1.2e7, description="k_x, an axle box's longitudinal stiffness.")
    axlebox_lateral_n_per_m: PositiveFloat = Field(4.0e6, description="k_y, an axle box's lateral stiffness.")
    axlebox_half_spacing_m: PositiveFloat = Field(1.0, description="d, half the lateral spacing of the axle boxes.")
    half_wheelbase_m: PositiveFloat = Field(1.25, description="a, half the wheelbase.")
    frame_mass_kg: PositiveFloat = Field(2500.0, description="m_b, the bogie frame's mass.")
    frame_yaw_inertia_kg_m2: PositiveFloat = Field(2000.0, description="I_b, the frame's yaw inertia.")
    frame_lateral_n_per_m: PositiveFloat = Field(3.0e5, description="k_sy, the frame's lateral stiffness to the body.")
    frame_yaw_n_m_per_rad: PositiveFloat = Field(1.0e6, description="k_sψ, the frame's yaw stiffness to the body.")


class StabilityFile(BaseModel):
    """A ``ttbsim stability`` file: the bogie (``[bogie]``) and the speed range (``[stability]``)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    title: str = ""
    bogie: LinearBogie = Field(default_factory=LinearBogie)
    lowest_speed_kmh: PositiveFloat = Field(SPEED_RANGE_KMH[0], description="The scan's lowest speed.")
    highest_speed_kmh: PositiveFloat = Field(SPEED_RANGE_KMH[1], le=1500.0, description="The scan's highest speed.")


def load_stability_file(path: str | None) -> StabilityFile:
    """A stability file read and validated (None: the test bogie); one sentence for bad input."""
    from pathlib import Path

    from pydantic import ValidationError

    from ttbsim.scenario.load import format_validation_error, missing_file, read_toml

    if path is None:
        return StabilityFile()
    file = Path(path)
    if not file.is_file():
        raise TtbsimError(missing_file(file, "stability file", "a .toml file with a [bogie] table"))
    data = dict(read_toml(file, "stability file"))
    scan = data.pop("stability", {})
    if not isinstance(scan, dict):
        raise TtbsimError(f"{file}: [stability] must be a table (lowest_speed_kmh, highest_speed_kmh)")
    try:
        spec = StabilityFile.model_validate({**data, **scan})
    except ValidationError as exc:
        raise TtbsimError(format_validation_error(exc, str(file))) from None
    if spec.lowest_speed_kmh >= spec.highest_speed_kmh:
        raise TtbsimError(f"{file}: [stability] lowest_speed_kmh = {spec.lowest_speed_kmh:g} must be below "
                          f"highest_speed_kmh = {spec.highest_speed_kmh:g}")
    return spec
