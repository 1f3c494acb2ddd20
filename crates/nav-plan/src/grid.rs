//! The occupancy grid every other part of the simulator reads: walls, free space, and the
//! metric frame that maps cells to metres.

/// A 2-D occupancy grid in a metric frame.
///
/// Cell `(ix, iy)` covers `[origin.x + ix * resolution, origin.x + (ix + 1) * resolution)` in x
/// and the same in y, with row `iy = 0` at the bottom (the ROS map_server convention after the
/// image rows have been flipped). Everything outside the grid counts as occupied, so a robot or
/// a ray can never leave the map.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    width: usize,
    height: usize,
    resolution: f32,
    origin: [f32; 2],
    occupied: Vec<bool>,
}

/// Why a grid could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GridError {
    /// Width or height is zero.
    #[error("grid size {width} x {height} is empty")]
    Empty {
        /// Cells along x.
        width: usize,
        /// Cells along y.
        height: usize,
    },
    /// The resolution is not a positive finite number.
    #[error("grid resolution {0} m is not a positive finite number")]
    BadResolution(f32),
    /// `width * height` does not fit in memory's address range.
    #[error("grid size {width} x {height} has more cells than can be addressed")]
    TooManyCells {
        /// Cells along x.
        width: usize,
        /// Cells along y.
        height: usize,
    },
    /// The origin is not finite.
    #[error("grid origin ({0}, {1}) is not finite")]
    BadOrigin(f32, f32),
    /// The grid's far corner (origin plus size times resolution) is not a finite number.
    #[error(
        "grid of {width} x {height} cells of {resolution} m at ({}, {}) reaches beyond the largest number",
        origin[0], origin[1]
    )]
    BadExtent {
        /// Cells along x.
        width: usize,
        /// Cells along y.
        height: usize,
        /// Side of one cell in metres.
        resolution: f32,
        /// The bottom-left corner.
        origin: [f32; 2],
    },
    /// The cell vector does not have `width * height` entries.
    #[error("grid has {got} cells, expected {width} x {height}")]
    WrongCellCount {
        /// Cells along x.
        width: usize,
        /// Cells along y.
        height: usize,
        /// Cells given.
        got: usize,
    },
}

impl OccupancyGrid {
    /// An all-free grid of `width x height` cells of `resolution` metres, its bottom-left corner
    /// at `origin`.
    pub fn new_free(
        width: usize,
        height: usize,
        resolution: f32,
        origin: [f32; 2],
    ) -> Result<Self, GridError> {
        let cells = width
            .checked_mul(height)
            .ok_or(GridError::TooManyCells { width, height })?;
        Self::from_cells(width, height, resolution, origin, vec![false; cells])
    }

