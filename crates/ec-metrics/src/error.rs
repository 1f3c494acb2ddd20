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
        }
    }
}

impl core::error::Error for EcError {}
