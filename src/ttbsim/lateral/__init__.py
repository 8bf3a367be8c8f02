"""Lateral dynamics (issue 34, step 1): the bogie's linear stability on conical wheels
(:mod:`ttbsim.lateral.bogie`). The contact's pieces live in :mod:`ttbsim.contact` (Hertz, Kalker)."""
