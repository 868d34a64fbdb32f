//! The fault layer of `navchain testnet --faults`: a TCP proxy on every directed link between
//! node processes, run inside the testnet process, and a fault schedule drawn from the seed.
//!
//! With faults on, node `i`'s config connects to node `j` through its own loopback port, where a
//! proxy of this process accepts and forwards to `j`'s listen port (gossip scouting is off, so the
//! nodes never learn each other's real ports and every byte between them crosses a proxy). Zenoh
//! keeps one session per pair of nodes, over whichever of the pair's two links connected first,
//! so faults are set per pair and apply to both of its links, in both directions.
//!
//! Zenoh runs over TCP, so the faults are what a TCP connection can meet on a real network. None
//! of them drops or reorders bytes inside one connection: that would break Zenoh's framing, and
//! TCP never delivers it (it retransmits, and delivers in order or not at all).
//!
//! - **partition**: the pairs across a random cut (one side of 1 to N/2 nodes) stop carrying
//!   bytes: each proxy stops reading and writing, and holds what it has (a blackhole, as when a
//!   route disappears; TCP's retransmissions carry the held bytes when it comes back). New
//!   connections across the cut are accepted and held as well. A partition longer than Zenoh's
//!   lease (10 s) makes Zenoh close the session; the nodes then reconnect after the heal.
//! - **delay**: every pair's bytes wait a drawn latency (per direction, 20 to 250 ms) in the
//!   proxy before they are written on, in order.
//! - **loss**: what packet loss does to a TCP connection once retransmission gives up: random
//!   pairs have their connection closed (both sides, every few hundred ms), and whatever the
//!   proxy held for it is thrown away. The messages in flight on it are lost, and Zenoh
//!   reconnects (retry every 100 ms to 1 s). The nodes must make up for the loss: consensus by
//!   rebroadcast and sync, transactions by the load generator sending them again.
//! - **reorder**: each pair's latency is drawn again every 250 ms (0 to 120 ms per direction),
//!   independently, so a message sent later on a fast pair overtakes one sent earlier on a slow
//!   pair: a vote can arrive before the proposal it votes for, a next-height message before the
//!   last block. Bytes within one connection keep their order.
//!
//! The schedule ([`schedule`]) is a list of [`Episode`]s, each one fault kind for a few seconds
//! followed by a quiet spell, over the feeding window; the run measures, after each episode's
//! heal, how long until every node has finalized a block above the highest height at the heal.

use std::collections::BTreeSet;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{mpsc, watch};
use tokio::time::Instant;

use crate::error::NodeError;

/// The kinds of fault `--faults` takes, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FaultKind {
    Partition,
    Delay,
    Loss,
    Reorder,
}

impl FaultKind {
    pub const ALL: [FaultKind; 4] = [
        FaultKind::Partition,
        FaultKind::Delay,
        FaultKind::Loss,
        FaultKind::Reorder,
    ];

    pub fn name(self) -> &'static str {
        match self {
            FaultKind::Partition => "partition",
            FaultKind::Delay => "delay",
            FaultKind::Loss => "loss",
            FaultKind::Reorder => "reorder",
        }
    }

    /// Parses `--faults`' comma-separated list; the error names the word that is not a kind.
    pub fn parse_list(text: &str) -> Result<Vec<FaultKind>, String> {
        let mut kinds = BTreeSet::new();
        for word in text.split(',').map(str::trim) {
            let kind = FaultKind::ALL
                .into_iter()
                .find(|k| k.name() == word)
                .ok_or_else(|| {
                    let names: Vec<&str> = FaultKind::ALL.iter().map(|k| k.name()).collect();
                    format!(
                        "{word:?} is not a fault; name one or more of {} (comma-separated)",
                        names.join(", ")
                    )
                })?;
            kinds.insert(kind);
        }
        Ok(kinds.into_iter().collect())
    }
}

