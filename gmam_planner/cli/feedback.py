"""The live line `gmam plan --action` shows while the planner searches: a bar over the time
budget, the best plan so far and the work done."""
from __future__ import annotations

import sys
from typing import Any, TextIO

BAR_WIDTH = 24


def feedback_text(fb: Any, budget: float) -> str:
    """One line for an action feedback message; ``budget`` (s) scales the bar (0: no bar)."""
    if budget > 0:
        filled = min(BAR_WIDTH, int(round(BAR_WIDTH * fb.elapsed / budget)))
        head = f"[{'#' * filled}{'.' * (BAR_WIDTH - filled)}] {fb.elapsed:5.1f}/{budget:g} s"
    else:
        head = f"{fb.elapsed:5.1f} s"
    best = (f"best {fb.best_path_duration:.2f} s ({fb.best_transitions} transitions, "
            f"{fb.improvements} better after the first)" if fb.has_plan else "no plan yet")
    return f"{head}  {best}  {fb.expansions} expansions"


class FeedbackLine:
    """Rewrites one line on a terminal; elsewhere (a log, a pipe) prints a line whenever the
    best plan changes, so the output stays short."""

    def __init__(self, budget: float, stream: TextIO = sys.stderr):
        self.budget, self.stream = budget, stream
        self.tty = stream.isatty()
        self._last_key: tuple | None = None
        self._width = 0

    def __call__(self, fb: Any) -> None:
        text = feedback_text(fb, self.budget)
        if self.tty:
            self.stream.write("\r" + text.ljust(self._width))
            self._width = len(text)
        else:
            key = (fb.has_plan, fb.improvements)
            if key == self._last_key:
                return
            self._last_key = key
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.tty and self._width:
            self.stream.write("\n")
            self.stream.flush()


__all__ = ["FeedbackLine", "feedback_text"]
