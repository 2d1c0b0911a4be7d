//! Camera model: pinhole intrinsics with OpenCV Brown–Conrady distortion (k1, k2, p1, p2, k3).
//!
//! Frame C is OpenCV's (x right, y down, z along the boresight); pixel coordinates have their
//! origin at the centre of the top-left pixel.
//!
//! Projection is OpenCV's `projectPoints` with zero extrinsics: `(x, y) = (X/Z, Y/Z)`, Brown–Conrady
//! distortion ([`CameraModel::distort`]), then `u = fx xd + cx`, `v = fy yd + cy` (no skew).
//! [`CameraModel::undistort`] inverts the distortion by Newton's method and reports convergence.
//!
//! The synthetic frame (thesis fig. 3) is what ray casting every pixel gives
//! ([`render_frame_traced`], the reference): the undistorted viewing rays (`n x n` per pixel
//! with [`CameraModel::ray_table_supersampled`], averaged in linear radiance: anti-aliasing by
//! supersampling) are intersected with the mockup [`Shape`] (the analytic ellipsoid, a seeded
//! procedurally cratered mesh, or an OBJ shape model; in the target frame T, scaled by dL) on a
//! black background. The lamp is collimated along `s`. [`crate::raster::render_frame_shape`] (what the dataset
//! uses) computes the same image of a mesh through a z-buffer and a shadow map
//! ([`crate::raster`]): the same bytes on every view tested (`fast_frames_match_the_ray_tracer`).
//!
//! Photometry ([`Photometry`]): by default the Lommel–Seeliger law used for dark, low-albedo small
//! bodies, `I = albedo · μ0 / (μ0 + μ)` with `μ0 = n·s` (incidence) and `μ = n·e` (emission,
//! `e` towards the camera): `albedo / 2` at normal incidence and emission, at most `albedo`
//! (grazing emission), so nothing clips; it has no limb darkening, as asteroid images show. No phase function: every pixel of a
//! frame has the same phase angle, so it would only rescale the frame. Lambert
//! (`albedo · μ0`) is kept as an option. On meshes a shadow ray towards the lamp makes crater
//! walls and boulders cast shadows on the body itself.
//!
//! Lamp distance and exposure (docs/method.md §13, Light). The lamp is point-like, so the irradiance at
//! the target falls as `1/d^2` with its distance `d` from the lamp; a frame at `d` needs the
//! exposure `(d / d_ref)^2` times that at the reference distance `d_ref` for the same
//! brightness. Both are explicit per-frame settings: [`RenderOptions::irradiance`] `(d_ref / d)^2`
//! scales the lamp-lit term of [`radiance`], [`RenderOptions::exposure`] (the exposure factor)
//! scales what the sensor records before it clips ([`recorded`]). With both, a frame at `d`
//! renders like the one at `d_ref` up to rounding (at most one grey level); with the falloff
//! alone it is `(d_ref / d)^2` as bright. Both default to 1 (the target at `d_ref`, the
//! reference exposure), which leaves every frame of a constant-distance leg as it was.
//!
//! LEDs ([`LedSpec`]) are fiducial markers of the lab mockup: small light sources fixed in T,
//! by default six ([`LedSpec::default_pattern`]: an asymmetric triangle of three near each end
//! of the long axis, on the surface, lifted 1 % of the smallest semi-axis, facing outwards), so
//! that a pattern seen in a real frame fixes the mockup's attitude without ambiguity and a pose
//! estimate on the lab's images can be checked against the labels (each label lists every
//! LED's pixel and visibility). They are drawn as 3 px white discs where they face the camera and
//! the body does not hide them, on the unlit side too (an LED emits; it is not lit by the lamp),
//! which is why one can seem to float in black space. `dataset --no-leds` leaves them out of
//! frames and labels. The projected target centre's distance from
//! the principal point is the pointing error [px]; a red cross marks it only when asked
//! ([`RenderOptions::centre_marker`], `dataset --overlay`), so training frames carry no
//! markers. The whole scene (the plug, robot 2's links, the cage, the lamp, their shadows) and the
//! per-pixel masks come from [`crate::raster::render_scene`] ([`crate::scene`]); a mockup-only scene gives the
//! same frame. Not modelled: the lamp's finite distance beyond the falloff of its irradiance at the target centre (the light
//! stays collimated and uniform over the body), blur and noise.

/// Intrinsics and distortion of the navigation camera (part of the facility configuration).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraModel {
    /// Focal lengths [px].
    pub fx: f64,
    pub fy: f64,
    /// Principal point [px].
    pub cx: f64,
    pub cy: f64,
    /// Image size [px].
    pub width: u32,
    pub height: u32,
    /// Radial (k1, k2, k3) and tangential (p1, p2) distortion, OpenCV order k1, k2, p1, p2, k3.
    pub k1: f64,
    pub k2: f64,
    pub p1: f64,
    pub p2: f64,
    pub k3: f64,
}