/// Quiet time at the start of the feeding window, before the first fault, milliseconds.
pub const FAULT_WARMUP_MS: u64 = 2_000;
/// Quiet time kept at the end of the feeding window, after the last heal, milliseconds.
pub const FAULT_TAIL_MS: u64 = 1_000;
/// The length of one episode's slot (its fault, then quiet) that a long run aims at.
pub const FAULT_SLOT_MS_TARGET: u64 = 8_000;
/// The shortest slot: below it a fault has no room to show and heal.
pub const FAULT_SLOT_MS_MIN: u64 = 4_000;
/// A fault lasts this share of its slot, drawn between the two, in percent.
pub const FAULT_SHARE_PERCENT: (u64, u64) = (35, 60);
/// Latency of a delayed pair, per direction, milliseconds.
pub const DELAY_MS: (u64, u64) = (20, 250);
/// Gap between two connection resets under `loss`, milliseconds.
pub const RESET_GAP_MS: (u64, u64) = (200, 800);
/// Under `reorder`, each pair's latency is drawn again this often, milliseconds...
pub const REORDER_REDRAW_MS: u64 = 250;
/// ...between 0 and this, per direction.
pub const REORDER_DELAY_MS_MAX: u64 = 120;
/// Largest chunk a proxy reads at once.
const CHUNK_BYTES_MAX: usize = 64 * 1024;
/// Chunks a proxy holds per direction of a connection (at most 16 MiB) before it stops reading.
const CHUNKS_HELD_MAX: usize = 256;

/// The feeding window a fault schedule needs at least, milliseconds: warm-up, one slot, tail.
pub const FAULT_WINDOW_MS_MIN: u64 = FAULT_WARMUP_MS + FAULT_SLOT_MS_MIN + FAULT_TAIL_MS;

/// A pair of nodes `(a, b)` with `a < b`; direction 0 carries bytes from `a` to `b`.
pub type Pair = (usize, usize);

/// Every pair of `nodes` nodes, in order.
pub fn pairs(nodes: usize) -> Vec<Pair> {
    (0..nodes)
        .flat_map(|a| (a + 1..nodes).map(move |b| (a, b)))
        .collect()
}

/// One change to the links, at `at_ms` after the start of feeding.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Step {
    pub at_ms: u64,
    pub op: Op,
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Op {
    /// These pairs (indices into [`pairs`]) stop carrying bytes.
    Stall(Vec<usize>),
    /// Pair `pair` delays each direction by these milliseconds.
    Delay { pair: usize, delay_ms: [u64; 2] },
    /// Pair `pair`'s connections are closed and what they held thrown away.
    Reset(usize),
    /// Every pair carries bytes again, undelayed: the episode's heal.
    HealAll,
}

/// One fault of the schedule, as reported in testnet.json.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Episode {
    pub kind: FaultKind,
    /// From and to (the heal), milliseconds after the start of feeding.
    pub start_ms: u64,
    pub end_ms: u64,
    /// What it did, in words: the cut, the latencies, the resets.
    pub detail: String,
    /// For a partition: whether one side holds more than 2/3 of the stake (and may finalize).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub quorum_side: Option<bool>,
}

/// The schedule of a run: its episodes and the steps that carry them out, in time order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Schedule {
    pub episodes: Vec<Episode>,
    pub steps: Vec<Step>,
}

fn draw(rng: &mut ChaCha8Rng, (low, high): (u64, u64)) -> u64 {
    rng.gen_range(low..=high.max(low))
}

