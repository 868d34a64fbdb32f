//! The one error enum of navchain-net.

/// Errors from building a transport or sending on it. Inbound problems are never errors: an
/// inbound message that is too big or does not decode is dropped and counted in
/// [`crate::NetStats`].
#[derive(Debug, thiserror::Error)]
pub enum NetError {
    /// A team or robot id cannot be used as one key chunk.
    #[error(
        "invalid {what} id {value:?}: use 1 to 64 characters from [A-Za-z0-9_.-] (no '/', no wildcards)"
    )]
    InvalidChunk { what: &'static str, value: String },

    /// An endpoint string is not `<proto>/<address>`.
    #[error(
        "invalid endpoint {endpoint:?} in {field}: expected <proto>/<host>:<port>, e.g. tcp/127.0.0.1:7447"
    )]
    InvalidEndpoint {
        field: &'static str,
        endpoint: String,
    },

    /// A robot API endpoint that another host could reach, or that is not an endpoint.
    #[error("{field} = {endpoint:?}: {why}")]
    LocalEndpoint {
        field: &'static str,
        endpoint: String,
        why: String,
    },

    /// Zenoh refused a configuration value we built.
    #[error("zenoh config key {key}: {reason}")]
    Config { key: &'static str, reason: String },

    /// Opening the Zenoh session failed (for example a listen endpoint is taken).
    #[error("cannot open zenoh session (listen {listen:?}): {reason}")]
    Open { listen: Vec<String>, reason: String },

    /// A Zenoh declaration (publisher, subscriber, queryable, token) failed.
    #[error("cannot declare {what} on {key}: {reason}")]
    Declare {
        what: &'static str,
        key: String,
        reason: String,
    },

    /// Sending a message failed.
    #[error("cannot send on {key}: {reason}")]
    Send { key: String, reason: String },

    /// An outbound message is bigger than the bound that receivers enforce, so it would be
    /// dropped by every peer; refuse it at the sender where the bug is.
    #[error("outbound {what} on {key} is {size_bytes} bytes, above the bound of {bytes_max}")]
    OutboundTooLarge {
        what: &'static str,
        key: String,
        size_bytes: usize,
        bytes_max: usize,
    },

    /// A liveliness query failed to start.
    #[error("query on {key}: {reason}")]
    Query { key: String, reason: String },

    /// Telemetry could not be serialized.
    #[error("telemetry of robot {robot}: {reason}")]
    Telemetry { robot: String, reason: String },

    /// Closing the Zenoh session failed.
    #[error("cannot close zenoh session: {reason}")]
    Close { reason: String },
}
