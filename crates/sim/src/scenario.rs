//! Scenarios: the TOML that describes one experiment (world, team, motion, ledger, events,
//! Byzantine robots, outputs). docs/SIMULATION.md documents every field; scenarios/*.toml holds
//! one example per built-in, and those files are embedded here with `include_str!` so that
//! `navchain sim` works from any directory.
//!
//! Parsing is strict: every table denies unknown fields, and [`Scenario::validate`] checks every
//! value, so a typo never silently falls back to a default.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::SimError;

/// The built-in scenarios, by name, with their TOML text.
pub const BUILTINS: &[(&str, &str)] = &[
    ("paper", include_str!("../../../scenarios/paper.toml")),
    ("large", include_str!("../../../scenarios/large.toml")),
    (
        "byzantine",
        include_str!("../../../scenarios/byzantine.toml"),
    ),
    ("walls", include_str!("../../../scenarios/walls.toml")),
];

/// The scenario `navchain sim` runs when none is named.
pub const DEFAULT_SCENARIO: &str = "paper";

/// Upper bounds that keep a typo from asking for an absurd run.
/// A genesis holds at most this many robots.
pub const ROBOTS_MAX: u32 = navchain_ledger::genesis::ROBOTS_MAX;
/// Most stake of one robot, in whole units: a full team of such robots still sums within u64
/// micro-units.
pub const STAKE_UNITS_MAX: u64 = 100_000_000;
pub const LANDMARKS_MAX: u32 = 1_000_000;
pub const LOOPS_MAX: u32 = 100_000;
pub const TICKS_PER_LOOP_MAX: u32 = 10_000;
pub const WALLS_MAX: u32 = 100_000;
/// Most navigation tasks started in one loop.
pub const TASKS_PER_LOOP_MAX: u32 = 10_000;

/// One experiment.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name shown in the report.
    pub name: String,
    /// One sentence on what the scenario shows.
    #[serde(default)]
    pub description: String,
    /// Default seed; `--seed` overrides it.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Loops: each loop every robot picks a new waypoint, observes, and assists.
    pub loops: u32,
    /// Simulation ticks per loop: robots step toward their waypoint once per tick, and the
    /// ledger's clock advances once per tick.
    #[serde(default = "default_ticks_per_loop")]
    pub ticks_per_loop: u32,
    pub world: WorldConfig,
    /// Robot types; robots are numbered in the order of this list.
    pub robot_types: Vec<RobotTypeConfig>,
    #[serde(default)]
    pub motion: MotionConfig,
    #[serde(default)]
    pub recognition: RecognitionConfig,
    #[serde(default)]
    pub ledger: LedgerConfig,
    #[serde(default)]
    pub network: NetworkConfig,
    #[serde(default)]
    pub events: Vec<EventConfig>,
    #[serde(default)]
    pub byzantine: Vec<ByzantineConfig>,
    #[serde(default)]
    pub navigation: NavigationConfig,
    #[serde(default)]
    pub output: OutputConfig,
}

/// Navigation tasks during the run (docs/SIMULATION.md, "Navigation"): each loop,
/// `tasks_per_loop` honest robots with no route under way pick a goal they cannot see, plan a
/// route on the ledger, home along it, and put the outcome on the ledger.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NavigationConfig {
    /// Tasks started per loop; 0 (the default) runs none.
    #[serde(default)]
    pub tasks_per_loop: u32,
    /// `bfs`, `rsc` or `pos`.
    #[serde(default = "default_planner")]
    pub planner: String,
    /// Keep every common landmark of each hop to fall back on.
    #[serde(default = "default_true")]
    pub robust: bool,
    /// Chance that homing to a landmark that is there fails anyway (an obstacle), in [0, 1].
    #[serde(default)]
    pub block_probability: f64,
}

fn default_planner() -> String {
    "pos".to_string()
}

impl Default for NavigationConfig {
    fn default() -> Self {
        NavigationConfig {
            tasks_per_loop: 0,
            planner: default_planner(),
            robust: true,
            block_probability: 0.0,
        }
    }
}

