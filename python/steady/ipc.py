"""Where steady's iceoryx2 files are, and the node every client makes there.

The same rules as the Rust client library (docs/ipc.md, "Where the files are"): the root
is STEADY_IPC_ROOT, else /run/steady if it exists, else $XDG_RUNTIME_DIR/steady, else
/tmp/steady-UID; iceoryx2's prefix is the one the root's service drew and keeps in
`<root>/prefix` (before any service has, a hash of the root's path). Under a group root
(mode 2770), the files this process makes are handed to the root's group, as steady's
own clients do, so that the daemon's user can open them.
"""

import os
import stat
from typing import Optional

import iceoryx2 as iox2

from .errors import AccessError, NotRunning

IPC_ROOT_ENV = "STEADY_IPC_ROOT"
DEPLOYED_ROOT = "/run/steady"
VIEW_MARKER = "steady-view"
# The loop's own directory in the root: the service user's alone, never shared.
RT_DIR = "rt"
SHM_DIR = "/dev/shm"


def ipc_root() -> str:
    explicit = os.environ.get(IPC_ROOT_ENV)
    if explicit:
        return explicit
    if os.path.isdir(DEPLOYED_ROOT):
        return DEPLOYED_ROOT
    run = os.environ.get("XDG_RUNTIME_DIR")
    if run:
        return os.path.join(run, "steady")
    return f"/tmp/steady-{os.geteuid()}"


PREFIX_FILE = "prefix"


def _valid_prefix(text: str) -> Optional[str]:
    text = text.strip()
    digits = text[4:-1]
    if (
        text.startswith("stdy")
        and text.endswith("_")
        and len(digits) == 16
        and all(c in "0123456789abcdefABCDEF" for c in digits)
    ):
        return text
    return None


def _owners_file(root: str, name: str) -> Optional[str]:
    """The text of `root`/`name` if it is a plain file of the root's owner: an operator may
    write in an operator root, and a file of theirs does not count."""
    path = os.path.join(root, name)
    try:
        st = os.lstat(path)
        if not stat.S_ISREG(st.st_mode) or st.st_uid != os.lstat(root).st_uid:
            return None
        with open(path, encoding="utf-8") as f:
            return f.read()
    except (OSError, UnicodeDecodeError):
        return None


def _kept_prefix(root: str) -> Optional[str]:
    text = _owners_file(root, PREFIX_FILE)
    return None if text is None else _valid_prefix(text)


def _draw_prefix(root: str) -> Optional[str]:
    """As the Rust library does for the root's owner: a prefix drawn and linked into place
    whole, the first process to link it winning."""
    path = os.path.join(root, PREFIX_FILE)
    drawn = "stdy" + os.urandom(8).hex() + "_"
    partial = os.path.join(root, f".{PREFIX_FILE}.{os.getpid()}")
    try:
        fd = os.open(partial, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o640)
        with os.fdopen(fd, "w", encoding="ascii") as out:
            out.write(drawn)
        try:
            os.link(partial, path)
        except FileExistsError:
            pass
    except OSError:
        return None
    finally:
        try:
            os.remove(partial)
        except OSError:
            pass
    return _kept_prefix(root)


def file_prefix(root: str) -> str:
    """The root's shared-memory prefix: the one kept in `<root>/prefix` (`stdy`, 16 hex
    digits, `_`) if that file is the root owner's, drawn first when this user owns the root
    (a client started before its service); else the prefix no service uses
    (`path_prefix`), under which nothing is found."""
    kept = _kept_prefix(root)
    if kept is None:
        try:
            st = os.lstat(root)
            if stat.S_ISDIR(st.st_mode) and st.st_uid == os.geteuid():
                kept = _draw_prefix(root)
        except OSError:
            pass
    return kept if kept is not None else path_prefix(root)


def path_prefix(root: str) -> str:
    """`stdy`, the 32-bit FNV-1a of the root's path bytes in 8 hex digits, `_`: the prefix
    of a root no service has drawn one for."""
    h = 0x811C9DC5
    for byte in os.fsencode(root):
        h ^= byte
        h = (h * 0x01000193) & 0xFFFFFFFF
    return f"stdy{h:08x}_"


def view_of(root: str) -> Optional[str]:
    """The operator root a telemetry view stands for; None if `root` is not a view.

    Only a marker the root's owner (steadyd's user) made counts: an operator may write in
    an operator root, and a marker of theirs would turn every client's commands away.
    """
    text = _owners_file(root, VIEW_MARKER)
    return None if text is None else text.split("\n", 1)[0].strip()


def _group_of(root: str) -> Optional[int]:
    """The root's operator group, if it admits one (mode 2770); checks this user may enter."""
    try:
        st = os.lstat(root)
    except FileNotFoundError:
        return None
    if not stat.S_ISDIR(st.st_mode):
        raise AccessError(f"IPC root {root} is a symbolic link or not a directory: refused")
    mode = st.st_mode & 0o7777
    if mode & 0o007:
        raise AccessError(f"IPC root {root} has mode {mode:04o}: others may read or write it")
    group = st.st_gid if mode & 0o070 == 0o070 else None
    me = os.geteuid()
    if me in (0, st.st_uid):
        return group
    if group is not None and (group in os.getgroups() or os.getegid() == group):
        return group
    if group is not None:
        import grp

        try:
            name = grp.getgrgid(group).gr_name
        except KeyError:
            name = str(group)
        raise AccessError(
            f"you are not in group {name}: the steady service at {root} admits that "
            f"group's members only (ask for: usermod -aG {name} $USER, then log in again)"
        )
    raise AccessError(f"the steady service at {root} is another user's alone (mode 0700)")


