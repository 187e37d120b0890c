"""The numbers of the README and of docs/ against the committed summaries of the stores
they come from (``docs/results/*.json``; issue 24 §4): each table the docs print from a
summary is made again from the file and must appear in the page character for character,
and each number quoted in prose is the file's, formatted as the prose gives it.  A change
to a summary, a table or a sentence that is not carried to the others fails here."""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "docs" / "results"


def _load(name: str) -> dict:
    return json.loads((RESULTS / name).read_text())


def _page(rel: str) -> str:
    return (ROOT / rel).read_text()


def _script():
    spec = importlib.util.spec_from_file_location("results", ROOT / "docs/scripts/results.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _get(obj, path: str):
    """``a.b.0.c`` into nested dicts and lists; ``[k=v]`` picks the list item whose k is v
    (``[k=v][j=u]`` the one with both); a dict key with a dot in it (``table4.2``) is
    matched whole."""
    parts = path.split(".")
    while parts:
        part = parts.pop(0)
        if re.fullmatch(r"(\[\w+=[^\]]+\])+", part):
            pairs = re.findall(r"\[(\w+)=([^\]]+)\]", part)
            obj = next(x for x in obj if all(str(x[k]) == v for k, v in pairs))
        elif isinstance(obj, list):
            obj = obj[int(part)]
        else:
            while part not in obj and parts:
                part += "." + parts.pop(0)
            obj = obj[part]
    return obj


# --------------------------------------------------------------------------------------------
# tables made from a summary


def test_the_gym_classic_table_is_the_summarys():
    from sarsalab.report.gymclassic import format_table

    lines = format_table(_load("gym-classic.json")).splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith("env "))
    j = next(k for k, line in enumerate(lines) if line.startswith("solved: "))
    assert "\n".join(lines[i : j + 1]) in _page("docs/gym_classic.md")


def test_the_screen_table_is_the_summarys():
    from sarsalab.report.readings import format_screen

    assert format_screen(_load("readings-screen.json")) in _page("docs/readings.md")


def test_a_changed_summary_is_caught():
    """The check cannot pass whatever the page says: one count changed in a copy of the
    summary gives a table the page does not hold."""
    from sarsalab.report.readings import format_screen

    res = _load("readings-screen.json")
    res["readings"][0]["tables"]["table4.2"]["terms"][0]["per_seed"] = [99]
    assert format_screen(res) not in _page("docs/readings.md")


def test_the_finalists_table_is_the_summarys():
    from sarsalab.report.readings import format_final

    res = _load("readings-final-3.json")
    lines = format_final(res).splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith("candidate "))
    assert [c["candidate"] for c in res["candidates"]] == [
        "rays r=0.5, unclamped", "rays r=0.5, branch"]  # fmt: skip
    assert res["best"] == "rays r=0.5, unclamped" and res["runs"] == 3
    assert "\n".join(lines[i : i + 3]) in _page("docs/readings.md")


def test_the_final_table_is_the_summarys():
    """The nine candidates' rows of the one-robot final, as format_final prints them."""
    from sarsalab.report.readings import format_final

    res = _load("readings-final-1.json")
    done = {**res, "candidates": [c for c in res["candidates"] if not c["missing"]]}
    lines = format_final(done).splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith("candidate "))
    block = "\n".join(lines[i : i + 1 + len(done["candidates"])])
    assert len(done["candidates"]) == len(res["provenance"]["complete"]) == 9
    assert block in _page("docs/readings.md")


# --------------------------------------------------------------------------------------------
# numbers in prose: (page, text with {path:format} fields, summary file)


def _ours(candidate: int, table: str, term: int) -> str:
    return f"{{candidates.{candidate}.tables.table{table}.terms.{term}.ours:.0f}}"


def _b(table: str, term: int) -> str:  # the final's rays r = 0.5, branch (candidate 4)
    return _ours(4, table, term)


def _u(table: str, term: int) -> str:  # the final's rays r = 0.5, unclamped (candidate 5)
    return _ours(5, table, term)


def _f3(candidate: int, table: str, term: int, fmt: str) -> str:  # the 3-seed finalists
    return f"{{candidates.{candidate}.tables.table{table}.terms.{term}.ours:{fmt}}}"


def _ev(table: str, what: str) -> str:  # the first row of an evaluation table, mean
    return f"{{sets.table{table}.summary.rows.0.{what}.mean:.1f}}"


def _g(eid: str, group: str, what: str, fmt: str = ".1f") -> str:  # a grid group's number
    return f"{{sets.{eid}.summary.groups.[group={group}].{what}:{fmt}}}"


def _t42(group: str, what: str, fmt: str = ".1f") -> str:
    return _g("table4.2", group, what, fmt)


def _t44(group: str, what: str, fmt: str = ".1f") -> str:
    return _g("table4.4", group, what, fmt)


def _t45(group: str, what: str, fmt: str = ".1f") -> str:
    return _g("table4.5", group, what, fmt)


def _t51(group: str, what: str, fmt: str = ".1f") -> str:
    return _g("table5.1", group, what, fmt)


def _t41(group: str, what: str, fmt: str = ".1f") -> str:
    return _g("table4.1", group, what, fmt)


def _f54(group: str) -> str:  # fig. 5.4's best cell's mean final payoff
    return _g("fig5.4", group, "best_payoff", ".3f")


def _f44(group: str, what: str) -> str:  # fig. 4.4's count after a million updates
    path = "above_095_after_updates" + (what or ".mean")
    return _g("fig4.4", group, path)


