"""Ground-motion readers, the synthetic record, scaling to a peak, and the record manifest."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from ttbsim.constants import GRAVITY_M_S2
from ttbsim.errors import TtbsimError
from ttbsim.excitation.ground_motion import (
    GroundMotion,
    RecordError,
    read_at2,
    read_one_column,
    read_record,
    read_two_column,
    read_v2,
    scaled_acceleration,
    synthetic_record,
)
from ttbsim.excitation.manifest import load_manifest

REPO = Path(__file__).resolve().parents[2]
SHARED_RECORDS = REPO.parent / "shared" / "records"
G = GRAVITY_M_S2

VALUES_G = [0.01, -0.02, 0.035, -0.5, 0.25, 0.125, -0.0625]  # exact in decimal: read back exactly


def write_at2(folder: Path, name: str = "TEST.AT2", values=VALUES_G, *, line2=None,
              line4=None, npts=None, dt=".0100", style="old", values_text=None) -> Path:
    """A small AT2 file; line 4 in the older ('NPTS=, DT=') or newer ('n dt NPTS, DT') style."""
    npts = len(values) if npts is None else npts
    if line4 is None:
        old, new = f"NPTS={npts:7d}, DT=   {dt} SEC,", f"{npts:7d}   {dt}   NPTS, DT"
        line4 = old if style == "old" else new
    if values_text is None:
        rows = [values[i:i + 5] for i in range(0, len(values), 5)]
        values_text = "\n".join("".join(f"{v:15.7E}" for v in row) for row in rows)
    header = ["PEER NGA STRONG MOTION DATABASE RECORD",
              line2 or "Kobe Japan, 1/16/1995, KJMA, UP",
              "ACCELERATION TIME SERIES IN UNITS OF G", line4]
    path = folder / name
    path.write_text("\n".join(header) + "\n" + values_text + "\n")
    return path


def raises_record_error(*fragments: str):
    """Context manager: a RecordError whose one-line message holds every fragment."""
    class _Check:
        def __enter__(self):
            self.ctx = pytest.raises(RecordError)
            self.info = self.ctx.__enter__()
            return self.info

        def __exit__(self, *exc):
            handled = self.ctx.__exit__(*exc)
            message = str(self.info.value)
            assert "\n" not in message
            for fragment in fragments:
                assert fragment in message, f"{fragment!r} not in {message!r}"
            return handled
    return _Check()


# ------------------------------------------------------------------------------------------- AT2
@pytest.mark.parametrize("style", ["old", "new"])
def test_at2_both_header_styles(tmp_path, style):
    rec = read_at2(write_at2(tmp_path, style=style, dt="0.0200" if style == "new" else ".0200"))
    assert rec.npts == len(VALUES_G)
    assert rec.time_step_s == 0.02
    np.testing.assert_allclose(rec.acceleration_m_s2, np.array(VALUES_G) * 9.81, rtol=1e-15)
    assert (rec.event, rec.station, rec.component) == ("Kobe Japan", "KJMA", "UP")
    assert rec.source.endswith("TEST.AT2")
    assert rec.duration_s == pytest.approx(6 * 0.02)
    assert rec.pga_m_s2 == pytest.approx(0.5 * 9.81)
    assert rec.pga_g == pytest.approx(0.5)
    assert rec.time_of_pga_s == pytest.approx(3 * 0.02)


def test_at2_filter_text_after_dt_and_station_with_commas(tmp_path):
    line4 = f"NPTS={len(VALUES_G):7d}, DT=   .0050 SEC,   0 POLE @    30.00000 HZ,  -5 POLE @  .2"
    path = write_at2(tmp_path, line2="Imperial Valley-06, 10/15/1979, El Centro, Array #11, UP",
                     line4=line4)
    rec = read_at2(path)
    assert rec.time_step_s == 0.005 and rec.npts == len(VALUES_G)
    assert rec.event == "Imperial Valley-06"
    assert rec.station == "El Centro, Array #11"


def test_at2_dwn_component_is_flipped_to_up(tmp_path):
    rec = read_at2(write_at2(tmp_path, line2="Imperial Valley-06, 10/15/1979, Delta, DWN"))
    np.testing.assert_allclose(rec.acceleration_m_s2, -np.array(VALUES_G) * 9.81, rtol=1e-15)
    assert rec.component == "DWN (sign flipped to up)"


def test_at2_acceleration_is_read_only(tmp_path):
    rec = read_at2(write_at2(tmp_path))
    with pytest.raises(ValueError):
        rec.acceleration_m_s2[0] = 1.0


@pytest.mark.parametrize(("kwargs", "fragments"), [
    ({"line4": "DT=   .0100 SEC,"}, ["line 4", "NPTS"]),
    ({"line4": "NPTS=    abc, DT=   .0100 SEC,"}, ["line 4", "NPTS='abc'"]),
    ({"line4": "NPTS=      7,"}, ["line 4", "no DT"]),
    ({"line4": "NPTS=    7.5, DT=   .0100 SEC,"}, ["line 4", "whole number"]),
    ({"line4": "NPTS=      0, DT=   .0100 SEC,"}, ["line 4", "NPTS=0"]),
    ({"line4": "NPTS=     -7, DT=   .0100 SEC,"}, ["line 4", "NPTS=-7"]),
    ({"line4": "NPTS=      7, DT=   .0000 SEC,"}, ["line 4", "DT=.0000"]),
    ({"line4": "NPTS=      7, DT=  -.0100 SEC,"}, ["line 4", "DT=-.0100"]),
    ({"line4": "7   0.0100"}, ["line 4", "NPTS"]),
    ({"line4": "7   NPTS, DT"}, ["line 4", "no DT"]),
    ({"values_text": "  .1  .2  .3  .4  .5\n  .6  x.7"}, ["line 6", "'x.7'", "not a number"]),
    ({"values_text": "  .1  nan  .3  .4  .5\n  .6  .7"}, ["line 5", "not finite"]),
    ({"values_text": "  .1  .2  .3  .4  .5\n  .6  inf"}, ["line 6", "not finite"]),
    ({"values_text": "  .1  .2  .3  .4  .5\n  .6"}, ["NPTS=7 in its header but 6 values"]),
    ({"values_text": "", "npts": 7}, ["no values"]),
    ({"values": [0.0] * 7}, ["only zeros"]),
])
def test_at2_rejections_name_file_and_line(tmp_path, kwargs, fragments):
    path = write_at2(tmp_path, "BAD_RECORD.AT2", **kwargs)
    with raises_record_error("BAD_RECORD.AT2", *fragments):
        read_at2(path)


def test_at2_npts_mismatch_message_has_both_counts(tmp_path):
    path = write_at2(tmp_path, "KOBE.AT2", values=[0.1] * 7495, npts=7500)
    with raises_record_error("earthquake record '",
                             "KOBE.AT2' has NPTS=7500 in its header but 7495 values",
                             "re-download it from PEER or fix the header"):
        read_at2(path)


def test_at2_empty_short_and_missing_files(tmp_path):
    (tmp_path / "EMPTY.AT2").write_text("")
    with raises_record_error("EMPTY.AT2", "empty"):
        read_at2(tmp_path / "EMPTY.AT2")
    (tmp_path / "SHORT.AT2").write_text("PEER NGA STRONG MOTION DATABASE RECORD\nKobe, KJMA, UP\n")
    with raises_record_error("SHORT.AT2", "4 header lines"):
        read_at2(tmp_path / "SHORT.AT2")
    with raises_record_error("NOWHERE.AT2", "does not exist"):
        read_at2(tmp_path / "NOWHERE.AT2")


def test_at2_velocity_file_is_rejected(tmp_path):
    path = write_at2(tmp_path, "VEL.AT2")
    path.write_text(path.read_text().replace("ACCELERATION TIME SERIES IN UNITS OF G",
                                             "VELOCITY TIME SERIES IN UNITS OF CM/S"))
    with raises_record_error("VEL.AT2", "line 3"):
        read_at2(path)


# -------------------------------------------------------------------------------------------- V2
V2_VALUES_CM = [0.07, -0.84, -1.71, 12345.678, -12345.678, 3.86, 1.63, -4.07, -7.79, 225.09]


def write_v2(folder: Path, name: str = "CHAN14.V2", values=V2_VALUES_CM, *, npts=None, channel="UP",
             accel_line=None) -> Path:
    """A small CSMIP Volume 2 file: the header lines the reader uses, the accel block in 8F10.3,
    then a velocity block that must not be read."""
    npts = len(values) if npts is None else npts
    header = [f"CORRECTED ACCELEROGRAM   01336-C0165-79290.04       CHAN  1: {channel:<10s}FROM",
              "UNCORRECTED ACCELEROGRAM DATA              PROCESSED:           USGS",
              "IMPERIAL VALLEY, CA  EARTHQUAKE", "15 OCT 1979 - 2317 UTC", "01336-C0165-79290.04",
              "STATION NO.  1336   32.773N, 115.448W", "EL CENTRO - HWY 8/MELOLAND OVERPASS",
              *["    0    0    0    0"] * 5]
    accel = accel_line or f"{npts:5d} POINTS OF ACCEL DATA EQUALLY SPACED AT  .010 SEC.  (UNITS: CM/SEC/SEC)"
    rows = ["".join(f"{v:10.3f}" for v in values[i:i + 8]) for i in range(0, len(values), 8)]
    veloc = [f"{npts:5d} POINTS OF VELOC DATA EQUALLY SPACED AT  .010 SEC.  (UNITS: CM/SEC)", "     9.999"]
    path = folder / name
    path.write_text("\r\n".join([*header, accel, *rows, *veloc]) + "\r\n")
    return path


def test_v2_reads_the_accel_block_by_field_in_cm_s2(tmp_path):
    rec = read_v2(write_v2(tmp_path))
    # -12345.678 fills its ten characters, so it touches the value before it (" 12345.678-12345.678"):
    # read by field, every value comes back
    assert rec.acceleration_m_s2 == pytest.approx(np.array(V2_VALUES_CM) * 0.01, rel=1e-15)
    assert rec.npts == len(V2_VALUES_CM) and rec.time_step_s == 0.01
    assert (rec.event, rec.station, rec.component) == ("IMPERIAL VALLEY, CA  EARTHQUAKE",
                                                       "EL CENTRO - HWY 8/MELOLAND OVERPASS", "UP")
    down = read_v2(write_v2(tmp_path, "D.V2", channel="DOWN"))
    assert down.acceleration_m_s2 == pytest.approx(-rec.acceleration_m_s2)
    assert "flipped" in down.component
    assert read_record(write_v2(tmp_path, "no_suffix.txt")).npts == len(V2_VALUES_CM)  # found by line 1


@pytest.mark.parametrize(("kwargs", "fragments"), [
    ({"npts": 12}, ["announces 12 acceleration values but holds 10"]),
    ({"accel_line": "   10 POINTS OF ACCEL DATA EQUALLY SPACED AT  .010 SEC.  (UNITS: G)"},
     ["units other than cm/s²", "line 13"]),
    ({"accel_line": "   10 POINTS OF ACCEL DATA EQUALLY SPACED AT  0 SEC.  (UNITS: CM/SEC/SEC)"},
     ["announces 10 points at 0 s"]),
    ({"accel_line": "   10 POINTS OF DATA"}, ["has no line 'N POINTS OF ACCEL DATA"]),
    ({"values": [1.0, float("nan")]}, ["'nan'", "not finite", "line 14"]),
])
def test_v2_rejections_name_file_and_line(tmp_path, kwargs, fragments):
    with raises_record_error("CHAN14.V2", *fragments):
        read_v2(write_v2(tmp_path, **kwargs))


def test_shared_v2_record_matches_its_own_header():
    """The file states its peak (PEAK ACCELERATION = 225.090 CM/SEC/SEC AT 3.320 SEC) and its
    length (5696 points at .010 s) in its header, apart from the data: both read back."""
    path = SHARED_RECORDS / "IMPVALL1979_MELOLAND-FF-UP_CHAN14.V2"
    if not path.is_file():
        pytest.skip("../shared/records is absent")
    rec = read_record(path)
    assert (rec.npts, rec.time_step_s, rec.component) == (5696, 0.01, "UP")
    assert rec.pga_m_s2 == pytest.approx(2.25090, abs=1e-12)
    assert rec.time_of_pga_s == pytest.approx(3.320, abs=1e-9)
    assert rec.acceleration_m_s2[:3] == pytest.approx([0.0007, -0.0084, -0.0171], abs=1e-15)


# ------------------------------------------------------------------------------------ text files
def test_two_column_in_g_and_m_s2(tmp_path):
    path = tmp_path / "rec.txt"
    path.write_text("# time s, acceleration\n0.00 0.1\n0.01 -0.2\n\n0.02, 0.3\n0.03 0.05\n")
    rec = read_two_column(path)
    assert rec.npts == 4 and rec.time_step_s == pytest.approx(0.01, rel=1e-12)
    np.testing.assert_allclose(rec.acceleration_m_s2, np.array([0.1, -0.2, 0.3, 0.05]) * 9.81)
    assert rec.component == "UP" and rec.source.endswith("rec.txt")
    rec_si = read_two_column(path, unit="m/s2")
    np.testing.assert_allclose(rec_si.acceleration_m_s2, [0.1, -0.2, 0.3, 0.05])


@pytest.mark.parametrize(("text", "fragments"), [
    ("0.00 0.1\n0.01 0.2\n0.005 0.3\n0.02 0.1\n", ["line 3", "does not increase"]),
    ("0.00 0.1\n0.01 0.2\n0.01 0.3\n0.02 0.1\n", ["line 3", "does not increase"]),
    ("0.00 0.1\n0.01 0.2\n0.02 0.3\n0.035 0.1\n0.045 0.1\n", ["line 4", "uniform"]),
    ("# header\n0.00 0.1\n", ["1 data row"]),
    ("0.00 0.1\n0.01 nan\n0.02 0.3\n", ["line 2", "not finite"]),
    ("0.00 0.1\n0.01 0.2 0.3\n", ["line 2", "3 columns"]),
    ("time acc\n0.00 0.1\n0.01 0.2\n", ["line 1", "'time'", "'#'"]),
    ("0.00 0\n0.01 0\n", ["only zeros"]),
])
def test_two_column_rejections(tmp_path, text, fragments):
    path = tmp_path / "bad_two.txt"
    path.write_text(text)
    with raises_record_error("bad_two.txt", *fragments):
        read_two_column(path)


def test_two_column_step_tolerance_is_relative_1e_6(tmp_path):
    ok, bad = tmp_path / "ok.txt", tmp_path / "bad.txt"
    ok.write_text("0.0 1\n0.01 2\n0.0200000001 3\n0.03 4\n")  # 1e-8 relative scatter
    bad.write_text("0.0 1\n0.01 2\n0.02001 3\n0.03 4\n")  # 1e-3 relative
    assert read_two_column(ok).npts == 4
    with raises_record_error("bad.txt", "line 3"):
        read_two_column(bad)


def test_one_column_in_g_and_m_s2(tmp_path):
    path = tmp_path / "one.txt"
    path.write_text("# values\n0.1\n-0.2\n\n0.3\n")
    rec = read_one_column(path, time_step_s=0.005)
    assert rec.npts == 3 and rec.time_step_s == 0.005
    np.testing.assert_allclose(rec.acceleration_m_s2, np.array([0.1, -0.2, 0.3]) * 9.81)
    rec_si = read_one_column(path, 0.005, unit="m/s2")
    np.testing.assert_allclose(rec_si.acceleration_m_s2, [0.1, -0.2, 0.3])


@pytest.mark.parametrize(("text", "dt", "fragments"), [
    ("0.1\nnan\n0.3\n", 0.01, ["line 2", "not finite"]),
    ("0.1\n0.2\n-inf\n", 0.01, ["line 3", "not finite"]),
    ("", 0.01, ["empty"]),
    ("# only a comment\n\n", 0.01, ["no values"]),
    ("0.1\n0.2\n", 0.0, ["time step"]),
    ("0.1\n0.2\n", -0.01, ["time step"]),
    ("0.1\n0.2\n", math.nan, ["time step"]),
])
def test_one_column_rejections(tmp_path, text, dt, fragments):
    path = tmp_path / "bad_one.txt"
    path.write_text(text)
    with raises_record_error("bad_one.txt", *fragments):
        read_one_column(path, time_step_s=dt)


def test_unknown_unit_is_rejected(tmp_path):
    path = tmp_path / "one.txt"
    path.write_text("0.1\n")
    with raises_record_error("one.txt", "'cm/s2'", "'g', 'm/s2'"):
        read_one_column(path, 0.01, unit="cm/s2")  # type: ignore[arg-type]


# ----------------------------------------------------------------------------------- read_record
def test_read_record_auto_detects_formats(tmp_path):
    at2 = write_at2(tmp_path, "lower.at2")
    assert read_record(at2).component == "UP"
    peer_txt = write_at2(tmp_path, "peer_record.txt")  # no .AT2 suffix: found by "PEER" on line 1
    assert read_record(peer_txt).event == "Kobe Japan"
    two = tmp_path / "two.txt"
    two.write_text("# t a\n0 0.1\n0.02 0.2\n")
    assert read_record(two).time_step_s == pytest.approx(0.02)
    one = tmp_path / "one.dat"
    one.write_text("0.1\n0.2\n0.4\n")
    assert read_record(one, time_step_s=0.01, unit="m/s2").pga_m_s2 == pytest.approx(0.4)


def test_read_record_one_column_without_time_step(tmp_path):
    one = tmp_path / "one.dat"
    one.write_text("0.1\n0.2\n")
    with raises_record_error("one.dat", "earthquake.record_time_step_s"):
        read_record(one)
    with raises_record_error("one.dat", "earthquake.record_time_step_s"):
        read_record(one, fmt="one-column")


def test_read_record_bad_format_and_three_columns(tmp_path):
    three = tmp_path / "three.txt"
    three.write_text("0 0.1 0.2\n")
    with raises_record_error("three.txt", "line 1", "3 columns"):
        read_record(three)
    with raises_record_error("three.txt", "'csv'", "'at2'"):
        read_record(three, fmt="csv")  # type: ignore[arg-type]


def test_read_record_explicit_format_overrides_suffix(tmp_path):
    path = tmp_path / "looks_like.AT2"
    path.write_text("0 0.1\n0.01 0.2\n")
    assert read_record(path, fmt="two-column").npts == 2


# ------------------------------------------------------------------------------ shared records
def _shared_at2_entries() -> list:
    manifest = SHARED_RECORDS / "manifest.json"
    if not manifest.is_file():
        return [pytest.param(None, marks=pytest.mark.skip(reason="../shared/records is absent"))]
    entries = [e for e in json.loads(manifest.read_text()) if e["file"].upper().endswith(".AT2")]
    return [pytest.param(e, id=e["file"]) for e in entries]


@pytest.mark.parametrize("entry", _shared_at2_entries())
def test_shared_records_match_their_manifest(entry):
    path = SHARED_RECORDS / entry["file"]
    rec = read_record(path)
    assert rec.npts == entry["npts"]
    assert rec.time_step_s == pytest.approx(entry["dt_s"], rel=1e-12)
    assert rec.pga_g == pytest.approx(entry["pga_g"], rel=5e-4)
    raw_first = float(path.read_text().splitlines()[4].split()[0])
    assert raw_first != 0.0
    sign = -1.0 if entry["component"] == "DWN" else 1.0
    assert rec.acceleration_m_s2[0] == pytest.approx(sign * raw_first * G, rel=1e-12)


def test_shared_dwn_record_comes_back_up_positive():
    path = SHARED_RECORDS / "IMPVALL1979_DLT-DWN.AT2"
    if not path.is_file():
        pytest.skip("../shared/records is absent")
    rec = read_record(path)
    raw_first = float(path.read_text().splitlines()[4].split()[0])
    assert raw_first > 0 and rec.acceleration_m_s2[0] < 0
    assert rec.acceleration_m_s2[0] == pytest.approx(-raw_first * G)
    assert rec.component.startswith("DWN") and "flipped" in rec.component


# ------------------------------------------------------------------------------------ synthetic
def test_synthetic_is_deterministic_per_seed_and_differs_between_seeds():
    a, b, c = synthetic_record(seed=7), synthetic_record(seed=7), synthetic_record(seed=8)
    np.testing.assert_array_equal(a.acceleration_m_s2, b.acceleration_m_s2)
    assert not np.allclose(a.acceleration_m_s2, c.acceleration_m_s2)
    assert a.source == "synthetic(seed=7)" and c.source == "synthetic(seed=8)"
    assert (a.event, a.station, a.component) == ("synthetic", "ttbsim", "UP")


@pytest.mark.parametrize("seed", [0, 1, 42])
def test_synthetic_peak_envelope_and_no_drift(seed):
    rec = synthetic_record(seed=seed, duration_s=20.0, time_step_s=0.01)
    acc = rec.acceleration_m_s2
    assert rec.npts == 2001 and rec.time_step_s == 0.01 and rec.duration_s == pytest.approx(20.0)
    assert np.all(np.isfinite(acc))
    assert rec.pga_g == pytest.approx(0.1, rel=1e-12)
    assert np.max(np.abs(acc[:20])) < 0.05 * rec.pga_m_s2  # first 0.2 s: the envelope rises from 0
    assert np.max(np.abs(acc[-50:])) < 0.05 * rec.pga_m_s2  # last 0.5 s: it has decayed
    assert 1.0 < rec.time_of_pga_s < 15.0
    velocity = np.cumsum(acc) * rec.time_step_s  # the high-pass keeps the velocity from drifting
    assert abs(velocity[-1]) < 0.3 * np.max(np.abs(velocity))


def test_synthetic_rejects_bad_arguments():
    with pytest.raises(RecordError, match="seed"):
        synthetic_record(seed=-1)
    with pytest.raises(RecordError, match="time step"):
        synthetic_record(time_step_s=0.1)
    with pytest.raises(RecordError, match="duration"):
        synthetic_record(duration_s=0.5)


# -------------------------------------------------------------------------------------- scaling
def _record(values_m_s2, dt=0.01) -> GroundMotion:
    return GroundMotion(dt, np.asarray(values_m_s2, dtype=float), "e", "s", "UP", "test")


@pytest.mark.parametrize("amplitude_g", [0.1, 0.4, 1.0])
def test_scaled_peak_equals_target_on_record_samples(amplitude_g):
    rec = synthetic_record(seed=3)
    start = 1.234
    times = start + np.arange(rec.npts) * rec.time_step_s
    a_g = scaled_acceleration(rec, amplitude_g, start, times)
    assert np.max(np.abs(a_g)) == pytest.approx(amplitude_g * G, rel=1e-9)
    # Down-positive: the model's a_g is −(scale)·(up-positive record) at every sample.
    np.testing.assert_allclose(a_g, -amplitude_g * G / rec.pga_m_s2 * rec.acceleration_m_s2,
                               rtol=1e-9, atol=1e-12)


def test_scaled_is_exactly_zero_outside_the_record():
    rec = _record([0.5, 1.0, -0.3, 0.2])  # duration 0.03 s
    start = 2.0
    before = np.linspace(0.0, start - 1e-9, 50)
    after = np.linspace(start + rec.duration_s + 1e-9, 10.0, 50)
    for times in (before, after):
        a_g = scaled_acceleration(rec, 0.3, start, times)
        assert np.all(a_g == 0.0) and not np.any(np.signbit(a_g))
    edges = scaled_acceleration(rec, 0.3, start, np.array([start, start + rec.duration_s]))
    assert edges[0] == pytest.approx(-0.3 * G * 0.5) and edges[1] == pytest.approx(-0.3 * G * 0.2)


def test_scaled_sign_is_down_positive_and_interpolation_linear():
    rec = _record([0.0, 0.5, 2.0, -1.0])  # peak +2.0 m/s² up, at t = 0.02 s
    start, amplitude = 0.5, 0.2
    peak = scaled_acceleration(rec, amplitude, start, np.array([start + 0.02]))
    assert peak[0] == pytest.approx(-amplitude * G)  # an upward record peak pushes the model down
    mid = scaled_acceleration(rec, amplitude, start, np.array([start + 0.005, start + 0.025]))
    scale = amplitude * G / 2.0
    np.testing.assert_allclose(mid, [-scale * 0.25, -scale * 0.5], rtol=1e-9)
    quarter = scaled_acceleration(rec, amplitude, start, np.array([start + 0.0125]))
    assert quarter[0] == pytest.approx(-scale * (0.5 + 0.25 * 1.5))


def test_scaled_zero_amplitude_and_bad_arguments():
    rec = _record([0.5, 1.0, -0.3])
    times = np.linspace(0, 1, 11)
    assert np.all(scaled_acceleration(rec, 0.0, 0.0, times) == 0.0)
    with pytest.raises(TtbsimError, match="amplitude"):
        scaled_acceleration(rec, -0.1, 0.0, times)
    with pytest.raises(TtbsimError, match="start"):
        scaled_acceleration(rec, 0.1, math.nan, times)
    with pytest.raises(RecordError, match="only zeros"):
        scaled_acceleration(_record([0.0, 0.0]), 0.1, 0.0, times)


# ------------------------------------------------------------------------------------- manifest
def test_manifest_copies_are_identical():
    packaged = REPO / "src" / "ttbsim" / "configs" / "records.toml"
    assert (REPO / "records" / "manifest.toml").read_bytes() == packaged.read_bytes()


def test_manifest_lists_the_papers_seven_records():
    entries = load_manifest()
    assert [e.key for e in entries] == ["elcentro1940", "kobe1995", "impvall1979", "lomap1989",
                                        "tabas1978", "northr1994", "trinidad1980"]
    assert len({e.file_name for e in entries}) == 7
    assert all(e.component == "UP" and e.file_name.endswith("-UP.AT2") for e in entries)
    by_key = {e.key: e for e in entries}
    assert (by_key["elcentro1940"].rsn, by_key["elcentro1940"].year) == (6, 1940)
    assert by_key["kobe1995"].rsn == 1106 and by_key["lomap1989"].rsn == 753
    assert by_key["trinidad1980"].rsn is None
    assert not by_key["tabas1978"].available_in_shared
    assert not by_key["trinidad1980"].available_in_shared


def test_repository_records_folder_holds_no_record_data():
    files = sorted(p.name for p in (REPO / "records").iterdir())
    assert files == ["README.md", "manifest.toml"]


def test_manifest_entries_available_in_shared_exist_there():
    if not SHARED_RECORDS.is_dir():
        pytest.skip("../shared/records is absent")
    shared = {e["file"]: e for e in json.loads((SHARED_RECORDS / "manifest.json").read_text())}
    for entry in load_manifest():
        present = (SHARED_RECORDS / entry.file_name).is_file()
        assert present == entry.available_in_shared, entry.key
        if present:
            assert shared[entry.file_name]["year"] == entry.year
            assert shared[entry.file_name]["station"] == entry.station
            rec = read_record(SHARED_RECORDS / entry.file_name)
            assert rec.component == entry.component
