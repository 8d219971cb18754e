"""Shared by the DDS pool tests: SIGKILL a worker while it is busy with a run."""

from __future__ import annotations

import os
import signal
import threading
import time
from typing import Any


def kill_when_busy(pool: Any, graph: Any, ns: str, after_runs: int = 0,
                   settle_s: float = 0.2, timeout_s: float = 120.0) -> threading.Thread:
    """Start a thread that waits until worker ``ns`` of ``pool`` has finished ``after_runs``
    runs and is busy with another, then SIGKILLs its process (from ``graph``) -- ``settle_s``
    after the run was handed to it, and only if it is still that run (a run shorter than
    ``settle_s`` is let go and the next one is taken: the kill must land mid-run, however fast
    the simulations are)."""
    def kill() -> None:
        t_end = time.monotonic() + timeout_s
        w = next(x for x in pool.workers if x.ns == ns)
        while len(w.done) < after_runs and time.monotonic() < t_end:
            time.sleep(0.01)
        while time.monotonic() < t_end:
            run = w.busy
            if run is None:
                time.sleep(0.005)
                continue
            time.sleep(settle_s)
            if w.busy is run:
                os.kill(graph.pids()[f"{ns}/worker"], signal.SIGKILL)
                return

    t = threading.Thread(target=kill)
    t.start()
    return t
