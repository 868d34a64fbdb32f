//! A local multi-process testnet on loopback: `navchain testnet`.
//!
//! [`setup`] writes a team into a directory: one key file per robot, the genesis, and one node
//! config per node with explicit tcp endpoints on free loopback ports (multicast scouting off),
//! either straight to each other or, for a run with faults, through a proxy per directed link
//! ([`faultnet`]). [`load::run`] then spawns one `navchain node` process per node, feeds them
//! signed `Observe` and `Assist` transactions from a small simulated world at a set rate
//! ([`world`], [`signer`]), follows the chain ([`follow`]) and sends again what it has not seen
//! final ([`book`]), optionally SIGKILLs and restarts one node or all of them, and injects the
//! network faults of its schedule; it stops every node cleanly and measures from the stores and
//! the node logs: finalized height per node, whether the chains agree, throughput, finality,
//! every accepted transaction final exactly once, finalization after each heal, and the nodes'
//! memory.
//!
//! The world has more robots than nodes: every robot signs transactions, but only the first
//! `nodes` robots hold stake and run a ledger node (the others are zero-stake robots that only
//! submit). The ledger lets a robot's nonce run at most `NONCE_AHEAD_MAX` ahead of the chain, so
//! spreading the load over many authors is what lets one block carry thousands of transactions.
//!
//! [`process`] owns the node processes: a testnet that gets SIGTERM or Ctrl-C stops them all.

pub mod book;
pub mod faultnet;
pub mod follow;
pub mod load;
pub mod process;
pub mod refusals;
pub mod signer;
pub mod world;

use std::path::{Path, PathBuf};

use navchain_core::Stake;
use navchain_ledger::config::LedgerConfig;
use navchain_ledger::crypto::Keypair;
use navchain_ledger::genesis::{Genesis, GenesisRobot};
use navchain_net::Transport;

use crate::error::NodeError;
use crate::files::{self, TeamGenesis};

pub use faultnet::{FaultKind, ProxyLink};
pub use load::{Report, RunOptions, TX_BATCH_DEFAULT, read_chain, run};
pub use process::{
    NodeProcess, Reports, STOP_WAIT_MS, install_stop_handler, park_if_stopping, spawn_node,
    spawn_node_with, stop_requested,
};
pub use world::World;

/// The team name of a testnet.
pub const TESTNET_TEAM: &str = "testnet";
/// Side of the square world, metres (the peer simulator's 200 x 200).
pub const WORLD_SIZE_M: f64 = 200.0;
/// Recognition range, metres (the peer simulator's default).
pub const RANGE_M: f64 = 50.0;
/// Stake of each node robot, whole units.
pub const NODE_STAKE_UNITS: u64 = 100;
/// Share of `Assist` transactions among those fed, percent.
pub const ASSIST_PERCENT: u32 = 20;
/// How long the feeder waits for every node to come online.
pub const ONLINE_WAIT_MS: u64 = 30_000;

/// Most node processes of a load test (each is a process with its own store and keys).
pub const NODES_MAX: usize = 64;
/// Most robots of a load test: each gets a key file, and the world moves each every second.
pub const ROBOTS_MAX: usize = 4_096;
/// Most landmarks of a load test's world: a robot sees up to a fifth of them, and an `Assist`
/// names at most `ASSIST_LANDMARKS_MAX` (1024) common ones.
pub const LANDMARKS_MAX: u32 = 4_096;
/// Most transactions per second a load test offers.
pub const RATE_MAX: u64 = 100_000;
/// Longest load test, seconds.
pub const DURATION_S_MAX: f64 = 86_400.0;
/// Most transactions one run feeds (`rate x duration`): each accepted one is tracked until the
/// end (a few bytes, and its signed bytes while it is not final).
pub const FEED_TXS_MAX: u64 = 50_000_000;

/// How the nodes of a testnet reach each other.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Links {
    /// Each node connects straight to every other's listen port.
    #[default]
    Direct,
    /// Each node connects to every other through a proxy port of the testnet process
    /// ([`faultnet`]), gossip scouting off so that no node learns another's real port.
    Proxied,
}

/// What to set up.
#[derive(Debug, Clone)]
pub struct Setup {
    pub nodes: usize,
    /// Robots in the world (at least `nodes`).
    pub robots: usize,
    pub landmarks: u32,
    pub ledger: LedgerConfig,
    pub tick_ms: u64,
    /// `[timing] propose_eagerly` of every node.
    pub propose_eagerly: bool,
    /// `[assist] common_min` of every node.
    pub assist_common_min: u32,
    pub links: Links,
}

