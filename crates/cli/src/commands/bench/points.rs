//! The measured points of `navchain bench scale`: a simulator run, a simulated committee, a
//! load test of real nodes, each turned into one CSV row.
//!
//! - a simulator point is `navchain sim` on a generated scenario, as a child process
//!   ([`super::child`]), so its peak memory is its own; its phases come from its timings.json,
//!   its ledger bytes from its chain.jsonl;
//! - a committee point runs the simulated network (`navchain_simnet`) in this process: wall
//!   time per block, messages and signature checks per block, and the certificate's bytes;
//! - a node point is `navchain testnet --nodes N --rate R --duration D` as a child process, read
//!   back from its testnet.json.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use navchain_ledger::codec::Encode;
use navchain_ledger::export::Exporter;
use navchain_simnet::{NetConfig, Simnet, team_setup};
use serde::Deserialize;

use super::child::{self, ChildCost};
use crate::CliError;

/// Wall time of one simulator tick at the paper's pace: run.mcap's log time is tick x 0.1 s,
/// and `navchain testnet --scenario` runs a tick in 100 ms.
pub const TICK_S: f64 = 0.1;
/// Ticks per loop in every generated scenario: the paper's (a robot observes and assists once
/// per loop, every 2 s).
pub const TICKS_PER_LOOP: u32 = 20;
/// T of every generated scenario: the paper's (a block 8 ticks after the last at the latest).
pub const BLOCK_TICKS: u32 = 8;
/// Side of the world per square root of a robot: the `large` scenario's density (10,000
/// robots in 2000 x 2000), kept for every team size so that each robot's neighbourhood is
/// the same and only the team grows.
pub const SIDE_PER_SQRT_ROBOT_M: f64 = 20.0;
/// Most wall time of one simulator child.
pub const SIM_TIMEOUT: Duration = Duration::from_secs(20 * 60);
/// Wall time a testnet child may take beyond its feeding: node start-up, the drain (at most
/// 60 s) and the stop.
pub const TESTNET_SLACK: Duration = Duration::from_secs(180);
/// Tag of a precommit's signed message (`_NAVCHAIN_VOTE` and its NUL), docs/FORMAT.md
/// section 7: chain.jsonl's vote `message` is this tag, then the vote's bytes.
const VOTE_TAG_BYTES: usize = 15;

/// The scenario TOML of a generated team of `robots` (the `large` scenario's three types, in
/// its 40/30/30 mix) and `landmarks` landmarks in a square world of the `large` density, at
/// the paper's cadence: loops of 20 ticks, T = 8, B = the block bound.
pub fn scenario_toml(robots: u32, landmarks: u32, loops: u32) -> String {
    let drones = robots * 3 / 10;
    let legged = robots * 3 / 10;
    let rovers = robots - drones - legged;
    let side = side_m(robots);
    let block_txs = navchain_ledger::block::BLOCK_TXS_MAX;
    // A pool holds at least one full block (the scenario check), and 20 transactions per robot.
    let mempool = robots.saturating_mul(20).clamp(block_txs, 1_000_000);
    format!(
        r#"name = "scale-r{robots}-l{landmarks}"
description = "navchain bench scale: {robots} robots, {landmarks} landmarks"
seed = 1
loops = {loops}
ticks_per_loop = {TICKS_PER_LOOP}

[world]
width = {side:.1}
height = {side:.1}
landmarks = {landmarks}
walls = 0

[[robot_types]]
name = "rover"
count = {rovers}
range = 15.0
recognition_probability = 0.9
quality = {{ model = "uniform", min = 0.4, max = 1.0, noise = 0.05 }}
speed = 5.0
stake = 100

[[robot_types]]
name = "drone"
count = {drones}
range = 20.0
recognition_probability = 0.8
quality = {{ model = "uniform", min = 0.2, max = 0.9, noise = 0.1 }}
speed = 10.0
stake = 60

[[robot_types]]
name = "legged"
count = {legged}
range = 12.0
recognition_probability = 0.95
quality = {{ model = "distance", min = 0.5, max = 1.0, noise = 0.03 }}
speed = 3.0
stake = 80

[motion]
model = "random_waypoint"
waypoint_radius = 50.0

[recognition]
recognitions_max = 32

[ledger]
block_txs = {block_txs}
block_ticks = {BLOCK_TICKS}
mempool_capacity = {mempool}
committee = 100
assist_common_min = 3

[network]
latency_min = 1
latency_max = 1

[output]
plots = false
mcap = false
"#
    )
}

