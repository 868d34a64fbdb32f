//! Planning on the ledger's finalized state: what a robot's node answers a plan query with
//! (docs/ROBOT_API.md), and what the simulator's navigators plan on.
//!
//! A robot plans from the chain, not from what the others see right now, so a liar's claims
//! reach the planner exactly as the ledger holds them, and so does the stake those claims have
//! cost it. [`LedgerView`] reads the planners' inputs from a `State` through the ledger's one
//! conversion to the scoring inputs; [`LedgerRoutes`] builds the graph once per state and
//! answers route queries on it, saying why when there is no route.

use navchain_core::{Alpha, Hash, LandmarkId, Recognitions, RobotId};
use navchain_ledger::state::State;

use crate::chain::Chain;
use crate::error::{PlanError, Result};
use crate::graph::LandmarkGraph;
use crate::planner::{LedgerOrder, PlanInputs, Planner, PlannerKind, RscParams};
use crate::reliability::Reliability;

/// The ledger's planning inputs, converted to core and plan types.
#[derive(Clone, Debug)]
pub struct LedgerView {
    pub recognitions: Recognitions,
    /// Stake units per robot (at least the ledger's `scoring::STAKE_FLOOR`), times its
    /// [`routing_trust`].
    pub stakes: Vec<f64>,
    pub alpha: Alpha,
    /// Robots by the height (then tick, then id) of their latest finalized observation;
    /// robots without one come last.
    pub order: Vec<RobotId>,
}

impl LedgerView {
    /// Reads the state after the last finalized block, through the ledger's one conversion to
    /// the scoring inputs (`State::scoring_inputs_all`), which the leader draw reads too.
    pub fn from_state(state: &State) -> LedgerView {
        let inputs = state.scoring_inputs_all();
        let stakes = inputs
            .stakes_units()
            .into_iter()
            .enumerate()
            .map(|(i, stake)| stake * routing_trust(state.accused_share_ppm(RobotId(i as u32))))
            .collect();
        LedgerView {
            stakes,
            recognitions: inputs.recognitions,
            alpha: inputs.alpha,
            order: state.observation_order(),
        }
    }

    /// The graph and the planner inputs (pos costs from stake and alpha, the ledger order).
    pub fn planning(&self, rsc: RscParams) -> Result<(LandmarkGraph, PlanInputs)> {
        let graph = LandmarkGraph::from_recognitions(&self.recognitions)?;
        let reliability = Reliability::new(&graph, &self.stakes, &self.alpha)?;
        let order = LedgerOrder::from_order(&self.order, graph.robots())?;
        Ok((
            graph,
            PlanInputs {
                reliability,
                order,
                rsc,
            },
        ))
    }
}

/// Per unit of accused share (the stake share of the distinct navigators whose report of a
/// false claim of the robot counted within the outcome window), how much of its stake the
/// planners' trust `tau` loses: a robot that navigators holding a tenth of the team's stake
/// found lying is trusted as one with [`ROUTING_TRUST_MIN`] of its stake. (It was 4 until the
/// attacks experiment measured 10 better: docs/RESULTS.md.)
pub const ROUTING_ACCUSED_WEIGHT: f64 = 10.0;
/// The least share of its stake a robot keeps in the planners' trust however accused.
pub const ROUTING_TRUST_MIN: f64 = 0.05;

/// The factor on a robot's stake in the planners' trust for an accused share of
/// `accused_ppm` parts per million: `max(ROUTING_TRUST_MIN, 1 - ROUTING_ACCUSED_WEIGHT * a)`.
/// The ledger bounds what reports take from a robot's stake (docs/PROTOCOL.md, "Outcome
/// rules"), so a liar keeps most of its stake for a while; its accusations are what the
/// planners route around. A slandered robot is routed around too, which costs routes, not
/// stake.
pub fn routing_trust(accused_ppm: u64) -> f64 {
    let a = accused_ppm as f64 / navchain_ledger::state::PPM as f64;
    (1.0 - ROUTING_ACCUSED_WEIGHT * a).max(ROUTING_TRUST_MIN)
}

