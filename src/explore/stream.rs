//! Bounded-memory reduction of an explored grid, fed one cell at a time in index order
//! (`c = i1 + n1 (i3 + n3 i2)`: the x2 slices one after another, [`Grid::index`]).
//!
//! It keeps what the explorer's products need: the seeds of [`super::seeds`] (connected feasible
//! components over the 6-neighbourhood with x1 periodic, each reduced to its lowest-cost cell,
//! ties to the lower index; when nothing is feasible, the local minima of the worst violation),
//! the counts, and a few x2 slices whole for the maps (chosen slices and the best seed's).
//!
//! Memory is O(one x2 slice, `n1 n3` cells), whatever `n2`: components are labelled slice by
//! slice with a union-find over the current and the previous slice (a component without a cell
//! in the slice just completed cannot grow and is final), and violation minima are judged one
//! slice late from a window of three slices.

use super::{CellBrief, Grid, Seed};
use std::cmp::Ordering;

/// One cell of a kept slice.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SliceCell {
    pub brief: CellBrief,
    /// The verdict shown: the cell's own, or where an adaptive exploration settled the cell
    /// without evaluating it, the verdict of its box.
    pub feasible: bool,
    pub evaluated: bool,
}

/// One x2 slice kept whole: `cells[i1 + n1 * i3]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Slice {
    pub i2: usize,
    pub cells: Vec<SliceCell>,
}

/// What [`GridReducer::finish`] hands back.
#[derive(Debug, Clone, PartialEq)]
pub struct Reduced {
    /// At most `max` seeds, best first (as [`super::seeds`]).
    pub seeds: Vec<Seed>,
    /// Cells whose shown verdict is feasible.
    pub feasible_cells: usize,
    /// Cells evaluated.
    pub evaluations: usize,
    /// The slices asked for, then the best seed's slice if it is not one of them (ascending
    /// `i2` within the first group).
    pub slices: Vec<Slice>,
}

const NONE: u32 = u32::MAX;

/// A union-find node: a feasible cell of the current or the previous slice, or (at a root) the
/// component's aggregate.
#[derive(Debug, Clone, Copy)]
struct Node {
    parent: u32,
    size: usize,
    best: usize,
    best_cost: f64,
    best_g: f64,
}

/// `(key, cell)` in the seeds' order: `key` by `total_cmp`, then the lower cell.
fn before(a: (f64, usize), b: (f64, usize)) -> bool {
    a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)) == Ordering::Less
}

/// Insert `s` into `v` (sorted by `key` then cell) and keep the first `max`.
fn insert_top(v: &mut Vec<Seed>, s: Seed, max: usize, key: fn(&Seed) -> f64) {
    let at = v.partition_point(|o| before((key(o), o.cell), (key(&s), s.cell)));
    if at < max {
        v.insert(at, s);
        v.truncate(max);
    }
}

/// The streaming reduction of one grid (see the module doc).
#[derive(Debug, Clone)]
pub struct GridReducer {
    grid: Grid,
    max: usize,
    keep: Vec<usize>,
    next: usize,
    cur: Vec<SliceCell>,
    prev: Vec<SliceCell>,
    prev2: Vec<SliceCell>,
    labels_cur: Vec<u32>,
    labels_prev: Vec<u32>,
    nodes: Vec<Node>,
    basins: Vec<Seed>,
    minima: Vec<Seed>,
    any_feasible: bool,
    feasible_cells: usize,
    evaluations: usize,
    best_feasible: Option<(f64, usize)>,
    best_feasible_in_cur: bool,
    best_feasible_slice: Option<Slice>,
    best_minimum: Option<(f64, usize)>,
    best_minimum_slice: Option<Slice>,
    kept: Vec<Slice>,
}

impl GridReducer {
    /// A reducer for `grid` keeping at most `max` seeds and the x2 slices `keep`.
    pub fn new(grid: Grid, max: usize, keep: &[usize]) -> Self {
        let s = grid.n1 * grid.n3;
        let mut keep: Vec<usize> = keep.iter().copied().filter(|&i| i < grid.n2).collect();
        keep.sort_unstable();
        keep.dedup();
        Self {
            grid,
            max,
            keep,
            next: 0,
            cur: Vec::with_capacity(s),
            prev: Vec::new(),
            prev2: Vec::new(),
            labels_cur: vec![NONE; s],
            labels_prev: vec![NONE; s],
            nodes: Vec::new(),
            basins: Vec::new(),
            minima: Vec::new(),
            any_feasible: false,
            feasible_cells: 0,
            evaluations: 0,
            best_feasible: None,
            best_feasible_in_cur: false,
            best_feasible_slice: None,
            best_minimum: None,
            best_minimum_slice: None,
            kept: Vec::new(),
        }
    }

