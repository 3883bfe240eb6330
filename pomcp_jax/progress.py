"""A minimal progress bar on stderr (redrawn in place on a terminal, a line per 10 % if not)."""

from __future__ import annotations

import sys
import time
from typing import Self


class Progress:
    """`with Progress(total, "episodes") as bar: bar.update(n)`; silent when disabled."""

    def __init__(self, total: int, unit: str, enabled: bool = True, stream=None):
        self.total, self.unit, self.enabled = max(total, 1), unit, enabled
        self.stream = stream or sys.stderr
        self.done, self.start, self._last_decile = 0, time.perf_counter(), -1

    def __enter__(self) -> Self:
        self._draw()
        return self

    def __exit__(self, *exc) -> None:
        if self.enabled and self.stream.isatty():
            self.stream.write("\n")
            self.stream.flush()

    def update(self, n: int = 1) -> None:
        self.done = min(self.done + n, self.total)
        self._draw()

    def _draw(self) -> None:
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.start
        frac = self.done / self.total
        eta = elapsed / frac - elapsed if self.done else float("nan")
        bar = "#" * int(30 * frac)
        line = (f"[{bar:<30}] {self.done}/{self.total} {self.unit} "
                f"{elapsed:6.1f}s elapsed, ETA {eta:6.1f}s")
        if self.stream.isatty():
            self.stream.write("\r" + line)
        elif int(10 * frac) != self._last_decile:
            self._last_decile = int(10 * frac)
            self.stream.write(line + "\n")
        self.stream.flush()
