//! The team's ledger: one node per robot on the deterministic simulated network
//! (`navchain_simnet`). Committee members run full consensus engines; the other robots are
//! light followers of the finalized chain (see the simnet docs). Byzantine robots run the
//! mocks beside the protocol (`navchain_simnet::mocks`).
//!
//! The simulator holds every robot's key, so it signs what a robot submits: `Observe` and
//! `Assist` (co-signed by the helped robot) each loop, and whatever a [`crate::hooks::LoopHook`]
//! asks for (`NavOutcome` from the navigation module). Nonces are counted per robot here.

use std::time::{Duration, Instant};

use navchain_consensus::ConsensusConfig;
use navchain_core::{Hash, LandmarkId, QUALITY_ONE, Recognition, RobotId, STAKE_UNIT, Stake};
use navchain_ledger::block::Block;
use navchain_ledger::block::CertifiedBlock;
use navchain_ledger::config::LedgerConfig;
use navchain_ledger::crypto::Keypair;
use navchain_ledger::genesis::{Genesis, GenesisRobot};
use navchain_ledger::id_hash::{IdMap, IdSet};
use navchain_ledger::mempool::Pooled;
use navchain_ledger::state::State;
use navchain_ledger::tx::{
    ASSIST_LANDMARKS_MAX, Assist, NavOutcome, Observe, RECOGNITIONS_MAX, SignedTx, Transaction,
    TxBody,
};
use navchain_ledger::verify::Verified;
use navchain_plan::{Chain, FirstHand, LedgerRoutes, PlannerKind, RscParams};
use navchain_simnet::mocks;
use navchain_simnet::{BlockStat, NetConfig, SafetyViolation, Simnet, SimnetSetup};
use rand::RngCore;
use rayon::prelude::*;

use crate::chain_stream::ChainStream;
use crate::error::SimError;
use crate::recognition::QUALITY_UNITS;
use crate::rng::{Purpose, stream};
use crate::scenario::{Behaviour, Scenario};
use crate::team::Team;
use crate::team_ledger::{FinalStat, LedgerRecord, TeamLedger};
use crate::world::SimWorld;

/// Transactions per signature batch checked at submission (one ed25519 batch each; big enough
/// that a batch is about twice as fast per signature as checking alone, small enough to share
/// the work between threads).
const SIGNATURE_BATCH: usize = 256;

/// Parts per million, the simnet's unit for loss and duplication.
const PPM: f64 = 1_000_000.0;

/// The hosted ledger of the whole team.
pub struct LedgerHost {
    net: Simnet,
    keys: Vec<Keypair>,
    /// The nonce each robot's next transaction carries.
    nonces: Vec<u64>,
    /// Ids of every transaction submitted.
    submitted: IdSet<Hash>,
    /// Submitted and not yet in a final block: id -> (author, nonce).
    in_flight: IdMap<Hash, (u32, u64)>,
    /// Final blocks already handed out by [`LedgerHost::new_blocks`].
    seen_height: usize,
    honest_nodes: Vec<usize>,
    config: LedgerConfig,
    /// Wall-clock time spent signing the robots' transactions (a phase of its own in
    /// timings.json: the robots' work, not the ledger's).
    signing: Duration,
    /// The route graph of the finalized state, and the rsc parameters it was built for.
    routes: Option<(RscParams, LedgerRoutes)>,
    /// The robots each navigator caught lying itself, which its routes avoid (as a node's
    /// robot agent does for its robot).
    first_hand: FirstHand,
    /// chain.jsonl being written while the run goes (`navchain sim`), handed each final block.
    chain_stream: Option<ChainStream>,
}