impl Default for CameraModel {
    /// A 1024 x 1024 camera with a 30 deg field of view and mild barrel distortion (assumed).
    fn default() -> Self {
        let f = 512.0 / (15.0f64.to_radians().tan());
        Self {
            fx: f,
            fy: f,
            cx: 511.5,
            cy: 511.5,
            width: 1024,
            height: 1024,
            k1: -0.05,
            k2: 0.01,
            p1: 0.0005,
            p2: -0.0003,
            k3: 0.0,
        }
    }
}

use crate::io::{write_atomic, IoError};
use crate::rotation::Pose;
pub use crate::shape::Shape;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;
use std::path::Path;

/// Residual (in normalised image coordinates) below which [`CameraModel::undistort`] stops;
/// about 1e-11 px for the default camera.
pub const UNDISTORT_TOL: f64 = 1e-14;
/// Iteration cap of [`CameraModel::undistort`].
pub const UNDISTORT_MAX_ITER: u32 = 50;

/// Result of [`CameraModel::undistort`]: the ideal (undistorted) normalised coordinates and how
/// the iteration went.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Undistorted {
    /// Ideal normalised coordinates `x = X/Z`, `y = Y/Z`.
    pub x: f64,
    pub y: f64,
    /// Newton iterations used.
    pub iterations: u32,
    /// `|distort(x, y) - (xd, yd)|` at the returned point.
    pub residual: f64,
    /// Residual below [`UNDISTORT_TOL`] (scaled by `max(1, |(xd, yd)|)`) *and* the point on the
    /// principal branch of the polynomial (positive radial factor, Jacobian with positive
    /// determinant and trace), not on its folded-back part.
    pub converged: bool,
}

/// A camera model that cannot be used ([`CameraModel::validate`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CameraError {
    #[error("camera parameters must be finite, got {0:?}")]
    NotFinite(Box<CameraModel>),
    /// Focal lengths [px] not positive.
    #[error("focal lengths must be > 0, got fx = {fx}, fy = {fy}")]
    Focal { fx: f64, fy: f64 },
    /// An image side of 0 px.
    #[error("image size must be > 0, got {width} x {height}")]
    EmptyImage { width: u32, height: u32 },
    /// An image larger than the limits.
    #[error(transparent)]
    Limit(#[from] crate::limits::LimitError),
}

impl CameraModel {
    /// OpenCV `cameraMatrix` `[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]` (rows).
    pub fn camera_matrix(&self) -> [[f64; 3]; 3] {
        [[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]]
    }

    /// OpenCV `distCoeffs` in OpenCV order `(k1, k2, p1, p2, k3)`.
    pub fn dist_coeffs(&self) -> [f64; 5] {
        [self.k1, self.k2, self.p1, self.p2, self.k3]
    }

    /// Check that the intrinsics describe a usable camera.
    pub fn validate(&self) -> Result<(), CameraError> {
        let all = [
            self.fx, self.fy, self.cx, self.cy, self.k1, self.k2, self.p1, self.p2, self.k3,
        ];
        if !all.iter().all(|v| v.is_finite()) {
            return Err(CameraError::NotFinite(Box::new(self.clone())));
        }
        if !(self.fx > 0.0 && self.fy > 0.0) {
            return Err(CameraError::Focal {
                fx: self.fx,
                fy: self.fy,
            });
        }
        if self.width == 0 || self.height == 0 {
            return Err(CameraError::EmptyImage {
                width: self.width,
                height: self.height,
            });
        }
        crate::limits::check_image(self.width as u64, self.height as u64, "width/height")?;
        Ok(())
    }

    /// Brown–Conrady distortion of ideal normalised coordinates (OpenCV `projectPoints` model):
    /// `r2 = x^2 + y^2`, `R = 1 + k1 r2 + k2 r2^2 + k3 r2^3`,
    /// `xd = x R + 2 p1 x y + p2 (r2 + 2 x^2)`, `yd = y R + p1 (r2 + 2 y^2) + 2 p2 x y`.
    pub fn distort(&self, xn: f64, yn: f64) -> [f64; 2] {
        let r2 = xn * xn + yn * yn;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        [
            xn * radial + 2.0 * self.p1 * xn * yn + self.p2 * (r2 + 2.0 * xn * xn),
            yn * radial + self.p1 * (r2 + 2.0 * yn * yn) + 2.0 * self.p2 * xn * yn,
        ]
    }

    /// Distortion and its Jacobian `d(xd, yd)/d(x, y)` (rows).
    fn distort_jacobian(&self, x: f64, y: f64) -> ([f64; 2], [[f64; 2]; 2]) {
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        let dr = self.k1 + r2 * (2.0 * self.k2 + 3.0 * self.k3 * r2);
        let d = self.distort(x, y);
        let off = 2.0 * x * y * dr + 2.0 * self.p1 * x + 2.0 * self.p2 * y;
        let j = [
            [radial + 2.0 * x * x * dr + 2.0 * self.p1 * y + 6.0 * self.p2 * x, off],
            [off, radial + 2.0 * y * y * dr + 6.0 * self.p1 * y + 2.0 * self.p2 * x],
        ];
        (d, j)
    }

