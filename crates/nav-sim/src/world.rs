//! A static world: one map with everything precomputed that its episodes share (the ray
//! caster's per-cell clearance and free runs, the rapier wall colliders, the pedestrians'
//! planner).

use crate::collision::StaticWalls;
use crate::grid::OccupancyGrid;
use crate::lidar::GridRayCaster;
use crate::planner::{CoarsePlanner, PlannerConfig, PlannerError};

/// One map, ready for episodes.
#[derive(Debug)]
pub struct StaticWorld {
    /// The occupancy grid.
    pub grid: OccupancyGrid,
    /// The LiDAR's ray caster for the walls.
    pub caster: GridRayCaster,
    /// The walls as rapier colliders, for crash tests.
    pub walls: StaticWalls,
    /// The pedestrians' (and the validation's) planner.
    pub planner: CoarsePlanner,
}

impl StaticWorld {
    /// Precomputes everything for `grid`; a planner config that cannot be used is replaced
    /// as [`CoarsePlanner::new`] says.
    pub fn new(grid: OccupancyGrid, planner: &PlannerConfig) -> Self {
        let planner = CoarsePlanner::new(&grid, planner);
        Self::with_planner(grid, planner)
    }

    /// Precomputes everything for `grid`, or says why its planner cannot be built (a bad
    /// config, or a map too large in planner cells); the planner is checked first, so a
    /// refused map costs no other precomputation.
    pub fn try_new(grid: OccupancyGrid, planner: &PlannerConfig) -> Result<Self, PlannerError> {
        let planner = CoarsePlanner::try_new(&grid, planner)?;
        Ok(Self::with_planner(grid, planner))
    }

    fn with_planner(grid: OccupancyGrid, planner: CoarsePlanner) -> Self {
        Self {
            caster: GridRayCaster::new(&grid),
            walls: StaticWalls::new(&grid),
            planner,
            grid,
        }
    }
}
