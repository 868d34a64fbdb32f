//! navchain-core: the domain types and the scoring equations of the paper, with no I/O
//! beyond reading a world file.
//!
//! # API
//! - [`ids`]: [`RobotId`], [`LandmarkId`] (0-based, file order), [`Hash`] (blake3-256).
//! - [`fixed`]: [`Quality`] (1/10000 units) and [`Stake`] (micro-units), the fixed-point
//!   numbers that are hashed, signed and scored alike on every robot.
//! - [`geometry`]: [`Point`], [`Wall`] (keeps the peer's `m`, `c`), [`line_of_sight`],
//!   [`distance`].
//! - [`recognition`]: [`Recognition`] (a landmark and its quality, the one recognition type
//!   of every crate) and [`Recognitions`], the matrix `Q` as sorted rows of recognitions with
//!   quality in (0, 1]; built validated by [`Recognitions::new`], or by
//!   distance and walls by [`Recognitions::by_range`] (grid + rayon, 10,000 x 100,000 in
//!   well under a second).
//! - [`world`]: [`World`] with the navchain extensions (range, stakes, recognitions,
//!   distinctiveness, alpha) and [`World::recognitions`] / [`World::alpha`].
//! - [`worldfile`]: [`parse_world`], [`read_world`], [`write_world`] for the peer's JSON.
//! - [`scoring`]: eq. (1) [`stake_weight`]; [`Alpha`]; [`ScoreInput`] (validated once);
//!   [`scoring::reference`] (literal O(m n^2) loops of eqs. 2 and 3); [`scoring::fast::score`]
//!   with [`Outputs`] -> [`Scores`]; [`scoring::fast::shared_pairs`] (sparse edge list of
//!   the common-landmark graph with C per pair); [`scoring::incremental::IncrementalScorer`];
//!   [`scoring::exact::PairSums`] (`Q D Q^T` in exact integers, the pair matrices' kernel).
//! - [`toml_text`]: the dotted key and line at a byte offset of a TOML text, for config errors.
//! - [`CoreError`]: every error, with the field and value at fault.
//!
//! # Determinism
//! All results are bit-identical whatever the number of threads: work is parallel only over
//! independent rows (robots) or landmarks, and every floating-point sum is taken by one thread
//! in a fixed order; no `mul_add`. [`scoring::fast::score`] is what the ledger uses for leader
//! election on every node. The incremental scorer sums in exact fixed point, so its result does
//! not even depend on the order of updates.
//!
//! # Example
//! ```
//! use navchain_core::{Outputs, ScoreInput, World, Point, scoring::fast};
//! let world = World::new(
//!     vec![Point::new(0.0, 0.0), Point::new(10.0, 0.0)],
//!     vec![Point::new(5.0, 0.0)],
//!     vec![],
//! );
//! let (q, alpha) = (world.recognitions(), world.alpha());
//! let input = ScoreInput::new(&world.stakes, &world.distinctiveness, &q, &alpha).unwrap();
//! let scores = fast::score(&input, Outputs::NAVIGABILITY);
//! // Both see the one landmark: N = W * 1 = 0.5 each.
//! assert_eq!(scores.navigability, vec![0.5, 0.5]);
//! ```

#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub mod error;
pub mod fixed;
pub mod geometry;
pub mod ids;
pub mod recognition;
pub mod scoring;
pub mod toml_text;
pub mod world;
pub mod worldfile;

pub use error::{CoreError, Result};
pub use fixed::{QUALITY_ONE, Quality, STAKE_UNIT, Stake};
pub use geometry::{Point, Wall, distance, line_of_sight};
pub use ids::{HASH_LEN, Hash, LandmarkId, RobotId};
pub use recognition::{Recognition, Recognitions};
pub use scoring::incremental::IncrementalScorer;
pub use scoring::{Alpha, Outputs, ScoreInput, Scores, stake_weight};
pub use world::{DEFAULT_RANGE, World};
pub use worldfile::{parse_world, read_world, write_world};
