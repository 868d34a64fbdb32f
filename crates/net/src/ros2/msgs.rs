//! The messages of the node's ROS 2 face, with their CDR encoding ([`super::cdr`]) in the
//! field order of their type descriptions ([`super::types`]).

use super::cdr::{CdrError, CdrReader, CdrWriter};

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// From nanoseconds since the UNIX epoch.
    pub fn from_unix_ns(ns: u128) -> Time {
        Time {
            sec: i32::try_from(ns / 1_000_000_000).unwrap_or(i32::MAX),
            nanosec: u32::try_from(ns % 1_000_000_000).unwrap_or(0),
        }
    }

    fn write(&self, w: &mut CdrWriter) {
        w.i32(self.sec);
        w.u32(self.nanosec);
    }

    fn read(r: &mut CdrReader<'_>, what: &str) -> Result<Time, CdrError> {
        Ok(Time {
            sec: r.i32(what)?,
            nanosec: r.u32(what)?,
        })
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

impl Header {
    fn write(&self, w: &mut CdrWriter) {
        self.stamp.write(w);
        w.string(&self.frame_id);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Header, CdrError> {
        Ok(Header {
            stamp: Time::read(r, "header.stamp")?,
            frame_id: r.string("header.frame_id")?,
        })
    }
}

/// `geometry_msgs/msg/Pose`: position and orientation (a quaternion x, y, z, w).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    pub position: [f64; 3],
    pub orientation: [f64; 4],
}

impl Pose {
    /// A pose in the plane: at (x, y), turned `yaw` radians about z.
    pub fn planar(x: f64, y: f64, yaw: f64) -> Pose {
        let half = yaw / 2.0;
        Pose {
            position: [x, y, 0.0],
            orientation: [0.0, 0.0, half.sin(), half.cos()],
        }
    }

    /// The yaw of the orientation (rotation about z), radians.
    pub fn yaw(&self) -> f64 {
        let [x, y, z, w] = self.orientation;
        (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
    }

    fn write(&self, w: &mut CdrWriter) {
        for v in self.position.iter().chain(self.orientation.iter()) {
            w.f64(*v);
        }
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Pose, CdrError> {
        let mut pose = Pose::default();
        for v in pose.position.iter_mut() {
            *v = r.f64("pose.position")?;
        }
        for v in pose.orientation.iter_mut() {
            *v = r.f64("pose.orientation")?;
        }
        Ok(pose)
    }
}

/// `geometry_msgs/msg/PoseStamped`.
pub fn encode_pose_stamped(header: &Header, pose: &Pose) -> Vec<u8> {
    let mut w = CdrWriter::new();
    header.write(&mut w);
    pose.write(&mut w);
    w.finish()
}

/// `geometry_msgs/msg/PoseArray`.
pub fn encode_pose_array(header: &Header, poses: &[Pose]) -> Vec<u8> {
    let mut w = CdrWriter::new();
    header.write(&mut w);
    w.len(poses.len());
    for pose in poses {
        pose.write(&mut w);
    }
    w.finish()
}

/// `std_msgs/msg/String`.
pub fn encode_string(data: &str) -> Vec<u8> {
    let mut w = CdrWriter::new();
    w.string(data);
    w.finish()
}

/// `navchain_msgs/msg/Recognition`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recognition {
    pub landmark: u32,
    pub quality: f32,
}

/// `navchain_msgs/msg/Observation`.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    pub header: Header,
    pub recognitions: Vec<Recognition>,
    pub pose_known: bool,
    pub pose: Pose,
}

impl Observation {
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        self.header.write(&mut w);
        w.len(self.recognitions.len());
        for r in &self.recognitions {
            w.u32(r.landmark);
            w.f32(r.quality);
        }
        w.bool(self.pose_known);
        self.pose.write(&mut w);
        w.finish()
    }

    pub fn decode(bytes: &[u8]) -> Result<Observation, CdrError> {
        let mut r = CdrReader::new(bytes)?;
        let header = Header::read(&mut r)?;
        let n = r.len("recognitions", 8)?;
        let mut recognitions = Vec::with_capacity(n);
        for _ in 0..n {
            recognitions.push(Recognition {
                landmark: r.u32("recognitions[].landmark")?,
                quality: r.f32("recognitions[].quality")?,
            });
        }
        let pose_known = r.bool("pose_known")?;
        let pose = Pose::read(&mut r)?;
        r.finish()?;
        Ok(Observation {
            header,
            recognitions,
            pose_known,
            pose,
        })
    }
}

