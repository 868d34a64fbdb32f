//! What `navchain bench scale` writes: `OUT/scaling/*.csv` (the measured points and the
//! fits), `OUT/scaling/*.{svg,png}` (one log-log plot per figure, each series with its fitted
//! line) and `OUT/SCALING.md` (the run, the fits, the points, and the extrapolation to
//! 100,000 robots with what breaks first).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::chart::{LogLogChart, Measured, law, significant};
use super::fit::PowerFit;
use super::points::{self, NodePoint, SimPoint};
use super::{Measurements, Plan, ScaleArgs, TARGET_ROBOTS};
use crate::CliError;

/// The folder under `--out` that holds the CSVs and plots.
pub const DATA_DIR: &str = "scaling";
/// The radio link the bandwidth line assumes per robot: 10 Mbit/s of usable throughput. An
/// assumption, not a measurement; SCALING.md says so where it uses it.
pub const LINK_BYTES_PER_S: f64 = 1_250_000.0;
/// Team sizes past this are not searched for a crossing.
const CROSSING_ROBOTS_MAX: f64 = 1e12;

const MIB: f64 = 1024.0 * 1024.0;

/// One figure: its file stem, title, axes and series.
struct Figure {
    stem: &'static str,
    title: &'static str,
    x: &'static str,
    y: &'static str,
    series: Vec<Measured>,
}

fn sim_series(points: &[SimPoint], x: impl Fn(&SimPoint) -> f64) -> [Vec<Measured>; 2] {
    let line = |label: &str, y: &dyn Fn(&SimPoint) -> f64| {
        Measured::new(label, points.iter().map(|p| (x(p), y(p))).collect())
    };
    [
        vec![
            line("wall time", &|p| p.cost.wall_s),
            line("ledger phase", &|p| p.ledger_s),
            line("signing phase", &|p| p.signing_s),
        ],
        vec![line("peak RSS (VmHWM)", &|p| {
            p.cost.peak_rss_bytes as f64 / MIB
        })],
    ]
}

fn node_series(points: &[NodePoint], x: impl Fn(&NodePoint) -> f64) -> Vec<Measured> {
    let line = |label: &str, y: &dyn Fn(&NodePoint) -> Option<u64>| {
        Measured::new(
            label,
            points
                .iter()
                .filter_map(|p| y(p).map(|v| (x(p), v as f64)))
                .collect(),
        )
    };
    vec![
        line("finality p50", &|p| p.p50_ms),
        line("finality p99", &|p| p.p99_ms),
    ]
}

fn figures(m: &Measurements) -> Vec<Figure> {
    let mut out = Vec::new();
    if !m.sim_robots.is_empty() {
        let [time, memory] = sim_series(&m.sim_robots, |p| f64::from(p.robots));
        out.push(Figure {
            stem: "sim_time_robots",
            title: "Simulator time against robots",
            x: "robots (10 landmarks per robot at one density)",
            y: "seconds",
            series: time,
        });
        out.push(Figure {
            stem: "sim_memory_robots",
            title: "Simulator peak memory against robots",
            x: "robots (10 landmarks per robot at one density)",
            y: "MiB",
            series: memory,
        });
        let ledger = |label: &str, y: &dyn Fn(&SimPoint) -> f64| {
            Measured::new(
                label,
                m.sim_robots
                    .iter()
                    .map(|p| (f64::from(p.robots), y(p)))
                    .collect(),
            )
        };
        out.push(Figure {
            stem: "ledger_bytes_block",
            title: "Ledger bytes per block at the paper's cadence",
            x: "robots",
            y: "bytes per certified block",
            series: vec![ledger("bytes per block", &SimPoint::bytes_per_block)],
        });
        out.push(Figure {
            stem: "ledger_bytes_robot_hour",
            title: "Ledger bytes per robot per hour at the paper's cadence",
            x: "robots",
            y: "bytes per robot per hour",
            series: vec![ledger(
                "bytes per robot per hour",
                &SimPoint::bytes_per_robot_hour,
            )],
        });
    }
    if !m.sim_landmarks.is_empty() {
        let [time, memory] = sim_series(&m.sim_landmarks, |p| f64::from(p.landmarks));
        let robots = m.sim_landmarks.first().map_or(0, |p| p.robots);
        let _ = robots;
        out.push(Figure {
            stem: "sim_time_landmarks",
            title: "Simulator time against landmarks",
            x: "landmarks (team and world fixed)",
            y: "seconds",
            series: time,
        });
        out.push(Figure {
            stem: "sim_memory_landmarks",
            title: "Simulator peak memory against landmarks",
            x: "landmarks (team and world fixed)",
            y: "MiB",
            series: memory,
        });
    }
    if !m.committees.is_empty() {
        let line = |label: &str, y: &dyn Fn(&points::CommitteePoint) -> f64| {
            Measured::new(
                label,
                m.committees
                    .iter()
                    .map(|p| (p.committee as f64, y(p)))
                    .collect(),
            )
        };
        out.push(Figure {
            stem: "committee_cost",
            title: "Simulated network: wall time per block against committee",
            x: "committee members (all voting)",
            y: "ms per block",
            series: vec![line("wall ms per block", &|p| p.ms_per_block)],
        });
        out.push(Figure {
            stem: "certificate_bytes",
            title: "Certificate size against committee",
            x: "committee members (all voting)",
            y: "bytes",
            // The empty certified block (header and certificate) is in committee.csv: on a log
            // axis it would sit on the certificate's line.
            series: vec![line("certificate", &|p| p.certificate_bytes)],
        });
    }
    if !m.nodes.is_empty() {
        out.push(Figure {
            stem: "finality_nodes",
            title: "Node finality against node count (loopback, one machine)",
            x: "node processes",
            y: "ms from first send to final",
            series: node_series(&m.nodes, |p| p.nodes as f64),
        });
    }
    if !m.rates.is_empty() {
        out.push(Figure {
            stem: "finality_rate",
            title: "Node finality against offered rate (loopback, one machine)",
            x: "offered tx/s",
            y: "ms from first send to final",
            series: node_series(&m.rates, |p| p.rate as f64),
        });
        out.push(Figure {
            stem: "committed_rate",
            title: "Committed against offered rate (loopback, one machine)",
            x: "offered tx/s",
            y: "committed tx/s",
            series: vec![Measured::new(
                "committed",
                m.rates
                    .iter()
                    .map(|p| (p.rate as f64, p.committed_tx_per_s))
                    .collect(),
            )],
        });
    }
    out
}

