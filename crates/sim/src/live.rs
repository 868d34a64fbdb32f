//! A scenario's team as real node processes: `navchain testnet --scenario NAME`.
//!
//! [`LiveTeam`] is a [`TeamLedger`] whose ledger is one `navchain node` process per robot,
//! talking over Zenoh on loopback and keeping its chain in redb, driven through each node's
//! robot API (docs/ROBOT_API.md) by the same run loop as `navchain sim`:
//!
//! - the team's keys, stakes and rules are those of the in-process run of the same scenario
//!   and seed ([`crate::ledger_host::team_genesis`]): the same genesis;
//! - each loop, every active robot's perception (its claimed recognitions, a liar's fakes
//!   included) and its position go into its own node through `observe`;
//! - the nodes agree on their Assists by themselves over the team network (docs/NETWORK.md
//!   section 6): the run sends none;
//! - navigators plan through their own node (`plan`), execute the route in the simulated world
//!   by homing, and report the outcome (`outcome`);
//! - an equivocator runs `navchain node --byzantine equivocator`; a silent robot's node does
//!   not run at all (it sends nothing);
//! - the run follows the chain through one honest node's `blocks` feed, checking every
//!   signature and certificate as a light follower does (`State::apply_certified`), and reads
//!   every store at the end to say whether the chains agree.
//!
//! One run tick is `tick_ms` of wall time, and a node's logical tick is the same length, so the
//! ledger's cadence (B transactions or T ticks) means the same as in the simulator.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use navchain_core::{Hash, LandmarkId, Point, Recognition, RobotId};
use navchain_ledger::block::CertifiedBlock;
use navchain_ledger::codec::from_bytes;
use navchain_ledger::state::State;
use navchain_ledger::tx::{NavOutcome, NavResult};
use navchain_ledger::verify::{KeyBook, Verified};
use navchain_net::api::json::{
    BlockRequest, ErrorReply, ObserveRequest, OutcomeRequest, PlanReply, PlanRequest, Pose,
    RecognitionJson, RouteRef, StatusReply, Submitted,
};
use navchain_net::api::{ApiAnswer, ApiClient, ApiFeed, ApiOp};
use navchain_node::files::{AssistSection, TeamGenesis};
use navchain_node::log::unix_ms;
use navchain_node::testnet::{
    Layout, NodeProcess, Reports, read_chain, setup_team, spawn_node_with,
};
use navchain_plan::{Chain, PlannerKind, RscParams};
use tokio::runtime::Runtime;

use crate::error::SimError;
use crate::ledger_host::team_genesis;
use crate::run::{LedgerMaker, Progress, RunResult, run_with};
use crate::scenario::{Behaviour, Scenario, ScenarioSource};
use crate::team::Team;
use crate::team_ledger::{FinalStat, LedgerRecord, TeamLedger};
use crate::world::SimWorld;

/// How long the nodes get to start, connect and finalize their first block.
pub const ONLINE_WAIT: Duration = Duration::from_secs(60);
/// How long one robot API call may take.
pub const CALL_TIMEOUT: Duration = Duration::from_secs(10);
/// Finalized blocks the feed holds before the run reads them.
const FEED_CAPACITY: usize = 4096;
/// API errors kept word for word in report.json.
const ERRORS_KEPT: usize = 10;

/// How a live team runs.
#[derive(Clone, Debug)]
pub struct LiveOptions {
    /// The `navchain` binary the nodes run.
    pub exe: PathBuf,
    /// Where the nodes' files go (keys, genesis, configs, stores, logs, API sockets).
    pub dir: PathBuf,
    /// Length of one tick, milliseconds.
    pub tick_ms: u64,
}

/// One robot of the live team.
struct LiveRobot {
    /// `None` for a silent robot (its node does not run) and after the run.
    process: Option<NodeProcess>,
    client: Option<Arc<ApiClient>>,
    /// The index of its node in the layout.
    node: Option<usize>,
    byzantine: Option<&'static str>,
}

/// What the run sent the nodes, for report.json.
#[derive(Debug, Default)]
struct Calls {
    observes: u64,
    outcomes: u64,
    plans: u64,
    errors: u64,
    examples: Vec<String>,
}

