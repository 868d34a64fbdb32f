//! The team as Foxglove draws it: `foxglove.SceneUpdate`, `foxglove.FrameTransforms` and
//! `foxglove.Log` messages (JSON encoding, Foxglove's published JSON schemas), plus three
//! plot-friendly `navchain.*` channels, built tick by tick from what a run sees.
//!
//! One [`Scene`] makes the messages of one run or one node. run.mcap (crates/sim/src/mcap_out.rs)
//! feeds it from a finished run; `navchain sim --live` (crates/sim/src/foxglove_live.rs) feeds
//! it while the run goes; `navchain node` (crates/node/src/foxglove.rs) feeds it from its chain
//! and its teammates' telemetry. All give the same channels ([`Topic`]), listed in
//! docs/SIMULATION.md ("Foxglove channels"), and send them over the Foxglove WebSocket protocol
//! ([`crate::ws`]) when live.
//!
//! What a scene is told is all it knows: a simulator knows every landmark, wall and robot
//! position; a node knows only where its teammates said they are, so a robot or a landmark it
//! has no position for is left out ([`Option`] positions) until one arrives.
//!
//! Frames: `world` is the map (x east, y north, z up, world units); each robot has the frame
//! `robot/<id>`, placed in `world` by `/tf` every tick (translation = position, rotation = a
//! yaw toward where it last moved). Robot shapes are drawn in their own frame, so they follow
//! the transforms; everything else is drawn in `world`.

use std::collections::{BTreeMap, BTreeSet, VecDeque};

use navchain_core::Point;
use navchain_ledger::block::Block;
use navchain_ledger::tx::{MemberOp, NavResult, TxBody};
use serde::Serialize;
use serde_json::{Value, json};

/// Foxglove's `foxglove.SceneUpdate` JSON schema (tests/foxglove_schemas/SOURCE.md).
pub const SCENE_UPDATE_SCHEMA: &str =
    include_str!("../../../tests/foxglove_schemas/SceneUpdate.json");
/// Foxglove's `foxglove.FrameTransforms` JSON schema.
pub const FRAME_TRANSFORMS_SCHEMA: &str =
    include_str!("../../../tests/foxglove_schemas/FrameTransforms.json");
/// Foxglove's `foxglove.Log` JSON schema.
pub const LOG_SCHEMA: &str = include_str!("../../../tests/foxglove_schemas/Log.json");

const TIME: &str = r#"{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}}"#;

/// The root frame: the map.
pub const WORLD_FRAME: &str = "world";

/// Routes stay drawn this many ticks after the block that carried their outcome.
const ROUTE_TICKS: u64 = 60;

/// Foxglove log levels (foxglove.LogLevel).
const INFO: u8 = 2;
const WARNING: u8 = 3;
const ERROR: u8 = 4;

/// Every channel a [`Scene`] writes, in the order they are advertised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Topic {
    /// Landmarks and walls (once at the start).
    SceneWorld,
    /// One entity per robot (every tick).
    SceneRobots,
    /// Robot-to-landmark lines for landmarks a robot shares with a teammate (every loop).
    SceneLinks,
    /// Navigation routes whose outcome is final (when their block is final).
    SceneRoutes,
    /// `world` -> `robot/<id>` (every tick).
    Transforms,
    /// Ledger and navigation events.
    Log,
    /// Every robot's stake after each block.
    Stakes,
    /// Mean navigability after each block.
    Navigability,
    /// Navigation outcomes so far (after each block that carries one).
    Success,
}

impl Topic {
    pub const ALL: [Topic; 9] = [
        Topic::SceneWorld,
        Topic::SceneRobots,
        Topic::SceneLinks,
        Topic::SceneRoutes,
        Topic::Transforms,
        Topic::Log,
        Topic::Stakes,
        Topic::Navigability,
        Topic::Success,
    ];