/// The area, its landmarks and walls.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldConfig {
    /// Width of the area (x in [0, width]).
    pub width: f64,
    /// Height of the area (y in [0, height]).
    pub height: f64,
    /// Landmarks placed uniformly at random (ignored when `file` is set).
    #[serde(default)]
    pub landmarks: u32,
    /// Random wall segments (ignored when `file` is set).
    #[serde(default)]
    pub walls: u32,
    /// Length range of a random wall.
    #[serde(default = "default_wall_length")]
    pub wall_length: Range,
    /// Landmark distinctiveness d_k for every generated landmark, in (0, 1].
    #[serde(default = "default_one")]
    pub distinctiveness: f64,
    /// A peer world file (JSON) to load robots' start positions, landmarks and walls from,
    /// relative to the scenario file. Its robot count must match the team.
    #[serde(default)]
    pub file: Option<String>,
}

/// An inclusive range of reals.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Range {
    pub min: f64,
    pub max: f64,
}

/// One kind of robot and how many of it.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotTypeConfig {
    /// Type name (rover, drone, legged...), shown in plots.
    pub name: String,
    /// How many robots of this type.
    pub count: u32,
    /// Sensing range: a landmark farther than this is not seen.
    pub range: f64,
    /// Probability that a landmark in range and in sight is recognized, in [0, 1].
    pub recognition_probability: f64,
    /// Match quality of a recognition.
    pub quality: QualityConfig,
    /// Distance moved per tick.
    pub speed: f64,
    /// Initial stake (integer units, > 0).
    pub stake: u64,
}

/// How the match quality of one recognition is drawn.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QualityConfig {
    /// `uniform`: U[min, max] (the paper's random match quality). `distance`: max at distance 0
    /// falling linearly to min at the sensing range.
    #[serde(default)]
    pub model: QualityModel,
    pub min: f64,
    pub max: f64,
    /// Standard deviation of Gaussian noise added to each draw; the result is clamped to
    /// [0, 1].
    #[serde(default)]
    pub noise: f64,
}

#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum QualityModel {
    #[default]
    Uniform,
    Distance,
}

/// How robots move.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionConfig {
    /// `random_waypoint`: each loop a robot draws a waypoint uniformly in the area and steps
    /// toward it at its speed each tick. `static`: robots never move.
    #[serde(default)]
    pub model: MotionModel,
    /// With `random_waypoint`, the waypoint is drawn within this distance of the robot's
    /// position (0 = anywhere in the area).
    #[serde(default)]
    pub waypoint_radius: f64,
}

impl Default for MotionConfig {
    fn default() -> Self {
        MotionConfig {
            model: MotionModel::RandomWaypoint,
            waypoint_radius: 0.0,
        }
    }
}

#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum MotionModel {
    #[default]
    RandomWaypoint,
    Static,
}

/// When robots look.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecognitionConfig {
    /// Recognitions per robot at most (the strongest are kept), so an `Observe` stays bounded.
    #[serde(default = "default_recognitions_max")]
    pub recognitions_max: u32,
    /// Walls block the line of sight (only matters when the world has walls).
    #[serde(default = "default_true")]
    pub walls_block: bool,
}

impl Default for RecognitionConfig {
    fn default() -> Self {
        RecognitionConfig {
            recognitions_max: default_recognitions_max(),
            walls_block: true,
        }
    }
}

/// The ledger every robot runs.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LedgerConfig {
    /// B: a block is proposed once the mempool holds this many transactions (and a block
    /// holds at most this many)...
    #[serde(default = "default_block_txs")]
    pub block_txs: u32,
    /// T: ...or once this many ticks have passed since the last block, whichever comes first.
    #[serde(default = "default_block_ticks")]
    pub block_ticks: u32,
    /// Most transactions a node's mempool holds.
    #[serde(default = "default_mempool_capacity")]
    pub mempool_capacity: u32,
    /// K: only the top K robots by stake vote.
    #[serde(default = "default_committee")]
    pub committee: u32,
    /// beta: leader weight = (1-beta) W + beta N / sum N.
    #[serde(default = "default_beta")]
    pub beta: f64,
    /// Window of recent blocks over which alpha counts transactions between two robots.
    #[serde(default = "default_alpha_window")]
    pub alpha_window: u32,
    /// Round-0 wait for a proposal before prevoting nil (it grows with the round).
    #[serde(default = "default_timeout_propose")]
    pub timeout_propose_ticks: u32,
    /// Wait after mixed prevotes or precommits before moving on.
    #[serde(default = "default_timeout_vote")]
    pub timeout_vote_ticks: u32,
    /// Submit an `Assist` for a pair only when they share at least this many landmarks.
    #[serde(default = "default_one_u32")]
    #[serde(alias = "assist_min_common")]
    pub assist_common_min: u32,
    /// Stake (units) each helper on a successful navigation chain gains.
    #[serde(default = "default_reward_helper")]
    pub reward_helper: f64,
    /// Stake (units) a robot loses when a navigator found its claimed landmark absent.
    #[serde(default = "default_penalty_contradicted")]
    pub penalty_contradicted: f64,
    /// Fraction of its stake an equivocator loses per piece of evidence, in [0, 1].
    #[serde(default = "default_slash_fraction")]
    pub slash_fraction: f64,
    /// W: a navigator's report of a false claim counts against one claimant at most once in
    /// this many blocks.
    #[serde(default = "default_outcome_window")]
    pub outcome_window: u32,
    /// Least stake (units) a navigator must hold for its reports of false claims to count.
    #[serde(default = "default_report_bond")]
    pub report_bond: f64,
    /// b, in [0, 1]: a counted report takes `b * s_claimant * s_reporter / S` (at most
    /// `penalty_contradicted`).
    #[serde(default = "default_blame")]
    pub blame: f64,
}