def _rg(remedy: str, group: str, what: str = "successful.mean", fmt: str = ".1f") -> str:
    """A remedy set's group number (``group`` "" for the remedied learner's own name)."""
    return _g(f"rem5.{remedy}", group, what, fmt)


def _rc(remedy: str, ref: str, what: str) -> str:  # steering Q-AHC against a reference
    return (f"{{sets.rem5.{remedy}.summary.comparisons.[group=q-ahc {remedy}]"
            f"[reference={ref}].{what}:.3f}}")  # fmt: skip


def _pol(row: int) -> str:  # fig. 4.10's policy rows: 6, 12, 18 are the damaged robots 0-2
    return f"{{sets.fig4.10.summary.policy_by_angle.{row}.goal}}"


CLAIMS = [
    ("docs/gym_classic.md", "median steps to solved moved from\n122,929 to "
     "{rows.7.median_steps_to_solved:,.0f}", "gym-classic.json"),
    ("docs/gym_classic.md", "Watkins's Q(λ) at α 0.5 solves on all 10 seeds (median "
     "{rows.7.median_steps_to_solved:,.0f} steps", "gym-classic.json"),
    ("docs/gym_classic.md", "{runs_total} runs, none diverged, {wall_total:.0f} s of run wall time",
     "gym-classic.json"),
    ("README.md", "Acrobot-v1 on every seed (median {rows.7.median_steps_to_solved:,.0f} steps)",
     "gym-classic.json"),
    ("README.md", "MountainCar-v0 on every seed (median {rows.3.median_steps_to_solved:,.0f} and "
     "{rows.4.median_steps_to_solved:,.0f} steps)", "gym-classic.json"),
    ("docs/readings.md", "`rays` r = 0.5 ({readings.4.score:.2f}) and r = 0.75 "
     "({readings.3.score:.2f})", "readings-screen.json"),
    ("docs/readings.md", "`moving-rays` ({readings.1.score:.2f}),\n  `centres literal` "
     "({readings.8.score:.2f}), `move-first` ({readings.5.score:.2f}) and `gradient after` "
     "({readings.7.score:.2f})", "readings-screen.json"),
    ("docs/readings.md", "({provenance.runs} runs, {provenance.core_seconds:,.0f} core-seconds",
     "readings-screen.json"),
    ("docs/readings.md", "(`--from`): {provenance.runs:,} runs, {provenance.core_seconds:,.0f} "
     "core-seconds", "readings-final-1.json"),
    ("docs/readings.md", "{provenance.wall_seconds:,} s of wall time", "readings-final-1.json"),
    ("docs/readings.md", f"(table 4.4: {_ours(6, '4.4', 0)} / {_ours(6, '4.4', 1)} / "
     f"{_ours(6, '4.4', 2)}, {_ours(7, '4.4', 0)} / {_ours(7, '4.4', 1)} / {_ours(7, '4.4', 2)} "
     f"and, both together, {_ours(8, '4.4', 0)} / {_ours(8, '4.4', 1)} / {_ours(8, '4.4', 2)}",
     "readings-final-1.json"),
    ("docs/readings.md", f"corrected damaged robots {_ours(6, '4.5', 1)}, {_ours(7, '4.5', 1)} "
     f"and {_ours(8, '4.5', 1)} against 16", "readings-final-1.json"),
    ("docs/readings.md", f"goals (100 steps, T 0) are {_ours(6, '4.7', 0)}, {_ours(7, '4.7', 0)} "
     f"and {_ours(8, '4.7', 0)} against {_ours(1, '4.7', 0)} for", "readings-final-1.json"),
    ("docs/readings.md", "`move-first` takes table 4.6's distance from "
     "{candidates.1.tables.table4.6.distance:.2f} to {candidates.7.tables.table4.6.distance:.2f}",
     "readings-final-1.json"),
    ("docs/readings.md", "`rays r=0.5, unclamped` ({candidates.5.score:.3f}) and `rays\n  "
     "r=0.5, branch` ({candidates.4.score:.3f}); the next is `rays, branch, turn_order "
     "move-first` ({candidates.7.score:.3f})", "readings-final-1.json"),
    ("docs/readings.md", f"With `rays` r = 0.5 table 4.2 is {_u('4.2', 0)} / {_u('4.2', 1)} /"
     f"\n  {_u('4.2', 2)} successful robots", "readings-final-1.json"),
    ("docs/readings.md", f"table 4.4 (on-line, damaged) {_b('4.4', 0)} / {_b('4.4', 1)} / "
     f"{_b('4.4', 2)} with `branch` and {_u('4.4', 0)} / {_u('4.4', 1)} / {_u('4.4', 2)} with"
     "\n  `unclamped`", "readings-final-1.json"),
    ("docs/readings.md", f"table 4.5's corrected damaged robots {_b('4.5', 1)}\n  and "
     f"{_u('4.5', 1)} against 16", "readings-final-1.json"),
    ("docs/readings.md", f"{_u('4.7', 0)} /\n  {_u('4.7', 3)} / {_u('4.7', 6)} goals with "
     "r = 0.5", "readings-final-1.json"),
    ("docs/readings.md", "864 new runs, {provenance.core_seconds:,.0f}\ncore-seconds, "
     "{provenance.wall_seconds:,} s of wall time", "readings-final-3.json"),
    ("docs/readings.md", "(score {candidates.0.score:.3f}\n  against {candidates.1.score:.3f})",
     "readings-final-3.json"),
    ("docs/readings.md", f"table 4.2 {_f3(0, '4.2', 0, '.1f')} / {_f3(0, '4.2', 1, '.1f')} / "
     f"{_f3(0, '4.2', 2, '.1f')}\n  successful robots", "readings-final-3.json"),
    ("docs/readings.md", f"(on-line, damaged) {_f3(0, '4.4', 0, '.1f')} / "
     f"{_f3(0, '4.4', 1, '.1f')} / {_f3(0, '4.4', 2, '.1f')} with `unclamped`",
     "readings-final-3.json"),
    ("docs/readings.md", f"{_f3(0, '4.5', 0, '.1f')} and {_f3(0, '4.5', 1, '.1f')} against 27 "
     "and 16", "readings-final-3.json"),
    ("docs/readings.md", f"(15.3 against {_f3(1, '4.5', 1, '.1f')} of the thesis's 16)",
     "readings-final-3.json"),
    ("docs/readings.md", f"reaches {_f3(0, '4.7', 0, '.0f')} of 1,000\n  goals greedily",
     "readings-final-3.json"),
    ("docs/readings.md", f"times out {_f3(0, '4.8', 2, '.1f')} times in 1,000",
     "readings-final-3.json"),
    ("docs/reproduction.md", f"table 4.6's greedy robots reach {_ev('4.6', 'goal')}\n  of 1,000 "
     f"goals (thesis 991) and crash {_ev('4.6', 'crash')} times (thesis 5); table 4.8's crash "
     f"{_ev('4.8', 'crash')} times\n  (thesis 13), table 4.9's against the catcher at speed 1 "
     f"{_ev('4.9', 'crash')} times (thesis 37)", "chapter4-5.json"),
    ("docs/reproduction.md", f"reach {_ev('4.7', 'goal')} goals\n  of 1,000 in 100 steps (thesis "
     f"962) and time out {_ev('4.7', 'timeout')} times (thesis 23)", "chapter4-5.json"),
    ("docs/reproduction.md", f"standard Q {_t42('standard', 'successful.mean')} and Q(λ) "
     f"{_t42('q-lambda', 'successful.mean')} successful robots\n  of 36", "chapter4-5.json"),
    ("docs/reproduction.md", f"Modified Q\n  {_t42('modified', 'successful.mean')} against 28, "
     f"below it ([{_t42('modified', 'successful_interval.pi95.0')}, "
     f"{_t42('modified', 'successful_interval.pi95.1')}])", "chapter4-5.json"),
    ("docs/reproduction.md", f"({_t42('standard', 'updates_millions', '.2f')} / "
     f"{_t42('q-lambda', 'updates_millions', '.2f')} / "
     f"{_t42('modified', 'updates_millions', '.2f')} million\n  against 3.1 / 2.1 / 1.1), and "
     f"their trials are longer ({_t42('standard', 'trial_length')} / "
     f"{_t42('q-lambda', 'trial_length')} / {_t42('modified', 'trial_length')} steps against\n"
     "  45.9 / 36.1 / 30.5)", "chapter4-5.json"),
    ("docs/reproduction.md", f"standard {_f44('standard', '')} (thesis 0), Q(λ)\n  "
     f"{_f44('q-lambda', '')} against 14, just outside its interval "
     f"([{_f44('q-lambda', '_interval.pi95.0')}, {_f44('q-lambda', '_interval.pi95.1')}]); "
     f"Modified Q {_f44('modified', '')}", "chapter4-5.json"),
    ("README.md", f"table 4.2 has {_t42('standard', 'successful.mean')} / "
     f"{_t42('q-lambda', 'successful.mean')} / {_t42('modified', 'successful.mean')} successful "
     "robots", "chapter4-5.json"),
    ("README.md", f"the updates they take, {_t42('standard', 'updates_millions', '.2f')} / "
     f"{_t42('q-lambda', 'updates_millions', '.2f')} / "
     f"{_t42('modified', 'updates_millions', '.2f')} million", "chapter4-5.json"),
    ("README.md", f"the task, as §4.4.1 says: {_t44('standard', 'successful.mean')} / "
     f"{_t44('q-lambda', 'successful.mean')} / {_t44('modified', 'successful.mean')} successful "
     "robots against 7 / 9 / 11,", "chapter4-5.json"),
    ("README.md", f"corrected gradients {_t45('damaged', 'successful.mean')} against\n16.",
     "chapter4-5.json"),
    ("docs/reproduction.md", f"standard Q {_t44('standard', 'successful.mean')}, Q(λ) "
     f"{_t44('q-lambda', 'successful.mean')}\n  and Modified Q "
     f"{_t44('modified', 'successful.mean')} successful robots against the thesis's 7, 9 and "
     f"11, all three inside\n  the one-robot interval ("
     + ", ".join(f"[{_t44(g, 'successful_interval.pi95.0')}, "
                 f"{_t44(g, 'successful_interval.pi95.1')}]"
                 for g in ("standard", "q-lambda", "modified")) + ")", "chapter4-5.json"),
    ("docs/reproduction.md", "successful robots take more updates than on the normal sensor ("
     + " / ".join(_t44(g, "updates_millions", ".2f") for g in ("standard", "q-lambda"))
     + f" / {_t44('modified', 'updates_millions', '.2f')}\n  million against table 4.2's "
     + " / ".join(_t42(g, "updates_millions", ".2f") for g in ("standard", "q-lambda", "modified"))
     + ") and longer trials ("
     + " / ".join(_t44(g, "trial_length") for g in ("standard", "q-lambda", "modified"))
     + "\n  steps)", "chapter4-5.json"),
    ("docs/reproduction.md", f"with the damaged sensor {_t45('damaged', 'successful.mean')}\n  "
     f"successful robots, the thesis's 16 exactly, and inside its interval "
     f"([{_t45('damaged', 'successful_interval.pi95.0')}, "
     f"{_t45('damaged', 'successful_interval.pi95.1')}])", "chapter4-5.json"),
    ("docs/reproduction.md", f"with the normal sensor {_t45('normal', 'successful.mean')} against "
     f"27, just below its interval ([{_t45('normal', 'successful_interval.pi95.0')},\n  "
     f"{_t45('normal', 'successful_interval.pi95.1')}])", "chapter4-5.json"),
    ("README.md", f"reaches the goal in {_ev('4.6', 'goal')}\nof 1,000 new rooms greedily (mean "
     f"of 3 robots; thesis 991); the damaged one in {_ev('4.7', 'goal')}", "chapter4-5.json"),
    ("docs/reproduction.md", f"reach {_pol(6)}, {_pol(12)} and {_pol(18)} goals",
     "chapter4-5.json"),
    ("docs/reproduction.md", f"standard Q {_t41('standard', 'successful.mean')} and Q(λ) "
     f"{_t41('q-lambda', 'successful.mean')}\n  successful robots against the thesis's 22 "
     "and 24", "chapter4-5.json"),
    ("docs/reproduction.md", f"replay Modified Q {_t41('modified', 'successful.mean')} against"
     f"\n  26, inside its wide interval ([{_t41('modified', 'successful_interval.pi95.0')}, "
     f"{_t41('modified', 'successful_interval.pi95.1')}])", "chapter4-5.json"),
    ("docs/reproduction.md", "with γ = 1 ends at a mean payoff of "
     "{sets.fig4.15.summary.runs.1.mean_payoff.mean:.3f} and "
     "{sets.fig4.15.summary.runs.1.mean_steps.mean:.1f} steps per trial (no robot"
     "\n  successful) against γ = 0.99's "
     "{sets.fig4.15.summary.runs.0.mean_payoff.mean:.3f} and "
     "{sets.fig4.15.summary.runs.0.mean_steps.mean:.1f} (all 3)",
     "chapter4-5.json"),
    ("docs/reproduction.md", f"standard Q {_g('table4.3', 'standard', 'successful.mean')},\n  "
     f"Q(λ) {_g('table4.3', 'q-lambda', 'successful.mean')} and Modified Q "
     f"{_g('table4.3', 'modified', 'successful.mean')} successful robots against the thesis's "
     "0, 4 and 1", "chapter4-5.json"),
    ("README.md", f"cell's mean final payoff is {_f54('modified-q3')} for fixed-action Modified "
     f"Q, {_f54('q-ahc')} for Q-AHC and {_f54('ahc')}\nfor AHC", "chapter4-5.json"),
    ("docs/reproduction.md", f"final payoff is\n  {_f54('modified-q3')} for fixed-action "
     f"Modified Q (thesis about 0.95), {_f54('q-ahc')} for Q-AHC and {_f54('ahc')} for\n  AHC "
     "(thesis about 0.88)", "chapter4-5.json"),
    ("README.md", f"5.1 has {_t51('vector-ahc', 'successful.mean')} / "
     f"{_t51('separate-q-ahc', 'successful.mean')} / {_t51('combined-q-ahc', 'successful.mean')} / "
     f"{_t51('grouped-q-ahc', 'successful.mean')} successful robots", "chapter4-5.json"),
    ("docs/reproduction.md", f"vector AHC {_t51('vector-ahc', 'successful.mean')} successful "
     "robots\n  against the thesis's 3, inside its interval "
     f"([{_t51('vector-ahc', 'successful_interval.pi95.0')}, "
     f"{_t51('vector-ahc', 'successful_interval.pi95.1')}])", "chapter4-5.json"),
    ("docs/reproduction.md", f"Q-AHC {_t51('separate-q-ahc', 'successful.mean')} / "
     f"{_t51('combined-q-ahc', 'successful.mean')} / {_t51('grouped-q-ahc', 'successful.mean')} "
     "against 10 / 5 / 16", "chapter4-5.json"),
    ("README.md", "on the vector task the best remedied learner has "
     f"{_rg('spread', 'combined-q-ahc spread')} successful robots against\nchapter 4's Modified "
     f"Q's {_rg('spread', 'modified-q')} at the same seeds, though spreading the initial "
     f"actions\nlifts combined Q-AHC from {_rg('spread', 'combined-q-ahc')} to "
     f"{_rg('spread', 'combined-q-ahc spread')}", "chapter4-5.json"),
    ("docs/reproduction.md", "Steering\n  Q-AHC's best cell is "
     + " / ".join(_rc(r, "modified-q3", "best_payoff") for r in ("spread", "restart", "partition"))
     + f" (spread, restart, partition) against\n  Modified Q's "
     f"{_rc('spread', 'modified-q3', 'reference_best_payoff')}, and its mean over the 36 cells "
     + " / ".join(_rc(r, "modified-q3", "mean_payoff") for r in ("spread", "restart", "partition"))
     + f" against {_rc('spread', 'modified-q3', 'reference_mean_payoff')}", "chapter4-5.json"),
    ("docs/reproduction.md", f"has {_rg('spread', 'combined-q-ahc spread')} successful robots "
     f"against chapter\n  4's Modified Q's {_rg('spread', 'modified-q')} at the same seeds",
     "chapter4-5.json"),
    ("docs/reproduction.md", f"combined\n  Q-AHC {_rg('spread', 'combined-q-ahc spread')} "
     f"successful robots against {_rg('spread', 'combined-q-ahc')} without (above the plain "
     f"learner's count in\n  every seed), grouped {_rg('spread', 'grouped-q-ahc spread')} "
     f"against {_rg('spread', 'grouped-q-ahc')}, and steering Q-AHC's mean payoff "
     f"{_rc('spread', 'q-ahc', 'mean_payoff')} against\n  "
     f"{_rc('spread', 'q-ahc', 'reference_mean_payoff')}", "chapter4-5.json"),
    ("docs/reproduction.md", "helps combined Q-AHC as much as spreading "
     f"({_rg('partition', 'combined-q-ahc partition')} against "
     f"{_rg('partition', 'combined-q-ahc')})\n  but not grouped "
     f"({_rg('partition', 'grouped-q-ahc partition')} against "
     f"{_rg('partition', 'grouped-q-ahc')}, inside its wide interval)", "chapter4-5.json"),
    ("docs/reproduction.md", f"grouped {_rg('restart', 'grouped-q-ahc restart')} against "
     f"{_rg('restart', 'grouped-q-ahc')} without, combined\n  "
     f"{_rg('restart', 'combined-q-ahc restart')} against {_rg('restart', 'combined-q-ahc')}, "
     f"steering mean payoff {_rc('restart', 'q-ahc', 'mean_payoff')} against "
     f"{_rc('restart', 'q-ahc', 'reference_mean_payoff')}", "chapter4-5.json"),
    ("docs/reproduction.md", f"updates ({_t51('vector-ahc', 'updates_millions', '.2f')} / "
     f"{_t51('separate-q-ahc', 'updates_millions', '.2f')} / "
     f"{_t51('combined-q-ahc', 'updates_millions', '.2f')} / "
     f"{_t51('grouped-q-ahc', 'updates_millions', '.2f')} million", "chapter4-5.json"),
]  # fmt: skip


