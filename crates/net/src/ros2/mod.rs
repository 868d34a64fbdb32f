//! The node's ROS 2 face (docs/ROS2.md): the robot API in ROS 2's terms, spoken over Zenoh
//! with rmw_zenoh's wire conventions, so that ROS 2 tools and navigation stacks running
//! rmw_zenoh see a navchain node as a ROS 2 node, with no ROS install on the node's side.
//!
//! - [`cdr`]: the CDR payloads; [`types`]: the type descriptions and their RIHS01 hashes;
//!   [`wire`]: key expressions, liveliness tokens, GIDs, attachments; [`msgs`]: the messages.
//! - [`Ros2Face`]: one Zenoh session (a peer of the host's rmw_zenoh router, local endpoints
//!   only) holding the ROS 2 node `navchain_<robot>`: its liveliness token, a publisher for each
//!   output, a subscription for each input and the `plan` service, each with its own token.
//!
//! Inputs are checked on Zenoh's thread before they reach the node: the key's type name and
//! hash, the attachment, the size and the CDR. What fails is counted ([`Ros2Stats`]) and
//! dropped, so nothing the node signs ever comes from it.

pub mod cdr;
pub mod msgs;
pub mod types;
pub mod wire;

use std::sync::Arc;
use std::sync::atomic::{AtomicI64, AtomicU64, Ordering};
use std::time::{SystemTime, UNIX_EPOCH};

use tokio::sync::mpsc;
use zenoh::Session;
use zenoh::bytes::Encoding;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::query::{Query, Queryable};
use zenoh::sample::Sample;

use crate::error::NetError;
use types::TypeDesc;
use wire::{Attachment, EntityKind, Gid, NodeName};

/// Largest input payload taken, bytes (an `Observation` of 4096 recognitions is ~33 KB).
pub const ROS2_PAYLOAD_BYTES_MAX: usize = 1 << 20;
/// Inputs waiting for the node before new ones are counted `refused_busy` and dropped.
pub const ROS2_QUEUE_CAPACITY: usize = 256;
/// The history depth every entity declares (rclcpp's default, the QoS chunk of its token).
pub const ROS2_DEPTH: u32 = 10;
/// The `ROS_DOMAIN_ID`s ROS 2 allows.
pub const DOMAIN_ID_MAX: u32 = 232;

/// An output topic of the face.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Output {
    Status,
    Team,
    Routes,
    Blocks,
    Pose,
    Replies,
}

impl Output {
    pub const ALL: [Output; 6] = [
        Output::Status,
        Output::Team,
        Output::Routes,
        Output::Blocks,
        Output::Pose,
        Output::Replies,
    ];

    /// The topic's name relative to the node's namespace.
    pub fn name(self) -> &'static str {
        match self {
            Output::Status => "navchain/status",
            Output::Team => "navchain/team",
            Output::Routes => "navchain/routes",
            Output::Blocks => "navchain/blocks",
            Output::Pose => "navchain/pose",
            Output::Replies => "navchain/replies",
        }
    }

    pub fn type_desc(self) -> TypeDesc {
        match self {
            Output::Status | Output::Team => types::DIAGNOSTIC_ARRAY,
            Output::Routes => types::MARKER_ARRAY,
            Output::Blocks | Output::Replies => types::STRING,
            Output::Pose => types::POSE_STAMPED,
        }
    }
}

/// An input of the face: two topics and a service.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum InputKind {
    Observe,
    Outcome,
    Plan,
}

impl InputKind {
    pub const ALL: [InputKind; 3] = [InputKind::Observe, InputKind::Outcome, InputKind::Plan];

    pub fn name(self) -> &'static str {
        match self {
            InputKind::Observe => "navchain/observe",
            InputKind::Outcome => "navchain/outcome",
            InputKind::Plan => "navchain/plan",
        }
    }

    pub fn type_desc(self) -> TypeDesc {
        match self {
            InputKind::Observe => types::OBSERVATION,
            InputKind::Outcome => types::OUTCOME,
            InputKind::Plan => types::PLAN,
        }
    }
}