    pub fn topic(self) -> &'static str {
        match self {
            Topic::SceneWorld => "/scene/world",
            Topic::SceneRobots => "/scene/robots",
            Topic::SceneLinks => "/scene/links",
            Topic::SceneRoutes => "/scene/routes",
            Topic::Transforms => "/tf",
            Topic::Log => "/log",
            Topic::Stakes => "/plot/stakes",
            Topic::Navigability => "/plot/navigability",
            Topic::Success => "/plot/success",
        }
    }

    pub fn schema_name(self) -> &'static str {
        match self {
            Topic::SceneWorld | Topic::SceneRobots | Topic::SceneLinks | Topic::SceneRoutes => {
                "foxglove.SceneUpdate"
            }
            Topic::Transforms => "foxglove.FrameTransforms",
            Topic::Log => "foxglove.Log",
            Topic::Stakes => "navchain.Stakes",
            Topic::Navigability => "navchain.Navigability",
            Topic::Success => "navchain.Success",
        }
    }

    /// The channel's JSON schema (`jsonschema` encoding).
    pub fn schema(self) -> String {
        match self {
            Topic::SceneWorld | Topic::SceneRobots | Topic::SceneLinks | Topic::SceneRoutes => {
                SCENE_UPDATE_SCHEMA.to_string()
            }
            Topic::Transforms => FRAME_TRANSFORMS_SCHEMA.to_string(),
            Topic::Log => LOG_SCHEMA.to_string(),
            Topic::Stakes => format!(
                r#"{{"type":"object","title":"navchain.Stakes","properties":{{"timestamp":{TIME},"height":{{"type":"integer"}},"total":{{"type":"number"}},"stakes":{{"type":"object","additionalProperties":{{"type":"number"}}}}}}}}"#
            ),
            Topic::Navigability => format!(
                r#"{{"type":"object","title":"navchain.Navigability","properties":{{"timestamp":{TIME},"height":{{"type":"integer"}},"mean":{{"type":"number"}}}}}}"#
            ),
            Topic::Success => format!(
                r#"{{"type":"object","title":"navchain.Success","properties":{{"timestamp":{TIME},"height":{{"type":"integer"}},"reached":{{"type":"integer"}},"failed":{{"type":"integer"}},"rate":{{"type":"number"}}}}}}"#
            ),
        }
    }
}

/// One message: its channel, its time (ns since the Unix epoch; for run.mcap, since the
/// run's start) and its JSON payload, as text: it is written as it is (into run.mcap, or to
/// each live client), so it is made once, and the largest (the world's landmarks, the robots'
/// transforms) are written from typed structs without a `Value` tree.
#[derive(Clone, Debug)]
pub struct Message {
    pub topic: Topic,
    pub time_ns: u64,
    pub json: String,
}

/// The JSON text of a typed payload. Every payload here is made of structs with string keys,
/// numbers and strings, which serde_json always writes.
fn text_of(value: &impl Serialize) -> String {
    serde_json::to_string(value).unwrap_or_default()
}

// The typed forms of the largest payloads. Their fields are in sorted key order, the order in
// which serde_json writes a `json!` map, so the bytes are those the `Value` forms wrote.

/// `{sec, nsec}`.
#[derive(Serialize)]
struct Time {
    nsec: u64,
    sec: u64,
}

impl Time {
    fn of(ns: u64) -> Time {
        Time {
            nsec: ns % 1_000_000_000,
            sec: ns / 1_000_000_000,
        }
    }
}

#[derive(Serialize, Clone, Copy)]
struct Xyz {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Serialize, Clone, Copy)]
struct Quaternion {
    w: f64,
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Serialize, Clone, Copy)]
struct Rgba {
    a: f64,
    b: f64,
    g: f64,
    r: f64,
}

/// A pose with no rotation ([`pose`]).
#[derive(Serialize, Clone, Copy)]
struct Placed {
    orientation: Quaternion,
    position: Xyz,
}

/// A `foxglove.FrameTransform`.
#[derive(Serialize)]
struct Transform {
    child_frame_id: String,
    parent_frame_id: &'static str,
    rotation: Quaternion,
    timestamp: Time,
    translation: Xyz,
}

/// A `foxglove.FrameTransforms`.
#[derive(Serialize)]
struct Transforms<'a> {
    transforms: &'a [Transform],
}

/// A `foxglove.SceneEntity` (models and triangles are never drawn).
#[derive(Serialize)]
struct Entity {
    arrows: Vec<Arrow>,
    cubes: Vec<Shape>,
    cylinders: Vec<Cylinder>,
    frame_id: String,
    frame_locked: bool,
    id: String,
    lifetime: Time,
    lines: Vec<Line>,
    metadata: Vec<KeyValue>,
    models: [Value; 0],
    spheres: Vec<Shape>,
    texts: Vec<Label>,
    timestamp: Time,
    triangles: [Value; 0],
}

