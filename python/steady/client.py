"""`steady.connect(prefix)`: the daemon's and the plant's services, from Python.

Every command goes through the daemon's own validation and comes back as its
DaemonStatus; a refusal raises `Refused` with the daemon's code and sentence. Nothing
here makes a service: a client only opens what steadyd and steady-plant made
(docs/ipc.md), and waits for them within its timeout.
"""

import ctypes
import math
import time
from typing import Iterator, Optional, Sequence

import iceoryx2 as iox2

from . import messages as m
from .errors import NotRunning, Refused, SteadyError, ViewOnly
from .ipc import Root, view_of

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


class Steady:
    """A connection to one steady instance (a prefix) under one IPC root."""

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

    # -- the daemon ----------------------------------------------------------------------

    def _daemon(self, kind: int, values: Sequence[Optional[float]] = (), what: str = "") -> m.DaemonStatus:
        request = m.DaemonRequest()
        request.protocol_version = m.PROTOCOL_VERSION
        request.kind = kind
        for i, value in enumerate(values):
            if value is None:
                continue
            if not math.isfinite(value):
                raise SteadyError(f"{what}: value {i} = {value} is not a finite number")
            request.values[i] = float(value)
            request.given |= 1 << i
        port = self._client("daemon", f"{self.prefix}/daemon/command", m.DaemonRequest, m.DaemonStatus, "steadyd")
        status = self._ask(port, request, "steadyd")
        if status.result != 0:
            raise Refused(what or f"request {kind}", status.result, status.reason_text)
        return status

    def status(self) -> m.DaemonStatus:
        return self._daemon(m.DaemonKind.STATUS, what="status")

    def phri(self, on: bool) -> m.DaemonStatus:
        """Physical human-robot interaction on (the surgeon moves the tool) or off (the
        pose at that moment becomes the set-point)."""
        kind = m.DaemonKind.PHRI_ON if on else m.DaemonKind.PHRI_OFF
        return self._daemon(kind, what="phri on" if on else "phri off")

    def hold(self) -> m.DaemonStatus:
        return self._daemon(m.DaemonKind.HOLD, what="hold")

    def set_point(self, x_m: float, y_m: float, z_m: float, over_s: Optional[float] = None) -> m.DaemonStatus:
        """Moves the set-point, in the paper's frame (y up), as a step or over `over_s`."""
        return self._daemon(m.DaemonKind.SET_POINT, (x_m, y_m, z_m, over_s), "set_point")

    def track_concave_square(self, radius_m: float, period_s: float) -> m.DaemonStatus:
        return self._daemon(m.DaemonKind.TRACK_CONCAVE_SQUARE, (radius_m, period_s), "track")

    def gains(
        self,
        stiffness_n_per_m: Optional[float] = None,
        damping_n_s_per_m: Optional[float] = None,
        eta: Optional[float] = None,
        gamma: Optional[float] = None,
        t_it_s: Optional[float] = None,
    ) -> m.DaemonStatus:
        """Changes the gains given; the others stay as they are."""
        values = (stiffness_n_per_m, damping_n_s_per_m, eta, gamma, t_it_s)
        return self._daemon(m.DaemonKind.SET_GAINS, values, "set_gains")

    def learning(self, on: bool) -> m.DaemonStatus:
        kind = m.DaemonKind.LEARN_ON if on else m.DaemonKind.LEARN_OFF
        return self._daemon(kind, what="learn on" if on else "learn off")

    def learning_reset(self) -> m.DaemonStatus:
        return self._daemon(m.DaemonKind.LEARN_RESET, what="learn reset")

    def learning_load(self, learned_force_n: Sequence[float]) -> m.DaemonStatus:
        return self._daemon(m.DaemonKind.LEARN_LOAD, tuple(learned_force_n), "learn load")

    def reset_fault(self) -> m.DaemonStatus:
        return self._daemon(m.DaemonKind.RESET_FAULT, what="reset")

    def stats(self, reset: bool = False, hdr_name: str = "", plant: bool = False) -> m.LoopStats:
        """The loop's timing (the daemon's RT loop, or the plant's)."""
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
        stats = self._ask(port, request, who)
        if stats.result != 0:
            raise Refused("stats", stats.result, stats.reason_text)
        return stats

    # -- the simulated plant -------------------------------------------------------------

    def _plant(self, kind: int, values: Sequence[float], what: str) -> m.PlantStatus:
        request = m.PlantRequest()
        request.protocol_version = m.PROTOCOL_VERSION
        request.kind = kind
        for i, value in enumerate(values):
            request.values[i] = float(value)
        port = self._client("plant", f"{self.prefix}/plant/command", m.PlantRequest, m.PlantStatus, "steady-plant")
        status = self._ask(port, request, "steady-plant")
        if status.result != 0:
            raise Refused(what, status.result, status.reason_text)
        return status

    def plant_status(self) -> m.PlantStatus:
        return self._plant(m.PlantKind.STATUS, (), "plant status")

    def payload(self, total_kg: float) -> m.PlantStatus:
        """Simulation: the tool now carries `total_kg` (0 detaches)."""
        if total_kg == 0:
            return self._plant(m.PlantKind.DETACH_PAYLOAD, (), "detach")
        return self._plant(m.PlantKind.ATTACH_PAYLOAD, (total_kg,), "payload")

    def push(self, force_n: Sequence[float], duration_s: float) -> m.PlantStatus:
        """Simulation: a hand pushes the tool with `force_n` for `duration_s`."""
        fx, fy, fz = force_n
        return self._plant(m.PlantKind.PUSH, (fx, fy, fz, duration_s), "push")

    def guide(self, target_m: Sequence[float], duration_s: float, stiffness_n_per_m: float) -> m.PlantStatus:
        """Simulation: a hand leads the tool to `target_m` over `duration_s`."""
        x, y, z = target_m
        return self._plant(m.PlantKind.GUIDE, (x, y, z, duration_s, stiffness_n_per_m), "guide")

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

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def connect(prefix: str = DEFAULT_PREFIX, timeout_s: float = 2.0, root: Optional[str] = None) -> Steady:
    """A connection to the steady instance under `prefix` (steadyd's `--prefix`)."""
    return Steady(prefix, timeout_s, root)
