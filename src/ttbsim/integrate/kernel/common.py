"""What the compiled loop's modules share: the jit settings, the lane width and the lane helpers.

A batch runs in lane groups of LANES columns (batch columns innermost in every array). A lane
group's values of one row are an 8-tuple in registers: ``row8`` loads them, ``put8`` stores them,
``minus8`` updates them (all loads of a row update before its stores, so that LLVM packs the lanes
without having to prove the rows apart). Unsigned indices (U0 .. U8, UP) keep numba from emitting
negative-index wraparound, which would stop LLVM from vectorising.
"""

from __future__ import annotations

import numba
import numpy as np

jit = numba.njit(cache=True, nogil=True, error_model="numpy")

LANES = 8


def _vectors_512_bits() -> bool:
    """Whether the code numba compiles here has 512-bit vector registers (AVX-512F): the features
    numba is told to compile for (NUMBA_CPU_FEATURES), else the host's as LLVM reads them."""
    features = numba.config.CPU_FEATURES
    if features:
        return "+avx512f" in features.split(",")
    from llvmlite import binding

    return bool(binding.get_host_cpu_features().get("avx512f", False))


#: Rows of a lane substitution block (kernel.substitution): eight where a lane group is one 512-bit
#: register of 32, four where it is two 256-bit registers of 16 (AVX2: eight rows would need all
#: sixteen for the sums alone, and half of them spill). Measured on both: docs/explanation/kernel.md. The
#: results are the same bitwise either way.
BLOCK_ROWS = 8 if _vectors_512_bits() else 4
U0, U1, U2, U3, U4, U5, U6, U7, U8 = (np.uint64(k) for k in range(9))
UP = np.uint64(2**64 - 1)  # -1 as an unsigned step: j + k UP == j - k, modulo 2**64
# Lane groups are named by tuples whose length is their width, constants numba compiles a function
# for each of: every lane loop then has a known trip count (see ttbsim.integrate.kernel.newton).
ONE = (0,)
GROUP = (0, 0, 0, 0, 0, 0, 0, 0)  # len(GROUP) == LANES




@numba.njit(inline="always")
def row8(z, o, g):
    """The lanes g .. g + 7 of row o of z, as a tuple."""
    return (z[o, g], z[o, g + U1], z[o, g + U2], z[o, g + U3], z[o, g + U4], z[o, g + U5], z[o, g + U6],
            z[o, g + U7])


@numba.njit(inline="always")
def put8(z, o, g, s):
    """z[o, g .. g + 7] = s."""
    z[o, g] = s[0]
    z[o, g + U1] = s[1]
    z[o, g + U2] = s[2]
    z[o, g + U3] = s[3]
    z[o, g + U4] = s[4]
    z[o, g + U5] = s[5]
    z[o, g + U6] = s[6]
    z[o, g + U7] = s[7]


@numba.njit(inline="always")
def minus8(s, w, x):
    """s - w x, lane by lane, w one number."""
    return (s[0] - w * x[0], s[1] - w * x[1], s[2] - w * x[2], s[3] - w * x[3], s[4] - w * x[4],
            s[5] - w * x[5], s[6] - w * x[6], s[7] - w * x[7])


@numba.njit(inline="always")
def row16(z, o, g):
    """The lanes g .. g + 15 of row o of z (two lane groups), as a tuple."""
    return row8(z, o, g) + row8(z, o, g + U8)


@numba.njit(inline="always")
def put16(z, o, g, s):
    """z[o, g .. g + 15] = s."""
    put8(z, o, g, s[:8])
    put8(z, o, g + U8, s[8:])


@numba.njit(inline="always")
def minus16(s, w, x):
    """s - w x for 16 lanes, w one number."""
    return minus8(s[:8], w, x[:8]) + minus8(s[8:], w, x[8:])


@jit
def batch_width(nb):
    """Columns of the track–bridge arrays for a batch of nb: 1, or nb rounded up to whole lane groups."""
    return 1 if nb == 1 else LANES * ((nb + LANES - 1) // LANES)


@numba.njit(inline="always")
def minus8_lanes(s, w, x):
    """s - w x, lane by lane, w a tuple too."""
    return (s[0] - w[0] * x[0], s[1] - w[1] * x[1], s[2] - w[2] * x[2], s[3] - w[3] * x[3],
            s[4] - w[4] * x[4], s[5] - w[5] * x[5], s[6] - w[6] * x[6], s[7] - w[7] * x[7])
