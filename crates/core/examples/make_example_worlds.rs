//! Writes the example worlds shipped in `examples/` (repository root), from fixed seeds, so
//! they can be regenerated and checked: `cargo run -p navchain-core --example make_example_worlds`.
//!
//! - `paper-world.json`: the paper's preliminary experiment, 10 robots and 20 landmarks placed
//!   uniformly in 200 x 200, with four walls, recognition by range 50. Peer format only.
//! - `ledger-world.json`: the same team with every navchain extension: unequal stakes,
//!   explicit recognitions with match qualities in [0.5, 1], landmark distinctiveness and an
//!   alpha matrix on the paper's ten levels (`min(count, 10) / 10`).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use navchain_core::{Point, Recognition, Recognitions, Wall, World, write_world};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Rounds to `digits` decimals so the files stay readable.
fn round(x: f64, digits: i32) -> f64 {
    let f = 10f64.powi(digits);
    (x * f).round() / f
}

fn paper_world(rng: &mut ChaCha8Rng) -> World {
    let mut point = || {
        Point::new(
            round(rng.gen_range(0.0..200.0), 1),
            round(rng.gen_range(0.0..200.0), 1),
        )
    };
    let robots = (0..10).map(|_| point()).collect();
    let landmarks = (0..20).map(|_| point()).collect();
    // Two long walls and two short ones, away from the border.
    let walls = [
        (60.0, 40.0, 60.0, 120.0),
        (100.0, 150.0, 170.0, 150.0),
        (130.0, 30.0, 160.0, 60.0),
        (20.0, 170.0, 50.0, 140.0),
    ]
    .into_iter()
    .map(|(x1, y1, x2, y2)| Wall::new(Point::new(x1, y1), Point::new(x2, y2)))
    .collect();
    World::new(robots, landmarks, walls)
}

fn ledger_world(base: &World, rng: &mut ChaCha8Rng) -> World {
    let mut world = base.clone();
    let n = world.robots.len();
    let by_range = world.recognitions();
    let rows = by_range
        .rows()
        .iter()
        .map(|row| {
            row.iter()
                .map(|r| {
                    let q = round(rng.gen_range(0.5..=1.0), 2);
                    Recognition::from_f64(r.landmark, q).unwrap_or(*r)
                })
                .collect()
        })
        .collect();
    world.recognitions = Some(Recognitions::new(n, world.landmarks.len(), rows).unwrap());
    world.stakes = (0..n).map(|_| round(rng.gen_range(1.0..10.0), 1)).collect();
    world.distinctiveness = (0..world.landmarks.len())
        .map(|_| round(rng.gen_range(0.3..=1.0), 2))
        .collect();
    world.alpha = Some(
        (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        if i == j {
                            0.0
                        } else {
                            f64::from(rng.gen_range(0u32..=14).min(10)) / 10.0
                        }
                    })
                    .collect()
            })
            .collect(),
    );
    world
}

fn main() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let paper = paper_world(&mut rng);
    let ledger = ledger_world(&paper, &mut rng);
    for (name, world) in [("paper-world.json", &paper), ("ledger-world.json", &ledger)] {
        world.validate().unwrap();
        let path = dir.join(name);
        std::fs::write(&path, write_world(world)).unwrap();
        println!("wrote {}", path.display());
    }
}
