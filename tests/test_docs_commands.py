"""The docs' command lines and Python snippets work, and keep working.

Pages: README.md and docs/*.md (not docs/api, whose pages render docstrings, nor
docs/scripts, which holds no pages).

**Command lines.**  Two sources:

* every line of a fenced block other than ``python`` and ``json`` (``sh``, ``bash``,
  ``console``, ``text``, none) whose command is ``sarsalab``, after joining lines that end in
  a backslash, dropping a shell prompt ``$ `` or the CLI's own ``next: `` hint, leading
  ``VAR=value`` assignments and a ``nice [-n N]`` prefix.  A line may hold several commands
  joined by ``&&``, ``||``, ``;`` or ``|``; ``# ...`` comments are dropped (shlex).  Output
  lines that print a command (``next: sarsalab report ...``, the commands an error lists)
  count: the reader copies them too;
* every inline code span of the prose that starts with ``sarsalab``.  There ``a|b`` inside
  a word (``crash|angle``) means each alternative, and ``[...]`` an optional part (both
  with and without it are checked).

Placeholders: a word of :data:`PLACEHOLDERS` (``EXPERIMENT``, ``ENV_ID``, ``FILE``,
``HOST:PORT``, reproduction.md's ``C`` for each angle coding of a table's columns) is
replaced by a real value; ``...`` or ``…`` right after an option is that option's value
elided (replaced by ``x``).  A span that is a bare ``sarsalab COMMAND`` (perhaps followed
by ``…``) names the sub-command, not a command line: the sub-command must exist.

Each command is parsed with the real parser, ``build_parser().parse_args(argv)`` (``--help``
dropped, since it would print and exit): no argparse error (an unknown or abbreviated option,
a missing argument, a bad choice).  ``run`` and ``report`` also resolve their experiment id
and scale options as the commands do before any work (``report all`` needs ``--html``).
Nothing is run: many of these commands take hours.  Lines that are illustrative templates
or known to be wrong go in :data:`SKIP` with the reason; an entry that no longer matches a
command fails, so the table cannot go stale.

**Python snippets.**  Every ``python`` block compiles.  The cheap self-contained ones run
in a fresh interpreter in a temporary folder (:data:`EXECUTED`): docs/gym.md's blocks, one
session in the page's order, with its first block saved as ``valley.py`` (as the page
says), each block's output compared with the ``text`` block after it (the page says every
output is what it printed); docs/index.md's race track; docs/robot.md's Gymnasium robot.
The others are in :data:`NOT_EXECUTED` with the reason, and every block must be in one of
the two tables.  With numba's cache warm the file takes a few seconds; compiling the gym
page's agents on a cold cache takes about two minutes more.
"""

from __future__ import annotations

import contextlib
import functools
import io
import json
import os
import re
import shlex
import subprocess
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SRC = ROOT / "src"


def pages() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


PLACEHOLDERS = {
    "EXPERIMENT": "fig2.2",
    "ENV_ID": "CartPole-v1",
    "FILE": "best.npz",
    "HOST:PORT": "10.0.0.5:6379",
    "EID": "table4.2",  # reproduction.md: `sarsalab report EID --runs K --json`
    "K": "3",
    "C": "literal",  # reproduction.md: `--angle-coding C`, C each coding of the table's columns
}
"""Placeholder words of the docs' commands and the value each is checked with."""

SKIP: dict[tuple[str, str], str] = {}
"""(page, command as written) -> why the command is not checked."""

NOT_EXECUTED = {
    ("README.md", "train_robot("): "trains the robot for 30,000 trials, evaluates 1,000 rooms",
    ("README.md", "MyEnv()"): "a template: MyEnv is the reader's own environment",
    ("docs/robot.md", "train_robot("): "trains the robot for 30,000 trials, evaluates 1,000 rooms",
}
"""(page, text in the block) -> why that ``python`` block is only compiled."""

