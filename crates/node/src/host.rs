//! The host: runs the ledger's consensus engine with a real clock, real timers, the store and the
//! Zenoh transport. The engine is pure (`handle(Input) -> Vec<Effect>`); everything here carries
//! inputs in and effects out.
//!
//! Loop (one task owns the engine; the transport's receive threads decode and bound messages):
//! - consensus messages from peers are decoded and their signatures checked on the receive
//!   thread, through the node's one `crypto::Verifier` (shared with the transaction path, so a
//!   transaction already checked is a cache hit inside a proposed block) -> `Input::Message`
//!   with a `VerifiedMessage`; a bad signature is dropped there and counted;
//! - transactions, drained in bursts of up to `TX_DRAIN_MAX`, checked with one ed25519 batch
//!   through the same verifier -> `Input::Message` (a transaction that fails is dropped and
//!   counted, the others go on);
//! - every `tick_ms` -> `Input::Tick(unix_ms / tick_ms)` (logical time from the wall clock, so
//!   block timestamps mean the same on every node and after a restart);
//! - timers the engine set -> `Input::Timeout` when due;
//! - every `telemetry_ms`, a telemetry sample.
//!
//! Effects, in order: `RecordSigned` is written to the store before the messages that follow it
//! are sent; `Persist` is written (one atomic transaction) before anything else is done, and
//! only then is `Finalized` logged as `finalized height=.. hash=..`, so a node never reports a
//! block final that is not on disk; `SendBlocks` is answered from the store. A failed store
//! write stops the node.
//!
//! Restart: the engine's last `SignedRecord` is read back from the store and handed to
//! `Engine::start`, which re-sends what it records and signs nothing that contradicts it (the
//! rule is the engine's, so the simulated network replays it from a seed). Catch-up is the
//! engine's too: it asks for blocks with a signed `SyncRequest` and this host answers from its
//! store.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use navchain_consensus::messages::{SYNC_BLOCKS_MAX, SyncResponse};
use navchain_consensus::robot::RobotAgent;
use navchain_consensus::{
    ConsensusConfig, ConsensusError, Effect, EffectRewrite, Engine, Input, LedgerApp, Message,
    NetMessage, SignedRecord, Timer, VerifiedMessage, VerifiedRecord,
};
use navchain_core::{Hash, RobotId};
use navchain_ledger::assist::{AssistAsk, AssistOffer, AssistRefusal};
use navchain_ledger::block::CertifiedBlock;
use navchain_ledger::codec::{Encode, from_bytes};
use navchain_ledger::crypto::Keypair;
use navchain_ledger::error::LedgerError;
use navchain_ledger::mempool::Pooled;
use navchain_ledger::state::State;
use navchain_ledger::tx::{SignedTx, TxBody};
use navchain_ledger::verify::{SIG_CACHE_CAPACITY, Verified, Verifier};
use navchain_net::api::{ApiAnswer, ApiRequest, ApiServer};
use navchain_net::config::ASSIST_BYTES_MAX;
use navchain_net::{
    AssistQuery, LandmarkSeen, NetError, Position, Refused, Reject, Telemetry, Transport,
};
use navchain_store::Store;
use tokio::signal::unix::{Signal, SignalKind, signal};
use tokio::sync::mpsc;

use crate::chain;
use crate::error::NodeError;
use crate::files::{NodeConfig, TeamGenesis, read_key_file};
use crate::foxglove::FoxgloveSide;
use crate::log::{BlockTiming, finalized_line_timed, log_line, stats_line, unix_ms};
use crate::robot::{Reply, RobotSide};
use crate::ros2::Ros2Side;

/// Most transactions taken from the inbound queue before the loop looks at its other inputs.
pub const TX_DRAIN_MAX: usize = 1_024;
/// Most timers the engine may have pending; older ones are dropped first (they are stale).
pub const TIMERS_MAX: usize = 4_096;
/// Milliseconds every round timeout grows per 1000 transactions of the block at stake: about
/// the time to check such a block when some of its transactions must be batch-verified (a block
/// of transactions that came through the mempool is cheaper). Without it, blocks that take
/// longer to check than the longest timeout (`timeout_ticks_max`) stall the chain in round
/// changes. Debug builds check about ten times slower.
pub const BLOCK_WORK_MS_PER_1000_TXS: u64 = if cfg!(debug_assertions) { 600 } else { 60 };

/// Answers to this node's Assist asks waiting for the main loop.
const ASK_RESULTS_CAPACITY: usize = 256;

