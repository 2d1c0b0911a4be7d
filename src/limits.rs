//! Size and range limits of command-line inputs, checked before anything is allocated.
//!
//! - Explorer grid `N1xN2xN3`: every count in `1..=MAX_GRID_AXIS`, the cell count computed with
//!   checked 64-bit arithmetic, `grid.csv` estimated as `cells * CSV_BYTES_PER_CELL` against
//!   [`MAX_GRID_CSV_BYTES`] ([`check_grid`]), and the memory the exploration holds against
//!   [`MAX_GRID_BYTES`] ([`check_grid_memory`]): a dense exploration streams and holds
//!   O(one x2 slice), `n1 n3 * SLICE_BYTES_PER_CELL`; an adaptive one holds every cell,
//!   `cells * ADAPTIVE_BYTES_PER_CELL`.
//! - Camera images `width x height`: each side in `1..=MAX_IMAGE_SIDE` and the RGB frame
//!   (`3 width height` bytes) under [`MAX_IMAGE_BYTES`].
//! - Length scale: in `(0, 1]` (a facility is never larger than the mission).
//! - `--downsample M`: at least 2 (both ends of the leg are kept).

/// A limit that an input exceeds; the message names the flag or field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct LimitError {
    pub field: String,
    pub message: String,
}

fn err(field: &str, message: String) -> LimitError {
    LimitError {
        field: field.into(),
        message,
    }
}

/// Largest count along one grid axis.
pub const MAX_GRID_AXIS: u64 = 100_000;
/// Bytes a dense exploration holds per cell of one x2 slice (`n1 n3` cells): the three slices
/// of the minima window and the two slices kept for the maps (24 B a cell each), two labels and a
/// union-find node of the basins (48 B); about 180 B, rounded up.
pub const SLICE_BYTES_PER_CELL: u64 = 256;
/// Bytes an adaptive exploration holds per grid cell: the summary of an evaluated cell
/// (`Option<CellSummary>`, 104 B), its verdict and the refinement's marks, rounded up.
pub const ADAPTIVE_BYTES_PER_CELL: u64 = 256;
/// Memory budget of one exploration [bytes] (2 GiB).
pub const MAX_GRID_BYTES: u64 = 2 << 30;
/// Bytes of `grid.csv` per cell (14 numbers; 243 B measured on a 1M-cell grid), rounded up.
pub const CSV_BYTES_PER_CELL: u64 = 256;
/// Largest `grid.csv` an exploration may write [bytes] (64 GiB: 256 Mi cells).
pub const MAX_GRID_CSV_BYTES: u64 = 64 << 30;
/// Largest camera image side [px].
pub const MAX_IMAGE_SIDE: u64 = 16_384;
/// Memory budget of one RGB frame [bytes] (256 MiB, e.g. 8192 x 8192 x 3 = 192 MiB).
pub const MAX_IMAGE_BYTES: u64 = 256 << 20;

fn gib(bytes: u64) -> String {
    format!("{:.1} GiB", bytes as f64 / (1u64 << 30) as f64)
}

/// Parse and check a grid `N1xN2xN3`; returns the three counts.
pub fn check_grid(spec: &str) -> Result<[usize; 3], LimitError> {
    let parts: Vec<&str> = spec.split(['x', 'X']).collect();
    if parts.len() != 3 {
        return Err(err(
            "--grid",
            format!("`{spec}` is not N1xN2xN3 (three positive counts, e.g. 72x3x33)"),
        ));
    }
    let mut n = [0u64; 3];
    for (k, p) in parts.iter().enumerate() {
        n[k] = p.trim().parse::<u64>().map_err(|_| {
            err(
                "--grid",
                format!("`{}` (N{}) is not a positive whole number in `{spec}`", p.trim(), k + 1),
            )
        })?;
        if n[k] == 0 {
            return Err(err(
                "--grid",
                format!(
                    "N{} = 0 in `{spec}`: the grid needs at least one cell along each axis",
                    k + 1
                ),
            ));
        }
        if n[k] > MAX_GRID_AXIS {
            return Err(err(
                "--grid",
                format!("N{} = {} must lie in 1..={MAX_GRID_AXIS}", k + 1, n[k]),
            ));
        }
    }
    let cells = n[0].checked_mul(n[1]).and_then(|c| c.checked_mul(n[2]));
    let max_cells = MAX_GRID_CSV_BYTES / CSV_BYTES_PER_CELL;
    match cells {
        Some(c) if c <= max_cells => Ok([n[0] as usize, n[1] as usize, n[2] as usize]),
        _ => Err(err(
            "--grid",
            format!(
                "{spec} has {} cells, a grid.csv of about {}; the limit is {max_cells} cells ({})",
                cells.map_or("too many".to_string(), |c| c.to_string()),
                gib(cells.unwrap_or(u64::MAX).saturating_mul(CSV_BYTES_PER_CELL)),
                gib(MAX_GRID_CSV_BYTES)
            ),
        )),
    }
}

