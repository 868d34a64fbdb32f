//! The host: runs the ledger's consensus engine with a real clock, real timers, the store and the
//! Zenoh transport. The engine is pure (`handle(Input) -> Vec<Effect>`); everything here carries
//! inputs in and effects out.
//!
//! Loop (one task owns the engine; the transport's receive threads decode and bound messages):
//! - consensus messages from peers -> `Input::Verified` for proposals and votes (their
//!   signatures were checked on the receive thread), `Input::Message` for the rest;
//! - transactions, drained in bursts of up to `TX_DRAIN_MAX` whose signatures are checked with
//!   one ed25519 batch -> `Input::Verified` (a burst that fails goes in as `Input::Message`,
//!   one by one, so the engine names and drops the bad ones). The mempool thus holds only
//!   verified transactions, and a block's transactions that came through it are not verified
//!   again (`LedgerApp::validate`);
//! - every `tick_ms` -> `Input::Tick(unix_ms / tick_ms)` (logical time from the wall clock, so
//!   block timestamps mean the same on every node and after a restart);
//! - timers the engine set -> `Input::Timeout` when due;
//! - every `sync_ms`, when a peer's telemetry shows it is ahead, a sync query for the missing
//!   heights -> `Input::Message(SyncResponse)`;
//! - every `telemetry_ms`, a telemetry sample.
//!
//! Effects: `Persist` is written to the store (one atomic transaction) before anything else is
//! done, and only then is `Finalized` logged as `finalized height=.. hash=..`; a node therefore
//! never reports a block final that is not on disk. A failed store write stops the node.
//!
//! Restart safety: before this node sends its first proposal or vote of a height, it records the
//! height in the store (`put_consensus`). A node that restarts at a height it had voted at
//! abstains from proposing and voting for that whole height (its earlier votes are lost with the
//! process, so a new vote could contradict one of them and be slashed as an equivocation). It
//! resumes at the next height.

use std::collections::{BTreeMap, HashMap};
use std::io::Write;
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use navchain_ledger::codec::from_bytes;
use navchain_ledger::consensus::engine::{ConsensusConfig, Effect, Engine, Input, Timer};
use navchain_ledger::consensus::ledger_app::LedgerApp;
use navchain_ledger::crypto::{Hash, Keypair};
use navchain_ledger::error::LedgerError;
use navchain_ledger::messages::{
    CertifiedBlock, MAX_SYNC_BLOCKS, Message, NetMessage, RobotId, SyncResponse,
};
use navchain_ledger::state::State;
use navchain_net::{HeightRange, LandmarkSeen, Reject, Telemetry, Transport};
use navchain_store::Store;
use tokio::sync::mpsc;

use crate::chain;
use crate::error::NodeError;
use crate::files::{NodeConfig, TeamGenesis, read_key_file};

/// Most transactions taken from the inbound queue before the loop looks at its other inputs.
pub const TX_DRAIN_MAX: usize = 1_024;
/// Most timers the engine may have pending; older ones are dropped first (they are stale).
pub const TIMERS_MAX: usize = 4_096;
/// Sync results waiting for the engine.
pub const SYNC_QUEUE_CAPACITY: usize = 4;
/// Milliseconds every round timeout grows per 1000 transactions of the block at stake: about
/// the time to check such a block when some of its transactions must be batch-verified (a block
/// of transactions that came through the mempool is cheaper). Without it, blocks that take
/// longer to check than the longest timeout (`timeout_max_ticks`) stall the chain in round
/// changes. Debug builds check about ten times slower.
pub const BLOCK_WORK_MS_PER_1000_TXS: u64 = if cfg!(debug_assertions) { 600 } else { 60 };
/// Sync queries are sent at startup for this many sync periods, before peer heights are known.
pub const STARTUP_SYNC_PERIODS: u32 = 6;

/// Milliseconds since the Unix epoch.
pub fn unix_ms() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| u64::try_from(d.as_millis()).unwrap_or(u64::MAX))
        .unwrap_or(0)
}

/// One line on stdout, flushed. A closed stdout (the parent went away) is not an error.
pub fn log_line(line: &str) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{line}");
    let _ = out.flush();
}

/// The log line of a finalized block. `navchain testnet` and the process tests parse it.
pub fn finalized_line(height: u64, hash: &Hash, txs: usize, round: u32, at_ms: u64) -> String {
    format!("finalized height={height} hash={hash} txs={txs} round={round} unix_ms={at_ms}")
}

