"""One self-contained HTML page for the whole reproduction (issue 14 §1).

``sarsalab report all --html`` (or ``report EXPERIMENT --html``) writes one file that opens
from disk with no network: every figure inline as a ``data:`` URI, a little inline CSS, no
script, no external resource.  The command line gathers, per experiment, what ``sarsalab
report`` makes of the store's set of runs (the summary, its text table and the files
``write_report`` wrote) into an :class:`Entry`; this module turns the entries into the
page:

- an index of every experiment, chapter by chapter, each linked to its section and marked
  reported or missing;
- per reported experiment: the thesis's (or the book's) statement, the thesis's numbers
  beside ours (:func:`comparisons`: ours, our spread, our 95 % prediction interval for one
  run where the store has several seeds, the thesis's number, the difference ours - thesis,
  coloured by whether the thesis's number lies inside that interval), our numbers as HTML
  tables (the entry's ``tables``, which its family's report module makes:
  ``html_tables``, :mod:`sarsalab.report.tables`), the figures, the text ``sarsalab
  report`` prints, and the provenance: the ``sarsalab run`` command that makes exactly this
  set of runs, the ``report`` command, the number of runs, their summed wall time and when
  they were stored;
- per missing experiment: the command that would make it;
- page-wide: the store, the versions of the program that wrote the page, the machine, when
  it was written.

It reads only what it is given (nothing here opens the store; the chapters' headings and
each summary's tables come from the caller, :mod:`sarsalab.chapters`' registry), and imports
only downwards: ``io``, ``report.tables`` and the standard library.
"""

from __future__ import annotations

import base64
import html
import os
import platform
import re
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from sarsalab.io import atomic_write_text
from sarsalab.report.tables import Table, num

__all__ = [
    "THESIS_FIRST_TRIAL",
    "Entry",
    "Table",
    "anchor",
    "build_page",
    "comparisons",
    "page_meta",
    "page_summary",
    "write_page",
]

#: the thesis's only numbers for chapter 2's curves (appendix A.1, quoted in figs 2.1 and
#: 2.4's statements): the first trial of the methods other than RTDP, ``(steps, in words)``
THESIS_FIRST_TRIAL = {
    "fig2.1": (1200, "over 1,200"),
    "fig2.4": (50_000, "of the order of 50,000"),
}


@dataclass
class Entry:
    """One experiment on the page: reported (``summary`` is set) or missing (``todo`` are
    the ``sarsalab run`` commands that would make it, ``missing`` says why)."""

    id: str
    group: str
    title: str
    summary: dict | None = None
    text: str | None = None  # format_table(summary): what `sarsalab report` prints
    files: list[Path] = field(default_factory=list)
    options: str | None = None  # the scale options of the reported set (set_options)
    made_by: str | None = None  # the `sarsalab run` command of exactly this set
    report_command: str | None = None
    cost: dict | None = None  # ResultStore.run_times of the set's runs
    why: str | None = None  # how the set was chosen, when the store holds several
    other_sets: list[str] = field(default_factory=list)  # `report` commands of the others
    missing: str | None = None
    #: ``{"command", "what"}``: the `sarsalab run` commands that would make it
    todo: list[dict] = field(default_factory=list)
    #: our numbers as tables: the ``html_tables(summary)`` of the report module of its
    #: experiment's family (:mod:`sarsalab.report.tables`)
    tables: list[Table] = field(default_factory=list)
    #: ``(label, text)`` heading its numbers: the ``statement(summary)`` of the same module
    #: (the thesis's words, the book's figure, or how the runs were made)
    statement: tuple[str, str] | None = None

    @property
    def reported(self) -> bool:
        return self.summary is not None

    @property
    def figures(self) -> list[Path]:
        return [Path(f) for f in self.files if str(f).endswith(".png")]


def anchor(eid: str) -> str:
    """The element id of an experiment's section (ids like ``fig2.3`` hold a dot)."""
    return "exp-" + re.sub(r"[^A-Za-z0-9_-]", "-", eid)


# --------------------------------------------------------------------------------------------
# the thesis beside ours


def _mean_sd(ms) -> tuple[float | None, float | None]:
    if isinstance(ms, dict):
        return ms.get("mean"), ms.get("sd")
    return ms, None


