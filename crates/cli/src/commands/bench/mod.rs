//! `navchain bench scale`: how cost grows as the work grows.
//!
//! It measures, for real, on this machine:
//! - the simulator's wall time, phases and peak memory against the team size and against the
//!   landmarks (`navchain sim` on a generated scenario, one child process per point);
//! - the ledger's bytes per block and per robot per hour at the paper's cadence (from those
//!   runs' chain.jsonl, and from the built-in `paper` scenario);
//! - the simulated network's wall time per block and the certificate's bytes against the
//!   committee size (`navchain_simnet`, in this process);
//! - the finality of real nodes against their number and against the offered rate
//!   (`navchain testnet`, one child process per point);
//!
//! then fits a power law to every series (least squares on log-log), and writes the CSVs,
//! the plots and SCALING.md, which extrapolates to 100,000 robots ([`report`]).
//!
//! Every size is bounded: a list longer than `POINTS_MAX`, a point past its bound, or a total
//! of work past its budget is refused with one line before anything runs.

mod chart;
mod child;
mod fit;
mod points;
mod report;

use std::path::{Path, PathBuf};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::CliError;
use points::{CommitteePoint, NodePoint, SimPoint};

/// Most points of one series.
pub const POINTS_MAX: usize = 12;
/// Team sizes a simulator point takes (10 keeps each of the three robot types populated;
/// 20,000 robots is about 8 GiB and minutes per loop on 2 cores).
pub const ROBOTS_MIN: u32 = 10;
pub const ROBOTS_MAX: u32 = 20_000;
/// Most landmarks of a point (the scenario bound).
pub const LANDMARKS_MAX: u32 = navchain_sim::scenario::LANDMARKS_MAX;
/// Most loops of a simulator point.
pub const LOOPS_MAX: u32 = 10;
/// The simulator's budget over all its points: the sum of robots x loops (the full mode's
/// is about 45,000; 300,000 is about 15 minutes of simulator on 2 cores).
pub const ROBOT_LOOPS_MAX: u64 = 300_000;
/// Committee sizes a simulated committee takes.
pub const COMMITTEE_MIN: usize = 4;
pub const COMMITTEE_MAX: usize = 1_000;
/// Most heights per committee point.
pub const HEIGHTS_MAX: u64 = 20;
/// The simulated committees' budget: the sum of committee^2 x heights (messages per block grow
/// with the square of the committee; 1,000 members for 3 heights is 3 million).
pub const COMMITTEE_WORK_MAX: u64 = 6_000_000;
/// Most node processes of a load-test point (2 cores: past 16 the nodes only queue).
pub const NODES_MAX: usize = 32;
/// Seconds of feeding per load-test point, and over all of them.
pub const DURATION_S_MAX: f64 = 60.0;
pub const FEEDING_S_TOTAL_MAX: f64 = 600.0;
/// The team size the extrapolation is made for.
pub const TARGET_ROBOTS: f64 = 100_000.0;

/// What `navchain bench` can measure.
#[derive(clap::Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub action: BenchAction,
}

#[derive(clap::Subcommand)]
pub enum BenchAction {
    /// Measure how the simulator, the ledger, the committee and the nodes grow with the work;
    /// write SCALING.md, the CSVs and the plots (docs/SCALING.md).
    Scale(ScaleArgs),
}

