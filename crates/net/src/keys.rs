//! Every Zenoh key expression navchain uses, in one place (listed again in docs/NETWORK.md).
//!
//! All keys live under `navchain/<team>/`, so one team never hears another and a client can
//! watch a whole team with `navchain/<team>/**`. `<team>` and `<robot>` are single key chunks
//! checked by [`check_chunk`]: a robot id can never smuggle a `/` or a wildcard into a key.
//!
//! | key expression                              | kind          | payload                       |
//! |---------------------------------------------|---------------|-------------------------------|
//! | `navchain/<team>/consensus/all/<from>`      | put           | ledger envelope (FORMAT.md)   |
//! | `navchain/<team>/consensus/to/<to>/<from>`  | put           | ledger envelope (FORMAT.md)   |
//! | `navchain/<team>/tx/<from>`                 | put           | ledger envelope (FORMAT.md)   |
//! | `navchain/<team>/alive/<robot>`             | liveliness    | none (token presence)         |
//! | `navchain/<team>/telemetry/<robot>`         | put           | JSON ([`crate::Telemetry`])   |
//! | `navchain/<team>/assist/<helper>/<asker>`   | query         | Assist ask / offer (FORMAT.md)|
//! | `navchain/<team>/refused/<to>/<node>`       | put           | JSON ([`crate::Refusals`])    |
//!
//! The robot API (docs/ROBOT_API.md) lives on a separate, local-only session, under
//! `navchain/<team>/api/<robot>/<operation>`; see [`crate::api`].

use crate::error::NetError;

/// First chunk of every navchain key.
pub const ROOT: &str = "navchain";
/// Chunk for consensus messages.
pub const CONSENSUS: &str = "consensus";
/// Chunk (after `consensus`) for messages addressed to every robot.
pub const BROADCAST: &str = "all";
/// Chunk (after `consensus`) for messages addressed to one robot.
pub const DIRECT: &str = "to";
/// Chunk for transactions.
pub const TX: &str = "tx";
/// Chunk for liveliness tokens ("robot online").
pub const ALIVE: &str = "alive";
/// Chunk for JSON telemetry.
pub const TELEMETRY: &str = "telemetry";
/// Chunk for the Assist agreement's queries.
pub const ASSIST: &str = "assist";
/// Chunk for the refusals of transactions, to their sender.
pub const REFUSED: &str = "refused";
/// Chunk for the robot API (on its local session only).
pub const API: &str = "api";

/// Longest team or robot chunk, in bytes; keeps keys short and bounded.
pub const CHUNK_BYTES_MAX: usize = 64;

/// Checks that `value` can be one key chunk: 1..=64 bytes of `[A-Za-z0-9_.-]`.
///
/// This excludes `/`, the wildcards `*` and `$*`, the selector characters `?` `#` `;` `=`
/// and `@` (the admin space), so a key built from a chunk means exactly one robot or team.
pub fn check_chunk(what: &'static str, value: &str) -> Result<(), NetError> {
    let well_formed = !value.is_empty()
        && value.len() <= CHUNK_BYTES_MAX
        && value
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.'));
    // "." and ".." are legal bytes but read like paths; refuse them for clarity.
    if well_formed && value != "." && value != ".." {
        Ok(())
    } else {
        Err(NetError::InvalidChunk {
            what,
            value: value.to_string(),
        })
    }
}

/// `navchain/<team>`: the prefix of all of a team's keys.
pub fn team_prefix(team: &str) -> String {
    format!("{ROOT}/{team}")
}

/// `navchain/<team>/**`: everything a team publishes.
pub fn team_all(team: &str) -> String {
    format!("{ROOT}/{team}/**")
}

/// `navchain/<team>/consensus/all/<from>`: a consensus message from `from` to every robot.
pub fn consensus_broadcast(team: &str, from: &str) -> String {
    format!("{ROOT}/{team}/{CONSENSUS}/{BROADCAST}/{from}")
}

/// `navchain/<team>/consensus/all/*`: what a robot subscribes to for broadcasts.
pub fn consensus_broadcast_any(team: &str) -> String {
    format!("{ROOT}/{team}/{CONSENSUS}/{BROADCAST}/*")
}

/// `navchain/<team>/consensus/to/<to>/<from>`: a consensus message from `from` to `to` only.
pub fn consensus_direct(team: &str, to: &str, from: &str) -> String {
    format!("{ROOT}/{team}/{CONSENSUS}/{DIRECT}/{to}/{from}")
}

/// `navchain/<team>/consensus/to/<to>/*`: what robot `to` subscribes to for direct messages.
pub fn consensus_direct_any(team: &str, to: &str) -> String {
    format!("{ROOT}/{team}/{CONSENSUS}/{DIRECT}/{to}/*")
}

