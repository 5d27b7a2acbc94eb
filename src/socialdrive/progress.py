"""Progress of long work: a tqdm bar when stderr is a terminal; otherwise (a log file, a pipe)
a plain line every `1/PLAIN_LINES` of the work, never carriage returns."""

from __future__ import annotations

import sys
import time

#: without a terminal, a task prints this many progress lines (every 5 %)
PLAIN_LINES = 20


def is_terminal(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


class Progress:
    """`update(done, **postfix)` after each unit of work; `close()` at the end."""

    def __init__(self, total: int, desc: str, initial: int = 0, unit: str = "ep",
                 enabled: bool = True) -> None:
        """`enabled` False: silent (a caller that draws its own progress)."""
        self.desc, self.total, self.unit, self.t0 = desc, total, unit, time.perf_counter()
        self.enabled = enabled
        self.every = max(1, total // PLAIN_LINES)
        self.done = initial
        self.bar = None
        if enabled and is_terminal(sys.stderr):
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=initial, desc=desc, unit=unit,
                            dynamic_ncols=True)

    def update(self, n: int = 1, **postfix: str) -> None:
        self.done += n
        if self.bar is not None:
            self.bar.update(n)
            if postfix:
                self.bar.set_postfix(**postfix)
        elif self.enabled and (self.done % self.every < n or self.done == self.total):
            extra = "".join(f", {k} {v}" for k, v in postfix.items())
            print(f"{self.desc}: {self.done}/{self.total} {self.unit}{extra}, "
                  f"{time.perf_counter() - self.t0:.0f} s", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
