//! The robot agent: what a node signs for its own robot, and when (docs/ROBOT_API.md,
//! docs/NETWORK.md section 6).
//!
//! A node signs on its robot's behalf, so the rules that decide what it signs live here, pure,
//! beside the consensus engine (a host hands in the finalized state and its logical time; no
//! clock, socket or random source):
//!
//! - **Observe** and **outcome** requests from the robot's own software become `Observe` and
//!   `NavOutcome` transactions, checked against the finalized state *before* anything is
//!   signed ([`RobotAgent::observe`], [`RobotAgent::outcome`]).
//! - **Assists** are agreed with teammates ([`navchain_ledger::assist`]): when the robot's
//!   current recognitions and a teammate's latest claimed ones share at least
//!   `assist_common_min` landmarks, and both are fresh, the node asks the teammate for an
//!   `Assist` ([`RobotAgent::asks`]). A teammate's ask is answered with an offer only for the
//!   landmarks this robot recognizes now ([`RobotAgent::on_ask`]); an offer is co-signed only
//!   when this robot still recognizes every landmark in it ([`RobotAgent::on_offer`]).
//! - **Nonces.** Every transaction of the robot takes the next nonce, and the chain applies
//!   them strictly in order, so a nonce that never reaches a block would stop the robot's every
//!   later transaction. An offer reserves the helper's nonce before the asker has co-signed;
//!   when the co-signed transaction has not been seen within `offer_wait_ticks`, the nonce is
//!   filled with a copy of the robot's previous `Observe` (same tick, same recognitions: it
//!   claims nothing new), so exactly one of the two applies and the sequence goes on
//!   ([`RobotAgent::due`]). Own transactions not final after `resubmit_ticks` are sent again.
//! - **Status**: each transaction signed here is tracked until it is final or its nonce was
//!   taken by another ([`RobotAgent::status`]).

use std::collections::{BTreeMap, VecDeque};

use navchain_core::{Hash, LandmarkId, Recognition, RobotId};
use navchain_ledger::assist::{AssistAsk, AssistOffer, AssistRefusal};
use navchain_ledger::block::Block;
use navchain_ledger::crypto::Keypair;
use navchain_ledger::mempool::Pooled;
use navchain_ledger::state::State;
use navchain_ledger::tx::{
    CHAIN_LEN_MAX, ContradictedClaim, Member, MemberOp, NavOutcome, NavResult, Observe,
    RECOGNITIONS_MAX, Transaction, TxBody,
};
use navchain_ledger::verify::Verified;

use crate::ledger_app::NONCE_AHEAD_MAX;

/// How the agent behaves. Times are the host's logical ticks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AgentConfig {
    /// Ask a teammate for an `Assist` when both robots claim at least this many common
    /// landmarks (the scenario's `assist_common_min`).
    pub assist_common_min: u32,
    /// An observation (own or a teammate's) older than this is not used for an `Assist`, and
    /// the two observations of an ask may be at most this far apart.
    pub assist_fresh_ticks: u64,
    /// How long an offer waits for the co-signed transaction before its nonce is filled.
    pub offer_wait_ticks: u64,
    /// How long an ask waits for an answer before it is given up.
    pub ask_wait_ticks: u64,
    /// Most asks this robot has out at once.
    pub asks_in_flight_max: usize,
    /// Asks one teammate may make in a burst, and the ticks that earn it one more.
    pub ask_burst: u32,
    pub ask_refill_ticks: u64,
    /// Own transactions not final after this many ticks are sent to the team again.
    pub resubmit_ticks: u64,
    /// Most transaction statuses remembered (the oldest are forgotten first).
    pub tracked_max: usize,
}

impl Default for AgentConfig {
    fn default() -> Self {
        AgentConfig {
            assist_common_min: 1,
            assist_fresh_ticks: 10,
            offer_wait_ticks: 50,
            ask_wait_ticks: 20,
            asks_in_flight_max: 64,
            ask_burst: 4,
            ask_refill_ticks: 5,
            resubmit_ticks: 50,
            tracked_max: 4096,
        }
    }
}

/// Why a request from the robot's software was refused; nothing was signed for it.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum AgentError {
    /// The request itself is wrong: `field` names where.
    #[error("{field}: {reason}")]
    BadRequest { field: String, reason: String },
    /// Too many of the robot's transactions wait for a block; retry after the next one.
    #[error(
        "{pending} transactions of this robot wait for a block (at most {max}); retry after the next block"
    )]
    Busy { pending: usize, max: u64 },
}

