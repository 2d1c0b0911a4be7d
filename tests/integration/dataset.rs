//! dataset integration tests: a small MAPDIR is built here (IK on hand-placed poses, then the
//! digital twin for the commanded columns), exported, and the output checked against the poses.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use raffaello::camera::CameraModel;
use raffaello::dataset::{export, export_with, job_file, DatasetError, ExportOptions, JobConfig};
use raffaello::facility::Facility;
use raffaello::kinematics::{Arm, IkTracker, Joints};
use raffaello::mapping::payload_poses;
use raffaello::roles::{Hemisphere, Robot};
use raffaello::rotation::{angle_between, matrix_to_quat, quat_wxyz, rodrigues, Pose};
use std::path::{Path, PathBuf};

const SCALE: f64 = 0.0005;

fn facility() -> Facility {
    let mut fac = Facility::default();
    let f = 64.0 / 15f64.to_radians().tan();
    fac.camera = CameraModel {
        fx: f,
        fy: f,
        cx: 63.5,
        cy: 63.5,
        width: 128,
        height: 128,
        ..CameraModel::default()
    };
    fac
}

/// Camera pose at `p` looking at `target`, image up along +z_F.
fn look_at(p: Vector3<f64>, target: Vector3<f64>) -> Pose {
    let z = (target - p).normalize();
    let y = (-Vector3::z() + z * z.z).normalize();
    let x = y.cross(&z);
    Pose::new(Matrix3::from_columns(&[x, y, z]), p)
}

struct Leg {
    q1: Vec<Joints>,
    q2: Vec<Joints>,
}

/// Write `legs/<id>/` with `n` samples: the target at the nominal centre (attitude `c_ft0`
/// turned by 0.1 rad per sample about z_F), the camera 0.45 m away on the robot-1 side, moving
/// on an arc and always aimed at the target centre. Joints from IK, cam/tgt columns from FK.
fn write_leg(map: &Path, id: &str, hemisphere: Hemisphere, c_ft0: Matrix3<f64>, n: usize) -> Leg {
    let fac = facility();
    let arm = Arm::gp12();
    let mounts = raffaello::mapping::Mounts::new(&fac, SCALE, hemisphere);
    let p_t = fac.target_centre(fac.distance_of(0.6));
    let mut tr = [IkTracker::new(fac.wrist), IkTracker::new(fac.wrist)];
    let mut leg = Leg { q1: vec![], q2: vec![] };
    let mut text = String::from("t_mission,t_facility");
    for r in ["q1", "q2", "dq1", "dq2"] {
        for j in 1..=6 {
            text += &format!(",{r}_{j}");
        }
    }
    text += ",cam_x,cam_y,cam_z,cam_qw,cam_qx,cam_qy,cam_qz,tgt_x,tgt_y,tgt_z,tgt_qw,tgt_qx,tgt_qy,tgt_qz,phase_deg,mu1_r1,mu1_r2,g_max,extra";
    text += ",lamp_x,lamp_y,lamp_z,lamp_axis_x,lamp_axis_y,lamp_axis_z,rail\n";
    // The written header is the schema's (plus a column the reader ignores).
    assert_eq!(
        text.trim_end().replace(",extra", ""),
        raffaello::products::TrajectoryRow::header().join(",")
    );
    for k in 0..n {
        let th = -0.15 + 0.07 * k as f64;
        let p_c = p_t + rodrigues(&Vector3::z(), th) * Vector3::new(-0.45, 0.0, 0.03 * k as f64);
        let cam = look_at(p_c, p_t);
        let tgt = Pose::new(rodrigues(&Vector3::z(), 0.1 * k as f64) * c_ft0, p_t);
        let e1 = mounts.base_inv[0].compose(&cam.compose(&mounts.camera_in_flange.inverse()));
        let e2 = mounts.base_inv[1].compose(&tgt.compose(&mounts.flange_in_target));
        let (q1, f1) = tr[0].next(&arm, &e1);
        let (q2, f2) = tr[1].next(&arm, &e2);
        assert!(f1.is_none() && f2.is_none(), "test scene out of reach: {f1:?} {f2:?}");
        let (c, t) = payload_poses(&fac, SCALE, hemisphere, &q1, &q2);
        assert!((c.p - cam.p).norm() < 1e-9 && angle_between(&c.r, &cam.r) < 1e-9);
        assert!((t.p - tgt.p).norm() < 1e-9 && angle_between(&t.r, &tgt.r) < 1e-9);
        let los = (c.p - t.p).normalize();
        let phase = los.dot(&fac.lamp_axis()).acos().to_degrees();
        let mut row: Vec<f64> = vec![60.0 * k as f64, 0.6 * k as f64];
        row.extend(q1.iter().chain(&q2));
        row.extend([0.0; 12]);
        for p in [&c, &t] {
            row.extend([p.p.x, p.p.y, p.p.z]);
            row.extend(quat_wxyz(&matrix_to_quat(&p.r)));
        }
        row.extend([phase, 1.5, 1.7, -0.1, 42.0]);
        let axis = fac.lamp_axis();
        row.extend(fac.lamp.position);
        row.extend([axis.x, axis.y, axis.z, fac.rail.position]);
        text += &row.iter().map(|v| format!("{v}")).collect::<Vec<_>>().join(",");
        text += "\n";
        leg.q1.push(q1);
        leg.q2.push(q2);
    }
    let dir = map.join("legs").join(id);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("trajectory.csv"), text).unwrap();
    std::fs::write(dir.join("facility.toml"), fac.to_toml()).unwrap();
    std::fs::write(
        dir.join("solution.json"),
        format!(
            "{{\"leg\": \"{id}\", \"x\": [0.3, 0.0, 0.6], \"scale\": {SCALE}, \"hemisphere\": {:.1}, \"status\": \"converged\", \"feasible\": true}}\n",
            hemisphere.sign()
        ),
    )
    .unwrap();
    leg
}