/// The team's keys (drawn from the seed), genesis (their stakes, the world's landmarks and
/// distinctiveness) and ledger rules (from the scenario): the chain every run of this scenario
/// and seed starts from, in process or on real nodes.
pub fn team_genesis(
    scenario: &Scenario,
    team: &Team,
    world: &SimWorld,
    seed: u64,
) -> (Vec<Keypair>, Genesis, LedgerConfig) {
    let keys: Vec<Keypair> = team
        .robots
        .iter()
        .map(|robot| {
            let mut bytes = [0u8; 32];
            stream(seed, Purpose::Keys, 0, u64::from(robot.id)).fill_bytes(&mut bytes);
            Keypair::from_seed(bytes)
        })
        .collect();
    let robots = keys
        .iter()
        .zip(team.stakes())
        .map(|(key, stake)| GenesisRobot {
            key: key.public(),
            stake: Stake::from_units(stake),
        })
        .collect();
    let distinctiveness_bps = if world.distinctiveness.iter().all(|d| *d == 1.0) {
        Vec::new()
    } else {
        world
            .distinctiveness
            .iter()
            .map(|d| ((d * QUALITY_UNITS).round() as u16).clamp(1, QUALITY_ONE))
            .collect()
    };
    let genesis = Genesis {
        robots,
        landmark_count: world.landmarks.len() as u32,
        distinctiveness_bps,
    };
    let rules = &scenario.ledger;
    let config = LedgerConfig {
        committee_size: rules.committee,
        beta_bps: (rules.beta * QUALITY_UNITS).round() as u16,
        mempool_capacity: rules.mempool_capacity,
        block_txs_max: rules.block_txs,
        block_interval_ticks: u64::from(rules.block_ticks),
        alpha_window_blocks: u64::from(rules.alpha_window),
        reward_helper_micro: (rules.reward_helper * STAKE_UNIT as f64).round() as u64,
        penalty_contradicted_micro: (rules.penalty_contradicted * STAKE_UNIT as f64).round() as u64,
        slash_bps: (rules.slash_fraction * QUALITY_UNITS).round() as u16,
        outcome_window_blocks: u64::from(rules.outcome_window),
        report_bond_micro: (rules.report_bond * STAKE_UNIT as f64).round() as u64,
        blame_bps: (rules.blame * QUALITY_UNITS).round() as u16,
        // The simulator's teams do not change: the membership rules keep their defaults.
        ..LedgerConfig::default()
    };
    (keys, genesis, config)
}

impl LedgerHost {
    /// Genesis from the team's keys and stakes ([`team_genesis`]), and the mocks for Byzantine
    /// robots.
    pub fn new(
        scenario: &Scenario,
        team: &Team,
        world: &SimWorld,
        seed: u64,
    ) -> Result<LedgerHost, SimError> {
        let (keys, genesis, config) = team_genesis(scenario, team, world, seed);
        let rules = &scenario.ledger;
        let consensus = ConsensusConfig {
            timeout_propose_ticks: u64::from(rules.timeout_propose_ticks),
            timeout_prevote_ticks: u64::from(rules.timeout_vote_ticks),
            timeout_precommit_ticks: u64::from(rules.timeout_vote_ticks),
            ..ConsensusConfig::default()
        }
        .with_cadence(&config);
        let network = &scenario.network;
        let net = NetConfig {
            seed: stream(seed, Purpose::Network, 0, 0).next_u64(),
            latency_ticks_min: u64::from(network.latency_min),
            latency_ticks_max: u64::from(network.latency_max),
            loss_ppm: (network.loss * PPM).round() as u32,
            duplicate_ppm: (network.duplicate * PPM).round() as u32,
            partitions: Vec::new(),
            encode_messages: network.encode_messages,
            light_followers: true,
        };
        let setup = SimnetSetup {
            genesis,
            ledger: config.clone(),
            consensus,
            keys: keys.clone(),
            net,
        };
        let mut net = Simnet::new(setup).map_err(|error| SimError::Ledger {
            context: "genesis".to_string(),
            reason: error.to_string(),
        })?;
        let genesis_state = net.genesis_state().clone();
        for robot in &team.robots {
            let name = match robot.behaviour {
                Some(Behaviour::Equivocator) => "equivocator",
                Some(Behaviour::Silent) => "silent",
                _ => continue,
            };
            let engine = net.honest_engine(RobotId(robot.id), genesis_state.clone());
            if let Some(node) = mocks::by_name(name, engine) {
                net.replace_node(robot.id as usize, node);
            }
        }
        let honest_nodes = (0..net.node_count())
            .filter(|&index| net.is_honest(index))
            .collect();
        Ok(LedgerHost {
            net,
            nonces: vec![0; keys.len()],
            keys,
            submitted: IdSet::default(),
            in_flight: IdMap::default(),
            seen_height: 0,
            honest_nodes,
            config,
            signing: Duration::ZERO,
            routes: None,
            first_hand: FirstHand::default(),
            chain_stream: None,
        })
    }

    /// The ledger rules in force.
    pub fn config(&self) -> &LedgerConfig {
        &self.config
    }

    /// Robot `robot` observes `recognitions` at `tick`.
    pub fn submit_observe(&mut self, robot: u32, tick: u64, recognitions: &[Recognition]) {
        self.submit_many(vec![(robot, observe_body(robot, tick, recognitions))]);
    }

