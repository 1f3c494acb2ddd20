//! The 2-D LiDAR: a fast ray caster over the static occupancy grid, moving discs added
//! analytically, and Gaussian range noise.
//!
//! The static caster walks each ray through free regions it precomputed per cell: the
//! clearance disc (a lower bound of the distance to the nearest wall cell) and the run of
//! free cells along the ray's row or column (its faster axis). Each step moves the ray to the
//! farther of the two exits, so a ray crosses open space in a few long steps and slides along
//! a wall row by row, never cell by cell. Every step lands in free space or exactly on a cell
//! face, so the returned range is the distance to the first occupied cell, as a ray cast
//! against the cell boxes gives it (up to float rounding). Rays move in lockstep in two
//! batches of sixteen, one SIMD lane each: a step reads both batches' cells (the only
//! per-ray work) and then decides every ray's next position with branch-free vector
//! operations; a lane whose ray ended takes the next beam.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use wide::f32x16;

pub use nav_plan::scan::LaserScan;

use nav_plan::grid::OccupancyGrid;

/// The most beams a scan may have anywhere a user gives one (training configs, model cards,
/// scan files): beyond any 2-D LiDAR sold, and a bound on every buffer sized by the beams.
pub const MAX_BEAMS: usize = 8192;

/// LiDAR settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LidarConfig {
    /// Number of beams spread evenly over 360 degrees.
    pub beams: usize,
    /// Maximum range in metres (beams that hit nothing report it).
    pub range_max: f32,
    /// The noise standard deviation is drawn per episode from U[0, noise_sigma_max] metres.
    pub noise_sigma_max: f32,
}

impl Default for LidarConfig {
    fn default() -> Self {
        Self {
            beams: 512,
            range_max: 25.0,
            noise_sigma_max: 0.05,
        }
    }
}

/// A disc (pedestrian) the scan should see, in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    /// Centre in metres.
    pub center: [f32; 2],
    /// Radius in metres.
    pub radius: f32,
}

/// What the caster stores per cell of the padded grid, in cells and saturating at 255:
/// `[clearance + 1 (0 marks a wall cell), run +x, run -x, run +y, run -y]`. The clearance is a
/// lower bound of the distance from any point of the cell to the nearest wall cell; the run
/// in a direction counts the free cells from this one (included) to the next wall cell.
type CellInfo = [u8; 5];

/// Byte of [`CellInfo`] that holds the clearance.
const CLEARANCE: usize = 0;

/// Ray caster over a static occupancy grid (see the module docs).
#[derive(Debug, Clone)]
pub struct GridRayCaster {
    /// Padded width: one wall cell is added on every side.
    width: usize,
    /// Padded height.
    height: usize,
    /// Per padded cell, row-major from the bottom row.
    cells: Vec<CellInfo>,
    /// Metric position of the padded grid's corner.
    origin: [f32; 2],
    resolution: f32,
}

/// Rays per batch of [`GridRayCaster::scan_into`]: each step advances all of them at once,
/// with one vector operation per quantity and no branch on a single ray, so the processor
/// neither waits on one ray's memory access nor mispredicts its path (measured: 16 lanes
/// beat 8 by 1.3x on both benchmark maps, and 8 beat 4; two batches of 16 per step beat one
/// by 1.1x, three did not beat two).
const LANES: usize = 16;

/// One number per ray in flight.
type Lanes = [f32; LANES];

/// Marks a lane without a ray; such a lane sits on the padded grid's corner (a wall cell).
const IDLE: usize = usize::MAX;

/// A saturated run: the run bytes count free cells up to this many, so a run this long may
/// go on.
const RUN_MAX: f32x16 = f32x16::new([255.0; LANES]);

/// A lane of a SIMD mask that is set: all 32 bits one.
const MASK_SET: f32 = f32::from_bits(u32::MAX);

