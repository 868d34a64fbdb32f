//! The robot side of a node: the robot API's requests (docs/ROBOT_API.md) turned into the
//! robot agent's decisions (`navchain_consensus::robot`), route queries on the finalized state
//! (`navchain_plan::LedgerRoutes`), and the replies.
//!
//! Nothing here does I/O: the host hands in a request and the finalized state, and gets back
//! the reply and the transactions to submit. What the node signs is the agent's to decide.

use navchain_consensus::robot::{AgentError, OutcomeReport, ReportedResult, RobotAgent, TxStatus};
use navchain_core::{Hash, LandmarkId, Quality, Recognition, RobotId};
use navchain_ledger::block::Block;
use navchain_ledger::mempool::Pooled;
use navchain_ledger::state::State;
use navchain_ledger::tx::TxKind;
use navchain_net::api::ApiOp;
use navchain_net::api::json::{
    API_SCHEMA_VERSION, AssistStats, BlockRequest, ClaimJson, ErrorReply, FinalizedEvent,
    MemberRequest, ObserveRequest, OutcomeRequest, PlanReply, PlanRequest, Pose, RouteJson,
    StatusReply, Submitted, TeamRobot, TxReply, TxRequest, TxSummary,
};
use navchain_plan::{FirstHand, LedgerRoutes, PlanError, PlannerKind, RscParams, planning_digest};
use serde::de::DeserializeOwned;

use crate::files::TeamGenesis;

/// A reply to the robot's software.
#[derive(Debug, Clone, PartialEq)]
pub enum Reply {
    Json(Vec<u8>),
    Bytes(Vec<u8>),
    Error(ErrorReply),
}

/// What handling one request produced: the reply, and the transactions to submit (signed by
/// the agent for this robot).
#[derive(Debug)]
pub struct Handled {
    pub reply: Reply,
    pub submit: Vec<Pooled>,
}

impl Handled {
    fn error(error: ErrorReply) -> Handled {
        Handled {
            reply: Reply::Error(error),
            submit: Vec::new(),
        }
    }
}

fn bad_request(field: &str, message: impl Into<String>) -> ErrorReply {
    ErrorReply::new("bad_request", Some(field), message)
}

/// Parses a JSON request; an error names the field serde names (or the document).
fn parse<T: DeserializeOwned>(op: ApiOp, payload: &[u8]) -> Result<T, ErrorReply> {
    let text = if payload.is_empty() { b"{}" } else { payload };
    serde_json::from_slice(text).map_err(|e| {
        let message = e.to_string();
        let field = message
            .split('`')
            .nth(1)
            .filter(|_| message.contains("field"))
            .unwrap_or("(request)")
            .to_string();
        bad_request(&field, format!("{} request: {message}", op.name()))
    })
}

fn json<T: serde::Serialize>(value: &T) -> Reply {
    match serde_json::to_vec(value) {
        Ok(bytes) => Reply::Json(bytes),
        Err(e) => Reply::Error(ErrorReply::new("internal", None, e.to_string())),
    }
}

fn agent_error(error: AgentError) -> ErrorReply {
    match error {
        AgentError::BadRequest { field, reason } => bad_request(&field, reason),
        busy @ AgentError::Busy { .. } => ErrorReply::new("busy", None, busy.to_string()),
    }
}

/// The robot's side of its node. See the module docs.
pub struct RobotSide {
    agent: RobotAgent,
    team: String,
    pose: Option<Pose>,
    /// The recognitions of the last observation, for telemetry.
    seen: Vec<Recognition>,
    routes: Option<LedgerRoutes>,
    rsc: RscParams,
    /// The teammates this robot caught lying (in the outcomes it reported): its routes avoid
    /// them for the ledger's outcome window.
    first_hand: FirstHand,
    /// Every robot's navigability at a height, and the planning digest of that state (the
    /// scoring reads the same inputs).
    navigability: (u64, Hash, Vec<f64>),
}

impl RobotSide {
    pub fn new(agent: RobotAgent, team: String, state: &State) -> RobotSide {
        RobotSide {
            agent,
            team,
            pose: None,
            seen: Vec::new(),
            routes: None,
            rsc: RscParams::default(),
            first_hand: FirstHand::default(),
            navigability: (state.height(), planning_digest(state), state.navigability()),
        }
    }

    pub fn agent(&self) -> &RobotAgent {
        &self.agent
    }

    pub fn agent_mut(&mut self) -> &mut RobotAgent {
        &mut self.agent
    }

    /// The pose last reported with an observation.
    pub fn pose(&self) -> Option<Pose> {
        self.pose
    }

    /// The recognitions of the last observation (none before the first).
    pub fn seen(&self) -> &[Recognition] {
        &self.seen
    }

