"""The local backend of a sweep: worker processes that each run grid points, one at a time.

Not multiprocessing.Pool: its workers wait for tasks on one queue behind a shared lock, and a worker
idle there may never see the SIGTERM that Pool.terminate sends (a signal taken by a native library's
thread, OpenBLAS's for one, does not wake the main thread out of its wait), so ending a pool could hang
for ever; and a worker that dies leaves Pool waiting for its result for ever. Here each worker has its
own pipe: the parent hands out points, notices a worker that dies, and ends the workers itself. After
the last point each one is told to stop and exits by itself; on an error or a signal they are sent
SIGTERM (a busy worker leaves through its finally blocks, removing its unpacked FMUs) and SIGKILL
after STOP_GRACE_S. The workers unpack their FMUs into a scratch folder of this sweep, removed at the
end whatever happened.
"""

from __future__ import annotations

import multiprocessing
import shutil
import tempfile
import time
from collections.abc import Callable
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess

from components.errors import HexapodError
from cosim.scenario import Scenario
from learning.backends import process_start_method
from learning.sweep_point import init_worker, run_point

#: How long stopped workers may take to leave through their finally blocks before they are killed.
STOP_GRACE_S = 5.0

Task = tuple[int, dict[str, float]]       #: (index of the grid point, its input values)


def _serve(connection: Connection, scenario: Scenario, scratch: str, stop_s: float) -> None:
    """A worker: run each point it is sent, answer (index, result, error); None ends it."""
    init_worker(scenario, scratch)
    while (task := connection.recv()) is not None:
        index, values = task
        try:
            connection.send((index, run_point(values, stop_s), None))
        except Exception as error:  # noqa: BLE001 - sent to the parent, which raises it
            connection.send((index, None, error if isinstance(error, HexapodError) else
                             HexapodError(f"grid point {values}: {type(error).__name__}: {error}")))


class _Workers:
    """The running workers: their processes and pipes, and which point each one runs."""

    def __init__(self, scenario: Scenario, count: int, scratch: str, stop_s: float) -> None:
        context = multiprocessing.get_context(process_start_method())
        self.processes: dict[Connection, BaseProcess] = {}
        self.running: dict[Connection, int] = {}
        for _ in range(count):
            parent_end, child_end = context.Pipe()
            process = context.Process(target=_serve, args=(child_end, scenario, scratch, stop_s), daemon=True,
                                      name="hexapod-sweep-worker")
            process.start()
            child_end.close()
            self.processes[parent_end] = process

    def hand_out(self, connection: Connection, pending: list[Task]) -> None:
        """The next point to this worker, or its end."""
        task = pending.pop() if pending else None
        try:
            connection.send(task)
        except OSError:                    # its pipe is gone: the worker died between two points
            self.processes[connection].join(1.0)
            raise HexapodError(f"a sweep worker died (exit code {self.processes[connection].exitcode})") from None
        if task is not None:
            self.running[connection] = task[0]

    def receive(self, on_result: Callable[[int, dict], None], pending: list[Task]) -> None:
        """Wait for the next answer (or a death) and act on it."""
        sentinels = {self.processes[c].sentinel: c for c in self.running}
        for ready in wait([*self.running, *sentinels]):
            connection = sentinels.get(ready, ready)
            if connection not in self.running:          # answered and handed out in this round already
                continue
            try:
                index, result, error = connection.recv()
            except (EOFError, OSError):
                process = self.processes[connection]
                process.join(1.0)
                raise HexapodError(f"the worker running grid point {self.running[connection]} died (exit code "
                                   f"{process.exitcode})") from None
            if error is not None:
                raise error
            del self.running[connection]
            on_result(index, result)
            self.hand_out(connection, pending)

    def join(self) -> None:
        for process in self.processes.values():
            process.join()

    def stop(self) -> None:
        """SIGTERM to every worker still alive, SIGKILL to those left after STOP_GRACE_S."""
        alive = [p for p in self.processes.values() if p.is_alive()]
        for process in alive:
            process.terminate()
        deadline = time.monotonic() + STOP_GRACE_S
        for process in alive:
            process.join(max(0.0, deadline - time.monotonic()))
        for process in alive:
            if process.is_alive():
                process.kill()
                process.join()


def run_points(scenario: Scenario, tasks: list[Task], stop_s: float, workers: int,
               on_result: Callable[[int, dict], None]) -> None:
    """Run every task in `workers` local processes; `on_result(index, result)` as each one arrives (in the
    parent, in any order). A point's error is raised here, the workers stopped first."""
    if not tasks:
        return
    scratch = tempfile.mkdtemp(prefix="hexapod-sweep-")
    pool: _Workers | None = None
    try:
        pool = _Workers(scenario, min(workers, len(tasks)), scratch, stop_s)
        pending = list(reversed(tasks))
        for connection in list(pool.processes):
            pool.hand_out(connection, pending)
        while pool.running:
            pool.receive(on_result, pending)
        pool.join()
    except BaseException:
        if pool is not None:
            pool.stop()
        raise
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
