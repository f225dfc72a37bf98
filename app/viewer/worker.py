"""The viewer's one worker thread for heavy work: loading planners, planning, rendering clips.

GUI callbacks only queue jobs, so they return at once; jobs from several browsers take turns
instead of competing for the cores (and a planner object is never used by two plans at once).
A job is queued under a key (say, "this browser's plan"); a second job with a key already
queued or running is refused, which is how "Already planning" is decided.

Stopping waits for the running job to end. A job inside native code (importing torch, loading a
policy, rendering) cannot be interrupted, and a daemon thread still in it when the interpreter
exits aborts the process ("terminate called without an active exception"). The planner probe
checks ``stopping`` between planners; a plan or a clip save runs to its end (seconds)."""

from __future__ import annotations

import queue
import sys
import threading
import traceback
from collections.abc import Callable, Hashable

Job = Callable[[], None]


class PlanningWorker:
    def __init__(self, name: str = "viewer-worker"):
        self._jobs: queue.Queue[tuple[Hashable, Job] | None] = queue.Queue()
        self._pending: set[Hashable] = set()
        self._cond = threading.Condition()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self.stopping = threading.Event()  # set by stop(): long jobs end early at their next step

    def start(self) -> None:
        self._thread.start()

    def stop(self, timeout: float = 60.0) -> bool:
        """Refuse new jobs, drop the queued ones, wait for the running one; False if it outlived
        ``timeout`` (the process should then not be ended normally, see the module doc)."""
        with self._cond:  # no submit between the flag and the end marker: every job queued is before it
            self.stopping.set()
            self._jobs.put(None)
        if not self._thread.is_alive():
            return True
        self._thread.join(timeout)
        if self._thread.is_alive():
            print(f"viewer: a job still runs after {timeout:.0f} s", file=sys.stderr)
            return False
        return True

    def submit(self, key: Hashable, job: Job) -> bool:
        """Queue ``job``; False (and nothing queued) if a job with ``key`` is queued or running,
        or the worker is stopping."""
        with self._cond:
            if key in self._pending or self.stopping.is_set():
                return False
            self._pending.add(key)
            self._jobs.put((key, job))
        return True

    def pending(self, key: Hashable) -> bool:
        with self._cond:
            return key in self._pending

    def jobs_ahead(self) -> int:
        """How many jobs are queued or running (what a new job waits for)."""
        with self._cond:
            return len(self._pending)

    def wait_idle(self, timeout: float = 60.0) -> bool:
        """Block until no job is queued or running; False on timeout."""
        with self._cond:
            return self._cond.wait_for(lambda: not self._pending, timeout)

    def _run(self) -> None:
        while (item := self._jobs.get()) is not None:
            key, job = item
            try:
                if not self.stopping.is_set():  # queued before stop(): dropped, not run
                    job()
            except Exception:  # noqa: BLE001 (jobs report their own errors; this one escaped)
                traceback.print_exc()
            finally:
                with self._cond:
                    self._pending.discard(key)
                    self._cond.notify_all()
