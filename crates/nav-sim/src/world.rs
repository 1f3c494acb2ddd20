//! A static world: one map with everything precomputed that its episodes share (the ray
//! caster's per-cell clearance and free runs, the rapier wall colliders, the pedestrians'
//! planner).

use crate::collision::StaticWalls;
use crate::lidar::GridRayCaster;
use nav_plan::grid::OccupancyGrid;
use nav_plan::planner::{CoarsePlanner, PlannerConfig, PlannerError};
use nav_plan::route::RouteMap;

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

/// A simulator map as a route follower uses it: the pedestrians' planner.
impl RouteMap for StaticWorld {
    fn line_free(&self, from: [f32; 2], to: [f32; 2]) -> bool {
        self.planner.line_free(from, to)
    }

    fn plan(&self, from: [f32; 2], to: [f32; 2]) -> Option<Vec<[f32; 2]>> {
        self.planner.plan(from, to)
    }
}