/// Reads the config, key, genesis and store, and runs the node until Ctrl-C or SIGTERM.
/// `rewrite` makes the robot Byzantine (a testnet facility; see `EffectRewrite`). `live`, when
/// given, is where the live Foxglove view listens (over the config's `[foxglove] listen`).
pub fn run(
    config_path: &Path,
    rewrite: Option<Box<dyn EffectRewrite>>,
    live: Option<String>,
) -> Result<(), NodeError> {
    let mut config = NodeConfig::read(config_path)?;
    if let Some(listen) = live {
        config.foxglove = Some(crate::files::FoxgloveSection { listen });
    }
    check_store_path(config_path, &config.store_path)?;
    let keypair = read_key_file(&config.key_file)?;
    let team = TeamGenesis::read(&config.genesis_file)?;
    let in_genesis = team
        .genesis
        .robots
        .iter()
        .any(|robot| robot.key == keypair.public());
    // A key that is not in the genesis can only be a robot that joined, which starts from a
    // store holding its join: without a store there is nothing to look in, and none is made.
    if !in_genesis && !config.store_path.exists() {
        return Err(not_a_robot(&config, &keypair, 0));
    }
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| NodeError::Runtime(e.to_string()))?;
    runtime.block_on(async move {
        // Caught before the store's replay and the Zenoh session, which can take seconds: a
        // signal then waits for the loop, which stops cleanly at once, where it used to kill
        // the process mid-start.
        let signals = StopSignals::register();
        let (store, state, snapshot) = chain::restore_from_snapshot(&config.store_path, &team)?;
        // A genesis robot, or one that joined (a `Member` join) in the chain the store holds.
        let me = (0..state.robot_count())
            .map(RobotId)
            .find(|&robot| state.public_key(robot) == Some(keypair.public()))
            .ok_or_else(|| not_a_robot(&config, &keypair, state.height()))?;
        if !in_genesis {
            log_line(&format!(
                "joined robot={} height={}: this key joined the team after the genesis",
                TeamGenesis::robot_name(me),
                state.height()
            ));
        }
        serve(
            config, team, keypair, me, store, state, snapshot, rewrite, signals,
        )
        .await
    })
}

/// The key is neither a genesis robot's nor, in the chain of the store at `height`, a joined
/// robot's.
fn not_a_robot(config: &NodeConfig, keypair: &Keypair, height: u64) -> NodeError {
    NodeError::NotInGenesis {
        public_key: keypair.public().to_hex(),
        key_path: config.key_file.clone(),
        genesis_path: config.genesis_file.clone(),
        store_path: config.store_path.clone(),
        height,
    }
}

/// A store path whose directory is missing, or that is a directory, is a config error (exit 2),
/// named before anything is opened.
fn check_store_path(config_path: &Path, store: &Path) -> Result<(), NodeError> {
    let bad = |reason: String| NodeError::Config {
        path: config_path.to_path_buf(),
        line: None,
        key: "store_path".to_string(),
        reason,
    };
    if store.is_dir() {
        return Err(bad(format!(
            "{} is a directory; name the store file inside it",
            store.display()
        )));
    }
    match store.parent() {
        Some(dir) if !dir.as_os_str().is_empty() && !dir.is_dir() => Err(bad(format!(
            "the directory {} does not exist",
            dir.display()
        ))),
        _ => Ok(()),
    }
}

/// Decodes a consensus message and checks every signature it carries (the node's boundary):
/// the envelope (version, team, kind, size bound), then `VerifiedMessage::verify`.
fn decode_consensus(
    bytes: &[u8],
    team: &Hash,
    verifier: &Mutex<Verifier>,
) -> Result<VerifiedMessage, Reject> {
    let message = NetMessage::decode(bytes, team).map_err(reject_of)?.message;
    if matches!(message, Message::Tx(_)) {
        return Err(Reject::Malformed);
    }
    let mut verifier = verifier.lock().map_err(|_| Reject::Malformed)?;
    VerifiedMessage::verify(&mut verifier, message).map_err(reject_of)
}

/// Decodes a transaction message (an envelope holding `Message::Tx` or `Message::TxBatch`).
/// Its signatures are checked in bursts by the main loop (one ed25519 batch for many).
fn decode_tx(bytes: &[u8], team: &Hash) -> Result<Message, Reject> {
    match NetMessage::decode(bytes, team).map_err(reject_of)?.message {
        message @ (Message::Tx(_) | Message::TxBatch(_)) => Ok(message),
        _ => Err(Reject::Malformed),
    }
}

/// How many transactions a transaction-channel message carries.
fn txs_carried(message: &Message) -> usize {
    match message {
        Message::TxBatch(batch) => batch.txs.len(),
        _ => 1,
    }
}

/// Decodes an Assist ask from a teammate and checks its signature (the node's boundary).
fn decode_ask(
    bytes: &[u8],
    team: &Hash,
    verifier: &Mutex<Verifier>,
) -> Result<Verified<AssistAsk>, Reject> {
    let ask = from_bytes::<AssistAsk>(bytes).map_err(|_| Reject::Malformed)?;
    if ask.team != *team {
        return Err(Reject::WrongTeam);
    }
    let mut verifier = verifier.lock().map_err(|_| Reject::Malformed)?;
    verifier.verify(ask).map_err(|_| Reject::BadSignature)
}