    /// Every robot's navigability on `state` (computed again only when a block changed what
    /// it is computed from).
    pub fn navigability(&mut self, state: &State) -> &[f64] {
        if self.navigability.0 != state.height() {
            let digest = planning_digest(state);
            if digest != self.navigability.1 {
                self.navigability.2 = state.navigability();
            }
            self.navigability.0 = state.height();
            self.navigability.1 = digest;
        }
        &self.navigability.2
    }

    /// Handles one API request on the finalized `state` at logical time `now`; `block_at`
    /// reads a finalized block's certified bytes from the store.
    pub fn handle(
        &mut self,
        op: ApiOp,
        payload: &[u8],
        state: &State,
        now: u64,
        block_at: impl Fn(u64) -> Result<Option<Vec<u8>>, String>,
    ) -> Handled {
        let result = match op {
            ApiOp::Observe => self.observe(payload, state, now),
            ApiOp::Plan => self.plan(payload, state),
            ApiOp::Outcome => self.outcome(payload, state, now),
            ApiOp::Status => self.status(payload, state, now),
            ApiOp::Tx => self.tx(payload),
            ApiOp::Block => Self::block(payload, state, block_at),
            ApiOp::Member => self.member(payload, state),
        };
        result.unwrap_or_else(Handled::error)
    }

    fn observe(&mut self, payload: &[u8], state: &State, now: u64) -> Result<Handled, ErrorReply> {
        let request: ObserveRequest = parse(ApiOp::Observe, payload)?;
        let mut recognitions = Vec::with_capacity(request.recognitions.len());
        for (i, r) in request.recognitions.iter().enumerate() {
            let quality = Quality::from_f64(r.quality)
                .filter(|q| q.0 > 0)
                .ok_or_else(|| {
                    bad_request(
                        &format!("recognitions[{i}].quality"),
                        format!("{} is outside (0, 1]", r.quality),
                    )
                })?;
            recognitions.push(Recognition::new(LandmarkId(r.landmark), quality));
        }
        if let Some(pose) = request.pose {
            let finite = pose.x_m.is_finite()
                && pose.y_m.is_finite()
                && pose.yaw_rad.is_none_or(f64::is_finite);
            if !finite {
                return Err(bad_request(
                    "pose",
                    "every coordinate must be a finite number",
                ));
            }
        }
        let tx = self
            .agent
            .observe(state, now, recognitions.clone())
            .map_err(agent_error)?;
        if request.pose.is_some() {
            self.pose = request.pose;
        }
        recognitions.sort_by_key(|r| r.landmark);
        self.seen = recognitions;
        Ok(Handled {
            reply: json(&submitted(&tx, None)),
            submit: vec![tx],
        })
    }

    fn plan(&mut self, payload: &[u8], state: &State) -> Result<Handled, ErrorReply> {
        let request: PlanRequest = parse(ApiOp::Plan, payload)?;
        let kind: PlannerKind = request
            .planner
            .parse()
            .map_err(|e: PlanError| bad_request("planner", e.to_string()))?;
        if self
            .routes
            .as_ref()
            .is_none_or(|r| r.height() != state.height())
        {
            // A new block: the graph is rebuilt only when the block changed what planning
            // reads (its digest).
            let routes = match self.routes.take() {
                Some(routes) => routes.refresh(state, self.rsc),
                None => LedgerRoutes::new(state, self.rsc),
            }
            .map_err(|e| ErrorReply::new("internal", None, e.to_string()))?;
            self.routes = Some(routes);
        }
        let Some(routes) = self.routes.as_mut() else {
            return Err(ErrorReply::new("internal", None, "no route graph"));
        };
        let height = routes.height();
        let avoided = self.first_hand.avoided(
            self.agent.me(),
            height,
            state.config().outcome_window_blocks,
        );
        let answer = routes
            .route_avoiding(
                self.agent.me(),
                LandmarkId(request.goal),
                kind,
                request.robust,
                &avoided,
            )
            .map_err(|e| match e {
                PlanError::LandmarkOutOfRange { .. } => bad_request("goal", e.to_string()),
                other => ErrorReply::new("internal", None, other.to_string()),
            })?;
        let reply = match answer {
            Ok(route) => {
                let chain = &route.chain;
                PlanReply {
                    height,
                    found: true,
                    route: Some(RouteJson {
                        robots: chain.robots.iter().map(|r| r.0).collect(),
                        landmarks: chain.landmarks.iter().map(|l| l.0).collect(),
                        hop_landmarks: chain
                            .hop_landmarks
                            .iter()
                            .map(|hop| hop.iter().map(|l| l.0).collect())
                            .collect(),
                        hops: chain.hops(),
                        reliability: route.reliability,
                        observed_ticks: route.observed_ticks,
                    }),
                    reason: None,
                    detail: None,
                }
            }
            Err(none) => PlanReply {
                height,
                found: false,
                route: None,
                reason: Some(none.name().to_string()),
                detail: Some(none.explain().to_string()),
            },
        };
        Ok(Handled {
            reply: json(&reply),
            submit: Vec::new(),
        })
    }

