//! The ledger state, a pure function of the finalized chain (DESIGN.md section 2).
//!
//! It holds, per robot: the public key, the stake, the next expected nonce and the latest
//! observation; the confirmed `Assist` pairs of the last `alpha_window_blocks` blocks (from which
//! `alpha` comes); and the slashing records. The committee (top K robots by stake) is derived
//! from the stakes after every block.
//!
//! Transitions:
//! - [`State::check_tx`] checks one transaction against the state (signatures one by one);
//! - [`State::propose_block`] builds a block from candidates, keeping those that apply in order;
//! - [`State::validate_block`] / [`State::apply_block`] check a block (height, parent, proposer,
//!   timestamp, size, `tx_root`, every transaction with one batch signature verification, and
//!   `state_root`) and, for `apply_block`, move to the new state. A failed block leaves the
//!   state untouched: blocks execute on a copy that replaces the state only on success.
//!
//! The stake rules (constants in [`LedgerConfig`], explained in docs/PROTOCOL.md (section "State and stake rules")):
//! - `NavOutcome` `Reached`: every helper `chain[h]` whose latest on-chain observation lists
//!   its hop landmark `landmarks[h]` gains `reward_helper_micro`;
//! - `NavOutcome` `Failed` with a contradicted claim: the claimant loses
//!   `penalty_contradicted_micro` (at most its stake) when its latest on-chain observation does
//!   list the landmark, i.e. the ledger really holds the claim that the navigator found false;
//! - `Evidence`: the offender loses `slash_bps` of its stake, once per (offender, height, round),
//!   and a [`SlashRecord`] is kept.
//!
//! Leader weights (Proof of Navigation, DESIGN.md section 2):
//! `weight_i = (1-beta) W(r_i) + beta N(r_i) / sum N` over the committee, quantized to integers
//! (see [`State::leader_weights`]).

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::sync::Arc;

use ed25519_dalek::VerifyingKey;

use navchain_core::scoring::fast;
use navchain_core::{Alpha, Outputs, Recognitions, ScoreInput};

use crate::block::{Block, Header, Height, MAX_BLOCK_TX_BYTES, Round, Txs};
use crate::codec::{Decode, Encode, Reader, put_list, put_option, put_u32, put_u64, put_version};
use crate::config::{ALPHA_LEVELS, LedgerConfig};
use crate::crypto::{self, Hash, Namespace, PublicKey, Signature, signed_message};
use crate::error::{LedgerError, Result};
use crate::fixed::{QUALITY_ONE, Quality, Stake};
use crate::genesis::{Genesis, genesis_hash};
use crate::merkle::merkle_root;
use crate::messages::VoterSet;
use crate::tx::{
    Assist, Evidence, LandmarkId, MAX_ASSIST_LANDMARKS, MAX_CHAIN_LEN, MAX_RECOGNITIONS,
    NavOutcome, NavResult, Observe, Recognition, RobotId, SignedTx, TxBody,
};

/// Leader weights are fixed-point with this many units for a weight of 1.
pub const LEADER_WEIGHT_SCALE: u64 = 1 << 40;

/// A robot's latest observation as the chain holds it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Observation {
    pub tick: u64,
    /// The height of the block that carried it.
    pub height: Height,
    pub recognitions: Vec<Recognition>,
}

impl Observation {
    /// True when the observation lists `landmark` (recognitions are sorted).
    pub fn lists(&self, landmark: LandmarkId) -> bool {
        self.recognitions
            .binary_search_by_key(&landmark, |r| r.landmark)
            .is_ok()
    }
}

/// One robot's entry in the state.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Account {
    pub key: PublicKey,
    pub stake: Stake,
    pub next_nonce: u64,
    /// Shared between state copies: a block copies the state, and most observations do not
    /// change in one block.
    pub observation: Option<Arc<Observation>>,
}

/// A slashing, kept forever.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SlashRecord {
    pub offender: RobotId,
    /// Height and round of the equivocation.
    pub height: Height,
    pub round: Round,
    pub amount: Stake,
    pub reporter: RobotId,
    /// Height of the block that carried the evidence.
    pub included_at: Height,
    pub evidence_id: Hash,
}

/// A voting committee member.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Member {
    pub id: RobotId,
    pub key: PublicKey,
    pub power: u64,
}

/// The top K robots by stake (ties: lower id first), listed by id ascending. Only robots with a
/// positive stake are members.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct Committee {
    pub members: Vec<Member>,
    pub total_power: u64,
}

impl Committee {
    fn from_accounts(accounts: &[Account], size: u32) -> Committee {
        let mut ranked: Vec<(RobotId, &Account)> = accounts
            .iter()
            .enumerate()
            .filter(|(_, a)| a.stake.0 > 0)
            .map(|(i, a)| (i as RobotId, a))
            .collect();
        ranked.sort_by(|(ia, a), (ib, b)| b.stake.cmp(&a.stake).then(ia.cmp(ib)));
        ranked.truncate(size as usize);
        ranked.sort_by_key(|(id, _)| *id);
        let members: Vec<Member> = ranked
            .into_iter()
            .map(|(id, a)| Member {
                id,
                key: a.key,
                power: a.stake.0,
            })
            .collect();
        let total_power = members
            .iter()
            .fold(0u64, |sum, m| sum.saturating_add(m.power));
        Committee {
            members,
            total_power,
        }
    }

    pub fn member(&self, id: RobotId) -> Option<&Member> {
        self.members
            .binary_search_by_key(&id, |m| m.id)
            .ok()
            .and_then(|i| self.members.get(i))
    }

    pub fn is_member(&self, id: RobotId) -> bool {
        self.member(id).is_some()
    }

    /// Voting power of `id` (0 for non-members).
    pub fn power_of(&self, id: RobotId) -> u64 {
        self.member(id).map_or(0, |m| m.power)
    }

