//! A local multi-process testnet on loopback: `navchain testnet`.
//!
//! [`setup`] writes a team into a directory: one key file per robot, the genesis, and one node
//! config per node with explicit tcp endpoints on free loopback ports (multicast scouting off).
//! [`run`] then spawns one `navchain node` process per node, feeds them signed `Observe` and
//! `Assist` transactions from a small simulated world at a set rate, optionally SIGKILLs and
//! restarts a random node on the way, stops every node cleanly, and measures from the stores and
//! the node logs: finalized height per node, whether the chains agree, throughput and finality.
//!
//! The world has more robots than nodes: every robot signs transactions, but only the first
//! `nodes` robots hold stake and run a ledger node (the others are zero-stake robots that only
//! submit). The ledger lets a robot's nonce run at most `NONCE_AHEAD_MAX` ahead of the chain, so
//! spreading the load over many authors is what lets one block carry thousands of transactions.

use std::collections::{BTreeMap, HashMap};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use navchain_consensus::{Message, NetMessage};
use navchain_core::{Hash, LandmarkId, Quality, Recognition, RobotId, Stake};
use navchain_ledger::config::LedgerConfig;
use navchain_ledger::crypto::Keypair;
use navchain_ledger::genesis::{Genesis, GenesisRobot};
use navchain_ledger::tx::{Assist, Observe, SignedTx, Transaction, TxBody};
use navchain_net::{NetConfig, Transport};
use navchain_store::Store;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::chain;
use crate::error::NodeError;
use crate::files::{self, TeamGenesis};
use crate::log::{FinalizedLine, parse_finalized_line, unix_ms};

/// The team name of a testnet.
pub const TESTNET_TEAM: &str = "testnet";
/// Side of the square world, metres (the peer simulator's 200 x 200).
pub const WORLD_SIZE_M: f64 = 200.0;
/// Recognition range, metres (the peer simulator's default).
pub const RANGE_M: f64 = 50.0;
/// Stake of each node robot, whole units.
pub const NODE_STAKE_UNITS: u64 = 100;
/// Feeder time slot: transactions are sent in bursts of `rate * SLOT_MS / 1000`.
pub const SLOT_MS: u64 = 10;
/// Share of `Assist` transactions among those fed, percent.
pub const ASSIST_PERCENT: u32 = 20;
/// How long the feeder waits for every node to come online.
pub const ONLINE_WAIT_MS: u64 = 30_000;
/// How long after feeding stops the nodes keep running, to finalize what is in flight.
pub const DRAIN_MS: u64 = 2_000;
/// Most transactions one run feeds (they are all signed before the clock starts).
pub const FEED_TXS_MAX: u64 = 2_000_000;
/// How long a node gets to stop after SIGTERM before it is killed.
pub const STOP_WAIT_MS: u64 = 10_000;

/// What to set up.
#[derive(Debug, Clone)]
pub struct Setup {
    pub nodes: usize,
    /// Robots in the world (at least `nodes`).
    pub robots: usize,
    pub landmarks: u32,
    pub ledger: LedgerConfig,
    pub tick_ms: u64,
    /// `[assist] common_min` of every node.
    pub assist_common_min: u32,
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
    pub endpoints: Vec<String>,
    /// Each node's robot API endpoint (a Unix socket beside its config).
    pub api_endpoints: Vec<String>,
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
    setup_team(dir, &team, &keys, &nodes, setup.tick_ms, &assist)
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
    let ports = free_ports(nodes.len())?;
    let endpoints: Vec<String> = ports.iter().map(|p| format!("tcp/127.0.0.1:{p}")).collect();
    let mut configs = Vec::new();
    let mut stores = Vec::new();
    let mut logs = Vec::new();
    let mut api_endpoints = Vec::new();
    for (slot, &node) in nodes.iter().enumerate() {
        let connect: Vec<String> = endpoints
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != slot)
            .map(|(_, e)| format!("{e:?}"))
            .collect();
        let text = format!(
            "# navchain testnet node of robot {node}\nkey_file = \"r{node}.key\"\ngenesis_file = \"genesis.json\"\nstore_path = \"r{node}.redb\"\n\n[net]\nmode = \"peer\"\nlisten = [{listen:?}]\nconnect = [{connect}]\nmulticast_scouting = false\n\n[timing]\ntick_ms = {tick_ms}\ntelemetry_ms = 500\n\n[robot_api]\nlisten = \"unixsock-stream/r{node}.api.sock\"\n\n[assist]\ncommon_min = {}\nfresh_ticks = {}\noffer_wait_ticks = {}\nask_wait_ticks = {}\n",
            assist.common_min,
            assist.fresh_ticks,
            assist.offer_wait_ticks,
            assist.ask_wait_ticks,
            listen = endpoints[slot],
            connect = connect.join(", "),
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
        api_endpoints,
    })
}