/// The files `setup` wrote.
#[derive(Debug, Clone)]
pub struct Layout {
    pub dir: PathBuf,
    pub genesis: PathBuf,
    /// Key files of every robot, by robot id.
    pub keys: Vec<PathBuf>,
    /// The robot each node runs for, by node index (in `navchain testnet --nodes N`, node `i`
    /// is robot `i`).
    pub nodes: Vec<usize>,
    /// Config, store and log of each node, by node index.
    pub configs: Vec<PathBuf>,
    pub stores: Vec<PathBuf>,
    pub logs: Vec<PathBuf>,
    /// Each node's listen endpoint and port.
    pub endpoints: Vec<String>,
    pub listen_ports: Vec<u16>,
    /// With [`Links::Proxied`], the proxy of every directed link; empty otherwise.
    pub proxies: Vec<ProxyLink>,
    /// Each node's robot API endpoint (a Unix socket beside its config).
    pub api_endpoints: Vec<String>,
}

impl Layout {
    pub fn links(&self) -> Links {
        if self.proxies.is_empty() {
            Links::Direct
        } else {
            Links::Proxied
        }
    }
}

fn io_error(path: &Path, action: &'static str) -> impl Fn(std::io::Error) -> NodeError {
    let path = path.to_path_buf();
    move |source| NodeError::Io {
        path: path.clone(),
        action,
        source,
    }
}

/// Free tcp ports on loopback, chosen by the kernel. They are released before the nodes bind
/// them, so another process could take one in between; on loopback in a test that is rare.
pub fn free_ports(count: usize) -> Result<Vec<u16>, NodeError> {
    let listeners = (0..count)
        .map(|_| std::net::TcpListener::bind("127.0.0.1:0"))
        .collect::<Result<Vec<_>, _>>()
        .map_err(io_error(Path::new("127.0.0.1:0"), "binding a free port"))?;
    listeners
        .iter()
        .map(|l| l.local_addr().map(|a| a.port()))
        .collect::<Result<Vec<_>, _>>()
        .map_err(io_error(Path::new("127.0.0.1:0"), "reading a free port"))
}

/// Writes keys, genesis and node configs into `dir` (which must be empty or absent): `nodes`
/// robots with stake that run a node, and zero-stake robots beyond them that only submit.
pub fn setup(dir: &Path, setup: &Setup) -> Result<Layout, NodeError> {
    let robots = setup.robots.max(setup.nodes);
    let keys: Vec<Keypair> = (0..robots).map(|_| files::generate_keypair()).collect();
    let team = TeamGenesis {
        team: TESTNET_TEAM.to_string(),
        genesis: Genesis {
            robots: keys
                .iter()
                .enumerate()
                .map(|(id, keypair)| GenesisRobot {
                    key: keypair.public(),
                    stake: if id < setup.nodes {
                        Stake::from_units(NODE_STAKE_UNITS)
                    } else {
                        Stake::ZERO
                    },
                })
                .collect(),
            landmark_count: setup.landmarks,
            distinctiveness_bps: Vec::new(),
        },
        ledger: setup.ledger.clone(),
    };
    let nodes: Vec<usize> = (0..setup.nodes).collect();
    let assist = crate::files::AssistSection {
        common_min: setup.assist_common_min.max(1),
        ..crate::files::AssistSection::default()
    };
    let timing = crate::files::TimingSection {
        tick_ms: setup.tick_ms,
        telemetry_ms: TELEMETRY_MS,
        propose_eagerly: setup.propose_eagerly,
    };
    setup_team_linked(dir, &team, &keys, &nodes, &timing, &assist, setup.links)
}

/// Writes a team into `dir` (which must be empty or absent): a key file for every robot of
/// `team` (`keys` in genesis order), the genesis, and a node config for each robot in `nodes`,
/// with explicit tcp endpoints on free loopback ports (multicast scouting off) and a robot API
/// on a Unix socket beside its config.
pub fn setup_team(
    dir: &Path,
    team: &TeamGenesis,
    keys: &[Keypair],
    nodes: &[usize],
    tick_ms: u64,
    assist: &crate::files::AssistSection,
) -> Result<Layout, NodeError> {
    let timing = crate::files::TimingSection {
        tick_ms,
        telemetry_ms: TELEMETRY_MS,
        propose_eagerly: false,
    };
    setup_team_linked(dir, team, keys, nodes, &timing, assist, Links::Direct)
}

/// `[timing] telemetry_ms` of a testnet's nodes.
pub const TELEMETRY_MS: u64 = 500;

