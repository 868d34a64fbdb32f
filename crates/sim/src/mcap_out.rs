//! run.mcap: the run as timestamped messages that Foxglove and the Python `mcap` library read.
//!
//! Every channel carries JSON (`message_encoding = "json"`) described by a JSON Schema
//! (`schema encoding = "jsonschema"`). Log time is the simulation tick times [`TICK_NS`].
//! - `/world` (once, at time 0): landmarks (x, y) and walls (x1, y1, x2, y2);
//! - `/robots/poses` (every tick): each robot's id, type and position;
//! - `/robots/observations` (every loop, one per robot): the claimed recognitions;
//! - `/ledger/blocks` (when a block is final): height, hash, proposer, transaction counts and
//!   the mean navigability.
//!
//! Beside them, the channels Foxglove's panels draw ([`crate::foxglove::Topic`], the same as
//! `navchain sim --live` serves): `foxglove.SceneUpdate` (`/scene/world`, `/scene/robots`,
//! `/scene/links`, `/scene/routes`), `foxglove.FrameTransforms` (`/tf`), `foxglove.Log`
//! (`/log`) with Foxglove's published JSON schemas, and the plot channels `/plot/stakes`,
//! `/plot/navigability`, `/plot/success`. Their `{sec, nsec}` timestamps equal their log times.

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::Path;

use mcap::records::MessageHeader;
use mcap::{WriteOptions, Writer};
use navchain_core::recognition::Recognition;
use navchain_core::{Point, Wall};
use serde::Serialize;
use serde::ser::SerializeSeq;

