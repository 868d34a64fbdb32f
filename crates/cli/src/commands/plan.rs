//! `navchain plan`: a route from a robot to a landmark through a chain of teammates.
//!
//! `--format json` (the default) prints `{"found": bool, "robots": [...], "landmarks": [...]}`
//! (robots `[r_s, ..., r_k]`, landmarks `[l_0, ..., l_k]`, ids 0-based in file order). With
//! `--robust` the JSON also holds `"hop_landmarks"`: every common landmark of each hop, best
//! first, the goal last. No route prints `found: false` and exits 0. `--format table` prints
//! one line per hop for people.
//!
//! `pos` weighs hops by the world's stakes and alpha (see navchain_plan::reliability); `rsc`
//! uses robot id order as the ledger order, with `--shortcuts` (Ns), `--rounds` (Nr) and
//! `--seed`.

use std::io::Write;
use std::path::PathBuf;

use navchain_core::{LandmarkId, RobotId, World, read_world};
use navchain_plan::{
    Chain, LandmarkGraph, LedgerOrder, PlanInputs, Planner, PlannerKind, Reliability, RscParams,
};

use crate::CliError;

#[derive(clap::Args)]
pub struct PlanArgs {
    /// World file: the peer simulator's JSON, optionally with navchain's extensions.
    #[arg(long, value_name = "FILE")]
    pub world: Option<PathBuf>,
    /// Start robot (0-based index in the world file).
    #[arg(long, value_name = "ROBOT", allow_hyphen_values = true)]
    pub from: Option<String>,
    /// Goal landmark (0-based index in the world file).
    #[arg(long, value_name = "LANDMARK", allow_hyphen_values = true)]
    pub to: Option<String>,
    /// Planner: bfs (fewest hops), rsc (Randomly Shortened Chain), pos (most reliable).
    #[arg(long, value_name = "bfs|rsc|pos")]
    pub planner: Option<String>,
    /// Keep every common landmark of each hop.
    #[arg(long)]
    pub robust: bool,
    /// Output format: json or table.
    #[arg(long, value_name = "json|table", default_value = "json")]
    pub format: String,
    /// rsc: shortcut attempts per round (Ns).
    #[arg(long, value_name = "NS", default_value_t = RscParams::default().shortcuts)]
    pub shortcuts: u32,
    /// rsc: refinement rounds (Nr).
    #[arg(long, value_name = "NR", default_value_t = RscParams::default().rounds)]
    pub rounds: u32,
    /// rsc: seed of the random shortcuts.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub seed: u64,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Format {
    Json,
    Table,
}

/// An argument that must be given.
fn required<T: Clone>(value: &Option<T>, flag: &str, what: &str) -> Result<T, CliError> {
    value
        .clone()
        .ok_or_else(|| CliError::input(format!("{flag} is required: {what}")))
}

/// An id argument: a non-negative integer.
fn parse_index(text: &str, flag: &str) -> Result<u32, CliError> {
    text.trim().parse::<u32>().map_err(|_| {
        CliError::input(format!(
            "{flag} {text}: expected a 0-based index (a non-negative integer)"
        ))
    })
}

pub fn run(args: PlanArgs) -> Result<(), CliError> {
    let path = required(&args.world, "--world", "the world file to plan in")?;
    let from = required(&args.from, "--from", "the start robot's index")?;
    let to = required(&args.to, "--to", "the goal landmark's index")?;
    let planner = required(&args.planner, "--planner", "one of bfs, rsc, pos")?;
    let kind: PlannerKind = planner
        .parse()
        .map_err(|e| CliError::input(format!("--planner: {e}")))?;
    let format = match args.format.as_str() {
        "json" => Format::Json,
        "table" => Format::Table,
        other => {
            return Err(CliError::input(format!(
                "--format {other}: expected json or table"
            )));
        }
    };
    let start = RobotId(parse_index(&from, "--from")?);
    let goal = LandmarkId(parse_index(&to, "--to")?);
    let rsc = RscParams {
        shortcuts: args.shortcuts,
        rounds: args.rounds,
        seed: args.seed,
    };
    rsc.validate()
        .map_err(|e| CliError::input(format!("--shortcuts/--rounds: {e}")))?;

    let name = path.display().to_string();
    let world = read_world(&path).map_err(CliError::input)?;
    super::check_world_robots(&world, &name, super::WORLD_ROBOTS_MAX, "`plan`")?;
    check_ids(&world, &name, start, goal)?;
    let (graph, inputs) = build(&world, &name, rsc)?;
    let mut planner = Planner::new(graph.robots());
    let chain = planner
        .plan(&graph, &inputs, kind, args.robust, start, goal)
        .map_err(|e| CliError::input(format!("{name}: {e}")))?;
    let text = match format {
        Format::Json => json(chain.as_ref()),
        Format::Table => table(
            &graph,
            &inputs,
            kind,
            args.robust,
            start,
            goal,
            chain.as_ref(),
        ),
    };
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .map_err(|e| CliError::run(format!("cannot write the route: {e}")))
}

