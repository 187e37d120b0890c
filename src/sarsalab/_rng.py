"""Counter-free random streams that compiled kernels can own.

numba's ``np.random`` inside ``@njit`` code is one hidden global stream per thread, which
cannot give the *separate* world and agent streams the thesis asks for (every learner in a
comparison must see the same starts and the same slips).  So each stream here is an
explicit xoroshiro128+ state (two ``uint64`` words in a NumPy array) that a kernel mutates
in place.  Streams are seeded through :class:`numpy.random.SeedSequence`, so a run's seed
and a stream name give a well-mixed, reproducible state.

xoroshiro128+ (Blackman and Vigna, 2018) is used for its speed; its weak low bits do not
matter because only the top 53 bits are used, to make doubles in [0, 1).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: stream ids mixed into the seed: the world (starts, slips, rooms) and the agent (actions)
WORLD = 0
AGENT = 1

_U53 = 1.0 / 9007199254740992.0  # 2**-53


def make_stream(seed: int, stream: int) -> np.ndarray:
    """Return a fresh xoroshiro128+ state for ``(seed, stream)``.

    The state is never all-zero (SeedSequence output is uniform; the guard is for form).
    """
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    state = np.random.SeedSequence([int(seed), int(stream)]).generate_state(2, np.uint64)
    if state[0] == 0 and state[1] == 0:
        state[1] = np.uint64(1)
    return state


@njit(cache=True, inline="always", error_model="numpy")
def _rotl(x, k):
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def next_u64(s):
    """Advance the stream ``s`` (uint64[2]) and return 64 random bits."""
    s0 = s[0]
    s1 = s[1]
    result = s0 + s1
    s1 ^= s0
    s[0] = _rotl(s0, 24) ^ s1 ^ (s1 << np.uint64(16))
    s[1] = _rotl(s1, 37)
    return result


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def uniform(s):
    """A double uniform in [0, 1) from the top 53 bits of the next output."""
    # through int64: the 53-bit value fits, and a signed conversion is one instruction
    # where an unsigned 64-bit one is several
    return float(np.int64(next_u64(s) >> np.uint64(11))) * _U53


@njit(cache=True, forceinline=True, error_model="numpy", _nrt=False)
def randint(s, n):
    """An integer uniform in [0, n) (n small: the bias of the float method is < 2**-40)."""
    return int(uniform(s) * n)


# --- the same generator in plain Python, for the slow reference implementations -------------

_MASK = (1 << 64) - 1


class PyStream:
    """Plain-Python twin of the compiled stream: same state, same numbers."""

    def __init__(self, state: np.ndarray):
        self.s0 = int(state[0])
        self.s1 = int(state[1])

    def next_u64(self) -> int:
        s0, s1 = self.s0, self.s1
        result = (s0 + s1) & _MASK
        s1 ^= s0
        self.s0 = (((s0 << 24) | (s0 >> 40)) & _MASK) ^ s1 ^ ((s1 << 16) & _MASK)
        self.s1 = ((s1 << 37) | (s1 >> 27)) & _MASK
        return result

    def uniform(self) -> float:
        return float(self.next_u64() >> 11) * _U53

    def randint(self, n: int) -> int:
        return int(self.uniform() * n)