impl GridRayCaster {
    /// Precomputes the clearance field and the free runs of `grid` (linear in the number of
    /// cells).
    pub fn new(grid: &OccupancyGrid) -> Self {
        let (w, h) = (grid.width() + 2, grid.height() + 2);
        let mut wall = vec![true; w * h];
        for iy in 0..grid.height() {
            let src = &grid.cells()[iy * grid.width()..(iy + 1) * grid.width()];
            wall[(iy + 1) * w + 1..(iy + 1) * w + 1 + grid.width()].copy_from_slice(src);
        }
        let squared = squared_distance_transform(&wall, w, h);
        let mut cells: Vec<CellInfo> = squared
            .iter()
            .zip(&wall)
            .map(|(&d2, &is_wall)| {
                let clearance = if is_wall {
                    0
                } else {
                    // Saturating float-to-int casts: 1 + floor(clamp(d - sqrt 2, 0, 254)).
                    1 + (d2.sqrt() - std::f64::consts::SQRT_2).clamp(0.0, 254.0) as u8
                };
                [clearance, 0, 0, 0, 0]
            })
            .collect();
        count_runs(&mut cells, &wall, w, h);
        let r = grid.resolution();
        Self {
            width: w,
            height: h,
            cells,
            origin: [grid.origin()[0] - r, grid.origin()[1] - r],
            resolution: r,
        }
    }

    /// Side of one cell in metres.
    pub fn resolution(&self) -> f32 {
        self.resolution
    }

    /// `from` in padded cell units, if it lies inside the padded grid.
    #[inline]
    fn to_cells(&self, from: [f32; 2]) -> Option<[f32; 2]> {
        let inv = 1.0 / self.resolution;
        let x = (from[0] - self.origin[0]) * inv;
        let y = (from[1] - self.origin[1]) * inv;
        let inside = x >= 0.0 && y >= 0.0 && x < self.width as f32 && y < self.height as f32;
        inside.then_some([x, y])
    }

    /// Casts one ray from `from` along the unit vector `dir`; returns the distance to the first
    /// wall, or `max_range` if there is none that close. A start inside a wall gives 0.
    pub fn cast(&self, from: [f32; 2], dir: [f32; 2], max_range: f32) -> f32 {
        let mut range = [0.0];
        self.cast_rays(from, &[dir], max_range, &mut range);
        range[0]
    }

    /// Fills `ranges` with the static scan of a sensor at `pose` (x, y, heading): beam `i` at
    /// `heading + angle_min + i * 2 pi / ranges.len()`. `dirs` holds the beam directions in
    /// the sensor frame (see [`beam_directions`]).
    pub fn scan_into(&self, pose: [f32; 3], dirs: &[[f32; 2]], max_range: f32, ranges: &mut [f32]) {
        let (s, c) = pose[2].sin_cos();
        let beams = ranges.len().min(dirs.len());
        let mut world = [[0.0_f32; 2]; 1024];
        if beams > world.len() {
            // More beams than the stack buffer holds: cast them in chunks.
            for (dirs, ranges) in dirs.chunks(world.len()).zip(ranges.chunks_mut(world.len())) {
                self.scan_into(pose, dirs, max_range, ranges);
            }
            return;
        }
        for (world, d) in world.iter_mut().zip(&dirs[..beams]) {
            *world = [c * d[0] - s * d[1], s * d[0] + c * d[1]];
        }
        self.cast_rays(
            [pose[0], pose[1]],
            &world[..beams],
            max_range,
            &mut ranges[..beams],
        );
    }

