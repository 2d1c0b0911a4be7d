//! Host-side mirrors of the buffers of `shaders/explore.wgsl`, in one place.
//!
//! Every struct is `#[repr(C)]`, [`bytemuck::Pod`], made of `f32`/`u32` only, with every `vec3`
//! of the shader stored as a `vec4` (`[f32; 4]`, the fourth lane either unused or carrying a
//! scalar named in the field's doc) and every `mat3x3<f32>` as three padded columns
//! ([`M3`], 48 bytes, column-major like nalgebra). WGSL's layout rules then coincide with C's
//! and there is no implicit padding; the tests below check sizes and member offsets against the
//! shader itself (parsed by naga).
//!
//! Bindings (group 0):
//!
//! | binding | WGSL                                    | host                 |
//! |---------|-----------------------------------------|----------------------|
//! | 0       | `var<uniform> P: Params`                | [`GpuParams`]        |
//! | 1       | `var<uniform> C: Chunk`                 | [`GpuChunk`]         |
//! | 2       | `var<storage, read> samples: array<SampleRec>` | [`GpuSample`] per selected sample |
//! | 3       | `var<storage, read> cells: array<vec4<f32>>`   | [`GpuCell`] per cell |
//! | 4       | `var<storage, read_write> out: array<CellOut>` | [`GpuCellOut`] per cell |

use crate::constraints::{CellSummary, Evaluator, GROUPS};
use crate::facility::CostKind;
use crate::kinematics::{IVK_EPS_ARM, IVK_EPS_WRIST, MU_EIG_FLOOR};
use crate::mapping::LegData;
use bytemuck::{Pod, Zeroable};
use nalgebra::{Matrix3, Vector3};

/// The shader source.
pub const SHADER_SOURCE: &str = include_str!("../../shaders/explore.wgsl");

/// Threads per workgroup (one workgroup per cell); must equal `WG` in the shader.
pub const WORKGROUP_SIZE: u32 = 64;

/// A `mat3x3<f32>`: three columns, each padded to 16 bytes.
pub type M3 = [[f32; 4]; 3];

/// Evaluator and facility constants (uniform, binding 0). Matrices are column-major.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct GpuParams {
    /// xyz: lamp position `p_L`; w: `d_min`.
    pub lamp_p: [f32; 4],
    /// xyz: unit lamp axis `s_F`; w: `d_max`.
    pub lamp_s: [f32; 4],
    /// xyz: far end of the lamp capsule (`p_L + s_F length`); w: lamp radius.
    pub lamp_b: [f32; 4],
    /// scale dL, time scale dT, dL/dT, 1/dT.
    pub scales: [f32; 4],
    /// Robot base poses in F and their inverses.
    pub base_r: [M3; 2],
    pub base_p: [[f32; 4]; 2],
    pub base_inv_r: [M3; 2],
    pub base_inv_p: [[f32; 4]; 2],
    /// Inverse of the camera frame C in robot 1's flange.
    pub cam_inv_r: M3,
    pub cam_inv_p: [f32; 4],
    /// Robot 2's flange in T (hemisphere and scale of the evaluator).
    pub fit_r: M3,
    pub fit_p: [f32; 4],
    /// `tool0` in link 6.
    pub tool_r: M3,
    pub tool_p: [f32; 4],
    /// xyz: `tool_r^T e_x` (link-6 x axis in the flange frame).
    pub tool_rt_x: [f32; 4],
    /// Joint origins in the parent link (xyz).
    pub joint_origin: [[f32; 4]; 6],
    /// Joint axes (xyz) and w: sign of the axis relative to z, y, y, x, y, x.
    pub joint_axis: [[f32; 4]; 6],
    /// Lower + margin, upper - margin, speed limit - margin, unused.
    pub joint_lim: [[f32; 4]; 6],
    /// d1, a1, a2, L (forearm offset length).
    pub geo0: [f32; 4],
    /// fx, fz, d6, alpha.
    pub geo1: [f32; 4],
    /// Cage planes: xyz inward normal, w offset.
    pub planes: [[f32; 4]; 6],
    /// reach min + m, reach max - m, phase_min, robot margin.
    pub lim: [f32; 4],
    /// distance margin, mockup half-length, mockup radius, camera body radius.
    pub misc: [f32; 4],
    /// Link radii: base, turret, upper arm, forearm.
    pub radii: [f32; 4],
    /// wrist radius, cost kind (0 linear, 1 angular, 2 both), wrist q5 sign, IVK eps (arm).
    pub misc2: [f32; 4],
    /// IVK eps (wrist), mu eigenvalue floor, sign of the closed-form arm determinant, sign of
    /// the closed-form wrist determinant (see [`ivk_det_signs`]).
    pub misc3: [f32; 4],
}