fn write_file(path: &Path, text: &str) -> Result<PathBuf, CliError> {
    std::fs::write(path, text).map_err(|e| CliError::run(format!("{}: {e}", path.display())))?;
    Ok(path.to_path_buf())
}

const SIM_HEADER: &str = "robots,landmarks,side_m,loops,wall_s,peak_rss_mib,setup_s,recognition_s,scoring_s,signing_s,ledger_s,io_s,blocks,transactions,signatures,ledger_bytes,bytes_per_block,bytes_per_robot_hour,chain_jsonl_bytes";

fn sim_row(p: &SimPoint) -> String {
    format!(
        "{},{},{:.1},{},{:.3},{:.1},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{},{},{},{},{:.0},{:.0},{}",
        p.robots,
        p.landmarks,
        points::side_m(p.robots),
        p.loops,
        p.cost.wall_s,
        p.cost.peak_rss_bytes as f64 / MIB,
        p.setup_s,
        p.recognition_s,
        p.scoring_s,
        p.signing_s,
        p.ledger_s,
        p.io_s,
        p.blocks,
        p.transactions,
        p.signatures,
        p.ledger_bytes,
        p.bytes_per_block(),
        p.bytes_per_robot_hour(),
        p.chain_jsonl_bytes
    )
}

const NODE_HEADER: &str = "nodes,rate_tx_per_s,duration_s,wall_s,finality_p50_ms,finality_p99_ms,committed_tx_per_s,txs_final,blocks,chains_agree,node_rss_max_mib,failures";

fn node_row(p: &NodePoint) -> String {
    let ms = |v: Option<u64>| v.map_or(String::new(), |v| v.to_string());
    format!(
        "{},{},{},{:.1},{},{},{:.0},{},{},{},{:.1},\"{}\"",
        p.nodes,
        p.rate,
        p.duration_s,
        p.wall_s,
        ms(p.p50_ms),
        ms(p.p99_ms),
        p.committed_tx_per_s,
        p.txs_final,
        p.blocks,
        p.chains_agree,
        p.node_rss_max_bytes as f64 / MIB,
        p.failures.join("; ").replace('"', "'")
    )
}

fn csv(header: &str, rows: impl Iterator<Item = String>) -> String {
    let mut text = format!("{header}\n");
    for row in rows {
        text.push_str(&row);
        text.push('\n');
    }
    text
}