fn reject_of(error: ConsensusError) -> Reject {
    match error {
        ConsensusError::WrongTeam { .. } => Reject::WrongTeam,
        ConsensusError::Ledger(
            LedgerError::BadSignature { .. }
            | LedgerError::BatchVerifyFailed { .. }
            | LedgerError::UnknownRobot { .. },
        ) => Reject::BadSignature,
        _ => Reject::Malformed,
    }
}

/// The restart record in the store: a `SignedRecord` (see the engine), its signatures checked
/// as everything read from disk is. A store written before records existed holds the 8-byte
/// height it last voted at: then the node signs nothing at that height (it no longer knows what
/// it signed there) and votes again from the next.
fn restart_record(
    bytes: Option<Vec<u8>>,
    verifier: &Mutex<Verifier>,
) -> Result<Option<VerifiedRecord>, String> {
    let Some(bytes) = bytes else {
        return Ok(None);
    };
    if let Ok(height) = <[u8; 8]>::try_from(bytes.as_slice()) {
        return Ok(Some(VerifiedRecord::floor(
            u64::from_le_bytes(height).saturating_add(1),
        )));
    }
    let record = from_bytes::<SignedRecord>(&bytes).map_err(|e| e.to_string())?;
    let mut verifier = verifier
        .lock()
        .map_err(|_| "verifier lock poisoned".to_string())?;
    record
        .verify(&mut verifier)
        .map(Some)
        .map_err(|e| format!("a signature does not hold: {e}"))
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
    propose_eagerly: bool,
    /// The current height's timing so far (reset at each finalized block).
    timing: BlockTiming,
    engine: Engine<LedgerApp>,
    store: Store,
    transport: Arc<Transport>,
    verifier: Arc<Mutex<Verifier>>,
    timers: Timers,
    finalized_count: u64,
    robot: RobotSide,
    api: Option<ApiServer>,
    ros2: Option<Ros2Side>,
    foxglove: Option<FoxgloveSide>,
    rewrite: Option<Box<dyn EffectRewrite>>,
    ask_results: mpsc::Sender<(RobotId, Result<ApiAnswer, NetError>)>,
    /// While a gossiped transaction is in the engine: its sender's key chunk, author and
    /// nonce, so that a refusal of it goes back to that sender.
    gossiped: Option<(String, RobotId, u64)>,
    /// The state after the last block stored, while the engine's state is ahead of the store
    /// (several blocks finalized in one input; see `persist`).
    behind: Option<State>,
}

/// The next request of the robot API, or never when the node has none.
async fn next_request(inbound: &mut Option<mpsc::Receiver<ApiRequest>>) -> Option<ApiRequest> {
    match inbound {
        Some(inbound) => inbound.recv().await,
        None => std::future::pending().await,
    }
}

/// The next teammate telemetry sample for the live view, or never when the node has none.
async fn next_telemetry(
    inbound: &mut Option<navchain_net::Inbound<Telemetry>>,
) -> Option<Telemetry> {
    match inbound {
        Some(inbound) => inbound.recv().await.map(|received| received.message),
        None => std::future::pending().await,
    }
}

/// The next input of the ROS 2 face, or never when the node has none.
async fn next_ros2(
    inbound: &mut Option<mpsc::Receiver<navchain_net::ros2::Ros2Input>>,
) -> Option<navchain_net::ros2::Ros2Input> {
    match inbound {
        Some(inbound) => inbound.recv().await,
        None => std::future::pending().await,
    }
}

