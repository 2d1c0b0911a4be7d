//! Harmonic inpainting: the pixels of a hole filled from the surrounding surface.
//!
//! Math. The filled values `x` are the discrete harmonic function on the hole (the 5-point
//! Laplacian, 4-connected pixels): for every hole pixel `i`, `deg_i x_i - sum_{j ~ i, j in hole}
//! x_j = sum_{j ~ i, j known} f_j`, where `deg_i` counts the neighbours that take part, the known
//! ones `f_j` (Dirichlet: the photo's own values around the hole) and the hole's own. A neighbour
//! that is neither (outside the image, removed and blackened, or not of the surface being filled)
//! does not take part: a zero normal derivative there (Neumann), so that no black of a removed
//! part or of the sky bleeds in. Each 4-connected component of the hole that touches a known
//! pixel is a symmetric positive definite system (irreducibly diagonally dominant), solved per
//! channel by conjugate gradients from zero to a residual of [`TOL`] times the right-hand side's
//! norm; a component with no known neighbour cannot be filled and is set to 0 (counted). The
//! values are rounded and clipped to `0..=255`. Harmonic filling is the minimiser of the Dirichlet
//! energy `sum |grad x|^2` with the boundary values: smooth, no new extremes (maximum principle),
//! the right fill for small holes on a smoothly shaded surface such as a dot on the regolith.
//!
//! No crate fills holes this way at this size of dependency (the `imageproc` crate has no
//! inpainting; OpenCV's `cv::inpaint`, Telea's fast-marching method, needs the C++ library), so it
//! is written here; the outside check `scripts/check_masks.py` compares it with OpenCV's Telea on
//! the same holes.

/// Relative residual at which conjugate gradients stop.
pub const TOL: f64 = 1e-10;

/// How a fill went.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct FillReport {
    /// Hole pixels filled from known neighbours.
    pub filled: usize,
    /// Hole pixels of components without any known neighbour (set to 0).
    pub unreachable: usize,
    /// Components solved.
    pub components: usize,
    /// Most conjugate-gradient iterations of one component and channel.
    pub max_iterations: usize,
}

/// Fill the pixels where `hole` is set in `img` (row-major, `channels` interleaved values per
/// pixel, `width x height`) with the harmonic function of the values at the pixels where `known`
/// is set (module documentation). `hole` and `known` must not overlap; pixels in neither are left
/// as they are and take no part.
pub fn harmonic_fill(
    img: &mut [u8],
    width: usize,
    height: usize,
    channels: usize,
    hole: &[bool],
    known: &[bool],
) -> FillReport {
    let n = width * height;
    assert!(img.len() == n * channels && hole.len() == n && known.len() == n);
    let mut report = FillReport::default();
    let mut seen = vec![false; n];
    let neighbours = |i: usize| {
        let (u, v) = (i % width, i / width);
        let mut out = [usize::MAX; 4];
        if u > 0 {
            out[0] = i - 1;
        }
        if u + 1 < width {
            out[1] = i + 1;
        }
        if v > 0 {
            out[2] = i - width;
        }
        if v + 1 < height {
            out[3] = i + width;
        }
        out
    };
    for start in 0..n {
        if !hole[start] || seen[start] {
            continue;
        }
        // The 4-connected component of the hole, in breadth-first order from `start`.
        let mut comp = vec![start];
        seen[start] = true;
        let mut head = 0;
        while head < comp.len() {
            let i = comp[head];
            head += 1;
            for j in neighbours(i) {
                if j != usize::MAX && hole[j] && !seen[j] {
                    seen[j] = true;
                    comp.push(j);
                }
            }
        }
        let index: std::collections::HashMap<usize, usize> = comp.iter().enumerate().map(|(k, &i)| (i, k)).collect();
        // Per unknown: its hole neighbours, its known neighbours, its degree.
        let mut links: Vec<[usize; 4]> = Vec::with_capacity(comp.len());
        let mut deg = Vec::with_capacity(comp.len());
        let mut sources: Vec<Vec<usize>> = Vec::with_capacity(comp.len());
        let mut touches = false;
        for &i in &comp {
            let mut l = [usize::MAX; 4];
            let mut d = 0.0;
            let mut src = Vec::new();
            for (s, j) in neighbours(i).into_iter().enumerate() {
                if j == usize::MAX {
                    continue;
                }
                if hole[j] {
                    l[s] = index[&j];
                    d += 1.0;
                } else if known[j] {
                    src.push(j);
                    d += 1.0;
                }
            }
            touches |= !src.is_empty();
            links.push(l);
            deg.push(d);
            sources.push(src);
        }
        if !touches {
            for &i in &comp {
                img[i * channels..(i + 1) * channels].fill(0);
            }
            report.unreachable += comp.len();
            continue;
        }
        report.components += 1;
        report.filled += comp.len();
        for ch in 0..channels {
            let b: Vec<f64> = sources
                .iter()
                .map(|src| src.iter().map(|&j| img[j * channels + ch] as f64).sum())
                .collect();
            let apply = |x: &[f64], out: &mut [f64]| {
                for k in 0..x.len() {
                    let mut acc = deg[k] * x[k];
                    for &m in &links[k] {
                        if m != usize::MAX {
                            acc -= x[m];
                        }
                    }
                    out[k] = acc;
                }
            };
            let (x, it) = conjugate_gradients(&b, apply);
            report.max_iterations = report.max_iterations.max(it);
            for (k, &i) in comp.iter().enumerate() {
                img[i * channels + ch] = x[k].round().clamp(0.0, 255.0) as u8;
            }
        }
    }
    report
}

