"""The exact means and threshold comparisons of ``sarsalab.criteria`` (issue 23), against a
plain reference in Python's ``Fraction`` arithmetic, and each published criterion on inputs
that sit exactly on its threshold, built so that floating-point sums of the kind the old
code made (rounded terms, cumulative sums) land on the wrong side of it on any machine."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from sarsalab import criteria as C
from sarsalab.validation import ConfigError


def _plain_sum(values) -> float:
    """Floats added one by one, left to right: the same on every machine."""
    s = 0.0
    for v in values:
        s += v
    return s


def _exact_mean(values) -> Fraction:
    return sum((Fraction(float(v)) for v in values), Fraction(0)) / len(values)


# --------------------------------------------------------------------------------------------
# the helper against a Fraction reference


def test_a_threshold_is_read_as_the_decimal_it_is_written_as():
    assert C.as_exact(0.98) == Fraction(49, 50)
    assert C.as_exact(0.1) == Fraction(1, 10) != Fraction(0.1)
    assert C.as_exact(-110) == -110 and C.as_exact(9.5) == Fraction(19, 2)
    assert C.as_exact(Fraction(1, 3)) == Fraction(1, 3)
    with pytest.raises(ConfigError, match="finite"):
        C.as_exact(float("nan"))


def test_means_are_the_exact_mean_rounded_once():
    rng = np.random.default_rng(7)
    for _ in range(40):
        n = int(rng.integers(1, 60))
        x = rng.normal(size=n) * 10.0 ** rng.integers(-8, 8, size=n)
        assert C.mean(x) == float(_exact_mean(x))
    # values whose float sum loses everything: 1e16 + 1 - 1e16
    assert C.mean([1e16, 1.0, -1e16]) == 1 / 3 != _plain_sum([1e16, 1.0, -1e16]) / 3
    assert C.mean([0.1, 0.2, 0.3]) == 0.2 != _plain_sum([0.1, 0.2, 0.3]) / 3
    assert np.isnan(C.mean([])) and np.isnan(C.mean([1.0, np.nan])) and np.isnan(C.mean([np.inf]))


def test_window_means_and_first_meeting_agree_with_a_fraction_loop():
    rng = np.random.default_rng(3)
    for _ in range(30):
        w = int(rng.integers(1, 12))
        x = np.round(rng.random(int(rng.integers(0, 40))), 2)
        got = C.window_means(x, w)
        want = [float(_exact_mean(x[i : i + w])) for i in range(len(x) - w + 1)]
        assert got.tolist() == want
        part = C.window_means(x, w, partial=True)
        assert part.tolist() == [float(_exact_mean(x[max(0, i + 1 - w) : i + 1]))
                                 for i in range(len(x))]  # fmt: skip
        for op, fn in C.OPERATORS.items():
            thr = 0.5
            ref = next((k for k in range(w, len(x) + 1)
                        if fn(_exact_mean(x[k - w : k]), Fraction(1, 2))), None)  # fmt: skip
            assert C.first_window_meeting(x, w, op, thr) == ref


def test_non_finite_values_fail_every_comparison_of_their_windows():
    x = [1.0, np.nan, 1.0, 1.0, 1.0]
    assert C.first_window_meeting(x, 2, ">=", 1.0) == 4  # the first window without the NaN
    assert not C.mean_meets(x, "<", 2.0) and not C.mean_meets(x, ">", 0.0)
    assert not C.value_meets(None, ">", 0.0) and not C.value_meets(float("inf"), ">", 0.0)
    assert C.window_means(x, 2)[:2].tolist() == [pytest.approx(np.nan, nan_ok=True)] * 2


def test_bad_arguments_are_refused():
    with pytest.raises(ConfigError, match="comparison"):
        C.mean_meets([1.0], "=>", 1.0)
    with pytest.raises(ConfigError, match="window"):
        C.first_window_meeting([1.0], 0, ">", 0.5)
    with pytest.raises(ConfigError, match="window"):
        C.window_means([1.0], 1.5)


def test_mean_exactly_on_the_threshold_is_at_least_but_not_above():
    x = [1.0] * 48 + [0.5, 0.5]  # exactly 49/50 = 0.98
    assert C.mean_meets(x, ">=", 0.98) and C.mean_meets(x, "<=", 0.98)
    assert not C.mean_meets(x, ">", 0.98) and not C.mean_meets(x, "<", 0.98)


# --------------------------------------------------------------------------------------------
# each criterion on its threshold


@pytest.mark.parametrize(("env_id", "d"), [("CartPole-v1", 2), ("MountainCar-v0", 6),
                                           ("Acrobot-v1", 2)])  # fmt: skip
def test_solved_when_the_mean_return_is_exactly_the_threshold(env_id, d):
    """Gymnasium's "solved" (mean of 100 >= threshold): 50 returns d below and 50 d above
    average to exactly the threshold.  The old code added the rounded terms r x (1/100)
    (``np.convolve``); added in order they land below, so it said "not yet"."""
    from sarsalab.agents import SOLVED, solved_at

    t = SOLVED[env_id]
    r = [t - d] * 50 + [t + d] * 50
    assert _plain_sum(v * (1 / 100) for v in r) < t  # the trap the old code fell into
    assert solved_at(r, t) == 100
    assert solved_at(r[:-1] + [t + d - 1], t) is None  # one point short: not solved


def test_solved_at_counts_the_episodes_to_the_threshold_exactly():
    from sarsalab.agents import solved_at

    r = [0.0] * 50 + [10.0] * 100  # the mean of 100 reaches 9.5 after 145 episodes
    assert _plain_sum(v * (1 / 100) for v in r[45:145]) < 9.5
    assert solved_at(r, 9.5) == 145


def test_the_thesis_success_criterion_on_its_threshold():
    """A robot is successful when its mean payoff over the window exceeds 0.98 (tables
    4.1-4.5, 5.1): payoffs that average to 0.98 as written are not successful, though
    their float sum, added in order, comes out above."""
    from sarsalab.experiments.chapter4 import SUCCESS

    p = [0.98, 0.99, 0.94, 0.99, 1.0]  # 4.90 / 5
    assert _plain_sum(p) / 5 > SUCCESS  # the old mean came out above 0.98
    assert not C.mean_meets(p, C.ABOVE, SUCCESS)
    assert C.mean_meets(p[:-1] + [1.0 + 1e-15], C.ABOVE, SUCCESS)  # a hair more: above


def test_compact_result_decides_success_exactly():
    """The stored ``successful`` of a robot run (chapter4.compact_result) on a window whose
    mean is exactly 0.98 in binary (dyadic payoffs) and just above it."""
    from types import SimpleNamespace

    from sarsalab.envs.robot import GOAL
    from sarsalab.experiments.chapter4 import compact_result

    def run(payoff):
        n = len(payoff)
        return SimpleNamespace(
            trials_done=n, payoff=np.asarray(payoff), steps=np.ones(n), status="ok",
            outcome=np.full(n, GOAL, np.uint8), updates=np.arange(1, n + 1), weights=np.zeros(3),
        )  # fmt: skip

    on = [1.0] * 48 + [0.5, 0.5]
    out = compact_result(run(on), block=10, window=50)
    assert out["mean_payoff"] == 0.98 and out["successful"] is False
    above = [1.0] * 48 + [0.5, 0.5 + 2.0**-40]
    assert compact_result(run(above), block=10, window=50)["successful"] is True


def test_the_modern_criterion_on_its_threshold():
    """The ``modern`` comparison's robot criterion (first trial at which the last window's
    mean payoff exceeds 0.98): a window of exactly 0.98 after 102 earlier trials.  The old
    code took differences of a float cumulative sum, which put this window above 0.98."""
    from sarsalab.experiments import sb3 as M

    w = 50
    p = [((k * 37) % 100) / 100 for k in range(102)] + [1.0] * 48 + [0.5, 0.5]
    c = [0.0]
    for v in p:
        c.append(c[-1] + v)
    assert (c[-1] - c[-1 - w]) / w > M.SUCCESS  # the trap
    assert M.first_success(p, w) is None
    assert M.first_success(p[:-1] + [1.0], w) == len(p)  # a goal for the last: above


def test_the_race_track_criterion_on_its_threshold():
    """Greedy mean length <= (1 + margin) x floor: on a floor of 12.5 and margin 0.10 the
    bound is 13.75 exactly, and lengths averaging 13.75 are within."""
    from sarsalab.experiments import sb3 as M

    assert M.within_floor([13, 14, 14, 14], 12.5)  # 13.75
    assert not M.within_floor([13, 14, 14, 15], 12.5)
    assert M.within_floor([11, 12], 13.32) and not M.within_floor([20, 20], 13.32)
    assert M.first_within([False, False, True, True]) == 2 and M.first_within([]) is None
