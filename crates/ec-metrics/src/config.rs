//! Settings of the metrics: the neighbourhood |N_i| and the number of feature directions.

use crate::error::EcError;

/// The neighbourhood size |N_i| = 2k + 1: the beam itself and k beams on each side.
///
/// Always odd and at least 1; [`Neighbourhood::new`] refuses anything else.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Neighbourhood {
    size: usize,
}

impl Neighbourhood {
    /// The paper's neighbourhood (Table I): 7 beams, k = 3 on each side.
    pub const PAPER: Self = Self { size: 7 };

    /// A neighbourhood of `size` beams; `size` must be odd (and so not zero).
    pub const fn new(size: usize) -> Result<Self, EcError> {
        if size % 2 == 1 {
            Ok(Self { size })
        } else {
            Err(EcError::InvalidNeighbourhood { size })
        }
    }

    /// The number of beams |N_i| = 2k + 1 (fewer are used where a partial scan cuts the window).
    pub const fn size(self) -> usize {
        self.size
    }

    /// The number k of neighbours on each side of the centre beam.
    pub const fn half_width(self) -> usize {
        self.size / 2
    }

    /// Checks that a scan of `beams` beams can hold this neighbourhood.
    pub(crate) const fn check_fits(self, beams: usize) -> Result<(), EcError> {
        if beams == 0 {
            Err(EcError::EmptyScan)
        } else if self.size > beams {
            Err(EcError::NeighbourhoodTooWide {
                size: self.size,
                beams,
            })
        } else {
            Ok(())
        }
    }
}

impl Default for Neighbourhood {
    fn default() -> Self {
        Self::PAPER
    }
}

/// Settings of the EC features: `directions` evenly spread directions, each described by
/// its variation rate and its entropy over a [`Neighbourhood`].
///
/// Build it once (for example with [`EcConfig::paper`]) and reuse it for every scan:
/// it is two integers and copying it is free.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct EcConfig {
    directions: usize,
    neighbourhood: Neighbourhood,
}

impl EcConfig {
    /// The paper's number of directions (Table I): 36, so 72 features.
    pub const PAPER_DIRECTIONS: usize = 36;

    /// The paper's settings: 36 directions, neighbourhood of 7 beams.
    pub const fn paper() -> Self {
        Self {
            directions: Self::PAPER_DIRECTIONS,
            neighbourhood: Neighbourhood::PAPER,
        }
    }

    /// Settings with `directions` directions and a neighbourhood of `neighbourhood` beams.
    ///
    /// Refuses zero directions and a zero or even neighbourhood. Whether the settings fit a
    /// scan (no more directions than beams, a neighbourhood no wider than the scan) is
    /// checked when a scan is given.
    pub const fn new(directions: usize, neighbourhood: usize) -> Result<Self, EcError> {
        if directions == 0 {
            return Err(EcError::ZeroDirections);
        }
        match Neighbourhood::new(neighbourhood) {
            Ok(neighbourhood) => Ok(Self {
                directions,
                neighbourhood,
            }),
            Err(error) => Err(error),
        }
    }

    /// The number n of feature directions.
    pub const fn directions(&self) -> usize {
        self.directions
    }

    /// The neighbourhood used around each direction's beam.
    pub const fn neighbourhood(&self) -> Neighbourhood {
        self.neighbourhood
    }

    /// The length 2n of the feature vector: n variation rates, then n entropies.
    pub const fn feature_len(&self) -> usize {
        2 * self.directions
    }

    /// The beam that direction `direction` uses in a scan of `beams` beams:
    /// round(direction * beams / n) mod beams, halves rounded up.
    ///
    /// `beams` must be non-zero.
    pub const fn direction_beam(&self, direction: usize, beams: usize) -> usize {
        let n = self.directions;
        ((2 * direction * beams + n) / (2 * n)) % beams
    }

    /// Checks that these settings fit a scan of `beams` beams and that `out` has the
    /// feature length.
    pub(crate) const fn check_fits(&self, beams: usize, out_len: usize) -> Result<(), EcError> {
        if let Err(error) = self.neighbourhood.check_fits(beams) {
            return Err(error);
        }
        if self.directions > beams {
            return Err(EcError::TooManyDirections {
                directions: self.directions,
                beams,
            });
        }
        if out_len != self.feature_len() {
            return Err(EcError::BufferLength {
                buffer: "out",
                expected: self.feature_len(),
                actual: out_len,
            });
        }
        Ok(())
    }