fn bad(field: impl Into<String>, reason: impl Into<String>) -> AgentError {
    AgentError::BadRequest {
        field: field.into(),
        reason: reason.into(),
    }
}

/// Why this node did not co-sign an offer (declining is normal, like refusing).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Decline {
    /// No ask of ours to that helper is waiting.
    Unasked,
    /// The offer is not an `Assist` for this robot.
    NotForUs,
    /// This robot does not recognize every offered landmark now.
    NotSeen,
    /// The offered nonce is already used on the chain, or too far ahead of it.
    Stale,
}

/// A navigation outcome as the robot reports it: the route it followed (this robot first; one
/// landmark per robot, the last being the goal) and how it went.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OutcomeReport {
    pub robots: Vec<RobotId>,
    pub landmarks: Vec<LandmarkId>,
    pub result: ReportedResult,
}

/// How a route went, as the robot reports it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReportedResult {
    Reached,
    /// Failed at hop `hop` (`hop == robots.len() - 1` is the last hop, to the goal); `absent`
    /// is the landmark found absent, if one was, and `claimant` who claimed it (by default the
    /// robot the navigator was homing toward, `robots[hop + 1]`, or `robots[hop]` on the last
    /// hop).
    Failed {
        hop: u32,
        absent: Option<LandmarkId>,
        claimant: Option<RobotId>,
    },
}

/// Where one transaction signed here is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TxStatus {
    /// Waiting for a block.
    Pending,
    /// In the finalized block at `height`.
    Final { height: u64 },
    /// Never final: another transaction took its nonce first (a filler of an offer that was
    /// co-signed late, or a transaction signed before the node restarted).
    Dropped,
}

impl TxStatus {
    pub fn name(self) -> &'static str {
        match self {
            TxStatus::Pending => "pending",
            TxStatus::Final { .. } => "final",
            TxStatus::Dropped => "dropped",
        }
    }
}

/// What the Assist agreement did, for telemetry.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AssistCounters {
    /// Asks this node sent, and what became of them.
    pub asks_sent: u64,
    pub offers_received: u64,
    pub cosigned: u64,
    pub declined: u64,
    pub refused_by_peer: u64,
    pub unanswered: u64,
    /// Asks this node received, and what it did.
    pub asks_received: u64,
    pub offers_made: u64,
    /// Refusals made, by reason (index `AssistRefusal as usize - 1`).
    pub refusals: [u64; 5],
    /// Offers whose co-signed transaction never came: their nonce was filled.
    pub offers_filled: u64,
}

impl AssistCounters {
    pub fn refused(&self, reason: AssistRefusal) -> u64 {
        self.refusals.get(reason as usize - 1).copied().unwrap_or(0)
    }
}

/// The robot's current observation, as this node signed it.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Current {
    tick: u64,
    /// Sorted.
    landmarks: Vec<LandmarkId>,
}

/// A teammate's latest claimed observation (from gossip or the chain).
#[derive(Clone, Debug, PartialEq, Eq)]
struct Claim {
    tick: u64,
    landmarks: Vec<LandmarkId>,
}

/// A nonce of this robot that is in use and not yet final.
#[derive(Clone, Debug)]
enum Outgoing {
    /// A whole transaction, sent to the team at `sent`.
    Signed { tx: Pooled, sent: u64 },
    /// An offer to `to`, waiting for its co-signature until `deadline`.
    Offered {
        offer: Box<AssistOffer>,
        to: RobotId,
        deadline: u64,
    },
}

/// An ask waiting for an answer.
#[derive(Clone, Debug)]
struct Asking {
    sent: u64,
}

/// The asks one teammate may still make (a token bucket).
#[derive(Clone, Copy, Debug)]
struct Bucket {
    tokens: u32,
    last: u64,
}

/// What is due at a tick (see [`RobotAgent::due`]).
#[derive(Debug, Default)]
pub struct Due {
    /// Fillers of offers that were never co-signed: submit them.
    pub fill: Vec<Pooled>,
    /// Own transactions not final for a while: send them to the team again.
    pub resend: Vec<Pooled>,
    /// Asks given up: no answer in time.
    pub given_up: Vec<RobotId>,
}

