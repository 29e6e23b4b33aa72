"""``babble.RobotSide``: be babbled's robot, as babble-sim and the Baxter
adapter are. Plug a MuJoCo or PyBullet simulation, or a vendor SDK, in as
the arm babbled learns on.

The contract (docs/python.md, docs/protocol.md):

- lockstep (``babbled --lockstep``): answer every command with exactly one
  state carrying the command's ``seq``, after the arm reached the posture;
- real time: publish a state per command and stream the held posture
  (``seq`` 0) at ≥ 10 Hz while no command comes.

States carry the measured joints (rad) and the observed end-effector
position (m). Set ``estop`` or ``disabled`` and babbled holds.
"""

import logging
import time
from dataclasses import dataclass

import numpy as np

from . import messages as m
from . import services as s
from ._port import copy_out, wait

log = logging.getLogger("babble.robot")


@dataclass
class Command:
    """A validated joint command: go to ``q`` (rad).

    mode: ``messages.mode.SAMPLE`` (exploration), ``EXPLOIT`` (noise-free
    execution) or ``TRAJECTORY`` (real-time set-point). clamped: a finite
    command beyond a joint limit, brought inside the limits."""

    seq: int
    mode: int
    q: np.ndarray
    stamp_ns: int
    clamped: bool = False


class RobotSide:
    """The robot side of babbled's services on ``prefix``.

    joints, dim: the arm's joint count and task-space dimension (they must
    match the daemon's scenario). limits: optional (joints, 2) array of
    joint limits (rad); a command beyond them is clamped and flagged.
    """

    def __init__(self, prefix, joints, dim, lockstep=True, limits=None):
        if not 1 <= joints <= m.MAX_JOINTS:
            raise ValueError(f"joints must be 1…{m.MAX_JOINTS}, not {joints}")
        if not 1 <= dim <= m.MAX_DIM:
            raise ValueError(f"dim must be 1…{m.MAX_DIM}, not {dim}")
        self.prefix = prefix
        self.joints = joints
        self.dim = dim
        self.lockstep = lockstep
        self.limits = None if limits is None else np.asarray(limits, dtype=float).reshape(joints, 2)
        self.refused = 0
        self.clamped = 0
        n = self._node = s.node("babble-py-robot")
        self._commands = s.pubsub(n, prefix, s.COMMAND).subscriber_builder().create()
        self._states = s.pubsub(n, prefix, s.STATE).publisher_builder().create()
        self._wake = s.event(n, prefix, s.COMMAND).listener_builder().create()
        self._notify = s.event(n, prefix, s.STATE).notifier_builder().create()
        self._demos = s.pubsub(n, prefix, s.DEMO_OBSERVED).publisher_builder().create()
        self._query = s.event(n, prefix, s.QUERY).notifier_builder().create()
        self._last_stamp = 0

    def close(self):
        """Releases the ports and the node."""
        for port in ("_commands", "_states", "_wake", "_notify", "_demos", "_query"):
            p = self.__dict__.pop(port, None)
            if p is not None:
                p.delete()
        self._node = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _check(self, c):
        """The command as a ``Command``, or None (refused, logged)."""
        why = None
        if c.version != m.PROTOCOL_VERSION:
            why = f"protocol version {c.version}, this package speaks {m.PROTOCOL_VERSION}"
        elif c.joints != self.joints:
            why = f"{c.joints} joints, the arm has {self.joints}"
        else:
            q = m.floats(c.q, self.joints)
            if not np.all(np.isfinite(q)):
                why = "a joint value is not finite"
        if why is not None:
            self.refused += 1
            if self.refused <= 10 or (self.refused & (self.refused - 1)) == 0:
                log.warning("refused command seq %d: %s (%d refused)", c.seq, why, self.refused)
            return None
        clamped = False
        if self.limits is not None:
            inside = np.clip(q, self.limits[:, 0], self.limits[:, 1])
            if np.any(inside != q):
                clamped = True
                self.clamped += 1
                q = inside
        return Command(c.seq, c.mode, q, c.stamp_ns, clamped)

    def receive(self, timeout=0.05):
        """The next valid command, waiting up to ``timeout`` s; None if none
        came. Refused commands (wrong version or joint count, not finite)
        are counted in ``refused`` and skipped: answer them by publishing
        the unchanged posture with the refused command's seq if you need
        to, as babble-sim does."""
        deadline = time.monotonic() + timeout
        while True:
            sample = self._commands.receive()
            if sample is not None:
                cmd = self._check(copy_out(sample, m.JointCommand))
                if cmd is not None:
                    return cmd
                continue
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            wait(self._wake, min(left, 0.05))

    def publish(self, seq, q, x, estop=False, disabled=False, position_valid=True):
        """One state: measured joints ``q`` (rad) and observed end-effector
        position ``x`` (m), answering command ``seq`` (0: none)."""
        st = m.RobotState(version=m.PROTOCOL_VERSION, seq=int(seq))
        st.joints = m.fill(st.q, np.ravel(q), "q")
        st.dim = m.fill(st.x, np.ravel(x), "x")
        if st.joints != self.joints or st.dim != self.dim:
            raise ValueError(
                f"state of {st.joints} joints / {st.dim} coordinates; the arm has {self.joints} / {self.dim}"
            )
        f = m.flags.JOINTS_VALID | (m.flags.POSITION_VALID if position_valid else 0)
        if estop:
            f |= m.flags.ESTOP
        if disabled:
            f |= m.flags.DISABLED
        st.flags = f
        # Stamps must increase (babbled drops a state not newer than the last).
        stamp = max(time.monotonic_ns(), self._last_stamp + 1)
        self._last_stamp = stamp
        st.stamp_ns = stamp
        self._states.send_copy(st)
        self._notify.notify()

    def demo_observed(self, x):
        """The robot saw a human demonstrate goal ``x`` (m): babbled judges
        it as it judges a client's demo (§4.2)."""
        p = m.Position(version=m.PROTOCOL_VERSION)
        p.dim = m.fill(p.x, np.ravel(x), "x")
        self._demos.send_copy(p)
        self._query.notify()

    def run(self, fk, q0, stop=lambda: False, estop=lambda: False):
        """Serves a kinematic arm until ``stop()``: every command moves it
        to the commanded posture at once (lockstep) and is answered with
        ``fk(q)``. While ``estop()`` is true, commands are ignored and the
        states carry ESTOP. In real time the held posture is streamed at
        10 Hz while no command comes."""
        q = np.array(q0, dtype=float)
        last = time.monotonic()
        while not stop():
            cmd = self.receive(timeout=0.05)
            held = estop()
            if cmd is not None:
                if not held:
                    q = cmd.q
                self.publish(cmd.seq, q, fk(q), estop=held)
                last = time.monotonic()
            elif not self.lockstep and time.monotonic() - last >= 0.1:
                self.publish(0, q, fk(q), estop=held)
                last = time.monotonic()
            elif held and time.monotonic() - last >= 0.1:
                self.publish(0, q, fk(q), estop=True)
                last = time.monotonic()
        return q
