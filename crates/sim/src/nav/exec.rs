//! Executing a route by visual homing, against the ground truth (pure: positions, what each
//! robot really recognizes, a random source for blocked landmarks).
//!
//! The navigator starts at its own position and takes the route's hops in order. Hop `i`
//! (`i < k`) homes to landmark `l_i`, the landmark it shares with helper `r_{i+1}`; the last hop
//! homes to the goal `l_k`, which `r_k` said it sees. Homing moves straight toward the landmark
//! and stops at the homing radius (1 unit by default), so the next hop starts there.
//!
//! A hop's landmark can fail in two ways:
//! - **absent**: a robot of the hop claimed it but does not really recognize it (a liar's
//!   claim). The claimant named is the helper `r_{i+1}` when it does not see the landmark (the
//!   navigator homes toward its view), else `r_i` (the previous helper, whose view brought the
//!   navigator here); at the last hop it is `r_k`. The navigator never blames itself: its own
//!   recognitions are the truth.
//! - **blocked**: the landmark is there, but homing to it fails with the block probability
//!   (an obstacle, the peer simulator's block probability). No one lied, so no one is named.
//!
//! A plain route has one landmark per hop: either failure ends the route. A robust route tries
//! the hop's other common landmarks, best first, before it gives up. A landmark is checked when
//! the navigator sets out for it, so a failed attempt costs no distance: the distance is that of
//! the legs actually homed.

use navchain_core::{Point, distance};
use navchain_plan::Chain;
use rand::Rng;

use navchain_core::Recognition;

/// Default homing radius, in world units.
pub const HOMING_RADIUS: f64 = 1.0;

/// How execution behaves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExecConfig {
    /// Homing stops this close to the landmark.
    pub homing_radius: f64,
    /// Chance that homing to a landmark that is there fails anyway.
    pub block_probability: f64,
}

impl Default for ExecConfig {
    fn default() -> Self {
        ExecConfig {
            homing_radius: HOMING_RADIUS,
            block_probability: 0.0,
        }
    }
}

/// The landmark claim found false: `claimant` said it sees `landmark`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Contradiction {
    pub claimant: u32,
    pub landmark: u32,
}

/// How a route ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExecResult {
    Reached,
    /// Failed at hop `hop` (`hop == k` is the final hop to the goal), naming the first false
    /// claim met at that hop, if any.
    Failed {
        hop: usize,
        contradicted: Option<Contradiction>,
    },
}

/// What happened on the way.
#[derive(Clone, Debug, PartialEq)]
pub struct Execution {
    pub result: ExecResult,
    /// Length of the legs homed.
    pub distance: f64,
    /// The points the navigator homed to, in order (where each leg ended).
    pub path: Vec<Point>,
    /// The landmark actually homed to at each completed hop (`l_i`, or a robust alternative).
    pub used: Vec<u32>,
    /// Landmarks tried that were absent or blocked.
    pub absent: u32,
    /// Every false claim met, in the order met (the one that ended a failed route too): what
    /// the `NavOutcome` reports.
    pub false_claims: Vec<Contradiction>,
    pub blocked: u32,
}

impl Execution {
    pub fn reached(&self) -> bool {
        self.result == ExecResult::Reached
    }
}

/// Whether `robot` really recognizes `landmark` (`truth` rows sorted by landmark).
pub fn truly_sees(truth: &[Vec<Recognition>], robot: u32, landmark: u32) -> bool {
    truth.get(robot as usize).is_some_and(|row| {
        row.binary_search_by_key(&landmark, |r| r.landmark.0)
            .is_ok()
    })
}

/// Where homing from `from` toward `target` stops: `radius` short of it (or where it is, when
/// already that close).
pub fn homing_stop(from: Point, target: Point, radius: f64) -> Point {
    let d = distance(from, target);
    if d <= radius || d == 0.0 {
        return from;
    }
    let t = (d - radius) / d;
    Point::new(
        from.x + (target.x - from.x) * t,
        from.y + (target.y - from.y) * t,
    )
}

