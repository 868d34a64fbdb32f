//! Where a run's ledger lives: [`TeamLedger`] is what the run loop and its hooks ask of it, so
//! one loop drives either the team's engines in this process (`ledger_host::LedgerHost`, on the
//! deterministic simulated network) or a team of real node processes through their robot API
//! (`live::LiveTeam`, `navchain testnet --scenario`). [`LedgerRecord`] is what a run keeps of
//! its ledger for the report, the chain export and the plots.

use std::time::Duration;

use navchain_core::{Point, Recognition};
use navchain_ledger::block::CertifiedBlock;
use navchain_ledger::state::State;
use navchain_ledger::tx::NavOutcome;
use navchain_ledger::verify::Verified;
use navchain_plan::{Chain, PlannerKind, RscParams};

use crate::error::SimError;

/// One finalized block's consensus figures, as the run measures them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FinalStat {
    pub height: u64,
    /// The round whose precommits made it final.
    pub round: u32,
    /// The run tick at which it was first seen final.
    pub final_tick: u64,
}

/// What the run loop and its hooks ask of the team's ledger.
pub trait TeamLedger {
    /// The state after the last finalized block (what every honest robot agrees on).
    fn state(&self) -> &State;

    /// Each `(robot, recognitions, position)` observes at `tick`; returns how many were sent.
    fn submit_observes(&mut self, tick: u64, observes: Vec<(u32, Vec<Recognition>, Point)>) -> u32;

    /// Each `(helper, helped, landmarks)` assists at `tick`; returns how many were sent. A
    /// team of real nodes agrees on its Assists by itself (the robots' nodes ask each other),
    /// so it sends none from here.
    fn submit_assists(&mut self, tick: u64, assists: Vec<(u32, u32, Vec<u32>)>) -> u32;

    /// A navigation outcome of robot `outcome.robot`.
    fn submit_nav_outcome(&mut self, outcome: NavOutcome) -> Result<(), SimError>;

    /// A route from `navigator` to `goal` on the finalized state (`None`: no route).
    fn plan(
        &mut self,
        navigator: u32,
        goal: u32,
        kind: PlannerKind,
        robust: bool,
        rsc: RscParams,
    ) -> Result<Option<Chain>, SimError>;

    /// Runs the team through run tick `tick` (inclusive).
    fn run_until(&mut self, tick: u64) -> Result<(), SimError>;

    /// The finalized blocks not handed out yet, in height order.
    fn new_blocks(&mut self) -> Vec<Verified<CertifiedBlock>>;

    /// The consensus figures of every finalized block so far.
    fn final_stats(&self) -> Vec<FinalStat>;

    /// Transactions sent from the run that can still become final.
    fn pending(&self) -> usize;

    /// The loop whose ground truth a robot's observation on the ledger was made from, given
    /// the observation's tick (`None` when the run did not make it).
    fn observation_loop(
        &self,
        robot: u32,
        observed_tick: u64,
        ticks_per_loop: u64,
    ) -> Option<usize>;

    /// Subtracted from a block's logical timestamp to get a run tick (0 in process; real
    /// nodes count ticks from the Unix epoch).
    fn tick_offset(&self) -> u64;

    /// Wall-clock time the run spent signing for its robots.
    fn signing_time(&self) -> Duration;

    /// Ends the run and keeps what the outputs need.
    fn finish(&mut self) -> Result<LedgerRecord, SimError>;
}

/// What a run keeps of its ledger.
#[derive(Clone, Debug)]
pub struct LedgerRecord {
    /// The state at genesis and after the last finalized block.
    pub genesis: State,
    pub state: State,
    /// Every finalized block, in order.
    pub chain: Vec<Verified<CertifiedBlock>>,
    pub submitted: usize,
    /// Submitted and not in a final block; of those, still valid (pending) and never (stale).
    pub unfinalized: usize,
    pub pending: usize,
    pub stale: usize,
    pub safety_violations: usize,
    pub honest_chains_agree: bool,
    pub evidence_found: usize,
    pub messages_sent: u64,
    pub messages_dropped: u64,
    /// Lowest and highest finalized height over honest nodes.
    pub honest_heights: (u64, u64),
    /// A team of real nodes only: whether every node's store holds one chain.
    pub chains_agree: Option<bool>,
    /// A team of real nodes only: what ran where (report.json `live`).
    pub live: Option<serde_json::Value>,
}

impl LedgerRecord {
    /// chain.jsonl: the ledger's export of every final block with its certificate, one line
    /// per block (docs/FORMAT.md), replayed from genesis so each certificate is checked against
    /// the committee that voted. Signatures were checked where the blocks entered the run.
    pub fn chain_jsonl(&self) -> Result<String, SimError> {
        let mut out = Vec::new();
        self.write_chain_jsonl(&mut out, std::path::Path::new("chain.jsonl"))?;
        String::from_utf8(out).map_err(|error| SimError::Ledger {
            context: "chain.jsonl".to_string(),
            reason: error.to_string(),
        })
    }

    /// [`LedgerRecord::chain_jsonl`] written line by line to `out` (the file at `path`, named
    /// in errors), so the whole text is never held at once.
    pub fn write_chain_jsonl(
        &self,
        out: &mut impl std::io::Write,
        path: &std::path::Path,
    ) -> Result<(), SimError> {
        let mut exporter = navchain_ledger::export::Exporter::new(self.genesis.clone());
        for certified in &self.chain {
            // The transaction texts of a block in parallel on every core (the exporter's replay
            // of the chain stays in order).
            let line = exporter
                .certified_line_with(certified, &|count, text| {
                    use rayon::prelude::*;
                    (0..count).into_par_iter().map(text).collect()
                })
                .map_err(|error| export_failed(certified.block.height(), &error))?;
            out.write_all(line.as_bytes())
                .and_then(|()| out.write_all(b"\n"))
                .map_err(|error| SimError::output(path, error))?;
        }
        Ok(())
    }
}

/// The error of exporting block `height` to chain.jsonl.
pub(crate) fn export_failed(height: u64, error: &impl std::fmt::Display) -> SimError {
    SimError::Ledger {
        context: format!("export block {height}"),
        reason: error.to_string(),
    }
}