/// Where and as what the face runs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Ros2Config {
    pub domain_id: u32,
    /// `/` or `/a/b`.
    pub namespace: String,
    pub node_name: String,
    /// Local endpoints to connect to (the host's rmw_zenoh router) and to listen on.
    pub connect: Vec<String>,
    pub listen: Vec<String>,
}

/// Checks a ROS 2 namespace: `/`, or `/` and chunks of letters, digits and `_` (not starting
/// with a digit) separated by single `/`.
pub fn check_namespace(namespace: &str) -> Result<(), String> {
    if namespace == "/" {
        return Ok(());
    }
    let Some(rest) = namespace.strip_prefix('/') else {
        return Err(format!("{namespace:?} must start with '/'"));
    };
    for chunk in rest.split('/') {
        let ok = chunk
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && chunk.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !ok {
            return Err(format!(
                "{namespace:?}: each part is letters, digits and '_', not starting with a digit, with no empty part or trailing '/'"
            ));
        }
    }
    Ok(())
}

/// Counters of the face (all since open).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Ros2Stats {
    /// Inputs handed to the node: observations, outcomes, plan requests.
    pub observations: u64,
    pub outcomes: u64,
    pub plan_requests: u64,
    /// Dropped: a type name or type hash in the key other than the input's.
    pub refused_type: u64,
    /// Dropped: no attachment, or not rmw_zenoh's 33 bytes.
    pub refused_attachment: u64,
    /// Dropped: the payload is not CDR of the input's type.
    pub refused_cdr: u64,
    /// Dropped: above [`ROS2_PAYLOAD_BYTES_MAX`].
    pub refused_oversize: u64,
    /// Dropped: [`ROS2_QUEUE_CAPACITY`] inputs already waiting.
    pub refused_busy: u64,
    /// Decoded, but refused by the robot API's checks (nothing signed).
    pub refused_request: u64,
    /// Messages published.
    pub published: u64,
}

#[derive(Debug, Default)]
struct Counters {
    observations: AtomicU64,
    outcomes: AtomicU64,
    plan_requests: AtomicU64,
    refused_type: AtomicU64,
    refused_attachment: AtomicU64,
    refused_cdr: AtomicU64,
    refused_oversize: AtomicU64,
    refused_busy: AtomicU64,
    refused_request: AtomicU64,
    published: AtomicU64,
}

fn bump(counter: &AtomicU64) {
    counter.fetch_add(1, Ordering::Relaxed);
}

impl Counters {
    fn snapshot(&self) -> Ros2Stats {
        let get = |c: &AtomicU64| c.load(Ordering::Relaxed);
        Ros2Stats {
            observations: get(&self.observations),
            outcomes: get(&self.outcomes),
            plan_requests: get(&self.plan_requests),
            refused_type: get(&self.refused_type),
            refused_attachment: get(&self.refused_attachment),
            refused_cdr: get(&self.refused_cdr),
            refused_oversize: get(&self.refused_oversize),
            refused_busy: get(&self.refused_busy),
            refused_request: get(&self.refused_request),
            published: get(&self.published),
        }
    }
}

/// The answer to one `plan` call. Dropping it without answering sends no reply.
pub struct PlanCall {
    query: Query,
    key: String,
    attachment: Attachment,
}

impl PlanCall {
    /// Replies with the response (CDR), and the attachment rmw_zenoh's client matches it by:
    /// the request's sequence number and client GID, with this reply's timestamp.
    pub async fn reply(self, response: &msgs::PlanResponse) {
        let attachment = Attachment {
            source_timestamp_ns: now_ns(),
            ..self.attachment
        };
        let _ = self
            .query
            .reply(self.key, response.encode())
            .attachment(attachment.encode())
            .await;
    }
}

/// One input, decoded and checked.
pub enum Ros2Input {
    Observe(msgs::Observation),
    Outcome(msgs::Outcome),
    Plan(msgs::PlanRequest, PlanCall),
}

struct OutputPub {
    publisher: Publisher<'static>,
    gid: Gid,
    sequence: AtomicI64,
}

