//! `Transport`: one robot's Zenoh session, carrying opaque ledger bytes.
//!
//! The ledger owns the message encoding (docs/FORMAT.md); this module owns where the bytes go
//! (keys), how big they may be (limits), what happens to bad ones (dropped and counted) and
//! telemetry. Inbound handling runs in this order, so a bad peer costs us as little as possible:
//!
//! 1. size: above the channel's bound, drop (`dropped_oversize`) before copying the payload;
//! 2. key: the sender chunk must be a valid robot id (`dropped_bad_key`);
//! 3. decode: the caller's decoder, guarded against panics (`dropped_malformed`,
//!    `dropped_wrong_team`, `dropped_bad_signature`);
//! 4. queue: a queue bounded in messages and in payload bytes; when full, the message is
//!    dropped (`dropped_queue_full`) because Zenoh's receive task must never wait on a slow
//!    consumer. On the transaction channel a node may ask to hear of each such drop (with
//!    the sender and the bytes), so that it can tell the sender (`crate::refusal`).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex as SyncMutex};
use std::time::Duration;

use tokio::sync::{Mutex, mpsc};
use zenoh::Session;
use zenoh::bytes::Encoding;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::query::{Query, Queryable};
use zenoh::sample::{Locality, Sample, SampleKind};

use crate::api::ApiAnswer;
use crate::config::{
    ALIVE_QUERY_TIMEOUT_MS, ASSIST_BYTES_MAX, ASSIST_QUEUE_CAPACITY, Limits, NetConfig,
};
use crate::error::NetError;
use crate::keys;
use crate::refusal::{
    QUEUE_FULL, REFUSAL_BYTES_MAX, REFUSAL_SCHEMA_VERSION, REFUSALS_PER_MESSAGE_MAX, RefusalBook,
    Refusals, Refused,
};
use crate::stats::{Counters, NetStats, Reject, bump};
use crate::telemetry::Telemetry;

/// The inbound channels, each with its own key, bound and queue.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    /// `navchain/<team>/consensus/all/*` and `navchain/<team>/consensus/to/<me>/*`.
    Consensus,
    /// `navchain/<team>/tx/*`.
    Tx,
    /// `navchain/<team>/telemetry/*`.
    Telemetry,
    /// `navchain/<team>/refused/<me>/*`.
    Refusal,
}

/// One accepted inbound message.
#[derive(Debug, Clone, PartialEq)]
pub struct Received<M> {
    pub channel: Channel,
    /// The robot chunk of the key it arrived on. Informational: the ledger trusts signatures,
    /// not key names, for who authored a message.
    pub from: String,
    /// The payload size in bytes, as received.
    pub size_bytes: usize,
    pub message: M,
}

/// A bounded queue of decoded inbound messages. Dropping it undeclares its subscribers.
pub struct Inbound<M> {
    receiver: mpsc::Receiver<Received<M>>,
    /// Payload bytes of the messages in the queue (shared with the channel's [`Filter`]).
    queued_bytes: Arc<AtomicUsize>,
    _subscribers: Vec<Subscriber<()>>,
}

impl<M> Inbound<M> {
    /// The next message; `None` once the transport is closed.
    pub async fn recv(&mut self) -> Option<Received<M>> {
        let received = self.receiver.recv().await;
        self.taken(received)
    }

    /// The next message if one is queued now.
    pub fn try_recv(&mut self) -> Option<Received<M>> {
        let received = self.receiver.try_recv().ok();
        self.taken(received)
    }

    /// The next message, or `None` after `timeout`.
    pub async fn recv_timeout(&mut self, timeout: Duration) -> Option<Received<M>> {
        let received = tokio::time::timeout(timeout, self.receiver.recv())
            .await
            .ok()
            .flatten();
        self.taken(received)
    }

    /// Payload bytes waiting in the queue now.
    pub fn queued_bytes(&self) -> usize {
        self.queued_bytes.load(Ordering::Relaxed)
    }

