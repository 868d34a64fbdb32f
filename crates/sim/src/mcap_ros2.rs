//! run.ros2.mcap (`[output] ros2_mcap = true`): the messages of run.mcap as a ROS 2 recording,
//! so that ROS 2 bag tools and Foxglove read it as one (docs/SIMULATION.md).
//!
//! The file has MCAP's ROS 2 profile (`ros2`); each channel carries CDR messages
//! (`message_encoding = "cdr"`, the little-endian CDR with its 4-byte header that rosbag2
//! records) of a ROS 2 type, whose schema is the type's `.msg` definition with each type it
//! refers to (`schema encoding = "ros2msg"`). Types and encoders are the node's ROS 2 face's
//! own (`navchain_net::ros2`), so the recording and the face speak the same messages:
//! - `/world` (`visualization_msgs/msg/MarkerArray`, once at time 0): a sphere per landmark
//!   (`ns` `landmarks`, `id` the landmark) and a box per wall (`ns` `walls`);
//! - `/robots/poses` (`geometry_msgs/msg/PoseArray`, every tick): every robot's position, in
//!   robot id order;
//! - `/robots/observations` (`navchain_msgs/msg/Observation`, one per robot per loop): the
//!   claimed recognitions, `header.frame_id` `r<id>` the robot, `pose` where it stood;
//! - `/ledger/blocks` (`std_msgs/msg/String`, one per finalized block): the JSON of run.mcap's
//!   `/ledger/blocks` message.
//!
//! Header stamps are the log time (tick x 0.1 s from 0, the run's own clock).

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::Path;

use mcap::records::MessageHeader;
use mcap::{WriteOptions, Writer};
use navchain_net::ros2::msgs::{self, Header, Marker, Observation, Pose, Recognition, Time};
use navchain_net::ros2::types::{self, TypeDesc};

use crate::error::SimError;
use crate::mcap_out::{BlockMsg, Item, TICK_NS, in_log_order};
use crate::run::RunResult;

/// The MCAP profile of a ROS 2 recording.
pub const ROS2_PROFILE: &str = "ros2";

/// Marker types and the one action used (visualization_msgs/msg/Marker's constants).
const MARKER_CUBE: i32 = 1;
const MARKER_SPHERE: i32 = 2;
const MARKER_ADD: i32 = 0;

/// The channels: topic and type.
const CHANNELS: [(&str, TypeDesc); 4] = [
    ("/world", types::MARKER_ARRAY),
    ("/robots/poses", types::POSE_ARRAY),
    ("/robots/observations", types::OBSERVATION),
    ("/ledger/blocks", types::STRING),
];

fn header(tick: u64) -> Header {
    Header {
        stamp: Time::from_unix_ns(u128::from(tick.saturating_mul(TICK_NS))),
        frame_id: "map".to_string(),
    }
}

fn world_markers(run: &RunResult) -> Vec<Marker> {
    let world = &run.world;
    let landmarks = world.landmarks.iter().enumerate().map(|(id, p)| Marker {
        header: header(0),
        ns: "landmarks".to_string(),
        id: i32::try_from(id).unwrap_or(i32::MAX),
        kind: MARKER_SPHERE,
        action: MARKER_ADD,
        pose: Pose::planar(p.x, p.y, 0.0),
        scale: [1.0, 1.0, 1.0],
        color: [1.0, 0.8, 0.1, 1.0],
        text: String::new(),
    });
    let walls = world.walls.iter().enumerate().map(|(id, w)| {
        let (dx, dy) = (w.b.x - w.a.x, w.b.y - w.a.y);
        Marker {
            header: header(0),
            ns: "walls".to_string(),
            id: i32::try_from(id).unwrap_or(i32::MAX),
            kind: MARKER_CUBE,
            action: MARKER_ADD,
            pose: Pose::planar((w.a.x + w.b.x) / 2.0, (w.a.y + w.b.y) / 2.0, dy.atan2(dx)),
            scale: [dx.hypot(dy), 0.3, 2.0],
            color: [0.5, 0.5, 0.5, 1.0],
            text: String::new(),
        }
    });
    landmarks.chain(walls).collect()
}

/// Write run.ros2.mcap at `path`.
pub fn write_mcap_ros2(run: &RunResult, path: &Path) -> Result<(), SimError> {
    let fail = |e: mcap::McapError| SimError::output(path, e);
    let file = std::fs::File::create(path).map_err(|e| SimError::output(path, e))?;
    let options = WriteOptions::new()
        .compression(None)
        .profile(ROS2_PROFILE)
        .library("navchain-sim");
    let mut writer = Writer::with_options(BufWriter::new(file), options).map_err(fail)?;
    let no_meta = BTreeMap::new();
    let mut channels = [0u16; 4];
    for (slot, (topic, desc)) in channels.iter_mut().zip(CHANNELS) {
        let definition = types::msg_definition(types::ALL, desc.name).map_err(|missing| {
            SimError::output(path, format!("{}: no description of {missing}", desc.name))
        })?;
        let schema_id = writer
            .add_schema(desc.name, "ros2msg", definition.as_bytes())
            .map_err(fail)?;
        *slot = writer
            .add_channel(schema_id, topic, "cdr", &no_meta)
            .map_err(fail)?;
    }
    let [world_ch, poses_ch, obs_ch, block_ch] = channels;
    let mut sequences: BTreeMap<u16, u32> = BTreeMap::new();
    in_log_order(run, |tick, item| {
        let (channel, cdr) = match item {
            Item::World => (world_ch, msgs::encode_marker_array(&world_markers(run))),
            Item::Poses => {
                let poses: Vec<Pose> = run
                    .team
                    .robots
                    .iter()
                    .filter_map(|r| r.trajectory.get(tick as usize))
                    .map(|p| Pose::planar(p.x, p.y, 0.0))
                    .collect();
                (poses_ch, msgs::encode_pose_array(&header(tick), &poses))
            }
            Item::Observation { record, robot } => {
                let recognitions: Vec<Recognition> = record
                    .claimed
                    .get(robot)
                    .map(|row| {
                        row.iter()
                            .map(|r| Recognition {
                                landmark: r.landmark.0,
                                // The ledger's fixed-point quality (1/10000), which f32 holds.
                                quality: r.q() as f32,
                            })
                            .collect()
                    })
                    .unwrap_or_default();
                let position = record.positions.get(robot);
                let observation = Observation {
                    header: Header {
                        frame_id: format!("r{robot}"),
                        ..header(record.tick)
                    },
                    recognitions,
                    pose_known: position.is_some(),
                    pose: position.map_or_else(Pose::default, |p| Pose::planar(p.x, p.y, 0.0)),
                };
                (obs_ch, observation.encode())
            }
            Item::Block(b) => {
                let text = serde_json::to_string(&BlockMsg::of(b))
                    .map_err(|e| SimError::output(path, e))?;
                (block_ch, msgs::encode_string(&text))
            }
            // run.mcap's links; nothing here.
            Item::LoopEnd(_) => return Ok(()),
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
                &cdr,
            )
            .map_err(fail)
    })?;
    writer.finish().map_err(fail)?;
    Ok(())
}