#[allow(clippy::too_many_arguments)]
async fn serve(
    config: NodeConfig,
    team: TeamGenesis,
    keypair: Keypair,
    me: RobotId,
    store: Store,
    state: State,
    snapshot: Option<u64>,
    rewrite: Option<Box<dyn EffectRewrite>>,
    mut signals: StopSignals,
) -> Result<(), NodeError> {
    let team_hash = team.hash();
    let robot = TeamGenesis::robot_name(me);
    let transport = Arc::new(Transport::open(config.net_config(&team.team, &robot)).await?);
    // Room for every transaction a mempool holds, and the votes of many heights.
    let cache = SIG_CACHE_CAPACITY.max(2 * team.ledger.mempool_capacity as usize);
    let verifier = Arc::new(Mutex::new(Verifier::new(state.keys().clone(), cache)));
    let consensus_verifier = Arc::clone(&verifier);
    let mut consensus_in = transport
        .subscribe_consensus(move |bytes: &[u8]| {
            decode_consensus(bytes, &team_hash, &consensus_verifier)
        })
        .await?;
    // A transaction the full queue drops unread is refused to its sender by its id.
    let mut tx_in = transport
        .subscribe_tx_refusing(
            move |bytes: &[u8]| decode_tx(bytes, &team_hash),
            move |bytes: &[u8]| {
                NetMessage::tx_ids(bytes, &team_hash)
                    .into_iter()
                    .map(|id| id.0)
                    .collect()
            },
        )
        .await?;
    let ask_verifier = Arc::clone(&verifier);
    let mut asks_in = transport
        .serve_assist(move |bytes: &[u8]| decode_ask(bytes, &team_hash, &ask_verifier))
        .await?;
    let (ask_results, mut ask_results_in) = mpsc::channel(ASK_RESULTS_CAPACITY);
    let (api, mut api_in) = match &config.robot_api {
        Some(section) => {
            let (api, inbound) = ApiServer::open(&section.listen, &team.team, &robot).await?;
            (Some(api), Some(inbound))
        }
        None => (None, None),
    };
    let (ros2, mut ros2_in) = if config.ros2.enabled {
        let face_config = config.ros2.face_config(&robot);
        let (face, inbound) = navchain_net::ros2::Ros2Face::open(&face_config).await?;
        (Some(Ros2Side::new(face, robot.clone())), Some(inbound))
    } else {
        (None, None)
    };
    let tick_ms = config.timing.tick_ms;
    let foxglove = match &config.foxglove {
        Some(section) => Some(FoxgloveSide::open(&section.listen, &team, me, tick_ms)?),
        None => None,
    };
    let mut telemetry_in = match foxglove {
        Some(_) => Some(transport.subscribe_telemetry().await?),
        None => None,
    };
    let tip = store.tip().height;
    let restored = restart_record(store.consensus()?, &verifier).map_err(|reason| {
        NodeError::Store(navchain_store::StoreError::Corrupt {
            path: config.store_path.clone(),
            table: "consensus",
            key: "record".into(),
            detail: reason,
        })
    })?;
    // A store copied from a teammate (how a robot that joined starts, docs/NODE.md) holds what
    // that teammate signed: it is not this robot's record.
    let restored = restored.filter(|record| {
        record.votes.iter().all(|v| v.vote.voter == me)
            && record.proposals.iter().all(|p| p.id.proposer == me)
            && record.lock.as_ref().is_none_or(|v| v.vote.voter == me)
    });
    transport.declare_alive().await?;

    let consensus_config = ConsensusConfig {
        timeout_ticks_per_1000_txs: BLOCK_WORK_MS_PER_1000_TXS.div_ceil(tick_ms.max(1)),
        propose_eagerly: config.timing.propose_eagerly,
        ..ConsensusConfig::default()
    }
    .with_cadence(&team.ledger);
    let agent = RobotAgent::new(
        me,
        keypair.clone(),
        team_hash,
        config.assist.agent_config(),
        &state,
    );
    let robot_side = RobotSide::new(agent, team.team.clone(), &state);
    let engine = Engine::new(LedgerApp::new(state), keypair, me, consensus_config);
    let mut host = Host {
        team,
        team_hash,
        me,
        tick_ms,
        propose_eagerly: config.timing.propose_eagerly,
        timing: BlockTiming::default(),
        engine,
        store,
        transport: Arc::clone(&transport),
        verifier,
        timers: Timers::default(),
        finalized_count: 0,
        robot: robot_side,
        api,
        ros2,
        foxglove,
        rewrite,
        ask_results,
        gossiped: None,
        behind: None,
    };
    log_line(&format!(
        "started robot={robot} height={tip} store={} restored={} snapshot={} api={}{}",
        config.store_path.display(),
        restored
            .as_ref()
            .map_or("none".to_string(), |r| format!("{}/{}", r.height, r.round)),
        snapshot.map_or("none".to_string(), |h| h.to_string()),
        host.api.as_ref().map_or("none", |api| api.endpoint()),
        host.rewrite
            .as_ref()
            .map_or(String::new(), |r| format!(" byzantine={}", r.name()))
    ));
    if let Some(ros2) = &host.ros2 {
        log_line(&format!(
            "ros2 node={} domain_id={}",
            ros2.node_name(),
            config.ros2.domain_id
        ));
    }
    let effects = host.engine.start(unix_ms() / tick_ms, restored);
    let effects = host.rewritten(effects);
    host.apply(effects).await?;

    let mut tick = tokio::time::interval(Duration::from_millis(tick_ms));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut telemetry = tokio::time::interval(Duration::from_millis(config.timing.telemetry_ms));
    let shutdown = signals.recv();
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
                let from = TeamGenesis::robot_id(&received.from).unwrap_or(RobotId(u32::MAX));
                host.input(Input::Message { from, message: received.message }).await
            }
            Some(received) = tx_in.recv() => {
                // Bounded in transactions, not messages: a message may carry a batch.
                let mut carried = txs_carried(&received.message);
                let mut batch = vec![received];
                while carried < TX_DRAIN_MAX {
                    match tx_in.try_recv() {
                        Some(more) => {
                            carried += txs_carried(&more.message);
                            batch.push(more);
                        }
                        None => break,
                    }
                }
                host.input_txs(batch).await
            }
            Some(request) = next_request(&mut api_in) => host.api_request(request).await,
            Some(input) = next_ros2(&mut ros2_in) => host.ros2_input(input).await,
            Some(sample) = next_telemetry(&mut telemetry_in) => {
                host.teammate_telemetry(&sample);
                Ok(())
            }
            Some(ask) = asks_in.recv() => host.assist_ask(ask).await,
            Some((helper, answer)) = ask_results_in.recv() => host.assist_answer(helper, answer).await,
            () = timer_sleep => host.fire_timers().await,
            _ = tick.tick() => {
                let now = unix_ms() / tick_ms;
                // Refusals of messages the full queue dropped go out at least once a tick.
                transport.flush_refusals().await;
                match host.input(Input::Tick(now)).await {
                    Ok(()) => host.robot_due(now).await,
                    error => error,
                }
            }
            _ = telemetry.tick() => {
                log_line(&stats_line(&transport.stats()));
                host.publish_telemetry().await
            }
        };
        if let Err(error) = step {
            break Err(error);
        }
    };
    let height = host.engine.height().saturating_sub(1);
    // The last refusals go out, and the counters are logged once more: a reader of the log
    // (the load test) gets every refusal this run sent.
    transport.flush_refusals().await;
    log_line(&stats_line(&transport.stats()));
    if let Some(api) = host.api.take() {
        api.close().await;
    }
    if let Some(ros2) = host.ros2.take() {
        ros2.close().await;
    }
    drop(host);
    drop(telemetry_in);
    drop(asks_in);
    drop(consensus_in);
    drop(tx_in);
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