/// [`setup_team`] with the nodes linked as `links` says.
pub fn setup_team_linked(
    dir: &Path,
    team: &TeamGenesis,
    keys: &[Keypair],
    nodes: &[usize],
    timing: &crate::files::TimingSection,
    assist: &crate::files::AssistSection,
    links: Links,
) -> Result<Layout, NodeError> {
    std::fs::create_dir_all(dir).map_err(io_error(dir, "creating the testnet directory"))?;
    let entries = std::fs::read_dir(dir).map_err(io_error(dir, "listing the testnet directory"))?;
    if entries.count() > 0 {
        return Err(NodeError::Io {
            path: dir.to_path_buf(),
            action: "preparing the testnet directory",
            source: std::io::Error::other("it is not empty; a testnet never reuses old files"),
        });
    }
    let genesis = dir.join("genesis.json");
    team.validate(&genesis)?;
    let mut key_paths = Vec::with_capacity(keys.len());
    for (id, keypair) in keys.iter().enumerate() {
        let path = dir.join(format!("r{id}.key"));
        files::write_key_file(&path, keypair)?;
        key_paths.push(path);
    }
    files::write_new(&genesis, team.to_json().as_bytes(), 0o644)?;
    let count = nodes.len();
    let proxied = links == Links::Proxied;
    let proxy_count = if proxied {
        count * count.saturating_sub(1)
    } else {
        0
    };
    let ports = free_ports(count + proxy_count)?;
    let (listen_ports, proxy_ports) = ports.split_at(count);
    let endpoints: Vec<String> = listen_ports
        .iter()
        .map(|p| format!("tcp/127.0.0.1:{p}"))
        .collect();
    let proxies: Vec<ProxyLink> = (0..count)
        .flat_map(|from| {
            (0..count)
                .filter(move |to| *to != from)
                .map(move |to| (from, to))
        })
        .zip(proxy_ports)
        .map(|((from, to), &port)| ProxyLink { from, to, port })
        .collect();
    let mut configs = Vec::new();
    let mut stores = Vec::new();
    let mut logs = Vec::new();
    let mut api_endpoints = Vec::new();
    for (slot, &node) in nodes.iter().enumerate() {
        let connect: Vec<String> = if proxied {
            proxies
                .iter()
                .filter(|link| link.from == slot)
                .map(|link| format!("\"tcp/127.0.0.1:{}\"", link.port))
                .collect()
        } else {
            endpoints
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != slot)
                .map(|(_, e)| format!("{e:?}"))
                .collect()
        };
        let text = format!(
            "# navchain testnet node of robot {node}\nkey_file = \"r{node}.key\"\ngenesis_file = \"genesis.json\"\nstore_path = \"r{node}.redb\"\n\n[net]\nmode = \"peer\"\nlisten = [{listen:?}]\nconnect = [{connect}]\nmulticast_scouting = false\ngossip_scouting = {gossip}\n\n[timing]\ntick_ms = {tick_ms}\ntelemetry_ms = {telemetry_ms}\npropose_eagerly = {eager}\n\n[robot_api]\nlisten = \"unixsock-stream/r{node}.api.sock\"\n\n[assist]\ncommon_min = {}\nfresh_ticks = {}\noffer_wait_ticks = {}\nask_wait_ticks = {}\n",
            assist.common_min,
            assist.fresh_ticks,
            assist.offer_wait_ticks,
            assist.ask_wait_ticks,
            listen = endpoints[slot],
            connect = connect.join(", "),
            gossip = !proxied,
            tick_ms = timing.tick_ms,
            telemetry_ms = timing.telemetry_ms,
            eager = timing.propose_eagerly,
        );
        let path = dir.join(format!("r{node}.toml"));
        files::write_new(&path, text.as_bytes(), 0o644)?;
        // Check what we wrote with the parser the node uses.
        let parsed = crate::files::NodeConfig::parse(&path, &text)?;
        api_endpoints.push(parsed.robot_api.map(|api| api.listen).unwrap_or_default());
        configs.push(path);
        stores.push(dir.join(format!("r{node}.redb")));
        logs.push(dir.join(format!("r{node}.log")));
    }
    Ok(Layout {
        dir: dir.to_path_buf(),
        genesis,
        keys: key_paths,
        nodes: nodes.to_vec(),
        configs,
        stores,
        logs,
        endpoints,
        listen_ports: listen_ports.to_vec(),
        proxies,
        api_endpoints,
    })
}

/// Waits (up to `ONLINE_WAIT_MS`) until `nodes` robots of the team have declared their liveliness
/// token.
pub async fn wait_online(transport: &Transport, nodes: usize) {
    let deadline = std::time::Instant::now() + std::time::Duration::from_millis(ONLINE_WAIT_MS);
    while std::time::Instant::now() < deadline {
        if let Ok(alive) = transport.alive_robots().await
            && alive
                .iter()
                .filter(|r| TeamGenesis::robot_id(r).is_some())
                .count()
                >= nodes
        {
            return;
        }
        tokio::time::sleep(std::time::Duration::from_millis(100)).await;
    }
}
