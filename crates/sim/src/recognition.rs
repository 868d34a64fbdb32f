//! What each robot recognizes at a loop, and what it claims.
//!
//! 1. Visibility: a landmark within the robot's sensing range and in line of sight (walls
//!    block it) — navchain-core's grid-indexed `Recognitions::by_ranges`.
//! 2. A visible landmark is recognized with the type's `recognition_probability` (missed
//!    recognitions), with a match quality drawn from the type's distribution plus Gaussian
//!    noise, clamped to [0, 1].
//! 3. The caller's scripted events cap qualities (a pair's common landmarks, or every landmark
//!    of some robots: fog, night; `crate::events`), through the `cap` it hands in.
//! 4. At most `recognitions_max` recognitions are kept (the best), and qualities are rounded
//!    to the ledger's fixed point (1/10000, navchain-core's `Recognition`), so the simulator
//!    scores exactly what the ledger holds.
//! 5. A liar's claim adds `fake_landmarks` landmarks it does not see, with a confident quality.
//!
//! Every robot draws from its own stream (seed, loop, robot), so robots are processed in
//! parallel and the result does not depend on the thread count.

use navchain_core::{LandmarkId, Point, Quality, Recognition, Recognitions, distance};
use rand::Rng;
use rayon::prelude::*;

use crate::rng::{Purpose, standard_normal, stream, uniform};
use crate::scenario::{Behaviour, QualityModel, Scenario};
use crate::team::Team;
use crate::world::SimWorld;

/// Fixed-point units of a quality, as the ledger encodes it (`QUALITY_ONE`).
pub const QUALITY_UNITS: f64 = navchain_core::QUALITY_ONE as f64;

/// A landmark and a float quality as perception draws it, before it is rounded to the ledger's
/// fixed point (`Recognition`): (landmark index, quality).
pub type Drawn = (u32, f64);

/// One loop's recognitions.
#[derive(Clone, Debug, Default)]
pub struct LoopView {
    /// What each robot really recognizes, sorted by landmark.
    pub truth: Vec<Vec<Recognition>>,
    /// What each robot claims (truth, plus fakes for a liar), sorted by landmark. This goes
    /// into its `Observe`.
    pub claimed: Vec<Vec<Recognition>>,
}

/// Compute one loop's view for the whole team at its current positions; `cap` changes the drawn
/// qualities before they are rounded (the scenario's events).
pub fn observe(
    scenario: &Scenario,
    world: &SimWorld,
    team: &Team,
    cap: impl FnOnce(&mut [Vec<Drawn>]),
    seed: u64,
    loop_index: u32,
) -> LoopView {
    let positions = team.positions();
    let ranges = team.ranges();
    let no_walls: [navchain_core::Wall; 0] = [];
    let walls = if scenario.recognition.walls_block {
        &world.walls[..]
    } else {
        &no_walls[..]
    };
    let visible = Recognitions::by_ranges(&positions, &ranges, &world.landmarks, walls);
    let limit = scenario.recognition.recognitions_max as usize;
    let mut drawn: Vec<Vec<Drawn>> = team
        .robots
        .par_iter()
        .map(|robot| {
            let Some(kind) = team.kind_of(robot) else {
                return Vec::new();
            };
            let mut rng = stream(
                seed,
                Purpose::Recognition,
                u64::from(loop_index),
                u64::from(robot.id),
            );
            let mut seen: Vec<Drawn> = Vec::new();
            for landmark in visible.row(robot.id as usize).iter().map(|r| r.landmark) {
                // Draw both numbers for every visible landmark so a miss does not shift the
                // stream of the next landmark's quality.
                let hit = rng.r#gen::<f64>() < kind.recognition_probability;
                let noise = standard_normal(&mut rng) * kind.quality.noise;
                let base = match kind.quality.model {
                    QualityModel::Uniform => uniform(&mut rng, kind.quality.min, kind.quality.max),
                    QualityModel::Distance => {
                        let at = world
                            .landmarks
                            .get(landmark.index())
                            .copied()
                            .unwrap_or_default();
                        let fraction = (distance(robot.position, at) / kind.range).clamp(0.0, 1.0);
                        kind.quality.max - (kind.quality.max - kind.quality.min) * fraction
                    }
                };
                if hit {
                    seen.push((landmark.0, (base + noise).clamp(0.0, 1.0)));
                }
            }
            seen
        })
        .collect();
    cap(&mut drawn);
    let truth: Vec<Vec<Recognition>> = drawn
        .into_iter()
        .map(|row| finish_row(row, limit))
        .collect();
    let claimed = truth
        .iter()
        .zip(&team.robots)
        .map(|(row, robot)| {
            if robot.behaviour == Some(Behaviour::Liar) && robot.fake_landmarks > 0 {
                let mut rng = stream(
                    seed,
                    Purpose::Liar,
                    u64::from(loop_index),
                    u64::from(robot.id),
                );
                let mut claim: Vec<Drawn> = row.iter().map(|r| (r.landmark.0, r.q())).collect();
                add_fakes(
                    &mut claim,
                    robot.fake_landmarks,
                    world.landmarks.len(),
                    &mut rng,
                );
                let keep = limit.max(claim.len());
                finish_row(claim, keep)
            } else {
                row.clone()
            }
        })
        .collect();
    LoopView { truth, claimed }
}

/// Round to the ledger's fixed point, drop zeros, keep the best `limit`, sort by landmark.
fn finish_row(row: Vec<Drawn>, limit: usize) -> Vec<Recognition> {
    let mut row: Vec<Recognition> = row
        .into_iter()
        .map(|(landmark, quality)| Recognition::new(LandmarkId(landmark), quantize(quality)))
        .filter(|r| r.quality.0 > 0)
        .collect();
    if row.len() > limit {
        row.sort_by(|a, b| b.quality.cmp(&a.quality).then(a.landmark.cmp(&b.landmark)));
        row.truncate(limit);
    }
    row.sort_by_key(|r| r.landmark);
    row
}