EXECUTED = {
    ("docs/gym.md", ""): "every block of the page, in order, in one session",
    ("docs/index.md", "load_track("): "the race track: 500 trials on the small track",
    ("docs/robot.md", "sarsalab/Robot-v0"): "the robot as a Gymnasium environment: reset, step",
}
"""(page, text in the block; "": every block of the page) -> the ``python`` blocks run."""


# ---------------------------------------------------------------------------------------
# extraction

_FENCE = re.compile(r"^(\s*)(`{3,}|~{3,})\s*([^\s`]*)")


@dataclass(frozen=True)
class Block:
    page: str
    line: int  # of the opening fence
    lang: str
    lines: tuple[tuple[int, str], ...]  # (line number, text)

    @property
    def source(self) -> str:
        return textwrap.dedent("\n".join(t for _, t in self.lines)) + "\n"


@dataclass(frozen=True)
class Command:
    page: str
    line: int
    written: str  # as the page has it (a fenced line's: its words joined by spaces)
    argv: tuple[str, ...] | None  # after `sarsalab`; None if it could not be split
    inline: bool = False  # an inline code span of the prose, not a fenced block's line
    mention: bool = False  # a bare `sarsalab COMMAND` of the prose
    error: str = ""  # why it could not be split

    @property
    def where(self) -> str:
        return f"{self.page}:{self.line}"


def blocks(text: str, page: str = "page.md") -> list[Block]:
    """The fenced blocks of a Markdown text."""
    lines = text.splitlines()
    out, i = [], 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        fence, j = m.group(2), i + 1
        close = re.compile(rf"^\s*{re.escape(fence[0])}{{{len(fence)},}}\s*$")
        while j < len(lines) and not close.match(lines[j]):
            j += 1
        body = tuple((k + 1, lines[k]) for k in range(i + 1, j))
        out.append(Block(page, i + 1, m.group(3).lower(), body))
        i = j + 1
    return out


def _logical_lines(block: Block) -> list[tuple[int, str]]:
    """The block's lines with backslash continuations joined, each with its first line."""
    out, start, acc = [], None, ""
    for n, t in block.lines:
        if start is None:
            start = n
        if t.rstrip().endswith("\\"):
            acc += t.rstrip()[:-1] + " "
            continue
        out.append((start, acc + t))
        start, acc = None, ""
    if start is not None:
        out.append((start, acc))
    return out


_SEPARATOR = re.compile(r"^[;&|]+$")
_ASSIGNMENT = re.compile(r"^\w+=")


def _split_line(line: str) -> list[list[str]]:
    """The commands of one shell line: words, comments dropped, split at ; && || |."""
    lex = shlex.shlex(line, posix=True, punctuation_chars=";&|")
    lex.whitespace_split = True
    segments: list[list[str]] = [[]]
    for word in lex:
        if _SEPARATOR.match(word):
            segments.append([])
        else:
            segments[-1].append(word)
    return [s for s in segments if s]


def _unwrap(words: list[str]) -> list[str]:
    """A command without its VAR=value assignments and a `nice [-n N]` prefix."""
    while words and _ASSIGNMENT.match(words[0]):
        words = words[1:]
    if words[:1] == ["nice"]:
        words = words[3:] if words[1:2] == ["-n"] else words[1:]
    return words


def block_commands(block: Block) -> list[Command]:
    """The `sarsalab` command lines of a non-Python fenced block."""
    out = []
    for n, line in _logical_lines(block):
        s = re.sub(r"^(\$|next:)\s+", "", line.strip())
        if not re.search(r"(^|[\s;&|])sarsalab(\s|$)", s):
            continue
        try:
            segments = _split_line(s)
        except ValueError as e:
            out.append(Command(block.page, n, line.strip(), None, error=f"shlex: {e}"))
            continue
        for words in segments:
            words = _unwrap(words)
            if words[:1] == ["sarsalab"]:
                argv = tuple(substitute(words[1:]))
                out.append(Command(block.page, n, " ".join(words), argv))
    return out