/// A scenario's team as real node processes. See the module docs.
pub struct LiveTeam {
    runtime: Runtime,
    layout: Layout,
    robots: Vec<LiveRobot>,
    reports: Reports,
    feed_robot: usize,
    feed: Option<ApiFeed>,
    keys: KeyBook,
    genesis: State,
    state: State,
    chain: Vec<Verified<CertifiedBlock>>,
    handed_out: usize,
    stats: Vec<FinalStat>,
    start: Instant,
    start_ms: u64,
    tick_ms: u64,
    tick_offset: u64,
    current_tick: u64,
    ticks_per_loop: u64,
    /// Submitted by the run and not in a final block yet: id -> (author, nonce).
    in_flight: BTreeMap<Hash, (u32, u64)>,
    submitted: usize,
    /// (robot, node tick of its observation) -> the loop it was made at.
    observations: BTreeMap<(u32, u64), usize>,
    calls: Calls,
}

fn live_error(context: impl Into<String>) -> impl FnOnce(String) -> SimError {
    let context = context.into();
    move |reason| SimError::Live { context, reason }
}

/// The team name of a scenario: its name as one key chunk (also genesis.json's `team` in a
/// `navchain sim` out folder, so both runs of a scenario write the same file).
pub fn team_name(scenario: &Scenario) -> String {
    let name: String = scenario
        .name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '-'
            }
        })
        .take(64)
        .collect();
    if name.is_empty() { "team".into() } else { name }
}

impl LiveTeam {
    /// Writes the team into `options.dir`, starts one node per robot that runs one, connects
    /// to every robot API, and waits until the team finalizes blocks.
    pub fn start(
        scenario: &Scenario,
        team: &Team,
        world: &SimWorld,
        seed: u64,
        options: &LiveOptions,
    ) -> Result<LiveTeam, SimError> {
        let (keys, genesis, ledger) = team_genesis(scenario, team, world, seed);
        let team_genesis = TeamGenesis {
            team: team_name(scenario),
            genesis,
            ledger,
        };
        let behaviour = |id: u32| team.robots.get(id as usize).and_then(|r| r.behaviour);
        let nodes: Vec<usize> = (0..keys.len())
            .filter(|&id| behaviour(id as u32) != Some(Behaviour::Silent))
            .collect();
        let assist = AssistSection {
            common_min: scenario.ledger.assist_common_min.max(1),
            // Observations of one loop are fresh together; the previous loop's are not.
            fresh_ticks: u64::from(scenario.ticks_per_loop / 2).clamp(1, 10),
            ..AssistSection::default()
        };
        let layout = setup_team(
            &options.dir,
            &team_genesis,
            &keys,
            &nodes,
            options.tick_ms,
            &assist,
        )
        .map_err(|e| live_error("setting up the nodes")(e.to_string()))?;
        let reports: Reports = Arc::new(Mutex::new(vec![BTreeMap::new(); nodes.len()]));
        let mut robots: Vec<LiveRobot> = (0..keys.len())
            .map(|_| LiveRobot {
                process: None,
                client: None,
                node: None,
                byzantine: None,
            })
            .collect();
        for (index, &id) in nodes.iter().enumerate() {
            let byzantine = match behaviour(id as u32) {
                Some(Behaviour::Equivocator) => Some("equivocator"),
                _ => None,
            };
            let args: Vec<&str> = byzantine.map_or(Vec::new(), |b| vec!["--byzantine", b]);
            let process = spawn_node_with(
                &options.exe,
                index,
                &layout.configs[index],
                &layout.logs[index],
                &reports,
                &args,
            )
            .map_err(|e| live_error(format!("starting the node of robot {id}"))(e.to_string()))?;
            if let Some(robot) = robots.get_mut(id) {
                robot.process = Some(process);
                robot.node = Some(index);
                robot.byzantine = byzantine;
            }
        }
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .map_err(|e| live_error("starting the runtime")(e.to_string()))?;
        for (index, &id) in nodes.iter().enumerate() {
            let endpoint = layout.api_endpoints[index].clone();
            let team_chunk = team_genesis.team.clone();
            let client = runtime
                .block_on(ApiClient::connect(
                    &endpoint,
                    &team_chunk,
                    &TeamGenesis::robot_name(RobotId(id as u32)),
                    ONLINE_WAIT,
                ))
                .map_err(|e| live_error(format!("the robot API of robot {id}"))(e.to_string()))?;
            if let Some(robot) = robots.get_mut(id) {
                robot.client = Some(Arc::new(client));
            }
        }
        let feed_robot = nodes
            .iter()
            .copied()
            .find(|&id| robots.get(id).is_some_and(|r| r.byzantine.is_none()))
            .ok_or_else(|| live_error("choosing a feed")("no honest robot runs a node".into()))?;
        let genesis_state = State::genesis(&team_genesis.genesis, &team_genesis.ledger)
            .map_err(|e| live_error("the genesis")(e.to_string()))?;
        let mut live = LiveTeam {
            runtime,
            keys: genesis_state.keys().clone(),
            state: genesis_state.clone(),
            genesis: genesis_state,
            layout,
            robots,
            reports,
            feed_robot,
            feed: None,
            chain: Vec::new(),
            handed_out: 0,
            stats: Vec::new(),
            start: Instant::now(),
            start_ms: unix_ms(),
            tick_ms: options.tick_ms.max(1),
            tick_offset: 0,
            current_tick: 0,
            ticks_per_loop: u64::from(scenario.ticks_per_loop.max(1)),
            in_flight: BTreeMap::new(),
            submitted: 0,
            observations: BTreeMap::new(),
            calls: Calls::default(),
        };
        live.wait_online()?;
        let client = live.client(feed_robot)?;
        let feed = live
            .runtime
            .block_on(client.subscribe("blocks", FEED_CAPACITY))
            .map_err(|e| live_error("the block feed")(e.to_string()))?;
        live.feed = Some(feed);
        live.start = Instant::now();
        live.start_ms = unix_ms();
        live.tick_offset = live.start_ms / live.tick_ms;
        live.pump()?;
        Ok(live)
    }