def _gd(env: str, what: str, fmt: str, seed: int = 0) -> str:  # `train gym` with nothing given
    return f"{{rows.[env={env}].seeds.{seed}.{what}:{fmt}}}"


def _zoo(env: str, algo: str) -> str:  # rl-baselines3-zoo's published mean return
    return f"{{rl_zoo.rows.[env={env}][algo={algo}].mean_return:−.3f}}"


_MCC, _MC, _AB, _PD = "MountainCarContinuous-v0", "MountainCar-v0", "Acrobot-v1", "Pendulum-v1"
# (a format starting with "−" writes a negative number with the minus sign, as the prose)
CLAIMS += [
    ("README.md", f"AHC over tiles, greedy {_gd(_MCC, 'greedy', '.2f')}, above every zoo "
     f"agent (SAC\n  {_zoo(_MCC, 'sac')} after 50k steps, TD3 {_zoo(_MCC, 'td3')}, A2C "
     f"{_zoo(_MCC, 'a2c')}, PPO {_zoo(_MCC, 'ppo')}), solved after "
     f"{_gd(_MCC, 'solved_after_steps', ',')} steps.", "gym-defaults.json"),
    ("README.md", f"SARSA(λ) over tiles, {_gd(_MC, 'greedy', '−.2f')}, above DQN's "
     f"{_zoo(_MC, 'dqn')} (120k steps) and\n  PPO's {_zoo(_MC, 'ppo')}, solved after "
     f"{_gd(_MC, 'solved_after_steps', ',')} steps.", "gym-defaults.json"),
    ("README.md", f"AHC over tiles, {_gd(_PD, 'greedy', '−.2f')}, level with SAC's "
     f"{_zoo(_PD, 'sac')}, above PPO's\n  {_zoo(_PD, 'ppo')}, below TD3's {_zoo(_PD, 'td3')}, "
     f"but after {_gd(_PD, 'steps', ',')} steps", "gym-defaults.json"),
    ("README.md", f"*CartPole-v1*: {_gd('CartPole-v1', 'greedy', '.0f')}, as every zoo agent, "
     f"but solved after {_gd('CartPole-v1', 'solved_after_steps', ',')} steps",
     "gym-defaults.json"),
    ("README.md", f"*Acrobot-v1*: {_gd(_AB, 'greedy', '−.2f')} on seed 0, above DQN's "
     f"{_zoo(_AB, 'dqn')} and below PPO's {_zoo(_AB, 'ppo')}; seeds 1\n  and 2 "
     f"({_gd(_AB, 'greedy', '−.2f', 1)}, {_gd(_AB, 'greedy', '−.2f', 2)}) are below both.",
     "gym-defaults.json"),
    ("README.md", f"*Taxi-v4*: {_gd('Taxi-v4', 'greedy', '.2f')}, its optimum "
     "{taxi_optimum:.2f} (value iteration", "gym-defaults.json"),
]  # fmt: skip