/// Two legs: 2.1 (north, 5 samples) and 2.2 (south: mockup upside down, 3 samples).
fn build_map(root: &Path) -> (PathBuf, Leg, Leg) {
    let map = root.join("map");
    let a = write_leg(&map, "2.1", Hemisphere::North, Matrix3::identity(), 5);
    let b = write_leg(
        &map,
        "2.2",
        Hemisphere::South,
        rodrigues(&Vector3::x(), std::f64::consts::PI),
        3,
    );
    (map, a, b)
}

fn read_json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn arr<const N: usize>(v: &serde_json::Value) -> [f64; N] {
    let a = v.as_array().unwrap();
    assert_eq!(a.len(), N);
    std::array::from_fn(|i| a[i].as_f64().unwrap())
}

#[test]
fn labels_agree_with_the_poses_they_came_from() {
    let dir = tempfile::tempdir().unwrap();
    let (map, leg_a, leg_b) = build_map(dir.path());
    let out = dir.path().join("out");
    let s = export(&map, &out, 2).unwrap();
    assert_eq!(s.frames, 3 + 2);
    assert_eq!(s.legs.len(), 2);
    assert_eq!(s.legs[0].leg, "2.1");
    assert_eq!(s.legs[1].hemisphere, Hemisphere::South);
    assert!(s.max_position_diff_m < 1e-12 && s.max_attitude_diff_rad < 1e-9, "{s:?}");
    assert!(s.warning.contains("PLACEHOLDER"));
    assert_eq!(s.joint_limit_violations, 0);
    assert_eq!(s.undistort_failures, 0);
    // The camera is aimed at the target centre: pointing error at round-off level.
    assert!(s.max_pointing_error_px.unwrap() < 1e-6, "{s:?}");

    let fac = facility();
    let mut n = 0;
    for (id, leg, hemi, ks) in [
        ("2.1", &leg_a, Hemisphere::North, vec![0, 2, 4]),
        ("2.2", &leg_b, Hemisphere::South, vec![0, 2]),
    ] {
        for k in ks {
            let name = format!("{id}_{k:05}");
            assert!(out.join("frames").join(format!("{name}.png")).is_file());
            let l = read_json(&out.join("labels").join(format!("{name}.json")));
            assert_eq!(l["filename"], format!("{name}.png"));
            let j1: [f64; 6] = arr(&l["joints_robot1"]);
            let j2: [f64; 6] = arr(&l["joints_robot2"]);
            assert_eq!(j1, leg.q1[k]);
            assert_eq!(j2, leg.q2[k]);
            // Recompose camera-to-target from the label and compare with the twin's poses.
            let (c, t) = payload_poses(&fac, SCALE, hemi, &j1, &j2);
            let q: [f64; 4] = arr(&l["q_vbs2tango_true"]);
            let c_ct = UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
                .to_rotation_matrix()
                .into_inner();
            let r = Vector3::from(arr::<3>(&l["r_Vo2To_vbs_true"]));
            assert!((c_ct - c.r.transpose() * t.r).norm() < 1e-12);
            assert!((r - c.r.transpose() * (t.p - c.p)).norm() < 1e-12);
            // Any target point: p_C = C_CT p_T + r equals the twin's camera coordinates.
            let p_t = Vector3::new(0.03, -0.02, 0.01);
            assert!((c_ct * p_t + r - c.inverse().apply(&t.apply(&p_t))).norm() < 1e-12);
            let rm = Vector3::from(arr::<3>(&l["r_Vo2To_vbs_mission"]));
            assert!((rm * SCALE - r).norm() < 1e-15 * rm.norm().max(1.0));
            let sun = Vector3::from(arr::<3>(&l["sun_dir_cam"]));
            assert!((sun - c.r.transpose() * fac.lamp_axis()).norm() < 1e-12);
            // Phase angle in C: between the camera-to-target ray reversed and the Sun.
            let phase = (-r.normalize()).dot(&sun).acos().to_degrees();
            assert!((phase - l["phase_deg"].as_f64().unwrap()).abs() < 1e-9);
            assert!((phase - l["phase_deg_mission"].as_f64().unwrap()).abs() < 1e-9);
            // SPEED-style projection of the target origin lands on the labelled centre pixel.
            let px = fac.camera.project(r).unwrap();
            let cpx: [f64; 2] = arr(&l["centre_px"]);
            assert!((px[0] - cpx[0]).abs() < 1e-9 && (px[1] - cpx[1]).abs() < 1e-9);
            assert!(l["t_facility"].as_f64().unwrap() == 0.6 * k as f64);
            assert!(l["leds"].as_array().unwrap().iter().any(|o| o["visible"] == true));
            n += 1;
        }
    }
    assert_eq!(n, 5);
    // The aggregated list holds the same labels in the same order.
    let all = read_json(&out.join("labels.json"));
    let all = all.as_array().unwrap();
    assert_eq!(all.len(), 5);
    assert_eq!(all[3], read_json(&out.join("labels/2.2_00000.json")));
    // camera.json in OpenCV terms.
    let cj = read_json(&out.join("camera.json"));
    assert_eq!(cj["cameraMatrix"][0][2].as_f64().unwrap(), 63.5);
    assert_eq!(cj["cameraMatrix"][2], serde_json::json!([0.0, 0.0, 1.0]));
    assert_eq!(arr::<5>(&cj["distCoeffs"]), fac.camera.dist_coeffs());
    assert_eq!((cj["Nu"].as_u64(), cj["Nv"].as_u64()), (Some(128), Some(128)));
    // poses.csv: one line per frame, joints in degrees.
    let poses = std::fs::read_to_string(out.join("poses.csv")).unwrap();
    let lines: Vec<&str> = poses.lines().collect();
    assert_eq!(lines.len(), 1 + 5);
    assert!(lines[0].starts_with("frame,leg,k,t_mission,t_facility,r1_s_deg"));
    let f: Vec<&str> = lines[2].split(',').collect();
    assert_eq!(f[0], "2.1_00002.png");
    let deg: f64 = f[5].parse().unwrap();
    assert!((deg - leg_a.q1[2][0].to_degrees()).abs() < 1e-12);
    // The frames show a lit mockup.
    let dec = png::Decoder::new(std::fs::File::open(out.join("frames/2.1_00002.png")).unwrap());
    let mut rd = dec.read_info().unwrap();
    let mut buf = vec![0; rd.output_buffer_size()];
    let info = rd.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (128, 128));
    let lit = buf.chunks(3).filter(|p| p[0] > 20 && p[0] == p[1]).count();
    assert!(lit > 100, "{lit} lit pixels");
    assert!(read_json(&out.join("summary.json"))["warning"]
        .as_str()
        .unwrap()
        .contains("PLACEHOLDER"));
}

