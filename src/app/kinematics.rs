//! `kin fk | ik | jac` (an arm's kinematics as JSON: radians, metres, `base_link` to `tool0`;
//! the GP12 unless `--arm` names another preset of [`crate::arms`]), `kin arms` (the presets),
//! `kin fk-batch | ik-batch` (the same on CSV files, for the outside checks) and
//! `validate-kinematics` (FK(IK) on random poses, the IVK integration check against IK, and the
//! singularity-proximity figure `1/mu1` over (q3, q5)).

use super::AppError;
use crate::io::write_json;
use crate::kinematics::{Arm, GP12};
use crate::plot::{render_lines, LinePanel, Series};
use crate::rotation::{matrix_to_quat, quat_wxyz};
use std::path::Path;

/// `kin fk`: flange pose in `base_link` as JSON.
pub fn kin_fk(arm: &Arm, q: [f64; 6]) -> serde_json::Value {
    let f = arm.fk(&q);
    let r: Vec<Vec<f64>> = (0..3).map(|i| (0..3).map(|j| f.r[(i, j)]).collect()).collect();
    serde_json::json!({
        "position": [f.p.x, f.p.y, f.p.z],
        "rotation": r,
        "quaternion": quat_wxyz(&matrix_to_quat(&f.r)),
    })
}

/// Validate a pose given as position and scalar-first quaternion (norm within 1e-6 of one).
pub fn pose_from_args(v: [f64; 7]) -> Result<crate::rotation::Pose, AppError> {
    if v.iter().any(|x| !x.is_finite()) {
        return Err(AppError::NonFinitePose(v));
    }
    let q = nalgebra::Quaternion::new(v[3], v[4], v[5], v[6]);
    let n = q.norm();
    if (n - 1.0).abs() > crate::mission::QUAT_NORM_TOL {
        return Err(AppError::QuaternionNorm {
            q: [v[3], v[4], v[5], v[6]],
            norm: n,
            tol: crate::mission::QUAT_NORM_TOL,
        });
    }
    let uq = nalgebra::UnitQuaternion::from_quaternion(q);
    Ok(crate::rotation::Pose::new(
        crate::rotation::quat_to_matrix(&uq),
        nalgebra::Vector3::new(v[0], v[1], v[2]),
    ))
}

/// `kin ik`: every IK solution as JSON.
pub fn kin_ik(arm: &Arm, v: [f64; 7]) -> Result<serde_json::Value, AppError> {
    let pose = pose_from_args(v)?;
    let sols: Vec<serde_json::Value> = arm
        .ik_all(&pose)
        .iter()
        .map(|s| serde_json::json!({"branch": s.branch(), "joints": s.joints}))
        .collect();
    Ok(serde_json::json!({ "solutions": sols }))
}

/// `kin jac`: Jacobian, indicators and singularity proximity as JSON.
pub fn kin_jac(arm: &Arm, q: [f64; 6]) -> serde_json::Value {
    let j = arm.jacobian(&q);
    let m = crate::kinematics::manipulability(&j);
    let rows: Vec<Vec<f64>> = (0..6).map(|i| (0..6).map(|c| j[(i, c)]).collect()).collect();
    let (pv, pw) = crate::kinematics::singularity_proximity(&m);
    serde_json::json!({
        "jacobian": rows,
        "mu1_v": m.linear.mu1, "mu2_v": m.linear.mu2, "mu3_v": m.linear.mu3,
        "mu1_w": m.angular.mu1, "mu2_w": m.angular.mu2, "mu3_w": m.angular.mu3,
        "singularity_proximity": {"linear": pv, "angular": pw,
            "meaning": "1/mu1: 1 = isotropic, 0 = singular"},
    })
}

