"""Jobs advanced a chunk at a time in turn on a few threads (``suspension.interleave``)."""

from __future__ import annotations

import threading
import time

import pytest

from suspension.interleave import Interleaved


def _counting(n_chunks: int, log: list, key: str, result):
    def job():
        for k in range(n_chunks):
            log.append((key, k))
            yield
        return result
    return job


def test_every_job_returns_its_value_and_no_more_than_live_run_at_once():
    log, running, peak = [], [0], [0]
    lock = threading.Lock()

    def job(key, n):
        with lock:
            running[0] += 1
            peak[0] = max(peak[0], running[0])
        for k in range(n):
            log.append((key, k))
            yield
        with lock:
            running[0] -= 1
        return key * 10

    jobs = [(key, (lambda key=key: job(key, 3 + key % 4))) for key in range(11)]
    out = dict(Interleaved(jobs, threads=2, live=3))
    assert out == {key: key * 10 for key in range(11)}
    assert peak[0] <= 3
    assert sorted(log) == sorted((key, k) for key in range(11) for k in range(3 + key % 4))


def test_live_jobs_keep_pace_and_end_together():
    """One thread and four live jobs of five chunks: each round advances every job once, so no job
    is two chunks ahead of another (round robin, the longest waiting first)."""
    log: list = []
    jobs = [(key, _counting(5, log, key, None)) for key in "abcd"]
    list(Interleaved(jobs, threads=1, live=4))
    assert log == [(key, k) for k in range(5) for key in "abcd"]


def test_a_stalled_thread_leaves_the_other_jobs_to_the_other_thread():
    """A job whose second chunk stalls (a core the machine slows) holds one thread; the other
    thread carries every other job to its end meanwhile, where fleets pinned to threads would have
    left half of them waiting."""
    others_done = threading.Event()
    finished: list = []

    def stalling():
        yield
        assert others_done.wait(timeout=30), "the other jobs did not finish while this one stalled"
        yield
        return "stalled"

    def quick(key):
        for _ in range(4):
            yield
        finished.append(key)
        if len(finished) == 3:
            others_done.set()
        return key

    jobs = [("slow", stalling)] + [(key, (lambda key=key: quick(key))) for key in "xyz"]
    out = dict(Interleaved(jobs, threads=2, live=4))
    assert out == {"slow": "stalled", "x": "x", "y": "y", "z": "z"}


def test_a_job_that_raises_is_handed_back_and_the_others_finish():
    def broken():
        yield
        raise MemoryError("fleet too large")

    jobs = [("bad", broken), ("good", _counting(3, [], "good", 7))]
    out = dict(Interleaved(jobs, threads=2, live=2))
    assert out["good"] == 7 and isinstance(out["bad"], MemoryError)


def test_stop_drops_unfinished_jobs_after_the_chunks_running():
    chunks = [0]

    def endless():
        while True:
            chunks[0] += 1
            yield

    runner = Interleaved([(key, endless) for key in "ab"], threads=2, live=2)
    while chunks[0] < 10:
        time.sleep(0.001)
    runner.stop()  # returns once both threads have ended
    n = chunks[0]
    time.sleep(0.05)
    assert chunks[0] == n  # nothing advances any more
    assert list(runner) == []  # and no job ended


def test_bad_thread_counts_are_refused():
    with pytest.raises(ValueError, match="live >= threads"):
        Interleaved([], threads=2, live=1)


def test_on_chunk_sees_what_each_chunk_yielded_on_the_jobs_thread():
    seen: list = []

    def job(key):
        for k in range(3):
            yield (key, k)
        return key

    out = dict(Interleaved([(key, (lambda key=key: job(key))) for key in "ab"], threads=2, live=2,
                           on_chunk=lambda key, value: seen.append((key, value, threading.current_thread().name))))
    assert out == {"a": "a", "b": "b"}
    assert sorted((key, value) for key, value, _ in seen) == [(key, (key, k)) for key in "ab" for k in range(3)]
    assert all(name.startswith("sweep_") for *_, name in seen)