/// The log line of the transport's counters, `net {json}`; the process tests parse it.
pub fn stats_line(stats: &navchain_net::NetStats) -> String {
    format!("net {}", serde_json::to_string(stats).unwrap_or_default())
}

/// A `finalized ...` log line, parsed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FinalizedLine {
    pub height: u64,
    pub hash: String,
    pub txs: usize,
    pub unix_ms: u64,
}

/// Parses a line written by [`finalized_line`]; `None` for any other line.
pub fn parse_finalized_line(line: &str) -> Option<FinalizedLine> {
    let rest = line.strip_prefix("finalized ")?;
    let mut fields: HashMap<&str, &str> = HashMap::new();
    for pair in rest.split_whitespace() {
        let (key, value) = pair.split_once('=')?;
        fields.insert(key, value);
    }
    Some(FinalizedLine {
        height: fields.get("height")?.parse().ok()?,
        hash: fields.get("hash")?.to_string(),
        txs: fields.get("txs")?.parse().ok()?,
        unix_ms: fields.get("unix_ms")?.parse().ok()?,
    })
}

/// Reads the config, key, genesis and store, and runs the node until Ctrl-C or SIGTERM.
pub fn run(config_path: &Path) -> Result<(), NodeError> {
    let config = NodeConfig::read(config_path)?;
    let keypair = read_key_file(&config.key_file)?;
    let team = TeamGenesis::read(&config.genesis_file)?;
    let me = team
        .genesis
        .robots
        .iter()
        .position(|robot| robot.key == keypair.public())
        .ok_or_else(|| NodeError::NotInGenesis {
            public_key: keypair.public().to_hex(),
            key_path: config.key_file.clone(),
            genesis_path: config.genesis_file.clone(),
        })?;
    let me = RobotId::try_from(me).unwrap_or(RobotId::MAX);
    let (store, state, snapshot) = chain::restore_from_snapshot(&config.store_path, &team)?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| NodeError::Runtime(e.to_string()))?;
    runtime.block_on(serve(config, team, keypair, me, store, state, snapshot))
}

/// Decodes a consensus message, checking what can be checked without the engine: the envelope
/// (version, team, kind, size bound) and, for proposals and votes, the author's signature
/// against the genesis keys (robots never change keys).
fn decode_consensus(
    bytes: &[u8],
    team: &Hash,
    keys: &[navchain_ledger::crypto::PublicKey],
) -> Result<Message, Reject> {
    let message = NetMessage::decode(bytes, team).map_err(reject_of)?.message;
    let key_of = |robot: RobotId| keys.get(robot as usize).ok_or(Reject::Malformed);
    match &message {
        Message::Proposal(signed) => signed
            .verify(key_of(signed.proposal.proposer)?)
            .map_err(|_| Reject::BadSignature)?,
        Message::Vote(signed) => signed
            .verify(key_of(signed.vote.voter)?)
            .map_err(|_| Reject::BadSignature)?,
        Message::Tx(_) => return Err(Reject::Malformed),
        _ => {}
    }
    Ok(message)
}

/// Decodes a transaction message (an envelope holding `Message::Tx`). Signatures are checked by
/// the ledger when the transaction enters the mempool.
fn decode_tx(bytes: &[u8], team: &Hash) -> Result<Message, Reject> {
    match NetMessage::decode(bytes, team).map_err(reject_of)?.message {
        message @ Message::Tx(_) => Ok(message),
        _ => Err(Reject::Malformed),
    }
}

fn reject_of(error: LedgerError) -> Reject {
    match error {
        LedgerError::WrongTeam { .. } => Reject::WrongTeam,
        LedgerError::BadSignature { .. } | LedgerError::BatchVerifyFailed { .. } => {
            Reject::BadSignature
        }
        _ => Reject::Malformed,
    }
}

/// The engine's timers, by deadline.
#[derive(Default)]
struct Timers {
    pending: BTreeMap<(u64, u64), Timer>,
    next_seq: u64,
}

impl Timers {
    fn set(&mut self, timer: Timer, at_ms: u64) {
        if self.pending.len() >= TIMERS_MAX {
            self.pending.pop_first();
        }
        self.pending.insert((at_ms, self.next_seq), timer);
        self.next_seq = self.next_seq.wrapping_add(1);
    }

    fn next_deadline(&self) -> Option<u64> {
        self.pending.first_key_value().map(|((at, _), _)| *at)
    }

