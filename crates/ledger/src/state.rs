//! The ledger state, a pure function of the finalized chain (DESIGN.md section 2).
//!
//! It holds, per robot: the public key, the stake, the next expected nonce and the latest
//! observation; the confirmed `Assist` pairs of the last `alpha_window_blocks` blocks (from which
//! `alpha` comes); and the slashing records. The committee (top K robots by stake) is derived
//! from the stakes after every block.
//!
//! Transitions take values whose signatures are checked already (`crypto::Verified`, made where
//! they entered the node); the state itself checks no signature:
//! - [`State::check_tx`] checks one transaction against the state (known robots, nonce, ranges);
//! - [`State::propose_block`] builds a block from candidates, keeping those that apply in order;
//! - [`State::validate_block`] / [`State::apply_block`] check a block (height, parent, proposer,
//!   timestamp, size, `tx_root`, every transaction, and `state_root`) and, for `apply_block`,
//!   move to the new state. A failed block leaves the state untouched: blocks execute on a copy
//!   that replaces the state only on success.
//!
//! The stake rules (constants in [`LedgerConfig`], explained in docs/PROTOCOL.md (section "State and stake rules")):
//! - `NavOutcome` `Reached`: the navigator pays every helper `chain[h]` whose latest on-chain
//!   observation lists its hop landmark `landmarks[h]` `reward_helper_micro` (a transfer:
//!   nothing is minted, so a colluding pair farms nothing);
//! - every false claim a `NavOutcome` reports (a failed route's `contradicted`, the
//!   `recovered` ones): when the ledger really holds the claim, the navigator holds the bond,
//!   and it has not been counted against this claimant within the outcome window, the
//!   claimant loses `blame_bps * s_c * s_r / S` (at most `penalty_contradicted_micro`), and an
//!   [`Accusation`] is kept. A group holding a stake fraction f so takes at most
//!   `blame_bps * f` of a robot's stake per window, however many identities and reports;
//! - `Evidence`: the offender loses `slash_bps` of its stake (its unbonding stake included),
//!   once per (offender, height, round), and a [`SlashRecord`] is kept;
//! - `Member` (docs/PROTOCOL.md, "Membership"): `Join` moves at least `join_bond_micro` of the
//!   sponsor's stake to a new account with a new key (id = the robot count before it);
//!   `Leave` moves the robot's whole stake to unbonding, released by `Unbond` no earlier than
//!   `unbond_delay_blocks` later. The committee is derived from the stakes after each block,
//!   so a join or a leave changes it from the next height on, never within one.
//!
//! Navigability and the leader weights read the state through one conversion, in
//! [`crate::scoring`].

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::sync::Arc;

use navchain_core::{Hash, LandmarkId, QUALITY_ONE, Quality, Recognition, RobotId, Stake};

use crate::block::{BLOCK_TX_BYTES_MAX, Block, CertifiedBlock, Header, Height, Round};
use crate::codec::{Decode, Encode, Reader, put_list, put_option, put_u32, put_u64, put_version};
use crate::committee::Committee;
use crate::config::{ALPHA_LEVELS, LedgerConfig};
use crate::crypto::{PublicKey, SIGNATURE_LEN};
use crate::error::{LedgerError, Result};
use crate::genesis::{Genesis, ROBOTS_MAX, genesis_hash};
use crate::merkle::merkle_root;
use crate::tx::{
    ASSIST_LANDMARKS_MAX, Assist, CHAIN_LEN_MAX, EVIDENCE_NONCE, Evidence, FALSE_CLAIMS_MAX,
    Member, MemberOp, NavOutcome, NavResult, Observe, RECOGNITIONS_MAX, SignedTx, Transaction,
    TxBody,
};
use crate::verify::{KeyBook, Verified};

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
    /// Stake that left (`Leave`) and is not yet released: no power, no weight, still slashable.
    pub unbonding: Stake,
    /// The first height at which `Unbond` may release `unbonding` (0 when nothing unbonds).
    pub unbond_at: Height,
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

/// A counted report of a false claim: `reporter` found a claim of `claimant` false at block
/// `height`. While it is in the outcome window (`outcome_window_blocks`), another report by the
/// same reporter about the same claimant counts for nothing.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Accusation {
    pub claimant: RobotId,
    pub reporter: RobotId,
    /// Height of the block that carried the report.
    pub height: Height,
    /// The reporter's stake as a share of the team's total when the report applied, in parts
    /// per million.
    pub share_ppm: u32,
    /// The stake the claimant lost by it (micro-units).
    pub amount: Stake,
}

