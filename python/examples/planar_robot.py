#!/usr/bin/env python3
"""A numpy planar arm as babbled's robot (what `babbled --sim` does with
babble-sim, in Python): every joint command moves the arm to the commanded
posture and is answered with its end-effector position.

    babbled --scenario sim/scenarios/planar10.toml --state-dir DIR --lockstep --prefix demo &
    python python/examples/planar_robot.py --prefix demo

Replace ``fk`` (and the posture update) by your simulator's step, e.g.
MuJoCo's ``mj_step`` and ``data.site_xpos``, to plug it in.

SIGUSR1 engages a simulated e-stop (states carry ESTOP, babbled holds),
SIGUSR2 releases it; SIGTERM/SIGINT stop the arm.
"""

import argparse
import signal
import sys

import numpy as np

import babble


def planar_fk(links):
    """Forward kinematics of a planar chain (m): joint angles add up."""
    links = np.asarray(links, dtype=float)

    def fk(q):
        a = np.cumsum(q)
        return np.array([np.sum(links * np.cos(a)), np.sum(links * np.sin(a))])

    return fk


def sequential_fk(links):
    """The same sums in babble-sim's order (left to right, one link at a
    time), so a noise-free run reproduces babble-sim's numbers exactly."""

    def fk(q):
        x = y = a = 0.0
        for l, qi in zip(links, q):
            a += qi
            x += l * np.cos(a)
            y += l * np.sin(a)
        return np.array([x, y])

    return fk


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--prefix", default="babble")
    p.add_argument("--links", type=float, nargs="+", default=[0.1] * 10, help="link lengths (m)")
    p.add_argument("--home", type=float, nargs="+", help="start posture (rad); default the planar10 home")
    p.add_argument("--limit", type=float, default=np.pi, help="joint limit ±rad (commands beyond are clamped)")
    p.add_argument("--real-time", action="store_true", help="babbled runs without --lockstep")
    p.add_argument("--exact", action="store_true", help="babble-sim's summation order (bit-identical runs)")
    a = p.parse_args()
    n = len(a.links)
    home = a.home or [0.220796] + [0.3] * (n - 1)
    stop, estop = [False], [False]

    def on_stop(*_):
        stop[0] = True

    def on_estop(sig, _):
        estop[0] = sig == signal.SIGUSR1

    signal.signal(signal.SIGTERM, on_stop)
    signal.signal(signal.SIGINT, on_stop)
    signal.signal(signal.SIGUSR1, on_estop)
    signal.signal(signal.SIGUSR2, on_estop)
    fk = (sequential_fk if a.exact else planar_fk)(a.links)
    limits = [[-a.limit, a.limit]] * n
    with babble.RobotSide(a.prefix, joints=n, dim=2, lockstep=not a.real_time, limits=limits) as robot:
        print(f"planar arm of {n} links serving prefix '{a.prefix}'", flush=True)
        robot.run(fk, home, stop=lambda: stop[0], estop=lambda: estop[0])
        print(f"stopping; {robot.refused} commands refused, {robot.clamped} clamped", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
