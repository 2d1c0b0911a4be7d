//! The scene the lab's camera sees (docs/method.md §15): the mockup, its plug, the landmark dots, robot
//! 2's links, the cage and the lamp, each surface with its class, and the per-pixel masks of a
//! frame.
//!
//! Frames and units. The parts are built in the facility frame F [m] from the same shapes as the
//! verdict and the URDF ([`crate::robot::urdf`]): robot 2's five link capsules of
//! [`crate::constraints::Evaluator::caps`] (base column, turret, upper arm, forearm, wrist; the
//! sixth, the payload capsule, is the mockup itself, drawn as its mesh), the plug as the URDF's
//! cylinder (flat ends) from robot 2's flange `E2` along its z axis, `mockup.plug_length` long
//! and `mockup.plug_radius` wide (the flange pose is `T · (E2 in T)`, [`Facility::flange_in_target`],
//! so the plug ends on the mockup's pole), the lamp as its capsule (face centre `p_L` to
//! `p_L + length s_F`, radius `lamp.radius`) and the cage as the inside of its box (the six planes
//! of `[cage]`: floor, ceiling and four walls; the URDF's thin walls lie just outside them). Robot
//! 1 (the camera's own arm, behind the camera) and the rail are not drawn. For rendering the
//! parts are moved into the target frame T with the mockup ([`Scene::to_frame`]): the renderer
//! casts its rays there, so depths along a ray compare directly.
//!
//! Classes ([`Class`], `masks/classes.json`): 0 background, 1 asteroid, 2 plug, 3 dots, 4 arm,
//! 5 cage, 6 lamp. A pixel takes the class of the first surface along the ray through its centre
//! (the camera model's ray with its distortion, [`crate::camera::CameraModel::pixel_ray`]); a
//! landmark dot covers the pixels of its drawn disc where the dot is visible and nothing is in
//! front of it along the pixel's ray.
//!
//! Light. The lamp stays the only light and is collimated along `s_F` as on the mockup
//! ([`crate::camera`]): a surface point `p` with normal `n` is lit when `n · s > 0`, when it lies in
//! front of the lamp's face (`(p_L - p) · s > 0`) and when nothing is in between: the shadow ray
//! `p + t s`, `0 < t < (p_L - p) · s`, is tested against the mockup and against the casting parts
//! (robot 2's links and the plug; the cage contains the lamp, so its walls shadow nothing, and the
//! lamp's light leaves its face, so its housing shadows nothing). The mockup keeps its
//! Lommel–Seeliger law and its own shadows bit for bit; the arm and the plug cast shadows on it
//! and on the cage.
//!
//! Surface finish (chosen, documented here; grey levels as the mockup's, Lambert's law
//! `albedo · μ0`, the frame's irradiance and exposure, [`crate::camera::RenderOptions`]):
//! robot 2's links matte paint of albedo [`ARM_ALBEDO`] (the GP12's blue reads about 0.3 in
//! luminance), the plug matte anodised aluminium [`PLUG_ALBEDO`], the cage's floor and walls a
//! black curtain [`CAGE_ALBEDO`]; the lamp's front (the half of its capsule in front of its face
//! plane) emits and saturates the sensor (white, whatever the exposure), its housing is black.
//! No specular term, no inter-reflections, no lamp falloff across the room (the light is uniform,
//! as over the mockup).

mod casters;
use crate::facility::Facility;
use crate::kinematics::Joints;
use crate::leg::LegModel;
use crate::mapping::{RobotState, ScenePose};
use crate::roles::Robot;
use crate::rotation::Pose;
use casters::{seg_dist2, Caster, CasterGrid};
use nalgebra::Vector3;

/// The class of a mask pixel (its index is the pixel value in `masks/<frame>.png`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
#[repr(u8)]
pub enum Class {
    Background = 0,
    Asteroid = 1,
    Plug = 2,
    Dots = 3,
    Arm = 4,
    Cage = 5,
    Lamp = 6,
}

impl Class {
    /// Every class, by index.
    pub const ALL: [Class; 7] = [
        Class::Background,
        Class::Asteroid,
        Class::Plug,
        Class::Dots,
        Class::Arm,
        Class::Cage,
        Class::Lamp,
    ];

    /// The pixel value of the class.
    #[inline]
    pub const fn index(self) -> u8 {
        self as u8
    }

    /// The class of a pixel value.
    pub fn from_index(i: u8) -> Option<Class> {
        Class::ALL.get(i as usize).copied()
    }

    /// The name in `classes.json`.
    pub const fn name(self) -> &'static str {
        match self {
            Class::Background => "background",
            Class::Asteroid => "asteroid",
            Class::Plug => "plug",
            Class::Dots => "dots",
            Class::Arm => "arm",
            Class::Cage => "cage",
            Class::Lamp => "lamp",
        }
    }

    /// The bit of the class in [`FrameMasks::flags`].
    #[inline]
    pub const fn bit(self) -> u16 {
        1 << self as u16
    }

    /// Colour of the class in the figures (`results/images`).
    pub const fn colour(self) -> [u8; 3] {
        match self {
            Class::Background => [0, 0, 0],
            Class::Asteroid => [150, 120, 90],
            Class::Plug => [230, 60, 40],
            Class::Dots => [255, 240, 0],
            Class::Arm => [40, 110, 230],
            Class::Cage => [70, 70, 70],
            Class::Lamp => [255, 255, 255],
        }
    }

    /// Lab equipment: removed from a lab photo by `clean` (plug, dots, arm, cage, lamp).
    pub const fn removed(self) -> bool {
        !matches!(self, Class::Background | Class::Asteroid)
    }
}

