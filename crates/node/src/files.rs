//! The node's files: the key file, the team genesis file and the node config.
//!
//! - Key file (JSON, mode 0600): `{"version": 1, "public_key": hex, "secret_seed": hex}`.
//! - Genesis file (JSON): `{"team": "...", "genesis": {robots, landmark_count, ...},
//!   "ledger": {LedgerConfig fields}}`. The team name is the Zenoh key chunk; the chain's identity
//!   (and the network envelope's team id) is `genesis_hash(genesis, ledger)`, so the ledger rules
//!   every node must share travel with the genesis.
//! - Node config (TOML): see [`NodeConfig`]. Unknown keys and bad values are refused with the
//!   file, line and key.

use std::path::{Path, PathBuf};

use navchain_core::{HASH_LEN, Hash, RobotId};
use navchain_ledger::config::LedgerConfig;
use navchain_ledger::crypto::Keypair;
use navchain_ledger::genesis::{Genesis, genesis_hash};
use navchain_net::{Limits, Mode};
use serde::{Deserialize, Serialize};

use crate::error::NodeError;

/// Version of the key file layout.
pub const KEY_FILE_VERSION: u32 = 1;
/// Largest config, key or genesis file read, in bytes (a bound on what we parse).
pub const FILE_BYTES_MAX: u64 = 64 * 1024 * 1024;

fn read_text(path: &Path, what: &'static str) -> Result<String, NodeError> {
    let unreadable = |reason: String| NodeError::Unreadable {
        path: path.to_path_buf(),
        action: what,
        reason,
    };
    let metadata = std::fs::metadata(path).map_err(|e| unreadable(e.to_string()))?;
    if metadata.is_dir() {
        return Err(unreadable("is a directory, not a file".to_string()));
    }
    if metadata.len() > FILE_BYTES_MAX {
        return Err(unreadable(format!(
            "{} bytes, above the {FILE_BYTES_MAX}-byte bound",
            metadata.len()
        )));
    }
    std::fs::read_to_string(path).map_err(|e| unreadable(e.to_string()))
}

/// Writes `bytes` to a new file at `path` (never replacing one), with `mode` permissions.
pub fn write_new(path: &Path, bytes: &[u8], mode: u32) -> Result<(), NodeError> {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let io = |action, source| NodeError::Io {
        path: path.to_path_buf(),
        action,
        source,
    };
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(mode)
        .open(path)
        .map_err(|e| {
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                NodeError::Exists {
                    path: path.to_path_buf(),
                }
            } else {
                io("creating", e)
            }
        })?;
    let written = file
        .write_all(bytes)
        .map_err(|e| io("writing", e))
        .and_then(|()| file.sync_all().map_err(|e| io("syncing", e)));
    if written.is_err() {
        // A partial file (a full disk) would block the retry: take it away again.
        drop(file);
        let _ = std::fs::remove_file(path);
    }
    written
}

// ------------------------------------------------------------------ key file

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct KeyFileJson {
    version: u32,
    public_key: String,
    secret_seed: String,
}

/// A fresh key pair from the operating system's random source.
pub fn generate_keypair() -> Keypair {
    use rand_core::RngCore;
    let mut seed = [0u8; HASH_LEN];
    rand_core::OsRng.fill_bytes(&mut seed);
    Keypair::from_seed(seed)
}

/// The JSON text of a key file.
pub fn key_file_json(keypair: &Keypair) -> String {
    let json = KeyFileJson {
        version: KEY_FILE_VERSION,
        public_key: keypair.public().to_hex(),
        secret_seed: hex::encode(keypair.seed()),
    };
    // Serializing three plain fields cannot fail; fall back to an empty object rather than panic.
    serde_json::to_string_pretty(&json).unwrap_or_default() + "\n"
}

/// Writes a new key file (mode 0600); refuses to replace an existing file.
pub fn write_key_file(path: &Path, keypair: &Keypair) -> Result<(), NodeError> {
    write_new(path, key_file_json(keypair).as_bytes(), 0o600)
}

