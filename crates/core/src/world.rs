//! A world: robots, landmarks and walls in the plane, plus the navchain extensions that a
//! world file may carry (range, stakes, explicit recognitions, distinctiveness, alpha).

use crate::error::{CoreError, Result};
use crate::geometry::{Point, Wall};
use crate::recognition::Recognitions;
use crate::scoring::{Alpha, stake_weight};

/// Visibility range of the peer simulator, in world units.
pub const DEFAULT_RANGE: f64 = 50.0;

/// Everything the scoring equations need to know about one moment of a team.
#[derive(Clone, Debug, PartialEq)]
pub struct World {
    pub robots: Vec<Point>,
    pub landmarks: Vec<Point>,
    pub walls: Vec<Wall>,
    /// Recognition range used when `recognitions` is `None`.
    pub range: f64,
    /// One stake per robot, each finite and > 0 (default 1).
    pub stakes: Vec<f64>,
    /// `d_k`, one per landmark, in (0, 1] (default 1).
    pub distinctiveness: Vec<f64>,
    /// Explicit recognitions; when present they replace recognition by range.
    pub recognitions: Option<Recognitions>,
    /// `alpha[i][j]` in [0, 1]; when absent, 1 off the diagonal.
    pub alpha: Option<Vec<Vec<f64>>>,
}

impl World {
    /// A world with the defaults: range 50, stakes 1, distinctiveness 1, recognition by range,
    /// alpha 1 off the diagonal.
    pub fn new(robots: Vec<Point>, landmarks: Vec<Point>, walls: Vec<Wall>) -> Self {
        let (n, m) = (robots.len(), landmarks.len());
        World {
            robots,
            landmarks,
            walls,
            range: DEFAULT_RANGE,
            stakes: vec![1.0; n],
            distinctiveness: vec![1.0; m],
            recognitions: None,
            alpha: None,
        }
    }

    /// Checks every field against the rules above and the lengths against each other.
    pub fn validate(&self) -> Result<()> {
        let points = [("robots", &self.robots), ("landmarks", &self.landmarks)];
        for (name, list) in points {
            for (i, p) in list.iter().enumerate() {
                for (axis, v) in [("0", p.x), ("1", p.y)] {
                    if !v.is_finite() {
                        return Err(CoreError::InvalidCoordinate {
                            field: format!("{name}[{i}][{axis}]"),
                            value: v,
                        });
                    }
                }
            }
        }
        for (i, w) in self.walls.iter().enumerate() {
            for (axis, v) in [w.a.x, w.a.y, w.b.x, w.b.y].into_iter().enumerate() {
                if !v.is_finite() {
                    return Err(CoreError::InvalidCoordinate {
                        field: format!("walls[{i}][{axis}]"),
                        value: v,
                    });
                }
            }
        }
        if !(self.range.is_finite() && self.range >= 0.0) {
            return Err(CoreError::InvalidRange { range: self.range });
        }
        let (n, m) = (self.robots.len(), self.landmarks.len());
        same_length("stakes", self.stakes.len(), n)?;
        stake_weight(&self.stakes)?;
        same_length("distinctiveness", self.distinctiveness.len(), m)?;
        for (landmark, &value) in self.distinctiveness.iter().enumerate() {
            if !(value.is_finite() && value > 0.0 && value <= 1.0) {
                return Err(CoreError::InvalidDistinctiveness { landmark, value });
            }
        }
        if let Some(rec) = &self.recognitions {
            same_length("recognitions", rec.robots(), n)?;
            same_length("recognitions (landmark count)", rec.landmarks(), m)?;
        }
        if let Some(alpha) = &self.alpha {
            Alpha::Dense(alpha.clone()).validate(n)?;
        }
        Ok(())
    }

    /// The recognitions `Q`: the explicit ones when given, else by range (quality 1).
    pub fn recognitions(&self) -> Recognitions {
        match &self.recognitions {
            Some(rec) => rec.clone(),
            None => Recognitions::by_range(&self.robots, &self.landmarks, &self.walls, self.range),
        }
    }

    /// alpha as the scoring functions take it.
    pub fn alpha(&self) -> Alpha {
        match &self.alpha {
            Some(rows) => Alpha::Dense(rows.clone()),
            None => Alpha::OffDiagonalOnes,
        }
    }
}

fn same_length(field: &str, len: usize, expected: usize) -> Result<()> {
    if len == expected {
        Ok(())
    } else {
        Err(CoreError::LengthMismatch {
            field: field.to_string(),
            len,
            expected,
        })
    }
}