/// `masks/classes.json`.
pub fn classes_json() -> serde_json::Value {
    let classes: Vec<serde_json::Value> = Class::ALL
        .iter()
        .map(|c| {
            serde_json::json!({
                "index": c.index(),
                "name": c.name(),
                "colour": c.colour(),
            })
        })
        .collect();
    serde_json::json!({
        "classes": classes,
        "encoding": "masks/<frame>.png: 8-bit greyscale, one pixel per frame pixel, the value is the class index",
        "rule": "the class of the first surface along the ray through the pixel centre (the camera model with its distortion, as the frame); a landmark dot covers its drawn disc where the dot is visible and nothing is in front of it",
    })
}

/// Which scene a frame shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SceneKind {
    /// The mockup and its dots on black (the frames as they always were).
    #[default]
    Mockup,
    /// The whole scene: mockup, plug, dots, robot 2's links, cage and lamp.
    Full,
}

impl SceneKind {
    pub const fn name(self) -> &'static str {
        match self {
            SceneKind::Mockup => "mockup",
            SceneKind::Full => "full",
        }
    }
}

/// Albedo of robot 2's links (matte paint).
pub const ARM_ALBEDO: f64 = 0.30;
/// Albedo of the plug (matte anodised aluminium).
pub const PLUG_ALBEDO: f64 = 0.55;
/// Albedo of the cage's floor and walls (black curtain).
pub const CAGE_ALBEDO: f64 = 0.05;
/// Albedo of the lamp's housing (black; its front emits).
pub const LAMP_ALBEDO: f64 = 0.05;

/// A convex solid of the scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Solid {
    /// Segment `a`–`b` grown by `r` (the verdict's capsules).
    Capsule { a: Vector3<f64>, b: Vector3<f64>, r: f64 },
    /// Cylinder of radius `r` over the segment `a`–`b`, flat ends (URDF `cylinder`).
    Cylinder { a: Vector3<f64>, b: Vector3<f64>, r: f64 },
    /// A box seen from inside (the cage): centre, unit axes and half extents.
    Interior {
        c: Vector3<f64>,
        axes: [Vector3<f64>; 3],
        half: [f64; 3],
    },
}

/// The first surface of a solid along a ray: distance and unit normal facing the ray origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolidHit {
    pub t: f64,
    pub normal: Vector3<f64>,
}

/// `(t0, t1)` of the unit ray `o + t d` through the sphere of centre `c`, radius `r`.
#[inline]
fn sphere_interval(o: &Vector3<f64>, d: &Vector3<f64>, c: &Vector3<f64>, r: f64) -> Option<(f64, f64)> {
    let oc = o - c;
    let b = oc.dot(d);
    let h = b * b - (oc.norm_squared() - r * r);
    if h < 0.0 {
        return None;
    }
    let s = h.sqrt();
    Some((-b - s, -b + s))
}

/// `(t0, t1, side)` of the unit ray through the cylinder of radius `r` over `a`–`b` (flat ends);
/// `side` tells whether the entry is on the curved side (else on an end).
#[inline]
fn cylinder_interval(
    o: &Vector3<f64>,
    d: &Vector3<f64>,
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    r: f64,
) -> Option<(f64, f64, bool)> {
    let ba = b - a;
    let len = ba.norm();
    if len <= 0.0 {
        return None;
    }
    let w = ba / len;
    let oa = o - a;
    let (dw, ow) = (d.dot(&w), oa.dot(&w));
    let dp = d - w * dw;
    let op = oa - w * ow;
    let qa = dp.norm_squared();
    let qb = dp.dot(&op);
    let qc = op.norm_squared() - r * r;
    let (mut t0, mut t1) = if qa < 1e-300 {
        if qc > 0.0 {
            return None;
        }
        (f64::NEG_INFINITY, f64::INFINITY)
    } else {
        let h = qb * qb - qa * qc;
        if h < 0.0 {
            return None;
        }
        let s = h.sqrt();
        ((-qb - s) / qa, (-qb + s) / qa)
    };
    let mut side = true;
    // The slab 0 <= (p - a) . w <= len.
    if dw.abs() < 1e-300 {
        if ow < 0.0 || ow > len {
            return None;
        }
    } else {
        let (mut s0, mut s1) = (-ow / dw, (len - ow) / dw);
        if s0 > s1 {
            std::mem::swap(&mut s0, &mut s1);
        }
        if s0 > t0 {
            t0 = s0;
            side = false;
        }
        t1 = t1.min(s1);
    }
    (t0 <= t1).then_some((t0, t1, side))
}

impl Solid {
    /// The solid's entry and exit distances along the unit ray `o + t d` (any sign), if the line
    /// meets it.
    #[inline]
    pub fn interval(&self, o: &Vector3<f64>, d: &Vector3<f64>) -> Option<(f64, f64)> {
        match self {
            Solid::Capsule { a, b, r } => {
                // A capsule is convex: its chord is the hull of the chords of its pieces.
                let mut lo = f64::INFINITY;
                let mut hi = f64::NEG_INFINITY;
                for iv in [
                    sphere_interval(o, d, a, *r),
                    sphere_interval(o, d, b, *r),
                    cylinder_interval(o, d, a, b, *r).map(|c| (c.0, c.1)),
                ]
                .into_iter()
                .flatten()
                {
                    lo = lo.min(iv.0);
                    hi = hi.max(iv.1);
                }
                (lo <= hi).then_some((lo, hi))
            }
            Solid::Cylinder { a, b, r } => cylinder_interval(o, d, a, b, *r).map(|c| (c.0, c.1)),
            Solid::Interior { c, axes, half } => box_interval(o, d, c, axes, half).map(|b| (b.0, b.1)),
        }
    }