/// Solve `A x = b` for a symmetric positive definite `A` given as `apply(x, A x)`, from `x = 0`,
/// to `|r| <= TOL |b|` (at most `10 len + 100` iterations): `x` and the iterations.
fn conjugate_gradients(b: &[f64], apply: impl Fn(&[f64], &mut [f64])) -> (Vec<f64>, usize) {
    let len = b.len();
    let mut x = vec![0.0; len];
    let mut r = b.to_vec();
    let mut p = r.clone();
    let mut ap = vec![0.0; len];
    let dot = |a: &[f64], c: &[f64]| a.iter().zip(c).map(|(u, v)| u * v).sum::<f64>();
    let bn = dot(b, b).sqrt();
    let mut rr = dot(&r, &r);
    if bn == 0.0 {
        return (x, 0);
    }
    let mut it = 0;
    while rr.sqrt() > TOL * bn && it < 10 * len + 100 {
        apply(&p, &mut ap);
        let alpha = rr / dot(&p, &ap);
        for k in 0..len {
            x[k] += alpha * p[k];
            r[k] -= alpha * ap[k];
        }
        let next = dot(&r, &r);
        let beta = next / rr;
        rr = next;
        for k in 0..len {
            p[k] = r[k] + beta * p[k];
        }
        it += 1;
    }
    (x, it)
}

/// Squared Euclidean distance of every pixel to the nearest pixel where `set` holds (`f64::INFINITY`
/// when none): the exact transform of Felzenszwalb and Huttenlocher (lower envelope of parabolas,
/// columns then rows).
pub fn distance_squared(set: &[bool], width: usize, height: usize) -> Vec<f64> {
    let big = 1e20;
    let mut f: Vec<f64> = set.iter().map(|&s| if s { 0.0 } else { big }).collect();
    let mut buf_in = vec![0.0; width.max(height)];
    let mut buf_out = vec![0.0; width.max(height)];
    for u in 0..width {
        for v in 0..height {
            buf_in[v] = f[v * width + u];
        }
        edt_1d(&buf_in[..height], &mut buf_out[..height]);
        for v in 0..height {
            f[v * width + u] = buf_out[v];
        }
    }
    for v in 0..height {
        buf_in[..width].copy_from_slice(&f[v * width..(v + 1) * width]);
        edt_1d(&buf_in[..width], &mut buf_out[..width]);
        f[v * width..(v + 1) * width].copy_from_slice(&buf_out[..width]);
    }
    f.iter()
        .map(|&d| if d >= big * 0.5 { f64::INFINITY } else { d })
        .collect()
}