/// Reads a key file and checks that its public key matches its seed.
pub fn read_key_file(path: &Path) -> Result<Keypair, NodeError> {
    let bad = |reason: String| NodeError::KeyFile {
        path: path.to_path_buf(),
        reason,
    };
    check_key_file_mode(path)?;
    let text = read_text(path, "reading the key file")?;
    let json: KeyFileJson = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    if json.version != KEY_FILE_VERSION {
        return Err(bad(format!(
            "version: {} is not supported (expected {KEY_FILE_VERSION})",
            json.version
        )));
    }
    let mut seed = [0u8; HASH_LEN];
    hex::decode_to_slice(&json.secret_seed, &mut seed)
        .map_err(|_| bad("secret_seed: expected 64 hex characters".into()))?;
    let keypair = Keypair::from_seed(seed);
    if keypair.public().to_hex() != json.public_key.to_ascii_lowercase() {
        return Err(bad(format!(
            "public_key: {} does not belong to secret_seed (expected {})",
            json.public_key,
            keypair.public()
        )));
    }
    Ok(keypair)
}

/// Refuses a key file that other users may read or write, as ssh does with a private key: the
/// seed is the robot's identity and stake.
fn check_key_file_mode(path: &Path) -> Result<(), NodeError> {
    use std::os::unix::fs::PermissionsExt;
    let Ok(metadata) = std::fs::metadata(path) else {
        return Ok(()); // read_text names the real problem
    };
    let mode = metadata.permissions().mode() & 0o777;
    if mode & 0o077 != 0 {
        return Err(NodeError::KeyFile {
            path: path.to_path_buf(),
            reason: format!(
                "mode {mode:04o} lets other users read or write the secret seed; run `chmod 600 {}`",
                path.display()
            ),
        });
    }
    Ok(())
}

// -------------------------------------------------------------- genesis file

/// A team's genesis file: the team name, the genesis robots and world, and the shared rules.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeamGenesis {
    /// The team id used in network keys (`navchain/<team>/...`).
    pub team: String,
    pub genesis: Genesis,
    #[serde(default)]
    pub ledger: LedgerConfig,
}

impl TeamGenesis {
    /// The chain's identity: the hash that stands for height 0 and the envelope's team id.
    pub fn hash(&self) -> Hash {
        genesis_hash(&self.genesis, &self.ledger)
    }

    /// The network name of robot `id` (its key chunk), `r<id>`.
    pub fn robot_name(id: RobotId) -> String {
        id.to_string()
    }

    /// The robot id of `robot_name`, if it is of the form `r<id>`.
    pub fn robot_id(name: &str) -> Option<RobotId> {
        name.strip_prefix('r')?.parse().ok().map(RobotId)
    }

    /// The JSON text of the file.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default() + "\n"
    }

    /// Checks the team name, the genesis and the ledger rules.
    pub fn validate(&self, path: &Path) -> Result<(), NodeError> {
        let bad = |reason: String| NodeError::GenesisFile {
            path: path.to_path_buf(),
            line: None,
            reason,
        };
        navchain_net::keys::check_chunk("team", &self.team)
            .map_err(|e| bad(format!("team: {e}")))?;
        self.genesis
            .validate()
            .map_err(|e| bad(format!("genesis: {e}")))?;
        self.ledger
            .validate()
            .map_err(|e| bad(format!("ledger: {e}")))?;
        Ok(())
    }

    /// Reads and validates a genesis file.
    pub fn read(path: &Path) -> Result<TeamGenesis, NodeError> {
        let text = read_text(path, "reading the genesis file")?;
        let team: TeamGenesis =
            serde_json::from_str(&text).map_err(|e| NodeError::GenesisFile {
                path: path.to_path_buf(),
                line: Some(e.line()),
                reason: e.to_string(),
            })?;
        team.validate(path)?;
        Ok(team)
    }
}

// --------------------------------------------------------------- node config

/// The `[net]` table of a node config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetSection {
    #[serde(default)]
    pub mode: Mode,
    #[serde(default)]
    pub listen: Vec<String>,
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

