//! Which beams form the neighbourhood N_i of a beam: wrapped on a full turn, cut at the
//! ends of a partial field of view.

/// How the ends of a beam (or point) sequence are treated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Topology {
    /// The sequence is a closed ring (a full 360 degree scan): neighbourhoods wrap from the
    /// last beam to the first.
    Closed,
    /// The sequence has two ends (a partial field of view): neighbourhoods are cut at the
    /// ends, so |N_i| counts only the beams that exist.
    Open,
}

/// The neighbourhoods of one sequence of `len` beams.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Window {
    len: usize,
    topology: Topology,
}

impl Window {
    /// Neighbourhoods over `len` beams; `len` must be at least the neighbourhood size.
    pub(crate) const fn new(len: usize, topology: Topology) -> Self {
        Self { len, topology }
    }

    /// Whether the sequence is a closed ring or has two ends.
    pub(crate) const fn topology(self) -> Topology {
        self.topology
    }

    /// The beam `offset` places from `centre` (counter-clockwise for positive offsets), or
    /// `None` where an open sequence ends. `|offset|` must be at most `len`.
    #[inline(always)]
    pub(crate) fn neighbour(self, centre: usize, offset: isize) -> Option<usize> {
        let step = offset.unsigned_abs();
        match (self.topology, offset >= 0) {
            (Topology::Closed, true) => {
                let beam = centre + step;
                Some(if beam >= self.len {
                    beam - self.len
                } else {
                    beam
                })
            }
            (Topology::Closed, false) => Some(if centre >= step {
                centre - step
            } else {
                centre + self.len - step
            }),
            (Topology::Open, true) => Some(centre + step).filter(|&beam| beam < self.len),
            (Topology::Open, false) => centre.checked_sub(step),
        }
    }

    /// The neighbours of `centre` in N_i, at offsets +1, -1, +2, -2, .. up to
    /// +-`half_width`, without those an open sequence lacks; `half_width` must be at most
    /// `len`.
    pub(crate) fn neighbours(
        self,
        centre: usize,
        half_width: usize,
    ) -> impl Iterator<Item = usize> {
        (1..=half_width as isize)
            .flat_map(|step| [step, -step])
            .filter_map(move |offset| self.neighbour(centre, offset))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_windows_wrap_around() {
        let window = Window::new(10, Topology::Closed);
        assert_eq!(window.neighbour(0, -1), Some(9));
        assert_eq!(window.neighbour(0, -3), Some(7));
        assert_eq!(window.neighbour(9, 1), Some(0));
        assert_eq!(window.neighbour(8, 3), Some(1));
        assert_eq!(window.neighbour(5, 0), Some(5));
    }

    #[test]
    fn open_windows_are_cut_at_the_ends() {
        let window = Window::new(10, Topology::Open);
        assert_eq!(window.neighbour(0, -1), None);
        assert_eq!(window.neighbour(2, -3), None);
        assert_eq!(window.neighbour(3, -3), Some(0));
        assert_eq!(window.neighbour(9, 1), None);
        assert_eq!(window.neighbour(6, 3), Some(9));
    }

    #[test]
    fn neighbours_come_in_pairs_and_skip_missing_beams() {
        let closed = Window::new(10, Topology::Closed);
        assert!(closed.neighbours(0, 2).eq([1, 9, 2, 8]));
        let open = Window::new(10, Topology::Open);
        assert!(open.neighbours(0, 2).eq([1, 2]));
        assert!(open.neighbours(5, 0).eq([]));
    }
}
