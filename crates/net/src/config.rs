//! `NetConfig`: who we are (team, robot), how we reach peers (mode, endpoints, scouting), and
//! the bound on every inbound message and queue. Built into a Zenoh config programmatically.

use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::error::NetError;
use crate::keys;

/// Room for the ledger's envelope around a payload (`ENVELOPE_BYTES` is 38 today) and a little
/// more, so a payload at the ledger's own bound always fits.
pub const ENVELOPE_SLACK_BYTES: usize = 1024;
/// Largest consensus-channel message accepted, in bytes: the consensus layer's one bound for
/// every payload of that channel (proposals with their block, votes, gossip, sync requests and
/// responses: `messages::CONSENSUS_PAYLOAD_BYTES_MAX` = 32 MiB) plus the envelope. An honest
/// leader's block, and a sync response, must always fit, or the chain would stall on them.
pub const CONSENSUS_BYTES_MAX: usize = (32 << 20) + ENVELOPE_SLACK_BYTES;
/// Largest transaction-channel message accepted, in bytes: one transaction (the consensus
/// layer bounds it at `messages::TX_BYTES_MAX` = 64 KiB) or a batch of them
/// (`messages::TX_BATCH_BYTES_MAX` = 1 MiB), plus the envelope.
pub const TX_BYTES_MAX: usize = (1 << 20) + ENVELOPE_SLACK_BYTES;
/// Largest telemetry JSON document accepted, in bytes.
pub const TELEMETRY_BYTES_MAX: usize = 64 * 1024;
/// Largest Assist ask or answer taken, in bytes (the largest ask is 4,213 bytes and the largest
/// offer 4,223: docs/FORMAT.md section 10).
pub const ASSIST_BYTES_MAX: usize = 8 * 1024;
/// Asks waiting for the node before new ones are dropped (each is one signature check and a
/// look at the robot's recognitions; a teammate may ask about a handful per observation).
pub const ASSIST_QUEUE_CAPACITY: usize = 256;
/// Capacity of each inbound queue (consensus, tx, telemetry, liveliness), in messages. A full
/// queue drops the newest message and counts it: Zenoh's receive thread must never block on us.
pub const INBOUND_QUEUE_CAPACITY: usize = 16 * 1024;
/// Most payload bytes waiting in one inbound queue. A count of messages alone bounds nothing:
/// 16,384 consensus messages of 32 MiB are 512 GiB, which one team member could send validly
/// signed. A message that would pass this is dropped as a full queue's would be. At least one
/// message of the channel's largest size always fits (`validate` checks it).
pub const INBOUND_QUEUE_BYTES_MAX: usize = 256 << 20;
/// Zenoh's own per-message limit (`transport/link/rx/max_message_size`, default 1 GiB). It is
/// above every navchain bound, so an oversize navchain message still reaches our counters,
/// while a giant message is dropped by Zenoh's defragmentation before it is buffered whole.
pub const TRANSPORT_MESSAGE_BYTES_MAX: usize = 64 << 20;
/// How long a liveliness query waits for tokens, in milliseconds.
pub const ALIVE_QUERY_TIMEOUT_MS: u64 = 1_000;
/// First wait before retrying a connect endpoint that is not up yet, in milliseconds.
pub const CONNECT_RETRY_MS_INIT: u64 = 100;
/// Longest wait between connect retries, in milliseconds (a restarted peer is found fast).
pub const CONNECT_RETRY_MS_MAX: u64 = 1_000;

/// The Zenoh role of this process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Talks directly to the other peers (full mesh). The default for robots.
    #[default]
    Peer,
    /// Routes for others (e.g. a base station that clients and robots connect to).
    Router,
}

impl Mode {
    /// The Zenoh spelling of the mode.
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Peer => "peer",
            Mode::Router => "router",
        }
    }
}

/// Bounds on inbound traffic. Every field has a named constant as its default.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Limits {
    pub consensus_bytes_max: usize,
    pub tx_bytes_max: usize,
    pub telemetry_bytes_max: usize,
    pub inbound_queue_capacity: usize,
    pub inbound_queue_bytes_max: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            consensus_bytes_max: CONSENSUS_BYTES_MAX,
            tx_bytes_max: TX_BYTES_MAX,
            telemetry_bytes_max: TELEMETRY_BYTES_MAX,
            inbound_queue_capacity: INBOUND_QUEUE_CAPACITY,
            inbound_queue_bytes_max: INBOUND_QUEUE_BYTES_MAX,
        }
    }
}

