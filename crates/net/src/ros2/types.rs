//! The ROS 2 message types the node speaks, as type descriptions, and their RIHS01 type hashes
//! (REP-2011): `RIHS01_` and the SHA-256 of the type description's canonical JSON, the one
//! `rosidl_generator_type_description` writes (field defaults left out, the referenced types
//! sorted by name).
//!
//! The descriptions are those of ROS 2 Jazzy (the standard types as Jazzy ships them, checked
//! against the hashes Jazzy publishes and rosbags' Jazzy type store, docs/ROS2.md) and of
//! navchain's own `navchain_msgs` (ros2/navchain_msgs in this repository).

use sha2::{Digest, Sha256};

/// A field's element type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Elem {
    Int8,
    UInt8,
    Int32,
    UInt32,
    Int64,
    UInt64,
    Float32,
    Float64,
    Bool,
    Byte,
    String,
    Nested(&'static str),
}

impl Elem {
    /// The type id of `type_description_interfaces/msg/FieldType`.
    fn type_id(self) -> u32 {
        match self {
            Elem::Nested(_) => 1,
            Elem::Int8 => 2,
            Elem::UInt8 => 3,
            Elem::Int32 => 6,
            Elem::UInt32 => 7,
            Elem::Int64 => 8,
            Elem::UInt64 => 9,
            Elem::Float32 => 10,
            Elem::Float64 => 11,
            Elem::Bool => 15,
            Elem::Byte => 16,
            Elem::String => 17,
        }
    }
}

/// One, a fixed array of n, a sequence of at most n, or a sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    One,
    Array(u32),
    Bounded(u32),
    Sequence,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    pub name: &'static str,
    pub elem: Elem,
    pub shape: Shape,
}

const fn f(name: &'static str, elem: Elem) -> Field {
    Field {
        name,
        elem,
        shape: Shape::One,
    }
}

const fn seq(name: &'static str, elem: Elem) -> Field {
    Field {
        name,
        elem,
        shape: Shape::Sequence,
    }
}

/// A message type: its ROS name (`pkg/msg/Name`) and fields in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TypeDesc {
    pub name: &'static str,
    pub fields: &'static [Field],
}

use Elem::{Bool, Byte, Float32, Float64, Int32, Int64, Nested, String as Str, UInt8, UInt32};

