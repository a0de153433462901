//! Who is on the other end of a connection to the port. TCP
//! carries no credentials, but a connection from this machine is a socket of this machine:
//! its owner is in the kernel's socket table (`/proc/net/tcp`, `/proc/net/tcp6`), the row
//! whose local end is the peer's address and whose remote end is ours. The port then
//! admits whom the IPC root it serves from admits: the root's owner, its group, root.

use std::net::{IpAddr, SocketAddr};
use std::os::unix::fs::MetadataExt;
use steady_ipc::access::{IpcRoot, group_name, user_in_group, user_name};

/// The owner of the peer's socket when the peer is on this machine; None when no row of
/// this machine's socket table is the peer's end (a peer on another host, or gone).
pub fn peer_uid(peer: SocketAddr, local: SocketAddr) -> Option<u32> {
    ["/proc/net/tcp", "/proc/net/tcp6"]
        .iter()
        .find_map(|table| {
            let text = std::fs::read_to_string(table).ok()?;
            owner_in_table(&text, peer, local)
        })
}

/// The uid of the row whose local end is `peer` and remote end `local`, in the text of a
/// `/proc/net/tcp{,6}` table. Only an established socket with an inode counts: a closed
/// connection's entry (FIN_WAIT2, TIME_WAIT) is printed with uid 0 and inode 0, and would
/// pass for root's.
pub fn owner_in_table(table: &str, peer: SocketAddr, local: SocketAddr) -> Option<u32> {
    const ESTABLISHED: &str = "01";
    table.lines().skip(1).find_map(|row| {
        let fields: Vec<&str> = row.split_whitespace().collect();
        // sl local_address rem_address st tx:rx tr:when retrnsmt uid timeout inode ...
        let (row_local, row_remote, state) = (fields.get(1)?, fields.get(2)?, fields.get(3)?);
        let (uid, inode) = (fields.get(7)?, fields.get(9)?);
        let same =
            |text: &str, want: SocketAddr| parse_end(text).is_some_and(|end| same_end(end, want));
        (same(row_local, peer) && same(row_remote, local) && *state == ESTABLISHED && *inode != "0")
            .then(|| uid.parse().ok())
            .flatten()
    })
}

/// `0100007F:1F90` (IPv4) or 32 hex digits and a port (IPv6): the kernel prints each
/// 32-bit word of the address as the number it is in memory, in this host's byte order.
fn parse_end(text: &str) -> Option<SocketAddr> {
    let (address, port) = text.split_once(':')?;
    let port = u16::from_str_radix(port, 16).ok()?;
    let words: Option<Vec<[u8; 4]>> = (0..address.len() / 8)
        .map(|i| {
            let word = address.get(i * 8..i * 8 + 8)?;
            u32::from_str_radix(word, 16).ok().map(u32::to_ne_bytes)
        })
        .collect();
    let bytes: Vec<u8> = words?.concat();
    let ip = match bytes.len() {
        4 => IpAddr::from(<[u8; 4]>::try_from(bytes).ok()?),
        16 => IpAddr::from(<[u8; 16]>::try_from(bytes).ok()?),
        _ => return None,
    };
    Some(SocketAddr::new(ip, port))
}

/// The same end, an IPv4 address and its IPv4-mapped IPv6 form being one.
fn same_end(a: SocketAddr, b: SocketAddr) -> bool {
    let plain = |ip: IpAddr| match ip {
        IpAddr::V6(v6) => v6.to_ipv4_mapped().map_or(IpAddr::V6(v6), IpAddr::V4),
        v4 => v4,
    };
    a.port() == b.port() && plain(a.ip()) == plain(b.ip())
}

/// Whom the port admits: whom the IPC root admits (or, serving a remote bridge's data,
/// this user).
#[derive(Debug, Clone)]
pub struct Door {
    /// What admits them, for the refusals' sentences: the root's path, or the view.
    guards: String,
    owner: u32,
    /// The root's group when it admits one (mode 2770), else only its owner.
    group: Option<u32>,
    /// The bridge's own user: it opened the root, so the root admits it.
    me: u32,
}

/// Why a peer is not served: the sentence of its close frame.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NotServed {
    #[error(
        "this port admits only users of this machine and your connection is not one of its sockets: refused"
    )]
    NotLocal,
    #[error("{user} is not in group {group}, which {root} admits: refused")]
    NotInGroup {
        user: String,
        group: String,
        root: String,
    },
    #[error("{user} is not {owner}, the only user {root} admits: refused")]
    NotOwner {
        user: String,
        owner: String,
        root: String,
    },
    #[error("{0} clients are served already: refused")]
    Full(usize),
}

impl Door {
    /// The door of `root`, as the bridge found it at start.
    pub fn of(root: &IpcRoot) -> std::io::Result<Self> {
        let meta = std::fs::metadata(&root.path)?;
        Ok(Self {
            guards: root.path.display().to_string(),
            owner: meta.uid(),
            group: (meta.mode() & 0o070 == 0o070).then_some(meta.gid()),
            // SAFETY: geteuid has no preconditions.
            me: unsafe { libc::geteuid() },
        })
    }

    /// The door of what this user fetched (a remote bridge's data, with this user's
    /// certificate): this user and root only. `guards` names it in the refusals.
    pub fn this_user(guards: String) -> Self {
        // SAFETY: geteuid has no preconditions.
        let me = unsafe { libc::geteuid() };
        Self {
            guards,
            owner: me,
            group: None,
            me,
        }
    }