    fn pop_due(&mut self, now_ms: u64) -> Option<Timer> {
        let ((at, _), _) = self.pending.first_key_value()?;
        if *at > now_ms {
            return None;
        }
        self.pending.pop_first().map(|(_, timer)| timer)
    }
}

struct Host {
    team: TeamGenesis,
    team_hash: Hash,
    me: RobotId,
    tick_ms: u64,
    engine: Engine<LedgerApp>,
    store: Arc<Mutex<Store>>,
    transport: Arc<Transport>,
    timers: Timers,
    /// Highest height this node has proposed or voted at (from the store on start).
    voted_height: u64,
    /// The height this node sits out after a restart (it had voted there before).
    abstain_height: Option<u64>,
    peer_heights: BTreeMap<String, u64>,
    sync_in_flight: bool,
    sync_periods: u32,
    finalized_count: u64,
}

async fn serve(
    config: NodeConfig,
    team: TeamGenesis,
    keypair: Keypair,
    me: RobotId,
    store: Store,
    state: State,
    snapshot: Option<u64>,
) -> Result<(), NodeError> {
    let team_hash = team.hash();
    let robot = TeamGenesis::robot_name(me);
    let transport = Arc::new(Transport::open(config.net_config(&team.team, &robot)).await?);
    let keys: Vec<_> = team.genesis.robots.iter().map(|r| r.key).collect();
    let mut consensus_in = transport
        .subscribe_consensus(move |bytes: &[u8]| decode_consensus(bytes, &team_hash, &keys))
        .await?;
    let mut tx_in = transport
        .subscribe_tx(move |bytes: &[u8]| decode_tx(bytes, &team_hash))
        .await?;
    let mut telemetry_in = transport.subscribe_telemetry().await?;
    let tip = store.tip().height;
    let voted_height = store
        .consensus()?
        .and_then(|bytes| bytes.try_into().ok().map(u64::from_le_bytes))
        .unwrap_or(0);
    let store = Arc::new(Mutex::new(store));
    let _sync_server = transport
        .serve_sync(sync_handler(Arc::clone(&store)))
        .await?;
    transport.declare_alive().await?;

    let tick_ms = config.timing.tick_ms;
    let consensus_config = ConsensusConfig {
        timeout_per_1000_txs_ticks: BLOCK_WORK_MS_PER_1000_TXS.div_ceil(tick_ms.max(1)),
        ..ConsensusConfig::default()
    }
    .with_cadence(&team.ledger);
    let engine = Engine::new(LedgerApp::new(state), keypair, me, consensus_config);
    let mut host = Host {
        team,
        team_hash,
        me,
        tick_ms,
        engine,
        store,
        transport: Arc::clone(&transport),
        timers: Timers::default(),
        voted_height,
        abstain_height: (voted_height == tip + 1).then_some(voted_height),
        peer_heights: BTreeMap::new(),
        sync_in_flight: false,
        sync_periods: 0,
        finalized_count: 0,
    };
    log_line(&format!(
        "started robot={robot} height={tip} store={} abstain={} snapshot={}",
        config.store_path.display(),
        host.abstain_height
            .map_or("none".to_string(), |h| h.to_string()),
        snapshot.map_or("none".to_string(), |h| h.to_string())
    ));
    let effects = host.engine.start(unix_ms() / tick_ms);
    host.apply(effects).await?;

    let (sync_send, mut sync_recv) = mpsc::channel::<Vec<CertifiedBlock>>(SYNC_QUEUE_CAPACITY);
    let mut tick = tokio::time::interval(Duration::from_millis(tick_ms));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut telemetry = tokio::time::interval(Duration::from_millis(config.timing.telemetry_ms));
    let mut sync = tokio::time::interval(Duration::from_millis(config.timing.sync_ms));
    let shutdown = shutdown_signal();
    tokio::pin!(shutdown);
    let result: Result<&'static str, NodeError> = loop {
        let deadline = host.timers.next_deadline();
        let timer_sleep = async {
            match deadline {
                Some(at) => {
                    tokio::time::sleep(Duration::from_millis(at.saturating_sub(unix_ms()))).await
                }
                None => std::future::pending::<()>().await,
            }
        };
        let step = tokio::select! {
            reason = &mut shutdown => break Ok(reason),
            Some(received) = consensus_in.recv() => {
                match TeamGenesis::robot_id(&received.from) {
                    Some(from) => {
                        // decode_consensus checked these signatures already.
                        let input = if matches!(received.message, Message::Proposal(_) | Message::Vote(_)) {
                            Input::Verified { from, message: received.message }
                        } else {
                            Input::Message { from, message: received.message }
                        };
                        host.input(input).await
                    }
                    None => {
                        transport.record_reject(Reject::Malformed);
                        Ok(())
                    }
                }
            }
            Some(received) = tx_in.recv() => {
                let mut batch = vec![received];
                while batch.len() < TX_DRAIN_MAX {
                    match tx_in.try_recv() {
                        Some(more) => batch.push(more),
                        None => break,
                    }
                }
                host.input_txs(batch).await
            }
            () = timer_sleep => host.fire_timers().await,
            _ = tick.tick() => host.input(Input::Tick(unix_ms() / tick_ms)).await,
            _ = telemetry.tick() => {
                log_line(&stats_line(&transport.stats()));
                host.publish_telemetry().await
            }
            _ = sync.tick() => {
                host.maybe_sync(&sync_send);
                Ok(())
            }
            Some(blocks) = sync_recv.recv() => host.input_synced(blocks).await,
            Some(sample) = telemetry_in.recv() => {
                host.peer_heights.insert(sample.message.robot.clone(), sample.message.finalized_height);
                Ok(())
            }
        };
        if let Err(error) = step {
            break Err(error);
        }
    };
    let height = host.engine.height().saturating_sub(1);
    drop(host);
    drop(consensus_in);
    drop(tx_in);
    drop(telemetry_in);
    drop(_sync_server);
    if let Ok(transport) = Arc::try_unwrap(transport) {
        // Closing tells peers at once that this robot left (its liveliness token goes away).
        let _ = transport.close().await;
    }
    match result {
        Ok(reason) => {
            log_line(&format!("stopped height={height} reason={reason}"));
            Ok(())
        }
        Err(error) => {
            log_line(&format!("stopped height={height} reason=error"));
            Err(error)
        }
    }
}

