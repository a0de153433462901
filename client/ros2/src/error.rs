/// Why a message could not be made; each names the message.
#[derive(Debug, thiserror::Error)]
pub enum Ros2Error {
    #[error("{message} in CDR: {cause}")]
    Cdr {
        message: &'static str,
        cause: String,
    },
}