    /// Invert [`CameraModel::distort`]: Newton's method with the analytic Jacobian (step halving
    /// when the residual grows), started from the distorted point. Converges quadratically inside
    /// the invertible region; the result says whether it converged.
    pub fn undistort(&self, xd: f64, yd: f64) -> Undistorted {
        let tol = UNDISTORT_TOL * (xd * xd + yd * yd).sqrt().max(1.0);
        let resid = |x: f64, y: f64| {
            let d = self.distort(x, y);
            ((d[0] - xd).powi(2) + (d[1] - yd).powi(2)).sqrt()
        };
        let (mut x, mut y) = (xd, yd);
        let mut res = resid(x, y);
        let mut it = 0;
        while res > tol && it < UNDISTORT_MAX_ITER {
            it += 1;
            let (d, j) = self.distort_jacobian(x, y);
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            if det.abs() < 1e-300 || !det.is_finite() {
                break;
            }
            let (ex, ey) = (d[0] - xd, d[1] - yd);
            let sx = (j[1][1] * ex - j[0][1] * ey) / det;
            let sy = (-j[1][0] * ex + j[0][0] * ey) / det;
            let mut step = 1.0;
            loop {
                let (nx, ny) = (x - step * sx, y - step * sy);
                let nr = resid(nx, ny);
                if nr < res || step < 1e-6 {
                    x = nx;
                    y = ny;
                    res = nr;
                    break;
                }
                step *= 0.5;
            }
        }
        // Principal branch: the radial factor is positive and the Jacobian has positive
        // determinant and trace (near the identity); a solution on the folded-back part of the
        // polynomial has both eigenvalues negative.
        let (_, j) = self.distort_jacobian(x, y);
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        let principal = det > 0.0 && j[0][0] + j[1][1] > 0.0 && radial > 0.0;
        Undistorted {
            x,
            y,
            iterations: it,
            residual: res,
            converged: res <= tol && principal && x.is_finite() && y.is_finite(),
        }
    }

    /// Distorted normalised coordinates to pixels: `u = fx xd + cx`, `v = fy yd + cy`.
    pub fn to_pixel(&self, xd: f64, yd: f64) -> [f64; 2] {
        [self.fx * xd + self.cx, self.fy * yd + self.cy]
    }

    /// Pixels to distorted normalised coordinates (inverse of [`CameraModel::to_pixel`]).
    pub fn from_pixel(&self, u: f64, v: f64) -> [f64; 2] {
        [(u - self.cx) / self.fx, (v - self.cy) / self.fy]
    }

    /// Project a point given in C [m] to pixels (OpenCV `projectPoints` with zero extrinsics).
    /// `None` when the point is not in front of the camera (`z <= 0`). Points far outside the
    /// field of view are projected by the same polynomial, as OpenCV does; check the image bounds.
    pub fn project(&self, p_c: Vector3<f64>) -> Option<[f64; 2]> {
        if p_c.z.is_nan() || p_c.z <= 0.0 {
            return None;
        }
        let d = self.distort(p_c.x / p_c.z, p_c.y / p_c.z);
        Some(self.to_pixel(d[0], d[1]))
    }

    /// Unit viewing ray in C through pixel `(u, v)` and the undistortion report.
    pub fn pixel_ray(&self, u: f64, v: f64) -> (Vector3<f64>, Undistorted) {
        let d = self.from_pixel(u, v);
        let und = self.undistort(d[0], d[1]);
        (Vector3::new(und.x, und.y, 1.0).normalize(), und)
    }

    /// Whether pixel coordinates lie on the sensor (pixel centres at integers, so the sensor spans
    /// `[-0.5, width - 0.5] x [-0.5, height - 0.5]`).
    pub fn in_image(&self, px: [f64; 2]) -> bool {
        px[0] >= -0.5 && px[1] >= -0.5 && px[0] <= self.width as f64 - 0.5 && px[1] <= self.height as f64 - 0.5
    }

    /// Viewing rays of every pixel centre (row-major), computed once and reused for many frames.
    pub fn ray_table(&self) -> RayTable {
        self.ray_table_supersampled(1)
    }

    /// Viewing rays of `n x n` sub-pixel points per pixel (a regular grid at offsets
    /// `(i + 0.5)/n - 0.5` px from the pixel centre), row-major by pixel; `n = 1` is the pixel
    /// centres. Frames rendered from it average the sub-pixel radiances (anti-aliasing).
    pub fn ray_table_supersampled(&self, n: u32) -> RayTable {
        let n = n.max(1) as usize;
        let (w, h) = (self.width as usize, self.height as usize);
        let offs: Vec<f64> = (0..n).map(|i| (i as f64 + 0.5) / n as f64 - 0.5).collect();
        let rows: Vec<(Vec<Vector3<f64>>, usize)> = (0..h)
            .into_par_iter()
            .map(|v| {
                let mut fails = 0;
                let mut row = Vec::with_capacity(w * n * n);
                for u in 0..w {
                    for dv in &offs {
                        for du in &offs {
                            let (ray, und) = self.pixel_ray(u as f64 + du, v as f64 + dv);
                            if und.converged {
                                row.push(ray);
                            } else {
                                fails += 1;
                                row.push(Vector3::zeros());
                            }
                        }
                    }
                }
                (row, fails)
            })
            .collect();
        let failures = rows.iter().map(|r| r.1).sum();
        let rays: Vec<Vector3<f64>> = rows.into_iter().flat_map(|r| r.0).collect();
        let max_ideal_radius = rays
            .iter()
            .filter(|r| r.z > 0.0)
            .map(|r| (r.x * r.x + r.y * r.y).sqrt() / r.z)
            .fold(0.0, f64::max);
        RayTable {
            camera: self.clone(),
            rays,
            failures,
            samples: n as u32,
            max_ideal_radius,
        }
    }
}