    /// The least power that is more than 2/3 of the total: `floor(2 total / 3) + 1`.
    pub fn quorum(&self) -> u64 {
        let two_thirds = u128::from(self.total_power) * 2 / 3;
        u64::try_from(two_thirds + 1).unwrap_or(u64::MAX)
    }

    /// True when `power` is more than 2/3 of the total.
    pub fn is_quorum(&self, power: u64) -> bool {
        u128::from(power) * 3 > u128::from(self.total_power) * 2
    }

    pub fn len(&self) -> usize {
        self.members.len()
    }

    pub fn is_empty(&self) -> bool {
        self.members.is_empty()
    }
}

impl VoterSet for Committee {
    fn member(&self, voter: RobotId) -> Option<(PublicKey, u64)> {
        Committee::member(self, voter).map(|m| (m.key, m.power))
    }

    fn total_power(&self) -> u64 {
        self.total_power
    }
}

/// The confirmed Assist pairs `(helped, helper)` carried by one block.
#[derive(Clone, Debug, PartialEq, Eq)]
struct AssistBlock {
    height: Height,
    pairs: Vec<(RobotId, RobotId)>,
}

/// The ledger state. See the module docs.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct State {
    config: LedgerConfig,
    genesis_hash: Hash,
    landmark_count: u32,
    distinctiveness: Vec<Quality>,
    height: Height,
    last_hash: Hash,
    last_timestamp: u64,
    accounts: Vec<Account>,
    /// Blocks of the alpha window that carried Assist transactions, oldest first.
    assist_window: VecDeque<AssistBlock>,
    /// `(helped i, helper j)` -> Assist count within the window.
    alpha_counts: BTreeMap<(RobotId, RobotId), u32>,
    slashes: Vec<SlashRecord>,
    slashed: BTreeSet<(RobotId, Height, Round)>,
    committee: Committee,
    /// Each robot's key decoded once at genesis (keys never change), shared by every copy of
    /// the state: decoding a point costs as much as a third of a batch verification.
    verifying_keys: Arc<Vec<VerifyingKey>>,
    /// The state root in the last applied header (not part of the encoding it hashes).
    committed_root: Hash,
}

impl State {
    /// The state at height 0.
    pub fn genesis(genesis: &Genesis, config: &LedgerConfig) -> Result<State> {
        genesis.validate()?;
        config.validate()?;
        let accounts: Vec<Account> = genesis
            .robots
            .iter()
            .map(|r| Account {
                key: r.key,
                stake: r.stake,
                next_nonce: 0,
                observation: None,
            })
            .collect();
        let committee = Committee::from_accounts(&accounts, config.committee_size);
        let verifying_keys = accounts
            .iter()
            .map(|a| a.key.to_verifying_key())
            .collect::<Result<Vec<_>>>()?;
        let distinctiveness = (0..genesis.landmark_count)
            .map(|k| genesis.distinctiveness(k))
            .collect();
        let hash = genesis_hash(genesis, config);
        let mut state = State {
            config: config.clone(),
            genesis_hash: hash,
            landmark_count: genesis.landmark_count,
            distinctiveness,
            height: 0,
            last_hash: hash,
            last_timestamp: 0,
            accounts,
            assist_window: VecDeque::new(),
            alpha_counts: BTreeMap::new(),
            slashes: Vec::new(),
            slashed: BTreeSet::new(),
            committee,
            verifying_keys: Arc::new(verifying_keys),
            committed_root: Hash::ZERO,
        };
        state.committed_root = state.compute_state_root();
        Ok(state)
    }

    // ------------------------------------------------------------ accessors

    /// Height of the last applied block (0 at genesis).
    pub fn height(&self) -> Height {
        self.height
    }

    /// Hash of the last applied header (the genesis hash at height 0).
    pub fn last_hash(&self) -> Hash {
        self.last_hash
    }

    pub fn last_timestamp(&self) -> u64 {
        self.last_timestamp
    }

    pub fn genesis_hash(&self) -> Hash {
        self.genesis_hash
    }

    pub fn config(&self) -> &LedgerConfig {
        &self.config
    }

    /// The committee that votes on the next block.
    pub fn committee(&self) -> &Committee {
        &self.committee
    }

    pub fn robot_count(&self) -> u32 {
        self.accounts.len() as u32
    }

    pub fn landmark_count(&self) -> u32 {
        self.landmark_count
    }

    pub fn account(&self, robot: RobotId) -> Option<&Account> {
        self.accounts.get(robot as usize)
    }

    pub fn public_key(&self, robot: RobotId) -> Option<PublicKey> {
        self.account(robot).map(|a| a.key)
    }

    /// The robot's stake (0 for an unknown robot).
    pub fn stake_of(&self, robot: RobotId) -> Stake {
        self.account(robot).map_or(Stake::ZERO, |a| a.stake)
    }

    /// Sum of all stakes (saturating).
    pub fn total_stake(&self) -> Stake {
        self.accounts
            .iter()
            .fold(Stake::ZERO, |sum, a| sum.saturating_add(a.stake))
    }

    /// The nonce the robot's next transaction must carry.
    pub fn next_nonce(&self, robot: RobotId) -> u64 {
        self.account(robot).map_or(0, |a| a.next_nonce)
    }

    pub fn observation(&self, robot: RobotId) -> Option<&Observation> {
        self.account(robot).and_then(|a| a.observation.as_deref())
    }

    pub fn slashes(&self) -> &[SlashRecord] {
        &self.slashes
    }

    /// Confirmed Assists with `helped = i`, `helper = j` within the window.
    pub fn alpha_count(&self, i: RobotId, j: RobotId) -> u32 {
        self.alpha_counts.get(&(i, j)).copied().unwrap_or(0)
    }

