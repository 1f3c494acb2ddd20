//! Both metrics for a few beams of one scan at once, in each centre beam's own frame.
//!
//! Rotating the scan so that beam i points along x leaves ||sum (P_i - P_j)|| unchanged,
//! and there beam i + m sits at angle m * angle_increment. So only sin(m delta) and
//! 1 - cos(m delta) for m = 1..k are needed, never the beams' own angles.
//!
//! [`LANES`] centres are handled together, one neighbour offset at a time: the ranges at
//! that offset are gathered (the only scalar step) and then every arithmetic step runs
//! over fixed-size arrays of [`LANES`] numbers, which the compiler turns into SIMD code
//! without a scalar tail.

use crate::fast_log2::log2;
use crate::scan::ValidScan;
use crate::step_angles::StepAngles;
use crate::window::Topology;

/// How many centre beams are handled together: two SSE vectors of `f32`.
pub(crate) const LANES: usize = 8;

/// One number per lane.
type Lanes = [f32; LANES];

/// Sums over the neighbourhoods of up to [`LANES`] centre beams (ranges relative to
/// `range_max`), one lane per centre; lanes past the real centres repeat the last one.
pub(crate) struct BlockSums {
    /// Relative range rho_i of each centre beam.
    centre: Lanes,
    /// sum over j != i of (P_i - P_j) / range_max in the centre's frame, x component.
    x: Lanes,
    /// The same sum's y component.
    y: Lanes,
    /// |N_i|: beams actually used.
    count: Lanes,
    /// sum over N_i of rho_j.
    sum: Lanes,
    /// sum over N_i of rho_j log2 rho_j.
    sum_rho_log2: Lanes,
}

impl BlockSums {
    /// Accumulates the neighbourhoods of k = `half_width` beams around each of `centres`
    /// (at most [`LANES`], at least one).
    #[inline(always)]
    pub(crate) fn accumulate(
        scan: &ValidScan<'_>,
        step: &StepAngles,
        half_width: usize,
        centres: &[usize],
    ) -> Self {
        let mut beams = [centres[centres.len() - 1]; LANES];
        beams[..centres.len()].copy_from_slice(centres);
        match scan.window.topology() {
            Topology::Closed => Self::accumulate_lanes::<false>(scan, step, half_width, &beams),
            Topology::Open => Self::accumulate_lanes::<true>(scan, step, half_width, &beams),
        }
    }

    /// [`BlockSums::accumulate`] for exactly [`LANES`] centres; `CUT` says whether windows
    /// can be cut at the ends of the scan (an open scan), so that some neighbours are unused.
    #[inline(always)]
    fn accumulate_lanes<const CUT: bool>(
        scan: &ValidScan<'_>,
        step: &StepAngles,
        half_width: usize,
        beams: &[usize; LANES],
    ) -> Self {
        let mut raw = [0.0_f32; LANES];
        for (raw, &beam) in raw.iter_mut().zip(beams) {
            *raw = scan.ranges[beam];
        }
        let centre = relative_lanes(scan, &raw);
        let mut sums = Self {
            centre,
            x: [0.0; LANES],
            y: [0.0; LANES],
            count: [1.0; LANES],
            sum: centre,
            sum_rho_log2: [0.0; LANES],
        };
        for (sum, &rho) in sums.sum_rho_log2.iter_mut().zip(&centre) {
            *sum = rho * log2(rho);
        }
        let mut angle = StepAngles::ZERO;
        for offset in 1..=half_width as isize {
            angle = angle.plus(step);
            let (versine, sin) = (angle.versine() as f32, angle.sin as f32);
            for (offset, sin) in [(offset, sin), (-offset, -sin)] {
                let mut raw = [0.0_f32; LANES];
                let mut used = [1.0_f32; LANES];
                for ((raw, used), &centre) in raw.iter_mut().zip(&mut used).zip(beams) {
                    let (beam, inside) = scan.window.neighbour_or_centre(centre, offset);
                    *raw = scan.ranges[beam];
                    if CUT {
                        *used = if inside { 1.0 } else { 0.0 };
                    }
                }
                sums.add::<CUT>(&relative_lanes(scan, &raw), &used, versine, sin);
            }
        }
        sums
    }