/// The world's side for a team of `robots`.
pub fn side_m(robots: u32) -> f64 {
    SIDE_PER_SQRT_ROBOT_M * f64::from(robots).sqrt()
}

/// One simulator run.
#[derive(Clone, Debug, Default)]
pub struct SimPoint {
    pub robots: u32,
    pub landmarks: u32,
    pub loops: u32,
    pub cost: ChildCost,
    pub setup_s: f64,
    pub recognition_s: f64,
    pub scoring_s: f64,
    pub signing_s: f64,
    pub ledger_s: f64,
    pub io_s: f64,
    pub blocks: u64,
    pub transactions: u64,
    /// Canonical bytes of every finalized block with its certificate (what a node stores and
    /// sends), summed over the chain.
    pub ledger_bytes: u64,
    /// Signatures on the finalized transactions.
    pub signatures: u64,
    /// Bytes of chain.jsonl itself (hex and decoded fields: about 3 to 4 times the above).
    pub chain_jsonl_bytes: u64,
}

impl SimPoint {
    /// Simulated seconds in which the robots worked: the loops, not the drain after them.
    pub fn simulated_s(&self) -> f64 {
        f64::from(self.loops) * f64::from(TICKS_PER_LOOP) * TICK_S
    }

    pub fn bytes_per_block(&self) -> f64 {
        if self.blocks == 0 {
            return 0.0;
        }
        self.ledger_bytes as f64 / self.blocks as f64
    }

    /// Ledger bytes each robot adds per hour at this cadence.
    pub fn bytes_per_robot_hour(&self) -> f64 {
        let seconds = self.simulated_s();
        if seconds <= 0.0 || self.robots == 0 {
            return 0.0;
        }
        self.ledger_bytes as f64 / f64::from(self.robots) / seconds * 3600.0
    }
}

#[derive(Deserialize)]
struct ReportFields {
    blocks: u64,
    transactions: u64,
}

#[derive(Deserialize)]
struct TimingFields {
    setup: f64,
    recognition: f64,
    scoring: f64,
    signing: f64,
    ledger: f64,
    io: f64,
}

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::run(format!("{}: {e}", path.display())))?;
    serde_json::from_str(&text).map_err(|e| CliError::run(format!("{}: {e}", path.display())))
}

/// Runs `navchain sim` on `scenario` (a file or a built-in name) into `dir`, and reads its
/// outputs back. `loops` is the scenario's, for the per-hour figures.
pub fn sim_point(
    exe: &Path,
    work: &Path,
    name: &str,
    scenario: &str,
    robots: u32,
    landmarks: u32,
    loops: u32,
) -> Result<SimPoint, CliError> {
    let dir = work.join(name);
    let args: Vec<String> = vec![
        "sim".into(),
        "--scenario".into(),
        scenario.into(),
        "--out".into(),
        dir.display().to_string(),
        "--quiet".into(),
    ];
    let cost = child::run_measured(exe, &args, work, name, SIM_TIMEOUT)?;
    if cost.exit_code != Some(0) {
        return Err(CliError::run(format!(
            "{name}: navchain sim failed (exit {:?}): {}",
            cost.exit_code,
            child::stderr_excerpt(work, name)
        )));
    }
    let report: ReportFields = read_json(&dir.join("report.json"))?;
    let timings: TimingFields = read_json(&dir.join("timings.json"))?;
    let chain = dir.join("chain.jsonl");
    let count = chain_bytes(&chain)?;
    if count.lines != report.blocks || count.transactions != report.transactions {
        return Err(CliError::run(format!(
            "{}: {} blocks and {} transactions, but report.json has {} and {}",
            chain.display(),
            count.lines,
            count.transactions,
            report.blocks,
            report.transactions
        )));
    }
    let chain_jsonl_bytes = std::fs::metadata(&chain).map(|m| m.len()).unwrap_or(0);
    // A large run's chain is hundreds of MB: keep the work folder small.
    let _ = std::fs::remove_file(&chain);
    Ok(SimPoint {
        robots,
        landmarks,
        loops,
        cost,
        setup_s: timings.setup,
        recognition_s: timings.recognition,
        scoring_s: timings.scoring,
        signing_s: timings.signing,
        ledger_s: timings.ledger,
        io_s: timings.io,
        blocks: report.blocks,
        transactions: report.transactions,
        ledger_bytes: count.bytes,
        signatures: count.signatures,
        chain_jsonl_bytes,
    })
}

