//! The explorer's one error type: each says what failed and where, on one line.

#[derive(Debug, thiserror::Error)]
pub enum ExplorerError {
    #[error("--connect {endpoint}: not a Zenoh endpoint ({reason})")]
    Endpoint { endpoint: String, reason: String },
    #[error("--team {team}: {reason}")]
    Team { team: String, reason: String },
    #[error("zenoh config key {key}: {reason}")]
    Config { key: &'static str, reason: String },
    #[error("cannot open the Zenoh session: {reason}")]
    Open { reason: String },
    #[error("cannot subscribe to {key}: {reason}")]
    Declare { key: String, reason: String },
    #[error("--listen {addr}: cannot listen: {reason}")]
    Listen { addr: String, reason: String },
    #[error("cannot start the explorer's runtime: {reason}")]
    Runtime { reason: String },
}

impl ExplorerError {
    /// Whether the user's input is at fault (exit 2) rather than the run (exit 1).
    pub fn is_input(&self) -> bool {
        matches!(
            self,
            ExplorerError::Endpoint { .. }
                | ExplorerError::Team { .. }
                | ExplorerError::Listen { .. }
        )
    }
}