/// Unit viewing rays in C of every pixel centre of one camera; a zero vector marks a pixel whose
/// undistortion did not converge (rendered as background and counted).
#[derive(Debug, Clone)]
pub struct RayTable {
    pub camera: CameraModel,
    pub rays: Vec<Vector3<f64>>,
    /// Sub-pixel rays whose undistortion did not converge.
    pub failures: usize,
    /// Sub-pixel grid per axis (`samples^2` rays per pixel).
    pub samples: u32,
    /// Largest ideal (undistorted) radius `sqrt(x^2 + y^2)` of the rays, `x = X/Z`, `y = Y/Z`.
    pub max_ideal_radius: f64,
}

/// One LED (or reflective dot) fixed in the target frame T.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LedSpec {
    /// Position in T [m, facility scale].
    pub position: [f64; 3],
    /// Emission axis in T: the LED is seen only from the half-space it faces. Zero: seen from
    /// every direction (occlusion by the mockup still applies).
    pub normal: [f64; 3],
    /// Drawn disc radius [px].
    pub radius_px: f64,
    /// Drawn colour.
    pub color: [u8; 3],
}

impl Default for LedSpec {
    fn default() -> Self {
        Self {
            position: [0.0; 3],
            normal: [0.0; 3],
            radius_px: 3.0,
            color: [255, 255, 255],
        }
    }
}

impl LedSpec {
    /// The default pattern: six LEDs on the surface of the (scaled) mockup ellipsoid, three in an
    /// asymmetric triangle around the +x end and three in a different triangle around the -x end
    /// (away from the plug on the poles), each lifted 1 % of the smallest semi-axis off the
    /// surface along the normal and emitting along it. Asymmetric so that a detected pattern
    /// fixes the attitude without ambiguity.
    pub fn default_pattern(semi_axes: [f64; 3]) -> Vec<LedSpec> {
        let dirs = [
            [1.0, 0.3, 0.3],
            [1.0, -0.3, 0.3],
            [1.0, 0.0, -0.4],
            [-1.0, 0.35, -0.25],
            [-1.0, -0.35, -0.25],
            [-1.0, 0.1, 0.45],
        ];
        let a = Vector3::from(semi_axes);
        let lift = 0.01 * a.min();
        dirs.iter()
            .map(|d| {
                let d = Vector3::from(*d);
                let s = d.component_div(&a).norm();
                let p = d / s;
                let n = p.component_div(&a.component_mul(&a)).normalize();
                let q = p + n * lift;
                LedSpec {
                    position: [q.x, q.y, q.z],
                    normal: [n.x, n.y, n.z],
                    ..LedSpec::default()
                }
            })
            .collect()
    }
}

impl LedSpec {
    /// `pattern` moved onto the surface of `shape`: each LED to the surface point in the
    /// direction of its position from the centre, lifted by `lift` [m] along the surface normal
    /// and emitting along it (an LED whose direction misses the surface keeps its place).
    pub fn pattern_on(shape: &Shape, pattern: &[LedSpec], lift: f64) -> Vec<LedSpec> {
        pattern
            .iter()
            .map(|l| match shape.surface_point(&Vector3::from(l.position)) {
                Some((p, n)) => {
                    let q = p + n * lift;
                    LedSpec {
                        position: [q.x, q.y, q.z],
                        normal: [n.x, n.y, n.z],
                        ..l.clone()
                    }
                }
                None => l.clone(),
            })
            .collect()
    }
}

/// Where one LED appears in a frame.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LedObservation {
    /// Index in the LED list.
    pub index: usize,
    /// Position in C [m].
    pub position_c: [f64; 3],
    /// Projected pixel (`None` behind the camera).
    pub pixel: Option<[f64; 2]>,
    /// In front of the camera, on the sensor, facing the camera and not hidden by the mockup.
    pub visible: bool,
}

/// Reflectance law of the mockup surface.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Photometry {
    /// `albedo · μ0 / (μ0 + μ)` (small bodies, regolith).
    LommelSeeliger,
    /// `albedo · μ0`.
    Lambert,
}

