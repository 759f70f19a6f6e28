"""Background threads of the pipeline: a decoder and the pose network that read ahead, and a
renderer that writes behind.

They run in threads with bounded queues, so decoding, inference, tracking and encoding overlap
while memory stays bounded. An error in any of them is handed to the main loop, which stops
everything and re-raises it; the main loop's own errors stop them too (:meth:`close`).
"""

from __future__ import annotations

import contextlib
import queue
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from typing import Any

_END = object()


class _Failure:
    def __init__(self, exc: BaseException) -> None:
        self.exc = exc


class ReadAhead:
    """Iterate ``source`` in a thread (called ``mtvideo-<name>``), ``depth`` items ahead of the
    consumer. ``source`` may itself read from another :class:`ReadAhead`: a chain of stages, each
    in its own thread."""

    def __init__(self, source: Iterable[Any], depth: int = 8, name: str = "decode") -> None:
        self._queue: queue.Queue = queue.Queue(maxsize=depth)
        self._stop = threading.Event()
        self._ready = threading.Event()
        self.busy_s = 0.0
        self._thread = threading.Thread(
            target=self._run, args=(source,), daemon=True, name=f"mtvideo-{name}"
        )
        self._thread.start()

    def _put(self, item: Any) -> bool:
        while not self._stop.is_set():
            try:
                self._queue.put(item, timeout=0.1)
                self._ready.set()
                return True
            except queue.Full:
                continue
        return False

    def wait_ready(self, timeout: float | None = None) -> bool:
        """Block until the first item (or the end, or an error) is waiting for the consumer,
        without taking it; False if ``timeout`` ran out first."""
        return self._ready.wait(timeout)

    def _run(self, source: Iterable[Any]) -> None:
        try:
            it = iter(source)
            while not self._stop.is_set():
                t0 = time.perf_counter()
                try:
                    item = next(it)
                except StopIteration:
                    break
                self.busy_s += time.perf_counter() - t0
                if not self._put(item):
                    return
            self._put(_END)
        except BaseException as exc:  # handed to the consumer
            self._put(_Failure(exc))

    def __iter__(self) -> Iterator[Any]:
        while True:
            item = self._queue.get()
            if item is _END:
                return
            if isinstance(item, _Failure):
                raise item.exc
            yield item

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)

    def __enter__(self) -> ReadAhead:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class WriteBehind:
    """Run ``work(item)`` in a thread for each submitted item, in order."""

    def __init__(self, work: Callable[[Any], None], depth: int = 8) -> None:
        self._work = work
        self._queue: queue.Queue = queue.Queue(maxsize=depth)
        self._error: BaseException | None = None
        self.busy_s = 0.0
        self._thread = threading.Thread(target=self._run, daemon=True, name="mtvideo-render")
        self._thread.start()

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            if item is _END:
                return
            if self._error is not None:
                continue  # drain after a failure
            t0 = time.perf_counter()
            try:
                self._work(item)
            except BaseException as exc:
                self._error = exc
            self.busy_s += time.perf_counter() - t0

    def submit(self, item: Any) -> None:
        if self._error is not None:
            raise self._error
        self._queue.put(item)

    def finish(self) -> None:
        """Wait until every submitted item is done; re-raise the first error."""
        self._queue.put(_END)
        self._thread.join()
        if self._error is not None:
            raise self._error

    def close(self) -> None:
        """Stop without waiting for the rest (after a failure elsewhere); gives up after 10 s
        on work that hangs, never blocking on a full queue."""
        if self._thread.is_alive():
            self._error = self._error or RuntimeError("stopped")
            with contextlib.suppress(queue.Full):
                self._queue.put(_END, timeout=10)
            self._thread.join(timeout=10)


class WarmUp:
    """Run ``work`` (the imports a later step will need) in a daemon thread now, while the pose
    network keeps a core busy without holding the GIL. Errors are dropped: the step that needs
    the imports raises them itself, where they belong. :meth:`wait` joins the thread, so a run
    that ends early never leaves it importing while the interpreter shuts down."""

    def __init__(self, work: Callable[[], Any], name: str) -> None:
        self._thread = threading.Thread(
            target=self._run, args=(work,), daemon=True, name=f"mtvideo-warm-{name}"
        )
        self._thread.start()

    @staticmethod
    def _run(work: Callable[[], Any]) -> None:
        with contextlib.suppress(BaseException):
            work()

    def wait(self, timeout: float | None = None) -> None:
        self._thread.join(timeout)


#: how long a thread running Python keeps the GIL before one waiting for it gets a turn, while
#: the pipeline's threads run (CPython's default is 5 ms)
SWITCH_INTERVAL_S = 0.0005


@contextlib.contextmanager
def quick_gil_handover(interval_s: float = SWITCH_INTERVAL_S) -> Iterator[None]:
    """Shorten the interpreter's switch interval while the pipeline's threads run, then restore it.

    The pose network gives up the GIL for every operator and needs it back between them (a
    YOLO11n-pose forward is a few hundred such calls). While another thread runs Python (the
    tracker, an import warming up in the background), each hand-back waits up to the switch
    interval, which at CPython's 5 ms default slows the network by a few per cent whenever the
    main thread is busy (``benchmarks/process.py``); at 0.5 ms the wait is ten times shorter, and
    the extra switches cost the Python threads far less than the network gains.
    """
    previous = sys.getswitchinterval()
    sys.setswitchinterval(interval_s)
    try:
        yield
    finally:
        sys.setswitchinterval(previous)