/// Most robots one navigator remembers as caught lying (the oldest is forgotten first).
pub const FIRST_HAND_PER_NAVIGATOR_MAX: usize = 256;

/// What each navigator learned first hand: the robots whose false claims it met itself (the
/// claims its own `NavOutcome`s report), each with the height it last met one. A navigator
/// routes through none of them ([`LedgerRoutes::route_avoiding`]) for as long as the ledger
/// counts its report (`outcome_window_blocks`): the ledger's accused share needs reporters
/// holding a tenth of the stake before `pos` routes around a liar, and a navigator that
/// met the lie needs no one else to believe it. Plain data, no clock: the host gives heights.
#[derive(Clone, Debug, Default)]
pub struct FirstHand {
    /// navigator -> claimant -> the height it last caught the claimant.
    caught: std::collections::BTreeMap<RobotId, std::collections::BTreeMap<RobotId, u64>>,
}

impl FirstHand {
    /// Notes the false claims `outcome` reports, as met by its navigator at `height`.
    pub fn record(&mut self, outcome: &navchain_ledger::tx::NavOutcome, height: u64) {
        for claim in outcome.false_claims() {
            if claim.claimant == outcome.robot {
                continue;
            }
            let known = self.caught.entry(outcome.robot).or_default();
            known.insert(claim.claimant, height);
            if known.len() > FIRST_HAND_PER_NAVIGATOR_MAX
                && let Some((&oldest, _)) = known.iter().min_by_key(|(r, h)| (**h, **r))
            {
                known.remove(&oldest);
            }
        }
    }

    /// The robots `navigator` caught within the `window` heights up to `height`.
    pub fn avoided(&self, navigator: RobotId, height: u64, window: u64) -> Vec<RobotId> {
        self.caught.get(&navigator).map_or_else(Vec::new, |known| {
            known
                .iter()
                .filter(|&(_, &at)| height.saturating_sub(at) < window)
                .map(|(&robot, _)| robot)
                .collect()
        })
    }
}

/// A digest of everything the planners read from a state: every robot's stake and latest
/// observation, and the alpha counts. Two states with one digest plan alike, so a host keeps
/// its route graph across blocks that change none of it (an empty block, a block of Assists
/// that move no count inside the window...), which at 1,000 robots saves a rebuild of about
/// 100 ms per block.
pub fn planning_digest(state: &State) -> Hash {
    let mut hasher = blake3::Hasher::new();
    hasher.update(&state.robot_count().to_le_bytes());
    for robot in 0..state.robot_count() {
        let robot = RobotId(robot);
        hasher.update(&state.stake_of(robot).0.to_le_bytes());
        match state.observation(robot) {
            None => {
                hasher.update(&[0]);
            }
            Some(o) => {
                hasher.update(&[1]);
                hasher.update(&o.tick.to_le_bytes());
                hasher.update(&(o.recognitions.len() as u64).to_le_bytes());
                for r in &o.recognitions {
                    hasher.update(&r.landmark.0.to_le_bytes());
                    hasher.update(&r.quality.0.to_le_bytes());
                }
            }
        }
    }
    for ((helped, helper), count) in state.alpha_counts() {
        hasher.update(&helped.0.to_le_bytes());
        hasher.update(&helper.0.to_le_bytes());
        hasher.update(&count.to_le_bytes());
    }
    // The accused shares (routing trust).
    for robot in 0..state.robot_count() {
        hasher.update(&state.accused_share_ppm(RobotId(robot)).to_le_bytes());
    }
    Hash(*hasher.finalize().as_bytes())
}

/// A route found on the ledger.
#[derive(Clone, Debug, PartialEq)]
pub struct Route {
    pub chain: Chain,
    /// The route's reliability in (0, 1]: the product over its hops that `pos` maximizes
    /// ([`Reliability::chain_reliability`]), whichever planner found it, so routes of different
    /// planners compare.
    pub reliability: f64,
    /// The tick of each route robot's finalized observation that the route rests on, in route
    /// order (the claims the navigator will home along, and how old they are).
    pub observed_ticks: Vec<u64>,
}