// ------------------------------------------------------------------ processes

/// One node process, its log being copied to a file and parsed for finalized heights.
pub struct NodeProcess {
    pub index: usize,
    child: Child,
    reader: Option<std::thread::JoinHandle<()>>,
}

/// Finalized blocks reported by each node (height -> first report), shared with log readers.
pub type Reports = Arc<Mutex<Vec<BTreeMap<u64, FinalizedLine>>>>;

/// Starts `navchain node --config <config>` for node `index`, appending its stdout to `log`
/// (and stderr to `log` + `.err`), recording its `finalized` lines into `reports`.
pub fn spawn_node(
    exe: &Path,
    index: usize,
    config: &Path,
    log: &Path,
    reports: &Reports,
) -> Result<NodeProcess, NodeError> {
    spawn_node_with(exe, index, config, log, reports, &[])
}

/// [`spawn_node`] with more arguments for `navchain node` (`--byzantine NAME`).
pub fn spawn_node_with(
    exe: &Path,
    index: usize,
    config: &Path,
    log: &Path,
    reports: &Reports,
    args: &[&str],
) -> Result<NodeProcess, NodeError> {
    let open_append = |path: &Path| {
        std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(io_error(path, "opening a node log"))
    };
    let mut log_file = open_append(log)?;
    let err_path = log.with_extension("err");
    let err_file = open_append(&err_path)?;
    let mut child = Command::new(exe)
        .arg("node")
        .arg("--config")
        .arg(config)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::from(err_file))
        .spawn()
        .map_err(io_error(exe, "starting a node process"))?;
    let stdout = child.stdout.take();
    let reports = Arc::clone(reports);
    let reader = std::thread::spawn(move || {
        let Some(stdout) = stdout else { return };
        for line in BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            let _ = writeln!(log_file, "{line}");
            if let Some(report) = parse_finalized_line(&line)
                && let Ok(mut reports) = reports.lock()
                && let Some(node) = reports.get_mut(index)
            {
                node.entry(report.height).or_insert(report);
            }
        }
    });
    Ok(NodeProcess {
        index,
        child,
        reader: Some(reader),
    })
}

impl NodeProcess {
    /// SIGKILL, then wait for the process and its log reader.
    pub fn kill(mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        if let Some(reader) = self.reader.take() {
            let _ = reader.join();
        }
    }

    /// SIGTERM (a clean shutdown), then SIGKILL if it has not exited within `STOP_WAIT_MS`.
    /// Returns whether it exited cleanly with status 0.
    pub fn stop(mut self) -> bool {
        let pid = self.child.id().to_string();
        let _ = Command::new("kill").arg("-TERM").arg(&pid).status();
        let deadline = Instant::now() + Duration::from_millis(STOP_WAIT_MS);
        let mut clean = false;
        loop {
            match self.child.try_wait() {
                Ok(Some(status)) => {
                    clean = status.success();
                    break;
                }
                Ok(None) if Instant::now() < deadline => {
                    std::thread::sleep(Duration::from_millis(20))
                }
                _ => {
                    let _ = self.child.kill();
                    let _ = self.child.wait();
                    break;
                }
            }
        }
        if let Some(reader) = self.reader.take() {
            let _ = reader.join();
        }
        clean
    }