/// `kin arms`: every preset with its joint data and the description it comes from, then the
/// arms a facility file describes (`described`, their OPW description as the joint chain).
pub fn kin_arms(described: &[&'static crate::arms::Preset]) -> serde_json::Value {
    let arms: Vec<serde_json::Value> = crate::arms::PRESETS
        .iter()
        .chain(described.iter().copied())
        .map(|p| {
            let mut v = serde_json::to_value(p).expect("a preset serialises");
            v["source"] = p.description.label().into();
            v
        })
        .collect();
    serde_json::json!({ "arms": arms })
}

/// The rows of a CSV of `N` finite numbers per row under a header (errors name the file, the line
/// and the field).
fn read_rows<const N: usize>(path: &Path, fields: [&str; N]) -> Result<Vec<[f64; N]>, AppError> {
    let bad = |line: usize, field: &str, reason: String| AppError::KinCsv {
        file: path.to_path_buf(),
        line,
        field: field.to_string(),
        reason,
    };
    let mut rd = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_path(path)
        .map_err(|e| bad(0, "-", e.to_string()))?;
    let header = rd.headers().map_err(|e| bad(1, "-", e.to_string()))?.clone();
    let names: Vec<&str> = header.iter().map(str::trim).collect();
    if names != fields {
        return Err(bad(
            1,
            "header",
            format!("expected `{}`, found `{}`", fields.join(","), names.join(",")),
        ));
    }
    let mut out = Vec::new();
    for (i, rec) in rd.records().enumerate() {
        let line = i + 2;
        let rec = rec.map_err(|e| bad(line, "-", e.to_string()))?;
        if rec.len() != N {
            return Err(bad(line, "-", format!("{} fields, expected {N}", rec.len())));
        }
        let mut row = [0.0; N];
        for (k, v) in rec.iter().enumerate() {
            row[k] = v
                .trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| bad(line, fields[k], format!("`{v}` is not a finite number")))?;
        }
        out.push(row);
    }
    Ok(out)
}

/// `kin fk-batch`: the flange pose of every joint vector of a CSV (`q1..q6` [rad]) as CSV:
/// position [m] and the rotation matrix row by row, each the shortest decimal that round-trips.
pub fn kin_fk_batch(arm: &Arm, path: &Path) -> Result<String, AppError> {
    let rows = read_rows(path, ["q1", "q2", "q3", "q4", "q5", "q6"])?;
    let mut s = String::from("x,y,z,r00,r01,r02,r10,r11,r12,r20,r21,r22\n");
    for q in rows {
        let f = arm.fk(&q);
        let mut v = vec![f.p.x, f.p.y, f.p.z];
        v.extend(
            (0..3)
                .flat_map(|i| (0..3).map(move |j| (i, j)))
                .map(|(i, j)| f.r[(i, j)]),
        );
        s.push_str(&v.iter().map(|x| crate::io::fmt_f64(*x)).collect::<Vec<_>>().join(","));
        s.push('\n');
    }
    Ok(s)
}

/// `kin ik-batch`: every IK branch inside the limits of every pose of a CSV (position [m], rotation
/// matrix row by row, orthonormal within 1e-9) as CSV rows `pose,branch,q1..q6` (`pose` the
/// 0-based row; a pose out of reach has no row).
pub fn kin_ik_batch(arm: &Arm, path: &Path) -> Result<String, AppError> {
    let fields = [
        "x", "y", "z", "r00", "r01", "r02", "r10", "r11", "r12", "r20", "r21", "r22",
    ];
    let rows = read_rows(path, fields)?;
    let mut s = String::from("pose,branch,q1,q2,q3,q4,q5,q6\n");
    for (i, v) in rows.iter().enumerate() {
        let r = nalgebra::Matrix3::new(v[3], v[4], v[5], v[6], v[7], v[8], v[9], v[10], v[11]);
        let off = (r.transpose() * r - nalgebra::Matrix3::identity()).abs().max();
        if off > 1e-9 || r.determinant() <= 0.0 {
            return Err(AppError::KinCsv {
                file: path.to_path_buf(),
                line: i + 2,
                field: "r00..r22".into(),
                reason: format!("not a rotation (|R^T R - I| = {off:.1e}, det {:.3})", r.determinant()),
            });
        }
        let pose = crate::rotation::Pose::new(r, nalgebra::Vector3::new(v[0], v[1], v[2]));
        for sol in arm.ik_all(&pose) {
            s.push_str(&format!("{i},{}", sol.branch()));
            for q in sol.joints {
                s.push(',');
                s.push_str(&crate::io::fmt_f64(q));
            }
            s.push('\n');
        }
    }
    Ok(s)
}

