"""Real babbled processes for the tests: built binaries from the Rust
workspace (``BABBLE_BIN_DIR``, default ``target/debug``), each on a
service prefix of its own, stopped with SIGTERM at the end of the test."""

import itertools
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import babble

REPO = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("BABBLE_BIN_DIR", REPO / "target" / "debug"))
EXAMPLES = REPO / "python" / "examples"
_ids = itertools.count()


def exe(name):
    p = BIN / name
    if not p.exists():
        pytest.fail(f"{p} missing: run `cargo build --workspace --bins`, or set BABBLE_BIN_DIR")
    return str(p)


def unique_prefix(tag):
    return f"pyt-{tag}-{os.getpid()}-{next(_ids)}"


def killed_pid(pid):
    """Records a process this test killed with SIGKILL (tests/tests/process/python.rs
    checks that no IPC file of it is left)."""
    out = os.environ.get("BABBLE_KILLED_PIDS")
    if out:
        with open(out, "a") as f:
            f.write(f"{pid}\n")


class Daemon:
    """A babbled child process."""

    def __init__(self, tmp, scenario, *, sim=True, lockstep=True, extra=(), tag="d"):
        self.prefix = unique_prefix(tag)
        self.dir = tmp / self.prefix
        self.dir.mkdir()
        self.status_out = self.dir / "status.json"
        self.log = open(self.dir / "babbled.log", "w+")
        args = [exe("babbled"), "--scenario", scenario, "--prefix", self.prefix]
        args += ["--state-dir", str(self.dir / "state"), "--status-out", str(self.status_out)]
        if lockstep:
            args.append("--lockstep")
        if sim:
            exe("babble-sim")
            args.append("--sim")
        args += list(extra)
        env = dict(os.environ, RUST_LOG=os.environ.get("RUST_LOG", "warn"))
        self.proc = subprocess.Popen(args, cwd=REPO, stdout=self.log, stderr=subprocess.STDOUT, env=env)

    def client(self, timeout=30.0):
        """A Client, once the daemon publishes status (start-up may take seconds)."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                return babble.Client(self.prefix, connect_timeout=0.5)
            except babble.NoDaemon:
                if self.proc.poll() is not None:
                    pytest.fail(f"babbled exited with {self.proc.returncode}:\n{self.output()}")
                if time.monotonic() > deadline:
                    pytest.fail(f"babbled on {self.prefix} never published status:\n{self.output()}")

    def output(self):
        self.log.flush()
        self.log.seek(0)
        return self.log.read()

    def wait(self, timeout=60):
        return self.proc.wait(timeout=timeout)

    def stop(self, timeout=10):
        """SIGTERM; the exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            pytest.fail(f"babbled on {self.prefix} ignored SIGTERM for {timeout} s:\n{self.output()}")

    def final_status(self):
        return json.loads(self.status_out.read_text())


@pytest.fixture
def daemons(tmp_path):
    """Starts daemons; stops every one of them at the end of the test."""
    started = []

    def start(scenario, **kw):
        d = Daemon(tmp_path, scenario, **kw)
        started.append(d)
        return d

    yield start
    for d in started:
        d.stop()
        d.log.close()


@pytest.fixture(scope="module")
def branches_daemon(tmp_path_factory):
    """One lockstep daemon + babble-sim on the two-branch planar scenario
    (OARBF on: FK, branches and homes), shared by a module's tests."""
    d = Daemon(tmp_path_factory.mktemp("branches"), "tests/scenarios/planar10-branches.toml", tag="br")
    yield d
    d.stop()
    d.log.close()


def python_child(*args, **kw):
    """A Python child process of this interpreter (the package installed)."""
    return subprocess.Popen([sys.executable, *args], cwd=REPO, **kw)