/// Rendering settings.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RenderOptions {
    /// Albedo of the mockup (grey level of a surface facing both lamp and camera, 0..1).
    pub albedo: f64,
    /// Uniform ambient term added on the lit body (0: black shadows, as under a single lamp).
    pub ambient: f64,
    /// Reflectance law (default Lommel–Seeliger).
    pub photometry: Photometry,
    /// Cast shadows of the body on itself (meshes only; an ellipsoid cannot shadow itself).
    pub shadows: bool,
    /// Draw the target-centre marker (red cross). Off by default: training frames carry no marks.
    pub centre_marker: bool,
    /// Half-length of the marker's arms [px].
    pub marker_px: u32,
    /// Draw the LEDs.
    pub draw_leds: bool,
    /// Lamp irradiance at the target relative to that at the reference distance `d_ref`:
    /// `(d_ref / d)^2` for a target at distance `d` from the point-like lamp (the inverse-square
    /// falloff, docs/method.md §13). Scales the lamp-lit term of [`radiance`] (not the ambient term, which
    /// is not the lamp's). 1: the target at `d_ref`, as in every frame of a leg whose distance is
    /// constant.
    pub irradiance: f64,
    /// Exposure relative to the reference exposure, the frame's exposure factor `(d / d_ref)^2`
    /// (the dataset's `exposure_factor`): scales everything the sensor records from the scene
    /// before it clips ([`recorded`]). With `irradiance = (d_ref / d)^2` it gives the frame the
    /// brightness it has at `d_ref`. LEDs are drawn at their colour whatever the exposure (they
    /// are modelled as saturating the sensor). 1: the reference exposure.
    pub exposure: f64,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            albedo: 0.85,
            ambient: 0.0,
            photometry: Photometry::LommelSeeliger,
            shadows: true,
            centre_marker: false,
            marker_px: 6,
            draw_leds: true,
            irradiance: 1.0,
            exposure: 1.0,
        }
    }
}

/// A synthetic camera frame and what was measured on it.
#[derive(Debug, Clone)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    /// Row-major RGB, 8 bits per channel.
    pub rgb: Vec<u8>,
    /// Projected target centre [px] (`None` behind the camera).
    pub centre_px: Option<[f64; 2]>,
    /// Distance of the projected target centre from the principal point [px].
    pub pointing_error_px: Option<f64>,
    /// Angle between the boresight (z of C) and the direction to the target centre [rad].
    pub boresight_angle: f64,
    /// Every LED with its projection and visibility.
    pub leds: Vec<LedObservation>,
    /// Pixels whose ray hits the mockup (lit or not).
    pub target_pixels: usize,
    /// Pixels whose undistortion did not converge (drawn as background).
    pub undistort_failures: usize,
}

impl Frame {
    /// Number of visible LEDs.
    pub fn visible_leds(&self) -> usize {
        self.leds.iter().filter(|l| l.visible).count()
    }

    /// Grey-level copy (ITU-R BT.601 luma, rounded).
    pub fn gray(&self) -> Vec<u8> {
        self.rgb
            .chunks_exact(3)
            .map(|c| (0.299 * c[0] as f64 + 0.587 * c[1] as f64 + 0.114 * c[2] as f64).round() as u8)
            .collect()
    }

    /// RGB value of pixel `(u, v)`.
    pub fn pixel(&self, u: u32, v: u32) -> [u8; 3] {
        let i = 3 * (v as usize * self.width as usize + u as usize);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// PNG (8-bit RGB) bytes.
    pub fn png_bytes(&self) -> Result<Vec<u8>, png::EncodingError> {
        let mut buf = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut buf, self.width, self.height);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut w = enc.write_header()?;
            w.write_image_data(&self.rgb)?;
            w.finish()?;
        }
        Ok(buf)
    }

    /// Write the frame as PNG, atomically.
    pub fn write_png(&self, path: &Path) -> Result<(), IoError> {
        let bytes = self
            .png_bytes()
            .map_err(|e| IoError::new(path, std::io::Error::other(e)))?;
        write_atomic(path, &bytes)
    }
}

/// Geometric measurements of one view, without rendering: projected target centre, pointing
/// error and the LEDs.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Observation {
    /// Projected target centre [px] (`None` behind the camera).
    pub centre_px: Option<[f64; 2]>,
    /// Distance of the projected target centre from the principal point [px].
    pub pointing_error_px: Option<f64>,
    /// Angle between the boresight (z of C) and the direction to the target centre [rad].
    pub boresight_angle: f64,
    pub leds: Vec<LedObservation>,
}

/// Project the target centre and the LEDs for camera C and target T given in F (see
/// [`render_frame_with`] for the arguments). An LED is visible when it projects onto the sensor
/// from in front of the camera, faces the camera (if it has an emission axis) and no part of the
/// mockup ellipsoid lies between it and the camera.
pub fn observe(
    model: &CameraModel,
    camera_pose: &Pose,
    target_pose: &Pose,
    semi_axes: [f64; 3],
    leds: &[LedSpec],
) -> Observation {
    observe_shape(model, camera_pose, target_pose, &Shape::Ellipsoid(semi_axes), leds)
}