def _expand(span: str) -> list[str]:
    """The commands an inline template stands for: `[...]` optional, `a|b` alternatives."""
    m = re.search(r"\[([^\[\]]*)\]", span)
    if m:
        return [
            *_expand(span[: m.start()] + span[m.end() :]),
            *_expand(span[: m.start()] + m.group(1) + span[m.end() :]),
        ]
    m = re.search(r"[\w.-]+(?:\|[\w.-]+)+", span)
    if m:
        return [
            x
            for alt in m.group(0).split("|")
            for x in _expand(span[: m.start()] + alt + span[m.end() :])
        ]
    return [span]


# a code span: not across a blank line (a paragraph's end)
_SPAN = re.compile(r"(?<!`)(`+)(?!`)((?:(?!\n[ \t]*\n).)+?)(?<!`)\1(?!`)", re.S)


def inline_commands(text: str, page: str = "page.md") -> list[Command]:
    """The inline code spans of the prose (fenced blocks left out) that start `sarsalab`."""
    lines = text.splitlines()
    for b in blocks(text, page):
        for k in range(b.line - 1, min(b.line + len(b.lines) + 1, len(lines))):
            lines[k] = ""
    prose = "\n".join(lines)
    out = []
    for m in _SPAN.finditer(prose):
        span = " ".join(m.group(2).split())
        if not re.match(r"sarsalab\s", span):
            continue
        n = prose.count("\n", 0, m.start(2)) + 1
        for one in _expand(span):
            try:
                words = shlex.split(one)[1:]
            except ValueError as e:
                out.append(Command(page, n, span, None, inline=True, error=f"shlex: {e}"))
                continue
            mention = len(words) == 1 or (len(words) == 2 and words[1] in ("...", "…"))
            argv = tuple(substitute(words))
            out.append(Command(page, n, span, argv, inline=True, mention=mention))
    return out


def substitute(words: list[str]) -> list[str]:
    """Placeholders replaced (see the module's docstring)."""
    out = []
    for w in words:
        if w in ("...", "…") and out and out[-1].startswith("-") and "=" not in out[-1]:
            out.append("x")
        else:
            out.append(PLACEHOLDERS.get(w, w))
    return out


def rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def page_commands(text: str, page: str = "page.md") -> list[Command]:
    """The commands of one page: its fenced blocks' (not python, json), then its prose's."""
    out = [c for b in blocks(text, page) if b.lang not in ("python", "json")
           for c in block_commands(b)]  # fmt: skip
    return out + inline_commands(text, page)


@functools.cache
def all_blocks() -> tuple[Block, ...]:
    return tuple(b for p in pages() for b in blocks(p.read_text(encoding="utf-8"), rel(p)))


@functools.cache
def all_commands() -> tuple[Command, ...]:
    return tuple(c for p in pages() for c in page_commands(p.read_text(encoding="utf-8"), rel(p)))


# ---------------------------------------------------------------------------------------
# checking


@functools.cache
def parser():
    from sarsalab.cli import build_parser

    return build_parser()


def check(argv: list[str] | tuple[str, ...], *, mention: bool = False) -> str | None:
    """Why ``sarsalab ARGV`` is not a valid command (None if it is); nothing is run."""
    from sarsalab.chapters import resolve
    from sarsalab.cli.common import chapter_scale
    from sarsalab.validation import ConfigError

    argv = [a for a in argv if a not in ("-h", "--help")]
    if mention:
        commands = next(a for a in parser()._actions if a.dest == "command").choices
        return None if argv[0] in commands else f"no sub-command {argv[0]!r}"
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            args = parser().parse_args(argv)
    except SystemExit as e:
        lines = err.getvalue().strip().splitlines()
        return lines[-1] if lines else f"argparse exit {e.code}"
    if args.command in ("run", "report"):
        if args.command == "report" and args.experiment == "all":
            return None if args.html else "`report all` needs --html"
        try:
            chapter, _ids = resolve(args.experiment)
            chapter_scale(chapter, args)
        except ConfigError as e:
            return str(e)
    return None