    /// Casts rays from `from` along the unit vectors `dirs` (world frame) into `ranges`.
    fn cast_rays(&self, from: [f32; 2], dirs: &[[f32; 2]], max_range: f32, ranges: &mut [f32]) {
        let Some(start) = self.to_cells(from) else {
            ranges.fill(0.0);
            return;
        };
        let max_t = max_range / self.resolution;
        // Every ray's first disc step is the same: the clearance of the sensor's own cell.
        // Taking it at launch saves a step per ray, and changes no range: a ray's range is
        // set by the cell face it ends on, not by the free space it crossed to get there.
        let origin = (start[1] as usize) * self.width + start[0] as usize;
        let first_step = match self.cells.get(origin).map(|cell| cell[CLEARANCE]) {
            None | Some(0) => {
                ranges.fill(0.0);
                return;
            }
            Some(clearance) => f32::from(clearance - 1),
        };
        let mut batches = [RayBatch::idle(); 2];
        let mut next = 0;
        for batch in &mut batches {
            for lane in 0..LANES.min(dirs.len() - next) {
                batch.launch(lane, next, start, dirs[next], first_step);
                next += 1;
            }
        }
        let mut live = next;
        while live > 0 {
            let results = self.step(&mut batches, max_t);
            for (batch, (mut ended, end_t)) in batches.iter_mut().zip(results) {
                while ended != 0 {
                    let lane = ended.trailing_zeros() as usize;
                    ended &= ended - 1;
                    ranges[batch.beam[lane]] = end_t[lane] * self.resolution;
                    if next < dirs.len() {
                        batch.launch(lane, next, start, dirs[next], first_step);
                        next += 1;
                    } else {
                        batch.park(lane);
                        live -= 1;
                    }
                }
            }
        }
    }

    /// One step of every ray of two batches (see [`GridRayCaster::advance`]).
    #[inline(always)]
    fn step(&self, [first, second]: &mut [RayBatch; 2], max_t: f32) -> [(u32, Lanes); 2] {
        // Both batches' cells first, then both advances, written out (a loop over the
        // batches measured slower), so that one batch's reads overlap the other's arithmetic.
        let first_cells = self.read_cells(first);
        let second_cells = self.read_cells(second);
        [
            Self::advance(first, first_cells, max_t),
            Self::advance(second, second_cells, max_t),
        ]
    }

    /// The clearance and the run of each lane's current cell (outside the grid reads as a
    /// wall): the only per-ray part of a step.
    #[inline(always)]
    fn read_cells(&self, batch: &RayBatch) -> (f32x16, f32x16) {
        let load = f32x16::new;
        let (major, minor) = (load(batch.major), load(batch.minor));
        // Cell coordinates are whole, non-negative and far below 2^31, so the plain vector
        // truncation is exact.
        let x_major = load(batch.x_major);
        let x = x_major.select(major, minor).fast_trunc_int().to_array();
        let y = x_major.select(minor, major).fast_trunc_int().to_array();
        let (mut clearance, mut run) = ([0.0_f32; LANES], [0.0_f32; LANES]);
        for lane in 0..LANES {
            let index = (y[lane] as usize)
                .wrapping_mul(self.width)
                .wrapping_add(x[lane] as usize);
            if let Some(cell) = self.cells.get(index) {
                clearance[lane] = f32::from(cell[CLEARANCE]);
                run[lane] = f32::from(cell[batch.run_byte[lane]]);
            }
        }
        (load(clearance), load(run))
    }

