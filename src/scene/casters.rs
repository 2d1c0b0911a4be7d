//! The lamp's shadow casters of a scene ([`super::Prepared`]): each casting part's segment
//! projected on the plane normal to the unit lamp axis `s` (in T, [m]), with its radius and its
//! highest point along `s`, and their grid in that plane, so that a shadow query of a point tests
//! only the casters whose column may hold it.

/// A casting part projected along the lamp axis: its segment in the plane normal to `s`, its
/// radius and its highest point along `s`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Caster {
    pub(super) part: usize,
    pub(super) a: [f64; 2],
    pub(super) b: [f64; 2],
    pub(super) r: f64,
    pub(super) hmax: f64,
}

/// The casters binned on a grid of cells in the plane normal to the lamp axis, each cell
/// listing (in caster order) those whose column box `[min(a, b) - r, max(a, b) + r]` (grown by
/// a rounding margin) meets it: a
/// point outside every listed caster's box cannot be within `r` of its segment, so a shadow query
/// tests only its cell's casters and gives the verdict of testing them all.
#[derive(Debug, Clone, Default)]
pub(super) struct CasterGrid {
    origin: [f64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
    /// Casters of cell `i` are `items[start[i]..start[i + 1]]`.
    start: Vec<u32>,
    items: Vec<u32>,
}

/// Cells of the caster grid per side, at most.
const CASTER_CELLS: f64 = 64.0;

impl CasterGrid {
    pub(super) fn new(casters: &[Caster]) -> CasterGrid {
        let boxes: Vec<[f64; 4]> = casters
            .iter()
            .map(|c| {
                // Grown by far more than the rounding of the distance test.
                let r = c.r * (1.0 + 1e-9) + 1e-12;
                [
                    c.a[0].min(c.b[0]) - r,
                    c.a[0].max(c.b[0]) + r,
                    c.a[1].min(c.b[1]) - r,
                    c.a[1].max(c.b[1]) + r,
                ]
            })
            .collect();
        let lo = [
            boxes.iter().map(|b| b[0]).fold(f64::INFINITY, f64::min),
            boxes.iter().map(|b| b[2]).fold(f64::INFINITY, f64::min),
        ];
        let hi = [
            boxes.iter().map(|b| b[1]).fold(f64::NEG_INFINITY, f64::max),
            boxes.iter().map(|b| b[3]).fold(f64::NEG_INFINITY, f64::max),
        ];
        let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        if casters.is_empty() || !extent.is_finite() || extent <= 0.0 {
            return CasterGrid::default();
        }
        let cell = extent / CASTER_CELLS;
        let nx = ((hi[0] - lo[0]) / cell) as usize + 1;
        let ny = ((hi[1] - lo[1]) / cell) as usize + 1;
        let range = |v0: f64, v1: f64, o: f64, n: usize| {
            let c = |v: f64| (((v - o) / cell) as usize).min(n - 1);
            (c(v0), c(v1))
        };
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); nx * ny];
        for (i, b) in boxes.iter().enumerate() {
            let (x0, x1) = range(b[0], b[1], lo[0], nx);
            let (y0, y1) = range(b[2], b[3], lo[1], ny);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    lists[y * nx + x].push(i as u32);
                }
            }
        }
        let mut start = Vec::with_capacity(nx * ny + 1);
        let mut items = Vec::new();
        start.push(0);
        for l in &lists {
            items.extend_from_slice(l);
            start.push(items.len() as u32);
        }
        CasterGrid {
            origin: lo,
            cell,
            nx,
            ny,
            start,
            items,
        }
    }

    /// The casters whose column box may hold `q` (none outside the grid).
    #[inline]
    pub(super) fn at(&self, q: [f64; 2]) -> &[u32] {
        if self.nx == 0 {
            return &[];
        }
        let (fx, fy) = ((q[0] - self.origin[0]) / self.cell, (q[1] - self.origin[1]) / self.cell);
        // Outside the union of the boxes (NaN too): no caster is within its radius.
        if !(fx >= 0.0 && fy >= 0.0) {
            return &[];
        }
        let (x, y) = (fx as usize, fy as usize);
        if x >= self.nx || y >= self.ny {
            return &[];
        }
        let i = y * self.nx + x;
        &self.items[self.start[i] as usize..self.start[i + 1] as usize]
    }
}

/// Distance from `p` to the segment `a`–`b` in the plane, squared.
#[inline]
pub(super) fn seg_dist2(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (ux, uy) = (b[0] - a[0], b[1] - a[1]);
    let (px, py) = (p[0] - a[0], p[1] - a[1]);
    let l2 = ux * ux + uy * uy;
    let s = if l2 > 0.0 {
        ((px * ux + py * uy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (dx, dy) = (px - s * ux, py - s * uy);
    dx * dx + dy * dy
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_caster_grid_names_every_caster_within_its_radius() {
        let mut rng = crate::rng::XorShift64::new(41);
        let casters: Vec<Caster> = (0..12)
            .map(|i| Caster {
                part: i,
                a: [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)],
                b: [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)],
                r: rng.uniform(0.01, 0.2),
                hmax: 0.0,
            })
            .collect();
        let grid = CasterGrid::new(&casters);
        let (mut near, mut listed) = (0, 0);
        for _ in 0..20000 {
            let q = [rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5)];
            let cell = grid.at(q);
            listed += cell.len();
            for (i, c) in casters.iter().enumerate() {
                if seg_dist2(q, c.a, c.b) < c.r * c.r {
                    near += 1;
                    assert!(
                        cell.contains(&(i as u32)),
                        "caster {i} within its radius of {q:?} not listed"
                    );
                }
            }
        }
        // A filter that lists fewer than all twelve on average.
        assert!(
            near > 0 && listed < 20000 * casters.len() / 2,
            "near {near}, listed {listed}"
        );
        assert!(CasterGrid::new(&[]).at([0.0, 0.0]).is_empty());
    }
}
