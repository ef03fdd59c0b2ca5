"""Progress bars: the one helper every long run uses (sweeps, batched modes, animations, symbolic, codegen).

:func:`bar` returns a :class:`Bar`: a `tqdm <https://tqdm.github.io>`_ bar with
rate and ETA (``42%|████▏     | 420/1000 [00:02<00:03, 180.5 sample/s]``) on
``stream`` (default stderr) when that stream is a terminal and the caller did not
ask for quiet; otherwise a silent object with the same methods, so callers never
test.  Nothing is ever written to a stream that is not a terminal, so captured
output (pipes, files, tests) holds no bar.  tqdm is imported only when a bar is
actually shown (``import linkwork`` never imports it).

``bar(total, label, enabled=True, stream=None, unit="it", tick=False)`` → a Bar with
``update(n=1)``, ``close()``, ``set(text)`` (a postfix, e.g. the current stage),
``shown`` and ``done``; a Bar is a context manager, and :func:`track` wraps an
iterable (``for x in track(xs, "frames")``).  ``tick=True`` redraws the bar twice a
second from a background thread, so the elapsed time runs on during one long call
that cannot report steps (a homotopy solve, a simplification).

>>> import io
>>> b = bar(10, "work", stream=io.StringIO())     # not a terminal: silent
>>> b.update(4); b.close(); (b.shown, b.done)
(False, 4)
>>> list(track(range(3), "silent", enabled=False))
[0, 1, 2]
"""

from __future__ import annotations

import sys
import threading
from typing import Iterable, Iterator

__all__ = ["Bar", "bar", "track", "is_terminal"]


def is_terminal(stream) -> bool:
    """True when ``stream`` says it is a terminal (``isatty()``); False for pipes, files, StringIO."""
    isatty = getattr(stream, "isatty", None)
    try:
        return bool(isatty()) if callable(isatty) else False
    except (ValueError, OSError):          # a closed stream
        return False


class Bar:
    """A progress bar of ``total`` steps labelled ``label``: tqdm on a terminal, silent otherwise.

    ``update(n)`` adds n steps done, ``set(text)`` shows a short status after the
    bar, ``close()`` ends the line.  ``shown`` tells whether anything is drawn.
    """

    def __init__(self, total, label: str = "", enabled: bool = True, stream=None, unit: str = "it",
                 tick: bool = False):
        self.total = None if total is None else max(int(total), 0)
        self.stream = sys.stderr if stream is None else stream
        self.shown = bool(enabled) and is_terminal(self.stream)
        self.done = 0
        self._tqdm = None
        self._stop = threading.Event()
        if self.shown:
            from tqdm import tqdm

            self._tqdm = tqdm(total=self.total, desc=label.strip() or None, file=self.stream, unit=unit,
                              dynamic_ncols=True, mininterval=0.1, leave=True)
            if tick:
                threading.Thread(target=self._ticker, name="linkwork-progress", daemon=True).start()

    def _ticker(self) -> None:
        while not self._stop.wait(0.5):
            t = self._tqdm
            if t is None:
                return
            t.refresh()

    def update(self, n: int = 1) -> None:
        self.done += int(n)
        if self._tqdm is not None:
            self._tqdm.update(int(n))

    def set(self, text: str) -> None:
        if self._tqdm is not None:
            self._tqdm.set_postfix_str(text, refresh=True)

    def close(self) -> None:
        self._stop.set()
        if self._tqdm is not None:
            self._tqdm.close()
            self._tqdm = None

    def __enter__(self) -> "Bar":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def bar(total, label: str = "", enabled: bool = True, stream=None, unit: str = "it", tick: bool = False) -> Bar:
    """A :class:`Bar` of ``total`` steps (None: unknown), shown only on a terminal and when ``enabled``."""
    return Bar(total, label, enabled, stream, unit, tick)


def track(items: Iterable, label: str = "", enabled: bool = True, stream=None, unit: str = "it",
          total=None) -> Iterator:
    """Iterate over ``items`` with a :class:`Bar` (``total`` defaults to ``len(items)`` when it has one)."""
    if total is None and hasattr(items, "__len__"):
        total = len(items)
    with Bar(total, label, enabled, stream, unit) as b:
        for x in items:
            yield x
            b.update()
