//! The simulator's side of the Foxglove scene (crates/foxglove): what a run knows, as a
//! [`Scene`] takes it. Everything else is navchain-foxglove's.

use std::collections::BTreeSet;

use navchain_core::Point;

pub use navchain_foxglove::scene::*;

use crate::run::SharedPair;
use crate::team::Team;
use crate::world::SimWorld;

/// The scene of a run: every landmark, and each robot's type.
pub fn scene_of(world: &SimWorld, team: &Team, base_ns: u64, tick_ns: u64) -> Scene {
    let kinds = team
        .robots
        .iter()
        .map(|r| {
            let name = team.types.get(r.kind).map_or("", |k| k.name.as_str());
            (r.kind, name.to_string())
        })
        .collect();
    let setup = SceneSetup {
        landmarks: world.landmarks.iter().copied().map(Some).collect(),
        kinds,
        size: (world.width.max(world.height) / 60.0).max(0.5),
    };
    Scene::new(setup, base_ns, tick_ns)
}

/// The run's walls and bounds.
pub fn outline_of(world: &SimWorld) -> Outline {
    Outline {
        walls: world.walls.iter().map(|w| (w.a, w.b)).collect(),
        bounds: Some((world.width, world.height)),
    }
}

/// Every position known (a simulator knows them all).
pub fn known(positions: &[Point]) -> Vec<Option<Point>> {
    positions.iter().copied().map(Some).collect()
}

/// The (robot, landmark) pairs of landmarks shared with a teammate.
pub fn shared_of(pairs: &[SharedPair]) -> BTreeSet<(u32, u32)> {
    let mut shared = BTreeSet::new();
    for pair in pairs {
        for &l in &pair.landmarks {
            shared.insert((pair.a, l));
            shared.insert((pair.b, l));
        }
    }
    shared
}