    /// The rest of a step of `batch`, given each lane's cell from
    /// [`GridRayCaster::read_cells`]: a bit mask of the lanes whose ray ended at a wall or
    /// at `max_t`, and each such ray's range in cells. A ray that goes on moves to the end
    /// of the free region it can see from its cell: the clearance disc, or the run of free
    /// cells in its row (column) up to where it leaves that row. Idle lanes never end.
    #[inline(always)]
    fn advance(
        batch: &mut RayBatch,
        (clearance, run): (f32x16, f32x16),
        max_t: f32,
    ) -> (u32, Lanes) {
        let load = f32x16::new;
        let (t_before, major, minor) = (load(batch.t), load(batch.major), load(batch.minor));
        let (sign_major, one, max_t) = (load(batch.sign_major), f32x16::ONE, f32x16::splat(max_t));
        let wall = clearance.simd_eq(f32x16::ZERO);
        let free = clearance - one;
        // When the ray reaches the end of the run, and when it leaves the row.
        let t_run = (major + sign_major * run + load(batch.run_offset)) * load(batch.inv_major);
        let t_row = (minor + load(batch.row_offset)) * load(batch.inv_minor);
        let t_face = t_row.simd_lt(t_run).select(t_row, t_run);
        let t_free = t_before + free;
        // A disc step moves at least one cell, so rays always make progress; the face steps
        // set the next cell exactly rather than from a rounded position.
        let by_disc = free.simd_ge(one) & t_free.simd_gt(t_face);
        let by_row = by_disc.select(f32x16::ZERO, t_row.simd_le(t_run));
        let t_on = t_face.simd_gt(t_before).select(t_face, t_before);
        let t = by_disc.select(t_free, t_on);
        let far = wall.select(f32x16::ZERO, t.simd_ge(max_t));
        let major_at = floor_cell(load(batch.origin_major) + t * load(batch.dir_major));
        let minor_at = floor_cell(load(batch.origin_minor) + t * load(batch.dir_minor));
        let past_run = major + sign_major * run;
        let next_row = minor + load(batch.step_minor);
        let moved_major = (by_disc | by_row).select(major_at, past_run);
        let moved_minor = by_disc.select(minor_at, by_row.select(next_row, minor));
        batch.major = wall.select(major, moved_major).to_array();
        batch.minor = wall.select(minor, moved_minor).to_array();
        batch.t = wall.select(t_before, t).to_array();
        // A run step lands on the wall cell that ends the run (unless the run saturated), so
        // such a ray ends now instead of one step later when it reads that cell.
        let into_wall = (by_disc | by_row | wall).select(f32x16::ZERO, run.simd_lt(RUN_MAX));
        let ended = (wall | far | into_wall) & load(batch.active);
        let at_wall = t_before.simd_lt(max_t).select(t_before, max_t);
        let end_t = wall.select(at_wall, far.select(max_t, t));
        (ended.to_bitmask(), end_t.to_array())
    }
}

/// floor(x) for 0 <= x < 2^23 (a cell coordinate), in float operations only: adding and
/// removing 2^23 rounds to the nearest whole number, and a result above `x` is one too
/// high.
#[inline(always)]
fn floor_cell(x: f32x16) -> f32x16 {
    let two_23 = f32x16::splat(8_388_608.0);
    let nearest = (x + two_23) - two_23;
    nearest.simd_gt(x).select(nearest - f32x16::ONE, nearest)
}

/// The rays in flight, one per lane, each in a frame whose major axis is the one the ray
/// moves along faster (so that its inverse speed there is at most sqrt 2). Positions are in
/// padded cells; cell coordinates are whole numbers kept as `f32`.
#[derive(Debug, Clone, Copy)]
struct RayBatch {
    /// Beam index, for writing the result, or [`IDLE`].
    beam: [usize; LANES],
    /// Distance travelled so far (cells).
    t: Lanes,
    /// Current cell along the major and the minor axis.
    major: Lanes,
    minor: Lanes,
    /// All bits set where the ray is in flight, zero in an idle lane (a SIMD mask).
    active: Lanes,
    /// All bits set where the major axis is x, zero where it is y (a SIMD mask).
    x_major: Lanes,
    /// Start point.
    origin_major: Lanes,
    origin_minor: Lanes,
    /// Unit direction.
    dir_major: Lanes,
    dir_minor: Lanes,
    /// Inverse direction (infinite for a zero minor component).
    inv_major: Lanes,
    inv_minor: Lanes,
    /// The run of `n` cells from cell `i` ends at the face `i + sign_major * n + run_offset +
    /// origin_major` (`sign_major` is +1 or -1).
    run_offset: Lanes,
    sign_major: Lanes,
    /// The face ahead of cell `j` along the minor axis lies at `j + row_offset + origin_minor`.
    row_offset: Lanes,
    /// +1 or -1: the next row along the minor axis.
    step_minor: Lanes,
    /// Byte of [`CellInfo`] with the run along the ray's major direction.
    run_byte: [usize; LANES],
}