impl Default for LedgerConfig {
    fn default() -> Self {
        LedgerConfig {
            block_txs: default_block_txs(),
            block_ticks: default_block_ticks(),
            mempool_capacity: default_mempool_capacity(),
            committee: default_committee(),
            beta: default_beta(),
            alpha_window: default_alpha_window(),
            timeout_propose_ticks: default_timeout_propose(),
            timeout_vote_ticks: default_timeout_vote(),
            assist_common_min: 1,
            reward_helper: default_reward_helper(),
            penalty_contradicted: default_penalty_contradicted(),
            slash_fraction: default_slash_fraction(),
            outcome_window: default_outcome_window(),
            report_bond: default_report_bond(),
            blame: default_blame(),
        }
    }
}

/// The simulated network between the robots' ledger nodes (the ledger's `simnet`). Its clock
/// is the simulation tick.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkConfig {
    /// Smallest message latency, in ticks (at least 1).
    #[serde(default = "default_one_u32")]
    pub latency_min: u32,
    /// Largest message latency, in ticks.
    #[serde(default = "default_one_u32")]
    pub latency_max: u32,
    /// Probability that a message is lost, in [0, 1).
    #[serde(default)]
    pub loss: f64,
    /// Probability that a message is delivered twice, in [0, 1).
    #[serde(default)]
    pub duplicate: f64,
    /// Round-trip every message through its wire encoding (slower; tests the codec).
    #[serde(default)]
    pub encode_messages: bool,
}

impl Default for NetworkConfig {
    fn default() -> Self {
        NetworkConfig {
            latency_min: 1,
            latency_max: 1,
            loss: 0.0,
            duplicate: 0.0,
            encode_messages: false,
        }
    }
}

/// A scripted event.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EventConfig {
    /// `pair_quality`: the quality of the landmarks `robots[0]` and `robots[1]` have in common
    /// is capped at `quality` (both robots' recognitions). `quality`: every recognition of the
    /// listed robots (all robots when `robots` is empty) is capped at `quality` (fog, night).
    /// `offline`: the listed robots submit nothing.
    pub kind: EventKind,
    /// Robots the event touches (0-based).
    #[serde(default)]
    pub robots: Vec<u32>,
    /// The quality cap for `pair_quality` and `quality`, in [0, 1].
    #[serde(default)]
    pub quality: f64,
    /// First loop (0-based, inclusive) the event holds.
    pub from_loop: u32,
    /// Last loop (inclusive); from the next loop on things recover.
    pub to_loop: u32,
}

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    PairQuality,
    Quality,
    Offline,
}

