//! The team: robots of mixed types, their Byzantine behaviour, and their motion.
//!
//! Motion follows the paper ("within 10 loops, the location of robots changes randomly") with
//! continuous steps: at the start of each loop every robot draws a random waypoint, and each
//! tick it moves `speed` toward it, stopping there.

use navchain_core::{Point, distance};

use crate::rng::{Purpose, stream, uniform};
use crate::scenario::{Behaviour, MotionModel, RobotTypeConfig, Scenario};
use crate::world::{SimWorld, clamp_point, random_point};

/// One robot.
#[derive(Clone, Debug)]
pub struct Robot {
    /// 0-based, the robot's ledger id too.
    pub id: u32,
    /// Index into [`Team::types`].
    pub kind: usize,
    pub position: Point,
    pub waypoint: Point,
    /// `None` for an honest robot.
    pub behaviour: Option<Behaviour>,
    /// For a liar: landmarks claimed per loop.
    pub fake_landmarks: u32,
    /// Every position at the end of each tick, starting with the start position.
    pub trajectory: Vec<Point>,
    /// Set by a navigation hook: the robot follows these waypoints (in order) instead of
    /// random ones until the list is empty.
    pub route: Vec<Point>,
}

/// The whole team.
#[derive(Clone, Debug)]
pub struct Team {
    pub types: Vec<RobotTypeConfig>,
    pub robots: Vec<Robot>,
    motion: MotionModel,
    waypoint_radius: f64,
    width: f64,
    height: f64,
}

impl Team {
    /// Robots numbered in the order of the scenario's `robot_types`, starting where the world
    /// says.
    pub fn new(scenario: &Scenario, world: &SimWorld) -> Team {
        let mut robots = Vec::with_capacity(world.starts.len());
        for (kind, config) in scenario.robot_types.iter().enumerate() {
            for _ in 0..config.count {
                let id = robots.len() as u32;
                let start = world.starts.get(id as usize).copied().unwrap_or_default();
                let byzantine = scenario.byzantine.iter().find(|b| b.robot == id);
                robots.push(Robot {
                    id,
                    kind,
                    position: start,
                    waypoint: start,
                    behaviour: byzantine.map(|b| b.behaviour),
                    fake_landmarks: byzantine.map_or(0, |b| b.fake_landmarks),
                    trajectory: vec![start],
                    route: Vec::new(),
                });
            }
        }
        Team {
            types: scenario.robot_types.clone(),
            robots,
            motion: scenario.motion.model,
            waypoint_radius: scenario.motion.waypoint_radius,
            width: world.width,
            height: world.height,
        }
    }

    pub fn len(&self) -> usize {
        self.robots.len()
    }

    pub fn is_empty(&self) -> bool {
        self.robots.is_empty()
    }

    /// The type of a robot.
    pub fn kind_of(&self, robot: &Robot) -> Option<&RobotTypeConfig> {
        self.types.get(robot.kind)
    }

    pub fn positions(&self) -> Vec<Point> {
        self.robots.iter().map(|r| r.position).collect()
    }

    pub fn ranges(&self) -> Vec<f64> {
        self.robots
            .iter()
            .map(|r| self.kind_of(r).map_or(0.0, |k| k.range))
            .collect()
    }

    /// Each robot's genesis stake: its type's, and 0 for a `sybil` (a new identity).
    pub fn stakes(&self) -> Vec<u64> {
        self.robots
            .iter()
            .map(|r| {
                if r.behaviour == Some(Behaviour::Sybil) {
                    0
                } else {
                    self.kind_of(r).map_or(1, |k| k.stake)
                }
            })
            .collect()
    }

    /// True for a robot configured as Byzantine with `behaviour`.
    pub fn is(&self, robot: u32, behaviour: Behaviour) -> bool {
        self.robots
            .get(robot as usize)
            .is_some_and(|r| r.behaviour == Some(behaviour))
    }

    /// Robots that follow the protocol (liars do, except for their claims: they run honest
    /// consensus nodes; equivocators and silent robots do not).
    pub fn runs_honest_node(&self, robot: u32) -> bool {
        !self.is(robot, Behaviour::Equivocator) && !self.is(robot, Behaviour::Silent)
    }

    /// Start of a loop: every robot without a route draws its next waypoint.
    pub fn pick_waypoints(&mut self, seed: u64, loop_index: u32) {
        if self.motion == MotionModel::Static {
            return;
        }
        let (width, height, radius) = (self.width, self.height, self.waypoint_radius);
        for robot in &mut self.robots {
            if !robot.route.is_empty() {
                continue;
            }
            let mut rng = stream(
                seed,
                Purpose::Motion,
                u64::from(loop_index),
                u64::from(robot.id),
            );
            robot.waypoint = if radius > 0.0 {
                let angle = uniform(&mut rng, 0.0, std::f64::consts::TAU);
                // sqrt makes the draw uniform over the disc, not crowded at its centre.
                let r = radius * uniform(&mut rng, 0.0, 1.0).sqrt();
                clamp_point(
                    Point::new(
                        robot.position.x + r * angle.cos(),
                        robot.position.y + r * angle.sin(),
                    ),
                    width,
                    height,
                )
            } else {
                random_point(&mut rng, width, height)
            };
        }
    }

    /// One tick of motion: each robot moves at most its speed toward its waypoint (or the
    /// head of its route) and records its position.
    pub fn step(&mut self) {
        let speeds: Vec<f64> = self
            .robots
            .iter()
            .map(|r| self.types.get(r.kind).map_or(0.0, |k| k.speed))
            .collect();
        for (robot, speed) in self.robots.iter_mut().zip(speeds) {
            if let Some(&next) = robot.route.first() {
                robot.waypoint = next;
            }
            robot.position = step_toward(robot.position, robot.waypoint, speed);
            if !robot.route.is_empty() && distance(robot.position, robot.waypoint) == 0.0 {
                robot.route.remove(0);
            }
            robot.trajectory.push(robot.position);
        }
    }
}

/// Move from `from` toward `to` by at most `step`.
pub fn step_toward(from: Point, to: Point, step: f64) -> Point {
    let d = distance(from, to);
    if d <= step || d == 0.0 {
        to
    } else {
        let f = step / d;
        Point::new(from.x + (to.x - from.x) * f, from.y + (to.y - from.y) * f)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::scenario;

    // A step never overshoots the waypoint and never exceeds the speed.
    #[test]
    fn steps_are_bounded() {
        let a = Point::new(0.0, 0.0);
        let b = Point::new(3.0, 4.0);
        assert_eq!(step_toward(a, b, 10.0), b);
        let p = step_toward(a, b, 2.5);
        assert!((distance(a, p) - 2.5).abs() < 1e-12);
        assert!((distance(p, b) - 2.5).abs() < 1e-12);
    }

    // The team mixes the scenario's types in order, and robots move at their own speed.
    #[test]
    fn team_types_and_speeds() {
        let (scenario, _) = scenario::load("paper").unwrap();
        let world = SimWorld::generate(&scenario, 1);
        let mut team = Team::new(&scenario, &world);
        assert_eq!(team.len(), 10);
        assert_eq!(team.robots[0].kind, 0);
        assert_eq!(team.robots[9].kind, 2);
        team.pick_waypoints(1, 0);
        let before = team.positions();
        team.step();
        for (robot, start) in team.robots.iter().zip(before) {
            let speed = team.types[robot.kind].speed;
            assert!(distance(start, robot.position) <= speed + 1e-9);
        }
        assert!(team.robots.iter().all(|r| r.trajectory.len() == 2));
    }
}