    /// `alpha_ij = min(count, 10) / 10`: how much robot i has relied on robot j (eq. 3, with
    /// the count taken over the last `alpha_window_blocks` blocks). 0 on the diagonal.
    pub fn alpha(&self, i: RobotId, j: RobotId) -> f64 {
        if i == j {
            return 0.0;
        }
        f64::from(self.alpha_count(i, j).min(ALPHA_LEVELS)) / f64::from(ALPHA_LEVELS)
    }

    /// `N(r_i)` (eq. 3) for every robot, from the latest observations, the genesis
    /// distinctiveness and alpha, by navchain-core's `fast::score`. A robot without stake has
    /// `W = 0` (eq. 1), so `N = 0`; in the scoring input it counts as 1 micro-unit of stake,
    /// because core needs every stake > 0 (the others' W change by less than one part in the
    /// total stake in micro-units).
    pub fn navigability(&self) -> Vec<f64> {
        let all: Vec<usize> = (0..self.accounts.len()).collect();
        let mut out = self.score_robots(&all);
        for (value, account) in out.iter_mut().zip(&self.accounts) {
            if account.stake.0 == 0 {
                *value = 0.0;
            }
        }
        out
    }

    /// Eq. (3) over the robots `scored` (global ids, ascending) alone: N for each, in order.
    /// Terms to robots outside `scored` are dropped, and W is relative to the stake of `scored`
    /// only, which scales every N alike: callers that need only ratios of N among robots whose
    /// alpha partners are all in `scored` get them exactly.
    fn score_robots(&self, scored: &[usize]) -> Vec<f64> {
        let mut local = vec![usize::MAX; self.accounts.len()];
        for (l, &g) in scored.iter().enumerate() {
            if let Some(slot) = local.get_mut(g) {
                *slot = l;
            }
        }
        let stakes: Vec<f64> = scored
            .iter()
            .map(|&g| self.accounts.get(g).map_or(1, |a| a.stake.0.max(1)) as f64)
            .collect();
        let distinctiveness: Vec<f64> = self.distinctiveness.iter().map(|d| d.to_f64()).collect();
        let rows: Vec<Vec<navchain_core::Recognition>> = scored
            .iter()
            .map(|&g| {
                self.accounts
                    .get(g)
                    .and_then(|a| a.observation.as_ref())
                    .map(|o| {
                        o.recognitions
                            .iter()
                            .map(|r| (navchain_core::LandmarkId(r.landmark), r.quality.to_f64()))
                            .collect()
                    })
                    .unwrap_or_default()
            })
            .collect();
        let mut alpha_rows: Vec<Vec<(navchain_core::RobotId, f64)>> =
            vec![Vec::new(); scored.len()];
        for &(i, j) in self.alpha_counts.keys() {
            let li = local.get(i as usize).copied().unwrap_or(usize::MAX);
            let lj = local.get(j as usize).copied().unwrap_or(usize::MAX);
            if li != usize::MAX && lj != usize::MAX && li != lj {
                alpha_rows[li].push((navchain_core::RobotId(lj as u32), self.alpha(i, j)));
            }
        }
        let zeros = vec![0.0; scored.len()];
        // Inputs built from a validated state always pass core's checks; if one ever did not,
        // every node would fall back alike to N = 0 (stake alone), never to a split decision.
        let Ok(recognitions) = Recognitions::new(scored.len(), self.distinctiveness.len(), rows)
        else {
            return zeros;
        };
        let Ok(alpha) = Alpha::sparse(alpha_rows, scored.len()) else {
            return zeros;
        };
        let Ok(input) = ScoreInput::new(&stakes, &distinctiveness, &recognitions, &alpha) else {
            return zeros;
        };
        fast::score(&input, Outputs::NAVIGABILITY)
            .navigability
            .into_iter()
            .map(|v| if v.is_finite() && v > 0.0 { v } else { 0.0 })
            .collect()
    }

    /// Proof-of-Navigation leader weights over the committee, in committee (id) order:
    /// `weight_i = (1-beta) W(r_i) + beta N(r_i) / sum N` (W alone when every N is 0), with W the
    /// stake share within the committee. Quantized so every node draws the same leader: the W
    /// part is exact integer arithmetic, `N_i / sum N` is rounded down to units of
    /// 1/[`LEADER_WEIGHT_SCALE`] once, and every member keeps a weight of at least 1.
    ///
    /// Only the committee and the robots its members relied on (their alpha partners) are
    /// scored: that gives every member's N exactly up to one common factor, which the ratio
    /// `N_i / sum N` cancels, at a cost independent of the team size.
    pub fn leader_weights(&self) -> Vec<(RobotId, u64)> {
        let members = &self.committee.members;
        let mut scored: BTreeSet<usize> = members.iter().map(|m| m.id as usize).collect();
        for m in members {
            let partners = self.alpha_counts.range((m.id, 0)..=(m.id, RobotId::MAX));
            scored.extend(partners.map(|(&(_, helper), _)| helper as usize));
        }
        let scored: Vec<usize> = scored.into_iter().collect();
        let values = self.score_robots(&scored);
        let n_of = |id: RobotId| {
            scored
                .binary_search(&(id as usize))
                .ok()
                .and_then(|l| values.get(l))
                .copied()
                .unwrap_or(0.0)
        };
        let n_sum: f64 = members.iter().map(|m| n_of(m.id)).sum();
        let beta = u128::from(self.config.beta_bps.min(QUALITY_ONE));
        let one = u128::from(QUALITY_ONE);
        let scale = u128::from(LEADER_WEIGHT_SCALE);
        let total = u128::from(self.committee.total_power.max(1));
        let use_n = n_sum.is_finite() && n_sum > 0.0;
        members
            .iter()
            .map(|m| {
                let w_fixed = u128::from(m.power) * scale / total;
                let weight = if use_n {
                    let share = (n_of(m.id) / n_sum).clamp(0.0, 1.0);
                    let n_fixed = (share * LEADER_WEIGHT_SCALE as f64) as u128;
                    ((one - beta) * w_fixed + beta * n_fixed) / one
                } else {
                    w_fixed
                };
                (m.id, u64::try_from(weight).unwrap_or(u64::MAX).max(1))
            })
            .collect()
    }

