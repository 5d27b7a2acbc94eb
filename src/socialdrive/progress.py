"""Progress of long work, the one convention of every command that runs more than a few seconds:
a tqdm bar when stderr is a terminal; otherwise (a log file, a pipe) a plain line every
`1/PLAIN_LINES` of the work, never carriage returns."""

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
                 enabled: bool | None = True, unit_scale: bool = False) -> None:
        """`enabled` False: silent (a caller that draws its own progress); None: the bar on a
        terminal, nothing otherwise (a library call whose caller did not ask for progress).
        `unit_scale`: counts shown with SI prefixes (bytes: 12.3 MB)."""
        self.desc, self.total, self.unit, self.t0 = desc, total, unit, time.perf_counter()
        terminal = is_terminal(sys.stderr)
        self.enabled = terminal if enabled is None else enabled
        self.unit_scale = unit_scale
        self.every = max(1, total // PLAIN_LINES)
        self.done = initial
        self.bar = None
        if self.enabled and terminal:
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=initial, desc=desc, unit=unit,
                            unit_scale=unit_scale, dynamic_ncols=True)

    def update(self, n: int = 1, **postfix: str) -> None:
        self.done += n
        if self.bar is not None:
            self.bar.update(n)
            if postfix:
                self.bar.set_postfix(**postfix)
        elif self.enabled and (self.done % self.every < n or self.done == self.total):
            extra = "".join(f", {k} {v}" for k, v in postfix.items())
            counts = (f"{self.done / 1e6:.1f}/{self.total / 1e6:.1f} M{self.unit}"
                      if self.unit_scale else f"{self.done}/{self.total} {self.unit}")
            print(f"{self.desc}: {counts}{extra}, "
                  f"{time.perf_counter() - self.t0:.0f} s", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