#[derive(clap::Args, Clone)]
pub struct ScaleArgs {
    /// Small points, seconds to a minute in all (a smoke test): robots 10,20,40; landmarks
    /// 100,1000,10000 at 20 robots; committees 4,8,16; nodes 2,4; rates 100,400; 2 s of
    /// feeding. Any list flag below still overrides its list.
    #[arg(long)]
    pub quick: bool,
    /// Folder for SCALING.md and scaling/ (the CSVs and plots); files there are replaced.
    #[arg(long, default_value = "navchain-out/scale", value_name = "DIR")]
    pub out: PathBuf,
    /// Team sizes of the simulator series [default: 10,30,100,300,1000,3000,10000].
    #[arg(long, value_name = "LIST")]
    pub robots: Option<String>,
    /// Landmark counts of the landmark series [default: 1000,10000,100000,1000000].
    #[arg(long, value_name = "LIST")]
    pub landmarks: Option<String>,
    /// Team size of the landmark series [default: 1000].
    #[arg(long, value_name = "N")]
    pub landmarks_robots: Option<u32>,
    /// Loops of every simulator point (20 ticks each) [default: 3].
    #[arg(long, value_name = "N")]
    pub loops: Option<u32>,
    /// Committee sizes of the simulated network [default: 4,16,64,256,1000].
    #[arg(long, value_name = "LIST")]
    pub committees: Option<String>,
    /// Heights each committee finalizes [default: 3].
    #[arg(long, value_name = "N")]
    pub heights: Option<u64>,
    /// Node counts of the finality series [default: 4,8,16].
    #[arg(long, value_name = "LIST")]
    pub nodes: Option<String>,
    /// Offered rate of the node-count series, tx/s [default: 500].
    #[arg(long, value_name = "TX_PER_S")]
    pub rate: Option<u64>,
    /// Offered rates of the rate series, tx/s [default: 250,1000,4000,10000].
    #[arg(long, value_name = "LIST")]
    pub rates: Option<String>,
    /// Nodes of the rate series [default: 4].
    #[arg(long, value_name = "N")]
    pub rate_nodes: Option<usize>,
    /// Seconds of feeding per load test [default: 10].
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Series to leave out, comma-separated: sim, committee, nodes.
    #[arg(long, value_name = "LIST")]
    pub skip: Option<String>,
    /// No progress bar; errors only (the summary line still prints).
    #[arg(long)]
    pub quiet: bool,
}

/// Every point to measure, checked.
#[derive(Clone, Debug)]
pub struct Plan {
    pub quick: bool,
    pub robots: Vec<u32>,
    pub landmarks: Vec<u32>,
    pub landmarks_robots: u32,
    pub loops: u32,
    pub committees: Vec<usize>,
    pub heights: u64,
    pub nodes: Vec<usize>,
    pub rate: u64,
    pub rates: Vec<u64>,
    pub rate_nodes: usize,
    pub duration_s: f64,
    pub sim: bool,
    pub committee: bool,
    pub node: bool,
}

/// Everything measured.
#[derive(Clone, Debug, Default)]
pub struct Measurements {
    pub sim_robots: Vec<SimPoint>,
    pub sim_landmarks: Vec<SimPoint>,
    /// The built-in `paper` scenario, for its bytes at the paper's own cadence and B.
    pub paper: Option<SimPoint>,
    pub committees: Vec<CommitteePoint>,
    pub nodes: Vec<NodePoint>,
    pub rates: Vec<NodePoint>,
    pub signature_checks_per_s: f64,
    /// Load averages (1, 5, 15 min) before and after, from /proc/loadavg.
    pub load_before: String,
    pub load_after: String,
    pub wall_s: f64,
}

/// A comma-separated list of numbers within `low..=high`, sorted, without repeats.
fn parse_list<T>(flag: &str, text: &str, low: T, high: T) -> Result<Vec<T>, CliError>
where
    T: std::str::FromStr + PartialOrd + Ord + Copy + std::fmt::Display,
{
    let bad = |why: String| CliError::input(format!("{flag} '{text}': {why}"));
    let mut values = Vec::new();
    for part in text.split(',').map(str::trim) {
        let value: T = part
            .replace('_', "")
            .parse()
            .map_err(|_| bad(format!("'{part}' is not a whole number")))?;
        if value < low || value > high {
            return Err(bad(format!("{value} is outside {low}..={high}")));
        }
        values.push(value);
    }
    values.sort_unstable();
    values.dedup();
    if values.is_empty() || values.len() > POINTS_MAX {
        return Err(bad(format!("give 1 to {POINTS_MAX} points")));
    }
    Ok(values)
}

fn within<T: PartialOrd + std::fmt::Display>(
    flag: &str,
    value: T,
    low: T,
    high: T,
) -> Result<T, CliError> {
    if value >= low && value <= high {
        Ok(value)
    } else {
        Err(CliError::input(format!(
            "{flag} {value}: must be within {low}..={high}"
        )))
    }
}