    /// Every `(robot, recognitions)` observes at `tick`: one batch, signed in parallel.
    pub fn submit_observes<'a>(
        &mut self,
        tick: u64,
        observes: impl IntoIterator<Item = (u32, &'a [Recognition])>,
    ) -> u32 {
        let batch: Vec<(u32, TxBody)> = observes
            .into_iter()
            .map(|(robot, recognitions)| (robot, observe_body(robot, tick, recognitions)))
            .collect();
        let count = batch.len() as u32;
        self.submit_many(batch);
        count
    }

    /// Every `(helper, helped, landmarks)` assists at `tick`: one batch, signed in parallel.
    pub fn submit_assists<'a>(
        &mut self,
        tick: u64,
        assists: impl IntoIterator<Item = (u32, u32, &'a [u32])>,
    ) -> u32 {
        let batch: Vec<(u32, TxBody)> = assists
            .into_iter()
            .filter_map(|(helper, helped, landmarks)| {
                assist_body(helper, helped, tick, landmarks).map(|body| (helper, body))
            })
            .collect();
        let count = batch.len() as u32;
        self.submit_many(batch);
        count
    }

    /// `helper` shares its view of the common `landmarks` with `helped`; both sign.
    pub fn submit_assist(&mut self, helper: u32, helped: u32, tick: u64, landmarks: &[u32]) {
        if let Some(body) = assist_body(helper, helped, tick, landmarks) {
            self.submit_many(vec![(helper, body)]);
        }
    }

    /// A navigation outcome, signed by its navigator (for the navigation module).
    pub fn submit_nav_outcome(&mut self, outcome: NavOutcome) {
        let height = self.net.follower_state().height();
        self.first_hand.record(&outcome, height);
        let robot = outcome.robot.0;
        self.submit_many(vec![(robot, TxBody::NavOutcome(outcome))]);
    }

    /// Sign each `(author, body)` as its author (and the helped robot for an Assist) and hand
    /// it to the author's node, in order. Nonces are given out in order first; the signing,
    /// the costly part with 10,000 robots, runs in parallel. Ed25519 signatures are
    /// deterministic, so the transactions are exactly those of signing one by one.
    fn submit_many(&mut self, batch: Vec<(u32, TxBody)>) {
        let chain = self.net.follower_state();
        let mut unsigned = Vec::with_capacity(batch.len());
        for (author, body) in batch {
            let index = author as usize;
            let Some(slot) = self.nonces.get_mut(index) else {
                continue;
            };
            // Our own count (every transaction of a robot is submitted here; `Evidence`, which
            // engines file, is outside the nonce sequence), never below the chain's.
            let nonce = (*slot).max(chain.next_nonce(RobotId(author)));
            *slot = nonce + 1;
            unsigned.push((author, Transaction { nonce, body }));
        }
        // The chain's writer waits while the robots sign on every core (the crypto floor).
        let paused = self.chain_stream.as_ref().map(ChainStream::pause);
        let clock = Instant::now();
        let keys = &self.keys;
        let (authors, signed): (Vec<u32>, Vec<SignedTx>) = unsigned
            .into_par_iter()
            .filter_map(|(author, tx)| {
                let key = keys.get(author as usize)?;
                let cosigner = match &tx.body {
                    TxBody::Assist(assist) => keys.get(assist.helped.index()),
                    _ => None,
                };
                Some((author, tx.sign(key, cosigner)))
            })
            .unzip();
        // The robots' transactions enter the network here, so their signatures are checked
        // here: in parallel ed25519 batches on every core (at 10,000 robots one check per
        // signature on one core was most of the ledger's time). A transaction that fails is
        // refused, as a node refuses it.
        let keys = self.net.follower_state().keys().clone();
        let verified: Vec<Result<Verified<SignedTx>, _>> = signed
            .into_par_iter()
            .chunks(SIGNATURE_BATCH)
            .flat_map_iter(|chunk| keys.verify_all(chunk))
            .collect();
        self.signing += clock.elapsed();
        drop(paused);
        // Their ids, on every core too (the ledger's work, not the floor's).
        let pooled: Vec<Option<Pooled>> = verified
            .into_par_iter()
            .map(|tx| tx.ok().map(Pooled::new))
            .collect();
        for (author, tx) in authors.into_iter().zip(pooled) {
            let Some(tx) = tx else {
                continue;
            };
            self.submitted.insert(tx.id);
            self.in_flight.insert(tx.id, (author, tx.tx.tx.nonce));
            self.net.submit_pooled(author as usize, tx);
        }
    }

