"""steady's errors: each says what was refused and why, in the daemon's own words."""


class SteadyError(Exception):
    """Anything this package cannot do."""


class AccessError(SteadyError):
    """The IPC root does not admit this user, or is not there (docs/deployment.md)."""


class NotRunning(SteadyError):
    """No steadyd (or steady-plant) serves this prefix under this root, or none answered."""


class ViewOnly(SteadyError):
    """The root is a read-only telemetry view: commands are served at the operator root."""


class Refused(SteadyError):
    """The daemon or the plant refused a request and changed nothing.

    `code` is the result code (docs/ipc.md, DaemonStatus.result), `reason` its sentence.
    """

    def __init__(self, what: str, code: int, reason: str):
        super().__init__(f"{what} refused (result {code}): {reason}")
        self.what = what
        self.code = code
        self.reason = reason


class RemoteError(SteadyError):
    """A remote connection cannot do what was asked: no bridge reached (none at the
    endpoint, or a certificate the other side refuses), a TLS directory or a name not
    usable, a reply that is not steady's, a call a remote client is not served (commands
    without mutual TLS, stats' reset), or zenoh not installed (docs/remote.md)."""
