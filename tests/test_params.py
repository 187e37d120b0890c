"""Parameter records (sarsalab.params, issue 25): each default, range and help text lives in
its record's field; the checks and the command line's options are made from it."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import pytest

from sarsalab.cli import build_parser
from sarsalab.cli.train_robot import NET_OPTIONS, Q_OPTIONS
from sarsalab.learners.actor_critic import ACParams
from sarsalab.learners.connectionist import MLPParams, NetParams
from sarsalab.learners.tabular import TableParams
from sarsalab.params import check_fields, default_of, param, spec_of, specs
from sarsalab.validation import ConfigError


@dataclass(frozen=True)
class _Toy:
    rate: float = param(0.5, "a rate", lo=0.0, hi=1.0, lo_open=True, label="rate (the step)")
    count: int = param(3, "a count", lo=1, hi=9)
    flag: bool = param(False, "a flag")
    kind: str = param("a", "a kind", choices=("a", "b"), plural="kinds")

    def __post_init__(self) -> None:
        check_fields(self)


def test_each_field_is_checked_by_its_own_spec_naming_it():
    assert _Toy().rate == 0.5 and _Toy(flag=np.bool_(True)).flag is True
    with pytest.raises(ConfigError, match=r"rate \(the step\) = 0.0 is out of range: allowed \(0"):
        _Toy(rate=0.0)  # the open end
    assert _Toy(rate=1.0).rate == 1.0  # the closed end
    with pytest.raises(ConfigError, match=r"count = 10 is out of range: allowed \[1, 9\]"):
        _Toy(count=10)
    with pytest.raises(ConfigError, match="count must be an integer"):
        _Toy(count=2.5)
    with pytest.raises(ConfigError, match="flag must be true or false"):
        _Toy(flag="yes")
    with pytest.raises(ConfigError, match="valid kinds are: a, b"):
        _Toy(kind="c")
    assert spec_of(_Toy, "rate").allowed() == "in (0, 1]"
    assert spec_of(_Toy, "kind").allowed() == "one of: a, b"
    with pytest.raises(ValueError, match="not one of"):
        param("z", "bad", choices=("a",))


def test_the_robot_learners_share_one_home_for_their_network_parameters():
    """eta, lambda, gamma, hidden, the initial weights and the temperature schedule are
    NetParams' fields, inherited (the same field objects), not written again."""
    base = {f.name: f for f in fields(NetParams)}
    for record in (MLPParams, ACParams):
        own = {f.name: f for f in fields(record)}
        for name, f in base.items():
            assert own[name] is f, (record.__name__, name)
    assert set(specs(MLPParams)) == {f.name for f in fields(MLPParams)}
    assert set(specs(ACParams)) == {f.name for f in fields(ACParams)}


def _help_of(parser, dest):
    return next(a for a in parser._actions if a.dest == dest)


def test_train_robot_options_read_their_defaults_from_the_records():
    robot = build_parser()._subparsers._group_actions[0].choices["train"]
    robot = robot._subparsers._group_actions[0].choices["robot"]
    for name in (*NET_OPTIONS, *Q_OPTIONS):
        if name == "gradient":
            continue  # a reading: its option comes from chapter 4's READINGS
        action = _help_of(robot, name)
        assert action.default is None  # the record decides what was not given
        record = NetParams if name in NET_OPTIONS else MLPParams
        if spec_of(record, name).kind != "bool":
            d = default_of(record, name)
            assert f"(default {d:g})" in action.help if isinstance(d, float) else (
                f"(default {d})" in action.help)  # fmt: skip


class _Trained(Exception):
    """Raised by the stand-in trainers with the record they were given (no kernel runs)."""


@pytest.mark.parametrize("learner", ["q", "ahc"])
def test_train_robot_without_options_trains_the_records_defaults(learner, monkeypatch):
    """What `train robot` hands the trainer: the record's defaults for every option not
    given, the given ones as given (the trainers are stand-ins: nothing is compiled)."""
    from sarsalab.learners import actor_critic, connectionist

    def trainer(world, params, **kw):
        raise _Trained(params)

    monkeypatch.setattr(connectionist, "train_robot", trainer)
    monkeypatch.setattr(actor_critic, "train_ac", trainer)

    def handed(*extra):
        argv = ["train", "robot", "--trials", "3", "--json", *extra]
        args = build_parser().parse_args(argv + ([] if learner == "q" else ["--learner", learner]))
        with pytest.raises(_Trained) as got:
            args.fn(args)
        return got.value.args[0]

    want = MLPParams() if learner == "q" else ACParams(learner=learner)
    assert handed() == want
    got = handed("--lambda", "0.5", "--hidden", "4", "--gamma", "0.9")
    assert (got.lam, got.hidden, got.gamma, got.eta) == (0.5, 4, 0.9, want.eta)


