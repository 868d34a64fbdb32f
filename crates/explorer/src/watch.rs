//! The explorer's Zenoh session: a plain session of the team network (no key, no token, no
//! publisher), subscribed to telemetry, liveliness and consensus traffic (docs/NETWORK.md
//! section 2), each sample bounded by its channel's size ([`TELEMETRY_BYTES_MAX`],
//! [`CONSENSUS_BYTES_MAX`]) before it is decoded, then handed to the [`TeamView`].

use std::str::FromStr;
use std::sync::{Arc, Mutex, PoisonError};

use navchain_consensus::messages::NetMessage;
use navchain_core::{HASH_LEN, Hash};
use navchain_net::config::{CONSENSUS_BYTES_MAX, TELEMETRY_BYTES_MAX, TRANSPORT_MESSAGE_BYTES_MAX};
use navchain_net::{Telemetry, keys};
use zenoh::Session;
use zenoh::pubsub::Subscriber;
use zenoh::sample::{Sample, SampleKind};

use crate::error::ExplorerError;
use crate::team::TeamView;

/// The view, shared between the Zenoh callbacks and the HTTP server.
pub type Shared = Arc<Mutex<TeamView>>;

/// Locks the view; a panic elsewhere while holding it leaves a view that is still readable.
pub fn lock(shared: &Shared) -> std::sync::MutexGuard<'_, TeamView> {
    shared.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Milliseconds since the Unix epoch (0 before it).
pub fn unix_ms() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_millis()).unwrap_or(u64::MAX))
}

/// The Zenoh config of the explorer: a peer (it joins the mesh through `connect` and gossip
/// scouting, so it hears every robot directly) that listens nowhere, with multicast scouting
/// off, as docs/NETWORK.md section 1 asks of a watcher.
pub fn zenoh_config(connect: &[String]) -> Result<zenoh::Config, ExplorerError> {
    for endpoint in connect {
        zenoh::config::EndPoint::from_str(endpoint).map_err(|e| ExplorerError::Endpoint {
            endpoint: endpoint.clone(),
            // Zenoh appends the source file and line it failed at: not the user's business.
            reason: e
                .to_string()
                .split(" at /")
                .next()
                .unwrap_or_default()
                .trim_end_matches('.')
                .to_string(),
        })?;
    }
    let connect_json = serde_json::to_string(connect).map_err(|e| ExplorerError::Config {
        key: "connect/endpoints",
        reason: e.to_string(),
    })?;
    let entries: [(&'static str, String); 7] = [
        ("mode", "\"peer\"".to_string()),
        ("listen/endpoints", "[]".to_string()),
        ("connect/endpoints", connect_json),
        ("scouting/multicast/enabled", "false".to_string()),
        ("scouting/gossip/enabled", "true".to_string()),
        (
            "transport/link/rx/max_message_size",
            TRANSPORT_MESSAGE_BYTES_MAX.to_string(),
        ),
        ("adminspace/enabled", "false".to_string()),
    ];
    let mut config = zenoh::Config::default();
    for (key, value) in entries {
        config
            .insert_json5(key, &value)
            .map_err(|e| ExplorerError::Config {
                key,
                reason: e.to_string(),
            })?;
    }
    Ok(config)
}

/// The open session and its subscribers; dropping it leaves the team.
pub struct Watch {
    _subscribers: Vec<Subscriber<()>>,
    _alive: Subscriber<()>,
    session: Session,
}

impl Watch {
    /// Joins the team `team` through `connect` and feeds `shared`.
    pub async fn start(
        team: &str,
        connect: &[String],
        shared: Shared,
    ) -> Result<Watch, ExplorerError> {
        keys::check_chunk("team", team).map_err(|e| ExplorerError::Team {
            team: team.to_string(),
            reason: e.to_string(),
        })?;
        let session =
            zenoh::open(zenoh_config(connect)?)
                .await
                .map_err(|e| ExplorerError::Open {
                    reason: e.to_string(),
                })?;
        let telemetry = {
            let shared = Arc::clone(&shared);
            declare(&session, keys::telemetry_any(team), move |s| {
                on_telemetry(&shared, &s)
            })
            .await?
        };
        let mut subscribers = vec![telemetry];
        // Broadcasts and the messages addressed to each robot (sync responses carry blocks).
        for key in [
            keys::consensus_broadcast_any(team),
            format!(
                "{}/{}/{}/*/*",
                keys::team_prefix(team),
                keys::CONSENSUS,
                keys::DIRECT
            ),
        ] {
            let shared = Arc::clone(&shared);
            subscribers.push(declare(&session, key, move |s| on_consensus(&shared, &s)).await?);
        }
        let alive_key = keys::alive_any(team);
        let alive = {
            let shared = Arc::clone(&shared);
            session
                .liveliness()
                .declare_subscriber(&alive_key)
                .history(true)
                .callback(move |sample: Sample| {
                    if let Some(robot) = keys::last_chunk(sample.key_expr().as_str()) {
                        lock(&shared).on_alive(robot, sample.kind() == SampleKind::Put);
                    }
                })
                .await
                .map_err(|e| ExplorerError::Declare {
                    key: alive_key.clone(),
                    reason: e.to_string(),
                })?
        };
        Ok(Watch {
            _subscribers: subscribers,
            _alive: alive,
            session,
        })
    }

    /// Leaves the team.
    pub async fn close(self) {
        let _ = self.session.close().await;
    }
}

async fn declare(
    session: &Session,
    key: String,
    callback: impl Fn(Sample) + Send + Sync + 'static,
) -> Result<Subscriber<()>, ExplorerError> {
    session
        .declare_subscriber(&key)
        .callback(callback)
        .await
        .map_err(|e| ExplorerError::Declare {
            key,
            reason: e.to_string(),
        })
}

fn on_telemetry(shared: &Shared, sample: &Sample) {
    if sample.payload().len() > TELEMETRY_BYTES_MAX {
        lock(shared).count_oversize();
        return;
    }
    let Some(robot) = keys::last_chunk(sample.key_expr().as_str()) else {
        lock(shared).count_malformed();
        return;
    };
    let bytes = sample.payload().to_bytes();
    match Telemetry::from_json(robot, &bytes) {
        Ok(telemetry) => lock(shared).on_telemetry(telemetry, unix_ms()),
        Err(_) => lock(shared).count_malformed(),
    }
}

fn on_consensus(shared: &Shared, sample: &Sample) {
    if sample.payload().len() > CONSENSUS_BYTES_MAX {
        lock(shared).count_oversize();
        return;
    }
    let bytes = sample.payload().to_bytes();
    // The envelope's team hash is bytes 1..33; the first message that decodes sets the hash
    // that every later one must carry.
    let known = lock(shared).team_hash();
    let Some(team) = known.or_else(|| envelope_team(&bytes)) else {
        lock(shared).count_malformed();
        return;
    };
    // Decoded outside the lock: a large proposal must not hold up the page.
    match NetMessage::decode(&bytes, &team) {
        Ok(message) => {
            let mut view = lock(shared);
            view.set_team_hash(team);
            view.on_message(message.message, unix_ms());
        }
        Err(navchain_consensus::ConsensusError::WrongTeam { .. }) => {
            lock(shared).count_wrong_team()
        }
        Err(_) => lock(shared).count_malformed(),
    }
}

/// The team hash an envelope names (`version u8 | team hash | ...`), if it is long enough.
fn envelope_team(bytes: &[u8]) -> Option<Hash> {
    let slice = bytes.get(1..1 + HASH_LEN)?;
    let mut hash = [0u8; HASH_LEN];
    hash.copy_from_slice(slice);
    Some(Hash(hash))
}