    fn outcome(&mut self, payload: &[u8], state: &State, now: u64) -> Result<Handled, ErrorReply> {
        let request: OutcomeRequest = parse(ApiOp::Outcome, payload)?;
        let result = match request.result.as_str() {
            "reached" => {
                if request.hop.is_some() || request.absent_landmark.is_some() {
                    return Err(bad_request(
                        "hop",
                        "a reached outcome has no failed hop or absent landmark",
                    ));
                }
                ReportedResult::Reached
            }
            "failed" => ReportedResult::Failed {
                hop: request.hop.ok_or_else(|| {
                    bad_request("hop", "a failed outcome names the hop it failed at")
                })?,
                absent: request.absent_landmark.map(LandmarkId),
                claimant: request.claimant.map(RobotId),
            },
            other => {
                return Err(bad_request(
                    "result",
                    format!("{other:?}: expected \"reached\" or \"failed\""),
                ));
            }
        };
        let report = OutcomeReport {
            robots: request.route.robots.iter().map(|&r| RobotId(r)).collect(),
            landmarks: request
                .route
                .landmarks
                .iter()
                .map(|&l| LandmarkId(l))
                .collect(),
            result,
        };
        let (tx, outcome) = self
            .agent
            .outcome(state, now, &report)
            .map_err(agent_error)?;
        self.first_hand.record(&outcome, state.height());
        let contradicted = match outcome.result {
            navchain_ledger::tx::NavResult::Failed {
                contradicted: Some(c),
                ..
            } => Some(ClaimJson {
                claimant: c.claimant.0,
                landmark: c.landmark.0,
            }),
            _ => None,
        };
        Ok(Handled {
            reply: json(&submitted(&tx, contradicted)),
            submit: vec![tx],
        })
    }

    fn status(&mut self, payload: &[u8], state: &State, now: u64) -> Result<Handled, ErrorReply> {
        let _: serde_json::Map<String, serde_json::Value> = parse(ApiOp::Status, payload)?;
        let me = self.agent.me();
        let committee = state.committee().clone();
        let navigability = self.navigability(state).to_vec();
        let robots = (0..state.robot_count())
            .map(|id| {
                let robot = RobotId(id);
                TeamRobot {
                    id,
                    robot: TeamGenesis::robot_name(robot),
                    stake: state.stake_of(robot).to_f64(),
                    navigability: navigability.get(robot.index()).copied().unwrap_or(0.0),
                    committee: committee.members.iter().any(|m| m.id == robot),
                    observed_tick: state.observation(robot).map(|o| o.tick),
                }
            })
            .collect();
        let reply = StatusReply {
            schema: API_SCHEMA_VERSION,
            team: self.team.clone(),
            robot: TeamGenesis::robot_name(me),
            id: me.0,
            finalized_height: state.height(),
            tick: now,
            stake: state.stake_of(me).to_f64(),
            navigability: navigability.get(me.index()).copied().unwrap_or(0.0),
            next_nonce: self.agent.next_nonce(),
            pending_txs: self.agent.pending(),
            pose: self.pose,
            robots,
            assist: self.assist_stats(),
        };
        Ok(Handled {
            reply: json(&reply),
            submit: Vec::new(),
        })
    }

    fn tx(&mut self, payload: &[u8]) -> Result<Handled, ErrorReply> {
        let request: TxRequest = parse(ApiOp::Tx, payload)?;
        let id = Hash::from_hex(&request.id)
            .ok_or_else(|| bad_request("id", "expected 64 hex characters"))?;
        let status = self.agent.status(&id);
        let reply = TxReply {
            id: id.to_hex(),
            status: status.map_or("unknown", TxStatus::name).to_string(),
            height: match status {
                Some(TxStatus::Final { height }) => Some(height),
                _ => None,
            },
        };
        Ok(Handled {
            reply: json(&reply),
            submit: Vec::new(),
        })
    }