    /// The first surface along the unit ray `o + t d` with `t > t_min`: the entry from outside,
    /// or the exit when `o` is inside (the cage seen from within).
    #[inline]
    pub fn first_hit(&self, o: &Vector3<f64>, d: &Vector3<f64>, t_min: f64) -> Option<SolidHit> {
        match self {
            Solid::Interior { c, axes, half } => {
                let (t0, t1, f0, f1) = box_interval(o, d, c, axes, half)?;
                let (t, f) = if t0 > t_min {
                    (t0, f0)
                } else if t1 > t_min {
                    (t1, f1)
                } else {
                    return None;
                };
                // Both faces: the normal against the ray's component along the face's axis.
                let s = if d.dot(&axes[f]) > 0.0 { -1.0 } else { 1.0 };
                Some(SolidHit { t, normal: axes[f] * s })
            }
            _ => {
                let (t0, t1) = self.interval(o, d)?;
                let t = if t0 > t_min {
                    t0
                } else if t1 > t_min {
                    t1
                } else {
                    return None;
                };
                let p = o + d * t;
                let mut n = self.normal_at(&p);
                if n.dot(d) > 0.0 {
                    n = -n;
                }
                Some(SolidHit { t, normal: n })
            }
        }
    }

    /// Outward unit normal at a surface point `p` of a capsule or cylinder.
    fn normal_at(&self, p: &Vector3<f64>) -> Vector3<f64> {
        match self {
            Solid::Capsule { a, b, r: _ } => {
                let ba = b - a;
                let l2 = ba.norm_squared();
                let s = if l2 > 0.0 {
                    ((p - a).dot(&ba) / l2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let q = a + ba * s;
                (p - q).try_normalize(0.0).unwrap_or_else(Vector3::z)
            }
            Solid::Cylinder { a, b, r } => {
                let ba = b - a;
                let len = ba.norm();
                let w = ba / len;
                let y = (p - a).dot(&w);
                let radial = p - a - w * y;
                let rn = radial.norm();
                // The nearer of the curved side and the two ends.
                let to_side = (r - rn).abs();
                let to_end = y.abs().min((len - y).abs());
                if to_side <= to_end && rn > 0.0 {
                    radial / rn
                } else if y < 0.5 * len {
                    -w
                } else {
                    w
                }
            }
            Solid::Interior { .. } => Vector3::z(),
        }
    }

    /// Bounding sphere: centre and radius.
    pub fn bounding_sphere(&self) -> (Vector3<f64>, f64) {
        match self {
            Solid::Capsule { a, b, r } => ((a + b) * 0.5, 0.5 * (b - a).norm() + r),
            Solid::Cylinder { a, b, r } => ((a + b) * 0.5, (0.25 * (b - a).norm_squared() + r * r).sqrt()),
            Solid::Interior { c, half, .. } => (*c, Vector3::from(*half).norm()),
        }
    }

    /// The solid moved by `pose` (points `pose.apply`, directions `pose.r`).
    pub fn moved(&self, pose: &Pose) -> Solid {
        match self {
            Solid::Capsule { a, b, r } => Solid::Capsule {
                a: pose.apply(a),
                b: pose.apply(b),
                r: *r,
            },
            Solid::Cylinder { a, b, r } => Solid::Cylinder {
                a: pose.apply(a),
                b: pose.apply(b),
                r: *r,
            },
            Solid::Interior { c, axes, half } => Solid::Interior {
                c: pose.apply(c),
                axes: axes.map(|x| pose.r * x),
                half: *half,
            },
        }
    }

    /// The segment and radius of a capsule or cylinder (`None` for the box).
    fn segment(&self) -> Option<(Vector3<f64>, Vector3<f64>, f64)> {
        match self {
            Solid::Capsule { a, b, r } | Solid::Cylinder { a, b, r } => Some((*a, *b, *r)),
            Solid::Interior { .. } => None,
        }
    }
}

/// `(t0, t1, entry face, exit face)` of the unit ray through a box (slabs along `axes`).
#[inline]
fn box_interval(
    o: &Vector3<f64>,
    d: &Vector3<f64>,
    c: &Vector3<f64>,
    axes: &[Vector3<f64>; 3],
    half: &[f64; 3],
) -> Option<(f64, f64, usize, usize)> {
    let oc = o - c;
    let (mut t0, mut t1, mut f0, mut f1) = (f64::NEG_INFINITY, f64::INFINITY, 0, 0);
    for i in 0..3 {
        let (oi, di) = (oc.dot(&axes[i]), d.dot(&axes[i]));
        if di.abs() < 1e-300 {
            if oi.abs() > half[i] {
                return None;
            }
            continue;
        }
        let (mut a, mut b) = ((-half[i] - oi) / di, (half[i] - oi) / di);
        if a > b {
            std::mem::swap(&mut a, &mut b);
        }
        if a > t0 {
            t0 = a;
            f0 = i;
        }
        if b < t1 {
            t1 = b;
            f1 = i;
        }
    }
    (t0 <= t1).then_some((t0, t1, f0, f1))
}

/// One part of the scene: its solid, class, finish and whether it casts shadows.
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    pub name: String,
    pub class: Class,
    pub solid: Solid,
    pub albedo: f64,
    pub casts_shadow: bool,
}

/// Largest number of parts (the tile masks are 32-bit).
pub const MAX_PARTS: usize = 32;

/// The parts of a scene besides the mockup, in one frame (F when built, T when rendered), with
/// the lamp's face centre and axis in the same frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub kind: SceneKind,
    pub parts: Vec<Part>,
    pub lamp_point: Vector3<f64>,
    pub lamp_axis: Vector3<f64>,
}