/// How one robot joins its team's network.
///
/// Peers find each other through the explicit `connect` endpoints and, with gossip scouting on
/// (the default), through the peers those endpoints know. Multicast scouting is off unless
/// `multicast_scouting` is set: a robot never joins a network it was not pointed at.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetConfig {
    /// Team id, the second key chunk (`navchain/<team>/...`).
    pub team: String,
    /// This robot's id, used as `<robot>` / `<from>` in keys.
    pub robot: String,
    #[serde(default)]
    pub mode: Mode,
    /// Endpoints to listen on, e.g. `tcp/127.0.0.1:7447`. Empty: listen nowhere (client-like).
    #[serde(default)]
    pub listen: Vec<String>,
    /// Endpoints to connect to; retried in the background until they answer.
    #[serde(default)]
    pub connect: Vec<String>,
    #[serde(default)]
    pub multicast_scouting: bool,
    #[serde(default = "default_true")]
    pub gossip_scouting: bool,
    #[serde(default)]
    pub limits: Limits,
}

fn default_true() -> bool {
    true
}

impl NetConfig {
    /// A peer with no endpoints yet, scouting off except gossip, default limits.
    pub fn new(team: impl Into<String>, robot: impl Into<String>) -> Self {
        NetConfig {
            team: team.into(),
            robot: robot.into(),
            mode: Mode::Peer,
            listen: Vec::new(),
            connect: Vec::new(),
            multicast_scouting: false,
            gossip_scouting: true,
            limits: Limits::default(),
        }
    }

    /// Sets the listen endpoints.
    pub fn listen(mut self, endpoints: impl IntoIterator<Item = impl Into<String>>) -> Self {
        self.listen = endpoints.into_iter().map(Into::into).collect();
        self
    }

    /// Sets the connect endpoints.
    pub fn connect(mut self, endpoints: impl IntoIterator<Item = impl Into<String>>) -> Self {
        self.connect = endpoints.into_iter().map(Into::into).collect();
        self
    }

    /// Checks ids, endpoints and limits; every error names the field and the value.
    pub fn validate(&self) -> Result<(), NetError> {
        keys::check_chunk("team", &self.team)?;
        keys::check_chunk("robot", &self.robot)?;
        check_endpoints("listen", &self.listen)?;
        check_endpoints("connect", &self.connect)?;
        let l = &self.limits;
        let byte_limits = [
            ("limits.consensus_bytes_max", l.consensus_bytes_max),
            ("limits.tx_bytes_max", l.tx_bytes_max),
            ("limits.telemetry_bytes_max", l.telemetry_bytes_max),
        ];
        for (key, value) in byte_limits {
            if value == 0 || value > TRANSPORT_MESSAGE_BYTES_MAX {
                return Err(NetError::Config {
                    key,
                    reason: format!(
                        "{value} must be in 1..={TRANSPORT_MESSAGE_BYTES_MAX} (zenoh's own message limit)"
                    ),
                });
            }
        }
        if l.inbound_queue_capacity == 0 {
            return Err(NetError::Config {
                key: "limits.inbound_queue_capacity",
                reason: "must be at least 1".to_string(),
            });
        }
        let largest = l
            .consensus_bytes_max
            .max(l.tx_bytes_max)
            .max(l.telemetry_bytes_max);
        if l.inbound_queue_bytes_max < largest {
            return Err(NetError::Config {
                key: "limits.inbound_queue_bytes_max",
                reason: format!(
                    "{} must be at least the largest message bound ({largest}), or that message could never be queued",
                    l.inbound_queue_bytes_max
                ),
            });
        }
        Ok(())
    }

