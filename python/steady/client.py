"""`steady.connect(prefix)`: the daemon's and the plant's services, from Python, over
iceoryx2 on this machine (`connect(remote=...)` hands over to remote.py).

Every command goes through the daemon's own validation and comes back as its
DaemonStatus; a refusal raises `Refused` with the daemon's code and sentence. Nothing
here makes a service: a client only opens what steadyd and steady-plant made
(docs/ipc.md), and waits for them within its timeout.
"""

import ctypes
import time
from typing import Iterator, Optional

import iceoryx2 as iox2

from . import messages as m
from .connection import Connection
from .errors import NotRunning, SteadyError, ViewOnly
from .ipc import Root, view_of
from .remote import DEFAULT_ARM, Remote

DEFAULT_PREFIX = "steady"
#: As docs/ipc.md gives them: the buffers a reader may ask for.
TELEMETRY_BUFFER = 4096
CYCLES_BUFFER = 4096


def _open_pubsub(node, name: str, payload, buffer: int, history: int):
    return (
        node.service_builder(iox2.ServiceName.new(name))
        .publish_subscribe(payload)
        .subscriber_max_buffer_size(buffer)
        .history_size(history)
        .enable_safe_overflow(True)
        .open()
    )


def _open_reqres(node, name: str, request, response):
    return (
        node.service_builder(iox2.ServiceName.new(name))
        .request_response(request, response)
        .open()
    )