def _case_id(c: Command) -> str:
    return c.where


@pytest.mark.parametrize("cmd", all_commands(), ids=_case_id)
def test_every_command_of_the_docs_parses(cmd: Command):
    reason = SKIP.get((cmd.page, cmd.written))
    if reason:
        pytest.skip(reason)
    assert cmd.argv is not None, f"{cmd.where}: {cmd.written}: {cmd.error}"
    why = check(cmd.argv, mention=cmd.mention)
    assert why is None, f"{cmd.where}: `{cmd.written}`: {why}"


def test_the_extraction_finds_the_docs_commands():
    """About 150 `sarsalab` commands (a fall means the extraction broke, not the docs)."""
    cmds = all_commands()
    assert len(cmds) >= 140, len(cmds)
    assert len([c for c in cmds if not c.inline]) >= 60
    assert len([c for c in cmds if c.inline and not c.mention]) >= 70
    assert sum(c.mention for c in cmds) >= 5
    assert len({c.page for c in cmds}) >= 10
    assert len([b for b in all_blocks() if b.lang == "python"]) >= 10
    # a continued line, a prompt, a `next:` hint, `&&`, `nice`, and a comment dropped
    fenced = {(c.page, c.argv) for c in cmds if not c.inline}
    cartpole = ("train", "gym", "CartPole-v1", "--tilings", "8")
    assert any(p == "README.md" and a[:5] == cartpole and a[-2:] == ("--save", "cartpole.npz")
               for p, a in fenced)  # fmt: skip
    assert ("docs/index.md", ("report", "fig2.2", "--scale", "quick")) in fenced
    assert ("docs/gym.md", ("show", "valley.npz")) in fenced  # PYTHONPATH=. sarsalab ...
    assert ("docs/gym_classic.md", ("report", "gym-classic", "--store", "/tmp/q.db")) in fenced
    assert ("README.md", ("run", "fig2.3")) in fenced  # "# 25 runs per curve, ..."
    assert ("README.md", ("run", "fig2.2", "--executor", "ray")) in {
        (c.page, c.argv) for c in cmds if c.inline
    }  # `sarsalab run EXPERIMENT --executor ray [--address HOST:PORT]`


def test_every_skip_entry_matches_a_command():
    found = {(c.page, c.written) for c in all_commands()}
    assert set(SKIP) <= found, set(SKIP) - found


MARKDOWN = """\
# A page

Run `sarsalab run fig2.2 --nope` or `sarsalab train --track small|large`.

```sh
$ PYTHONPATH=. sarsalab run fig2.2 \\
    --scal quick   # a comment
sarsalab report fig2.2 --scale quick && nice -n 5 sarsalab readings crash --runs 3
sarsalab run fig9.9
```

```python
print("not a command: sarsalab run --nope")
```
"""


def test_a_bad_command_is_caught_where_it_is():
    """The same functions find and refuse made-up bad commands, naming the line."""
    cmds = page_commands(MARKDOWN)
    bad = {c.where: check(c.argv) for c in cmds if check(c.argv)}
    assert "unrecognized arguments: --nope" in bad.pop("page.md:3")
    assert "unrecognized arguments: --scal quick" in bad.pop("page.md:6")
    assert "unknown experiment 'fig9.9'" in bad.pop("page.md:9")
    assert bad == {}
    assert [c.argv for c in cmds if c.line == 8] == [
        ("report", "fig2.2", "--scale", "quick"),
        ("readings", "crash", "--runs", "3"),
    ]
    assert [c.argv for c in cmds if c.line == 3 and c.argv[0] == "train"] == [
        ("train", "--track", "small"),
        ("train", "--track", "large"),
    ]
    assert check(["run", "fig2.2", "--scale", "huge"]).startswith("unknown scale 'huge'")
    assert "invalid choice" in check(["nope"])
    assert "--trials applies to" in check(["run", "fig2.2", "--trials", "5"])
    assert check(["report", "all"]) == "`report all` needs --html"
    assert check(["run"], mention=True) is None
    assert check(["runs"], mention=True) == "no sub-command 'runs'"
    (nope,) = [c for c in cmds if c.argv[:1] == ("run",) and c.line == 3]
    with pytest.raises(AssertionError, match=r"page\.md:3: `sarsalab run fig2\.2 --nope`"):
        test_every_command_of_the_docs_parses(nope)
    assert len(cmds) == 7  # not the python block's