impl Scene {
    /// The mockup-only scene (no parts).
    pub fn mockup_only(fac: &Facility) -> Scene {
        Scene {
            kind: SceneKind::Mockup,
            parts: Vec::new(),
            lamp_point: fac.lamp_position(),
            lamp_axis: fac.lamp_axis(),
        }
    }

    /// The scene of `kind` at one frame: robot 2 at joints `q2`, the rail at `rail` [m] (it moves
    /// robot 2's base when the rail carries robot 2), the mockup at `target` (T in F, the pose FK
    /// gives for `q2` there), for the piece of `model` (its facility, length scale and camera
    /// hemisphere; module documentation), in F.
    pub fn build(kind: SceneKind, model: &LegModel, q2: &Joints, rail: f64, target: &Pose) -> Scene {
        let (fac, scale, hemisphere) = (model.facility(), model.scale(), model.hemisphere());
        let mut s = Scene::mockup_only(fac);
        s.kind = kind;
        if kind == SceneKind::Mockup {
            return s;
        }
        let (ev, arm) = (model.evaluator(), model.arm());
        let frames = arm.fk_frames(q2);
        let wc = frames.wrist_centre();
        let state = RobotState::new(frames, *q2, [0.0; 6], &wc, None);
        let pose = ScenePose {
            r: nalgebra::Matrix3::identity(),
            camera: Pose::identity(),
            target: *target,
            v_camera: Vector3::zeros(),
            w_camera: Vector3::zeros(),
            w_target: Vector3::zeros(),
            w_scene: Vector3::zeros(),
            v_target: Vector3::zeros(),
            rail: rail - fac.rail.position,
            rail_rate: 0.0,
        };
        let caps = ev.capsules(Robot::Mockup, &state, &pose);
        for (name, c) in crate::constraints::CAPSULES.iter().zip(&caps).take(5) {
            s.parts.push(Part {
                name: format!("{}.{name}", fac.roles.name(Robot::Mockup)),
                class: Class::Arm,
                solid: Solid::Capsule { a: c.a, b: c.b, r: c.r },
                albedo: ARM_ALBEDO,
                casts_shadow: true,
            });
        }
        // The plug: from the flange E2 = T (E2 in T) along its z axis.
        let e2 = target.compose(&fac.flange_in_target(hemisphere, scale));
        let z = e2.r.column(2).into_owned();
        s.parts.push(Part {
            name: "plug".into(),
            class: Class::Plug,
            solid: Solid::Cylinder {
                a: e2.p,
                b: e2.p + z * fac.mockup.plug_length,
                r: fac.mockup.plug_radius,
            },
            albedo: PLUG_ALBEDO,
            casts_shadow: true,
        });
        let pl = fac.lamp_position();
        s.parts.push(Part {
            name: "lamp".into(),
            class: Class::Lamp,
            solid: Solid::Capsule {
                a: pl,
                b: pl + fac.lamp_axis() * fac.lamp.length,
                r: fac.lamp.radius,
            },
            albedo: LAMP_ALBEDO,
            casts_shadow: false,
        });
        let c = &fac.cage;
        s.parts.push(Part {
            name: "cage".into(),
            class: Class::Cage,
            solid: Solid::Interior {
                c: Vector3::new(
                    0.5 * (c.x[0] + c.x[1]),
                    0.5 * (c.y[0] + c.y[1]),
                    0.5 * (c.z[0] + c.z[1]),
                ),
                axes: [Vector3::x(), Vector3::y(), Vector3::z()],
                half: [
                    0.5 * (c.x[1] - c.x[0]),
                    0.5 * (c.y[1] - c.y[0]),
                    0.5 * (c.z[1] - c.z[0]),
                ],
            },
            albedo: CAGE_ALBEDO,
            casts_shadow: false,
        });
        debug_assert!(s.parts.len() <= MAX_PARTS);
        s
    }

    /// The scene with every point and direction mapped by `pose` (for rendering, F to T:
    /// `target.inverse()`).
    pub fn to_frame(&self, pose: &Pose) -> Scene {
        Scene {
            kind: self.kind,
            parts: self
                .parts
                .iter()
                .map(|p| Part {
                    solid: p.solid.moved(pose),
                    ..p.clone()
                })
                .collect(),
            lamp_point: pose.apply(&self.lamp_point),
            lamp_axis: pose.r * self.lamp_axis,
        }
    }

    /// Whether the scene has no part (the mockup-only frame).
    pub fn is_empty(&self) -> bool {
        self.parts.is_empty()
    }

    /// Whether a part other than the cage lies on the open segment from `o` along unit `d` to
    /// distance `dist` (a landmark dot hidden by the arm or the plug).
    pub fn blocks_segment(&self, o: &Vector3<f64>, d: &Vector3<f64>, dist: f64) -> bool {
        let eps = crate::tolerance::RELATIVE * dist.max(1.0);
        self.parts.iter().any(|p| {
            !matches!(p.solid, Solid::Interior { .. })
                && p.solid
                    .interval(o, d)
                    .is_some_and(|(t0, t1)| t1 > eps && t0 < dist - eps)
        })
    }
}

/// Side of the screen tiles whose rays are culled together [px].
pub const TILE: usize = 16;