    fn client(&self, robot: usize) -> Result<Arc<ApiClient>, SimError> {
        self.robots
            .get(robot)
            .and_then(|r| r.client.clone())
            .ok_or_else(|| live_error(format!("robot {robot}"))("its node does not run".into()))
    }

    /// Waits until every node answers `status` and the feed node has finalized a block.
    fn wait_online(&mut self) -> Result<(), SimError> {
        let deadline = Instant::now() + ONLINE_WAIT;
        for id in 0..self.robots.len() {
            let Some(client) = self.robots[id].client.clone() else {
                continue;
            };
            loop {
                let status: Result<Result<StatusReply, ErrorReply>, _> = self.runtime.block_on(
                    client.call_json(ApiOp::Status, &serde_json::json!({}), CALL_TIMEOUT),
                );
                let ready = match status {
                    Ok(Ok(status)) => id != self.feed_robot || status.finalized_height >= 1,
                    _ => false,
                };
                if ready {
                    break;
                }
                if Instant::now() > deadline {
                    let log = self.robots[id]
                        .node
                        .and_then(|n| std::fs::read_to_string(&self.layout.logs[n]).ok())
                        .unwrap_or_default();
                    return Err(live_error(format!("robot {id}'s node"))(format!(
                        "not online within {} s; its log: {}",
                        ONLINE_WAIT.as_secs(),
                        log.lines().last().unwrap_or("(empty)")
                    )));
                }
                std::thread::sleep(Duration::from_millis(100));
            }
        }
        Ok(())
    }

    /// Reads the block feed: every block not yet followed is checked and applied, and a gap
    /// (a publication missed) is filled from the feed node's `block` query.
    fn pump(&mut self) -> Result<(), SimError> {
        while let Some(bytes) = self.feed.as_mut().and_then(ApiFeed::try_recv) {
            let certified: CertifiedBlock = from_bytes(&bytes).map_err(|e| {
                live_error("the block feed")(format!("a block does not decode: {e}"))
            })?;
            let height = certified.block.height();
            while self.state.height() + 1 < height {
                let missing = self.state.height() + 1;
                let block = self.fetch(missing)?;
                self.follow(block)?;
            }
            if height == self.state.height() + 1 {
                self.follow(certified)?;
            }
        }
        Ok(())
    }

