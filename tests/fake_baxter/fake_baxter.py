#!/usr/bin/python3
"""A fake Baxter for babble-baxter-adapter's integration test (rospy, real TCPROS).

Speaks the part of Baxter's ROS 1 interface the adapter uses
(baxter-adapter/msg/baxter_ros_interface.json):

- subscribes /robot/limb/left/joint_command (baxter_core_msgs/JointCommand),
  /robot/set_super_enable (std_msgs/Bool), /robot/set_super_reset
  (std_msgs/Empty), /robot/limb/left/set_speed_ratio (std_msgs/Float64);
- publishes /robot/joint_states (sensor_msgs/JointState, all of Baxter's
  joints in alphabetical order as the robot does), /robot/limb/left/endpoint_state
  (baxter_core_msgs/EndpointState, frame 'base', forward kinematics of the left
  arm from the same URDF as babble's robot model), /robot/state
  (baxter_core_msgs/AssemblyState), all at 100 Hz;
- a position controller: each 10 ms the joints move toward the last command,
  at most speed_ratio x the joint velocity limit; a command older than the
  command timeout (0.2 s) is dropped and the arm holds; commands are ignored
  while disabled or e-stopped;
- starts disabled; SIGUSR1 presses the e-stop (stopped, disabled), SIGUSR2
  releases the button (still stopped until /robot/set_super_reset).

Every 0.2 s it writes what it saw to --summary (JSON, atomically): command
count, receipt intervals, commands outside the limits or faster than the
velocity limits, commands while disabled, enable requests.

Message classes for baxter_core_msgs are generated with genpy (no catkin)
into --gen-dir from the adapter's vendored .msg files.
"""

import argparse
import json
import xml.etree.ElementTree as ET
import math
import os
import signal
import subprocess
import sys
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MSG = os.path.join(ROOT, "baxter-adapter", "msg")
LEFT = ["left_s0", "left_s1", "left_e0", "left_e1", "left_w0", "left_w1", "left_w2"]
OTHERS = ["head_nod", "head_pan", "l_gripper_l_finger_joint", "r_gripper_l_finger_joint",
          "right_s0", "right_s1", "right_e0", "right_e1", "right_w0", "right_w1", "right_w2", "torso_t0"]


def gen_messages(out):
    pkg = os.path.join(out, "baxter_core_msgs")
    if os.path.exists(os.path.join(pkg, "msg", "__init__.py")):
        return
    src = os.path.join(MSG, "baxter_core_msgs", "msg")
    files = [os.path.join(src, f) for f in sorted(os.listdir(src)) if f.endswith(".msg")]
    g = "/usr/lib/genpy/genmsg_py.py"
    inc = ["-Ibaxter_core_msgs:" + src, "-Istd_msgs:/usr/share/std_msgs/msg",
           "-Igeometry_msgs:/usr/share/geometry_msgs/msg"]
    subprocess.check_call([sys.executable, g, "-p", "baxter_core_msgs", "-o", os.path.join(pkg, "msg")] + inc + files)
    subprocess.check_call([sys.executable, g, "--initpy", "-p", "baxter_core_msgs", "-o", os.path.join(pkg, "msg")])
    open(os.path.join(pkg, "__init__.py"), "w").close()


