"""steady from Python: status, commands, simulation events, telemetry and stats of a
running steadyd and steady-plant, over iceoryx2 (docs/python.md)."""

from .client import DEFAULT_PREFIX, Steady, connect
from .errors import AccessError, NotRunning, Refused, SteadyError, ViewOnly
from .messages import MODES, PROTOCOL_VERSION, FaultBits, LoopStats, StatusFlags, Telemetry

__all__ = [
    "DEFAULT_PREFIX",
    "MODES",
    "PROTOCOL_VERSION",
    "AccessError",
    "FaultBits",
    "LoopStats",
    "NotRunning",
    "Refused",
    "StatusFlags",
    "Steady",
    "SteadyError",
    "Telemetry",
    "ViewOnly",
    "connect",
]