def _render(template: str, summary: dict) -> str:
    def field(m: re.Match) -> str:
        path, _, fmt = m[1].partition(":")
        if fmt.startswith("−"):  # the prose's minus sign
            return format(_get(summary, path), fmt[1:]).replace("-", "−")
        return format(_get(summary, path), fmt)

    return re.sub(r"\{([^{}]+)\}", field, template)


@pytest.mark.parametrize(("page", "template", "summary"), CLAIMS,
                         ids=[f"{p}:{i}" for i, (p, _, _) in enumerate(CLAIMS)])  # fmt: skip
def test_a_number_in_prose_is_the_summarys(page, template, summary):
    text = _render(template, _load(summary))
    assert text in _page(page), f"{page} should say: {text!r}"


def test_claims_pick_what_they_name():
    """The paths point where the prose says: row 7 of the gym summary is Acrobot's
    watkins-tiles, reading 4 of the screen is rays r = 0.5."""
    gym = _load("gym-classic.json")
    assert (gym["rows"][7]["env"], gym["rows"][7]["learner"]) == ("Acrobot-v1", "watkins-tiles")
    assert [gym["rows"][k]["env"] for k in (3, 4)] == ["MountainCar-v0"] * 2
    final = _load("readings-final-1.json")
    assert [final["candidates"][k]["candidate"] for k in (1, 4, 5, 6, 7, 8)] == [
        "rays, branch", "rays r=0.5, branch", "rays r=0.5, unclamped",
        "rays, branch, centres literal", "rays, branch, turn_order move-first",
        "rays, branch, turn_order move-first, centres literal"]  # fmt: skip
    terms = final["candidates"][5]["tables"]
    assert [terms["table4.5"]["terms"][1]["what"], terms["table4.7"]["terms"][3]["what"]] == [
        "damaged successful", "100 steps, T 0.01: goal"]  # fmt: skip
    screen = _load("readings-screen.json")
    names = [r["reading"] for r in screen["readings"]]
    assert names[4] == "rays r=0.5" and names[3] == "rays r=0.75"
    assert (names[1], names[8], names[5], names[7]) == (
        "moving-rays",
        "centres literal",
        "move-first",
        "gradient after",
    )