fn write_u32s(w: &mut CdrWriter, values: &[u32]) {
    w.len(values.len());
    for v in values {
        w.u32(*v);
    }
}

fn read_u32s(r: &mut CdrReader<'_>, what: &str) -> Result<Vec<u32>, CdrError> {
    let n = r.len(what, 4)?;
    (0..n).map(|_| r.u32(what)).collect()
}

/// `navchain_msgs/msg/Outcome`. `absent_landmark` and `claimant` are -1 when not given.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Outcome {
    pub robots: Vec<u32>,
    pub landmarks: Vec<u32>,
    pub reached: bool,
    pub hop: u32,
    pub absent_landmark: i64,
    pub claimant: i64,
}

impl Outcome {
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        write_u32s(&mut w, &self.robots);
        write_u32s(&mut w, &self.landmarks);
        w.bool(self.reached);
        w.u32(self.hop);
        w.i64(self.absent_landmark);
        w.i64(self.claimant);
        w.finish()
    }

    pub fn decode(bytes: &[u8]) -> Result<Outcome, CdrError> {
        let mut r = CdrReader::new(bytes)?;
        let outcome = Outcome {
            robots: read_u32s(&mut r, "robots")?,
            landmarks: read_u32s(&mut r, "landmarks")?,
            reached: r.bool("reached")?,
            hop: r.u32("hop")?,
            absent_landmark: r.i64("absent_landmark")?,
            claimant: r.i64("claimant")?,
        };
        r.finish()?;
        Ok(outcome)
    }
}

/// `navchain_msgs/srv/Plan_Request`. An empty planner is the default (`pos`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlanRequest {
    pub goal: u32,
    pub planner: String,
    pub robust: bool,
}

impl PlanRequest {
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        w.u32(self.goal);
        w.string(&self.planner);
        w.bool(self.robust);
        w.finish()
    }

    pub fn decode(bytes: &[u8]) -> Result<PlanRequest, CdrError> {
        let mut r = CdrReader::new(bytes)?;
        let request = PlanRequest {
            goal: r.u32("goal")?,
            planner: r.string("planner")?,
            robust: r.bool("robust")?,
        };
        r.finish()?;
        Ok(request)
    }
}

/// `navchain_msgs/srv/Plan_Response`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlanResponse {
    pub found: bool,
    pub height: u64,
    pub robots: Vec<u32>,
    pub landmarks: Vec<u32>,
    pub reliability: f64,
    pub reason: String,
    pub detail: String,
}

impl PlanResponse {
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        w.bool(self.found);
        w.u64(self.height);
        write_u32s(&mut w, &self.robots);
        write_u32s(&mut w, &self.landmarks);
        w.f64(self.reliability);
        w.string(&self.reason);
        w.string(&self.detail);
        w.finish()
    }

    pub fn decode(bytes: &[u8]) -> Result<PlanResponse, CdrError> {
        let mut r = CdrReader::new(bytes)?;
        let response = PlanResponse {
            found: r.bool("found")?,
            height: r.u64("height")?,
            robots: read_u32s(&mut r, "robots")?,
            landmarks: read_u32s(&mut r, "landmarks")?,
            reliability: r.f64("reliability")?,
            reason: r.string("reason")?,
            detail: r.string("detail")?,
        };
        r.finish()?;
        Ok(response)
    }
}

