//! run.mcap: the run as timestamped messages that Foxglove and the Python `mcap` library read.
//!
//! Every channel carries JSON (`message_encoding = "json"`) described by a JSON Schema
//! (`schema encoding = "jsonschema"`). Log time is the simulation tick times [`TICK_NS`].
//! - `/world` (once, at time 0): landmarks (x, y) and walls (x1, y1, x2, y2);
//! - `/robots/poses` (every tick): each robot's id, type and position;
//! - `/robots/observations` (every loop, one per robot): the claimed recognitions;
//! - `/ledger/blocks` (when a block is final): height, hash, proposer, transaction counts and
//!   the mean navigability.

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::Path;

use mcap::records::MessageHeader;
use mcap::{WriteOptions, Writer};
use serde_json::json;

use crate::error::SimError;
use crate::run::RunResult;

/// Nanoseconds of log time per simulation tick (a tick is shown as 0.1 s).
pub const TICK_NS: u64 = 100_000_000;

const WORLD_SCHEMA: &str = r#"{"type":"object","title":"navchain.World","properties":{"width":{"type":"number"},"height":{"type":"number"},"landmarks":{"type":"array","items":{"type":"object","properties":{"id":{"type":"integer"},"x":{"type":"number"},"y":{"type":"number"}}}},"walls":{"type":"array","items":{"type":"object","properties":{"x1":{"type":"number"},"y1":{"type":"number"},"x2":{"type":"number"},"y2":{"type":"number"}}}}}}"#;
const POSES_SCHEMA: &str = r#"{"type":"object","title":"navchain.RobotPoses","properties":{"tick":{"type":"integer"},"robots":{"type":"array","items":{"type":"object","properties":{"id":{"type":"integer"},"type":{"type":"string"},"x":{"type":"number"},"y":{"type":"number"}}}}}}"#;
const OBSERVATION_SCHEMA: &str = r#"{"type":"object","title":"navchain.Observation","properties":{"tick":{"type":"integer"},"loop":{"type":"integer"},"robot":{"type":"integer"},"recognitions":{"type":"array","items":{"type":"object","properties":{"landmark":{"type":"integer"},"quality":{"type":"number"}}}}}}"#;
const BLOCK_SCHEMA: &str = r#"{"type":"object","title":"navchain.Block","properties":{"height":{"type":"integer"},"hash":{"type":"string"},"proposer":{"type":"integer"},"round":{"type":"integer"},"tick":{"type":"integer"},"final_tick":{"type":"integer"},"txs":{"type":"integer"},"observe":{"type":"integer"},"assist":{"type":"integer"},"nav_outcome":{"type":"integer"},"evidence":{"type":"integer"},"navigability_mean":{"type":"number"}}}"#;

/// Write run.mcap into `dir`.
pub fn write_mcap(run: &RunResult, path: &Path) -> Result<(), SimError> {
    let fail = |e: mcap::McapError| SimError::output(path, e);
    let file = std::fs::File::create(path).map_err(|e| SimError::output(path, e))?;
    let options = WriteOptions::new()
        .compression(None)
        .profile("")
        .library("navchain-sim");
    let mut writer = Writer::with_options(BufWriter::new(file), options).map_err(fail)?;
    let no_meta = BTreeMap::new();
    let channel = |writer: &mut Writer<_>, topic: &str, name: &str, schema: &str| {
        let schema_id = writer
            .add_schema(name, "jsonschema", schema.as_bytes())
            .map_err(fail)?;
        writer
            .add_channel(schema_id, topic, "json", &no_meta)
            .map_err(fail)
    };
    let world_ch = channel(&mut writer, "/world", "navchain.World", WORLD_SCHEMA)?;
    let poses_ch = channel(
        &mut writer,
        "/robots/poses",
        "navchain.RobotPoses",
        POSES_SCHEMA,
    )?;
    let obs_ch = channel(
        &mut writer,
        "/robots/observations",
        "navchain.Observation",
        OBSERVATION_SCHEMA,
    )?;
    let block_ch = channel(
        &mut writer,
        "/ledger/blocks",
        "navchain.Block",
        BLOCK_SCHEMA,
    )?;

    // (log time, channel, order) -> payload; written in time order.
    let mut messages: BTreeMap<(u64, u16, u64), Vec<u8>> = BTreeMap::new();
    let mut order = 0u64;
    let mut push = |tick: u64, channel: u16, value: serde_json::Value| {
        order += 1;
        messages.insert((tick, channel, order), value.to_string().into_bytes());
    };
    let world = &run.world;
    push(
        0,
        world_ch,
        json!({
            "width": world.width,
            "height": world.height,
            "landmarks": world.landmarks.iter().enumerate()
                .map(|(id, p)| json!({"id": id, "x": p.x, "y": p.y})).collect::<Vec<_>>(),
            "walls": world.walls.iter()
                .map(|w| json!({"x1": w.a.x, "y1": w.a.y, "x2": w.b.x, "y2": w.b.y})).collect::<Vec<_>>(),
        }),
    );
    let steps = run
        .team
        .robots
        .iter()
        .map(|r| r.trajectory.len())
        .max()
        .unwrap_or(0);
    let names: Vec<String> = run
        .team
        .robots
        .iter()
        .map(|r| {
            run.team
                .types
                .get(r.kind)
                .map_or_else(String::new, |k| k.name.clone())
        })
        .collect();
    for tick in 0..steps {
        let robots: Vec<serde_json::Value> = run
            .team
            .robots
            .iter()
            .zip(&names)
            .filter_map(|(r, name)| {
                r.trajectory
                    .get(tick)
                    .map(|p| json!({"id": r.id, "type": name, "x": p.x, "y": p.y}))
            })
            .collect();
        push(
            tick as u64,
            poses_ch,
            json!({"tick": tick, "robots": robots}),
        );
    }
    for record in &run.loops {
        for (robot, row) in record.claimed.iter().enumerate() {
            let recognitions: Vec<serde_json::Value> = row
                .iter()
                .map(|(landmark, quality)| json!({"landmark": landmark, "quality": quality}))
                .collect();
            push(
                record.tick,
                obs_ch,
                json!({"tick": record.tick, "loop": record.loop_index, "robot": robot, "recognitions": recognitions}),
            );
        }
    }
    for b in &run.blocks {
        push(
            b.final_tick,
            block_ch,
            json!({
                "height": b.height, "hash": b.hash, "proposer": b.proposer, "round": b.round,
                "tick": b.tick, "final_tick": b.final_tick, "txs": b.txs, "observe": b.observe,
                "assist": b.assist, "nav_outcome": b.nav_outcome, "evidence": b.evidence,
                "navigability_mean": b.navigability_mean,
            }),
        );
    }
    let mut sequences: BTreeMap<u16, u32> = BTreeMap::new();
    for ((tick, channel, _), data) in messages {
        let sequence = sequences.entry(channel).or_insert(0);
        *sequence += 1;
        let time = tick.saturating_mul(TICK_NS);
        writer
            .write_to_known_channel(
                &MessageHeader {
                    channel_id: channel,
                    sequence: *sequence,
                    log_time: time,
                    publish_time: time,
                },
                &data,
            )
            .map_err(fail)?;
    }
    writer.finish().map_err(fail)?;
    Ok(())
}