/// The node's ROS 2 face. See the module docs.
pub struct Ros2Face {
    session: Session,
    node: NodeName,
    counters: Arc<Counters>,
    outputs: Vec<(Output, OutputPub)>,
    _subscribers: Vec<Subscriber<()>>,
    _queryable: Queryable<()>,
    _tokens: Vec<LivelinessToken>,
}

fn now_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
        .unwrap_or(0)
}

/// The Zenoh config of the face: a peer, as rmw_zenoh's sessions are (gossip scouting on, so
/// that the router introduces the ROS nodes of this host; multicast off), on local endpoints.
fn face_zenoh_config(config: &Ros2Config) -> Result<zenoh::Config, NetError> {
    for endpoint in &config.connect {
        crate::api::check_local_endpoint("ros2.connect", endpoint)?;
    }
    for endpoint in &config.listen {
        crate::api::check_local_endpoint("ros2.listen", endpoint)?;
    }
    let mut zconfig = zenoh::Config::default();
    let list = |v: &[String]| serde_json::to_string(v).unwrap_or_default();
    let entries: [(&'static str, String); 7] = [
        ("mode", "\"peer\"".into()),
        ("connect/endpoints", list(&config.connect)),
        ("listen/endpoints", list(&config.listen)),
        ("scouting/multicast/enabled", "false".into()),
        ("scouting/gossip/enabled", "true".into()),
        (
            "transport/link/rx/max_message_size",
            crate::config::TRANSPORT_MESSAGE_BYTES_MAX.to_string(),
        ),
        ("adminspace/enabled", "false".into()),
    ];
    crate::config::insert_all(&mut zconfig, entries)?;
    Ok(zconfig)
}

/// The checks every input goes through on Zenoh's thread: the key's type and hash, the
/// attachment, the size. Returns the attachment.
fn check_input(
    counters: &Counters,
    kind: InputKind,
    key: &str,
    payload_len: usize,
    attachment: Option<Vec<u8>>,
) -> Option<Attachment> {
    let desc = kind.type_desc();
    let (dds, hash) = (types::dds_name(&desc), types::rihs01(&desc));
    let mut chunks = key.rsplit('/');
    let (got_hash, got_type) = (chunks.next(), chunks.next());
    if got_hash != Some(hash.as_str()) || got_type != Some(dds.as_str()) {
        bump(&counters.refused_type);
        return None;
    }
    let Some(attachment) = attachment.and_then(|a| Attachment::decode(&a).ok()) else {
        bump(&counters.refused_attachment);
        return None;
    };
    if payload_len > ROS2_PAYLOAD_BYTES_MAX {
        bump(&counters.refused_oversize);
        return None;
    }
    Some(attachment)
}

fn queue(counters: &Counters, sender: &mpsc::Sender<Ros2Input>, input: Ros2Input) {
    let counter = match &input {
        Ros2Input::Observe(_) => &counters.observations,
        Ros2Input::Outcome(_) => &counters.outcomes,
        Ros2Input::Plan(..) => &counters.plan_requests,
    };
    match sender.try_send(input) {
        Ok(()) => bump(counter),
        Err(_) => bump(&counters.refused_busy),
    }
}

fn on_sample(
    counters: &Counters,
    sender: &mpsc::Sender<Ros2Input>,
    kind: InputKind,
    sample: &Sample,
) {
    let payload = sample.payload();
    let attachment = sample.attachment().map(|a| a.to_bytes().to_vec());
    if check_input(
        counters,
        kind,
        sample.key_expr().as_str(),
        payload.len(),
        attachment,
    )
    .is_none()
    {
        return;
    }
    let bytes = payload.to_bytes();
    let input = match kind {
        InputKind::Observe => msgs::Observation::decode(&bytes).map(Ros2Input::Observe),
        InputKind::Outcome => msgs::Outcome::decode(&bytes).map(Ros2Input::Outcome),
        // The service is a queryable (`on_query`), never a subscription.
        InputKind::Plan => return,
    };
    match input {
        Ok(input) => queue(counters, sender, input),
        Err(_) => bump(&counters.refused_cdr),
    }
}

fn on_query(counters: &Counters, sender: &mpsc::Sender<Ros2Input>, key: &str, query: Query) {
    let payload = query
        .payload()
        .map(|p| p.to_bytes().to_vec())
        .unwrap_or_default();
    let attachment = query.attachment().map(|a| a.to_bytes().to_vec());
    let Some(attachment) = check_input(
        counters,
        InputKind::Plan,
        query.key_expr().as_str(),
        payload.len(),
        attachment,
    ) else {
        return;
    };
    match msgs::PlanRequest::decode(&payload) {
        Ok(request) => {
            let call = PlanCall {
                query,
                key: key.to_string(),
                attachment,
            };
            queue(counters, sender, Ros2Input::Plan(request, call));
        }
        Err(_) => bump(&counters.refused_cdr),
    }
}

impl Ros2Face {
    /// Opens the face: the session, the node's token, and each output, input and the service
    /// with its token. Inputs arrive on the returned queue, at most [`ROS2_QUEUE_CAPACITY`].
    pub async fn open(
        config: &Ros2Config,
    ) -> Result<(Ros2Face, mpsc::Receiver<Ros2Input>), NetError> {
        check_namespace(&config.namespace).map_err(|reason| NetError::Config {
            key: "ros2.namespace",
            reason,
        })?;
        if config.domain_id > DOMAIN_ID_MAX {
            return Err(NetError::Config {
                key: "ros2.domain_id",
                reason: format!("{} is above {DOMAIN_ID_MAX}", config.domain_id),
            });
        }
        let session =
            zenoh::open(face_zenoh_config(config)?)
                .await
                .map_err(|e| NetError::Open {
                    listen: config.listen.clone(),
                    reason: e.to_string(),
                })?;
        let node = NodeName {
            domain_id: config.domain_id,
            zid: session.zid().to_string(),
            node_id: 0,
            namespace: config.namespace.clone(),
            name: config.node_name.clone(),
        };
        let declare = |what: &'static str, key: &str| {
            let key = key.to_string();
            move |e: zenoh::Error| NetError::Declare {
                what,
                key,
                reason: e.to_string(),
            }
        };
        let mut tokens = Vec::new();
        let node_token = node.node_token();
        tokens.push(
            session
                .liveliness()
                .declare_token(&node_token)
                .await
                .map_err(declare("liveliness token", &node_token))?,
        );
        let mut entity_id = 0u32;
        let mut entity = |kind: EntityKind, name: &str, desc: &TypeDesc| {
            entity_id += 1;
            let fqn = node.qualify(name);
            let (dds, hash) = (types::dds_name(desc), types::rihs01(desc));
            let token = node.entity_token(entity_id, kind, &fqn, &dds, &hash, ROS2_DEPTH);
            let key = wire::topic_keyexpr(node.domain_id, &fqn, &dds, &hash);
            (token, key)
        };
        let counters = Arc::new(Counters::default());
        let mut outputs = Vec::new();
        let mut entities = Vec::new();
        for output in Output::ALL {
            let (token, key) = entity(EntityKind::Publisher, output.name(), &output.type_desc());
            let publisher = session
                .declare_publisher(key.clone())
                .encoding(Encoding::ZENOH_BYTES)
                .await
                .map_err(declare("publisher", &key))?;
            outputs.push((
                output,
                OutputPub {
                    publisher,
                    gid: wire::gid_of(&token),
                    sequence: AtomicI64::new(1),
                },
            ));
            entities.push(token);
        }
        let (sender, receiver) = mpsc::channel(ROS2_QUEUE_CAPACITY);
        let mut subscribers = Vec::new();
        for kind in [InputKind::Observe, InputKind::Outcome] {
            let (token, key) = entity(EntityKind::Subscription, kind.name(), &kind.type_desc());
            // Any type and hash under the topic's name, so that a wrong one is counted.
            let fqn = node.qualify(kind.name());
            let any = format!("{}/{}/*/*", node.domain_id, fqn.trim_start_matches('/'));
            let (counters, sender) = (Arc::clone(&counters), sender.clone());
            subscribers.push(
                session
                    .declare_subscriber(&any)
                    .callback(move |sample: Sample| on_sample(&counters, &sender, kind, &sample))
                    .await
                    .map_err(declare("subscriber", &key))?,
            );
            entities.push(token);
        }
        let (token, key) = entity(
            EntityKind::Service,
            InputKind::Plan.name(),
            &InputKind::Plan.type_desc(),
        );
        let fqn = node.qualify(InputKind::Plan.name());
        let any = format!("{}/{}/*/*", node.domain_id, fqn.trim_start_matches('/'));
        let queryable = {
            let (counters, sender, reply_key) = (Arc::clone(&counters), sender, key.clone());
            session
                .declare_queryable(&any)
                .complete(true)
                .callback(move |query: Query| on_query(&counters, &sender, &reply_key, query))
                .await
                .map_err(declare("queryable", &key))?
        };
        entities.push(token);
        for token in entities {
            tokens.push(
                session
                    .liveliness()
                    .declare_token(&token)
                    .await
                    .map_err(declare("liveliness token", &token))?,
            );
        }
        Ok((
            Ros2Face {
                session,
                node,
                counters,
                outputs,
                _subscribers: subscribers,
                _queryable: queryable,
                _tokens: tokens,
            },
            receiver,
        ))
    }

    /// The ROS 2 node this face is.
    pub fn node(&self) -> &NodeName {
        &self.node
    }

    pub fn stats(&self) -> Ros2Stats {
        self.counters.snapshot()
    }

    /// Counts an input the robot API refused (nothing was signed for it).
    pub fn count_refused_request(&self) {
        bump(&self.counters.refused_request);
    }

    /// Publishes one CDR message on `output`, with its attachment. Best effort, as ROS 2's
    /// volatile topics are.
    pub async fn publish(&self, output: Output, cdr: Vec<u8>) {
        let Some((_, out)) = self.outputs.iter().find(|(o, _)| *o == output) else {
            return;
        };
        let attachment = Attachment {
            sequence_number: out.sequence.fetch_add(1, Ordering::Relaxed),
            source_timestamp_ns: now_ns(),
            gid: out.gid,
        };
        if out
            .publisher
            .put(cdr)
            .attachment(attachment.encode())
            .await
            .is_ok()
        {
            bump(&self.counters.published);
        }
    }

    /// Closes the session (its tokens go away, so ROS 2 tools see the node leave).
    pub async fn close(self) {
        let _ = self.session.close().await;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn namespaces_follow_ros2s_rules() {
        for good in ["/", "/r0", "/team_a/r0", "/_x"] {
            check_namespace(good).unwrap();
        }
        for bad in ["", "r0", "/r0/", "//r0", "/0r", "/r-0", "/r 0"] {
            assert!(check_namespace(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_wrong_type_hash_or_attachment_is_counted_not_passed() {
        // Proves the checks that run before any decoding: the key's type hash, the attachment.
        let counters = Counters::default();
        let desc = InputKind::Observe.type_desc();
        let good_key = wire::topic_keyexpr(
            0,
            "/navchain/observe",
            &types::dds_name(&desc),
            &types::rihs01(&desc),
        );
        let attachment = Attachment {
            sequence_number: 1,
            source_timestamp_ns: 2,
            gid: [3; 16],
        }
        .encode();
        assert!(
            check_input(
                &counters,
                InputKind::Observe,
                &good_key,
                10,
                Some(attachment.clone())
            )
            .is_some()
        );
        let wrong = format!(
            "0/navchain/observe/{}/RIHS01_{}",
            types::dds_name(&desc),
            "0".repeat(64)
        );
        assert!(
            check_input(
                &counters,
                InputKind::Observe,
                &wrong,
                10,
                Some(attachment.clone())
            )
            .is_none()
        );
        assert!(check_input(&counters, InputKind::Observe, &good_key, 10, None).is_none());
        assert!(
            check_input(
                &counters,
                InputKind::Observe,
                &good_key,
                ROS2_PAYLOAD_BYTES_MAX + 1,
                Some(attachment)
            )
            .is_none()
        );
        let stats = counters.snapshot();
        assert_eq!(
            (
                stats.refused_type,
                stats.refused_attachment,
                stats.refused_oversize
            ),
            (1, 1, 1)
        );
    }
}