    /// Ok when `uid` may use what the root serves; else why not, the sentence the peer
    /// is told.
    pub fn admit(&self, uid: Option<u32>) -> Result<(), NotServed> {
        let Some(uid) = uid else {
            return Err(NotServed::NotLocal);
        };
        if uid == 0 || uid == self.owner || uid == self.me {
            return Ok(());
        }
        match self.group {
            Some(gid) if user_in_group(uid, gid) => Ok(()),
            Some(gid) => Err(NotServed::NotInGroup {
                user: user_name(uid),
                group: group_name(gid),
                root: self.guards.clone(),
            }),
            None => Err(NotServed::NotOwner {
                user: user_name(uid),
                owner: user_name(self.owner),
                root: self.guards.clone(),
            }),
        }
    }
}

/// For tests: an address as the kernel's table prints it.
#[cfg(test)]
fn table_end(end: SocketAddr) -> String {
    let words: Vec<String> = match end.ip() {
        IpAddr::V4(v4) => vec![v4.octets()],
        IpAddr::V6(v6) => v6
            .octets()
            .chunks(4)
            .map(|c| [c[0], c[1], c[2], c[3]])
            .collect(),
    }
    .into_iter()
    .map(|w| format!("{:08X}", u32::from_ne_bytes(w)))
    .collect();
    format!("{}:{:04X}", words.concat(), end.port())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::{TcpListener, TcpStream};

    #[test]
    fn the_table_is_read_as_the_kernel_prints_it() {
        let peer: SocketAddr = "127.0.0.1:40000".parse().unwrap();
        let local: SocketAddr = "127.0.0.1:8765".parse().unwrap();
        // x86's byte order, as on this machine's own table.
        if cfg!(target_endian = "little") {
            assert_eq!(table_end(local), "0100007F:223D");
        }
        let table = format!(
            "  sl  local_address rem_address   st tx_queue rx_queue tr tm->when retrnsmt   uid  timeout inode\n\
             0: {} {} 01 00000000:00000000 00:00000000 00000000  1003        0 1 1\n\
             1: {} {} 01 00000000:00000000 00:00000000 00000000  1004        0 2 1\n",
            table_end(local),
            table_end(peer),
            table_end(peer),
            table_end(local),
        );
        // The server's own row (local 8765) is not the peer's.
        assert_eq!(owner_in_table(&table, peer, local), Some(1004));
        // The same connection closed (TIME_WAIT, printed as uid 0, inode 0) is nobody's.
        let closed = format!(
            "header\n 0: {} {} 06 00000000:00000000 03:00000000 00000000     0        0 0 3\n",
            table_end(peer),
            table_end(local)
        );
        assert_eq!(owner_in_table(&closed, peer, local), None);
        let other: SocketAddr = "127.0.0.1:40001".parse().unwrap();
        assert_eq!(owner_in_table(&table, other, local), None);
        // An IPv4 peer seen by an IPv6 socket, as ::ffff:127.0.0.1.
        let mapped: SocketAddr = "[::ffff:127.0.0.1]:40000".parse().unwrap();
        let v6_local: SocketAddr = "[::ffff:127.0.0.1]:8765".parse().unwrap();
        assert_eq!(owner_in_table(&table, mapped, v6_local), Some(1004));
        let v6_peer: SocketAddr = "[::1]:40000".parse().unwrap();
        let v6_table = format!(
            "header\n 0: {} {} 01 0:0 0:0 0 1005 0 3 1\n",
            table_end(v6_peer),
            table_end("[::1]:8765".parse().unwrap())
        );
        assert_eq!(
            owner_in_table(&v6_table, v6_peer, "[::1]:8765".parse().unwrap()),
            Some(1005)
        );
    }

    /// The kernel's own table: a connection this test makes is found, as its user's.
    #[test]
    fn a_connection_from_this_machine_is_found_with_its_owner() {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let client = TcpStream::connect(listener.local_addr().unwrap()).unwrap();
        let (server_side, peer) = listener.accept().unwrap();
        assert_eq!(peer, client.local_addr().unwrap());
        // SAFETY: geteuid has no preconditions.
        let me = unsafe { libc::geteuid() };
        assert_eq!(peer_uid(peer, server_side.local_addr().unwrap()), Some(me));
        drop(client);
    }

    #[test]
    fn a_remote_views_door_admits_this_user_and_root_only() {
        let door = Door::this_user("the view of the bridge at tcp/127.0.0.1:7447".into());
        // SAFETY: geteuid has no preconditions.
        let me = unsafe { libc::geteuid() };
        for uid in [0, me] {
            assert!(door.admit(Some(uid)).is_ok(), "{uid}");
        }
        let other = if me == 4245 { 4246 } else { 4245 };
        let refused = door.admit(Some(other)).unwrap_err().to_string();
        assert!(
            refused.contains("the only user the view of the bridge at tcp/127.0.0.1:7447 admits"),
            "{refused}"
        );
        assert_eq!(door.admit(None), Err(NotServed::NotLocal));
    }

    #[test]
    fn the_door_admits_the_roots_owner_its_group_and_root_and_tells_others_why() {
        let door = Door {
            guards: "/run/steady".into(),
            owner: 4242,
            group: Some(4243),
            me: 4244,
        };
        for uid in [0, 4242, 4244] {
            assert!(door.admit(Some(uid)).is_ok(), "{uid}");
        }
        let refused = door.admit(Some(4245)).unwrap_err().to_string();
        assert!(
            refused.contains("is not in group") && refused.contains("/run/steady admits"),
            "{refused}"
        );
        assert!(
            door.admit(None)
                .unwrap_err()
                .to_string()
                .contains("users of this machine")
        );
        let owner_only = Door {
            group: None,
            ..door
        };
        assert!(
            owner_only
                .admit(Some(4245))
                .unwrap_err()
                .to_string()
                .contains("the only user /run/steady admits")
        );
    }
}
