#!/usr/bin/env python3
"""One-command entry points for a fresh clone: ``python3 dev.py demo``, ``python3 dev.py test``,
``python3 dev.py docs`` and ``python3 dev.py wheel-check``.

``demo`` and ``test`` first make sure the project's virtual environment (``.venv``) exists and
holds the package with its test extra, installing whatever is missing, then run the job inside
it.  ``docs`` does the same with the docs extra as well (``.[test,docs]``, recorded by a stamp
of its own), then builds the documentation site with ``mkdocs build --strict`` (every warning an
error) into ``site/``.  ``wheel-check`` does not use ``.venv`` (its editable install would hide
files missing from the wheel): it builds the wheel, installs it into a fresh virtual environment
in a temporary directory and runs short ``sarsalab`` jobs there, outside the checkout, that need
every kind of package data.  Nothing but Python 3.10+ is needed beforehand.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import venv
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
PY = BIN / ("python.exe" if os.name == "nt" else "python")
STAMP = VENV / ".sarsalab-installed"
#: the docs extra has a stamp of its own, so `demo` and `test` never install it
DOCS_STAMP = VENV / ".sarsalab-docs-installed"
SITE = ROOT / "site"


def _fingerprint() -> str:
    return hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()


def _check_python() -> None:
    if sys.version_info < (3, 10):  # noqa: UP036 - dev.py runs on whatever python3 is
        sys.exit(f"sarsalab needs Python >= 3.10, this is {sys.version.split()[0]}")


def ensure_env() -> None:
    """Create .venv and install the project (editable, with the test extra) when needed."""
    _check_python()
    if not PY.exists():
        print("dev.py: creating virtual environment in .venv", flush=True)
        venv.EnvBuilder(with_pip=True).create(VENV)
    if STAMP.exists() and STAMP.read_text() == _fingerprint():
        return
    print("dev.py: installing sarsalab and its dependencies into .venv", flush=True)
    subprocess.run(
        [
            str(PY),
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
            "-e",
            f"{ROOT}[test]",
        ],
        check=True,
    )
    STAMP.write_text(_fingerprint())


def ensure_docs_env() -> None:
    """ensure_env, then the docs extra (mkdocs, mkdocstrings) into .venv when needed."""
    ensure_env()
    if DOCS_STAMP.exists() and DOCS_STAMP.read_text() == _fingerprint():
        return
    print("dev.py: installing the docs extra (mkdocs, mkdocstrings) into .venv", flush=True)
    subprocess.run(
        [
            str(PY),
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
            "-e",
            f"{ROOT}[test,docs]",
        ],
        check=True,
    )
    DOCS_STAMP.write_text(_fingerprint())


def docs() -> int:
    """Build the documentation site into site/ with every warning an error."""
    ensure_docs_env()
    t0 = time.monotonic()
    # mkdocs-material prints a banner about MkDocs 2.0 on every build; it is not a warning of
    # this build (strict mode does not count it), only noise in the log
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    rc = subprocess.call(
        [str(PY), "-m", "mkdocs", "build", "--strict", "--site-dir", str(SITE)], cwd=ROOT, env=env
    )
    if rc == 0:
        print(
            f"dev.py: the site is in {SITE} (open {SITE / 'index.html'}), built in "
            f"{time.monotonic() - t0:.1f} s with no warnings",
            flush=True,
        )
    return rc


# ---------------------------------------------------------------------------------------------
# wheel-check: the built wheel, installed on its own, must work (issue 7)

# What setuptools reads besides src/.  The wheel is built from a copy of these and of src/
# without build/, *.egg-info or caches: a stale build/lib or egg-info SOURCES.txt in the
# checkout can put files into the wheel that its configuration no longer ships.
_BUILD_FILES = ("pyproject.toml", "setup.py", "setup.cfg", "MANIFEST.in", "README.md")
_LICENSE_GLOBS = ("LICEN[CS]E*", "COPYING*", "NOTICE*", "AUTHORS*")
_CLEAN_ENV_DROP = (
    "PYTHONPATH",
    "PYTHONHOME",
    "PYTHONSTARTUP",
    "PYTHONUSERBASE",
    "PYTHONSAFEPATH",
    "VIRTUAL_ENV",
    "PIP_REQUIRE_VIRTUALENV",
)
_TIMEOUT = 600  # seconds for any one command; a hang fails the check instead of CI's clock

# Run inside the fresh environment: where sarsalab comes from, and every built-in track and
# room loaded through the installed package itself.
_PROBE = """\
import sys, sysconfig
from pathlib import Path
root = Path(sys.argv[1]).resolve()
import sarsalab
from sarsalab.envs.racetrack import BUILTIN_TRACKS, load_track
from sarsalab.envs.robot import BUILTIN_ROOMS, load_room
here = Path(sarsalab.__file__).resolve()
site = Path(sysconfig.get_paths()["purelib"]).resolve()
if site not in here.parents:
    sys.exit(f"sarsalab was imported from {here}, not from the fresh venv's {site}")
