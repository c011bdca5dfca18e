//! The bodies already placed, for drawing a group's vehicles clear of each other: a uniform
//! grid of cells at least one largest diameter wide, each holding a linked list of the discs
//! whose centre falls in it, so a test looks at 3 × 3 cells.

use glam::DVec2;
use swarm_core::{Boundary, WorldBounds};

/// The end of a cell's list.
const NONE: u32 = u32::MAX;

/// Discs placed so far, by cell.
pub(crate) struct Placed {
    bounds: WorldBounds,
    /// The grid's lower-left corner and its cells' width and height.
    origin: DVec2,
    cell: DVec2,
    cells: [usize; 2],
    /// Whether the grid wraps: on a torus it covers the world and offsets are minimum images.
    torus: bool,
    /// The first disc of each cell.
    head: Vec<u32>,
    /// The discs in the order placed, each with the next in its cell (kept together, so a
    /// test reads one cache line a disc).
    discs: Vec<Disc>,
}

/// A placed disc.
struct Disc {
    centre: DVec2,
    radius: f64,
    next: u32,
    id: u32,
}

impl Placed {
    /// An empty set for up to `capacity` discs of diameter at most `diameter` (positive),
    /// whose centres all lie in `lo`–`hi` (on a torus, anywhere: they are wrapped into the
    /// world).
    pub(crate) fn new(
        bounds: WorldBounds,
        lo: DVec2,
        hi: DVec2,
        diameter: f64,
        capacity: usize,
    ) -> Placed {
        let torus = bounds.boundary == Boundary::Torus;
        let (lo, hi) = if torus {
            (bounds.min, bounds.max)
        } else {
            (lo, hi)
        };
        let size = (hi - lo).max(DVec2::ZERO);
        // At most about 3 × `limit` cells, however thin or wide the rectangle: a cell is never
        // narrower than a diameter, nor than what `limit` cells over the area or along the
        // longer side allow.
        let limit = capacity.saturating_mul(4).max(4096) as f64;
        let width = diameter
            .max((size.x * size.y / limit).sqrt())
            .max(size.x.max(size.y) / limit);
        let count = |side: f64| -> usize {
            let n = if torus {
                (side / width).floor()
            } else {
                (side / width).floor() + 1.0
            };
            // `as` saturates, and NaN becomes 0.
            (n as usize).clamp(1, limit as usize)
        };
        let cells = [count(size.x), count(size.y)];
        let cell = if torus {
            DVec2::new(size.x / cells[0] as f64, size.y / cells[1] as f64)
        } else {
            DVec2::splat(width)
        };
        Placed {
            bounds,
            origin: lo,
            cell,
            cells,
            torus,
            head: vec![NONE; cells[0] * cells[1]],
            discs: Vec::with_capacity(capacity),
        }
    }

    /// The cell holding `p` (wrapped into the world on a torus) on one axis.
    fn cell_of(&self, p: DVec2, axis: usize) -> usize {
        let t = ((p[axis] - self.origin[axis]) / self.cell[axis]).floor();
        (t.max(0.0) as usize).min(self.cells[axis] - 1)
    }

    /// The cells next to cell `c` (itself included) on one axis, each once.
    fn around(&self, c: usize, axis: usize) -> impl Iterator<Item = usize> {
        let n = self.cells[axis];
        let (from, to) = if self.torus && n >= 3 {
            (c + n - 1, c + n + 1)
        } else if self.torus {
            (0, n - 1)
        } else {
            (c.saturating_sub(1), (c + 1).min(n - 1))
        };
        (from..=to).map(move |k| k % n)
    }

    /// Whether a disc of `radius` at `p` overlaps no disc placed so far (touching is clear).
    pub(crate) fn clear(&self, p: DVec2, radius: f64) -> bool {
        self.overlapped(p, radius).is_none()
    }

