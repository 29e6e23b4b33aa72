"""Every Client call against a real babbled (lockstep, babble-sim as its
robot) on the two-branch planar scenario."""

import math
import time

import numpy as np
import pytest

import babble

DOWN = [-0.942478] + [-0.232711] * 9


def planar_fk(q):
    a = np.cumsum(q)
    return np.array([0.1 * np.cos(a).sum(), 0.1 * np.sin(a).sum()])


def wait_for(c, what, pred, timeout=60):
    deadline = time.monotonic() + timeout
    while True:
        st = c.status()
        if pred(st):
            return st
        assert time.monotonic() < deadline, f"timed out waiting for {what}: {st}"
        time.sleep(0.05)


def test_status_and_watch(branches_daemon):
    c = branches_daemon.client()
    st = c.status()
    assert st.mode in ("intrinsic", "extrinsic")
    assert st.robot_connected
    assert st.q.shape == (10,) and st.x.shape == (2,)
    assert np.allclose(planar_fk(st.q), st.x, atol=1e-9), "status x is the arm's position"
    epochs = [s.epoch for _, s in zip(range(4), c.watch())]
    assert epochs == sorted(epochs) and epochs[-1] > epochs[0], epochs


def test_goals_goal_info_and_curve(branches_daemon):
    c = branches_daemon.client()
    g = c.goals()
    assert g.ndim == 2 and g.shape[1] == 2 and len(g) >= 20
    info = c.goal_info()
    assert len(info) == len(g)
    assert all(np.array_equal(i.x, row) for i, row in zip(info, g))
    assert all(i.train for i in info)
    wait_for(c, "an evaluated epoch", lambda s: s.val_rmse_m is not None)
    cv = c.curve()
    assert len(cv.epoch) >= 1 and list(cv.epoch) == sorted(cv.epoch)
    assert np.all(np.isfinite(cv.val_rmse_m)) and np.all(cv.val_rmse_m > 0)


def test_add_and_remove_a_goal(branches_daemon):
    c = branches_daemon.client()
    n = len(c.goals())
    c.add_goal([-0.5, 0.1])
    g = c.goals()
    assert len(g) == n + 1 and np.allclose(g[-1], [-0.5, 0.1])
    # The daemon refuses, for a moment, to remove the goal under practice.
    for _ in range(200):
        try:
            c.remove_goal(n)
            break
        except babble.Rejected as e:
            assert "try again" in e.reason, e.reason
            time.sleep(0.02)
    assert len(c.goals()) == n
    with pytest.raises(babble.Rejected):
        c.remove_goal(10_000)


def test_pause_resume_and_save(branches_daemon):
    c = branches_daemon.client()
    c.pause()
    st = wait_for(c, "paused", lambda s: s.mode == "paused")
    time.sleep(0.3)
    assert c.status().samples == st.samples, "no sample is taken while paused"
    c.resume()
    wait_for(c, "learning again", lambda s: s.samples > st.samples)
    assert "saved" in c.save()


def test_ik_fk_branches_and_homes(branches_daemon):
    c = branches_daemon.client()
    wait_for(c, "the second branch", lambda s: len(c.branches()) >= 2 and s.epoch > 150, timeout=120)
    bs = c.branches()
    assert bs[0].home.shape == (10,) and np.allclose(bs[0].home, DOWN)
    x = [-0.45, -0.2]
    a = c.ik(x)
    assert a.q.shape == (10,)
    assert np.linalg.norm(planar_fk(a.q) - x) < 0.03
    for solver in ("llm", "oarbf"):
        a = c.ik(x, solver=solver, branch=bs[0].name, q_from=DOWN)
        assert a.solver == solver
        assert np.linalg.norm(planar_fk(a.q) - x) < 0.03, (solver, a)
    t = c.ik(x, solver="oarbf", q_from=DOWN, track=20)
    assert np.linalg.norm(planar_fk(t.q) - x) < 0.03
    f = c.fk(a.q)
    assert f.x.shape == (2,) and np.linalg.norm(f.x - planar_fk(a.q)) < 0.03
    # A new home posture: a third branch, listed under its name.
    up = [0.5] + [0.2] * 9
    n = len(bs)
    said = c.set_home(up, name="py-home")
    assert f"new branch {n}" in said, said
    wait_for(c, "the new branch", lambda s: s.branch == n)
    bs = c.branches()
    assert bs[-1].name == "py-home" and np.allclose(bs[-1].home, up)
    with pytest.raises(babble.Rejected) as e:
        c.set_home(DOWN, name="py-home")
    assert "another home posture" in e.value.reason
    with pytest.raises(babble.Rejected):
        c.ik(x, branch="no-such-branch")


def test_demo_verdicts(branches_daemon):
    c = branches_daemon.client()
    wait_for(c, "learning", lambda s: s.epoch > 20)
    v = c.demo([-0.45, -0.2])
    assert v.verdict in ("known", "novel", "pending")
    assert v.reason
    if v.error_m is not None:
        assert math.isfinite(v.error_m)
    with pytest.raises(babble.Rejected) as e:
        c.demo([5.0, 5.0])
    assert "workspace" in e.value.reason