    fn taken(&self, received: Option<Received<M>>) -> Option<Received<M>> {
        if let Some(message) = &received {
            self.queued_bytes
                .fetch_sub(message.size_bytes, Ordering::Relaxed);
        }
        received
    }
}

/// An ask of the Assist agreement from a teammate (docs/NETWORK.md section 6), decoded by the
/// caller's decoder, with the means to answer it.
pub struct AssistQuery<M> {
    /// The asker's key chunk (informational: the ask's signature says who asked).
    pub from: String,
    pub message: M,
    pub reply: QueryReply,
}

/// The answer to one query from a teammate. Dropped unanswered, the asker times out.
pub struct QueryReply {
    query: Query,
}

impl QueryReply {
    /// Answers with `bytes`.
    pub async fn ok(self, bytes: Vec<u8>) {
        let key = self.query.key_expr().clone();
        let _ = self.query.reply(key, bytes).await;
    }

    /// Answers with an error reply of `bytes`.
    pub async fn err(self, bytes: Vec<u8>) {
        let _ = self.query.reply_err(bytes).await;
    }
}

/// The asks this robot answers, decoded. Dropping it undeclares the queryable.
pub struct AssistInbound<M> {
    receiver: mpsc::Receiver<AssistQuery<M>>,
    _queryable: Queryable<()>,
}

impl<M> AssistInbound<M> {
    /// The next ask; `None` once the transport is closed.
    pub async fn recv(&mut self) -> Option<AssistQuery<M>> {
        self.receiver.recv().await
    }
}

/// A liveliness change of one robot of the team.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AliveEvent {
    pub robot: String,
    /// `true` when its token appeared, `false` when it went away (closed or lost its link).
    pub online: bool,
}

/// A stream of liveliness changes. Dropping it undeclares the liveliness subscriber.
pub struct AliveWatch {
    receiver: mpsc::Receiver<AliveEvent>,
    _subscriber: Subscriber<()>,
}

impl AliveWatch {
    /// The next change; `None` once the transport is closed.
    pub async fn recv(&mut self) -> Option<AliveEvent> {
        self.receiver.recv().await
    }

    /// The next change, or `None` after `timeout`.
    pub async fn recv_timeout(&mut self, timeout: Duration) -> Option<AliveEvent> {
        tokio::time::timeout(timeout, self.receiver.recv())
            .await
            .ok()
            .flatten()
    }
}

/// A channel's decoder: (sender chunk of the key, payload) to message or reason to drop.
type KeyedDecoder<M> = dyn Fn(&str, &[u8]) -> Result<M, Reject> + Send + Sync;
/// What a channel does with a message its full queue dropped: (sender chunk, payload).
type OnFull = dyn Fn(&str, &[u8]) + Send + Sync;

/// The inbound pipeline of one channel: bound, decoder, counters, queue.
struct Filter<M> {
    channel: Channel,
    bytes_max: usize,
    /// Most payload bytes the queue may hold, and what it holds now.
    queue_bytes_max: usize,
    queued_bytes: Arc<AtomicUsize>,
    counters: Arc<Counters>,
    decode: Box<KeyedDecoder<M>>,
    on_full: Option<Box<OnFull>>,
    sender: mpsc::Sender<Received<M>>,
}

