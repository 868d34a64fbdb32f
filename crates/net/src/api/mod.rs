//! The robot API's transport (docs/ROBOT_API.md): the local interface between one robot's own
//! software and its node.
//!
//! It is a Zenoh session of its own, apart from the team's: it listens on one endpoint that only
//! the robot's host can reach (a Unix socket, made readable and writable by its owner only, or
//! a loopback TCP port), connects nowhere, and scouts for nobody. The team session never
//! carries an API key, so no teammate can make a node sign anything: a query for another
//! robot's API on the team network finds no queryable and gets no answer.
//!
//! Under `navchain/<team>/api/<robot>`:
//! - queries `observe`, `plan`, `outcome`, `status`, `tx` (a JSON request as the query payload,
//!   one JSON reply, or a JSON error reply) and `block` (JSON request, certified-block bytes
//!   back);
//! - publications `events` (JSON, one per finalized block) and `blocks` (certified-block bytes,
//!   one per finalized block).
//!
//! [`ApiServer`] is the node's side; [`ApiClient`] a robot's (the testnet's driver, the
//! benchmarks and the tests use it; a client in any language follows docs/ROBOT_API.md).

pub mod json;

use std::net::IpAddr;
use std::path::PathBuf;
use std::str::FromStr;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use tokio::sync::mpsc;
use zenoh::Session;
use zenoh::Wait;
use zenoh::bytes::Encoding;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::query::{Query, Queryable};

use crate::error::NetError;
use crate::keys;

/// Largest request payload taken, in bytes (an `observe` of the most recognitions an `Observe`
/// may carry is about 200 KB of JSON).
pub const API_REQUEST_BYTES_MAX: usize = 1 << 20;
/// Requests queued for the node before new ones are answered `busy`.
pub const API_QUEUE_CAPACITY: usize = 1024;
/// How long a client waits for an answer by default.
pub const API_TIMEOUT_MS: u64 = 10_000;

/// The operations of the API, by the last chunk of their key.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ApiOp {
    Observe,
    Plan,
    Outcome,
    Status,
    Tx,
    Block,
    Member,
}

impl ApiOp {
    pub const ALL: [ApiOp; 7] = [
        ApiOp::Observe,
        ApiOp::Plan,
        ApiOp::Outcome,
        ApiOp::Status,
        ApiOp::Tx,
        ApiOp::Block,
        ApiOp::Member,
    ];

    pub fn name(self) -> &'static str {
        match self {
            ApiOp::Observe => "observe",
            ApiOp::Plan => "plan",
            ApiOp::Outcome => "outcome",
            ApiOp::Status => "status",
            ApiOp::Tx => "tx",
            ApiOp::Block => "block",
            ApiOp::Member => "member",
        }
    }

    pub fn from_name(name: &str) -> Option<ApiOp> {
        ApiOp::ALL.into_iter().find(|op| op.name() == name)
    }
}

/// Checks that `endpoint` is reachable from this host only: `unixsock-stream/<path>`, or
/// `tcp/<loopback address>:<port>` (`127.0.0.0/8`, `[::1]`, `localhost`).
pub fn check_local_endpoint(field: &'static str, endpoint: &str) -> Result<(), NetError> {
    let bad = |why: &str| NetError::LocalEndpoint {
        field,
        endpoint: endpoint.to_string(),
        why: why.to_string(),
    };
    let parsed = zenoh::config::EndPoint::from_str(endpoint)
        .map_err(|_| bad("expected unixsock-stream/<path> or tcp/127.0.0.1:<port>"))?;
    let address = parsed.address();
    let address = address.as_str();
    match parsed.protocol().as_str() {
        "unixsock-stream" if !address.is_empty() => Ok(()),
        "tcp" => {
            let host = address
                .rsplit_once(':')
                .map(|(host, _)| host)
                .ok_or_else(|| bad("a tcp endpoint needs host:port"))?;
            let host = host.trim_start_matches('[').trim_end_matches(']');
            let local =
                host == "localhost" || IpAddr::from_str(host).is_ok_and(|ip| ip.is_loopback());
            if local {
                Ok(())
            } else {
                Err(bad(
                    "other hosts could reach it; use a Unix socket or a loopback address (127.0.0.1)",
                ))
            }
        }
        _ => Err(bad(
            "expected unixsock-stream/<path> or tcp/127.0.0.1:<port>",
        )),
    }
}

