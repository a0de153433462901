//! What a client's misuse costs the daemon's non-RT threads: a count and a log line, never
//! the thread.

/// Errors a client can cause on a service thread (a request it dropped while four of its
/// others are held, a subscriber's segment gone): each one counted, logged at its first
/// and then every `LOG_EVERY`th, and never the end of the services the others need.
#[derive(Default)]
pub struct ClientErrors {
    count: u64,
    /// Pages of clients' files found cut short (`steady_rt::sigbus`), as last logged.
    truncated_pages: u64,
}

impl ClientErrors {
    const LOG_EVERY: u64 = 1000;

    pub fn note(&mut self, doing: &str, e: &dyn std::fmt::Display) {
        self.count += 1;
        if self.count % Self::LOG_EVERY == 1 {
            eprintln!(
                "steadyd: {doing} failed ({e}); dropped, the services go on ({} such errors so far)",
                self.count
            );
        }
    }

    /// Notes a send (or any step) that failed; a success costs nothing.
    pub fn check<T, E: std::fmt::Display>(&mut self, r: Result<T, E>, doing: &str) {
        if let Err(e) = r {
            self.note(doing, &e);
        }
    }

    /// One line when the SIGBUS handler replaced pages of a client's file cut short.
    pub fn note_truncations(&mut self) {
        let now = steady_rt::sigbus::truncated_pages_replaced();
        if now != self.truncated_pages {
            eprintln!(
                "steadyd: a client's shared memory was cut short under its mapping ({} pages so far): they read as zeros, that client's messages are refused, the loop goes on",
                now
            );
            self.truncated_pages = now;
        }
    }

    /// The request received, or None when there is none or receiving failed: a failed
    /// receive ends this pass over the service (the next pass tries again).
    pub fn received<T, E: std::fmt::Display>(
        &mut self,
        r: Result<Option<T>, E>,
        what: &str,
    ) -> Option<T> {
        match r {
            Ok(request) => request,
            Err(e) => {
                self.note(&format!("receiving {what}"), &e);
                None
            }
        }
    }
}
