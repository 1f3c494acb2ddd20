//! Both metrics for a few beams of one scan at once, in each centre beam's own frame.
//!
//! Rotating the scan so that beam i points along x leaves ||sum (P_i - P_j)|| unchanged,
//! and there beam i + m sits at angle m * angle_increment. So only sin(m delta) and
//! 1 - cos(m delta) for m = 1..k are needed, never the beams' own angles.
//!
//! [`LANES`] centres are handled together, one neighbour offset at a time: the ranges at
//! that offset are gathered (the only scalar step) and then every arithmetic step runs
//! over fixed-size arrays of [`LANES`] numbers, which the compiler turns into SIMD code
//! without a scalar tail. Blocks whose windows neither wrap nor get cut (almost all of
//! them) take a path without the index checks of the ends.

use crate::fast_math::{log2, sqrt};
use crate::scan::ValidScan;
use crate::step_angles::OffsetAngles;
use crate::window::Topology;

/// How many centre beams are handled together: one SSE vector of `f32` (wider blocks
/// measured slower: their sums no longer fit in the registers).
pub(crate) const LANES: usize = 4;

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
    /// log2 |N_i|, the entropy's upper bound.
    bound: Lanes,
}

impl BlockSums {
    /// Accumulates the neighbourhoods of k = `half_width` beams around each lane's centre
    /// beam `beams`.
    #[inline(always)]
    pub(crate) fn accumulate(
        scan: &ValidScan<'_>,
        angles: &OffsetAngles,
        half_width: usize,
        beams: &[usize; LANES],
    ) -> Self {
        let len = scan.ranges.len();
        let interior = beams
            .iter()
            .all(|&beam| beam >= half_width && beam + half_width < len);
        match (interior, scan.window.topology()) {
            (true, _) => Self::accumulate_lanes::<false, false>(scan, angles, half_width, beams),
            (false, Topology::Closed) => {
                Self::accumulate_lanes::<false, true>(scan, angles, half_width, beams)
            }
            (false, Topology::Open) => {
                Self::accumulate_lanes::<true, false>(scan, angles, half_width, beams)
            }
        }
    }

    /// [`BlockSums::accumulate`] for exactly [`LANES`] centres; `CUT` says whether windows
    /// can be cut at the ends of the scan (an open scan), so that some neighbours are
    /// unused, and `WRAP` whether they can wrap around its ends (a closed one).
    #[inline(always)]
    fn accumulate_lanes<const CUT: bool, const WRAP: bool>(
        scan: &ValidScan<'_>,
        angles: &OffsetAngles,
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
            // Uncut windows hold all 2k + 1 beams; cut ones count theirs as they go.
            count: [if CUT {
                1.0
            } else {
                (2 * half_width + 1) as f32
            }; LANES],
            sum: centre,
            sum_rho_log2: [0.0; LANES],
            bound: [angles.full_window_log2; LANES],
        };
        for (sum, &rho) in sums.sum_rho_log2.iter_mut().zip(&centre) {
            *sum = rho * log2(rho);
        }
        for m in 1..=half_width {
            let (versine, sin) = angles.versine_sin(m);
            let offset = m as isize;
            for (offset, sin) in [(offset, sin), (-offset, -sin)] {
                let (raw, used) = gather::<CUT, WRAP>(scan, beams, offset);
                sums.add::<CUT>(&relative_lanes(scan, &raw), &used, versine, sin);
            }
        }
        if CUT {
            for (bound, &count) in sums.bound.iter_mut().zip(&sums.count) {
                *bound = log2(count);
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
            // between two nearly equal numbers when the angle is small (the shorter
            // |N_i| rho_i - S + sum rho_j (1 - cos) measured 5 % faster but loses digits
            // on flat walls).
            self.x[lane] += used * (self.centre[lane] - rho) + weighted * versine;
            self.y[lane] -= weighted * sin;
            if CUT {
                self.count[lane] += used;
            }
            self.sum[lane] += weighted;
            self.sum_rho_log2[lane] += weighted * log2(rho);
        }
    }

    /// Writes the variation rates v_i (Eq. 1) of the first `out.len()` lanes, each at most
    /// `f32::MAX`.
    #[inline(always)]
    pub(crate) fn write_variation_rates(&self, out: &mut [f32]) {
        // All lanes as whole vectors first (lanes past `out.len()` repeat a real centre).
        let mut rates = [0.0_f32; LANES];
        for (lane, rate) in rates.iter_mut().enumerate() {
            let norm = sqrt(self.x[lane] * self.x[lane] + self.y[lane] * self.y[lane]);
            *rate = (norm / (self.count[lane] * self.centre[lane])).min(f32::MAX);
        }
        for (out, &rate) in out.iter_mut().zip(&rates) {
            *out = rate;
        }
    }

    /// Writes the entropies h_i (Eq. 2-3) of the first `out.len()` lanes, each in
    /// [0, log2 |N_i|].
    ///
    /// With p_j = rho_j / S and S = sum rho_j, h = log2 S - (sum rho_j log2 rho_j) / S.
    #[inline(always)]
    pub(crate) fn write_entropies(&self, out: &mut [f32]) {
        let mut entropies = [0.0_f32; LANES];
        for (lane, entropy) in entropies.iter_mut().enumerate() {
            let sum = self.sum[lane];
            let h = log2(sum) - self.sum_rho_log2[lane] / sum;
            *entropy = h.max(0.0).min(self.bound[lane]);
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

/// The raw range `offset` beams from each lane's centre `beams` and whether it is in the
/// window (always, unless `CUT`); where the window is cut the centre's range stands in.
#[inline(always)]
fn gather<const CUT: bool, const WRAP: bool>(
    scan: &ValidScan<'_>,
    beams: &[usize; LANES],
    offset: isize,
) -> (Lanes, Lanes) {
    let len = scan.ranges.len();
    let mut index = [0_usize; LANES];
    let mut used = [1.0_f32; LANES];
    for ((index, used), &centre) in index.iter_mut().zip(&mut used).zip(beams) {
        let beam = centre.wrapping_add_signed(offset);
        *index = if CUT {
            let inside = beam < len;
            *used = if inside { 1.0 } else { 0.0 };
            if inside { beam } else { centre }
        } else if !WRAP || beam < len {
            beam
        } else if offset < 0 {
            beam.wrapping_add(len)
        } else {
            beam - len
        };
    }
    let mut raw = [0.0_f32; LANES];
    for (raw, &index) in raw.iter_mut().zip(&index) {
        *raw = scan.ranges[index];
    }
    (raw, used)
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
#[inline(always)]
pub(crate) fn for_each_block(
    scan: &ValidScan<'_>,
    half_width: usize,
    mut centres: impl Iterator<Item = usize>,
    mut visit: impl FnMut(core::ops::Range<usize>, &BlockSums),
) {
    let angles = OffsetAngles::new(scan.angle_increment, half_width);
    let mut first = 0;
    while let Some(beam) = centres.next() {
        // Lanes past the last centre repeat it.
        let mut block = [beam; LANES];
        let mut filled = 1;
        for (slot, beam) in block[1..].iter_mut().zip(&mut centres) {
            *slot = beam;
            filled += 1;
        }
        let last = block[filled - 1];
        block[filled..].fill(last);
        let sums = BlockSums::accumulate(scan, &angles, half_width, &block);
        visit(first..first + filled, &sums);
        first += filled;
    }
}
