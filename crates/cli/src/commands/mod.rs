pub mod bench;
pub mod check;
pub mod experiment;
pub mod explorer;
pub mod genesis;
pub mod inspect;
pub mod keygen;
pub mod node;
pub mod plan;
pub mod score;
pub mod sim;
pub mod sim_live;
pub mod testnet;

use crate::CliError;

/// Most robots of a world file `score --format table` and `plan` take: their work grows with
/// the robot pairs (10^8 here, seconds), so a small file of many robots cannot cost hours.
pub const WORLD_ROBOTS_MAX: usize = 10_000;
/// Most robots `score --format json` takes: it prints two n x n matrices (2 x 16.7 million
/// numbers here, about 300 MB of text).
pub const MATRIX_ROBOTS_MAX: usize = 4_096;

/// Refuses a world of more than `max` robots for `what`, naming the file.
pub fn check_world_robots(
    world: &navchain_core::World,
    name: &str,
    max: usize,
    what: &str,
) -> Result<(), CliError> {
    let robots = world.robots.len();
    if robots > max {
        return Err(CliError::input(format!(
            "{name}: {robots} robots; {what} takes at most {max} (its work grows with the robot pairs)"
        )));
    }
    Ok(())
}
