//! A Zenoh endpoint as steady takes it: `tcp/HOST:PORT` or `tls/HOST:PORT`.

use crate::RemoteError;

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Endpoint {
    pub tls: bool,
    pub host: String,
    pub port: u16,
}

impl Endpoint {
    pub fn parse(text: &str) -> Result<Self, RemoteError> {
        let bad = |reason| RemoteError::Endpoint {
            endpoint: text.to_string(),
            reason,
        };
        let (protocol, address) = text
            .split_once('/')
            .ok_or_else(|| bad("must be tcp/HOST:PORT or tls/HOST:PORT"))?;
        let tls = match protocol {
            "tcp" => false,
            "tls" => true,
            _ => return Err(bad("the protocol must be tcp or tls")),
        };
        let (host, port) = address
            .rsplit_once(':')
            .ok_or_else(|| bad("must end in :PORT"))?;
        let port = port
            .parse()
            .map_err(|_| bad("the port must be 0 to 65535"))?;
        let host = host.trim_start_matches('[').trim_end_matches(']');
        if host.is_empty() {
            return Err(bad("the host is empty"));
        }
        Ok(Self {
            tls,
            host: host.to_string(),
            port,
        })
    }

    /// Whether the endpoint keeps the port to this machine.
    pub fn is_loopback(&self) -> bool {
        steady_ipc::access::is_loopback(&self.host)
    }

    /// As Zenoh writes it.
    pub fn zenoh(&self) -> String {
        let host = if self.host.contains(':') {
            format!("[{}]", self.host)
        } else {
            self.host.clone()
        };
        format!(
            "{}/{host}:{}",
            if self.tls { "tls" } else { "tcp" },
            self.port
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_are_read_and_loopback_is_told_apart() {
        let e = Endpoint::parse("tcp/127.0.0.1:7447").unwrap();
        assert!(!e.tls && e.is_loopback() && e.port == 7447);
        assert_eq!(e.zenoh(), "tcp/127.0.0.1:7447");
        let e = Endpoint::parse("tls/[::1]:7448").unwrap();
        assert!(e.tls && e.is_loopback());
        assert_eq!(e.zenoh(), "tls/[::1]:7448");
        assert!(!Endpoint::parse("tcp/0.0.0.0:7447").unwrap().is_loopback());
        assert!(!Endpoint::parse("tls/10.0.0.2:7447").unwrap().is_loopback());
        for bad in [
            "udp/1.2.3.4:1",
            "tcp/1.2.3.4",
            "tcp/:7447",
            "tcp/h:99999",
            "nope",
        ] {
            let e = Endpoint::parse(bad).unwrap_err().to_string();
            assert!(e.contains(bad), "{e}");
        }
    }
}
