//! The per-robot JSON telemetry document (`navchain/<team>/telemetry/<robot>`).
//!
//! Telemetry is for people and dashboards, not for consensus: it is JSON (so any Zenoh client
//! reads it without navchain code), it is not signed, and nothing on the ledger depends on it.
//! The schema is documented, with an example, in docs/NETWORK.md.

use serde::{Deserialize, Serialize};

use crate::api::json::AssistStats;
use crate::stats::Reject;

/// Version of the telemetry schema, in the `schema` field. Bumped on any incompatible change.
pub const TELEMETRY_SCHEMA_VERSION: u32 = 2;

/// A position in the world frame, in metres (the simulator's units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Position {
    pub x_m: f64,
    pub y_m: f64,
}

/// A landmark the robot recognizes now, with its match quality `q_ik` in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LandmarkSeen {
    pub id: u64,
    pub quality: f64,
}

/// One telemetry sample of one robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Telemetry {
    /// [`TELEMETRY_SCHEMA_VERSION`].
    pub schema: u32,
    pub team: String,
    /// The robot id, equal to the last chunk of the key it is published on.
    pub robot: String,
    /// The robot's ed25519 public key, 64 lowercase hex characters.
    pub public_key: String,
    /// Where the robot is: the pose its software last reported with an observation through
    /// the robot API (`null` before it reported one).
    pub position: Option<Position>,
    /// The landmarks it recognizes now.
    pub landmarks: Vec<LandmarkSeen>,
    /// Height of its last finalized block (0 = only genesis).
    pub finalized_height: u64,
    /// Its current stake `s_i`, as a decimal number.
    pub stake: f64,
    /// Its navigability `N(r_i)` (DESIGN.md section 1), as a decimal number.
    pub navigability: f64,
    /// Wall-clock time of the sample, milliseconds since the Unix epoch.
    pub timestamp_ms: u64,
    /// The Assist agreement's counters (schema 2).
    pub assist: AssistStats,
}

/// What a team's telemetry says of each landmark: the robots with a position that recognize it
/// now, by landmark id. The network carries no landmark positions, so a watcher (the explorer,
/// a node's live view) places a landmark at the mean position of these robots, and links each
/// of them to a landmark that at least two of them recognize.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Sightings {
    pub by_landmark: std::collections::BTreeMap<u64, Vec<(u32, Position)>>,
}

impl Sightings {
    /// From `(robot id, telemetry)` pairs; samples without a position are left out.
    pub fn of<'a>(samples: impl IntoIterator<Item = (u32, &'a Telemetry)>) -> Sightings {
        let mut sightings = Sightings::default();
        for (robot, t) in samples {
            let Some(p) = t.position else { continue };
            for l in &t.landmarks {
                sightings
                    .by_landmark
                    .entry(l.id)
                    .or_default()
                    .push((robot, p));
            }
        }
        sightings
    }

    /// Each landmark seen, at the mean position of the robots that see it.
    pub fn estimates(&self) -> impl Iterator<Item = (u64, Position)> + '_ {
        self.by_landmark.iter().map(|(&l, robots)| {
            let n = robots.len() as f64;
            let x_m = robots.iter().map(|r| r.1.x_m).sum::<f64>() / n;
            let y_m = robots.iter().map(|r| r.1.y_m).sum::<f64>() / n;
            (l, Position { x_m, y_m })
        })
    }

    /// `(robot, landmark)` for every landmark a robot shares with a teammate.
    pub fn links(&self) -> impl Iterator<Item = (u32, u64)> + '_ {
        self.by_landmark
            .iter()
            .filter(|(_, robots)| robots.len() >= 2)
            .flat_map(|(&l, robots)| robots.iter().map(move |r| (r.0, l)))
    }
}

impl Telemetry {
    /// The JSON text that is published.
    pub fn to_json(&self) -> Result<Vec<u8>, serde_json::Error> {
        serde_json::to_vec(self)
    }

    /// Parses a published document and checks it against the key's robot chunk.
    ///
    /// A document from another schema version, or whose `robot` differs from the robot in its
    /// key (one robot speaking for another), is malformed.
    pub fn from_json(key_robot: &str, bytes: &[u8]) -> Result<Telemetry, Reject> {
        let telemetry: Telemetry = serde_json::from_slice(bytes).map_err(|_| Reject::Malformed)?;
        let key_is_hex = telemetry.public_key.len() == 64
            && telemetry
                .public_key
                .bytes()
                .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b));
        if telemetry.schema != TELEMETRY_SCHEMA_VERSION
            || telemetry.robot != key_robot
            || !key_is_hex
        {
            return Err(Reject::Malformed);
        }
        Ok(telemetry)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Telemetry {
        Telemetry {
            schema: TELEMETRY_SCHEMA_VERSION,
            team: "t".into(),
            robot: "r1".into(),
            public_key: "ab".repeat(32),
            position: Some(Position {
                x_m: 12.5,
                y_m: -3.0,
            }),
            landmarks: vec![LandmarkSeen {
                id: 4,
                quality: 0.9,
            }],
            finalized_height: 17,
            stake: 100.0,
            navigability: 0.25,
            timestamp_ms: 1_700_000_000_000,
            assist: AssistStats {
                asks_sent: 3,
                cosigned: 2,
                ..AssistStats::default()
            },
        }
    }

    #[test]
    fn telemetry_round_trips_through_json() {
        // Proves that a published document parses back to the same value.
        let t = sample();
        let bytes = t.to_json().unwrap();
        assert_eq!(Telemetry::from_json("r1", &bytes).unwrap(), t);
    }

    #[test]
    fn telemetry_json_has_the_documented_field_names() {
        // Proves the field names that docs/NETWORK.md and the Python test rely on.
        let value: serde_json::Value =
            serde_json::from_slice(&sample().to_json().unwrap()).unwrap();
        for field in [
            "schema",
            "team",
            "robot",
            "public_key",
            "position",
            "landmarks",
            "finalized_height",
            "stake",
            "navigability",
            "timestamp_ms",
            "assist",
        ] {
            assert!(value.get(field).is_some(), "missing {field}");
        }
        assert_eq!(value["position"]["x_m"], 12.5);
        assert_eq!(value["landmarks"][0]["id"], 4);
        let mut unknown = sample();
        unknown.position = None;
        let value: serde_json::Value = serde_json::from_slice(&unknown.to_json().unwrap()).unwrap();
        assert!(value["position"].is_null());
    }

    #[test]
    fn telemetry_for_another_robot_or_schema_is_malformed() {
        // Proves that a document cannot claim another robot's key or an unknown schema version.
        let bytes = sample().to_json().unwrap();
        assert_eq!(Telemetry::from_json("r2", &bytes), Err(Reject::Malformed));
        let mut future = sample();
        future.schema = TELEMETRY_SCHEMA_VERSION + 1;
        let bytes = future.to_json().unwrap();
        assert_eq!(Telemetry::from_json("r1", &bytes), Err(Reject::Malformed));
        assert_eq!(
            Telemetry::from_json("r1", b"{not json"),
            Err(Reject::Malformed)
        );
    }
}