/// Ctrl-C (SIGINT) and SIGTERM, caught from the moment they are registered: one that arrives
/// before the loop waits for it.
struct StopSignals {
    interrupt: Option<Signal>,
    terminate: Option<Signal>,
}

impl StopSignals {
    /// Must run inside the runtime. A signal that cannot be registered is never received.
    fn register() -> StopSignals {
        StopSignals {
            interrupt: signal(SignalKind::interrupt()).ok(),
            terminate: signal(SignalKind::terminate()).ok(),
        }
    }

    /// Resolves on Ctrl-C or SIGTERM, with the signal's name.
    async fn recv(&mut self) -> &'static str {
        async fn next(signal: &mut Option<Signal>) {
            match signal {
                Some(signal) => {
                    signal.recv().await;
                }
                None => std::future::pending::<()>().await,
            }
        }
        tokio::select! {
            () = next(&mut self.interrupt) => "interrupt",
            () = next(&mut self.terminate) => "terminate",
        }
    }
}

impl Host {
    async fn input(&mut self, input: Input) -> Result<(), NodeError> {
        if let Input::Message {
            message: VerifiedMessage::Proposal(p),
            ..
        } = &input
        {
            self.proposal_seen(p.id.id.height);
        }
        let effects = self.engine.handle(input);
        let effects = self.rewritten(effects);
        self.apply(effects).await
    }

    /// The engine's effects as they go out: rewritten when this robot runs a Byzantine
    /// behaviour (a testnet facility), else as they are.
    fn rewritten(&mut self, effects: Vec<Effect>) -> Vec<Effect> {
        match self.rewrite.as_mut() {
            Some(rewrite) => rewrite.rewrite(&self.engine, effects),
            None => effects,
        }
    }

    fn now(&self) -> u64 {
        unix_ms() / self.tick_ms.max(1)
    }

    /// Submits transactions this node signed for its robot (the engine broadcasts them).
    async fn submit_own(&mut self, txs: Vec<Pooled>) -> Result<(), NodeError> {
        for tx in txs {
            self.input(Input::SubmitTx(tx)).await?;
        }
        Ok(())
    }

    /// One request of the robot API: the robot side decides, the host replies and submits.
    async fn api_request(&mut self, request: ApiRequest) -> Result<(), NodeError> {
        let now = self.now();
        let store = &self.store;
        let handled = self.robot.handle(
            request.op,
            &request.payload,
            self.engine.app().state(),
            now,
            |height| {
                chain::read_certified(store, height)
                    .map(|block| block.map(|b| b.to_bytes()))
                    .map_err(|e| e.to_string())
            },
        );
        let observed = request.op == navchain_net::api::ApiOp::Observe;
        match handled.reply {
            Reply::Json(bytes) => request.reply.json(bytes).await,
            Reply::Bytes(bytes) => request.reply.bytes(bytes).await,
            Reply::Error(error) => request.reply.error(&error).await,
        }
        let submitted = !handled.submit.is_empty();
        self.submit_own(handled.submit).await?;
        if observed && submitted {
            self.send_asks().await;
        }
        Ok(())
    }