/// [`observe`] with any mockup [`Shape`] as the occluder.
pub fn observe_shape(
    model: &CameraModel,
    camera_pose: &Pose,
    target_pose: &Pose,
    shape: &Shape,
    leds: &[LedSpec],
) -> Observation {
    let c_t = camera_pose.inverse().compose(target_pose);
    let o = target_pose.inverse().compose(camera_pose).p;
    let centre_c = c_t.p;
    let centre_px = model.project(centre_c);
    let pointing_error_px = centre_px.map(|p| ((p[0] - model.cx).powi(2) + (p[1] - model.cy).powi(2)).sqrt());
    let boresight_angle = (centre_c.z / centre_c.norm()).clamp(-1.0, 1.0).acos();
    let leds = leds
        .iter()
        .enumerate()
        .map(|(i, led)| {
            let p_t = Vector3::from(led.position);
            let p_c = c_t.apply(&p_t);
            let pixel = model.project(p_c);
            let n = Vector3::from(led.normal);
            let facing = n.norm() == 0.0 || n.dot(&(o - p_t)) > 0.0;
            let seg = p_t - o;
            let dist = seg.norm();
            // Hidden when part of the body lies on the segment camera -> LED (for the ellipsoid
            // this includes an LED inside the body and a camera inside the body).
            let occluded = dist == 0.0 || shape.blocks(&o, &(seg / dist), dist);
            LedObservation {
                index: i,
                position_c: [p_c.x, p_c.y, p_c.z],
                pixel,
                visible: pixel.is_some_and(|px| model.in_image(px)) && facing && !occluded,
            }
        })
        .collect();
    Observation {
        centre_px,
        pointing_error_px,
        boresight_angle,
        leds,
    }
}

/// Render a synthetic frame (thesis fig. 3) with a fresh ray table and default options; see
/// [`render_frame_with`].
pub fn render_frame(
    model: &CameraModel,
    camera_pose: &Pose,
    target_pose: &Pose,
    semi_axes: [f64; 3],
    sun_dir: &Vector3<f64>,
    leds: &[LedSpec],
) -> Frame {
    render_frame_with(
        &model.ray_table(),
        &RenderOptions::default(),
        camera_pose,
        target_pose,
        semi_axes,
        sun_dir,
        leds,
    )
}

/// [`render_frame_traced`] on the analytic ellipsoid of semi-axes `semi_axes` [m, already scaled]
/// (what [`crate::raster::render_frame_shape`] draws for it).
pub fn render_frame_with(
    rays: &RayTable,
    opts: &RenderOptions,
    camera_pose: &Pose,
    target_pose: &Pose,
    semi_axes: [f64; 3],
    sun_dir: &Vector3<f64>,
    leds: &[LedSpec],
) -> Frame {
    render_frame_traced(
        rays,
        opts,
        camera_pose,
        target_pose,
        &Shape::Ellipsoid(semi_axes),
        sun_dir,
        leds,
    )
}

/// Radiance (0..1 at the reference irradiance, before the exposure and clipping) of a surface
/// point with unit normal `n`, unit lamp direction `s` and unit direction `e` towards the camera:
/// `albedo · irradiance · law + ambient` ([`RenderOptions::irradiance`], 1 by default).
pub fn radiance(opts: &RenderOptions, n: &Vector3<f64>, s: &Vector3<f64>, e: &Vector3<f64>) -> f64 {
    let mu0 = n.dot(s);
    if mu0 <= 0.0 {
        return opts.ambient;
    }
    let lit = match opts.photometry {
        Photometry::Lambert => mu0,
        Photometry::LommelSeeliger => {
            let mu = n.dot(e).max(0.0);
            mu0 / (mu0 + mu)
        }
    };
    opts.albedo * (opts.irradiance * lit) + opts.ambient
}

/// What the sensor records of radiance `level` ([`radiance`]) at the frame's exposure
/// ([`RenderOptions::exposure`]): `exposure · level`, clipped to `[0, 1]` (then averaged over the
/// sub-pixel rays and quantised to 8 bits). At the default exposure of 1 it is `level` clipped.
#[inline]
pub fn recorded(opts: &RenderOptions, level: f64) -> f64 {
    (opts.exposure * level).clamp(0.0, 1.0)
}