/// Writes every file; returns their paths.
pub fn write(
    plan: &Plan,
    m: &Measurements,
    args: &ScaleArgs,
    out: &Path,
) -> Result<Vec<PathBuf>, CliError> {
    let data = out.join(DATA_DIR);
    std::fs::create_dir_all(&data)
        .map_err(|e| CliError::run(format!("{}: {e}", data.display())))?;
    // Each series measured, as (file name, CSV text); one left unmeasured writes no file.
    let mut tables: Vec<(&str, String)> = Vec::new();
    for (name, points) in [
        ("sim_robots.csv", &m.sim_robots),
        ("sim_landmarks.csv", &m.sim_landmarks),
    ] {
        if !points.is_empty() {
            tables.push((name, csv(SIM_HEADER, points.iter().map(sim_row))));
        }
    }
    if let Some(paper) = &m.paper {
        tables.push((
            "sim_paper.csv",
            csv(SIM_HEADER, std::iter::once(sim_row(paper))),
        ));
    }
    if !m.committees.is_empty() {
        tables.push((
            "committee.csv",
            csv(
                "committee,heights,setup_s,ms_per_block,messages_per_block,signature_checks_per_block,certificate_bytes,votes_per_certificate,certified_block_bytes,process_peak_rss_mib",
                m.committees.iter().map(|p| {
                    format!(
                        "{},{},{:.3},{:.3},{:.0},{:.0},{:.0},{:.1},{:.0},{:.1}",
                        p.committee,
                        p.heights,
                        p.setup_s,
                        p.ms_per_block,
                        p.messages_per_block,
                        p.signature_checks_per_block,
                        p.certificate_bytes,
                        p.votes_per_certificate,
                        p.certified_block_bytes,
                        p.process_peak_rss_bytes as f64 / MIB
                    )
                }),
            ),
        ));
    }
    for (name, points) in [("nodes.csv", &m.nodes), ("rates.csv", &m.rates)] {
        if !points.is_empty() {
            tables.push((name, csv(NODE_HEADER, points.iter().map(node_row))));
        }
    }
    let mut written = Vec::new();
    for (name, text) in &tables {
        written.push(write_file(&data.join(name), text)?);
    }
    let figures = figures(m);
    let mut fits = String::from("figure,series,x,y,exponent,constant,r2,points\n");
    for figure in &figures {
        let chart = LogLogChart::new(figure.title, figure.x, figure.y, figure.series.clone());
        written.extend(chart.render(&data.join(figure.stem))?);
        for series in &figure.series {
            if let Some(fit) = series.fit() {
                let _ = writeln!(
                    fits,
                    "{},{},\"{}\",\"{}\",{:.4},{:.6e},{:.4},{}",
                    figure.stem,
                    series.label,
                    figure.x,
                    figure.y,
                    fit.exponent,
                    fit.constant,
                    fit.r2,
                    fit.points
                );
            }
        }
    }
    written.push(write_file(&data.join("fits.csv"), &fits)?);
    let markdown = markdown(plan, m, args, &figures);
    written.push(write_file(&out.join("SCALING.md"), &markdown)?);
    Ok(written)
}

/// Civil date and time (UTC) of a Unix time, for the page's header.
fn utc(seconds: u64) -> String {
    let days = (seconds / 86_400) as i64;
    let rem = seconds % 86_400;
    // Howard Hinnant's days-to-civil.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02} {:02}:{:02} UTC",
        rem / 3600,
        (rem % 3600) / 60
    )
}

fn mem_total_bytes() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    text.lines()
        .find_map(|l| l.strip_prefix("MemTotal:"))
        .and_then(|rest| {
            rest.trim()
                .trim_end_matches("kB")
                .trim()
                .parse::<f64>()
                .ok()
        })
        .map(|kib| kib * 1024.0)
}

