//! report.json, metrics.csv and the closing comparison with the paper.
//!
//! report.json holds only what the scenario and seed determine (no wall-clock times, no
//! paths), so two runs of one scenario and seed write byte-identical files. Wall-clock phase
//! times go to timings.json.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use crate::error::SimError;
use crate::run::RunResult;

/// The paper's figures (section IV) that the closing table compares against.
pub mod paper {
    pub const BLOCKS: u64 = 45;
    pub const TRANSACTIONS: u64 = 458;
    pub const COMMON_MIN: u32 = 0;
    pub const COMMON_MAX: u32 = 5;
    pub const PROPOSER_MAX: u64 = 9;
    pub const PROPOSER_MIN: u64 = 1;
}

#[derive(Serialize)]
pub struct Report {
    pub scenario: String,
    pub scenario_source: String,
    pub description: String,
    pub seed: u64,
    /// The chain's identity, hex: blake3 of the genesis and ledger rules of genesis.json
    /// (docs/FORMAT.md section 5), the `parent` of chain.jsonl's first line.
    pub genesis_hash: String,
    pub robots: usize,
    pub landmarks: usize,
    pub walls: usize,
    pub loops: u32,
    pub ticks_per_loop: u32,
    pub end_tick: u64,
    pub robot_types: Vec<TypeSummary>,
    pub blocks: u64,
    pub empty_blocks: u64,
    pub transactions: u64,
    pub transactions_by_kind: BTreeMap<String, u64>,
    pub transactions_submitted: usize,
    pub transactions_unfinalized: usize,
    /// Unfinalized because another transaction of the author took the nonce: these can never
    /// apply (0 in a run: `Evidence` is outside the nonce sequence).
    pub transactions_stale: usize,
    /// Unfinalized but still valid: the run ended before a block took them.
    pub transactions_pending: usize,
    pub common_landmarks: MinMax,
    pub common_landmarks_per_loop: Vec<LoopCommon>,
    pub proposer_counts: Vec<u64>,
    pub navigability_series: Vec<NavPoint>,
    pub stakes_initial: Vec<f64>,
    pub stakes_final: Vec<f64>,
    pub safety_violations: usize,
    pub honest_chains_agree: bool,
    /// A team of real nodes (`navchain testnet --scenario`): whether every node's store holds
    /// one chain. Absent for an in-process run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chains_agree: Option<bool>,
    pub evidence_found: usize,
    pub slashes: usize,
    pub byzantine: Vec<ByzantineSummary>,
    pub events: Vec<String>,
    pub network: NetworkSummary,
    pub ledger: LedgerSummary,
    pub hooks: BTreeMap<String, serde_json::Value>,
    /// A team of real nodes only: the processes, their tick and what the run sent them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub live: Option<serde_json::Value>,
}

#[derive(Serialize)]
pub struct TypeSummary {
    pub name: String,
    pub robots: Vec<u32>,
    pub range: f64,
    pub recognition_probability: f64,
    pub speed: f64,
    pub stake: u64,
}

#[derive(Serialize, Clone, Copy)]
pub struct MinMax {
    pub min: u32,
    pub max: u32,
}

#[derive(Serialize)]
pub struct LoopCommon {
    #[serde(rename = "loop")]
    pub loop_index: u32,
    pub tick: u64,
    pub min: u32,
    pub max: u32,
    pub pairs_sharing: usize,
    pub observes: u32,
    pub assists: u32,
}

#[derive(Serialize)]
pub struct NavPoint {
    pub height: u64,
    pub tick: u64,
    pub mean: f64,
}

#[derive(Serialize)]
pub struct ByzantineSummary {
    pub robot: u32,
    pub behaviour: String,
}

#[derive(Serialize)]
pub struct NetworkSummary {
    pub messages_sent: u64,
    pub messages_dropped: u64,
    pub honest_height_min: u64,
    pub honest_height_max: u64,
}

#[derive(Serialize)]
pub struct LedgerSummary {
    pub block_txs: u32,
    pub block_ticks: u32,
    pub mempool_capacity: u32,
    pub committee: u32,
    pub beta: f64,
    pub alpha_window: u32,
    pub reward_helper: f64,
    pub penalty_contradicted: f64,
    pub slash_fraction: f64,
}