    /// Run the network through `tick` (inclusive).
    pub fn run_until(&mut self, tick: u64) {
        self.net.run_until_tick(tick);
    }

    /// Hands `stream` the genesis state and, from now on, every block as it becomes final
    /// (see [`crate::chain_stream`]).
    pub fn stream_chain(&mut self, stream: ChainStream) {
        stream.genesis(self.net.genesis_state());
        for certified in self.net.follower_chain() {
            stream.block(certified);
        }
        self.chain_stream = Some(stream);
    }

    /// The finalized blocks not handed out yet, in height order.
    pub fn new_blocks(&mut self) -> Vec<Verified<CertifiedBlock>> {
        let chain = self.net.follower_chain();
        let fresh: Vec<Verified<CertifiedBlock>> =
            chain.get(self.seen_height..).unwrap_or(&[]).to_vec();
        if let Some(stream) = &self.chain_stream {
            for certified in &fresh {
                stream.block(certified);
            }
        }
        self.seen_height = chain.len();
        for certified in &fresh {
            for id in certified.block.txs.ids() {
                self.in_flight.remove(id);
            }
        }
        fresh
    }

    /// Wall-clock time spent signing so far.
    pub fn signing_time(&self) -> Duration {
        self.signing
    }

    /// Transactions submitted and not yet in a final block.
    pub fn unfinalized(&self) -> usize {
        self.in_flight.len()
    }

    /// Of [`LedgerHost::unfinalized`], those that can still apply: their nonce is not used on
    /// the chain yet.
    pub fn pending(&self) -> usize {
        let state = self.net.follower_state();
        self.in_flight
            .values()
            .filter(|&&(author, nonce)| nonce >= state.next_nonce(RobotId(author)))
            .count()
    }

    /// Of [`LedgerHost::unfinalized`], those that never can: another transaction of their
    /// author took their nonce (none does in a run: kept as a check).
    pub fn stale(&self) -> usize {
        self.unfinalized() - self.pending()
    }

    pub fn submitted(&self) -> usize {
        self.submitted.len()
    }

    /// The state after the last finalized block (what every honest robot agrees on).
    pub fn state(&self) -> &State {
        self.net.follower_state()
    }

    /// Every finalized block, in order.
    pub fn chain(&self) -> &[Verified<CertifiedBlock>] {
        self.net.follower_chain()
    }

    pub fn blocks(&self) -> impl Iterator<Item = &Block> {
        self.chain().iter().map(|c| &c.block)
    }

    pub fn block_stats(&self) -> Vec<BlockStat> {
        self.net.block_stats()
    }

    pub fn safety_violations(&self) -> &[SafetyViolation] {
        self.net.safety_violations()
    }

    /// Equivocations found by engines.
    pub fn evidence_count(&self) -> usize {
        self.net.evidence_found().len()
    }

    /// (messages sent, messages dropped).
    pub fn message_counts(&self) -> (u64, u64) {
        self.net.message_counts()
    }

    /// True when every honest engine's chain is a prefix of the longest honest chain: no two
    /// honest nodes hold different blocks at one height.
    pub fn honest_chains_agree(&self) -> bool {
        let chains: Vec<&[Verified<CertifiedBlock>]> = self
            .honest_nodes
            .iter()
            .filter(|&&index| self.net.runs_engine(index))
            .map(|&index| self.net.chain(index))
            .chain(std::iter::once(self.net.follower_chain()))
            .collect();
        let Some(longest) = chains.iter().max_by_key(|c| c.len()) else {
            return true;
        };
        chains.iter().all(|chain| {
            chain
                .iter()
                .zip(longest.iter())
                .all(|(a, b)| a.block.hash() == b.block.hash())
        })
    }

    /// Lowest and highest finalized height over honest engines.
    pub fn honest_heights(&self) -> (u64, u64) {
        let heights: Vec<u64> = self
            .honest_nodes
            .iter()
            .filter(|&&index| self.net.runs_engine(index))
            .map(|&index| self.net.height(index))
            .collect();
        (
            heights.iter().copied().min().unwrap_or(0),
            heights.iter().copied().max().unwrap_or(0),
        )
    }
}

impl TeamLedger for LedgerHost {
    fn state(&self) -> &State {
        LedgerHost::state(self)
    }

    fn submit_observes(
        &mut self,
        tick: u64,
        observes: Vec<(u32, Vec<Recognition>, navchain_core::Point)>,
    ) -> u32 {
        LedgerHost::submit_observes(
            self,
            tick,
            observes
                .iter()
                .map(|(robot, recognitions, _)| (*robot, recognitions.as_slice())),
        )
    }