/// One robot's signer. See the module docs.
pub struct RobotAgent {
    me: RobotId,
    keypair: Keypair,
    team: Hash,
    config: AgentConfig,
    current: Option<Current>,
    claims: BTreeMap<RobotId, Claim>,
    next_nonce: u64,
    outbox: BTreeMap<u64, Outgoing>,
    /// The last (own tick, teammate tick) asked about, per teammate.
    asked: BTreeMap<RobotId, (u64, u64)>,
    asking: BTreeMap<RobotId, Asking>,
    buckets: BTreeMap<RobotId, Bucket>,
    tracked: BTreeMap<Hash, TxStatus>,
    tracked_order: VecDeque<Hash>,
    counters: AssistCounters,
}

impl RobotAgent {
    /// The agent of robot `me` (whose key is `keypair`) in the team whose genesis hash is
    /// `team`, starting from the finalized `state`.
    pub fn new(
        me: RobotId,
        keypair: Keypair,
        team: Hash,
        config: AgentConfig,
        state: &State,
    ) -> RobotAgent {
        let mut claims = BTreeMap::new();
        for robot in 0..state.robot_count() {
            let robot = RobotId(robot);
            if robot == me {
                continue;
            }
            if let Some(o) = state.observation(robot) {
                claims.insert(
                    robot,
                    Claim {
                        tick: o.tick,
                        landmarks: o.recognitions.iter().map(|r| r.landmark).collect(),
                    },
                );
            }
        }
        RobotAgent {
            me,
            keypair,
            team,
            config,
            current: None,
            claims,
            next_nonce: state.next_nonce(me),
            outbox: BTreeMap::new(),
            asked: BTreeMap::new(),
            asking: BTreeMap::new(),
            buckets: BTreeMap::new(),
            tracked: BTreeMap::new(),
            tracked_order: VecDeque::new(),
            counters: AssistCounters::default(),
        }
    }

    pub fn me(&self) -> RobotId {
        self.me
    }

    pub fn config(&self) -> &AgentConfig {
        &self.config
    }

    pub fn counters(&self) -> &AssistCounters {
        &self.counters
    }

    /// The robot's transactions waiting for a block (offers included).
    pub fn pending(&self) -> usize {
        self.outbox.len()
    }

    /// The nonce the robot's next transaction takes.
    pub fn next_nonce(&self) -> u64 {
        self.next_nonce
    }

    /// What became of a transaction signed here; `None` for one this node did not sign (or
    /// has forgotten).
    pub fn status(&self, id: &Hash) -> Option<TxStatus> {
        self.tracked.get(id).copied()
    }

    // ------------------------------------------------------------------ requests

    /// The robot recognizes `recognitions` now (tick `now`): an `Observe`, checked against
    /// `state` before it is signed. The recognitions are sorted here; a landmark named twice,
    /// out of range, or a quality outside 1..=10000 is refused.
    pub fn observe(
        &mut self,
        state: &State,
        now: u64,
        mut recognitions: Vec<Recognition>,
    ) -> Result<Pooled, AgentError> {
        if recognitions.len() > RECOGNITIONS_MAX as usize {
            return Err(bad(
                "recognitions",
                format!(
                    "{} recognitions, at most {RECOGNITIONS_MAX}",
                    recognitions.len()
                ),
            ));
        }
        recognitions.sort_by_key(|r| r.landmark);
        if let Some(pair) = recognitions
            .windows(2)
            .find(|w| w[0].landmark == w[1].landmark)
        {
            return Err(bad(
                "recognitions",
                format!("landmark {} is named twice", pair[0].landmark.0),
            ));
        }
        let landmarks = recognitions.iter().map(|r| r.landmark).collect();
        let body = TxBody::Observe(Observe {
            robot: self.me,
            tick: now,
            recognitions,
        });
        let tx = self.sign_next(state, body, "recognitions")?;
        self.current = Some(Current {
            tick: now,
            landmarks,
        });
        Ok(tx)
    }

    /// The robot changes its membership (`Member`: join a new identity with a bond, leave, or
    /// unbond), checked against `state` before it is signed.
    pub fn member(&mut self, state: &State, op: MemberOp) -> Result<Pooled, AgentError> {
        let body = TxBody::Member(Member { robot: self.me, op });
        self.sign_next(state, body, "op")
    }