impl RayBatch {
    /// A batch with every lane idle.
    fn idle() -> Self {
        Self {
            beam: [IDLE; LANES],
            t: [0.0; LANES],
            major: [0.0; LANES],
            minor: [0.0; LANES],
            active: [0.0; LANES],
            x_major: [0.0; LANES],
            origin_major: [0.0; LANES],
            origin_minor: [0.0; LANES],
            dir_major: [0.0; LANES],
            dir_minor: [0.0; LANES],
            inv_major: [0.0; LANES],
            inv_minor: [0.0; LANES],
            run_offset: [0.0; LANES],
            sign_major: [0.0; LANES],
            row_offset: [0.0; LANES],
            step_minor: [0.0; LANES],
            run_byte: [CLEARANCE; LANES],
        }
    }

    /// Starts beam `beam` in `lane`: a ray from `start` (padded cells, inside the grid) along
    /// the unit vector `dir`, `first_step` cells along it already (free space all around the
    /// start, at most the start cell's clearance).
    #[inline(always)]
    fn launch(
        &mut self,
        lane: usize,
        beam: usize,
        start: [f32; 2],
        dir: [f32; 2],
        first_step: f32,
    ) {
        let x_major = dir[0].abs() >= dir[1].abs();
        let (a, b) = if x_major { (0, 1) } else { (1, 0) };
        let (dm, dn) = (dir[a], dir[b]);
        let forward = dm > 0.0;
        let up = dn >= 0.0;
        self.beam[lane] = beam;
        self.t[lane] = first_step;
        self.major[lane] = ((start[a] + first_step * dm) as usize) as f32;
        self.minor[lane] = ((start[b] + first_step * dn) as usize) as f32;
        self.active[lane] = MASK_SET;
        self.x_major[lane] = if x_major { MASK_SET } else { 0.0 };
        self.origin_major[lane] = start[a];
        self.origin_minor[lane] = start[b];
        self.dir_major[lane] = dm;
        self.dir_minor[lane] = dn;
        self.inv_major[lane] = if dm == 0.0 { f32::INFINITY } else { 1.0 / dm };
        self.inv_minor[lane] = if dn == 0.0 { f32::INFINITY } else { 1.0 / dn };
        // Forward, the run of n cells from i ends at i + n; backward at i + 1 - n.
        self.run_offset[lane] = if forward { 0.0 } else { 1.0 } - start[a];
        self.sign_major[lane] = if forward { 1.0 } else { -1.0 };
        self.row_offset[lane] = if up { 1.0 } else { 0.0 } - start[b];
        self.step_minor[lane] = if up { 1.0 } else { -1.0 };
        self.run_byte[lane] = 1 + 2 * usize::from(!x_major) + usize::from(!forward);
    }

    /// Makes `lane` idle: it sits on cell 0, a wall of the padding, and never moves.
    fn park(&mut self, lane: usize) {
        self.beam[lane] = IDLE;
        self.active[lane] = 0.0;
        self.major[lane] = 0.0;
        self.minor[lane] = 0.0;
        self.t[lane] = 0.0;
    }
}

