"""
Nothing listens beyond localhost, and a study ends without a traceback.

``suspension graph --foxglove``, ``suspension study`` and ``suspension tune`` run as a user
starts them; while each runs, the listening TCP sockets of its whole process tree (the
Dask scheduler, workers and dashboard; the Foxglove server) are listed with psutil, and
any bound to another address than 127.0.0.1 or ::1 fails the test. Each run must show at
least the listener it is known to open (graph: Foxglove; study: the scheduler and its
dashboard), so the test cannot pass by looking after they closed.
"""

import ipaddress
from pathlib import Path
import subprocess
import sys
import time

import psutil
import pytest

pytestmark = pytest.mark.e2e

SUSPENSION = str(Path(sys.executable).with_name('suspension'))
RUN_TIMEOUT = 240.0     # s wall at most per command (a loaded machine)


def listeners(root: psutil.Process) -> set[tuple[int, str, int]]:
    """Return ``(pid, address, port)`` of every listening TCP socket of ``root``'s tree."""
    found = set()
    try:
        processes = [root] + root.children(recursive=True)
    except psutil.NoSuchProcess:
        return found
    for process in processes:
        try:
            connections = process.net_connections(kind='tcp')
        except (psutil.NoSuchProcess, psutil.AccessDenied, psutil.ZombieProcess):
            continue
        for connection in connections:
            if connection.status == psutil.CONN_LISTEN:
                found.add((process.pid, connection.laddr.ip, connection.laddr.port))
    return found


def run_watched(args: list[str], cwd: Path) -> tuple[int, str, set[tuple[int, str, int]]]:
    """Run ``suspension ARGS`` to its end; return (status, output, every listener seen)."""
    log = cwd / 'output.log'
    seen: set[tuple[int, str, int]] = set()
    with log.open('wb') as out:
        process = subprocess.Popen([SUSPENSION, *args], cwd=cwd, stdout=out,
                                   stderr=subprocess.STDOUT)
        root = psutil.Process(process.pid)
        deadline = time.monotonic() + RUN_TIMEOUT
        try:
            while process.poll() is None and time.monotonic() < deadline:
                seen |= listeners(root)
                time.sleep(0.05)
        finally:
            if process.poll() is None:
                process.kill()
            process.wait()
    return process.returncode, log.read_text(errors='replace'), seen


def not_loopback(seen: set[tuple[int, str, int]]) -> list[tuple[int, str, int]]:
    return sorted(s for s in seen if not ipaddress.ip_address(s[1].split('%')[0]).is_loopback)


def test_the_listener_check_sees_a_socket_on_every_interface(tmp_path):
    # The check itself: a socket on 0.0.0.0 in a child process is found and flagged.
    code = 'import socket, time; s = socket.socket(); s.bind(("0.0.0.0", 0)); s.listen(); ' \
           'time.sleep(30)'
    child = subprocess.Popen([sys.executable, '-c', code])
    try:
        seen: set = set()
        deadline = time.monotonic() + 20.0
        while not seen and time.monotonic() < deadline:
            seen = listeners(psutil.Process(child.pid))
            time.sleep(0.05)
    finally:
        child.kill()
        child.wait()
    assert [s[1] for s in not_loopback(seen)] == ['0.0.0.0']


def test_graph_with_foxglove_listens_on_localhost_only(tmp_path):
    status, output, seen = run_watched(
        ['graph', '--scenario', 'bump', '--controller', 'passive', '--duration', '1.5',
         '--foxglove', '0'], tmp_path)
    assert status == 0, output
    assert seen, 'no listening socket seen while the graph ran (the Foxglove server)'
    assert not_loopback(seen) == [], output
    assert 'Traceback' not in output


def test_study_listens_on_localhost_only_and_ends_without_a_traceback(tmp_path):
    status, output, seen = run_watched(
        ['study', '--quick', '--workers', '2', '--out', str(tmp_path / 'study')], tmp_path)
    assert status == 0, output
    # The scheduler, its dashboard, and each worker's and nanny's own.
    assert len(seen) >= 3, seen
    assert not_loopback(seen) == [], output
    assert 'Traceback' not in output, output
    assert 'heartbeat' not in output, output


def test_tune_listens_on_localhost_only(tmp_path):
    status, output, seen = run_watched(
        ['tune', '--controller', 'all', '--quick', '--generations', '1', '--population', '4',
         '--seeds', '1', '--out', str(tmp_path / 'tune')], tmp_path)
    assert status == 0, output
    # Every controller on the embedded Dask cluster: its scheduler, dashboard and workers.
    assert len(seen) >= 3, seen
    assert not_loopback(seen) == [], output
    assert 'Traceback' not in output


def test_the_dashboard_takes_another_interface_only_when_named():
    from suspension_sim.app.study import dashboard_address

    assert dashboard_address(None) == '127.0.0.1:0'
    assert dashboard_address('8787') == '127.0.0.1:8787'
    assert dashboard_address(':8787') == '127.0.0.1:8787'
    assert dashboard_address('0.0.0.0:8787') == '0.0.0.0:8787'
    with pytest.raises(ValueError, match='--dashboard x'):
        dashboard_address('x')
