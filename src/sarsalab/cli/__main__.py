"""``python -m sarsalab.cli``, as ``python -m sarsalab``."""

import os
import sys

from sarsalab.cli import main

if __name__ == "__main__":  # pragma: no cover
    os.environ.setdefault("PYTHONHASHSEED", "0")
    sys.exit(main())