/// Draws the fault schedule of a run of `nodes` equal-stake nodes fed for `feed_ms`: the window
/// after [`FAULT_WARMUP_MS`] and before [`FAULT_TAIL_MS`] is cut into slots of about
/// [`FAULT_SLOT_MS_TARGET`] (at least one per kind, none shorter than [`FAULT_SLOT_MS_MIN`]);
/// each slot runs one kind (every kind once per round, in an order drawn per round) for 35 to
/// 60% of it, then heals. The same seed gives the same schedule.
pub fn schedule(kinds: &[FaultKind], nodes: usize, feed_ms: u64, seed: u64) -> Schedule {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6661_756c_7473);
    let window_ms = feed_ms.saturating_sub(FAULT_WARMUP_MS + FAULT_TAIL_MS);
    let slots = (window_ms / FAULT_SLOT_MS_TARGET)
        .max(kinds.len() as u64)
        .min(window_ms / FAULT_SLOT_MS_MIN);
    let mut out = Schedule {
        episodes: Vec::new(),
        steps: Vec::new(),
    };
    if kinds.is_empty() || slots == 0 || nodes < 2 {
        return out;
    }
    let slot_ms = window_ms / slots;
    let all_pairs = pairs(nodes);
    let mut order: Vec<FaultKind> = Vec::new();
    for slot in 0..slots {
        if order.is_empty() {
            order = kinds.to_vec();
            order.shuffle(&mut rng);
        }
        let kind = order.remove(0);
        let slot_start = FAULT_WARMUP_MS + slot * slot_ms;
        let share = draw(&mut rng, FAULT_SHARE_PERCENT);
        let length = (slot_ms * share / 100).max(1_000);
        let start = slot_start + draw(&mut rng, (0, slot_ms / 10));
        let end = start + length;
        let (detail, quorum_side) = match kind {
            FaultKind::Partition => {
                let mut shuffled: Vec<usize> = (0..nodes).collect();
                shuffled.shuffle(&mut rng);
                let side_len = rng.gen_range(1..=nodes / 2);
                let side: BTreeSet<usize> = shuffled[..side_len].iter().copied().collect();
                let cut: Vec<usize> = all_pairs
                    .iter()
                    .enumerate()
                    .filter(|(_, (a, b))| side.contains(a) != side.contains(b))
                    .map(|(i, _)| i)
                    .collect();
                out.steps.push(Step {
                    at_ms: start,
                    op: Op::Stall(cut),
                });
                let other: Vec<usize> = (0..nodes).filter(|n| !side.contains(n)).collect();
                // Equal stakes: a side finalizes when it holds more than 2/3 of the nodes.
                let quorum = 3 * (nodes - side_len) > 2 * nodes;
                (
                    format!("cut {:?} | {other:?}", side.iter().collect::<Vec<_>>()),
                    Some(quorum),
                )
            }
            FaultKind::Delay => {
                let mut low = u64::MAX;
                let mut high = 0;
                for pair in 0..all_pairs.len() {
                    let delay_ms = [draw(&mut rng, DELAY_MS), draw(&mut rng, DELAY_MS)];
                    low = low.min(delay_ms[0].min(delay_ms[1]));
                    high = high.max(delay_ms[0].max(delay_ms[1]));
                    out.steps.push(Step {
                        at_ms: start,
                        op: Op::Delay { pair, delay_ms },
                    });
                }
                (format!("every pair delayed {low}..{high} ms"), None)
            }
            FaultKind::Loss => {
                let mut at = start;
                let mut resets = 0;
                while at < end {
                    let pair = rng.gen_range(0..all_pairs.len());
                    out.steps.push(Step {
                        at_ms: at,
                        op: Op::Reset(pair),
                    });
                    resets += 1;
                    at += draw(&mut rng, RESET_GAP_MS);
                }
                (format!("{resets} connection resets"), None)
            }
            FaultKind::Reorder => {
                let mut at = start;
                while at < end {
                    for pair in 0..all_pairs.len() {
                        let delay_ms = [
                            draw(&mut rng, (0, REORDER_DELAY_MS_MAX)),
                            draw(&mut rng, (0, REORDER_DELAY_MS_MAX)),
                        ];
                        out.steps.push(Step {
                            at_ms: at,
                            op: Op::Delay { pair, delay_ms },
                        });
                    }
                    at += REORDER_REDRAW_MS;
                }
                (
                    format!(
                        "every pair's latency redrawn 0..{REORDER_DELAY_MS_MAX} ms every {REORDER_REDRAW_MS} ms"
                    ),
                    None,
                )
            }
        };
        out.steps.push(Step {
            at_ms: end,
            op: Op::HealAll,
        });
        out.episodes.push(Episode {
            kind,
            start_ms: start,
            end_ms: end,
            detail,
            quorum_side,
        });
    }
    out
}

// ------------------------------------------------------------------ the proxies

/// What one pair's links do now.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
struct LinkState {
    stalled: bool,
    /// Per direction (0: from the lower node to the higher).
    delay_ms: [u64; 2],
    /// Bumped by a reset: connections of an older generation close.
    generation: u64,
}

/// One directed link: node `from` reaches node `to` through `127.0.0.1:port`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ProxyLink {
    pub from: usize,
    pub to: usize,
    pub port: u16,
}

/// The proxies of a testnet and the controls of every pair.
pub struct FaultNet {
    pairs: Vec<Pair>,
    controls: Vec<watch::Sender<LinkState>>,
    accepts: Vec<tokio::task::JoinHandle<()>>,
}

