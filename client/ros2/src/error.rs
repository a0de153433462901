/// Why a message could not be made, or a name is refused; each names the message or the
/// name.
#[derive(Debug, thiserror::Error)]
pub enum Ros2Error {
    #[error("{message} in CDR: {cause}")]
    Cdr {
        message: &'static str,
        cause: String,
    },
    #[error("a {message} that is not one: {cause}")]
    Malformed {
        message: &'static str,
        cause: String,
    },
    #[error("namespace '{namespace}': {reason}")]
    Namespace {
        namespace: String,
        reason: &'static str,
    },
}
