"""What the run commands share: the run options generated from :class:`~ruledsl.run.spec.RunSpec`,
the one ``NAME=VALUE`` reader and the one progress bar.

:func:`add_run_options` adds one option per RunSpec field (its flag, type, default and help come
from the field's :class:`~ruledsl.run.spec.Option`); :func:`run_settings` reads back those the user
gave, as RunSpec keyword arguments.  A field whose option is ``"own"`` (the rule file, the plant,
its options, the output) is declared by each command itself.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from typing import Any, TextIO

from ..errors import UsageError

__all__ = ["ProgressBar", "add_run_options", "eta_text", "parse_assignments", "run_settings"]


def parse_assignments(items: list[str], option: str) -> dict[str, str]:
    """``["a=1", "b.c=x y"]`` -> ``{"a": "1", "b.c": "x y"}``; a missing ``=`` is a UsageError."""
    out: dict[str, str] = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise UsageError(f"{option} {item!r}: expected NAME=VALUE")
        out[name] = value.strip()
    return out


def _value_type(name: str) -> type:
    from typing import get_type_hints

    from ..run.spec import RunSpec

    hint = get_type_hints(RunSpec)[name]
    return hint if hint in (int, float) else str


def _generated(skip: tuple[str, ...] | set[str] = ()) -> list[tuple[str, Any, Any]]:
    from ..run.spec import run_options

    return [(name, o, default) for name, o, default in run_options()
            if o.cli != "own" and o.flag is not None and name not in skip]


def add_run_options(p: argparse.ArgumentParser, *, skip: tuple[str, ...] | set[str] = ()) -> None:
    """One option per RunSpec field (but ``skip`` and the ``"own"`` ones), named by its Option.

    Every option's argparse default is None (not given: the run's default, shown in the help), so
    :func:`run_settings` hands on only what the user said.
    """
    for name, o, default in _generated(skip):
        kw: dict[str, Any] = {"dest": name, "default": None}
        text = o.help
        if o.cli == "value":
            kw.update(type=_value_type(name), metavar=o.metavar)
            if default is not None:
                text += f" (default: {default:g})" if isinstance(default, float) else f" (default: {default})"
        elif o.cli == "assign":
            kw.update(action="append", metavar=o.metavar)
        elif o.cli == "switch":
            kw.update(action="store_const", const=True)
        elif o.cli == "no":
            kw.update(action="store_const", const=False)
        else:  # pragma: no cover - a new kind of option
            raise ValueError(f"RunSpec.{name}: unknown option kind {o.cli!r}")
        p.add_argument(o.flag, help=text, **kw)


def run_settings(args: argparse.Namespace, *, skip: tuple[str, ...] | set[str] = ()) -> dict[str, Any]:
    """RunSpec keyword arguments of the generated options the user gave (``NAME=VALUE`` ones read)."""
    out: dict[str, Any] = {}
    for name, o, _default in _generated(skip):
        v = getattr(args, name, None)
        if v is None:
            continue
        out[name] = parse_assignments(v, o.flag) if o.cli == "assign" else v
    return out


def eta_text(seconds: float | None) -> str:
    """``1h05m``, ``4m10s``; ``--`` when nothing tells yet."""
    if seconds is None:
        return "--"
    s = round(seconds)
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


class ProgressBar:
    """The one progress line of the commands, on a terminal only (a CI log or a pipe gets nothing).

    Writes when ``stream`` (default stderr) is a TTY, or with ``force`` (``enabled`` decides
    outright), with ``\r`` over the last line and no dependency.  Two feeds draw it:

    * ``bar(info)``, a run's ``progress`` callback (:func:`ruledsl.run.run`): cycles done,
      simulated time, phase, speed, at most ~10 times a second; the fraction counts cycles and,
      within the current one, the time against the mean length of the cycles before it
      (``guess_cycle_s`` before the first ends); then the files being written (``stage``);
    * ``bar.runs(done, failed, total)``, a sweep's: runs done and failed, and the time left.
    """

    WIDTH = 24

    def __init__(self, stream: TextIO | None = None, *, force: bool = False, enabled: bool | None = None,
                 width: int | None = None, guess_cycle_s: float = 30.0):
        self.stream = stream or sys.stderr
        tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.enabled = (force or tty) if enabled is None else enabled
        self.width = width or self.WIDTH
        self.guess = guess_cycle_s
        self.last_draw = 0.0
        self.shown = False
        self._len_last = 0
        self.cycle_starts: dict[int, float] = {1: 0.0}  # a run's: the first cycle starts at t = 0
        self.t0 = time.monotonic()  # a sweep's: when the first count came
        self.start_done: int | None = None

    # ------------------------------------------------------------------ drawing
    def cells(self, frac: float) -> str:
        """``[######------]`` for a fraction in [0, 1]."""
        filled = int(self.width * min(1.0, max(0.0, frac)))
        return "[" + "#" * filled + "-" * (self.width - filled) + "]"

    def draw(self, text: str, end: str = "") -> None:
        """The one writer: ``text`` over the last line (padded to wipe a longer one)."""
        if not self.enabled:
            return
        padded, self._len_last = text.ljust(self._len_last), len(text)
        self.stream.write("\r" + padded + end)
        self.stream.flush()
        self.shown = not end
        if end:
            self._len_last = 0

    def finish(self) -> None:
        """Wipe the line (a run's bar at its end)."""
        if self.enabled and self.shown:
            self.stream.write("\r" + " " * self._len_last + "\r")
            self.stream.flush()
            self.shown = False
            self._len_last = 0

    def _due(self, force: bool = False) -> bool:
        now = time.monotonic()
        if not force and now - self.last_draw < 0.1:
            return False
        self.last_draw = now
        return True

    # ------------------------------------------------------------------ a run
    def __call__(self, info: dict) -> None:
        if not self.enabled:
            return
        if info.get("done"):
            self.finish()
            return
        if "stage" in info:  # the simulation is over; figures or a plant's artifacts are being written
            self.stage(info)
            return
        cycle, cycles, t = int(info["cycle"]), int(info["cycles"]), float(info["t"])
        self.cycle_starts.setdefault(cycle, t)
        if not self._due():
            return
        starts = [self.cycle_starts[c] for c in sorted(self.cycle_starts)]
        lengths = [b - a for a, b in itertools.pairwise(starts)]
        est = sum(lengths) / len(lengths) if lengths else self.guess
        within = min(0.99, (t - self.cycle_starts[cycle]) / est) if est > 0 else 0.0
        frac = (cycle - 1 + within) / max(1, cycles)
        wall = float(info.get("wall_s", 0.0))
        speed = f"{t / wall:5.1f}x" if wall > 0 else "   -  "
        self.draw(f"{self.cells(frac)} cycle {cycle}/{cycles}  t {t:6.1f} s  "
                  f"{str(info.get('phase', ''))[:14]:<14} {speed}")

    def stage(self, info: dict) -> None:
        """``[#####---] writing animation.gif  34/171``: the file being written, a full bar when the
        writer does not count its steps."""
        step, steps = info.get("step"), info.get("steps")
        counted = isinstance(steps, int) and steps > 0 and isinstance(step, int)
        if not self._due(force=not (counted and 0 < step < steps)):
            return
        frac = step / steps if counted else 1.0
        count = f"  {step}/{steps}" if counted else ""
        self.draw(f"{self.cells(frac)} writing {info['stage']}{count}")

    # ------------------------------------------------------------------ a sweep
    def line(self, done: int, failed: int, total: int, now: float | None = None) -> str:
        """``sweep [###---] 3/10 done, 0 failed, 1m10s left`` (the time left from the runs done
        since the first count)."""
        now = time.monotonic() if now is None else now
        if self.start_done is None:
            self.start_done = done
            self.t0 = now
        ran = done - self.start_done
        eta = (now - self.t0) / ran * (total - done) if ran > 0 else None
        frac = done / total if total else 1.0
        return f"sweep {self.cells(frac)} {done}/{total} done, {failed} failed, {eta_text(eta)} left"

    def runs(self, done: int, failed: int, total: int) -> None:
        """A sweep's ``progress(done, failed, total)``; the last count ends the line."""
        text = self.line(done, failed, total)
        self.draw(text, "\n" if done >= total else "")