/// Why there is no route.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoRoute {
    /// The navigator has no finalized observation: it is not in the graph yet.
    NoObservation,
    /// No robot's finalized observation lists the goal.
    GoalUnseen,
    /// Robots see the goal, but none is reachable from the navigator through shared
    /// landmarks (or the randomized planner found no chain).
    Unreachable,
}

impl NoRoute {
    /// The name used in the robot API.
    pub fn name(self) -> &'static str {
        match self {
            NoRoute::NoObservation => "no_observation",
            NoRoute::GoalUnseen => "goal_unseen",
            NoRoute::Unreachable => "unreachable",
        }
    }

    /// One sentence for people.
    pub fn explain(self) -> &'static str {
        match self {
            NoRoute::NoObservation => {
                "this robot has no finalized observation yet, so no teammate can be reached"
            }
            NoRoute::GoalUnseen => "no robot's finalized observation lists the goal landmark",
            NoRoute::Unreachable => {
                "robots see the goal, but no chain of shared landmarks leads to them"
            }
        }
    }
}

/// The graph of one finalized state and a planner over it.
#[derive(Debug)]
pub struct LedgerRoutes {
    height: u64,
    digest: Hash,
    graph: LandmarkGraph,
    inputs: PlanInputs,
    planner: Planner,
    observed_ticks: Vec<Option<u64>>,
}

impl LedgerRoutes {
    /// Builds the graph of `state` (the cost is one pass over every observation on it; build
    /// once per finalized height and reuse).
    pub fn new(state: &State, rsc: RscParams) -> Result<LedgerRoutes> {
        let view = LedgerView::from_state(state);
        let (graph, inputs) = view.planning(rsc)?;
        let planner = Planner::new(graph.robots());
        let observed_ticks = (0..state.robot_count())
            .map(|r| state.observation(RobotId(r)).map(|o| o.tick))
            .collect();
        Ok(LedgerRoutes {
            height: state.height(),
            digest: planning_digest(state),
            graph,
            inputs,
            planner,
            observed_ticks,
        })
    }

    /// The finalized height the graph was built at.
    pub fn height(&self) -> u64 {
        self.height
    }

    /// The [`planning_digest`] of the state the graph was built from.
    pub fn digest(&self) -> Hash {
        self.digest
    }

    /// Keeps this graph for `state` when it plans alike (same digest), else builds `state`'s.
    pub fn refresh(self, state: &State, rsc: RscParams) -> Result<LedgerRoutes> {
        if self.inputs.rsc == rsc && self.digest == planning_digest(state) {
            Ok(LedgerRoutes {
                height: state.height(),
                ..self
            })
        } else {
            LedgerRoutes::new(state, rsc)
        }
    }

    pub fn graph(&self) -> &LandmarkGraph {
        &self.graph
    }

    pub fn inputs(&self) -> &PlanInputs {
        &self.inputs
    }

    /// A route from `start` to `goal` with planner `kind`, or why there is none. A start or
    /// goal outside the team is an error (a bad request, not a missing route).
    pub fn route(
        &mut self,
        start: RobotId,
        goal: LandmarkId,
        kind: PlannerKind,
        robust: bool,
    ) -> Result<std::result::Result<Route, NoRoute>> {
        self.route_avoiding(start, goal, kind, robust, &[])
    }