def _finished(path: str, st: os.stat_result, in_shm: bool) -> bool:
    """iceoryx2 marks a file still being made by its mode: touch only finished ones."""
    if stat.S_ISDIR(st.st_mode):
        return True
    owner = st.st_mode & 0o700
    if in_shm or stat.S_ISSOCK(st.st_mode):
        return owner == 0o600
    name = os.path.basename(path)
    return owner == 0o400 or (
        owner == 0o600
        and (name.endswith(".node_monitor") or name.endswith(".node_monitor_owner_lock"))
    )


def _share_at(dir_fd: int, name: str, gid: int, in_shm: bool, descend=None) -> bool:
    """Gives one of this user's finished files to the group, checked and changed through
    a descriptor of exactly that entry (opened O_PATH without following a link): an entry
    swapped for a link between the look and the change leads nowhere. A directory is
    handed to `descend` reopened through that same descriptor."""
    try:
        fd = os.open(name, os.O_PATH | os.O_NOFOLLOW | os.O_CLOEXEC, dir_fd=dir_fd)
    except OSError:
        return False
    try:
        st = os.fstat(fd)
        if stat.S_ISLNK(st.st_mode) or st.st_uid != os.geteuid():
            return False
        changed = False
        if _finished(name, st, in_shm):
            mode = st.st_mode & 0o7777
            if stat.S_ISDIR(st.st_mode):
                wanted = (mode & 0o700) | ((mode & 0o700) >> 3) | 0o2000
            else:
                wanted = (mode & 0o700) | ((mode & 0o600) >> 3)
            # /proc/self/fd/N names the opened inode itself.
            inode = f"/proc/self/fd/{fd}"
            try:
                if st.st_gid != gid:
                    os.chown(inode, -1, gid)
                    changed = True
                if mode != wanted:
                    os.chmod(inode, wanted)
                    changed = True
            except OSError:
                pass
        if descend is not None and stat.S_ISDIR(st.st_mode):
            try:
                sub = os.open(".", _DIR_FLAGS, dir_fd=fd)
            except OSError:
                sub = None
            if sub is not None:
                try:
                    descend(sub)
                finally:
                    os.close(sub)
        return changed
    finally:
        os.close(fd)


_DIR_FLAGS = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC
# iceoryx2's tree is a few levels deep.
_MAX_DEPTH = 8


class Root:
    """The IPC root a client uses: its path, prefix and operator group."""

    def __init__(self, path: Optional[str] = None):
        self.path = path or ipc_root()
        self.prefix = file_prefix(self.path)
        self.group = _group_of(self.path)
        if self.group is not None and not os.path.isdir(os.path.join(self.path, "services")):
            raise NotRunning(f"no steady service has started under {self.path} yet: is steadyd running?")

    def node(self, name: str) -> "iox2.Node":
        iox2.set_log_level(iox2.LogLevel.Error)
        config = iox2.config.default()
        config.global_cfg.root_path = iox2.Path.new(self.path)
        config.global_cfg.prefix = iox2.FileName.new(self.prefix)
        node = (
            iox2.NodeBuilder.new()
            .name(iox2.NodeName.new(name))
            .config(config)
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc)
        )
        self.share()
        return node

    def share(self) -> int:
        """Hands this process's files under the root, and its shared memory, to the group."""
        if self.group is None:
            return 0
        changed = 0
        # Walked by descriptors, depth first and at most _MAX_DEPTH deep: nothing renamed
        # or linked meanwhile leads it out of the root, and few descriptors are open.

        def walk(dir_fd: int, depth: int) -> None:
            nonlocal changed
            for name in os.listdir(dir_fd):
                if depth == 0 and name == RT_DIR:
                    continue
                descend = (lambda sub: walk(sub, depth + 1)) if depth < _MAX_DEPTH else None
                changed += _share_at(dir_fd, name, self.group, False, descend)

        try:
            top = os.open(self.path, _DIR_FLAGS)
        except OSError:
            top = None
        if top is not None:
            try:
                walk(top, 0)
            finally:
                os.close(top)
        shm_fd = os.open(SHM_DIR, _DIR_FLAGS & ~os.O_NOFOLLOW)
        try:
            for name in os.listdir(shm_fd):
                if name.startswith(self.prefix):
                    changed += _share_at(shm_fd, name, self.group, True)
        finally:
            os.close(shm_fd)
        return changed

    def remove_connections(self, port_ids) -> int:
        """At the end: this user's connections of `port_ids` in /dev/shm (sticky: the
        daemon's user could not remove them)."""
        if self.group is None:
            return 0
        ids = [f"_{i}" for i in port_ids]
        removed = 0
        for name in os.listdir(SHM_DIR):
            if name.startswith(self.prefix) and any(i in name for i in ids):
                path = os.path.join(SHM_DIR, name)
                try:
                    if os.lstat(path).st_uid == os.geteuid():
                        os.remove(path)
                        removed += 1
                except OSError:
                    pass
        return removed
