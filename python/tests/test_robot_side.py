"""A Python process as babbled's robot."""

import signal
import subprocess
import threading
import time

import numpy as np

import babble
from conftest import EXAMPLES, python_child

SCENARIO = "sim/scenarios/planar10.toml"


def test_a_numpy_arm_learns_exactly_as_babble_sim_does(daemons):
    """planar10 is noise-free and babbled is deterministic in lockstep: with
    the Python arm (the example, babble-sim's summation order) and with
    babble-sim, 20 epochs end with the same samples, the same validation
    and test RMSE to the last bit, and the same number of prototypes."""
    py = daemons(SCENARIO, sim=False, extra=["--max-epochs", "20"], tag="pyarm")
    robot = python_child(
        str(EXAMPLES / "planar_robot.py"), "--prefix", py.prefix, "--exact",
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    try:
        assert py.wait(timeout=120) == 0, py.output()
    finally:
        robot.send_signal(signal.SIGTERM)
        out, _ = robot.communicate(timeout=10)
    assert robot.returncode == 0, out
    assert "0 commands refused, 0 clamped" in out, out
    sim = daemons(SCENARIO, sim=True, extra=["--max-epochs", "20"], tag="simarm")
    assert sim.wait(timeout=120) == 0, sim.output()
    a, b = py.final_status(), sim.final_status()
    assert a["epoch"] == b["epoch"] == 20
    for key in ("samples", "val_rmse_m", "test_rmse_m", "prototypes", "units"):
        assert a[key] == b[key], (key, a[key], b[key])


def test_estop_from_the_python_robot_puts_babbled_in_hold(daemons):
    d = daemons(SCENARIO, sim=False, tag="estop")
    robot = python_child(str(EXAMPLES / "planar_robot.py"), "--prefix", d.prefix)
    try:
        c = d.client()
        deadline = time.monotonic() + 30
        while c.status().epoch < 3:
            assert time.monotonic() < deadline, "no learning with the Python robot"
            time.sleep(0.05)
        robot.send_signal(signal.SIGUSR1)
        deadline = time.monotonic() + 10
        while c.status().mode != "hold":
            assert time.monotonic() < deadline, f"not in hold: {c.status()}"
            time.sleep(0.02)
        held = c.status()
        assert "stop" in held.reason.lower() or held.reason, held
        time.sleep(0.5)
        assert c.status().mode == "hold"
        robot.send_signal(signal.SIGUSR2)
        deadline = time.monotonic() + 10
        while c.status().samples <= held.samples:
            assert time.monotonic() < deadline, f"did not resume: {c.status()}"
            time.sleep(0.02)
        assert c.status().mode != "hold"
    finally:
        robot.send_signal(signal.SIGTERM)
        assert robot.wait(timeout=10) == 0


def test_the_robot_side_api_by_hand_with_an_observed_demo(daemons):
    """receive / publish / demo_observed, in a thread of this process: the
    robot sees a human demonstrate a goal and babbled judges it."""
    d = daemons(SCENARIO, sim=False, tag="byhand")
    links = np.full(10, 0.1)
    home = np.array([0.220796] + [0.3] * 9)
    stop = threading.Event()
    demo_at = threading.Event()
    seen = []

    def robot():
        with babble.RobotSide(d.prefix, joints=10, dim=2, limits=[[-np.pi, np.pi]] * 10) as r:
            q = home
            while not stop.is_set():
                if demo_at.is_set():
                    r.demo_observed([0.3, 0.4])
                    demo_at.clear()
                cmd = r.receive(timeout=0.05)
                if cmd is None:
                    continue
                seen.append(cmd.mode)
                q = cmd.q
                a = np.cumsum(q)
                r.publish(cmd.seq, q, [links @ np.cos(a), links @ np.sin(a)])

    t = threading.Thread(target=robot)
    t.start()
    try:
        c = d.client()
        deadline = time.monotonic() + 30
        while c.status().epoch < 5:
            assert time.monotonic() < deadline, "no learning with the hand-made robot"
            time.sleep(0.05)
        assert babble.messages.mode.SAMPLE in seen and babble.messages.mode.EXPLOIT in seen
        before = c.status().last_demo
        demo_at.set()
        deadline = time.monotonic() + 30
        while c.status().last_demo == before:
            assert time.monotonic() < deadline, "the observed demo was never judged"
            time.sleep(0.05)
        assert "0.3" in c.status().last_demo, c.status().last_demo
    finally:
        stop.set()
        t.join(timeout=10)
    assert not t.is_alive()