impl<M> Filter<M> {
    fn accept(&self, sample: &Sample) {
        let size_bytes = sample.payload().len();
        if size_bytes > self.bytes_max {
            bump(&self.counters.dropped_oversize);
            return;
        }
        let Some(from) = keys::last_chunk(sample.key_expr().as_str()) else {
            bump(&self.counters.dropped_bad_key);
            return;
        };
        // The byte budget first, before the copy and the decode: a full queue costs nothing.
        // The bytes are reserved at once (callbacks run on several threads) and given back on
        // every path that queues nothing; the receiver gives them back when it takes one.
        let before = self.queued_bytes.fetch_add(size_bytes, Ordering::Relaxed);
        if before.saturating_add(size_bytes) > self.queue_bytes_max {
            self.queued_bytes.fetch_sub(size_bytes, Ordering::Relaxed);
            bump(&self.counters.dropped_queue_full);
            if let Some(on_full) = &self.on_full {
                on_full(from, &sample.payload().to_bytes());
            }
            return;
        }
        let bytes = sample.payload().to_bytes();
        // A decoder bug must not take down Zenoh's receive task: treat a panic as malformed.
        let decoded = catch_unwind(AssertUnwindSafe(|| (self.decode)(from, &bytes)))
            .unwrap_or(Err(Reject::Malformed));
        let queued = match decoded {
            Ok(message) => {
                let received = Received {
                    channel: self.channel,
                    from: from.to_string(),
                    size_bytes,
                    message,
                };
                match self.sender.try_send(received) {
                    Ok(()) => {
                        bump(&self.counters.received);
                        true
                    }
                    Err(_) => {
                        bump(&self.counters.dropped_queue_full);
                        if let Some(on_full) = &self.on_full {
                            on_full(from, &bytes);
                        }
                        false
                    }
                }
            }
            Err(reason) => {
                self.counters.reject(reason);
                false
            }
        };
        if !queued {
            self.queued_bytes.fetch_sub(size_bytes, Ordering::Relaxed);
        }
    }
}

/// One robot's connection to its team.
pub struct Transport {
    session: Session,
    team: String,
    robot: String,
    limits: Limits,
    counters: Arc<Counters>,
    consensus_publisher: Publisher<'static>,
    tx_publisher: Publisher<'static>,
    telemetry_publisher: Publisher<'static>,
    alive_token: Mutex<Option<LivelinessToken>>,
    /// Refusals of transactions waiting to go to their senders ([`Transport::flush_refusals`]).
    refusals: Arc<SyncMutex<RefusalBook>>,
}

impl Transport {
    /// Opens the Zenoh session described by `config`. Connect endpoints that are not up yet
    /// are retried in the background, so peers may start in any order.
    pub async fn open(config: NetConfig) -> Result<Transport, NetError> {
        let zenoh_config = config.to_zenoh()?;
        let session = zenoh::open(zenoh_config)
            .await
            .map_err(|e| NetError::Open {
                listen: config.listen.clone(),
                reason: e.to_string(),
            })?;
        let team = config.team;
        let robot = config.robot;
        // Consensus is small, latency-bound and must not be lost: high priority, express
        // (no batching delay), and block rather than drop when the link is congested.
        let consensus_publisher = declare_publisher(
            &session,
            keys::consensus_broadcast(&team, &robot),
            Priority::DataHigh,
            CongestionControl::Block,
            true,
        )
        .await?;
        // Transactions are throughput-bound: batched by Zenoh, still never dropped locally.
        let tx_publisher = declare_publisher(
            &session,
            keys::tx(&team, &robot),
            Priority::Data,
            CongestionControl::Block,
            false,
        )
        .await?;
        // Telemetry is for watchers; a lost sample is replaced by the next one.
        let telemetry_publisher = declare_publisher(
            &session,
            keys::telemetry(&team, &robot),
            Priority::DataLow,
            CongestionControl::Drop,
            false,
        )
        .await?;
        Ok(Transport {
            session,
            team,
            robot,
            limits: config.limits,
            counters: Arc::new(Counters::default()),
            consensus_publisher,
            tx_publisher,
            telemetry_publisher,
            alive_token: Mutex::new(None),
            refusals: Arc::new(SyncMutex::new(RefusalBook::default())),
        })
    }

    pub fn team(&self) -> &str {
        &self.team
    }

    pub fn robot(&self) -> &str {
        &self.robot
    }

    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// A snapshot of the counters.
    pub fn stats(&self) -> NetStats {
        self.counters.snapshot()
    }

