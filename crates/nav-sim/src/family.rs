//! The families of generated building layouts, by name: what the training maps, the layouts
//! (`layouts`, which draws them) and the benchmark suites refer to.

use std::fmt;

use serde::{Deserialize, Serialize};

/// A family of building layouts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LayoutFamily {
    /// Rooms off parallel corridors, doors of 2 m.
    Office,
    /// Long parallel racks with aisles and cross aisles.
    Warehouse,
    /// A serpentine of lanes: the goal is reached only by first driving away from it.
    DeadEnd,
    /// An open hall with pillars and furniture.
    Hall,
    /// A maze of corridors.
    Maze,
    /// Chambers joined by narrow passages.
    Narrow,
}

impl fmt::Display for LayoutFamily {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl LayoutFamily {
    /// Every family.
    pub const ALL: [Self; 6] = [
        Self::Office,
        Self::Warehouse,
        Self::DeadEnd,
        Self::Hall,
        Self::Maze,
        Self::Narrow,
    ];

    /// Its name in files and tables (`office`, `warehouse`, `dead_end`, `hall`, `maze`,
    /// `narrow`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Office => "office",
            Self::Warehouse => "warehouse",
            Self::DeadEnd => "dead_end",
            Self::Hall => "hall",
            Self::Maze => "maze",
            Self::Narrow => "narrow",
        }
    }
}
