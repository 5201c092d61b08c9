"""Progress lines on stderr for commands that run longer than a few seconds (wall clock; the CLI
only, never control code).
"""

from __future__ import annotations

import math
import sys
import time


class Progress:
    """``label: t = ... / total s (..%)`` (or any :meth:`line`) on stderr, from ``after_s`` wall
    seconds on: redrawn in place on a terminal, a line every ``every_s`` seconds otherwise.
    """

    def __init__(
        self, label: str, total_s: float, after_s: float = 2.0, every_s: float = 5.0
    ) -> None:
        self.label, self.total, self.after, self.every = label, total_s, after_s, every_s
        self.t0 = time.monotonic()
        self.shown = False
        self.last_print = -math.inf
        self.tty = sys.stderr.isatty()

    def __call__(self, sim_t: float) -> None:
        """Report the simulated time reached."""
        frac = min(1.0, sim_t / self.total) if self.total > 0 else 1.0
        self.line(f"t = {sim_t:7.1f} / {self.total:.1f} s ({100 * frac:3.0f} %)")

    def line(self, text: str, final: bool = False) -> None:
        """Show ``label: text``, rate-limited as the class says (a ``final`` line always)."""
        now = time.monotonic() - self.t0
        if not final and (
            now < self.after or (not self.tty and now - self.last_print < self.every)
        ):
            return
        self.last_print, self.shown = now, True
        msg = f"{self.label}: {text}"
        sys.stderr.write(("\r" + msg + "\x1b[K") if self.tty else (msg + "\n"))
        sys.stderr.flush()

    def done(self) -> None:
        """End the progress line."""
        if self.shown and self.tty:
            sys.stderr.write("\n")
            self.shown = False
