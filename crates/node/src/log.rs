//! The node's log lines: one line per event on stdout, flushed, in a `key=value` form that
//! `navchain testnet` and the process tests parse.

use std::collections::HashMap;
use std::io::Write;
use std::time::{SystemTime, UNIX_EPOCH};

use navchain_core::Hash;

/// Milliseconds since the Unix epoch.
pub fn unix_ms() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| u64::try_from(d.as_millis()).unwrap_or(u64::MAX))
        .unwrap_or(0)
}

/// One line on stdout, flushed. A closed stdout (the parent went away) is not an error.
pub fn log_line(line: &str) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{line}");
    let _ = out.flush();
}

/// The log line of a finalized block. `navchain testnet` and the process tests parse it.
pub fn finalized_line(height: u64, hash: &Hash, txs: usize, round: u32, at_ms: u64) -> String {
    format!("finalized height={height} hash={hash} txs={txs} round={round} unix_ms={at_ms}")
}

/// Where a block's time went on this node (the `finalized` line's timing fields).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BlockTiming {
    /// Unix ms at which this node first held the finalized block's proposal (received, or
    /// made as leader); `None` for a block it got whole (catch-up).
    pub proposal_unix_ms: Option<u64>,
    /// Microseconds the store write of the block took.
    pub persist_us: u64,
}

/// [`finalized_line`] with the block's timing: `proposal_unix_ms=` (when known) and
/// `persist_us=`.
pub fn finalized_line_timed(
    height: u64,
    hash: &Hash,
    txs: usize,
    round: u32,
    at_ms: u64,
    timing: BlockTiming,
) -> String {
    let mut line = finalized_line(height, hash, txs, round, at_ms);
    if let Some(at) = timing.proposal_unix_ms {
        line.push_str(&format!(" proposal_unix_ms={at}"));
    }
    line.push_str(&format!(" persist_us={}", timing.persist_us));
    line
}

/// The log line of the transport's counters, `net {json}`; the process tests parse it.
pub fn stats_line(stats: &navchain_net::NetStats) -> String {
    format!("net {}", serde_json::to_string(stats).unwrap_or_default())
}

/// A `finalized ...` log line, parsed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FinalizedLine {
    pub height: u64,
    pub hash: String,
    pub txs: usize,
    pub unix_ms: u64,
    /// The timing fields, when the line has them.
    pub timing: Option<BlockTiming>,
}

/// `ros2 observations=.. outcomes=.. plan_requests=.. refused_type=.. ...`: the ROS 2 face's
/// counters (docs/ROS2.md), with each telemetry sample.
pub fn ros2_line(stats: &navchain_net::ros2::Ros2Stats) -> String {
    let s = stats;
    format!(
        "ros2 observations={} outcomes={} plan_requests={} refused_type={} refused_attachment={} refused_cdr={} refused_oversize={} refused_busy={} refused_request={} published={}",
        s.observations,
        s.outcomes,
        s.plan_requests,
        s.refused_type,
        s.refused_attachment,
        s.refused_cdr,
        s.refused_oversize,
        s.refused_busy,
        s.refused_request,
        s.published
    )
}

/// Parses a line written by [`finalized_line`]; `None` for any other line.
pub fn parse_finalized_line(line: &str) -> Option<FinalizedLine> {
    let rest = line.strip_prefix("finalized ")?;
    let mut fields: HashMap<&str, &str> = HashMap::new();
    for pair in rest.split_whitespace() {
        let (key, value) = pair.split_once('=')?;
        fields.insert(key, value);
    }
    Some(FinalizedLine {
        height: fields.get("height")?.parse().ok()?,
        hash: fields.get("hash")?.to_string(),
        txs: fields.get("txs")?.parse().ok()?,
        unix_ms: fields.get("unix_ms")?.parse().ok()?,
        timing: fields
            .get("persist_us")
            .and_then(|v| v.parse().ok())
            .map(|persist_us| BlockTiming {
                proposal_unix_ms: fields.get("proposal_unix_ms").and_then(|v| v.parse().ok()),
                persist_us,
            }),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    // The finalized log line parses back to what was written, and other lines do not parse.
    #[test]
    fn finalized_line_roundtrips() {
        let hash = Hash::of(b"block");
        let line = finalized_line(7, &hash, 120, 1, 1_700_000_000_123);
        let parsed = parse_finalized_line(&line).unwrap();
        assert_eq!(parsed.height, 7);
        assert_eq!(parsed.hash, hash.to_hex());
        assert_eq!(parsed.txs, 120);
        assert_eq!(parsed.unix_ms, 1_700_000_000_123);
        assert_eq!(parsed.timing, None);
        let timing = BlockTiming {
            proposal_unix_ms: Some(1_700_000_000_100),
            persist_us: 1_234,
        };
        let timed = finalized_line_timed(7, &hash, 120, 1, 1_700_000_000_123, timing);
        assert_eq!(parse_finalized_line(&timed).unwrap().timing, Some(timing));
        let synced = BlockTiming {
            proposal_unix_ms: None,
            persist_us: 5,
        };
        let line = finalized_line_timed(8, &hash, 0, 0, 1, synced);
        assert_eq!(parse_finalized_line(&line).unwrap().timing, Some(synced));
        assert_eq!(parse_finalized_line("started robot=r0 height=0"), None);
        assert_eq!(parse_finalized_line("finalized height=x hash=y"), None);
    }
}
