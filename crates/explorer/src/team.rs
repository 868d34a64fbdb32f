//! What the explorer knows of one team, built only from what a plain Zenoh client of the team
//! network hears (docs/NETWORK.md): telemetry, liveliness and consensus traffic. Pure: no
//! clock, socket or thread; the watcher hands each sample in with the time it arrived.
//!
//! Finality, as a watcher sees it. The network carries no "block final" message: nodes learn it
//! by collecting precommits. The explorer does the same. It keeps the proposals it hears (their
//! blocks) and the precommits (alone and inside gossip), checks each precommit's signature
//! against the public key its voter announces in telemetry, and calls a block final when the
//! precommits for it at one (height, round) come from robots holding more than 2/3 of the stake
//! announced in telemetry (`Committee::top_by_stake` and `Certificate::check_quorum`, the
//! ledger's own rule). A sync response a node sends to a teammate carries certified blocks; the
//! explorer hears those too and checks their certificates the same way. Telemetry is not
//! signed, so this is a watcher's view and not a node's proof; docs/VIEWING.md says so.
//!
//! Bounds: robots ([`ROBOTS_MAX`]), candidate blocks ([`PROPOSALS_MAX`]), precommit tallies
//! ([`TALLIES_MAX`]), final blocks listed ([`FINALS_MAX`]) and kept with their transactions
//! ([`BODIES_MAX`]), history points ([`HISTORY_MAX`]), and what one view or block answer holds.

use std::collections::{BTreeMap, BTreeSet, VecDeque};

use navchain_consensus::messages::{Message, SyncResponse};
use navchain_core::{Hash, RobotId, Stake};
use navchain_ledger::block::Block;
use navchain_ledger::codec::Encode;
use navchain_ledger::committee::Committee;
use navchain_ledger::crypto::{Namespace, PublicKey, verify_signature};
use navchain_ledger::export::body_json;
use navchain_ledger::votes::{Certificate, SignedVote, VoteKind};
use navchain_net::Telemetry;
use navchain_net::telemetry::Sightings;
use serde_json::{Value, json};

/// Most robots the explorer tracks (the largest testnet's genesis).
pub const ROBOTS_MAX: usize = 4_096;
/// Most candidate blocks (proposals not yet final) kept; the lowest heights go first.
pub const PROPOSALS_MAX: usize = 64;
/// Most (height, round, block) precommit tallies kept; the lowest heights go first.
pub const TALLIES_MAX: usize = 256;
/// Final blocks listed (newest kept).
pub const FINALS_MAX: usize = 1_024;
/// Final blocks kept with their transactions, for the block view (newest kept).
pub const BODIES_MAX: usize = 64;
/// Heights of stake and navigability history kept (newest kept).
pub const HISTORY_MAX: usize = 600;
/// Final blocks one view lists.
pub const VIEW_BLOCKS_MAX: usize = 100;
/// Transactions one block answer lists (the answer gives the total).
pub const BLOCK_TXS_SHOWN_MAX: usize = 500;
/// Robot-to-landmark links one view draws.
pub const VIEW_LINKS_MAX: usize = 5_000;

/// One robot as its telemetry and liveliness show it.
#[derive(Debug, Clone)]
struct RobotSeen {
    name: String,
    online: Option<bool>,
    telemetry: Option<Telemetry>,
    key: Option<PublicKey>,
    received_ms: u64,
}

/// A final block as the explorer heard it.
#[derive(Debug, Clone)]
struct FinalBlock {
    height: u64,
    hash: Hash,
    round: u32,
    /// Its voters and their power, and the total power they were counted against.
    voters: Vec<u32>,
    power: u64,
    total_power: u64,
    /// How finality was seen: `precommits` or `sync_response`.
    via: &'static str,
    final_ms: u64,
    /// Kept from the body once heard, after the body itself is let go.
    summary: Option<BodySummary>,
    block: Option<Block>,
}

/// What a block list row shows of a body.
#[derive(Debug, Clone)]
struct BodySummary {
    proposer: u32,
    timestamp: u64,
    txs: usize,
    kinds: BTreeMap<&'static str, u64>,
}

fn summarize(block: &Block) -> BodySummary {
    let mut kinds: BTreeMap<&'static str, u64> = BTreeMap::new();
    for stx in block.txs.iter() {
        *kinds.entry(stx.tx.kind().name()).or_default() += 1;
    }
    BodySummary {
        proposer: block.header.proposer.0,
        timestamp: block.header.timestamp,
        txs: block.txs.len(),
        kinds,
    }
}

