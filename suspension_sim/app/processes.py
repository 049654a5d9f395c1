"""
Node processes of a graph run: start each in its own session, watch it, stop it.

Each node runs as its own process in its own session, so it can be stopped by signalling
its process group, and a terminal's Ctrl-C reaches only the supervisor. Each is told the
supervisor's pid, and ends with a SIGTERM if the supervisor dies, even by SIGKILL
(:mod:`suspension_msgs_py.ros.orphans`).
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
import signal
import subprocess
import threading
import time
from typing import Any, Callable, Mapping

from suspension_msgs_py.ros.orphans import supervisor_environment
import yaml

STOP_WAIT = 5.0         # s wall after SIGINT before SIGTERM
TERM_WAIT = 2.0         # s wall after SIGTERM before SIGKILL
TAIL_LINES = 20


def param_arg(name: str, value: Any) -> str:
    """``name:=value`` for ``--ros-args -p``, typed as ROS parses it (YAML)."""
    def literal(v: Any) -> str:
        if isinstance(v, bool):
            return 'true' if v else 'false'
        if isinstance(v, int):
            return str(v)
        if isinstance(v, float):
            return repr(v)      # keeps the '.0' that makes ROS declare a double
        if isinstance(v, (list, tuple)):
            return '[' + ', '.join(literal(x) for x in v) + ']'
        text = str(v)
        if text and yaml.safe_load(text) == text and '"' not in text:
            return text
        return '"' + text.replace('\\', '\\\\').replace('"', '\\"') + '"'
    return f'{name}:={literal(value)}'


@dataclass
class NodeProcess:
    """One node's process, its log file and how it ended."""

    name: str
    command: list[str]
    log_path: Path
    popen: subprocess.Popen | None = None
    stopped_with: str | None = None     # the last signal sent, None if it ended by itself

    @property
    def pid(self) -> int | None:
        return self.popen.pid if self.popen else None

    @property
    def returncode(self) -> int | None:
        return self.popen.poll() if self.popen else None

    def running(self) -> bool:
        return self.popen is not None and self.popen.poll() is None

    def start(self) -> None:
        with open(self.log_path, 'wb') as log:
            # Own session: own process group, out of reach of the terminal's Ctrl-C.
            self.popen = subprocess.Popen(self.command, stdin=subprocess.DEVNULL, stdout=log,
                                          stderr=subprocess.STDOUT, start_new_session=True,
                                          env={**supervisor_environment(),
                                               'PYTHONUNBUFFERED': '1'})

    def signal(self, signum: int) -> None:
        # Only while the leader is unreaped: its pid, hence the group id, cannot be reused.
        if self.running():
            try:
                os.killpg(self.popen.pid, signum)
                self.stopped_with = signal.Signals(signum).name
            except ProcessLookupError:
                pass

    def tail(self, lines: int = TAIL_LINES) -> str:
        try:
            text = self.log_path.read_text(encoding='utf-8', errors='replace')
        except OSError:
            return ''
        return '\n'.join(text.splitlines()[-lines:])


class StopRequests:
    """
    Ctrl-C and SIGTERM as a count, not an exception.

    A KeyboardInterrupt raised while the executor converts a message for a callback comes
    out of rclpy as a RuntimeError; a handler that only counts keeps the executor intact.
    Installed in the main thread only (elsewhere Ctrl-C stays a KeyboardInterrupt).
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.count = 0
        self.previous: dict[int, Any] = {}

    def __enter__(self) -> 'StopRequests':
        if threading.current_thread() is threading.main_thread():
            for signum in self.SIGNALS:
                self.previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)

    def _handle(self, signum, frame) -> None:
        self.count += 1


def stop_processes(processes: Mapping[str, NodeProcess],
                   impatient: Callable[[], bool] = lambda: False,
                   first: tuple[str, ...] = ('plant',),
                   polite: int = signal.SIGINT) -> None:
    """
    SIGINT every running node's group, then SIGTERM, then SIGKILL; reap them all.

    The ``first`` nodes get their SIGINT first: once the plant is gone no more states flow
    and the others are interrupted idle (a signal landing while rclpy's EventsExecutor
    converts a message for a callback can end a node with a RuntimeError, status 1).
    ``impatient()`` True (a second Ctrl-C) skips the waiting and kills. ``polite``
    SIGTERM instead of SIGINT suits nodes that may still be importing: SIGINT would end
    each with a KeyboardInterrupt traceback from its imports, SIGTERM ends it silently
    there, and as SIGINT (status 0) once its node runs.
    """
    def send_and_wait(names, signum: int, wait: float) -> None:
        group = [processes[n] for n in names]
        for process in group:
            process.signal(signum)
        deadline = time.monotonic() + wait
        while any(p.running() for p in group) and time.monotonic() < deadline:
            if impatient() and signum != signal.SIGKILL:
                return
            time.sleep(0.02)

    everyone = list(processes)
    try:
        send_and_wait([n for n in first if n in processes], polite, STOP_WAIT)
        send_and_wait([n for n in everyone if n not in first], polite, STOP_WAIT)
        send_and_wait(everyone, signal.SIGTERM, TERM_WAIT)
    except KeyboardInterrupt:
        pass    # a second Ctrl-C outside the main thread: no more patience
    send_and_wait(everyone, signal.SIGKILL, TERM_WAIT)