for p in sys.path:
    q = Path(p or ".").resolve()
    if q == root or root in q.parents:
        sys.exit(f"the checkout is on sys.path: {q}")
for kind, names, load in (("track", BUILTIN_TRACKS, load_track),
                          ("room", BUILTIN_ROOMS, load_room)):
    for name in names:
        try:
            load(name)
        except Exception as e:
            sys.exit(f"built-in {kind} {name!r} does not load: {type(e).__name__}: {e}")
print(f"{here.parent} ({len(BUILTIN_TRACKS)} tracks, {len(BUILTIN_ROOMS)} rooms load)")
"""

# Two chains of short jobs, run side by side (most of their time is numba compiling kernels
# in the fresh site-packages).  Each entry: command, file it must leave in the work dir.
_CHAINS = (
    (
        ("list", None),
        ("train --track small --trials 20 --save q.npz", "q.npz"),
        ("show q.npz --html track.html --max-steps 50", "track.html"),
        ("train --track large --trials 20", None),
        (
            "run fig2.2 --scale quick --runs 1 --epochs 2 --workers 1 --no-progress --store s.db",
            "s.db",
        ),
        (
            "report fig2.2 --scale quick --runs 1 --epochs 2 --store s.db --out report",
            "report/fig2.2/fig2.2.png",
        ),
    ),
    (
        ("train robot --trials 50 --save c.npz", "c.npz"),
        ("evaluate c.npz --room-file u-trap --rooms 5", None),
        ("show c.npz --html replay.html --rooms 1 --starts 2", "replay.html"),
    ),
)


class CheckFailed(Exception):
    pass


_say_lock = threading.Lock()


def _say(msg: str) -> None:
    with _say_lock:
        print(f"wheel-check: {msg}", flush=True)


def _tail(text: str, n: int = 25) -> str:
    lines = text.rstrip().splitlines()
    return "\n".join(("    " + ln) for ln in lines[-n:])


def _run(cmd: list[str], what: str, **kw) -> str:
    """Run ``cmd``; its output, or CheckFailed naming ``what`` with the output's tail."""
    try:
        p = subprocess.run(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=_TIMEOUT, **kw
        )
    except subprocess.TimeoutExpired as e:
        raise CheckFailed(f"{what}: no result after {_TIMEOUT} s") from e
    if p.returncode != 0:
        raise CheckFailed(
            f"{what} exited with status {p.returncode}; its output ends:\n{_tail(p.stdout)}"
        )
    return p.stdout


def _copy_source(dest: Path) -> None:
    dest.mkdir()
    for name in _BUILD_FILES:
        if (ROOT / name).is_file():
            shutil.copy2(ROOT / name, dest / name)
    for pattern in _LICENSE_GLOBS:
        for f in ROOT.glob(pattern):
            if f.is_file():
                shutil.copy2(f, dest / f.name)
    shutil.copytree(
        ROOT / "src",
        dest / "src",
        ignore=shutil.ignore_patterns("__pycache__", "*.egg-info", "*.py[co]", "*.nb[ic]"),
    )