/// The Unix socket path of an endpoint, if it is one.
fn socket_path(endpoint: &str) -> Option<PathBuf> {
    endpoint.strip_prefix("unixsock-stream/").map(PathBuf::from)
}

/// The Zenoh config of a robot API session: listen on `listen` (server) or connect to it
/// (client), nothing else: no scouting, no admin space.
fn api_zenoh_config(endpoint: &str, server: bool) -> Result<zenoh::Config, NetError> {
    let mut config = zenoh::Config::default();
    let endpoints = serde_json::to_string(&[endpoint]).unwrap_or_default();
    let entries: [(&'static str, String); 7] = [
        (
            "mode",
            if server { "\"peer\"" } else { "\"client\"" }.into(),
        ),
        (
            if server {
                "listen/endpoints"
            } else {
                "connect/endpoints"
            },
            endpoints,
        ),
        ("scouting/multicast/enabled", "false".into()),
        ("scouting/gossip/enabled", "false".into()),
        (
            "transport/link/rx/max_message_size",
            crate::config::TRANSPORT_MESSAGE_BYTES_MAX.to_string(),
        ),
        ("adminspace/enabled", "false".into()),
        ("timestamping/enabled", "false".into()),
    ];
    crate::config::insert_all(&mut config, entries)?;
    Ok(config)
}

/// Counters of the API's traffic (all since open).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct ApiStats {
    /// Requests handed to the node.
    pub requests: u64,
    /// Requests above [`API_REQUEST_BYTES_MAX`], answered `too_large`.
    pub refused_oversize: u64,
    /// Requests on an unknown operation, answered `unknown_operation`.
    pub refused_unknown: u64,
    /// Requests that found the queue full, answered `busy`.
    pub refused_busy: u64,
}

#[derive(Debug, Default)]
struct ApiCounters {
    requests: AtomicU64,
    refused_oversize: AtomicU64,
    refused_unknown: AtomicU64,
    refused_busy: AtomicU64,
}

impl ApiCounters {
    fn snapshot(&self) -> ApiStats {
        let get = |c: &AtomicU64| c.load(Ordering::Relaxed);
        ApiStats {
            requests: get(&self.requests),
            refused_oversize: get(&self.refused_oversize),
            refused_unknown: get(&self.refused_unknown),
            refused_busy: get(&self.refused_busy),
        }
    }
}

fn bump(counter: &AtomicU64) {
    counter.fetch_add(1, Ordering::Relaxed);
}

/// The answer to one request. Dropping it without answering sends no reply (the client times
/// out): always answer.
pub struct ApiReply {
    query: Query,
}

impl ApiReply {
    /// A JSON reply.
    pub async fn json(self, bytes: Vec<u8>) {
        let key = self.query.key_expr().clone();
        let _ = self
            .query
            .reply(key, bytes)
            .encoding(Encoding::APPLICATION_JSON)
            .await;
    }

    /// A binary reply (the certified block of `block`).
    pub async fn bytes(self, bytes: Vec<u8>) {
        let key = self.query.key_expr().clone();
        let _ = self
            .query
            .reply(key, bytes)
            .encoding(Encoding::APPLICATION_OCTET_STREAM)
            .await;
    }

    /// A JSON error reply ([`json::ErrorReply`]).
    pub async fn error(self, error: &json::ErrorReply) {
        let _ = self
            .query
            .reply_err(error.to_json())
            .encoding(Encoding::APPLICATION_JSON)
            .await;
    }