    /// True while the process runs.
    pub fn running(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }
}

// ------------------------------------------------------------------ the world

/// A small world: robots walking at random among fixed landmarks, seeing those within range.
pub struct World {
    rng: ChaCha8Rng,
    robots: Vec<(f64, f64)>,
    landmarks: Vec<(f64, f64)>,
    keys: Vec<Keypair>,
    nonces: Vec<u64>,
    next_author: usize,
    tick: u64,
}

impl World {
    pub fn new(seed: u64, keys: Vec<Keypair>, landmarks: u32) -> World {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let point = |rng: &mut ChaCha8Rng| {
            (
                rng.gen_range(0.0..WORLD_SIZE_M),
                rng.gen_range(0.0..WORLD_SIZE_M),
            )
        };
        let robots = (0..keys.len()).map(|_| point(&mut rng)).collect();
        let landmarks = (0..landmarks).map(|_| point(&mut rng)).collect();
        let nonces = vec![0; keys.len()];
        World {
            rng,
            robots,
            landmarks,
            keys,
            nonces,
            next_author: 0,
            tick: 0,
        }
    }

    /// Moves every robot a step (a random walk, kept inside the world).
    pub fn step(&mut self) {
        self.tick += 1;
        for robot in &mut self.robots {
            let dx = self.rng.gen_range(-2.0..2.0);
            let dy = self.rng.gen_range(-2.0..2.0);
            robot.0 = (robot.0 + dx).clamp(0.0, WORLD_SIZE_M);
            robot.1 = (robot.1 + dy).clamp(0.0, WORLD_SIZE_M);
        }
    }

    /// Landmarks robot `i` recognizes, sorted, with quality falling off with distance.
    fn recognitions(&self, i: usize) -> Vec<Recognition> {
        let (x, y) = self.robots[i];
        self.landmarks
            .iter()
            .enumerate()
            .filter_map(|(k, (lx, ly))| {
                let distance = ((lx - x).powi(2) + (ly - y).powi(2)).sqrt();
                if distance > RANGE_M {
                    return None;
                }
                let quality = Quality::from_f64((1.0 - distance / RANGE_M).clamp(0.05, 1.0))?;
                Some(Recognition::new(
                    LandmarkId(u32::try_from(k).ok()?),
                    quality,
                ))
            })
            .collect()
    }

    /// An `Observe` of robot `author`'s recognitions now, signed with its next nonce.
    pub fn observe_tx(&mut self, author: usize) -> Option<SignedTx> {
        let key = self.keys.get(author)?;
        let nonce = self.nonces[author];
        self.nonces[author] += 1;
        let tx = Transaction {
            nonce,
            body: TxBody::Observe(Observe {
                robot: RobotId(u32::try_from(author).ok()?),
                tick: self.tick,
                recognitions: self.recognitions(author),
            }),
        };
        Some(tx.sign(key, None))
    }

    /// The next transaction, signed: authors in turn, so every author's nonces stay close to the
    /// chain's; an `Assist` when the author shares a landmark with a random teammate, else an
    /// `Observe`. Returns the author, its nonce and the transaction.
    pub fn next_tx(&mut self) -> (u32, u64, SignedTx) {
        let author = self.next_author;
        self.next_author = (self.next_author + 1) % self.keys.len();
        let nonce = self.nonces[author];
        self.nonces[author] += 1;
        let author_id = u32::try_from(author).unwrap_or(u32::MAX);
        let mine = self.recognitions(author);
        if self.keys.len() > 1 && self.rng.gen_range(0..100) < ASSIST_PERCENT {
            let mut helped = self.rng.gen_range(0..self.keys.len() - 1);
            if helped >= author {
                helped += 1;
            }
            let theirs = self.recognitions(helped);
            let common: Vec<LandmarkId> = mine
                .iter()
                .filter(|r| theirs.iter().any(|t| t.landmark == r.landmark))
                .map(|r| r.landmark)
                .collect();
            if !common.is_empty() {
                let tx = Transaction {
                    nonce,
                    body: TxBody::Assist(Assist {
                        helper: RobotId(author_id),
                        helped: RobotId(u32::try_from(helped).unwrap_or(u32::MAX)),
                        landmarks: common,
                        tick: self.tick,
                    }),
                };
                let signed = tx.sign(&self.keys[author], Some(&self.keys[helped]));
                return (author_id, nonce, signed);
            }
        }
        let tx = Transaction {
            nonce,
            body: TxBody::Observe(Observe {
                robot: RobotId(author_id),
                tick: self.tick,
                recognitions: mine,
            }),
        };
        (author_id, nonce, tx.sign(&self.keys[author], None))
    }
}