def test_the_results_script_renders_every_table_it_names():
    mod = _script()
    assert set(mod.TABLES) == {"grid", "after-updates", "evaluations", "damaged-policy",
                               "remedies", "costs"}  # fmt: skip


def test_the_remedies_table_puts_each_remedy_beside_its_learner_and_modified_q():
    """A remedy's row: steering Q-AHC's best / mean payoff with it, without it (the
    comparison against plain Q-AHC's reference side) and Modified Q's (3 actions); grouped
    and combined Q-AHC's successful robots with the interval, without it, and chapter 4's
    Modified Q; the remedies not in the summary are named."""
    mod = _script()

    def grp(name, mean, lo=None, hi=None):
        iv = {"pi95": [lo, hi]} if lo is not None else None
        return {"group": name, "successful": {"mean": mean}, "successful_interval": iv}

    def cmp(g, ref, best, mean, rbest, rmean):
        return {"group": g, "reference": ref, "best_payoff": best, "mean_payoff": mean,
                "reference_best_payoff": rbest, "reference_mean_payoff": rmean}  # fmt: skip

    summ = {
        "groups": [grp("grouped-q-ahc partition", 19.0, 17.0, 21.0), grp("grouped-q-ahc", 18.0),
                   grp("combined-q-ahc partition", 21.5, 20.0, 23.0), grp("combined-q-ahc", 15.0),
                   grp("modified-q", 26.0)],
        "comparisons": [cmp("q-ahc partition", "modified-q3", 0.951, 0.8, 0.962, 0.86),
                        cmp("q-ahc partition", "q-ahc", 0.951, 0.8, 0.949, 0.7)],
    }  # fmt: skip
    res = {"sets": {"rem5.partition": {"runs": 3, "summary": summ}}}
    rows = mod.remedies_table(res).splitlines()
    assert rows[2] == ("| partition | 3 | 0.951 / 0.800 | 0.949 / 0.700 | 0.962 / 0.860 | "
                       "19.0 [17.0, 21.0] | 18.0 | 21.5 [20.0, 23.0] | 15.0 | 26.0 |")  # fmt: skip
    assert rows[-1] == ("Not yet in the summary: rem5.spread (3 robots per cell), rem5.restart "
                        "(3 robots per cell).")  # fmt: skip


