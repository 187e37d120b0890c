"""Means and their comparison with a threshold, exactly: the one home of every criterion's
arithmetic (issue 23).

Every published count depends on a mean compared with a threshold: a robot is successful
when its mean payoff over the last 5,000 trials exceeds 0.98 (tables 4.1-4.5, 5.1), a
Gymnasium task is solved when the mean return of 100 episodes reaches its threshold, the
``modern`` comparison's race track when the greedy mean length is within 10 % of the floor.
Computed in floating point, such a mean depends on the order of the additions, and that
order can depend on the processor: ``np.convolve`` (a BLAS dot product) and NumPy's SIMD
reductions add in an order chosen for the machine's vector width, so a mean that is exactly
on the threshold falls on one side on one machine and on the other elsewhere.

Here a mean is never rounded before it is compared.  Every finite float is an integer
times a power of two, so a sequence of floats is, exactly, a sequence of (Python, unbounded)
integers times one common power of two; their cumulative sums are exact, a window's sum is a
difference of two of them, and ``sum / n  OP  threshold`` is decided as
``sum  OP  threshold * n`` in integers.  The threshold is read as the decimal it is written
as (``0.98`` is 98/100, not the binary fraction nearest to it; a :class:`~fractions.Fraction`
is taken as it is), so "mean payoff exactly 0.98" is not "above 0.98" on any machine.  The
means that are reported (:func:`mean`, :func:`window_means`) are the exact means rounded
once to the nearest float (Python's integer division is correctly rounded), so they too are
the same on every processor.

A value that is not finite (a diverged run's NaN) makes the mean of any window holding it
NaN and every comparison of it false.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Iterable
from fractions import Fraction
from itertools import accumulate

import numpy as np

from sarsalab.validation import ConfigError, check_choice, check_int

__all__ = [
    "ABOVE",
    "AT_LEAST",
    "AT_MOST",
    "BELOW",
    "OPERATORS",
    "as_exact",
    "first_window_meeting",
    "mean",
    "mean_meets",
    "value_meets",
    "window_means",
]

ABOVE, AT_LEAST, AT_MOST, BELOW = ">", ">=", "<=", "<"
#: the comparisons a criterion may make, by the symbol it is written with
OPERATORS = {ABOVE: operator.gt, AT_LEAST: operator.ge, AT_MOST: operator.le, BELOW: operator.lt}


def as_exact(threshold: float | int | Fraction) -> Fraction:
    """A threshold as the exact number it is written as: a float by its shortest decimal
    (``0.98`` -> 49/50; ``repr`` round-trips, so this is the number typed in the source or on
    the command line), an int or a Fraction as it is."""
    if isinstance(threshold, Fraction):
        return threshold
    if isinstance(threshold, (int, np.integer)):
        return Fraction(int(threshold))
    t = float(threshold)
    if not math.isfinite(t):
        raise ConfigError(f"a threshold must be finite, got {threshold!r}")
    return Fraction(repr(t))


class _Exact:
    """``values`` as integers times ``2**exponent`` (exactly), with the cumulative sums of
    the integers and of the non-finite values' count, so that any window's sum is exact."""

    __slots__ = ("bad", "exponent", "sums")

    def __init__(self, values) -> None:
        x = np.asarray(values, dtype=np.float64).reshape(-1)
        finite = np.isfinite(x)
        x = np.where(finite, x, 0.0)
        mant, exp = np.frexp(x)  # x = mant * 2**exp, 0.5 <= |mant| < 1 (or 0)
        ints = (mant * 2.0**53).astype(np.int64)  # exact: a double has 53 bits of mantissa
        exp = exp.astype(np.int64) - 53
        nz = ints != 0
        e0 = int(exp[nz].min()) if nz.any() else 0
        shifts = np.where(nz, exp - e0, 0)
        self.exponent = e0
        terms = (i << s for i, s in zip(ints.tolist(), shifts.tolist(), strict=True))
        self.sums = [0, *accumulate(terms)]
        self.bad = np.concatenate(([0], np.cumsum(~finite, dtype=np.int64)))

    def __len__(self) -> int:
        return len(self.sums) - 1

    def window_sum(self, start: int, stop: int) -> int:
        return self.sums[stop] - self.sums[start]

    def finite(self, start: int, stop: int) -> bool:
        return bool(self.bad[stop] == self.bad[start])

    def mean(self, start: int, stop: int) -> float:
        n = stop - start
        if n <= 0 or not self.finite(start, stop):
            return math.nan
        s = self.window_sum(start, stop)
        if self.exponent >= 0:
            return (s << self.exponent) / n  # int / int is correctly rounded
        return s / (n << -self.exponent)

    def meets(self, start: int, stop: int, op, t: Fraction) -> bool:
        """``mean(values[start:stop])  op  t``, exactly."""
        n = stop - start
        if n <= 0 or not self.finite(start, stop):
            return False
        s = self.window_sum(start, stop) * t.denominator
        rhs = t.numerator * n
        if self.exponent >= 0:
            s <<= self.exponent
        else:
            rhs <<= -self.exponent
        return bool(op(s, rhs))


def _op(op: str):
    check_choice("comparison", op, tuple(OPERATORS))
    return OPERATORS[op]


def mean(values: Iterable[float]) -> float:
    """The mean of ``values``, exact then rounded once (the same on every processor); NaN
    for no values or when one is not finite."""
    e = _Exact(list(values) if not isinstance(values, np.ndarray) else values)
    return e.mean(0, len(e))


def mean_meets(values: Iterable[float], op: str, threshold: float | Fraction) -> bool:
    """Whether the exact mean of ``values`` compares with ``threshold`` as ``op`` says
    (``">"``, ``">="``, ``"<="``, ``"<"``); false for no values or a non-finite one."""
    fn, t = _op(op), as_exact(threshold)
    e = _Exact(list(values) if not isinstance(values, np.ndarray) else values)
    return e.meets(0, len(e), fn, t)


def value_meets(value: float, op: str, threshold: float | Fraction) -> bool:
    """One number against a threshold, exactly (the number as the float it is, the
    threshold as written); false for a non-finite value or None."""
    if value is None:
        return False
    return mean_meets(np.array([float(value)]), op, threshold)


def first_window_meeting(values, window: int, op: str, threshold: float | Fraction) -> int | None:
    """The number of values done (at least ``window``) when the exact mean of the last
    ``window`` of them first compares with ``threshold`` as ``op`` says, or None if no
    window of ``window`` values does."""
    fn, t = _op(op), as_exact(threshold)
    window = check_int("window", window, 1)
    e = _Exact(values)
    for stop in range(window, len(e) + 1):
        if e.meets(stop - window, stop, fn, t):
            return stop
    return None


def window_means(values, window: int, *, partial: bool = False) -> np.ndarray:
    """The exact mean of each run of ``window`` consecutive values, rounded once: element
    ``i`` is the mean of ``values[i : i + window]`` (``len - window + 1`` of them).  With
    ``partial``, one per value instead: element ``i`` the mean of the last ``window``
    values up to ``i`` (fewer at the start)."""
    window = check_int("window", window, 1)
    e = _Exact(values)
    n = len(e)
    if partial:
        return np.array([e.mean(max(0, i + 1 - window), i + 1) for i in range(n)])
    return np.array([e.mean(i, i + window) for i in range(n - window + 1)], dtype=np.float64)
