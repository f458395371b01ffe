"""A progress bar in cases (or frames), with cases per second and the time left (rich)."""

from __future__ import annotations

import time

__all__ = ["CasesProgress"]


class CasesProgress:
    """``with CasesProgress(total, done) as bar: bar.advance(n)``; silent when not enabled.
    ``unit``: what is counted ("cases", or "frames" of an animation); ``stderr``: the bar on
    stderr (when stdout carries the command's output, e.g. JSON)."""

    def __init__(self, total: int, done: int = 0, enabled: bool = True, unit: str = "cases",
                 stderr: bool = False):
        self.total = total
        self.unit = unit
        self.stderr = stderr
        self.done = min(total, done)
        self.start_done = self.done
        self.enabled = enabled

    def __enter__(self):
        self.t0 = time.perf_counter()
        if self.enabled:
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeRemainingColumn,
            )

            self.progress = Progress(TextColumn(self.unit), BarColumn(), MofNCompleteColumn(),
                                     TextColumn("{task.fields[rate]}"), TimeRemainingColumn(),
                                     **({"console": Console(stderr=True)} if self.stderr else {}))
            self.progress.__enter__()
            self.task = self.progress.add_task(self.unit, total=self.total,
                                               completed=self.done, rate="")
        return self

    def __exit__(self, *exc):
        if self.enabled:
            self.progress.__exit__(*exc)
        return False

    def advance(self, cases: int) -> None:
        self.done = min(self.total, self.done + cases)
        if self.enabled:
            fresh = self.done - self.start_done
            rate = fresh / max(time.perf_counter() - self.t0, 1e-9)
            self.progress.update(self.task, completed=self.done,
                                 rate=f"{rate:.0f} {self.unit}/s" if fresh else "")