class Steady(Connection):
    """A connection to one steady instance (a prefix) under one IPC root: the calls of
    `Connection`, carried by iceoryx2."""

    def __init__(self, prefix: str = DEFAULT_PREFIX, timeout_s: float = 2.0, root: Optional[str] = None):
        self.prefix = prefix
        self.timeout_s = timeout_s
        self.root = Root(root)
        self._node = self.root.node("steady-python")
        self._ports = {}
        self._port_ids = []

    # -- ports, opened when first used -------------------------------------------------

    def _client(self, key: str, service: str, request, response, who: str):
        if key in self._ports:
            return self._ports[key]
        operator = view_of(self.root.path)
        if operator is not None:
            raise ViewOnly(
                f"{self.root.path} is a read-only view of steady's telemetry (of {operator}): "
                f"commands, status and stats are served to operators at {operator}"
            )
        since = time.monotonic()
        while True:
            try:
                factory = _open_reqres(self._node, service, request, response)
                break
            except Exception as e:  # iceoryx2 raises its own open errors
                if time.monotonic() - since > self.timeout_s:
                    raise NotRunning(
                        f"cannot open {service} ({e}): is {who} running under prefix '{self.prefix}'?"
                    ) from None
                time.sleep(0.01)
        port = factory.client_builder().create()
        self._port_ids.append(port.id.value)
        self._share_and_nudge(lambda: factory.client_builder().create())
        self._ports[key] = port
        return port

    def _share_and_nudge(self, make_port) -> None:
        # The daemon's user opens this port's connection only once it is the group's; a
        # peer that tried too early retries when its list of peers changes.
        if self.root.share() > 0:
            nudge = make_port()
            self._port_ids.append(nudge.id.value)
            nudge.delete()

    def _ask(self, port, request, who: str):
        since = time.monotonic()
        pending = port.send_copy(request)
        while True:
            response = pending.receive()
            if response is not None:
                answer = response.payload().contents.copy()
                response.delete()
                pending.delete()
                return answer
            if time.monotonic() - since > self.timeout_s:
                pending.delete()
                raise NotRunning(f"no answer from {who} within {self.timeout_s * 1e3:.0f} ms: is it running?")
            time.sleep(0.0005)

    # -- the requests, as iceoryx2 carries them ------------------------------------------

    def _exchange_daemon(self, request: m.DaemonRequest) -> m.DaemonStatus:
        port = self._client("daemon", f"{self.prefix}/daemon/command", m.DaemonRequest, m.DaemonStatus, "steadyd")
        return self._ask(port, request, "steadyd")

    def _exchange_plant(self, request: m.PlantRequest) -> m.PlantStatus:
        port = self._client("plant", f"{self.prefix}/plant/command", m.PlantRequest, m.PlantStatus, "steady-plant")
        return self._ask(port, request, "steady-plant")

    def _loop_stats(self, reset: bool, hdr_name: str, plant: bool) -> m.LoopStats:
        request = m.StatsRequest()
        request.protocol_version = m.PROTOCOL_VERSION
        request.reset = 1 if reset else 0
        name = hdr_name.encode()
        if len(name) > 96:
            raise SteadyError(f"hdr_name is {len(name)} bytes: at most 96")
        ctypes.memmove(request.hdr_path, name, len(name))
        who = "steady-plant" if plant else "steadyd"
        service = f"{self.prefix}/{'plant' if plant else 'daemon'}/stats"
        port = self._client("plant_stats" if plant else "daemon_stats", service, m.StatsRequest, m.LoopStats, who)
        return self._ask(port, request, who)

    # -- telemetry -----------------------------------------------------------------------

    def telemetry(self, every_cycle: bool = False, timeout_s: Optional[float] = None) -> Iterator[m.Telemetry]:
        """Telemetry as it comes: every `telemetry_every`-th cycle (about 100 Hz by default),
        or every cycle (`every_cycle`, 1 kHz, stale cycles flagged). Each is a copy. Ends
        with NotRunning when nothing came for `timeout_s` (default: the connection's)."""
        name = f"{self.prefix}/daemon/{'cycles' if every_cycle else 'telemetry'}"
        since = time.monotonic()
        while True:
            try:
                factory = _open_pubsub(self._node, name, m.Telemetry, CYCLES_BUFFER, 0)
                break
            except Exception as e:
                if time.monotonic() - since > self.timeout_s:
                    raise NotRunning(f"cannot open {name} ({e}): is steadyd running under prefix '{self.prefix}'?") from None
                time.sleep(0.01)
        subscriber = factory.subscriber_builder().buffer_size(CYCLES_BUFFER).create()
        self._port_ids.append(subscriber.id.value)
        self._share_and_nudge(lambda: factory.subscriber_builder().buffer_size(1).create())
        silence = self.timeout_s if timeout_s is None else timeout_s
        last = time.monotonic()
        try:
            while True:
                sample = subscriber.receive()
                if sample is None:
                    if time.monotonic() - last > silence:
                        raise NotRunning(f"no telemetry on {name} for {silence:.1f} s: is steadyd running?")
                    time.sleep(0.001)
                    continue
                t = sample.payload().contents.copy()
                sample.delete()
                last = time.monotonic()
                if t.protocol_version == m.PROTOCOL_VERSION:
                    yield t
        finally:
            subscriber.delete()

    # -- the end -------------------------------------------------------------------------

    def close(self) -> None:
        for port in self._ports.values():
            port.delete()
        self._ports.clear()
        # iceoryx2 removes the node's files when its last reference goes.
        self._node = None
        self.root.remove_connections(self._port_ids)
        self._port_ids.clear()


def connect(
    prefix: str = DEFAULT_PREFIX,
    timeout_s: float = 2.0,
    root: Optional[str] = None,
    *,
    remote: Optional[str] = None,
    arm: Optional[str] = None,
    tls_dir: Optional[str] = None,
) -> Connection:
    """A connection to the steady instance under `prefix` (steadyd's `--prefix`) on this
    machine or, with `remote` (`tcp/HOST:PORT` or `tls/HOST:PORT`), to the arm `arm`
    through its bridge (docs/remote.md; `tls_dir` for mutual TLS). Both offer the same
    calls and raise the same errors."""
    if remote is None:
        if arm is not None or tls_dir is not None:
            raise SteadyError("arm and tls_dir are for a remote connection: give remote='tls/HOST:PORT' too")
        return Steady(prefix, timeout_s, root)
    if prefix != DEFAULT_PREFIX or root is not None:
        raise SteadyError(
            f"prefix and root are for a local connection: the bridge at {remote} serves its own prefix; name its arm"
        )
    return Remote(remote, DEFAULT_ARM if arm is None else arm, tls_dir, timeout_s)
