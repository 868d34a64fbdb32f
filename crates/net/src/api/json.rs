//! The robot API's JSON documents (docs/ROBOT_API.md gives each with an example).
//!
//! Requests refuse unknown fields, so a misspelt field is an error that names it rather than a
//! value silently ignored. Robots are their genesis positions (`0, 1, ...`; the key chunk of
//! robot `i` is `r<i>`), landmarks their world indices, qualities numbers in (0, 1], stakes and
//! navigability decimal numbers.

use serde::{Deserialize, Serialize};

/// Version of these documents, in the `status` reply's `schema` field.
pub const API_SCHEMA_VERSION: u32 = 1;

/// One landmark the robot recognizes, with its match quality in (0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecognitionJson {
    pub landmark: u32,
    pub quality: f64,
}

/// Where the robot is, in the team's world frame (metres; yaw in radians, counter-clockwise
/// from +x), when it knows.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pose {
    pub x_m: f64,
    pub y_m: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yaw_rad: Option<f64>,
}

/// `observe`: what the robot recognizes now.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObserveRequest {
    pub recognitions: Vec<RecognitionJson>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose: Option<Pose>,
}

/// The reply to `observe` and `outcome`: the transaction the node signed and submitted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Submitted {
    /// The transaction id (blake3 of its bytes and signatures), 64 hex characters.
    pub tx: String,
    pub nonce: u64,
    /// The node's logical time the transaction carries.
    pub tick: u64,
    /// `outcome` only: the claim the outcome contradicts, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contradicted: Option<ClaimJson>,
}

/// A robot's claim that it sees a landmark.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClaimJson {
    pub claimant: u32,
    pub landmark: u32,
}

fn default_planner() -> String {
    "pos".to_string()
}

/// `plan`: a route to `goal`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanRequest {
    pub goal: u32,
    /// `bfs`, `rsc` or `pos` (the default).
    #[serde(default = "default_planner")]
    pub planner: String,
    #[serde(default)]
    pub robust: bool,
}

/// A route: robots `[this robot, r_1, ..., r_k]` and landmarks `[l_0, ..., l_k]`, where `r_i`
/// and `r_{i+1}` both claim `l_i` and `r_k` claims `l_k`, the goal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RouteJson {
    pub robots: Vec<u32>,
    pub landmarks: Vec<u32>,
    /// Robust routes: every landmark each hop may fall back on, best first.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub hop_landmarks: Vec<Vec<u32>>,
    #[serde(default)]
    pub hops: usize,
    /// The route's reliability in (0, 1] (the product `pos` maximizes).
    #[serde(default)]
    pub reliability: f64,
    /// The tick of each route robot's finalized observation the route rests on.
    #[serde(default)]
    pub observed_ticks: Vec<u64>,
}

/// The reply to `plan`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanReply {
    /// The finalized height planned on.
    pub height: u64,
    pub found: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub route: Option<RouteJson>,
    /// When not found: `no_observation`, `goal_unseen` or `unreachable`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detail: Option<String>,
}

/// The route an outcome is about: the `robots` and `landmarks` of a plan reply's route (its
/// other fields may be sent back too and are ignored).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RouteRef {
    pub robots: Vec<u32>,
    pub landmarks: Vec<u32>,
}

/// `outcome`: how a route went.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutcomeRequest {
    pub route: RouteRef,
    /// `reached` or `failed`.
    pub result: String,
    /// `failed`: the hop it failed at (0-based; the route's hop count is the last hop, to the
    /// goal).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hop: Option<u32>,
    /// `failed`: the landmark found absent, when one was (a blocked landmark is no lie: leave
    /// it out).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub absent_landmark: Option<u32>,
    /// `failed`: who claimed the absent landmark, if the robot knows (by default the robot it
    /// homed toward).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub claimant: Option<u32>,
}

/// `tx`: where one transaction this node signed is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TxRequest {
    pub id: String,
}

/// The reply to `tx`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TxReply {
    pub id: String,
    /// `pending`, `final`, `dropped` (another transaction took its nonce) or `unknown` (not
    /// signed by this node, or forgotten).
    pub status: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height: Option<u64>,
}

/// `block`: one finalized block (the reply is its certified-block bytes, docs/FORMAT.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlockRequest {
    pub height: u64,
}

/// `member`: the robot joins a new identity with a bond, leaves, or unbonds (docs/ROBOT_API.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MemberRequest {
    /// `join`, `leave` or `unbond`.
    pub op: String,
    /// `join`: the new identity's ed25519 public key, 64 hex characters.
    #[serde(default)]
    pub key: Option<String>,
    /// `join`: the stake moved to it from this robot's, in stake units.
    #[serde(default)]
    pub bond: Option<f64>,
}

/// The Assist agreement's counters (also in telemetry).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AssistStats {
    pub asks_sent: u64,
    pub offers_received: u64,
    pub cosigned: u64,
    pub declined: u64,
    pub refused_by_peer: u64,
    pub unanswered: u64,
    pub asks_received: u64,
    pub offers_made: u64,
    pub refused_not_seen: u64,
    pub refused_no_observation: u64,
    pub refused_rate_limited: u64,
    pub refused_busy: u64,
    pub refused_invalid: u64,
    pub offers_filled: u64,
}

/// One robot of the team in a `status` reply.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeamRobot {
    pub id: u32,
    /// Its key chunk, `r<id>`.
    pub robot: String,
    pub stake: f64,
    pub navigability: f64,
    pub committee: bool,
    /// The tick of its latest finalized observation, if it has one.
    pub observed_tick: Option<u64>,
}

/// The reply to `status`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StatusReply {
    /// [`API_SCHEMA_VERSION`].
    pub schema: u32,
    pub team: String,
    pub robot: String,
    pub id: u32,
    pub finalized_height: u64,
    /// The node's logical time now.
    pub tick: u64,
    pub stake: f64,
    pub navigability: f64,
    /// The nonce the robot's next transaction takes, and how many wait for a block.
    pub next_nonce: u64,
    pub pending_txs: usize,
    /// The pose last reported with an observation.
    pub pose: Option<Pose>,
    pub robots: Vec<TeamRobot>,
    pub assist: AssistStats,
}

/// A transaction in a [`FinalizedEvent`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TxSummary {
    pub id: String,
    /// `Observe`, `Assist`, `NavOutcome`, `Evidence` or `Member`.
    pub kind: String,
    pub author: u32,
    pub nonce: u64,
}

/// Published on `<prefix>/events` for every finalized block.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FinalizedEvent {
    /// Always `finalized`.
    pub event: String,
    pub height: u64,
    pub hash: String,
    pub round: u32,
    pub proposer: u32,
    /// The block's logical timestamp.
    pub timestamp: u64,
    /// Unix milliseconds when this node found it final.
    pub final_unix_ms: u64,
    pub txs: Vec<TxSummary>,
}

/// An error reply: `error` is a code (`bad_request`, `too_large`, `busy`, `unknown_operation`,
/// `internal`), `field` where the request is wrong, `message` one sentence for people.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ErrorReply {
    pub error: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
    pub message: String,
}

impl ErrorReply {
    pub fn new(error: &str, field: Option<&str>, message: impl Into<String>) -> ErrorReply {
        ErrorReply {
            error: error.to_string(),
            field: field.map(str::to_string),
            message: message.into(),
        }
    }

    /// The JSON text sent.
    pub fn to_json(&self) -> Vec<u8> {
        serde_json::to_vec(self).unwrap_or_default()
    }
}