/// The team size at which the increasing `f` reaches `limit`, by bisection on log N over
/// 1..=`CROSSING_ROBOTS_MAX`; `None` past that, or when `f` never gets there.
fn crossing(f: &dyn Fn(f64) -> f64, limit: f64) -> Option<f64> {
    let (mut lo, mut hi) = (0.0f64, CROSSING_ROBOTS_MAX.log10());
    if f(1.0) >= limit {
        return Some(1.0);
    }
    if f(10f64.powf(hi)) < limit {
        return None;
    }
    for _ in 0..100 {
        let mid = (lo + hi) / 2.0;
        if f(10f64.powf(mid)) >= limit {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(10f64.powf(hi))
}

/// A limit of the extrapolation: what, its bound, the value at the target, and where it is
/// reached.
struct Limit {
    /// A limit of the simulator on this machine, not of the team's ledger.
    host: bool,
    /// Its bound is an assumption, not a constant of the code or a measurement.
    assumed: bool,
    what: String,
    bound: String,
    at_target: String,
    reached_at: Option<f64>,
    source: String,
}

fn fit_of(points: &[SimPoint], y: impl Fn(&SimPoint) -> f64) -> Option<PowerFit> {
    super::fit::power_fit(
        &points
            .iter()
            .map(|p| (f64::from(p.robots), y(p)))
            .collect::<Vec<_>>(),
    )
}

fn bytes(value: f64) -> String {
    if value >= 1024.0 * MIB {
        format!("{} GiB", significant(value / (1024.0 * MIB)))
    } else if value >= MIB {
        format!("{} MiB", significant(value / MIB))
    } else if value >= 1024.0 {
        format!("{} KiB", significant(value / 1024.0))
    } else {
        format!("{} B", significant(value))
    }
}

fn robots_text(n: Option<f64>) -> String {
    match n {
        Some(n) if n < 1e9 => format!("{:.0}", n),
        Some(n) => format!("{:.1e}", n),
        None => "not within 10^12".to_string(),
    }
}

fn limits(m: &Measurements) -> Vec<Limit> {
    let mut out = Vec::new();
    let genesis = f64::from(navchain_ledger::genesis::ROBOTS_MAX);
    out.push(Limit {
        host: false,
        assumed: false,
        what: "robots in one genesis".into(),
        bound: format!("{genesis:.0} robots"),
        at_target: format!("{TARGET_ROBOTS:.0} robots: refused"),
        reached_at: Some(genesis + 1.0),
        source: "`navchain_ledger::genesis::ROBOTS_MAX` (a hard bound: the genesis is refused)"
            .into(),
    });
    let pts = &m.sim_robots;
    if let (Some(rss), Some(total)) = (
        fit_of(pts, |p| p.cost.peak_rss_bytes as f64),
        mem_total_bytes(),
    ) {
        out.push(Limit {
            host: true,
            assumed: false,
            what: "simulator memory (peak RSS)".into(),
            bound: format!("{} (this machine's MemTotal)", bytes(total)),
            at_target: bytes(rss.at(TARGET_ROBOTS)),
            reached_at: crossing(&|n| rss.at(n), total),
            source: format!("fit {} over the robot series", law(&rss)),
        });
    }
    if let Some(tpb) = fit_of(pts, |p| {
        if p.blocks == 0 {
            0.0
        } else {
            p.transactions as f64 / p.blocks as f64
        }
    }) {
        let bound = f64::from(navchain_ledger::block::BLOCK_TXS_MAX);
        out.push(Limit {
            host: false,
            assumed: false,
            what: "transactions per block".into(),
            bound: format!("{bound:.0}"),
            at_target: format!("{:.0}", tpb.at(TARGET_ROBOTS)),
            reached_at: crossing(&|n| tpb.at(n), bound),
            source: format!("`block::BLOCK_TXS_MAX`; fit {}", law(&tpb)),
        });
    }
    if let Some(bpb) = fit_of(pts, SimPoint::bytes_per_block) {
        let bound = navchain_ledger::block::BLOCK_TX_BYTES_MAX as f64;
        out.push(Limit {
            host: false,
            assumed: false,
            what: "bytes per block".into(),
            bound: bytes(bound),
            at_target: bytes(bpb.at(TARGET_ROBOTS)),
            reached_at: crossing(&|n| bpb.at(n), bound),
            source: format!("`block::BLOCK_TX_BYTES_MAX`; fit {}", law(&bpb)),
        });
    }
    let simulated = pts.first().map_or(0.0, SimPoint::simulated_s);
    if let Some(sig) = fit_of(pts, |p| p.signatures as f64 / p.simulated_s()) {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get()) as f64;
        let bound = cores * m.signature_checks_per_s;
        if bound > 0.0 {
            out.push(Limit {
        host: false,
        assumed: false,
                what: "signature checks per second at each voting node".into(),
                bound: format!(
                    "{:.0}/s ({cores:.0} cores x {:.0}/s, the ledger's batch check, measured in this run)",
                    bound, m.signature_checks_per_s
                ),
                at_target: format!("{:.0}/s", sig.at(TARGET_ROBOTS)),
                reached_at: crossing(&|n| sig.at(n), bound),
                source: format!("the team's signatures per simulated second, fit {}", law(&sig)),
            });
        }
    }
    if let Some(per) = fit_of(pts, SimPoint::bytes_per_robot_hour) {
        out.push(Limit {
            host: false,
            assumed: true,
            what: "chain bandwidth into every robot".into(),
            bound: format!(
                "{}/s (an assumed 10 Mbit/s radio link, not measured)",
                bytes(LINK_BYTES_PER_S)
            ),
            at_target: format!(
                "{}/s",
                bytes(per.at(TARGET_ROBOTS) * TARGET_ROBOTS / 3600.0)
            ),
            reached_at: crossing(&|n| per.at(n) * n / 3600.0, LINK_BYTES_PER_S),
            source: format!(
                "robots x bytes per robot per hour / 3600; fit {}",
                law(&per)
            ),
        });
    }
    if let Some(wall) = fit_of(pts, |p| p.cost.wall_s)
        && simulated > 0.0
    {
        out.push(Limit {
            host: true,
            assumed: false,
            what: "simulator keeps real time (wall <= simulated time)".into(),
            bound: format!("{simulated:.0} s simulated per run"),
            at_target: format!("{:.0} s wall", wall.at(TARGET_ROBOTS)),
            reached_at: crossing(&|n| wall.at(n), simulated),
            source: format!("fit {} (a host limit, not the ledger's)", law(&wall)),
        });
    }
    out.sort_by(|a, b| {
        a.reached_at
            .unwrap_or(f64::INFINITY)
            .total_cmp(&b.reached_at.unwrap_or(f64::INFINITY))
    });
    out
}

fn command_line() -> String {
    let mut parts: Vec<String> = std::env::args().skip(1).collect();
    parts.insert(0, "navchain".into());
    parts.join(" ")
}

fn sim_table(text: &mut String, points: &[SimPoint]) {
    let _ = writeln!(
        text,
        "| robots | landmarks | wall s | peak RSS MiB | recognition s | scoring s | signing s | ledger s | blocks | transactions | bytes/block | bytes/robot/hour |"
    );
    let _ = writeln!(
        text,
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for p in points {
        let _ = writeln!(
            text,
            "| {} | {} | {:.2} | {:.0} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} | {:.0} | {:.0} |",
            p.robots,
            p.landmarks,
            p.cost.wall_s,
            p.cost.peak_rss_bytes as f64 / MIB,
            p.recognition_s,
            p.scoring_s,
            p.signing_s,
            p.ledger_s,
            p.blocks,
            p.transactions,
            p.bytes_per_block(),
            p.bytes_per_robot_hour()
        );
    }
}

fn node_table(text: &mut String, points: &[NodePoint]) {
    let ms = |v: Option<u64>| v.map_or("-".to_string(), |v| v.to_string());
    let _ = writeln!(
        text,
        "| nodes | offered tx/s | p50 ms | p99 ms | committed tx/s | final | blocks | chains agree | node RSS max MiB | failures |"
    );
    let _ = writeln!(text, "|---:|---:|---:|---:|---:|---:|---:|---|---:|---|");
    for p in points {
        let _ = writeln!(
            text,
            "| {} | {} | {} | {} | {:.0} | {} | {} | {} | {:.0} | {} |",
            p.nodes,
            p.rate,
            ms(p.p50_ms),
            ms(p.p99_ms),
            p.committed_tx_per_s,
            p.txs_final,
            p.blocks,
            p.chains_agree,
            p.node_rss_max_bytes as f64 / MIB,
            if p.failures.is_empty() {
                "none".to_string()
            } else {
                p.failures.join("; ")
            }
        );
    }
}

fn image(text: &mut String, stem: &str, alt: &str) {
    let _ = writeln!(
        text,
        "![{alt}]({DATA_DIR}/{stem}.png)\n\n([SVG]({DATA_DIR}/{stem}.svg))\n"
    );
}

fn markdown(plan: &Plan, m: &Measurements, args: &ScaleArgs, figures: &[Figure]) -> String {
    let _ = args;
    let mut t = String::new();
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let profile = if cfg!(debug_assertions) {
        "debug"
    } else {
        "release"
    };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let _ = writeln!(t, "# Scaling: how cost grows\n");
    let _ = writeln!(
        t,
        "Written by `navchain bench scale` (crates/cli/src/commands/bench/); every figure below was \
measured in the run this page describes, and the page is rewritten by the next run. The data \
behind each plot is in [{DATA_DIR}/]({DATA_DIR}/) (CSV), and every fit in \
[{DATA_DIR}/fits.csv]({DATA_DIR}/fits.csv).\n"
    );
    let _ = writeln!(t, "## The run\n");
    let _ = writeln!(
        t,
        "- command: `{}`{}",
        command_line(),
        if plan.quick {
            " (quick mode: a smoke test, not figures to quote)"
        } else {
            ""
        }
    );
    let _ = writeln!(
        t,
        "- finished {}, navchain {}, a **{profile}** build",
        utc(now),
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        t,
        "- machine: {cores} cores, {} of memory; load average (1, 5, 15 min, as `uptime` prints it) {} before and {} after; the machine is shared, so wall times are pessimistic",
        mem_total_bytes().map_or("unknown".to_string(), bytes),
        m.load_before,
        m.load_after
    );
    let _ = writeln!(t, "- the bench took {:.0} s", m.wall_s);
    let _ = writeln!(
        t,
        "- the ledger checked {1:.0} signatures/s on one core (`KeyBook::verify_all`, one ed25519 batch of 4,096 signed Observes, median of 5), {0:.1} us each\n",
        if m.signature_checks_per_s > 0.0 {
            1e6 / m.signature_checks_per_s
        } else {
            0.0
        },
        m.signature_checks_per_s
    );
    let _ = writeln!(t, "## How each series is measured\n");
    let _ = writeln!(
        t,
        "- **Simulator** (`sim_robots.csv`, `sim_landmarks.csv`): one `navchain sim --quiet` child \
process per point, on a generated scenario: the `large` scenario's three robot types (40% rovers, \
30% drones, 30% legged, ranges 12 to 20) in a square world of the `large` density (side \
{side} x sqrt(robots)), at the paper's cadence: loops of {tpl} ticks of {tick} s, T = {bt} ticks, B = \
the block bound, a committee of 100 (every robot when fewer), {loops} loops, no plots and no MCAP. \
The robot series has 10 landmarks per robot; the landmark series keeps {lr} robots and their world. \
Wall time is the child's; the phases come from its timings.json. Peak memory is the child's \
`VmHWM` (/proc/PID/status), read every {poll} ms while it runs.",
        side = points::SIDE_PER_SQRT_ROBOT_M,
        tpl = points::TICKS_PER_LOOP,
        tick = points::TICK_S,
        bt = points::BLOCK_TICKS,
        loops = plan.loops,
        lr = plan.landmarks_robots,
        poll = super::child::POLL_MS,
    );
    let _ = writeln!(
        t,
        "- **Ledger bytes** (the same runs): the canonical bytes of every certified block (header, \
signed transactions, certificate: docs/FORMAT.md), counted from the run's chain.jsonl; the count \
is checked against the encoder's length on the committee series' blocks. Per block: over every \
final block. Per robot per hour: all bytes / robots / the loops' simulated time x 3600. The \
built-in `paper` scenario (B = 10) is measured too (`sim_paper.csv`)."
    );
    let _ = writeln!(
        t,
        "- **Committee** (`committee.csv`): the simulated network (`navchain_simnet`) in this process, \
every robot a voting member with equal stake, no loss, {} heights of empty blocks, as `cargo bench \
-p navchain-simnet --bench finality -- committee`: wall time per block, messages and signature \
checks per block, and the certificate's encoded bytes.",
        plan.heights
    );
    let _ = writeln!(
        t,
        "- **Nodes** (`nodes.csv`, `rates.csv`): one `navchain testnet --nodes N --rate R --duration {} \
--out DIR` child per point, real node processes on loopback on this one machine, read from its \
testnet.json (docs/NODE.md). The node-count series offers {} tx/s; the rate series runs {} nodes.",
        plan.duration_s, plan.rate, plan.rate_nodes
    );
    let _ = writeln!(
        t,
        "- **Fits**: least squares of ln y on ln x, so y = c x^b; b is the growth rate (b = 1: \
linear; b = 2: quadratic), drawn as a dashed line over the measured range of each plot.\n"
    );
    let _ = writeln!(t, "## Fitted growth rates\n");
    let _ = writeln!(
        t,
        "| figure | series | y | b (exponent) | c (constant) | r^2 | points |"
    );
    let _ = writeln!(t, "|---|---|---|---:|---:|---:|---:|");
    for figure in figures {
        for series in &figure.series {
            if let Some(fit) = series.fit() {
                let _ = writeln!(
                    t,
                    "| {} | {} | {} | {:.2} | {} | {:.3} | {} |",
                    figure.stem,
                    series.label,
                    figure.y,
                    fit.exponent,
                    significant(fit.constant),
                    fit.r2,
                    fit.points
                );
            }
        }
    }
    let _ = writeln!(t);
    if !m.sim_robots.is_empty() {
        let _ = writeln!(t, "## Simulator against robots\n");
        image(
            &mut t,
            "sim_time_robots",
            "simulator time against robots, log-log, with fits",
        );
        image(
            &mut t,
            "sim_memory_robots",
            "simulator peak memory against robots, log-log, with fit",
        );
        sim_table(&mut t, &m.sim_robots);
        let _ = writeln!(t);
        let _ = writeln!(t, "## Ledger bytes at the paper's cadence\n");
        image(
            &mut t,
            "ledger_bytes_block",
            "ledger bytes per block against robots",
        );
        image(
            &mut t,
            "ledger_bytes_robot_hour",
            "ledger bytes per robot per hour against robots",
        );
        if let Some(p) = &m.paper {
            let _ = writeln!(
                t,
                "The built-in `paper` scenario itself (10 robots, B = 10, T = 8): {} blocks, {} \
transactions, {:.0} bytes per block, {} per robot per hour.\n",
                p.blocks,
                p.transactions,
                p.bytes_per_block(),
                bytes(p.bytes_per_robot_hour())
            );
        }
    }
    if !m.sim_landmarks.is_empty() {
        let _ = writeln!(t, "## Simulator against landmarks\n");
        image(
            &mut t,
            "sim_time_landmarks",
            "simulator time against landmarks",
        );
        image(
            &mut t,
            "sim_memory_landmarks",
            "simulator peak memory against landmarks",
        );
        sim_table(&mut t, &m.sim_landmarks);
        let _ = writeln!(t);
    }
    if !m.committees.is_empty() {
        let _ = writeln!(t, "## Committee: cost per block and certificate size\n");
        image(
            &mut t,
            "committee_cost",
            "simulated network wall time per block against committee",
        );
        image(
            &mut t,
            "certificate_bytes",
            "certificate bytes against committee",
        );
        let _ = writeln!(
            t,
            "| committee | heights | ms/block | messages/block | signature checks/block | certificate bytes | votes | empty certified block bytes | bench peak RSS MiB |"
        );
        let _ = writeln!(t, "|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
        for p in &m.committees {
            let _ = writeln!(
                t,
                "| {} | {} | {:.2} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} |",
                p.committee,
                p.heights,
                p.ms_per_block,
                p.messages_per_block,
                p.signature_checks_per_block,
                p.certificate_bytes,
                p.votes_per_certificate,
                p.certified_block_bytes,
                p.process_peak_rss_bytes as f64 / MIB
            );
        }
        let _ = writeln!(t);
    }
    if !m.nodes.is_empty() || !m.rates.is_empty() {
        let _ = writeln!(
            t,
            "## Nodes: finality against node count and offered rate\n"
        );
        if !m.nodes.is_empty() {
            image(&mut t, "finality_nodes", "node finality against node count");
            node_table(&mut t, &m.nodes);
            let _ = writeln!(t);
        }
        if !m.rates.is_empty() {
            image(
                &mut t,
                "finality_rate",
                "node finality against offered rate",
            );
            image(&mut t, "committed_rate", "committed against offered rate");
            node_table(&mut t, &m.rates);
            let _ = writeln!(t);
        }
    }
    extrapolation(&mut t, m);
    t
}

fn extrapolation(t: &mut String, m: &Measurements) {
    let _ = writeln!(t, "## On paper: {TARGET_ROBOTS:.0} robots\n");
    let largest = m.sim_robots.iter().map(|p| p.robots).max().unwrap_or(0);
    if largest == 0 {
        let _ = writeln!(
            t,
            "No simulator series was measured in this run, so nothing is extrapolated."
        );
        return;
    }
    let _ = writeln!(
        t,
        "Each fit above is carried to {TARGET_ROBOTS:.0} robots: {:.0}x the largest team measured \
({largest}), so read these as orders of magnitude, not figures. The committee stays at its default \
of 100 voters whatever the team size (the others follow the chain), so the consensus cost per \
block does not grow with the team; it grows with the committee, as the committee plot shows.\n",
        TARGET_ROBOTS / f64::from(largest)
    );
    let limits = limits(m);
    let _ = writeln!(
        t,
        "| limit | of | bound | at {TARGET_ROBOTS:.0} robots | reached at about (robots) | from |"
    );
    let _ = writeln!(t, "|---|---|---|---|---:|---|");
    for l in &limits {
        let _ = writeln!(
            t,
            "| {} | {} | {} | {} | {} | {} |",
            l.what,
            if l.host {
                "the simulator on this machine"
            } else {
                "the team"
            },
            l.bound,
            l.at_target,
            robots_text(l.reached_at),
            l.source
        );
    }
    let _ = writeln!(t);
    let pts = &m.sim_robots;
    let _ = writeln!(t, "### What breaks first\n");
    let team: Vec<&Limit> = limits.iter().filter(|l| !l.host).collect();
    let measured = team.iter().find(|l| !l.assumed);
    if let Some(first) = team.first() {
        let _ = writeln!(
            t,
            "For the team, **{}** goes first, at about {} robots (bound: {}; at {TARGET_ROBOTS:.0} robots: {}).",
            first.what,
            robots_text(first.reached_at),
            first.bound,
            first.at_target
        );
        if first.assumed
            && let Some(m) = measured
        {
            let _ = writeln!(
                t,
                "That bound is an assumption; of the bounds the code sets or this run measured, \
**{}** goes first, at about {} robots ({}; at {TARGET_ROBOTS:.0} robots: {}).",
                m.what,
                robots_text(m.reached_at),
                m.bound,
                m.at_target
            );
        }
        let rest: Vec<String> = team
            .iter()
            .filter(|l| l.what != first.what && measured.is_none_or(|m| l.what != m.what))
            .filter(|l| l.reached_at.is_some_and(|n| n <= TARGET_ROBOTS))
            .map(|l| format!("{} (about {} robots)", l.what, robots_text(l.reached_at)))
            .collect();
        if !rest.is_empty() {
            let _ = writeln!(
                t,
                "Then, below {TARGET_ROBOTS:.0} robots: {}.",
                rest.join(", then ")
            );
        }
        let _ = writeln!(t);
    }
    let host: Vec<String> = limits
        .iter()
        .filter(|l| l.host)
        .map(|l| format!("{} at about {} robots", l.what, robots_text(l.reached_at)))
        .collect();
    if !host.is_empty() {
        let _ = writeln!(
            t,
            "The simulator, which hosts the whole team and 100 consensus engines in one process \
on this machine, meets its own limits: {}.\n",
            host.join("; ")
        );
    }
    if let (Some(per), Some(wall), Some(rss)) = (
        fit_of(pts, SimPoint::bytes_per_robot_hour),
        fit_of(pts, |p| p.cost.wall_s),
        fit_of(pts, |p| p.cost.peak_rss_bytes as f64),
    ) {
        let team_hour = per.at(TARGET_ROBOTS) * TARGET_ROBOTS;
        let _ = writeln!(
            t,
            "Other figures at {TARGET_ROBOTS:.0} robots from the same fits: the chain grows by {} an \
hour ({} a day) on every robot that keeps it; one {}-loop simulator run would take about {} s and \
{} of memory.\n",
            bytes(team_hour),
            bytes(team_hour * 24.0),
            pts.first().map_or(0, |p| p.loops),
            significant(wall.at(TARGET_ROBOTS)),
            bytes(rss.at(TARGET_ROBOTS))
        );
    }
    let committee_fit = |y: &dyn Fn(&points::CommitteePoint) -> f64| {
        super::fit::power_fit(
            &m.committees
                .iter()
                .map(|p| (p.committee as f64, y(p)))
                .collect::<Vec<_>>(),
        )
    };
    let messages = committee_fit(&|p| p.messages_per_block);
    let certificate = committee_fit(&|p| p.certificate_bytes);
    // A certificate is 49 bytes of its own (version, height, round, block hash, vote count),
    // then its votes.
    let vote_bytes = m
        .committees
        .last()
        .filter(|p| p.votes_per_certificate > 0.0)
        .map_or(0, |p| {
            ((p.certificate_bytes - 49.0) / p.votes_per_certificate).round() as u64
        });
    if let Some(fit) = committee_fit(&|p| p.ms_per_block) {
        let _ = writeln!(
            t,
            "Committee (simulated network, every member in this process): {} ms per block at 100 \
members by the fit, {} ms at 1,000, {} s at {} (the committee bound). Its messages per block grow \
as committee^{:.2} (every member hears every member's votes), its wall time per block as \
committee^{:.2}, and its certificate as committee^{:.2} (a quorum of votes of about {} bytes each).\n",
            significant(fit.at(100.0)),
            significant(fit.at(1000.0)),
            significant(fit.at(f64::from(navchain_ledger::committee::COMMITTEE_SIZE_MAX)) / 1e3),
            navchain_ledger::committee::COMMITTEE_SIZE_MAX,
            messages.map_or(f64::NAN, |f| f.exponent),
            fit.exponent,
            certificate.map_or(f64::NAN, |f| f.exponent),
            vote_bytes
        );
    }
    if let Some(fit) = super::fit::power_fit(
        &m.nodes
            .iter()
            .filter_map(|p| p.p50_ms.map(|v| (p.nodes as f64, v as f64)))
            .collect::<Vec<_>>(),
    ) {
        let _ = writeln!(
            t,
            "Nodes: every node process of the load test runs on this one {}-core machine, so the \
node-count fit (b = {:.2}) measures the machine as much as the protocol, and it is not carried \
to a 100-member committee here; on robots, each with its own cores, finality grows with the \
committee's messages, not with the host's load.\n",
            std::thread::available_parallelism().map_or(1, |n| n.get()),
            fit.exponent
        );
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    // Dates come out as the calendar says (a leap day and a year's end).
    #[test]
    fn utc_dates() {
        assert_eq!(utc(0), "1970-01-01 00:00 UTC");
        assert_eq!(utc(951_782_400), "2000-02-29 00:00 UTC");
        assert_eq!(utc(1_798_761_599), "2026-12-31 23:59 UTC");
    }

    // The crossing of y = 2 x at 1,000 is 500; one never reached is None.
    #[test]
    fn crossings() {
        let n = crossing(&|x| 2.0 * x, 1000.0).unwrap();
        assert!((n - 500.0).abs() < 1e-6, "{n}");
        assert!(crossing(&|_| 1.0, 2.0).is_none());
        assert_eq!(crossing(&|_| 5.0, 2.0), Some(1.0));
    }
}