/// The cone of every tile's rays (in C): unit axis and half-angle [rad], computed once per ray
/// table (it depends on the camera only).
#[derive(Debug, Clone)]
pub struct TileCones {
    pub tiles_x: usize,
    pub tiles_y: usize,
    axis: Vec<Vector3<f64>>,
    half: Vec<f64>,
}

impl TileCones {
    /// The cones of the tiles of `rays` (sub-pixel rays) and of `centre` (the pixel centres'),
    /// both of one camera.
    pub fn new(rays: &crate::camera::RayTable, centre: &crate::camera::RayTable) -> TileCones {
        let (w, h) = (rays.camera.width as usize, rays.camera.height as usize);
        let ns = (rays.samples.max(1) as usize).pow(2);
        let (tx, ty) = (w.div_ceil(TILE), h.div_ceil(TILE));
        let per_tile = |t: usize| {
            let (x0, y0) = ((t % tx) * TILE, (t / tx) * TILE);
            let mut all = Vec::with_capacity(TILE * TILE * (ns + 1));
            for v in y0..(y0 + TILE).min(h) {
                for u in x0..(x0 + TILE).min(w) {
                    all.extend(rays.rays[(v * w + u) * ns..(v * w + u + 1) * ns].iter().copied());
                    all.push(centre.rays[v * w + u]);
                }
            }
            all.retain(|r| r.z != 0.0);
            let sum: Vector3<f64> = all.iter().sum();
            let axis = sum.try_normalize(0.0).unwrap_or_else(Vector3::z);
            let half = all
                .iter()
                .map(|r| axis.dot(r).clamp(-1.0, 1.0).acos())
                .fold(0.0, f64::max);
            (axis, half)
        };
        use rayon::prelude::*;
        let (axis, half): (Vec<_>, Vec<_>) = (0..tx * ty).into_par_iter().map(per_tile).unzip();
        TileCones {
            tiles_x: tx,
            tiles_y: ty,
            axis,
            half,
        }
    }
}

/// The rays of a camera for scene frames, computed once: the sub-pixel rays of the image, the
/// pixel centres' rays of the masks and the tiles' cones.
#[derive(Debug, Clone)]
pub struct SceneRays {
    pub rays: crate::camera::RayTable,
    pub centre: crate::camera::RayTable,
    pub cones: TileCones,
}

impl SceneRays {
    /// `samples x samples` rays per pixel ([`crate::camera::CameraModel::ray_table_supersampled`])
    /// and the pixel centres.
    pub fn new(camera: &crate::camera::CameraModel, samples: u32) -> SceneRays {
        let rays = camera.ray_table_supersampled(samples);
        let centre = if rays.samples == 1 {
            rays.clone()
        } else {
            camera.ray_table()
        };
        let cones = TileCones::new(&rays, &centre);
        SceneRays { rays, centre, cones }
    }
}

/// A scene ready for one frame's rays: the parts in T, the parts each screen tile may see, the
/// casters of the lamp's shadows and those that can shadow the mockup.
#[derive(Debug, Clone)]
pub(crate) struct Prepared {
    pub scene: Scene,
    /// Per tile, the parts whose bounding spheres (of pieces of their segment, at most their
    /// radius long) meet the tile's cone.
    pub tile_mask: Vec<u32>,
    pub tiles_x: usize,
    /// Per part, a lower bound of the distance from the camera to its surface (rays from the
    /// camera that must stop before it skip it); for the cage seen from inside, the distance to
    /// its nearest wall.
    near: Vec<f64>,
    /// The bit of the cage when the camera is inside it (every ray from the camera then ends on
    /// it), else 0.
    pub enclosing: u32,
    casters: Vec<Caster>,
    /// The casters binned in the lamp's plane (a query tests only its cell's).
    caster_grid: CasterGrid,
    /// Indices into `casters` of those whose shadow column meets the mockup's bounding sphere.
    mockup_casters: Vec<usize>,
    e1: Vector3<f64>,
    e2: Vector3<f64>,
    s: Vector3<f64>,
}

