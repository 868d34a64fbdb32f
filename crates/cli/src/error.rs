//! The one error type the CLI reports. Every variant prints as one line.

use std::fmt;

/// What went wrong, as one line, and which exit code it earns.
#[derive(Debug)]
pub enum CliError {
    /// The user's input is wrong: arguments, a config, a world file. Exit code 2.
    Input(String),
    /// Something failed while running. Exit code 1.
    Run(String),
}

impl CliError {
    pub fn input(message: impl fmt::Display) -> Self {
        CliError::Input(message.to_string())
    }

    pub fn run(message: impl fmt::Display) -> Self {
        CliError::Run(message.to_string())
    }

    /// A store error: input (exit 2) when the user pointed at the wrong thing, run otherwise.
    pub fn store(error: navchain_store::StoreError) -> Self {
        if error.is_input() {
            CliError::input(error)
        } else {
            CliError::run(error)
        }
    }

    /// A node error: input (exit 2) for a bad config, key, genesis or store path, run otherwise.
    pub fn node(error: navchain_node::NodeError) -> Self {
        if error.is_input() {
            CliError::input(error)
        } else {
            CliError::run(error)
        }
    }

    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Input(_) => 2,
            CliError::Run(_) => 1,
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Keep it to one line whatever the source said.
        let message = match self {
            CliError::Input(m) | CliError::Run(m) => m,
        };
        write!(f, "{}", message.replace('\n', " "))
    }
}