/// Fills the run bytes of `cells`: free cells from each cell (included) to the next wall,
/// in +x, -x, +y and -y, saturating at 255. Every sweep walks the rows in memory order (the
/// column runs are carried in one array per row), so this is four streaming passes.
fn count_runs(cells: &mut [CellInfo], wall: &[bool], w: usize, h: usize) {
    let step = |run: u8, is_wall: bool| if is_wall { 0 } else { run.saturating_add(1) };
    for y in 0..h {
        let row = y * w..(y + 1) * w;
        let (mut ahead, mut behind) = (0u8, 0u8);
        for i in row.clone().rev() {
            ahead = step(ahead, wall[i]);
            cells[i][1] = ahead;
        }
        for i in row {
            behind = step(behind, wall[i]);
            cells[i][2] = behind;
        }
    }
    let mut column = vec![0u8; w];
    for y in (0..h).rev() {
        for (x, run) in column.iter_mut().enumerate() {
            *run = step(*run, wall[y * w + x]);
            cells[y * w + x][3] = *run;
        }
    }
    column.fill(0);
    for y in 0..h {
        for (x, run) in column.iter_mut().enumerate() {
            *run = step(*run, wall[y * w + x]);
            cells[y * w + x][4] = *run;
        }
    }
}

/// Unit direction vectors of `beams` beams over 360 degrees starting at `-pi`, in the sensor
/// frame.
pub fn beam_directions(beams: usize) -> Vec<[f32; 2]> {
    let scan = LaserScan::empty(beams, 0.0);
    (0..beams)
        .map(|i| {
            // Angles in f64 so that the table is exact to f32 precision.
            let a = f64::from(scan.angle_min) + i as f64 * std::f64::consts::TAU / beams as f64;
            [a.cos() as f32, a.sin() as f32]
        })
        .collect()
}

/// Shortens the beams of `ranges` that hit one of `discs` before anything else. Only the beams
/// inside each disc's angular interval are tested. A sensor inside a disc sees 0 everywhere.
pub fn add_discs(pose: [f32; 3], angle_min: f32, discs: &[Disc], ranges: &mut [f32]) {
    let n = ranges.len();
    if n == 0 {
        return;
    }
    let inc = std::f32::consts::TAU / n as f32;
    for disc in discs {
        let cx = disc.center[0] - pose[0];
        let cy = disc.center[1] - pose[1];
        let d2 = cx * cx + cy * cy;
        let r2 = disc.radius * disc.radius;
        if d2 <= r2 {
            ranges.fill(0.0);
            return;
        }
        let d = d2.sqrt();
        let half = (disc.radius / d).asin();
        let bearing = cy.atan2(cx) - pose[2] - angle_min;
        let first = ((bearing - half) / inc).ceil() as i64;
        let last = ((bearing + half) / inc).floor() as i64;
        for k in first..=last {
            let i = k.rem_euclid(n as i64) as usize;
            let a = pose[2] + angle_min + k as f32 * inc;
            let (s, c) = a.sin_cos();
            let along = c * cx + s * cy;
            let across2 = d2 - along * along;
            if across2 <= r2 && along > 0.0 {
                let t = along - (r2 - across2).sqrt();
                if t < ranges[i] {
                    ranges[i] = t.max(0.0);
                }
            }
        }
    }
}

/// Adds Gaussian noise of standard deviation `sigma` to the beams that hit something
/// (shorter than `range_max`), keeping every range in `[0, range_max]`.
pub fn add_noise<R: Rng + ?Sized>(ranges: &mut [f32], sigma: f32, range_max: f32, rng: &mut R) {
    if sigma <= 0.0 {
        return;
    }
    for r in ranges.iter_mut().filter(|r| **r < range_max) {
        let n: f32 = StandardNormal.sample(rng);
        *r = (*r + sigma * n).clamp(0.0, range_max);
    }
}

