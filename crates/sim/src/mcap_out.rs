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
use crate::run::{BlockRecord, LoopRecord, RunResult};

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

    // Written in log-time order as it is made (no copy of the whole run in memory).
    let mut sequences: BTreeMap<u16, u32> = BTreeMap::new();
    let names: Vec<&str> = run
        .team
        .robots
        .iter()
        .map(|r| run.team.types.get(r.kind).map_or("", |k| k.name.as_str()))
        .collect();
    let world = &run.world;
    in_log_order(run, |tick, item| {
        let (channel, value) = match item {
            Item::World => (
                world_ch,
                json!({
                    "width": world.width,
                    "height": world.height,
                    "landmarks": world.landmarks.iter().enumerate()
                        .map(|(id, p)| json!({"id": id, "x": p.x, "y": p.y})).collect::<Vec<_>>(),
                    "walls": world.walls.iter()
                        .map(|w| json!({"x1": w.a.x, "y1": w.a.y, "x2": w.b.x, "y2": w.b.y})).collect::<Vec<_>>(),
                }),
            ),
            Item::Poses => {
                let robots: Vec<serde_json::Value> = run
                    .team
                    .robots
                    .iter()
                    .zip(&names)
                    .filter_map(|(r, name)| {
                        r.trajectory
                            .get(tick as usize)
                            .map(|p| json!({"id": r.id, "type": name, "x": p.x, "y": p.y}))
                    })
                    .collect();
                (poses_ch, json!({"tick": tick, "robots": robots}))
            }
            Item::Observation { record, robot } => {
                let recognitions: Vec<serde_json::Value> = record
                    .claimed
                    .get(robot)
                    .map(|row| {
                        row.iter()
                            .map(|r| json!({"landmark": r.landmark.0, "quality": r.q()}))
                            .collect()
                    })
                    .unwrap_or_default();
                (
                    obs_ch,
                    json!({"tick": record.tick, "loop": record.loop_index, "robot": robot, "recognitions": recognitions}),
                )
            }
            Item::Block(b) => (
                block_ch,
                json!({
                    "height": b.height, "hash": b.hash, "proposer": b.proposer, "round": b.round,
                    "tick": b.tick, "final_tick": b.final_tick, "txs": b.txs, "observe": b.observe,
                    "assist": b.assist, "nav_outcome": b.nav_outcome, "evidence": b.evidence,
                    "navigability_mean": b.navigability_mean,
                }),
            ),
        };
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
                value.to_string().as_bytes(),
            )
            .map_err(fail)
    })?;
    writer.finish().map_err(fail)?;
    Ok(())
}

/// One message of a recording, in the order [`in_log_order`] gives them.
#[derive(Clone, Copy)]
pub(crate) enum Item<'a> {
    /// The world, once, at tick 0.
    World,
    /// Every robot's position at the end of the tick.
    Poses,
    /// What robot `robot` claims in a loop (its `Observe`'s recognitions).
    Observation {
        record: &'a LoopRecord,
        robot: usize,
    },
    /// A block, at the tick the simulator saw it final.
    Block(&'a BlockRecord),
}

/// Calls `emit(tick, item)` for every message of the run, in log-time order: at each tick the
/// world (tick 0), the poses, the loop's observations (one per robot), then the blocks final
/// then. run.mcap and run.ros2.mcap are both written from it, so they hold the same messages.
pub(crate) fn in_log_order<E>(
    run: &RunResult,
    mut emit: impl FnMut(u64, Item<'_>) -> Result<(), E>,
) -> Result<(), E> {
    emit(0, Item::World)?;
    let steps = run
        .team
        .robots
        .iter()
        .map(|r| r.trajectory.len())
        .max()
        .unwrap_or(0) as u64;
    let last_block_tick = run.blocks.iter().map(|b| b.final_tick).max().unwrap_or(0);
    let last_loop_tick = run.loops.iter().map(|l| l.tick).max().unwrap_or(0);
    let end = steps.max(last_block_tick + 1).max(last_loop_tick + 1);
    let mut loops = run.loops.iter().peekable();
    // By final tick (stable, so heights stay in order within a tick): `next_if` below must
    // never wait on a block that is out of order.
    let mut by_final: Vec<&BlockRecord> = run.blocks.iter().collect();
    by_final.sort_by_key(|b| b.final_tick);
    let mut blocks = by_final.into_iter().peekable();
    for tick in 0..end {
        if tick < steps {
            emit(tick, Item::Poses)?;
        }
        while let Some(record) = loops.next_if(|l| l.tick == tick) {
            for robot in 0..record.claimed.len() {
                emit(record.tick, Item::Observation { record, robot })?;
            }
        }
        while let Some(b) = blocks.next_if(|b| b.final_tick == tick) {
            emit(b.final_tick, Item::Block(b))?;
        }
    }
    Ok(())
}
