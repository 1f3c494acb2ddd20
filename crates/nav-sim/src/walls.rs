//! The static walls of a grid as merged boxes, and the greedy merge that makes them.

use nav_plan::grid::OccupancyGrid;

/// An axis-aligned box of wall cells, in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallBox {
    /// Bottom-left corner.
    pub min: [f32; 2],
    /// Top-right corner.
    pub max: [f32; 2],
}

/// Covers the occupied cells of `grid` with few boxes: runs of wall cells along each row,
/// stacked upwards while the next row has the very same run. The boxes do not overlap.
pub fn merge_wall_boxes(grid: &OccupancyGrid) -> Vec<WallBox> {
    let (w, h) = (grid.width(), grid.height());
    let cells = grid.cells();
    // Open boxes by run: (x_start, x_end) -> first row.
    let mut open: std::collections::HashMap<(usize, usize), usize> = Default::default();
    let mut next: std::collections::HashMap<(usize, usize), usize> = Default::default();
    let mut cell_boxes = Vec::new();
    for iy in 0..=h {
        next.clear();
        if iy < h {
            let row = &cells[iy * w..(iy + 1) * w];
            let mut ix = 0;
            while ix < w {
                if !row[ix] {
                    ix += 1;
                    continue;
                }
                let start = ix;
                while ix < w && row[ix] {
                    ix += 1;
                }
                let first_row = open.remove(&(start, ix)).unwrap_or(iy);
                next.insert((start, ix), first_row);
            }
        }
        for ((x0, x1), y0) in open.drain() {
            cell_boxes.push((x0, y0, x1, iy));
        }
        std::mem::swap(&mut open, &mut next);
    }
    // Sorted so that the result does not depend on hash order.
    cell_boxes.sort_unstable();
    let r = grid.resolution();
    let o = grid.origin();
    cell_boxes
        .into_iter()
        .map(|(x0, y0, x1, y1)| WallBox {
            min: [o[0] + x0 as f32 * r, o[1] + y0 as f32 * r],
            max: [o[0] + x1 as f32 * r, o[1] + y1 as f32 * r],
        })
        .collect()
}