/// Per-dispatch counts (uniform, binding 1).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, Default)]
pub struct GpuChunk {
    pub n_samples: u32,
    pub n_cells: u32,
    pub pad0: u32,
    pub pad1: u32,
}

/// x-independent data of one sample (storage, binding 2), from [`LegData`].
///
/// The relative rotations of the two-point scheme are stored as `rel - I` (computed in f64),
/// so that the shader forms `B_{k+} rel B_{k-}^T - I` without cancellation in f32.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct GpuSample {
    /// `A_k C_NC,k`.
    pub pc: M3,
    /// `A_k C_NT,k`.
    pub pt: M3,
    /// `A_{k+} A_{k-}^T - I`.
    pub e_scene: M3,
    /// `P^C_{k+} P^C_{k-}^T - I`.
    pub e_camera: M3,
    /// `P^T_{k+} P^T_{k-}^T - I`.
    pub e_target: M3,
    /// xyz: `A_k r_k` [m]; w: `tau_k` [facility s].
    pub ar: [f32; 4],
    /// xyz: `A_k v_k` [m/s]; w: phase angle [rad].
    pub av: [f32; 4],
    /// `tau_{k-}`, `tau_{k+} - tau_{k-}`, `1/(t_{k+} - t_{k-})`, unused.
    pub stencil: [f32; 4],
}

/// One cell: x1, x2, x3, unused (storage, binding 3).
pub type GpuCell = [f32; 4];

/// Per-cell reduction (storage, binding 4).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, Default, PartialEq)]
pub struct GpuCellOut {
    /// Worst value of each of the 7 groups; index 7: overall worst.
    pub group_max: [f32; 8],
    pub worst_row: u32,
    /// Position of the worst sample in the uploaded (selected) sample list.
    pub worst_pos: u32,
    pub infeasible: u32,
    /// Mean cost over the samples.
    pub cost: f32,
}

fn v4(v: &Vector3<f64>, w: f64) -> [f32; 4] {
    [v.x as f32, v.y as f32, v.z as f32, w as f32]
}

/// A 3x3 matrix as three padded f32 columns.
pub fn m3(m: &Matrix3<f64>) -> M3 {
    let c = |j: usize| [m[(0, j)] as f32, m[(1, j)] as f32, m[(2, j)] as f32, 0.0];
    [c(0), c(1), c(2)]
}