pub const TIME: TypeDesc = TypeDesc {
    name: "builtin_interfaces/msg/Time",
    fields: &[f("sec", Int32), f("nanosec", UInt32)],
};
pub const DURATION: TypeDesc = TypeDesc {
    name: "builtin_interfaces/msg/Duration",
    fields: &[f("sec", Int32), f("nanosec", UInt32)],
};
pub const HEADER: TypeDesc = TypeDesc {
    name: "std_msgs/msg/Header",
    fields: &[f("stamp", Nested(TIME.name)), f("frame_id", Str)],
};
pub const STRING: TypeDesc = TypeDesc {
    name: "std_msgs/msg/String",
    fields: &[f("data", Str)],
};
pub const COLOR_RGBA: TypeDesc = TypeDesc {
    name: "std_msgs/msg/ColorRGBA",
    fields: &[
        f("r", Float32),
        f("g", Float32),
        f("b", Float32),
        f("a", Float32),
    ],
};
pub const POINT: TypeDesc = TypeDesc {
    name: "geometry_msgs/msg/Point",
    fields: &[f("x", Float64), f("y", Float64), f("z", Float64)],
};
pub const VECTOR3: TypeDesc = TypeDesc {
    name: "geometry_msgs/msg/Vector3",
    fields: &[f("x", Float64), f("y", Float64), f("z", Float64)],
};
pub const QUATERNION: TypeDesc = TypeDesc {
    name: "geometry_msgs/msg/Quaternion",
    fields: &[
        f("x", Float64),
        f("y", Float64),
        f("z", Float64),
        f("w", Float64),
    ],
};
pub const POSE: TypeDesc = TypeDesc {
    name: "geometry_msgs/msg/Pose",
    fields: &[
        f("position", Nested(POINT.name)),
        f("orientation", Nested(QUATERNION.name)),
    ],
};
pub const POSE_STAMPED: TypeDesc = TypeDesc {
    name: "geometry_msgs/msg/PoseStamped",
    fields: &[
        f("header", Nested(HEADER.name)),
        f("pose", Nested(POSE.name)),
    ],
};
/// What `navchain sim` records the team's poses as (its ROS 2 MCAP, docs/SIMULATION.md).
pub const POSE_ARRAY: TypeDesc = TypeDesc {
    name: "geometry_msgs/msg/PoseArray",
    fields: &[
        f("header", Nested(HEADER.name)),
        seq("poses", Nested(POSE.name)),
    ],
};
pub const COMPRESSED_IMAGE: TypeDesc = TypeDesc {
    name: "sensor_msgs/msg/CompressedImage",
    fields: &[
        f("header", Nested(HEADER.name)),
        f("format", Str),
        seq("data", UInt8),
    ],
};
pub const UV_COORDINATE: TypeDesc = TypeDesc {
    name: "visualization_msgs/msg/UVCoordinate",
    fields: &[f("u", Float32), f("v", Float32)],
};
pub const MESH_FILE: TypeDesc = TypeDesc {
    name: "visualization_msgs/msg/MeshFile",
    fields: &[f("filename", Str), seq("data", UInt8)],
};
/// Jazzy's Marker (Humble's has no texture, UV coordinates or mesh file: docs/ROS2.md).
pub const MARKER: TypeDesc = TypeDesc {
    name: "visualization_msgs/msg/Marker",
    fields: &[
        f("header", Nested(HEADER.name)),
        f("ns", Str),
        f("id", Int32),
        f("type", Int32),
        f("action", Int32),
        f("pose", Nested(POSE.name)),
        f("scale", Nested(VECTOR3.name)),
        f("color", Nested(COLOR_RGBA.name)),
        f("lifetime", Nested(DURATION.name)),
        f("frame_locked", Bool),
        seq("points", Nested(POINT.name)),
        seq("colors", Nested(COLOR_RGBA.name)),
        f("texture_resource", Str),
        f("texture", Nested(COMPRESSED_IMAGE.name)),
        seq("uv_coordinates", Nested(UV_COORDINATE.name)),
        f("text", Str),
        f("mesh_resource", Str),
        f("mesh_file", Nested(MESH_FILE.name)),
        f("mesh_use_embedded_materials", Bool),
    ],
};
pub const MARKER_ARRAY: TypeDesc = TypeDesc {
    name: "visualization_msgs/msg/MarkerArray",
    fields: &[seq("markers", Nested(MARKER.name))],
};
pub const KEY_VALUE: TypeDesc = TypeDesc {
    name: "diagnostic_msgs/msg/KeyValue",
    fields: &[f("key", Str), f("value", Str)],
};
pub const DIAGNOSTIC_STATUS: TypeDesc = TypeDesc {
    name: "diagnostic_msgs/msg/DiagnosticStatus",
    fields: &[
        f("level", Byte),
        f("name", Str),
        f("message", Str),
        f("hardware_id", Str),
        seq("values", Nested(KEY_VALUE.name)),
    ],
};
pub const DIAGNOSTIC_ARRAY: TypeDesc = TypeDesc {
    name: "diagnostic_msgs/msg/DiagnosticArray",
    fields: &[
        f("header", Nested(HEADER.name)),
        seq("status", Nested(DIAGNOSTIC_STATUS.name)),
    ],
};
pub const SERVICE_EVENT_INFO: TypeDesc = TypeDesc {
    name: "service_msgs/msg/ServiceEventInfo",
    fields: &[
        f("event_type", UInt8),
        f("stamp", Nested(TIME.name)),
        // `char[16]` in ServiceEventInfo.msg, which rosidl maps to uint8 (rosbags' type store
        // keeps it as char and so gets another hash for every service: docs/ROS2.md).
        Field {
            name: "client_gid",
            elem: UInt8,
            shape: Shape::Array(16),
        },
        f("sequence_number", Int64),
    ],
};