    /// Adds one neighbour per lane: relative range `rho`, weight `used` (0 where the window
    /// is cut, read only when `CUT`), with `versine` = 1 - cos and `sin` of its angle from
    /// the centre.
    #[inline(always)]
    fn add<const CUT: bool>(&mut self, rho: &Lanes, used: &Lanes, versine: f32, sin: f32) {
        for lane in 0..LANES {
            let (rho, used) = (rho[lane], if CUT { used[lane] } else { 1.0 });
            let weighted = used * rho;
            // P_i - P_j = (rho_i - rho_j cos, -rho_j sin) in the centre's frame, with
            // rho_i - rho_j cos = (rho_i - rho_j) + rho_j (1 - cos): no cancellation
            // between two nearly equal numbers when the angle is small.
            self.x[lane] += used * (self.centre[lane] - rho) + weighted * versine;
            self.y[lane] -= weighted * sin;
            self.count[lane] += used;
            self.sum[lane] += weighted;
            self.sum_rho_log2[lane] += weighted * log2(rho);
        }
    }

    /// Writes the variation rates v_i (Eq. 1) of the first `out.len()` lanes, each at most
    /// `f32::MAX`.
    #[inline]
    pub(crate) fn write_variation_rates(&self, out: &mut [f32]) {
        for (lane, rate) in out.iter_mut().enumerate().take(LANES) {
            let norm = libm::sqrtf(self.x[lane] * self.x[lane] + self.y[lane] * self.y[lane]);
            *rate = (norm / (self.count[lane] * self.centre[lane])).min(f32::MAX);
        }
    }

    /// Writes the entropies h_i (Eq. 2-3) of the first `out.len()` lanes, each in
    /// [0, log2 |N_i|].
    ///
    /// With p_j = rho_j / S and S = sum rho_j, h = log2 S - (sum rho_j log2 rho_j) / S.
    #[inline]
    pub(crate) fn write_entropies(&self, out: &mut [f32]) {
        let mut entropies = [0.0_f32; LANES];
        for (lane, entropy) in entropies.iter_mut().enumerate() {
            let sum = self.sum[lane];
            let h = log2(sum) - self.sum_rho_log2[lane] / sum;
            *entropy = h.max(0.0).min(log2(self.count[lane]));
        }
        for (out, &entropy) in out.iter_mut().zip(&entropies) {
            *out = entropy;
        }
    }

    /// The vector of Eq. 1, sum (P_i - P_j) / (|N_i| ||P_i||), of one lane in the centre
    /// beam's frame (x along the beam), each component within `+-f32::MAX`.
    pub(crate) fn variation_vector(&self, lane: usize) -> [f32; 2] {
        let scale = self.count[lane] * self.centre[lane];
        [self.x[lane], self.y[lane]].map(|component| (component / scale).clamp(-f32::MAX, f32::MAX))
    }

    /// |N_i| of one lane.
    pub(crate) fn count(&self, lane: usize) -> usize {
        self.count[lane] as usize
    }
}

/// The relative ranges ([`ValidScan::relative`]) of one raw range per lane.
#[inline(always)]
fn relative_lanes(scan: &ValidScan<'_>, raw: &Lanes) -> Lanes {
    let mut rho = [0.0_f32; LANES];
    for (rho, &raw) in rho.iter_mut().zip(raw) {
        *rho = scan.relative(raw);
    }
    rho
}

/// Runs `visit(positions, sums)` over `centres` in blocks of up to [`LANES`], where
/// `positions` are the places in `centres` of the block's centres, in the order of the
/// lanes of `sums`.
#[inline]
pub(crate) fn for_each_block(
    scan: &ValidScan<'_>,
    half_width: usize,
    mut centres: impl Iterator<Item = usize>,
    mut visit: impl FnMut(core::ops::Range<usize>, &BlockSums),
) {
    let step = StepAngles::new(scan.angle_increment);
    let mut first = 0;
    loop {
        let mut block = [0_usize; LANES];
        let mut filled = 0;
        for (slot, beam) in block.iter_mut().zip(&mut centres) {
            *slot = beam;
            filled += 1;
        }
        if filled == 0 {
            return;
        }
        let sums = BlockSums::accumulate(scan, &step, half_width, &block[..filled]);
        visit(first..first + filled, &sums);
        first += filled;
        if filled < LANES {
            return;
        }
    }
}