    fn fetch(&mut self, height: u64) -> Result<CertifiedBlock, SimError> {
        let client = self.client(self.feed_robot)?;
        let payload = serde_json::to_vec(&BlockRequest { height }).unwrap_or_default();
        let answer = self
            .runtime
            .block_on(client.call(ApiOp::Block, payload, CALL_TIMEOUT))
            .map_err(|e| live_error(format!("block {height}"))(e.to_string()))?;
        match answer {
            ApiAnswer::Ok(bytes) => {
                from_bytes(&bytes).map_err(|e| live_error(format!("block {height}"))(e.to_string()))
            }
            ApiAnswer::Err(bytes) => Err(live_error(format!("block {height}"))(
                String::from_utf8_lossy(&bytes).into_owned(),
            )),
        }
    }

    /// Checks a block's signatures and certificate against the followed state, and applies it.
    fn follow(&mut self, certified: CertifiedBlock) -> Result<(), SimError> {
        let height = certified.block.height();
        let fail = live_error(format!("finalized block {height}"));
        let verified = self
            .keys
            .verify(certified)
            .map_err(|e| fail(e.to_string()))?;
        self.state
            .apply_certified(&verified)
            .map_err(|e| live_error(format!("finalized block {height}"))(e.to_string()))?;
        for id in verified.block.txs.ids() {
            self.in_flight.remove(id);
        }
        // When the first node logged it final (its log line comes before its publication),
        // else when the feed brought it.
        let first_ms = self.reports.lock().ok().and_then(|reports| {
            reports
                .iter()
                .filter_map(|node| node.get(&height).map(|line| line.unix_ms))
                .min()
        });
        let final_tick = first_ms.map_or(self.current_tick, |ms| {
            ms.saturating_sub(self.start_ms) / self.tick_ms
        });
        self.stats.push(FinalStat {
            height,
            round: verified.certificate.round,
            final_tick,
        });
        self.chain.push(verified);
        Ok(())
    }

    fn note_error(&mut self, what: String) {
        self.calls.errors += 1;
        if self.calls.examples.len() < ERRORS_KEPT {
            self.calls.examples.push(what);
        }
    }

    /// Records a transaction the run had signed through a robot's API.
    fn note_submitted(&mut self, robot: u32, submitted: &Submitted) {
        if let Some(id) = Hash::from_hex(&submitted.tx) {
            self.in_flight.insert(id, (robot, submitted.nonce));
            self.submitted += 1;
        }
    }

    /// Calls `op` on robot `robot`'s API.
    fn call<Q: serde::Serialize, R: serde::de::DeserializeOwned>(
        &mut self,
        robot: u32,
        op: ApiOp,
        request: &Q,
    ) -> Option<R> {
        let client = self.client(robot as usize).ok()?;
        let answer = self
            .runtime
            .block_on(client.call_json::<Q, R>(op, request, CALL_TIMEOUT));
        match answer {
            Ok(Ok(reply)) => Some(reply),
            Ok(Err(error)) => {
                self.note_error(format!("robot {robot} {}: {}", op.name(), error.message));
                None
            }
            Err(e) => {
                self.note_error(format!("robot {robot} {}: {e}", op.name()));
                None
            }
        }
    }

    /// Node-by-node figures from the logs: (published, dropped, evidence found by honest
    /// nodes).
    fn log_figures(&self) -> (u64, u64, usize) {
        let (mut published, mut dropped, mut evidence) = (0, 0, 0);
        for (index, log) in self.layout.logs.iter().enumerate() {
            let text = std::fs::read_to_string(log).unwrap_or_default();
            let honest = self
                .layout
                .nodes
                .get(index)
                .and_then(|&id| self.robots.get(id))
                .is_some_and(|r| r.byzantine.is_none());
            if honest {
                evidence += text.lines().filter(|l| l.starts_with("evidence ")).count();
            }
            if let Some(stats) = text
                .lines()
                .rev()
                .find_map(|l| l.strip_prefix("net "))
                .and_then(|json| serde_json::from_str::<navchain_net::NetStats>(json).ok())
            {
                published += stats.published;
                dropped += stats.dropped_total();
            }
        }
        (published, dropped, evidence)
    }
}