/// A `foxglove.CubePrimitive` or `foxglove.SpherePrimitive`.
#[derive(Serialize)]
struct Shape {
    color: Rgba,
    pose: Placed,
    size: Xyz,
}

/// A `foxglove.CylinderPrimitive`.
#[derive(Serialize)]
struct Cylinder {
    bottom_scale: f64,
    color: Rgba,
    pose: Placed,
    size: Xyz,
    top_scale: f64,
}

/// A `foxglove.ArrowPrimitive`.
#[derive(Serialize)]
struct Arrow {
    color: Rgba,
    head_diameter: f64,
    head_length: f64,
    pose: Placed,
    shaft_diameter: f64,
    shaft_length: f64,
}

/// A `foxglove.TextPrimitive`.
#[derive(Serialize)]
struct Label {
    billboard: bool,
    color: Rgba,
    font_size: f64,
    pose: Placed,
    scale_invariant: bool,
    text: String,
}

/// A `foxglove.LinePrimitive` (one color for all its points).
#[derive(Serialize)]
struct Line {
    color: Rgba,
    colors: [Value; 0],
    indices: [Value; 0],
    points: Vec<Xyz>,
    pose: Placed,
    scale_invariant: bool,
    thickness: f64,
    #[serde(rename = "type")]
    kind: u8,
}

/// A `foxglove.KeyValuePair`.
#[derive(Serialize)]
struct KeyValue {
    key: &'static str,
    value: String,
}

/// A `foxglove.SceneUpdate` with no deletions.
#[derive(Serialize)]
struct Update<E> {
    deletions: [Value; 0],
    entities: E,
}

/// The `foxglove.SceneUpdate` message of `entities` on `topic` at `ns`.
fn scene_update(topic: Topic, ns: u64, entities: impl Serialize) -> Message {
    Message {
        topic,
        time_ns: ns,
        json: text_of(&Update {
            deletions: [],
            entities,
        }),
    }
}

/// A finalized block as the scene needs it.
pub struct FinalBlock<'a> {
    pub block: &'a Block,
    /// Every robot's stake after the block, stake units.
    pub stakes: &'a [f64],
    pub navigability_mean: f64,
}

/// Now, ns since the Unix epoch (0 if the clock is before it): the live view's time base.
pub fn unix_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

/// The mean of the navigability matrix's off-diagonal entries (`navigability` holds
/// `N(r_i)` per robot, each a sum over its n - 1 teammates): what `/plot/navigability` plots.
pub fn mean_navigability(navigability: &[f64]) -> f64 {
    let n = navigability.len() as f64;
    if n > 1.0 {
        navigability.iter().sum::<f64>() / (n * (n - 1.0))
    } else {
        0.0
    }
}