/// Squared Euclidean distance (in cells) from every cell to the nearest `site` cell
/// (Felzenszwalb and Huttenlocher's lower-envelope transform along rows, after exact
/// per-column distances from two sweeps over the rows).
fn squared_distance_transform(site: &[bool], w: usize, h: usize) -> Vec<f64> {
    // Farther than any distance in the grid, and exact in f64 when squared.
    let far = (w + h) as f64;
    let mut column = vec![far; w * h];
    for y in 0..h {
        for x in 0..w {
            let below = if y > 0 {
                column[(y - 1) * w + x] + 1.0
            } else {
                far
            };
            column[y * w + x] = if site[y * w + x] { 0.0 } else { below.min(far) };
        }
    }
    for y in (0..h.saturating_sub(1)).rev() {
        for x in 0..w {
            let above = column[(y + 1) * w + x] + 1.0;
            let here = &mut column[y * w + x];
            *here = here.min(above);
        }
    }
    let mut out: Vec<f64> = column.iter().map(|d| d * d).collect();
    let mut f = vec![0.0f64; w];
    let mut d = vec![0.0f64; w];
    let mut v = vec![0usize; w];
    let mut z = vec![0.0f64; w + 1];
    for y in 0..h {
        f.copy_from_slice(&out[y * w..(y + 1) * w]);
        transform_1d(&f, &mut d, &mut v, &mut z);
        out[y * w..(y + 1) * w].copy_from_slice(&d);
    }
    out
}

