"""A real steady-plant and steadyd for the tests, under a prefix of their own, and the
remote bridge (`steadyctl remote serve`) beside them.

STEADY_BIN_DIR names the folder of the built binaries (tests/tests/python.rs sets it to
target/debug); STEADY_LAYOUTS the `layouts` example's binary.
"""

import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
import uuid


def binary(name: str) -> str:
    folder = os.environ.get("STEADY_BIN_DIR")
    if not folder:
        raise RuntimeError("STEADY_BIN_DIR is not set: run these tests through `cargo test` (tests/tests/python.rs)")
    path = os.path.join(folder, name)
    if not os.path.exists(path):
        raise RuntimeError(f"{path} is not built: run `cargo build --workspace --bins`")
    return path


class Rig:
    """steady-plant (simulated) and steadyd in lockstep, stopped at the end: the client's
    behaviour is tested on a pair whose time steps with its cycles, so a busy host slows it
    rather than faulting it."""

    def __init__(self, daemon_args=()):
        self.prefix = f"py{os.getpid()}-{uuid.uuid4().hex[:8]}"
        self.work = tempfile.mkdtemp(prefix="steady-python-")
        common = dict(cwd=self.work, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        self.plant = subprocess.Popen(
            [binary("steady-plant"), "sim", "--prefix", self.prefix, "--clock", "lockstep"], **common
        )
        self.daemon = subprocess.Popen(
            [binary("steadyd"), "--prefix", self.prefix, "--clock", "lockstep", *daemon_args], **common
        )

    def wait_holding(self, steady, timeout_s=20.0):
        since = time.monotonic()
        while True:
            try:
                status = steady.status()
                if status.mode == 2:
                    return status
            except Exception:
                pass
            if time.monotonic() - since > timeout_s:
                raise AssertionError(f"steadyd never held: {self.stop()}")
            time.sleep(0.05)

    def stop(self) -> str:
        said = []
        for proc in (self.daemon, self.plant):
            if proc.poll() is None:
                proc.terminate()
            try:
                _, err = proc.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                _, err = proc.communicate()
            said.append(err.decode(errors="replace"))
        return "\n".join(said)


def free_port() -> int:
    """A TCP port nothing listens on at this moment (the kernel's pick)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Bridge:
    """`steadyctl remote serve` beside a Rig, once it says it serves (its first stdout
    line); stopped with SIGTERM, as its systemd unit is. Its output goes to files, so that
    its log of commands never fills a pipe and holds it up."""

    def __init__(self, prefix: str, args, ready_within_s: float = 30.0):
        self.work = tempfile.mkdtemp(prefix="steady-bridge-")
        self.stdout = open(os.path.join(self.work, "stdout"), "w+b")
        self.stderr = open(os.path.join(self.work, "stderr"), "w+b")
        self.proc = subprocess.Popen(
            [binary("steadyctl"), "--prefix", prefix, *args],
            cwd=self.work,
            stdout=self.stdout,
            stderr=self.stderr,
        )
        self.first_line = self._first_line(ready_within_s)
        if not self.first_line.startswith("serving steady/"):
            said = self.stop()
            raise AssertionError(f"the bridge said {self.first_line!r}: {said}")

    def _first_line(self, within_s: float) -> str:
        since = time.monotonic()
        while time.monotonic() - since < within_s:
            with open(self.stdout.name, "rb") as f:
                text = f.read()
            if b"\n" in text:
                return text.split(b"\n", 1)[0].decode(errors="replace")
            if self.proc.poll() is not None:
                return f"(nothing: it exited with {self.proc.returncode})"
            time.sleep(0.02)
        return f"(nothing within {within_s} s)"

    def said(self) -> str:
        """What it has written to stderr so far (its log of commands, by sender)."""
        with open(self.stderr.name, "rb") as f:
            return f.read().decode(errors="replace")

    def stop(self) -> str:
        """Stops it; what it wrote to stderr (its exit code is `proc.returncode`)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        said = self.said()
        self.stdout.close()
        self.stderr.close()
        shutil.rmtree(self.work, ignore_errors=True)
        return said