    /// The robot reports how a route went: a `NavOutcome`, checked before it is signed. The
    /// route must start at this robot; the contradicted claim is named from the report (see
    /// [`ReportedResult::Failed`]).
    pub fn outcome(
        &mut self,
        state: &State,
        now: u64,
        report: &OutcomeReport,
    ) -> Result<(Pooled, NavOutcome), AgentError> {
        let robots = &report.robots;
        if robots.first() != Some(&self.me) {
            return Err(bad(
                "route.robots",
                format!("must start with this robot, {}", self.me),
            ));
        }
        if robots.len() > CHAIN_LEN_MAX as usize + 1 {
            return Err(bad(
                "route.robots",
                format!(
                    "{} robots, at most {} (this robot and {CHAIN_LEN_MAX} helpers)",
                    robots.len(),
                    CHAIN_LEN_MAX + 1
                ),
            ));
        }
        if report.landmarks.len() != robots.len() {
            return Err(bad(
                "route.landmarks",
                format!(
                    "{} landmarks for {} robots: one per robot, the last being the goal",
                    report.landmarks.len(),
                    robots.len()
                ),
            ));
        }
        let hops = robots.len() - 1;
        let goal = report.landmarks[hops];
        let result = match report.result {
            ReportedResult::Reached => NavResult::Reached,
            ReportedResult::Failed {
                hop,
                absent,
                claimant,
            } => {
                if hop as usize > hops {
                    return Err(bad(
                        "hop",
                        format!("{hop} is past the route's last hop, {hops}"),
                    ));
                }
                let contradicted = match absent {
                    None => None,
                    Some(landmark) => {
                        let h = hop as usize;
                        // The robots whose claims brought the navigator to this landmark.
                        let candidates: Vec<RobotId> = [robots.get(h + 1), robots.get(h)]
                            .into_iter()
                            .flatten()
                            .copied()
                            .filter(|r| *r != self.me)
                            .collect();
                        let named = match claimant {
                            Some(c) if candidates.contains(&c) => Some(c),
                            Some(c) => {
                                return Err(bad(
                                    "claimant",
                                    format!("{c} is not a robot of hop {hop} of the route"),
                                ));
                            }
                            None => candidates.first().copied(),
                        };
                        named.map(|claimant| ContradictedClaim { claimant, landmark })
                    }
                };
                NavResult::Failed { hop, contradicted }
            }
        };
        let outcome = NavOutcome {
            robot: self.me,
            goal,
            chain: robots[1..].to_vec(),
            landmarks: report.landmarks[..hops].to_vec(),
            result,
            tick: now,
            recovered: Vec::new(),
        };
        let tx = self.sign_next(state, TxBody::NavOutcome(outcome.clone()), "route")?;
        Ok((tx, outcome))
    }

    /// Checks `body` against `state`, then signs it with the next nonce and tracks it.
    fn sign_next(
        &mut self,
        state: &State,
        body: TxBody,
        field: &str,
    ) -> Result<Pooled, AgentError> {
        self.check_room(state)?;
        let tx = Transaction {
            nonce: self.next_nonce,
            body,
        };
        state
            .check_body(&tx)
            .map_err(|e| bad(field, e.to_string()))?;
        let pooled = self.sign_own(state, tx)?;
        self.next_nonce = self.next_nonce.saturating_add(1);
        Ok(pooled)
    }

    fn check_room(&self, state: &State) -> Result<(), AgentError> {
        let ahead = self.next_nonce.saturating_sub(state.next_nonce(self.me));
        if ahead >= NONCE_AHEAD_MAX || self.outbox.len() as u64 >= NONCE_AHEAD_MAX {
            return Err(AgentError::Busy {
                pending: self.outbox.len(),
                max: NONCE_AHEAD_MAX,
            });
        }
        Ok(())
    }

    /// Signs `tx` (one signature: this robot is its only signer), puts it in the outbox and
    /// tracks it.
    fn sign_own(&mut self, state: &State, tx: Transaction) -> Result<Pooled, AgentError> {
        let nonce = tx.nonce;
        let verified = state
            .keys()
            .verify(tx.sign(&self.keypair, None))
            .map_err(|e| bad("key", format!("this node's key does not sign for it: {e}")))?;
        let pooled = Pooled::new(verified);
        self.track(pooled.id, TxStatus::Pending);
        self.outbox.insert(
            nonce,
            Outgoing::Signed {
                tx: pooled.clone(),
                sent: 0,
            },
        );
        Ok(pooled)
    }

