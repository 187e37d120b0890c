"""The documentation site's names exist: every ``sarsalab.…`` name of the thesis-to-code map
(docs/thesis_map.md) and every module an API page renders (docs/api/*.md) imports.

``mkdocs build --strict`` (``python3 dev.py docs``, CI) fails on a missing cross-reference
too; this test checks the same names without mkdocs installed, so a renamed function shows
up in the everyday suite.
"""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parent.parent / "docs"
MAP = DOCS / "thesis_map.md"

# [title][sarsalab.x.y] and [sarsalab.x.y][] (mkdocs-autorefs cross-references)
_XREF = re.compile(r"\[([^\]]*)\]\[([^\]]*)\]")
# `sarsalab.x._y` in code type: the private helpers the map names
_CODE = re.compile(r"`(sarsalab(?:\.\w+)+)`")
# ::: sarsalab.x (a mkdocstrings block)
_BLOCK = re.compile(r"^:::\s+(\S+)", re.M)


def cross_references(text: str) -> list[str]:
    """The identifiers of the cross-references in ``text`` that name sarsalab objects."""
    names = [ident or title for title, ident in _XREF.findall(text)]
    return [n for n in names if n == "sarsalab" or n.startswith("sarsalab.")]


def code_names(text: str) -> list[str]:
    return _CODE.findall(text)


def resolve(name: str):
    """The object a dotted name means: the longest importable module prefix, then attributes.
    Raises LookupError naming the part that is missing."""
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ModuleNotFoundError:
            continue
        for j, attr in enumerate(parts[i:], start=i):
            try:
                obj = getattr(obj, attr)
            except AttributeError:
                raise LookupError(
                    f"{name}: {'.'.join(parts[:j])} has no attribute {attr!r}"
                ) from None
        return obj
    raise LookupError(f"{name}: no module {parts[0]!r}")


def test_the_map_names_many_things():
    text = MAP.read_text(encoding="utf-8")
    assert len(set(cross_references(text))) >= 80
    assert code_names(text)  # the private loops it names


def _map_names() -> list[str]:
    text = MAP.read_text(encoding="utf-8")
    return sorted(set(cross_references(text)) | set(code_names(text)))


@pytest.mark.parametrize("name", _map_names())
def test_every_name_of_the_map_imports(name):
    resolve(name)


def test_every_rule_has_its_row():
    from sarsalab.rules import RULES

    names = set(cross_references(MAP.read_text(encoding="utf-8")))
    for rule, (_id, fn, _title, _eq) in RULES.items():
        assert f"sarsalab.rules.{fn.__name__}" in names, rule


def test_every_api_page_block_imports():
    pages = sorted((DOCS / "api").glob("*.md"))
    blocks = [b for page in pages for b in _BLOCK.findall(page.read_text(encoding="utf-8"))]
    assert len(blocks) >= 30
    for name in blocks:
        resolve(name)


def test_the_other_pages_cross_references_import():
    pages = [p for p in DOCS.glob("*.md") if p != MAP] + sorted((DOCS / "api").glob("*.md"))
    for page in pages:
        for name in cross_references(page.read_text(encoding="utf-8")):
            resolve(name)


def test_a_wrong_name_fails():
    with pytest.raises(LookupError, match="no attribute 'modified_sarsa'"):
        resolve("sarsalab.rules.modified_sarsa")
    with pytest.raises(LookupError):
        resolve("sarsalab.no_such_module.f")
    assert cross_references("[x][sarsalab.rules.modified_q] and [sarsalab.policy][]") == [
        "sarsalab.rules.modified_q",
        "sarsalab.policy",
    ]