/// `{sec, nsec}` of a time in nanoseconds.
pub fn stamp(ns: u64) -> Value {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Rgba {
    Rgba { a, b, g, r }
}

fn pose(x: f64, y: f64, z: f64) -> Placed {
    Placed {
        orientation: Quaternion {
            w: 1.0,
            x: 0.0,
            y: 0.0,
            z: 0.0,
        },
        position: Xyz { x, y, z },
    }
}

fn point(p: Point, z: f64) -> Xyz {
    Xyz { x: p.x, y: p.y, z }
}

/// A `foxglove.SceneEntity` with every list empty; the caller fills the ones it draws.
fn entity(ns: u64, frame: &str, id: &str, lifetime_ticks: u64, tick_ns: u64) -> Entity {
    Entity {
        arrows: Vec::new(),
        cubes: Vec::new(),
        cylinders: Vec::new(),
        frame_id: frame.to_string(),
        frame_locked: frame != WORLD_FRAME,
        id: id.to_string(),
        lifetime: Time::of(lifetime_ticks.saturating_mul(tick_ns)),
        lines: Vec::new(),
        metadata: Vec::new(),
        models: [],
        spheres: Vec::new(),
        texts: Vec::new(),
        timestamp: Time::of(ns),
        triangles: [],
    }
}

fn text(at: Placed, size: f64, rgba: Rgba, text: String) -> Label {
    Label {
        billboard: true,
        color: rgba,
        font_size: size,
        pose: at,
        scale_invariant: true,
        text,
    }
}

fn line(kind: u8, points: Vec<Xyz>, thickness: f64, rgba: Rgba) -> Line {
    Line {
        color: rgba,
        colors: [],
        indices: [],
        points,
        pose: pose(0.0, 0.0, 0.0),
        scale_invariant: false,
        thickness,
        kind,
    }
}

/// Colors of the robot types, in type order (then around again).
const TYPE_COLORS: [(f64, f64, f64); 6] = [
    (0.20, 0.55, 0.95),
    (0.95, 0.65, 0.15),
    (0.30, 0.80, 0.45),
    (0.70, 0.40, 0.90),
    (0.10, 0.80, 0.85),
    (0.85, 0.85, 0.25),
];

/// What a [`Scene`] starts from.
#[derive(Clone, Debug, Default)]
pub struct SceneSetup {
    /// Each landmark's position, where known (index = landmark id).
    pub landmarks: Vec<Option<Point>>,
    /// Per robot: its type index (the shape and color) and type name.
    pub kinds: Vec<(usize, String)>,
    /// Size of a robot's shape, world units.
    pub size: f64,
}

/// The map around the landmarks: walls, and the world's bounds where known.
#[derive(Clone, Debug, Default)]
pub struct Outline {
    pub walls: Vec<(Point, Point)>,
    /// Width and height of the world (x from 0 to width, y from 0 to height).
    pub bounds: Option<(f64, f64)>,
}

/// The messages of one run, tick by tick.
pub struct Scene {
    /// Time of tick 0, ns.
    base_ns: u64,
    /// Length of one tick, ns.
    tick_ns: u64,
    /// Size of a robot's shape, world units.
    size: f64,
    landmarks: Vec<Option<Point>>,
    /// Per robot: its type index and name.
    kinds: Vec<(usize, String)>,
    /// Where each robot stood at each tick seen, oldest first (for the start of a route and
    /// the heading).
    history: VecDeque<(u64, Vec<Option<Point>>)>,
    /// Robots the ledger found out, and how.
    found_out: BTreeMap<u32, String>,
    /// Whether the robots' shapes went out (at the first `poses`).
    robots_sent: bool,
    reached: u64,
    failed: u64,
}

/// Above this many landmarks, the world scene draws them without their `l<id>` labels.
pub const LANDMARK_LABELS_MAX: usize = 2_000;
/// Most robot-to-landmark segments one `/scene/links` message draws (the first, by robot
/// then landmark; its metadata gives the total).
pub const LINKS_MAX: usize = 20_000;
/// Robot transforms run.mcap's `/tf` holds at most (about 230 bytes each): a larger run
/// writes `/tf` every [`tf_stride`] ticks.
pub const TRANSFORMS_MAX: u64 = 250_000;

/// Every how many ticks run.mcap writes `/tf` for `robots` robots over `ticks` ticks: 1 up to
/// [`TRANSFORMS_MAX`] transforms in all, more for larger runs.
pub fn tf_stride(robots: u64, ticks: u64) -> u64 {
    robots.saturating_mul(ticks).div_ceil(TRANSFORMS_MAX).max(1)
}

/// Rows of positions kept for routes (older route starts use the oldest kept).
const HISTORY_TICKS: usize = 4096;
/// Most robots a scene draws (ids past it are left out).
pub const ROBOTS_MAX: usize = 100_000;

impl Scene {
    pub fn new(setup: SceneSetup, base_ns: u64, tick_ns: u64) -> Scene {
        Scene {
            base_ns,
            tick_ns,
            size: setup.size,
            landmarks: setup.landmarks,
            kinds: setup.kinds,
            history: VecDeque::new(),
            found_out: BTreeMap::new(),
            robots_sent: false,
            reached: 0,
            failed: 0,
        }
    }

    /// Time of `tick`, ns.
    pub fn time(&self, tick: u64) -> u64 {
        self.base_ns
            .saturating_add(tick.saturating_mul(self.tick_ns))
    }

    /// Robots found out so far, with how.
    pub fn found_out(&self) -> &BTreeMap<u32, String> {
        &self.found_out
    }

    /// Robots the scene knows (their shapes are drawn once they have a position).
    pub fn robots_known(&self) -> usize {
        self.kinds.len()
    }

    /// New landmark positions (a node's estimates move as teammates report); the next
    /// [`Scene::world`] draws them.
    pub fn set_landmarks(&mut self, landmarks: Vec<Option<Point>>) {
        self.landmarks = landmarks;
    }

    /// Landmarks (spheres with their ids) and walls (one line list), in `world`.
    pub fn world(&self, outline: &Outline, tick: u64) -> Message {
        let ns = self.time(tick);
        let s = self.size;
        let known = self.landmarks.iter().flatten().count();
        let mut landmarks = entity(ns, WORLD_FRAME, "landmarks", 0, self.tick_ns);
        landmarks.spheres.reserve(known);
        for (id, p) in self.landmarks.iter().enumerate() {
            let Some(p) = p else { continue };
            landmarks.spheres.push(Shape {
                color: color(0.55, 0.55, 0.6, 1.0),
                pose: pose(p.x, p.y, 0.0),
                size: Xyz {
                    x: s * 0.6,
                    y: s * 0.6,
                    z: s * 0.6,
                },
            });
            if known > LANDMARK_LABELS_MAX {
                continue;
            }
            landmarks.texts.push(text(
                pose(p.x, p.y, s * 0.8),
                11.0,
                color(0.8, 0.8, 0.85, 1.0),
                format!("l{id}"),
            ));
        }
        let mut walls = entity(ns, WORLD_FRAME, "walls", 0, self.tick_ns);
        let points: Vec<Xyz> = outline
            .walls
            .iter()
            .flat_map(|(a, b)| [point(*a, 0.0), point(*b, 0.0)])
            .collect();
        if !points.is_empty() {
            walls
                .lines
                .push(line(2, points, s * 0.4, color(0.9, 0.3, 0.25, 1.0)));
        }
        let mut bounds = entity(ns, WORLD_FRAME, "bounds", 0, self.tick_ns);
        let corner = |x: f64, y: f64| point(Point { x, y }, 0.0);
        if let Some((width, height)) = outline.bounds {
            bounds.lines.push(line(
                1,
                vec![
                    corner(0.0, 0.0),
                    corner(width, 0.0),
                    corner(width, height),
                    corner(0.0, height),
                ],
                s * 0.15,
                color(0.5, 0.5, 0.5, 0.6),
            ));
        }
        scene_update(Topic::SceneWorld, ns, [landmarks, walls, bounds])
    }

    /// The robots at `tick`: the transforms of those with a position, and at the first call
    /// their shapes (which follow the transforms, so they are sent again only when a robot is
    /// found out). A robot past those the scene knows (one that joined) is added as type 0 and
    /// its shape sent then. Ticks must not go back.
    pub fn poses(&mut self, tick: u64, positions: &[Option<Point>]) -> Vec<Message> {
        self.poses_with(tick, positions, true)
    }

    /// [`Scene::poses`], with the `/tf` message left out (not built) unless `transforms`: a
    /// recording of a large run keeps one `/tf` in [`tf_stride`] ticks, and building the
    /// transforms of every robot at every tick only to drop them was most of its writing time.
    /// The scene's history moves on either way.
    pub fn poses_with(
        &mut self,
        tick: u64,
        positions: &[Option<Point>],
        transforms: bool,
    ) -> Vec<Message> {
        let ns = self.time(tick);
        let positions = positions.get(..ROBOTS_MAX).unwrap_or(positions);
        let joined: Vec<u32> = (self.kinds.len()..positions.len())
            .map(|r| r as u32)
            .collect();
        self.kinds
            .resize(positions.len().max(self.kinds.len()), (0, "robot".into()));
        // The heading comes from the previous row, read in place before this one is kept.
        let previous = self.history.back().map(|(_, row)| row);
        let built: Vec<Transform> = positions
            .iter()
            .take(if transforms { usize::MAX } else { 0 })
            .enumerate()
            .filter_map(|(id, p)| Some((id, (*p)?)))
            .map(|(id, p)| {
                let yaw = previous
                    .as_ref()
                    .and_then(|prev| prev.get(id).copied().flatten())
                    .filter(|q| (q.x - p.x).abs() + (q.y - p.y).abs() > 1e-9)
                    .map_or(0.0, |q| (p.y - q.y).atan2(p.x - q.x));
                Transform {
                    child_frame_id: format!("robot/{id}"),
                    parent_frame_id: WORLD_FRAME,
                    rotation: Quaternion {
                        w: (yaw / 2.0).cos(),
                        x: 0.0,
                        y: 0.0,
                        z: (yaw / 2.0).sin(),
                    },
                    timestamp: Time::of(ns),
                    translation: Xyz {
                        x: p.x,
                        y: p.y,
                        z: 0.0,
                    },
                }
            })
            .collect();
        self.history.push_back((tick, positions.to_vec()));
        if self.history.len() > HISTORY_TICKS {
            self.history.pop_front();
        }
        let mut out = Vec::new();
        if transforms {
            out.push(Message {
                topic: Topic::Transforms,
                time_ns: ns,
                json: text_of(&Transforms { transforms: &built }),
            });
        }
        if !self.robots_sent {
            self.robots_sent = true;
            out.push(self.robots(ns, None));
        } else if !joined.is_empty() {
            out.push(self.robots(ns, Some(&joined)));
        }
        out
    }

    /// One entity per robot (or only those of `only`), in its own frame: a shape by type, a
    /// heading arrow, a label. An entity replaces the earlier one of the same id, so a robot
    /// found out is sent again alone.
    fn robots(&self, ns: u64, only: Option<&[u32]>) -> Message {
        let s = self.size;
        let ids: Vec<usize> = match only {
            Some(robots) => robots.iter().map(|&r| r as usize).collect(),
            None => (0..self.kinds.len()).collect(),
        };
        let entities: Vec<Entity> = ids
            .into_iter()
            .map(|id| {
                let (kind, name) = self.kinds.get(id).cloned().unwrap_or_default();
                let frame = format!("robot/{id}");
                let mut e = entity(ns, &frame, &frame, 0, self.tick_ns);
                let found = self.found_out.get(&(id as u32));
                let (r, g, b) = if found.is_some() {
                    (0.95, 0.1, 0.1)
                } else {
                    TYPE_COLORS
                        .get(kind % TYPE_COLORS.len())
                        .copied()
                        .unwrap_or((0.5, 0.5, 0.5))
                };
                let rgba = color(r, g, b, 1.0);
                let body = pose(0.0, 0.0, s * 0.5);
                let size = Xyz { x: s, y: s, z: s };
                let shape = |top_scale: f64| Cylinder {
                    bottom_scale: 1.0,
                    color: rgba,
                    pose: body,
                    size,
                    top_scale,
                };
                match kind % 4 {
                    0 => e.cubes.push(Shape {
                        color: rgba,
                        pose: body,
                        size,
                    }),
                    1 => e.spheres.push(Shape {
                        color: rgba,
                        pose: body,
                        size,
                    }),
                    2 => e.cylinders.push(shape(0.0)),
                    _ => e.cylinders.push(shape(1.0)),
                }
                // Heading: an arrow along the frame's x axis.
                e.arrows.push(Arrow {
                    color: rgba,
                    head_diameter: s * 0.35,
                    head_length: s * 0.4,
                    pose: pose(0.0, 0.0, s * 0.5),
                    shaft_diameter: s * 0.15,
                    shaft_length: s,
                });
                let label = match found {
                    Some(why) => format!("r{id} {name}: FOUND OUT ({why})"),
                    None => format!("r{id} {name}"),
                };
                e.texts.push(text(
                    pose(0.0, 0.0, s * 1.6),
                    12.0,
                    color(r, g, b, 1.0),
                    label,
                ));
                if let Some(why) = found {
                    e.metadata.push(KeyValue {
                        key: "found_out",
                        value: why.clone(),
                    });
                }
                e
            })
            .collect();
        scene_update(Topic::SceneRobots, ns, entities)
    }

    /// Lines from each robot to every landmark it shares with a teammate: `shared` holds the
    /// (robot, landmark) pairs. Those without both positions are left out.
    pub fn links(
        &self,
        tick: u64,
        positions: &[Option<Point>],
        shared: &BTreeSet<(u32, u32)>,
    ) -> Message {
        let ns = self.time(tick);
        let points: Vec<Xyz> = shared
            .iter()
            .take(LINKS_MAX)
            .filter_map(|&(robot, l)| {
                let from = (*positions.get(robot as usize)?)?;
                let to = (*self.landmarks.get(l as usize)?)?;
                Some([point(from, self.size * 0.5), point(to, 0.0)])
            })
            .flatten()
            .collect();
        let mut e = entity(ns, WORLD_FRAME, "links", 0, self.tick_ns);
        if !points.is_empty() {
            e.lines
                .push(line(2, points, self.size * 0.08, color(0.4, 0.9, 1.0, 0.5)));
        }
        e.metadata.push(KeyValue {
            key: "robot_landmark_links",
            value: shared.len().to_string(),
        });
        scene_update(Topic::SceneLinks, ns, [e])
    }

    /// A block final at `tick`: its log lines, the routes of its `NavOutcome`s, the liars it
    /// found out, and the plot channels.
    pub fn block(&mut self, tick: u64, fin: &FinalBlock<'_>) -> Vec<Message> {
        let ns = self.time(tick);
        let block = fin.block;
        let height = block.header.height;
        let mut out = Vec::new();
        let log = |level: u8, name: &str, message: String| {
            Message {
            topic: Topic::Log,
            time_ns: ns,
            json: json!({"timestamp": stamp(ns), "level": level, "message": message, "name": name, "file": "", "line": 0}).to_string(),
        }
        };
        let mut counts: BTreeMap<&str, u32> = BTreeMap::new();
        for tx in &block.txs {
            *counts.entry(tx.tx.kind().name()).or_insert(0) += 1;
        }
        let summary: Vec<String> = counts.iter().map(|(k, n)| format!("{n} {k}")).collect();
        out.push(log(
            INFO,
            "navchain.ledger",
            format!(
                "block {height} final: proposer r{}, {} transactions ({}), hash {}",
                block.header.proposer.0,
                block.txs.len(),
                if summary.is_empty() {
                    "none".to_string()
                } else {
                    summary.join(", ")
                },
                block.hash().to_hex().get(..16).unwrap_or_default()
            ),
        ));
        let mut routes = Vec::new();
        let mut with_outcomes = false;
        let found_before: BTreeSet<u32> = self.found_out.keys().copied().collect();
        for tx in &block.txs {
            match &tx.tx.body {
                TxBody::Evidence(e) => {
                    let offender = e.equivocation.offender().0;
                    out.push(log(
                        ERROR,
                        "navchain.ledger",
                        format!(
                            "evidence in block {height}: r{} reports r{offender} for equivocating; r{offender} is slashed",
                            e.reporter.0
                        ),
                    ));
                    self.found_out
                        .entry(offender)
                        .or_insert_with(|| format!("equivocation, slashed at block {height}"));
                }
                TxBody::NavOutcome(o) => {
                    with_outcomes = true;
                    let via: Vec<String> = o.chain.iter().map(|r| format!("r{}", r.0)).collect();
                    let via = if via.is_empty() {
                        "direct".to_string()
                    } else {
                        format!("via {}", via.join(","))
                    };
                    match o.result {
                        NavResult::Reached => self.reached += 1,
                        NavResult::Failed { hop, contradicted } => {
                            self.failed += 1;
                            out.push(log(
                                WARNING,
                                "navchain.nav",
                                format!(
                                    "route failed: r{} to l{} {via}, at hop {hop} (block {height})",
                                    o.robot.0, o.goal.0
                                ),
                            ));
                            if let Some(c) = contradicted {
                                out.push(log(
                                    ERROR,
                                    "navchain.nav",
                                    format!(
                                        "contradicted claim: r{} claimed l{}, r{} found it absent (block {height})",
                                        c.claimant.0, c.landmark.0, o.robot.0
                                    ),
                                ));
                                self.found_out.entry(c.claimant.0).or_insert_with(|| {
                                    format!("claimed l{} falsely, block {height}", c.landmark.0)
                                });
                            }
                        }
                    }
                    routes.push(self.route(ns, o));
                }
                TxBody::Member(m) => {
                    let what = match m.op {
                        MemberOp::Join { bond, .. } => format!(
                            "r{} sponsors a new robot with a bond of {:.2}",
                            m.robot.0,
                            bond.to_f64()
                        ),
                        MemberOp::Leave => format!("r{} leaves: its stake unbonds", m.robot.0),
                        MemberOp::Unbond => format!("r{} unbonds its stake", m.robot.0),
                    };
                    out.push(log(
                        INFO,
                        "navchain.ledger",
                        format!("{what} (block {height})"),
                    ));
                }
                TxBody::Observe(_) | TxBody::Assist(_) => {}
            }
        }
        let newly: Vec<u32> = self
            .found_out
            .keys()
            .copied()
            .filter(|r| !found_before.contains(r))
            .collect();
        if !newly.is_empty() {
            out.push(self.robots(ns, Some(&newly)));
        }
        if !routes.is_empty() {
            out.push(scene_update(Topic::SceneRoutes, ns, routes));
        }
        let stakes: serde_json::Map<String, Value> = fin
            .stakes
            .iter()
            .enumerate()
            .map(|(i, s)| (format!("r{i}"), json!(s)))
            .collect();
        out.push(Message {
            topic: Topic::Stakes,
            time_ns: ns,
            json: json!({"timestamp": stamp(ns), "height": height, "total": fin.stakes.iter().sum::<f64>(), "stakes": stakes}).to_string(),
        });
        out.push(Message {
            topic: Topic::Navigability,
            time_ns: ns,
            json: json!({"timestamp": stamp(ns), "height": height, "mean": fin.navigability_mean})
                .to_string(),
        });
        if with_outcomes {
            let done = self.reached + self.failed;
            let rate = if done > 0 {
                self.reached as f64 / done as f64
            } else {
                0.0
            };
            out.push(Message {
                topic: Topic::Success,
                time_ns: ns,
                json: json!({"timestamp": stamp(ns), "height": height, "reached": self.reached, "failed": self.failed, "rate": rate}).to_string(),
            });
        }
        out
    }

    /// A route entity: navigator's start, the landmarks homed to, the goal; green when it
    /// reached, red when it failed (the failed hop's segment thicker).
    fn route(&self, ns: u64, o: &navchain_ledger::tx::NavOutcome) -> Entity {
        // The outcome's tick is a run tick (the in-process ledger counts ticks from 0).
        let start = self.position_at(o.robot.0, o.tick);
        let mut stops: Vec<Point> = start.into_iter().collect();
        stops.extend(
            o.landmarks
                .iter()
                .filter_map(|l| self.landmarks.get(l.0 as usize).copied().flatten()),
        );
        if let Some(goal) = self.landmarks.get(o.goal.0 as usize).copied().flatten() {
            stops.push(goal);
        }
        let reached = o.result == NavResult::Reached;
        let rgba = if reached {
            color(0.2, 0.9, 0.3, 0.9)
        } else {
            color(1.0, 0.25, 0.2, 0.9)
        };
        let id = format!("route/r{}/t{}", o.robot.0, o.tick);
        let mut e = entity(ns, WORLD_FRAME, &id, ROUTE_TICKS, self.tick_ns);
        let z = self.size * 0.3;
        e.lines.push(line(
            0,
            stops.iter().map(|p| point(*p, z)).collect(),
            self.size * 0.2,
            rgba,
        ));
        if let NavResult::Failed { hop, .. } = o.result {
            let h = hop as usize;
            if let (Some(a), Some(b)) = (stops.get(h), stops.get(h + 1)) {
                e.lines.push(line(
                    0,
                    vec![point(*a, z), point(*b, z)],
                    self.size * 0.5,
                    color(1.0, 0.0, 0.0, 1.0),
                ));
            }
        }
        let label = if reached {
            format!("r{} reached l{}", o.robot.0, o.goal.0)
        } else {
            format!("r{} failed to reach l{}", o.robot.0, o.goal.0)
        };
        if let Some(goal) = stops.last() {
            e.texts.push(text(
                pose(goal.x, goal.y, self.size * 1.5),
                12.0,
                rgba,
                label,
            ));
        }
        e
    }

    /// Where `robot` stood at `tick`: the last row at or before it (the oldest kept for an
    /// older tick), else the robot's latest known position.
    fn position_at(&self, robot: u32, tick: u64) -> Option<Point> {
        let after = self.history.partition_point(|(t, _)| *t <= tick);
        let at = self.history.get(after.saturating_sub(1))?;
        at.1.get(robot as usize).copied().flatten().or_else(|| {
            self.history
                .iter()
                .rev()
                .find_map(|(_, row)| row.get(robot as usize).copied().flatten())
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stamps_split_ns_and_strides_bound_transforms() {
        assert_eq!(stamp(1_500_000_000), json!({"sec": 1, "nsec": 500_000_000}));
        assert_eq!(stamp(999_999_999), json!({"sec": 0, "nsec": 999_999_999}));
        assert_eq!(tf_stride(10, 200), 1);
        assert_eq!(tf_stride(1_000, 250), 1);
        assert_eq!(tf_stride(1_000, 251), 2);
        assert_eq!(tf_stride(10_000, 101), 5);
        assert_eq!(tf_stride(0, 0), 1);
    }

    #[test]
    fn topics_name_their_published_schemas() {
        for topic in Topic::ALL {
            let schema: Value = serde_json::from_str(&topic.schema()).unwrap();
            assert_eq!(schema["title"], topic.schema_name(), "{topic:?}");
            assert_eq!(schema["type"], "object", "{topic:?}");
        }
    }
}