/// Resolves on Ctrl-C or SIGTERM, with the signal's name.
async fn shutdown_signal() -> &'static str {
    let mut terminate =
        tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).ok();
    let term = async {
        match terminate.as_mut() {
            Some(signal) => {
                signal.recv().await;
            }
            None => std::future::pending::<()>().await,
        }
    };
    tokio::select! {
        _ = tokio::signal::ctrl_c() => "interrupt",
        () = term => "terminate",
    }
}

/// The sync queryable's answer: the encoded certified blocks of `range` that the store holds.
fn sync_handler(
    store: Arc<Mutex<Store>>,
) -> impl Fn(HeightRange) -> Vec<Vec<u8>> + Send + Sync + 'static {
    move |range: HeightRange| {
        let Ok(store) = store.lock() else {
            return Vec::new();
        };
        let mut items = Vec::new();
        for height in range.from..=range.to.min(store.tip().height) {
            match chain::read_certified(&store, height) {
                Ok(Some(certified)) => {
                    items.push(navchain_ledger::codec::Encode::to_bytes(&certified))
                }
                _ => break,
            }
        }
        items
    }
}

impl Host {
    async fn input(&mut self, input: Input) -> Result<(), NodeError> {
        let effects = self.engine.handle(input);
        self.apply(effects).await
    }

    async fn input_txs(
        &mut self,
        batch: Vec<navchain_net::Received<Message>>,
    ) -> Result<(), NodeError> {
        let txs: Vec<navchain_ledger::tx::SignedTx> = batch
            .iter()
            .filter_map(|r| match &r.message {
                Message::Tx(tx) => Some(tx.clone()),
                _ => None,
            })
            .collect();
        let verified = self.engine.app().state().verify_tx_signatures(&txs);
        for received in batch {
            let from = TeamGenesis::robot_id(&received.from).unwrap_or(RobotId::MAX);
            let message = received.message;
            let input = if verified {
                Input::Verified { from, message }
            } else {
                Input::Message { from, message }
            };
            self.input(input).await?;
        }
        Ok(())
    }

    async fn input_synced(&mut self, blocks: Vec<CertifiedBlock>) -> Result<(), NodeError> {
        self.sync_in_flight = false;
        for chunk in blocks.chunks(MAX_SYNC_BLOCKS as usize) {
            let message = Message::SyncResponse(SyncResponse {
                blocks: chunk.to_vec(),
            });
            self.input(Input::Message {
                from: self.me,
                message,
            })
            .await?;
        }
        Ok(())
    }