/// Checks every flag and the budgets, before anything runs.
pub fn plan(args: &ScaleArgs) -> Result<Plan, CliError> {
    let q = args.quick;
    let list_or = |flag: &str, given: &Option<String>, quick: &str, full: &str| -> String {
        let _ = flag;
        given
            .clone()
            .unwrap_or_else(|| if q { quick } else { full }.to_string())
    };
    let robots = parse_list(
        "--robots",
        &list_or(
            "--robots",
            &args.robots,
            "10,20,40",
            "10,30,100,300,1000,3000,10000",
        ),
        ROBOTS_MIN,
        ROBOTS_MAX,
    )?;
    let landmarks = parse_list(
        "--landmarks",
        &list_or(
            "--landmarks",
            &args.landmarks,
            "100,1000,10000",
            "1000,10000,100000,1000000",
        ),
        1,
        LANDMARKS_MAX,
    )?;
    let landmarks_robots = within(
        "--landmarks-robots",
        args.landmarks_robots.unwrap_or(if q { 20 } else { 1_000 }),
        ROBOTS_MIN,
        ROBOTS_MAX,
    )?;
    let loops = within(
        "--loops",
        args.loops.unwrap_or(if q { 2 } else { 3 }),
        1,
        LOOPS_MAX,
    )?;
    let committees = parse_list(
        "--committees",
        &list_or(
            "--committees",
            &args.committees,
            "4,8,16",
            "4,16,64,256,1000",
        ),
        COMMITTEE_MIN,
        COMMITTEE_MAX,
    )?;
    let heights = within(
        "--heights",
        args.heights.unwrap_or(if q { 2 } else { 3 }),
        1,
        HEIGHTS_MAX,
    )?;
    let nodes = parse_list(
        "--nodes",
        &list_or("--nodes", &args.nodes, "2,4", "4,8,16"),
        1,
        NODES_MAX,
    )?;
    let rate_max = navchain_node::testnet::RATE_MAX;
    let rate = within(
        "--rate",
        args.rate.unwrap_or(if q { 200 } else { 500 }),
        1,
        rate_max,
    )?;
    let rates = parse_list(
        "--rates",
        &list_or("--rates", &args.rates, "100,400", "250,1000,4000,10000"),
        1,
        rate_max,
    )?;
    let rate_nodes = within(
        "--rate-nodes",
        args.rate_nodes.unwrap_or(if q { 2 } else { 4 }),
        1,
        NODES_MAX,
    )?;
    let duration_s = args.duration.unwrap_or(if q { 2.0 } else { 10.0 });
    if !(duration_s.is_finite() && (1.0..=DURATION_S_MAX).contains(&duration_s)) {
        return Err(CliError::input(format!(
            "--duration {duration_s}: must be within 1..={DURATION_S_MAX} seconds"
        )));
    }
    let (mut sim, mut committee, mut node) = (true, true, true);
    if let Some(list) = &args.skip {
        for part in list.split(',').map(str::trim) {
            match part {
                "sim" => sim = false,
                "committee" => committee = false,
                "nodes" => node = false,
                other => {
                    return Err(CliError::input(format!(
                        "--skip '{list}': '{other}' is not one of sim, committee, nodes"
                    )));
                }
            }
        }
    }
    if !(sim || committee || node) {
        return Err(CliError::input(
            "--skip: every series is skipped; nothing to measure",
        ));
    }
    let robot_loops: u64 = robots
        .iter()
        .chain(std::iter::repeat_n(&landmarks_robots, landmarks.len()))
        .map(|&r| u64::from(r) * u64::from(loops))
        .sum();
    if sim && robot_loops > ROBOT_LOOPS_MAX {
        return Err(CliError::input(format!(
            "--robots/--landmarks-robots/--loops: {robot_loops} robot-loops of simulation; the bench takes at most {ROBOT_LOOPS_MAX}"
        )));
    }
    let committee_work: u64 = committees.iter().map(|&k| (k * k) as u64 * heights).sum();
    if committee && committee_work > COMMITTEE_WORK_MAX {
        return Err(CliError::input(format!(
            "--committees/--heights: {committee_work} member^2-heights; the bench takes at most {COMMITTEE_WORK_MAX}"
        )));
    }
    let feeding = duration_s * (nodes.len() + rates.len()) as f64;
    if node && feeding > FEEDING_S_TOTAL_MAX {
        return Err(CliError::input(format!(
            "--duration {duration_s}: {feeding} s of load tests in all; the bench takes at most {FEEDING_S_TOTAL_MAX}"
        )));
    }
    if node {
        for &r in rates.iter().chain([rate].iter()) {
            let total = r as f64 * duration_s;
            if total > navchain_node::testnet::FEED_TXS_MAX as f64 {
                return Err(CliError::input(format!(
                    "--rate {r} x --duration {duration_s}: {total:.0} transactions; a load test feeds at most {}",
                    navchain_node::testnet::FEED_TXS_MAX
                )));
            }
        }
    }
    Ok(Plan {
        quick: q,
        robots,
        landmarks,
        landmarks_robots,
        loops,
        committees,
        heights,
        nodes,
        rate,
        rates,
        rate_nodes,
        duration_s,
        sim,
        committee,
        node,
    })
}

