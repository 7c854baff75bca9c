"""The local backend of a sweep: worker processes that each run grid points, one at a time.

Not multiprocessing.Pool: its workers wait for tasks on one queue behind a shared lock, and a worker
idle there may never see the SIGTERM that Pool.terminate sends (a signal taken by a native library's
thread, OpenBLAS's for one, does not wake the main thread out of its wait), so ending a pool could hang
for ever (it did on CI); and a worker that dies leaves Pool waiting for its result for ever. Here each
worker has its own pipe: the parent hands out points, notices a worker that dies, and ends the workers
itself. After the last point each one is told to stop and exits by itself. Otherwise it is killed
(SIGKILL): a worker takes no signal of its own (Ctrl-C and SIGTERM are ignored, blocked from its fork
until then), so no signal can raise an exception in it, in particular not one that escapes
multiprocessing's bootstrap and runs the parent's code on in the child (seen on CI). What a killed worker
leaves, its unpacked FMUs, is in a scratch folder of this sweep, which the parent removes whatever
happened.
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
from cosim.interrupts import children_start_deaf
from cosim.scenario import Scenario
from learning.backends import process_start_method
from learning.sweep_point import init_worker, run_point

#: How long a worker told to end may take before it is killed.
STOP_GRACE_S = 5.0

Task = tuple[int, dict[str, float]]       #: (index of the grid point, its input values)


def _as_error(error: Exception, where: str) -> HexapodError:
    return error if isinstance(error, HexapodError) else HexapodError(f"{where}: {type(error).__name__}: {error}")


def _serve(connection: Connection, scenario: Scenario, scratch: str, stop_s: float) -> None:
    """A worker: run each point it is sent, answer (index, result, error); None ends it. A failure to start is
    answered as (None, None, error)."""
    try:
        init_worker(scenario, scratch)
    except Exception as error:  # noqa: BLE001 - sent to the parent, which raises it
        connection.send((None, None, _as_error(error, "a sweep worker could not start")))
        return
    while (task := connection.recv()) is not None:
        index, values = task
        try:
            connection.send((index, run_point(values, stop_s), None))
        except Exception as error:  # noqa: BLE001 - sent to the parent, which raises it
            connection.send((index, None, _as_error(error, f"grid point {values}")))


def _last_word(connection: Connection) -> HexapodError | None:
    """The error a worker sent before it ended (why it could not start), if one is still in its pipe."""
    try:
        if connection.poll(0):
            return connection.recv()[2]
    except (EOFError, OSError):
        pass
    return None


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
            with children_start_deaf():      # the worker lifts the block once its handlers are set (init_worker)
                process.start()
            child_end.close()
            self.processes[parent_end] = process

    def hand_out(self, connection: Connection, pending: list[Task]) -> None:
        """The next point to this worker, or its end."""
        task = pending.pop() if pending else None
        try:
            connection.send(task)
        except OSError:                    # its pipe is gone: it could not start, or died between two points
            self.processes[connection].join(1.0)
            raise _last_word(connection) or HexapodError(
                f"a sweep worker died (exit code {self.processes[connection].exitcode})") from None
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
        """Wait for the workers told to end; one that does not within STOP_GRACE_S is stopped."""
        deadline = time.monotonic() + STOP_GRACE_S
        for process in self.processes.values():
            process.join(max(0.0, deadline - time.monotonic()))
        self.stop()

    def stop(self) -> None:
        """Kill every worker still alive (they ignore SIGTERM; module docstring) and reap it."""
        for process in self.processes.values():
            if process.is_alive():
                process.kill()
        for process in self.processes.values():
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