def rpy(r, p, y):
    """URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr]]


def axis_angle(a, t):
    n = math.sqrt(sum(v * v for v in a))
    x, y, z = (v / n for v in a)
    c, s, C = math.cos(t), math.sin(t), 1 - math.cos(t)
    return [[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C]]


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def matvec(a, v):
    return [sum(a[i][k] * v[k] for k in range(3)) for i in range(3)]


class Chain:
    """The chain from `base` to `tip` of a URDF (xml.etree: the same file
    babble's robot model reads, parsed independently)."""

    def __init__(self, path, tip, base="base"):
        root = ET.parse(path).getroot()
        joints = {}
        for j in root.findall("joint"):
            o = j.find("origin")
            a = j.find("axis")
            lim = j.find("limit")
            joints[j.find("child").get("link")] = {
                "name": j.get("name"),
                "type": j.get("type"),
                "parent": j.find("parent").get("link"),
                "origin_xyz": [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()],
                "origin_rpy": [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()],
                "axis": [float(v) for v in (a.get("xyz") if a is not None else "1 0 0").split()],
                "limit": None if lim is None else {k: float(lim.get(k, "0")) for k in ("lower", "upper", "velocity")},
            }
        chain, at = [], tip
        while at != base:
            j = joints[at]
            chain.append(j)
            at = j["parent"]
        self.chain = list(reversed(chain))
        self.order = [j["name"] for j in self.chain if j["type"] == "revolute"]
        self.limits = {j["name"]: (j["limit"]["lower"], j["limit"]["upper"], j["limit"]["velocity"])
                       for j in self.chain if j["type"] == "revolute"}

    def fk(self, q):
        R = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
        p = [0.0, 0.0, 0.0]
        for j in self.chain:
            o = matvec(R, j["origin_xyz"])
            p = [p[i] + o[i] for i in range(3)]
            R = matmul(R, rpy(*j["origin_rpy"]))
            if j["type"] == "revolute":
                R = matmul(R, axis_angle(j["axis"], q[self.order.index(j["name"])]))
        return p


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--chain", default=os.path.join(ROOT, "robots", "data", "baxter", "baxter_left_arm.urdf"))
    ap.add_argument("--tip", default="left_gripper")
    ap.add_argument("--home", default="-0.17,-0.25,-0.12,0.93,-0.71,1.72,0.61")
    ap.add_argument("--summary", required=True)
    ap.add_argument("--gen-dir", required=True)
    ap.add_argument("--check-fk", action="store_true", help="print FK of two check postures and exit")
    a = ap.parse_args()

    chain = Chain(a.chain, a.tip)
    if a.check_fk:
        print(json.dumps({"zeros": chain.fk([0.0] * 7),
                          "home": chain.fk([float(v) for v in a.home.split(",")])}))
        return
    gen_messages(a.gen_dir)
    sys.path.insert(0, a.gen_dir)
    import rospy
    from baxter_core_msgs.msg import AssemblyState, EndpointState, JointCommand
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool, Empty, Float64

    lock = threading.Lock()
    q = [float(v) for v in a.home.split(",")]
    st = {"enabled": False, "stopped": False, "button": AssemblyState.ESTOP_BUTTON_UNPRESSED,
          "cmd": None, "cmd_at": 0.0, "ratio": 0.3}
    seen = {"commands": 0, "intervals_ms": [], "beyond_limits": 0, "max_step_ratio": 0.0,
            "while_disabled": 0, "bad_mode_or_names": 0, "enable_requests": 0, "resets": 0,
            "speed_ratio": None, "last_cmd_wall": None, "estops": 0}
    last = {"cmd": None, "t": None}

    def on_command(m):
        now = time.monotonic()
        with lock:
            seen["commands"] += 1
            if last["t"] is not None:
                seen["intervals_ms"].append((now - last["t"]) * 1e3)
            if m.mode != JointCommand.POSITION_MODE or list(m.names) != LEFT or len(m.command) != 7:
                seen["bad_mode_or_names"] += 1
                last["t"] = now
                return
            c = list(m.command)
            for n, v in zip(LEFT, c):
                lo, hi, _ = chain.limits[n]
                if not (lo <= v <= hi):
                    seen["beyond_limits"] += 1
                    break
            if last["cmd"] is not None:
                # Step between consecutive set-points, in units of one 10 ms
                # period at the joint's velocity limit.
                r = max(abs(x - y) / (chain.limits[n][2] * 0.01) for n, x, y in zip(LEFT, c, last["cmd"]))
                seen["max_step_ratio"] = max(seen["max_step_ratio"], r)
            last["cmd"], last["t"] = c, now
            seen["last_cmd_wall"] = time.time()
            if not st["enabled"] or st["stopped"]:
                seen["while_disabled"] += 1
                return
            st["cmd"], st["cmd_at"] = c, now

    def on_enable(m):
        with lock:
            seen["enable_requests"] += 1
            if m.data and not st["stopped"]:
                st["enabled"] = True
            if not m.data:
                st["enabled"] = False

    def on_reset(_m):
        with lock:
            seen["resets"] += 1
            if st["button"] != AssemblyState.ESTOP_BUTTON_PRESSED:
                st["stopped"] = False
                st["button"] = AssemblyState.ESTOP_BUTTON_UNPRESSED
                st["enabled"] = False

    def on_ratio(m):
        with lock:
            st["ratio"] = max(0.0, min(1.0, m.data))
            seen["speed_ratio"] = m.data

    def estop(_s, _f):
        with lock:
            st["stopped"], st["enabled"], st["button"], st["cmd"] = True, False, AssemblyState.ESTOP_BUTTON_PRESSED, None
            seen["estops"] += 1

    def release(_s, _f):
        with lock:
            if st["button"] == AssemblyState.ESTOP_BUTTON_PRESSED:
                st["button"] = AssemblyState.ESTOP_BUTTON_RELEASED

    rospy.init_node("fake_baxter", disable_signals=True)
    signal.signal(signal.SIGUSR1, estop)
    signal.signal(signal.SIGUSR2, release)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    rospy.Subscriber("/robot/limb/left/joint_command", JointCommand, on_command, queue_size=1, tcp_nodelay=True)
    rospy.Subscriber("/robot/set_super_enable", Bool, on_enable)
    rospy.Subscriber("/robot/set_super_reset", Empty, on_reset)
    rospy.Subscriber("/robot/limb/left/set_speed_ratio", Float64, on_ratio)
    js = rospy.Publisher("/robot/joint_states", JointState, queue_size=1, tcp_nodelay=True)
    ep = rospy.Publisher("/robot/limb/left/endpoint_state", EndpointState, queue_size=1, tcp_nodelay=True)
    rs = rospy.Publisher("/robot/state", AssemblyState, queue_size=1, latch=True)
    names = sorted(LEFT + OTHERS)

    def write_summary():
        with lock:
            iv = sorted(seen["intervals_ms"])
            s = dict(seen)
            s["intervals_ms"] = None
            s["intervals"] = len(iv)
            s["interval_p50_ms"] = iv[len(iv) // 2] if iv else None
            s["interval_p99_ms"] = iv[int(len(iv) * 0.99)] if iv else None
            s["enabled"], s["stopped"] = st["enabled"], st["stopped"]
            s["q"] = list(q)
        tmp = a.summary + ".tmp"
        with open(tmp, "w") as f:
            json.dump(s, f)
        os.replace(tmp, a.summary)

    period, next_t, last_summary = 0.01, time.monotonic(), 0.0
    while not stop.is_set() and not rospy.is_shutdown():
        next_t += period
        time.sleep(max(0.0, next_t - time.monotonic()))
        now = time.monotonic()
        with lock:
            if st["cmd"] is not None and now - st["cmd_at"] > 0.2:
                st["cmd"] = None  # command timeout: hold
            if st["cmd"] is not None and st["enabled"] and not st["stopped"]:
                for i, n in enumerate(LEFT):
                    step = chain.limits[n][2] * st["ratio"] * period
                    q[i] += max(-step, min(step, st["cmd"][i] - q[i]))
            qs = list(q)
            a_st = AssemblyState(ready=st["enabled"], enabled=st["enabled"], stopped=st["stopped"], error=False,
                                 estop_button=st["button"],
                                 estop_source=AssemblyState.ESTOP_SOURCE_USER if st["stopped"] else AssemblyState.ESTOP_SOURCE_NONE)
        m = JointState()
        m.header.stamp = rospy.Time.now()
        m.name = names
        m.position = [qs[LEFT.index(n)] if n in LEFT else 0.0 for n in names]
        js.publish(m)
        e = EndpointState()
        e.header.stamp = m.header.stamp
        e.header.frame_id = "base"
        x = chain.fk(qs)
        e.pose.position.x, e.pose.position.y, e.pose.position.z = x
        e.pose.orientation.w = 1.0
        ep.publish(e)
        rs.publish(a_st)
        if now - last_summary > 0.2:
            write_summary()
            last_summary = now
    write_summary()


if __name__ == "__main__":
    main()