def _check_wheel_contents(wheel: Path, source: Path) -> int:
    """Every package-data file (data/, the replay viewer's report/assets/) and module under
    src/sarsalab must be in the wheel."""
    pkg = source / "src" / "sarsalab"
    data = sorted(p for d in ("data", "report/assets") for p in (pkg / d).rglob("*")
                  if p.is_file())  # fmt: skip
    if not data:
        raise CheckFailed(f"no package data found under {pkg / 'data'}")
    modules = sorted(pkg.rglob("*.py"))
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
    missing = [p.relative_to(source / "src").as_posix() for p in data + modules]
    missing = [m for m in missing if m not in names]
    if missing:
        shown = "\n".join(f"    {m}" for m in missing[:20])
        more = f"\n    ... and {len(missing) - 20} more" if len(missing) > 20 else ""
        raise CheckFailed(
            f"{wheel.name} lacks {len(missing)} file(s) of src/sarsalab that a user needs "
            f"(see [tool.setuptools.package-data] and packages in pyproject.toml):\n"
            f"{shown}{more}"
        )
    return len(data)


def _clean_env(venv_dir: Path, vbin: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in _CLEAN_ENV_DROP}
    env["PATH"] = str(vbin) + os.pathsep + env.get("PATH", "")
    env["VIRTUAL_ENV"] = str(venv_dir)
    env["PYTHONNOUSERSITE"] = "1"
    env["MPLBACKEND"] = "Agg"
    return env


def _run_chain(chain, exe: Path, work: Path, env: dict[str, str]) -> None:
    for args, leaves in chain:
        shown = f"sarsalab {args}"
        t = time.monotonic()
        _run([str(exe), *args.split()], shown, cwd=work, env=env)
        if leaves and not (work / leaves).exists():
            raise CheckFailed(f"{shown} succeeded but left no {leaves}")
        _say(f"  ok {time.monotonic() - t:5.1f} s  {shown}")


def _wheel_check(tmp: Path) -> str:
    if ROOT in tmp.resolve().parents:
        raise CheckFailed(
            f"the temporary directory {tmp} is inside the checkout; "
            "set TMPDIR to a directory outside it"
        )
    source, wheels, venv_dir, work = (tmp / d for d in ("source", "wheel", "venv", "work"))
    vbin = venv_dir / ("Scripts" if os.name == "nt" else "bin")
    vpy = vbin / ("python.exe" if os.name == "nt" else "python")
    exe = vbin / ("sarsalab.exe" if os.name == "nt" else "sarsalab")
    pip = [str(vpy), "-m", "pip", "--disable-pip-version-check"]

    _say(f"fresh venv in {venv_dir}; wheel built from a clean copy of src/")
    try:
        venv.EnvBuilder(with_pip=True).create(venv_dir)
    except (OSError, subprocess.CalledProcessError) as e:
        raise CheckFailed(
            f"could not create a virtual environment with pip ({e}); on Debian or Ubuntu "
            "install python3-venv"
        ) from e
    _copy_source(source)
    _run(
        [*pip, "wheel", "--no-deps", "--quiet", "--wheel-dir", str(wheels), str(source)],
        "building the wheel (pip wheel)",
    )
    built = sorted(wheels.glob("sarsalab-*.whl"))
    if len(built) != 1:
        raise CheckFailed(f"expected one sarsalab wheel in {wheels}, found {len(built)}")
    wheel = built[0]
    n_data = _check_wheel_contents(wheel, source)
    _say(f"{wheel.name}: all {n_data} package-data files and every module are in it")

    _run([*pip, "install", "--quiet", str(wheel)], f"installing {wheel.name} (pip install)")
    work.mkdir()
    env = _clean_env(venv_dir, vbin)
    out = _run([str(vpy), "-c", _PROBE, str(ROOT)], "the import probe", cwd=work, env=env)
    _say(f"installed; imported from {out.strip()}")

    _say(f"short jobs in {work}:")
    with ThreadPoolExecutor(max_workers=len(_CHAINS)) as pool:
        futures = [pool.submit(_run_chain, c, exe, work, env) for c in _CHAINS]
        for f in futures:
            f.result()  # re-raises the first chain's CheckFailed
    _check_without_ray(exe, work, env)
    return wheel.name