/// Executes `chain` from `start` (see the module docs).
pub fn execute(
    chain: &Chain,
    truth: &[Vec<Recognition>],
    landmarks: &[Point],
    start: Point,
    config: ExecConfig,
    rng: &mut impl Rng,
) -> Execution {
    let mut exec = Execution {
        result: ExecResult::Reached,
        distance: 0.0,
        path: Vec::with_capacity(chain.landmarks.len()),
        used: Vec::with_capacity(chain.landmarks.len()),
        absent: 0,
        blocked: 0,
        false_claims: Vec::new(),
    };
    let k = chain.hops();
    let mut here = start;
    for hop in 0..=k {
        let current = chain.robots.get(hop).map(|r| r.0);
        let next = chain.robots.get(hop + 1).map(|r| r.0);
        let mut contradicted = None;
        let mut done = false;
        for landmark in chain.candidates(hop) {
            let l = landmark.0;
            if let Some(claimant) = false_claimant(truth, hop, current, next, l) {
                exec.absent += 1;
                let claim = Contradiction {
                    claimant,
                    landmark: l,
                };
                contradicted.get_or_insert(claim);
                if !exec.false_claims.contains(&claim) {
                    exec.false_claims.push(claim);
                }
                continue;
            }
            // Drawn only for landmarks that are there, so a liar does not shift the draws.
            if config.block_probability > 0.0 && rng.gen_bool(config.block_probability.min(1.0)) {
                exec.blocked += 1;
                continue;
            }
            let Some(&target) = landmarks.get(l as usize) else {
                continue;
            };
            let stop = homing_stop(here, target, config.homing_radius);
            exec.distance += distance(here, stop);
            exec.path.push(stop);
            exec.used.push(l);
            here = stop;
            done = true;
            break;
        }
        if !done {
            exec.result = ExecResult::Failed { hop, contradicted };
            return exec;
        }
    }
    exec
}

