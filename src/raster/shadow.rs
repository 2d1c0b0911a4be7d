//! The shadow grid of the fast frames (step 3 of [`super`]): the lamp-facing triangles of a mesh
//! (in T, [m]) binned by their bounding boxes on a grid of cells in the plane normal to the unit
//! lamp axis `s` (collimated, in T), sorted by height `h = p·s` so that a shadow query stops at
//! the first triangle below its point. The exact test is the reference's Möller–Trumbore one
//! ([`Mesh::triangle_ray`]): the grid only names candidates, it never decides a verdict.

use super::{floor_i, refill, Scratch, SHADOW_BANDS, SHADOW_CELLS_PER_EDGE, SHADOW_LEVELS, SHADOW_MAX_SIDE};
use crate::shape::Mesh;
use nalgebra::Vector3;
use rayon::prelude::*;

/// The shadow grid: the lamp-facing triangles binned by their bounding boxes on a grid of cells in
/// the plane normal to `s` (a uniform grid seen from the lamp), each with its largest height
/// `h = p·s` over its vertices.
pub(super) struct ShadowGrid {
    e1: Vector3<f64>,
    e2: Vector3<f64>,
    origin: [f64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
    /// Items of cell `i` are `items[start[i]..start[i + 1]]`.
    start: Vec<u32>,
    items: Vec<Item>,
}

/// A triangle in the shadow grid with conservative (outward-rounded) bounds: its box in cell
/// units and its highest `h` (filters only: the exact test decides).
#[derive(Debug, Clone, Copy)]
pub(super) struct Item {
    tri: u32,
    hmax: f32,
    x0: f32,
    x1: f32,
    y0: f32,
    y1: f32,
}

impl ShadowGrid {
    /// The grid of `mesh`'s triangles seen from the lamp along `s` (unit, in T), built in the
    /// buffers of `sc`.
    pub(super) fn new(mesh: &Mesh, s: &Vector3<f64>, sc: &mut Scratch) -> ShadowGrid {
        let helper = if s.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        let e1 = s.cross(&helper).normalize();
        let e2 = s.cross(&e1);
        let mut abh = std::mem::take(&mut sc.abh);
        mesh.vertices
            .par_iter()
            .map(|p| [p.dot(&e1), p.dot(&e2), p.dot(s)])
            .collect_into_vec(&mut abh);
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &abh {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-300);
        let cell = (mesh.mean_edge() / SHADOW_CELLS_PER_EDGE).max(extent / SHADOW_MAX_SIDE);
        let origin = [lo[0] - cell, lo[1] - cell];
        let nx = ((hi[0] - origin[0]) / cell).ceil() as usize + 2;
        let ny = ((hi[1] - origin[1]) / cell).ceil() as usize + 2;
        // Cell ranges of every triangle that can be the last one crossed towards the lamp (on a
        // closed outward mesh the faces towards the lamp; otherwise all), grown by `tolerance::GRID` cell.
        let mut boxes = std::mem::take(&mut sc.boxes);
        mesh.triangles
            .par_iter()
            .enumerate()
            .map(|(ti, t)| {
                let [a, b, c] = t.map(|i| abh[i as usize]);
                if mesh.is_outward() {
                    let towards = mesh.face_normal(ti as u32).dot(s);
                    if towards <= 0.0 || towards.is_nan() {
                        return None;
                    }
                }
                let f = |v: f64, o: f64| (v - o) / cell;
                let x0 = f(a[0].min(b[0]).min(c[0]), origin[0]) - crate::tolerance::GRID;
                let x1 = f(a[0].max(b[0]).max(c[0]), origin[0]) + crate::tolerance::GRID;
                let y0 = f(a[1].min(b[1]).min(c[1]), origin[1]) - crate::tolerance::GRID;
                let y1 = f(a[1].max(b[1]).max(c[1]), origin[1]) + crate::tolerance::GRID;
                let cl = |v: f64, n: usize| (floor_i(v).max(0) as usize).min(n - 1) as u32;
                // f32 bounds rounded outwards by far more than their rounding error.
                let (dn, up) = (|v: f64| (v - 1e-3) as f32, |v: f64| (v + 1e-3) as f32);
                let hmax = a[2].max(b[2]).max(c[2]);
                let item = Item {
                    tri: ti as u32,
                    hmax: (hmax + 1e-6 * extent) as f32,
                    x0: dn(x0),
                    x1: up(x1),
                    y0: dn(y0),
                    y1: up(y1),
                };
                Some(([cl(x0, nx), cl(x1, nx), cl(y0, ny), cl(y1, ny)], item))
            })
            .collect_into_vec(&mut boxes);
        // The triangles by decreasing height, so that every cell's list comes out sorted and a
        // query stops at the first triangle that does not reach above its point: a counting sort
        // on SHADOW_LEVELS height levels (ids ascending within one), each triangle's height
        // replaced by the top of its level (at least its own; the filter stays conservative).
        let (mut hlo, mut hhi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (_, it) in boxes.iter().flatten() {
            hlo = hlo.min(it.hmax as f64);
            hhi = hhi.max(it.hmax as f64);
        }
        let width = ((hhi - hlo) / SHADOW_LEVELS as f64).max(f64::MIN_POSITIVE);
        let level = |h: f32| (((hhi - h as f64) / width) as usize).min(SHADOW_LEVELS - 1);
        let mut first = std::mem::take(&mut sc.first);
        refill(&mut first, SHADOW_LEVELS + 1, 0);
        for (_, it) in boxes.iter().flatten() {
            first[level(it.hmax) + 1] += 1;
        }
        for l in 1..first.len() {
            first[l] += first[l - 1];
        }
        let blank = Item {
            tri: 0,
            hmax: 0.0,
            x0: 0.0,
            x1: 0.0,
            y0: 0.0,
            y1: 0.0,
        };
        let mut live = std::mem::take(&mut sc.live);
        refill(&mut live, first[SHADOW_LEVELS] as usize, ([0; 4], blank));
        for (cells, it) in boxes.iter().flatten() {
            let l = level(it.hmax);
            let top = (hhi - l as f64 * width + 1e-6 * extent) as f32;
            live[first[l] as usize] = (*cells, Item { hmax: top, ..*it });
            first[l] += 1;
        }
        let (start, items) = fill_cells(&live, nx, ny, blank, sc);
        sc.live = live;
        sc.abh = abh;
        sc.boxes = boxes;
        sc.first = first;
        ShadowGrid {
            e1,
            e2,
            origin,
            cell,
            nx,
            ny,
            start,
            items,
        }
    }

    /// Whether the reference's shadow ray `p + t s`, `t > 0`, from `p` (in T, already offset off
    /// the surface) hits the mesh: the same Möller–Trumbore test on every triangle whose box
    /// holds the cell of `p`'s projection and which reaches above `p`, except `own`, the triangle
    /// `p` was lifted off: `p` lies on the side of its plane that `s` points to, so the ray moves
    /// away from that plane (the reference's test gives it `t < 0`). `tests` counts the exact
    /// tests.
    pub(super) fn shadowed(
        &self,
        mesh: &Mesh,
        p: &Vector3<f64>,
        s: &Vector3<f64>,
        own: u32,
        tests: &mut usize,
    ) -> bool {
        let qx = (p.dot(&self.e1) - self.origin[0]) / self.cell;
        let qy = (p.dot(&self.e2) - self.origin[1]) / self.cell;
        // Truncation is the floor here (NaN fails the test).
        if !(qx >= 0.0 && qy >= 0.0) {
            return false;
        }
        let (x, y) = (qx as usize, qy as usize);
        if x >= self.nx || y >= self.ny {
            return false;
        }
        let i = y * self.nx + x;
        let (h, qx, qy) = (p.dot(s) as f32, qx as f32, qy as f32);
        for it in &self.items[self.start[i] as usize..self.start[i + 1] as usize] {
            if it.hmax <= h {
                // Sorted by height: no later item reaches above p.
                return false;
            }
            if it.tri != own && qx >= it.x0 && qx <= it.x1 && qy >= it.y0 && qy <= it.y1 {
                *tests += 1;
                if mesh.triangle_ray(p, s, it.tri).is_some_and(|r| r.0 > 0.0) {
                    return true;
                }
            }
        }
        false
    }

    /// Give the buffers back to the pool.
    pub(super) fn recycle(self, sc: &mut Scratch) {
        sc.start = self.start;
        sc.items = self.items;
    }
}

/// The cells' lists of the height-sorted triangles `live` (cell ranges `[x0, x1, y0, y1]`, a grid
/// of `nx x ny` cells): a counting sort into the cells, in bands of rows filled in parallel (each
/// band takes the triangles that reach into it, in the sorted order). Returns `start` (items of
/// cell `i` are `items[start[i]..start[i + 1]]`) and the items.
fn fill_cells(live: &[([u32; 4], Item)], nx: usize, ny: usize, blank: Item, sc: &mut Scratch) -> (Vec<u32>, Vec<Item>) {
    let band_rows = ny.div_ceil(SHADOW_BANDS);
    let mut count = std::mem::take(&mut sc.count);
    refill(&mut count, nx * ny, 0);
    count
        .par_chunks_mut(band_rows * nx)
        .enumerate()
        .for_each(|(band, cells)| {
            let r0 = band * band_rows;
            let r1 = r0 + cells.len() / nx;
            for ([x0, x1, y0, y1], _) in live {
                for y in (*y0 as usize).max(r0)..=(*y1 as usize).min(r1 - 1) {
                    let row = (y - r0) * nx;
                    for c in &mut cells[row + *x0 as usize..=row + *x1 as usize] {
                        *c += 1;
                    }
                }
            }
        });
    let mut start = std::mem::take(&mut sc.start);
    start.clear();
    start.push(0);
    let mut sum = 0u32;
    for c in &count {
        sum += c;
        start.push(sum);
    }
    let mut items = std::mem::take(&mut sc.items);
    refill(&mut items, sum as usize, blank);
    let mut parts: Vec<(usize, &mut [Item])> = Vec::with_capacity(SHADOW_BANDS);
    let mut rest: &mut [Item] = &mut items;
    for r0 in (0..ny).step_by(band_rows) {
        let r1 = (r0 + band_rows).min(ny);
        let (head, tail) = rest.split_at_mut((start[r1 * nx] - start[r0 * nx]) as usize);
        parts.push((r0, head));
        rest = tail;
    }
    parts.par_iter_mut().for_each(|(r0, out)| {
        let r0 = *r0;
        let r1 = (r0 + band_rows).min(ny);
        let base = start[r0 * nx];
        let mut next: Vec<u32> = start[r0 * nx..r1 * nx].iter().map(|s| s - base).collect();
        for ([x0, x1, y0, y1], item) in live {
            for y in (*y0 as usize).max(r0)..=(*y1 as usize).min(r1 - 1) {
                let row = (y - r0) * nx;
                for k in &mut next[row + *x0 as usize..=row + *x1 as usize] {
                    out[*k as usize] = *item;
                    *k += 1;
                }
            }
        }
    });
    drop(parts);
    sc.count = count;
    (start, items)
}