/// The `[timing]` table: how the host maps the engine's logical time onto the wall clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TimingSection {
    /// Length of one logical tick in milliseconds (the ledger's `block_interval_ticks` counts
    /// these).
    pub tick_ms: u64,
    /// Telemetry and liveliness period, milliseconds.
    pub telemetry_ms: u64,
    /// As this robot's leader turn comes, propose as soon as a transaction waits instead of
    /// waiting out the ledger's `block_interval_ticks` (lower latency, more and smaller blocks
    /// at low rates). Off by default.
    pub propose_eagerly: bool,
}

impl Default for TimingSection {
    fn default() -> Self {
        TimingSection {
            tick_ms: 10,
            telemetry_ms: 1_000,
            propose_eagerly: false,
        }
    }
}

/// The `[robot_api]` table: where the robot's own software reaches its node
/// (docs/ROBOT_API.md). Without it the node runs the ledger only, with no robot attached.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotApiSection {
    /// `unixsock-stream/<path>` (a relative path is relative to the config file) or
    /// `tcp/127.0.0.1:<port>`: never an address another host can reach.
    pub listen: String,
}

/// The `[ros2]` table of the node config.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Ros2Section {
    /// Off by default.
    pub enabled: bool,
    /// `ROS_DOMAIN_ID` (0 ..= 232).
    pub domain_id: u32,
    /// The ROS namespace of the node `navchain_<robot>`: `/` or `/a/b`.
    pub namespace: String,
    /// Local endpoints the face connects to: the host's rmw_zenoh router by default.
    pub connect: Vec<String>,
    /// Local endpoints the face listens on (ROS nodes of this host connect to it directly).
    pub listen: Vec<String>,
}

/// The `[foxglove]` table: the node's live Foxglove view of its team (docs/VIEWING.md).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FoxgloveSection {
    /// `HOST:PORT` the Foxglove WebSocket server listens on (port 0 picks one); loopback
    /// unless the team is meant to be watched from elsewhere.
    pub listen: String,
}

/// rmw_zenoh's router listens here by default (`ros2 run rmw_zenoh_cpp rmw_zenohd`).
pub const RMW_ZENOH_ROUTER: &str = "tcp/127.0.0.1:7447";

impl Default for Ros2Section {
    fn default() -> Self {
        Ros2Section {
            enabled: false,
            domain_id: 0,
            namespace: "/".to_string(),
            connect: vec![RMW_ZENOH_ROUTER.to_string()],
            listen: Vec::new(),
        }
    }
}

impl Ros2Section {
    /// The key and reason of the first bad value.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        if self.domain_id > navchain_net::ros2::DOMAIN_ID_MAX {
            return Err((
                "ros2.domain_id",
                format!(
                    "{} is above {}",
                    self.domain_id,
                    navchain_net::ros2::DOMAIN_ID_MAX
                ),
            ));
        }
        navchain_net::ros2::check_namespace(&self.namespace).map_err(|e| ("ros2.namespace", e))?;
        for e in &self.connect {
            navchain_net::api::check_local_endpoint("ros2.connect", e)
                .map_err(|err| ("ros2.connect", err.to_string()))?;
        }
        for e in &self.listen {
            navchain_net::api::check_local_endpoint("ros2.listen", e)
                .map_err(|err| ("ros2.listen", err.to_string()))?;
        }
        if self.connect.is_empty() && self.listen.is_empty() {
            return Err((
                "ros2.connect",
                "with no connect and no listen endpoint no ROS 2 node could reach the face"
                    .to_string(),
            ));
        }
        Ok(())
    }

    /// The face's config for robot `robot` (its node is `navchain_<robot>`).
    pub fn face_config(&self, robot: &str) -> navchain_net::ros2::Ros2Config {
        navchain_net::ros2::Ros2Config {
            domain_id: self.domain_id,
            namespace: self.namespace.clone(),
            node_name: format!("navchain_{robot}"),
            connect: self.connect.clone(),
            listen: self.listen.clone(),
        }
    }
}

