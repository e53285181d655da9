//! Blue-noise (Poisson-disk) sampling of the interior of a rectangle.
//!
//! Bridson's algorithm on a background grid, seeded from a set of fixed
//! points (the boundary and clamp rows), so that the samples respect the same
//! minimum distance to them. Candidate directions are drawn by rejection in a
//! square (no `sin`/`cos`), so the output depends only on IEEE arithmetic and
//! the ChaCha8 stream: the same seed gives the same points bit for bit on
//! every platform.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// An axis-aligned rectangle `[x0, x1] x [y0, y1]`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Rect {
    pub x0: f64,
    pub x1: f64,
    pub y0: f64,
    pub y1: f64,
}

impl Rect {
    pub fn area(&self) -> f64 {
        (self.x1 - self.x0).max(0.0) * (self.y1 - self.y0).max(0.0)
    }
    fn contains(&self, p: [f64; 2]) -> bool {
        p[0] >= self.x0 && p[0] <= self.x1 && p[1] >= self.y0 && p[1] <= self.y1
    }
}

/// Candidates tried around each active sample before it is retired.
const ATTEMPTS: usize = 30;

/// Poisson-disk samples inside `domain`, each at least `r` from every other
/// sample and from every point of `fixed`. Returns only the new samples.
pub(crate) fn poisson_disk(
    rng: &mut ChaCha8Rng,
    domain: Rect,
    r: f64,
    fixed: &[[f64; 2]],
) -> Vec<[f64; 2]> {
    if domain.x1 < domain.x0 || domain.y1 < domain.y0 || r <= 0.0 {
        return Vec::new();
    }
    let mut grid = Grid::new(domain, r);
    let mut active: Vec<usize> = Vec::new();
    for &p in fixed {
        if let Some(k) = grid.insert(p) {
            active.push(k);
        }
    }
    let n_fixed_in = grid.pts.len();

    // One random starting sample, in case the fixed points do not reach in.
    for _ in 0..ATTEMPTS {
        let q = [
            domain.x0 + (domain.x1 - domain.x0) * rng.random::<f64>(),
            domain.y0 + (domain.y1 - domain.y0) * rng.random::<f64>(),
        ];
        if grid.far_enough(q) {
            active.extend(grid.insert(q));
            break;
        }
    }

    while !active.is_empty() {
        let slot = rng.random_range(0..active.len());
        let p = grid.pts[active[slot]];
        let mut found = false;
        for _ in 0..ATTEMPTS {
            // Uniform in the annulus r <= |d| <= 2r, by rejection in a square.
            let d = loop {
                let u = 4.0 * rng.random::<f64>() - 2.0;
                let v = 4.0 * rng.random::<f64>() - 2.0;
                let s = u * u + v * v;
                if (1.0..=4.0).contains(&s) {
                    break [u * r, v * r];
                }
            };
            let q = [p[0] + d[0], p[1] + d[1]];
            if domain.contains(q) && grid.far_enough(q) {
                active.extend(grid.insert(q));
                found = true;
                break;
            }
        }
        if !found {
            active.swap_remove(slot);
        }
    }
    grid.pts.split_off(n_fixed_in)
}

/// Background grid of cell size `r / sqrt(2)` over the domain grown by `r`.
/// Fixed points may be closer than `r` to each other, so a cell holds a list
/// (singly linked through `next`, head per cell; `usize::MAX` = none).
struct Grid {
    x0: f64,
    y0: f64,
    cell: f64,
    nx: usize,
    ny: usize,
    r2: f64,
    head: Vec<usize>,
    next: Vec<usize>,
    pts: Vec<[f64; 2]>,
}

impl Grid {
    fn new(domain: Rect, r: f64) -> Grid {
        let cell = r / std::f64::consts::SQRT_2;
        let nx = (((domain.x1 - domain.x0) + 2.0 * r) / cell).ceil() as usize + 1;
        let ny = (((domain.y1 - domain.y0) + 2.0 * r) / cell).ceil() as usize + 1;
        Grid {
            x0: domain.x0 - r,
            y0: domain.y0 - r,
            cell,
            nx,
            ny,
            r2: r * r,
            head: vec![usize::MAX; nx * ny],
            next: Vec::new(),
            pts: Vec::new(),
        }
    }

    fn cell_of(&self, p: [f64; 2]) -> Option<(usize, usize)> {
        let cx = ((p[0] - self.x0) / self.cell).floor();
        let cy = ((p[1] - self.y0) / self.cell).floor();
        if cx >= 0.0 && cy >= 0.0 && cx < self.nx as f64 && cy < self.ny as f64 {
            Some((cx as usize, cy as usize))
        } else {
            None
        }
    }

    /// Store `p` if it falls on the grid; returns its index.
    fn insert(&mut self, p: [f64; 2]) -> Option<usize> {
        let (cx, cy) = self.cell_of(p)?;
        let k = self.pts.len();
        self.pts.push(p);
        self.next.push(self.head[cy * self.nx + cx]);
        self.head[cy * self.nx + cx] = k;
        Some(k)
    }

    /// Is `q` on the grid and at least `r` from every stored point?
    fn far_enough(&self, q: [f64; 2]) -> bool {
        let Some((cx, cy)) = self.cell_of(q) else {
            return false;
        };
        for gy in cy.saturating_sub(2)..=(cy + 2).min(self.ny - 1) {
            for gx in cx.saturating_sub(2)..=(cx + 2).min(self.nx - 1) {
                let mut k = self.head[gy * self.nx + gx];
                while k != usize::MAX {
                    let p = self.pts[k];
                    let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
                    if dx * dx + dy * dy < self.r2 {
                        return false;
                    }
                    k = self.next[k];
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn samples_respect_radius_and_domain() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let dom = Rect {
            x0: 0.0,
            x1: 1.0,
            y0: 0.0,
            y1: 2.0,
        };
        let fixed = vec![[0.5, 1.0], [-0.01, 0.0]];
        let r = 0.05;
        let s = poisson_disk(&mut rng, dom, r, &fixed);
        assert!(s.len() > 300, "{}", s.len());
        let all: Vec<_> = fixed.iter().chain(s.iter()).copied().collect();
        for (i, p) in s.iter().enumerate() {
            assert!(dom.contains(*p));
            for (j, q) in all.iter().enumerate() {
                if j != i + fixed.len() {
                    let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
                    assert!(d >= r * (1.0 - 1e-12), "{d}");
                }
            }
        }
    }
}