/// One-dimensional squared distance transform of the sampled function `f` into `d`.
fn transform_1d(f: &[f64], d: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    let mut k = 0usize;
    v[0] = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    let parabola = |q: usize, p: usize| -> f64 {
        let (qf, pf) = (q as f64, p as f64);
        ((f[q] + qf * qf) - (f[p] + pf * pf)) / (2.0 * qf - 2.0 * pf)
    };
    for q in 1..n {
        let mut s = parabola(q, v[k]);
        while s <= z[k] {
            k -= 1;
            s = parabola(q, v[k]);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    k = 0;
    for (q, dq) in d.iter_mut().enumerate().take(n) {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let diff = q as f64 - v[k] as f64;
        *dq = diff * diff + f[v[k]];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Distance along `dir` from `from` to the first occupied cell box of `grid`, by an f64
    /// cell-by-cell walk (Amanatides and Woo), or `max_range`.
    fn reference_cast(grid: &OccupancyGrid, from: [f32; 2], dir: [f32; 2], max_range: f32) -> f32 {
        let r = f64::from(grid.resolution());
        let x = (f64::from(from[0]) - f64::from(grid.origin()[0])) / r;
        let y = (f64::from(from[1]) - f64::from(grid.origin()[1])) / r;
        let (dx, dy) = (f64::from(dir[0]), f64::from(dir[1]));
        let (mut ix, mut iy) = (x.floor() as i64, y.floor() as i64);
        let step = |d: f64| if d > 0.0 { 1 } else { -1 };
        let first = |p: f64, i: i64, d: f64| {
            if d > 0.0 {
                (i as f64 + 1.0 - p) / d
            } else if d < 0.0 {
                (i as f64 - p) / d
            } else {
                f64::INFINITY
            }
        };
        let (mut tx, mut ty) = (first(x, ix, dx), first(y, iy, dy));
        let (delta_x, delta_y) = (1.0 / dx.abs(), 1.0 / dy.abs());
        let mut t = 0.0;
        let max_t = f64::from(max_range) / r;
        while t < max_t {
            if grid.is_occupied(ix, iy) {
                return (t * r) as f32;
            }
            if tx < ty {
                t = tx;
                tx += delta_x;
                ix += step(dx);
            } else {
                t = ty;
                ty += delta_y;
                iy += step(dy);
            }
        }
        max_range
    }

    #[test]
    fn scans_match_a_cell_by_cell_walk_on_random_maps() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (w, h) = (90, 70);
        let mut grid = OccupancyGrid::new_free(w, h, 0.05, [-1.0, 2.0]).unwrap();
        // Scattered cells and thin lines, including diagonal one-cell walls.
        for _ in 0..300 {
            grid.set_occupied(
                rng.random_range(0..w as i64),
                rng.random_range(0..h as i64),
                true,
            );
        }
        for i in 0..40 {
            grid.set_occupied(20 + i, 10 + i, true);
            grid.set_occupied(60, 5 + i, true);
            grid.set_occupied(5 + i, 55, true);
        }
        let caster = GridRayCaster::new(&grid);
        let dirs = beam_directions(512);
        let mut ranges = vec![0.0; 512];
        let (mut rays, mut off) = (0, 0);
        for _ in 0..40 {
            let pose = [
                rng.random_range(-1.0..3.5f32),
                rng.random_range(2.0..5.5f32),
                rng.random_range(-3.2..3.2f32),
            ];
            let max_range = rng.random_range(0.5..8.0f32);
            caster.scan_into(pose, &dirs, max_range, &mut ranges);
            for (d, &got) in dirs.iter().zip(&ranges) {
                let (s, c) = pose[2].sin_cos();
                let dir = [c * d[0] - s * d[1], s * d[0] + c * d[1]];
                let expect = reference_cast(&grid, [pose[0], pose[1]], dir, max_range);
                assert_eq!(got, caster.cast([pose[0], pose[1]], dir, max_range));
                rays += 1;
                // Exact to float rounding; a ray that grazes a cell corner may differ.
                if (got - expect).abs() > 1e-4 {
                    off += 1;
                }
            }
        }
        assert!(
            off * 1000 <= rays,
            "{off} of {rays} rays differ from the reference"
        );
    }

    #[test]
    fn scans_of_any_beam_count_match_single_casts() {
        // Fewer beams than one batch, a batch and one more, both batches partly filled, and
        // more beams than one chunk of rays: each beam's range is the one a single cast of
        // that beam gives, from a sensor in a wall (all zero) and in free space.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut grid = OccupancyGrid::new_free(60, 50, 0.1, [0.0, 0.0]).unwrap();
        for _ in 0..150 {
            grid.set_occupied(rng.random_range(0..60), rng.random_range(0..50), true);
        }
        let pose = [3.05, 2.45, 0.3];
        grid.set_occupied(30, 24, true);
        let in_wall = GridRayCaster::new(&grid);
        grid.set_occupied(30, 24, false);
        let in_free_space = GridRayCaster::new(&grid);
        for caster in [&in_wall, &in_free_space] {
            for beams in [1, 5, 16, 17, 33, 100, 1500] {
                let dirs = beam_directions(beams);
                let mut ranges = vec![-1.0; beams];
                caster.scan_into(pose, &dirs, 4.0, &mut ranges);
                let (s, c) = pose[2].sin_cos();
                for (beam, (d, &got)) in dirs.iter().zip(&ranges).enumerate() {
                    let dir = [c * d[0] - s * d[1], s * d[0] + c * d[1]];
                    let single = caster.cast([pose[0], pose[1]], dir, 4.0);
                    assert_eq!(got, single, "beam {beam} of {beams}");
                }
                let zeros = ranges.iter().filter(|&&r| r == 0.0).count();
                if std::ptr::eq(caster, &in_wall) {
                    assert_eq!(zeros, beams, "{beams} beams from inside a wall");
                } else {
                    assert_eq!(zeros, 0, "{beams} beams from free space");
                }
            }
        }
    }

    #[test]
    fn axis_aligned_rays_on_cell_faces_end_at_the_wall() {
        let mut grid = OccupancyGrid::new_free(20, 20, 1.0, [0.0, 0.0]).unwrap();
        for i in 0..20 {
            grid.set_occupied(15, i, true);
            grid.set_occupied(i, 2, true);
        }
        let caster = GridRayCaster::new(&grid);
        // Along a cell face (y = 5 exactly), with a zero and a negative-zero minor component.
        assert_eq!(caster.cast([1.0, 5.0], [1.0, 0.0], 50.0), 14.0);
        assert_eq!(caster.cast([1.0, 5.0], [1.0, -0.0], 50.0), 14.0);
        assert_eq!(caster.cast([4.5, 10.0], [0.0, -1.0], 50.0), 7.0);
        assert_eq!(caster.cast([14.5, 10.0], [-1.0, 0.0], 50.0), 14.5);
    }
}