impl GpuParams {
    /// Constants of an evaluator (facility already resolved for its scale).
    pub fn from_evaluator(ev: &Evaluator) -> Self {
        let fac = &ev.fac;
        let arm = &ev.arm;
        let s = fac.lamp_axis();
        let [dmin, dmax] = fac.target_distance;
        let mounts = &ev.mounts;
        let cam_inv = mounts.camera_in_flange.inverse();
        let tool = arm.spec.tool();
        let tool_rt_x = tool.r.transpose() * Vector3::x();
        let ref_axes = [
            Vector3::z(),
            Vector3::y(),
            Vector3::y(),
            Vector3::x(),
            Vector3::y(),
            Vector3::x(),
        ];
        let mut joint_origin = [[0.0f32; 4]; 6];
        let mut joint_axis = [[0.0f32; 4]; 6];
        let mut joint_lim = [[0.0f32; 4]; 6];
        for (i, j) in arm.spec.joints.iter().enumerate() {
            let ax = Vector3::new(j.axis[0], j.axis[1], j.axis[2]);
            joint_origin[i] = v4(&Vector3::new(j.origin[0], j.origin[1], j.origin[2]), 0.0);
            joint_axis[i] = v4(&ax, ax.dot(&ref_axes[i]).signum());
            joint_lim[i] = [ev.q_lim[i].0 as f32, ev.q_lim[i].1 as f32, ev.v_lim[i] as f32, 0.0];
        }
        let g = &arm.geo;
        let l = g.fx.hypot(g.fz);
        let alpha = g.fz.atan2(g.fx);
        let mut planes = [[0.0f32; 4]; 6];
        for (i, (n, c)) in ev.planes.iter().enumerate() {
            planes[i] = v4(n, *c);
        }
        let links = &fac.links;
        Self {
            lamp_p: v4(&fac.lamp_position(), dmin),
            lamp_s: v4(&s, dmax),
            lamp_b: v4(&ev.lamp.b, ev.lamp.r),
            scales: [
                ev.scale as f32,
                fac.time_scale as f32,
                (ev.scale / fac.time_scale) as f32,
                (1.0 / fac.time_scale) as f32,
            ],
            base_r: [m3(&mounts.base[0].r), m3(&mounts.base[1].r)],
            base_p: [v4(&mounts.base[0].p, 0.0), v4(&mounts.base[1].p, 0.0)],
            base_inv_r: [m3(&mounts.base_inv[0].r), m3(&mounts.base_inv[1].r)],
            base_inv_p: [v4(&mounts.base_inv[0].p, 0.0), v4(&mounts.base_inv[1].p, 0.0)],
            cam_inv_r: m3(&cam_inv.r),
            cam_inv_p: v4(&cam_inv.p, 0.0),
            fit_r: m3(&mounts.flange_in_target.r),
            fit_p: v4(&mounts.flange_in_target.p, 0.0),
            tool_r: m3(&tool.r),
            tool_p: v4(&tool.p, 0.0),
            tool_rt_x: v4(&tool_rt_x, 0.0),
            joint_origin,
            joint_axis,
            joint_lim,
            geo0: [g.d1 as f32, g.a1 as f32, g.a2 as f32, l as f32],
            geo1: [g.fx as f32, g.fz as f32, g.d6 as f32, alpha as f32],
            planes,
            lim: [
                ev.reach_lim.0 as f32,
                ev.reach_lim.1 as f32,
                ev.phase_min as f32,
                fac.margins.robot as f32,
            ],
            misc: [
                fac.margins.distance as f32,
                ev.mockup_half as f32,
                ev.mockup_radius as f32,
                fac.camera_mount.body_radius as f32,
            ],
            radii: [
                links.base as f32,
                links.turret as f32,
                links.upper_arm as f32,
                links.forearm as f32,
            ],
            misc2: [
                links.wrist as f32,
                match fac.cost {
                    CostKind::Linear => 0.0,
                    CostKind::Angular => 1.0,
                    CostKind::Both => 2.0,
                },
                fac.wrist.q5_sign as f32,
                IVK_EPS_ARM as f32,
            ],
            misc3: {
                let (sa, sw) = ivk_det_signs(arm);
                [IVK_EPS_WRIST as f32, MU_EIG_FLOOR as f32, sa as f32, sw as f32]
            },
        }
    }
}

/// Closed forms of the two IVK determinants of [`crate::kinematics::Arm::ivk_of`], which the
/// shader uses instead of the f32 cross products (whose noise, ~1e-7, the 1e-9 regularisation
/// would not absorb at singular configurations):
///
/// - arm: `det[z_i x (p_w - p_i)]_{i=1..3} = s_a r a2 L cos(q3' + alpha)`, with `r` the signed
///   horizontal distance of the wrist centre from the joint-1 axis along the arm plane
///   (azimuth `sign_1 q1`), `q3' = -sign_3 q3` the reference-axis elbow angle;
/// - wrist: `det[z_4 z_5 z_6] = s_w sin(q5)`.
///
/// Returns `(s_a, s_w)`, read off the arm at a generic configuration; a unit test checks both
/// identities at random configurations in f64.
pub fn ivk_det_signs(arm: &crate::kinematics::Arm) -> (f64, f64) {
    let q = [0.1, 0.4, 0.3, 0.2, -0.7, 0.5];
    let (da, fa, dw, fw) = ivk_dets(arm, &q);
    ((da / fa).signum(), (dw / fw).signum())
}

/// (cross-product arm det, closed form without sign, wrist det, closed form without sign).
fn ivk_dets(arm: &crate::kinematics::Arm, q: &[f64; 6]) -> (f64, f64, f64, f64) {
    let f = arm.fk_frames(q);
    let pw = f.wrist_centre();
    let c = |i: usize| f.axes[i].cross(&(pw - f.joints[i].p));
    let da = c(0).dot(&c(1).cross(&c(2)));
    let dw = f.axes[3].dot(&f.axes[4].cross(&f.axes[5]));
    let g = &arm.geo;
    let l = g.fx.hypot(g.fz);
    let alpha = g.fz.atan2(g.fx);
    let sg = |i: usize| {
        let a = arm.spec.joints[i].axis;
        let r = [
            [0.0, 0.0, 1.0],
            [0.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 0.0, 0.0],
        ][i];
        (a[0] * r[0] + a[1] * r[1] + a[2] * r[2]).signum()
    };
    let az = sg(0) * q[0];
    let r = pw.x * az.cos() + pw.y * az.sin();
    let q3r = -sg(2) * q[2];
    let fa = r * g.a2 * l * (q3r + alpha).cos();
    (da, fa, dw, q[4].sin())
}