fn check_ids(world: &World, name: &str, start: RobotId, goal: LandmarkId) -> Result<(), CliError> {
    if start.index() >= world.robots.len() {
        return Err(CliError::input(format!(
            "--from {}: {name} has {} robots (indices 0..{})",
            start.0,
            world.robots.len(),
            world.robots.len().saturating_sub(1)
        )));
    }
    if goal.index() >= world.landmarks.len() {
        return Err(CliError::input(format!(
            "--to {}: {name} has {} landmarks (indices 0..{})",
            goal.0,
            world.landmarks.len(),
            world.landmarks.len().saturating_sub(1)
        )));
    }
    Ok(())
}

/// The graph with the world's distinctiveness, and the pos costs from its stakes and alpha.
fn build(
    world: &World,
    name: &str,
    rsc: RscParams,
) -> Result<(LandmarkGraph, PlanInputs), CliError> {
    let bad = |e: navchain_plan::PlanError| CliError::input(format!("{name}: {e}"));
    let recognitions = world.recognitions();
    let graph =
        LandmarkGraph::with_distinctiveness(&recognitions, &world.distinctiveness).map_err(bad)?;
    let reliability = Reliability::new(&graph, &world.stakes, &world.alpha()).map_err(bad)?;
    let order = LedgerOrder::identity(graph.robots());
    Ok((
        graph,
        PlanInputs {
            reliability,
            order,
            rsc,
        },
    ))
}

fn json(chain: Option<&Chain>) -> String {
    let ids = |v: Vec<u32>| serde_json::Value::from(v);
    let mut doc = serde_json::Map::new();
    doc.insert("found".into(), chain.is_some().into());
    let (robots, landmarks) = match chain {
        Some(c) => (
            c.robots.iter().map(|r| r.0).collect(),
            c.landmarks.iter().map(|l| l.0).collect(),
        ),
        None => (Vec::new(), Vec::new()),
    };
    doc.insert("robots".into(), ids(robots));
    doc.insert("landmarks".into(), ids(landmarks));
    if let Some(c) = chain.filter(|c| c.is_robust()) {
        let hops: Vec<serde_json::Value> = c
            .hop_landmarks
            .iter()
            .map(|h| ids(h.iter().map(|l| l.0).collect()))
            .collect();
        doc.insert("hop_landmarks".into(), hops.into());
    }
    format!("{}\n", serde_json::Value::Object(doc))
}

fn table(
    graph: &LandmarkGraph,
    inputs: &PlanInputs,
    kind: PlannerKind,
    robust: bool,
    start: RobotId,
    goal: LandmarkId,
    chain: Option<&Chain>,
) -> String {
    let variant = if robust { " (robust)" } else { "" };
    let mut out = format!("planner {kind}{variant}: {start} -> {goal}\n");
    let Some(chain) = chain else {
        out.push_str("no route: no robot reachable from the start sees the goal\n");
        return out;
    };
    let reliability = inputs.reliability.chain_reliability(graph, chain);
    out.push_str(&format!(
        "hops {}, route reliability {reliability:.4}\n",
        chain.hops()
    ));
    out.push_str(&format!(
        "{:>4}  {:>6}  {:>8}  {}\n",
        "hop", "robot", "landmark", "to"
    ));
    for (i, (r, l)) in chain.robots.iter().zip(&chain.landmarks).enumerate() {
        let next = chain
            .robots
            .get(i + 1)
            .map_or_else(|| "goal".to_string(), |n| n.to_string());
        let mut line = format!("{i:>4}  {:>6}  {:>8}  {next}", r.to_string(), l.to_string());
        if let Some(alternatives) = chain.hop_landmarks.get(i).filter(|h| h.len() > 1) {
            let rest: Vec<String> = alternatives.iter().skip(1).map(|l| l.to_string()).collect();
            line.push_str(&format!("  (also {})", rest.join(" ")));
        }
        out.push_str(&line);
        out.push('\n');
    }
    out
}