/// Counters of what arrived and what was dropped.
#[derive(Debug, Clone, Default)]
pub struct Counters {
    pub telemetry: u64,
    pub proposals: u64,
    pub precommits: u64,
    pub gossip: u64,
    pub sync_responses: u64,
    pub other_messages: u64,
    pub dropped_malformed: u64,
    pub dropped_oversize: u64,
    pub dropped_wrong_team: u64,
    pub dropped_bad_signature: u64,
    /// Final blocks whose parent is not the previous final block heard (never for an honest
    /// team; a sign of a lie in telemetry or of missed heights).
    pub conflicts: u64,
    /// Heights skipped between final blocks (joined late, or missed the precommits).
    pub heights_missed: u64,
}

/// The precommits heard for one (height, round, block), by voter, each with whether its
/// signature has been checked.
type Tally = BTreeMap<u32, (SignedVote, bool)>;

/// The team as the explorer sees it.
pub struct TeamView {
    team: String,
    team_hash: Option<Hash>,
    robots: BTreeMap<u32, RobotSeen>,
    proposals: BTreeMap<(u64, Hash), Block>,
    tallies: BTreeMap<(u64, u32, Hash), Tally>,
    finals: VecDeque<FinalBlock>,
    history: BTreeMap<u64, BTreeMap<u32, (f64, f64)>>,
    counters: Counters,
    /// The committee of the telemetry heard so far; dropped when a sample arrives.
    committee_cache: Option<Committee>,
}

/// A robot id from its key chunk `r<id>`, within [`ROBOTS_MAX`].
pub fn robot_id(name: &str) -> Option<u32> {
    let digits = name.strip_prefix('r')?;
    if digits.is_empty() || digits.len() > 5 || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let id: u32 = digits.parse().ok()?;
    ((id as usize) < ROBOTS_MAX && format!("r{id}") == name).then_some(id)
}

/// Whole stake units (telemetry) to the ledger's micro-units.
fn micro(stake: f64) -> u64 {
    if stake.is_finite() && stake > 0.0 {
        // Bounded: a stake beyond u64 micro-units saturates.
        (stake * 1_000_000.0).round().min(u64::MAX as f64) as u64
    } else {
        0
    }
}

impl TeamView {
    pub fn new(team: &str) -> TeamView {
        TeamView {
            team: team.to_string(),
            team_hash: None,
            robots: BTreeMap::new(),
            proposals: BTreeMap::new(),
            tallies: BTreeMap::new(),
            finals: VecDeque::new(),
            history: BTreeMap::new(),
            counters: Counters::default(),
            committee_cache: None,
        }
    }

    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// The team hash messages are checked against: the first one that decoded.
    pub fn team_hash(&self) -> Option<Hash> {
        self.team_hash
    }

    /// Locks the team hash (the first consensus message that decodes sets it).
    pub fn set_team_hash(&mut self, hash: Hash) {
        self.team_hash.get_or_insert(hash);
    }

    pub fn count_malformed(&mut self) {
        self.counters.dropped_malformed += 1;
    }

    pub fn count_oversize(&mut self) {
        self.counters.dropped_oversize += 1;
    }

    pub fn count_wrong_team(&mut self) {
        self.counters.dropped_wrong_team += 1;
    }

    fn robot_entry(&mut self, id: u32) -> Option<&mut RobotSeen> {
        if !self.robots.contains_key(&id) && self.robots.len() >= ROBOTS_MAX {
            return None;
        }
        Some(self.robots.entry(id).or_insert_with(|| RobotSeen {
            name: format!("r{id}"),
            online: None,
            telemetry: None,
            key: None,
            received_ms: 0,
        }))
    }

    /// A liveliness change of `robot` (its key chunk).
    pub fn on_alive(&mut self, robot: &str, online: bool) {
        if let Some(id) = robot_id(robot)
            && let Some(seen) = self.robot_entry(id)
        {
            seen.online = Some(online);
        }
    }

