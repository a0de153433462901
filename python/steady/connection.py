"""The calls every connection to steady offers, whatever carries them.

A connection only says how a request travels: over iceoryx2 on the arm's computer
(client.py) or over Zenoh through a bridge (remote.py). The requests are built here,
once, so that a value refused before sending (a NaN) and a refusal of the daemon read
the same over either, and a script runs unchanged against both.
"""

import math
from typing import Iterator, Optional, Sequence

from . import messages as m
from .errors import Refused, SteadyError


def daemon_request(kind: int, values: Sequence[Optional[float]] = (), what: str = "") -> m.DaemonRequest:
    """A DaemonRequest of `kind`: each value given sets its bit in `given`, so that the
    daemon changes only what was given (`None` leaves that one as it is)."""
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
    return request


def plant_request(kind: int, values: Sequence[float] = ()) -> m.PlantRequest:
    """A PlantRequest of `kind` (a simulation event), its values in order."""
    request = m.PlantRequest()
    request.protocol_version = m.PROTOCOL_VERSION
    request.kind = kind
    for i, value in enumerate(values):
        request.values[i] = float(value)
    return request


def applied(what: str, status):
    """`status` if the daemon (or plant) applied the request; `Refused` with its code and
    sentence if it refused it, having changed nothing."""
    if status.result != 0:
        raise Refused(what, status.result, status.reason_text)
    return status


class Connection:
    """steady's calls, over whatever a subclass carries them with.

    A subclass answers `_exchange_daemon`, `_exchange_plant` and `_loop_stats` with the
    struct that came back (whatever its result), and gives `telemetry` and `close`.
    """

    # -- what a transport gives ----------------------------------------------------------

    def _exchange_daemon(self, request: m.DaemonRequest) -> m.DaemonStatus:
        raise NotImplementedError

    def _exchange_plant(self, request: m.PlantRequest) -> m.PlantStatus:
        raise NotImplementedError

    def _loop_stats(self, reset: bool, hdr_name: str, plant: bool) -> m.LoopStats:
        raise NotImplementedError

    def telemetry(self, every_cycle: bool = False, timeout_s: Optional[float] = None) -> Iterator[m.Telemetry]:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- the daemon ----------------------------------------------------------------------

    def _daemon(self, kind: int, values: Sequence[Optional[float]] = (), what: str = "") -> m.DaemonStatus:
        request = daemon_request(kind, values, what)
        return applied(what or f"request {kind}", self._exchange_daemon(request))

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
        return applied("stats", self._loop_stats(reset, hdr_name, plant))

    # -- the simulated plant -------------------------------------------------------------

    def _plant(self, kind: int, values: Sequence[float], what: str) -> m.PlantStatus:
        return applied(what, self._exchange_plant(plant_request(kind, values)))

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
