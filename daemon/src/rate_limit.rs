//! Per-client request limits on the service thread: a token bucket for each client port
//! (iceoryx2 names the client of every request: `ActiveRequest::origin`), so one client
//! flooding the daemon is refused, code 7, while the others are answered.

use std::collections::HashMap;
use std::hash::Hash;
use std::time::{Duration, Instant};

/// Requests a second one client may send, sustained.
pub const REQUESTS_PER_S: f64 = 500.0;
/// Requests one client may send at once, above the sustained rate.
pub const BURST: f64 = 100.0;
/// Clients remembered at most; past this, those idle for `FORGET_AFTER` are forgotten.
const CLIENTS: usize = 64;
const FORGET_AFTER: Duration = Duration::from_secs(10);

struct Bucket {
    tokens: f64,
    last: Instant,
}

pub struct RateLimit<K> {
    per_s: f64,
    burst: f64,
    clients: HashMap<K, Bucket>,
    /// Requests refused, all clients.
    pub refused: u64,
}

/// A request past its client's limit.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error(
    "rate limited: this client sent more than {per_s} requests/s (bursts of {burst}); nothing done"
)]
pub struct RateLimited {
    pub per_s: f64,
    pub burst: f64,
}

impl<K: Hash + Eq + Copy> Default for RateLimit<K> {
    fn default() -> Self {
        Self::new(REQUESTS_PER_S, BURST)
    }
}

impl<K: Hash + Eq + Copy> RateLimit<K> {
    pub fn new(per_s: f64, burst: f64) -> Self {
        Self {
            per_s,
            burst,
            clients: HashMap::with_capacity(CLIENTS),
            refused: 0,
        }
    }

    /// Whether `client`'s request at `now` is within its limit; Err says the limit.
    pub fn admit(&mut self, client: K, now: Instant) -> Result<(), RateLimited> {
        if self.clients.len() >= CLIENTS && !self.clients.contains_key(&client) {
            self.clients
                .retain(|_, b| now.saturating_duration_since(b.last) < FORGET_AFTER);
        }
        let bucket = self.clients.entry(client).or_insert(Bucket {
            tokens: self.burst,
            last: now,
        });
        let dt_s = now.saturating_duration_since(bucket.last).as_secs_f64();
        bucket.tokens = (bucket.tokens + dt_s * self.per_s).min(self.burst);
        bucket.last = now;
        if bucket.tokens >= 1.0 {
            bucket.tokens -= 1.0;
            Ok(())
        } else {
            self.refused += 1;
            Err(RateLimited {
                per_s: self.per_s,
                burst: self.burst,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_burst_is_admitted_then_the_sustained_rate_and_each_client_on_its_own() {
        let mut limit = RateLimit::new(500.0, 100.0);
        let t0 = Instant::now();
        let admitted = (0..1000).filter(|_| limit.admit(1, t0).is_ok()).count();
        assert_eq!(admitted, 100, "the burst");
        assert_eq!(limit.refused, 900);
        let reason = limit.admit(1, t0).unwrap_err().to_string();
        assert!(
            reason.contains("500 requests/s") && reason.contains("100"),
            "{reason}"
        );
        // Another client is not held back by the first.
        assert!(limit.admit(2, t0).is_ok());
        // One second later, at most 500 more (the bucket holds 100 at most).
        let t1 = t0 + Duration::from_secs(1);
        let admitted = (0..1000).filter(|_| limit.admit(1, t1).is_ok()).count();
        assert_eq!(admitted, 100);
        // Spread over a second at 400/s: all admitted.
        let mut limit = RateLimit::new(500.0, 100.0);
        let admitted = (0..400)
            .filter(|k| limit.admit(1, t0 + Duration::from_micros(2500 * k)).is_ok())
            .count();
        assert_eq!(admitted, 400);
    }

    #[test]
    fn idle_clients_are_forgotten_past_the_table_size() {
        let mut limit = RateLimit::new(500.0, 100.0);
        let t0 = Instant::now();
        for c in 0..CLIENTS as u32 {
            limit.admit(c, t0).unwrap();
        }
        let later = t0 + FORGET_AFTER + Duration::from_secs(1);
        limit.admit(1000, later).unwrap();
        assert_eq!(limit.clients.len(), 1);
    }
}