def _row(what, ours, thesis, fmt, *, sd=None, iv=None, thesis_text=None, k=1) -> dict:
    """One comparison: ``ours`` (mean over ``k`` seeds, ``sd`` over them), ``iv`` an
    :func:`~sarsalab.report.intervals.interval` (its ``pi95`` and ``thesis_inside``)."""
    pi = iv.get("pi95") if iv else None
    inside = iv.get("thesis_inside") if iv else None
    delta = None if ours is None or thesis is None else float(ours) - float(thesis)
    ratio = None if ours is None or not thesis else float(ours) / float(thesis)
    return {
        "what": what,
        "ours": ours,
        "sd": sd,
        "seeds": k,
        "interval": pi,
        "thesis": thesis,
        "thesis_text": thesis_text,
        "delta": delta,
        "ratio": ratio,
        "inside": inside,
        "format": fmt,
    }


def comparisons(summ: dict) -> list[dict]:
    """The thesis's numbers beside ours, from a report summary (chapters 2, 4 and 5): one
    dict per number, ``what``, ``ours`` (a mean over seeds), ``sd``, ``seeds``,
    ``interval`` (our 95 % prediction interval for one run, or None), ``thesis``,
    ``thesis_text`` (the thesis's words where its number is a bound), ``delta`` (ours -
    thesis), ``ratio`` (ours / thesis), ``inside`` (the thesis's number within the
    interval; None without one) and ``format`` (how to print the numbers).  Empty where the
    summary has no number of the thesis (the book's figures, gym-classic)."""
    out: list[dict] = []
    k = (summ.get("scale") or {}).get("robots_per_cell", 1)
    if "floor" in summ and summ.get("experiment") in THESIS_FIRST_TRIAL:  # chapter 2
        steps, words = THESIS_FIRST_TRIAL[summ["experiment"]]
        for c in summ["curves"]:
            if c["rule"] == "rtdp":
                continue
            out.append(_row(f"{c['label']}: first trial (steps)", c["first_trial_mean"],
                            steps, ".0f", sd=c["first_trial_sd"], thesis_text=words,
                            k=c["runs"]))  # fmt: skip
    for g in summ.get("groups", ()):  # robot grids (chapters 4 and 5)
        th = g.get("thesis") or {}
        name = g["group"]
        if th.get("successful") is not None:
            m, sd = _mean_sd(g["successful"])
            out.append(_row(f"{name}: successful robots (of 36)", m, th["successful"], ".1f",
                            sd=sd, iv=g.get("successful_interval"), k=k))  # fmt: skip
        for key, what, fmt in (("updates_millions", "updates (millions)", ".2f"),
                               ("trial_length", "trial length (steps)", ".1f")):  # fmt: skip
            if th.get(key) is not None:
                out.append(_row(f"{name}: {what}", g.get(key), th[key], fmt, k=k))
        if g.get("thesis_above_095_after_updates") is not None:
            m, sd = _mean_sd(g.get("above_095_after_updates"))
            out.append(_row(f"{name}: robots above 0.95 after {summ['after_updates']:,} updates",
                            m, g["thesis_above_095_after_updates"], ".1f", sd=sd,
                            iv=g.get("above_095_after_updates_interval"), k=k))  # fmt: skip
        if g.get("thesis_best_payoff") is not None:
            out.append(_row(f"{name}: best cell's mean payoff", g.get("best_payoff"),
                            g["thesis_best_payoff"], ".3f", thesis_text=
                            f"about {g['thesis_best_payoff']:.2f}", k=k))  # fmt: skip
    if summ.get("kind") == "evaluation" and "catcher" in summ:  # tables 4.6-4.9
        goal = "caught" if summ["catcher"] else "goal"
        for r in summ["rows"]:
            th = r.get("thesis")
            if not th:
                continue
            where = (f"target speed {r['target_speed']:g}" if summ["catcher"]
                     else f"{r['max_steps']} steps, T {r['T']:g}")  # fmt: skip
            ivs = r.get("intervals") or {}
            for n, fmt in (("payoff", ".3f"), ("goal", ".1f"), ("crash", ".1f"),
                           ("timeout", ".1f")):  # fmt: skip
                if th.get(n) is None:
                    continue
                m, sd = _mean_sd(r[n])
                label = goal if n == "goal" else n
                unit = "" if n == "payoff" else f" (of {summ['n_rooms']:,})"
                out.append(_row(f"{where}: {label}{unit}", m, th[n], fmt, sd=sd, iv=ivs.get(n),
                                k=k))  # fmt: skip
    return out