impl Prepared {
    /// `scene` (in F) for a camera at `camera` and a mockup at `target` (both in F) whose mesh
    /// bounds `bound` [m] about T's origin, the lamp axis `s_t` in T and the tile cones of the
    /// camera.
    pub fn new(
        scene: &Scene,
        camera: &Pose,
        target: &Pose,
        bound: f64,
        s_t: &Vector3<f64>,
        cones: &TileCones,
    ) -> Prepared {
        let in_t = scene.to_frame(&target.inverse());
        let to_c = camera.inverse();
        let n_tiles = cones.tiles_x * cones.tiles_y;
        let mut tile_mask = vec![0u32; n_tiles];
        let mut near = Vec::with_capacity(scene.parts.len());
        let mut enclosing = 0u32;
        for (i, p) in scene.parts.iter().enumerate() {
            let bit = 1u32 << i;
            let Some((a, b, r)) = p.solid.segment() else {
                // The cage: every tile; the nearest wall when the camera is inside.
                if let Solid::Interior { c, axes, half } = &p.solid {
                    let oc = camera.p - c;
                    let gap = (0..3)
                        .map(|k| half[k] - oc.dot(&axes[k]).abs())
                        .fold(f64::INFINITY, f64::min);
                    near.push(gap.max(0.0));
                    if gap > 0.0 {
                        enclosing = bit;
                    }
                }
                tile_mask.iter_mut().for_each(|m| *m |= bit);
                continue;
            };
            let (c, rb) = p.solid.bounding_sphere();
            near.push(((c - camera.p).norm() - rb).max(0.0));
            // Pieces of the segment at most `r` long, each in its own sphere.
            let len = (b - a).norm();
            let pieces = ((len / r.max(crate::tolerance::LENGTH_M)).ceil() as usize).clamp(1, 32);
            for j in 0..pieces {
                let (s0, s1) = (j as f64 / pieces as f64, (j + 1) as f64 / pieces as f64);
                let centre = a + (b - a) * (0.5 * (s0 + s1));
                let radius = 0.5 * len / pieces as f64 + r;
                let m = to_c.apply(&centre);
                let dist = m.norm();
                if dist <= radius {
                    tile_mask.iter_mut().for_each(|m| *m |= bit);
                    break;
                }
                let spread = (radius / dist).clamp(0.0, 1.0).asin();
                let dir = m / dist;
                for (t, mask) in tile_mask.iter_mut().enumerate() {
                    if *mask & bit == 0
                        && cones.axis[t].dot(&dir).clamp(-1.0, 1.0).acos() <= cones.half[t] + spread + 1e-6
                    {
                        *mask |= bit;
                    }
                }
            }
        }
        let s = *s_t;
        let helper = if s.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        let e1 = s.cross(&helper).normalize();
        let e2 = s.cross(&e1);
        let casters: Vec<Caster> = in_t
            .parts
            .iter()
            .enumerate()
            .filter(|(_, p)| p.casts_shadow)
            .filter_map(|(i, p)| {
                let (a, b, r) = p.solid.segment()?;
                Some(Caster {
                    part: i,
                    a: [a.dot(&e1), a.dot(&e2)],
                    b: [b.dot(&e1), b.dot(&e2)],
                    r,
                    hmax: a.dot(&s).max(b.dot(&s)) + r,
                })
            })
            .collect();
        // The mockup lies within `bound` of T's origin: its projection within `bound` of (0, 0),
        // its heights above -bound.
        let mockup_casters = (0..casters.len())
            .filter(|&i| {
                let c = &casters[i];
                let reach = c.r + bound;
                c.hmax > -bound && seg_dist2([0.0, 0.0], c.a, c.b) < reach * reach
            })
            .collect();
        Prepared {
            scene: in_t,
            tile_mask,
            tiles_x: cones.tiles_x,
            near,
            enclosing,
            caster_grid: CasterGrid::new(&casters),
            casters,
            mockup_casters,
            e1,
            e2,
            s,
        }
    }

    /// The parts pixel `(u, v)` may see.
    #[inline]
    pub fn mask_at(&self, u: usize, v: usize) -> u32 {
        if self.scene.parts.is_empty() {
            return 0;
        }
        self.tile_mask[(v / TILE) * self.tiles_x + u / TILE]
    }

    /// Nearest part surface along the unit ray `o + t d` from the camera with `0 < t < t_max`,
    /// among the parts whose bit is set in `mask`: `(part, hit)`. Parts that cannot be met before
    /// the nearest hit so far are skipped.
    #[inline]
    pub fn first_hit(
        &self,
        o: &Vector3<f64>,
        d: &Vector3<f64>,
        t_max: f64,
        mut mask: u32,
    ) -> Option<(usize, SolidHit)> {
        let mut best: Option<(usize, SolidHit)> = None;
        let mut t_best = t_max;
        while mask != 0 {
            let i = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            if self.near[i] >= t_best {
                continue;
            }
            if let Some(h) = self.scene.parts[i].solid.first_hit(o, d, 0.0) {
                if h.t < t_best {
                    t_best = h.t;
                    best = Some((i, h));
                }
            }
        }
        best
    }

    /// Distance along `s` from `p` to the lamp's face plane (positive in front of the lamp).
    #[inline]
    pub fn to_lamp(&self, p: &Vector3<f64>) -> f64 {
        (self.scene.lamp_point - p).dot(&self.s)
    }

    /// Whether a casting part other than `skip` shadows `p` (in T): the ray `p + t s`,
    /// `0 < t < to_lamp(p)`, meets it. `mockup_only`: only the casters that can reach the mockup.
    #[inline]
    pub fn part_shadow(&self, p: &Vector3<f64>, skip: usize, mockup_only: bool) -> bool {
        let h = p.dot(&self.s);
        let q = [p.dot(&self.e1), p.dot(&self.e2)];
        let t_max = self.to_lamp(p);
        let test = |c: &Caster| {
            if c.part == skip || h >= c.hmax || seg_dist2(q, c.a, c.b) >= c.r * c.r {
                return false;
            }
            self.scene.parts[c.part]
                .solid
                .interval(p, &self.s)
                .is_some_and(|(t0, t1)| t1 > 0.0 && t0 < t_max)
        };
        if mockup_only {
            self.mockup_casters.iter().any(|&i| test(&self.casters[i]))
        } else {
            // Only the casters whose column box may hold p: the others fail the distance test.
            self.caster_grid.at(q).iter().any(|&i| test(&self.casters[i as usize]))
        }
    }

    /// Whether the mockup may be shadowed by a part at all.
    #[inline]
    pub fn shadows_mockup(&self) -> bool {
        !self.mockup_casters.is_empty()
    }
}

