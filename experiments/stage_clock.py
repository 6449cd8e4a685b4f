"""How long a stage took over all its attempts, not only the one that finished.

A long stage is often cut (a session's stop, a kill) and resumed; its done-marker used to time
only the last attempt.  While a stage runs, a heartbeat rewrites ``<stage>.running`` every
``HEARTBEAT_SECONDS`` with when the attempt started and when it was last alive.  An attempt
that starts and finds one moves it to ``<stage>.cut.jsonl``; the attempt that finishes writes
the marker with its own seconds, the cut attempts' and their sum (each cut attempt is counted
up to its last heartbeat, so at most ``HEARTBEAT_SECONDS`` short).
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

from biadapt.child_progress import read_progress, write_progress
from sim_harness.jsonl import append_json_lines, read_json_lines

HEARTBEAT_SECONDS = 30.0


class StageClock:
    """``with StageClock(run / "stages", "train") as clock: ...; clock.marker()``."""

    def __init__(self, stages_dir: Path, stage: str, heartbeat_s: float = HEARTBEAT_SECONDS):
        self.dir = Path(stages_dir)
        self.stage = stage
        self.heartbeat_s = heartbeat_s
        self._running = self.dir / f"{stage}.running"
        self._cut = self.dir / f"{stage}.cut.jsonl"
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.started = 0.0
        self._perf_started = 0.0
        self.seconds: float | None = None

    def __enter__(self) -> StageClock:
        self.dir.mkdir(parents=True, exist_ok=True)
        if (beat := read_progress(self._running)) is not None:  # an earlier attempt that did not finish
            append_json_lines(self._cut, [beat])
            self._running.unlink()
        self.started, self._perf_started = time.time(), time.perf_counter()
        self._beat()
        self._thread = threading.Thread(target=self._beat_until_stopped, name=f"heartbeat-{self.stage}", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if exc_type is None:
            self.seconds = time.perf_counter() - self._perf_started
            self._running.unlink(missing_ok=True)
        else:
            self._beat()  # a failed attempt is a cut one, timed to its end

    def cut_attempts(self) -> list[dict]:
        return [{**beat, "seconds": beat["alive"] - beat["started"]} for beat in read_json_lines(self._cut)]

    def marker(self) -> dict:
        """The done-marker of the finished attempt."""
        if self.seconds is None:
            raise RuntimeError(f"stage {self.stage} has not finished")
        cut = self.cut_attempts()
        return {
            "seconds": self.seconds,
            "finished": time.time(),
            "cut_attempts": cut,
            "seconds_all_attempts": self.seconds + sum(a["seconds"] for a in cut),
        }

    def _beat(self) -> None:
        write_progress(
            self._running, {"started": self.started, "alive": time.time()}
        )  # atomic: a kill mid-write leaves the last beat

    def _beat_until_stopped(self) -> None:
        while not self._stop.wait(self.heartbeat_s):
            self._beat()
