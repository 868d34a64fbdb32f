//! The one error type of the simulator. Every variant prints as one line that names what failed
//! and where (file, key, line when known).

use thiserror::Error;

/// What went wrong in a simulation run.
#[derive(Debug, Error)]
pub enum SimError {
    /// A scenario file (or built-in) has an unknown field, a wrong type or a bad value.
    #[error("scenario {file}: key `{key}`{line}: {problem}", line = line_suffix(*.line))]
    Scenario {
        file: String,
        key: String,
        line: Option<usize>,
        problem: String,
    },
    /// A file the scenario or the user named cannot be read.
    #[error("{file}: cannot read: {reason}")]
    MissingFile { file: String, reason: String },
    /// A peer world file is malformed, or does not fit the scenario.
    #[error("world file {file}: {problem}")]
    WorldFile { file: String, problem: String },
    /// A scenario name that is neither a built-in nor an existing file.
    #[error("scenario `{name}`: not a built-in ({builtins}) and no such file")]
    UnknownScenario { name: String, builtins: String },
    /// An output file could not be written.
    #[error("writing {path}: {reason}")]
    Output { path: String, reason: String },
    /// The ledger rejected something the simulator built, which is a simulator bug.
    #[error("ledger: {context}: {reason}")]
    Ledger { context: String, reason: String },
    /// The scoring engine rejected the simulator's input, which is a simulator bug.
    #[error("scoring at loop {loop_index}: {reason}")]
    Scoring { loop_index: u32, reason: String },
    /// Drawing a plot failed.
    #[error("plot {path}: {reason}")]
    Plot { path: String, reason: String },
    /// A team of real nodes failed: a process, a robot API call, the block feed.
    #[error("live team: {context}: {reason}")]
    Live { context: String, reason: String },
    /// The live Foxglove view cannot listen where it was told (`navchain sim --live ADDR`).
    #[error("--live {addr}: cannot listen: {reason}")]
    Listen { addr: String, reason: String },
}

fn line_suffix(line: Option<usize>) -> String {
    match line {
        Some(line) => format!(" (line {line})"),
        None => String::new(),
    }
}

impl SimError {
    /// True when the user's input is at fault (the CLI exits 2), false for a run failure.
    pub fn is_input(&self) -> bool {
        matches!(
            self,
            SimError::Scenario { .. }
                | SimError::MissingFile { .. }
                | SimError::WorldFile { .. }
                | SimError::UnknownScenario { .. }
                | SimError::Listen { .. }
        )
    }

    pub(crate) fn output(path: &std::path::Path, reason: impl std::fmt::Display) -> Self {
        SimError::Output {
            path: path.display().to_string(),
            reason: reason.to_string(),
        }
    }
}