#[derive(Deserialize)]
struct LineTx {
    bytes: String,
    signatures: Vec<serde::de::IgnoredAny>,
}

#[derive(Deserialize)]
struct LineVote {
    message: String,
}

#[derive(Deserialize)]
struct LineCertificate {
    votes: Vec<LineVote>,
}

#[derive(Deserialize)]
struct ChainLine {
    header_bytes: String,
    transactions: Vec<LineTx>,
    certificate: Option<LineCertificate>,
}

/// The canonical size of a `CertifiedBlock` (docs/FORMAT.md sections 4, 6 and 7) from one
/// chain.jsonl line: the block's version byte, its header, the transaction count and each
/// signed transaction, then the certificate (version, height, round, block hash, vote count,
/// each vote's bytes and signature). [`check_line_size`] holds this against the encoder.
fn line_bytes(line: &ChainLine) -> u64 {
    let hex = |s: &String| (s.len() / 2) as u64;
    let block = 1
        + hex(&line.header_bytes)
        + 4
        + line.transactions.iter().map(|t| hex(&t.bytes)).sum::<u64>();
    let certificate = line.certificate.as_ref().map_or(0, |c| {
        1 + 8
            + 4
            + 32
            + 4
            + c.votes
                .iter()
                .map(|v| hex(&v.message).saturating_sub(VOTE_TAG_BYTES as u64) + 64)
                .sum::<u64>()
    });
    block + certificate
}

/// What a chain.jsonl holds, counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ChainCount {
    /// Canonical bytes of every certified block, summed.
    pub bytes: u64,
    pub lines: u64,
    pub transactions: u64,
    /// Signatures on the transactions (an Assist has two).
    pub signatures: u64,
}

/// Counts a chain.jsonl.
pub fn chain_bytes(path: &Path) -> Result<ChainCount, CliError> {
    use std::io::BufRead;
    let file =
        std::fs::File::open(path).map_err(|e| CliError::run(format!("{}: {e}", path.display())))?;
    let mut count = ChainCount::default();
    for (index, line) in std::io::BufReader::new(file).lines().enumerate() {
        let line = line.map_err(|e| CliError::run(format!("{}: {e}", path.display())))?;
        if line.trim().is_empty() {
            continue;
        }
        let parsed: ChainLine = serde_json::from_str(&line)
            .map_err(|e| CliError::run(format!("{} line {}: {e}", path.display(), index + 1)))?;
        count.bytes += line_bytes(&parsed);
        count.lines += 1;
        count.transactions += parsed.transactions.len() as u64;
        count.signatures += parsed
            .transactions
            .iter()
            .map(|t| t.signatures.len() as u64)
            .sum::<u64>();
    }
    Ok(count)
}

/// Checks [`line_bytes`] on one exported line against the encoder's own length of the same
/// certified block; an error names both.
fn check_line_size(line: &str, encoded: usize, height: u64) -> Result<(), CliError> {
    let parsed: ChainLine = serde_json::from_str(line)
        .map_err(|e| CliError::run(format!("exported line of height {height}: {e}")))?;
    let from_json = line_bytes(&parsed);
    if from_json != encoded as u64 {
        return Err(CliError::run(format!(
            "height {height}: {from_json} bytes counted from chain.jsonl, {encoded} from the encoder (the size count is wrong)"
        )));
    }
    Ok(())
}

/// One simulated committee.
#[derive(Clone, Debug, Default)]
pub struct CommitteePoint {
    pub committee: usize,
    pub heights: u64,
    pub setup_s: f64,
    pub ms_per_block: f64,
    pub messages_per_block: f64,
    pub signature_checks_per_block: f64,
    /// Mean canonical bytes of a certificate over the chain.
    pub certificate_bytes: f64,
    pub votes_per_certificate: f64,
    /// Mean canonical bytes of an (empty) certified block: header and certificate.
    pub certified_block_bytes: f64,
    /// The bench process's own memory high-water mark (`VmHWM`) after this point, bytes. The
    /// committees run in increasing size in this process, so for the largest one so far it is
    /// that committee's peak (with the bench's own few MiB).
    pub process_peak_rss_bytes: u64,
}

