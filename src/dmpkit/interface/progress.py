"""A small progress bar on stderr (no dependencies)."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """Count finished steps of a job and show them as a bar.

    On a terminal the bar is redrawn in place; elsewhere (a log file, CI) a line is printed at
    every tenth of the job, so logs stay short.
    """

    def __init__(
        self, total: int, label: str = "", *, stream: TextIO | None = None, enabled: bool = True
    ) -> None:
        self.total = max(int(total), 1)
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.done = 0
        self.started = time.perf_counter()
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_decile = -1

    def step(self, note: str = "") -> None:
        """Begin the next step (the previous one is done); ``note`` says what it is."""
        self._show(self.done, note)
        self.done = min(self.done + 1, self.total)

    def note(self, note: str) -> None:
        """Show a new note for the step in progress, without counting a step."""
        if self._tty:
            self._show(max(self.done - 1, 0), note)

    def finish(self, note: str = "done") -> None:
        """Mark the whole job done."""
        self.done = self.total
        self._show(self.total, note)

    def _show(self, done: int, note: str) -> None:
        if not self.enabled:
            return
        fraction = done / self.total
        elapsed = time.perf_counter() - self.started
        width = 28
        filled = round(width * fraction)
        bar = "#" * filled + "-" * (width - filled)
        text = f"{self.label} [{bar}] {done:>3}/{self.total} {elapsed:5.1f}s  {note}"
        if self._tty:
            self.stream.write("\r" + text[:110].ljust(110))
            if done == self.total:
                self.stream.write("\n")
        else:
            decile = int(10 * fraction)
            if decile == self._last_decile and done != self.total:
                return
            self._last_decile = decile
            self.stream.write(text + "\n")
        self.stream.flush()