# --------------------------------------------------------------------------------------------
# the page


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _versions() -> dict[str, str | None]:
    """sarsalab's version and those of the packages it depends on (its metadata's
    requirements, extras left out), as installed.  (The names come from the metadata, not
    from this file: a source file naming the kernels' compiler is part of the hash that
    names their cache, ``_cache.py``, and editing it would recompile every kernel.)"""
    from importlib import metadata

    import sarsalab

    out: dict[str, str | None] = {"sarsalab": sarsalab.__version__,
                                  "python": platform.python_version()}  # fmt: skip
    try:
        reqs = metadata.requires("sarsalab") or []
    except metadata.PackageNotFoundError:  # run from a source tree that was never installed
        reqs = []
    for r in reqs:
        if "extra ==" in r:
            continue
        name = re.split(r"[\s<>=!~;\[(]", r, maxsplit=1)[0]
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def page_meta(store: str | os.PathLike[str], command: Sequence[str] | str) -> dict:
    """What the page says about itself: the store, the command, the versions of the
    program writing it (:func:`_versions`), the machine and the time (UTC)."""
    return {
        "store": str(Path(store).resolve()),
        "command": command if isinstance(command, str) else " ".join(command),
        "written": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC"),
        "versions": _versions(),
        "machine": {
            "platform": platform.platform(),
            "cpu": _cpu_model(),
            "cpus": os.cpu_count(),
            "python_implementation": f"{platform.python_implementation()} ({sys.executable})",
        },
    }


_CSS = """
:root { --fg: #1b1b1b; --muted: #6b6b6b; --rule: #d6d6d6; --in: #dcefdc; --out: #f7d4d4;
        --head: #f1f1f1; --link: #0b5cad; }
* { box-sizing: border-box; }
body { font: 15px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, Arial, sans-serif;
       color: var(--fg); margin: 0; background: #fff; }
main { max-width: 1180px; margin: 0 auto; padding: 1.2rem 1.5rem 4rem; }
h1 { font-size: 1.6rem; margin: .2rem 0 .4rem; }
h2 { font-size: 1.3rem; margin: 2.4rem 0 .6rem; padding-top: .6rem;
     border-top: 3px solid var(--fg); }
h3 { font-size: 1.12rem; margin: 2rem 0 .4rem; padding-top: .5rem;
     border-top: 1px solid var(--rule); }
h4 { font-size: .98rem; margin: 1.1rem 0 .3rem; }
a { color: var(--link); }
code, pre { font: 13px/1.4 ui-monospace, "DejaVu Sans Mono", Menlo, Consolas, monospace; }
pre { background: #f7f7f7; border: 1px solid var(--rule); padding: .6rem; overflow-x: auto; }
code.cmd { background: #f3f3f3; padding: .05rem .3rem; border-radius: 3px;
           white-space: pre-wrap; overflow-wrap: break-word; }
.muted { color: var(--muted); }
.lead { color: var(--muted); margin: 0 0 1rem; }
table { border-collapse: collapse; margin: .4rem 0 .3rem; font-size: 13.5px; }
th, td { border: 1px solid var(--rule); padding: .18rem .45rem; text-align: right;
         vertical-align: top; white-space: nowrap; }
td.text { white-space: normal; min-width: 14rem; text-align: left; }
th { background: var(--head); font-weight: 600; }
td:first-child, th:first-child { text-align: left; }
td.in { background: var(--in); }
td.out { background: var(--out); font-weight: 600; }
td.muted { color: var(--muted); }
.wrap { overflow-x: auto; }
.note { color: var(--muted); font-size: 13px; margin: .1rem 0 .8rem; max-width: 70rem; }
.thesis { border-left: 4px solid #b7b7b7; padding: .2rem .8rem; margin: .5rem 0;
          background: #fafafa; }
.missing { border-left: 4px solid #d9a400; background: #fffaf0; padding: .4rem .8rem; }
nav.index { columns: 2 28rem; column-gap: 2rem; }
nav.index section { break-inside: avoid; margin-bottom: .8rem; }
nav.index ul { margin: .2rem 0; padding-left: 1.1rem; }
nav.index li.missing-item a { color: var(--muted); }
.tag { font-size: 11.5px; border-radius: 3px; padding: 0 .3rem; margin-left: .3rem; }
.tag.ok { background: var(--in); }
.tag.no { background: #f3e3b5; }
figure { margin: .8rem 0 1.2rem; }
figure img { max-width: 100%; height: auto; border: 1px solid var(--rule); }
figcaption { font-size: 12.5px; color: var(--muted); }
dl.prov { display: grid; grid-template-columns: max-content 1fr; gap: .15rem 1rem;
          margin: .4rem 0; font-size: 13.5px; }
dl.prov dt { color: var(--muted); }
dl.prov dd { margin: 0; }
details summary { cursor: pointer; color: var(--link); }
"""