    fn error_now(self, error: &json::ErrorReply) {
        let _ = self
            .query
            .reply_err(error.to_json())
            .encoding(Encoding::APPLICATION_JSON)
            .wait();
    }
}

/// One request from the robot's software.
pub struct ApiRequest {
    pub op: ApiOp,
    pub payload: Vec<u8>,
    pub reply: ApiReply,
}

/// The node's side of the robot API.
pub struct ApiServer {
    session: Session,
    prefix: String,
    endpoint: String,
    counters: Arc<ApiCounters>,
    events: Publisher<'static>,
    blocks: Publisher<'static>,
    _queryable: Queryable<()>,
}

impl ApiServer {
    /// Opens the API of robot `robot` of team `team` on `listen` (checked by
    /// [`check_local_endpoint`]). Requests arrive on the returned queue, at most
    /// [`API_QUEUE_CAPACITY`] waiting.
    pub async fn open(
        listen: &str,
        team: &str,
        robot: &str,
    ) -> Result<(ApiServer, mpsc::Receiver<ApiRequest>), NetError> {
        keys::check_chunk("team", team)?;
        keys::check_chunk("robot", robot)?;
        check_local_endpoint("robot_api.listen", listen)?;
        let session = zenoh::open(api_zenoh_config(listen, true)?)
            .await
            .map_err(|e| NetError::Open {
                listen: vec![listen.to_string()],
                reason: e.to_string(),
            })?;
        if let Some(path) = socket_path(listen) {
            // Only the robot's own user may connect (a Unix socket needs write permission).
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600));
        }
        let prefix = keys::api_prefix(team, robot);
        let counters = Arc::new(ApiCounters::default());
        let (sender, receiver) = mpsc::channel(API_QUEUE_CAPACITY);
        let queryable = {
            let counters = Arc::clone(&counters);
            let key = format!("{prefix}/*");
            session
                .declare_queryable(&key)
                .callback(move |query: Query| accept(&counters, &sender, query))
                .await
                .map_err(|e| NetError::Declare {
                    what: "queryable",
                    key: key.clone(),
                    reason: e.to_string(),
                })?
        };
        let publisher = |topic: &str| {
            let key = format!("{prefix}/{topic}");
            let session = &session;
            async move {
                session
                    .declare_publisher(key.clone())
                    .await
                    .map_err(|e| NetError::Declare {
                        what: "publisher",
                        key,
                        reason: e.to_string(),
                    })
            }
        };
        let events = publisher("events").await?;
        let blocks = publisher("blocks").await?;
        Ok((
            ApiServer {
                session,
                prefix,
                endpoint: listen.to_string(),
                counters,
                events,
                blocks,
                _queryable: queryable,
            },
            receiver,
        ))
    }

    /// `navchain/<team>/api/<robot>`.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    pub fn endpoint(&self) -> &str {
        &self.endpoint
    }

    pub fn stats(&self) -> ApiStats {
        self.counters.snapshot()
    }

    /// Publishes a finalized block's event (JSON) and its certified-block bytes. Best effort:
    /// a client that misses one asks `block` for it.
    pub async fn publish_finalized(&self, event_json: Vec<u8>, certified: Vec<u8>) {
        let _ = self
            .events
            .put(event_json)
            .encoding(Encoding::APPLICATION_JSON)
            .await;
        let _ = self
            .blocks
            .put(certified)
            .encoding(Encoding::APPLICATION_OCTET_STREAM)
            .await;
    }

    /// Closes the session (and removes its Unix socket).
    pub async fn close(self) {
        let _ = self.session.close().await;
    }
}

