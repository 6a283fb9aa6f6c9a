"""The colouring on Dask workers (preprocess --workers / --scheduler) gives
bitwise the colours of one process, also when a worker is killed mid-run:
every batch is a pure function of its points' columns, whose sampling is
keyed on point position, so it does not matter which process lights it or
how often. Bad farm options fail in one line before the database exists."""
from __future__ import annotations

import os
import shutil
import signal
import socket
import time
from pathlib import Path

import numpy as np
import pytest

from helpers import make_tiny_db, skypoint

COLOURS = ("sky_lux", "sun_lux", "rgb", "elements_used")
#: Points per colouring task in the library tests: the tiny database's six
#: chunks (frames) become several batches, so two workers share them.
SMALL_BATCH = 8000


def colours(db: Path) -> dict[str, np.ndarray]:
    from skypoint.db.store import open_database

    with open_database(db) as d:
        return d.read(COLOURS)


def assert_same_colours(a: Path, b: Path) -> None:
    ca, cb = colours(a), colours(b)
    assert len(ca["sky_lux"]) > 10_000
    for k in COLOURS:
        assert ca[k].dtype == cb[k].dtype and np.array_equal(ca[k], cb[k]), k


@pytest.fixture(scope="module")
def grey(tmp_path_factory) -> Path:
    """The tiny database, acquired but not coloured (its sample files beside it)."""
    return make_tiny_db(tmp_path_factory.mktemp("farm"), sky=False)


@pytest.fixture(scope="module")
def cluster():
    """A LocalCluster of two worker processes, as a user's `dask scheduler` + workers."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as c:
        yield c


def colour_cli(grey: Path, name: str, *extra: str, env: dict | None = None, copy: bool = True):
    """`skypoint preprocess` with the sky on a copy of `grey` (copy False: a new database)."""
    db = grey.parent / name
    if copy:
        shutil.copy(grey, db)
    f = grey.parent
    args = ["preprocess", str(f / "scene.obj"), "--path", str(f / "path.json"), "--sky", str(f / "sky.toml"),
            "--db", str(db), "--elements", "32", "--quiet", *extra]
    if env is None:
        r = skypoint(*args)
    else:
        import subprocess
        import sys

        r = subprocess.run([sys.executable, "-m", "skypoint", *args], capture_output=True, text=True,
                           env={**os.environ, **env})
    return r, db


@pytest.fixture(scope="module")
def one_process(grey) -> Path:
    r, db = colour_cli(grey, "one.db")
    assert r.returncode == 0, r.stderr
    return db


def test_workers_two_same_colours_as_one_process(grey, one_process):
    r, db = colour_cli(grey, "two.db", "--workers", "2")
    assert r.returncode == 0, r.stderr
    assert "colour: coloured" in r.stdout and "warning" not in r.stderr.lower(), r.stderr
    assert_same_colours(one_process, db)


def test_scheduler_local_cluster_same_colours(grey, one_process, cluster):
    r, db = colour_cli(grey, "sched.db", "--scheduler", cluster.scheduler_address)
    assert r.returncode == 0, r.stderr
    assert_same_colours(one_process, db)


def test_worker_killed_mid_run_same_colours(grey, cluster):
    """Small batches on the cluster; after the first batch is written one
    worker that is computing is killed (SIGKILL); its task runs again on the
    other worker (or its restart) and the colours equal one process's."""
    from skypoint.preprocess.colour import batches, colour_database
    from skypoint.preprocess.farm import FarmStats, start_farm
    from skypoint.db.store import open_database
    from skypoint.scene import load_scene
    from skypoint.sky.spec import sky_for_scene

    f = grey.parent
    scene = load_scene([str(f / "scene.obj")])
    sky, text = sky_for_scene(str(f / "sky.toml"), scene)
    here, farmed = f / "kill_here.db", f / "kill_farm.db"
    shutil.copy(grey, here)
    shutil.copy(grey, farmed)
    with open_database(here, "w") as d:
        n_batches = len(batches(d.chunks(), SMALL_BATCH))
        colour_database(d, scene, sky, text, elements=32, batch_points=SMALL_BATCH)
    assert n_batches >= 4

    farm = start_farm(scheduler=cluster.scheduler_address)
    killed: list[int] = []

    def kill_one(done: int, total: int) -> None:
        if done == 0 or killed:
            return
        busy = [w for w, keys in farm.client.processing().items() if keys]
        assert busy, "no worker is computing after the first batch"
        pid = farm.client.run(os.getpid, workers=[busy[0]])[busy[0]]
        os.kill(pid, signal.SIGKILL)
        killed.append(pid)

    stats = FarmStats()
    try:
        with open_database(farmed, "w") as d:
            rep = colour_database(d, scene, sky, text, elements=32, batch_points=SMALL_BATCH, farm=farm,
                                  progress=kill_one, stats=stats)
    finally:
        farm.close()
    assert killed and rep.status == "coloured"
    with pytest.raises(ProcessLookupError):
        os.kill(killed[0], 0)                   # that worker is gone
    assert len(stats.compute) == n_batches      # each batch written once
    assert_same_colours(here, farmed)


def test_workers_zero_one_line(grey):
    r, db = colour_cli(grey, "zero.db", "--workers", "0", copy=False)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--workers" in r.stderr, r.stderr
    assert not db.exists()


def closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]           # closed again when the block ends: nobody listens there


def test_scheduler_that_does_not_answer_one_line(grey):
    """A closed port given through SKYPOINT_SCHEDULER: one line, exit 2, no database."""
    port = closed_port()
    r, db = colour_cli(grey, "nobody.db", env={"SKYPOINT_SCHEDULER": f"tcp://127.0.0.1:{port}"}, copy=False)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert f"127.0.0.1:{port}" in r.stderr and "scheduler" in r.stderr
    assert not db.exists()


def test_scheduler_wait_is_bounded():
    """The wait for a scheduler that does not answer ends well within the
    issue's 10 s (defaults.FARM.connect_timeout_s), distributed's import
    aside (a cost of the process's start, which the load here stretches)."""
    import distributed  # noqa: F401

    from skypoint import defaults
    from skypoint.errors import FarmError
    from skypoint.preprocess.farm import start_farm

    t0 = time.perf_counter()
    with pytest.raises(FarmError, match="no Dask scheduler answers"):
        start_farm(scheduler=f"127.0.0.1:{closed_port()}")
    took = time.perf_counter() - t0
    assert defaults.FARM.connect_timeout_s <= 5.0 and took < 10.0, took


def test_scheduler_without_workers_says_so(monkeypatch):
    """A scheduler that has no workers: a FarmError naming `dask worker`, not a hang."""
    import dataclasses
    import types

    from distributed import LocalCluster

    from skypoint import defaults
    from skypoint.errors import FarmError
    from skypoint.preprocess import dask_farm
    from skypoint.preprocess.farm import run_batches, start_farm

    monkeypatch.setattr(dask_farm, "defaults", types.SimpleNamespace(
        FARM=dataclasses.replace(defaults.FARM, worker_wait_s=0.5)))
    with LocalCluster(n_workers=0, processes=False, dashboard_address=":0") as empty:
        farm = start_farm(scheduler=empty.scheduler_address)
        try:
            with pytest.raises(FarmError, match="no workers.*dask worker"):
                run_batches(farm, object(), [(0, lambda: None)], lambda k, r: None)
        finally:
            farm.close()