/// One-dimensional squared distance transform of the sampled function `f` into `d`.
fn edt_1d(f: &[f64], d: &mut [f64]) {
    let n = f.len();
    if n == 0 {
        return;
    }
    let mut v = vec![0usize; n];
    let mut z = vec![0.0f64; n + 1];
    let mut k = 0usize;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    let s_of = |q: usize, p: usize| ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64));
    for q in 1..n {
        // z[0] = -inf ends the search.
        let mut s = s_of(q, v[k]);
        while s <= z[k] {
            k -= 1;
            s = s_of(q, v[k]);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    k = 0;
    for (q, out) in d.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        let dq = q as f64 - p as f64;
        *out = dq * dq + f[p];
    }
}

/// `set` grown by `radius` pixels: every pixel within Euclidean distance `radius` of a set pixel.
pub fn dilate(set: &[bool], width: usize, height: usize, radius: u32) -> Vec<bool> {
    if radius == 0 {
        return set.to_vec();
    }
    let r2 = (radius as f64) * (radius as f64);
    distance_squared(set, width, height).iter().map(|&d| d <= r2).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_linear_ramp_is_filled_exactly() {
        // A harmonic function (linear in u) is reproduced inside any hole.
        let (w, h) = (20, 12);
        let mut img: Vec<u8> = (0..w * h).map(|i| (10 * (i % w)) as u8).collect();
        let truth = img.clone();
        let hole: Vec<bool> = (0..w * h)
            .map(|i| (5..12).contains(&(i % w)) && (3..9).contains(&(i / w)))
            .collect();
        for (p, &hl) in img.iter_mut().zip(&hole) {
            if hl {
                *p = 0;
            }
        }
        let known: Vec<bool> = hole.iter().map(|h| !h).collect();
        let r = harmonic_fill(&mut img, w, h, 1, &hole, &known);
        assert_eq!((r.filled, r.unreachable, r.components), (42, 0, 1));
        assert_eq!(img, truth);
    }

    #[test]
    fn neumann_sides_do_not_pull_and_isolated_holes_are_zero() {
        // A hole whose only known neighbours are on one side gets that side's value everywhere.
        let (w, h) = (6, 1);
        let mut img = vec![200, 0, 0, 0, 0, 9];
        let hole = vec![false, true, true, true, false, false];
        let known = vec![true, false, false, false, false, false];
        harmonic_fill(&mut img, w, h, 1, &hole, &known);
        assert_eq!(img, vec![200, 200, 200, 200, 0, 9]);
        let mut img = vec![7, 7, 7];
        let r = harmonic_fill(&mut img, 3, 1, 1, &[false, true, false], &[false; 3]);
        assert_eq!((img[1], r.unreachable), (0, 1));
    }

    #[test]
    fn distance_transform_is_euclidean() {
        let (w, h) = (9, 7);
        let mut set = vec![false; w * h];
        set[3 * w + 4] = true;
        let d = distance_squared(&set, w, h);
        for v in 0..h {
            for u in 0..w {
                let e = (u as f64 - 4.0).powi(2) + (v as f64 - 3.0).powi(2);
                assert_eq!(d[v * w + u], e, "({u}, {v})");
            }
        }
        let grown = dilate(&set, w, h, 2);
        assert_eq!(grown.iter().filter(|&&g| g).count(), 13);
        assert!(distance_squared(&[false; 4], 2, 2).iter().all(|d| d.is_infinite()));
    }
}