#[test]
fn job_files_have_the_inform_structure() {
    let dir = tempfile::tempdir().unwrap();
    let (map, leg_a, _) = build_map(dir.path());
    let out = dir.path().join("out");
    export(&map, &out, 2).unwrap();
    for (robot, qs) in [(1, &leg_a.q1), (2, &leg_a.q2)] {
        let bytes = std::fs::read(out.join(format!("jobs/2.1_R{robot}.JBI"))).unwrap();
        let text = String::from_utf8(bytes).unwrap();
        // CRLF everywhere: every LF preceded by CR, no bare CR, ends with CRLF.
        let b = text.as_bytes();
        for (i, &c) in b.iter().enumerate() {
            if c == b'\n' {
                assert!(i > 0 && b[i - 1] == b'\r', "bare LF at byte {i}");
            }
            if c == b'\r' {
                assert!(i + 1 < b.len() && b[i + 1] == b'\n', "bare CR at byte {i}");
            }
        }
        assert!(text.ends_with("END\r\n"));
        let lines: Vec<&str> = text.trim_end_matches("\r\n").split("\r\n").collect();
        assert_eq!(
            &lines[..7],
            &[
                "/JOB",
                &format!("//NAME LEG2_1_R{robot}")[..],
                "//POS",
                "///NPOS 3,0,0,0,0,0",
                "///TOOL 0",
                "///POSTYPE PULSE",
                "///PULSE"
            ]
        );
        // Positions: C00000..C00002, pulses = round(deg * 1000 + 0) with the default placeholders.
        for (n, k) in [0usize, 2, 4].iter().enumerate() {
            let expect: Vec<String> = qs[*k]
                .iter()
                .map(|q| format!("{}", (q.to_degrees() * 1000.0).round() as i64))
                .collect();
            assert_eq!(lines[7 + n], format!("C{n:05}={}", expect.join(",")));
        }
        assert_eq!(lines[10], "//INST");
        assert!(lines[11].starts_with("///DATE "));
        let inst: Vec<&str> = lines[11..].to_vec();
        assert!(inst.contains(&"///ATTR SC,RW"));
        assert!(inst.contains(&"///GROUP1 RB1"));
        let nop = lines.iter().position(|l| *l == "NOP").unwrap();
        assert!(nop > 11 && lines[nop - 1] == "///GROUP1 RB1");
        assert!(
            lines.iter().any(|l| l.starts_with('\'') && l.contains("PLACEHOLDER")),
            "no loud warning"
        );
        // Comments fit the controller's 32-character limit.
        assert!(lines.iter().filter(|l| l.starts_with('\'')).all(|l| l.len() <= 33));
        let movj: Vec<usize> = (0..lines.len()).filter(|&i| lines[i].starts_with("MOVJ")).collect();
        assert_eq!(movj.len(), 3, "NPOS must equal the MOVJ count");
        for (n, &i) in movj.iter().enumerate() {
            assert_eq!(lines[i], format!("MOVJ C{n:05} VJ=5.00 PL=0"));
            assert!(lines[i].ends_with(" PL=0"));
            assert!(lines[i + 1].starts_with("TIMER T="), "dwell after every stop");
        }
        assert!(movj[0] > nop);
        assert_eq!(*lines.last().unwrap(), "END");
    }
}

