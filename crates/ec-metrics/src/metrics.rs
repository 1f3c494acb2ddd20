//! The result for one beam or point: the vector of Eq. 1, its norm, and the entropy.

/// Both metrics of one beam (D = 2) or one point of a D-dimensional sequence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowMetrics<const D: usize> {
    /// The paper's vector of Eq. 1, sum over j != i of (P_i - P_j) / (|N_i| ||P_i||), in the
    /// frame of the input (the scan's frame for a scan); each component within `+-f32::MAX`.
    pub variation: [f32; D],
    /// The variation rate v_i: the Euclidean norm of `variation`, at most `f32::MAX`.
    pub variation_rate: f32,
    /// The entropy h_i of Eq. 3, in [0, log2 |N_i|].
    pub entropy: f32,
    /// |N_i|: the number of beams in the neighbourhood, fewer than 2k + 1 where the window
    /// is cut at the end of an open sequence.
    pub neighbours: usize,
}

/// Both metrics of one beam of a 2-D scan.
pub type BeamMetrics = WindowMetrics<2>;

/// Splits a feature buffer of 2n numbers into its variation rates and its entropies.
pub(crate) fn split_features(out: &mut [f32]) -> (&mut [f32], &mut [f32]) {
    let directions = out.len() / 2;
    out.split_at_mut(directions)
}

/// Checks that a per-beam output buffer called `buffer` holds one number per beam.
pub(crate) const fn check_per_beam(
    buffer: &'static str,
    actual: usize,
    beams: usize,
) -> Result<(), crate::EcError> {
    if actual == beams {
        Ok(())
    } else {
        Err(crate::EcError::BufferLength {
            buffer,
            expected: beams,
            actual,
        })
    }
}
