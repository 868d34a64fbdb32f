//! The node's ROS 2 face (docs/ROS2.md): the glue between the face's messages (`navchain_net::ros2`) and the robot API's request handling
//! ([`crate::robot::RobotSide::handle`]). Its `[ros2]` config table is
//! [`crate::files::Ros2Section`].
//!
//! Inputs are turned into the robot API's own JSON requests and handled by the same code as
//! the API's, so a ROS 2 observation is checked, signed and refused exactly as an API one is.
//! Outputs are read from the same replies (`status`) and documents (`events`).

use navchain_ledger::mempool::Pooled;
use navchain_ledger::state::State;
use navchain_net::api::ApiOp;
use navchain_net::api::json::{
    ObserveRequest, OutcomeRequest, PlanReply, PlanRequest, Pose as ApiPose, RecognitionJson,
    RouteRef, StatusReply,
};
use navchain_net::ros2::msgs::{self, DiagnosticStatus, Header, Marker, Pose, Time};
use navchain_net::ros2::{Output, Ros2Face, Ros2Input, Ros2Stats};

use crate::robot::{Reply, RobotSide};

fn now_time() -> Time {
    let ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    Time::from_unix_ns(ns)
}

fn header() -> Header {
    Header {
        stamp: now_time(),
        frame_id: "map".to_string(),
    }
}

/// The ROS 2 face and what the node remembers for it.
pub struct Ros2Side {
    face: Ros2Face,
    robot: String,
}

/// What handling one input produced: the transactions to submit.
pub type Submit = Vec<Pooled>;

impl Ros2Side {
    pub fn new(face: Ros2Face, robot: String) -> Ros2Side {
        Ros2Side { face, robot }
    }

    pub fn stats(&self) -> Ros2Stats {
        self.face.stats()
    }

    pub fn node_name(&self) -> String {
        let node = self.face.node();
        if node.namespace == "/" {
            format!("/{}", node.name)
        } else {
            format!("{}/{}", node.namespace, node.name)
        }
    }

    pub async fn close(self) {
        self.face.close().await;
    }

    /// One input: turned into the robot API's request and handled by `robot` as the API's
    /// are; the reply goes to `navchain/replies` (observe, outcome) or back to the caller
    /// (plan). Returns what to submit.
    pub async fn input(
        &mut self,
        input: Ros2Input,
        robot: &mut RobotSide,
        state: &State,
        now: u64,
    ) -> Submit {
        let no_blocks = |_: u64| Ok(None);
        match input {
            Ros2Input::Observe(observation) => {
                let request = observe_request(&observation);
                let payload = serde_json::to_vec(&request).unwrap_or_default();
                let handled = robot.handle(ApiOp::Observe, &payload, state, now, no_blocks);
                self.replied("observe", &handled.reply).await;
                if handled.submit.is_empty() {
                    return Vec::new();
                }
                if let Some(pose) = robot.pose() {
                    let pose = Pose::planar(pose.x_m, pose.y_m, pose.yaw_rad.unwrap_or(0.0));
                    let cdr = msgs::encode_pose_stamped(&header(), &pose);
                    self.face.publish(Output::Pose, cdr).await;
                }
                handled.submit
            }
            Ros2Input::Outcome(outcome) => {
                let request = outcome_request(&outcome);
                let payload = serde_json::to_vec(&request).unwrap_or_default();
                let handled = robot.handle(ApiOp::Outcome, &payload, state, now, no_blocks);
                self.replied("outcome", &handled.reply).await;
                handled.submit
            }
            Ros2Input::Plan(request, call) => {
                let planner = if request.planner.is_empty() {
                    "pos".to_string()
                } else {
                    request.planner.clone()
                };
                let api_request = PlanRequest {
                    goal: request.goal,
                    planner,
                    robust: request.robust,
                };
                let payload = serde_json::to_vec(&api_request).unwrap_or_default();
                let handled = robot.handle(ApiOp::Plan, &payload, state, now, no_blocks);
                let response = match &handled.reply {
                    Reply::Json(bytes) => match serde_json::from_slice::<PlanReply>(bytes) {
                        Ok(reply) => plan_response(&reply),
                        Err(e) => error_response("internal", &e.to_string()),
                    },
                    Reply::Error(error) => {
                        self.face.count_refused_request();
                        let detail = match &error.field {
                            Some(field) => format!("{field}: {}", error.message),
                            None => error.message.clone(),
                        };
                        error_response(&error.error, &detail)
                    }
                    Reply::Bytes(_) => error_response("internal", "unexpected binary reply"),
                };
                if response.found {
                    let markers = route_markers(&self.robot, request.goal, &response, robot.pose());
                    self.face
                        .publish(Output::Routes, msgs::encode_marker_array(&markers))
                        .await;
                }
                call.reply(&response).await;
                handled.submit
            }
        }
    }