/// Per-pixel masks of one frame.
///
/// - `class`: the class of the first surface along the pixel centre's ray ([`Class`]), dots
///   included;
/// - `surface`: the same without the dots (what the dot lies on);
/// - `flags`: bit [`Class::bit`] for every class that is the first surface of one of the pixel's
///   rays (its sub-pixel rays and its centre ray, dots where drawn), [`FLAG_SILHOUETTE`] when the
///   centre ray meets the mockup whatever lies in front of it, [`FLAG_PART_SHADOW`] when a
///   sub-pixel ray's first surface is the mockup, lit by the lamp but in the shadow of the arm or
///   the plug (the lab's own shadow on the asteroid, which cleaning cannot undo).
#[derive(Debug, Clone, PartialEq)]
pub struct FrameMasks {
    pub width: u32,
    pub height: u32,
    pub class: Vec<u8>,
    pub surface: Vec<u8>,
    pub flags: Vec<u16>,
}

/// The centre ray meets the mockup (the asteroid's silhouette, occluded or not).
pub const FLAG_SILHOUETTE: u16 = 1 << 8;
/// A sub-pixel ray sees the mockup in a shadow cast by the arm or the plug.
pub const FLAG_PART_SHADOW: u16 = 1 << 9;

/// How many silhouette pixels each class hides.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct OccludedBy {
    pub plug: usize,
    pub dots: usize,
    pub arm: usize,
    pub cage: usize,
    pub lamp: usize,
}

/// What a frame's masks say about the asteroid.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MaskStats {
    /// Pixels of class `asteroid`.
    pub asteroid_visible_px: usize,
    /// Pixels whose centre ray meets the mockup (visible or hidden).
    pub asteroid_silhouette_px: usize,
    /// `[u_min, v_min, u_max, v_max]` of the `asteroid` pixels (inclusive), `null` when none.
    pub asteroid_bbox: Option<[u32; 4]>,
    /// Fraction of the silhouette hidden by something in front (plug, dots, arm, ...):
    /// `1 - visible / silhouette`, 0 when the silhouette is empty.
    pub occluded_fraction: f64,
    pub occluded_by: OccludedBy,
    /// Asteroid pixels in a shadow of the arm or the plug ([`FLAG_PART_SHADOW`]).
    pub asteroid_part_shadow_px: usize,
}

impl FrameMasks {
    /// All background.
    pub fn background(width: u32, height: u32) -> FrameMasks {
        let n = width as usize * height as usize;
        FrameMasks {
            width,
            height,
            class: vec![0; n],
            surface: vec![0; n],
            flags: vec![Class::Background.bit(); n],
        }
    }

    /// The asteroid's numbers ([`MaskStats`]).
    pub fn stats(&self) -> MaskStats {
        let w = self.width as usize;
        let (mut vis, mut sil, mut shadow) = (0usize, 0usize, 0usize);
        let mut by = OccludedBy::default();
        let (mut u0, mut v0, mut u1, mut v1) = (u32::MAX, u32::MAX, 0u32, 0u32);
        for (i, (&c, &f)) in self.class.iter().zip(&self.flags).enumerate() {
            if f & FLAG_SILHOUETTE != 0 {
                sil += 1;
                match Class::from_index(c) {
                    Some(Class::Plug) => by.plug += 1,
                    Some(Class::Dots) => by.dots += 1,
                    Some(Class::Arm) => by.arm += 1,
                    Some(Class::Cage) => by.cage += 1,
                    Some(Class::Lamp) => by.lamp += 1,
                    _ => {}
                }
            }
            if c == Class::Asteroid.index() {
                vis += 1;
                let (u, v) = ((i % w) as u32, (i / w) as u32);
                u0 = u0.min(u);
                v0 = v0.min(v);
                u1 = u1.max(u);
                v1 = v1.max(v);
                if f & FLAG_PART_SHADOW != 0 {
                    shadow += 1;
                }
            }
        }
        MaskStats {
            asteroid_visible_px: vis,
            asteroid_silhouette_px: sil,
            asteroid_bbox: (vis > 0).then_some([u0, v0, u1, v1]),
            occluded_fraction: if sil == 0 {
                0.0
            } else {
                1.0 - (vis.min(sil) as f64 / sil as f64)
            },
            occluded_by: by,
            asteroid_part_shadow_px: shadow,
        }
    }

    /// The class image as 8-bit greyscale PNG bytes (pixel = class index).
    pub fn png_bytes(&self) -> Result<Vec<u8>, png::EncodingError> {
        crate::camera::png_gray(self.width, self.height, &self.class)
    }

    /// The classes in their colours ([`Class::colour`]), row-major RGB.
    pub fn coloured(&self) -> Vec<u8> {
        self.class
            .iter()
            .flat_map(|&c| Class::from_index(c).unwrap_or(Class::Background).colour())
            .collect()
    }

    /// Pixels whose flags carry any of `bits`.
    pub fn any_of(&self, bits: u16) -> Vec<bool> {
        self.flags.iter().map(|f| f & bits != 0).collect()
    }
}

