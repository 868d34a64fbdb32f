//! The one error type of navchain-core. Every variant says what is wrong and where.

/// Bad data handed to the core: a world, recognitions, stakes or alpha that break a rule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CoreError {
    #[error("stakes[{robot}] = {stake}: a stake must be finite and > 0")]
    InvalidStake { robot: usize, stake: f64 },
    #[error("the stakes sum to {total}, which is not a finite number > 0")]
    InvalidStakeTotal { total: f64 },
    #[error(
        "recognitions[{robot}]: landmark {landmark} has quality {quality}; a quality must be in [0, 1]"
    )]
    InvalidQuality {
        robot: usize,
        landmark: u32,
        quality: f64,
    },
    #[error(
        "recognitions[{robot}]: landmark index {landmark} is out of range (the world has {landmarks} landmarks)"
    )]
    LandmarkOutOfRange {
        robot: usize,
        landmark: u32,
        landmarks: usize,
    },
    #[error("recognitions[{robot}]: landmark {landmark} is listed more than once")]
    DuplicateLandmark { robot: usize, landmark: u32 },
    #[error("robot index {robot} is out of range (there are {robots} robots)")]
    RobotOutOfRange { robot: usize, robots: usize },
    #[error("{field} has {len} entries but {expected} are needed")]
    LengthMismatch {
        field: String,
        len: usize,
        expected: usize,
    },
    #[error("distinctiveness[{landmark}] = {value}: a distinctiveness must be in (0, 1]")]
    InvalidDistinctiveness { landmark: usize, value: f64 },
    #[error("alpha[{robot}][{other}] = {value}: alpha must be in [0, 1]")]
    InvalidAlpha {
        robot: usize,
        other: usize,
        value: f64,
    },
    #[error(
        "alpha[{robot}]: robot {other} is out of order or repeated (sparse alpha rows must be sorted by robot, each once)"
    )]
    UnsortedAlpha { robot: usize, other: usize },
    #[error("range = {range}: the visibility range must be finite and >= 0")]
    InvalidRange { range: f64 },
    #[error("{field} = {value}: a coordinate must be finite")]
    InvalidCoordinate { field: String, value: f64 },
    #[error("{path}: cannot read the world file: {message}")]
    Unreadable { path: String, message: String },
    #[error("{source_name}: invalid JSON at line {line}, column {column}: {message}")]
    InvalidJson {
        source_name: String,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{source_name}: {field}: {message}")]
    WorldField {
        source_name: String,
        field: String,
        message: String,
    },
}

/// Results of the core.
pub type Result<T, E = CoreError> = std::result::Result<T, E>;
