"""A real steady-plant and steadyd for the tests, under a prefix of their own.

STEADY_BIN_DIR names the folder of the built binaries (tests/tests/python.rs sets it to
target/debug); STEADY_LAYOUTS the `layouts` example's binary.
"""

import os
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