    // ------------------------------------------------------------ transactions

    fn known(&self, robot: RobotId) -> Result<&Account> {
        self.accounts
            .get(robot as usize)
            .ok_or(LedgerError::UnknownRobot {
                robot,
                robot_count: self.robot_count(),
            })
    }

    fn check_landmark(&self, field: &'static str, landmark: LandmarkId) -> Result<()> {
        if landmark >= self.landmark_count {
            return Err(LedgerError::OutOfRange {
                field,
                value: u64::from(landmark),
                min: 0,
                max: u64::from(self.landmark_count).saturating_sub(1),
            });
        }
        Ok(())
    }

    fn check_sorted_landmarks(
        &self,
        field: &'static str,
        landmarks: impl Iterator<Item = LandmarkId>,
    ) -> Result<()> {
        let mut previous: Option<LandmarkId> = None;
        for landmark in landmarks {
            self.check_landmark(field, landmark)?;
            if let Some(p) = previous
                && p >= landmark
            {
                return Err(LedgerError::NotStrictlyIncreasing {
                    field,
                    previous: u64::from(p),
                    value: u64::from(landmark),
                });
            }
            previous = Some(landmark);
        }
        Ok(())
    }

    fn check_len(field: &'static str, len: usize, min: u32, max: u32) -> Result<()> {
        if len < min as usize || len > max as usize {
            return Err(LedgerError::OutOfRange {
                field,
                value: len as u64,
                min: u64::from(min),
                max: u64::from(max),
            });
        }
        Ok(())
    }

    fn check_observe(&self, o: &Observe) -> Result<()> {
        let account = self.known(o.robot)?;
        Self::check_len("recognitions", o.recognitions.len(), 0, MAX_RECOGNITIONS)?;
        self.check_sorted_landmarks(
            "recognition landmark",
            o.recognitions.iter().map(|r| r.landmark),
        )?;
        for r in &o.recognitions {
            if r.quality.0 == 0 || !r.quality.is_valid() {
                return Err(LedgerError::OutOfRange {
                    field: "recognition quality",
                    value: u64::from(r.quality.0),
                    min: 1,
                    max: u64::from(QUALITY_ONE),
                });
            }
        }
        if let Some(previous) = &account.observation
            && o.tick < previous.tick
        {
            return Err(LedgerError::OutOfRange {
                field: "observe tick",
                value: o.tick,
                min: previous.tick,
                max: u64::MAX,
            });
        }
        Ok(())
    }

    fn check_assist(&self, a: &Assist) -> Result<()> {
        self.known(a.helper)?;
        self.known(a.helped)?;
        if a.helper == a.helped {
            return Err(LedgerError::SameRobotTwice {
                robot: a.helper,
                first: "helper",
                second: "helped",
            });
        }
        Self::check_len(
            "assist landmarks",
            a.landmarks.len(),
            1,
            MAX_ASSIST_LANDMARKS,
        )?;
        self.check_sorted_landmarks("assist landmark", a.landmarks.iter().copied())
    }

    fn check_nav_outcome(&self, n: &NavOutcome) -> Result<()> {
        self.known(n.robot)?;
        self.check_landmark("navoutcome goal", n.goal)?;
        Self::check_len("navoutcome chain", n.chain.len(), 0, MAX_CHAIN_LEN)?;
        Self::check_len(
            "navoutcome landmarks",
            n.landmarks.len(),
            n.chain.len() as u32,
            n.chain.len() as u32,
        )?;
        let mut seen = BTreeSet::new();
        for &helper in &n.chain {
            self.known(helper)?;
            if helper == n.robot {
                return Err(LedgerError::SameRobotTwice {
                    robot: helper,
                    first: "navigator",
                    second: "chain member",
                });
            }
            if !seen.insert(helper) {
                return Err(LedgerError::SameRobotTwice {
                    robot: helper,
                    first: "chain member",
                    second: "chain member",
                });
            }
        }
        for &landmark in &n.landmarks {
            self.check_landmark("navoutcome hop landmark", landmark)?;
        }
        if let NavResult::Failed { hop, contradicted } = n.result {
            if hop as usize > n.chain.len() {
                return Err(LedgerError::OutOfRange {
                    field: "navoutcome failed hop",
                    value: u64::from(hop),
                    min: 0,
                    max: n.chain.len() as u64,
                });
            }
            if let Some(claim) = contradicted {
                if !seen.contains(&claim.claimant) {
                    return Err(LedgerError::InvalidTx {
                        robot: n.robot,
                        reason: "the contradicted claimant is not on the chain",
                    });
                }
                self.check_landmark("contradicted landmark", claim.landmark)?;
            }
        }
        Ok(())
    }

    fn check_evidence(&self, e: &Evidence) -> Result<()> {
        self.known(e.reporter)?;
        let offender = e.equivocation.offender();
        let account = self.known(offender)?;
        let (height, round) = (e.equivocation.height(), e.equivocation.round());
        if height == 0 || height > self.height.saturating_add(1) {
            return Err(LedgerError::InvalidEvidence {
                offender,
                reason: "the equivocation is for a height that has not started",
            });
        }
        if self.slashed.contains(&(offender, height, round)) {
            return Err(LedgerError::DuplicateEvidence {
                offender,
                height,
                round,
            });
        }
        e.equivocation.verify(&account.key)
    }