use crate::error::SimError;
use crate::foxglove::{FinalBlock, Topic, known, outline_of, scene_of, shared_of};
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
    let mut foxglove_ch: BTreeMap<Topic, u16> = BTreeMap::new();
    for topic in Topic::ALL {
        let id = channel(
            &mut writer,
            topic.topic(),
            topic.schema_name(),
            &topic.schema(),
        )?;
        foxglove_ch.insert(topic, id);
    }
    let mut scene = scene_of(&run.world, &run.team, 0, TICK_NS);
    let chain: BTreeMap<u64, &navchain_ledger::block::Block> = run
        .ledger
        .chain
        .iter()
        .map(|c| (c.block.header.height, &c.block))
        .collect();

    // Written in log-time order as it is made (no copy of the whole run in memory), from the
    // walk run.ros2.mcap is written from too. Each navchain message is serialized from borrowed
    // structs into one reused buffer (no JSON value tree); their fields are in sorted key order,
    // the order serde_json's map wrote before, so the bytes are those of earlier runs.
    let mut out = Out {
        writer,
        sequences: BTreeMap::new(),
        buffer: Vec::new(),
        path,
    };
    let world = &run.world;
    let steps = run_steps(run);
    let names: Vec<&str> = run
        .team
        .robots
        .iter()
        .map(|r| run.team.types.get(r.kind).map_or("", |k| k.name.as_str()))
        .collect();
    let stride = crate::foxglove::tf_stride(run.team.robots.len() as u64, steps);
    let mut robots: Vec<PoseMsg> = Vec::with_capacity(run.team.robots.len());
    in_log_order(run, |tick, item| {
        let time = tick.saturating_mul(TICK_NS);
        match item {
            Item::World => {
                out.put(
                    time,
                    world_ch,
                    &WorldMsg {
                        height: world.height,
                        landmarks: Seq(&world.landmarks, |(id, p): (usize, &Point)| LandmarkMsg {
                            id,
                            x: p.x,
                            y: p.y,
                        }),
                        walls: Seq(&world.walls, |(_, w): (usize, &Wall)| WallMsg {
                            x1: w.a.x,
                            x2: w.b.x,
                            y1: w.a.y,
                            y2: w.b.y,
                        }),
                        width: world.width,
                    },
                )?;
                out.scene(&foxglove_ch, &[scene.world(&outline_of(world), tick)])
            }
            Item::Poses => {
                robots.clear();
                robots.extend(run.team.robots.iter().zip(&names).filter_map(|(r, name)| {
                    r.trajectory.get(tick as usize).map(|p| PoseMsg {
                        id: r.id,
                        kind: name,
                        x: p.x,
                        y: p.y,
                    })
                }));
                out.put(
                    time,
                    poses_ch,
                    &PosesMsg {
                        robots: &robots,
                        tick,
                    },
                )?;
                let positions: Vec<Option<Point>> = run
                    .team
                    .robots
                    .iter()
                    .map(|r| {
                        Some(
                            r.trajectory
                                .get(tick as usize)
                                .or(r.trajectory.last())
                                .copied()
                                .unwrap_or(r.position),
                        )
                    })
                    .collect();
                // A large run keeps one /tf in `stride` ticks (and the last); the others are
                // not built.
                let transforms = tick % stride == 0 || tick + 1 == steps;
                let poses = scene.poses_with(tick, &positions, transforms);
                out.scene(&foxglove_ch, &poses)
            }
            Item::Observation { record, robot } => {
                let row = record.claimed.get(robot).map_or(&[][..], |row| &row[..]);
                out.put(
                    time,
                    obs_ch,
                    &ObservationMsg {
                        loop_index: record.loop_index,
                        recognitions: Seq(row, |(_, r): (usize, &Recognition)| RecognitionMsg {
                            landmark: r.landmark.0,
                            quality: r.q(),
                        }),
                        robot,
                        tick: record.tick,
                    },
                )
            }
            Item::LoopEnd(record) => {
                let links = scene.links(tick, &known(&record.positions), &shared_of(&record.pairs));
                out.scene(&foxglove_ch, &[links])
            }
            Item::Block(b) => {
                out.put(time, block_ch, &BlockMsg::of(b))?;
                let Some(block) = chain.get(&b.height) else {
                    return Ok(());
                };
                let messages = scene.block(
                    tick,
                    &FinalBlock {
                        block,
                        stakes: &b.stakes,
                        navigability_mean: b.navigability_mean,
                    },
                );
                out.scene(&foxglove_ch, &messages)
            }
        }
    })?;
    out.writer.finish().map_err(fail)?;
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
    /// After a loop's observations: the loop as a whole (run.mcap draws its shared-landmark
    /// links then).
    LoopEnd(&'a LoopRecord),
    /// A block, at the tick the simulator saw it final.
    Block(&'a BlockRecord),
}

/// Ticks of the longest trajectory: the ticks that have poses.
fn run_steps(run: &RunResult) -> u64 {
    run.team
        .robots
        .iter()
        .map(|r| r.trajectory.len())
        .max()
        .unwrap_or(0) as u64
}

/// Calls `emit(tick, item)` for every message of the run, in log-time order: at each tick the
/// world (tick 0), the poses, each loop's observations (one per robot) and its end, then the
/// blocks final then. run.mcap and run.ros2.mcap are both written from it, so they hold the
/// same messages.
pub(crate) fn in_log_order<E>(
    run: &RunResult,
    mut emit: impl FnMut(u64, Item<'_>) -> Result<(), E>,
) -> Result<(), E> {
    emit(0, Item::World)?;
    let steps = run_steps(run);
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
            emit(record.tick, Item::LoopEnd(record))?;
        }
        while let Some(b) = blocks.next_if(|b| b.final_tick == tick) {
            emit(b.final_tick, Item::Block(b))?;
        }
    }
    Ok(())
}

/// The MCAP writer and each channel's message sequence.
struct Out<'a, W: std::io::Write + std::io::Seek> {
    writer: Writer<W>,
    sequences: BTreeMap<u16, u32>,
    /// One buffer reused for every message's JSON text.
    buffer: Vec<u8>,
    path: &'a Path,
}