def test_a_default_changed_in_the_record_is_the_commands(monkeypatch):
    """Change the robot's lambda in its record and `train robot` trains with the new one:
    the command line writes no default of its own."""
    import dataclasses

    import sarsalab.cli.train_robot as tr
    from sarsalab.learners import connectionist

    @dataclasses.dataclass(frozen=True)
    class Other(MLPParams):
        lam: float = param(0.6, "lambda", lo=0.0, hi=1.0)

    monkeypatch.setattr(tr, "MLPParams", Other)

    def trainer(world, params, **kw):
        raise _Trained(params)

    monkeypatch.setattr(connectionist, "train_robot", trainer)
    args = build_parser().parse_args(["train", "robot", "--trials", "3", "--json"])
    with pytest.raises(_Trained) as got:
        args.fn(args)
    assert got.value.args[0].lam == 0.6


def _world_parser(world):
    train = build_parser()._subparsers._group_actions[0].choices["train"]
    return train._subparsers._group_actions[0].choices[world]


def _shown(default) -> str:
    return f"(default {default:g})" if isinstance(default, float) else f"(default {default})"


@pytest.mark.parametrize(
    ("world", "records"),
    [("robot", (NetParams, MLPParams, ACParams)), ("racetrack", (TableParams,))],
)
def test_every_option_named_after_a_record_field_reads_its_default_from_the_record(world, records):
    """No default written twice: an option whose destination is a field of the world's
    learner records defaults to None (the record decides) and its help shows the record's
    default (the robot's `gradient` is a reading of chapter 4's READINGS, checked there)."""
    parser = _world_parser(world)
    seen = 0
    for action in parser._actions:
        record = next((r for r in records if action.dest in specs(r)), None)
        if record is None or action.dest in ("gradient", "learner"):
            continue  # a reading (READINGS), and the command's choice of record
        seen += 1
        assert action.default is None, action.dest
        if spec_of(record, action.dest).kind != "bool":
            assert _shown(default_of(record, action.dest)) in action.help, action.dest
    assert seen >= 7


def test_every_robot_learner_field_is_an_option_of_train_robot():
    """Adding a field to NetParams, MLPParams or ACParams adds an option of `train robot`
    (chapter 4's `gradient` is a reading, chapter 5's `learner` is --learner); a chapter-5
    option with the Q-learner, or a Q option with a chapter-5 learner, is refused."""
    from sarsalab.cli.train_robot import AC_OPTIONS

    dests = {a.dest for a in _world_parser("robot")._actions}
    fields_ = set(specs(NetParams)) | set(specs(MLPParams)) | set(specs(ACParams))
    assert fields_ - {"learner"} <= dests
    assert set(AC_OPTIONS) == set(specs(ACParams)) - set(specs(NetParams)) - {"learner"}
    for argv, needle in ((["--elements", "4"], "--elements applies to the chapter-5 learners"),
                         (["--learner", "ahc", "--architecture", "multi"],
                          "--architecture applies to --learner q")):  # fmt: skip
        args = build_parser().parse_args(["train", "robot", "--trials", "3", *argv])
        with pytest.raises(ConfigError, match=needle):
            args.fn(args)


def test_every_table_parameter_is_an_option_of_train_racetrack():
    """Adding a field to TableParams adds its option: the race track's options are the
    record's fields (all but buffer_capacity, which is not a param)."""
    from sarsalab.cli.train_racetrack import OPTIONS

    assert OPTIONS == tuple(specs(TableParams))
    assert set(OPTIONS) == {f.name for f in fields(TableParams)} - {"buffer_capacity"}
    dests = {a.dest for a in _world_parser("racetrack")._actions}
    assert set(OPTIONS) <= dests


def test_table_params_checks_name_the_field_and_range():
    with pytest.raises(ConfigError, match=r"alpha0 \(eta, the initial learning rate\) = 0.0 is "
                       r"out of range: allowed \(0, inf\)"):  # fmt: skip
        TableParams(alpha0=0.0)
    with pytest.raises(ConfigError, match=r"threshold \(eligibility buffer\) = 1.0 is out of"):
        TableParams(threshold=1.0)
    with pytest.raises(ConfigError, match="valid policies are: boltzmann"):
        TableParams(policy="softmax")
    with pytest.raises(ConfigError, match="must not exceed"):
        TableParams(t_min=80.0)
    assert TableParams(rule="one-step", lam=0.5).lam == 0.0


