//! The simulated area: landmarks, walls and the robots' start positions, either generated
//! uniformly from the scenario or loaded from a peer world file (navchain-core's worldfile).

use std::path::Path;

use navchain_core::{Point, Wall};
use rand::Rng;

use crate::error::SimError;
use crate::rng::{Purpose, stream, uniform};
use crate::scenario::{Scenario, ScenarioSource};

/// Landmarks, walls and where each robot starts.
#[derive(Clone, Debug)]
pub struct SimWorld {
    pub width: f64,
    pub height: f64,
    pub landmarks: Vec<Point>,
    /// d_k per landmark, in (0, 1].
    pub distinctiveness: Vec<f64>,
    pub walls: Vec<Wall>,
    pub starts: Vec<Point>,
}

impl SimWorld {
    /// Build the world of a scenario: from `world.file` when set, otherwise generated from the
    /// seed.
    pub fn build(
        scenario: &Scenario,
        source: &ScenarioSource,
        seed: u64,
    ) -> Result<SimWorld, SimError> {
        match &scenario.world.file {
            Some(file) => {
                let path = match &source.base_dir {
                    Some(dir) => dir.join(file),
                    None => Path::new(file).to_path_buf(),
                };
                Self::load(scenario, &path)
            }
            None => Ok(Self::generate(scenario, seed)),
        }
    }

    /// Uniform landmarks, random walls, uniform starts.
    pub fn generate(scenario: &Scenario, seed: u64) -> SimWorld {
        let config = &scenario.world;
        let (width, height) = (config.width, config.height);
        let mut rng = stream(seed, Purpose::World, 0, 0);
        let landmarks: Vec<Point> = (0..config.landmarks)
            .map(|_| random_point(&mut rng, width, height))
            .collect();
        let walls = (0..config.walls)
            .map(|_| {
                let a = random_point(&mut rng, width, height);
                let length = uniform(&mut rng, config.wall_length.min, config.wall_length.max);
                let angle = rng.gen_range(0.0..std::f64::consts::PI);
                let b = clamp_point(
                    Point::new(a.x + length * angle.cos(), a.y + length * angle.sin()),
                    width,
                    height,
                );
                Wall::new(a, b)
            })
            .collect();
        let mut start_rng = stream(seed, Purpose::Start, 0, 0);
        let starts = (0..scenario.robot_count())
            .map(|_| random_point(&mut start_rng, width, height))
            .collect();
        SimWorld {
            width,
            height,
            distinctiveness: vec![config.distinctiveness; landmarks.len()],
            landmarks,
            walls,
            starts,
        }
    }

    /// A peer world file: its robots are the start positions (their count must match the
    /// team), its landmarks, distinctiveness and walls are used as they are.
    pub fn load(scenario: &Scenario, path: &Path) -> Result<SimWorld, SimError> {
        let file = path.display().to_string();
        let world = navchain_core::read_world(path).map_err(|error| match error {
            navchain_core::CoreError::Unreadable { message, .. } => SimError::MissingFile {
                file: file.clone(),
                reason: message,
            },
            other => SimError::WorldFile {
                file: file.clone(),
                problem: other.to_string(),
            },
        })?;
        let team = scenario.robot_count() as usize;
        if world.robots.len() != team {
            return Err(SimError::WorldFile {
                file,
                problem: format!(
                    "robots: the file has {} robots but the scenario's robot_types count {team}",
                    world.robots.len()
                ),
            });
        }
        let (width, height) = (scenario.world.width, scenario.world.height);
        let outside = |p: &Point| p.x < 0.0 || p.y < 0.0 || p.x > width || p.y > height;
        if let Some(index) = world.robots.iter().position(outside) {
            return Err(SimError::WorldFile {
                file,
                problem: format!("robots[{index}]: outside the scenario's {width} x {height} area"),
            });
        }
        Ok(SimWorld {
            width,
            height,
            landmarks: world.landmarks,
            distinctiveness: world.distinctiveness,
            walls: world.walls,
            starts: world.robots,
        })
    }
}

/// A point drawn uniformly in [0, width] x [0, height].
pub fn random_point(rng: &mut impl Rng, width: f64, height: f64) -> Point {
    Point::new(uniform(rng, 0.0, width), uniform(rng, 0.0, height))
}

/// The point moved inside [0, width] x [0, height].
pub fn clamp_point(p: Point, width: f64, height: f64) -> Point {
    Point::new(p.x.clamp(0.0, width), p.y.clamp(0.0, height))
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::scenario;

    // Generation is reproducible, and every point lies in the area.
    #[test]
    fn generation_is_seeded_and_inside() {
        let (scenario, _) = scenario::load("walls").unwrap();
        let a = SimWorld::generate(&scenario, 5);
        let b = SimWorld::generate(&scenario, 5);
        let c = SimWorld::generate(&scenario, 6);
        assert_eq!(a.landmarks, b.landmarks);
        assert_eq!(a.walls, b.walls);
        assert_ne!(a.landmarks, c.landmarks);
        assert_eq!(a.landmarks.len(), 40);
        assert_eq!(a.walls.len(), 12);
        assert_eq!(a.starts.len(), 12);
        for p in a.landmarks.iter().chain(&a.starts) {
            assert!((0.0..=200.0).contains(&p.x) && (0.0..=200.0).contains(&p.y));
        }
    }

    // A peer world file round-trips through core's writer and reader into the same world.
    #[test]
    fn loads_peer_world_file() {
        let (scenario, _) = scenario::load("paper").unwrap();
        let generated = SimWorld::generate(&scenario, 3);
        let mut world = navchain_core::World::new(
            generated.starts.clone(),
            generated.landmarks.clone(),
            Vec::new(),
        );
        world.distinctiveness = generated.distinctiveness.clone();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("w.json");
        std::fs::write(&path, navchain_core::write_world(&world)).unwrap();
        let loaded = SimWorld::load(&scenario, &path).unwrap();
        // JSON text keeps about 17 digits; allow the last bit to differ.
        let close = |a: &[Point], b: &[Point]| {
            a.len() == b.len()
                && a.iter()
                    .zip(b)
                    .all(|(p, q)| (p.x - q.x).abs() < 1e-9 && (p.y - q.y).abs() < 1e-9)
        };
        assert!(close(&loaded.landmarks, &generated.landmarks));
        assert!(close(&loaded.starts, &generated.starts));
    }

    // A world file whose robot count differs from the team names the file and the field.
    #[test]
    fn robot_count_mismatch_is_input_error() {
        let (scenario, _) = scenario::load("paper").unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("w.json");
        std::fs::write(&path, r#"{"robots": [[1, 1]], "landmarks": [[2, 2]]}"#).unwrap();
        let error = SimWorld::load(&scenario, &path).unwrap_err();
        assert!(error.is_input());
        let text = error.to_string();
        assert!(text.contains("w.json") && text.contains("robots"), "{text}");
    }
}