    /// [`LedgerRoutes::route`] through none of `avoided` (see [`Planner::set_avoided`]): the
    /// robots the navigator caught in a lie itself ([`FirstHand`]).
    pub fn route_avoiding(
        &mut self,
        start: RobotId,
        goal: LandmarkId,
        kind: PlannerKind,
        robust: bool,
        avoided: &[RobotId],
    ) -> Result<std::result::Result<Route, NoRoute>> {
        if start.index() >= self.graph.robots() {
            return Err(PlanError::RobotOutOfRange {
                robot: start.0,
                robots: self.graph.robots(),
            });
        }
        if goal.index() >= self.graph.landmarks() {
            return Err(PlanError::LandmarkOutOfRange {
                landmark: goal.0,
                landmarks: self.graph.landmarks(),
            });
        }
        self.planner.set_avoided(avoided);
        let chain = self
            .planner
            .plan(&self.graph, &self.inputs, kind, robust, start, goal);
        self.planner.set_avoided(&[]);
        let chain = chain?;
        let Some(chain) = chain else {
            let reason = if self.graph.seen_by(goal.index()).0.is_empty() {
                NoRoute::GoalUnseen
            } else if self
                .observed_ticks
                .get(start.index())
                .copied()
                .flatten()
                .is_none()
            {
                NoRoute::NoObservation
            } else {
                NoRoute::Unreachable
            };
            return Ok(Err(reason));
        };
        let reliability = self
            .inputs
            .reliability
            .chain_reliability(&self.graph, &chain);
        let observed_ticks = chain
            .robots
            .iter()
            .map(|r| {
                self.observed_ticks
                    .get(r.index())
                    .copied()
                    .flatten()
                    .unwrap_or(0)
            })
            .collect();
        Ok(Ok(Route {
            chain,
            reliability,
            observed_ticks,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use navchain_core::{Quality, Recognition, Stake};
    use navchain_ledger::tx::{ContradictedClaim, NavOutcome, NavResult};

    fn caught(navigator: u32, claimants: &[u32]) -> NavOutcome {
        let claim = |c: u32| ContradictedClaim {
            claimant: RobotId(c),
            landmark: LandmarkId(c),
        };
        NavOutcome {
            robot: RobotId(navigator),
            goal: LandmarkId(0),
            chain: claimants.iter().map(|&c| RobotId(c)).collect(),
            landmarks: claimants.iter().map(|&c| LandmarkId(c)).collect(),
            result: NavResult::Failed {
                hop: 0,
                contradicted: claimants.first().map(|&c| claim(c)),
            },
            tick: 0,
            recovered: claimants.iter().skip(1).map(|&c| claim(c)).collect(),
        }
    }

    // A navigator avoids the robots it caught (the claim that ended its route and those it
    // recovered past) for the window, never itself, and no other navigator's; at most
    // FIRST_HAND_PER_NAVIGATOR_MAX, the oldest forgotten first.
    #[test]
    fn first_hand_lies_are_avoided_for_the_window() {
        let mut known = FirstHand::default();
        known.record(&caught(0, &[3, 5]), 10);
        known.record(&caught(0, &[0]), 10);
        assert_eq!(
            known.avoided(RobotId(0), 10, 50),
            vec![RobotId(3), RobotId(5)]
        );
        assert_eq!(known.avoided(RobotId(0), 59, 50).len(), 2);
        assert!(known.avoided(RobotId(0), 60, 50).is_empty());
        assert!(known.avoided(RobotId(1), 10, 50).is_empty());
        // Caught again later: remembered from then.
        known.record(&caught(0, &[3]), 40);
        assert_eq!(known.avoided(RobotId(0), 70, 50), vec![RobotId(3)]);
        for c in 0..(FIRST_HAND_PER_NAVIGATOR_MAX as u32 + 10) {
            known.record(&caught(1, &[1000 + c]), u64::from(c));
        }
        let kept = known.avoided(RobotId(1), 0, u64::MAX);
        assert_eq!(kept.len(), FIRST_HAND_PER_NAVIGATOR_MAX);
        assert!(!kept.contains(&RobotId(1000)) && kept.contains(&RobotId(1265)));
    }
    use navchain_ledger::config::LedgerConfig;
    use navchain_ledger::crypto::Keypair;
    use navchain_ledger::genesis::{Genesis, GenesisRobot};
    use navchain_ledger::tx::{Observe, Transaction, TxBody};

    /// Four robots; robots 0..3 observe `rows[i]` in one finalized block.
    fn state(rows: &[&[u32]]) -> State {
        let keys: Vec<Keypair> = (0..4u8).map(|i| Keypair::from_seed([i + 3; 32])).collect();
        let genesis = Genesis {
            robots: keys
                .iter()
                .map(|k| GenesisRobot {
                    key: k.public(),
                    stake: Stake::from_units(10),
                })
                .collect(),
            landmark_count: 10,
            distinctiveness_bps: Vec::new(),
        };
        let mut state = State::genesis(&genesis, &LedgerConfig::default()).unwrap();
        let txs = rows
            .iter()
            .enumerate()
            .map(|(i, row)| {
                let tx = Transaction {
                    nonce: 0,
                    body: TxBody::Observe(Observe {
                        robot: RobotId(i as u32),
                        tick: 7 + i as u64,
                        recognitions: row
                            .iter()
                            .map(|&l| Recognition::new(LandmarkId(l), Quality(9000)))
                            .collect(),
                    }),
                }
                .sign(&keys[i], None);
                state.keys().verify(tx).unwrap()
            })
            .collect();
        let block = state.propose_block(0, RobotId(0), 1, txs);
        state.apply_block(&block).unwrap();
        state
    }

    #[test]
    fn the_digest_moves_with_what_planning_reads_only() {
        // Proves that an empty block keeps the digest (and `refresh` the graph), while an
        // observation changes both.
        let mut s = state(&[&[0], &[0, 1]]);
        let before = planning_digest(&s);
        let routes = LedgerRoutes::new(&s, RscParams::default()).unwrap();
        let empty = s.propose_block(0, RobotId(0), 2, Vec::new());
        s.apply_block(&empty).unwrap();
        assert_eq!(
            planning_digest(&s),
            before,
            "an empty block changes nothing planned on"
        );
        let routes = routes.refresh(&s, RscParams::default()).unwrap();
        assert_eq!((routes.height(), routes.digest()), (2, before));
        let keys: Vec<Keypair> = (0..4u8).map(|i| Keypair::from_seed([i + 3; 32])).collect();
        let tx = Transaction {
            nonce: 1,
            body: TxBody::Observe(Observe {
                robot: RobotId(0),
                tick: 20,
                recognitions: vec![Recognition::new(LandmarkId(3), Quality(9000))],
            }),
        }
        .sign(&keys[0], None);
        let block = s.propose_block(0, RobotId(0), 3, vec![s.keys().verify(tx).unwrap()]);
        s.apply_block(&block).unwrap();
        assert_ne!(planning_digest(&s), before);
        assert_ne!(
            routes.refresh(&s, RscParams::default()).unwrap().digest(),
            before
        );
    }

    #[test]
    fn routes_and_the_reasons_for_none() {
        // Proves a route along shared landmarks with its reliability and observation ticks, and
        // each reason for no route: goal unseen, no observation, unreachable.
        let mut routes = LedgerRoutes::new(
            &state(&[&[0], &[0, 1], &[1, 2], &[5]]),
            RscParams::default(),
        )
        .unwrap();
        let route = routes
            .route(RobotId(0), LandmarkId(2), PlannerKind::Pos, false)
            .unwrap()
            .unwrap();
        assert_eq!(route.chain.robots, vec![RobotId(0), RobotId(1), RobotId(2)]);
        assert_eq!(route.observed_ticks, vec![7, 8, 9]);
        assert!(route.reliability > 0.0 && route.reliability <= 1.0);
        let none = |routes: &mut LedgerRoutes, start, goal| {
            routes
                .route(RobotId(start), LandmarkId(goal), PlannerKind::Bfs, false)
                .unwrap()
                .unwrap_err()
        };
        assert_eq!(none(&mut routes, 0, 9), NoRoute::GoalUnseen);
        assert_eq!(none(&mut routes, 0, 5), NoRoute::Unreachable);
        let mut fresh =
            LedgerRoutes::new(&state(&[&[], &[0, 1], &[1, 2]]), RscParams::default()).unwrap();
        assert_eq!(none(&mut fresh, 3, 2), NoRoute::NoObservation);
        assert!(matches!(
            routes.route(RobotId(9), LandmarkId(0), PlannerKind::Bfs, false),
            Err(PlanError::RobotOutOfRange { .. })
        ));
        assert!(matches!(
            routes.route(RobotId(0), LandmarkId(10), PlannerKind::Bfs, false),
            Err(PlanError::LandmarkOutOfRange { .. })
        ));
    }
}
