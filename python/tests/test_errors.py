"""Every error class, each with the daemon's (or the package's) reason."""

import math
import os
import signal
import time

import pytest

import babble
from conftest import unique_prefix


def test_no_daemon_names_the_prefix_and_the_same_user_rule():
    p = unique_prefix("nobody")
    with pytest.raises(babble.NoDaemon) as e:
        babble.Client(p, connect_timeout=0.3)
    assert p in e.value.reason
    assert "same Unix user" in e.value.reason


@pytest.fixture(scope="module")
def planar(tmp_path_factory):
    """A lockstep daemon on planar10 (no OARBF: FK is unavailable)."""
    from conftest import Daemon

    d = Daemon(tmp_path_factory.mktemp("err"), "sim/scenarios/planar10.toml", tag="err")
    yield d
    d.stop()
    d.log.close()


def test_nan_is_rejected_with_the_daemons_reason(planar):
    c = planar.client()
    with pytest.raises(babble.Rejected) as e:
        c.ik([math.nan, 0.4])
    assert "not finite" in e.value.reason
    with pytest.raises(babble.Rejected) as e:
        c.demo([0.3, math.inf])
    assert "finite" in e.value.reason
    with pytest.raises(babble.Rejected):
        c.add_goal([math.nan, 0.3])


def test_a_wrong_dimension_is_rejected(planar):
    c = planar.client()
    with pytest.raises(babble.Rejected) as e:
        c.ik([0.3, 0.4, 0.1])
    assert "expected 2" in e.value.reason
    with pytest.raises(babble.Rejected) as e:
        c.ik([0.3, 0.4], q_from=[0.1] * 3)
    assert e.value.reason
    # More than a message can hold: refused before anything is sent.
    with pytest.raises(babble.Rejected) as e:
        c.ik([0.1] * 4)
    assert "at most 3" in e.value.reason


def test_outside_the_workspace_is_rejected(planar):
    c = planar.client()
    with pytest.raises(babble.Rejected) as e:
        c.ik([3.0, 4.0])
    assert "outside the workspace" in e.value.reason
    with pytest.raises(babble.Rejected):
        c.add_goal([3.0, 4.0])
    # The daemon still answers good queries afterwards.
    assert c.ik([0.3, 0.4]).q.shape == (10,)


def test_unavailable_without_the_oarbf(planar):
    c = planar.client()
    with pytest.raises(babble.Unavailable) as e:
        c.fk([0.1] * 10)
    assert "OARBF" in e.value.reason


def wait_until_stopped(pid, within=5.0):
    """Waits until every thread of ``pid`` is in the stopped state: SIGSTOP
    is delivered asynchronously, and a thread still running on the other
    core could answer one more request."""
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        states = []
        for tid in os.listdir(f"/proc/{pid}/task"):
            try:
                with open(f"/proc/{pid}/task/{tid}/stat") as f:
                    # The state follows the command name, which is in parentheses.
                    states.append(f.read().rsplit(")", 1)[1].split()[0])
            except FileNotFoundError:
                continue
        if states and all(s in ("T", "t") for s in states):
            return
        time.sleep(0.001)
    pytest.fail(f"process {pid} did not stop within {within} s of SIGSTOP (thread states {states})")


def test_a_daemon_that_does_not_answer_is_a_timeout(planar):
    c = planar.client()
    c.timeout = 0.5
    os.kill(planar.proc.pid, signal.SIGSTOP)
    try:
        wait_until_stopped(planar.proc.pid)
        with pytest.raises(babble.Timeout) as e:
            c.ik([0.3, 0.4])
        assert planar.prefix in e.value.reason
    finally:
        os.kill(planar.proc.pid, signal.SIGCONT)
    c.timeout = 5.0
    assert c.ik([0.3, 0.4]).q.shape == (10,)
