#!/usr/bin/env python3
"""One-command entry points for a fresh clone: ``python3 dev.py demo`` and ``python3 dev.py test``.

Each command first makes sure the project's virtual environment (``.venv``) exists and holds
the package with its test extra, installing whatever is missing, then runs the job inside it.
Nothing but Python 3.10+ is needed beforehand.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
PY = BIN / ("python.exe" if os.name == "nt" else "python")
STAMP = VENV / ".sarsalab-installed"


def _fingerprint() -> str:
    return hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()


def ensure_env() -> None:
    """Create .venv and install the project (editable, with the test extra) when needed."""
    if sys.version_info < (3, 10):
        sys.exit(f"sarsalab needs Python >= 3.10, this is {sys.version.split()[0]}")
    if not PY.exists():
        print("dev.py: creating virtual environment in .venv", flush=True)
        venv.EnvBuilder(with_pip=True).create(VENV)
    if STAMP.exists() and STAMP.read_text() == _fingerprint():
        return
    print("dev.py: installing sarsalab and its dependencies into .venv", flush=True)
    subprocess.run(
        [str(PY), "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
         "-e", f"{ROOT}[test]"],
        check=True,
    )
    STAMP.write_text(_fingerprint())


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in {"demo", "test", "setup"}:
        print("usage: python3 dev.py demo|test|setup [extra args]", file=sys.stderr)
        return 2
    ensure_env()
    cmd, rest = argv[0], argv[1:]
    if cmd == "setup":
        return 0
    if cmd == "demo":
        return subprocess.call([str(PY), "-m", "sarsalab", "demo", *rest])
    # The whole suite runs on every core (pytest-xdist): most of a cold run is numba
    # compiling kernels, which two processes do twice as fast.  Arguments given to
    # `dev.py test` replace this default.
    return subprocess.call([str(PY), "-m", "pytest", *(rest or ["-n", "auto"])], cwd=ROOT)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
