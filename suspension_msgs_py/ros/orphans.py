"""
A node started by a supervisor ends when its supervisor does, however the supervisor ends.

The graph supervisor stops its nodes itself when it ends normally or on Ctrl-C, but a
supervisor killed with SIGKILL (an out-of-memory kill, a CI time-out) cannot: its nodes
would run on, a real-time plant at FIFO priority among them. The supervisor names itself
in the environment of each node it starts (:data:`SUPERVISOR_ENV`, its pid); such a node
asks Linux for a SIGTERM when that process is gone (``prctl(PR_SET_PDEATHSIG)``), then ends
as it does on any SIGTERM. A node started by hand (``ros2 run``) has no such variable and
is left alone.

Linux sends the signal when the *thread* that started the child ends; the supervisor
starts and stops its nodes from one thread, which lives for the whole run.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal

#: The environment variable a supervisor sets to its pid in each node it starts.
SUPERVISOR_ENV = 'SUSPENSION_SUPERVISOR_PID'
PR_SET_PDEATHSIG = 1     # from <linux/prctl.h>


class SupervisorGone(RuntimeError):
    """The supervisor that started this node had already ended when it started."""


def supervisor_environment(environ: dict[str, str] | None = None) -> dict[str, str]:
    """``environ`` (default ``os.environ``) plus this process named as the supervisor."""
    return {**(os.environ if environ is None else environ), SUPERVISOR_ENV: str(os.getpid())}


def end_with_supervisor(environ=None, signum: int = signal.SIGTERM) -> int | None:
    """
    Have ``signum`` sent to this process when the supervisor named in ``environ`` ends.

    Returns the supervisor's pid, or None when there is nothing to do: no supervisor is
    named (a node started by hand), the supervisor is alive but not this process's parent
    (a node started by a program the supervisor started, such as an external controller's
    wrapper, which is that program's to stop), or this is not Linux. Raises
    :class:`SupervisorGone` when the supervisor has already ended, so the node does not
    start at all.
    """
    environ = os.environ if environ is None else environ
    text = environ.get(SUPERVISOR_ENV, '')
    if not text:
        return None
    try:
        supervisor = int(text)
    except ValueError:
        raise SupervisorGone(f'{SUPERVISOR_ENV}={text!r} is not a process id') from None
    if os.getppid() == supervisor:
        libc_name = ctypes.util.find_library('c')
        if libc_name is None:
            return None
        libc = ctypes.CDLL(libc_name, use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, int(signum), 0, 0, 0) != 0:
            error = ctypes.get_errno()
            raise OSError(error, f'prctl(PR_SET_PDEATHSIG): {os.strerror(error)}')
        # The supervisor may have died between that check and the request, which then
        # came too late: this process would already have another parent.
        if os.getppid() == supervisor:
            return supervisor
    elif alive(supervisor):
        return None
    raise SupervisorGone(f'the supervisor that started it (pid {supervisor}) has ended')


def alive(pid: int) -> bool:
    """Whether a process ``pid`` exists (signal 0 checks without sending anything)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