impl Report {
    /// Summarize a run.
    pub fn from_run(run: &RunResult) -> Report {
        let n = run.team.len();
        let mut proposer_counts = vec![0u64; n];
        for block in &run.blocks {
            if let Some(count) = proposer_counts.get_mut(block.proposer as usize) {
                *count += 1;
            }
        }
        let mut by_kind: BTreeMap<String, u64> = BTreeMap::new();
        type Field = fn(&crate::run::BlockRecord) -> u32;
        let fields: [(&str, Field); 4] = [
            ("Observe", |b| b.observe),
            ("Assist", |b| b.assist),
            ("NavOutcome", |b| b.nav_outcome),
            ("Evidence", |b| b.evidence),
        ];
        for (name, value) in fields {
            by_kind.insert(
                name.to_string(),
                run.blocks.iter().map(|b| u64::from(value(b))).sum(),
            );
        }
        let common = MinMax {
            min: run.loops.iter().map(|l| l.common_min).min().unwrap_or(0),
            max: run.loops.iter().map(|l| l.common_max).max().unwrap_or(0),
        };
        let scenario = &run.scenario;
        let mut first = 0u32;
        let robot_types = scenario
            .robot_types
            .iter()
            .map(|kind| {
                let robots = (first..first + kind.count).collect();
                first += kind.count;
                TypeSummary {
                    name: kind.name.clone(),
                    robots,
                    range: kind.range,
                    recognition_probability: kind.recognition_probability,
                    speed: kind.speed,
                    stake: kind.stake,
                }
            })
            .collect();
        let ledger = &run.ledger;
        let (sent, dropped) = (ledger.messages_sent, ledger.messages_dropped);
        let (low, high) = ledger.honest_heights;
        let state = &ledger.state;
        Report {
            scenario: scenario.name.clone(),
            scenario_source: run.source.label.clone(),
            description: scenario.description.clone(),
            seed: run.seed,
            genesis_hash: ledger.genesis.genesis_hash().to_hex(),
            robots: n,
            landmarks: run.world.landmarks.len(),
            walls: run.world.walls.len(),
            loops: scenario.loops,
            ticks_per_loop: scenario.ticks_per_loop,
            end_tick: run.end_tick,
            robot_types,
            blocks: run.blocks.len() as u64,
            empty_blocks: run.blocks.iter().filter(|b| b.txs == 0).count() as u64,
            transactions: run.blocks.iter().map(|b| u64::from(b.txs)).sum(),
            transactions_by_kind: by_kind,
            transactions_submitted: ledger.submitted,
            transactions_unfinalized: ledger.unfinalized,
            transactions_stale: ledger.stale,
            transactions_pending: ledger.pending,
            common_landmarks: common,
            common_landmarks_per_loop: run
                .loops
                .iter()
                .map(|l| LoopCommon {
                    loop_index: l.loop_index,
                    tick: l.tick,
                    min: l.common_min,
                    max: l.common_max,
                    pairs_sharing: l.pairs.len(),
                    observes: l.observes,
                    assists: l.assists,
                })
                .collect(),
            proposer_counts,
            navigability_series: run
                .blocks
                .iter()
                .map(|b| NavPoint {
                    height: b.height,
                    tick: b.tick,
                    mean: b.navigability_mean,
                })
                .collect(),
            stakes_initial: run.team.stakes().iter().map(|s| *s as f64).collect(),
            stakes_final: (0..state.robot_count())
                .map(|r| state.stake_of(navchain_core::RobotId(r)).to_f64())
                .collect(),
            safety_violations: ledger.safety_violations,
            honest_chains_agree: ledger.honest_chains_agree,
            chains_agree: ledger.chains_agree,
            evidence_found: ledger.evidence_found,
            slashes: state.slashes().len(),
            byzantine: run
                .team
                .robots
                .iter()
                .filter_map(|r| {
                    r.behaviour.map(|b| ByzantineSummary {
                        robot: r.id,
                        behaviour: format!("{b:?}").to_lowercase(),
                    })
                })
                .collect(),
            events: crate::events::Events::new(scenario).describe(),
            network: NetworkSummary {
                messages_sent: sent,
                messages_dropped: dropped,
                honest_height_min: low,
                honest_height_max: high,
            },
            ledger: LedgerSummary {
                block_txs: scenario.ledger.block_txs,
                block_ticks: scenario.ledger.block_ticks,
                mempool_capacity: scenario.ledger.mempool_capacity,
                committee: scenario.ledger.committee,
                beta: scenario.ledger.beta,
                alpha_window: scenario.ledger.alpha_window,
                reward_helper: scenario.ledger.reward_helper,
                penalty_contradicted: scenario.ledger.penalty_contradicted,
                slash_fraction: scenario.ledger.slash_fraction,
            },
            hooks: run.hook_reports.clone(),
            live: ledger.live.clone(),
        }
    }