    /// A teammate's telemetry, for the live view (this node's own goes in as it is published).
    fn teammate_telemetry(&mut self, sample: &Telemetry) {
        if sample.robot == TeamGenesis::robot_name(self.me) {
            return;
        }
        if let Some(view) = self.foxglove.as_mut() {
            view.telemetry(sample, self.engine.app().state());
        }
    }

    /// One input of the ROS 2 face: handled as the robot API's requests are.
    async fn ros2_input(&mut self, input: navchain_net::ros2::Ros2Input) -> Result<(), NodeError> {
        let Some(ros2) = self.ros2.as_mut() else {
            return Ok(());
        };
        let now = unix_ms() / self.tick_ms.max(1);
        let observed = matches!(input, navchain_net::ros2::Ros2Input::Observe(_));
        let submit = ros2
            .input(input, &mut self.robot, self.engine.app().state(), now)
            .await;
        let submitted = !submit.is_empty();
        self.submit_own(submit).await?;
        if observed && submitted {
            self.send_asks().await;
        }
        Ok(())
    }

    /// Sends the Assist asks the agent wants sent now; each answer comes back to the main loop.
    async fn send_asks(&mut self) {
        let now = self.now();
        let asks = self.robot.agent_mut().asks(self.engine.app().state(), now);
        let wait = Duration::from_millis(
            self.robot
                .agent()
                .config()
                .ask_wait_ticks
                .saturating_mul(self.tick_ms),
        );
        for ask in asks {
            let helper = ask.helper;
            let transport = Arc::clone(&self.transport);
            let results = self.ask_results.clone();
            tokio::spawn(async move {
                let answer = transport
                    .ask_assist(&TeamGenesis::robot_name(helper), ask.to_bytes(), wait)
                    .await;
                let _ = results.send((helper, answer)).await;
            });
        }
    }

    /// A teammate's ask (its signature checked on the receive thread): an offer or a refusal.
    async fn assist_ask(&mut self, ask: AssistQuery<Verified<AssistAsk>>) -> Result<(), NodeError> {
        let now = self.now();
        let answer = self
            .robot
            .agent_mut()
            .on_ask(self.engine.app().state(), now, &ask.message);
        match answer {
            Ok(offer) => ask.reply.ok(offer.to_bytes()).await,
            Err(refusal) => ask.reply.err(refusal.to_bytes()).await,
        }
        Ok(())
    }

    /// The answer to one of this node's asks: co-sign and submit an offer the robot agrees
    /// with; note a refusal or a silence.
    async fn assist_answer(
        &mut self,
        helper: RobotId,
        answer: Result<ApiAnswer, NetError>,
    ) -> Result<(), NodeError> {
        let agent = self.robot.agent_mut();
        match answer {
            Ok(ApiAnswer::Ok(bytes)) if bytes.len() <= ASSIST_BYTES_MAX => {
                let offer = from_bytes::<AssistOffer>(&bytes).ok().and_then(|offer| {
                    let mut verifier = self.verifier.lock().ok()?;
                    verifier.verify(offer).ok()
                });
                let Some(offer) = offer else {
                    self.transport.record_reject(Reject::Malformed);
                    agent.on_refused(helper, Some(AssistRefusal::Invalid));
                    return Ok(());
                };
                let now = unix_ms() / self.tick_ms.max(1);
                if let Ok(tx) = agent.on_offer(self.engine.app().state(), now, offer) {
                    self.input(Input::SubmitTx(tx)).await?;
                }
            }
            Ok(ApiAnswer::Err(bytes)) => {
                let reason = from_bytes::<AssistRefusal>(&bytes).ok();
                agent.on_refused(helper, reason.or(Some(AssistRefusal::Invalid)));
            }
            Ok(ApiAnswer::Ok(_)) | Err(_) => agent.on_refused(helper, None),
        }
        Ok(())
    }

    /// What the robot agent has due at `now`: fillers to submit, own transactions to send
    /// again.
    async fn robot_due(&mut self, now: u64) -> Result<(), NodeError> {
        let due = self.robot.agent_mut().due(self.engine.app().state(), now);
        self.submit_own(due.fill).await?;
        for tx in due.resend {
            if self.engine.app().mempool().contains(&tx.id) {
                self.send(None, Message::Tx(SignedTx::clone(&tx.tx))).await;
            } else {
                self.input(Input::SubmitTx(tx)).await?;
            }
        }
        Ok(())
    }