/// Check the memory an exploration of the grid `n` ([`check_grid`]) holds: dense, one x2 slice
/// (`n1 n3` cells) at [`SLICE_BYTES_PER_CELL`]; adaptive, every cell at
/// [`ADAPTIVE_BYTES_PER_CELL`]; against [`MAX_GRID_BYTES`].
pub fn check_grid_memory(n: [usize; 3], adaptive: bool) -> Result<(), LimitError> {
    let [n1, n2, n3] = n.map(|v| v as u64);
    let (bytes, what) = if adaptive {
        (
            n1.saturating_mul(n2)
                .saturating_mul(n3)
                .saturating_mul(ADAPTIVE_BYTES_PER_CELL),
            "an adaptive exploration holds every cell",
        )
    } else {
        (
            n1.saturating_mul(n3).saturating_mul(SLICE_BYTES_PER_CELL),
            "a dense exploration holds one x2 slice of N1 x N3 cells",
        )
    };
    if bytes <= MAX_GRID_BYTES {
        Ok(())
    } else {
        Err(err(
            "--grid",
            format!(
                "{n1}x{n2}x{n3}: {what}, about {}; the limit is {}",
                gib(bytes),
                gib(MAX_GRID_BYTES)
            ),
        ))
    }
}

/// Check a camera image size (`field` names it in the message).
pub fn check_image(width: u64, height: u64, field: &str) -> Result<(), LimitError> {
    for (name, v) in [("width", width), ("height", height)] {
        if v == 0 || v > MAX_IMAGE_SIDE {
            return Err(err(
                field,
                format!("image {name} {v} px must lie in 1..={MAX_IMAGE_SIDE}"),
            ));
        }
    }
    let bytes = 3 * width * height;
    if bytes > MAX_IMAGE_BYTES {
        return Err(err(
            field,
            format!(
                "a {width} x {height} RGB frame needs {} MiB; the limit is {} MiB",
                bytes >> 20,
                MAX_IMAGE_BYTES >> 20
            ),
        ));
    }
    Ok(())
}

/// Check a length scale: finite and in `(0, 1]`.
pub fn check_scale(scale: f64, field: &str) -> Result<f64, LimitError> {
    if scale.is_finite() && scale > 0.0 && scale <= 1.0 {
        Ok(scale)
    } else {
        Err(err(
            field,
            format!("length scale {} must lie in (0, 1], e.g. 1/2000", short(scale)),
        ))
    }
}

/// A number in plain notation when moderate, in exponent notation otherwise.
fn short(v: f64) -> String {
    if v == 0.0 || (1e-6..1e6).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Check `--downsample M`: `M >= 2` (both ends of a leg are kept).
pub fn check_downsample(m: Option<usize>) -> Result<Option<usize>, LimitError> {
    match m {
        Some(m) if m < 2 => Err(err(
            "--downsample",
            format!("{m} samples: give at least 2 (both ends of a leg are kept), or leave it out"),
        )),
        other => Ok(other),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_limits() {
        assert_eq!(check_grid("72x3x33").unwrap(), [72, 3, 33]);
        for bad in [
            "5000x500x500",
            "4294967296x4294967296x1",
            "0x1x1",
            "1x1",
            "axbxc",
            "-1x2x3",
        ] {
            let e = check_grid(bad).unwrap_err();
            assert_eq!(e.field, "--grid", "{bad}");
        }
        // 1.25e9 cells: a grid.csv of about 300 GiB.
        assert!(check_grid("5000x500x500").unwrap_err().message.contains("grid.csv"));
        // 4M cells stream (a dense exploration holds one 100 x 100 slice) ...
        let n = check_grid("100x400x100").unwrap();
        assert!(check_grid_memory(n, false).is_ok());
        // ... but an adaptive one holds every cell, and a huge slice is refused either way.
        let n = check_grid("3000x1x3000").unwrap();
        assert!(check_grid_memory(n, false).unwrap_err().message.contains("x2 slice"));
        let n = check_grid("1000x10x1000").unwrap();
        assert!(check_grid_memory(n, false).is_ok());
        assert!(check_grid_memory(n, true).unwrap_err().message.contains("adaptive"));
        assert!(std::mem::size_of::<Option<crate::constraints::CellSummary>>() as u64 + 8 <= ADAPTIVE_BYTES_PER_CELL);
    }

    #[test]
    fn image_scale_and_downsample_limits() {
        assert!(check_image(1280, 1024, "camera").is_ok());
        assert!(check_image(4294967295, 4294967295, "camera").is_err());
        assert!(check_image(16_000, 16_000, "camera").is_err());
        assert!(check_image(0, 10, "camera").is_err());
        assert!(check_scale(1.0 / 2000.0, "--scale").is_ok());
        for s in [0.0, -1.0, 1e300, f64::NAN, f64::INFINITY, 1.5] {
            assert!(check_scale(s, "--scale").is_err(), "{s}");
        }
        assert!(check_downsample(Some(0)).is_err());
        assert!(check_downsample(Some(1)).is_err());
        assert_eq!(check_downsample(Some(2)), Ok(Some(2)));
        assert_eq!(check_downsample(None), Ok(None));
    }
}