def _e(text) -> str:
    return html.escape(str(text), quote=True)


def _cell(c, tag: str = "td") -> str:
    if isinstance(c, tuple):
        text, cls = c
        return f'<{tag} class="{_e(cls)}">{_e(text)}</{tag}>'
    return f"<{tag}>{_e(c)}</{tag}>"


def _table_html(t: Table) -> str:
    head = "".join(_cell(h, "th") for h in t.head)
    body = "".join("<tr>" + "".join(_cell(c) for c in row) + "</tr>" for row in t.rows)
    note = f'<p class="note">{_e(t.note)}</p>' if t.note else ""
    return (f"<h4>{_e(t.caption)}</h4><div class=\"wrap\"><table><thead><tr>{head}</tr>"
            f"</thead><tbody>{body}</tbody></table></div>{note}")  # fmt: skip


def _comparison_table(rows: list[dict]) -> str:
    body = []
    for r in rows:
        fmt = r["format"]
        ours = num(r["ours"], "," + fmt)
        if r["sd"] is not None and r["seeds"] > 1:
            ours += f" ± {num(r['sd'], ',' + fmt)}"
        iv = r["interval"]
        cls = {True: "in", False: "out", None: ""}[r["inside"]]
        delta = "–" if r["delta"] is None else f"{r['delta']:+,{fmt}}"
        ratio = "–" if r["ratio"] is None else f"×{r['ratio']:.2f}"
        thesis = r["thesis_text"] or num(r["thesis"], "g")
        mark = {True: " (inside)", False: " (outside)", None: ""}[r["inside"]]
        body.append(
            "<tr>" + _cell(r["what"]) + _cell(ours)
            + _cell(f"[{iv[0]:,{fmt}}, {iv[1]:,{fmt}}]" if iv else "–")
            + _cell(thesis) + (_cell((delta + mark, cls)) if cls else _cell(delta))
            + _cell(ratio) + "</tr>"
        )  # fmt: skip
    head = "".join(_cell(h, "th") for h in
                   ("", "ours", "our 95 % interval, one run", "thesis", "Δ = ours − thesis",
                    "ours / thesis"))  # fmt: skip
    return (
        '<h4>The thesis beside ours</h4><div class="wrap"><table class="cmp"><thead><tr>'
        f"{head}</tr></thead><tbody>{''.join(body)}</tbody></table></div>"
        '<p class="note">ours: the mean over the seeds (± sd) where the store has several. '
        "The interval is our 95 % prediction interval for a single run (the thesis ran one "
        "robot per cell): Δ is green when the thesis's number lies inside it, red when "
        "outside, and uncoloured where there is no interval (one seed, or not a count).</p>"
    )


