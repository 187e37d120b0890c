"""A griffe extension for the API pages: the docstrings' reST markup, shown as Markdown.

sarsalab's docstrings are prose written for the source, with Sphinx roles
(``:func:`fit```, ``:class:`~sarsalab.agents.agent.Agent```) and doctest lines (``>>>``).
Rendered as Markdown those show as ":func: `fit`" and as nested block quotes.  This
extension changes only what the site shows (the source is untouched), once the package is
loaded:

* a role becomes a link to the object it names, resolved the way Sphinx would (relative to
  the docstring's object, then its parents, then absolute; a ``~`` shows the last part
  only).  The link is an *optional* cross-reference: a name that the API pages do not
  render (a private helper, another package) shows as code, with no warning;
* a run of ``>>>`` / ``...`` lines (and the output after them) becomes a Python console
  code block;
* a paragraph's closing ``::`` (reST's literal-block marker; the indented block after it
  is already a Markdown code block) becomes ``:``.

Lines of an indented code block are left alone.  Listed under the mkdocstrings handler's
``extensions`` in mkdocs.yml.
"""

from __future__ import annotations

import html
import re

import griffe

_ROLE = re.compile(r":(?:py:)?(func|class|meth|mod|data|attr|obj|exc|const):`(~?)([^`]+)`")


def _lookup(scope, dotted: str):
    """The object ``dotted`` names from ``scope`` (its members, then down the path)."""
    parts = dotted.split(".")
    obj = scope
    for part in parts:
        try:
            obj = obj.members[part]
        except (KeyError, AttributeError, griffe.AliasResolutionError, griffe.CyclicAliasError):
            return None
    return obj


def _canonical(obj) -> str:
    """The path the API pages render ``obj`` under (an alias's target)."""
    for _ in range(10):
        if not getattr(obj, "is_alias", False):
            return obj.path
        try:
            obj = obj.final_target
        except (griffe.AliasResolutionError, griffe.CyclicAliasError):
            return obj.target_path
    return obj.path


def _identifier(owner, root, target: str) -> str:
    """Where a role's ``target`` points, seen from the docstring of ``owner``."""
    scope = owner
    while scope is not None:
        found = _lookup(scope, target)
        if found is not None:
            return _canonical(found)
        scope = scope.parent
    if target.split(".", 1)[0] == root.name:
        found = _lookup(root, target.split(".", 1)[1]) if "." in target else root
        if found is not None:
            return _canonical(found)
    return target


def _roles(text: str, owner, root) -> str:
    def link(m: re.Match) -> str:
        _kind, short, target = m.groups()
        target = re.sub(r"\s+", "", target)  # a role may wrap over two lines
        shown = target.rsplit(".", 1)[-1] if short else target
        ident = _identifier(owner, root, target)
        return (
            f'<autoref identifier="{html.escape(ident)}" optional>'
            f"<code>{html.escape(shown)}</code></autoref>"
        )

    return _ROLE.sub(link, text)


def _prose(lines: list[str], owner, root) -> list[str]:
    """A paragraph's lines: roles linked, a closing ``::`` made ``:``."""
    text = _roles("\n".join(lines), owner, root)
    if text.rstrip().endswith("::"):
        text = text.rstrip()[:-2].rstrip()
        text = text + ":" if text.strip() else text
    return text.split("\n")


def convert(text: str, owner, root) -> str:
    """The docstring ``text`` of ``owner`` with its reST markup as Markdown."""
    out: list[str] = []
    para: list[str] = []  # the prose lines since the last blank line or code
    lines = text.split("\n")
    in_code = False  # inside an indented code block
    prev_blank = True
    i = 0

    def flush() -> None:
        out.extend(_prose(para, owner, root) if para else [])
        para.clear()

    while i < len(lines):
        line = lines[i]
        if not line.strip():
            flush()
            out.append(line)
            prev_blank = True
            i += 1
            continue
        indent = len(line) - len(line.lstrip())
        if indent >= 4 and (prev_blank or in_code):
            flush()
            in_code = True
            out.append(line)
            prev_blank = False
            i += 1
            continue
        in_code = False
        prev_blank = False
        if line.startswith(">>>"):
            flush()
            block = []
            while i < len(lines) and lines[i].strip():
                block.append(lines[i])
                i += 1
            out += ["```pycon", *block, "```"]
            continue
        para.append(line)
        i += 1
    flush()
    return "\n".join(out)


def _walk(obj):
    yield obj
    for member in obj.members.values():
        if not member.is_alias:
            yield from _walk(member)


class RstRoles(griffe.Extension):
    """Convert every docstring of the loaded package (see the module docstring)."""

    def on_package(self, *, pkg, loader, **kwargs) -> None:  # noqa: ARG002
        for obj in _walk(pkg):
            if obj.docstring is not None:
                obj.docstring.value = convert(obj.docstring.value, obj, pkg)