    /// A telemetry sample, already checked by [`Telemetry::from_json`] against its key.
    pub fn on_telemetry(&mut self, telemetry: Telemetry, now_ms: u64) {
        let Some(id) = robot_id(&telemetry.robot) else {
            self.counters.dropped_malformed += 1;
            return;
        };
        if telemetry.team != self.team {
            self.counters.dropped_wrong_team += 1;
            return;
        }
        self.counters.telemetry += 1;
        let height = telemetry.finalized_height;
        let point = (telemetry.stake, telemetry.navigability);
        let key = PublicKey::from_hex(&telemetry.public_key);
        let Some(seen) = self.robot_entry(id) else {
            return;
        };
        seen.key = key;
        seen.telemetry = Some(telemetry);
        seen.received_ms = now_ms;
        self.committee_cache = None;
        self.history.entry(height).or_default().insert(id, point);
        while self.history.len() > HISTORY_MAX {
            self.history.pop_first();
        }
        // New stakes and keys may complete a quorum.
        self.check_all_tallies(now_ms);
    }

    /// A consensus-channel message of the team.
    pub fn on_message(&mut self, message: Message, now_ms: u64) {
        match message {
            Message::Proposal(signed) => {
                self.counters.proposals += 1;
                let proposal = signed.proposal;
                let height = proposal.block.height();
                if self.is_settled(height) {
                    return;
                }
                let hash = proposal.block.hash();
                self.fill_body(height, hash, &proposal.block);
                self.proposals.insert((height, hash), proposal.block);
                while self.proposals.len() > PROPOSALS_MAX {
                    self.proposals.pop_first();
                }
                self.check_tallies_at(height, now_ms);
            }
            Message::Vote(vote) => {
                self.counters.precommits += u64::from(vote.vote.kind == VoteKind::Precommit);
                self.on_vote(vote, now_ms);
            }
            Message::Gossip(gossip) => {
                self.counters.gossip += 1;
                for vote in gossip.votes {
                    self.on_vote(vote, now_ms);
                }
            }
            Message::SyncResponse(response) => {
                self.counters.sync_responses += 1;
                self.on_sync_response(response, now_ms);
            }
            Message::SyncRequest(_) | Message::Tx(_) | Message::TxBatch(_) => {
                self.counters.other_messages += 1
            }
        }
    }

    fn latest_final(&self) -> Option<&FinalBlock> {
        self.finals.back()
    }

    /// A height at or below the latest final one needs nothing more.
    fn is_settled(&self, height: u64) -> bool {
        self.latest_final().is_some_and(|f| height <= f.height)
    }

    fn fill_body(&mut self, height: u64, hash: Hash, block: &Block) {
        if let Some(f) = self
            .finals
            .iter_mut()
            .rev()
            .find(|f| f.height == height && f.hash == hash && f.block.is_none())
        {
            f.summary = Some(summarize(block));
            f.block = Some(block.clone());
        }
    }

    fn on_vote(&mut self, vote: SignedVote, now_ms: u64) {
        let v = &vote.vote;
        let Some(block) = v.block else { return };
        if v.kind != VoteKind::Precommit || self.is_settled(v.height) {
            return;
        }
        let key = (v.height, v.round, block);
        let voter = v.voter.0;
        if !self.tallies.contains_key(&key) && self.tallies.len() >= TALLIES_MAX {
            // Make room: the lowest heights go first (the chain moves up).
            if self.tallies.keys().next().is_some_and(|low| *low > key) {
                return;
            }
            self.tallies.pop_first();
        }
        let tally = self.tallies.entry(key).or_default();
        if tally.len() >= ROBOTS_MAX || tally.contains_key(&voter) {
            return;
        }
        tally.insert(voter, (vote, false));
        let committee = self.committee();
        self.check_tally(key, &committee, now_ms);
    }

    /// The committee as telemetry shows it: every robot that announced a key and a stake.
    fn committee(&mut self) -> Committee {
        if let Some(committee) = &self.committee_cache {
            return committee.clone();
        }
        let committee = self.committee_of_telemetry();
        self.committee_cache = Some(committee.clone());
        committee
    }

    fn committee_of_telemetry(&self) -> Committee {
        let robots = self.robots.iter().filter_map(|(&id, seen)| {
            let telemetry = seen.telemetry.as_ref()?;
            Some((RobotId(id), seen.key?, Stake(micro(telemetry.stake))))
        });
        Committee::top_by_stake(robots, ROBOTS_MAX as u32)
    }

