"""`steady.connect(remote=...)`: the calls of a local connection, over Zenoh, through the
bridge beside steadyd (`steadyctl remote serve`, docs/remote.md).

Every answer is the daemon's or the plant's own struct, its bytes as docs/ipc.md lays
them out, read with messages.py's declarations; every command is the request a local
client sends, so the daemon validates it as it validates any. zenoh (PyPI
`eclipse-zenoh`, the `remote` extra) is imported only when a remote connection opens.
"""

import contextlib
import ctypes
import json
import os
import re
import time
from typing import Iterator, Optional, Tuple

from . import messages as m
from .connection import Connection
from .errors import NotRunning, RemoteError

DEFAULT_ARM = "arm"
TLS_FILES = ("ca.pem", "cert.pem", "key.pem")
#: Samples a slow reader may fall behind by before the oldest are dropped (40 s at 100 Hz);
#: the cycle numbers show the gap.
TELEMETRY_BUFFER = 4096
INSTALL = "pip install 'steady[remote]'"

_CHUNK = re.compile(r"[A-Za-z0-9_-]+")
# Zenoh's errors end each cause with the Rust source line it came from.
_SOURCE_LINE = re.compile(r" at \S+\.rs:\d+\.?")


def _zenoh():
    """The zenoh module, or one line saying how to get it: a local connection needs none."""
    try:
        import zenoh
    except ImportError:
        raise RemoteError(f"a remote connection needs the eclipse-zenoh package: {INSTALL}") from None
    return zenoh


def _said(error: Exception) -> str:
    """A Zenoh error's sentence, without the Rust source lines it carries."""
    return _SOURCE_LINE.sub("", str(error)).strip()


@contextlib.contextmanager
def _zenoh_errors(what: str):
    """Zenoh's own errors (no link, a closed session) as RemoteError naming `what`."""
    try:
        yield
    except _zenoh().ZError as e:
        raise RemoteError(f"{what}: {_said(e)}") from None


def parse_endpoint(text: str) -> Tuple[bool, str]:
    """Whether `text` (`tcp/HOST:PORT` or `tls/HOST:PORT`) is TLS, and the endpoint as
    Zenoh writes it (an IPv6 host in brackets)."""
    protocol, slash, address = text.partition("/")
    if not slash or protocol not in ("tcp", "tls"):
        raise RemoteError(f"endpoint {text!r}: must be tcp/HOST:PORT or tls/HOST:PORT")
    host, colon, port = address.rpartition(":")
    host = host.strip("[]")
    if not colon or not port.isdigit() or int(port) > 65535:
        raise RemoteError(f"endpoint {text!r}: must end in :PORT, a port of 0 to 65535")
    if not host:
        raise RemoteError(f"endpoint {text!r}: the host is empty")
    return protocol == "tls", f"{protocol}/{f'[{host}]' if ':' in host else host}:{port}"


def one_chunk(what: str, name: str) -> str:
    """`name` if it is one chunk of a key: letters, digits, `-` and `_`, with no `/`, `*`
    or `$` that would make it another key or a wildcard."""
    if not _CHUNK.fullmatch(name):
        raise RemoteError(f"{what} {name!r}: must be letters, digits, - and _ only (one chunk of a key)")
    return name


def certificate_name(tls_dir: str) -> str:
    """This client's certificate name (its common name), from `tls_dir`/name: the bridge
    lets only that certificate command on `command/<name>`."""
    path = os.path.join(tls_dir, "name")
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except (OSError, UnicodeDecodeError) as e:
        raise RemoteError(f"{path}: {e}: it names this client's certificate, for the command key") from None
    return one_chunk(f"certificate name in {path}", text.strip())


