"""A small stage-by-stage progress display on stderr for long CLI runs."""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TextIO

__all__ = ["Progress"]


class Progress:
    """Prints ``[  12.3 s] stage ... done in 1.2 s`` lines; silent when not enabled."""

    def __init__(self, enabled: bool = True, stream: TextIO | None = None) -> None:
        self.enabled = enabled
        self._stream = stream if stream is not None else sys.stderr
        self._start = time.perf_counter()
        self.timings_s: dict[str, float] = {}

    def note(self, text: str) -> None:
        """One free-form progress line."""
        if self.enabled:
            elapsed = time.perf_counter() - self._start
            print(f"[{elapsed:7.1f} s] {text}", file=self._stream, flush=True)

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        """Time a named stage; its duration is kept in ``timings_s`` whether or not shown."""
        self.note(f"{name} ...")
        began = time.perf_counter()
        try:
            yield
        finally:
            took = time.perf_counter() - began
            self.timings_s[name] = self.timings_s.get(name, 0.0) + took
            self.note(f"{name} done in {took:.2f} s")