// navchain_msgs (ros2/navchain_msgs/msg/*.msg, srv/*.srv).
pub const RECOGNITION: TypeDesc = TypeDesc {
    name: "navchain_msgs/msg/Recognition",
    fields: &[f("landmark", UInt32), f("quality", Float32)],
};
pub const OBSERVATION: TypeDesc = TypeDesc {
    name: "navchain_msgs/msg/Observation",
    fields: &[
        f("header", Nested(HEADER.name)),
        seq("recognitions", Nested(RECOGNITION.name)),
        f("pose_known", Bool),
        f("pose", Nested(POSE.name)),
    ],
};
pub const OUTCOME: TypeDesc = TypeDesc {
    name: "navchain_msgs/msg/Outcome",
    fields: &[
        seq("robots", UInt32),
        seq("landmarks", UInt32),
        f("reached", Bool),
        f("hop", UInt32),
        f("absent_landmark", Int64),
        f("claimant", Int64),
    ],
};
pub const PLAN_REQUEST: TypeDesc = TypeDesc {
    name: "navchain_msgs/srv/Plan_Request",
    fields: &[f("goal", UInt32), f("planner", Str), f("robust", Bool)],
};
pub const PLAN_RESPONSE: TypeDesc = TypeDesc {
    name: "navchain_msgs/srv/Plan_Response",
    fields: &[
        f("found", Bool),
        f("height", Elem::UInt64),
        seq("robots", UInt32),
        seq("landmarks", UInt32),
        f("reliability", Float64),
        f("reason", Str),
        f("detail", Str),
    ],
};
pub const PLAN_EVENT: TypeDesc = TypeDesc {
    name: "navchain_msgs/srv/Plan_Event",
    fields: &[
        f("info", Nested(SERVICE_EVENT_INFO.name)),
        Field {
            name: "request",
            elem: Nested(PLAN_REQUEST.name),
            shape: Shape::Bounded(1),
        },
        Field {
            name: "response",
            elem: Nested(PLAN_RESPONSE.name),
            shape: Shape::Bounded(1),
        },
    ],
};
/// A service type's description: its request, response and event messages (REP-2011).
pub const PLAN: TypeDesc = TypeDesc {
    name: "navchain_msgs/srv/Plan",
    fields: &[
        f("request_message", Nested(PLAN_REQUEST.name)),
        f("response_message", Nested(PLAN_RESPONSE.name)),
        f("event_message", Nested(PLAN_EVENT.name)),
    ],
};

/// Every type above, to resolve nested names.
pub const ALL: &[TypeDesc] = &[
    TIME,
    DURATION,
    HEADER,
    STRING,
    COLOR_RGBA,
    POINT,
    VECTOR3,
    QUATERNION,
    POSE,
    POSE_STAMPED,
    POSE_ARRAY,
    COMPRESSED_IMAGE,
    UV_COORDINATE,
    MESH_FILE,
    MARKER,
    MARKER_ARRAY,
    KEY_VALUE,
    DIAGNOSTIC_STATUS,
    DIAGNOSTIC_ARRAY,
    SERVICE_EVENT_INFO,
    RECOGNITION,
    OBSERVATION,
    OUTCOME,
    PLAN_REQUEST,
    PLAN_RESPONSE,
    PLAN_EVENT,
    PLAN,
];

fn find<'a>(types: &'a [TypeDesc], name: &str) -> Option<&'a TypeDesc> {
    types.iter().find(|t| t.name == name)
}

/// JSON string escaping as Python's `json.dumps` (ensure_ascii) writes it; names here are
/// ASCII identifiers, so only `"` and `\` could need it.
fn json_str(out: &mut String, s: &str) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c => out.push(c),
        }
    }
    out.push('"');
}

fn describe(out: &mut String, t: &TypeDesc) {
    out.push_str("{\"type_name\": ");
    json_str(out, t.name);
    out.push_str(", \"fields\": [");
    for (i, field) in t.fields.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        let (add, capacity) = match field.shape {
            Shape::One => (0, 0),
            Shape::Array(n) => (48, n),
            Shape::Bounded(n) => (96, n),
            Shape::Sequence => (144, 0),
        };
        let nested = match field.elem {
            Elem::Nested(name) => name,
            _ => "",
        };
        out.push_str("{\"name\": ");
        json_str(out, field.name);
        out.push_str(&format!(
            ", \"type\": {{\"type_id\": {}, \"capacity\": {capacity}, \"string_capacity\": 0, \"nested_type_name\": ",
            field.elem.type_id() + add
        ));
        json_str(out, nested);
        out.push_str("}}");
    }
    out.push_str("]}");
}

/// Every type `top` refers to, transitively, sorted by name; or the name of one `types` lacks.
fn referenced<'a>(types: &'a [TypeDesc], top: &TypeDesc) -> Result<Vec<&'a TypeDesc>, String> {
    let mut referenced: Vec<&TypeDesc> = Vec::new();
    let mut todo = vec![*top];
    while let Some(t) = todo.pop() {
        for field in t.fields {
            if let Elem::Nested(nested) = field.elem {
                if nested == top.name || referenced.iter().any(|r| r.name == nested) {
                    continue;
                }
                let desc = find(types, nested).ok_or_else(|| nested.to_string())?;
                referenced.push(desc);
                todo.push(*desc);
            }
        }
    }
    referenced.sort_by_key(|t| t.name);
    Ok(referenced)
}

