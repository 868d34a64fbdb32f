//! Reading and writing world files: the peer simulator's JSON plus navchain's extensions.
//!
//! ```json
//! {"robots": [[x, y], ...], "landmarks": [[x, y], ...], "walls": [[x1, y1, x2, y2, m, c], ...],
//!  "range": 50, "stakes": [s, ...], "recognitions": [[[landmark_index, quality], ...], ...],
//!  "distinctiveness": [d, ...], "alpha": [[a, ...], ...]}
//! ```
//!
//! `robots` and `landmarks` are required; everything else is optional (walls none, range 50,
//! stakes 1, recognition by range with quality 1, distinctiveness 1, alpha 1 off the
//! diagonal). A quality is rounded to 1/10000 on reading (the fixed point every robot scores).
//! Indices are 0-based in file order. A wall may also be given as 4 numbers, then
//! m and c are computed. Unknown keys are ignored so that peer files with extra data load.
//! Every error names the source, the field (`stakes[3]`, `recognitions[2][0][1]`) and what is
//! wrong; a JSON syntax error gives its line and column.

use std::path::Path;

use serde_json::{Map, Value};

use crate::error::{CoreError, Result};
use crate::fixed::Quality;
use crate::geometry::{Point, Wall};
use crate::ids::LandmarkId;
use crate::recognition::{Recognition, Recognitions};
use crate::world::{DEFAULT_RANGE, World};

/// Reads and validates a world file.
pub fn read_world(path: &Path) -> Result<World> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| CoreError::Unreadable {
        path: name.clone(),
        message: e.to_string(),
    })?;
    parse_world(&text, &name)
}

/// Parses and validates a world from JSON text; `source` names it in errors.
pub fn parse_world(text: &str, source: &str) -> Result<World> {
    let value = strict_json(text).map_err(|e| CoreError::InvalidJson {
        source_name: source.to_string(),
        line: e.line(),
        column: e.column(),
        message: strip_position(&e.to_string()),
    })?;
    let p = Parser { source };
    let Value::Object(map) = &value else {
        return Err(p.err(
            "(top level)",
            format!("expected an object, got {}", kind(&value)),
        ));
    };
    p.world(map)
}

/// JSON text as a `Value`, refusing a key repeated in one object (serde_json would keep the
/// last one silently, so two `"stakes"` arrays would hide a mistake).
fn strict_json(text: &str) -> std::result::Result<Value, serde_json::Error> {
    use serde::de::DeserializeSeed;
    let mut deserializer = serde_json::Deserializer::from_str(text);
    let value = StrictValue.deserialize(&mut deserializer)?;
    deserializer.end()?;
    Ok(value)
}

/// Builds a `Value` like serde_json's own, but fails on a duplicate object key.
struct StrictValue;

impl<'de> serde::de::DeserializeSeed<'de> for StrictValue {
    type Value = Value;

    fn deserialize<D: serde::Deserializer<'de>>(
        self,
        deserializer: D,
    ) -> std::result::Result<Value, D::Error> {
        deserializer.deserialize_any(self)
    }
}

impl<'de> serde::de::Visitor<'de> for StrictValue {
    type Value = Value;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a JSON value")
    }

    fn visit_bool<E>(self, v: bool) -> std::result::Result<Value, E> {
        Ok(Value::Bool(v))
    }

    fn visit_i64<E>(self, v: i64) -> std::result::Result<Value, E> {
        Ok(Value::from(v))
    }

    fn visit_u64<E>(self, v: u64) -> std::result::Result<Value, E> {
        Ok(Value::from(v))
    }

    fn visit_f64<E>(self, v: f64) -> std::result::Result<Value, E> {
        Ok(serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number))
    }

    fn visit_str<E>(self, v: &str) -> std::result::Result<Value, E> {
        Ok(Value::String(v.to_string()))
    }

    fn visit_unit<E>(self) -> std::result::Result<Value, E> {
        Ok(Value::Null)
    }

    fn visit_seq<A: serde::de::SeqAccess<'de>>(
        self,
        mut seq: A,
    ) -> std::result::Result<Value, A::Error> {
        let mut items = Vec::new();
        while let Some(item) = seq.next_element_seed(StrictValue)? {
            items.push(item);
        }
        Ok(Value::Array(items))
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(
        self,
        mut map: A,
    ) -> std::result::Result<Value, A::Error> {
        let mut object = Map::new();
        while let Some(key) = map.next_key::<String>()? {
            if object.contains_key(&key) {
                return Err(serde::de::Error::custom(format!(
                    "the key \"{key}\" appears twice in one object"
                )));
            }
            let value = map.next_value_seed(StrictValue)?;
            object.insert(key, value);
        }
        Ok(Value::Object(object))
    }
}

/// serde_json appends " at line L column C"; we print the position ourselves.
fn strip_position(message: &str) -> String {
    match message.rfind(" at line ") {
        Some(pos) => message[..pos].to_string(),
        None => message.to_string(),
    }
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

struct Parser<'s> {
    source: &'s str,
}