def _figure_html(path: Path, eid: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return (f'<figure><img src="data:image/png;base64,{data}" alt="{_e(eid)}: {_e(path.name)}"'
            f'><figcaption>{_e(path.name)}</figcaption></figure>')  # fmt: skip


def _duration(seconds: float) -> str:
    if seconds < 60:
        return f"{seconds:.1f} s"
    if seconds < 3600:
        return f"{seconds / 60:.1f} min ({seconds:,.0f} s)"
    return f"{seconds / 3600:.2f} h ({seconds:,.0f} s)"


def _rel(path: Path, base: Path) -> str:
    try:
        return os.path.relpath(path, base).replace(os.sep, "/")
    except ValueError:  # another drive (Windows)
        return Path(path).resolve().as_uri()


def _commands(todo: Sequence[dict]) -> str:
    """``cmd (what)`` or ``cmd (what) or cmd (what)``, each command a code element."""
    return " or ".join(
        f'<code class="cmd">{_e(t["command"])}</code>'
        + (f' <span class="muted">({_e(t["what"])})</span>' if t.get("what") else "")
        for t in todo
    )


def _when(cost: dict) -> str:
    """When a set's runs were stored, from the store's UTC ISO timestamps."""
    first, last = cost.get("first"), cost.get("last")
    if not first:
        return ""
    a, b = first[:19].replace("T", " "), last[:19].replace("T", " ")
    if a[:10] == b[:10]:
        b = b[11:]
    return f"; stored {a} – {b} UTC"


def _entry_html(e: Entry, base: Path) -> str:
    parts = [f'<h3 id="{anchor(e.id)}">{_e(e.id)}: {_e(e.title)}</h3>']
    if not e.reported:
        parts.append(
            f'<div class="missing"><strong>Not in the store.</strong> '
            f"{_e(e.missing or '')} Make it with: {_commands(e.todo)}</div>"
        )
        return "\n".join(parts)
    summ = e.summary
    st = e.statement
    if st:
        parts.append(f'<p class="thesis"><strong>{_e(st[0])}:</strong> {_e(st[1])}</p>')
    cost = e.cost or {}
    prov = [
        ("made by", f'<code class="cmd">{_e(e.made_by)}</code>'),
        ("reported by", f'<code class="cmd">{_e(e.report_command)}</code>'),
        ("set", _e(e.options or "")),
    ]
    if e.why:
        prov.append(("why this set", _e(e.why)))
    if cost:
        when = _e(_when(cost))
        prov.append(
            (
                "runs",
                f"{cost['runs']:,} distinct runs; wall time "
                f"{_duration(cost['wall_time'])} (summed over the runs){when}",
            )
        )
    dl = "".join(f"<dt>{k}</dt><dd>{v}</dd>" for k, v in prov)
    parts.append(f'<dl class="prov">{dl}</dl>')
    if e.other_sets:
        items = "".join(f'<li><code class="cmd">{_e(c)}</code></li>' for c in e.other_sets)
        parts.append(
            f"<details><summary>The store holds {len(e.other_sets)} other complete "
            f"set(s) of {_e(e.id)}</summary><ul>{items}</ul></details>"
        )
    cmp_rows = comparisons(summ)
    if cmp_rows:
        parts.append(_comparison_table(cmp_rows))
    for t in e.tables:
        parts.append(_table_html(t))
    for f in e.figures:
        parts.append(_figure_html(f, e.id))
    if e.text:
        parts.append(
            f"<details><summary>The text <code>sarsalab report</code> prints"
            f"</summary><pre>{_e(e.text)}</pre></details>"
        )
    if e.files:
        links = ", ".join(f'<a href="{_e(_rel(Path(f), base))}">{_e(Path(f).name)}</a>'
                          for f in e.files)  # fmt: skip
        parts.append(f'<p class="note">Files (beside this page): {links}</p>')
    return "\n".join(parts)


def _groups(entries: Sequence[Entry]) -> dict[str, list[Entry]]:
    out: dict[str, list[Entry]] = {}
    for e in entries:
        out.setdefault(e.group, []).append(e)
    return out


def build_page(
    entries: Sequence[Entry], meta: dict, base: str | os.PathLike[str], *,
    titles: Mapping[str, str],
) -> str:  # fmt: skip
    """The HTML of the page for ``entries`` (in the order given, grouped by chapter) and
    ``meta`` (:func:`page_meta`); file links are relative to ``base``, the page's folder.
    ``titles`` heads each chapter, by its group id (the command line passes each
    :class:`sarsalab.chapters.Chapter`'s ``title``); a group without one is refused."""
    base = Path(base)
    groups = _groups(entries)
    untitled = [g for g in groups if not titles.get(g)]
    if untitled:
        raise ValueError(f"no title for the part(s) {', '.join(map(repr, untitled))} of the page")
    n_ok = sum(e.reported for e in entries)
    index = []
    for g, es in groups.items():
        items = []
        for e in es:
            tag = ('<span class="tag ok">reported</span>' if e.reported
                   else '<span class="tag no">missing</span>')  # fmt: skip
            cls = "" if e.reported else ' class="missing-item"'
            items.append(
                f'<li{cls}><a href="#{anchor(e.id)}">{_e(e.id)}</a> '
                f'<span class="muted">{_e(e.title)}</span>{tag}</li>'
            )
        index.append(
            f'<section><strong><a href="#{anchor(g)}">'
            f"{_e(titles[g])}</a></strong><ul>{''.join(items)}</ul>"
            "</section>"
        )
    body = []
    whole = meta.get("chapter_todo") or {}
    for g, es in groups.items():
        body.append(f'<h2 id="{anchor(g)}">{_e(titles[g])}</h2>')
        if whole.get(g) and not any(e.reported for e in es):
            body.append(
                f'<p class="missing">Nothing of this part is in the store. All of it: '
                f"{_commands(whole[g])}.</p>"
            )
        body += [_entry_html(e, base) for e in es]
    v, m = meta["versions"], meta["machine"]
    versions = ", ".join(f"{k} {val}" for k, val in v.items() if val)
    runs = meta.get("runs") or {"runs": 0, "wall_time": 0.0}
    prov = [
        ("store", f"<code>{_e(meta['store'])}</code>"),
        ("written", f"{_e(meta['written'])} by <code class=\"cmd\">{_e(meta['command'])}</code>"),
        ("versions", _e(versions) + ' <span class="muted">(of the program that wrote this '
                                    "page)</span>"),
        ("machine", _e(f"{m['platform']}; {m['cpu']}; {m['cpus']} CPUs")),
        ("experiments", f"{n_ok} of {len(entries)} reported, {len(entries) - n_ok} missing"),
        ("runs", f"{runs['runs']:,} distinct runs reported here, wall time "
                 f"{_e(_duration(runs['wall_time']))} summed over them{_e(_when(runs))}"),
    ]  # fmt: skip
    dl = "".join(f"<dt>{k}</dt><dd>{val}</dd>" for k, val in prov)
    title = "sarsalab: Rummery (1995), Problem Solving with Reinforcement Learning, reproduced"
    return "\n".join([
        "<!doctype html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{_e(title)}</title>",
        f"<style>{_CSS}</style></head><body><main>",
        f"<h1>{_e(title)}</h1>",
        '<p class="lead">Every table and figure the store holds, the thesis\'s numbers beside '
        "ours; each experiment missing from the store is listed with the command that makes "
        "it.</p>",
        f'<dl class="prov" id="provenance">{dl}</dl>',
        '<h2 id="index">Index</h2>',
        f'<nav class="index">{"".join(index)}</nav>',
        *body,
        "</main></body></html>",
        "",
    ])  # fmt: skip


def page_summary(entries: Sequence[Entry], meta: dict, path: str | os.PathLike[str]) -> dict:
    """What ``--json`` prints: the page, and per experiment what was included or why not."""
    rows = []
    for e in entries:
        row = {"id": e.id, "chapter": e.group, "reported": e.reported}
        if e.reported:
            row.update(
                options=e.options,
                made_by=e.made_by,
                report=e.report_command,
                runs=(e.cost or {}).get("runs"),
                wall_time=(e.cost or {}).get("wall_time"),
                figures=len(e.figures),
                files=[str(f) for f in e.files],
                comparisons=len(comparisons(e.summary)),
                other_sets=e.other_sets,
            )
            if e.why:
                row["why"] = e.why
        else:
            row.update(missing=e.missing, todo=e.todo)
        rows.append(row)
    return {
        "html": str(path),
        "bytes": Path(path).stat().st_size if Path(path).exists() else None,
        **meta,
        "reported": sum(e.reported for e in entries),
        "missing": sum(not e.reported for e in entries),
        "experiments": rows,
    }


def write_page(
    path: str | os.PathLike[str], entries: Sequence[Entry], meta: dict, *,
    titles: Mapping[str, str],
) -> Path:  # fmt: skip
    """Write the page (:func:`build_page`) atomically (a temporary name in the same folder,
    then a rename)."""
    path = Path(path)
    return atomic_write_text(path, build_page(entries, meta, path.parent, titles=titles))