    /// Counts a message the node refused after the transport handed it over (for example a
    /// signature that failed batch verification), so all drops show in one place.
    pub fn record_reject(&self, reason: Reject) {
        self.counters.reject(reason);
    }

    /// Counts an outbound message the node refused to send because it is over its channel's
    /// bound (no peer would take it), so that it does not vanish silently.
    pub fn record_send_oversize(&self) {
        bump(&self.counters.send_oversize);
    }

    /// Sends a consensus message to every robot of the team.
    pub async fn publish_consensus(&self, bytes: Vec<u8>) -> Result<(), NetError> {
        self.check_outbound("consensus message", &bytes, self.limits.consensus_bytes_max)?;
        let key = self.consensus_publisher.key_expr().to_string();
        self.consensus_publisher.put(bytes).await.map_err(|e| {
            bump(&self.counters.send_failed);
            NetError::Send {
                key,
                reason: e.to_string(),
            }
        })?;
        bump(&self.counters.published);
        Ok(())
    }

    /// Sends a consensus message to one robot only.
    pub async fn send_consensus_to(&self, robot: &str, bytes: Vec<u8>) -> Result<(), NetError> {
        keys::check_chunk("robot", robot)?;
        self.check_outbound("consensus message", &bytes, self.limits.consensus_bytes_max)?;
        let key = keys::consensus_direct(&self.team, robot, &self.robot);
        self.session
            .put(&key, bytes)
            .priority(Priority::DataHigh)
            .congestion_control(CongestionControl::Block)
            .express(true)
            .await
            .map_err(|e| {
                bump(&self.counters.send_failed);
                NetError::Send {
                    key,
                    reason: e.to_string(),
                }
            })?;
        bump(&self.counters.published);
        Ok(())
    }

    /// Gossips a transaction message (one encoded transaction or batch) to the team.
    pub async fn publish_tx(&self, bytes: Vec<u8>) -> Result<(), NetError> {
        self.check_outbound("transaction message", &bytes, self.limits.tx_bytes_max)?;
        let key = self.tx_publisher.key_expr().to_string();
        self.tx_publisher.put(bytes).await.map_err(|e| {
            bump(&self.counters.send_failed);
            NetError::Send {
                key,
                reason: e.to_string(),
            }
        })?;
        bump(&self.counters.published);
        Ok(())
    }

    /// Publishes this robot's telemetry as JSON on `navchain/<team>/telemetry/<robot>`.
    pub async fn publish_telemetry(&self, telemetry: &Telemetry) -> Result<(), NetError> {
        let telemetry_error = |reason: String| NetError::Telemetry {
            robot: telemetry.robot.clone(),
            reason,
        };
        if telemetry.robot != self.robot || telemetry.team != self.team {
            return Err(telemetry_error(format!(
                "document is for {}/{} but this transport is {}/{}",
                telemetry.team, telemetry.robot, self.team, self.robot
            )));
        }
        let bytes = telemetry
            .to_json()
            .map_err(|e| telemetry_error(e.to_string()))?;
        self.check_outbound("telemetry", &bytes, self.limits.telemetry_bytes_max)?;
        let key = self.telemetry_publisher.key_expr().to_string();
        self.telemetry_publisher
            .put(bytes)
            .encoding(Encoding::APPLICATION_JSON)
            .await
            .map_err(|e| {
                bump(&self.counters.send_failed);
                NetError::Send {
                    key,
                    reason: e.to_string(),
                }
            })?;
        bump(&self.counters.published);
        Ok(())
    }

    /// Puts raw bytes on any key. For tests and tools that must send what an honest robot
    /// never would (malformed, oversize, wrong-team, badly signed messages); no bound applies.
    pub async fn put_raw(&self, key: &str, bytes: Vec<u8>) -> Result<(), NetError> {
        self.session
            .put(key, bytes)
            .congestion_control(CongestionControl::Block)
            .await
            .map_err(|e| {
                bump(&self.counters.send_failed);
                NetError::Send {
                    key: key.to_string(),
                    reason: e.to_string(),
                }
            })?;
        bump(&self.counters.published);
        Ok(())
    }