impl Drop for LiveTeam {
    fn drop(&mut self) {
        for robot in &mut self.robots {
            if let Some(process) = robot.process.take() {
                process.kill();
            }
        }
    }
}

/// The API's recognitions of a row (qualities back to numbers in (0, 1]).
fn recognitions_json(row: &[Recognition]) -> Vec<RecognitionJson> {
    row.iter()
        .map(|r| RecognitionJson {
            landmark: r.landmark.0,
            quality: r.q(),
        })
        .collect()
}

impl TeamLedger for LiveTeam {
    fn state(&self) -> &State {
        &self.state
    }

    fn submit_observes(&mut self, tick: u64, observes: Vec<(u32, Vec<Recognition>, Point)>) -> u32 {
        let loop_index = (tick / self.ticks_per_loop) as usize;
        let mut calls = tokio::task::JoinSet::new();
        for (robot, row, at) in observes {
            let Ok(client) = self.client(robot as usize) else {
                continue;
            };
            let request = ObserveRequest {
                recognitions: recognitions_json(&row),
                pose: Some(Pose {
                    x_m: at.x,
                    y_m: at.y,
                    yaw_rad: None,
                }),
            };
            calls.spawn_on(
                async move {
                    let answer = client
                        .call_json::<ObserveRequest, Submitted>(
                            ApiOp::Observe,
                            &request,
                            CALL_TIMEOUT,
                        )
                        .await;
                    (robot, answer)
                },
                self.runtime.handle(),
            );
        }
        let answers = self.runtime.block_on(calls.join_all());
        let mut sent = 0;
        for (robot, answer) in answers {
            self.calls.observes += 1;
            match answer {
                Ok(Ok(submitted)) => {
                    sent += 1;
                    self.observations
                        .insert((robot, submitted.tick), loop_index);
                    self.note_submitted(robot, &submitted);
                }
                Ok(Err(error)) => {
                    self.note_error(format!("robot {robot} observe: {}", error.message))
                }
                Err(e) => self.note_error(format!("robot {robot} observe: {e}")),
            }
        }
        sent
    }

    fn submit_assists(&mut self, _tick: u64, _assists: Vec<(u32, u32, Vec<u32>)>) -> u32 {
        // The robots' nodes agree on their Assists themselves (docs/NETWORK.md section 6).
        0
    }

    fn submit_nav_outcome(&mut self, outcome: NavOutcome) -> Result<(), SimError> {
        let robot = outcome.robot.0;
        let mut robots = vec![robot];
        robots.extend(outcome.chain.iter().map(|r| r.0));
        let mut landmarks: Vec<u32> = outcome.landmarks.iter().map(|l| l.0).collect();
        landmarks.push(outcome.goal.0);
        let (result, hop, absent_landmark, claimant) = match outcome.result {
            NavResult::Reached => ("reached", None, None, None),
            NavResult::Failed { hop, contradicted } => (
                "failed",
                Some(hop),
                contradicted.map(|c| c.landmark.0),
                contradicted.map(|c| c.claimant.0),
            ),
        };
        let request = OutcomeRequest {
            route: RouteRef { robots, landmarks },
            result: result.to_string(),
            hop,
            absent_landmark,
            claimant,
        };
        self.calls.outcomes += 1;
        if let Some(submitted) = self.call::<_, Submitted>(robot, ApiOp::Outcome, &request) {
            self.note_submitted(robot, &submitted);
        }
        Ok(())
    }

    fn plan(
        &mut self,
        navigator: u32,
        goal: u32,
        kind: PlannerKind,
        robust: bool,
        _rsc: RscParams,
    ) -> Result<Option<Chain>, SimError> {
        let request = PlanRequest {
            goal,
            planner: kind.name().to_string(),
            robust,
        };
        self.calls.plans += 1;
        let Some(reply) = self.call::<_, PlanReply>(navigator, ApiOp::Plan, &request) else {
            return Ok(None);
        };
        Ok(reply.route.map(|route| Chain {
            robots: route.robots.into_iter().map(RobotId).collect(),
            landmarks: route.landmarks.into_iter().map(LandmarkId).collect(),
            hop_landmarks: route
                .hop_landmarks
                .into_iter()
                .map(|hop| hop.into_iter().map(LandmarkId).collect())
                .collect(),
        }))
    }