    /// Pretty JSON with a final newline.
    pub fn to_json(&self) -> String {
        let mut text = serde_json::to_string_pretty(self).unwrap_or_else(|_| String::from("{}"));
        text.push('\n');
        text
    }

    /// The closing table: the paper's figures beside this run's.
    pub fn comparison_table(&self) -> String {
        let proposers_nonzero: Vec<u64> = self
            .proposer_counts
            .iter()
            .copied()
            .filter(|c| *c > 0)
            .collect();
        let run_max = proposers_nonzero.iter().copied().max().unwrap_or(0);
        let run_min = proposers_nonzero.iter().copied().min().unwrap_or(0);
        let rows = [
            (
                "blocks".to_string(),
                paper::BLOCKS.to_string(),
                self.blocks.to_string(),
            ),
            (
                "transactions".to_string(),
                paper::TRANSACTIONS.to_string(),
                {
                    let kind = |k: &str| self.transactions_by_kind.get(k).copied().unwrap_or(0);
                    let own = kind("Observe") + kind("Assist");
                    if own == self.transactions {
                        self.transactions.to_string()
                    } else {
                        // The paper's team only observed and assisted.
                        format!(
                            "{} ({own} Observe and Assist, {} NavOutcome, {} Evidence)",
                            self.transactions,
                            kind("NavOutcome"),
                            kind("Evidence")
                        )
                    }
                },
            ),
            (
                "common landmarks (min..max)".to_string(),
                format!("{}..{}", paper::COMMON_MIN, paper::COMMON_MAX),
                format!(
                    "{}..{}",
                    self.common_landmarks.min, self.common_landmarks.max
                ),
            ),
            (
                "proposer counts (max..min)".to_string(),
                format!("{}..{}", paper::PROPOSER_MAX, paper::PROPOSER_MIN),
                format!(
                    "{run_max}..{run_min} ({} of {} robots proposed)",
                    proposers_nonzero.len(),
                    self.robots
                ),
            ),
            (
                "safety violations".to_string(),
                "-".to_string(),
                self.safety_violations.to_string(),
            ),
        ];
        let mut rows = rows.to_vec();
        if let Some(nav) = self.hooks.get("nav") {
            let number = |key: &str| {
                nav.get(key)
                    .and_then(serde_json::Value::as_u64)
                    .unwrap_or(0)
            };
            rows.push((
                "navigation tasks reached".to_string(),
                "-".to_string(),
                format!(
                    "{} of {} ({} routes found)",
                    number("reached"),
                    number("tasks"),
                    number("found")
                ),
            ));
        }
        let width = rows.iter().map(|r| r.0.len()).max().unwrap_or(0);
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{:<width$}  {:>10}  this run ({}, seed {})",
            "figure", "paper", self.scenario, self.seed
        );
        let _ = writeln!(out, "{}", "-".repeat(width + 40));
        for (name, paper, run) in rows {
            let _ = writeln!(out, "{name:<width$}  {paper:>10}  {run}");
        }
        out
    }
}

/// metrics.csv: one row per finalized block.
pub fn metrics_csv(run: &RunResult) -> String {
    let mut out = String::from(
        "height,hash,proposer,round,tick,final_tick,txs,observe,assist,nav_outcome,evidence,navigability_mean,stake_total,stake_min,stake_max\n",
    );
    for b in &run.blocks {
        let total: f64 = b.stakes.iter().sum();
        let min = b.stakes.iter().copied().fold(f64::INFINITY, f64::min);
        let max = b.stakes.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            b.height,
            b.hash,
            b.proposer,
            b.round,
            b.tick,
            b.final_tick,
            b.txs,
            b.observe,
            b.assist,
            b.nav_outcome,
            b.evidence,
            b.navigability_mean,
            total,
            min,
            max
        );
    }
    out
}

/// Write `text` to `dir/name`.
pub fn write(dir: &Path, name: &str, text: &str) -> Result<(), SimError> {
    let path = dir.join(name);
    std::fs::write(&path, text).map_err(|error| SimError::output(&path, error))
}