    fn track(&mut self, id: Hash, status: TxStatus) {
        if self.tracked.insert(id, status).is_none() {
            self.tracked_order.push_back(id);
            while self.tracked_order.len() > self.config.tracked_max.max(1) {
                if let Some(old) = self.tracked_order.pop_front() {
                    self.tracked.remove(&old);
                }
            }
        }
    }

    // ------------------------------------------------------------------ the Assist agreement

    fn fresh(&self, now: u64) -> Option<&Current> {
        self.current
            .as_ref()
            .filter(|c| now.saturating_sub(c.tick) <= self.config.assist_fresh_ticks)
    }

    /// The asks to send now: one to each teammate whose latest claimed observation shares at
    /// least `assist_common_min` landmarks with this robot's current one, both fresh, not asked
    /// about this pair of observations yet, and no ask to it waiting.
    pub fn asks(&mut self, state: &State, now: u64) -> Vec<AssistAsk> {
        let Some(current) = self.fresh(now).cloned() else {
            return Vec::new();
        };
        let min = self.config.assist_common_min.max(1) as usize;
        let mut out = Vec::new();
        for (&robot, claim) in &self.claims {
            if self.asking.len() + out.len() >= self.config.asks_in_flight_max {
                break;
            }
            if claim.tick.abs_diff(current.tick) > self.config.assist_fresh_ticks
                || self.asking.contains_key(&robot)
                || self.asked.get(&robot) == Some(&(current.tick, claim.tick))
                || state.public_key(robot).is_none()
            {
                continue;
            }
            let common = intersect(&current.landmarks, &claim.landmarks);
            if common.len() < min {
                continue;
            }
            out.push((
                claim.tick,
                AssistAsk::sign(self.team, robot, self.me, now, common, &self.keypair),
            ));
        }
        for (claim_tick, ask) in &out {
            self.asked.insert(ask.helper, (current.tick, *claim_tick));
            self.asking.insert(ask.helper, Asking { sent: now });
            self.counters.asks_sent += 1;
        }
        out.into_iter().map(|(_, ask)| ask).collect()
    }

    /// A teammate asks this robot for an `Assist` (its signature checked by the host): an
    /// offer over the asked landmarks this robot recognizes now, or why not.
    pub fn on_ask(
        &mut self,
        state: &State,
        now: u64,
        ask: &Verified<AssistAsk>,
    ) -> Result<AssistOffer, AssistRefusal> {
        self.counters.asks_received += 1;
        let result = self.answer(state, now, ask);
        match &result {
            Ok(_) => self.counters.offers_made += 1,
            Err(reason) => {
                if let Some(count) = self.counters.refusals.get_mut(*reason as usize - 1) {
                    *count += 1;
                }
            }
        }
        result
    }

    fn answer(
        &mut self,
        state: &State,
        now: u64,
        ask: &Verified<AssistAsk>,
    ) -> Result<AssistOffer, AssistRefusal> {
        if ask.helper != self.me
            || ask.helped == self.me
            || ask.team != self.team
            || state.public_key(ask.helped).is_none()
        {
            return Err(AssistRefusal::Invalid);
        }
        self.take_token(ask.helped, now)?;
        // An offer to this asker still waiting: the same offer again (the ask was repeated).
        if let Some(offer) = self.outbox.values().find_map(|o| match o {
            Outgoing::Offered { offer, to, .. } if *to == ask.helped => {
                Some(AssistOffer::clone(offer))
            }
            _ => None,
        }) {
            return Ok(offer);
        }
        let current = self.fresh(now).ok_or(AssistRefusal::NoObservation)?.clone();
        let landmarks = intersect(&current.landmarks, &ask.landmarks);
        if landmarks.len() < self.config.assist_common_min.max(1) as usize {
            return Err(AssistRefusal::NotSeen);
        }
        self.check_room(state).map_err(|_| AssistRefusal::Busy)?;
        let assist = navchain_ledger::tx::Assist {
            helper: self.me,
            helped: ask.helped,
            landmarks,
            tick: now,
        };
        let nonce = self.next_nonce;
        let tx = Transaction {
            nonce,
            body: TxBody::Assist(assist.clone()),
        };
        state.check_body(&tx).map_err(|_| AssistRefusal::Invalid)?;
        let offer = AssistOffer::sign(self.team, nonce, assist, &self.keypair);
        self.next_nonce = nonce.saturating_add(1);
        self.outbox.insert(
            nonce,
            Outgoing::Offered {
                offer: Box::new(offer.clone()),
                to: ask.helped,
                deadline: now.saturating_add(self.config.offer_wait_ticks),
            },
        );
        Ok(offer)
    }