    fn submit_assists(&mut self, tick: u64, assists: Vec<(u32, u32, Vec<u32>)>) -> u32 {
        LedgerHost::submit_assists(
            self,
            tick,
            assists
                .iter()
                .map(|(helper, helped, landmarks)| (*helper, *helped, landmarks.as_slice())),
        )
    }

    fn submit_nav_outcome(&mut self, outcome: NavOutcome) -> Result<(), SimError> {
        LedgerHost::submit_nav_outcome(self, outcome);
        Ok(())
    }

    fn plan(
        &mut self,
        navigator: u32,
        goal: u32,
        kind: PlannerKind,
        robust: bool,
        rsc: RscParams,
    ) -> Result<Option<Chain>, SimError> {
        let height = self.net.follower_state().height();
        let stale = self
            .routes
            .as_ref()
            .is_none_or(|(params, routes)| *params != rsc || routes.height() != height);
        let bad = |e: navchain_plan::PlanError| SimError::Ledger {
            context: format!("planning for robot {navigator}"),
            reason: e.to_string(),
        };
        if stale {
            let state = self.net.follower_state();
            let routes = match self.routes.take() {
                Some((_, routes)) => routes.refresh(state, rsc),
                None => LedgerRoutes::new(state, rsc),
            }
            .map_err(bad)?;
            self.routes = Some((rsc, routes));
        }
        let Some((_, routes)) = self.routes.as_mut() else {
            return Ok(None);
        };
        let avoided = self.first_hand.avoided(
            RobotId(navigator),
            height,
            self.config.outcome_window_blocks,
        );
        let route = routes
            .route_avoiding(RobotId(navigator), LandmarkId(goal), kind, robust, &avoided)
            .map_err(bad)?;
        Ok(route.ok().map(|route| route.chain))
    }

    fn run_until(&mut self, tick: u64) -> Result<(), SimError> {
        LedgerHost::run_until(self, tick);
        Ok(())
    }

    fn new_blocks(&mut self) -> Vec<Verified<CertifiedBlock>> {
        LedgerHost::new_blocks(self)
    }

    fn final_stats(&self) -> Vec<FinalStat> {
        self.block_stats()
            .into_iter()
            .map(|s| FinalStat {
                height: s.height,
                round: s.round,
                final_tick: s.first_final_tick,
            })
            .collect()
    }

    fn pending(&self) -> usize {
        LedgerHost::pending(self)
    }

    fn observation_loop(
        &self,
        _robot: u32,
        observed_tick: u64,
        ticks_per_loop: u64,
    ) -> Option<usize> {
        Some((observed_tick / ticks_per_loop.max(1)) as usize)
    }

    fn tick_offset(&self) -> u64 {
        0
    }

    fn signing_time(&self) -> Duration {
        self.signing
    }

    fn finish(&mut self) -> Result<LedgerRecord, SimError> {
        let (messages_sent, messages_dropped) = self.message_counts();
        Ok(LedgerRecord {
            genesis: self.net.genesis_state().clone(),
            state: self.state().clone(),
            chain: self.chain().to_vec(),
            submitted: self.submitted(),
            unfinalized: self.unfinalized(),
            pending: LedgerHost::pending(self),
            stale: self.stale(),
            safety_violations: self.safety_violations().len(),
            honest_chains_agree: self.honest_chains_agree(),
            evidence_found: self.evidence_count(),
            messages_sent,
            messages_dropped,
            honest_heights: self.honest_heights(),
            chains_agree: None,
            live: None,
        })
    }
}

/// An `Observe` of `recognitions` (at most the ledger's bound).
fn observe_body(robot: u32, tick: u64, recognitions: &[Recognition]) -> TxBody {
    let recognitions = recognitions
        .iter()
        .take(RECOGNITIONS_MAX as usize)
        .copied()
        .collect();
    TxBody::Observe(Observe {
        robot: RobotId(robot),
        tick,
        recognitions,
    })
}

/// An `Assist` over the common `landmarks` (at most the ledger's bound); none without any.
fn assist_body(helper: u32, helped: u32, tick: u64, landmarks: &[u32]) -> Option<TxBody> {
    let landmarks: Vec<LandmarkId> = landmarks
        .iter()
        .map(|&l| LandmarkId(l))
        .take(ASSIST_LANDMARKS_MAX as usize)
        .collect();
    (!landmarks.is_empty()).then_some(TxBody::Assist(Assist {
        helper: RobotId(helper),
        helped: RobotId(helped),
        landmarks,
        tick,
    }))
}