#[test]
fn job_file_pulses_come_from_the_controller_calibration() {
    use raffaello::dataset::JobPulses;
    use raffaello::robot::pulses::ControllerCalibration;
    let cal = ControllerCalibration {
        source: "test controller".into(),
        r1_pulses_per_degree: [100.0, 200.0, 300.0, 400.0, 500.0, 600.0],
        r1_zero_pulses: [1, 2, 3, 4, 5, -6],
        r2_pulses_per_degree: [10.0; 6],
        ..Default::default()
    };
    let cfg = JobConfig::new(12.5);
    let q = [
        0.5f64.to_radians(),
        -1.0f64.to_radians(),
        0.0,
        2.5f64.to_radians(),
        0.0,
        -0.25f64.to_radians(),
    ];
    let r1 = JobPulses {
        calibration: &cal,
        roles: raffaello::roles::Roles::BUILT_IN,
        robot: Robot::Camera,
        placeholder: None,
    };
    let text = job_file("T_R1", &[q, q], &cfg, &r1, 1.5, &[]).unwrap();
    assert!(text.contains("///NPOS 2,0,0,0,0,0\r\n"));
    assert!(text.contains("C00001=51,-198,3,1004,5,-156\r\n"));
    assert!(text.contains("MOVJ C00001 VJ=12.50 PL=0\r\nTIMER T=1.50\r\n"));
    assert!(text.contains("'PULSES: test controller\r\n") && !text.contains("PLACEHOLDER"));
    // Robot 2 takes its own row of the calibration.
    let r2 = JobPulses {
        robot: Robot::Mockup,
        ..r1
    };
    let text2 = job_file("T_R2", &[q], &cfg, &r2, 1.5, &[]).unwrap();
    assert!(text2.contains("C00000=5,-10,0,25,0,-3\r\n"), "{text2}");
    // A placeholder calibration is written marked DO NOT RUN.
    let marked = JobPulses {
        placeholder: Some("no [controller] table in the facility file"),
        ..r1
    };
    let text3 = job_file("T_R1", &[q], &cfg, &marked, 1.5, &[]).unwrap();
    assert!(text3.contains("///COMM PLACEHOLDER PULSES") && text3.contains("DO NOT RUN"));
    assert!(job_file("T", &[q], &JobConfig::new(0.0), &r1, 1.0, &[]).is_err());
}