impl Plan {
    /// Points to measure, for the progress bar.
    fn points(&self) -> usize {
        let sim = if self.sim {
            self.robots.len() + self.landmarks.len() + 1
        } else {
            0
        };
        let committee = if self.committee {
            self.committees.len()
        } else {
            0
        };
        let node = if self.node {
            self.nodes.len() + self.rates.len()
        } else {
            0
        };
        sim + committee + node
    }
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".to_string())
}

/// Refuses an `--out` that is a file, before any work.
fn check_out(out: &Path) -> Result<(), CliError> {
    if out.exists() && !out.is_dir() {
        return Err(CliError::input(format!(
            "--out {}: exists and is not a directory",
            out.display()
        )));
    }
    Ok(())
}

pub fn run(args: BenchArgs) -> Result<(), CliError> {
    match args.action {
        BenchAction::Scale(args) => run_scale(args),
    }
}

fn run_scale(args: ScaleArgs) -> Result<(), CliError> {
    let plan = plan(&args)?;
    check_out(&args.out)?;
    let exe = std::env::current_exe()
        .map_err(|e| CliError::run(format!("cannot find the navchain binary: {e}")))?;
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    let work = std::env::temp_dir().join(format!(
        "navchain-bench-scale-{}-{nanos}",
        std::process::id()
    ));
    std::fs::create_dir_all(&work)
        .map_err(|e| CliError::run(format!("{}: {e}", work.display())))?;
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        let bar =
            ProgressBar::with_draw_target(Some(plan.points() as u64), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} bench scale [{bar:40}] {pos}/{len} {msg} ({elapsed})",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        bar
    };
    let measured = measure(&plan, &exe, &work, &bar);
    bar.finish_and_clear();
    let measured = match measured {
        Ok(m) => m,
        Err(e) => {
            // Keep the children's logs for the reader of the error.
            return Err(CliError::run(format!(
                "{e} (children's logs in {})",
                work.display()
            )));
        }
    };
    let written = report::write(&plan, &measured, &args, &args.out)?;
    let _ = std::fs::remove_dir_all(&work);
    println!(
        "bench scale: {} points in {:.0} s (load {} -> {}); wrote {} files to {}",
        plan.points(),
        measured.wall_s,
        measured.load_before,
        measured.load_after,
        written.len(),
        args.out.display()
    );
    Ok(())
}

