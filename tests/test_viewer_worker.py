"""The viewer's worker thread stops without leaving a job behind: a daemon thread still inside
native code (torch import, a policy load) when the interpreter exits aborts the process."""

from __future__ import annotations

import threading
import time

from app.viewer.planning import PlannerBank
from app.viewer.worker import PlanningWorker


def test_stop_waits_for_a_running_job_that_cannot_be_interrupted():
    worker = PlanningWorker()
    worker.start()
    started, finished = threading.Event(), threading.Event()

    def uninterruptible() -> None:  # as a planner load inside native code is
        started.set()
        time.sleep(5.5)
        finished.set()

    assert worker.submit("load", uninterruptible)
    assert started.wait(5)
    assert worker.stop() is True
    assert finished.is_set(), "stop() returned while the job was still running"
    assert not worker._thread.is_alive()


def test_stop_drops_queued_jobs_and_refuses_new_ones():
    worker = PlanningWorker()
    worker.start()
    ran: list[str] = []
    started = threading.Event()

    def long_job() -> None:
        started.set()
        worker.stopping.wait(10)  # a job that checks ``stopping`` between its steps
        ran.append("long")

    assert worker.submit("a", long_job)
    assert started.wait(5)
    assert worker.submit("b", lambda: ran.append("queued"))
    t0 = time.monotonic()
    assert worker.stop() is True
    assert time.monotonic() - t0 < 5
    assert ran == ["long"]
    assert worker.submit("c", lambda: ran.append("late")) is False
    assert worker.wait_idle(1.0) and not worker.pending("b")


def test_probe_loads_no_further_planner_once_stopping():
    stopping = threading.Event()
    loaded: list[str] = []

    def factory(name: str):
        loaded.append(name)
        stopping.set()  # the viewer is stopped while the first planner loads
        return object()

    PlannerBank(factory).probe(["straight", "expert", "sac"], stopping)
    assert loaded == ["straight"]