    fn check_all_tallies(&mut self, now_ms: u64) {
        let committee = self.committee();
        let keys: Vec<(u64, u32, Hash)> = self.tallies.keys().copied().collect();
        for key in keys {
            self.check_tally(key, &committee, now_ms);
        }
    }

    fn check_tallies_at(&mut self, height: u64, now_ms: u64) {
        let keys: Vec<(u64, u32, Hash)> = self
            .tallies
            .range((height, 0, Hash([0; 32]))..)
            .take_while(|(k, _)| k.0 == height)
            .map(|(k, _)| *k)
            .collect();
        let committee = self.committee();
        for key in keys {
            self.check_tally(key, &committee, now_ms);
        }
    }

    /// Verifies the tally's unchecked votes whose voter has a key, then finalizes its block
    /// if their power is a quorum.
    fn check_tally(&mut self, key: (u64, u32, Hash), committee: &Committee, now_ms: u64) {
        let Some(tally) = self.tallies.get_mut(&key) else {
            return;
        };
        let mut bad = Vec::new();
        for (voter, (vote, checked)) in tally.iter_mut() {
            if *checked {
                continue;
            }
            let Some(member) = committee.member(RobotId(*voter)) else {
                continue;
            };
            match verify_signature(
                &member.key,
                Namespace::Vote,
                &vote.vote.to_bytes(),
                &vote.signature,
            ) {
                Ok(()) => *checked = true,
                Err(_) => bad.push(*voter),
            }
        }
        for voter in &bad {
            tally.remove(voter);
        }
        self.counters.dropped_bad_signature += bad.len() as u64;
        let votes: Vec<SignedVote> = tally
            .values()
            .filter(|(_, checked)| *checked)
            .map(|(v, _)| *v)
            .collect();
        let certificate = Certificate {
            height: key.0,
            round: key.1,
            block_hash: key.2,
            votes,
        };
        if certificate.check_quorum(committee).is_ok() {
            self.finalize(&certificate, committee, "precommits", None, now_ms);
        }
    }

    fn on_sync_response(&mut self, response: SyncResponse, now_ms: u64) {
        let committee = self.committee();
        for certified in response.blocks {
            let height = certified.block.height();
            let certificate = &certified.certificate;
            if self.is_settled(height)
                || certificate.height != height
                || certificate.block_hash != certified.block.hash()
            {
                continue;
            }
            let signed = certificate.votes.iter().all(|v| {
                committee.member(v.vote.voter).is_some_and(|m| {
                    verify_signature(&m.key, Namespace::Vote, &v.vote.to_bytes(), &v.signature)
                        .is_ok()
                })
            });
            if !signed {
                self.counters.dropped_bad_signature += 1;
                continue;
            }
            if certificate.check_quorum(&committee).is_ok() {
                self.finalize(
                    certificate,
                    &committee,
                    "sync_response",
                    Some(certified.block.clone()),
                    now_ms,
                );
            }
        }
    }

    fn finalize(
        &mut self,
        certificate: &Certificate,
        committee: &Committee,
        via: &'static str,
        block: Option<Block>,
        now_ms: u64,
    ) {
        let height = certificate.height;
        if self.is_settled(height) {
            return;
        }
        let block = block.or_else(|| {
            self.proposals
                .get(&(height, certificate.block_hash))
                .cloned()
        });
        if let (Some(previous), Some(block)) = (self.latest_final(), &block)
            && previous.height + 1 == height
            && block.header.parent != previous.hash
        {
            self.counters.conflicts += 1;
            return;
        }
        if let Some(previous) = self.latest_final() {
            self.counters.heights_missed += height - previous.height - 1;
        }
        self.finals.push_back(FinalBlock {
            height,
            hash: certificate.block_hash,
            round: certificate.round,
            voters: certificate.votes.iter().map(|v| v.vote.voter.0).collect(),
            power: certificate.power(committee),
            total_power: committee.total_power,
            via,
            final_ms: now_ms,
            summary: block.as_ref().map(summarize),
            block,
        });
        while self.finals.len() > FINALS_MAX {
            self.finals.pop_front();
        }
        let with_body = self.finals.len().saturating_sub(BODIES_MAX);
        for old in self.finals.iter_mut().take(with_body) {
            old.block = None;
        }
        self.proposals.retain(|(h, _), _| *h > height);
        self.tallies.retain(|(h, _, _), _| *h > height);
    }