impl<W: std::io::Write + std::io::Seek> Out<'_, W> {
    /// One message at `time` ns (log time = publish time).
    fn put<T: Serialize + ?Sized>(
        &mut self,
        time: u64,
        channel: u16,
        value: &T,
    ) -> Result<(), SimError> {
        let mut buffer = std::mem::take(&mut self.buffer);
        buffer.clear();
        serde_json::to_writer(&mut buffer, value).map_err(|e| SimError::output(self.path, e))?;
        let written = self.put_json(time, channel, &buffer);
        self.buffer = buffer;
        written
    }

    /// One message of JSON text `json` at `time` ns.
    fn put_json(&mut self, time: u64, channel: u16, json: &[u8]) -> Result<(), SimError> {
        let sequence = self.sequences.entry(channel).or_insert(0);
        *sequence += 1;
        self.writer
            .write_to_known_channel(
                &MessageHeader {
                    channel_id: channel,
                    sequence: *sequence,
                    log_time: time,
                    publish_time: time,
                },
                json,
            )
            .map_err(|e| SimError::output(self.path, e))
    }

    /// Scene messages, each on its topic's channel.
    fn scene(
        &mut self,
        channels: &BTreeMap<Topic, u16>,
        messages: &[crate::foxglove::Message],
    ) -> Result<(), SimError> {
        for m in messages {
            if let Some(&channel) = channels.get(&m.topic) {
                self.put_json(m.time_ns, channel, m.json.as_bytes())?;
            }
        }
        Ok(())
    }
}

/// A slice serialized as a JSON array of `f(index, item)`, without collecting.
struct Seq<'a, T, F>(&'a [T], F);

impl<'a, T, U: Serialize, F: Fn((usize, &'a T)) -> U> Serialize for Seq<'a, T, F> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut seq = serializer.serialize_seq(Some(self.0.len()))?;
        for item in self.0.iter().enumerate() {
            seq.serialize_element(&(self.1)(item))?;
        }
        seq.end()
    }
}

// The messages, fields in sorted key order (see `write_mcap`).

#[derive(Serialize)]
struct WorldMsg<L: Serialize, W: Serialize> {
    height: f64,
    landmarks: L,
    walls: W,
    width: f64,
}

#[derive(Serialize)]
struct LandmarkMsg {
    id: usize,
    x: f64,
    y: f64,
}

#[derive(Serialize)]
struct WallMsg {
    x1: f64,
    x2: f64,
    y1: f64,
    y2: f64,
}

#[derive(Serialize)]
struct PosesMsg<'a> {
    robots: &'a [PoseMsg<'a>],
    tick: u64,
}

#[derive(Serialize)]
struct PoseMsg<'a> {
    id: u32,
    #[serde(rename = "type")]
    kind: &'a str,
    x: f64,
    y: f64,
}

#[derive(Serialize)]
struct ObservationMsg<R: Serialize> {
    #[serde(rename = "loop")]
    loop_index: u32,
    recognitions: R,
    robot: usize,
    tick: u64,
}

#[derive(Serialize)]
struct RecognitionMsg {
    landmark: u32,
    quality: f64,
}

/// The `navchain.Block` message (run.ros2.mcap carries its text in a `std_msgs/String`).
#[derive(Serialize)]
pub(crate) struct BlockMsg<'a> {
    assist: u32,
    evidence: u32,
    final_tick: u64,
    hash: &'a str,
    height: u64,
    nav_outcome: u32,
    navigability_mean: f64,
    observe: u32,
    proposer: u32,
    round: u32,
    tick: u64,
    txs: u32,
}

impl<'a> BlockMsg<'a> {
    pub(crate) fn of(b: &'a BlockRecord) -> Self {
        BlockMsg {
            assist: b.assist,
            evidence: b.evidence,
            final_tick: b.final_tick,
            hash: &b.hash,
            height: b.height,
            nav_outcome: b.nav_outcome,
            navigability_mean: b.navigability_mean,
            observe: b.observe,
            proposer: b.proposer,
            round: b.round,
            tick: b.tick,
            txs: b.txs,
        }
    }
}