/// `validate-kinematics`: FK(IK) on random poses and the IVK integration check, with a plot.
pub fn validate_kinematics(out: &Path, poses: usize) -> Result<String, AppError> {
    crate::io::create_dir_all(out)?;
    let t0 = std::time::Instant::now();
    let fk = crate::validate::fk_ik_check(poses, 0x5EED_2026);
    let fk_s = t0.elapsed().as_secs_f64();
    let way = crate::validate::default_waypoints();
    let mut runs = Vec::new();
    for n in [250usize, 1000, 4000] {
        let c = crate::validate::ivk_integration_check(&way, n);
        runs.push(c);
    }
    let best = runs.last().expect("runs");
    let series: Vec<Series> = (0..6)
        .map(|j| Series {
            label: format!("joint {}", j + 1),
            points: best.series.iter().map(|(t, e)| (*t, e[j].abs().max(1e-20))).collect(),
            color: j,
            dashed: false,
        })
        .collect();
    render_lines(
        &out.join("ivk_integration_error.png"),
        &[LinePanel {
            title: format!(
                "|integral of IVK speeds - IK angle|, {} intervals, 5-point Gauss-Legendre",
                best.samples
            ),
            x_label: "time [s]".into(),
            y_label: "|error| [deg]".into(),
            series,
            y_axis: crate::plot::YAxis::Log,
            y_range: None,
        }],
        1,
        1,
        "Jacobian validation (thesis §3.1): spline through task-space waypoints",
    )?;
    singularity_map(&out.join("singularity_proximity.png"))?;
    let ivk: Vec<serde_json::Value> = runs
        .iter()
        .map(|r| serde_json::json!({"intervals": r.samples, "max_error_deg": r.max_error_deg}))
        .collect();
    let v = serde_json::json!({
        "fk_ik": {"poses": fk.poses, "solutions_checked": fk.solutions, "position_max_m": fk.position_max,
                  "attitude_max_rad": fk.attitude_max, "target": 1e-12, "seed": "0x5EED2026"},
        "ivk_integration": {"waypoints": way.len(), "runs": ivk, "target_deg": 1e-7, "thesis_deg": 1e-5},
    });
    write_json(&out.join("kinematics.json"), &v)?;
    let mut text = format!(
        "FK(IK): {} random poses, {} solutions: worst position {:.2e} m, attitude {:.2e} rad (target 1e-12) [{:.1} s]\n",
        fk.poses, fk.solutions, fk.position_max, fk.attitude_max, fk_s
    );
    for r in &runs {
        text.push_str(&format!(
            "IVK integrated vs IK: {} intervals: max error {:.2e} deg (target 1e-7, thesis 1e-5)\n",
            r.samples, r.max_error_deg
        ));
    }
    text.push_str(&format!(
        "wrote {}/kinematics.json, ivk_integration_error.png and singularity_proximity.png\n",
        out.display()
    ));
    Ok(text)
}

/// Singularity-proximity figure: `1/mu1` of `A_v` and `A_w` over (q3, q5) with the other joints
/// at (0, 0.3, ., 0, ., 0): the elbow singularity (forearm aligned with the upper arm) and the
/// wrist singularity (q5 = 0) appear as dark bands.
pub fn singularity_map(path: &Path) -> Result<(), AppError> {
    use crate::plot::{Colors, HeatmapPanel};
    let arm = crate::kinematics::Arm::gp12();
    let (n3, n5) = (181usize, 181usize);
    let l3 = GP12.joints[2];
    let l5 = GP12.joints[4];
    let mut lin = Vec::with_capacity(n3 * n5);
    let mut ang = Vec::with_capacity(n3 * n5);
    for i5 in 0..n5 {
        for i3 in 0..n3 {
            let q3 = l3.lower + (l3.upper - l3.lower) * (i3 as f64 + 0.5) / n3 as f64;
            let q5 = l5.lower + (l5.upper - l5.lower) * (i5 as f64 + 0.5) / n5 as f64;
            let m = crate::kinematics::manipulability(&arm.jacobian(&[0.0, 0.3, q3, 0.0, q5, 0.0]));
            let (pv, pw) = crate::kinematics::singularity_proximity(&m);
            lin.push(pv);
            ang.push(pw);
        }
    }
    let panel = |title: &str, values: Vec<f64>| HeatmapPanel {
        title: title.into(),
        x_label: "q3 [deg]".into(),
        y_label: "q5 [deg]".into(),
        colorbar_label: "1/mu1 (0 = singular)".into(),
        nx: n3,
        ny: n5,
        x_range: (l3.lower.to_degrees(), l3.upper.to_degrees()),
        y_range: (l5.lower.to_degrees(), l5.upper.to_degrees()),
        values,
        vmin: 0.0,
        vmax: 1.0,
        palette: Colors::Viridis,
        masked: None,
        masked_label: String::new(),
        marks: vec![],
        marks_label: String::new(),
        contour: None,
        wrap_x: false,
        points: vec![],
        points_label: String::new(),
    };
    crate::plot::render_heatmaps(
        path,
        &[panel("linear: 1/mu1(A_v)", lin), panel("angular: 1/mu1(A_w)", ang)],
        "GP12 singularity proximity over (q3, q5), q2 = 0.3 rad, q1 = q4 = q6 = 0",
    )?;
    Ok(())
}