impl FaultNet {
    /// Binds a proxy for every link (on the runtime of the caller) forwarding to the nodes'
    /// `listen_ports`. Every link starts healthy.
    pub async fn start(
        nodes: usize,
        links: &[ProxyLink],
        listen_ports: &[u16],
    ) -> Result<FaultNet, NodeError> {
        let pairs = pairs(nodes);
        let controls: Vec<watch::Sender<LinkState>> = pairs
            .iter()
            .map(|_| watch::Sender::new(LinkState::default()))
            .collect();
        let mut accepts = Vec::with_capacity(links.len());
        for link in links {
            let (a, b) = (link.from.min(link.to), link.from.max(link.to));
            let pair = pairs
                .iter()
                .position(|p| *p == (a, b))
                .ok_or_else(|| NodeError::Runtime(format!("no pair for link {link:?}")))?;
            let upstream_port = *listen_ports.get(link.to).ok_or_else(|| {
                NodeError::Runtime(format!("no listen port for node {}", link.to))
            })?;
            let address = SocketAddr::from(([127, 0, 0, 1], link.port));
            let listener = TcpListener::bind(address)
                .await
                .map_err(|source| NodeError::Io {
                    path: address.to_string().into(),
                    action: "binding a fault proxy",
                    source,
                })?;
            // Bytes from the accepting side travel from `from` to `to`.
            let forward = usize::from(link.from > link.to);
            let upstream = SocketAddr::from(([127, 0, 0, 1], upstream_port));
            let control = controls[pair].subscribe();
            accepts.push(tokio::spawn(accept_loop(
                listener, upstream, control, forward,
            )));
        }
        Ok(FaultNet {
            pairs,
            controls,
            accepts,
        })
    }

    pub fn pairs(&self) -> &[Pair] {
        &self.pairs
    }

    /// Carries out one step of a schedule.
    pub fn apply(&self, op: &Op) {
        match op {
            Op::Stall(pairs) => {
                for &pair in pairs {
                    self.modify(pair, |s| s.stalled = true);
                }
            }
            Op::Delay { pair, delay_ms } => self.modify(*pair, |s| s.delay_ms = *delay_ms),
            Op::Reset(pair) => self.modify(*pair, |s| s.generation += 1),
            Op::HealAll => {
                for pair in 0..self.controls.len() {
                    self.modify(pair, |s| {
                        s.stalled = false;
                        s.delay_ms = [0, 0];
                    });
                }
            }
        }
    }

    fn modify(&self, pair: usize, change: impl FnOnce(&mut LinkState)) {
        if let Some(control) = self.controls.get(pair) {
            control.send_modify(change);
        }
    }
}

impl Drop for FaultNet {
    fn drop(&mut self) {
        for accept in &self.accepts {
            accept.abort();
        }
        // Every connection closes with the last sender of its pair's control.
    }
}

async fn accept_loop(
    listener: TcpListener,
    upstream: SocketAddr,
    control: watch::Receiver<LinkState>,
    forward: usize,
) {
    loop {
        let Ok((client, _)) = listener.accept().await else {
            tokio::time::sleep(Duration::from_millis(10)).await;
            continue;
        };
        let control = control.clone();
        tokio::spawn(async move {
            // A node that is down (killed, restarting) refuses: the client sees its connection
            // close and retries, as it would without the proxy.
            let Ok(server) = TcpStream::connect(upstream).await else {
                return;
            };
            let _ = client.set_nodelay(true);
            let _ = server.set_nodelay(true);
            relay(client, server, control, forward).await;
        });
    }
}

/// Relays one connection both ways until either side closes or the pair is reset.
async fn relay(
    client: TcpStream,
    server: TcpStream,
    control: watch::Receiver<LinkState>,
    forward: usize,
) {
    let generation = control.borrow().generation;
    let (client_read, client_write) = client.into_split();
    let (server_read, server_write) = server.into_split();
    let there = pump(
        client_read,
        server_write,
        control.clone(),
        forward,
        generation,
    );
    let back = pump(server_read, client_write, control, 1 - forward, generation);
    tokio::join!(there, back);
}

