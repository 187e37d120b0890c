"""``python -m sarsalab`` is the ``sarsalab`` command."""

from sarsalab.cli import main

raise SystemExit(main())
