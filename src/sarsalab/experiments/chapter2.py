"""Chapter 2's experiments (figs. 2.1-2.7): which runs each figure needs, and one run.

A *run* is a plain JSON-able configuration (track, rule, every learning parameter, trial
count, seed) and :func:`run_config` turns it into results; the store keys runs by the hash
of that configuration, so a run shared by two figures (the one-step and RTDP reference
curves appear in five of them) is computed once.

Scale.  ``paper``: 25 runs per curve, as the thesis, and 500 epochs of 20 trials (10,000
trials), which is where the slowest curves (one-step Q on the large track) have flattened
to within their run-to-run spread; the thesis does not state its epoch count.  ``quick``:
5 runs, 50 epochs, for a look in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sarsalab.envs.racetrack import load_track
from sarsalab.experiments import scales
from sarsalab.learners.tabular import TableParams, evaluate_greedy, train
from sarsalab.validation import check_choice

TRIALS_PER_EPOCH = 20
SCALES = {"paper": {"runs": 25, "epochs": 500}, "quick": {"runs": 5, "epochs": 50}}
CONFIG_VERSION = 1  # bump when a change to the code changes what a stored run means

# The two graphs of figs. 2.2, 2.3, 2.5 and 2.6, with the reference curves on both.
UPPER = ("one-step", "standard", "fixed", "summation", "rtdp")
LOWER = ("one-step", "q-lambda", "fixed-summation", "summation-q-lambda", "modified", "rtdp")
LAMBDA_RULES = (
    "standard", "fixed", "summation", "q-lambda", "fixed-summation", "summation-q-lambda",
    "modified",
)  # fmt: skip


@dataclass(frozen=True)
class CurveSpec:
    """One curve of a figure: a method on a track with one lambda."""

    label: str
    track: str
    rule: str
    lam: float = 0.0

    @property
    def reference(self) -> bool:
        return self.rule in ("one-step", "rtdp")


@dataclass(frozen=True)
class Experiment:
    """A thesis figure: its curves, how they are grouped into graphs, and what the thesis
    says about it (quoted or closely paraphrased from section 2.3.2-2.3.3)."""

    id: str
    title: str
    curves: tuple[CurveSpec, ...]
    panels: tuple[tuple[str, ...], ...]
    thesis: str
    trajectory: str | None = None  # the curve whose greedy path is drawn (figs 2.1, 2.4)

    @property
    def tracks(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(c.track for c in self.curves))


def _ref(track: str) -> tuple[CurveSpec, CurveSpec]:
    return (
        CurveSpec("one-step", track, "one-step", 0.0),
        CurveSpec("rtdp", track, "rtdp", 0.0),
    )


def _lambda_figure(fid: str, track: str, lam: float, thesis: str) -> Experiment:
    curves = (*_ref(track), *(CurveSpec(r, track, r, lam) for r in LAMBDA_RULES))
    return Experiment(
        fid,
        f"{track} race track, all lambda rules, lambda = {lam}",
        curves,
        (UPPER, LOWER),
        thesis,
    )


EXPERIMENTS: dict[str, Experiment] = {
    e.id: e
    for e in (
        Experiment(
            "fig2.1",
            "small race track: one-step Q-learning and RTDP",
            _ref("small"),
            (("one-step", "rtdp"),),
            "One-step Q-learning and RTDP 'represent the two extremes in convergence rates'. "
            "The first trial lasted over 1,200 steps for the non-RTDP methods (A.1). The top "
            "of the figure shows a typical trajectory after training.",
            trajectory="rtdp",
        ),
        _lambda_figure(
            "fig2.2",
            "small",
            0.5,
            "Standard Q beats one-step but is worse than Fixed Q; Summation Q is worse to "
            "start with and catches standard Q by the end. Q(lambda), Fixed Summation, "
            "Summation Q(lambda) and Modified Q are almost identical (lower graph).",
        ),
        _lambda_figure(
            "fig2.3",
            "small",
            0.75,
            "All methods improve with the higher lambda. Same ranking as fig. 2.2; at "
            "lambda = 0.75 Q(lambda), Fixed Summation, Summation Q(lambda) and Modified Q "
            "learn at almost the same rate as RTDP.",
        ),
        Experiment(
            "fig2.4",
            "large race track: one-step Q-learning and RTDP",
            _ref("large"),
            (("one-step", "rtdp"),),
            "The two extremes in convergence rate. The first trial lasted of the order of "
            "50,000 steps for the non-RTDP methods (A.1).",
            trajectory="rtdp",
        ),
        _lambda_figure(
            "fig2.5",
            "large",
            0.5,
            "The ranking of the rules is the same as on the small track; Q(lambda) performs "
            "noticeably worse than the other methods of the lower graph at lambda = 0.5.",
        ),
        _lambda_figure(
            "fig2.6",
            "large",
            0.75,
            "Virtually all methods converge at the same kind of rate as RTDP; the exception "
            "is Summation Q, barely better than at lambda = 0.5.",
        ),
        Experiment(
            "fig2.7",
            "lambda = 0: standard (= one-step), summation and modified Q vs RTDP",
            tuple(
                c
                for tr in ("small", "large")
                for c in (
                    CurveSpec(f"one-step ({tr})", tr, "one-step", 0.0),
                    CurveSpec(f"summation ({tr})", tr, "summation", 0.0),
                    CurveSpec(f"modified ({tr})", tr, "modified", 0.0),
                    CurveSpec(f"rtdp ({tr})", tr, "rtdp", 0.0),
                )
            ),
            tuple(
                tuple(f"{r} ({tr})" for r in ("one-step", "summation", "modified", "rtdp"))
                for tr in ("small", "large")
            ),
            "Modified Q performs best, especially on the large track. Summation Q starts "
            "like standard Q but gradually pulls ahead and more or less catches Modified Q "
            "on the small track: the less biased the TD error, the better.",
        ),
    )
}


def get_experiment(eid: str) -> Experiment:
    """The experiment ``eid``, or a ConfigError listing the valid ids."""
    return EXPERIMENTS[check_choice("experiment", eid, EXPERIMENTS)]


# --------------------------------------------------------------------------------------------
# run configurations


def run_seed(base_seed: int, index: int) -> int:
    """The seed of run ``index``: the same for every curve, so all methods of a figure see
    the same world seeds run by run (common random numbers)."""
    state = np.random.SeedSequence([int(base_seed), int(index)]).generate_state(2, np.uint32)
    return int(state[0]) << 31 | int(state[1]) >> 1


def resolve_scale(scale: str = "paper", runs: int | None = None, epochs: int | None = None):
    """``(runs, epochs)`` for a scale name with optional overrides, validated."""
    return scales.resolve(SCALES, scale, runs=runs, length="epochs", value=epochs, low=1,
                          high=1_000_000)  # fmt: skip


def curve_config(curve: CurveSpec, *, epochs: int, seed: int, **overrides) -> dict:
    """The full configuration of one run of ``curve`` (everything that can change it)."""
    params = TableParams(rule=curve.rule, lam=curve.lam, **overrides).to_dict()
    track = load_track(curve.track)
    return {
        "kind": "racetrack",
        "version": CONFIG_VERSION,
        "track": curve.track,
        "max_speed": track.max_speed,
        "slip": track.slip,
        "params": params,
        "n_trials": epochs * TRIALS_PER_EPOCH,
        "seed": seed,
        "greedy_eval": {"n_trials": 100, "max_steps": 1_000},
    }


def experiment_configs(
    exp: Experiment, *, runs: int, epochs: int, base_seed: int = 0
) -> dict[str, list[dict]]:
    """Curve label -> the configurations of its runs."""
    return {
        c.label: [curve_config(c, epochs=epochs, seed=run_seed(base_seed, i)) for i in range(runs)]
        for c in exp.curves
    }


def cost(config: dict) -> float:
    """A rough relative cost of a run, so the longest runs start first and the cores stay
    busy (``sarsalab run`` sorts a sweep by it)."""
    rule = config["params"]["rule"]
    per_rule = {
        "rtdp": 0.2,
        "modified": 0.5,
        "fixed": 0.5,
        "fixed-summation": 0.6,
        "q-lambda": 0.6,
        "summation-q-lambda": 0.6,
    }
    return (3.0 if config["track"] == "large" else 1.0) * per_rule.get(rule, 1.0)


def run_config(config: dict) -> dict:
    """Carry out one run (a top-level function, so worker processes can be given it)."""
    p = dict(config["params"])
    rule = p.pop("rule")
    track = load_track(config["track"], max_speed=config["max_speed"], slip=config["slip"])
    res = train(track, rule, n_trials=config["n_trials"], seed=config["seed"], **p)
    ev = evaluate_greedy(
        track,
        res.q,
        n_trials=config["greedy_eval"]["n_trials"],
        max_steps=config["greedy_eval"]["max_steps"],
        seed=config["seed"],
    )
    return {
        "status": "diverged" if res.status == "diverged" else "ok",
        "result": {
            "steps": res.steps.astype(np.int64),
            "truncated": int(res.truncated),
            "greedy_steps": ev.steps.astype(np.int32),
            "greedy_capped": int(ev.capped),
            "greedy_path": ev.path.astype(np.int16),
            "greedy_moves": ev.moves.astype(np.int8),
        },
    }
