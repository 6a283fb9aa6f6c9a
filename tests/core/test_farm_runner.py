"""run_batches in this process: the state opened once, before the first
batch, closed after the last (also when a write fails), every result written
in order; start_farm's choices that need no cluster."""
from __future__ import annotations

import pytest

from skypoint.errors import InputError
from skypoint.preprocess.farm import FarmStats, run_batches, start_farm


class Squares:
    """A BatchJob that records its calls."""

    def __init__(self):
        self.log: list[str] = []

    def open(self):
        self.log.append("open")
        return 10

    def run(self, state, payload):
        return [state + x * x for x in payload]

    def close(self, state):
        self.log.append("close")


def test_in_process_opens_once_writes_in_order_and_closes():
    job, got = Squares(), []
    items = [(k, (lambda k=k: [k, k + 1])) for k in range(4)]
    stats = run_batches(None, job, items, lambda key, result: got.append((key, result)))
    assert got == [(k, [10 + k * k, 10 + (k + 1) ** 2]) for k in range(4)]
    assert job.log == ["open", "close"]
    assert isinstance(stats, FarmStats) and len(stats.compute) == 4 and stats.wall >= sum(stats.compute)


def test_nothing_to_do_opens_nothing():
    job = Squares()
    run_batches(None, job, [], lambda key, result: None)
    assert job.log == []


def test_a_failing_write_still_closes():
    job = Squares()

    def write(key, result):
        raise OSError("disk full")

    with pytest.raises(OSError):
        run_batches(None, job, [(0, lambda: [1])], write)
    assert job.log == ["open", "close"]


def test_start_farm_without_a_cluster(monkeypatch):
    monkeypatch.delenv("SKYPOINT_SCHEDULER", raising=False)
    assert start_farm() is None and start_farm(workers=1) is None
    for bad in (0, -2):
        with pytest.raises(InputError, match="--workers"):
            start_farm(workers=bad)
    with pytest.raises(InputError, match="not both"):
        start_farm(workers=2, scheduler="tcp://127.0.0.1:8786")