def session_config(endpoint: str, tls_dir: Optional[str], timeout_s: float) -> dict:
    """A client's Zenoh configuration, as steady's own (client/remote/src/session.rs): a
    peer that connects to the bridge alone, with no scouting, and fails at once rather than
    retrying, so that no bridge or a wrong certificate is an error, not a silent wait.
    The handshake too is bounded by `timeout_s` (Zenoh's own default is 10 s), so that a
    port that accepts and says nothing is an error within the connection's timeout."""
    config = {
        "mode": "peer",
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
        "connect": {"endpoints": [endpoint], "exit_on_failure": True, "timeout_ms": 0},
        "listen": {"endpoints": []},
        "transport": {"unicast": {"open_timeout": max(1, round(timeout_s * 1e3))}},
    }
    if tls_dir is not None:
        files = {}
        for name in TLS_FILES:
            path = os.path.join(tls_dir, name)
            if not os.path.isfile(path):
                raise RemoteError(f"{path} is missing: a TLS directory holds ca.pem, cert.pem, key.pem and name")
            files[name] = path
        config["transport"]["link"] = {
            "tls": {
                "root_ca_certificate": files["ca.pem"],
                "connect_certificate": files["cert.pem"],
                "connect_private_key": files["key.pem"],
                "enable_mtls": True,
            }
        }
    return config


def decode(cls, payload: bytes, key: str):
    """`payload` read as a `cls` (a messages.py struct), or RemoteError naming the byte
    counts or the protocol: a bridge of another version, or bytes that are not steady's,
    are told as such rather than mis-read."""
    size = ctypes.sizeof(cls)
    if len(payload) != size:
        raise RemoteError(f"{key}: {len(payload)} bytes received, a {cls.__name__} is {size} bytes")
    value = cls.from_buffer_copy(payload)
    if value.protocol_version != m.PROTOCOL_VERSION:
        raise RemoteError(
            f"{key}: a {cls.__name__} of protocol {value.protocol_version}, "
            f"and this package speaks protocol {m.PROTOCOL_VERSION}"
        )
    return value


def _timed_out(reply) -> bool:
    """Whether `reply` is Zenoh's own word that the query's time ran out (an error reply
    "Timeout", from this session or from the peer that routed the query; a bridge's errors
    are sentences): a queryable got the query and never answered, as a bridge's access
    control keeps a denied one."""
    err = reply.err
    return err is not None and _text(err.payload) == "Timeout"


def _text(zbytes) -> str:
    """An error reply's sentence, whatever bytes it came in."""
    try:
        return zbytes.to_string()
    except Exception:  # not UTF-8
        return "an error the bridge could not put in words"


