//! navchain-explorer: `navchain explorer`, a web page that shows a running team live (the map,
//! the final blocks and their transactions, stakes and navigability over time, each robot's
//! status), read as a plain Zenoh session of the team network (docs/VIEWING.md).
//!
//! - [`team`]: the pure picture of the team, built from telemetry, liveliness and consensus
//!   messages, with finality counted from the precommits the explorer hears;
//! - [`watch`]: the Zenoh session that feeds it;
//! - [`http`]: the HTTP server of the embedded page and its JSON.

#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub mod error;
pub mod http;
pub mod team;
pub mod watch;

use std::net::SocketAddr;
use std::sync::{Arc, Mutex};

pub use error::ExplorerError;

use crate::team::TeamView;
use crate::watch::{Shared, Watch};

/// A running explorer: its Zenoh session on a runtime of its own, and its HTTP server.
pub struct Explorer {
    runtime: tokio::runtime::Runtime,
    watch: Option<Watch>,
    server: http::Server,
    shared: Shared,
}

impl Explorer {
    /// Joins `team` through the `connect` endpoints and serves the page on `listen`.
    pub fn start(team: &str, connect: &[String], listen: &str) -> Result<Explorer, ExplorerError> {
        // Checked before anything opens, so that a bad flag is an input error.
        watch::zenoh_config(connect)?;
        let shared: Shared = Arc::new(Mutex::new(TeamView::new(team)));
        let server = http::Server::start(listen, Arc::clone(&shared))?;
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .map_err(|e| ExplorerError::Runtime {
                reason: e.to_string(),
            })?;
        let watch = runtime.block_on(Watch::start(team, connect, Arc::clone(&shared)))?;
        Ok(Explorer {
            runtime,
            watch: Some(watch),
            server,
            shared,
        })
    }

    /// Where the page is served.
    pub fn addr(&self) -> SocketAddr {
        self.server.addr()
    }

    /// The view's JSON now (what `/api/view` answers).
    pub fn view_json(&self) -> serde_json::Value {
        watch::lock(&self.shared).view_json(watch::unix_ms())
    }

    /// Serves until SIGINT or SIGTERM, then leaves the team; returns the signal's name.
    pub fn run_until_signal(mut self) -> &'static str {
        let name = self.runtime.block_on(async {
            #[cfg(unix)]
            {
                use tokio::signal::unix::{SignalKind, signal};
                match (
                    signal(SignalKind::interrupt()),
                    signal(SignalKind::terminate()),
                ) {
                    (Ok(mut int), Ok(mut term)) => tokio::select! {
                        _ = int.recv() => "SIGINT",
                        _ = term.recv() => "SIGTERM",
                    },
                    _ => {
                        let _ = tokio::signal::ctrl_c().await;
                        "SIGINT"
                    }
                }
            }
            #[cfg(not(unix))]
            {
                let _ = tokio::signal::ctrl_c().await;
                "SIGINT"
            }
        });
        if let Some(watch) = self.watch.take() {
            self.runtime.block_on(watch.close());
        }
        name
    }
}