def test_collect_makes_the_sets_named_and_keeps_the_others(monkeypatch):
    """``collect --only`` remakes the sets it names, keeps an earlier summary's others (in
    the order of SETS), stamps each set with its own date and machine, and refuses an
    unknown set or a summary of other readings."""
    mod = _script()
    made = []
    monkeypatch.setattr(mod, "_report", lambda eid, k, store, r: made.append(eid) or {"id": eid})
    monkeypatch.setattr(mod, "_costs", lambda eid, k, store, r: {"runs": k})
    monkeypatch.setattr(mod, "_machine", lambda: "here")
    first = mod.collect("s.db", ["--crash", "rays"], only=["table4.4"])
    assert list(first["sets"]) == ["table4.4"] and made == ["table4.4"]
    old = {**first["sets"]["table4.4"], "machine": "elsewhere"}
    first["sets"]["table4.4"] = old
    both = mod.collect("s.db", ["--crash", "rays"], only=["table5.1", "table4.2"], into=first)
    assert list(both["sets"]) == ["table4.2", "table4.4", "table5.1"]
    assert both["sets"]["table4.4"] is old and both["sets"]["table4.2"]["machine"] == "here"
    assert both["sets"]["table5.1"]["runs"] == mod.SETS["table5.1"]
    with pytest.raises(SystemExit, match="readings"):
        mod.collect("s.db", [], only=["table4.2"], into=both)
    with pytest.raises(SystemExit, match="table9.9"):
        mod.collect("s.db", [], only=["table9.9"])