// ------------------------------------------------------------------ run

/// What to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub exe: PathBuf,
    pub duration: Duration,
    pub rate_tx_per_s: u64,
    pub kill_every: Option<Duration>,
    /// Kill this node every time instead of a random one.
    pub kill_node: Option<usize>,
    pub seed: u64,
}

/// The measured outcome, as written to `testnet.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub nodes: usize,
    pub robots: usize,
    pub finalized_height: Vec<u64>,
    pub chains_agree: bool,
    pub tx_per_s: f64,
    pub finality_ms_p50: Option<u64>,
    pub finality_ms_p99: Option<u64>,
    pub duration_s: f64,
    pub rate_tx_per_s: u64,
    pub txs_submitted: u64,
    pub txs_committed: u64,
    pub blocks: u64,
    pub kills: u64,
    pub clean_stops: usize,
}

/// Runs the testnet laid out in `layout` and measures it.
pub fn run(layout: &Layout, options: &RunOptions) -> Result<Report, NodeError> {
    let team = TeamGenesis::read(&layout.genesis)?;
    let keys: Vec<Keypair> = layout
        .keys
        .iter()
        .map(|k| files::read_key_file(k))
        .collect::<Result<_, _>>()?;
    let nodes = layout.configs.len();
    let reports: Reports = Arc::new(Mutex::new(vec![BTreeMap::new(); nodes]));
    let mut processes: Vec<Option<NodeProcess>> = Vec::with_capacity(nodes);
    for i in 0..nodes {
        processes.push(Some(spawn_node(
            &options.exe,
            i,
            &layout.configs[i],
            &layout.logs[i],
            &reports,
        )?));
    }
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| NodeError::Runtime(e.to_string()))?;
    let feeder_config = NetConfig::new(&team.team, "feeder").connect(layout.endpoints.clone());
    let transport = runtime.block_on(Transport::open(feeder_config))?;
    runtime.block_on(wait_online(&transport, nodes));
    let mut world = World::new(options.seed, keys, team.genesis.landmark_count);
    let team_hash = team.hash();
    // Every transaction of the run is generated, signed and encoded before the clock starts,
    // so that the feeder's signing (each robot's own cost, not the ledger's) does not compete
    // with the nodes for the CPU while throughput and finality are measured. The world moves
    // one step per second of feeding, as if the robots signed on the way.
    let total = (options.rate_tx_per_s as u128 * options.duration.as_millis() / 1000)
        .min(u128::from(FEED_TXS_MAX)) as u64;
    let mut feed: Vec<((u32, u64), Vec<u8>)> = Vec::with_capacity(total as usize);
    for index in 0..total {
        if index > 0 && index.is_multiple_of(options.rate_tx_per_s.max(1)) {
            world.step();
        }
        let (author, nonce, tx) = world.next_tx();
        let envelope = NetMessage {
            team: team_hash,
            message: Message::Tx(tx),
        };
        if let Ok(bytes) = envelope.encode() {
            feed.push(((author, nonce), bytes));
        }
    }
    let mut submitted: HashMap<(u32, u64), u64> = HashMap::with_capacity(feed.len());
    let mut kill_rng = ChaCha8Rng::seed_from_u64(options.seed ^ 0x6b696c6c);
    let mut kills = 0u64;
    let start = Instant::now();
    let start_ms = unix_ms();
    let mut next_kill = options.kill_every.map(|every| start + every);
    let mut sent = 0usize;
    let mut slot = 0u64;
    while start.elapsed() < options.duration {
        slot += 1;
        let due = (options.rate_tx_per_s.saturating_mul(slot * SLOT_MS) / 1000) as usize;
        let due = due.min(feed.len());
        let now_ms = unix_ms();
        runtime.block_on(async {
            for (key, bytes) in &mut feed[sent.min(due)..due] {
                submitted.insert(*key, now_ms);
                let _ = transport.publish_tx(std::mem::take(bytes)).await;
            }
        });
        sent = sent.max(due);
        if let (Some(at), Some(every)) = (next_kill, options.kill_every)
            && Instant::now() >= at
        {
            let victim = options
                .kill_node
                .unwrap_or_else(|| kill_rng.gen_range(0..nodes));
            if let Some(process) = processes[victim].take() {
                process.kill();
                kills += 1;
            }
            processes[victim] = Some(spawn_node(
                &options.exe,
                victim,
                &layout.configs[victim],
                &layout.logs[victim],
                &reports,
            )?);
            // Jitter the next kill so kills land at every point of a block's write.
            let jitter_ms = kill_rng.gen_range(0..=every.as_millis() as u64 / 2);
            next_kill = Some(Instant::now() + every / 2 + Duration::from_millis(jitter_ms));
        }
        let slot_end = start + Duration::from_millis(slot * SLOT_MS);
        if let Some(wait) = slot_end.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
    }
    let feed_end_ms = unix_ms();
    std::thread::sleep(Duration::from_millis(DRAIN_MS));
    let _ = runtime.block_on(transport.close());
    let clean_stops = processes
        .into_iter()
        .flatten()
        .map(NodeProcess::stop)
        .filter(|clean| *clean)
        .count();
    let reports = reports.lock().map(|r| r.clone()).unwrap_or_default();
    measure(
        layout,
        &reports,
        &submitted,
        MeasureWindow {
            start_ms,
            feed_end_ms,
        },
        options,
        kills,
        clean_stops,
    )
}