class Remote(Connection):
    """One arm through its bridge: the calls of `Connection`, carried by Zenoh.

    Over plain TCP (a loopback bridge) it reads only: status, stats, the plant's status
    and telemetry. Commands go over mutual TLS alone, on `command/<name>`, which the
    bridge's access control lets only the certificate `name` query.
    """

    def __init__(self, endpoint: str, arm: str = DEFAULT_ARM, tls_dir: Optional[str] = None, timeout_s: float = 2.0):
        zenoh = _zenoh()
        tls_dir = None if tls_dir is None else os.path.expanduser(tls_dir)
        tls, self.endpoint = parse_endpoint(endpoint)
        if tls and tls_dir is None:
            raise RemoteError(f"{self.endpoint} is a tls/ endpoint: give tls_dir with ca.pem, cert.pem, key.pem and name")
        if not tls and tls_dir is not None:
            raise RemoteError(f"{self.endpoint}: tls_dir is for a tls/ endpoint (plain TCP carries no certificate)")
        self.arm = one_chunk("arm", arm)
        self.root = f"steady/{arm}"
        self.name = None if tls_dir is None else certificate_name(tls_dir)
        self.timeout_s = timeout_s
        self._zenoh = zenoh
        config = zenoh.Config.from_json5(json.dumps(session_config(self.endpoint, tls_dir, timeout_s)))
        with _zenoh_errors(f"cannot reach a bridge at {self.endpoint} within {timeout_s * 1e3:.0f} ms"):
            self._session = zenoh.open(config)

    # -- the requests, as Zenoh carries them ---------------------------------------------

    def _live(self):
        if self._session is None:
            raise RemoteError(f"the connection to {self.endpoint} is closed")
        return self._session

    def _ask(self, cls, key: str, payload: Optional[bytes] = None):
        """The one reply to a query on `key`, read as a `cls`. No reply within the timeout
        is NotRunning: Zenoh answers a query the access control denies with silence."""
        with _zenoh_errors(key):
            replies = self._live().get(key, payload=payload, timeout=self.timeout_s)
            reply = next(iter(replies), None)
        if reply is None or _timed_out(reply):
            raise NotRunning(
                f"no answer from {key} within {self.timeout_s * 1e3:.0f} ms (no bridge there, or not allowed)"
            )
        if reply.ok is None:
            raise RemoteError(f"{key}: the bridge could not answer: {_text(reply.err.payload)}")
        return decode(cls, reply.ok.payload.to_bytes(), key)

    def _command_key(self, under: str) -> str:
        """This certificate's own command key under `under`; without one, nothing is sent."""
        if self.name is None:
            raise RemoteError(
                f"{self.root}/{under}/*: commands go over mutual TLS only: "
                "connect to a tls/ endpoint with tls_dir (ca.pem, cert.pem, key.pem, name)"
            )
        return f"{self.root}/{under}/{self.name}"

    def _exchange_daemon(self, request: m.DaemonRequest) -> m.DaemonStatus:
        if request.kind == m.DaemonKind.STATUS:
            return self._ask(m.DaemonStatus, f"{self.root}/status")
        return self._ask(m.DaemonStatus, self._command_key("command"), bytes(request))

    def _exchange_plant(self, request: m.PlantRequest) -> m.PlantStatus:
        if request.kind == m.PlantKind.STATUS:
            return self._ask(m.PlantStatus, f"{self.root}/plant/status")
        return self._ask(m.PlantStatus, self._command_key("plant/command"), bytes(request))

    def _loop_stats(self, reset: bool, hdr_name: str, plant: bool) -> m.LoopStats:
        """Read-only: a reset, or a histogram file written on the arm's computer, is a
        local client's to ask."""
        if reset or hdr_name:
            given = "reset=True" if reset else f"hdr_name={hdr_name!r}"
            raise RemoteError(
                f"stats({given}): remote stats are read-only (no reset, no histogram file); "
                "ask with steadyctl stats on the arm's computer"
            )
        return self._ask(m.LoopStats, f"{self.root}/stats/{'plant' if plant else 'daemon'}")

    # -- telemetry -----------------------------------------------------------------------

    def telemetry(self, every_cycle: bool = False, timeout_s: Optional[float] = None) -> Iterator[m.Telemetry]:
        """Telemetry as the bridge publishes it on `cycle` (100 Hz, or every cycle if it
        serves with --every-cycle). The bridge decides the rate, so `every_cycle=True`
        raises rather than quietly giving 100 Hz. The oldest samples are dropped when this
        reader falls 4096 behind. Ends with NotRunning when nothing came for `timeout_s`
        (default: the connection's)."""
        key = f"{self.root}/cycle"
        if every_cycle:
            raise RemoteError(
                f"{key}: every_cycle is the bridge's choice (steadyctl remote serve --every-cycle), not a remote client's"
            )
        with _zenoh_errors(key):
            subscriber = self._live().declare_subscriber(key, self._zenoh.handlers.RingChannel(TELEMETRY_BUFFER))
        silence = self.timeout_s if timeout_s is None else timeout_s
        last = time.monotonic()
        try:
            while True:
                sample = subscriber.try_recv()
                if sample is None:
                    if time.monotonic() - last > silence:
                        raise NotRunning(f"no telemetry on {key} for {silence:.1f} s: is the bridge serving?")
                    time.sleep(0.001)
                    continue
                last = time.monotonic()
                yield decode(m.Telemetry, sample.payload.to_bytes(), key)
        finally:
            subscriber.undeclare()

    # -- the end -------------------------------------------------------------------------

    def close(self) -> None:
        if self._session is not None:
            self._session.close()
            self._session = None