    /// Receives consensus messages (broadcast and addressed to this robot) through `decode`.
    pub async fn subscribe_consensus<M, D>(&self, decode: D) -> Result<Inbound<M>, NetError>
    where
        M: Send + 'static,
        D: Fn(&[u8]) -> Result<M, Reject> + Send + Sync + 'static,
    {
        let key_exprs = vec![
            keys::consensus_broadcast_any(&self.team),
            keys::consensus_direct_any(&self.team, &self.robot),
        ];
        let bytes_max = self.limits.consensus_bytes_max;
        self.subscribe_payload(Channel::Consensus, key_exprs, bytes_max, decode)
            .await
    }

    /// Receives the team's transaction messages through `decode`.
    pub async fn subscribe_tx<M, D>(&self, decode: D) -> Result<Inbound<M>, NetError>
    where
        M: Send + 'static,
        D: Fn(&[u8]) -> Result<M, Reject> + Send + Sync + 'static,
    {
        let key_exprs = vec![keys::tx_any(&self.team)];
        let bytes_max = self.limits.tx_bytes_max;
        self.subscribe_payload(Channel::Tx, key_exprs, bytes_max, decode)
            .await
    }

    /// [`Transport::subscribe_tx`], and every transaction message the full queue drops is
    /// refused to its sender as `queue_full`, once for each id `tx_ids` finds in its bytes (a
    /// message it finds none in is not a transaction, and is only counted).
    pub async fn subscribe_tx_refusing<M, D, I>(
        &self,
        decode: D,
        tx_ids: I,
    ) -> Result<Inbound<M>, NetError>
    where
        M: Send + 'static,
        D: Fn(&[u8]) -> Result<M, Reject> + Send + Sync + 'static,
        I: Fn(&[u8]) -> Vec<[u8; 32]> + Send + Sync + 'static,
    {
        let book = Arc::clone(&self.refusals);
        let on_full = move |from: &str, bytes: &[u8]| {
            let ids = tx_ids(bytes);
            if ids.is_empty() {
                return;
            }
            if let Ok(mut book) = book.lock() {
                for id in ids {
                    book.add(
                        from,
                        Refused::new(
                            id,
                            None,
                            QUEUE_FULL,
                            "the node's inbound transaction queue is full (it is overloaded); send it again later",
                        ),
                    );
                }
            }
        };
        let key_exprs = vec![keys::tx_any(&self.team)];
        let bytes_max = self.limits.tx_bytes_max;
        self.subscribe_with(
            Channel::Tx,
            key_exprs,
            bytes_max,
            move |_, bytes| decode(bytes),
            Some(Box::new(on_full)),
        )
        .await
    }

    /// Notes that `sender`'s transaction was refused; it goes out with the next
    /// [`Transport::flush_refusals`].
    pub fn refuse(&self, sender: &str, refused: Refused) {
        match self.refusals.lock() {
            Ok(mut book) => book.add(sender, refused),
            Err(_) => bump(&self.counters.refusals_lost),
        }
    }

