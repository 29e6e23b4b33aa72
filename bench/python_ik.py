"""Python Client.ik round trips (bench/python_ik.sh): the daemon's goals as
targets, in turn, timed around each call. Prints one JSON line."""

import json
import sys
import time

import numpy as np

import babble

prefix, n = sys.argv[1], int(sys.argv[2])
c = babble.Client(prefix)
goals = c.goals()
st = c.status()
for g in goals[:100]:  # warm-up
    c.ik(g)
lat = np.empty(n)
start = time.perf_counter()
for k in range(n):
    g = goals[k % len(goals)]
    t = time.perf_counter_ns()
    c.ik(g)
    lat[k] = (time.perf_counter_ns() - t) / 1e3
wall = time.perf_counter() - start
print(json.dumps({
    "n": n, "prototypes": st.prototypes,
    "p50_us": float(np.percentile(lat, 50)), "p99_us": float(np.percentile(lat, 99)),
    "max_us": float(lat.max()), "queries_per_s": n / wall,
}))