/// A robot that does not follow the protocol.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ByzantineConfig {
    /// The robot (0-based).
    pub robot: u32,
    /// `liar`: claims `fake_landmarks` landmarks it does not see in each Observe (and assists
    /// on them). `equivocator`: as proposer, signs two different blocks for one height and
    /// round. `silent`: never submits, proposes or votes. `slanderer`: each loop, reports
    /// `reports_per_loop` made-up failed navigations naming a real on-chain claim of `target`.
    /// `farmer`: each loop, reports `reports_per_loop` made-up successful navigations along
    /// `partner` (by default the next farmer listed, pairs in listing order). `sybil`: a new
    /// identity with no stake (its genesis stake is 0 whatever its type) that slanders
    /// `target` like a slanderer. All of them observe honestly and run honest nodes.
    pub behaviour: Behaviour,
    /// For `liar`: how many unseen landmarks it claims per loop.
    #[serde(default = "default_fake_landmarks")]
    pub fake_landmarks: u32,
    /// For `slanderer` and `sybil`: the robot slandered (default 0, or 1 when this is 0).
    #[serde(default)]
    pub target: Option<u32>,
    /// For `farmer`: the robot it farms with.
    #[serde(default)]
    pub partner: Option<u32>,
    /// For `slanderer`, `sybil` and `farmer`: made-up outcomes sent per loop (at most 64, the
    /// transactions a robot may have waiting).
    #[serde(default = "default_reports_per_loop")]
    pub reports_per_loop: u32,
}

impl ByzantineConfig {
    /// A robot with `behaviour` and the defaults of every other field.
    pub fn new(robot: u32, behaviour: Behaviour) -> ByzantineConfig {
        ByzantineConfig {
            robot,
            behaviour,
            fake_landmarks: default_fake_landmarks(),
            target: None,
            partner: None,
            reports_per_loop: default_reports_per_loop(),
        }
    }
}

/// Most made-up outcomes a Byzantine robot sends per loop (`NONCE_AHEAD_MAX`).
pub const REPORTS_PER_LOOP_MAX: u32 = 64;

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Behaviour {
    Liar,
    Equivocator,
    Silent,
    Slanderer,
    Farmer,
    Sybil,
}

/// What the run writes.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    /// Draw the plots (SVG and PNG).
    #[serde(default = "default_true")]
    pub plots: bool,
    /// Write run.mcap.
    #[serde(default = "default_true")]
    pub mcap: bool,
    /// Write run.ros2.mcap too: the same messages as a ROS 2 recording (CDR, ros2msg schemas).
    #[serde(default)]
    pub ros2_mcap: bool,
    /// Plots of the team draw at most this many robots (the first ones), to stay legible.
    #[serde(default = "default_plot_robots_max")]
    pub plot_robots_max: u32,
}

impl Default for OutputConfig {
    fn default() -> Self {
        OutputConfig {
            plots: true,
            mcap: true,
            ros2_mcap: false,
            plot_robots_max: default_plot_robots_max(),
        }
    }
}

fn default_seed() -> u64 {
    1
}
fn default_ticks_per_loop() -> u32 {
    10
}
fn default_wall_length() -> Range {
    Range {
        min: 10.0,
        max: 40.0,
    }
}
fn default_one() -> f64 {
    1.0
}
fn default_one_u32() -> u32 {
    1
}
fn default_true() -> bool {
    true
}
fn default_recognitions_max() -> u32 {
    64
}
fn default_block_txs() -> u32 {
    10
}
fn default_block_ticks() -> u32 {
    3
}
fn default_mempool_capacity() -> u32 {
    10_000
}
fn default_committee() -> u32 {
    100
}
fn default_beta() -> f64 {
    0.5
}
fn default_alpha_window() -> u32 {
    50
}
fn default_timeout_propose() -> u32 {
    8
}
fn default_timeout_vote() -> u32 {
    4
}
fn default_reward_helper() -> f64 {
    0.01
}
fn default_penalty_contradicted() -> f64 {
    0.05
}
fn default_slash_fraction() -> f64 {
    0.5
}
fn default_outcome_window() -> u32 {
    50
}
fn default_report_bond() -> f64 {
    1.0
}
fn default_blame() -> f64 {
    0.15
}
fn default_reports_per_loop() -> u32 {
    20
}
fn default_fake_landmarks() -> u32 {
    3
}
fn default_plot_robots_max() -> u32 {
    50
}

/// Where a scenario came from, for error messages and the report.
#[derive(Clone, Debug)]
pub struct ScenarioSource {
    /// `builtin:NAME` or the file path as given.
    pub label: String,
    /// The directory relative paths inside the scenario resolve against.
    pub base_dir: Option<std::path::PathBuf>,
}