    /// Publishes the robot API's reply to an observe or outcome on `navchain/replies`:
    /// `{"op": .., "ok": <reply>}` or `{"op": .., "error": <error reply>}`.
    async fn replied(&self, op: &str, reply: &Reply) {
        let text = match reply {
            Reply::Json(bytes) => format!(
                "{{\"op\":\"{op}\",\"ok\":{}}}",
                String::from_utf8_lossy(bytes)
            ),
            Reply::Error(error) => {
                self.face.count_refused_request();
                format!(
                    "{{\"op\":\"{op}\",\"error\":{}}}",
                    String::from_utf8_lossy(&error.to_json())
                )
            }
            Reply::Bytes(_) => return,
        };
        self.face
            .publish(Output::Replies, msgs::encode_string(&text))
            .await;
    }

    /// The periodic outputs: `navchain/status` (this robot, and the face's counters) and
    /// `navchain/team` (every robot), from the robot API's own `status` reply.
    pub async fn telemetry(&mut self, robot: &mut RobotSide, state: &State, now: u64) {
        let handled = robot.handle(ApiOp::Status, b"{}", state, now, |_| Ok(None));
        let Reply::Json(bytes) = handled.reply else {
            return;
        };
        let Ok(status) = serde_json::from_slice::<StatusReply>(&bytes) else {
            return;
        };
        let header = header();
        let (status_msg, team_msg) = status_diagnostics(&status, &self.face.stats());
        self.face
            .publish(
                Output::Status,
                msgs::encode_diagnostic_array(&header, &[status_msg]),
            )
            .await;
        self.face
            .publish(
                Output::Team,
                msgs::encode_diagnostic_array(&header, &team_msg),
            )
            .await;
    }

    /// `navchain/blocks`: the robot API's `events` document of a finalized block.
    pub async fn finalized(&self, event_json: &[u8]) {
        let text = String::from_utf8_lossy(event_json);
        self.face
            .publish(Output::Blocks, msgs::encode_string(&text))
            .await;
    }
}

fn observe_request(o: &msgs::Observation) -> ObserveRequest {
    ObserveRequest {
        recognitions: o
            .recognitions
            .iter()
            .map(|r| RecognitionJson {
                landmark: r.landmark,
                quality: f64::from(r.quality),
            })
            .collect(),
        pose: o.pose_known.then(|| ApiPose {
            x_m: o.pose.position[0],
            y_m: o.pose.position[1],
            yaw_rad: Some(o.pose.yaw()),
        }),
    }
}

fn outcome_request(o: &msgs::Outcome) -> OutcomeRequest {
    let optional = |v: i64| u32::try_from(v).ok();
    OutcomeRequest {
        route: RouteRef {
            robots: o.robots.clone(),
            landmarks: o.landmarks.clone(),
        },
        result: if o.reached { "reached" } else { "failed" }.to_string(),
        hop: (!o.reached).then_some(o.hop),
        absent_landmark: if o.reached {
            None
        } else {
            optional(o.absent_landmark)
        },
        claimant: if o.reached {
            None
        } else {
            optional(o.claimant)
        },
    }
}

fn plan_response(reply: &PlanReply) -> msgs::PlanResponse {
    let route = reply.route.as_ref();
    msgs::PlanResponse {
        found: reply.found,
        height: reply.height,
        robots: route.map(|r| r.robots.clone()).unwrap_or_default(),
        landmarks: route.map(|r| r.landmarks.clone()).unwrap_or_default(),
        reliability: route.map_or(0.0, |r| r.reliability),
        reason: reply.reason.clone().unwrap_or_default(),
        detail: reply.detail.clone().unwrap_or_default(),
    }
}

fn error_response(error: &str, detail: &str) -> msgs::PlanResponse {
    msgs::PlanResponse {
        reason: error.to_string(),
        detail: detail.to_string(),
        ..msgs::PlanResponse::default()
    }
}