/// Runs a committee of `committee` members (every robot a member, equal stake, no loss, empty
/// blocks) for `heights` heights, as `cargo bench -p navchain-simnet --bench finality --
/// committee` does.
pub fn committee_point(committee: usize, heights: u64) -> Result<CommitteePoint, CliError> {
    let started = Instant::now();
    let mut setup = team_setup(&vec![10; committee], NetConfig::default());
    setup.ledger.committee_size = committee as u32;
    let mut simnet =
        Simnet::new(setup).map_err(|e| CliError::run(format!("committee {committee}: {e}")))?;
    let setup_s = started.elapsed().as_secs_f64();
    let started = Instant::now();
    let reached = simnet.run_until_height(heights, 1_000 * heights.max(1));
    let elapsed = started.elapsed().as_secs_f64();
    if !reached {
        return Err(CliError::run(format!(
            "committee {committee}: {heights} heights not final within {} ticks (height {})",
            1_000 * heights.max(1),
            simnet.min_honest_height()
        )));
    }
    let done = simnet.min_honest_height().max(1);
    let (sent, _) = simnet.message_counts();
    let (checks, _) = simnet.signature_counts();
    let mut exporter = Exporter::new(simnet.genesis_state().clone());
    let (mut cert_bytes, mut votes, mut block_bytes) = (0usize, 0usize, 0usize);
    let chain = simnet.follower_chain();
    for certified in chain {
        cert_bytes += certified.certificate.to_bytes().len();
        votes += certified.certificate.votes.len();
        let encoded = certified.to_bytes().len();
        block_bytes += encoded;
        let line = exporter
            .certified_line(certified)
            .map_err(|e| CliError::run(format!("committee {committee}: export: {e}")))?;
        check_line_size(&line, encoded, certified.block.height())?;
    }
    let blocks = chain.len().max(1) as f64;
    Ok(CommitteePoint {
        committee,
        heights: done,
        setup_s,
        ms_per_block: elapsed * 1e3 / done as f64,
        messages_per_block: sent as f64 / done as f64,
        signature_checks_per_block: checks as f64 / done as f64,
        certificate_bytes: cert_bytes as f64 / blocks,
        votes_per_certificate: votes as f64 / blocks,
        certified_block_bytes: block_bytes as f64 / blocks,
        process_peak_rss_bytes: child::vm_hwm_bytes(std::process::id()).unwrap_or(0),
    })
}

/// One load test of real nodes.
#[derive(Clone, Debug, Default)]
pub struct NodePoint {
    pub nodes: usize,
    pub rate: u64,
    pub duration_s: f64,
    pub wall_s: f64,
    pub p50_ms: Option<u64>,
    pub p99_ms: Option<u64>,
    pub committed_tx_per_s: f64,
    pub txs_final: u64,
    pub blocks: u64,
    pub chains_agree: bool,
    /// Largest resident memory of any node (sampled each second by the testnet), bytes.
    pub node_rss_max_bytes: u64,
    /// The testnet's own failures (empty when it passed).
    pub failures: Vec<String>,
}

#[derive(Deserialize)]
struct RssFields {
    max: u64,
}

#[derive(Deserialize)]
struct TestnetFields {
    finality_ms_p50: Option<u64>,
    finality_ms_p99: Option<u64>,
    tx_per_s: f64,
    txs_final: u64,
    blocks: u64,
    chains_agree: bool,
    #[serde(default)]
    rss_kb: Vec<RssFields>,
    #[serde(default)]
    failures: Vec<String>,
}

/// Runs `navchain testnet --nodes N --rate R --duration D --out work/NAME` and reads its
/// testnet.json. A run that failed its own checks (exit 1) still gives a point, with its
/// failures; one that wrote nothing is an error.
pub fn node_point(
    exe: &Path,
    work: &Path,
    nodes: usize,
    rate: u64,
    duration_s: f64,
) -> Result<NodePoint, CliError> {
    let name = format!("testnet-n{nodes}-r{rate}");
    let dir: PathBuf = work.join(&name);
    let args: Vec<String> = vec![
        "testnet".into(),
        "--nodes".into(),
        nodes.to_string(),
        "--rate".into(),
        rate.to_string(),
        "--duration".into(),
        format!("{duration_s}"),
        "--out".into(),
        dir.display().to_string(),
    ];
    let timeout = Duration::from_secs_f64(duration_s) + TESTNET_SLACK;
    let cost = child::run_measured(exe, &args, work, &name, timeout)?;
    let path = dir.join("testnet.json");
    if !path.exists() {
        return Err(CliError::run(format!(
            "{name}: navchain testnet wrote no testnet.json (exit {:?}): {}",
            cost.exit_code,
            child::stderr_excerpt(work, &name)
        )));
    }
    let report: TestnetFields = read_json(&path)?;
    let point = NodePoint {
        nodes,
        rate,
        duration_s,
        wall_s: cost.wall_s,
        p50_ms: report.finality_ms_p50,
        p99_ms: report.finality_ms_p99,
        committed_tx_per_s: report.tx_per_s,
        txs_final: report.txs_final,
        blocks: report.blocks,
        chains_agree: report.chains_agree,
        node_rss_max_bytes: report.rss_kb.iter().map(|r| r.max).max().unwrap_or(0) * 1024,
        failures: report.failures,
    };
    // The nodes' stores and logs are not needed once read.
    let _ = std::fs::remove_dir_all(&dir);
    Ok(point)
}