/// Waits (up to `ONLINE_WAIT_MS`) until `nodes` robots of the team have declared their liveliness
/// token.
pub async fn wait_online(transport: &Transport, nodes: usize) {
    let deadline = Instant::now() + Duration::from_millis(ONLINE_WAIT_MS);
    while Instant::now() < deadline {
        if let Ok(alive) = transport.alive_robots().await
            && alive
                .iter()
                .filter(|r| TeamGenesis::robot_id(r).is_some())
                .count()
                >= nodes
        {
            return;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

struct MeasureWindow {
    start_ms: u64,
    feed_end_ms: u64,
}

/// The chain of one store: (hash, block's transactions as (author, nonce)) by height.
type ChainView = Vec<(Hash, Vec<(u32, u64)>)>;

/// Reads a node's whole chain from its store (verifying it on open).
pub fn read_chain(path: &Path) -> Result<ChainView, NodeError> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let store = Store::open(path)?;
    let mut chain = Vec::new();
    for height in 1..=store.tip().height {
        let Some(certified) = chain::read_certified(&store, height)? else {
            break;
        };
        let txs = certified
            .block
            .txs
            .iter()
            .map(|stx| (stx.tx.author().0, stx.tx.nonce))
            .collect();
        chain.push((certified.block.hash(), txs));
    }
    Ok(chain)
}

fn percentile(sorted: &[u64], p: f64) -> Option<u64> {
    if sorted.is_empty() {
        return None;
    }
    let rank = ((p / 100.0) * (sorted.len() - 1) as f64).round() as usize;
    sorted.get(rank.min(sorted.len() - 1)).copied()
}

fn measure(
    layout: &Layout,
    reports: &[BTreeMap<u64, FinalizedLine>],
    submitted: &HashMap<(u32, u64), u64>,
    window: MeasureWindow,
    options: &RunOptions,
    kills: u64,
    clean_stops: usize,
) -> Result<Report, NodeError> {
    let chains = layout
        .stores
        .iter()
        .map(|s| read_chain(s))
        .collect::<Result<Vec<_>, _>>()?;
    let longest = chains
        .iter()
        .max_by_key(|c| c.len())
        .cloned()
        .unwrap_or_default();
    let chains_agree = chains
        .iter()
        .all(|chain| chain.iter().zip(&longest).all(|((a, _), (b, _))| a == b));
    let mut latencies = Vec::new();
    let mut committed = 0u64;
    let mut last_final_ms = window.start_ms;
    for (index, (_, txs)) in longest.iter().enumerate() {
        let height = index as u64 + 1;
        committed += txs.len() as u64;
        for node in reports {
            let Some(report) = node.get(&height) else {
                continue;
            };
            last_final_ms = last_final_ms.max(report.unix_ms);
            for key in txs {
                if let Some(sent) = submitted.get(key) {
                    latencies.push(report.unix_ms.saturating_sub(*sent));
                }
            }
        }
    }
    latencies.sort_unstable();
    let end_ms = last_final_ms.max(window.feed_end_ms);
    let duration_s = (end_ms.saturating_sub(window.start_ms)) as f64 / 1000.0;
    // Throughput over the feeding window: what the chain took in while load was offered.
    let feed_s = (window.feed_end_ms.saturating_sub(window.start_ms)).max(1) as f64 / 1000.0;
    let committed_in_window: u64 = longest
        .iter()
        .enumerate()
        .filter(|(i, _)| {
            reports
                .iter()
                .filter_map(|r| r.get(&(*i as u64 + 1)))
                .map(|r| r.unix_ms)
                .min()
                .is_some_and(|t| t <= window.feed_end_ms)
        })
        .map(|(_, (_, txs))| txs.len() as u64)
        .sum();
    Ok(Report {
        nodes: layout.configs.len(),
        robots: layout.keys.len(),
        finalized_height: chains.iter().map(|c| c.len() as u64).collect(),
        chains_agree,
        tx_per_s: committed_in_window as f64 / feed_s,
        finality_ms_p50: percentile(&latencies, 50.0),
        finality_ms_p99: percentile(&latencies, 99.0),
        duration_s,
        rate_tx_per_s: options.rate_tx_per_s,
        txs_submitted: submitted.len() as u64,
        txs_committed: committed,
        blocks: longest.len() as u64,
        kills,
        clean_stops,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use navchain_ledger::codec::Encode;

    // The world's transactions are valid on a fresh chain: signatures, nonces and ranges.
    #[test]
    fn world_transactions_apply() {
        let keys: Vec<Keypair> = (0..6u8).map(|i| Keypair::from_seed([i + 1; 32])).collect();
        let genesis = Genesis {
            robots: keys
                .iter()
                .map(|k| GenesisRobot {
                    key: k.public(),
                    stake: Stake::from_units(10),
                })
                .collect(),
            landmark_count: 40,
            distinctiveness_bps: Vec::new(),
        };
        let config = LedgerConfig::default();
        let state = navchain_ledger::state::State::genesis(&genesis, &config).unwrap();
        let mut world = World::new(7, keys, 40);
        let txs: Vec<SignedTx> = (0..60).map(|_| world.next_tx().2).collect();
        assert!(txs.iter().any(|t| matches!(t.tx.body, TxBody::Assist(_))));
        // Every signature holds, and every transaction applies in order.
        let verified: Vec<_> = state
            .keys()
            .verify_all(txs.clone())
            .into_iter()
            .map(Result::unwrap)
            .collect();
        let block = state.propose_block(0, RobotId(0), 1, verified);
        assert_eq!(
            block.txs.len(),
            txs.len(),
            "every world transaction must be valid"
        );
        let _ = Encode::to_bytes(block.get());
    }

    // Percentiles pick the nearest rank and are None on no data.
    #[test]
    fn percentiles() {
        let data: Vec<u64> = (1..=100).collect();
        assert_eq!(percentile(&data, 50.0), Some(51));
        assert_eq!(percentile(&data, 99.0), Some(99));
        assert_eq!(percentile(&[], 50.0), None);
    }
}