    /// The Zenoh config for this robot, built key by key (no file, no environment).
    pub fn to_zenoh(&self) -> Result<zenoh::Config, NetError> {
        self.validate()?;
        let mut config = zenoh::Config::default();
        let entries: [(&'static str, String); 9] = [
            ("mode", json(&self.mode.as_str())),
            ("listen/endpoints", json(&self.listen)),
            ("connect/endpoints", json(&self.connect)),
            ("scouting/multicast/enabled", json(&self.multicast_scouting)),
            ("scouting/gossip/enabled", json(&self.gossip_scouting)),
            (
                "transport/link/rx/max_message_size",
                json(&TRANSPORT_MESSAGE_BYTES_MAX),
            ),
            // `connect/retry` is absent by default, so it is set as a whole object.
            (
                "connect/retry",
                format!(
                    "{{\"period_init_ms\": {CONNECT_RETRY_MS_INIT}, \"period_max_ms\": {CONNECT_RETRY_MS_MAX}, \"period_increase_factor\": 2.0}}"
                ),
            ),
            ("adminspace/enabled", json(&false)),
            ("timestamping/enabled", json(&false)),
        ];
        insert_all(&mut config, entries)?;
        Ok(config)
    }
}

/// Sets each `(key, JSON5 value)` of a Zenoh config, naming the key that Zenoh refused.
pub(crate) fn insert_all(
    config: &mut zenoh::Config,
    entries: impl IntoIterator<Item = (&'static str, String)>,
) -> Result<(), NetError> {
    for (key, value) in entries {
        config
            .insert_json5(key, &value)
            .map_err(|e| NetError::Config {
                key,
                reason: e.to_string(),
            })?;
    }
    Ok(())
}

fn check_endpoints(field: &'static str, endpoints: &[String]) -> Result<(), NetError> {
    for endpoint in endpoints {
        let parsed =
            zenoh::config::EndPoint::from_str(endpoint).map_err(|_| NetError::InvalidEndpoint {
                field,
                endpoint: endpoint.clone(),
            })?;
        // Only the TCP link is compiled in (minimal features), and zenoh's own parse of a bad
        // port fails deep inside its runtime: say so now, not at open.
        let address = parsed.address();
        let port_ok = address
            .as_str()
            .rsplit_once(':')
            .is_some_and(|(host, port)| !host.is_empty() && port.parse::<u16>().is_ok());
        if parsed.protocol().as_str() != "tcp" || !port_ok {
            return Err(NetError::InvalidEndpoint {
                field,
                endpoint: endpoint.clone(),
            });
        }
    }
    Ok(())
}

/// JSON text of a config value (JSON is valid JSON5, which `insert_json5` takes).
fn json<T: Serialize + ?Sized>(value: &T) -> String {
    // Serializing strings, bools, integers and string lists cannot fail.
    serde_json::to_string(value).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_config_is_peer_with_multicast_off() {
        // Proves the defaults the issue asks for: peer mode, multicast scouting off, gossip on.
        let config = NetConfig::new("t", "r0").listen(["tcp/127.0.0.1:7447"]);
        let zenoh = config.to_zenoh().unwrap();
        assert_eq!(zenoh.get_json("mode").unwrap(), "\"peer\"");
        assert_eq!(
            zenoh.get_json("scouting/multicast/enabled").unwrap(),
            "false"
        );
        assert_eq!(zenoh.get_json("scouting/gossip/enabled").unwrap(), "true");
        assert!(
            zenoh
                .get_json("listen/endpoints")
                .unwrap()
                .contains("tcp/127.0.0.1:7447")
        );
    }

    #[test]
    fn router_mode_and_multicast_are_opt_in() {
        // Proves that router mode and multicast scouting reach the zenoh config when asked for.
        let mut config = NetConfig::new("t", "base");
        config.mode = Mode::Router;
        config.multicast_scouting = true;
        let zenoh = config.to_zenoh().unwrap();
        assert_eq!(zenoh.get_json("mode").unwrap(), "\"router\"");
        assert_eq!(
            zenoh.get_json("scouting/multicast/enabled").unwrap(),
            "true"
        );
    }

    #[test]
    fn bad_endpoints_and_ids_are_named() {
        // Proves that a bad endpoint or id is refused with the field and value in the message.
        let err = NetConfig::new("t", "r0")
            .connect(["127.0.0.1:7447"])
            .validate()
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("connect") && err.contains("127.0.0.1:7447"),
            "{err}"
        );
        let err = NetConfig::new("t", "r0")
            .listen(["udp/127.0.0.1:7447"])
            .validate()
            .unwrap_err()
            .to_string();
        assert!(err.contains("listen") && err.contains("udp/"), "{err}");
        // A port past 65535 is caught here, not deep in zenoh's runtime (issue 15).
        for bad in ["tcp/127.0.0.1:99999", "tcp/127.0.0.1", "tcp/:7447"] {
            let err = NetConfig::new("t", "r0")
                .listen([bad])
                .validate()
                .unwrap_err()
                .to_string();
            assert!(err.contains("listen") && err.contains(bad), "{err}");
        }
        let err = NetConfig::new("t/x", "r0")
            .validate()
            .unwrap_err()
            .to_string();
        assert!(err.contains("team") && err.contains("t/x"), "{err}");
    }

    #[test]
    fn zero_limits_are_refused() {
        // Proves that a limit of zero (which would drop everything) is a config error.
        let mut config = NetConfig::new("t", "r0");
        config.limits.inbound_queue_capacity = 0;
        let err = config.validate().unwrap_err().to_string();
        assert!(err.contains("inbound_queue_capacity"), "{err}");
        let mut config = NetConfig::new("t", "r0");
        config.limits.consensus_bytes_max = TRANSPORT_MESSAGE_BYTES_MAX + 1;
        assert!(config.validate().is_err());
        // A byte budget under the largest message would drop every such message.
        let mut config = NetConfig::new("t", "r0");
        config.limits.inbound_queue_bytes_max = config.limits.consensus_bytes_max - 1;
        let err = config.validate().unwrap_err().to_string();
        assert!(err.contains("limits.inbound_queue_bytes_max"), "{err}");
    }

    #[test]
    fn toml_config_reads_with_defaults() {
        // Proves that a node config can carry a [net] table with only the fields it cares about.
        let config: NetConfig =
            toml_like_json(r#"{"team": "t", "robot": "r1", "connect": ["tcp/127.0.0.1:7447"]}"#);
        assert_eq!(config.mode, Mode::Peer);
        assert!(!config.multicast_scouting);
        assert!(config.gossip_scouting);
        assert_eq!(config.limits, Limits::default());
    }

    fn toml_like_json(text: &str) -> NetConfig {
        serde_json::from_str(text).unwrap()
    }
}