impl Parser<'_> {
    fn err(&self, field: &str, message: impl Into<String>) -> CoreError {
        CoreError::WorldField {
            source_name: self.source.to_string(),
            field: field.to_string(),
            message: message.into(),
        }
    }

    fn array<'v>(&self, v: &'v Value, field: &str) -> Result<&'v [Value]> {
        match v {
            Value::Array(items) => Ok(items),
            other => Err(self.err(field, format!("expected an array, got {}", kind(other)))),
        }
    }

    fn number(&self, v: &Value, field: &str) -> Result<f64> {
        match v.as_f64() {
            Some(x) if x.is_finite() => Ok(x),
            Some(x) => Err(self.err(field, format!("{x} is not a finite number"))),
            None => Err(self.err(field, format!("expected a number, got {}", kind(v)))),
        }
    }

    fn numbers(&self, v: &Value, field: &str, expected: &str, lens: &[usize]) -> Result<Vec<f64>> {
        let items = self.array(v, field)?;
        if !lens.contains(&items.len()) {
            return Err(self.err(
                field,
                format!(
                    "expected {expected}, got an array of {} numbers",
                    items.len()
                ),
            ));
        }
        items
            .iter()
            .enumerate()
            .map(|(i, x)| self.number(x, &format!("{field}[{i}]")))
            .collect()
    }

    fn points(&self, map: &Map<String, Value>, key: &str) -> Result<Vec<Point>> {
        let v = map
            .get(key)
            .ok_or_else(|| self.err(key, "missing (a list of [x, y] is required)"))?;
        self.array(v, key)?
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let xy = self.numbers(p, &format!("{key}[{i}]"), "[x, y]", &[2])?;
                Ok(Point::new(
                    xy.first().copied().unwrap_or(0.0),
                    xy.get(1).copied().unwrap_or(0.0),
                ))
            })
            .collect()
    }

    fn walls(&self, map: &Map<String, Value>) -> Result<Vec<Wall>> {
        let Some(v) = map.get("walls") else {
            return Ok(Vec::new());
        };
        self.array(v, "walls")?
            .iter()
            .enumerate()
            .map(|(i, w)| {
                let field = format!("walls[{i}]");
                let n = self.numbers(w, &field, "[x1, y1, x2, y2, m, c]", &[4, 6])?;
                let at = |k: usize| n.get(k).copied().unwrap_or(0.0);
                let (a, b) = (Point::new(at(0), at(1)), Point::new(at(2), at(3)));
                Ok(if n.len() == 6 {
                    Wall {
                        a,
                        b,
                        m: at(4),
                        c: at(5),
                    }
                } else {
                    Wall::new(a, b)
                })
            })
            .collect()
    }

    /// A list of exactly `len` numbers, each checked by `ok` (which says what is required).
    fn list(
        &self,
        v: &Value,
        field: &str,
        len: usize,
        what: &str,
        ok: impl Fn(f64) -> bool,
        rule: &str,
    ) -> Result<Vec<f64>> {
        let items = self.array(v, field)?;
        if items.len() != len {
            return Err(self.err(
                field,
                format!("has {} entries but there are {len} {what}", items.len()),
            ));
        }
        items
            .iter()
            .enumerate()
            .map(|(i, x)| {
                let f = format!("{field}[{i}]");
                let x = self.number(x, &f)?;
                if ok(x) {
                    Ok(x)
                } else {
                    Err(self.err(&f, format!("{x} {rule}")))
                }
            })
            .collect()
    }

    fn recognitions(&self, v: &Value, n: usize, m: usize) -> Result<Recognitions> {
        let rows = self.array(v, "recognitions")?;
        if rows.len() != n {
            return Err(self.err(
                "recognitions",
                format!("has {} rows but there are {n} robots", rows.len()),
            ));
        }
        let mut out = Vec::with_capacity(n);
        for (i, row) in rows.iter().enumerate() {
            let field = format!("recognitions[{i}]");
            let mut seen = std::collections::BTreeSet::new();
            let mut parsed = Vec::new();
            for (e, entry) in self.array(row, &field)?.iter().enumerate() {
                let f = format!("{field}[{e}]");
                let pair = self.array(entry, &f)?;
                let [index, quality] = pair else {
                    return Err(self.err(
                        &f,
                        format!(
                            "expected [landmark_index, quality], got an array of {}",
                            pair.len()
                        ),
                    ));
                };
                let index = match index.as_u64() {
                    Some(k) if (k as usize) < m => k as u32,
                    Some(k) => {
                        return Err(self.err(
                            &format!("{f}[0]"),
                            format!("landmark index {k} is out of range (there are {m} landmarks)"),
                        ));
                    }
                    None => {
                        return Err(self.err(
                            &format!("{f}[0]"),
                            format!("expected a landmark index (an integer >= 0), got {index}"),
                        ));
                    }
                };
                let q = self.number(quality, &format!("{f}[1]"))?;
                let Some(q) = Quality::from_f64(q) else {
                    return Err(
                        self.err(&format!("{f}[1]"), format!("quality {q} is not in [0, 1]"))
                    );
                };
                if !seen.insert(index) {
                    return Err(
                        self.err(&f, format!("landmark {index} is listed twice in this row"))
                    );
                }
                parsed.push(Recognition::new(LandmarkId(index), q));
            }
            out.push(parsed);
        }
        Recognitions::new(n, m, out).map_err(|e| self.err("recognitions", e.to_string()))
    }

    fn alpha(&self, v: &Value, n: usize) -> Result<Vec<Vec<f64>>> {
        let rows = self.array(v, "alpha")?;
        if rows.len() != n {
            return Err(self.err(
                "alpha",
                format!("has {} rows but there are {n} robots", rows.len()),
            ));
        }
        rows.iter()
            .enumerate()
            .map(|(i, row)| {
                let field = format!("alpha[{i}]");
                let items = self.array(row, &field)?;
                if items.len() != n {
                    return Err(self.err(
                        &field,
                        format!("has {} entries but there are {n} robots", items.len()),
                    ));
                }
                items
                    .iter()
                    .enumerate()
                    .map(|(j, x)| {
                        let f = format!("alpha[{i}][{j}]");
                        let a = self.number(x, &f)?;
                        if i == j || (0.0..=1.0).contains(&a) {
                            Ok(a)
                        } else {
                            Err(self.err(&f, format!("{a} is not in [0, 1]")))
                        }
                    })
                    .collect()
            })
            .collect()
    }

    fn world(&self, map: &Map<String, Value>) -> Result<World> {
        let robots = self.points(map, "robots")?;
        let landmarks = self.points(map, "landmarks")?;
        let walls = self.walls(map)?;
        let (n, m) = (robots.len(), landmarks.len());
        let mut world = World::new(robots, landmarks, walls);
        if let Some(v) = map.get("range") {
            let range = self.number(v, "range")?;
            if range < 0.0 {
                return Err(self.err(
                    "range",
                    format!("{range} is negative; a range must be >= 0"),
                ));
            }
            world.range = range;
        }
        if let Some(v) = map.get("stakes") {
            world.stakes = self.list(
                v,
                "stakes",
                n,
                "robots",
                |s| s > 0.0,
                "is not > 0; a stake must be > 0",
            )?;
        }
        if let Some(v) = map.get("distinctiveness") {
            world.distinctiveness = self.list(
                v,
                "distinctiveness",
                m,
                "landmarks",
                |d| d > 0.0 && d <= 1.0,
                "is not in (0, 1]",
            )?;
        }
        if let Some(v) = map.get("recognitions") {
            world.recognitions = Some(self.recognitions(v, n, m)?);
        }
        if let Some(v) = map.get("alpha") {
            world.alpha = Some(self.alpha(v, n)?);
        }
        world
            .validate()
            .map_err(|e| self.err("(world)", e.to_string()))?;
        Ok(world)
    }
}