    /// Everything but the signatures: known robots, nonce, value ranges, signature count.
    pub(crate) fn check_tx_unsigned(&self, stx: &SignedTx) -> Result<()> {
        let tx = &stx.tx;
        let author = tx.author();
        let account = self.known(author)?;
        if tx.nonce < account.next_nonce {
            return Err(LedgerError::Replay {
                robot: author,
                nonce: tx.nonce,
                expected: account.next_nonce,
            });
        }
        if tx.nonce > account.next_nonce {
            return Err(LedgerError::FutureNonce {
                robot: author,
                nonce: tx.nonce,
                expected: account.next_nonce,
            });
        }
        if tx.nonce == u64::MAX {
            return Err(LedgerError::OutOfRange {
                field: "nonce",
                value: tx.nonce,
                min: 0,
                max: u64::MAX - 1,
            });
        }
        match &tx.body {
            TxBody::Observe(o) => self.check_observe(o)?,
            TxBody::Assist(a) => self.check_assist(a)?,
            TxBody::NavOutcome(n) => self.check_nav_outcome(n)?,
            TxBody::Evidence(e) => self.check_evidence(e)?,
        }
        let signers = tx.signers();
        if stx.signatures.len() != signers.as_slice().len() {
            return Err(LedgerError::InvalidTx {
                robot: author,
                reason: "wrong number of signatures for this kind",
            });
        }
        Ok(())
    }

    /// The (key, signed bytes, signature) triples of a transaction whose signers are known.
    fn signature_items(
        &self,
        stx: &SignedTx,
        tx_bytes: &[u8],
    ) -> Result<Vec<(VerifyingKey, Vec<u8>, Signature)>> {
        stx.tx
            .signers()
            .as_slice()
            .iter()
            .zip(&stx.signatures)
            .map(|((robot, ns), sig)| {
                Ok((
                    *self.verifying_key(*robot)?,
                    signed_message(*ns, tx_bytes),
                    *sig,
                ))
            })
            .collect()
    }

    /// The robot's key, decoded and checked once at genesis, for [`crypto::verify_prepared`].
    pub fn verifying_key(&self, robot: RobotId) -> Result<&VerifyingKey> {
        self.verifying_keys
            .get(robot as usize)
            .ok_or(LedgerError::UnknownRobot {
                robot,
                robot_count: self.robot_count(),
            })
    }

    /// Checks one transaction against this state: known robots, the nonce (a replay and a gap
    /// are both refused), value ranges, and every signature (one by one).
    pub fn check_tx(&self, stx: &SignedTx) -> Result<()> {
        self.check_tx_unsigned(stx)?;
        let bytes = stx.tx.to_bytes();
        for ((robot, ns), sig) in stx.tx.signers().as_slice().iter().zip(&stx.signatures) {
            crypto::verify_prepared(self.verifying_key(*robot)?, *ns, &bytes, sig)?;
        }
        Ok(())
    }

    /// Applies a checked transaction at block height `height`; records Assist pairs in `pairs`.
    fn apply_tx(&mut self, stx: &SignedTx, height: Height, pairs: &mut Vec<(RobotId, RobotId)>) {
        let tx = &stx.tx;
        if let Some(account) = self.accounts.get_mut(tx.author() as usize) {
            account.next_nonce = tx.nonce.saturating_add(1);
        }
        match &tx.body {
            TxBody::Observe(o) => {
                if let Some(account) = self.accounts.get_mut(o.robot as usize) {
                    account.observation = Some(Arc::new(Observation {
                        tick: o.tick,
                        height,
                        recognitions: o.recognitions.clone(),
                    }));
                }
            }
            TxBody::Assist(a) => pairs.push((a.helped, a.helper)),
            TxBody::NavOutcome(n) => self.apply_nav_outcome(n),
            TxBody::Evidence(e) => self.apply_evidence(e, height, stx.id()),
        }
    }

    fn claims(&self, robot: RobotId, landmark: LandmarkId) -> bool {
        self.observation(robot).is_some_and(|o| o.lists(landmark))
    }

    fn apply_nav_outcome(&mut self, n: &NavOutcome) {
        match n.result {
            NavResult::Reached => {
                let reward = self.config.reward_helper();
                for (&helper, &landmark) in n.chain.iter().zip(&n.landmarks) {
                    if self.claims(helper, landmark)
                        && let Some(account) = self.accounts.get_mut(helper as usize)
                    {
                        account.stake = account.stake.saturating_add(reward);
                    }
                }
            }
            NavResult::Failed {
                contradicted: Some(claim),
                ..
            } => {
                if self.claims(claim.claimant, claim.landmark) {
                    let penalty = self.config.penalty_contradicted();
                    if let Some(account) = self.accounts.get_mut(claim.claimant as usize) {
                        account.stake = account.stake.saturating_sub(penalty);
                    }
                }
            }
            NavResult::Failed {
                contradicted: None, ..
            } => {}
        }
    }

    fn apply_evidence(&mut self, e: &Evidence, included_at: Height, evidence_id: Hash) {
        let offender = e.equivocation.offender();
        let (height, round) = (e.equivocation.height(), e.equivocation.round());
        let fraction = self.config.slash_fraction();
        let Some(account) = self.accounts.get_mut(offender as usize) else {
            return;
        };
        let amount = fraction.of_stake(account.stake);
        account.stake = account.stake.saturating_sub(amount);
        self.slashed.insert((offender, height, round));
        self.slashes.push(SlashRecord {
            offender,
            height,
            round,
            amount,
            reporter: e.reporter,
            included_at,
            evidence_id,
        });
    }

    // ------------------------------------------------------------ blocks

    /// Drops window blocks that fall out of the window once block `height` is applied.
    fn slide_window(&mut self, height: Height) {
        let window = self.config.alpha_window_blocks;
        while let Some(front) = self.assist_window.front() {
            if front.height.saturating_add(window) > height {
                break;
            }
            let Some(old) = self.assist_window.pop_front() else {
                break;
            };
            for pair in old.pairs {
                if let Some(count) = self.alpha_counts.get_mut(&pair) {
                    *count = count.saturating_sub(1);
                    if *count == 0 {
                        self.alpha_counts.remove(&pair);
                    }
                }
            }
        }
    }