/// Resolves when the pair's connections of `generation` must close (a reset, or the fault
/// layer going away).
async fn reset(control: &mut watch::Receiver<LinkState>, generation: u64) {
    loop {
        if control.borrow_and_update().generation != generation {
            return;
        }
        if control.changed().await.is_err() {
            return;
        }
    }
}

/// Resolves once the pair carries bytes; false when it was reset first.
async fn carrying(control: &mut watch::Receiver<LinkState>, generation: u64) -> bool {
    loop {
        let state = *control.borrow_and_update();
        if state.generation != generation {
            return false;
        }
        if !state.stalled {
            return true;
        }
        if control.changed().await.is_err() {
            return false;
        }
    }
}

/// One direction of a connection: read, hold for the pair's latency (never reordering), write.
async fn pump(
    mut reader: tokio::net::tcp::OwnedReadHalf,
    mut writer: tokio::net::tcp::OwnedWriteHalf,
    control: watch::Receiver<LinkState>,
    direction: usize,
    generation: u64,
) {
    let (held, mut release) = mpsc::channel::<(Instant, Vec<u8>)>(CHUNKS_HELD_MAX);
    let mut read_control = control.clone();
    let reading = async move {
        let mut last_release = Instant::now();
        let mut buffer = vec![0u8; CHUNK_BYTES_MAX];
        loop {
            if !carrying(&mut read_control, generation).await {
                return;
            }
            tokio::select! {
                read = reader.read(&mut buffer) => match read {
                    Ok(0) | Err(_) => return,
                    Ok(n) => {
                        // The latency in force when the bytes came.
                        let delay_ms = read_control.borrow().delay_ms[direction];
                        // In order: a chunk never leaves before the one read before it.
                        let at = (Instant::now() + Duration::from_millis(delay_ms)).max(last_release);
                        last_release = at;
                        if held.send((at, buffer[..n].to_vec())).await.is_err() {
                            return;
                        }
                    }
                },
                // A stall or a reset came while waiting for bytes: look again.
                changed = read_control.changed() => if changed.is_err() { return },
            }
        }
    };
    let mut write_control = control;
    let writing = async move {
        while let Some((at, chunk)) = release.recv().await {
            tokio::time::sleep_until(at).await;
            if !carrying(&mut write_control, generation).await {
                return;
            }
            let mut reset_control = write_control.clone();
            tokio::select! {
                written = writer.write_all(&chunk) => if written.is_err() { return },
                () = reset(&mut reset_control, generation) => return,
            }
        }
        let _ = writer.shutdown().await;
    };
    // Reading ends on end of stream or a reset; writing then delivers what is held (or stops
    // at the reset), and both halves close.
    tokio::join!(reading, writing);
}