/// The canonical JSON a type's hash is taken over, or the name of a nested type that `types`
/// does not describe.
pub fn hashable_json(types: &[TypeDesc], name: &str) -> Result<String, String> {
    let top = find(types, name).ok_or_else(|| name.to_string())?;
    let referenced = referenced(types, top)?;
    let mut out = String::from("{\"type_description\": ");
    describe(&mut out, top);
    out.push_str(", \"referenced_type_descriptions\": [");
    for (i, t) in referenced.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        describe(&mut out, t);
    }
    out.push_str("]}");
    Ok(out)
}

/// `RIHS01_<sha256 hex>` of a type of [`ALL`].
pub fn rihs01(t: &TypeDesc) -> String {
    rihs01_in(ALL, t.name).unwrap_or_default()
}

/// `RIHS01_<sha256 hex>` of type `name` described in `types`.
pub fn rihs01_in(types: &[TypeDesc], name: &str) -> Result<String, String> {
    let json = hashable_json(types, name)?;
    let digest = Sha256::digest(json.as_bytes());
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    Ok(format!("RIHS01_{hex}"))
}

/// The name of a field's element type in a `.msg` file: `uint32`, `std_msgs/Header`.
fn msg_elem(elem: Elem) -> String {
    let primitive = match elem {
        Elem::Int8 => "int8",
        Elem::UInt8 => "uint8",
        Elem::Int32 => "int32",
        Elem::UInt32 => "uint32",
        Elem::Int64 => "int64",
        Elem::UInt64 => "uint64",
        Elem::Float32 => "float32",
        Elem::Float64 => "float64",
        Elem::Bool => "bool",
        Elem::Byte => "byte",
        Elem::String => "string",
        Elem::Nested(name) => return name.replacen("/msg/", "/", 1),
    };
    primitive.to_string()
}

/// One type's fields as `.msg` lines (`uint32[] robots`), without comments or constants.
fn msg_fields(out: &mut String, t: &TypeDesc) {
    for field in t.fields {
        let shape = match field.shape {
            Shape::One => String::new(),
            Shape::Array(n) => format!("[{n}]"),
            Shape::Bounded(n) => format!("[<={n}]"),
            Shape::Sequence => "[]".to_string(),
        };
        out.push_str(&format!("{}{shape} {}\n", msg_elem(field.elem), field.name));
    }
}

/// A message type's definition in MCAP's `ros2msg` schema encoding, as rosbag2 records it:
/// the type's own `.msg` lines, then each type it refers to (sorted by name) after a line of
/// 80 `=` and a `MSG: pkg/Name` line. Or the name of a nested type `types` does not describe.
pub fn msg_definition(types: &[TypeDesc], name: &str) -> Result<String, String> {
    let top = find(types, name).ok_or_else(|| name.to_string())?;
    let mut out = String::new();
    msg_fields(&mut out, top);
    for t in referenced(types, top)? {
        out.push_str(&"=".repeat(80));
        out.push_str(&format!("\nMSG: {}\n", t.name.replacen("/msg/", "/", 1)));
        msg_fields(&mut out, t);
    }
    Ok(out)
}