/// Resolve `NAME|FILE`: a built-in name first, then a file path.
pub fn load(name_or_file: &str) -> Result<(Scenario, ScenarioSource), SimError> {
    if let Some((name, text)) = BUILTINS.iter().find(|(name, _)| *name == name_or_file) {
        let label = format!("builtin:{name}");
        let scenario = parse(text, &label)?;
        return Ok((
            scenario,
            ScenarioSource {
                label,
                base_dir: None,
            },
        ));
    }
    let path = Path::new(name_or_file);
    let looks_like_file = name_or_file.contains('/') || name_or_file.ends_with(".toml");
    if !path.exists() && !looks_like_file {
        return Err(SimError::UnknownScenario {
            name: name_or_file.to_string(),
            builtins: BUILTINS
                .iter()
                .map(|(name, _)| *name)
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    let text = std::fs::read_to_string(path).map_err(|error| SimError::MissingFile {
        file: name_or_file.to_string(),
        reason: error.to_string(),
    })?;
    let scenario = parse(&text, name_or_file)?;
    Ok((
        scenario,
        ScenarioSource {
            label: name_or_file.to_string(),
            base_dir: path.parent().map(Path::to_path_buf),
        },
    ))
}

/// Parse and validate scenario TOML; `label` names the file in errors.
pub fn parse(text: &str, label: &str) -> Result<Scenario, SimError> {
    let scenario: Scenario = toml::from_str(text).map_err(|error| {
        let (key, line) = match error.span() {
            Some(span) => navchain_core::toml_text::locate_key(text, span.start),
            None => (String::from("?"), None),
        };
        SimError::Scenario {
            file: label.to_string(),
            key,
            line,
            problem: error.message().trim().replace('\n', " "),
        }
    })?;
    scenario
        .validate()
        .map_err(|(key, problem)| SimError::Scenario {
            file: label.to_string(),
            line: navchain_core::toml_text::find_key_line(text, &key),
            key,
            problem,
        })?;
    Ok(scenario)
}

type Invalid = (String, String);

fn check(ok: bool, key: impl Into<String>, problem: impl Into<String>) -> Result<(), Invalid> {
    if ok {
        Ok(())
    } else {
        Err((key.into(), problem.into()))
    }
}

fn check_unit(value: f64, key: &str) -> Result<(), Invalid> {
    check(
        value.is_finite() && (0.0..=1.0).contains(&value),
        key,
        format!("must be in [0, 1], got {value}"),
    )
}

fn check_positive(value: f64, key: &str) -> Result<(), Invalid> {
    check(
        value.is_finite() && value > 0.0,
        key,
        format!("must be a finite number > 0, got {value}"),
    )
}

impl Scenario {
    /// Total robots over all types.
    pub fn robot_count(&self) -> u32 {
        // Saturating: a count past ROBOTS_MAX is refused by validate, not overflowed here.
        self.robot_types
            .iter()
            .fold(0u32, |total, kind| total.saturating_add(kind.count))
    }

    /// Total ticks of the run.
    pub fn ticks(&self) -> u64 {
        u64::from(self.loops) * u64::from(self.ticks_per_loop)
    }

    /// Check every value; on failure, the key and what is wrong.
    pub fn validate(&self) -> Result<(), Invalid> {
        check(!self.name.trim().is_empty(), "name", "must not be empty")?;
        check(
            (1..=LOOPS_MAX).contains(&self.loops),
            "loops",
            format!("must be in 1..={LOOPS_MAX}, got {}", self.loops),
        )?;
        check(
            (1..=TICKS_PER_LOOP_MAX).contains(&self.ticks_per_loop),
            "ticks_per_loop",
            format!(
                "must be in 1..={TICKS_PER_LOOP_MAX}, got {}",
                self.ticks_per_loop
            ),
        )?;
        self.validate_world()?;
        self.validate_robot_types()?;
        check(
            self.motion.waypoint_radius.is_finite() && self.motion.waypoint_radius >= 0.0,
            "motion.waypoint_radius",
            format!("must be >= 0, got {}", self.motion.waypoint_radius),
        )?;
        check(
            self.recognition.recognitions_max >= 1,
            "recognition.recognitions_max",
            "must be >= 1",
        )?;
        self.validate_ledger()?;
        self.validate_events()?;
        self.validate_byzantine()?;
        let nav = &self.navigation;
        check(
            nav.tasks_per_loop <= TASKS_PER_LOOP_MAX,
            "navigation.tasks_per_loop",
            format!(
                "must be <= {}, got {}",
                TASKS_PER_LOOP_MAX, nav.tasks_per_loop
            ),
        )?;
        check(
            nav.planner.parse::<navchain_plan::PlannerKind>().is_ok(),
            "navigation.planner",
            format!("{:?}: expected bfs, rsc or pos", nav.planner),
        )?;
        check(
            (0.0..=1.0).contains(&nav.block_probability),
            "navigation.block_probability",
            format!("must be in [0, 1], got {}", nav.block_probability),
        )?;
        Ok(())
    }

    fn validate_world(&self) -> Result<(), Invalid> {
        let world = &self.world;
        check_positive(world.width, "world.width")?;
        check_positive(world.height, "world.height")?;
        check(
            world.landmarks <= LANDMARKS_MAX,
            "world.landmarks",
            format!("must be <= {LANDMARKS_MAX}, got {}", world.landmarks),
        )?;
        check(
            world.walls <= WALLS_MAX,
            "world.walls",
            format!("must be <= {WALLS_MAX}, got {}", world.walls),
        )?;
        check_positive(world.wall_length.min, "world.wall_length.min")?;
        check(
            world.wall_length.max.is_finite() && world.wall_length.max >= world.wall_length.min,
            "world.wall_length.max",
            format!(
                "must be >= world.wall_length.min ({}), got {}",
                world.wall_length.min, world.wall_length.max
            ),
        )?;
        check(
            world.distinctiveness.is_finite()
                && world.distinctiveness > 0.0
                && world.distinctiveness <= 1.0,
            "world.distinctiveness",
            format!("must be in (0, 1], got {}", world.distinctiveness),
        )?;
        if let Some(file) = &world.file {
            check(!file.trim().is_empty(), "world.file", "must not be empty")?;
        }
        Ok(())
    }

    fn validate_robot_types(&self) -> Result<(), Invalid> {
        check(
            !self.robot_types.is_empty(),
            "robot_types",
            "needs at least one [[robot_types]] table",
        )?;
        for (index, kind) in self.robot_types.iter().enumerate() {
            let key = |field: &str| format!("robot_types[{index}].{field}");
            check(
                !kind.name.trim().is_empty(),
                key("name"),
                "must not be empty",
            )?;
            check(
                (1..=ROBOTS_MAX).contains(&kind.count),
                key("count"),
                format!("must be in 1..={ROBOTS_MAX}, got {}", kind.count),
            )?;
            check_positive(kind.range, &key("range"))?;
            check_unit(
                kind.recognition_probability,
                &key("recognition_probability"),
            )?;
            check_unit(kind.quality.min, &key("quality.min"))?;
            check_unit(kind.quality.max, &key("quality.max"))?;
            check(
                kind.quality.max >= kind.quality.min,
                key("quality.max"),
                format!(
                    "must be >= quality.min ({}), got {}",
                    kind.quality.min, kind.quality.max
                ),
            )?;
            check(
                kind.quality.noise.is_finite() && kind.quality.noise >= 0.0,
                key("quality.noise"),
                format!("must be >= 0, got {}", kind.quality.noise),
            )?;
            check(
                kind.speed.is_finite() && kind.speed >= 0.0,
                key("speed"),
                format!("must be a finite number >= 0, got {}", kind.speed),
            )?;
            check(
                (1..=STAKE_UNITS_MAX).contains(&kind.stake),
                key("stake"),
                format!("must be in 1..={STAKE_UNITS_MAX}, got {}", kind.stake),
            )?;
        }
        let robots = self.robot_count();
        check(
            robots <= ROBOTS_MAX,
            "robot_types",
            format!("{robots} robots in total, at most {ROBOTS_MAX}"),
        )?;
        Ok(())
    }

    fn validate_ledger(&self) -> Result<(), Invalid> {
        let ledger = &self.ledger;
        check(ledger.block_txs >= 1, "ledger.block_txs", "must be >= 1")?;
        check(
            ledger.block_ticks >= 1,
            "ledger.block_ticks",
            "must be >= 1",
        )?;
        check(
            ledger.block_txs <= navchain_ledger::block::BLOCK_TXS_MAX,
            "ledger.block_txs",
            format!(
                "must be <= {}, got {}",
                navchain_ledger::block::BLOCK_TXS_MAX,
                ledger.block_txs
            ),
        )?;
        check(
            ledger.mempool_capacity >= ledger.block_txs
                && ledger.mempool_capacity <= navchain_ledger::config::MEMPOOL_CAPACITY_MAX,
            "ledger.mempool_capacity",
            format!(
                "must be in ledger.block_txs ({})..={}, got {}",
                ledger.block_txs,
                navchain_ledger::config::MEMPOOL_CAPACITY_MAX,
                ledger.mempool_capacity
            ),
        )?;
        let committee_max = navchain_ledger::committee::COMMITTEE_SIZE_MAX;
        check(
            (1..=committee_max).contains(&ledger.committee),
            "ledger.committee",
            format!("must be in 1..={committee_max}, got {}", ledger.committee),
        )?;
        check_unit(ledger.beta, "ledger.beta")?;
        let window_max = navchain_ledger::config::ALPHA_WINDOW_BLOCKS_MAX;
        check(
            (1..=window_max).contains(&u64::from(ledger.alpha_window)),
            "ledger.alpha_window",
            format!("must be in 1..={window_max}, got {}", ledger.alpha_window),
        )?;
        check(
            ledger.timeout_propose_ticks >= 1,
            "ledger.timeout_propose_ticks",
            "must be >= 1",
        )?;
        check(
            ledger.timeout_vote_ticks >= 1,
            "ledger.timeout_vote_ticks",
            "must be >= 1",
        )?;
        check(
            ledger.reward_helper.is_finite() && ledger.reward_helper >= 0.0,
            "ledger.reward_helper",
            format!("must be >= 0, got {}", ledger.reward_helper),
        )?;
        check(
            ledger.penalty_contradicted.is_finite() && ledger.penalty_contradicted >= 0.0,
            "ledger.penalty_contradicted",
            format!("must be >= 0, got {}", ledger.penalty_contradicted),
        )?;
        check_unit(ledger.slash_fraction, "ledger.slash_fraction")?;
        check_unit(ledger.blame, "ledger.blame")?;
        check(
            (1..=window_max).contains(&u64::from(ledger.outcome_window)),
            "ledger.outcome_window",
            format!("must be in 1..={window_max}, got {}", ledger.outcome_window),
        )?;
        check(
            ledger.report_bond.is_finite() && ledger.report_bond >= 0.0,
            "ledger.report_bond",
            format!("must be >= 0, got {}", ledger.report_bond),
        )?;
        let network = &self.network;
        check(
            network.latency_max >= network.latency_min,
            "network.latency_max",
            format!(
                "must be >= network.latency_min ({}), got {}",
                network.latency_min, network.latency_max
            ),
        )?;
        check(
            network.loss.is_finite() && (0.0..1.0).contains(&network.loss),
            "network.loss",
            format!("must be in [0, 1), got {}", network.loss),
        )?;
        check(
            network.latency_min >= 1,
            "network.latency_min",
            "must be >= 1 (a message arrives no earlier than the next tick)",
        )?;
        check(
            network.duplicate.is_finite() && (0.0..1.0).contains(&network.duplicate),
            "network.duplicate",
            format!("must be in [0, 1), got {}", network.duplicate),
        )?;
        Ok(())
    }

    fn validate_events(&self) -> Result<(), Invalid> {
        let robots = self.robot_count();
        for (index, event) in self.events.iter().enumerate() {
            let key = |field: &str| format!("events[{index}].{field}");
            check(
                event.to_loop >= event.from_loop,
                key("to_loop"),
                format!(
                    "must be >= from_loop ({}), got {}",
                    event.from_loop, event.to_loop
                ),
            )?;
            for robot in &event.robots {
                check(
                    *robot < robots,
                    key("robots"),
                    format!("robot {robot} does not exist (the team has {robots})"),
                )?;
            }
            match event.kind {
                EventKind::PairQuality => {
                    check(
                        event.robots.len() == 2 && event.robots[0] != event.robots[1],
                        key("robots"),
                        "pair_quality needs exactly two different robots",
                    )?;
                    check_unit(event.quality, &key("quality"))?;
                }
                EventKind::Quality => check_unit(event.quality, &key("quality"))?,
                EventKind::Offline => check(
                    !event.robots.is_empty(),
                    key("robots"),
                    "offline needs at least one robot",
                )?,
            }
        }
        Ok(())
    }

    fn validate_byzantine(&self) -> Result<(), Invalid> {
        let robots = self.robot_count();
        let mut seen = std::collections::BTreeSet::new();
        for (index, byzantine) in self.byzantine.iter().enumerate() {
            let key = format!("byzantine[{index}].robot");
            check(
                byzantine.robot < robots,
                key.clone(),
                format!(
                    "robot {} does not exist (the team has {robots})",
                    byzantine.robot
                ),
            )?;
            check(
                seen.insert(byzantine.robot),
                key,
                format!("robot {} is listed twice", byzantine.robot),
            )?;
            // An Observe holds at most RECOGNITIONS_MAX recognitions: more fakes could never be
            // claimed, only drawn (issue 15: 4294967295 took hours).
            check(
                byzantine.fake_landmarks <= navchain_ledger::tx::RECOGNITIONS_MAX,
                format!("byzantine[{index}].fake_landmarks"),
                format!(
                    "must be <= {} (the most recognitions an Observe holds), got {}",
                    navchain_ledger::tx::RECOGNITIONS_MAX,
                    byzantine.fake_landmarks
                ),
            )?;
            check(
                byzantine.reports_per_loop <= REPORTS_PER_LOOP_MAX,
                format!("byzantine[{index}].reports_per_loop"),
                format!(
                    "must be <= {REPORTS_PER_LOOP_MAX}, got {}",
                    byzantine.reports_per_loop
                ),
            )?;
            for (field, value) in [("target", byzantine.target), ("partner", byzantine.partner)] {
                if let Some(other) = value {
                    check(
                        other < robots && other != byzantine.robot,
                        format!("byzantine[{index}].{field}"),
                        format!(
                            "must be another robot of the team (0..{robots}, not {}), got {other}",
                            byzantine.robot
                        ),
                    )?;
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    // Every built-in parses and validates, so `navchain sim --scenario NAME` never fails on them.
    #[test]
    fn builtins_parse() {
        for (name, text) in BUILTINS {
            let scenario = parse(text, name).unwrap();
            assert_eq!(&scenario.name, name);
        }
    }

    // The paper scenario matches the paper's experiment: 10 robots, 20 landmarks, 200x200, 10 loops.
    #[test]
    fn paper_matches_the_paper() {
        let (scenario, _) = load("paper").unwrap();
        assert_eq!(scenario.robot_count(), 10);
        assert_eq!(scenario.world.landmarks, 20);
        assert_eq!(
            (scenario.world.width, scenario.world.height),
            (200.0, 200.0)
        );
        assert_eq!(scenario.loops, 10);
        assert!(scenario.robot_types.len() >= 3);
    }

    // An unknown field is rejected with its dotted key and line.
    #[test]
    fn unknown_field_names_key_and_line() {
        let text = include_str!("../../../scenarios/paper.toml")
            .replace("[world]\n", "[world]\nwidht = 3\n");
        let error = parse(&text, "x.toml").unwrap_err().to_string();
        assert!(error.contains("x.toml"), "{error}");
        assert!(error.contains("world.widht"), "{error}");
        assert!(error.contains("unknown field"), "{error}");
        assert!(error.contains("(line "), "{error}");
    }

    // A wrong type names the key it sits under.
    #[test]
    fn wrong_type_names_key() {
        let text =
            include_str!("../../../scenarios/paper.toml").replace("loops = 10", "loops = \"ten\"");
        let error = parse(&text, "x.toml").unwrap_err().to_string();
        assert!(error.contains("`loops`"), "{error}");
    }

    // A bad value in an array of tables names the element and the field.
    #[test]
    fn bad_value_names_indexed_key() {
        let mut scenario = load("paper").unwrap().0;
        scenario.robot_types[1].recognition_probability = 1.5;
        let (key, problem) = scenario.validate().unwrap_err();
        assert_eq!(key, "robot_types[1].recognition_probability");
        assert!(problem.contains("[0, 1]"));
    }

    // An unknown name that is not a file is reported as such, listing the built-ins.
    #[test]
    fn unknown_builtin() {
        let error = load("papr").unwrap_err();
        assert!(error.is_input());
        assert!(error.to_string().contains("paper"));
    }

    // A missing file is an input error that names the file.
    #[test]
    fn missing_file() {
        let error = load("/nonexistent/s.toml").unwrap_err();
        assert!(error.is_input());
        assert!(error.to_string().contains("/nonexistent/s.toml"));
    }
}
