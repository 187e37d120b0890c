"""``sarsalab list``: every experiment id and what it reproduces."""

from __future__ import annotations

from sarsalab.cli.common import dump


def cmd_list(args) -> int:
    from sarsalab.chapters import CHAPTERS

    rows = [
        {"id": e.id, "what": e.title, "chapter": g}
        for g, ch in CHAPTERS.items()
        for e in ch.experiments.EXPERIMENTS.values()
    ]
    rows += [{"id": g, "what": "all of " + ", ".join(ch.ids)} for g, ch in CHAPTERS.items()]
    if args.json:
        dump(rows)
    else:
        w = max(len(r["id"]) for r in rows)
        for r in rows:
            print(f"{r['id']:<{w}}  {r['what']}")
    return 0


def add_parser(sub) -> None:
    """The ``list`` command's parser."""
    p = sub.add_parser("list", help="every experiment id and what it reproduces")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(fn=cmd_list)
