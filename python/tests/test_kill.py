"""A Python client killed with SIGKILL mid-request leaves babbled serving
the others."""

import random
import signal
import subprocess
import time

from conftest import killed_pid, python_child

HAMMER = """
import sys, babble
c = babble.Client(sys.argv[1])
n = 0
while True:
    c.ik([0.3, 0.4])
    n += 1
    if n == 50:
        print("running", flush=True)
"""


def test_a_client_killed_mid_request_leaves_babbled_serving_others(daemons):
    d = daemons("sim/scenarios/planar10.toml", tag="kill")
    c = d.client()
    rng = random.Random(7)
    for round_ in range(5):
        h = python_child("-c", HAMMER, d.prefix, stdout=subprocess.PIPE, text=True)
        assert h.stdout.readline().strip() == "running", f"round {round_}: the hammer never ran"
        # It sends a request every ~100 µs: a kill lands mid-request or
        # between two with an answer in flight.
        time.sleep(rng.uniform(0.0, 0.05))
        h.send_signal(signal.SIGKILL)
        h.wait()
        killed_pid(h.pid)
        before = c.status().epoch
        t = time.monotonic()
        a = c.ik([0.3, 0.4])
        assert time.monotonic() - t < 1.0, f"round {round_}: answer after {time.monotonic() - t:.3f} s"
        assert a.q.shape == (10,)
        deadline = time.monotonic() + 5
        while c.status().epoch <= before:
            assert time.monotonic() < deadline, f"round {round_}: learning stopped"
            time.sleep(0.02)
    # The next node creation in this process removes the killed clients' nodes.
    import babble

    babble.Client(d.prefix).close()