/// The queryable's callback: bound, operation, queue. Never blocks Zenoh's thread.
fn accept(counters: &ApiCounters, sender: &mpsc::Sender<ApiRequest>, query: Query) {
    let op = query
        .key_expr()
        .as_str()
        .rsplit('/')
        .next()
        .and_then(ApiOp::from_name);
    let Some(op) = op else {
        bump(&counters.refused_unknown);
        let name = query.key_expr().as_str().to_string();
        let names: Vec<&str> = ApiOp::ALL.iter().map(|op| op.name()).collect();
        ApiReply { query }.error_now(&json::ErrorReply::new(
            "unknown_operation",
            None,
            format!("{name}: the operations are {}", names.join(", ")),
        ));
        return;
    };
    let size = query.payload().map_or(0, |p| p.len());
    if size > API_REQUEST_BYTES_MAX {
        bump(&counters.refused_oversize);
        ApiReply { query }.error_now(&json::ErrorReply::new(
            "too_large",
            None,
            format!("the request is {size} bytes, above the bound of {API_REQUEST_BYTES_MAX}"),
        ));
        return;
    }
    let payload = query
        .payload()
        .map(|p| p.to_bytes().to_vec())
        .unwrap_or_default();
    let request = ApiRequest {
        op,
        payload,
        reply: ApiReply { query },
    };
    match sender.try_send(request) {
        Ok(()) => bump(&counters.requests),
        Err(
            mpsc::error::TrySendError::Full(request) | mpsc::error::TrySendError::Closed(request),
        ) => {
            bump(&counters.refused_busy);
            request.reply.error_now(&json::ErrorReply::new(
                "busy",
                None,
                format!("{API_QUEUE_CAPACITY} requests are waiting for this node; retry shortly"),
            ));
        }
    }
}

/// A publication of the node received (`events` or `blocks`). Dropping it unsubscribes.
pub struct ApiFeed {
    receiver: mpsc::Receiver<Vec<u8>>,
    _subscriber: Subscriber<()>,
}

impl ApiFeed {
    /// The next publication if one is waiting now.
    pub fn try_recv(&mut self) -> Option<Vec<u8>> {
        self.receiver.try_recv().ok()
    }

    /// The next publication, or `None` after `timeout`.
    pub async fn recv_timeout(&mut self, timeout: Duration) -> Option<Vec<u8>> {
        tokio::time::timeout(timeout, self.receiver.recv())
            .await
            .ok()
            .flatten()
    }
}

/// What one API call returned: a reply, or an error reply (both as bytes).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ApiAnswer {
    Ok(Vec<u8>),
    Err(Vec<u8>),
}

/// One Zenoh query: `payload` to `key`, and the first reply within `timeout` (a reply or an
/// error reply); `NetError::Query` when none came.
pub(crate) async fn query_once(
    session: &Session,
    key: String,
    payload: Vec<u8>,
    timeout: Duration,
) -> Result<ApiAnswer, NetError> {
    let replies = session
        .get(&key)
        .payload(payload)
        .timeout(timeout)
        .await
        .map_err(|e| NetError::Query {
            key: key.clone(),
            reason: e.to_string(),
        })?;
    match replies.recv_async().await {
        Ok(reply) => Ok(match reply.result() {
            Ok(sample) => ApiAnswer::Ok(sample.payload().to_bytes().to_vec()),
            Err(error) => ApiAnswer::Err(error.payload().to_bytes().to_vec()),
        }),
        Err(_) => Err(NetError::Query {
            key,
            reason: format!("no answer within {} ms", timeout.as_millis()),
        }),
    }
}

/// A robot's side of its node's API.
pub struct ApiClient {
    session: Session,
    prefix: String,
}

impl ApiClient {
    /// Connects to the API of robot `robot` of team `team` at `endpoint`, retrying for up to
    /// `wait` while the node starts.
    pub async fn connect(
        endpoint: &str,
        team: &str,
        robot: &str,
        wait: Duration,
    ) -> Result<ApiClient, NetError> {
        keys::check_chunk("team", team)?;
        keys::check_chunk("robot", robot)?;
        check_local_endpoint("endpoint", endpoint)?;
        let deadline = tokio::time::Instant::now() + wait;
        loop {
            match zenoh::open(api_zenoh_config(endpoint, false)?).await {
                Ok(session) => {
                    return Ok(ApiClient {
                        session,
                        prefix: keys::api_prefix(team, robot),
                    });
                }
                Err(e) if tokio::time::Instant::now() >= deadline => {
                    return Err(NetError::Open {
                        listen: vec![endpoint.to_string()],
                        reason: e.to_string(),
                    });
                }
                Err(_) => tokio::time::sleep(Duration::from_millis(100)).await,
            }
        }
    }

