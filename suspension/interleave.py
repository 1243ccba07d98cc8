"""Jobs that advance a chunk at a time (generators), run in turn on a few threads.

A sweep's fleets (``sweep.batch_chunks``) yield after each simulated second. Here each thread takes
the job that has waited longest, advances it one chunk and puts it back, so every live job moves
at the same pace and they end together: a core that the machine slows for a while costs its share
of the work, not an idle core at the end. At most ``live`` jobs are started at once (each holds a
fleet's model and arrays); the next starts when one ends.
"""

from __future__ import annotations

import queue
import threading
from collections import deque
from collections.abc import Callable, Generator, Hashable, Iterable, Iterator
from typing import Any

Job = tuple[Hashable, Callable[[], Generator[Any, None, Any]]]


class Interleaved:
    """Run ``jobs`` (key, a function that makes the job's generator) on ``threads`` threads, at most
    ``live`` started at once. Iterate for (key, what the generator returned, or the exception it
    raised) as each job ends; ``stop`` ends the threads after the chunks they are running.
    ``on_chunk(key, value)``, if given, is called on the job's thread with what it yielded after
    each chunk but its last."""

    def __init__(self, jobs: Iterable[Job], threads: int, live: int,
                 on_chunk: Callable[[Hashable, Any], None] | None = None) -> None:
        if threads < 1 or live < threads:
            raise ValueError(f"need threads >= 1 and live >= threads, got threads={threads}, live={live}")
        self._waiting: deque[Job] = deque(jobs)
        self._total = len(self._waiting)
        self._ready: deque[tuple[Hashable, Generator]] = deque()  # started, between chunks
        self._live, self._max_live = 0, live
        self._lock = threading.Lock()
        self._done: queue.SimpleQueue = queue.SimpleQueue()
        self._stop = threading.Event()
        self._on_chunk = on_chunk
        self._threads = [threading.Thread(target=self._work, name=f"sweep_{i}", daemon=True) for i in range(threads)]
        for t in self._threads:
            t.start()

    def _take(self) -> tuple[Hashable, Generator] | None:
        with self._lock:
            if self._waiting and self._live < self._max_live:  # start jobs first: all live ones then keep pace
                key, make = self._waiting.popleft()
                self._live += 1
                return key, make()
            if self._ready:
                return self._ready.popleft()
            # Nothing waits: every live job is on another thread, which carries it on to its end.
            return None

    def _work(self) -> None:
        while not self._stop.is_set():
            item = self._take()
            if item is None:
                return
            key, job = item
            try:
                value = next(job)
            except StopIteration as done:
                self._end(key, done.value)
            except BaseException as exc:  # noqa: BLE001  (handed to the caller, which decides)
                self._end(key, exc)
            else:
                if self._on_chunk is not None:
                    self._on_chunk(key, value)
                with self._lock:
                    self._ready.append((key, job))

    def _end(self, key: Hashable, value: Any) -> None:
        with self._lock:
            self._live -= 1
        self._done.put((key, value))

    def __iter__(self) -> Iterator[tuple[Hashable, Any]]:
        for _ in range(self._total):
            while True:
                try:
                    yield self._done.get(timeout=0.2)  # a timeout, so that Ctrl-C is seen at once
                    break
                except queue.Empty:
                    if not any(t.is_alive() for t in self._threads) and self._done.empty():
                        return  # stopped
        self.stop()

    def stop(self) -> None:
        """End the threads once their current chunks are done; jobs not finished are dropped."""
        self._stop.set()
        for t in self._threads:
            t.join()