def test_a_partial_summary_names_the_sets_it_lacks():
    """A summary made set by set renders what it has and names every set it lacks with its
    robots per cell (never a table that looks complete)."""
    mod = _script()
    group = {"group": "modified", "successful_per_seed": [1, 2], "successful": {"mean": 1.5},
             "successful_interval": {"pi95": [0.0, 4.0], "thesis_inside": True},
             "thesis": {"successful": 28}}  # fmt: skip
    res = {"sets": {"table4.2": {"runs": 10, "summary": {"groups": [group]}}}}
    grid = mod.grid_table(res)
    assert "| table4.2 | modified | 10 | 1, 2 | 1.5 | [0.0, 4.0] | 28 | in | – |" in grid
    tail = grid.splitlines()[-1]
    assert tail.startswith("Not yet in the summary: table4.1 (3 robots per cell), table4.3")
    assert "table4.2" not in tail and "table5.1 (10 robots per cell)" in tail
    assert mod.after_updates_table(res) == "Not yet in the summary: fig4.4 (10 robots per cell)."
    evals = mod.evaluation_table(res).splitlines()
    assert len(evals) == 4 and evals[-1].endswith(
        "table4.8 (3 robots per cell), table4.9 (3 robots per cell)."
    )


def test_the_chapter_4_5_tables_are_the_summarys():
    """docs/reproduction.md holds every block ``results.py tables`` makes from the committed
    chapter 4-5 summary, character for character, between its markers."""
    mod = _script()
    res = _load("chapter4-5.json")
    page = _page("docs/reproduction.md")
    for name, fn in mod.TABLES.items():
        block = f"<!-- results:{name} -->\n{fn(res)}\n<!-- /results -->"
        assert block in page, f"docs/reproduction.md lacks the {name} block of the summary"
    assert res["readings"] == "--crash rays --crash-radius 0.5 --angle-coding unclamped"


def test_chapter_4_5_claims_pick_what_they_name():
    """Row 0 of an evaluation is 100 steps greedy (table 4.9's: the catcher at speed 1);
    fig. 4.10's policy rows 6, 12, 18 are the damaged robots 0-2 over every state."""
    sets = _load("chapter4-5.json")["sets"]
    for t in ("table4.6", "table4.7"):
        row = sets[t]["summary"]["rows"][0]
        assert (row["max_steps"], row["T"]) == (100, 0.0)
    assert sets["table4.9"]["summary"]["rows"][0]["target_speed"] == 1.0
    pol = sets["fig4.10"]["summary"]["policy_by_angle"]
    picked = [(pol[k]["controller"], pol[k]["robot"], pol[k]["readings"], pol[k]["goal_side"])
              for k in (6, 12, 18)]  # fmt: skip
    assert picked == [("damaged", r, "all", "any") for r in range(3)]


def test_splice_replaces_each_block_and_refuses_a_page_without_one():
    mod = _script()
    res = {"sets": {}}
    blocks = "\n\n".join(f"<!-- results:{n} -->\nold\n<!-- /results -->" for n in mod.TABLES)
    page = mod.splice(res, "intro\n\n" + blocks + "\n\nend\n")
    assert "old" not in page and page.startswith("intro\n\n") and page.endswith("\n\nend\n")
    assert mod.tables(res) in page
    with pytest.raises(SystemExit, match="results:costs"):
        mod.splice(res, blocks.replace("results:costs", "results:other"))


def test_fig_5_4_has_no_successful_robot_and_the_thesis_s_order():
    """docs/reproduction.md: no fig. 5.4 robot passes 0.98; Modified Q > Q-AHC > AHC."""
    groups = {
        g["group"]: g for g in _load("chapter4-5.json")["sets"]["fig5.4"]["summary"]["groups"]
    }
    assert all(g["successful_per_seed"] == [0, 0, 0] for g in groups.values())
    best = {k: g["best_payoff"] for k, g in groups.items()}
    assert best["modified-q3"] > best["q-ahc"] > best["ahc"]


def test_fig_4_15_counts_the_docs_give():
    """docs/reproduction.md: no gamma = 1 robot successful, all 3 of gamma = 0.99's."""
    runs = {r["label"]: r for r in _load("chapter4-5.json")["sets"]["fig4.15"]["summary"]["runs"]}
    assert (runs["gamma=1"]["successful"], runs["gamma=0.99"]["successful"]) == (0, 3)
    assert runs["gamma=0.99"]["runs"] == runs["gamma=1"]["runs"] == 3
    # the claims read runs.0 as gamma = 0.99 and runs.1 as gamma = 1
    assert list(runs) == ["gamma=0.99", "gamma=1"]


def test_table_4_3_is_inside_as_the_docs_say():
    """docs/reproduction.md: every table 4.3 count inside, Modified Q 1 in each seed."""
    groups = {
        g["group"]: g for g in _load("chapter4-5.json")["sets"]["table4.3"]["summary"]["groups"]
    }
    for g in groups.values():
        lo, hi = g["successful_interval"]["pi95"]
        assert lo <= g["thesis"]["successful"] <= hi, g["group"]
    assert groups["modified"]["successful_per_seed"] == [1, 1, 1]


def test_table_4_1_says_what_the_docs_say():
    """docs/reproduction.md: standard and Q(lambda) above their intervals, Q(lambda)'s three
    counts equal, Modified Q inside and the fewest."""
    groups = {
        g["group"]: g for g in _load("chapter4-5.json")["sets"]["table4.1"]["summary"]["groups"]
    }
    for name in ("standard", "q-lambda"):
        g = groups[name]
        assert g["successful_interval"]["pi95"][0] > g["thesis"]["successful"], name
    assert len(set(groups["q-lambda"]["successful_per_seed"])) == 1
    m = groups["modified"]
    lo, hi = m["successful_interval"]["pi95"]
    assert lo <= m["thesis"]["successful"] <= hi
    assert min(groups, key=lambda k: groups[k]["successful"]["mean"]) == "modified"