    /// Puts every waiting refusal to its sender, on `navchain/<team>/refused/<sender>/<me>`,
    /// at most [`REFUSALS_PER_MESSAGE_MAX`] per document.
    pub async fn flush_refusals(&self) {
        let (waiting, lost) = match self.refusals.lock() {
            Ok(mut book) if !book.is_empty() => (book.take(), book.take_lost()),
            Ok(mut book) => (Vec::new(), book.take_lost()),
            Err(_) => (Vec::new(), 0),
        };
        self.counters
            .refusals_lost
            .fetch_add(lost, Ordering::Relaxed);
        for (sender, refused, unlisted) in waiting {
            let key = keys::refused(&self.team, &sender, &self.robot);
            let mut chunks: Vec<Vec<Refused>> = refused
                .chunks(REFUSALS_PER_MESSAGE_MAX)
                .map(<[Refused]>::to_vec)
                .collect();
            if chunks.is_empty() {
                chunks.push(Vec::new());
            }
            for (i, chunk) in chunks.into_iter().enumerate() {
                let listed = chunk.len() as u64;
                let unlisted = if i == 0 { unlisted } else { 0 };
                let doc = Refusals {
                    schema: REFUSAL_SCHEMA_VERSION,
                    team: self.team.clone(),
                    node: self.robot.clone(),
                    refused: chunk,
                    unlisted,
                };
                let sent = match doc.to_json() {
                    Ok(bytes) if bytes.len() <= REFUSAL_BYTES_MAX => self
                        .session
                        .put(&key, bytes)
                        .encoding(Encoding::APPLICATION_JSON)
                        .priority(Priority::Data)
                        .congestion_control(CongestionControl::Block)
                        .await
                        .is_ok(),
                    _ => false,
                };
                if sent {
                    bump(&self.counters.published);
                    self.counters
                        .refusals_sent
                        .fetch_add(listed, Ordering::Relaxed);
                    self.counters
                        .refusals_unlisted
                        .fetch_add(unlisted, Ordering::Relaxed);
                } else {
                    bump(&self.counters.send_failed);
                    self.counters
                        .refusals_lost
                        .fetch_add(listed + unlisted, Ordering::Relaxed);
                }
            }
        }
    }

    /// Receives the nodes' refusals of the transactions this transport sent
    /// (`navchain/<team>/refused/<me>/*`), parsed and checked ([`Refusals::from_json`]).
    pub async fn subscribe_refusals(&self) -> Result<Inbound<Refusals>, NetError> {
        let key_exprs = vec![keys::refused_any(&self.team, &self.robot)];
        self.subscribe(
            Channel::Refusal,
            key_exprs,
            REFUSAL_BYTES_MAX,
            Refusals::from_json,
        )
        .await
    }

    /// [`Transport::subscribe`] with a decoder of the payload alone (the key expression it came
    /// on does not matter to it).
    async fn subscribe_payload<M, D>(
        &self,
        channel: Channel,
        key_exprs: Vec<String>,
        bytes_max: usize,
        decode: D,
    ) -> Result<Inbound<M>, NetError>
    where
        M: Send + 'static,
        D: Fn(&[u8]) -> Result<M, Reject> + Send + Sync + 'static,
    {
        self.subscribe(channel, key_exprs, bytes_max, move |_, bytes| decode(bytes))
            .await
    }

    /// Receives the other robots' telemetry, parsed and checked ([`Telemetry::from_json`]).
    pub async fn subscribe_telemetry(&self) -> Result<Inbound<Telemetry>, NetError> {
        let key_exprs = vec![format!(
            "{}/{}/*",
            keys::team_prefix(&self.team),
            keys::TELEMETRY
        )];
        let bytes_max = self.limits.telemetry_bytes_max;
        self.subscribe(
            Channel::Telemetry,
            key_exprs,
            bytes_max,
            Telemetry::from_json,
        )
        .await
    }

    async fn subscribe<M, D>(
        &self,
        channel: Channel,
        key_exprs: Vec<String>,
        bytes_max: usize,
        decode: D,
    ) -> Result<Inbound<M>, NetError>
    where
        M: Send + 'static,
        D: Fn(&str, &[u8]) -> Result<M, Reject> + Send + Sync + 'static,
    {
        self.subscribe_with(channel, key_exprs, bytes_max, decode, None)
            .await
    }

