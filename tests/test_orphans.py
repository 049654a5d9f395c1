"""A node the supervisor started ends when the supervisor dies, even by SIGKILL."""

import ctypes
import ctypes.util
import os
from pathlib import Path
import signal
import subprocess
import sys
import textwrap
import time

import pytest
from suspension_msgs_py.ros.orphans import (end_with_supervisor, SUPERVISOR_ENV,
                                            supervisor_environment, SupervisorGone)

PR_GET_PDEATHSIG = 2        # from <linux/prctl.h>
DEADLINE = 60.0             # s wall for a node to start, and again for it to end

# What this test's child runs: report what end_with_supervisor did, and the signal set.
PROBE = textwrap.dedent("""
    import ctypes, ctypes.util, os, sys
    from suspension_msgs_py.ros.orphans import end_with_supervisor
    print(end_with_supervisor() == os.getppid())
    libc = ctypes.CDLL(ctypes.util.find_library('c'))
    value = ctypes.c_int(-1)
    libc.prctl(2, ctypes.byref(value), 0, 0, 0)
    print(value.value)
""")


def death_signal() -> int:
    libc = ctypes.CDLL(ctypes.util.find_library('c'))
    value = ctypes.c_int(-1)
    assert libc.prctl(PR_GET_PDEATHSIG, ctypes.byref(value), 0, 0, 0) == 0
    return value.value


def test_a_node_started_by_hand_is_left_alone():
    environ = {k: v for k, v in os.environ.items() if k != SUPERVISOR_ENV}
    before = death_signal()
    assert end_with_supervisor(environ) is None
    assert death_signal() == before


def test_a_node_whose_supervisor_has_ended_does_not_start():
    dead = subprocess.Popen([sys.executable, '-c', 'pass'])
    dead.wait()
    with pytest.raises(SupervisorGone, match=f'pid {dead.pid}'):
        end_with_supervisor({SUPERVISOR_ENV: str(dead.pid)})
    with pytest.raises(SupervisorGone, match='not a process id'):
        end_with_supervisor({SUPERVISOR_ENV: 'plant'})


def test_a_process_the_supervisor_did_not_start_itself_is_left_to_its_own_parent():
    # This process is alive and is not its own parent: a grandchild's view.
    before = death_signal()
    assert end_with_supervisor({SUPERVISOR_ENV: str(os.getpid())}) is None
    assert death_signal() == before


def test_a_child_of_the_supervisor_asks_for_a_sigterm_at_its_death():
    out = subprocess.run([sys.executable, '-c', PROBE], env=supervisor_environment(),
                         capture_output=True, text=True, timeout=DEADLINE, check=True)
    assert out.stdout.split() == ['True', str(int(signal.SIGTERM))]


def ended(pid: int) -> bool:
    """Gone, or a zombie its new parent has not reaped yet."""
    try:
        stat = Path(f'/proc/{pid}/stat').read_text()
    except FileNotFoundError:
        return True
    return stat.rsplit(')', 1)[1].split()[0] == 'Z'


def has_dds_threads(pid: int) -> bool:
    """Whether the node got as far as its DDS participant (past end_with_supervisor)."""
    try:
        names = [p.read_text() for p in Path(f'/proc/{pid}/task').glob('*/comm')]
    except OSError:
        return False
    return any(name.startswith('dds.') for name in names)


def wait_for(condition, deadline: float) -> bool:
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.1)
    return True


def test_a_node_ends_cleanly_when_its_supervisor_is_killed(tmp_path):
    log = tmp_path / 'controller.log'
    supervisor_script = textwrap.dedent(f"""
        import sys, time
        from pathlib import Path
        from suspension_sim.app.processes import NodeProcess
        node = NodeProcess('controller',
                           [sys.executable, '-m', 'suspension_control.nodes.controller'],
                           Path({str(log)!r}))
        node.start()
        print(node.pid, flush=True)
        time.sleep({DEADLINE * 3})
    """)
    supervisor = subprocess.Popen([sys.executable, '-c', supervisor_script],
                                  stdout=subprocess.PIPE, text=True)
    node_pid = None
    try:
        node_pid = int(supervisor.stdout.readline())
        assert wait_for(lambda: has_dds_threads(node_pid) or ended(node_pid),
                        time.monotonic() + DEADLINE), 'the node never started'
        assert not ended(node_pid), log.read_text()
        supervisor.kill()
        supervisor.wait(timeout=DEADLINE)
        assert wait_for(lambda: ended(node_pid), time.monotonic() + DEADLINE), \
            'the node outlived its supervisor'
        assert 'Traceback' not in log.read_text()
    finally:
        supervisor.kill()
        supervisor.wait(timeout=DEADLINE)
        if node_pid is not None and not ended(node_pid):
            os.killpg(node_pid, signal.SIGKILL)
