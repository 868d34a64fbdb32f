//! The node's live Foxglove view (the `[foxglove]` table, or `navchain node --live`): the team
//! this robot belongs to, served over the Foxglove WebSocket protocol with the same channels as
//! `navchain sim --live` (docs/VIEWING.md, "A node's live view").
//!
//! What a node knows, and so what it draws:
//! - robots: where each teammate's telemetry says it is (telemetry is not signed: a sample is
//!   taken only when its public key is the one the chain holds for that robot, but it is a
//!   teammate's word, not a proof); a robot with no position yet is left out of `/tf`;
//! - landmarks: the network carries no map, so each landmark is drawn at the mean position of
//!   the robots that recognize it now (an estimate, as the explorer draws it); links join each
//!   robot to every landmark it shares with a teammate;
//! - the ledger: its own finalized blocks (log lines, routes of `NavOutcome`s, liars found out)
//!   and the stakes and navigability after each, from its own state.
//!
//! Time: tick `t` is the node's logical tick (`unix_ms / tick_ms`), so message times are wall
//! time, the same on every node of the team.

use std::collections::{BTreeMap, BTreeSet};

use navchain_core::{Point, RobotId};
use navchain_foxglove::scene::{FinalBlock, Outline, Scene, SceneSetup, mean_navigability};
use navchain_foxglove::{Message, Server};
use navchain_ledger::block::Block;
use navchain_ledger::state::State;
use navchain_net::Telemetry;
use navchain_net::telemetry::Sightings;

use crate::error::NodeError;
use crate::files::TeamGenesis;
use crate::log::log_line;

/// Most landmarks one robot's sample may place (more are ignored).
pub const SEEN_MAX: usize = 4_096;

/// The live view of one node.
pub struct FoxgloveSide {
    server: Server,
    scene: Scene,
    /// Latest sample per robot id, cleaned: a finite position or none, landmarks of the world
    /// only, sorted, at most [`SEEN_MAX`].
    seen: BTreeMap<u32, Telemetry>,
    landmark_count: u32,
    /// Whether the world scene changed since it was last sent.
    world_dirty: bool,
    started: bool,
    published: u64,
}

impl FoxgloveSide {
    /// Listens on `listen` and prints where (the line a user or a test waits for).
    pub fn open(
        listen: &str,
        team: &TeamGenesis,
        me: RobotId,
        tick_ms: u64,
    ) -> Result<FoxgloveSide, NodeError> {
        let name = format!("navchain node {me} of team {}", team.team);
        let server = Server::start(listen, &name).map_err(
            |navchain_foxglove::FoxgloveError::Listen { addr, reason }| NodeError::Foxglove {
                listen: addr,
                reason,
            },
        )?;
        let local = server.addr();
        // The line a user or a test waits for: where to point Foxglove.
        log_line(&format!("foxglove listen=ws://{local}"));
        if !local.ip().is_loopback() {
            eprintln!(
                "navchain node: warning: foxglove.listen {listen} is not loopback: anyone who reaches it sees the team"
            );
        }
        let robots = team.genesis.robots.len();
        let setup = SceneSetup {
            landmarks: vec![None; team.genesis.landmark_count as usize],
            kinds: vec![(0, "robot".to_string()); robots],
            size: 1.0,
        };
        let tick_ns = tick_ms.saturating_mul(1_000_000);
        Ok(FoxgloveSide {
            server,
            scene: Scene::new(setup, 0, tick_ns),
            seen: BTreeMap::new(),
            landmark_count: team.genesis.landmark_count,
            world_dirty: true,
            started: false,
            published: 0,
        })
    }

    /// Messages published so far.
    pub fn published(&self) -> u64 {
        self.published
    }

    /// Clients connected now.
    pub fn clients(&self) -> usize {
        self.server.clients()
    }

    fn publish(&mut self, messages: impl IntoIterator<Item = Message>) {
        for message in messages {
            self.server.publish(message);
            self.published += 1;
        }
    }

    /// One robot's telemetry (a teammate's, or this node's own). Taken only for a robot of the
    /// chain whose key it carries; positions that are not finite are ignored.
    pub fn telemetry(&mut self, sample: &Telemetry, state: &State) {
        let Some(robot) = TeamGenesis::robot_id(&sample.robot) else {
            return;
        };
        let key = state.keys().public_key(robot);
        if key.is_none_or(|key| key.to_hex() != sample.public_key) {
            return;
        }
        let mut seen = sample.clone();
        seen.position = seen
            .position
            .filter(|p| p.x_m.is_finite() && p.y_m.is_finite());
        seen.landmarks
            .retain(|l| l.id < u64::from(self.landmark_count));
        seen.landmarks.sort_by_key(|l| l.id);
        seen.landmarks.dedup_by_key(|l| l.id);
        seen.landmarks.truncate(SEEN_MAX);
        let ids = |t: &Telemetry| t.landmarks.iter().map(|l| l.id).collect::<Vec<_>>();
        let moved = self
            .seen
            .get(&robot.0)
            .is_none_or(|b| b.position != seen.position || ids(b) != ids(&seen));
        if moved {
            self.world_dirty = true;
        }
        self.seen.insert(robot.0, seen);
    }

    fn sightings(&self) -> Sightings {
        Sightings::of(self.seen.iter().map(|(&robot, t)| (robot, t)))
    }

    /// Each landmark some robot with a position recognizes, at the mean of their positions
    /// (as the explorer places them).
    fn landmark_estimates(&self, sightings: &Sightings) -> Vec<Option<Point>> {
        let mut estimates = vec![None; self.landmark_count as usize];
        for (l, p) in sightings.estimates() {
            if let Some(slot) = estimates.get_mut(l as usize) {
                *slot = Some(Point { x: p.x_m, y: p.y_m });
            }
        }
        estimates
    }

    /// Every telemetry period: the robots' transforms, the links, and the world when what the
    /// robots see moved the landmark estimates.
    pub fn refresh(&mut self, tick: u64, state: &State) {
        let robots = state.robot_count() as usize;
        let positions: Vec<Option<Point>> = (0..robots)
            .map(|r| {
                let p = self.seen.get(&(r as u32))?.position?;
                Some(Point { x: p.x_m, y: p.y_m })
            })
            .collect();
        let sightings = self.sightings();
        if self.world_dirty || !self.started {
            self.world_dirty = false;
            self.started = true;
            self.scene
                .set_landmarks(self.landmark_estimates(&sightings));
            let world = self.scene.world(&Outline::default(), tick);
            self.publish([world]);
        }
        let poses = self.scene.poses(tick, &positions);
        self.publish(poses);
        // Landmark ids are below `landmark_count` (a u32), so the cast keeps them.
        let shared: BTreeSet<(u32, u32)> = sightings
            .links()
            .map(|(robot, l)| (robot, l as u32))
            .collect();
        let links = self.scene.links(tick, &positions, &shared);
        self.publish([links]);
    }

    /// A block this node finalized at `tick`, with the state after it.
    pub fn block(&mut self, tick: u64, block: &Block, state: &State, navigability: &[f64]) {
        let stakes: Vec<f64> = (0..state.robot_count())
            .map(|r| state.stake_of(RobotId(r)).to_f64())
            .collect();
        let messages = self.scene.block(
            tick,
            &FinalBlock {
                block,
                stakes: &stakes,
                navigability_mean: mean_navigability(navigability),
            },
        );
        self.publish(messages);
    }
}