/// Signatures per second the ledger checks on one core, measured here: `KeyBook::verify_all`
/// (one ed25519 batch, as a node checks a block) over `SIGNATURES` signed `Observe`s, the
/// median of `REPEATS` runs. The yardstick the extrapolation holds the team's rate against.
pub fn signature_checks_per_s() -> f64 {
    use navchain_core::{LandmarkId, Quality, Recognition, RobotId};
    use navchain_ledger::crypto::Keypair;
    use navchain_ledger::tx::{Observe, Transaction, TxBody};
    use navchain_ledger::verify::KeyBook;
    const SIGNATURES: usize = 4_096;
    const KEYS: u32 = 64;
    const REPEATS: usize = 5;
    let keys: Vec<Keypair> = (0..KEYS).map(navchain_simnet::team_key).collect();
    let Ok(book) = KeyBook::new(&keys.iter().map(Keypair::public).collect::<Vec<_>>()) else {
        return 0.0;
    };
    let txs: Vec<_> = (0..SIGNATURES)
        .map(|i| {
            let robot = i as u32 % KEYS;
            Transaction {
                nonce: (i as u32 / KEYS) as u64,
                body: TxBody::Observe(Observe {
                    robot: RobotId(robot),
                    tick: 0,
                    recognitions: (0..16)
                        .map(|l| Recognition::new(LandmarkId(l * 7 + i as u32 % 7), Quality(5_000)))
                        .collect(),
                }),
            }
            .sign(&keys[robot as usize], None)
        })
        .collect();
    let mut rates: Vec<f64> = (0..REPEATS)
        .filter_map(|_| {
            let batch = txs.clone();
            let started = Instant::now();
            let good = book.verify_all(batch).iter().filter(|r| r.is_ok()).count();
            let elapsed = started.elapsed().as_secs_f64();
            (good == SIGNATURES && elapsed > 0.0).then(|| SIGNATURES as f64 / elapsed)
        })
        .collect();
    rates.sort_by(f64::total_cmp);
    rates.get(rates.len() / 2).copied().unwrap_or(0.0)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    // The generated scenario is one the simulator accepts, with the asked-for team and world,
    // for a small team and for the largest the bench allows.
    #[test]
    fn generated_scenarios_parse() {
        for (robots, landmarks) in [(10, 100), (1_000, 1_000_000), (20_000, 200_000)] {
            let text = scenario_toml(robots, landmarks, 3);
            let scenario = navchain_sim::scenario::parse(&text, "generated").unwrap();
            let team: u32 = scenario.robot_types.iter().map(|t| t.count).sum();
            assert_eq!(team, robots);
            assert_eq!(scenario.world.landmarks, landmarks);
            assert_eq!(scenario.ticks(), 3 * u64::from(TICKS_PER_LOOP));
        }
    }

    // The ledger checks the signatures it is given: every one of the batch is good, so the
    // rate is positive (0 means a signature failed).
    #[test]
    fn signature_rate_is_measured() {
        assert!(signature_checks_per_s() > 0.0);
    }

    // A committee's certified blocks, counted from their exported lines, have exactly the
    // encoder's length (check_line_size runs inside committee_point and fails it otherwise),
    // and a certificate carries a quorum of votes.
    #[test]
    fn committee_point_counts_bytes_as_the_encoder() {
        let point = committee_point(4, 2).unwrap();
        assert!(point.heights >= 2);
        assert!(point.votes_per_certificate >= 3.0, "{point:?}");
        assert!(point.certificate_bytes > 3.0 * 64.0, "{point:?}");
        assert!(point.certified_block_bytes > point.certificate_bytes + 121.0);
    }
}
