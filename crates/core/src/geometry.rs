//! Points, walls and line of sight in the plane.

use serde::{Deserialize, Serialize};

/// A position in world units (the peer's worlds are 200 x 200).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
}

impl Point {
    pub const fn new(x: f64, y: f64) -> Self {
        Point { x, y }
    }
}

/// A wall segment from `a` to `b`.
///
/// The peer's world file writes a wall as `[x1, y1, x2, y2, m, c]`, where `m` and `c` are the
/// slope and intercept of the wall's line as the peer computed them. We never use `m` and `c`
/// (they are undefined for vertical walls), but keep them as read so that writing a world back
/// gives the peer the same numbers. [`Wall::new`] computes them the peer's way.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Wall {
    pub a: Point,
    pub b: Point,
    /// Slope of the wall's line, as in the peer file (0 for a vertical wall, see [`Wall::new`]).
    pub m: f64,
    /// Intercept of the wall's line, as in the peer file.
    pub c: f64,
}

impl Wall {
    /// A wall with the slope and intercept filled in. A vertical wall gets `m = 0, c = 0`,
    /// because JSON cannot hold an infinite slope.
    pub fn new(a: Point, b: Point) -> Self {
        let dx = b.x - a.x;
        let (m, c) = if dx == 0.0 {
            (0.0, 0.0)
        } else {
            let m = (b.y - a.y) / dx;
            (m, a.y - m * a.x)
        };
        Wall { a, b, m, c }
    }
}

/// Euclidean distance between two points.
pub fn distance(a: Point, b: Point) -> f64 {
    let dx = a.x - b.x;
    let dy = a.y - b.y;
    (dx * dx + dy * dy).sqrt()
}

/// Twice the signed area of the triangle (o, a, b): > 0 when b is left of o->a.
fn orientation(o: Point, a: Point, b: Point) -> f64 {
    (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
}

/// Whether the open segments `p1-p2` and `q1-q2` cross at a single interior point.
///
/// Touching (an endpoint on the other segment) and collinear overlap do not count as a
/// crossing: a sight line that grazes the end of a wall is not blocked. This keeps the test
/// exact in floating point (only signs of products are compared).
pub fn segments_cross(p1: Point, p2: Point, q1: Point, q2: Point) -> bool {
    let d1 = orientation(q1, q2, p1);
    let d2 = orientation(q1, q2, p2);
    let d3 = orientation(p1, p2, q1);
    let d4 = orientation(p1, p2, q2);
    ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
}

/// Whether `to` is visible from `from`: no wall crosses the segment between them.
pub fn line_of_sight(from: Point, to: Point, walls: &[Wall]) -> bool {
    !walls.iter().any(|w| segments_cross(from, to, w.a, w.b))
}

#[cfg(test)]
mod tests {
    use super::*;

    // A wall across the sight line blocks it; one beside it or only touching it does not.
    #[test]
    fn walls_block_only_when_crossing() {
        let wall = Wall::new(Point::new(5.0, -1.0), Point::new(5.0, 1.0));
        assert!(!line_of_sight(
            Point::new(0.0, 0.0),
            Point::new(10.0, 0.0),
            &[wall]
        ));
        assert!(line_of_sight(
            Point::new(0.0, 2.0),
            Point::new(10.0, 2.0),
            &[wall]
        ));
        // Ends exactly on the wall's end point: grazing, not blocked.
        assert!(line_of_sight(
            Point::new(0.0, 1.0),
            Point::new(10.0, 1.0),
            &[wall]
        ));
        assert!(line_of_sight(
            Point::new(0.0, 0.0),
            Point::new(4.0, 0.0),
            &[wall]
        ));
    }

    // Slope and intercept follow y = m x + c, and a vertical wall gets zeros.
    #[test]
    fn wall_slope_intercept() {
        let w = Wall::new(Point::new(0.0, 1.0), Point::new(2.0, 5.0));
        assert_eq!((w.m, w.c), (2.0, 1.0));
        let v = Wall::new(Point::new(3.0, 0.0), Point::new(3.0, 5.0));
        assert_eq!((v.m, v.c), (0.0, 0.0));
        assert_eq!(distance(Point::new(0.0, 0.0), Point::new(3.0, 4.0)), 5.0);
    }
}
