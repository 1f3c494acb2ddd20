//! The one error type of the crate.

use core::fmt;

/// Why a configuration, a scan, a point set or a buffer was refused.
///
/// Every computation checks its inputs first and returns one of these instead of
/// panicking or producing a NaN.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum EcError {
    /// The neighbourhood size |N_i| is zero or even (it must be 2k + 1).
    InvalidNeighbourhood {
        /// The size that was asked for.
        size: usize,
    },
    /// The number of feature directions is zero.
    ZeroDirections,
    /// More feature directions were asked for than the scan has beams.
    TooManyDirections {
        /// Directions asked for.
        directions: usize,
        /// Beams (or points) in the scan.
        beams: usize,
    },
    /// The neighbourhood holds more beams than the scan has.
    NeighbourhoodTooWide {
        /// Neighbourhood size |N_i|.
        size: usize,
        /// Beams (or points) in the scan.
        beams: usize,
    },
    /// A caller-provided output buffer has the wrong length.
    BufferLength {
        /// Which buffer (the parameter's name).
        buffer: &'static str,
        /// The length it must have.
        expected: usize,
        /// The length it has.
        actual: usize,
    },
    /// The scan or point set holds no beams.
    EmptyScan,
    /// `range_max` is not a finite number above zero.
    InvalidRangeMax {
        /// The value given.
        value: f32,
    },
    /// `angle_min` is not finite.
    InvalidAngleMin {
        /// The value given.
        value: f32,
    },
    /// `angle_increment` is zero or not finite.
    InvalidAngleIncrement {
        /// The value given.
        value: f32,
    },
    /// A beam (or point) index lies outside the scan.
    IndexOutOfRange {
        /// The index asked for.
        index: usize,
        /// Beams (or points) in the scan.
        beams: usize,
    },
    /// A point of a point set has a NaN or infinite coordinate.
    NonFinitePoint {
        /// Index of the point.
        index: usize,
    },
    /// The previous and the current scan of a temporal metric have different beam counts.
    ScanLengthMismatch {
        /// Beams of the previous scan.
        previous: usize,
        /// Beams of the current scan.
        current: usize,
    },
    /// The time between two scans is not a finite number above zero.
    InvalidTimeStep {
        /// The value given.
        value: f32,
    },
    /// A component of the robot's motion between two scans is NaN or infinite.
    NonFiniteMotion {
        /// Which component (`dx`, `dy` or `dtheta`).
        component: &'static str,
        /// The value given.
        value: f32,
    },
    /// The speed cap of the motion rate is not a finite number above zero.
    InvalidMaxSpeed {
        /// The value given.
        value: f32,
    },
    /// The range change that marks a beam as moving is negative or not finite.
    InvalidMovingThreshold {
        /// The value given.
        value: f32,
    },
}

impl fmt::Display for EcError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::InvalidNeighbourhood { size } => write!(
                f,
                "neighbourhood: {size} is not allowed, it must be odd and at least 1 (2k + 1)"
            ),
            Self::ZeroDirections => write!(f, "directions: must be at least 1"),
            Self::TooManyDirections { directions, beams } => write!(
                f,
                "directions: {directions} directions need at least as many beams, the scan has {beams}"
            ),
            Self::NeighbourhoodTooWide { size, beams } => write!(
                f,
                "neighbourhood: {size} beams is wider than the scan of {beams} beams"
            ),
            Self::BufferLength {
                buffer,
                expected,
                actual,
            } => write!(
                f,
                "{buffer}: buffer holds {actual} numbers, it must hold {expected}"
            ),
            Self::EmptyScan => write!(f, "ranges: the scan holds no beams"),
            Self::InvalidRangeMax { value } => write!(
                f,
                "range_max: {value} is not allowed, it must be finite and above zero"
            ),
            Self::InvalidAngleMin { value } => {
                write!(f, "angle_min: {value} is not allowed, it must be finite")
            }
            Self::InvalidAngleIncrement { value } => write!(
                f,
                "angle_increment: {value} is not allowed, it must be finite and not zero"
            ),
            Self::IndexOutOfRange { index, beams } => write!(
                f,
                "index: beam {index} does not exist, the scan has {beams} beams"
            ),
            Self::NonFinitePoint { index } => {
                write!(f, "points: point {index} has a NaN or infinite coordinate")
            }
            Self::ScanLengthMismatch { previous, current } => write!(
                f,
                "previous_ranges: the previous scan has {previous} beams, the current one {current}"
            ),
            Self::InvalidTimeStep { value } => write!(
                f,
                "dt: {value} is not allowed, it must be finite and above zero"
            ),
            Self::NonFiniteMotion { component, value } => {
                write!(f, "{component}: {value} is not allowed, it must be finite")
            }
            Self::InvalidMaxSpeed { value } => write!(
                f,
                "max_speed: {value} is not allowed, it must be finite and above zero"
            ),
            Self::InvalidMovingThreshold { value } => write!(
                f,
                "moving_threshold: {value} is not allowed, it must be finite and at least zero"
            ),
        }
    }
}

impl core::error::Error for EcError {}