    /// Heights of the final blocks heard, oldest first (for tests).
    pub fn final_heights(&self) -> Vec<u64> {
        self.finals.iter().map(|f| f.height).collect()
    }

    /// The page's whole picture: robots, estimated landmarks, links, recent final blocks,
    /// history and counters (docs/VIEWING.md, "The explorer's JSON").
    pub fn view_json(&self, now_ms: u64) -> Value {
        let robots: Vec<Value> = self
            .robots
            .iter()
            .map(|(&id, seen)| robot_json(id, seen, now_ms))
            .collect();
        let (landmarks, links) = self.landmarks_and_links();
        let blocks: Vec<Value> = self
            .finals
            .iter()
            .rev()
            .take(VIEW_BLOCKS_MAX)
            .map(block_summary)
            .collect();
        let history: Vec<Value> = self
            .history
            .iter()
            .map(|(height, robots)| {
                let stakes: serde_json::Map<String, Value> = robots
                    .iter()
                    .map(|(id, (stake, _))| (format!("r{id}"), json!(stake)))
                    .collect();
                let navigability: serde_json::Map<String, Value> = robots
                    .iter()
                    .map(|(id, (_, n))| (format!("r{id}"), json!(n)))
                    .collect();
                json!({"height": height, "stakes": stakes, "navigability": navigability})
            })
            .collect();
        let c = &self.counters;
        json!({
            "schema": 1,
            "team": self.team,
            "team_hash": self.team_hash.map(|h| h.to_hex()),
            "final_height": self.latest_final().map(|f| f.height),
            "robots": robots,
            "landmarks": landmarks,
            "links": links,
            "blocks": blocks,
            "history": history,
            "counters": {
                "telemetry": c.telemetry, "proposals": c.proposals, "precommits": c.precommits,
                "gossip": c.gossip, "sync_responses": c.sync_responses,
                "other_messages": c.other_messages, "dropped_malformed": c.dropped_malformed,
                "dropped_oversize": c.dropped_oversize, "dropped_wrong_team": c.dropped_wrong_team,
                "dropped_bad_signature": c.dropped_bad_signature, "conflicts": c.conflicts,
                "heights_missed": c.heights_missed,
            },
        })
    }

    /// Each landmark some robot with a position recognizes, placed at the mean position of
    /// those robots (the network carries no landmark positions); links from each such robot to
    /// each landmark it shares with at least one teammate.
    fn landmarks_and_links(&self) -> (Vec<Value>, Vec<Value>) {
        let sightings = Sightings::of(
            self.robots
                .iter()
                .filter_map(|(&id, robot)| Some((id, robot.telemetry.as_ref()?))),
        );
        let landmarks = sightings
            .estimates()
            .map(|(l, p)| {
                let ids: BTreeSet<u32> = sightings
                    .by_landmark
                    .get(&l)
                    .map(|robots| robots.iter().map(|r| r.0).collect())
                    .unwrap_or_default();
                json!({"id": l, "x_m": p.x_m, "y_m": p.y_m, "seen_by": ids})
            })
            .collect();
        let links = sightings
            .links()
            .map(|(robot, l)| json!({"robot": robot, "landmark": l}))
            .take(VIEW_LINKS_MAX)
            .collect();
        (landmarks, links)
    }

    /// One final block with its decoded transactions, or `None` when the explorer does not
    /// hold it (never heard, or older than the last [`BODIES_MAX`]).
    pub fn block_json(&self, height: u64) -> Option<Value> {
        let f = self.finals.iter().rev().find(|f| f.height == height)?;
        let mut out = block_summary(f);
        let Some(block) = &f.block else {
            if let Value::Object(map) = &mut out {
                map.insert("transactions".into(), Value::Null);
            }
            return Some(out);
        };
        let h = &block.header;
        let transactions: Vec<Value> = block
            .txs
            .iter()
            .take(BLOCK_TXS_SHOWN_MAX)
            .map(|stx| {
                let tx = &stx.tx;
                let mut object = json!({
                    "id": stx.id().to_hex(),
                    "kind": tx.kind().name(),
                    "author": tx.author(),
                    "nonce": tx.nonce,
                });
                if let (Value::Object(map), Value::Object(fields)) =
                    (&mut object, body_json(&tx.body))
                {
                    map.extend(fields);
                }
                object
            })
            .collect();
        if let Value::Object(map) = &mut out {
            map.insert("parent".into(), json!(h.parent.to_hex()));
            map.insert("tx_root".into(), json!(h.tx_root.to_hex()));
            map.insert("state_root".into(), json!(h.state_root.to_hex()));
            map.insert("voters".into(), json!(f.voters));
            map.insert("transactions".into(), Value::Array(transactions));
        }
        Some(out)
    }
}