    fn take_token(&mut self, robot: RobotId, now: u64) -> Result<(), AssistRefusal> {
        let burst = self.config.ask_burst.max(1);
        let refill = self.config.ask_refill_ticks.max(1);
        let bucket = self.buckets.entry(robot).or_insert(Bucket {
            tokens: burst,
            last: now,
        });
        let earned = now.saturating_sub(bucket.last) / refill;
        if earned > 0 {
            bucket.tokens = (u64::from(bucket.tokens) + earned).min(u64::from(burst)) as u32;
            bucket.last = now;
        }
        if bucket.tokens == 0 {
            return Err(AssistRefusal::RateLimited);
        }
        bucket.tokens -= 1;
        Ok(())
    }

    /// A teammate offers the `Assist` this robot asked for (its signature checked by the host):
    /// the co-signed transaction, to submit, when this robot still recognizes every landmark in
    /// it; else why not.
    pub fn on_offer(
        &mut self,
        state: &State,
        now: u64,
        offer: Verified<AssistOffer>,
    ) -> Result<Pooled, Decline> {
        self.counters.offers_received += 1;
        let result = self.cosign(state, now, offer);
        match result {
            Ok(_) => self.counters.cosigned += 1,
            Err(_) => self.counters.declined += 1,
        }
        result
    }

    fn cosign(
        &mut self,
        state: &State,
        now: u64,
        offer: Verified<AssistOffer>,
    ) -> Result<Pooled, Decline> {
        let assist = offer.assist().ok_or(Decline::NotForUs)?.clone();
        if assist.helped != self.me || offer.team != self.team {
            return Err(Decline::NotForUs);
        }
        if self.asking.remove(&assist.helper).is_none() {
            return Err(Decline::Unasked);
        }
        let current = self.fresh(now).ok_or(Decline::NotSeen)?;
        if assist.landmarks.is_empty()
            || assist
                .landmarks
                .iter()
                .any(|l| current.landmarks.binary_search(l).is_err())
        {
            return Err(Decline::NotSeen);
        }
        let chain_nonce = state.next_nonce(assist.helper);
        let nonce = offer.tx.nonce;
        if nonce < chain_nonce || nonce - chain_nonce > NONCE_AHEAD_MAX {
            return Err(Decline::Stale);
        }
        let signed = offer.into_inner().cosign(&self.keypair);
        let verified = state.keys().verify(signed).map_err(|_| Decline::NotForUs)?;
        Ok(Pooled::new(verified))
    }

    /// An ask to `helper` ended without an offer: refused (`Some`), or no answer (`None`).
    pub fn on_refused(&mut self, helper: RobotId, reason: Option<AssistRefusal>) {
        if self.asking.remove(&helper).is_some() {
            match reason {
                Some(_) => self.counters.refused_by_peer += 1,
                None => self.counters.unanswered += 1,
            }
        }
    }

    // ------------------------------------------------------------------ what the team does

    /// A transaction seen on the team network (its signatures checked): a teammate's `Observe`
    /// updates its claim; this robot's offered `Assist`, co-signed, takes the offer's place.
    pub fn on_tx(&mut self, tx: &Pooled) {
        let author = tx.tx.tx.author();
        match &tx.tx.tx.body {
            TxBody::Observe(o) if o.robot != self.me => self.claim(o),
            TxBody::Assist(_) if author == self.me => {
                let nonce = tx.tx.tx.nonce;
                if let Some(Outgoing::Offered { offer, .. }) = self.outbox.get(&nonce)
                    && offer.tx == tx.tx.tx
                {
                    self.track(tx.id, TxStatus::Pending);
                    self.outbox.insert(
                        nonce,
                        Outgoing::Signed {
                            tx: tx.clone(),
                            sent: u64::MAX,
                        },
                    );
                }
            }
            _ => {}
        }
    }