/// The mockup's shape of a leg as the dataset builds it: the facility's OBJ shape model, or the
/// procedural shape of `seed` and `level` on the scaled semi-axes.
pub fn mockup_shape(
    fac: &Facility,
    scale: f64,
    seed: u64,
    level: u32,
) -> Result<crate::shape::Shape, crate::shape::ShapeError> {
    let a = fac.mockup.semi_axes;
    let semi = [a[0] * scale, a[1] * scale, a[2] * scale];
    match &fac.mockup.shape_model {
        Some(path) => crate::shape::Shape::from_obj(path, semi),
        None => Ok(crate::shape::Shape::procedural(semi, seed, level)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::roles::Hemisphere;

    #[test]
    fn solids_meet_rays_where_the_geometry_says() {
        let cap = Solid::Capsule {
            a: Vector3::new(0.0, 0.0, 0.0),
            b: Vector3::new(1.0, 0.0, 0.0),
            r: 0.5,
        };
        // Along x through the axis: the two end spheres.
        let (t0, t1) = cap.interval(&Vector3::new(-2.0, 0.0, 0.0), &Vector3::x()).unwrap();
        assert!((t0 - 1.5).abs() < 1e-12 && (t1 - 3.5).abs() < 1e-12, "{t0} {t1}");
        // Down onto the body: entry at z = 0.5 with the normal +z.
        let h = cap
            .first_hit(&Vector3::new(0.5, 0.0, 3.0), &-Vector3::z(), 0.0)
            .unwrap();
        assert!((h.t - 2.5).abs() < 1e-12 && (h.normal - Vector3::z()).norm() < 1e-12);
        // A miss beside it.
        assert!(cap.interval(&Vector3::new(0.5, 0.6, 3.0), &-Vector3::z()).is_none());
        // The cylinder has flat ends: along its axis it starts at x = 0, not x = -0.5.
        let cyl = Solid::Cylinder {
            a: Vector3::new(0.0, 0.0, 0.0),
            b: Vector3::new(1.0, 0.0, 0.0),
            r: 0.5,
        };
        let h = cyl
            .first_hit(&Vector3::new(-2.0, 0.1, 0.0), &Vector3::x(), 0.0)
            .unwrap();
        assert!((h.t - 2.0).abs() < 1e-12 && (h.normal + Vector3::x()).norm() < 1e-12);
        let h = cyl
            .first_hit(&Vector3::new(0.5, -3.0, 0.0), &Vector3::y(), 0.0)
            .unwrap();
        assert!((h.t - 2.5).abs() < 1e-12 && (h.normal + Vector3::y()).norm() < 1e-12);
        // The cage from inside: the exit face, its normal facing back in.
        let cage = Solid::Interior {
            c: Vector3::zeros(),
            axes: [Vector3::x(), Vector3::y(), Vector3::z()],
            half: [2.0, 1.0, 1.5],
        };
        let h = cage
            .first_hit(&Vector3::new(0.5, 0.0, 0.0), &Vector3::x(), 0.0)
            .unwrap();
        assert!((h.t - 1.5).abs() < 1e-12 && (h.normal + Vector3::x()).norm() < 1e-12);
        let d = Vector3::new(0.0, 1.0, 1.0).normalize();
        let h = cage.first_hit(&Vector3::zeros(), &d, 0.0).unwrap();
        assert!((h.t - 2f64.sqrt()).abs() < 1e-12 && (h.normal + Vector3::y()).norm() < 1e-12);
    }

    #[test]
    fn the_full_scene_has_the_verdicts_shapes() {
        let fac = Facility::default();
        let q2 = [0.1, 0.2, -0.3, 0.4, -0.5, 0.6];
        let (_, target) = crate::mapping::payload_poses(&fac, 1.0 / 2000.0, Hemisphere::North, &[0.0; 6], &q2);
        let s = Scene::build(
            SceneKind::Full,
            &LegModel::new(&fac, 1.0 / 2000.0, Hemisphere::North),
            &q2,
            fac.rail.position,
            &target,
        );
        let classes: Vec<Class> = s.parts.iter().map(|p| p.class).collect();
        assert_eq!(
            classes,
            [
                Class::Arm,
                Class::Arm,
                Class::Arm,
                Class::Arm,
                Class::Arm,
                Class::Plug,
                Class::Lamp,
                Class::Cage
            ]
        );
        // The plug starts at the flange and ends plug_length further, on the mockup's pole.
        let Solid::Cylinder { a, b, r } = s.parts[5].solid else {
            panic!("plug")
        };
        assert!(((b - a).norm() - fac.mockup.plug_length).abs() < 1e-12);
        assert_eq!(r, fac.mockup.plug_radius);
        let pole = target.apply(&Vector3::new(0.0, 0.0, -fac.mockup.semi_axes[2] / 2000.0));
        assert!((b - pole).norm() < 1e-12, "{b} {pole}");
        // The wrist capsule ends at the flange.
        let Solid::Capsule { b: fl, .. } = s.parts[4].solid else {
            panic!("wrist")
        };
        assert!((fl - a).norm() < 1e-9);
        assert!(Scene::build(
            SceneKind::Mockup,
            &LegModel::new(&fac, 1e-3, Hemisphere::North),
            &q2,
            fac.rail.position,
            &target
        )
        .is_empty());
    }

    #[test]
    fn mask_stats_count_the_hidden_silhouette() {
        let mut m = FrameMasks::background(4, 2);
        // Silhouette of 5 pixels: 3 visible, one under the plug, one under a dot.
        for (i, c) in [
            (0, Class::Asteroid),
            (1, Class::Asteroid),
            (5, Class::Asteroid),
            (2, Class::Plug),
            (6, Class::Dots),
        ] {
            m.class[i] = c.index();
            m.flags[i] = c.bit() | FLAG_SILHOUETTE;
        }
        m.class[3] = Class::Arm.index();
        let s = m.stats();
        assert_eq!((s.asteroid_visible_px, s.asteroid_silhouette_px), (3, 5));
        assert_eq!(s.asteroid_bbox, Some([0, 0, 1, 1]));
        assert!((s.occluded_fraction - 0.4).abs() < 1e-15);
        assert_eq!((s.occluded_by.plug, s.occluded_by.dots, s.occluded_by.arm), (1, 1, 0));
        assert_eq!(FrameMasks::background(3, 3).stats().occluded_fraction, 0.0);
    }
}