    /// The id of a disc placed so far that a disc of `radius` at `p` overlaps, if any.
    pub(crate) fn overlapped(&self, p: DVec2, radius: f64) -> Option<u32> {
        let w = self.bounds.wrap_point(p);
        let (cx, cy) = (self.cell_of(w, 0), self.cell_of(w, 1));
        for y in self.around(cy, 1) {
            for x in self.around(cx, 0) {
                let mut k = self.head[y * self.cells[0] + x];
                while k != NONE {
                    let disc = &self.discs[k as usize];
                    if self.bounds.offset(p, disc.centre).length() < radius + disc.radius {
                        return Some(disc.id);
                    }
                    k = disc.next;
                }
            }
        }
        None
    }

    /// Adds the disc of agent `id`, of `radius` at `p`.
    pub(crate) fn insert(&mut self, p: DVec2, radius: f64, id: u32) {
        let w = self.bounds.wrap_point(p);
        let at = self.cell_of(w, 1) * self.cells[0] + self.cell_of(w, 0);
        self.discs.push(Disc {
            centre: p,
            radius,
            next: self.head[at],
            id,
        });
        self.head[at] = (self.discs.len() - 1) as u32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bounds(boundary: Boundary) -> WorldBounds {
        WorldBounds {
            min: DVec2::ZERO,
            max: DVec2::splat(10.0),
            boundary,
        }
    }

    /// Every disc the grid calls clear overlaps none placed before, and every one it refuses
    /// overlaps one, against a test of every pair; on a torus across the seam too.
    #[test]
    fn clear_agrees_with_every_pair() {
        for boundary in [Boundary::Torus, Boundary::Open] {
            let b = bounds(boundary);
            let mut placed = Placed::new(b, b.min, b.max, 0.8, 400);
            let mut all: Vec<(DVec2, f64)> = Vec::new();
            let mut state = 12345u64;
            let mut uniform = || {
                state = swarm_core::splitmix64(state);
                (state >> 11) as f64 / (1u64 << 53) as f64
            };
            let (mut refused, mut across) = (0, 0);
            for _ in 0..2000 {
                let p = DVec2::new(10.0 * uniform(), 10.0 * uniform());
                let r = 0.1 + 0.3 * uniform();
                let overlaps = all.iter().any(|&(q, s)| b.offset(p, q).length() < r + s);
                across +=
                    usize::from(all.iter().any(|&(q, s)| {
                        (q - p).length() >= r + s && b.offset(p, q).length() < r + s
                    }));
                assert_eq!(placed.clear(p, r), !overlaps, "{boundary:?} at {p}");
                if let Some(id) = placed.overlapped(p, r) {
                    let (q, s) = all[id as usize];
                    assert!(
                        b.offset(p, q).length() < r + s,
                        "{boundary:?}: {id} is clear"
                    );
                }
                if !overlaps {
                    placed.insert(p, r, all.len() as u32);
                    all.push((p, r));
                } else {
                    refused += 1;
                }
            }
            assert!(refused > 100 && all.len() > 100, "{refused} refused");
            assert_eq!(across > 0, boundary == Boundary::Torus, "{boundary:?}");
        }
    }

    /// A rectangle of no width or height, and one far wider than the discs, keep a bounded
    /// grid and still find every overlap.
    #[test]
    fn thin_and_wide_rectangles_keep_a_bounded_grid() {
        let b = bounds(Boundary::Open);
        let line = Placed::new(b, DVec2::new(1.0, 2.0), DVec2::new(1.0, 2.0), 0.1, 10);
        assert_eq!(line.cells, [1, 1]);
        let mut wide = Placed::new(b, DVec2::ZERO, DVec2::new(1e12, 1.0), 0.1, 10);
        assert!(
            wide.cells[0] * wide.cells[1] <= 3 * 4096 + 1,
            "{:?}",
            wide.cells
        );
        wide.insert(DVec2::new(5e11, 0.5), 0.05, 0);
        assert!(!wide.clear(DVec2::new(5e11 + 0.09, 0.5), 0.05));
        assert!(wide.clear(DVec2::new(5e11 + 0.11, 0.5), 0.05));
    }
}