# ---------------------------------------------------------------------------------------
# Python snippets


def python_blocks() -> list[Block]:
    return [b for b in all_blocks() if b.lang == "python"]


@pytest.mark.parametrize("block", python_blocks(), ids=lambda b: f"{b.page}:{b.line}")
def test_every_python_block_compiles(block: Block):
    compile(block.source, f"{block.page}:{block.line}", "exec")


def _matches(key: tuple[str, str], block: Block) -> bool:
    page, text = key
    return block.page == page and text in block.source


def test_every_python_block_is_run_or_says_why_not():
    """Each block is in exactly one entry of EXECUTED or NOT_EXECUTED; each entry of those
    finds its block (one, for an entry naming a text)."""
    tables = {**NOT_EXECUTED, **EXECUTED}
    assert len(tables) == len(NOT_EXECUTED) + len(EXECUTED)
    for b in python_blocks():
        keys = [k for k in tables if _matches(k, b)]
        assert len(keys) == 1, f"{b.page}:{b.line}: add it to EXECUTED or NOT_EXECUTED ({keys})"
    for key in tables:
        found = [b for b in python_blocks() if _matches(key, b)]
        assert len(found) == 1 or (found and not key[1]), (key, len(found))


_MARK = "\x1e--- block "

_DRIVER = """\
import json, sys
mark, blocks = sys.argv[1], json.loads(sys.argv[2])
ns = {"__name__": "__main__"}
for name, source in blocks:
    print(mark + name, flush=True)
    exec(compile(source, name, "exec"), ns)
"""


def run_session(blocks_: list[Block], cwd: Path) -> dict[str, str]:
    """Run the blocks in order in one fresh interpreter in ``cwd``: each block's output."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(SRC), str(cwd)])}
    payload = json.dumps([(f"{b.page}:{b.line}", b.source) for b in blocks_])
    proc = subprocess.run(
        [sys.executable, "-c", _DRIVER, _MARK, payload],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    parts = proc.stdout.split(_MARK)[1:]
    return dict(p.split("\n", 1) for p in parts)


def _output_after(block: Block) -> str | None:
    """The ``text`` block right after ``block`` (only blank lines between), if any."""
    page = all_blocks()
    i = page.index(block)
    nxt = page[i + 1] if i + 1 < len(page) else None
    if nxt is None or nxt.page != block.page or nxt.lang != "text":
        return None
    text = (ROOT / block.page).read_text(encoding="utf-8").splitlines()
    between = text[block.line + len(block.lines) + 1 : nxt.line - 1]
    return nxt.source if not any(t.strip() for t in between) else None


@pytest.mark.parametrize("key", sorted(EXECUTED), ids=lambda k: f"{k[0]} {k[1]}".strip())
def test_python_blocks_run(key, tmp_path):
    page = key[0]
    chosen = [b for b in python_blocks() if _matches(key, b)]
    assert chosen, key
    if page == "docs/gym.md":  # "This one, `valley.py`, ..."; the next blocks import it
        (tmp_path / "valley.py").write_text(chosen[0].source)
        chosen = chosen[1:]
    outputs = run_session(chosen, tmp_path)
    if page != "docs/gym.md":  # the page that says its outputs are what the code printed
        return
    compared = 0
    for b in chosen:
        expected = _output_after(b)
        if expected is not None:
            got = outputs[f"{b.page}:{b.line}"]
            assert got == expected, f"{b.page}:{b.line}: printed\n{got}\nthe page says\n{expected}"
            compared += 1
    assert compared >= 5