    /// A burst of transactions: one batch signature check, then each verified one to the engine.
    async fn input_txs(
        &mut self,
        batch: Vec<navchain_net::Received<Message>>,
    ) -> Result<(), NodeError> {
        let mut senders = Vec::with_capacity(batch.len());
        let mut txs = Vec::with_capacity(batch.len());
        let mut claims = false;
        for received in batch {
            let from = TeamGenesis::robot_id(&received.from).unwrap_or(RobotId(u32::MAX));
            let carried = match received.message {
                Message::Tx(tx) => vec![tx],
                Message::TxBatch(batch) => batch.txs,
                _ => Vec::new(),
            };
            for tx in carried {
                let author = tx.tx.author();
                senders.push((from, received.from.clone(), tx.id(), author, tx.tx.nonce));
                txs.push(tx);
            }
        }
        let verdicts = match self.verifier.lock() {
            Ok(mut verifier) => verifier.verify_all(txs),
            Err(_) => return Err(NodeError::Runtime("verifier lock poisoned".into())),
        };
        for ((from, sender, id, author, nonce), verdict) in senders.into_iter().zip(verdicts) {
            match verdict {
                Ok(tx) => {
                    let pooled = Pooled {
                        id,
                        tx: Arc::new(tx),
                    };
                    claims |= matches!(pooled.tx.tx.body, TxBody::Observe(_));
                    self.robot.agent_mut().on_tx(&pooled);
                    let message = VerifiedMessage::Tx(pooled);
                    self.gossiped = Some((sender, author, nonce));
                    let input = self.input(Input::Message { from, message }).await;
                    self.gossiped = None;
                    input?;
                }
                Err(error) => {
                    self.transport.record_reject(Reject::BadSignature);
                    let refused = Refused::new(
                        id.0,
                        Some((author.0, nonce)),
                        "bad_signature",
                        &error.to_string(),
                    );
                    self.transport.refuse(&sender, refused);
                }
            }
        }
        self.transport.flush_refusals().await;
        if claims {
            // A teammate observed: it may now share landmarks with this robot.
            self.send_asks().await;
        }
        if self.propose_eagerly {
            // The whole burst is in the pool: a leader waiting for transactions proposes now.
            self.input(Input::Tick(unix_ms() / self.tick_ms.max(1)))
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
                Effect::Send { to, message } => self.send(Some(to), message).await,
                Effect::Broadcast(message) => {
                    if let Message::Proposal(p) = &message {
                        // This node is the leader: it holds its proposal from now.
                        self.proposal_seen(p.proposal.height);
                    }
                    self.send(None, message).await
                }
                Effect::SetTimer {
                    timer,
                    duration_ticks,
                } => {
                    let at = unix_ms().saturating_add(duration_ticks.saturating_mul(self.tick_ms));
                    self.timers.set(timer, at);
                }
                // Before the messages that follow it go out (the engine orders it so).
                Effect::RecordSigned(record) => self.store.put_consensus(&record.to_bytes())?,
                Effect::Persist(certified) => self.persist(&certified)?,
                Effect::Finalized(certified) => self.finalized(&certified).await,
                Effect::SendBlocks { to, from_height } => self.send_blocks(to, from_height).await?,
                Effect::EvidenceFound(evidence) => log_line(&format!(
                    "evidence offender={} height={} round={}",
                    evidence.offender(),
                    evidence.height(),
                    evidence.round()
                )),
                Effect::TxRejected {
                    tx,
                    from: Some(_),
                    reason,
                } if !matches!(reason, LedgerError::DuplicateTx { .. }) => {
                    // A gossiped transaction the pool refused: its sender hears why.
                    if let Some((sender, author, nonce)) = &self.gossiped {
                        let refused = Refused::new(
                            tx.0,
                            Some((author.0, *nonce)),
                            reason.code(),
                            &reason.to_string(),
                        );
                        self.transport.refuse(sender, refused);
                    }
                }
                // A duplicate is not a refusal; the robot agent sends its own again until final.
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

    /// Answers robot `to` from the store: the certified blocks from `from_height` on, as many as
    /// one sync response holds.
    async fn send_blocks(&mut self, to: RobotId, from_height: u64) -> Result<(), NodeError> {
        let last = self
            .store
            .tip()
            .height
            .min(from_height.saturating_add(u64::from(SYNC_BLOCKS_MAX)) - 1);
        let mut blocks = Vec::new();
        for height in from_height.max(1)..=last {
            match chain::read_certified(&self.store, height)? {
                Some(certified) => blocks.push(certified),
                None => break,
            }
        }
        if blocks.is_empty() {
            return Ok(());
        }
        let response = SyncResponse::fill(blocks);
        self.send(Some(to), Message::SyncResponse(response)).await;
        Ok(())
    }

    async fn send(&self, to: Option<RobotId>, message: Message) {
        let envelope = NetMessage {
            team: self.team_hash,
            message,
        };
        let Ok(bytes) = envelope.encode() else {
            // Over its kind's bound: the engine and `SyncResponse::fill` never build one, and no
            // peer would take it; counted, not sent.
            self.transport.record_send_oversize();
            return;
        };
        // A failed send is like a lost message: consensus retransmits (rebroadcast timer) and
        // asks again (sync); the transport counts it.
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

    /// The first proposal of the current height this node holds, for the block's timing.
    fn proposal_seen(&mut self, height: u64) {
        if height == self.engine.height() && self.timing.proposal_unix_ms.is_none() {
            self.timing.proposal_unix_ms = Some(unix_ms());
        }
    }

    fn persist(&mut self, certified: &Verified<CertifiedBlock>) -> Result<(), NodeError> {
        let height = certified.block.height();
        if height <= self.store.tip().height {
            // Already stored; the store's own checks would refuse it, and it is final either way.
            return Ok(());
        }
        let started = std::time::Instant::now();
        let current = self.engine.app().state();
        if current.height() == height {
            self.behind = None;
            chain::persist(&mut self.store, certified, current)?;
        } else {
            // The engine finalized several blocks in one input (a sync response), so its state
            // is already past this block: the digest (and every FULL_SNAPSHOT_EVERY-th block's
            // snapshot) must be of the state after *this* block, or a restart from a store
            // whose tip is this block finds its digest wrong and refuses the store. That state
            // is the stored tip's with this block applied.
            let mut state = match self.behind.take() {
                Some(state) if state.height() + 1 == height => state,
                _ => chain::replay(&self.store, &self.team)?.0,
            };
            state
                .apply_certified(certified)
                .map_err(|source| NodeError::Ledger { height, source })?;
            chain::persist(&mut self.store, certified, &state)?;
            self.behind = Some(state);
        }
        let state = self.engine.app().state();
        self.timing.persist_us = u64::try_from(started.elapsed().as_micros()).unwrap_or(u64::MAX);
        // A block with a join adds a key: check the newcomer's signatures from now on.
        if let Ok(mut verifier) = self.verifier.lock()
            && verifier.keys().len() != state.keys().len()
        {
            verifier.set_keys(state.keys().clone());
        }
        Ok(())
    }

    async fn finalized(&mut self, certified: &Verified<CertifiedBlock>) {
        self.finalized_count += 1;
        let header = &certified.block.header;
        let at_ms = unix_ms();
        log_line(&finalized_line_timed(
            header.height,
            &certified.block.hash(),
            certified.block.txs.len(),
            header.round,
            at_ms,
            std::mem::take(&mut self.timing),
        ));
        self.robot
            .agent_mut()
            .on_block(self.engine.app().state(), &certified.block);
        if let Some(view) = self.foxglove.as_mut() {
            let state = self.engine.app().state();
            let navigability = self.robot.navigability(state);
            view.block(
                at_ms / self.tick_ms.max(1),
                &certified.block,
                state,
                navigability,
            );
        }
        if self.api.is_some() || self.ros2.is_some() {
            let event = crate::robot::finalized_event(&certified.block, at_ms);
            if let Some(ros2) = &self.ros2 {
                ros2.finalized(&event).await;
            }
            if let Some(api) = &self.api {
                api.publish_finalized(event, certified.to_bytes()).await;
            }
        }
    }

    async fn publish_telemetry(&mut self) -> Result<(), NodeError> {
        let state = self.engine.app().state();
        let me = self.me;
        let seen = |r: &navchain_core::Recognition| LandmarkSeen {
            id: u64::from(r.landmark.0),
            quality: r.q(),
        };
        // What the robot reported last, else what the chain holds for it.
        let landmarks = if self.robot.seen().is_empty() {
            state
                .observation(me)
                .map(|o| o.recognitions.iter().map(seen).collect())
                .unwrap_or_default()
        } else {
            self.robot.seen().iter().map(seen).collect()
        };
        let position = self.robot.pose().map(|pose| Position {
            x_m: pose.x_m,
            y_m: pose.y_m,
        });
        let assist = self.robot.assist_stats();
        let navigability = self
            .robot
            .navigability(state)
            .get(me.index())
            .copied()
            .unwrap_or(0.0);
        let sample = Telemetry {
            schema: navchain_net::TELEMETRY_SCHEMA_VERSION,
            team: self.team.team.clone(),
            robot: TeamGenesis::robot_name(me),
            public_key: self.engine.keypair().public().to_hex(),
            position,
            landmarks,
            finalized_height: state.height(),
            stake: state.stake_of(me).to_f64(),
            navigability,
            timestamp_ms: unix_ms(),
            assist,
        };
        // Telemetry is best effort: a lost sample is replaced by the next one.
        let _ = self.transport.publish_telemetry(&sample).await;
        if let Some(view) = self.foxglove.as_mut() {
            view.telemetry(&sample, state);
            view.refresh(unix_ms() / self.tick_ms.max(1), state);
        }
        if let Some(ros2) = self.ros2.as_mut() {
            let now = unix_ms() / self.tick_ms.max(1);
            ros2.telemetry(&mut self.robot, self.engine.app().state(), now)
                .await;
            log_line(&crate::log::ros2_line(&ros2.stats()));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Timers come out in deadline order, and only once due.
    #[test]
    fn timers_fire_in_deadline_order() {
        use navchain_consensus::TimerKind;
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