/// Measures every point of the plan, in order: simulator, committee, nodes.
fn measure(
    plan: &Plan,
    exe: &Path,
    work: &Path,
    bar: &ProgressBar,
) -> Result<Measurements, CliError> {
    let started = Instant::now();
    let mut m = Measurements {
        load_before: load_average(),
        ..Measurements::default()
    };
    m.signature_checks_per_s = points::signature_checks_per_s();
    if plan.sim {
        let sim = |robots: u32, landmarks: u32| -> Result<SimPoint, CliError> {
            let name = format!("sim-r{robots}-l{landmarks}");
            bar.set_message(format!("sim {robots} robots, {landmarks} landmarks"));
            let path = work.join(format!("{name}.toml"));
            std::fs::write(&path, points::scenario_toml(robots, landmarks, plan.loops))
                .map_err(|e| CliError::run(format!("{}: {e}", path.display())))?;
            let point = points::sim_point(
                exe,
                work,
                &name,
                &path.display().to_string(),
                robots,
                landmarks,
                plan.loops,
            )?;
            bar.inc(1);
            Ok(point)
        };
        for &robots in &plan.robots {
            // The `large` density: ten landmarks per robot.
            m.sim_robots.push(sim(robots, robots.saturating_mul(10))?);
        }
        for &landmarks in &plan.landmarks {
            m.sim_landmarks.push(sim(plan.landmarks_robots, landmarks)?);
        }
        bar.set_message("sim, the built-in paper scenario");
        let paper = navchain_sim::scenario::parse(
            navchain_sim::scenario::BUILTINS
                .iter()
                .find(|(name, _)| *name == "paper")
                .map_or("", |(_, text)| text),
            "paper",
        )
        .map_err(CliError::run)?;
        let robots: u32 = paper.robot_types.iter().map(|t| t.count).sum();
        let mut point = points::sim_point(
            exe,
            work,
            "sim-paper",
            "paper",
            robots,
            paper.world.landmarks,
            paper.loops,
        )?;
        // Its loops are the scenario's own ticks, not the generated scenarios' 20.
        point.loops = paper.loops * paper.ticks_per_loop / points::TICKS_PER_LOOP;
        m.paper = Some(point);
        bar.inc(1);
    }
    if plan.committee {
        for &k in &plan.committees {
            bar.set_message(format!("simulated committee of {k}"));
            m.committees.push(points::committee_point(k, plan.heights)?);
            bar.inc(1);
        }
    }
    if plan.node {
        for &n in &plan.nodes {
            bar.set_message(format!("testnet {n} nodes at {} tx/s", plan.rate));
            m.nodes.push(points::node_point(
                exe,
                work,
                n,
                plan.rate,
                plan.duration_s,
            )?);
            bar.inc(1);
        }
        for &r in &plan.rates {
            bar.set_message(format!("testnet {} nodes at {r} tx/s", plan.rate_nodes));
            m.rates.push(points::node_point(
                exe,
                work,
                plan.rate_nodes,
                r,
                plan.duration_s,
            )?);
            bar.inc(1);
        }
    }
    m.load_after = load_average();
    m.wall_s = started.elapsed().as_secs_f64();
    Ok(m)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Wrap {
        #[command(flatten)]
        args: ScaleArgs,
    }

    fn args(flags: &[&str]) -> ScaleArgs {
        let mut all = vec!["bench"];
        all.extend_from_slice(flags);
        Wrap::parse_from(all).args
    }

    // The defaults give the documented points, quick and full, and both fit their budgets.
    #[test]
    fn default_plans() {
        let full = plan(&args(&[])).unwrap();
        assert_eq!(full.robots, vec![10, 30, 100, 300, 1000, 3000, 10000]);
        assert_eq!(full.committees, vec![4, 16, 64, 256, 1000]);
        assert_eq!(full.nodes, vec![4, 8, 16]);
        let quick = plan(&args(&["--quick"])).unwrap();
        assert_eq!(quick.robots, vec![10, 20, 40]);
        assert_eq!(quick.duration_s, 2.0);
        assert_eq!(quick.points(), 3 + 3 + 1 + 3 + 2 + 2);
    }

    // Absurd sizes are refused with a line that names the flag and the bound.
    #[test]
    fn absurd_sizes_are_refused() {
        let refused = |flags: &[&str], want: &str| {
            let error = plan(&args(flags))
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default();
            assert!(error.contains(want), "{flags:?}: {error}");
        };
        refused(
            &["--robots", "100000"],
            "--robots '100000': 100000 is outside 10..=20000",
        );
        refused(&["--robots", "ten"], "'ten' is not a whole number");
        refused(&["--committees", "2"], "outside 4..=1000");
        refused(&["--robots", "20000,19000", "--loops", "10"], "robot-loops");
        refused(
            &["--committees", "1000", "--heights", "20"],
            "member^2-heights",
        );
        refused(&["--duration", "0.5"], "--duration 0.5");
        refused(
            &["--duration", "60", "--nodes", "1,2,3,4,5,6,7,8,9,10,11"],
            "s of load tests",
        );
        refused(
            &["--robots", "10,11,12,13,14,15,16,17,18,19,20,21,22"],
            "give 1 to 12 points",
        );
        refused(&["--skip", "sim,committee,nodes"], "nothing to measure");
        refused(&["--skip", "disk"], "'disk' is not one of");
    }
}
