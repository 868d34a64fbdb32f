//! `navchain score`: stake weight, consensus score and navigability (eqs. 1-3) of a world file.
//!
//! `--format json` (the default) prints exactly
//! `{"robots": n, "landmarks": m, "stake_weight": [n], "common_landmarks": [[n x n]],
//! "consensus": [[n x n]], "navigability": [n]}` with zero diagonals; `--format table` prints
//! the top robots by navigability and summary statistics for people.

use std::io::Write;
use std::path::PathBuf;

use navchain_core::scoring::fast;
use navchain_core::{Outputs, ScoreInput, Scores, World, read_world};

use crate::CliError;

/// Robots listed in the table format.
const TABLE_TOP_ROBOTS: usize = 10;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// The machine-readable shape documented above.
    Json,
    /// Top robots and summary statistics, for people.
    Table,
}

#[derive(clap::Args)]
pub struct ScoreArgs {
    /// World file: the peer simulator's JSON, optionally with navchain's extensions.
    #[arg(long, value_name = "FILE")]
    pub world: PathBuf,
    /// Visibility range, overriding the file's `range` (recognition by range only).
    #[arg(long, value_name = "R", allow_negative_numbers = true)]
    pub range: Option<f64>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Json)]
    pub format: Format,
}

pub fn run(args: ScoreArgs) -> Result<(), CliError> {
    let name = args.world.display().to_string();
    let mut world = read_world(&args.world).map_err(CliError::input)?;
    match args.format {
        Format::Json => super::check_world_robots(
            &world,
            &name,
            super::MATRIX_ROBOTS_MAX,
            "`score --format json` (n x n matrices; `--format table` takes more)",
        )?,
        Format::Table => super::check_world_robots(
            &world,
            &name,
            super::WORLD_ROBOTS_MAX,
            "`score --format table`",
        )?,
    }
    if let Some(range) = args.range {
        if !(range.is_finite() && range >= 0.0) {
            return Err(CliError::input(format!(
                "--range {range}: the range must be a finite number >= 0"
            )));
        }
        if world.recognitions.is_some() {
            return Err(CliError::input(format!(
                "--range {range}: {name} gives explicit recognitions, so a range has no effect; drop --range"
            )));
        }
        world.range = range;
    }
    let recognitions = world.recognitions();
    let alpha = world.alpha();
    let input = ScoreInput::new(&world.stakes, &world.distinctiveness, &recognitions, &alpha)
        .map_err(|e| CliError::input(format!("{name}: {e}")))?;
    let text = match args.format {
        Format::Json => json(&input, &fast::score(&input, Outputs::ALL)),
        Format::Table => table(&name, &world, &input),
    };
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        // `| head`: the reader has what it wanted.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => other.map_err(|e| CliError::run(format!("cannot write the scores: {e}"))),
    }
}

/// The JSON document, one matrix row per line.
fn json(input: &ScoreInput<'_>, scores: &Scores) -> String {
    let list = |v: &[f64]| serde_json::Value::from(v.to_vec()).to_string();
    let matrix = |rows: Vec<String>| {
        if rows.is_empty() {
            "[]".to_string()
        } else {
            format!("[\n    {}\n  ]", rows.join(",\n    "))
        }
    };
    let common = scores.common_landmarks.as_deref().unwrap_or(&[]);
    let consensus = scores.consensus.as_deref().unwrap_or(&[]);
    let common = matrix(
        common
            .iter()
            .map(|r| serde_json::Value::from(r.clone()).to_string())
            .collect(),
    );
    let consensus = matrix(consensus.iter().map(|r| list(r)).collect());
    format!(
        "{{\n  \"robots\": {},\n  \"landmarks\": {},\n  \"stake_weight\": {},\n  \"common_landmarks\": {},\n  \"consensus\": {},\n  \"navigability\": {}\n}}\n",
        input.robots(),
        input.landmarks(),
        list(&scores.stake_weight),
        common,
        consensus,
        list(&scores.navigability),
    )
}

/// min, max, mean and median of a list (zeros for an empty one).
fn summary(values: &[f64]) -> (f64, f64, f64, f64) {
    if values.is_empty() {
        return (0.0, 0.0, 0.0, 0.0);
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    let median = if n % 2 == 1 {
        sorted[n / 2]
    } else {
        (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0
    };
    let mean = sorted.iter().sum::<f64>() / n as f64;
    (sorted[0], sorted[n - 1], mean, median)
}

/// The people format. Uses the sparse pair list, so it also works for large worlds.
fn table(name: &str, world: &World, input: &ScoreInput<'_>) -> String {
    let scores = fast::score(input, Outputs::NAVIGABILITY);
    let pairs = fast::shared_pairs(input);
    let (n, m) = (input.robots(), input.landmarks());
    let rec = input.recognitions();
    let mut s = String::new();
    let source = if world.recognitions.is_some() {
        "explicit recognitions".to_string()
    } else {
        format!("recognition by range {}", world.range)
    };
    s += &format!(
        "{name}: {n} robots, {m} landmarks, {} walls, {source}\n",
        world.walls.len()
    );
    let seen: Vec<f64> = (0..n).map(|i| rec.row(i).len() as f64).collect();
    let (lo, hi, mean, _) = summary(&seen);
    s += &format!(
        "recognitions: {} (density {:.3}); landmarks per robot: min {lo}, max {hi}, mean {mean:.2}\n",
        rec.nnz(),
        rec.density()
    );
    let unordered_pairs = n * n.saturating_sub(1) / 2;
    let sharing: usize = pairs.iter().map(Vec::len).sum::<usize>() / 2;
    let common_max = pairs
        .iter()
        .flatten()
        .map(|p| p.common_landmarks)
        .max()
        .unwrap_or(0);
    let common_total: u64 = pairs
        .iter()
        .flatten()
        .map(|p| u64::from(p.common_landmarks))
        .sum();
    let common_mean = if unordered_pairs == 0 {
        0.0
    } else {
        common_total as f64 / 2.0 / unordered_pairs as f64
    };
    s += &format!(
        "common landmarks per pair: max {common_max}, mean {common_mean:.2}; pairs sharing at least one: {sharing} of {unordered_pairs}\n"
    );
    let (lo, hi, mean, median) = summary(&scores.navigability);
    s += &format!("navigability: min {lo:.6}, max {hi:.6}, mean {mean:.6}, median {median:.6}\n\n");
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| {
        scores.navigability[b]
            .total_cmp(&scores.navigability[a])
            .then(a.cmp(&b))
    });
    s += &format!(
        "{:>4}  {:>6}  {:>10}  {:>8}  {:>12}  {:>9}  {:>8}\n",
        "rank", "robot", "stake", "W", "navigability", "landmarks", "partners"
    );
    for (rank, &i) in order.iter().take(TABLE_TOP_ROBOTS).enumerate() {
        s += &format!(
            "{:>4}  {:>6}  {:>10.4}  {:>8.4}  {:>12.6}  {:>9}  {:>8}\n",
            rank + 1,
            format!("r{i}"),
            input.stakes()[i],
            scores.stake_weight[i],
            scores.navigability[i],
            rec.row(i).len(),
            pairs[i].len()
        );
    }
    if n > TABLE_TOP_ROBOTS {
        s += &format!(
            "({} more robots; --format json lists all)\n",
            n - TABLE_TOP_ROBOTS
        );
    }
    s
}