    fn claim(&mut self, o: &Observe) {
        let newer = self.claims.get(&o.robot).is_none_or(|c| c.tick <= o.tick);
        if newer {
            self.claims.insert(
                o.robot,
                Claim {
                    tick: o.tick,
                    landmarks: o.recognitions.iter().map(|r| r.landmark).collect(),
                },
            );
        }
    }

    /// A block is final and `state` is the state after it.
    pub fn on_block(&mut self, state: &State, block: &Block) {
        let height = block.height();
        for (stx, id) in block.txs.iter().zip(block.txs.ids()) {
            if let TxBody::Observe(o) = &stx.tx.body
                && o.robot != self.me
            {
                self.claim(o);
            }
            if let Some(status) = self.tracked.get_mut(id) {
                *status = TxStatus::Final { height };
            }
        }
        let used = state.next_nonce(self.me);
        let spent: Vec<u64> = self.outbox.range(..used).map(|(n, _)| *n).collect();
        for nonce in spent {
            if let Some(Outgoing::Signed { tx, .. }) = self.outbox.remove(&nonce)
                && self.tracked.get(&tx.id) == Some(&TxStatus::Pending)
            {
                self.tracked.insert(tx.id, TxStatus::Dropped);
            }
        }
        self.next_nonce = self.next_nonce.max(used);
    }

    /// What is due at `now`: fillers for offers whose co-signature never came, own transactions
    /// to send again, and asks given up.
    pub fn due(&mut self, state: &State, now: u64) -> Due {
        let mut due = Due::default();
        let used = state.next_nonce(self.me);
        let expired: Vec<u64> = self
            .outbox
            .iter()
            .filter(|(n, o)| {
                **n >= used && matches!(o, Outgoing::Offered { deadline, .. } if *deadline <= now)
            })
            .map(|(n, _)| *n)
            .collect();
        for nonce in expired {
            let body = self.filler(state, nonce);
            if let Ok(pooled) = self.sign_own(state, Transaction { nonce, body }) {
                self.counters.offers_filled += 1;
                due.fill.push(pooled);
            }
        }
        for outgoing in self.outbox.values_mut() {
            if let Outgoing::Signed { tx, sent } = outgoing {
                if *sent == u64::MAX {
                    // Co-signed by the asker and already gossiped: count from now.
                    *sent = now;
                } else if now.saturating_sub(*sent) >= self.config.resubmit_ticks {
                    *sent = now;
                    due.resend.push(tx.clone());
                }
            }
        }
        let wait = self.config.ask_wait_ticks;
        let stale: Vec<RobotId> = self
            .asking
            .iter()
            .filter(|(_, a)| now.saturating_sub(a.sent) > wait)
            .map(|(r, _)| *r)
            .collect();
        for robot in stale {
            self.on_refused(robot, None);
            due.given_up.push(robot);
        }
        due
    }

    /// The body that fills `nonce`: a copy of this robot's `Observe` with the highest nonce
    /// below it (waiting, else the one on the chain), so that it claims nothing new and its
    /// tick does not go back past any later `Observe` of this robot.
    fn filler(&self, state: &State, nonce: u64) -> TxBody {
        let waiting = self.outbox.range(..nonce).rev().find_map(|(_, o)| match o {
            Outgoing::Signed { tx, .. } => match &tx.tx.tx.body {
                TxBody::Observe(o) => Some(o.clone()),
                _ => None,
            },
            Outgoing::Offered { .. } => None,
        });
        let observe = waiting.unwrap_or_else(|| match state.observation(self.me) {
            Some(o) => Observe {
                robot: self.me,
                tick: o.tick,
                recognitions: o.recognitions.clone(),
            },
            None => Observe {
                robot: self.me,
                tick: 0,
                recognitions: Vec::new(),
            },
        });
        TxBody::Observe(observe)
    }
}

/// The landmarks in both sorted lists, sorted.
fn intersect(a: &[LandmarkId], b: &[LandmarkId]) -> Vec<LandmarkId> {
    let (mut i, mut j, mut out) = (0, 0, Vec::new());
    while let (Some(x), Some(y)) = (a.get(i), b.get(j)) {
        match x.cmp(y) {
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
            std::cmp::Ordering::Equal => {
                out.push(*x);
                i += 1;
                j += 1;
            }
        }
    }
    out
}