    async fn fire_timers(&mut self) -> Result<(), NodeError> {
        let now = unix_ms();
        while let Some(timer) = self.timers.pop_due(now) {
            self.input(Input::Timeout(timer)).await?;
        }
        Ok(())
    }

    /// Carries out the engine's effects, in order.
    async fn apply(&mut self, effects: Vec<Effect>) -> Result<(), NodeError> {
        for effect in effects {
            match effect {
                Effect::Send { to, message } => {
                    if let Some(message) = self.outbound(message)? {
                        self.send(Some(to), message).await;
                    }
                }
                Effect::Broadcast(message) => {
                    if let Some(message) = self.outbound(message)? {
                        self.send(None, message).await;
                    }
                }
                Effect::SetTimer {
                    timer,
                    duration_ticks,
                } => {
                    let at = unix_ms().saturating_add(duration_ticks.saturating_mul(self.tick_ms));
                    self.timers.set(timer, at);
                }
                Effect::Persist(certified) => self.persist(&certified)?,
                Effect::Finalized(certified) => self.finalized(&certified),
                Effect::EvidenceFound(evidence) => log_line(&format!(
                    "evidence offender=r{} height={} round={}",
                    evidence.offender(),
                    evidence.height(),
                    evidence.round()
                )),
                Effect::TxRejected { .. } => {}
                Effect::Halted { height, reason } => {
                    return Err(NodeError::Ledger {
                        height,
                        source: reason,
                    });
                }
            }
        }
        Ok(())
    }

    /// The message to actually send, after the restart-safety rules (module docs): `None` to
    /// drop it. Records a new voting height in the store before the first vote there.
    fn outbound(&mut self, message: Message) -> Result<Option<Message>, NodeError> {
        let me = self.me;
        let own_height = match &message {
            Message::Proposal(p) if p.proposal.proposer == me => Some(p.proposal.height),
            Message::Vote(v) if v.vote.voter == me => Some(v.vote.height),
            Message::Gossip(g)
                if g.votes.iter().any(|v| v.vote.voter == me)
                    || g.proposals.iter().any(|p| p.id.proposer == me) =>
            {
                Some(g.height)
            }
            _ => None,
        };
        let Some(height) = own_height else {
            return Ok(Some(message));
        };
        if self.abstain_height == Some(height) {
            // Others' votes in a gossip bundle still help the team; ours must not go out.
            return Ok(match message {
                Message::Gossip(mut gossip) => {
                    gossip.votes.retain(|v| v.vote.voter != me);
                    gossip.proposals.retain(|p| p.id.proposer != me);
                    Some(Message::Gossip(gossip))
                }
                _ => None,
            });
        }
        if height > self.voted_height {
            self.lock_store()?.put_consensus(&height.to_le_bytes())?;
            self.voted_height = height;
        }
        Ok(Some(message))
    }

    async fn send(&self, to: Option<RobotId>, message: Message) {
        let envelope = NetMessage {
            team: self.team_hash,
            message,
        };
        let Ok(bytes) = envelope.encode() else {
            // Over its kind's bound: the ledger refuses to build it, and no peer would take it.
            return;
        };
        // A failed send is like a lost message: consensus retransmits (rebroadcast timer).
        let _ = match (to, &envelope.message) {
            (_, Message::Tx(_)) => self.transport.publish_tx(bytes).await,
            (Some(to), _) => {
                self.transport
                    .send_consensus_to(&TeamGenesis::robot_name(to), bytes)
                    .await
            }
            (None, _) => self.transport.publish_consensus(bytes).await,
        };
    }