    /// Calls `op` with `payload`; `NetError::Query` when no answer came within `timeout`.
    pub async fn call(
        &self,
        op: ApiOp,
        payload: Vec<u8>,
        timeout: Duration,
    ) -> Result<ApiAnswer, NetError> {
        let key = format!("{}/{}", self.prefix, op.name());
        query_once(&self.session, key, payload, timeout).await
    }

    /// Calls `op` with a JSON request and parses the JSON reply (or error reply).
    pub async fn call_json<Q: serde::Serialize, R: serde::de::DeserializeOwned>(
        &self,
        op: ApiOp,
        request: &Q,
        timeout: Duration,
    ) -> Result<Result<R, json::ErrorReply>, NetError> {
        let payload = serde_json::to_vec(request).map_err(|e| NetError::Query {
            key: op.name().to_string(),
            reason: e.to_string(),
        })?;
        let unreadable = |e: serde_json::Error| NetError::Query {
            key: op.name().to_string(),
            reason: format!("unreadable answer: {e}"),
        };
        match self.call(op, payload, timeout).await? {
            ApiAnswer::Ok(bytes) => serde_json::from_slice(&bytes).map(Ok).map_err(unreadable),
            ApiAnswer::Err(bytes) => serde_json::from_slice(&bytes).map(Err).map_err(unreadable),
        }
    }

    /// Receives what the node publishes on `topic` (`events` or `blocks`), at most
    /// `capacity` waiting (later ones are dropped until the receiver catches up).
    pub async fn subscribe(&self, topic: &str, capacity: usize) -> Result<ApiFeed, NetError> {
        let key = format!("{}/{topic}", self.prefix);
        let (sender, receiver) = mpsc::channel(capacity.max(1));
        let subscriber = self
            .session
            .declare_subscriber(&key)
            .callback(move |sample| {
                let _ = sender.try_send(sample.payload().to_bytes().to_vec());
            })
            .await
            .map_err(|e| NetError::Declare {
                what: "subscriber",
                key,
                reason: e.to_string(),
            })?;
        Ok(ApiFeed {
            receiver,
            _subscriber: subscriber,
        })
    }

    pub async fn close(self) {
        let _ = self.session.close().await;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_local_endpoints_are_taken() {
        // Proves the API never listens where another host could reach it.
        for good in [
            "unixsock-stream//tmp/r0.sock",
            "tcp/127.0.0.1:7600",
            "tcp/127.8.9.1:7600",
            "tcp/[::1]:7600",
            "tcp/localhost:7600",
        ] {
            check_local_endpoint("listen", good).unwrap();
        }
        for bad in [
            "tcp/0.0.0.0:7600",
            "tcp/192.168.1.4:7600",
            "tcp/[::]:7600",
            "udp/127.0.0.1:7600",
            "tcp/robot.local:7600",
            "127.0.0.1:7600",
        ] {
            let err = check_local_endpoint("robot_api.listen", bad).unwrap_err();
            let text = err.to_string();
            assert!(
                text.contains("robot_api.listen") && text.contains(bad),
                "{text}"
            );
        }
    }

    #[test]
    fn operations_have_their_documented_names() {
        // Proves the key chunks docs/ROBOT_API.md lists.
        let names: Vec<&str> = ApiOp::ALL.iter().map(|op| op.name()).collect();
        assert_eq!(
            names,
            [
                "observe", "plan", "outcome", "status", "tx", "block", "member"
            ]
        );
        for op in ApiOp::ALL {
            assert_eq!(ApiOp::from_name(op.name()), Some(op));
        }
        assert_eq!(ApiOp::from_name("sign"), None);
    }
}