    /// The beams of all directions in order, computed without a division per direction.
    pub(crate) fn direction_beams(&self, beams: usize) -> DirectionBeams {
        let n = self.directions;
        DirectionBeams {
            remaining: n,
            // Numerator 2 d B + n over the denominator 2 n, kept as quotient and remainder
            // (d = 0: quotient 0, remainder n).
            quotient: 0,
            remainder: n,
            step_quotient: (2 * beams) / (2 * n),
            step_remainder: (2 * beams) % (2 * n),
            denominator: 2 * n,
            beams,
        }
    }
}

impl Default for EcConfig {
    fn default() -> Self {
        Self::paper()
    }
}

/// Iterator over the beam of each feature direction (see [`EcConfig::direction_beam`]).
pub(crate) struct DirectionBeams {
    remaining: usize,
    quotient: usize,
    remainder: usize,
    step_quotient: usize,
    step_remainder: usize,
    denominator: usize,
    beams: usize,
}

impl Iterator for DirectionBeams {
    type Item = usize;

    fn next(&mut self) -> Option<usize> {
        if self.remaining == 0 {
            return None;
        }
        self.remaining -= 1;
        let beam = if self.quotient >= self.beams {
            self.quotient - self.beams
        } else {
            self.quotient
        };
        self.quotient += self.step_quotient;
        self.remainder += self.step_remainder;
        if self.remainder >= self.denominator {
            self.remainder -= self.denominator;
            self.quotient += 1;
        }
        Some(beam)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_settings_match_table_one() {
        let config = EcConfig::paper();
        assert_eq!(config.directions(), 36);
        assert_eq!(config.neighbourhood().size(), 7);
        assert_eq!(config.neighbourhood().half_width(), 3);
        assert_eq!(config.feature_len(), 72);
        assert_eq!(EcConfig::default(), config);
    }

    #[test]
    fn impossible_settings_are_errors() {
        assert_eq!(EcConfig::new(0, 7), Err(EcError::ZeroDirections));
        assert_eq!(
            EcConfig::new(36, 0),
            Err(EcError::InvalidNeighbourhood { size: 0 })
        );
        assert_eq!(
            EcConfig::new(36, 6),
            Err(EcError::InvalidNeighbourhood { size: 6 })
        );
        let config = EcConfig::new(10, 5).unwrap();
        assert_eq!(
            config.check_fits(9, 20),
            Err(EcError::TooManyDirections {
                directions: 10,
                beams: 9
            })
        );
        assert_eq!(
            config.check_fits(4, 20),
            Err(EcError::NeighbourhoodTooWide { size: 5, beams: 4 })
        );
        assert_eq!(config.check_fits(0, 20), Err(EcError::EmptyScan));
        assert_eq!(
            config.check_fits(10, 19),
            Err(EcError::BufferLength {
                buffer: "out",
                expected: 20,
                actual: 19
            })
        );
        assert_eq!(config.check_fits(10, 20), Ok(()));
    }

    #[test]
    fn direction_beams_follow_the_rounding_rule() {
        for (directions, beams) in [(36, 512), (36, 36), (7, 100), (36, 360), (5, 7), (3, 3)] {
            let config = EcConfig::new(directions, 1).unwrap();
            for (direction, fast) in config.direction_beams(beams).enumerate() {
                let exact = (direction as f64 * beams as f64 / directions as f64 + 0.5).floor()
                    as usize
                    % beams;
                assert_eq!(config.direction_beam(direction, beams), exact);
                assert_eq!(fast, exact, "{directions} directions, {beams} beams");
            }
            assert_eq!(config.direction_beams(beams).count(), directions);
        }
    }

    #[test]
    fn direction_beams_of_512_beam_scan() {
        let config = EcConfig::paper();
        // 512 / 36 = 14.22: direction 1 at 14.2 -> 14, direction 2 at 28.4 -> 28, 9 at 128.
        assert_eq!(config.direction_beam(1, 512), 14);
        assert_eq!(config.direction_beam(2, 512), 28);
        assert_eq!(config.direction_beam(9, 512), 128);
        assert_eq!(config.direction_beam(35, 512), 498);
    }
}