    /// Cells fed so far (the index of the next).
    pub fn fed(&self) -> usize {
        self.next
    }

    fn find(&mut self, mut a: u32) -> u32 {
        while self.nodes[a as usize].parent != a {
            let p = self.nodes[a as usize].parent;
            self.nodes[a as usize].parent = self.nodes[p as usize].parent;
            a = p;
        }
        a
    }

    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra == rb {
            return;
        }
        let (keep, gone) = if ra < rb { (ra, rb) } else { (rb, ra) };
        let g = self.nodes[gone as usize];
        let k = &mut self.nodes[keep as usize];
        k.size += g.size;
        if before((g.best_cost, g.best), (k.best_cost, k.best)) {
            k.best = g.best;
            k.best_cost = g.best_cost;
            k.best_g = g.best_g;
        }
        self.nodes[gone as usize].parent = keep;
    }

    /// Feed the next cell (index [`GridReducer::fed`]): its brief, the verdict shown and whether
    /// it was evaluated. Seeds follow the brief (`g_max <= 0` feasible), the count the verdict.
    pub fn push(&mut self, brief: CellBrief, feasible: bool, evaluated: bool) {
        let g = self.grid;
        let c = self.next;
        assert!(c < g.cells(), "GridReducer: more cells than the grid has");
        let s = g.n1 * g.n3;
        let pos = c % s;
        let i1 = pos % g.n1;
        self.cur.push(SliceCell {
            brief,
            feasible,
            evaluated,
        });
        self.feasible_cells += feasible as usize;
        self.evaluations += evaluated as usize;
        if brief.feasible() {
            self.any_feasible = true;
            let id = self.nodes.len() as u32;
            self.nodes.push(Node {
                parent: id,
                size: 1,
                best: c,
                best_cost: brief.cost,
                best_g: brief.g_max,
            });
            self.labels_cur[pos] = id;
            let mut earlier = [NONE; 4];
            if i1 > 0 {
                earlier[0] = self.labels_cur[pos - 1];
            }
            if i1 + 1 == g.n1 && g.n1 > 1 {
                earlier[1] = self.labels_cur[pos + 1 - g.n1];
            }
            if pos >= g.n1 {
                earlier[2] = self.labels_cur[pos - g.n1];
            }
            earlier[3] = self.labels_prev[pos];
            for l in earlier {
                if l != NONE {
                    self.union(id, l);
                }
            }
            if self.best_feasible.is_none_or(|b| before((brief.cost, c), b)) {
                self.best_feasible = Some((brief.cost, c));
                self.best_feasible_in_cur = true;
            }
        } else {
            self.labels_cur[pos] = NONE;
        }
        self.next += 1;
        if pos + 1 == s {
            self.end_slice(c / s);
        }
    }

    /// Slice `i2` is complete.
    fn end_slice(&mut self, i2: usize) {
        if i2 > 0 {
            let (prev, prev2, cur) = (
                std::mem::take(&mut self.prev),
                std::mem::take(&mut self.prev2),
                std::mem::take(&mut self.cur),
            );
            self.judge_minima(i2 - 1, &prev, (i2 >= 2).then_some(&prev2[..]), Some(&cur));
            (self.prev, self.prev2, self.cur) = (prev, prev2, cur);
        }
        // Components without a cell in this slice are final; the others carry over, compacted.
        let mut remap = vec![NONE; self.nodes.len()];
        let mut carried: Vec<u32> = Vec::new();
        for p in 0..self.labels_cur.len() {
            let l = self.labels_cur[p];
            if l == NONE {
                self.labels_prev[p] = NONE;
                continue;
            }
            let r = self.find(l) as usize;
            if remap[r] == NONE {
                remap[r] = carried.len() as u32;
                carried.push(r as u32);
            }
            self.labels_prev[p] = remap[r];
        }
        let mut fresh: Vec<Node> = carried
            .iter()
            .enumerate()
            .map(|(new, &r)| Node {
                parent: new as u32,
                ..self.nodes[r as usize]
            })
            .collect();
        let finals: Vec<Node> = (0..self.nodes.len())
            .filter(|&n| self.nodes[n].parent == n as u32 && remap[n] == NONE)
            .map(|n| self.nodes[n])
            .collect();
        for node in &finals {
            self.emit_basin(node);
        }
        std::mem::swap(&mut self.nodes, &mut fresh);
        self.labels_cur.iter_mut().for_each(|l| *l = NONE);
        // Slices for the maps.
        if self.keep.binary_search(&i2).is_ok() {
            self.kept.push(Slice {
                i2,
                cells: self.cur.clone(),
            });
        }
        if self.best_feasible_in_cur {
            self.best_feasible_slice = Some(Slice {
                i2,
                cells: self.cur.clone(),
            });
            self.best_feasible_in_cur = false;
        }
        // Rotate the window.
        std::mem::swap(&mut self.prev2, &mut self.prev);
        std::mem::swap(&mut self.prev, &mut self.cur);
        self.cur.clear();
    }

    fn emit_basin(&mut self, n: &Node) {
        let s = Seed {
            cell: n.best,
            x: self.grid.point(n.best),
            feasible: true,
            cost: n.best_cost,
            g_max: n.best_g,
            basin_cells: n.size,
        };
        insert_top(&mut self.basins, s, self.max, |s| s.cost);
    }

    /// The violation minima of slice `j` (`mid`), with the slices below and above if any: a cell
    /// every neighbour of which has a larger worst row, or an equal one at a larger index.
    fn judge_minima(&mut self, j: usize, mid: &[SliceCell], lower: Option<&[SliceCell]>, upper: Option<&[SliceCell]>) {
        let g = self.grid;
        let s = g.n1 * g.n3;
        for pos in 0..s {
            let c = j * s + pos;
            let v = mid[pos].brief.g_max;
            let (i1, i3) = (pos % g.n1, pos / g.n1);
            let above = |nb_g: f64, nb: usize| nb_g > v || (nb_g == v && nb > c);
            let mut ok = true;
            for n1 in [(i1 + 1) % g.n1, (i1 + g.n1 - 1) % g.n1] {
                let p = n1 + g.n1 * i3;
                if p != pos {
                    ok &= above(mid[p].brief.g_max, j * s + p);
                }
            }
            if i3 + 1 < g.n3 {
                ok &= above(mid[pos + g.n1].brief.g_max, c + g.n1);
            }
            if i3 > 0 {
                ok &= above(mid[pos - g.n1].brief.g_max, c - g.n1);
            }
            if let Some(u) = upper {
                ok &= above(u[pos].brief.g_max, c + s);
            }
            if let Some(l) = lower {
                ok &= above(l[pos].brief.g_max, c - s);
            }
            if !ok {
                continue;
            }
            let seed = Seed {
                cell: c,
                x: g.point(c),
                feasible: false,
                cost: mid[pos].brief.cost,
                g_max: v,
                basin_cells: 1,
            };
            insert_top(&mut self.minima, seed, self.max, |s| s.g_max);
            if self.best_minimum.is_none_or(|b| before((v, c), b)) {
                self.best_minimum = Some((v, c));
                self.best_minimum_slice = Some(Slice {
                    i2: j,
                    cells: mid.to_vec(),
                });
            }
        }
    }

    /// The reduction; every cell of the grid must have been fed.
    pub fn finish(mut self) -> Reduced {
        assert_eq!(self.next, self.grid.cells(), "GridReducer: the grid was not fed whole");
        let last = self.grid.n2 - 1;
        let (prev, prev2) = (std::mem::take(&mut self.prev), std::mem::take(&mut self.prev2));
        self.judge_minima(last, &prev, (last >= 1).then_some(&prev2[..]), None);
        let roots: Vec<u32> = (0..self.nodes.len() as u32)
            .filter(|&n| self.nodes[n as usize].parent == n)
            .collect();
        for r in roots {
            let n = self.nodes[r as usize];
            self.emit_basin(&n);
        }
        let (seeds, best_slice) = if self.any_feasible {
            (self.basins, self.best_feasible_slice)
        } else {
            (self.minima, self.best_minimum_slice)
        };
        let mut slices = self.kept;
        if let Some(b) = best_slice.filter(|_| !seeds.is_empty()) {
            if !slices.iter().any(|s| s.i2 == b.i2) {
                slices.push(b);
            }
        }
        Reduced {
            seeds,
            feasible_cells: self.feasible_cells,
            evaluations: self.evaluations,
            slices,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::XorShift64;

    /// Neighbours of `c` (x1 periodic), without `c` itself.
    fn neighbours(g: &Grid, c: usize) -> Vec<usize> {
        let (i1, i2, i3) = g.unindex(c);
        let mut v = vec![
            g.index((i1 + 1) % g.n1, i2, i3),
            g.index((i1 + g.n1 - 1) % g.n1, i2, i3),
        ];
        if i3 + 1 < g.n3 {
            v.push(g.index(i1, i2, i3 + 1));
        }
        if i3 > 0 {
            v.push(g.index(i1, i2, i3 - 1));
        }
        if i2 + 1 < g.n2 {
            v.push(g.index(i1, i2 + 1, i3));
        }
        if i2 > 0 {
            v.push(g.index(i1, i2 - 1, i3));
        }
        v.retain(|&n| n != c);
        v
    }

    /// The seeds by flood fill over the whole grid (the definition, held in memory).
    fn brute_seeds(g: &Grid, cells: &[CellBrief], max: usize) -> Vec<Seed> {
        let mut out = Vec::new();
        if cells.iter().any(|c| c.feasible()) {
            let mut seen = vec![false; cells.len()];
            for start in 0..cells.len() {
                if seen[start] || !cells[start].feasible() {
                    continue;
                }
                seen[start] = true;
                let (mut stack, mut best, mut size) = (vec![start], start, 0);
                while let Some(c) = stack.pop() {
                    size += 1;
                    if before((cells[c].cost, c), (cells[best].cost, best)) {
                        best = c;
                    }
                    for nb in neighbours(g, c) {
                        if !seen[nb] && cells[nb].feasible() {
                            seen[nb] = true;
                            stack.push(nb);
                        }
                    }
                }
                out.push(Seed {
                    cell: best,
                    x: g.point(best),
                    feasible: true,
                    cost: cells[best].cost,
                    g_max: cells[best].g_max,
                    basin_cells: size,
                });
            }
            out.sort_by(|a, b| a.cost.total_cmp(&b.cost).then(a.cell.cmp(&b.cell)));
        } else {
            for c in 0..cells.len() {
                let v = cells[c].g_max;
                if neighbours(g, c)
                    .iter()
                    .all(|&nb| cells[nb].g_max > v || (cells[nb].g_max == v && nb > c))
                {
                    out.push(Seed {
                        cell: c,
                        x: g.point(c),
                        feasible: false,
                        cost: cells[c].cost,
                        g_max: v,
                        basin_cells: 1,
                    });
                }
            }
            out.sort_by(|a, b| a.g_max.total_cmp(&b.g_max).then(a.cell.cmp(&b.cell)));
        }
        out.truncate(max);
        out
    }

    fn slice_of(g: &Grid, cells: &[CellBrief], i2: usize) -> Slice {
        let s = g.n1 * g.n3;
        Slice {
            i2,
            cells: cells[i2 * s..(i2 + 1) * s]
                .iter()
                .map(|b| SliceCell {
                    brief: *b,
                    feasible: b.feasible(),
                    evaluated: true,
                })
                .collect(),
        }
    }

    /// Random grids (every shape up to 5x5x5, feasible densities 0 to 0.9, values drawn from a
    /// few levels so that ties occur, NaN now and then): the stream gives the flood fill's seeds,
    /// the count and the slices, for several `max`.
    #[test]
    fn the_stream_gives_the_seeds_and_slices_of_the_whole_grid() {
        let mut rng = XorShift64::new(11);
        let mut cases = 0;
        let mut with_feasible = 0;
        for n1 in 1..=5 {
            for n2 in 1..=5 {
                for n3 in 1..=5 {
                    for density in [0.0, 0.3, 0.6, 0.9] {
                        let g = Grid::new(n1, n2, n3, 0.01).unwrap();
                        let cells: Vec<CellBrief> = (0..g.cells())
                            .map(|_| {
                                let feasible = rng.next_f64() < density;
                                let level = (rng.next_f64() * 4.0).floor();
                                let g_max = if rng.next_f64() < 0.02 {
                                    f64::NAN
                                } else if feasible {
                                    -0.1 * (level + 1.0)
                                } else {
                                    0.1 * level
                                };
                                CellBrief {
                                    g_max,
                                    cost: 1.0 + (rng.next_f64() * 3.0).floor(),
                                }
                            })
                            .collect();
                        for max in [0, 1, 3, 1000] {
                            let mut r = GridReducer::new(g, max, &[g.centre_slice()]);
                            for b in &cells {
                                r.push(*b, b.feasible(), true);
                            }
                            let got = r.finish();
                            let want = brute_seeds(&g, &cells, max);
                            let what = format!("{n1}x{n2}x{n3} density {density} max {max}");
                            // Debug forms: NaN equals NaN there.
                            assert_eq!(format!("{:?}", got.seeds), format!("{want:?}"), "{what}");
                            assert_eq!(
                                got.feasible_cells,
                                cells.iter().filter(|c| c.feasible()).count(),
                                "{what}"
                            );
                            assert_eq!(got.evaluations, cells.len());
                            let dbg = |s: &Slice| format!("{s:?}");
                            assert_eq!(
                                dbg(&got.slices[0]),
                                dbg(&slice_of(&g, &cells, g.centre_slice())),
                                "{what}"
                            );
                            // The best seed's slice, if any seed is kept.
                            let mut want_slices = vec![g.centre_slice()];
                            if let Some(b) = want.first() {
                                let (_, i2, _) = g.unindex(b.cell);
                                if i2 != g.centre_slice() {
                                    want_slices.push(i2);
                                }
                            }
                            let got_i2: Vec<usize> = got.slices.iter().map(|s| s.i2).collect();
                            assert_eq!(got_i2, want_slices, "{what}");
                            for s in &got.slices {
                                assert_eq!(dbg(s), dbg(&slice_of(&g, &cells, s.i2)), "{what}");
                            }
                            with_feasible += (!want.is_empty() && want[0].feasible) as usize;
                            cases += 1;
                        }
                    }
                }
            }
        }
        assert_eq!(cases, 125 * 4 * 4);
        assert!(with_feasible > 500, "{with_feasible}");
    }

    /// Two branches that meet only in the last x2 slice (a U over the slices, closed through the
    /// x1 wrap too) are one basin, and its best cell comes from the branch that started first.
    #[test]
    fn components_merge_across_slices_and_the_x1_wrap() {
        let g = Grid::new(4, 3, 1, 0.01).unwrap();
        // Slices of 4 cells: branch A is cells 1, 5, 9 (i1 = 1), branch B cells 3, 7, 11
        // (i1 = 3); in the last slice 10 joins them and 8 hangs on 11 through the wrap.
        let f = |c: usize| [1, 3, 5, 7, 8, 9, 10, 11].contains(&c);
        let cells: Vec<CellBrief> = (0..g.cells())
            .map(|c| CellBrief {
                g_max: if f(c) { -1.0 } else { 1.0 },
                cost: c as f64,
            })
            .collect();
        let got = seeds_of(&g, &cells);
        assert_eq!(got.len(), 1, "{got:?}");
        assert_eq!((got[0].cell, got[0].basin_cells), (1, 8));
        // Without the joining cell 10 (and 8, which would close the ring through the wrap and
        // 11 -> 8 -> 9), the branches stay two basins.
        let mut split = cells.clone();
        split[10].g_max = 1.0;
        split[8].g_max = 1.0;
        let got = seeds_of(&g, &split);
        assert_eq!(
            got.iter().map(|s| (s.cell, s.basin_cells)).collect::<Vec<_>>(),
            [(1, 3), (3, 3)]
        );
    }

    fn seeds_of(g: &Grid, cells: &[CellBrief]) -> Vec<Seed> {
        let mut r = GridReducer::new(*g, 10, &[]);
        for b in cells {
            r.push(*b, b.feasible(), true);
        }
        r.finish().seeds
    }
}