    /// `member`: a `Member` transaction of this robot (docs/ROBOT_API.md section 7a).
    fn member(&mut self, payload: &[u8], state: &State) -> Result<Handled, ErrorReply> {
        let request: MemberRequest = parse(ApiOp::Member, payload)?;
        let op = match request.op.as_str() {
            "join" => {
                let key = request
                    .key
                    .as_deref()
                    .ok_or_else(|| bad_request("key", "a join names the new robot's key"))?;
                let key = navchain_ledger::crypto::PublicKey::from_hex(key).ok_or_else(|| {
                    bad_request("key", "expected an ed25519 public key, 64 hex characters")
                })?;
                let bond = request
                    .bond
                    .ok_or_else(|| bad_request("bond", "a join names the bond, in stake units"))?;
                let micro = bond * navchain_core::fixed::STAKE_UNIT as f64;
                if !micro.is_finite() || micro < 1.0 || micro > u64::MAX as f64 {
                    return Err(bad_request(
                        "bond",
                        format!("{bond} is not a positive stake"),
                    ));
                }
                navchain_ledger::tx::MemberOp::Join {
                    key,
                    bond: navchain_core::Stake(micro.round() as u64),
                }
            }
            "leave" | "unbond" if request.key.is_some() || request.bond.is_some() => {
                return Err(bad_request(
                    "op",
                    format!("{} takes no key and no bond", request.op),
                ));
            }
            "leave" => navchain_ledger::tx::MemberOp::Leave,
            "unbond" => navchain_ledger::tx::MemberOp::Unbond,
            other => {
                return Err(bad_request(
                    "op",
                    format!(
                        "{:?}: expected join, leave or unbond",
                        other.chars().take(40).collect::<String>()
                    ),
                ));
            }
        };
        let tx = self.agent.member(state, op).map_err(agent_error)?;
        Ok(Handled {
            reply: json(&submitted(&tx, None)),
            submit: vec![tx],
        })
    }

    fn block(
        payload: &[u8],
        state: &State,
        block_at: impl Fn(u64) -> Result<Option<Vec<u8>>, String>,
    ) -> Result<Handled, ErrorReply> {
        let request: BlockRequest = parse(ApiOp::Block, payload)?;
        let bytes = block_at(request.height)
            .map_err(|e| ErrorReply::new("internal", None, e))?
            .ok_or_else(|| {
                bad_request(
                    "height",
                    format!(
                        "no finalized block at height {} (finalized heights are 1..={})",
                        request.height,
                        state.height()
                    ),
                )
            })?;
        Ok(Handled {
            reply: Reply::Bytes(bytes),
            submit: Vec::new(),
        })
    }

    /// The Assist agreement's counters.
    pub fn assist_stats(&self) -> AssistStats {
        use navchain_ledger::assist::AssistRefusal as R;
        let c = self.agent.counters();
        AssistStats {
            asks_sent: c.asks_sent,
            offers_received: c.offers_received,
            cosigned: c.cosigned,
            declined: c.declined,
            refused_by_peer: c.refused_by_peer,
            unanswered: c.unanswered,
            asks_received: c.asks_received,
            offers_made: c.offers_made,
            refused_not_seen: c.refused(R::NotSeen),
            refused_no_observation: c.refused(R::NoObservation),
            refused_rate_limited: c.refused(R::RateLimited),
            refused_busy: c.refused(R::Busy),
            refused_invalid: c.refused(R::Invalid),
            offers_filled: c.offers_filled,
        }
    }
}

fn submitted(tx: &Pooled, contradicted: Option<ClaimJson>) -> Submitted {
    let tick = match &tx.tx.tx.body {
        navchain_ledger::tx::TxBody::Observe(o) => o.tick,
        navchain_ledger::tx::TxBody::NavOutcome(n) => n.tick,
        navchain_ledger::tx::TxBody::Assist(a) => a.tick,
        navchain_ledger::tx::TxBody::Evidence(_) | navchain_ledger::tx::TxBody::Member(_) => 0,
    };
    Submitted {
        tx: tx.id.to_hex(),
        nonce: tx.tx.tx.nonce,
        tick,
        contradicted,
    }
}

/// The `events` document of a finalized block.
pub fn finalized_event(block: &Block, final_unix_ms: u64) -> Vec<u8> {
    let header = &block.header;
    let event = FinalizedEvent {
        event: "finalized".to_string(),
        height: header.height,
        hash: block.hash().to_hex(),
        round: header.round,
        proposer: header.proposer.0,
        timestamp: header.timestamp,
        final_unix_ms,
        txs: block
            .txs
            .iter()
            .zip(block.txs.ids())
            .map(|(stx, id)| TxSummary {
                id: id.to_hex(),
                kind: TxKind::name(stx.tx.kind()).to_string(),
                author: stx.tx.author().0,
                nonce: stx.tx.nonce,
            })
            .collect(),
    };
    serde_json::to_vec(&event).unwrap_or_default()
}