def _check_without_ray(exe: Path, work: Path, env: dict[str, str]) -> None:
    """The wheel is installed without extras, so Ray is absent: `--executor ray` must stop at
    once with one line saying how to install it, before making a store."""
    args = "run fig2.2 --scale quick --executor ray --store ray.db"
    p = subprocess.run(
        [str(exe), *args.split()], cwd=work, env=env, capture_output=True, text=True, timeout=60
    )
    lines = p.stderr.strip().splitlines()
    if p.returncode != 2 or len(lines) != 1 or "pip install 'sarsalab[ray]'" not in lines[0]:
        raise CheckFailed(
            f"sarsalab {args} without Ray: expected exit 2 and one line naming "
            f"pip install 'sarsalab[ray]', got exit {p.returncode} and:\n{_tail(p.stderr)}"
        )
    if (work / "ray.db").exists():
        raise CheckFailed(f"sarsalab {args} without Ray made a store before refusing")
    _say(f"  ok          sarsalab {args} without Ray: {lines[0]}")


def wheel_check() -> int:
    """Build the wheel, install it into a fresh venv, run short jobs outside the checkout."""
    _check_python()
    t0 = time.monotonic()
    tmp = Path(tempfile.mkdtemp(prefix="sarsalab-wheel-check-"))
    try:
        name = _wheel_check(tmp)
    except CheckFailed as e:
        print(
            f"wheel-check: FAILED after {time.monotonic() - t0:.0f} s: {e}",
            file=sys.stderr,
            flush=True,
        )
        return 1
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    _say(
        f"PASSED in {time.monotonic() - t0:.0f} s: {name}, installed on its own, works "
        "outside the checkout"
    )
    return 0


def _say_if_no_browser() -> None:
    """One line when the browser tests (tests/browser.py) will be skipped, and why."""
    probe = (
        "import sys; sys.path.insert(0, 'tests'); import browser; print(browser.why_not() or '')"
    )
    why = subprocess.run([str(PY), "-c", probe], cwd=ROOT, capture_output=True, text=True)
    reason = why.stdout.strip()
    if why.returncode != 0:
        reason = "could not look for Chromium: " + (why.stderr.strip().splitlines() or ["?"])[-1]
    if reason:
        print(f"dev.py: the browser tests will be skipped: {reason}", flush=True)


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in {"demo", "test", "test-extended", "setup", "docs", "wheel-check"}:
        print(
            "usage: python3 dev.py demo|test|test-extended|setup|docs|wheel-check [extra args]",
            file=sys.stderr,
        )
        return 2
    cmd, rest = argv[0], argv[1:]
    if cmd in ("wheel-check", "docs"):
        if rest:
            print(f"usage: python3 dev.py {cmd} (no arguments)", file=sys.stderr)
            return 2
        return wheel_check() if cmd == "wheel-check" else docs()
    ensure_env()
    if cmd == "setup":
        return 0
    if cmd == "demo":
        return subprocess.call([str(PY), "-m", "sarsalab", "demo", *rest])
    # The whole suite runs on every core (pytest-xdist): most of a cold run is numba
    # compiling kernels, which two processes do twice as fast.  Arguments given to
    # `dev.py test` replace this default.  `loadgroup` keeps the tests marked
    # xdist_group("ray") on one process, so they share one local Ray instance at a time.
    # Twice as many workers as cores: tests/numba_share.py makes a worker that reaches a
    # kernel another one is compiling wait for it (then load it from the cache) rather than
    # compile it a second time; the extra workers keep the cores busy meanwhile.
    default = ["-n", str(2 * (os.cpu_count() or 1)), "--dist", "loadgroup"]
    # test-extended: the tests marked `extended` in tests/conftest.py (every golden variant,
    # the long learning runs, the Ray executor's failure cases), which `test` leaves out
    selection = ["-m", "extended"] if cmd == "test-extended" else []
    _say_if_no_browser()
    return subprocess.call([str(PY), "-m", "pytest", *(rest or default), *selection], cwd=ROOT)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
