"""The table of docs/explanation/irregularity.md: every spectrum of the library with its band and RMS values.

    python scripts/spectra_table.py

RMS values are the square roots of the spectra's integrals (ttbsim.excitation.spectra.Spectrum.rms_m)
over each spectrum's own band and over the part of it within EN 13848-1's D1 band (3-25 m).
"""

from __future__ import annotations

from ttbsim.excitation.spectra import D1_BAND_M, SPECTRA


def main() -> None:
    print("| spectrum | formula and constants | band (m) | source | RMS over the band (mm) | RMS over 3–25 m (mm) |")
    print("|---|---|---|---|---|---|")
    for name, s in SPECTRA.items():
        lo, hi = s.band_m
        d1 = s.rms_m(max(lo, D1_BAND_M[0]), min(hi, D1_BAND_M[1]))
        print(f"| `{name}` | {s.formula} | {lo:g}–{hi:g} | {s.source} | {s.rms_m(lo, hi) * 1e3:.3f} | {d1 * 1e3:.3f} |")


if __name__ == "__main__":
    main()