fn robot_json(id: u32, seen: &RobotSeen, now_ms: u64) -> Value {
    let base = json!({
        "id": id,
        "robot": seen.name,
        "online": seen.online,
    });
    let Some(t) = &seen.telemetry else {
        return base;
    };
    let landmarks: Vec<Value> = t
        .landmarks
        .iter()
        .map(|l| json!({"id": l.id, "quality": l.quality}))
        .collect();
    let mut out = json!({
        "position": t.position.map(|p| json!({"x_m": p.x_m, "y_m": p.y_m})),
        "landmarks": landmarks,
        "finalized_height": t.finalized_height,
        "stake": t.stake,
        "navigability": t.navigability,
        "public_key": t.public_key,
        "assist": t.assist,
        "telemetry_age_ms": now_ms.saturating_sub(seen.received_ms),
    });
    if let (Value::Object(map), Value::Object(more)) = (&mut out, base) {
        map.extend(more);
    }
    out
}

fn block_summary(f: &FinalBlock) -> Value {
    let s = f.summary.as_ref();
    json!({
        "height": f.height,
        "hash": f.hash.to_hex(),
        "round": f.round,
        "proposer": s.map(|s| s.proposer),
        "timestamp": s.map(|s| s.timestamp),
        "txs": s.map(|s| s.txs),
        "kinds": s.map(|s| s.kinds.clone()),
        "power": f.power,
        "total_power": f.total_power,
        "via": f.via,
        "final_unix_ms": f.final_ms,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use navchain_consensus::messages::{Gossip, Proposal};
    use navchain_ledger::block::{CertifiedBlock, Header, Txs};
    use navchain_ledger::crypto::Keypair;
    use navchain_ledger::votes::Vote;
    use navchain_net::Position;
    use navchain_net::api::json::AssistStats;

    fn key(i: u32) -> Keypair {
        Keypair::from_seed([i as u8 + 1; 32])
    }

    fn telemetry(i: u32, stake: f64, height: u64, at: (f64, f64), sees: &[u64]) -> Telemetry {
        Telemetry {
            schema: 2,
            team: "t".into(),
            robot: format!("r{i}"),
            public_key: key(i).public().to_hex(),
            position: Some(Position {
                x_m: at.0,
                y_m: at.1,
            }),
            landmarks: sees
                .iter()
                .map(|&id| navchain_net::LandmarkSeen { id, quality: 0.5 })
                .collect(),
            finalized_height: height,
            stake,
            navigability: 0.01 * f64::from(i),
            timestamp_ms: 0,
            assist: AssistStats::default(),
        }
    }

    fn block(height: u64, parent: Hash) -> Block {
        Block {
            header: Header {
                version: 1,
                height,
                parent,
                round: 0,
                proposer: RobotId(0),
                tx_root: Hash([0; 32]),
                state_root: Hash([0; 32]),
                timestamp: height * 10,
            },
            txs: Txs::new(Vec::new()),
        }
    }

    fn precommit(i: u32, height: u64, hash: Hash) -> SignedVote {
        Vote {
            kind: VoteKind::Precommit,
            height,
            round: 0,
            block: Some(hash),
            voter: RobotId(i),
        }
        .sign(&key(i))
    }

    fn proposal(b: &Block) -> Message {
        Message::Proposal(
            Proposal {
                height: b.height(),
                round: 0,
                block: b.clone(),
                pol_round: None,
                proposer: RobotId(0),
            }
            .sign(&key(0)),
        )
    }

    /// Four robots of stake 100: three is a quorum, two is not.
    fn team() -> TeamView {
        let mut view = TeamView::new("t");
        for i in 0..4 {
            view.on_telemetry(
                telemetry(
                    i,
                    100.0,
                    0,
                    (f64::from(i) * 10.0, 0.0),
                    &[1, 2 + u64::from(i)],
                ),
                0,
            );
        }
        view
    }

    #[test]
    fn a_block_is_final_at_more_than_two_thirds_of_the_stake() {
        // Final only once precommits of more than 2/3 of the announced stake verify.
        let mut view = team();
        let b1 = block(1, Hash([9; 32]));
        view.on_message(proposal(&b1), 1);
        view.on_message(Message::Vote(precommit(0, 1, b1.hash())), 2);
        view.on_message(Message::Vote(precommit(1, 1, b1.hash())), 3);
        assert!(
            view.final_heights().is_empty(),
            "two of four is not a quorum"
        );
        view.on_message(Message::Vote(precommit(2, 1, b1.hash())), 4);
        assert_eq!(view.final_heights(), vec![1]);
        let shown = view.block_json(1).unwrap();
        assert_eq!(shown["transactions"], json!([]));
        assert_eq!(shown["voters"], json!([0, 1, 2]));
        assert_eq!(shown["power"], json!(300_000_000u64));
        assert_eq!(shown["total_power"], json!(400_000_000u64));
        // Votes arriving in gossip finalize the next block, and the parent must chain.
        let b2 = block(2, b1.hash());
        view.on_message(proposal(&b2), 5);
        let votes = (1..4).map(|i| precommit(i, 2, b2.hash())).collect();
        view.on_message(
            Message::Gossip(Gossip {
                height: 2,
                proposals: vec![],
                votes,
            }),
            6,
        );
        assert_eq!(view.final_heights(), vec![1, 2]);
        assert_eq!(view.view_json(7)["final_height"], json!(2));
    }

    #[test]
    fn forged_votes_do_not_count_and_are_counted() {
        // A precommit signed by another key than its voter's never makes a quorum.
        let mut view = team();
        let b1 = block(1, Hash([9; 32]));
        view.on_message(proposal(&b1), 1);
        let mut forged = precommit(3, 1, b1.hash());
        forged.signature = precommit(0, 1, b1.hash()).signature;
        for vote in [
            precommit(0, 1, b1.hash()),
            precommit(1, 1, b1.hash()),
            forged,
        ] {
            view.on_message(Message::Vote(vote), 2);
        }
        assert!(view.final_heights().is_empty());
        assert_eq!(view.counters().dropped_bad_signature, 1);
    }

    #[test]
    fn a_sync_response_carries_final_blocks_and_a_wrong_parent_is_a_conflict() {
        // Certified blocks a node sends a teammate are final for the explorer too.
        let mut view = team();
        let b1 = block(1, Hash([9; 32]));
        let certificate = |b: &Block| Certificate {
            height: b.height(),
            round: 0,
            block_hash: b.hash(),
            votes: (0..3).map(|i| precommit(i, b.height(), b.hash())).collect(),
        };
        let stray = block(2, Hash([7; 32]));
        let response = SyncResponse {
            blocks: vec![
                CertifiedBlock {
                    block: b1.clone(),
                    certificate: certificate(&b1),
                },
                CertifiedBlock {
                    block: stray.clone(),
                    certificate: certificate(&stray),
                },
            ],
        };
        view.on_message(Message::SyncResponse(response), 1);
        assert_eq!(view.final_heights(), vec![1]);
        assert_eq!(
            view.counters().conflicts,
            1,
            "block 2 does not chain on block 1"
        );
        assert_eq!(view.block_json(1).unwrap()["via"], json!("sync_response"));
    }

    #[test]
    fn the_view_places_shared_landmarks_and_bounds_robot_ids() {
        // Landmark 1 is seen by all four robots, so it is linked to each; the others are not.
        let view = team();
        let v = view.view_json(0);
        assert_eq!(v["robots"].as_array().unwrap().len(), 4);
        let l1 = v["landmarks"]
            .as_array()
            .unwrap()
            .iter()
            .find(|l| l["id"] == 1)
            .unwrap();
        assert_eq!(l1["x_m"], json!(15.0));
        assert_eq!(l1["seen_by"], json!([0, 1, 2, 3]));
        let links = v["links"].as_array().unwrap();
        assert_eq!(links.len(), 4);
        assert!(links.iter().all(|l| l["landmark"] == 1));
        assert_eq!(robot_id("r12"), Some(12));
        for bad in ["r", "12", "r01", "r4096", "rx", "r-1", "r99999999"] {
            assert_eq!(robot_id(bad), None, "{bad}");
        }
    }
}