/// A planned route as markers: a text per hop (`r0 -> r1 at l3`), stacked above the robot's
/// last reported pose (the node knows no other robot's or landmark's position). `ns` is
/// `navchain/<robot>/route/<goal>`, `id` the hop; a DELETEALL marker first clears the previous
/// route of that goal.
fn route_markers(
    robot: &str,
    goal: u32,
    response: &msgs::PlanResponse,
    pose: Option<ApiPose>,
) -> Vec<Marker> {
    let ns = format!("navchain/{robot}/route/{goal}");
    let (x, y) = pose.map_or((0.0, 0.0), |p| (p.x_m, p.y_m));
    let mut markers = vec![Marker {
        header: header(),
        ns: ns.clone(),
        action: 3,
        ..Marker::default()
    }];
    let hops = response.landmarks.len();
    for (hop, landmark) in response.landmarks.iter().enumerate() {
        let from = response.robots.get(hop).copied().unwrap_or(0);
        let to = response.robots.get(hop + 1).copied().unwrap_or(from);
        let text = if hop + 1 == hops {
            format!(
                "hop {hop}: r{from} -> goal l{landmark} (reliability {:.4})",
                response.reliability
            )
        } else {
            format!("hop {hop}: r{from} -> r{to} at l{landmark}")
        };
        markers.push(Marker {
            header: header(),
            ns: ns.clone(),
            id: i32::try_from(hop).unwrap_or(i32::MAX),
            kind: 9,
            action: 0,
            pose: Pose {
                position: [x, y, 1.0 + 0.6 * hop as f64],
                orientation: [0.0, 0.0, 0.0, 1.0],
            },
            scale: [0.0, 0.0, 0.5],
            color: [1.0, 1.0, 1.0, 1.0],
            text,
        });
    }
    markers
}

/// The `status` reply as diagnostics: this robot (with the face's counters), and one status per
/// robot of the team.
fn status_diagnostics(
    status: &StatusReply,
    stats: &Ros2Stats,
) -> (DiagnosticStatus, Vec<DiagnosticStatus>) {
    let kv = |k: &str, v: String| (k.to_string(), v);
    let mut values = vec![
        kv("team", status.team.clone()),
        kv("robot", status.robot.clone()),
        kv("id", status.id.to_string()),
        kv("finalized_height", status.finalized_height.to_string()),
        kv("tick", status.tick.to_string()),
        kv("stake", status.stake.to_string()),
        kv("navigability", status.navigability.to_string()),
        kv("next_nonce", status.next_nonce.to_string()),
        kv("pending_txs", status.pending_txs.to_string()),
    ];
    if let Some(pose) = status.pose {
        values.push(kv("pose.x_m", pose.x_m.to_string()));
        values.push(kv("pose.y_m", pose.y_m.to_string()));
    }
    if let Ok(serde_json::Value::Object(counters)) = serde_json::to_value(stats) {
        for (key, value) in counters {
            values.push(kv(&format!("ros2.{key}"), value.to_string()));
        }
    }
    let me = DiagnosticStatus {
        level: 0,
        name: format!("navchain/{}", status.robot),
        message: format!(
            "height {} stake {} navigability {:.5}",
            status.finalized_height, status.stake, status.navigability
        ),
        hardware_id: status.robot.clone(),
        values,
    };
    let team = status
        .robots
        .iter()
        .map(|r| DiagnosticStatus {
            level: 0,
            name: format!("navchain/team/{}", r.robot),
            message: format!("stake {} navigability {:.5}", r.stake, r.navigability),
            hardware_id: r.robot.clone(),
            values: vec![
                kv("id", r.id.to_string()),
                kv("stake", r.stake.to_string()),
                kv("navigability", r.navigability.to_string()),
                kv("committee", r.committee.to_string()),
                kv(
                    "observed_tick",
                    r.observed_tick
                        .map_or("none".to_string(), |t| t.to_string()),
                ),
            ],
        })
        .collect();
    (me, team)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outcomes_map_onto_the_apis_request() {
        // Proves -1 means "not given" and a reached outcome carries no hop.
        let o = msgs::Outcome {
            robots: vec![0, 1],
            landmarks: vec![2, 3],
            reached: false,
            hop: 1,
            absent_landmark: 3,
            claimant: -1,
        };
        let r = outcome_request(&o);
        assert_eq!(
            (r.result.as_str(), r.hop, r.absent_landmark, r.claimant),
            ("failed", Some(1), Some(3), None)
        );
        let r = outcome_request(&msgs::Outcome { reached: true, ..o });
        assert_eq!((r.hop, r.absent_landmark), (None, None));
    }
}