/// The robot whose claim of `landmark` is false at this hop, if any. `current` is `r_hop`,
/// `next` is `r_{hop+1}` (None at the final hop). The navigator (hop 0's `current`) is trusted.
fn false_claimant(
    truth: &[Vec<Recognition>],
    hop: usize,
    current: Option<u32>,
    next: Option<u32>,
    landmark: u32,
) -> Option<u32> {
    if let Some(n) = next
        && !truly_sees(truth, n, landmark)
    {
        return Some(n);
    }
    match current {
        Some(c) if hop > 0 && !truly_sees(truth, c, landmark) => Some(c),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use navchain_core::{LandmarkId, RobotId};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn chain(robots: &[u32], landmarks: &[u32], hops: Option<Vec<Vec<u32>>>) -> Chain {
        Chain {
            robots: robots.iter().map(|&r| RobotId(r)).collect(),
            landmarks: landmarks.iter().map(|&l| LandmarkId(l)).collect(),
            hop_landmarks: hops
                .unwrap_or_default()
                .into_iter()
                .map(|h| h.into_iter().map(LandmarkId).collect())
                .collect(),
        }
    }

    // Truth rows, which `truly_sees` binary-searches: they must be sorted by landmark.
    fn rows(list: &[&[u32]]) -> Vec<Vec<Recognition>> {
        assert!(
            list.iter().all(|r| r.is_sorted()),
            "truth rows must be sorted"
        );
        list.iter()
            .map(|r| {
                r.iter()
                    .map(|&l| {
                        Recognition::new(navchain_core::LandmarkId(l), navchain_core::Quality::ONE)
                    })
                    .collect()
            })
            .collect()
    }

    fn points(n: usize) -> Vec<Point> {
        (0..n).map(|i| Point::new(10.0 * i as f64, 0.0)).collect()
    }

    // An honest route is homed leg by leg, each leg stopping at the homing radius.
    #[test]
    fn honest_route_is_reached() {
        let truth = rows(&[&[0], &[0, 1], &[1, 2]]);
        let c = chain(&[0, 1, 2], &[0, 1, 2], None);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let e = execute(
            &c,
            &truth,
            &points(3),
            Point::new(-10.0, 0.0),
            ExecConfig::default(),
            &mut rng,
        );
        assert!(e.reached());
        assert_eq!(e.used, vec![0, 1, 2]);
        // -10 -> -1, -1 -> 9, 9 -> 19.
        assert!((e.distance - 29.0).abs() < 1e-9, "{}", e.distance);
        assert_eq!(e.path.last().copied(), Some(Point::new(19.0, 0.0)));
    }

    // A liar's false claim fails a plain route at its hop and names the liar.
    #[test]
    fn liar_claim_is_contradicted() {
        // Robot 1 claims landmark 0 but does not see it.
        let truth = rows(&[&[0], &[1], &[1, 2]]);
        let c = chain(&[0, 1, 2], &[0, 1, 2], None);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let e = execute(
            &c,
            &truth,
            &points(3),
            Point::new(0.0, 0.0),
            ExecConfig::default(),
            &mut rng,
        );
        assert_eq!(
            e.result,
            ExecResult::Failed {
                hop: 0,
                contradicted: Some(Contradiction {
                    claimant: 1,
                    landmark: 0
                })
            }
        );
        // A last robot that does not see the goal is named at the final hop.
        let truth = rows(&[&[0], &[0, 1], &[1]]);
        let e = execute(
            &c,
            &truth,
            &points(3),
            Point::new(0.0, 0.0),
            ExecConfig::default(),
            &mut rng,
        );
        assert_eq!(
            e.result,
            ExecResult::Failed {
                hop: 2,
                contradicted: Some(Contradiction {
                    claimant: 2,
                    landmark: 2
                })
            }
        );
    }

    // A blocked landmark fails a plain route without blaming anyone, and a robust route
    // recovers through the hop's other common landmark.
    #[test]
    fn robust_route_recovers_from_a_blocked_landmark() {
        let truth = rows(&[&[0, 3], &[0, 1, 3], &[1, 2]]);
        let plain = chain(&[0, 1, 2], &[0, 1, 2], None);
        let robust = chain(
            &[0, 1, 2],
            &[0, 1, 2],
            Some(vec![vec![0, 3], vec![1], vec![2]]),
        );
        let lm = points(4);
        // Block probability 1 for the first attempt only: find a seed whose first draw blocks
        // and whose following draws do not, at p = 0.5.
        let config = ExecConfig {
            homing_radius: 1.0,
            block_probability: 0.5,
        };
        let seed = (0..1000)
            .find(|&s| {
                let mut r = ChaCha8Rng::seed_from_u64(s);
                r.gen_bool(0.5) && !r.gen_bool(0.5) && !r.gen_bool(0.5) && !r.gen_bool(0.5)
            })
            .unwrap();
        let e = execute(
            &plain,
            &truth,
            &lm,
            Point::new(0.0, 5.0),
            config,
            &mut ChaCha8Rng::seed_from_u64(seed),
        );
        assert_eq!(
            e.result,
            ExecResult::Failed {
                hop: 0,
                contradicted: None
            }
        );
        assert_eq!(e.blocked, 1);
        let e = execute(
            &robust,
            &truth,
            &lm,
            Point::new(0.0, 5.0),
            config,
            &mut ChaCha8Rng::seed_from_u64(seed),
        );
        assert!(e.reached(), "{:?}", e.result);
        assert_eq!(e.used, vec![3, 1, 2]);
        assert_eq!(e.blocked, 1);
    }

    // Homing stops short of the landmark by the radius, or stays when already inside it.
    #[test]
    fn homing_stops_at_the_radius() {
        let stop = homing_stop(Point::new(0.0, 0.0), Point::new(3.0, 4.0), 1.0);
        assert!((distance(stop, Point::new(3.0, 4.0)) - 1.0).abs() < 1e-12);
        assert_eq!(
            homing_stop(Point::new(0.0, 0.0), Point::new(0.5, 0.0), 1.0),
            Point::new(0.0, 0.0)
        );
    }
}