/// A quality rounded to the ledger's 1/10000 units.
pub fn quantize(quality: f64) -> Quality {
    Quality((quality.clamp(0.0, 1.0) * QUALITY_UNITS).round() as u16)
}

/// Add up to `count` landmarks the row does not hold, with a quality in [0.8, 1] (a liar
/// claims with confidence). Bounded tries keep a tiny world from looping.
fn add_fakes(row: &mut Vec<Drawn>, count: u32, landmarks: usize, rng: &mut impl Rng) {
    if landmarks == 0 {
        return;
    }
    let tries_max = 16 * count as usize + 16;
    let mut added = 0;
    for _ in 0..tries_max {
        if added == count {
            break;
        }
        let landmark = rng.gen_range(0..landmarks) as u32;
        if row.iter().any(|(l, _)| *l == landmark) {
            continue;
        }
        row.push((landmark, uniform(rng, 0.8, 1.0)));
        added += 1;
    }
}

/// The landmarks two sorted rows have in common.
pub fn common(a: &[Recognition], b: &[Recognition]) -> Vec<u32> {
    common_by(a, b, |r| r.landmark.0)
}

/// The landmarks two rows sorted by `landmark` have in common.
pub fn common_by<T>(a: &[T], b: &[T], landmark: impl Fn(&T) -> u32) -> Vec<u32> {
    let (mut i, mut j) = (0, 0);
    let mut out = Vec::new();
    while let (Some(x), Some(y)) = (a.get(i), b.get(j)) {
        let (x, y) = (landmark(x), landmark(y));
        match x.cmp(&y) {
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
            std::cmp::Ordering::Equal => {
                out.push(x);
                i += 1;
                j += 1;
            }
        }
    }
    out
}

/// Every landmark position, for callers that want the truth behind an index.
pub fn landmark_at(world: &SimWorld, landmark: u32) -> Option<Point> {
    world.landmarks.get(landmark as usize).copied()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::scenario;

    fn setup(name: &str) -> (Scenario, SimWorld, Team) {
        let (scenario, _) = scenario::load(name).unwrap();
        let world = SimWorld::generate(&scenario, 2);
        let team = Team::new(&scenario, &world);
        (scenario, world, team)
    }

    // Recognitions respect range and walls, carry ledger-exact qualities, and are sorted.
    #[test]
    fn recognitions_respect_range_walls_and_fixed_point() {
        let (scenario, world, team) = setup("walls");
        let view = observe(&scenario, &world, &team, |_| {}, 2, 0);
        for (robot, row) in team.robots.iter().zip(&view.truth) {
            let range = team.types[robot.kind].range;
            assert!(row.windows(2).all(|w| w[0].landmark < w[1].landmark));
            for r in row {
                let (landmark, quality) = (r.landmark.0, r.q());
                let at = world.landmarks[landmark as usize];
                assert!(distance(robot.position, at) <= range + 1e-9);
                assert!(navchain_core::line_of_sight(
                    robot.position,
                    at,
                    &world.walls
                ));
                assert!(quality > 0.0 && quality <= 1.0);
                assert_eq!(r.quality, quantize(quality));
            }
        }
    }

    // With recognition probability 0 nothing is seen; with 1, everything visible is.
    #[test]
    fn recognition_probability_misses() {
        let (mut scenario, world, _) = setup("paper");
        for kind in &mut scenario.robot_types {
            kind.recognition_probability = 0.0;
        }
        let team_none = Team::new(&scenario, &world);
        let none = observe(&scenario, &world, &team_none, |_| {}, 2, 0);
        assert!(none.truth.iter().all(Vec::is_empty));
        for kind in &mut scenario.robot_types {
            kind.recognition_probability = 1.0;
            kind.quality.min = 0.5;
        }
        let team = Team::new(&scenario, &world);
        let all = observe(&scenario, &world, &team, |_| {}, 2, 0);
        let visible =
            Recognitions::by_ranges(&team.positions(), &team.ranges(), &world.landmarks, &[]);
        for (i, row) in all.truth.iter().enumerate() {
            assert_eq!(row.len(), visible.row(i).len());
        }
    }

    // A liar claims exactly its fakes on top of what it sees; honest claims equal the truth.
    #[test]
    fn liar_claims_fakes() {
        let (mut scenario, world, _) = setup("paper");
        scenario.byzantine.push(scenario::ByzantineConfig {
            fake_landmarks: 3,
            ..scenario::ByzantineConfig::new(1, Behaviour::Liar)
        });
        let team = Team::new(&scenario, &world);
        let view = observe(&scenario, &world, &team, |_| {}, 2, 0);
        assert_eq!(view.claimed[1].len(), view.truth[1].len() + 3);
        assert_eq!(
            common(&view.claimed[1], &view.truth[1]).len(),
            view.truth[1].len()
        );
        assert_eq!(view.claimed[0], view.truth[0]);
    }

    // The same seed gives the same view; another seed a different one.
    #[test]
    fn observe_is_seeded() {
        let (scenario, world, team) = setup("paper");
        let a = observe(&scenario, &world, &team, |_| {}, 9, 3);
        let b = observe(&scenario, &world, &team, |_| {}, 9, 3);
        let c = observe(&scenario, &world, &team, |_| {}, 10, 3);
        assert_eq!(a.truth, b.truth);
        assert_ne!(a.truth, c.truth);
    }
}