impl GpuSample {
    /// Record of sample `k` of a leg.
    pub fn from_leg(d: &LegData, k: usize) -> Self {
        let (m, p, dt) = d.stencil[k];
        let i = Matrix3::identity();
        Self {
            pc: m3(&d.pc[k]),
            pt: m3(&d.pt[k]),
            e_scene: m3(&(d.rel_scene[k] - i)),
            e_camera: m3(&(d.rel_camera[k] - i)),
            e_target: m3(&(d.rel_target[k] - i)),
            ar: v4(&d.ar[k], d.tau[k]),
            av: v4(&d.av[k], d.phase[k]),
            stencil: [d.tau[m] as f32, (d.tau[p] - d.tau[m]) as f32, (1.0 / dt) as f32, 0.0],
        }
    }
}

/// Records of the selected samples of a leg, in the order given.
pub fn samples_of(d: &LegData, samples: &[usize]) -> Vec<GpuSample> {
    samples.iter().map(|&k| GpuSample::from_leg(d, k)).collect()
}

/// A cell record.
pub fn cell_of(x: &[f64; 3]) -> GpuCell {
    [x[0] as f32, x[1] as f32, x[2] as f32, 0.0]
}

/// Smallest finite f32: the shader's stand-in for negative infinity.
pub const NEG_BIG: f32 = -f32::MAX;

fn widen(v: f32) -> f64 {
    if v <= NEG_BIG {
        f64::NEG_INFINITY
    } else {
        v as f64
    }
}