def test_table_5_1_keeps_the_order_the_docs_say():
    """docs/reproduction.md: table 5.1's four learners in the thesis's order (grouped,
    separate, combined, vector AHC), every Q-AHC count above its thesis count's interval."""
    groups = {
        g["group"]: g for g in _load("chapter4-5.json")["sets"]["table5.1"]["summary"]["groups"]
    }
    order = sorted(groups, key=lambda k: -groups[k]["successful"]["mean"])
    assert order == ["grouped-q-ahc", "separate-q-ahc", "combined-q-ahc", "vector-ahc"]
    for name in ("separate-q-ahc", "combined-q-ahc", "grouped-q-ahc"):
        g = groups[name]
        assert g["successful_interval"]["pi95"][0] > g["thesis"]["successful"], name


def test_table_4_4_is_inside_and_in_the_thesis_s_order_as_the_docs_say():
    """README and docs/reproduction.md: every table 4.4 count inside its interval, standard
    < Q(lambda) < Modified Q as in the thesis, and more updates than table 4.2's robots."""
    sets = _load("chapter4-5.json")["sets"]
    groups = {g["group"]: g for g in sets["table4.4"]["summary"]["groups"]}
    assert sets["table4.4"]["runs"] == 10
    for g in groups.values():
        lo, hi = g["successful_interval"]["pi95"]
        assert lo <= g["thesis"]["successful"] <= hi, g["group"]
    means = [groups[k]["successful"]["mean"] for k in ("standard", "q-lambda", "modified")]
    assert means == sorted(means) and len(set(means)) == 3
    normal = {g["group"]: g for g in sets["table4.2"]["summary"]["groups"]}
    for k, g in groups.items():
        assert g["updates_millions"] > normal[k]["updates_millions"], k


def test_no_remedy_reaches_the_fixed_action_set_as_the_docs_say():
    """README and docs/reproduction.md: every remedied learner below Modified Q (steering:
    best cell and mean payoff; vector: successful robots); spread's combined Q-AHC above the
    plain one in every seed; restart's counts within 1.5 robots of the plain learner's."""
    sets = _load("chapter4-5.json")["sets"]
    for name in ("spread", "restart", "partition"):
        summ = sets[f"rem5.{name}"]["summary"]
        assert sets[f"rem5.{name}"]["runs"] == 3
        groups = {g["group"]: g for g in summ["groups"]}
        comp = {(c["group"], c["reference"]): c for c in summ["comparisons"]}
        steer = comp[(f"q-ahc {name}", "modified-q3")]
        assert steer["best_payoff"] < steer["reference_best_payoff"], name
        assert steer["mean_payoff"] < steer["reference_mean_payoff"], name
        for learner in ("grouped-q-ahc", "combined-q-ahc"):
            mine = groups[f"{learner} {name}"]["successful"]["mean"]
            assert mine < groups["modified-q"]["successful"]["mean"], (name, learner)
            if name == "restart":
                assert abs(mine - groups[learner]["successful"]["mean"]) <= 1.5, learner
    spread = {g["group"]: g for g in sets["rem5.spread"]["summary"]["groups"]}
    with_it = spread["combined-q-ahc spread"]["successful_per_seed"]
    without = spread["combined-q-ahc"]["successful_per_seed"]
    assert all(a > b for a, b in zip(with_it, without, strict=True))


def test_the_readme_s_gym_output_and_table_are_the_summarys():
    """The README's `sarsalab train gym CartPole-v1` output is the one the summary kept, and
    its table of the defaults on every environment is the script's table of the summary;
    each row's greedy numbers meet what the README says of them."""
    spec = importlib.util.spec_from_file_location("gd", ROOT / "docs/scripts/gym_defaults.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    summary = _load("gym-defaults.json")
    readme = _page("README.md")
    assert "```sh\nsarsalab train gym CartPole-v1\n```\n\n```text\n" + summary["shown"][
        "text"] in readme  # fmt: skip
    assert mod.table(summary) in readme
    assert [r["env"] for r in summary["rows"]] == list(mod.ENVS)
    assert [z["env"] for z in summary["rl_zoo"]["rows"]] == [
        env for env, algos in mod.RL_ZOO.items() for _ in algos]  # fmt: skip


def test_the_mlp_probe_s_table_and_claims_are_its_summarys():
    """docs/gym_classic.md's probe of a 2026 network: its table is the script's table of
    the summary, and what the prose says of it holds there."""
    spec = importlib.util.spec_from_file_location("probe", ROOT / "docs/scripts/mlp_probe.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    summary = _load("mlp-probe.json")
    page = _page("docs/gym_classic.md")
    assert mod.table(summary) in page
    rows = {r["config"]: r for r in summary["rows"]}

    def solved(row):
        return sum(s["solved_after_steps"] is not None for s in row["seeds"])

    pick = summary["rows"][-1]
    assert pick["config"].startswith("search's pick") and solved(pick) == len(pick["seeds"]) == 10
    name = pick["config"].split(": ", 1)[1]
    assert f"the search's pick, {name}, solved every seed" in " ".join(page.split())
    search = summary["search"]
    assert len(search["seeds"]) == 6 and list(search["pick"]) == [
        pick["hidden"], pick["eta"], pick["lam"], pick["epsilon"], True, True, 0.0]  # fmt: skip
    assert max(r["solved"] for r in search["rows"] if r["config"][2] == 0.9) == 4
    assert solved(rows["tanh-16-sigmoid-out eps 0.05"]) == 0
    optimistic = rows["tanh-16-linear eps 0, optimistic"]["seeds"]
    assert sum(s["solved_after_steps"] is not None for s in optimistic) == 1
    assert all(s["last_100_mean"] < 12 for s in optimistic if s["solved_after_steps"] is None)
