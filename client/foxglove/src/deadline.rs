//! A connection with an overall deadline. Per-call socket timeouts alone let a peer that
//! trickles a byte at a time stretch a handshake, a refusal or a write for as long as it
//! likes, holding a thread and the server's stop.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

pub struct Deadlined {
    pub stream: TcpStream,
    deadline: Option<Instant>,
}

impl Deadlined {
    pub fn new(stream: TcpStream) -> Self {
        Self {
            stream,
            deadline: None,
        }
    }

    /// Every read and write fails once `within` from now has passed; None: no deadline.
    pub fn set(&mut self, within: Option<Duration>) {
        self.deadline = within.map(|d| Instant::now() + d);
    }

    fn check(&self) -> std::io::Result<()> {
        match self.deadline {
            Some(d) if Instant::now() >= d => Err(std::io::Error::other("past its deadline")),
            _ => Ok(()),
        }
    }
}

impl Read for Deadlined {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        self.check()?;
        self.stream.read(buf)
    }
}

impl Write for Deadlined {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.check()?;
        self.stream.write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.check()?;
        self.stream.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::TcpListener;

    /// A peer that sends a byte every 50 ms keeps each read short, but not past the whole.
    #[test]
    fn a_trickling_peer_is_cut_off_at_the_deadline() {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        let peer = std::thread::spawn(move || {
            let mut s = TcpStream::connect(addr).unwrap();
            for _ in 0..40 {
                if s.write_all(b"x").is_err() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
        });
        let (stream, _) = listener.accept().unwrap();
        stream
            .set_read_timeout(Some(Duration::from_secs(1)))
            .unwrap();
        let mut d = Deadlined::new(stream);
        d.set(Some(Duration::from_millis(300)));
        let since = Instant::now();
        let mut buf = [0u8; 1];
        let mut got = 0;
        let err = loop {
            match d.read(&mut buf) {
                Ok(n) => got += n,
                Err(e) => break e,
            }
        };
        assert!(err.to_string().contains("deadline"), "{err}");
        let took = since.elapsed();
        assert!(got >= 2, "{got} bytes before the deadline");
        assert!(took < Duration::from_millis(1000), "{took:?}");
        drop(d);
        peer.join().unwrap();
    }
}