    /// A grid from row-major cells (`occupied[iy * width + ix]`, row 0 at the bottom).
    pub fn from_cells(
        width: usize,
        height: usize,
        resolution: f32,
        origin: [f32; 2],
        occupied: Vec<bool>,
    ) -> Result<Self, GridError> {
        if width == 0 || height == 0 {
            return Err(GridError::Empty { width, height });
        }
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(GridError::BadResolution(resolution));
        }
        if !(origin[0].is_finite() && origin[1].is_finite()) {
            return Err(GridError::BadOrigin(origin[0], origin[1]));
        }
        let far = [
            origin[0] + width as f32 * resolution,
            origin[1] + height as f32 * resolution,
        ];
        if !(far[0].is_finite() && far[1].is_finite()) {
            return Err(GridError::BadExtent {
                width,
                height,
                resolution,
                origin,
            });
        }
        if width.checked_mul(height) != Some(occupied.len()) {
            return Err(GridError::WrongCellCount {
                width,
                height,
                got: occupied.len(),
            });
        }
        Ok(Self {
            width,
            height,
            resolution,
            origin,
            occupied,
        })
    }

    /// Cells along x.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Cells along y.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Side of one cell in metres.
    pub fn resolution(&self) -> f32 {
        self.resolution
    }

    /// Metric position of the bottom-left corner of cell (0, 0).
    pub fn origin(&self) -> [f32; 2] {
        self.origin
    }

    /// Width and height of the whole grid in metres.
    pub fn extent(&self) -> [f32; 2] {
        [
            self.width as f32 * self.resolution,
            self.height as f32 * self.resolution,
        ]
    }

    /// Row-major occupancy (`[iy * width + ix]`, row 0 at the bottom).
    pub fn cells(&self) -> &[bool] {
        &self.occupied
    }

    /// Whether cell `(ix, iy)` is occupied; cells outside the grid are.
    #[inline]
    pub fn is_occupied(&self, ix: i64, iy: i64) -> bool {
        if ix < 0 || iy < 0 || ix >= self.width as i64 || iy >= self.height as i64 {
            return true;
        }
        self.occupied[iy as usize * self.width + ix as usize]
    }

    /// Marks cell `(ix, iy)` occupied or free; cells outside the grid are ignored.
    pub fn set_occupied(&mut self, ix: i64, iy: i64, occupied: bool) {
        if ix >= 0 && iy >= 0 && ix < self.width as i64 && iy < self.height as i64 {
            self.occupied[iy as usize * self.width + ix as usize] = occupied;
        }
    }

    /// The cell that contains the metric point `(x, y)` (may lie outside the grid).
    #[inline]
    pub fn cell_of(&self, x: f32, y: f32) -> (i64, i64) {
        (
            ((x - self.origin[0]) / self.resolution).floor() as i64,
            ((y - self.origin[1]) / self.resolution).floor() as i64,
        )
    }

    /// Metric centre of cell `(ix, iy)`.
    #[inline]
    pub fn cell_center(&self, ix: i64, iy: i64) -> [f32; 2] {
        [
            self.origin[0] + (ix as f32 + 0.5) * self.resolution,
            self.origin[1] + (iy as f32 + 0.5) * self.resolution,
        ]
    }

    /// Whether the metric point `(x, y)` lies in an occupied cell (or outside the grid).
    #[inline]
    pub fn occupied_at(&self, x: f32, y: f32) -> bool {
        let (ix, iy) = self.cell_of(x, y);
        self.is_occupied(ix, iy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outside_is_occupied_and_cells_map_to_metres() {
        let mut g = OccupancyGrid::new_free(4, 3, 0.5, [1.0, -1.0]).unwrap();
        assert!(!g.is_occupied(0, 0));
        assert!(g.is_occupied(-1, 0) && g.is_occupied(4, 0) && g.is_occupied(0, 3));
        g.set_occupied(2, 1, true);
        assert!(g.occupied_at(2.2, -0.3));
        assert_eq!(g.cell_of(2.2, -0.3), (2, 1));
        assert_eq!(g.cell_center(2, 1), [2.25, -0.25]);
        assert_eq!(g.extent(), [2.0, 1.5]);
    }

    #[test]
    fn bad_grids_are_errors() {
        assert!(OccupancyGrid::new_free(0, 3, 0.5, [0.0, 0.0]).is_err());
        assert!(OccupancyGrid::new_free(2, 3, -0.5, [0.0, 0.0]).is_err());
        assert!(OccupancyGrid::new_free(2, 3, 0.5, [f32::NAN, 0.0]).is_err());
        assert!(OccupancyGrid::from_cells(2, 3, 0.5, [0.0, 0.0], vec![false; 5]).is_err());
        // A finite resolution whose extent is not: refused before anything uses the extent.
        assert!(matches!(
            OccupancyGrid::new_free(4, 3, 1e38, [0.0, 0.0]),
            Err(GridError::BadExtent { .. })
        ));
        assert!(OccupancyGrid::new_free(4, 3, 1e37, [3.3e38, 0.0]).is_err());
        assert!(OccupancyGrid::new_free(4, 3, 1e37, [3.0e38, 0.0]).is_ok());
    }
}
