"""Console progress for a run, measured in simulated time."""

from __future__ import annotations

import math
import sys
import time as _time


class Progress:
    """One-line progress bar; silent for runs shorter than ``min_seconds``."""

    REDRAW_SECONDS = 0.2  # a terminal redraw faster than this is just flicker
    BAR_WIDTH = 24

    def __init__(self, end_time: float, stream=sys.stderr, min_seconds: float = 2.0):
        self.end_time = float(end_time)
        self.stream = stream
        self.min_seconds = float(min_seconds)
        self._start = _time.monotonic()
        self._tty = _isatty(stream)
        self._micro = _micro_sign(stream)
        self._last_draw = -math.inf
        self._last_decile = -1
        self._width = 0
        self._state: tuple[float, int] | None = None
        self._shown: tuple[float, int] | None = None  # state of the last output
        self._printed = False
        self._closed = False

    def update(self, time: float, step: int) -> None:
        self._state = (time, step)
        now = _time.monotonic()
        if self._closed or now - self._start < self.min_seconds:
            return
        if self._tty:
            if now - self._last_draw >= self.REDRAW_SECONDS:
                self._redraw(now)
        else:
            # Logs and CI: a handful of lines, not a flood of "\r" frames.
            decile = int(self._fraction(time) * 10)
            if decile > self._last_decile:
                self._last_decile = decile
                self._write(self._line(now, bar=False) + "\n")

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if not self._printed:
            return
        # The last update may have been throttled; show where the run ended.
        if self._tty:
            self._redraw(_time.monotonic())
            self._write("\n")
        elif self._state != self._shown:
            self._write(self._line(_time.monotonic(), bar=False) + "\n")

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------------

    def _fraction(self, time: float) -> float:
        if self.end_time <= 0:
            return 1.0
        return min(max(time / self.end_time, 0.0), 1.0)

    def _line(self, now: float, bar: bool) -> str:
        time, step = self._state
        frac = self._fraction(time)
        elapsed = now - self._start
        eta = _clock(elapsed * (1 - frac) / frac) if frac > 0 else "?"
        text = (f"{100 * frac:5.1f} %  step {step}  t = {time * 1e6:.3f} {self._micro}s"
                f"  elapsed {_clock(elapsed)}  ETA {eta}")
        if bar:
            filled = int(frac * self.BAR_WIDTH)
            text = "[" + "#" * filled + "." * (self.BAR_WIDTH - filled) + "] " + text
        return text

    def _redraw(self, now: float) -> None:
        line = self._line(now, bar=True)
        # Pad over the remains of a longer previous line.
        self._write("\r" + line.ljust(self._width))
        self._width = len(line)
        self._last_draw = now

    def _write(self, text: str) -> None:
        self._shown = self._state
        self.stream.write(text)
        self.stream.flush()
        self._printed = True


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    return f"{hours}:{rest // 60:02d}:{rest % 60:02d}"


def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def _micro_sign(stream) -> str:
    # An ASCII-only console would raise UnicodeEncodeError mid-run on "µ".
    encoding = getattr(stream, "encoding", None)
    if not encoding:
        return "µ"
    try:
        "µ".encode(encoding)
        return "µ"
    except (UnicodeEncodeError, LookupError):
        return "u"
