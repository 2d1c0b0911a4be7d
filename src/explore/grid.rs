//! The explorer's grid over x = (x1, x2, x3): x1 [rad] over [-pi, pi) (periodic, N1 cells),
//! x2 [rad per facility second] over [-x2_max, x2_max] (N2 cells, 0 alone when N2 = 1), x3 [-]
//! over [0.2, 1] (N3 cells, both ends); cells are numbered with x1 fastest. Also the evenly
//! spread sample subsets of a leg that downsampling evaluates.

use super::ExploreError;
use std::f64::consts::PI;

/// The grid over x.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Grid {
    pub n1: usize,
    pub n2: usize,
    pub n3: usize,
    /// Half-range of x2 [rad per facility second].
    pub x2_max: f64,
}

impl Grid {
    pub fn new(n1: usize, n2: usize, n3: usize, x2_max: f64) -> Result<Self, ExploreError> {
        if n1 == 0 || n2 == 0 || n3 == 0 {
            return Err(ExploreError::EmptyGrid(format!("{n1}x{n2}x{n3}")));
        }
        if !(x2_max.is_finite() && x2_max >= 0.0) {
            return Err(ExploreError::BadX2Max(x2_max));
        }
        Ok(Self { n1, n2, n3, x2_max })
    }

    /// Parse `N1xN2xN3`.
    pub fn parse(s: &str, x2_max: f64) -> Result<Self, ExploreError> {
        let parts: Vec<&str> = s.split(['x', 'X']).collect();
        if parts.len() != 3 {
            return Err(ExploreError::BadGrid(s.into()));
        }
        let n: Result<Vec<usize>, _> = parts.iter().map(|p| p.trim().parse::<usize>()).collect();
        let n = n.map_err(|_| ExploreError::BadGrid(s.into()))?;
        Self::new(n[0], n[1], n[2], x2_max)
    }

    pub fn cells(&self) -> usize {
        self.n1 * self.n2 * self.n3
    }

    pub fn x1(&self, i: usize) -> f64 {
        -PI + 2.0 * PI * i as f64 / self.n1 as f64
    }
    /// The x2 slice shown by default: x2 = 0 for an odd `n2` (the middle one).
    pub fn centre_slice(&self) -> usize {
        self.n2 / 2
    }
    pub fn x2(&self, j: usize) -> f64 {
        if self.n2 == 1 {
            0.0
        } else {
            -self.x2_max + 2.0 * self.x2_max * j as f64 / (self.n2 - 1) as f64
        }
    }
    pub fn x3(&self, k: usize) -> f64 {
        let (lo, hi) = crate::mapping::X3_RANGE;
        if self.n3 == 1 {
            0.5 * (lo + hi)
        } else {
            lo + (hi - lo) * k as f64 / (self.n3 - 1) as f64
        }
    }

    /// Cell index of (i1, i2, i3): x1 fastest, then x3, then x2 (so an x2 slice is contiguous).
    pub fn index(&self, i1: usize, i2: usize, i3: usize) -> usize {
        i1 + self.n1 * (i3 + self.n3 * i2)
    }

    pub fn unindex(&self, c: usize) -> (usize, usize, usize) {
        let i1 = c % self.n1;
        let i3 = (c / self.n1) % self.n3;
        let i2 = c / (self.n1 * self.n3);
        (i1, i2, i3)
    }

    /// The x of cell `c`.
    pub fn point(&self, c: usize) -> [f64; 3] {
        let (i1, i2, i3) = self.unindex(c);
        [self.x1(i1), self.x2(i2), self.x3(i3)]
    }

    /// Every cell's x, in index order.
    pub fn points(&self) -> Vec<[f64; 3]> {
        self.points_in(0..self.cells())
    }

    /// The x of the cells `range`, in index order.
    pub fn points_in(&self, range: std::ops::Range<usize>) -> Vec<[f64; 3]> {
        range.map(|c| self.point(c)).collect()
    }
}

/// Indices of `m` samples of `0..n` that keep both ends, evenly spread (all when `m >= n`).
pub fn downsample_indices(n: usize, m: Option<usize>) -> Vec<usize> {
    match m {
        Some(m) if m >= 2 && m < n => {
            let mut v: Vec<usize> = (0..m)
                .map(|i| ((i as f64) * (n - 1) as f64 / (m - 1) as f64).round() as usize)
                .collect();
            v.dedup();
            v
        }
        _ => (0..n).collect(),
    }
}