    fn push_window(&mut self, height: Height, pairs: Vec<(RobotId, RobotId)>) {
        if pairs.is_empty() {
            return;
        }
        for pair in &pairs {
            *self.alpha_counts.entry(*pair).or_insert(0) += 1;
        }
        self.assist_window.push_back(AssistBlock { height, pairs });
    }

    /// The state root committed by the last applied header (at height 0: the root of the
    /// genesis state). Equal on every node at one height; the store keeps it as a digest.
    pub fn state_root(&self) -> Hash {
        self.committed_root
    }

    /// blake3 of the canonical state encoding (docs/FORMAT.md, "State root"). For a block at
    /// height h it is taken after the block's transactions, with height h and the parent hash
    /// (the block's own hash cannot be inside its own header).
    fn compute_state_root(&self) -> Hash {
        let mut out = Vec::with_capacity(64 + self.accounts.len() * 64);
        self.encode_state(&mut out);
        Hash::of(&out)
    }

    fn encode_state(&self, out: &mut Vec<u8>) {
        put_version(out);
        self.genesis_hash.encode(out);
        put_u64(out, self.height);
        self.last_hash.encode(out);
        put_u64(out, self.last_timestamp);
        put_u32(out, self.accounts.len() as u32);
        for a in &self.accounts {
            a.key.encode(out);
            a.stake.encode(out);
            put_u64(out, a.next_nonce);
            let observation = a.observation.as_deref().map(ObservationBytes);
            put_option(out, &observation);
        }
        put_u32(out, self.assist_window.len() as u32);
        for b in &self.assist_window {
            put_u64(out, b.height);
            put_list(out, &b.pairs);
        }
        put_u32(out, self.slashes.len() as u32);
        for s in &self.slashes {
            put_u32(out, s.offender);
            put_u64(out, s.height);
            put_u32(out, s.round);
            s.amount.encode(out);
            put_u32(out, s.reporter);
            put_u64(out, s.included_at);
            s.evidence_id.encode(out);
        }
    }