    fn run_until(&mut self, tick: u64) -> Result<(), SimError> {
        self.current_tick = tick;
        let deadline = self.start + Duration::from_millis((tick + 1).saturating_mul(self.tick_ms));
        loop {
            self.pump()?;
            let now = Instant::now();
            if now >= deadline {
                return Ok(());
            }
            std::thread::sleep((deadline - now).min(Duration::from_millis(5)));
        }
    }

    fn new_blocks(&mut self) -> Vec<Verified<CertifiedBlock>> {
        let fresh = self.chain.get(self.handed_out..).unwrap_or(&[]).to_vec();
        self.handed_out = self.chain.len();
        fresh
    }

    fn final_stats(&self) -> Vec<FinalStat> {
        self.stats.clone()
    }

    fn pending(&self) -> usize {
        self.in_flight
            .values()
            .filter(|&&(author, nonce)| nonce >= self.state.next_nonce(RobotId(author)))
            .count()
    }

    fn observation_loop(
        &self,
        robot: u32,
        observed_tick: u64,
        _ticks_per_loop: u64,
    ) -> Option<usize> {
        self.observations.get(&(robot, observed_tick)).copied()
    }

    fn tick_offset(&self) -> u64 {
        self.tick_offset
    }

    fn signing_time(&self) -> Duration {
        Duration::ZERO
    }

    fn finish(&mut self) -> Result<LedgerRecord, SimError> {
        self.pump()?;
        self.feed = None;
        // The Assist agreement's counters of every node, before they stop.
        let mut assist = serde_json::Map::new();
        for id in 0..self.robots.len() {
            if self.robots[id].client.is_none() {
                continue;
            }
            if let Some(status) =
                self.call::<_, StatusReply>(id as u32, ApiOp::Status, &serde_json::json!({}))
                && let Ok(serde_json::Value::Object(counters)) = serde_json::to_value(status.assist)
            {
                for (name, value) in counters {
                    let sum = assist
                        .get(&name)
                        .and_then(serde_json::Value::as_u64)
                        .unwrap_or(0)
                        + value.as_u64().unwrap_or(0);
                    assist.insert(name, sum.into());
                }
            }
        }
        let clients: Vec<Arc<ApiClient>> = self
            .robots
            .iter_mut()
            .filter_map(|r| r.client.take())
            .collect();
        for client in clients {
            if let Ok(client) = Arc::try_unwrap(client) {
                self.runtime.block_on(client.close());
            }
        }
        let mut nodes = Vec::new();
        let mut chains = Vec::new();
        for (id, robot) in self.robots.iter_mut().enumerate() {
            let Some(index) = robot.node else {
                continue;
            };
            let clean = robot.process.take().map(NodeProcess::stop).unwrap_or(false);
            let chain = read_chain(&self.layout.stores[index])
                .map_err(|e| live_error(format!("the store of robot {id}"))(e.to_string()))?;
            nodes.push(serde_json::json!({
                "robot": id,
                "byzantine": robot.byzantine,
                "finalized_height": chain.len(),
                "clean_stop": clean,
            }));
            chains.push((robot.byzantine.is_none(), chain));
        }
        let followed: Vec<Hash> = self.chain.iter().map(|c| c.block.hash()).collect();
        let longest = chains.iter().map(|(_, c)| c.len()).max().unwrap_or(0);
        let reference: Vec<Hash> = chains
            .iter()
            .find(|(_, c)| c.len() == longest)
            .map(|(_, c)| c.iter().map(|(hash, _)| *hash).collect())
            .unwrap_or_default();
        let agrees = |chain: &[Hash]| chain.iter().zip(&reference).all(|(a, b)| a == b);
        let chains_agree = chains
            .iter()
            .all(|(_, c)| agrees(&c.iter().map(|(hash, _)| *hash).collect::<Vec<_>>()))
            && agrees(&followed);
        let honest_heights: Vec<u64> = chains
            .iter()
            .filter(|(honest, _)| *honest)
            .map(|(_, c)| c.len() as u64)
            .collect();
        let (published, dropped, evidence) = self.log_figures();
        let silent: Vec<usize> = self
            .robots
            .iter()
            .enumerate()
            .filter(|(_, r)| r.node.is_none())
            .map(|(id, _)| id)
            .collect();
        let live = serde_json::json!({
            "tick_ms": self.tick_ms,
            "nodes": nodes,
            "silent_robots": silent,
            "feed_robot": self.feed_robot,
            "assist": assist,
            "api": {
                "observes": self.calls.observes,
                "outcomes": self.calls.outcomes,
                "plans": self.calls.plans,
                "errors": self.calls.errors,
                "error_examples": self.calls.examples,
            },
            "dir": self.layout.dir.display().to_string(),
        });
        let pending = TeamLedger::pending(self);
        Ok(LedgerRecord {
            genesis: self.genesis.clone(),
            state: self.state.clone(),
            chain: self.chain.clone(),
            submitted: self.submitted,
            unfinalized: self.in_flight.len(),
            pending,
            stale: self.in_flight.len() - pending,
            safety_violations: usize::from(!chains_agree),
            honest_chains_agree: chains_agree,
            evidence_found: evidence,
            messages_sent: published,
            messages_dropped: dropped,
            honest_heights: (
                honest_heights.iter().copied().min().unwrap_or(0),
                honest_heights.iter().copied().max().unwrap_or(0),
            ),
            chains_agree: Some(chains_agree),
            live: Some(live),
        })
    }
}