impl GpuCellOut {
    /// The f64 summary; `samples` is the list that was uploaded (maps positions to indices).
    pub fn to_summary(&self, samples: &[usize]) -> CellSummary {
        let mut group_max = [0.0; GROUPS];
        for (g, v) in group_max.iter_mut().enumerate() {
            *v = widen(self.group_max[g]);
        }
        CellSummary {
            group_max,
            g_max: widen(self.group_max[7]),
            worst_row: self.worst_row as usize,
            worst_sample: samples.get(self.worst_pos as usize).copied().unwrap_or(0),
            infeasible_samples: self.infeasible,
            cost: self.cost as f64,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{offset_of, size_of};

    #[test]
    fn host_sizes_and_offsets() {
        assert_eq!(size_of::<M3>(), 48);
        assert_eq!(size_of::<GpuChunk>(), 16);
        assert_eq!(size_of::<GpuSample>(), 5 * 48 + 3 * 16);
        assert_eq!(offset_of!(GpuSample, ar), 240);
        assert_eq!(offset_of!(GpuSample, stencil), 272);
        assert_eq!(size_of::<GpuCell>(), 16);
        assert_eq!(size_of::<GpuCellOut>(), 48);
        assert_eq!(offset_of!(GpuCellOut, worst_row), 32);
        assert_eq!(offset_of!(GpuCellOut, cost), 44);
        // Params: only vec4 and mat3x3 members, each 16-byte aligned, no implicit padding.
        assert_eq!(size_of::<GpuParams>() % 16, 0);
        assert_eq!(offset_of!(GpuParams, base_r), 64);
        assert_eq!(offset_of!(GpuParams, base_p), 64 + 96);
    }

    /// Parse the shader with naga, validate it, and return the module with its layouter.
    fn parsed() -> (naga::Module, naga::proc::Layouter) {
        let module = naga::front::wgsl::parse_str(SHADER_SOURCE).unwrap_or_else(|e| {
            panic!("{}", e.emit_to_string(SHADER_SOURCE));
        });
        let mut v =
            naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::empty());
        if let Err(e) = v.validate(&module) {
            panic!("{}", e.emit_to_string(SHADER_SOURCE));
        }
        let mut lay = naga::proc::Layouter::default();
        lay.update(module.to_ctx()).expect("layout");
        (module, lay)
    }

    /// Size and (name, offset) of every member of the WGSL struct `name`.
    fn wgsl_struct(module: &naga::Module, lay: &naga::proc::Layouter, name: &str) -> (u32, Vec<(String, u32)>) {
        for (h, ty) in module.types.iter() {
            if ty.name.as_deref() == Some(name) {
                if let naga::TypeInner::Struct { members, .. } = &ty.inner {
                    let m = members
                        .iter()
                        .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
                        .collect();
                    return (lay[h].size, m);
                }
            }
        }
        panic!("struct {name} not in the shader");
    }

    #[test]
    fn shader_validates_with_naga() {
        let (module, _) = parsed();
        assert!(module.entry_points.iter().any(|e| e.name == "main"));
        let wg = module
            .entry_points
            .iter()
            .find(|e| e.name == "main")
            .unwrap()
            .workgroup_size;
        assert_eq!(wg, [WORKGROUP_SIZE, 1, 1]);
    }

    macro_rules! check_struct {
        ($module:expr, $lay:expr, $wgsl:literal, $host:ty, [$($field:ident),* $(,)?]) => {{
            let (size, members) = wgsl_struct(&$module, &$lay, $wgsl);
            assert_eq!(size as usize, size_of::<$host>(), "size of {}", $wgsl);
            let host: Vec<(String, u32)> = vec![$((stringify!($field).to_string(), offset_of!($host, $field) as u32)),*];
            assert_eq!(members, host, "members of {}", $wgsl);
        }};
    }

    #[test]
    fn wgsl_layouts_match_host() {
        let (module, lay) = parsed();
        check_struct!(
            module,
            lay,
            "Params",
            GpuParams,
            [
                lamp_p,
                lamp_s,
                lamp_b,
                scales,
                base_r,
                base_p,
                base_inv_r,
                base_inv_p,
                cam_inv_r,
                cam_inv_p,
                fit_r,
                fit_p,
                tool_r,
                tool_p,
                tool_rt_x,
                joint_origin,
                joint_axis,
                joint_lim,
                geo0,
                geo1,
                planes,
                lim,
                misc,
                radii,
                misc2,
                misc3,
            ]
        );
        check_struct!(module, lay, "Chunk", GpuChunk, [n_samples, n_cells, pad0, pad1]);
        check_struct!(
            module,
            lay,
            "SampleRec",
            GpuSample,
            [pc, pt, e_scene, e_camera, e_target, ar, av, stencil,]
        );
        check_struct!(
            module,
            lay,
            "CellOut",
            GpuCellOut,
            [group_max, worst_row, worst_pos, infeasible, cost,]
        );
    }

    #[test]
    fn closed_form_ivk_determinants() {
        let arm = crate::kinematics::Arm::gp12();
        let (sa, sw) = ivk_det_signs(&arm);
        let mut rng = crate::rng::XorShift64::new(99);
        let mut rnd = || rng.uniform(-1.0, 1.0);
        for _ in 0..1000 {
            let q = [
                3.0 * rnd(),
                2.0 * rnd(),
                2.5 * rnd(),
                3.0 * rnd(),
                3.0 * rnd(),
                3.0 * rnd(),
            ];
            let (da, fa, dw, fw) = ivk_dets(&arm, &q);
            assert!((da - sa * fa).abs() < 1e-12, "arm {da} vs {}", sa * fa);
            assert!((dw - sw * fw).abs() < 1e-12, "wrist {dw} vs {}", sw * fw);
        }
    }

    #[test]
    fn conversions_from_evaluator_and_leg() {
        use crate::facility::Facility;
        let fac = Facility::default().resolved_for(1.0 / 2000.0);
        let ev = Evaluator::new(&fac, 1.0 / 2000.0, 1.0);
        let p = GpuParams::from_evaluator(&ev);
        assert_eq!(p.scales[0], (1.0f64 / 2000.0) as f32);
        assert_eq!(p.joint_axis[2][3], -1.0); // joint 3 about -y
        assert_eq!(p.joint_lim[0][1], ev.q_lim[0].1 as f32);
        assert!((p.geo0[0] - 0.45).abs() < 1e-7);
        let c = [[0.3, -0.01, 0.5], [1.0, 0.0, 1.0]];
        let out = GpuCellOut {
            group_max: [NEG_BIG, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 6.0],
            worst_row: 160,
            worst_pos: 1,
            infeasible: 2,
            cost: 1.5,
        };
        let s = out.to_summary(&[3, 7]);
        assert_eq!(s.group_max[0], f64::NEG_INFINITY);
        assert_eq!(
            (s.g_max, s.worst_row, s.worst_sample, s.infeasible_samples),
            (6.0, 160, 7, 2)
        );
        assert_eq!(cell_of(&c[0])[1], -0.01f32);
    }
}