/// `navchain/<team>/tx/<from>`: transactions gossiped by `from`.
pub fn tx(team: &str, from: &str) -> String {
    format!("{ROOT}/{team}/{TX}/{from}")
}

/// `navchain/<team>/tx/*`: every robot's transactions.
pub fn tx_any(team: &str) -> String {
    format!("{ROOT}/{team}/{TX}/*")
}

/// `navchain/<team>/alive/<robot>`: the liveliness token of an online robot.
pub fn alive(team: &str, robot: &str) -> String {
    format!("{ROOT}/{team}/{ALIVE}/{robot}")
}

/// `navchain/<team>/alive/*`: every robot's liveliness token.
pub fn alive_any(team: &str) -> String {
    format!("{ROOT}/{team}/{ALIVE}/*")
}

/// `navchain/<team>/telemetry/<robot>`: the JSON telemetry of one robot.
pub fn telemetry(team: &str, robot: &str) -> String {
    format!("{ROOT}/{team}/{TELEMETRY}/{robot}")
}

/// `navchain/<team>/telemetry/**`: every robot's telemetry (what a dashboard subscribes to).
pub fn telemetry_any(team: &str) -> String {
    format!("{ROOT}/{team}/{TELEMETRY}/**")
}

/// `navchain/<team>/assist/<helper>/<asker>`: an ask from `asker` to `helper`.
pub fn assist(team: &str, helper: &str, asker: &str) -> String {
    format!("{ROOT}/{team}/{ASSIST}/{helper}/{asker}")
}

/// `navchain/<team>/assist/<helper>/*`: the asks robot `helper` answers.
pub fn assist_any(team: &str, helper: &str) -> String {
    format!("{ROOT}/{team}/{ASSIST}/{helper}/*")
}

/// `navchain/<team>/refused/<to>/<node>`: `node`'s refusals of transactions `to` sent.
pub fn refused(team: &str, to: &str, node: &str) -> String {
    format!("{ROOT}/{team}/{REFUSED}/{to}/{node}")
}

/// `navchain/<team>/refused/<to>/*`: every node's refusals of `to`'s transactions.
pub fn refused_any(team: &str, to: &str) -> String {
    format!("{ROOT}/{team}/{REFUSED}/{to}/*")
}

/// `navchain/<team>/api/<robot>`: the prefix of one robot's API (local session only).
pub fn api_prefix(team: &str, robot: &str) -> String {
    format!("{ROOT}/{team}/{API}/{robot}")
}

/// The last chunk of a key: the sender of a put, or the robot of a token or queryable.
///
/// Returns `None` when it is not a valid chunk, so a key that a wildcard subscription matched
/// but that carries a strange robot id is dropped rather than trusted.
pub fn last_chunk(key: &str) -> Option<&str> {
    let last = key.rsplit('/').next()?;
    check_chunk("robot", last).ok().map(|()| last)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_refuse_separators_and_wildcards() {
        // Proves that a robot or team id cannot inject key structure or wildcards.
        for bad in [
            "", "a/b", "*", "**", "$*", "a?b", "a#b", "a;b", "a=b", "@", ".", "..", "é",
        ] {
            assert!(check_chunk("robot", bad).is_err(), "{bad:?} accepted");
        }
        for good in ["r0", "robot-17", "team_A.v2", "0"] {
            assert!(check_chunk("robot", good).is_ok(), "{good:?} refused");
        }
        let long = "a".repeat(CHUNK_BYTES_MAX + 1);
        assert!(check_chunk("robot", &long).is_err());
        assert!(check_chunk("robot", &long[1..]).is_ok());
    }

    #[test]
    fn keys_have_the_documented_shape() {
        // Proves the key layout that docs/NETWORK.md documents, so the two cannot drift silently.
        assert_eq!(
            consensus_broadcast("t", "r1"),
            "navchain/t/consensus/all/r1"
        );
        assert_eq!(
            consensus_direct("t", "r2", "r1"),
            "navchain/t/consensus/to/r2/r1"
        );
        assert_eq!(tx("t", "r1"), "navchain/t/tx/r1");
        assert_eq!(alive("t", "r1"), "navchain/t/alive/r1");
        assert_eq!(telemetry("t", "r1"), "navchain/t/telemetry/r1");
        assert_eq!(telemetry_any("t"), "navchain/t/telemetry/**");
        assert_eq!(assist("t", "r2", "r1"), "navchain/t/assist/r2/r1");
        assert_eq!(assist_any("t", "r2"), "navchain/t/assist/r2/*");
        assert_eq!(api_prefix("t", "r1"), "navchain/t/api/r1");
        assert_eq!(last_chunk("navchain/t/tx/r1"), Some("r1"));
        assert_eq!(last_chunk("navchain/t/tx/r*"), None);
    }
}
