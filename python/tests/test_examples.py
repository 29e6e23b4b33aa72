"""The examples run against a real daemon and do what they say."""

import subprocess
import sys

from conftest import EXAMPLES, REPO


def run(*args, timeout=60):
    return subprocess.run(
        [sys.executable, *map(str, args)], cwd=REPO, capture_output=True, text=True, timeout=timeout
    )


def test_watch_curve_prints_epochs_and_draws_the_curve(daemons, tmp_path):
    d = daemons("sim/scenarios/planar10.toml", tag="curve")
    d.client()
    png = tmp_path / "curve.png"
    r = run(EXAMPLES / "watch_curve.py", "--prefix", d.prefix, "--seconds", "1", "--out", png)
    assert r.returncode == 0, r.stderr
    assert "validation RMSE" in r.stdout and f"wrote {png}" in r.stdout, r.stdout
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_inject_demo_prints_a_verdict_per_goal(daemons):
    d = daemons("sim/scenarios/planar10.toml", tag="demo")
    d.client()
    r = run(EXAMPLES / "inject_demo.py", "--prefix", d.prefix, "0.3", "0.4", "5", "5")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert len(lines) == 2, r.stdout
    assert any(v in lines[0] for v in ("known", "novel", "pending")), lines[0]
    assert "rejected" in lines[1] and "workspace" in lines[1], lines[1]
    r = run(EXAMPLES / "inject_demo.py", "--prefix", d.prefix, "0.3", "0.4", "0.5")
    assert r.returncode == 2 and "2 coordinates" in r.stderr, r.stderr