/// The `[assist]` table: the Assist agreement with teammates (docs/NETWORK.md section 6).
/// Times are logical ticks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AssistSection {
    /// Ask a teammate for an Assist when both claim at least this many common landmarks.
    pub common_min: u32,
    /// Observations older than this (or this far apart) are not used for an Assist.
    pub fresh_ticks: u64,
    /// How long an offer waits for its co-signature before the nonce is filled.
    pub offer_wait_ticks: u64,
    /// How long an ask waits for an answer.
    pub ask_wait_ticks: u64,
    /// Asks one teammate may make in a burst, and the ticks that earn one more.
    pub ask_burst: u32,
    pub ask_refill_ticks: u64,
    /// Own transactions not final after this many ticks are sent again.
    pub resubmit_ticks: u64,
}

impl Default for AssistSection {
    fn default() -> Self {
        let agent = navchain_consensus::robot::AgentConfig::default();
        AssistSection {
            common_min: agent.assist_common_min,
            fresh_ticks: agent.assist_fresh_ticks,
            offer_wait_ticks: agent.offer_wait_ticks,
            ask_wait_ticks: agent.ask_wait_ticks,
            ask_burst: agent.ask_burst,
            ask_refill_ticks: agent.ask_refill_ticks,
            resubmit_ticks: agent.resubmit_ticks,
        }
    }
}

impl AssistSection {
    /// The robot agent's config.
    pub fn agent_config(&self) -> navchain_consensus::robot::AgentConfig {
        navchain_consensus::robot::AgentConfig {
            assist_common_min: self.common_min,
            assist_fresh_ticks: self.fresh_ticks,
            offer_wait_ticks: self.offer_wait_ticks,
            ask_wait_ticks: self.ask_wait_ticks,
            ask_burst: self.ask_burst,
            ask_refill_ticks: self.ask_refill_ticks,
            resubmit_ticks: self.resubmit_ticks,
            ..navchain_consensus::robot::AgentConfig::default()
        }
    }
}

/// Longest Unix socket path the kernel takes (`sun_path` is 108 bytes with its NUL).
pub const UNIX_SOCKET_PATH_BYTES_MAX: usize = 107;
/// Bounds on the `[assist]` tick values (0 would refuse or fill at once; a day is a typo).
pub const ASSIST_TICKS_RANGE: std::ops::RangeInclusive<u64> = 1..=1_000_000;

/// Bounds on the config's timing values (a tick of 0 would spin; an hour-long tick is a typo).
pub const TICK_MS_RANGE: std::ops::RangeInclusive<u64> = 1..=60_000;
/// Bounds on the telemetry period.
pub const PERIOD_MS_RANGE: std::ops::RangeInclusive<u64> = 10..=3_600_000;

/// `navchain node --config FILE.toml`. Relative paths are relative to the config file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeConfig {
    /// This robot's key file (from `navchain keygen`).
    pub key_file: PathBuf,
    /// The team's genesis file (from `navchain genesis`).
    pub genesis_file: PathBuf,
    /// The redb store file; created on first start.
    pub store_path: PathBuf,
    pub net: NetSection,
    #[serde(default)]
    pub timing: TimingSection,
    /// The robot API; absent: no robot attached.
    #[serde(default)]
    pub robot_api: Option<RobotApiSection>,
    #[serde(default)]
    pub assist: AssistSection,
    /// The ROS 2 face (docs/ROS2.md); off unless `enabled`.
    #[serde(default)]
    pub ros2: Ros2Section,
    /// The live Foxglove view (docs/VIEWING.md); absent: none.
    #[serde(default)]
    pub foxglove: Option<FoxgloveSection>,
}

