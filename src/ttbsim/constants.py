"""Physical constants used throughout ttbsim (SI units)."""

#: Standard gravity, m/s^2 (docs/explanation/model.md §2: g = 9.81 throughout).
GRAVITY_M_S2 = 9.81