/// Writes a world in the peer format, adding only the extensions that differ from the
/// defaults, so a peer file read and written back keeps its keys. One key per line.
pub fn write_world(world: &World) -> String {
    let point = |p: &Point| Value::from(vec![p.x, p.y]);
    let mut fields: Vec<(&str, Value)> = vec![
        (
            "robots",
            Value::Array(world.robots.iter().map(point).collect()),
        ),
        (
            "landmarks",
            Value::Array(world.landmarks.iter().map(point).collect()),
        ),
        (
            "walls",
            Value::Array(
                world
                    .walls
                    .iter()
                    .map(|w| Value::from(vec![w.a.x, w.a.y, w.b.x, w.b.y, w.m, w.c]))
                    .collect(),
            ),
        ),
    ];
    if world.range.to_bits() != DEFAULT_RANGE.to_bits() {
        fields.push(("range", Value::from(world.range)));
    }
    if world.stakes.iter().any(|&s| s != 1.0) {
        fields.push(("stakes", Value::from(world.stakes.clone())));
    }
    if let Some(rec) = &world.recognitions {
        let rows = rec
            .rows()
            .iter()
            .map(|row| {
                Value::Array(
                    row.iter()
                        .map(|r| Value::Array(vec![Value::from(r.landmark.0), Value::from(r.q())]))
                        .collect(),
                )
            })
            .collect();
        fields.push(("recognitions", Value::Array(rows)));
    }
    if world.distinctiveness.iter().any(|&d| d != 1.0) {
        fields.push((
            "distinctiveness",
            Value::from(world.distinctiveness.clone()),
        ));
    }
    if let Some(alpha) = &world.alpha {
        fields.push(("alpha", Value::from(alpha.clone())));
    }
    let body: Vec<String> = fields
        .into_iter()
        .map(|(k, v)| format!("  {}: {}", Value::from(k), v))
        .collect();
    format!("{{\n{}\n}}\n", body.join(",\n"))
}