/// The key a toml error is about: the field named in "unknown field `x`" / "missing field `x`"
/// under the table it sits in, else the dotted key at the error's span.
fn toml_key(text: &str, error: &toml::de::Error) -> (String, Option<usize>) {
    let located = error
        .span()
        .map(|span| navchain_core::toml_text::locate_key(text, span.start));
    let message = error.message();
    if let Some(start) = message.find('`')
        && let Some(len) = message[start + 1..].find('`')
    {
        let field = &message[start + 1..start + 1 + len];
        // An unknown field's span is the field itself; a missing one's is its table.
        return match located {
            Some((key, line)) if key.ends_with(field) => (key, line),
            Some((table, line)) if table != "(top level)" => (format!("{table}.{field}"), line),
            Some((_, line)) => (field.to_string(), line),
            None => (field.to_string(), None),
        };
    }
    located.unwrap_or_else(|| ("(document)".to_string(), None))
}

impl NodeConfig {
    /// Parses a config from TOML text; errors name `path`, the line and the key.
    pub fn parse(path: &Path, text: &str) -> Result<NodeConfig, NodeError> {
        let mut config: NodeConfig = toml::from_str(text).map_err(|e| {
            let (key, line) = toml_key(text, &e);
            NodeError::Config {
                path: path.to_path_buf(),
                line,
                key,
                reason: e.message().replace('\n', " "),
            }
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        for p in [
            &mut config.key_file,
            &mut config.genesis_file,
            &mut config.store_path,
        ] {
            if p.is_relative() {
                *p = base.join(&*p);
            }
        }
        if let Some(api) = &mut config.robot_api
            && let Some(socket) = api.listen.strip_prefix("unixsock-stream/")
            && !socket.starts_with('/')
        {
            api.listen = format!("unixsock-stream/{}", base.join(socket).display());
        }
        config.check(path, text)?;
        Ok(config)
    }

    /// Reads and parses a config file.
    pub fn read(path: &Path) -> Result<NodeConfig, NodeError> {
        let text = read_text(path, "reading the config")?;
        Self::parse(path, &text)
    }

    fn check(&self, path: &Path, text: &str) -> Result<(), NodeError> {
        let bad = |key: &str, reason: String| NodeError::Config {
            path: path.to_path_buf(),
            line: text
                .lines()
                .position(|l| {
                    l.trim_start()
                        .starts_with(key.rsplit('.').next().unwrap_or(key))
                })
                .map(|i| i + 1),
            key: key.to_string(),
            reason,
        };
        let t = &self.timing;
        if !TICK_MS_RANGE.contains(&t.tick_ms) {
            return Err(bad(
                "timing.tick_ms",
                format!("{} is outside {TICK_MS_RANGE:?}", t.tick_ms),
            ));
        }
        if !PERIOD_MS_RANGE.contains(&t.telemetry_ms) {
            return Err(bad(
                "timing.telemetry_ms",
                format!("{} is outside {PERIOD_MS_RANGE:?}", t.telemetry_ms),
            ));
        }
        if let Some(api) = &self.robot_api {
            navchain_net::api::check_local_endpoint("robot_api.listen", &api.listen)
                .map_err(|e| bad("robot_api.listen", e.to_string()))?;
            if let Some(socket) = api.listen.strip_prefix("unixsock-stream/")
                && socket.len() > UNIX_SOCKET_PATH_BYTES_MAX
            {
                return Err(bad(
                    "robot_api.listen",
                    format!(
                        "the socket path is {} bytes, longer than a Unix socket may be ({UNIX_SOCKET_PATH_BYTES_MAX}); use a shorter directory",
                        socket.len()
                    ),
                ));
            }
        }
        if self.ros2.enabled {
            self.ros2
                .check()
                .map_err(|(key, reason)| bad(key, reason))?;
        }
        if let Some(foxglove) = &self.foxglove {
            use std::net::ToSocketAddrs;
            let resolves = foxglove
                .listen
                .to_socket_addrs()
                .is_ok_and(|mut addrs| addrs.next().is_some());
            if !resolves {
                // The `listen` line of the `[foxglove]` table (`[net]` has one too).
                let table = text.lines().position(|l| l.trim() == "[foxglove]");
                let line = table.and_then(|t| {
                    text.lines()
                        .skip(t)
                        .position(|l| l.trim_start().starts_with("listen"))
                        .map(|i| t + i + 1)
                });
                return Err(NodeError::Config {
                    path: path.to_path_buf(),
                    line,
                    key: "foxglove.listen".to_string(),
                    reason: format!(
                        "{:?} is not HOST:PORT (e.g. 127.0.0.1:8765)",
                        foxglove.listen
                    ),
                });
            }
        }
        let a = &self.assist;
        for (key, value) in [
            ("assist.fresh_ticks", a.fresh_ticks),
            ("assist.offer_wait_ticks", a.offer_wait_ticks),
            ("assist.ask_wait_ticks", a.ask_wait_ticks),
            ("assist.ask_refill_ticks", a.ask_refill_ticks),
            ("assist.resubmit_ticks", a.resubmit_ticks),
            ("assist.common_min", u64::from(a.common_min)),
            ("assist.ask_burst", u64::from(a.ask_burst)),
        ] {
            if !ASSIST_TICKS_RANGE.contains(&value) {
                return Err(bad(
                    key,
                    format!("{value} is outside {ASSIST_TICKS_RANGE:?}"),
                ));
            }
        }
        // The transport checks endpoints and limits; report its verdict against this file.
        let probe = self.net_config("team", "r0");
        probe.validate().map_err(|e| bad("net", e.to_string()))?;
        Ok(())
    }

    /// The transport config of this node as robot `robot` of `team`.
    pub fn net_config(&self, team: &str, robot: &str) -> navchain_net::NetConfig {
        let mut net = navchain_net::NetConfig::new(team, robot)
            .listen(self.net.listen.clone())
            .connect(self.net.connect.clone());
        net.mode = self.net.mode;
        net.multicast_scouting = self.net.multicast_scouting;
        net.gossip_scouting = self.net.gossip_scouting;
        net.limits = self.net.limits;
        net
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
key_file = "r0.key"
genesis_file = "genesis.json"
store_path = "r0.redb"

[net]
listen = ["tcp/127.0.0.1:17000"]
connect = ["tcp/127.0.0.1:17001"]

[timing]
tick_ms = 5
"#;

    // A good config parses, with paths made relative to the config's directory.
    #[test]
    fn good_config_parses() {
        let config = NodeConfig::parse(Path::new("/etc/nav/node.toml"), GOOD).unwrap();
        assert_eq!(config.key_file, PathBuf::from("/etc/nav/r0.key"));
        assert_eq!(config.timing.tick_ms, 5);
        assert_eq!(
            config.timing.telemetry_ms,
            TimingSection::default().telemetry_ms
        );
        assert!(!config.net.multicast_scouting);
    }

    // An unknown key is refused with the file, its line and the key's name.
    #[test]
    fn unknown_key_names_file_line_key() {
        let text = GOOD.replace("tick_ms = 5", "tick_ms = 5\ntick_sm = 3");
        let error = NodeConfig::parse(Path::new("node.toml"), &text).unwrap_err();
        let message = error.to_string();
        assert!(
            message.starts_with("config node.toml:12: timing.tick_sm:"),
            "{message}"
        );
        assert!(error.is_input());
    }

    // Bad values (wrong type, out of range, bad endpoint) are refused naming the key.
    #[test]
    fn bad_values_are_named() {
        let text = GOOD.replace("tick_ms = 5", "tick_ms = \"fast\"");
        let message = NodeConfig::parse(Path::new("n.toml"), &text)
            .unwrap_err()
            .to_string();
        assert!(
            message.contains("n.toml:11") && message.contains("tick_ms"),
            "{message}"
        );
        let text = GOOD.replace("tick_ms = 5", "tick_ms = 0");
        let message = NodeConfig::parse(Path::new("n.toml"), &text)
            .unwrap_err()
            .to_string();
        assert!(
            message.contains("timing.tick_ms") && message.contains("outside"),
            "{message}"
        );
        let text = GOOD.replace("tcp/127.0.0.1:17001", "localhost");
        let message = NodeConfig::parse(Path::new("n.toml"), &text)
            .unwrap_err()
            .to_string();
        assert!(
            message.contains("net") && message.contains("localhost"),
            "{message}"
        );
        let text = GOOD.replace("store_path = \"r0.redb\"\n", "");
        let message = NodeConfig::parse(Path::new("n.toml"), &text)
            .unwrap_err()
            .to_string();
        assert!(message.contains("store_path"), "{message}");
    }

    // The robot API endpoint: a relative socket is made relative to the config's folder, and an
    // endpoint another host could reach, or a socket path too long for the kernel, is refused
    // naming the key.
    #[test]
    fn robot_api_endpoints_are_local_only() {
        let text = format!("{GOOD}\n[robot_api]\nlisten = \"unixsock-stream/r0.api.sock\"\n");
        let config = NodeConfig::parse(Path::new("/etc/nav/node.toml"), &text).unwrap();
        assert_eq!(
            config.robot_api.unwrap().listen,
            "unixsock-stream//etc/nav/r0.api.sock"
        );
        let loopback = text.replace("unixsock-stream/r0.api.sock", "tcp/127.0.0.1:7600");
        assert!(NodeConfig::parse(Path::new("n.toml"), &loopback).is_ok());
        for bad in [
            "tcp/0.0.0.0:7600",
            "tcp/10.0.0.7:7600",
            "udp/127.0.0.1:7600",
        ] {
            let text = text.replace("unixsock-stream/r0.api.sock", bad);
            let message = NodeConfig::parse(Path::new("n.toml"), &text)
                .unwrap_err()
                .to_string();
            assert!(
                message.contains("n.toml") && message.contains("robot_api.listen"),
                "{message}"
            );
        }
        let deep = format!("/{}/r0.api.sock", "d".repeat(120));
        let text = text.replace(
            "unixsock-stream/r0.api.sock",
            &format!("unixsock-stream/{deep}"),
        );
        let message = NodeConfig::parse(Path::new("n.toml"), &text)
            .unwrap_err()
            .to_string();
        assert!(message.contains("longer than a Unix socket"), "{message}");
        let bad_assist = format!("{GOOD}\n[assist]\nfresh_ticks = 0\n");
        let message = NodeConfig::parse(Path::new("n.toml"), &bad_assist)
            .unwrap_err()
            .to_string();
        assert!(message.contains("assist.fresh_ticks"), "{message}");
    }

    // A key file roundtrips, and one whose public key does not match its seed is refused.
    #[test]
    fn key_file_roundtrip_and_mismatch() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("k.json");
        let keypair = generate_keypair();
        write_key_file(&path, &keypair).unwrap();
        assert_eq!(read_key_file(&path).unwrap().public(), keypair.public());
        assert!(
            write_key_file(&path, &keypair).is_err(),
            "must not overwrite"
        );
        let other = generate_keypair();
        let text =
            key_file_json(&keypair).replace(&keypair.public().to_hex(), &other.public().to_hex());
        let bad = dir.path().join("bad.json");
        write_new(&bad, text.as_bytes(), 0o600).unwrap();
        let message = read_key_file(&bad).unwrap_err().to_string();
        assert!(
            message.contains("public_key") && message.contains("bad.json"),
            "{message}"
        );
    }

    #[test]
    fn the_section_refuses_what_is_not_local_or_not_ros() {
        Ros2Section::default().check().unwrap();
        let bad = |s: Ros2Section| s.check().unwrap_err().0;
        let s = Ros2Section {
            domain_id: 233,
            ..Ros2Section::default()
        };
        assert_eq!(bad(s), "ros2.domain_id");
        let s = Ros2Section {
            namespace: "r0".into(),
            ..Ros2Section::default()
        };
        assert_eq!(bad(s), "ros2.namespace");
        let s = Ros2Section {
            connect: vec!["tcp/192.168.1.2:7447".into()],
            ..Ros2Section::default()
        };
        assert_eq!(bad(s), "ros2.connect");
        let mut s = Ros2Section::default();
        s.connect.clear();
        assert_eq!(bad(s), "ros2.connect");
    }
}
