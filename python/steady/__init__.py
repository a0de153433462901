"""steady from Python: status, commands, simulation events, telemetry and stats of a
running steadyd and steady-plant, over iceoryx2, or over Zenoh through the bridge
`steadyctl remote serve` (docs/python.md)."""

from .client import DEFAULT_PREFIX, Steady, connect
from .connection import Connection
from .errors import AccessError, NotRunning, Refused, RemoteError, SteadyError, ViewOnly
from .messages import MODES, PROTOCOL_VERSION, FaultBits, LoopStats, StatusFlags, Telemetry
from .remote import DEFAULT_ARM, Remote

__all__ = [
    "DEFAULT_ARM",
    "DEFAULT_PREFIX",
    "MODES",
    "PROTOCOL_VERSION",
    "AccessError",
    "Connection",
    "FaultBits",
    "LoopStats",
    "NotRunning",
    "Refused",
    "Remote",
    "RemoteError",
    "StatusFlags",
    "Steady",
    "SteadyError",
    "Telemetry",
    "ViewOnly",
    "connect",
]
