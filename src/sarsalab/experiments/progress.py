"""A tiny dependency-free progress bar for long sweeps.

On a terminal the bar redraws in place (``\\r``) at most ~10 times a second. On anything else
(CI logs, files, pipes) it writes a plain line at most every 5 seconds plus one final line, so a
thousand-run sweep adds a handful of log lines rather than a thousand.

Example line::

    fig4.2 [#####...............] 12/50 (24%) 1m03s elapsed, eta 3m20s  2 diverged
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from types import TracebackType
from typing import TextIO

__all__ = ["Progress", "format_duration"]

_BAR_WIDTH = 20
_TTY_INTERVAL = 0.1
_LOG_INTERVAL = 5.0


def format_duration(seconds: float) -> str:
    """Format a duration compactly: ``42s``, ``1m03s``, ``2h05m``."""
    s = max(0, int(round(seconds)))
    if s < 60:
        return f"{s}s"
    if s < 3600:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s // 3600}h{(s % 3600) // 60:02d}m"


class Progress:
    """Progress over ``total`` items; use as a context manager and call :meth:`update`.

    Args:
        total: number of items expected.
        desc: short label printed in front of the bar.
        stream: where to write (default: ``sys.stderr`` at construction time, so redirected or
            captured stderr is honoured); redraws in place only if ``stream.isatty()``.
        enabled: False prints nothing; None (default) means enabled whenever there is a stream.
        clock: monotonic time source (seconds); injectable so tests need not sleep.
    """

    def __init__(
        self,
        total: int,
        desc: str = "",
        stream: TextIO | None = None,
        enabled: bool | None = None,
        *,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.total = max(0, int(total))
        self.desc = desc
        if stream is None:
            stream = sys.stderr  # may itself be None, e.g. under pythonw
        self.stream = stream
        self.enabled = stream is not None and (enabled is None or bool(enabled))
        self.count = 0
        self.info = ""
        self._clock = clock
        self._start = clock()
        self._last_draw = self._start
        self._last_len = 0
        self._closed = False
        try:
            self._tty = bool(stream is not None and stream.isatty())
        except (AttributeError, ValueError):  # no isatty, or a closed stream
            self._tty = False
        if self.enabled and self._tty:
            self._draw(self._start)  # show the empty bar at once; a first run may take minutes

    # -- public -----------------------------------------------------------------------------

    def update(self, n: int = 1, info: str = "") -> None:
        """Advance by ``n`` items; a non-empty ``info`` replaces the trailing info text."""
        self.count += n
        if info:
            self.info = info
        if not self.enabled or self._closed:
            return
        now = self._clock()
        interval = _TTY_INTERVAL if self._tty else _LOG_INTERVAL
        if now - self._last_draw >= interval:
            self._draw(now)

    def close(self) -> None:
        """Write the final state (always, even after an interrupt) and end the line."""
        if self._closed:
            return
        self._closed = True
        if self.enabled:
            self._draw(self._clock(), final=True)

    def __enter__(self) -> Progress:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def line(self, now: float | None = None) -> str:
        """The current progress line (without ``\\r`` or newline)."""
        now = self._clock() if now is None else now
        elapsed = now - self._start
        frac = min(1.0, self.count / self.total) if self.total else 1.0
        filled = int(frac * _BAR_WIDTH)
        bar = "#" * filled + "." * (_BAR_WIDTH - filled)
        if self.count >= self.total:
            eta = "done"
        elif self.count > 0:
            eta = "eta " + format_duration(elapsed / self.count * (self.total - self.count))
        else:
            eta = "eta ?"
        text = (
            f"[{bar}] {self.count}/{self.total} ({frac:.0%}) "
            f"{format_duration(elapsed)} elapsed, {eta}"
        )
        if self.desc:
            text = f"{self.desc} {text}"
        if self.info:
            text = f"{text}  {self.info}"
        return text

    # -- internals --------------------------------------------------------------------------

    def _draw(self, now: float, final: bool = False) -> None:
        assert self.stream is not None
        text = self.line(now)
        try:
            if self._tty:
                pad = " " * max(0, self._last_len - len(text))
                self.stream.write("\r" + text + pad + ("\n" if final else ""))
                self._last_len = len(text)
            else:
                self.stream.write(text + "\n")
            self.stream.flush()
        except (OSError, ValueError):  # closed or broken stream: progress is never worth a crash
            self.enabled = False
        self._last_draw = now
