"""Headless Chromium for the tests of the pages sarsalab writes (issue 14 §3).

Playwright for Python drives Debian's own Chromium (``/usr/bin/chromium``, or the browser
named by ``SARSALAB_CHROMIUM``): Playwright cannot download its own browser on a closed
network, so it is launched with ``executable_path``.  The flags are the ones a closed
machine needs: without ``--disable-background-networking`` and friends Chromium keeps
trying Google's hosts, and each refused connection would read as a failed request.

A page opened through :func:`open_page` records every console error, uncaught exception and
failed request; :func:`assert_clean` fails the test on any of them.  The tests that use
the fixture ``browser_page`` (tests/conftest.py) are skipped, with the reason, when there
is no Chromium or no Playwright; ``python3 dev.py test`` says so in one line before pytest
starts, and CI (.ci/run) installs Chromium so that they always run there.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path

#: where Debian's package puts the browser; SARSALAB_CHROMIUM names another one
CANDIDATES = ("chromium", "chromium-browser")

FLAGS = (
    "--headless=new",
    "--no-sandbox",  # CI runs as root
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
)


def chromium_path() -> str | None:
    """The Chromium to drive, or None."""
    given = os.environ.get("SARSALAB_CHROMIUM")
    if given:
        return given if Path(given).exists() else None
    for name in CANDIDATES:
        found = shutil.which(name)
        if found:
            return found
    return None


def why_not() -> str | None:
    """Why the browser tests cannot run here (one line), or None when they can."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "Playwright for Python is not installed (it comes with the test extra)"
    if chromium_path() is None:
        where = os.environ.get("SARSALAB_CHROMIUM") or "chromium on PATH"
        return f"no Chromium ({where}); install Debian's `chromium` package to run them"
    return None


@dataclass
class PageLog:
    """What went wrong while a page was open."""

    console_errors: list[str] = field(default_factory=list)
    page_errors: list[str] = field(default_factory=list)
    failed_requests: list[str] = field(default_factory=list)

    def problems(self) -> list[str]:
        return (
            [f"console error: {m}" for m in self.console_errors]
            + [f"uncaught exception: {m}" for m in self.page_errors]
            + [f"failed request: {m}" for m in self.failed_requests]
        )


def watch(page) -> PageLog:
    """Start recording ``page``'s console errors, exceptions and failed requests."""
    log = PageLog()
    page.on("console", lambda m: log.console_errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: log.page_errors.append(str(e)))
    page.on(
        "requestfailed",
        lambda r: log.failed_requests.append(f"{r.url} ({r.failure})"),
    )
    # a response of 400 or more is a failed request too (file:// pages have none)
    page.on(
        "response",
        lambda r: (
            log.failed_requests.append(f"{r.url} (HTTP {r.status})") if r.status >= 400 else None
        ),
    )
    return log


def open_page(page, path: str | Path) -> PageLog:
    """Open the file ``path`` in ``page`` and wait until it has loaded; the log of it."""
    log = watch(page)
    page.goto(Path(path).resolve().as_uri(), wait_until="load")
    return log


def assert_clean(log: PageLog) -> None:
    problems = log.problems()
    assert not problems, "the page had problems:\n" + "\n".join(problems)


def not_blank(png: bytes, min_colours: int = 3) -> bool:
    """True if the screenshot ``png`` holds at least ``min_colours`` distinct colours (a blank
    page has one).  Decoded with matplotlib, which the package depends on already."""
    import io

    import matplotlib.image as mpimg
    import numpy as np

    img = mpimg.imread(io.BytesIO(png), format="png")
    flat = np.round(img.reshape(-1, img.shape[-1]) * 255).astype(np.uint8)
    return len(np.unique(flat, axis=0)) >= min_colours