/// The DDS type name rmw_zenoh puts in key expressions: `pkg::msg::dds_::Name_` (a service:
/// `pkg::srv::dds_::Name_`).
pub fn dds_name(t: &TypeDesc) -> String {
    let mut parts = t.name.split('/');
    let (pkg, kind, name) = (
        parts.next().unwrap_or(""),
        parts.next().unwrap_or(""),
        parts.next().unwrap_or(""),
    );
    format!("{pkg}::{kind}::dds_::{name}_")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_hashes_match_the_ones_ros2_publishes() {
        // Proves the hashing against the hashes ROS 2 itself publishes: std_msgs/msg/String in
        // rmw_zenoh's docs/design.md (its `chatter` examples); the others as ROS 2's own
        // generator (rosidl_generator_c) writes them into the headers and `__description.c`
        // files it generates, e.g. `visualization_msgs__msg__MarkerArray__TYPE_HASH` in
        // micro-ROS/micro_ros_arduino src/visualization_msgs/msg/detail/marker_array__struct.h,
        // and `*__EXPECTED_HASH` of geometry_msgs/msg/PoseStamped, std_msgs/msg/Header,
        // diagnostic_msgs/msg/DiagnosticArray and service_msgs/msg/ServiceEventInfo in the
        // generated description files of packages that use them. rosbags' Jazzy type store
        // agrees on all but ServiceEventInfo (see the next test).
        let expect = [
            (
                STRING,
                "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18",
            ),
            (
                POSE_STAMPED,
                "RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8",
            ),
            (
                HEADER,
                "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01",
            ),
            (
                MARKER_ARRAY,
                "RIHS01_86cb8800b6fb05b5eff1abd7a56f62a5641d3ae9a1c29e78e67e704f1d067dcf",
            ),
            (
                DIAGNOSTIC_ARRAY,
                "RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e",
            ),
            (
                SERVICE_EVENT_INFO,
                "RIHS01_41bcbbe07a75c9b52bc96bfd5c24d7f0fc0a08c0cb7921b3373c5732345a6f45",
            ),
        ];
        for (t, hash) in expect {
            assert_eq!(rihs01(&t), hash, "{}", t.name);
        }
    }

    #[test]
    fn a_service_hash_matches_the_one_ros2_publishes() {
        // Proves the service form (request, response, event) on example_interfaces/srv/AddTwoInts,
        // whose hash rmw_zenoh's docs/design.md gives.
        const REQUEST: TypeDesc = TypeDesc {
            name: "example_interfaces/srv/AddTwoInts_Request",
            fields: &[f("a", Int64), f("b", Int64)],
        };
        const RESPONSE: TypeDesc = TypeDesc {
            name: "example_interfaces/srv/AddTwoInts_Response",
            fields: &[f("sum", Int64)],
        };
        const EVENT: TypeDesc = TypeDesc {
            name: "example_interfaces/srv/AddTwoInts_Event",
            fields: &[
                f("info", Nested(SERVICE_EVENT_INFO.name)),
                Field {
                    name: "request",
                    elem: Nested(REQUEST.name),
                    shape: Shape::Bounded(1),
                },
                Field {
                    name: "response",
                    elem: Nested(RESPONSE.name),
                    shape: Shape::Bounded(1),
                },
            ],
        };
        const SERVICE: TypeDesc = TypeDesc {
            name: "example_interfaces/srv/AddTwoInts",
            fields: &[
                f("request_message", Nested(REQUEST.name)),
                f("response_message", Nested(RESPONSE.name)),
                f("event_message", Nested(EVENT.name)),
            ],
        };
        let types = [REQUEST, RESPONSE, EVENT, SERVICE, SERVICE_EVENT_INFO, TIME];
        assert_eq!(
            rihs01_in(&types, SERVICE.name).unwrap(),
            "RIHS01_e118de6bf5eeb66a2491b5bda11202e7b68f198d6f67922cf30364858239c81a"
        );
    }

    #[test]
    fn msg_definitions_list_the_fields_then_each_referenced_type() {
        // Proves the ros2msg schema form: own fields first, then one section per nested type.
        let text = msg_definition(ALL, OBSERVATION.name).unwrap();
        assert!(text.starts_with(
            "std_msgs/Header header\nnavchain_msgs/Recognition[] recognitions\nbool pose_known\ngeometry_msgs/Pose pose\n"
        ));
        // Time, Point, Pose, Quaternion, Recognition, Header.
        assert_eq!(text.split(&"=".repeat(80)).count(), 7);
        assert!(text.contains(&format!(
            "{}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n",
            "=".repeat(80)
        )));
        let plan = msg_definition(ALL, PLAN_EVENT.name).unwrap();
        assert!(
            plan.contains("navchain_msgs/srv/Plan_Request[<=1] request\n"),
            "{plan}"
        );
        assert!(plan.contains("\nuint8[16] client_gid\n"), "{plan}");
        assert_eq!(msg_definition(ALL, "x/msg/Y"), Err("x/msg/Y".to_string()));
    }

    #[test]
    fn every_nested_type_is_described_and_dds_names_follow_rmw_zenoh() {
        for t in ALL {
            assert!(rihs01_in(ALL, t.name).is_ok(), "{}", t.name);
        }
        assert_eq!(dds_name(&STRING), "std_msgs::msg::dds_::String_");
        assert_eq!(dds_name(&PLAN), "navchain_msgs::srv::dds_::Plan_");
    }
}
