"""Time spent compiling numba kernels, so that run timings can leave it out.

Every kernel of the package is compiled with ``cache=True``: the first run after an
install compiles it and writes it to ``__pycache__``, later runs load it from there. Only
a real compilation counts here (numba's ``numba:compile`` event), a load from the cache
does not. A listener installed at import adds up the compile time of the process;
:func:`compile_seconds` reads that total, so a run measures the compile time of its own
span as a difference. With :func:`announce_compiles` a compilation also says, on stderr,
which kernels it compiles, because it can take tens of seconds with no other output,
and says it again every :data:`BEAT_S` seconds while it lasts (:func:`heartbeat`).
These lines may come while a progress bar is shown on the terminal (a kernel first used
part-way through a run): :func:`write_line` prints them past it.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from collections.abc import Callable, Iterator
from typing import TextIO

from numba.core import event

BEAT_S = 4.0
"""Seconds between the lines of a long silent stage: a user sees one at least every 5 s."""


def write_line(stream: TextIO, text: str) -> None:
    """Print ``text`` as a line of its own on ``stream``, past any progress bar shown there.

    A tqdm bar on a terminal redraws its line in place: a line printed beside it would be
    appended to the bar and then half overwritten by its next redraw. tqdm's own write
    clears the bars of the stream, prints the line and redraws them below it. Without
    tqdm imported no bar can be shown, and nothing is imported for it.
    """
    tqdm = sys.modules.get("tqdm")
    if tqdm is not None and getattr(tqdm, "tqdm", None) is not None and _is_terminal(stream):
        tqdm.tqdm.write(text, file=stream)
        stream.flush()
    else:
        print(text, file=stream, flush=True)


def _is_terminal(stream: TextIO) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):  # not a file, or one closed since
        return False


@contextlib.contextmanager
def heartbeat(stream: TextIO, line: Callable[[float], str],
              every_s: float | None = None) -> Iterator[None]:
    """While the block runs, print ``line(elapsed seconds)`` on ``stream`` every ``every_s``.

    ``every_s`` None is :data:`BEAT_S`.

    The lines come from a thread of their own, so a stage that never returns to Python
    (a compilation, an encoder) is still seen to go on.
    """
    done = threading.Event()
    started = time.perf_counter()
    interval = BEAT_S if every_s is None else every_s

    def beat() -> None:
        while not done.wait(interval):
            write_line(stream, line(time.perf_counter() - started))

    thread = threading.Thread(target=beat, name="locomotor-heartbeat", daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()


class _CompileClock(event.Listener):
    """Adds up the wall time of the outermost ``numba:compile`` events.

    A kernel compiles the kernels it calls inside its own event, so only depth 0 counts.
    """

    def __init__(self) -> None:
        self.total = 0.0
        self.announce_to: TextIO | None = None
        self.announced: set[str] = set()
        self._depth = 0
        self._started = 0.0
        self._beat: contextlib.ExitStack | None = None

    def on_start(self, event: event.Event) -> None:
        if self._depth == 0:
            self._started = time.perf_counter()
            self._announce(event)
        self._depth += 1

    def on_end(self, event: event.Event) -> None:
        self._depth -= 1
        if self._depth == 0:
            self.total += time.perf_counter() - self._started
            if self._beat is not None:
                self._beat.close()
                self._beat = None

    def _announce(self, event: event.Event) -> None:
        """A line per module whose kernels start compiling, then a beat while it lasts."""
        if self.announce_to is None:
            return
        dispatcher = (event.data or {}).get("dispatcher")
        module = getattr(getattr(dispatcher, "py_func", None), "__module__", None) or "numba"
        if module not in self.announced:
            if not self.announced:
                text = (f"locomotor: compiling the kernels of {module} (once per install; "
                        "later runs load them from the disk cache)...")
            else:
                text = f"locomotor: compiling the kernels of {module}..."
            self.announced.add(module)
            write_line(self.announce_to, text)
        self._beat = contextlib.ExitStack()
        self._beat.enter_context(heartbeat(
            self.announce_to, lambda elapsed: f"locomotor: still compiling {module} "
                                              f"({elapsed:.0f} s)"))


_CLOCK = _CompileClock()
event.register("numba:compile", _CLOCK)


def compile_seconds() -> float:
    """Wall seconds this process has spent compiling numba kernels so far."""
    return _CLOCK.total


def announce_compiles(stream: TextIO | None = sys.stderr) -> None:
    """Say on ``stream`` which module's kernels compile when they do; None stops it."""
    _CLOCK.announce_to = stream


@contextlib.contextmanager
def compiles_announced(stream: TextIO | None) -> Iterator[None]:
    """Within the block, compilations are announced on ``stream`` (None: not at all).

    The stream is let go of at the end, so that a compilation after the block (a later
    library call) never writes to a stream that may have been closed since.
    """
    before = _CLOCK.announce_to
    announce_compiles(stream)
    try:
        yield
    finally:
        announce_compiles(before)