/// The reference renderer, by ray casting: every sub-pixel ray of `rays` is intersected with
/// `shape` (in T, centred at T's origin, [m] already scaled) and shaded with [`radiance`] (see
/// the module documentation), `s` the unit lamp direction (from the scene towards the lamp,
/// collimated); on meshes a shadow ray towards the lamp from every lit hit. Grey levels are
/// linear in radiance: each sub-pixel ray's radiance times the exposure, clipped to 1
/// ([`recorded`]), averaged over the sub-pixel rays and rounded; the background is black. LEDs fixed in T are drawn as discs where visible; the target-centre marker (red
/// cross) only when [`RenderOptions::centre_marker`] is set. `camera_pose` is C in F (`C_FC`,
/// camera origin), `target_pose` is T in F, `sun_dir` is in F.
pub fn render_frame_traced(
    rays: &RayTable,
    opts: &RenderOptions,
    camera_pose: &Pose,
    target_pose: &Pose,
    shape: &Shape,
    sun_dir: &Vector3<f64>,
    leds: &[LedSpec],
) -> Frame {
    let model = &rays.camera;
    let (w, h) = (model.width as usize, model.height as usize);
    let ns = (rays.samples.max(1) as usize).pow(2);
    // Camera in T: C_TC and the camera origin in T.
    let t_c = target_pose.inverse().compose(camera_pose);
    let c_tc: Matrix3<f64> = t_c.r;
    let o = t_c.p;
    let s_t = (target_pose.r.transpose() * sun_dir).normalize();
    let bound = shape.radius_bound();
    let cast_shadows = opts.shadows && matches!(shape, Shape::Mesh(_));
    let mut rgb = vec![0u8; w * h * 3];
    let hits: usize = rgb
        .par_chunks_mut(w * 3)
        .enumerate()
        .map(|(v, row)| {
            let mut n_hit = 0;
            for u in 0..w {
                let mut sum = 0.0;
                let mut any = false;
                for k in 0..ns {
                    let ray = rays.rays[(v * w + u) * ns + k];
                    if ray.z == 0.0 {
                        continue;
                    }
                    let d = c_tc * ray;
                    // Cheap reject: the ray misses the bounding sphere.
                    let b = o.dot(&d);
                    if b * b - (o.norm_squared() - bound * bound) < 0.0 {
                        continue;
                    }
                    let Some(hit) = shape.intersect(&o, &d, 0.0) else {
                        continue;
                    };
                    any = true;
                    let mut level = radiance(opts, &hit.normal, &s_t, &-d);
                    if cast_shadows && hit.face_normal.dot(&s_t) > 0.0 && level > opts.ambient {
                        let p = o + d * hit.t + hit.face_normal * (1e-6 * bound);
                        if shape.hits(&p, &s_t, 0.0) {
                            level = opts.ambient;
                        }
                    }
                    sum += recorded(opts, level);
                }
                if any {
                    n_hit += 1;
                    let g = (255.0 * (sum / ns as f64).clamp(0.0, 1.0)).round() as u8;
                    row[3 * u..3 * u + 3].copy_from_slice(&[g, g, g]);
                }
            }
            n_hit
        })
        .sum();
    let obs = observe_shape(model, camera_pose, target_pose, shape, leds);
    finish_frame(rays, opts, obs, leds, rgb, hits)
}

/// The frame around a rendered image (`rgb`, `hits` pixels showing the body): the observation
/// `obs` of its view ([`observe_shape`]: target centre, pointing, LEDs), the LED discs and the
/// optional centre marker.
pub(crate) fn finish_frame(
    rays: &RayTable,
    opts: &RenderOptions,
    obs: Observation,
    leds: &[LedSpec],
    rgb: Vec<u8>,
    hits: usize,
) -> Frame {
    let model = &rays.camera;
    let mut frame = Frame {
        width: model.width,
        height: model.height,
        rgb,
        centre_px: obs.centre_px,
        pointing_error_px: obs.pointing_error_px,
        boresight_angle: obs.boresight_angle,
        leds: obs.leds,
        target_pixels: hits,
        undistort_failures: rays.failures,
    };
    if opts.draw_leds {
        for (led, ob) in leds.iter().zip(&frame.leds.clone()) {
            if let (true, Some(px)) = (ob.visible, ob.pixel) {
                draw_disc(&mut frame, px, led.radius_px, led.color);
            }
        }
    }
    let centre_px = frame.centre_px;
    if opts.centre_marker {
        if let Some(px) = centre_px {
            draw_cross(&mut frame, px, opts.marker_px as i64, [255, 0, 0]);
        }
    }
    frame
}

/// Paint pixel `(u, v)` of `frame` (nothing outside the image).
pub(crate) fn put(frame: &mut Frame, u: i64, v: i64, color: [u8; 3]) {
    if u >= 0 && v >= 0 && (u as u32) < frame.width && (v as u32) < frame.height {
        let i = 3 * (v as usize * frame.width as usize + u as usize);
        frame.rgb[i..i + 3].copy_from_slice(&color);
    }
}

fn draw_disc(frame: &mut Frame, c: [f64; 2], r: f64, color: [u8; 3]) {
    for (u, v) in disc_pixels(c, r) {
        put(frame, u, v, color);
    }
}

/// The pixels `(u, v)` of the disc drawn for an LED at `c` [px] of radius `r` [px] (at least
/// 0.5 px): those whose centre lies within `r` of `c` (not clipped to the image).
pub(crate) fn disc_pixels(c: [f64; 2], r: f64) -> impl Iterator<Item = (i64, i64)> {
    let r = r.max(0.5);
    let (u0, u1) = ((c[0] - r).floor() as i64, (c[0] + r).ceil() as i64);
    let (v0, v1) = ((c[1] - r).floor() as i64, (c[1] + r).ceil() as i64);
    (v0..=v1)
        .flat_map(move |v| (u0..=u1).map(move |u| (u, v)))
        .filter(move |&(u, v)| (u as f64 - c[0]).powi(2) + (v as f64 - c[1]).powi(2) <= r * r)
}

/// 8-bit greyscale PNG bytes of a row-major image.
pub fn png_gray(width: u32, height: u32, data: &[u8]) -> Result<Vec<u8>, png::EncodingError> {
    let mut buf = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut buf, width, height);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header()?;
        w.write_image_data(data)?;
        w.finish()?;
    }
    Ok(buf)
}