/// Runs `schedule` on `net` from `start`, recording each heal's time as it happens.
pub async fn drive(
    net: Arc<FaultNet>,
    schedule: Schedule,
    start: Instant,
    healed: Arc<Mutex<Vec<u64>>>,
) {
    for step in schedule.steps {
        tokio::time::sleep_until(start + Duration::from_millis(step.at_ms)).await;
        net.apply(&step.op);
        if step.op == Op::HealAll
            && let Ok(mut healed) = healed.lock()
        {
            healed.push(crate::log::unix_ms());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // The list parses every kind, once each, and an unknown word is named with the choices.
    #[test]
    fn fault_lists_parse() {
        assert_eq!(
            FaultKind::parse_list("partition,delay,loss").unwrap(),
            vec![FaultKind::Partition, FaultKind::Delay, FaultKind::Loss]
        );
        assert_eq!(
            FaultKind::parse_list("loss, loss").unwrap(),
            vec![FaultKind::Loss]
        );
        let err = FaultKind::parse_list("partition,jam").unwrap_err();
        assert!(err.contains("\"jam\"") && err.contains("reorder"), "{err}");
    }

    // A schedule is the same for the same seed, runs every kind, keeps its episodes inside the
    // window and apart, and heals each one.
    #[test]
    fn schedules_cover_every_kind_and_heal() {
        let kinds = FaultKind::ALL.to_vec();
        let a = schedule(&kinds, 4, 40_000, 7);
        assert_eq!(a, schedule(&kinds, 4, 40_000, 7));
        assert_ne!(a, schedule(&kinds, 4, 40_000, 8));
        let seen: BTreeSet<FaultKind> = a.episodes.iter().map(|e| e.kind).collect();
        assert_eq!(seen.len(), 4, "{:?}", a.episodes);
        let mut last_end = FAULT_WARMUP_MS;
        for episode in &a.episodes {
            assert!(episode.start_ms >= last_end, "{episode:?} overlaps");
            assert!(episode.end_ms > episode.start_ms);
            last_end = episode.end_ms;
        }
        assert!(last_end <= 40_000 - FAULT_TAIL_MS);
        let heals = a.steps.iter().filter(|s| s.op == Op::HealAll).count();
        assert_eq!(heals, a.episodes.len());
        assert!(a.steps.windows(2).all(|w| w[0].at_ms <= w[1].at_ms));
        // A 15 s run still fits one episode of each of three kinds.
        let short = schedule(&kinds[..3], 4, 15_000, 1);
        assert_eq!(short.episodes.len(), 3, "{:?}", short.episodes);
        // Too short a window: no fault at all, rather than faults with no room to heal.
        assert!(
            schedule(&kinds, 4, FAULT_WINDOW_MS_MIN - 1, 1)
                .episodes
                .is_empty()
        );
    }

    // A partition's cut separates its two sides exactly, and a 2 | 2 cut of four has no quorum.
    #[test]
    fn partitions_cut_between_sides() {
        for seed in 0..50 {
            let s = schedule(&[FaultKind::Partition], 4, 30_000, seed);
            let stalls = s.steps.iter().filter_map(|step| match &step.op {
                Op::Stall(cut) => Some(cut),
                _ => None,
            });
            assert_eq!(stalls.clone().count(), s.episodes.len());
            for (episode, cut) in s.episodes.iter().zip(stalls) {
                let side_len = if cut.len() == 3 { 1 } else { 2 };
                assert!(cut.len() == 3 || cut.len() == 4, "{cut:?}");
                assert_eq!(episode.quorum_side, Some(side_len == 1));
            }
        }
    }

    // Bytes cross a proxy in order, wait out a delay, stop during a stall (held, not lost) and
    // flow again after the heal; a reset closes the connection.
    #[test]
    fn a_proxy_delays_stalls_and_resets() {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .unwrap();
        runtime.block_on(async {
            let server = TcpListener::bind("127.0.0.1:0").await.unwrap();
            let server_port = server.local_addr().unwrap().port();
            let proxy_port = crate::testnet::free_ports(1).unwrap()[0];
            let links = [ProxyLink {
                from: 0,
                to: 1,
                port: proxy_port,
            }];
            let net = FaultNet::start(2, &links, &[0, server_port]).await.unwrap();
            let mut client = TcpStream::connect(("127.0.0.1", proxy_port)).await.unwrap();
            let (mut upstream, _) = server.accept().await.unwrap();
            let mut got = [0u8; 5];
            client.write_all(b"hello").await.unwrap();
            upstream.read_exact(&mut got).await.unwrap();
            assert_eq!(&got, b"hello");
            // Delay: the bytes take at least the delay.
            net.apply(&Op::Delay {
                pair: 0,
                delay_ms: [150, 0],
            });
            let sent = Instant::now();
            client.write_all(b"abcde").await.unwrap();
            upstream.read_exact(&mut got).await.unwrap();
            assert_eq!(&got, b"abcde");
            assert!(sent.elapsed() >= Duration::from_millis(140));
            // Stall: nothing arrives until the heal, then everything, in order.
            net.apply(&Op::Stall(vec![0]));
            client.write_all(b"12345").await.unwrap();
            let early =
                tokio::time::timeout(Duration::from_millis(300), upstream.read_exact(&mut got))
                    .await;
            assert!(early.is_err(), "bytes crossed a stalled link");
            net.apply(&Op::HealAll);
            upstream.read_exact(&mut got).await.unwrap();
            assert_eq!(&got, b"12345");
            // Reset: the connection closes.
            net.apply(&Op::Reset(0));
            let mut rest = Vec::new();
            let closed =
                tokio::time::timeout(Duration::from_secs(2), upstream.read_to_end(&mut rest)).await;
            assert!(matches!(closed, Ok(Ok(0))), "{closed:?}");
        });
    }
}