    async fn subscribe_with<M, D>(
        &self,
        channel: Channel,
        key_exprs: Vec<String>,
        bytes_max: usize,
        decode: D,
        on_full: Option<Box<OnFull>>,
    ) -> Result<Inbound<M>, NetError>
    where
        M: Send + 'static,
        D: Fn(&str, &[u8]) -> Result<M, Reject> + Send + Sync + 'static,
    {
        let (sender, receiver) = mpsc::channel(self.limits.inbound_queue_capacity);
        let queued_bytes = Arc::new(AtomicUsize::new(0));
        let filter = Arc::new(Filter {
            channel,
            bytes_max,
            queue_bytes_max: self.limits.inbound_queue_bytes_max,
            queued_bytes: Arc::clone(&queued_bytes),
            counters: Arc::clone(&self.counters),
            decode: Box::new(decode),
            on_full,
            sender,
        });
        let mut subscribers = Vec::with_capacity(key_exprs.len());
        for key in key_exprs {
            let filter = Arc::clone(&filter);
            let subscriber = self
                .session
                .declare_subscriber(&key)
                // Our own messages are handled locally by the node, never looped back.
                .allowed_origin(Locality::Remote)
                .callback(move |sample| filter.accept(&sample))
                .await
                .map_err(|e| NetError::Declare {
                    what: "subscriber",
                    key: key.clone(),
                    reason: e.to_string(),
                })?;
            subscribers.push(subscriber);
        }
        Ok(Inbound {
            receiver,
            queued_bytes,
            _subscribers: subscribers,
        })
    }

    /// Answers the Assist agreement's asks to this robot (`navchain/<team>/assist/<me>/*`):
    /// each ask is bounded ([`ASSIST_BYTES_MAX`]), its sender chunk checked, decoded (and
    /// its signature checked) by `decode` on Zenoh's thread, and queued (at most
    /// [`ASSIST_QUEUE_CAPACITY`]; a full queue drops the ask, counted, and the asker times
    /// out).
    pub async fn serve_assist<M, D>(&self, decode: D) -> Result<AssistInbound<M>, NetError>
    where
        M: Send + 'static,
        D: Fn(&[u8]) -> Result<M, Reject> + Send + Sync + 'static,
    {
        let key = keys::assist_any(&self.team, &self.robot);
        let (sender, receiver) = mpsc::channel(ASSIST_QUEUE_CAPACITY);
        let counters = Arc::clone(&self.counters);
        let queryable = self
            .session
            .declare_queryable(&key)
            .allowed_origin(Locality::Remote)
            .callback(move |query: Query| {
                let size = query.payload().map_or(0, |p| p.len());
                if size > ASSIST_BYTES_MAX {
                    bump(&counters.dropped_oversize);
                    return;
                }
                let Some(from) = keys::last_chunk(query.key_expr().as_str()).map(str::to_string)
                else {
                    bump(&counters.dropped_bad_key);
                    return;
                };
                let bytes = query
                    .payload()
                    .map(|p| p.to_bytes().to_vec())
                    .unwrap_or_default();
                let decoded = catch_unwind(AssertUnwindSafe(|| decode(&bytes)))
                    .unwrap_or(Err(Reject::Malformed));
                match decoded {
                    Ok(message) => {
                        let ask = AssistQuery {
                            from,
                            message,
                            reply: QueryReply { query },
                        };
                        match sender.try_send(ask) {
                            Ok(()) => bump(&counters.received),
                            Err(_) => bump(&counters.dropped_queue_full),
                        }
                    }
                    Err(reason) => counters.reject(reason),
                }
            })
            .await
            .map_err(|e| NetError::Declare {
                what: "queryable",
                key: key.clone(),
                reason: e.to_string(),
            })?;
        Ok(AssistInbound {
            receiver,
            _queryable: queryable,
        })
    }

    /// Sends an ask (`bytes`) to robot `helper` and waits up to `timeout` for its answer.
    pub async fn ask_assist(
        &self,
        helper: &str,
        bytes: Vec<u8>,
        timeout: Duration,
    ) -> Result<ApiAnswer, NetError> {
        keys::check_chunk("robot", helper)?;
        self.check_outbound("assist ask", &bytes, ASSIST_BYTES_MAX)?;
        let key = keys::assist(&self.team, helper, &self.robot);
        bump(&self.counters.published);
        crate::api::query_once(&self.session, key, bytes, timeout).await
    }