/// The target-centre marker: a cross of arms `arm` [px] at `c` [px] (nothing for a centre far off).
pub(crate) fn draw_cross(frame: &mut Frame, c: [f64; 2], arm: i64, color: [u8; 3]) {
    if !(c[0].is_finite() && c[1].is_finite()) || c[0].abs() > 1e9 || c[1].abs() > 1e9 {
        return;
    }
    let (u, v) = (c[0].round() as i64, c[1].round() as i64);
    for d in -arm..=arm {
        put(frame, u + d, v, color);
        put(frame, u, v + d, color);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shape::ray_ellipsoid;

    #[test]
    fn undistort_inverts_distort_on_the_default_camera() {
        let cam = CameraModel::default();
        for i in -10..=10 {
            for j in -10..=10 {
                let (x, y) = (0.04 * i as f64, 0.04 * j as f64);
                let d = cam.distort(x, y);
                let u = cam.undistort(d[0], d[1]);
                assert!(u.converged, "{x} {y}: {u:?}");
                assert!((u.x - x).abs() < 1e-12 && (u.y - y).abs() < 1e-12, "{x} {y}: {u:?}");
            }
        }
    }

    #[test]
    fn zero_distortion_is_identity_and_centre_projects_to_principal_point() {
        let cam = CameraModel {
            k1: 0.0,
            k2: 0.0,
            p1: 0.0,
            p2: 0.0,
            k3: 0.0,
            ..CameraModel::default()
        };
        assert_eq!(cam.distort(0.1, -0.2), [0.1, -0.2]);
        let p = CameraModel::default().project(Vector3::new(0.0, 0.0, 2.0)).unwrap();
        assert_eq!(p, [511.5, 511.5]);
        assert!(cam.project(Vector3::new(0.0, 0.0, -1.0)).is_none());
        assert!(cam.project(Vector3::new(1.0, 0.0, 0.0)).is_none());
    }

    #[test]
    fn ray_table_rays_reproject_to_their_pixels() {
        let cam = CameraModel {
            width: 64,
            height: 48,
            cx: 31.5,
            cy: 23.5,
            fx: 60.0,
            fy: 60.0,
            ..CameraModel::default()
        };
        let t = cam.ray_table();
        assert_eq!(t.failures, 0);
        for (i, r) in t.rays.iter().enumerate() {
            let (u, v) = ((i % 64) as f64, (i / 64) as f64);
            let p = cam.project(*r).unwrap();
            assert!((p[0] - u).abs() < 1e-9 && (p[1] - v).abs() < 1e-9);
        }
    }

    #[test]
    fn irradiance_scales_the_lamp_term_and_exposure_what_is_recorded() {
        let (n, s, e) = (Vector3::z(), Vector3::new(0.6, 0.0, 0.8), Vector3::new(0.0, 0.6, 0.8));
        let base = RenderOptions {
            ambient: 0.05,
            ..RenderOptions::default()
        };
        assert_eq!((base.irradiance, base.exposure), (1.0, 1.0));
        let r0 = radiance(&base, &n, &s, &e);
        // Lommel-Seeliger at mu0 = mu = 0.8: albedo / 2, plus the ambient term.
        assert!((r0 - (0.5 * base.albedo + 0.05)).abs() < 1e-15, "{r0}");
        let far = RenderOptions {
            irradiance: 0.64,
            ..base.clone()
        };
        let r1 = radiance(&far, &n, &s, &e);
        assert!((r1 - (0.64 * 0.5 * base.albedo + 0.05)).abs() < 1e-15, "{r1}");
        // The unlit side keeps the ambient term (not the lamp's).
        assert_eq!(radiance(&far, &n, &-s, &e), 0.05);
        // The default exposure records the radiance itself (clipped); a gain scales it first.
        for v in [0.0, 0.3, 0.999, 1.0] {
            assert_eq!(recorded(&base, v), v);
        }
        assert_eq!(recorded(&base, 1.5), 1.0);
        let gain = RenderOptions {
            exposure: 1.0 / 0.64,
            ..base.clone()
        };
        assert!((recorded(&gain, 0.32) - 0.5).abs() < 1e-15);
        assert_eq!(recorded(&gain, 0.7), 1.0);
        // Falloff and gain together: the reference's lamp term up to rounding.
        let both = RenderOptions {
            ambient: 0.0,
            irradiance: 0.64,
            exposure: 1.0 / 0.64,
            ..base.clone()
        };
        let reference = RenderOptions {
            ambient: 0.0,
            ..base.clone()
        };
        let (a, b) = (
            recorded(&both, radiance(&both, &n, &s, &e)),
            recorded(&reference, radiance(&reference, &n, &s, &e)),
        );
        assert!((a - b).abs() < 1e-15, "{a} {b}");
    }

    #[test]
    fn ellipsoid_intersection_is_stable() {
        let a = Vector3::new(2.0, 1.0, 0.5);
        let (t0, t1) = ray_ellipsoid(&Vector3::new(-10.0, 0.0, 0.0), &Vector3::x(), &a).unwrap();
        assert!((t0 - 8.0).abs() < 1e-12 && (t1 - 12.0).abs() < 1e-12);
        assert!(ray_ellipsoid(&Vector3::new(-10.0, 2.0, 0.0), &Vector3::x(), &a).is_none());
    }
}
