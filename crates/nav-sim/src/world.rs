//! A static world: one map with everything precomputed that its episodes share (the ray
//! caster's per-cell clearance and free runs, the rapier wall colliders, the pedestrians'
//! planner).

use crate::collision::StaticWalls;
use crate::grid::OccupancyGrid;
use crate::lidar::GridRayCaster;
use crate::planner::{CoarsePlanner, PlannerConfig};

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
    /// Precomputes everything for `grid`.
    pub fn new(grid: OccupancyGrid, planner: &PlannerConfig) -> Self {
        Self {
            caster: GridRayCaster::new(&grid),
            walls: StaticWalls::new(&grid),
            planner: CoarsePlanner::new(&grid, planner),
            grid,
        }
    }
}