#[test]
fn old_job_pulse_keys_are_refused_with_their_new_home() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("facility.toml");
    std::fs::write(
        &path,
        "[job]\npulses_per_degree = [1000.0, 1000.0, 1000.0, 1000.0, 1000.0, 1000.0]\nspeed_percent = 5.0\n",
    )
    .unwrap();
    let e = raffaello::facility::Facility::load(&path).unwrap_err().to_string();
    assert!(
        e.contains("facility.toml") && e.contains("job.pulses_per_degree") && e.contains("[controller]"),
        "{e}"
    );
}

fn all_files(root: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((p.strip_prefix(root).unwrap().to_path_buf(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn export_is_deterministic_and_atomic() {
    let dir = tempfile::tempdir().unwrap();
    let (map, _, _) = build_map(dir.path());
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    export(&map, &a, 3).unwrap();
    export(&map, &b, 3).unwrap();
    let (fa, fb) = (all_files(&a), all_files(&b));
    assert_eq!(fa.len(), fb.len());
    // 2.1: 0, 3; 2.2: 0 -> 3 frames, 3 masks and masks/classes.json (issue 40), 3 labels, 4 jobs
    // + camera.json, labels.json, poses.csv, summary.json.
    assert_eq!(
        fa.len(),
        3 + 3 + 1 + 3 + 4 + 4,
        "{:?}",
        fa.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    for (x, y) in fa.iter().zip(&fb) {
        assert_eq!(x.0, y.0);
        assert!(x.1 == y.1, "{} differs between runs", x.0.display());
        assert!(!x.0.to_string_lossy().ends_with(".tmp"));
    }
}

#[test]
fn commanded_vs_twin_difference_is_reported() {
    let dir = tempfile::tempdir().unwrap();
    let (map, _, _) = build_map(dir.path());
    // Shift cam_x of the second sample of leg 2.1 by 1 mm.
    let p = map.join("legs/2.1/trajectory.csv");
    let text = std::fs::read_to_string(&p).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let col = lines[0].split(',').position(|h| h == "cam_x").unwrap();
    let mut f: Vec<String> = lines[2].split(',').map(String::from).collect();
    f[col] = format!("{}", f[col].parse::<f64>().unwrap() + 1e-3);
    lines[2] = f.join(",");
    std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    let s = export_with(
        &map,
        &dir.path().join("out"),
        &ExportOptions {
            every: 10,
            frames: false,
            ..ExportOptions::default()
        },
    )
    .unwrap();
    assert!(
        (s.legs[0].camera_position_diff_m - 1e-3).abs() < 1e-9,
        "{:?}",
        s.legs[0]
    );
    assert!(s.legs[0].target_position_diff_m < 1e-12);
    assert!(s.legs[1].camera_position_diff_m < 1e-12);
    assert!((s.max_position_diff_m - 1e-3).abs() < 1e-9);
    assert_eq!(s.frames, 2);
    assert!(!dir.path().join("out/frames/2.1_00000.png").exists());
    assert!(dir.path().join("out/labels/2.1_00000.json").exists());
}

fn edit_csv(map: &Path, f: impl Fn(&mut Vec<Vec<String>>)) {
    let p = map.join("legs/2.1/trajectory.csv");
    let text = std::fs::read_to_string(&p).unwrap();
    let mut rows: Vec<Vec<String>> = text.lines().map(|l| l.split(',').map(String::from).collect()).collect();
    f(&mut rows);
    let out: Vec<String> = rows.iter().map(|r| r.join(",")).collect();
    std::fs::write(&p, out.join("\n") + "\n").unwrap();
}

#[test]
fn errors_name_the_file_and_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let (map, _, _) = build_map(dir.path());
    let out = dir.path().join("out");
    let backup = std::fs::read_to_string(map.join("legs/2.1/trajectory.csv")).unwrap();
    let restore = || std::fs::write(map.join("legs/2.1/trajectory.csv"), &backup).unwrap();

    // Missing column.
    edit_csv(&map, |rows| {
        let i = rows[0].iter().position(|h| h == "q2_3").unwrap();
        for r in rows.iter_mut() {
            r.remove(i);
        }
    });
    let e = export(&map, &out, 1).unwrap_err();
    assert!(
        matches!(
            e,
            DatasetError::Product(raffaello::products::ProductError::MissingColumn { .. })
        ),
        "{e:?}"
    );
    let m = e.to_string();
    assert!(
        m.contains("2.1") && m.contains("trajectory.csv:1") && m.contains("q2_3"),
        "{m}"
    );
    restore();

    // Bad number on line 3 (second sample).
    edit_csv(&map, |rows| {
        let i = rows[0].iter().position(|h| h == "tgt_qy").unwrap();
        rows[2][i] = "0.1x".into();
    });
    let m = export(&map, &out, 1).unwrap_err().to_string();
    assert!(
        m.contains("trajectory.csv:3") && m.contains("tgt_qy") && m.contains("0.1x"),
        "{m}"
    );
    restore();

    // Short line.
    edit_csv(&map, |rows| {
        rows[4].truncate(10);
    });
    let m = export(&map, &out, 1).unwrap_err().to_string();
    assert!(m.contains("trajectory.csv:5"), "{m}");
    restore();

    // A repeated time on line 4 (the third sample takes the second's t_facility).
    edit_csv(&map, |rows| {
        let i = rows[0].iter().position(|h| h == "t_facility").unwrap();
        rows[3][i] = rows[2][i].clone();
    });
    let m = export(&map, &out, 1).unwrap_err().to_string();
    assert!(
        m.contains("trajectory.csv:4") && m.contains("t_facility") && m.contains("does not increase"),
        "{m}"
    );
    restore();

    // Non-unit quaternion.
    edit_csv(&map, |rows| {
        let i = rows[0].iter().position(|h| h == "cam_qw").unwrap();
        rows[1][i] = "3.0".into();
    });
    let m = export(&map, &out, 1).unwrap_err().to_string();
    assert!(m.contains("trajectory.csv:2") && m.contains("cam_q"), "{m}");
    restore();

    // solution.json without a scale; then not JSON at all.
    let sp = map.join("legs/2.2/solution.json");
    std::fs::write(&sp, "{\"leg\": \"2.2\", \"hemisphere\": -1.0}").unwrap();
    let m = export(&map, &out, 1).unwrap_err().to_string();
    assert!(m.contains("solution.json") && m.contains("scale"), "{m}");
    std::fs::write(&sp, "{\"leg\": \"2.2\",\n \"scale\": 0.0005,\n oops}").unwrap();
    let m = export(&map, &out, 1).unwrap_err().to_string();
    assert!(m.contains("solution.json:3"), "{m}");

    // every = 0, and a folder without legs.
    assert!(matches!(export(&map, &out, 0), Err(DatasetError::Every(0))));
    let empty = dir.path().join("empty");
    std::fs::create_dir_all(empty.join("legs")).unwrap();
    let m = export(&empty, &out, 1).unwrap_err().to_string();
    assert!(m.contains("no legs"), "{m}");
    // Nothing was written by the failed exports.
    assert!(!out.exists());
}

/// Writes the test MAPDIR and its export (at the default 1024 x 1024 camera size) to
/// `$RAFFAELLO_DATASET_SAMPLE` for inspection: `cargo test --test integration -- --ignored
/// write_sample_dataset`.
#[test]
#[ignore]
fn write_sample_dataset() {
    let Ok(root) = std::env::var("RAFFAELLO_DATASET_SAMPLE") else {
        return;
    };
    let root = PathBuf::from(root);
    let (map, _, _) = build_map(&root);
    for leg in ["2.1", "2.2"] {
        let p = map.join("legs").join(leg).join("facility.toml");
        let mut fac = Facility::load(&p).unwrap();
        fac.camera = CameraModel::default();
        std::fs::write(&p, fac.to_toml()).unwrap();
    }
    let t = std::time::Instant::now();
    let s = export(&map, &root.join("out"), 1).unwrap();
    eprintln!("{} frames in {:?}", s.frames, t.elapsed());
}

#[test]
fn infeasible_pieces_are_skipped_unless_asked_and_flagged_in_labels() {
    let dir = tempfile::tempdir().unwrap();
    let (map, _, _) = build_map(dir.path());
    // Mark leg 2.2 as failing the constraint verdict, 2.1 as passing it.
    for (id, feasible) in [("2.1", true), ("2.2", false)] {
        let p = map.join(format!("legs/{id}/solution.json"));
        let mut v = read_json(&p);
        v["feasible"] = serde_json::json!(feasible);
        std::fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
    }
    let opts = ExportOptions {
        every: 10,
        frames: false,
        ..ExportOptions::default()
    };
    let out = dir.path().join("default");
    let s = export_with(&map, &out, &opts).unwrap();
    assert_eq!(s.legs.len(), 1);
    assert_eq!(s.skipped_infeasible, vec!["2.2".to_string()]);
    assert!(!s.include_infeasible);
    assert!(!out.join("labels/2.2_00000.json").exists() && !out.join("jobs/2.2_R1.JBI").exists());
    assert_eq!(read_json(&out.join("labels/2.1_00000.json"))["feasible"], true);

    let out = dir.path().join("all");
    let s = export_with(
        &map,
        &out,
        &ExportOptions {
            include_infeasible: true,
            ..opts
        },
    )
    .unwrap();
    assert_eq!(s.legs.len(), 2);
    assert!(s.include_infeasible && s.skipped_infeasible.is_empty());
    assert_eq!(read_json(&out.join("labels/2.2_00000.json"))["feasible"], false);
    assert!(out.join("jobs/2.2_R1.JBI").exists());
}

#[test]
fn camera_json_has_the_speed_plus_and_the_opencv_forms() {
    let dir = tempfile::tempdir().unwrap();
    let (map, _, _) = build_map(dir.path());
    let out = dir.path().join("out");
    let opts = ExportOptions {
        every: 10,
        frames: false,
        pixel_pitch_m: 5.86e-6,
        ..ExportOptions::default()
    };
    export_with(&map, &out, &opts).unwrap();
    let cj = read_json(&out.join("camera.json"));
    let cam = facility().camera;
    // SPEED+: focal lengths in metres = pixels x pitch; principal point in pixels.
    assert!((cj["fx"].as_f64().unwrap() - cam.fx * 5.86e-6).abs() < 1e-18);
    assert!((cj["fy"].as_f64().unwrap() - cam.fy * 5.86e-6).abs() < 1e-18);
    assert_eq!(cj["ppx"].as_f64().unwrap(), 5.86e-6);
    assert_eq!(cj["ppy"].as_f64().unwrap(), 5.86e-6);
    assert_eq!(cj["Nu"].as_u64().unwrap(), cam.width as u64);
    assert_eq!(cj["Nv"].as_u64().unwrap(), cam.height as u64);
    assert_eq!(cj["ccx"].as_f64().unwrap(), cam.cx);
    // cameraMatrix[0][0] = fx / ppx [px], as SPEED+'s loaders rebuild it.
    let k00 = cj["cameraMatrix"][0][0].as_f64().unwrap();
    assert!((k00 - cj["fx"].as_f64().unwrap() / cj["ppx"].as_f64().unwrap()).abs() < 1e-9);
    // OpenCV form beside it.
    assert_eq!(cj["opencv"]["K"], cj["cameraMatrix"]);
    assert_eq!(arr::<5>(&cj["opencv"]["dist"]), cam.dist_coeffs());
    assert_eq!(cj["opencv"]["image_size"], serde_json::json!([cam.width, cam.height]));
}

#[test]
fn a_calibrated_controller_table_drives_the_dataset_jobs() {
    // One pulse setting: with a calibrated [controller] table in the legs' facility files, the
    // per-robot jobs take each robot's own pulses, carry no placeholder warning, and the summary
    // has none.
    let dir = tempfile::tempdir().unwrap();
    let (map, leg_a, _) = build_map(dir.path());
    let table = "\n[controller]\nsource = \"bench controller\"\n\
        r1_pulses_per_degree = [100.0, 100.0, 100.0, 100.0, 100.0, 100.0]\n\
        r2_pulses_per_degree = [10.0, 10.0, 10.0, 10.0, 10.0, 10.0]\nrail_pulses_per_mm = 200.0\n";
    for e in std::fs::read_dir(map.join("legs")).unwrap() {
        let f = e.unwrap().path().join("facility.toml");
        let mut text = std::fs::read_to_string(&f).unwrap();
        text.push_str(table);
        std::fs::write(&f, text).unwrap();
    }
    let out = dir.path().join("out");
    let summary = export(&map, &out, 2).unwrap();
    assert!(summary.warning.is_empty(), "{}", summary.warning);
    for (robot, qs, k) in [(1, &leg_a.q1, 100.0), (2, &leg_a.q2, 10.0)] {
        let text = std::fs::read_to_string(out.join(format!("jobs/2.1_R{robot}.JBI"))).unwrap();
        assert!(!text.contains("PLACEHOLDER") && text.contains("'PULSES: bench controller\r\n"));
        let expect: Vec<String> = qs[0]
            .iter()
            .map(|q| format!("{}", (q.to_degrees() * k).round() as i64))
            .collect();
        assert!(
            text.contains(&format!("C00000={}\r\n", expect.join(","))),
            "robot {robot}"
        );
    }
}