    /// The whole state as bytes, for a host to store and load instead of replaying the chain:
    /// the state-root encoding (docs/FORMAT.md, "State root") followed by the state root of the
    /// last applied header. Config, landmarks and keys come from the genesis on load.
    pub fn snapshot_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(128 + self.accounts.len() * 64);
        self.encode_state(&mut out);
        self.committed_root.encode(&mut out);
        out
    }

    /// The state that [`State::snapshot_bytes`] wrote, for the team of `genesis` and `config`.
    /// Refuses bytes that do not decode, that belong to another genesis (hash, robot count or
    /// keys differ) or that hold out-of-range robot ids. The caller must still check the
    /// result against its chain (height, `last_hash` and `state_root` of the block there):
    /// bytes that decode are not yet bytes that are right.
    pub fn from_snapshot(genesis: &Genesis, config: &LedgerConfig, bytes: &[u8]) -> Result<State> {
        let mut state = State::genesis(genesis, config)?;
        let mut r = Reader::new(bytes);
        r.version("state snapshot")?;
        if Hash::decode(&mut r)? != state.genesis_hash {
            return Err(LedgerError::SnapshotMismatch {
                field: "genesis hash",
            });
        }
        state.height = r.u64("snapshot height")?;
        state.last_hash = Hash::decode(&mut r)?;
        state.last_timestamp = r.u64("snapshot timestamp")?;
        let robots = state.accounts.len();
        if r.len(u32::MAX, "snapshot accounts")? != robots {
            return Err(LedgerError::SnapshotMismatch {
                field: "robot count",
            });
        }
        for account in &mut state.accounts {
            if PublicKey::decode(&mut r)? != account.key {
                return Err(LedgerError::SnapshotMismatch { field: "robot key" });
            }
            account.stake = Stake::decode(&mut r)?;
            account.next_nonce = r.u64("snapshot nonce")?;
            account.observation = if r.bool("snapshot observation")? {
                Some(Arc::new(Observation {
                    tick: r.u64("observation tick")?,
                    height: r.u64("observation height")?,
                    recognitions: r.list(u32::MAX, "observation recognitions")?,
                }))
            } else {
                None
            };
        }
        let in_range = |id: RobotId| (id as usize) < robots;
        let windows = r.len(u32::MAX, "snapshot assist window")?;
        for _ in 0..windows {
            let height = r.u64("assist block height")?;
            let pairs: Vec<(RobotId, RobotId)> = r.list(u32::MAX, "assist pairs")?;
            if !pairs.iter().all(|(i, j)| in_range(*i) && in_range(*j)) {
                return Err(LedgerError::SnapshotMismatch {
                    field: "assist robot id",
                });
            }
            state.push_window(height, pairs);
        }
        let slashes = r.len(u32::MAX, "snapshot slashes")?;
        for _ in 0..slashes {
            let record = SlashRecord {
                offender: r.u32("slash offender")?,
                height: r.u64("slash height")?,
                round: r.u32("slash round")?,
                amount: Stake::decode(&mut r)?,
                reporter: r.u32("slash reporter")?,
                included_at: r.u64("slash included_at")?,
                evidence_id: Hash::decode(&mut r)?,
            };
            if !in_range(record.offender) {
                return Err(LedgerError::SnapshotMismatch {
                    field: "slash offender",
                });
            }
            state
                .slashed
                .insert((record.offender, record.height, record.round));
            state.slashes.push(record);
        }
        state.committed_root = Hash::decode(&mut r)?;
        r.finish("state snapshot")?;
        state.committee = Committee::from_accounts(&state.accounts, state.config.committee_size);
        Ok(state)
    }

    /// Checks the header fields that do not need execution.
    fn check_header(&self, header: &Header, tx_count: usize) -> Result<()> {
        if header.version != crate::codec::VERSION {
            return Err(LedgerError::InvalidBlockVersion {
                found: header.version,
                expected: crate::codec::VERSION,
            });
        }
        if header.height != self.height.saturating_add(1) {
            return Err(LedgerError::InvalidBlockHeight {
                block_height: header.height,
                state_height: self.height,
            });
        }
        if header.parent != self.last_hash {
            return Err(LedgerError::InvalidParent {
                block_parent: header.parent,
                state_last_hash: self.last_hash,
            });
        }
        if !self.committee.is_member(header.proposer) {
            return Err(LedgerError::ProposerNotInCommittee {
                proposer: header.proposer,
            });
        }
        if header.timestamp < self.last_timestamp {
            return Err(LedgerError::TimestampBeforeParent {
                block_timestamp: header.timestamp,
                parent_timestamp: self.last_timestamp,
            });
        }
        let max = self.config.block_max_txs as usize;
        if tx_count > max {
            return Err(LedgerError::TooManyTxs {
                count: tx_count,
                max,
            });
        }
        Ok(())
    }

    /// Executes `block` on a copy of the state and returns the copy; `self` is untouched.
    /// Transactions for which `verified(id)` holds skip the signature batch (the caller checked
    /// exactly these signed bytes before: the id covers the signatures).
    fn execute(&self, block: &Block, verified: &dyn Fn(&Hash) -> bool) -> Result<State> {
        let header = &block.header;
        self.check_header(header, block.txs.len())?;
        let height = header.height;
        let mut next = self.clone();
        next.slide_window(height);
        let mut pairs = Vec::new();
        let mut ids = Vec::with_capacity(block.txs.len());
        let mut keys = Vec::with_capacity(block.txs.len());
        let mut messages = Vec::with_capacity(block.txs.len());
        let mut signatures = Vec::with_capacity(block.txs.len());
        let mut block_bytes = 0usize;
        for (index, stx) in block.txs.iter().enumerate() {
            let wrap = |source: LedgerError| LedgerError::InvalidBlockTx {
                height,
                index,
                source: Box::new(source),
            };
            next.check_tx_unsigned(stx).map_err(wrap)?;
            // Encode once, straight after the first signer's tag: the signed message of the
            // first signature is this buffer, and the transaction bytes are its tail.
            let first_tag = Namespace::Tx.tag();
            let mut first_message = Vec::with_capacity(first_tag.len() + 128);
            first_message.extend_from_slice(first_tag);
            stx.tx.encode(&mut first_message);
            let tx_bytes = &first_message[first_tag.len()..];
            block_bytes = block_bytes
                .saturating_add(tx_bytes.len())
                .saturating_add(stx.signatures.len() * crate::crypto::SIGNATURE_LEN);
            if block_bytes > MAX_BLOCK_TX_BYTES {
                return Err(LedgerError::BlockTooLarge {
                    bytes: block_bytes,
                    max: MAX_BLOCK_TX_BYTES,
                });
            }
            let mut hasher = blake3::Hasher::new();
            hasher.update(tx_bytes);
            for sig in &stx.signatures {
                hasher.update(&sig.0);
            }
            let id = Hash(*hasher.finalize().as_bytes());
            ids.push(id);
            if verified(&id) {
                next.apply_tx(stx, height, &mut pairs);
                continue;
            }
            let signers = stx.tx.signers();
            let mut rest = Vec::new();
            for ((robot, ns), sig) in signers.as_slice().iter().zip(&stx.signatures).skip(1) {
                rest.push((
                    *next.verifying_key(*robot).map_err(wrap)?,
                    signed_message(*ns, tx_bytes),
                    *sig,
                ));
            }
            if let (Some((robot, ns)), Some(sig)) =
                (signers.as_slice().first(), stx.signatures.first())
            {
                debug_assert_eq!(
                    *ns,
                    Namespace::Tx,
                    "the first signer signs under the Tx tag"
                );
                keys.push(*next.verifying_key(*robot).map_err(wrap)?);
                messages.push(first_message);
                signatures.push(*sig);
            }
            for (key, message, sig) in rest {
                keys.push(key);
                messages.push(message);
                signatures.push(sig);
            }
            next.apply_tx(stx, height, &mut pairs);
        }
        let computed = merkle_root(&ids);
        if computed != header.tx_root {
            return Err(LedgerError::TxRootMismatch {
                header: header.tx_root,
                computed,
            });
        }
        // Every clone of this block (each engine's, the chain's) now knows its ids.
        block.txs.set_ids(ids);
        crypto::verify_batch_prepared(&keys, &messages, signatures.iter(), || {
            // Name the culprit: re-check each transaction alone against the pre-block state
            // chain (signatures do not depend on state beyond the keys, which never change).
            for (index, stx) in block.txs.iter().enumerate() {
                let bytes = stx.tx.to_bytes();
                for ((robot, ns), sig) in stx.tx.signers().as_slice().iter().zip(&stx.signatures) {
                    let key = self.verifying_key(*robot)?;
                    crypto::verify_prepared(key, *ns, &bytes, sig).map_err(|source| {
                        LedgerError::InvalidBlockTx {
                            height,
                            index,
                            source: Box::new(source),
                        }
                    })?;
                }
            }
            Ok(())
        })?;
        next.push_window(height, pairs);
        next.height = height;
        next.last_timestamp = header.timestamp;
        // state_root commits to the parent hash: last_hash still holds it here.
        let computed = next.compute_state_root();
        if computed != header.state_root {
            return Err(LedgerError::StateRootMismatch {
                header: header.state_root,
                computed,
            });
        }
        next.last_hash = header.hash();
        next.committed_root = computed;
        next.committee = Committee::from_accounts(&next.accounts, next.config.committee_size);
        Ok(next)
    }

    /// Checks `block` as the next block: header fields, size, `tx_root`, every transaction (one
    /// batch signature verification) and `state_root`.
    pub fn validate_block(&self, block: &Block) -> Result<()> {
        self.execute(block, &|_| false).map(|_| ())
    }

    /// Validates `block` (as [`State::validate_block`]) and moves to the state after it. On an
    /// error the state is unchanged.
    pub fn apply_block(&mut self, block: &Block) -> Result<()> {
        *self = self.execute(block, &|_| false)?;
        Ok(())
    }

    /// [`State::apply_block`], skipping the signatures of the transactions whose id `verified`
    /// accepts (a host passes its mempool: those were verified on admission). Every other
    /// check is made; the verdict is the same as `apply_block`'s, because a signature that
    /// verified alone also passes in a batch.
    pub fn apply_block_verified(
        &mut self,
        block: &Block,
        verified: &dyn Fn(&Hash) -> bool,
    ) -> Result<()> {
        *self = self.execute(block, verified)?;
        Ok(())
    }

    /// Builds the next block from `candidates`: sorts them by nonce (stable, so each author's
    /// transactions keep their order), keeps each one that applies after those kept before it,
    /// up to `block_max_txs`, and fills `tx_root` and `state_root`. A timestamp before the
    /// parent's is raised to it. Signatures are batch-checked; when the batch fails, the
    /// transactions with a bad signature are dropped one by one.
    pub fn propose_block(
        &self,
        round: Round,
        proposer: RobotId,
        timestamp: u64,
        candidates: Vec<SignedTx>,
    ) -> Block {
        self.build_block(round, proposer, timestamp, candidates, false)
    }

    /// [`State::propose_block`] for candidates whose signatures were all verified already (a
    /// mempool that checks on admission): no signature is checked again.
    pub fn propose_block_checked(
        &self,
        round: Round,
        proposer: RobotId,
        timestamp: u64,
        candidates: Vec<SignedTx>,
    ) -> Block {
        self.build_block(round, proposer, timestamp, candidates, true)
    }

    /// Batch-verifies the signatures of `txs` against the robots' keys; false when one is
    /// missing, its signer unknown, or the batch fails. Hosts use it to admit a burst of
    /// transactions with one batch (`Input::Verified`).
    pub fn verify_tx_signatures(&self, txs: &[SignedTx]) -> bool {
        txs.iter()
            .all(|stx| stx.signatures.len() == stx.tx.signers().as_slice().len())
            && self.signatures_ok(txs)
    }

    fn build_block(
        &self,
        round: Round,
        proposer: RobotId,
        timestamp: u64,
        mut candidates: Vec<SignedTx>,
        signatures_checked: bool,
    ) -> Block {
        candidates.sort_by_key(|stx| stx.tx.nonce);
        let keep = self.select_txs(&candidates, false);
        let keep = if signatures_checked || self.signatures_ok(&keep) {
            keep
        } else {
            self.select_txs(&keep, true)
        };
        let height = self.height.saturating_add(1);
        let timestamp = timestamp.max(self.last_timestamp);
        let mut next = self.clone();
        next.slide_window(height);
        let mut pairs = Vec::new();
        for stx in &keep {
            next.apply_tx(stx, height, &mut pairs);
        }
        next.push_window(height, pairs);
        next.height = height;
        next.last_timestamp = timestamp;
        let txs = Txs::new(keep);
        Block {
            header: Header {
                version: crate::codec::VERSION,
                height,
                parent: self.last_hash,
                round,
                proposer,
                tx_root: merkle_root(txs.ids()),
                state_root: next.compute_state_root(),
                timestamp,
            },
            txs,
        }
    }

    /// The candidates that apply in order on top of this state, at most `block_max_txs`;
    /// with `check_signatures`, each signature is checked too.
    fn select_txs(&self, candidates: &[SignedTx], check_signatures: bool) -> Vec<SignedTx> {
        let height = self.height.saturating_add(1);
        let max = self.config.block_max_txs as usize;
        let mut scratch = self.clone();
        scratch.slide_window(height);
        let mut pairs = Vec::new();
        let mut keep = Vec::new();
        let mut ids = BTreeSet::new();
        let mut block_bytes = 0usize;
        for stx in candidates {
            if keep.len() >= max {
                break;
            }
            let ok = if check_signatures {
                scratch.check_tx(stx)
            } else {
                scratch.check_tx_unsigned(stx)
            };
            if ok.is_err() {
                continue;
            }
            let bytes = stx.to_bytes();
            if block_bytes.saturating_add(bytes.len()) > MAX_BLOCK_TX_BYTES {
                continue;
            }
            if ids.insert(Hash::of(&bytes)) {
                block_bytes += bytes.len();
                scratch.apply_tx(stx, height, &mut pairs);
                keep.push(stx.clone());
            }
        }
        keep
    }

    fn signatures_ok(&self, txs: &[SignedTx]) -> bool {
        let mut items = Vec::new();
        for stx in txs {
            let bytes = stx.tx.to_bytes();
            match self.signature_items(stx, &bytes) {
                Ok(list) => items.extend(list),
                Err(_) => return false,
            }
        }
        let keys: Vec<VerifyingKey> = items.iter().map(|(k, _, _)| *k).collect();
        let messages: Vec<Vec<u8>> = items.iter().map(|(_, m, _)| m.clone()).collect();
        crypto::verify_batch_prepared(&keys, &messages, items.iter().map(|(_, _, s)| s), || Ok(()))
            .is_ok()
    }
}

/// An observation as the state root encodes it: tick, height, recognitions.
struct ObservationBytes<'a>(&'a Observation);

impl Encode for ObservationBytes<'_> {
    fn encode(&self, out: &mut Vec<u8>) {
        put_u64(out, self.0.tick);
        put_u64(out, self.0.height);
        put_list(out, &self.0.recognitions);
    }
}