/// `diagnostic_msgs/msg/DiagnosticStatus` (levels: 0 OK, 1 WARN, 2 ERROR, 3 STALE).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct DiagnosticStatus {
    pub level: u8,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<(String, String)>,
}

/// `diagnostic_msgs/msg/DiagnosticArray`.
pub fn encode_diagnostic_array(header: &Header, status: &[DiagnosticStatus]) -> Vec<u8> {
    let mut w = CdrWriter::new();
    header.write(&mut w);
    w.len(status.len());
    for s in status {
        w.u8(s.level);
        w.string(&s.name);
        w.string(&s.message);
        w.string(&s.hardware_id);
        w.len(s.values.len());
        for (key, value) in &s.values {
            w.string(key);
            w.string(value);
        }
    }
    w.finish()
}

/// The parts of a `visualization_msgs/msg/Marker` the node sets; the others are zero/empty.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Marker {
    pub header: Header,
    pub ns: String,
    pub id: i32,
    /// 9: TEXT_VIEW_FACING, 4: LINE_STRIP, 2: SPHERE.
    pub kind: i32,
    /// 0: ADD, 3: DELETEALL.
    pub action: i32,
    pub pose: Pose,
    pub scale: [f64; 3],
    pub color: [f32; 4],
    pub text: String,
}

/// `visualization_msgs/msg/MarkerArray` (Jazzy's Marker).
pub fn encode_marker_array(markers: &[Marker]) -> Vec<u8> {
    let mut w = CdrWriter::new();
    w.len(markers.len());
    for m in markers {
        m.header.write(&mut w);
        w.string(&m.ns);
        w.i32(m.id);
        w.i32(m.kind);
        w.i32(m.action);
        m.pose.write(&mut w);
        for v in m.scale {
            w.f64(v);
        }
        for v in m.color {
            w.f32(v);
        }
        // lifetime (0: forever), frame_locked, points, colors, texture_resource.
        Time::default().write(&mut w);
        w.bool(false);
        w.len(0);
        w.len(0);
        w.string("");
        // texture: a CompressedImage with an empty header, format and data.
        Header::default().write(&mut w);
        w.string("");
        w.bytes(&[]);
        // uv_coordinates, text, mesh_resource, mesh_file (filename, data), embedded materials.
        w.len(0);
        w.string(&m.text);
        w.string("");
        w.string("");
        w.bytes(&[]);
        w.bool(false);
    }
    w.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inputs_round_trip_and_a_short_payload_is_refused() {
        let observation = Observation {
            header: Header {
                stamp: Time { sec: 3, nanosec: 4 },
                frame_id: "map".into(),
            },
            recognitions: vec![
                Recognition {
                    landmark: 3,
                    quality: 0.9,
                },
                Recognition {
                    landmark: 7,
                    quality: 0.5,
                },
            ],
            pose_known: true,
            pose: Pose::planar(1.0, 2.0, 0.5),
        };
        let bytes = observation.encode();
        assert_eq!(Observation::decode(&bytes).unwrap(), observation);
        for cut in [0, 3, 10, bytes.len() - 1] {
            assert!(Observation::decode(&bytes[..cut]).is_err(), "{cut}");
        }
        let outcome = Outcome {
            robots: vec![0, 1],
            landmarks: vec![2, 3],
            reached: false,
            hop: 1,
            absent_landmark: 3,
            claimant: -1,
        };
        assert_eq!(Outcome::decode(&outcome.encode()).unwrap(), outcome);
        // An Outcome is not an Observation.
        assert!(Observation::decode(&outcome.encode()).is_err());
        let request = PlanRequest {
            goal: 4,
            planner: "bfs".into(),
            robust: true,
        };
        assert_eq!(PlanRequest::decode(&request.encode()).unwrap(), request);
        let yaw = Pose::planar(0.0, 0.0, 1.2).yaw();
        assert!((yaw - 1.2).abs() < 1e-12);
    }
}