def test_train_racetrack_hands_the_record_its_given_options_only(monkeypatch):
    """`train [racetrack]` passes the tabular trainer what was given and nothing else, and
    without --trials / --track uses the trainer's own defaults, read from its signature (a
    stand-in trainer whose signature says 7 trials on the large track: nothing compiled)."""
    import inspect

    import sarsalab.cli.train_racetrack as tr

    def trainer(track="large", rule="modified", *, n_trials=7, seed=0, **params):
        raise _Trained(track, n_trials, params)

    monkeypatch.setattr(tr, "train", trainer)

    def handed(*extra):
        args = build_parser().parse_args(["train", "--json", *extra])
        with pytest.raises(_Trained) as got:
            args.fn(args)
        return got.value.args

    track, n_trials, params = handed()
    assert (track.name, n_trials, params) == ("large", 7, {})
    _, n_trials, params = handed("--eta", "0.3", "--lambda", "0.4", "--t-max", "10",
                                 "--corrected", "--trials", "5")  # fmt: skip
    assert n_trials == 5
    assert params == {"alpha0": 0.3, "lam": 0.4, "t_max": 10.0, "corrected": True}
    assert inspect.signature(tr.train).parameters["n_trials"].default == 7


def test_the_step_wise_agents_take_their_defaults_from_the_robot_records(monkeypatch):
    """ACAgent's options are ACParams' fields, read when it is made (a record with another
    lambda gives an agent with it); MLPAgent's shared options default to MLPParams'."""
    import dataclasses
    import inspect

    from sarsalab.agents import ACAgent, MLPAgent
    from sarsalab.agents.mlp import ScaledInputs
    from sarsalab.learners import actor_critic as AC

    unit = ScaledInputs([0.0], [1.0])
    agent = ACAgent([0.0], [1.0], unit, learner="ahc")
    assert agent.params == ACParams(learner="ahc")

    @dataclasses.dataclass(frozen=True)
    class Other(ACParams):
        lam: float = param(0.6, "lambda", lo=0.0, hi=1.0)

    monkeypatch.setattr(AC, "ACParams", Other)
    assert ACAgent([0.0], [1.0], unit, learner="ahc").params.lam == 0.6
    with pytest.raises(ConfigError, match="unknown option 'lamda' of ACAgent"):
        ACAgent([0.0], [1.0], unit, lamda=0.5)
    sig = inspect.signature(MLPAgent).parameters
    robot = MLPParams()
    for name in ("rule", "eta", "lam", "gamma", "hidden", "architecture", "corrected",
                 "init_scale"):  # fmt: skip
        assert sig[name].default == getattr(robot, name), name
    assert (sig["t_max"].default, sig["t_min"].default) == (robot.t_start, robot.t_end)


def test_bench_passes_on_only_what_was_given(monkeypatch):
    """`sarsalab bench` hands its bench function only the options given (the function's own
    defaults decide the rest, and its help shows them); an option of another target is
    refused."""
    import sarsalab.bench as B
    from sarsalab.cli import main
    from sarsalab.cli.common import default_arg

    got = {}

    def fake(**kw):
        got.update(kw)
        raise _Trained()

    import inspect

    fake.__signature__ = inspect.signature(B.bench_gym)  # the help reads its defaults
    monkeypatch.setattr(B, "bench_gym", fake)
    with pytest.raises(_Trained):
        main(["bench", "gym", "--steps", "7"])
    assert got == {"steps": 7}
    assert main(["bench", "gym", "--trials", "5"]) == 2
    helps = {a.dest: a.help for a in build_parser()._subparsers._group_actions[0].choices[
        "bench"]._actions}  # fmt: skip
    assert f"{default_arg(B.bench_gym, 'numpy_steps'):,} gym" in helps["python_steps"]


def test_the_experiments_pin_the_thesis_set_up_that_the_records_default_to():
    """Chapter 4's experiments state section 4.3's network and exploration in every run's
    configuration (pinned, so that a changed default does not change a stored run's
    meaning); today the records' defaults are the same values."""
    from sarsalab.experiments.chapter4 import EXPLORATION, NETWORK, THESIS_T_TRIALS

    robot = MLPParams()
    assert {k: getattr(robot, k) for k in NETWORK} == NETWORK
    assert {k: getattr(robot, k) for k in EXPLORATION} == EXPLORATION
    assert robot.t_trials == THESIS_T_TRIALS


def test_the_agents_write_the_linear_agent_s_exploration_defaults_once():
    """MLPAgent's epsilon and beta and train gym's defaults (but its epsilon, none) are the
    linear Agent's, read from its signature: no number written again in MLPAgent's."""
    import ast
    import inspect
    import textwrap

    from sarsalab.agents import Agent, MLPAgent, setup
    from sarsalab.agents.agent import agent_default

    tree = ast.parse(textwrap.dedent(inspect.getsource(MLPAgent.__init__)))
    args = tree.body[0].args
    given = dict(zip((a.arg for a in args.kwonlyargs), args.kw_defaults, strict=True))
    for name in ("epsilon", "beta"):
        assert not isinstance(given[name], ast.Constant), name
        assert inspect.signature(MLPAgent).parameters[name].default == agent_default(name)
    ours = inspect.signature(Agent).parameters
    for name, value in setup.LINEAR_DEFAULTS.items():
        assert value == (0.0 if name == "epsilon" else ours[name].default), name