/// Runs `scenario` with seed `seed` on a team of real node processes (see the module docs).
pub fn run_live(
    scenario: &Scenario,
    source: &ScenarioSource,
    seed: u64,
    options: &LiveOptions,
    progress: &mut dyn FnMut(Progress),
) -> Result<RunResult, SimError> {
    let mut make: Box<LedgerMaker<'_>> = Box::new(|team: &Team, world: &SimWorld| {
        Ok(Box::new(LiveTeam::start(scenario, team, world, seed, options)?) as Box<dyn TeamLedger>)
    });
    run_with(scenario, source, seed, &mut *make, &mut [], progress)
}

/// Where `run_live` puts the nodes' files under an output folder.
pub fn nodes_dir(out: &Path) -> PathBuf {
    out.join("nodes")
}

/// The comparison of a live run with the in-process run of the same scenario and seed, as a
/// Markdown table with a line on why each figure differs (docs/NODE.md shows one).
pub fn comparison_table(live: &crate::report::Report, sim: &crate::report::Report) -> String {
    use std::fmt::Write as _;
    let kind =
        |r: &crate::report::Report, k: &str| r.transactions_by_kind.get(k).copied().unwrap_or(0);
    let proposers = |r: &crate::report::Report| {
        let counts: Vec<u64> = r
            .proposer_counts
            .iter()
            .copied()
            .filter(|c| *c > 0)
            .collect();
        format!(
            "{}..{} ({} of {} robots)",
            counts.iter().max().copied().unwrap_or(0),
            counts.iter().min().copied().unwrap_or(0),
            counts.len(),
            r.robots
        )
    };
    let navigability = |r: &crate::report::Report| {
        r.navigability_series
            .last()
            .map_or("-".to_string(), |p| format!("{:.4}", p.mean))
    };
    let navigation = |r: &crate::report::Report| match r.hooks.get("nav") {
        Some(nav) => {
            let n = |key: &str| {
                nav.get(key)
                    .and_then(serde_json::Value::as_u64)
                    .unwrap_or(0)
            };
            format!(
                "{} of {} reached ({} routes found)",
                n("reached"),
                n("tasks"),
                n("found")
            )
        }
        None => "-".to_string(),
    };
    let assist = live
        .live
        .as_ref()
        .and_then(|l| l.get("assist"))
        .cloned()
        .unwrap_or_default();
    let counter = |name: &str| {
        assist
            .get(name)
            .and_then(serde_json::Value::as_u64)
            .unwrap_or(0)
    };
    let rows: Vec<(&str, String, String, String)> =
        vec![
        (
            "blocks (empty)",
            format!("{} ({})", sim.blocks, sim.empty_blocks),
            format!("{} ({})", live.blocks, live.empty_blocks),
            "Real nodes finalize an empty block every T ticks while nothing waits (before the \
             first loop, while the run connects, and when a loop's transactions are all final); \
             in process every message takes exactly the scenario's latency, on a real network \
             a fraction of a tick, so blocks follow one another faster."
                .into(),
        ),
        (
            "Observe",
            kind(sim, "Observe").to_string(),
            kind(live, "Observe").to_string(),
            format!(
                "The same observations go in through each robot's API; an offer never \
                 co-signed has its nonce filled with a copy of the helper's last Observe \
                 ({} here).",
                counter("offers_filled")
            ),
        ),
        (
            "Assist",
            kind(sim, "Assist").to_string(),
            kind(live, "Assist").to_string(),
            format!(
                "In process both Assists of each pair that shares landmarks are signed at once; \
                 real nodes agree on each over the network (asks {}, offers {}, co-signed {}, \
                 declined {}, refused {}, unanswered {}){}. From the first navigation task on, \
                 each run's navigators drive the routes they planned on their own chain, so \
                 the robots' positions, what they see and which pairs share landmarks differ.",
                counter("asks_sent"),
                counter("offers_made"),
                counter("cosigned"),
                counter("declined"),
                counter("refused_by_peer"),
                counter("unanswered"),
                if counter("declined") + counter("refused_by_peer") + counter("unanswered") > 0 {
                    "; a refused, declined or unanswered ask makes no Assist"
                } else {
                    ""
                }
            ),
        ),
        (
            "NavOutcome",
            kind(sim, "NavOutcome").to_string(),
            kind(live, "NavOutcome").to_string(),
            "Navigators plan on their own node's finalized state, which is a block or two \
             ahead of or behind the state the in-process navigators saw."
                .into(),
        ),
        (
            "Evidence",
            kind(sim, "Evidence").to_string(),
            kind(live, "Evidence").to_string(),
            "An equivocator is caught only when both of its conflicting messages reach one \
             honest node; which leader rounds it gets differs with the timing."
                .into(),
        ),
        (
            "transactions submitted / never final",
            format!("{} / {}", sim.transactions_submitted, sim.transactions_unfinalized),
            format!("{} / {}", live.transactions_submitted, live.transactions_unfinalized),
            "Live, only what the robots' software sent through the API (Observe, NavOutcome) is \
             counted as submitted; the nodes' Assists are not."
                .into(),
        ),
        (
            "common landmarks (min..max)",
            format!("{}..{}", sim.common_landmarks.min, sim.common_landmarks.max),
            format!("{}..{}", live.common_landmarks.min, live.common_landmarks.max),
            "The same world, motion and recognition draws; the robots' positions differ once \
             navigators drive different routes."
                .into(),
        ),
        (
            "proposer counts (max..min)",
            proposers(sim),
            proposers(live),
            "Leaders are drawn from the chain, so a different chain draws different leaders; \
             more empty blocks give more draws."
                .into(),
        ),
        (
            "navigability, last block (mean)",
            navigability(sim),
            navigability(live),
            "The mean of alpha x consensus score: alpha counts the confirmed Assists of the last \
             alpha_window blocks, so a run with more (empty) blocks has fewer Assists in the \
             window at its end; and the robots' positions differ after the first navigation."
                .into(),
        ),
        (
            "navigation",
            navigation(sim),
            navigation(live),
            "The same tasks are drawn; a route found on one state may not exist on the other."
                .into(),
        ),
        (
            "safety violations / chains agree",
            format!("{} / {}", sim.safety_violations, sim.honest_chains_agree),
            format!(
                "{} / {}",
                live.safety_violations,
                live.chains_agree.unwrap_or(live.honest_chains_agree)
            ),
            "Live, every node's store is read at the end and compared.".into(),
        ),
    ];
    let mut out = String::new();
    let _ = writeln!(
        out,
        "| figure | in process (`navchain sim`) | real nodes (`navchain testnet`) | why they differ |"
    );
    let _ = writeln!(out, "|---|---|---|---|");
    for (name, sim, live, why) in rows {
        let _ = writeln!(out, "| {name} | {sim} | {live} | {why} |");
    }
    out
}