    fn lock_store(&self) -> Result<std::sync::MutexGuard<'_, Store>, NodeError> {
        self.store
            .lock()
            .map_err(|_| NodeError::Runtime("store lock poisoned".into()))
    }

    fn persist(&mut self, certified: &CertifiedBlock) -> Result<(), NodeError> {
        let state = self.engine.app().state();
        let mut store = self.lock_store()?;
        if certified.block.height() <= store.tip().height {
            // Already stored (a sync answer that raced the live chain); the store's own checks
            // would refuse it, and it is final either way.
            return Ok(());
        }
        chain::persist(&mut store, certified, state)?;
        Ok(())
    }

    fn finalized(&mut self, certified: &CertifiedBlock) {
        self.finalized_count += 1;
        let header = &certified.block.header;
        log_line(&finalized_line(
            header.height,
            &certified.block.hash(),
            certified.block.txs.len(),
            header.round,
            unix_ms(),
        ));
        if self.abstain_height.is_some_and(|h| h <= header.height) {
            self.abstain_height = None;
        }
    }

    fn best_peer_height(&self) -> u64 {
        self.peer_heights.values().copied().max().unwrap_or(0)
    }

    /// Starts a sync query when a peer is ahead by more than the block being decided (or in the
    /// first periods after start, before any peer's height is known).
    fn maybe_sync(&mut self, results: &mpsc::Sender<Vec<CertifiedBlock>>) {
        self.sync_periods = self.sync_periods.saturating_add(1);
        if self.sync_in_flight {
            return;
        }
        let tip = self.engine.height().saturating_sub(1);
        let best = self.best_peer_height();
        let starting = self.sync_periods <= STARTUP_SYNC_PERIODS;
        if best <= tip + 1 && !starting {
            return;
        }
        let range_max = self.transport.limits().sync_range_max;
        let to = if best > tip + 1 {
            best
        } else {
            tip + range_max
        };
        let Ok(range) = HeightRange::new(tip + 1, to.min(tip + range_max)) else {
            return;
        };
        self.sync_in_flight = true;
        let transport = Arc::clone(&self.transport);
        let results = results.clone();
        tokio::spawn(async move {
            let replies = transport.query_sync(None, range).await.unwrap_or_default();
            let mut by_height: BTreeMap<u64, CertifiedBlock> = BTreeMap::new();
            for reply in replies {
                match from_bytes::<CertifiedBlock>(&reply.bytes) {
                    Ok(certified) => {
                        by_height
                            .entry(certified.block.height())
                            .or_insert(certified);
                    }
                    Err(_) => transport.record_reject(Reject::Malformed),
                }
            }
            // The engine checks every certificate; it only needs them in height order.
            let _ = results.send(by_height.into_values().collect()).await;
        });
    }

    async fn publish_telemetry(&mut self) -> Result<(), NodeError> {
        let state = self.engine.app().state();
        let me = self.me;
        let landmarks = state
            .observation(me)
            .map(|o| {
                o.recognitions
                    .iter()
                    .map(|r| LandmarkSeen {
                        id: u64::from(r.landmark),
                        quality: r.quality.to_f64(),
                    })
                    .collect()
            })
            .unwrap_or_default();
        let navigability = state
            .navigability()
            .get(me as usize)
            .copied()
            .unwrap_or(0.0);
        let sample = Telemetry {
            schema: navchain_net::TELEMETRY_SCHEMA_VERSION,
            team: self.team.team.clone(),
            robot: TeamGenesis::robot_name(me),
            public_key: self.engine.keypair().public().to_hex(),
            position: None,
            landmarks,
            finalized_height: state.height(),
            stake: state.stake_of(me).to_f64(),
            navigability,
            timestamp_ms: unix_ms(),
        };
        // Telemetry is best effort: a lost sample is replaced by the next one.
        let _ = self.transport.publish_telemetry(&sample).await;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // The finalized log line parses back to what was written, and other lines do not parse.
    #[test]
    fn finalized_line_roundtrips() {
        let hash = Hash::of(b"block");
        let line = finalized_line(7, &hash, 120, 1, 1_700_000_000_123);
        let parsed = parse_finalized_line(&line).unwrap();
        assert_eq!(parsed.height, 7);
        assert_eq!(parsed.hash, hash.to_hex());
        assert_eq!(parsed.txs, 120);
        assert_eq!(parsed.unix_ms, 1_700_000_000_123);
        assert_eq!(parse_finalized_line("started robot=r0 height=0"), None);
        assert_eq!(parse_finalized_line("finalized height=x hash=y"), None);
    }

    // Timers come out in deadline order, and only once due.
    #[test]
    fn timers_fire_in_deadline_order() {
        use navchain_ledger::consensus::engine::TimerKind;
        let timer = |round| Timer {
            kind: TimerKind::Propose,
            height: 1,
            round,
        };
        let mut timers = Timers::default();
        timers.set(timer(2), 200);
        timers.set(timer(1), 100);
        assert_eq!(timers.next_deadline(), Some(100));
        assert_eq!(timers.pop_due(50), None);
        assert_eq!(timers.pop_due(150), Some(timer(1)));
        assert_eq!(timers.pop_due(150), None);
        assert_eq!(timers.pop_due(250), Some(timer(2)));
    }
}