    /// Declares this robot's liveliness token `navchain/<team>/alive/<robot>` (idempotent).
    /// The token disappears when the transport closes or the process dies.
    pub async fn declare_alive(&self) -> Result<(), NetError> {
        let mut token = self.alive_token.lock().await;
        if token.is_none() {
            let key = keys::alive(&self.team, &self.robot);
            let declared = self
                .session
                .liveliness()
                .declare_token(&key)
                .await
                .map_err(|e| NetError::Declare {
                    what: "liveliness token",
                    key,
                    reason: e.to_string(),
                })?;
            *token = Some(declared);
        }
        Ok(())
    }

    /// Watches the team's liveliness tokens. Robots already online are reported first.
    pub async fn watch_alive(&self) -> Result<AliveWatch, NetError> {
        let key = keys::alive_any(&self.team);
        let (sender, receiver) = mpsc::channel(self.limits.inbound_queue_capacity);
        let counters = Arc::clone(&self.counters);
        let subscriber = self
            .session
            .liveliness()
            .declare_subscriber(&key)
            .history(true)
            .callback(move |sample| {
                let Some(robot) = keys::last_chunk(sample.key_expr().as_str()) else {
                    bump(&counters.dropped_bad_key);
                    return;
                };
                let event = AliveEvent {
                    robot: robot.to_string(),
                    online: sample.kind() == SampleKind::Put,
                };
                if sender.try_send(event).is_err() {
                    bump(&counters.dropped_queue_full);
                }
            })
            .await
            .map_err(|e| NetError::Declare {
                what: "liveliness subscriber",
                key: key.clone(),
                reason: e.to_string(),
            })?;
        Ok(AliveWatch {
            receiver,
            _subscriber: subscriber,
        })
    }

    /// The robots of the team online now (this one included once it declared its token),
    /// sorted.
    pub async fn alive_robots(&self) -> Result<Vec<String>, NetError> {
        let key = keys::alive_any(&self.team);
        let replies = self
            .session
            .liveliness()
            .get(&key)
            .timeout(Duration::from_millis(ALIVE_QUERY_TIMEOUT_MS))
            .await
            .map_err(|e| NetError::Query {
                key: key.clone(),
                reason: e.to_string(),
            })?;
        let mut robots = Vec::new();
        while let Ok(reply) = replies.recv_async().await {
            if let Ok(sample) = reply.result()
                && let Some(robot) = keys::last_chunk(sample.key_expr().as_str())
            {
                robots.push(robot.to_string());
            }
        }
        robots.sort();
        robots.dedup();
        Ok(robots)
    }

    /// Closes the session: peers see this robot's token go away at once.
    pub async fn close(self) -> Result<(), NetError> {
        if let Some(token) = self.alive_token.lock().await.take() {
            // Undeclaring first tells peers right away; a failure here is harmless because
            // closing the session removes the token too.
            let _ = token.undeclare().await;
        }
        self.session.close().await.map_err(|e| NetError::Close {
            reason: e.to_string(),
        })
    }

    fn check_outbound(
        &self,
        what: &'static str,
        bytes: &[u8],
        bytes_max: usize,
    ) -> Result<(), NetError> {
        if bytes.len() > bytes_max {
            bump(&self.counters.send_oversize);
            return Err(NetError::OutboundTooLarge {
                what,
                key: keys::team_prefix(&self.team),
                size_bytes: bytes.len(),
                bytes_max,
            });
        }
        Ok(())
    }
}

async fn declare_publisher(
    session: &Session,
    key: String,
    priority: Priority,
    congestion_control: CongestionControl,
    express: bool,
) -> Result<Publisher<'static>, NetError> {
    session
        .declare_publisher(key.clone())
        .priority(priority)
        .congestion_control(congestion_control)
        .express(express)
        .await
        .map_err(|e| NetError::Declare {
            what: "publisher",
            key,
            reason: e.to_string(),
        })
}