/// Parts per million: the unit of [`Accusation::share_ppm`].
pub const PPM: u64 = 1_000_000;

/// The committee of the robots' accounts (robot id = position).
fn committee_of(accounts: &[Account], size: u32) -> Committee {
    let robots = accounts
        .iter()
        .enumerate()
        .map(|(i, a)| (RobotId(i as u32), a.key, a.stake));
    Committee::top_by_stake(robots, size)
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
    /// Blocks of the alpha window that carried Assist transactions, oldest first. Each block's
    /// pairs and the counts below are shared by every copy of the state until one copy changes
    /// them (`Arc::make_mut`): the simulated network holds a copy per engine, and a deep copy of
    /// a large window per engine and block was most of a copy's cost.
    assist_window: VecDeque<Arc<AssistBlock>>,
    /// `(helped i, helper j)` -> Assist count within the window.
    alpha_counts: Arc<BTreeMap<(RobotId, RobotId), u32>>,
    slashes: Vec<SlashRecord>,
    slashed: BTreeSet<(RobotId, Height, Round)>,
    /// Counted reports of the outcome window, oldest first.
    accusations: VecDeque<Accusation>,
    /// `(claimant, reporter)` of every accusation in the window.
    accused: BTreeSet<(RobotId, RobotId)>,
    /// Per claimant: the sum of `share_ppm` of its accusations in the window.
    accused_share: BTreeMap<RobotId, u64>,
    committee: Committee,
    /// Each robot's key, decoded once (at genesis, or when its `Join` applied; a robot's key
    /// never changes) and shared by every copy of the state: hosts build their
    /// `crypto::Verifier` from it.
    keys: KeyBook,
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
                unbonding: Stake::ZERO,
                unbond_at: 0,
            })
            .collect();
        let committee = committee_of(&accounts, config.committee_size);
        let public_keys: Vec<PublicKey> = accounts.iter().map(|a| a.key).collect();
        let keys = KeyBook::new(&public_keys)?;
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
            alpha_counts: Arc::new(BTreeMap::new()),
            slashes: Vec::new(),
            slashed: BTreeSet::new(),
            accusations: VecDeque::new(),
            accused: BTreeSet::new(),
            accused_share: BTreeMap::new(),
            committee,
            keys,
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
        self.accounts.get(robot.index())
    }

    /// Every robot's account, by robot id.
    pub fn accounts(&self) -> &[Account] {
        &self.accounts
    }

    /// The robots' keys (a robot's never changes; a `Join` adds one), for hosts that verify
    /// signatures (`crypto::Verifier`).
    pub fn keys(&self) -> &KeyBook {
        &self.keys
    }

    /// The genesis distinctiveness `d_k` of every landmark.
    pub fn distinctiveness(&self) -> &[Quality] {
        &self.distinctiveness
    }

    /// Every `(helped i, helper j)` pair with a confirmed Assist in the window, with its count,
    /// in pair order.
    pub fn alpha_counts(&self) -> impl Iterator<Item = ((RobotId, RobotId), u32)> + '_ {
        self.alpha_counts
            .iter()
            .map(|(pair, count)| (*pair, *count))
    }

    /// The pairs of [`State::alpha_counts`] whose helped robot is `i`.
    pub fn alpha_partners(&self, i: RobotId) -> impl Iterator<Item = (RobotId, u32)> + '_ {
        self.alpha_counts
            .range((i, RobotId(0))..=(i, RobotId(u32::MAX)))
            .map(|(&(_, j), &count)| (j, count))
    }

    pub fn public_key(&self, robot: RobotId) -> Option<PublicKey> {
        self.account(robot).map(|a| a.key)
    }

    /// The robot's stake (0 for an unknown robot).
    pub fn stake_of(&self, robot: RobotId) -> Stake {
        self.account(robot).map_or(Stake::ZERO, |a| a.stake)
    }

    /// Sum of all stakes (saturating), unbonding stake not counted: it has no weight.
    pub fn total_stake(&self) -> Stake {
        self.accounts
            .iter()
            .fold(Stake::ZERO, |sum, a| sum.saturating_add(a.stake))
    }

    /// The robot's unbonding stake and the height from which `Unbond` may release it.
    pub fn unbonding_of(&self, robot: RobotId) -> (Stake, Height) {
        self.account(robot)
            .map_or((Stake::ZERO, 0), |a| (a.unbonding, a.unbond_at))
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

    /// The counted reports of false claims within the outcome window, oldest first.
    pub fn accusations(&self) -> impl Iterator<Item = &Accusation> + '_ {
        self.accusations.iter()
    }

    /// The stake share (parts per million, at report time) of the distinct reporters whose
    /// report against `claimant` counted within the outcome window. Planners may route around
    /// a robot that many report (docs/PROTOCOL.md, "Outcome rules"); it moves no stake itself.
    pub fn accused_share_ppm(&self, claimant: RobotId) -> u64 {
        self.accused_share.get(&claimant).copied().unwrap_or(0)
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

    // ------------------------------------------------------------ transactions

    fn known(&self, robot: RobotId) -> Result<&Account> {
        self.accounts
            .get(robot.index())
            .ok_or(LedgerError::UnknownRobot {
                robot,
                robot_count: self.robot_count(),
            })
    }

    fn check_landmark(&self, field: &'static str, landmark: LandmarkId) -> Result<()> {
        if landmark.0 >= self.landmark_count {
            return Err(LedgerError::OutOfRange {
                field,
                value: u64::from(landmark.0),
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
                    previous: u64::from(p.0),
                    value: u64::from(landmark.0),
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
        Self::check_len("recognitions", o.recognitions.len(), 0, RECOGNITIONS_MAX)?;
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
            ASSIST_LANDMARKS_MAX,
        )?;
        self.check_sorted_landmarks("assist landmark", a.landmarks.iter().copied())
    }

    fn check_nav_outcome(&self, n: &NavOutcome) -> Result<()> {
        self.known(n.robot)?;
        self.check_landmark("navoutcome goal", n.goal)?;
        Self::check_len("navoutcome chain", n.chain.len(), 0, CHAIN_LEN_MAX)?;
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
        Self::check_len(
            "navoutcome recovered claims",
            n.recovered.len(),
            0,
            FALSE_CLAIMS_MAX,
        )?;
        let mut claims = BTreeSet::new();
        for claim in n.false_claims() {
            if !seen.contains(&claim.claimant) {
                return Err(LedgerError::InvalidTx {
                    robot: n.robot,
                    reason: "a recovered claim's claimant is not on the chain",
                });
            }
            self.check_landmark("recovered claim landmark", claim.landmark)?;
            if !claims.insert((claim.claimant, claim.landmark)) {
                return Err(LedgerError::InvalidTx {
                    robot: n.robot,
                    reason: "a false claim is listed twice",
                });
            }
        }
        Ok(())
    }

    /// The membership checks (docs/PROTOCOL.md, "Membership"), for a transaction in the block
    /// at the next height.
    fn check_member(&self, m: &Member) -> Result<()> {
        let account = self.known(m.robot)?;
        let height = self.height.saturating_add(1);
        match m.op {
            MemberOp::Join { key, bond } => {
                if bond.0 < self.config.join_bond_micro || bond > account.stake {
                    return Err(LedgerError::OutOfRange {
                        field: "join bond",
                        value: bond.0,
                        min: self.config.join_bond_micro,
                        max: account.stake.0,
                    });
                }
                if self.accounts.len() >= ROBOTS_MAX as usize {
                    return Err(LedgerError::InvalidTx {
                        robot: m.robot,
                        reason: "the team already has the most robots a genesis may list",
                    });
                }
                key.to_verifying_key()?;
                // At most ROBOTS_MAX keys to compare, and at most block_txs_max joins a block.
                if self.accounts.iter().any(|a| a.key == key) {
                    return Err(LedgerError::InvalidTx {
                        robot: m.robot,
                        reason: "the joining key is a robot's key already",
                    });
                }
                Ok(())
            }
            MemberOp::Leave => {
                if account.stake.0 == 0 {
                    return Err(LedgerError::InvalidTx {
                        robot: m.robot,
                        reason: "a robot without stake has nothing to leave with",
                    });
                }
                Ok(())
            }
            MemberOp::Unbond => {
                if account.unbonding.0 == 0 {
                    return Err(LedgerError::InvalidTx {
                        robot: m.robot,
                        reason: "nothing is unbonding (Leave first)",
                    });
                }
                if height < account.unbond_at {
                    return Err(LedgerError::OutOfRange {
                        field: "unbond height",
                        value: height,
                        min: account.unbond_at,
                        max: u64::MAX,
                    });
                }
                Ok(())
            }
        }
    }

    fn check_evidence(&self, e: &Evidence) -> Result<()> {
        self.known(e.reporter)?;
        let offender = e.equivocation.offender();
        self.known(offender)?;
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
        e.equivocation.check_conflict()
    }

    /// Checks one transaction against this state: known robots, the nonce (a replay and a gap
    /// are both refused), value ranges and the signature count. Its signatures were checked
    /// where it entered the node (the `Verified` it comes in).
    pub fn check_tx(&self, tx: &Verified<SignedTx>) -> Result<()> {
        self.check_tx_fields(tx)
    }

    fn check_tx_fields(&self, stx: &SignedTx) -> Result<()> {
        let tx = &stx.tx;
        let author = tx.author();
        let account = self.known(author)?;
        if let TxBody::Evidence(e) = &tx.body {
            // Evidence is outside the reporter's nonce sequence: it is valid once per offence
            // (the slashed set makes a replay a duplicate), so an engine that files it never
            // races its own robot's transactions for a nonce (see `EVIDENCE_NONCE`).
            if tx.nonce != EVIDENCE_NONCE {
                return Err(LedgerError::OutOfRange {
                    field: "evidence nonce",
                    value: tx.nonce,
                    min: EVIDENCE_NONCE,
                    max: EVIDENCE_NONCE,
                });
            }
            self.check_evidence(e)?;
            return Self::check_signature_count(stx);
        }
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
        self.check_body(tx)?;
        Self::check_signature_count(stx)
    }

    /// The checks of a transaction's body alone against this state (known robots, value ranges,
    /// order), without its nonce or signatures: what a node checks before it signs a
    /// transaction for its own robot, so that nothing is signed for a bad request.
    pub fn check_body(&self, tx: &Transaction) -> Result<()> {
        match &tx.body {
            TxBody::Observe(o) => self.check_observe(o),
            TxBody::Assist(a) => self.check_assist(a),
            TxBody::NavOutcome(n) => self.check_nav_outcome(n),
            TxBody::Evidence(e) => self.check_evidence(e),
            TxBody::Member(m) => self.check_member(m),
        }
    }

    /// True when `tx` can never apply on top of this state or any later one: its nonce is used
    /// already, or (for `Evidence`) its offence is slashed already. A mempool drops these.
    pub fn is_spent(&self, tx: &SignedTx) -> bool {
        match &tx.tx.body {
            TxBody::Evidence(e) => self.slashed.contains(&(
                e.equivocation.offender(),
                e.equivocation.height(),
                e.equivocation.round(),
            )),
            _ => tx.tx.nonce < self.next_nonce(tx.tx.author()),
        }
    }

    fn check_signature_count(stx: &SignedTx) -> Result<()> {
        if stx.signatures.len() != stx.tx.signers().as_slice().len() {
            return Err(LedgerError::InvalidTx {
                robot: stx.tx.author(),
                reason: "wrong number of signatures for this kind",
            });
        }
        Ok(())
    }

    /// Applies a checked transaction (`id` is its id) at block height `height`; records Assist
    /// pairs in `pairs`.
    fn apply_tx(
        &mut self,
        stx: &SignedTx,
        id: Hash,
        height: Height,
        pairs: &mut Vec<(RobotId, RobotId)>,
    ) {
        let tx = &stx.tx;
        if !matches!(tx.body, TxBody::Evidence(_))
            && let Some(account) = self.accounts.get_mut(tx.author().index())
        {
            account.next_nonce = tx.nonce.saturating_add(1);
        }
        match &tx.body {
            TxBody::Observe(o) => {
                if let Some(account) = self.accounts.get_mut(o.robot.index()) {
                    account.observation = Some(Arc::new(Observation {
                        tick: o.tick,
                        height,
                        recognitions: o.recognitions.clone(),
                    }));
                }
            }
            // Only bonded robots count in alpha: identities without stake cannot reach the
            // scoring of the leader weights through the committee's alpha partners.
            TxBody::Assist(a) => {
                let bond = self.config.report_bond();
                if self.stake_of(a.helper) >= bond
                    && self.stake_of(a.helped) >= bond
                    && self.stake_of(a.helper).0 > 0
                    && self.stake_of(a.helped).0 > 0
                {
                    pairs.push((a.helped, a.helper));
                }
            }
            TxBody::NavOutcome(n) => self.apply_nav_outcome(n, height),
            TxBody::Evidence(e) => self.apply_evidence(e, height, id),
            TxBody::Member(m) => self.apply_member(m, height),
        }
    }

    /// Join, leave, unbond (checked by [`State::check_member`]).
    fn apply_member(&mut self, m: &Member, height: Height) {
        let delay = self.config.unbond_delay_blocks;
        match m.op {
            MemberOp::Join { key, bond } => {
                let Ok(keys) = self.keys.with(key) else {
                    return;
                };
                let Some(sponsor) = self.accounts.get_mut(m.robot.index()) else {
                    return;
                };
                sponsor.stake = sponsor.stake.saturating_sub(bond);
                self.keys = keys;
                self.accounts.push(Account {
                    key,
                    stake: bond,
                    next_nonce: 0,
                    observation: None,
                    unbonding: Stake::ZERO,
                    unbond_at: 0,
                });
            }
            MemberOp::Leave => {
                if let Some(a) = self.accounts.get_mut(m.robot.index()) {
                    a.unbonding = a.unbonding.saturating_add(a.stake);
                    a.stake = Stake::ZERO;
                    a.unbond_at = height.saturating_add(delay);
                }
            }
            MemberOp::Unbond => {
                if let Some(a) = self.accounts.get_mut(m.robot.index()) {
                    a.unbonding = Stake::ZERO;
                    a.unbond_at = 0;
                }
            }
        }
    }

    fn claims(&self, robot: RobotId, landmark: LandmarkId) -> bool {
        self.observation(robot).is_some_and(|o| o.lists(landmark))
    }

    /// The outcome rules (docs/PROTOCOL.md, "Outcome rules"):
    /// - `Reached`: the navigator pays each helper of its chain `reward_helper_micro` out of
    ///   its own stake (as long as it has any): a transfer, so no outcome mints stake, and a
    ///   colluding pair that rewards each other moves stake from one pocket to the other. What
    ///   the helper claims now does not matter: a navigator that reported after its helpers
    ///   had moved on (observed again) would otherwise pay nothing for the help it used;
    /// - every false claim reported (a failed route's `contradicted` and the `recovered`
    ///   ones), when the claimant's latest on-chain observation lists that landmark, the
    ///   navigator holds at least `report_bond_micro`, and this navigator has not had a report
    ///   against this claimant counted within the last `outcome_window_blocks` blocks: the
    ///   claimant loses `blame_bps * s_c * s_r / S` (at most `penalty_contradicted_micro`),
    ///   burned, and the report is kept as an [`Accusation`];
    /// - conviction: the counted report that lifts the claimant's accused share (the stake
    ///   share of its distinct counted reporters in the window) past 1/3 also takes
    ///   `convict_bps` of its stake and unbonding stake, burned.
    fn apply_nav_outcome(&mut self, n: &NavOutcome, height: Height) {
        if n.result == NavResult::Reached {
            let reward = self.config.reward_helper();
            for &helper in &n.chain {
                let paid = reward.min(self.stake_of(n.robot));
                if paid.0 == 0 {
                    break;
                }
                if let Some(navigator) = self.accounts.get_mut(n.robot.index()) {
                    navigator.stake = navigator.stake.saturating_sub(paid);
                }
                if let Some(account) = self.accounts.get_mut(helper.index()) {
                    account.stake = account.stake.saturating_add(paid);
                }
            }
        }
        let reporter = n.robot;
        for claim in n.false_claims() {
            let reporter_stake = self.stake_of(reporter);
            if reporter_stake < self.config.report_bond()
                || reporter_stake.0 == 0
                || self.accused.contains(&(claim.claimant, reporter))
                || !self.claims(claim.claimant, claim.landmark)
            {
                continue;
            }
            let total = u128::from(self.total_stake().0.max(1));
            let claimant_stake = u128::from(self.stake_of(claim.claimant).0);
            let weighted =
                claimant_stake * u128::from(self.config.blame_bps) * u128::from(reporter_stake.0)
                    / (u128::from(QUALITY_ONE) * total);
            let amount = Stake(
                u64::try_from(weighted)
                    .unwrap_or(u64::MAX)
                    .min(self.config.penalty_contradicted_micro),
            );
            if let Some(account) = self.accounts.get_mut(claim.claimant.index()) {
                account.stake = account.stake.saturating_sub(amount);
            }
            let share_ppm = u32::try_from(u128::from(reporter_stake.0) * u128::from(PPM) / total)
                .unwrap_or(u32::MAX);
            // Rule 6, conviction: the report that lifts the accusers' share past 1/3 of the
            // stake takes `convict_bps` of what the claimant has left.
            let before = self.accused_share_ppm(claim.claimant);
            let after = before.saturating_add(u64::from(share_ppm));
            let third = PPM / 3;
            let mut convicted = Stake::ZERO;
            if before <= third
                && after > third
                && let Some(account) = self.accounts.get_mut(claim.claimant.index())
            {
                // As for a slash, unbonding stake answers too (a liar cannot leave to escape),
                // taken from the stake first.
                convicted = Quality(self.config.convict_bps)
                    .of_stake(account.stake.saturating_add(account.unbonding));
                let from_stake = convicted.min(account.stake);
                account.stake = account.stake.saturating_sub(from_stake);
                account.unbonding = account
                    .unbonding
                    .saturating_sub(convicted.saturating_sub(from_stake));
            }
            self.push_accusation(Accusation {
                claimant: claim.claimant,
                reporter,
                height,
                share_ppm,
                amount: amount.saturating_add(convicted),
            });
        }
    }

    fn push_accusation(&mut self, a: Accusation) {
        self.accused.insert((a.claimant, a.reporter));
        *self.accused_share.entry(a.claimant).or_insert(0) += u64::from(a.share_ppm);
        self.accusations.push_back(a);
    }

    /// Drops accusations that fall out of the outcome window once block `height` is applied.
    fn slide_accusations(&mut self, height: Height) {
        let window = self.config.outcome_window_blocks;
        while let Some(front) = self.accusations.front() {
            if front.height.saturating_add(window) > height {
                break;
            }
            let Some(old) = self.accusations.pop_front() else {
                break;
            };
            self.accused.remove(&(old.claimant, old.reporter));
            if let Some(sum) = self.accused_share.get_mut(&old.claimant) {
                *sum = sum.saturating_sub(u64::from(old.share_ppm));
                if *sum == 0 {
                    self.accused_share.remove(&old.claimant);
                }
            }
        }
    }

    fn apply_evidence(&mut self, e: &Evidence, included_at: Height, evidence_id: Hash) {
        let offender = e.equivocation.offender();
        let (height, round) = (e.equivocation.height(), e.equivocation.round());
        let fraction = self.config.slash_fraction();
        let Some(account) = self.accounts.get_mut(offender.index()) else {
            return;
        };
        // Unbonding stake answers for what the robot did while it was bonded: the delay is
        // there so that evidence can still reach it.
        let amount = fraction.of_stake(account.stake.saturating_add(account.unbonding));
        let from_stake = amount.min(account.stake);
        account.stake = account.stake.saturating_sub(from_stake);
        account.unbonding = account
            .unbonding
            .saturating_sub(amount.saturating_sub(from_stake));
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
            let counts = Arc::make_mut(&mut self.alpha_counts);
            for pair in &old.pairs {
                if let Some(count) = counts.get_mut(pair) {
                    *count = count.saturating_sub(1);
                    if *count == 0 {
                        counts.remove(pair);
                    }
                }
            }
        }
    }

    fn push_window(&mut self, height: Height, pairs: Vec<(RobotId, RobotId)>) {
        if pairs.is_empty() {
            return;
        }
        let counts = Arc::make_mut(&mut self.alpha_counts);
        for pair in &pairs {
            *counts.entry(*pair).or_insert(0) += 1;
        }
        self.assist_window
            .push_back(Arc::new(AssistBlock { height, pairs }));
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
            a.unbonding.encode(out);
            put_u64(out, a.unbond_at);
        }
        put_u32(out, self.assist_window.len() as u32);
        for b in &self.assist_window {
            put_u64(out, b.height);
            put_list(out, &b.pairs);
        }
        put_u32(out, self.slashes.len() as u32);
        for s in &self.slashes {
            s.offender.encode(out);
            put_u64(out, s.height);
            put_u32(out, s.round);
            s.amount.encode(out);
            s.reporter.encode(out);
            put_u64(out, s.included_at);
            s.evidence_id.encode(out);
        }
        put_u32(out, self.accusations.len() as u32);
        for a in &self.accusations {
            a.claimant.encode(out);
            a.reporter.encode(out);
            put_u64(out, a.height);
            put_u32(out, a.share_ppm);
            a.amount.encode(out);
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
    /// Refuses bytes that do not decode, that belong to another genesis (hash or a genesis
    /// robot's key differ, fewer robots than the genesis lists) or that hold out-of-range robot
    /// ids. The caller must still check the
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
        // The genesis robots first, then those that joined, in the order they joined.
        let genesis_robots = state.accounts.len();
        let robots = r.len(ROBOTS_MAX, "snapshot accounts")?;
        if robots < genesis_robots {
            return Err(LedgerError::SnapshotMismatch {
                field: "robot count",
            });
        }
        let mut accounts = Vec::with_capacity(robots);
        for index in 0..robots {
            let key = PublicKey::decode(&mut r)?;
            if let Some(genesis) = state.accounts.get(index)
                && genesis.key != key
            {
                return Err(LedgerError::SnapshotMismatch { field: "robot key" });
            }
            let stake = Stake::decode(&mut r)?;
            let next_nonce = r.u64("snapshot nonce")?;
            let observation = if r.bool("snapshot observation")? {
                Some(Arc::new(Observation {
                    tick: r.u64("observation tick")?,
                    height: r.u64("observation height")?,
                    recognitions: r.list(u32::MAX, "observation recognitions")?,
                }))
            } else {
                None
            };
            accounts.push(Account {
                key,
                stake,
                next_nonce,
                observation,
                unbonding: Stake::decode(&mut r)?,
                unbond_at: r.u64("snapshot unbond_at")?,
            });
        }
        if robots > genesis_robots {
            let keys: Vec<PublicKey> = accounts.iter().map(|a| a.key).collect();
            state.keys = KeyBook::new(&keys)?;
        }
        state.accounts = accounts;
        let in_range = |id: RobotId| id.index() < robots;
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
                offender: RobotId(r.u32("slash offender")?),
                height: r.u64("slash height")?,
                round: r.u32("slash round")?,
                amount: Stake::decode(&mut r)?,
                reporter: RobotId(r.u32("slash reporter")?),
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
        let accusations = r.len(u32::MAX, "snapshot accusations")?;
        for _ in 0..accusations {
            let a = Accusation {
                claimant: RobotId(r.u32("accusation claimant")?),
                reporter: RobotId(r.u32("accusation reporter")?),
                height: r.u64("accusation height")?,
                share_ppm: r.u32("accusation share")?,
                amount: Stake::decode(&mut r)?,
            };
            if !in_range(a.claimant) || !in_range(a.reporter) {
                return Err(LedgerError::SnapshotMismatch {
                    field: "accusation robot id",
                });
            }
            if state.accused.contains(&(a.claimant, a.reporter)) {
                return Err(LedgerError::SnapshotMismatch {
                    field: "accusation listed twice",
                });
            }
            state.push_accusation(a);
        }
        state.committed_root = Hash::decode(&mut r)?;
        r.finish("state snapshot")?;
        state.committee = committee_of(&state.accounts, state.config.committee_size);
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
        let max = self.config.block_txs_max as usize;
        if tx_count > max {
            return Err(LedgerError::TooManyTxs {
                count: tx_count,
                max,
            });
        }
        Ok(())
    }

    /// Executes `block` on a copy of the state and returns the copy; `self` is untouched.
    fn execute(&self, block: &Block) -> Result<State> {
        let header = &block.header;
        self.check_header(header, block.txs.len())?;
        let height = header.height;
        let mut next = self.clone();
        next.slide_window(height);
        next.slide_accusations(height);
        let mut pairs = Vec::new();
        let mut ids = Vec::with_capacity(block.txs.len());
        let mut block_bytes = 0usize;
        let mut tx_bytes = Vec::with_capacity(256);
        for (index, stx) in block.txs.iter().enumerate() {
            let wrap = |source: LedgerError| LedgerError::InvalidBlockTx {
                height,
                index,
                source: Box::new(source),
            };
            next.check_tx_fields(stx).map_err(wrap)?;
            // Encode once: the bytes bound the block's size and, with the signatures, hash to
            // the transaction's id (what `tx_root` commits to).
            tx_bytes.clear();
            stx.tx.encode(&mut tx_bytes);
            block_bytes = block_bytes
                .saturating_add(tx_bytes.len())
                .saturating_add(stx.signatures.len() * SIGNATURE_LEN);
            if block_bytes > BLOCK_TX_BYTES_MAX {
                return Err(LedgerError::BlockTooLarge {
                    bytes: block_bytes,
                    max: BLOCK_TX_BYTES_MAX,
                });
            }
            let mut hasher = blake3::Hasher::new();
            hasher.update(&tx_bytes);
            for sig in &stx.signatures {
                hasher.update(&sig.0);
            }
            let id = Hash(*hasher.finalize().as_bytes());
            ids.push(id);
            next.apply_tx(stx, id, height, &mut pairs);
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
        next.committee = committee_of(&next.accounts, next.config.committee_size);
        Ok(next)
    }

    /// Checks `block` as the next block: header fields, size, `tx_root`, every transaction and
    /// `state_root`. Its signatures were checked where it entered the node.
    pub fn validate_block(&self, block: &Verified<Block>) -> Result<()> {
        self.execute(block).map(|_| ())
    }

    /// Validates `block` (as [`State::validate_block`]) and moves to the state after it. On an
    /// error the state is unchanged.
    pub fn apply_block(&mut self, block: &Verified<Block>) -> Result<()> {
        *self = self.execute(block)?;
        Ok(())
    }

    /// Applies a finalized block that came from elsewhere (a store, a peer, a robot API feed):
    /// its certificate must name this block and be a quorum of this state's committee (the one
    /// that voted), then the block is validated and applied as [`State::apply_block`].
    pub fn apply_certified(&mut self, certified: &Verified<CertifiedBlock>) -> Result<()> {
        certified.check_matches()?;
        certified.certificate.check_quorum(self.committee())?;
        self.apply_block(&certified.block())
    }

    /// The state after `block`, leaving `self` as it is (a host that validates a block and
    /// keeps the result for when it is final).
    pub fn after_block(&self, block: &Verified<Block>) -> Result<State> {
        self.execute(block)
    }

    /// Builds the next block from `candidates`: sorts them by nonce (stable, so each author's
    /// transactions keep their order), keeps each one that applies after those kept before it,
    /// up to `block_txs_max` and the block's byte bound, and fills `tx_root` and `state_root`.
    /// A timestamp before the parent's is raised to it.
    pub fn propose_block(
        &self,
        round: Round,
        proposer: RobotId,
        timestamp: u64,
        mut candidates: Vec<Verified<SignedTx>>,
    ) -> Verified<Block> {
        candidates.sort_by_key(|stx| stx.tx.nonce);
        let height = self.height.saturating_add(1);
        let timestamp = timestamp.max(self.last_timestamp);
        let max = self.config.block_txs_max as usize;
        let mut next = self.clone();
        next.slide_window(height);
        next.slide_accusations(height);
        let mut pairs = Vec::new();
        let mut keep = Vec::new();
        let mut ids = Vec::new();
        let mut seen = BTreeSet::new();
        let mut block_bytes = 0usize;
        for stx in candidates {
            if keep.len() >= max {
                break;
            }
            if next.check_tx_fields(&stx).is_err() {
                continue;
            }
            let bytes = stx.to_bytes();
            if block_bytes.saturating_add(bytes.len()) > BLOCK_TX_BYTES_MAX {
                continue;
            }
            let id = Hash::of(&bytes);
            if seen.insert(id) {
                block_bytes += bytes.len();
                next.apply_tx(&stx, id, height, &mut pairs);
                ids.push(id);
                keep.push(stx);
            }
        }
        next.push_window(height, pairs);
        next.height = height;
        next.last_timestamp = timestamp;
        let header = Header {
            version: crate::codec::VERSION,
            height,
            parent: self.last_hash,
            round,
            proposer,
            tx_root: merkle_root(&ids),
            state_root: next.compute_state_root(),
            timestamp,
        };
        let block = Verified::<Block>::assemble(header, keep);
        block.txs.set_ids(ids);
        block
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
