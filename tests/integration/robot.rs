//! Robot exports of a mapped piece: ROS JointTrajectory YAML, the joint CSV and the coordinated
//! INFORM job, against the mapped trajectory they came from.

use crate::common::run_in;
use raffaello::facility::Facility;
use raffaello::kinematics::GP12;
use raffaello::robot::pulses::ControllerCalibration;
use raffaello::robot::ros::read_piece;
use raffaello::robot::urdf::{JOINT_NAMES, RAIL_JOINT};
use raffaello::roles::Robot;
use std::path::{Path, PathBuf};

const CALIBRATED: &str = "[controller]\nsource = \"test: invented values\"\n\
r1_pulses_per_degree = [1435.0, 1435.0, 1300.0, 800.0, 800.0, 500.0]\n\
r2_pulses_per_degree = [1436.0, 1434.0, 1301.0, 801.0, 799.0, 501.0]\n\
r1_zero_pulses = [5, 0, 0, 0, 0, -3]\nrail_pulses_per_mm = 200.0\ncamera_output = 7\nready_input = 3\n";

/// Map leg 1.1 of the demo mission at a fixed x (no optimisation: fast) into `root/map`.
fn mapped(root: &Path, facility: Option<&str>) -> PathBuf {
    let o = run_in(root, &["mission", "demo", "--out", "m.csv"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut args = vec![
        "map-at", "m.csv", "--leg", "1.1", "--x", "2.58", "0.00145", "0.2", "--scale", "1/2000", "--out", "map",
    ];
    if let Some(text) = facility {
        std::fs::write(root.join("fac.toml"), text).unwrap();
        args.extend(["--facility", "fac.toml"]);
    }
    let o = run_in(root, &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    root.join("map")
}

#[test]
fn placeholder_pulses_are_refused_unless_allowed() {
    let dir = tempfile::tempdir().unwrap();
    mapped(dir.path(), None);
    let o = run_in(dir.path(), &["robot", "map", "--out", "robot"]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("facility.toml") && e.contains("--allow-placeholder-pulses"),
        "{e}"
    );
    let o = run_in(
        dir.path(),
        &["robot", "map", "--out", "robot", "--allow-placeholder-pulses"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let job = std::fs::read_to_string(dir.path().join("robot/1.1.JBI")).unwrap();
    assert!(job.contains("DO NOT RUN"));
}

#[test]
fn ros_trajectory_is_the_mapped_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let map = mapped(dir.path(), Some(CALIBRATED));
    let o = run_in(dir.path(), &["robot", "map", "--out", "robot", "--every", "5"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let piece = read_piece(&map.join("legs/1.1")).unwrap();
    let n = piece.len();
    assert!(n > 100);
    for robot in 1..=2usize {
        let text = std::fs::read_to_string(dir.path().join(format!("robot/1.1_r{robot}.yaml"))).unwrap();
        let y: serde_yaml::Value = serde_yaml::from_str(&text).unwrap();
        let names: Vec<String> = y["joint_names"]
            .as_sequence()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap().to_string())
            .collect();
        let mut want: Vec<String> = JOINT_NAMES[robot - 1].iter().map(|s| s.to_string()).collect();
        if robot == 1 {
            want.insert(0, RAIL_JOINT.into());
        }
        assert_eq!(names, want);
        let pts = y["points"].as_sequence().unwrap();
        assert_eq!(pts.len(), n);
        let off = usize::from(robot == 1);
        for (k, p) in pts.iter().enumerate() {
            let pos: Vec<f64> = p["positions"]
                .as_sequence()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            let vel: Vec<f64> = p["velocities"]
                .as_sequence()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            for j in 0..6 {
                assert_eq!(pos[off + j], piece.q[robot - 1][k][j]);
                assert_eq!(vel[off + j], piece.dq[robot - 1][k][j]);
            }
            if robot == 1 {
                assert_eq!((pos[0], vel[0]), (piece.rail, 0.0));
            }
            let t =
                p["time_from_start"]["secs"].as_f64().unwrap() + 1e-9 * p["time_from_start"]["nsecs"].as_f64().unwrap();
            assert!((t - (piece.t_facility[k] - piece.t_facility[0])).abs() < 1e-9);
        }
        // The velocities are the derivative of the positions (central differences, interior).
        let mut worst = 0.0f64;
        for k in 1..n - 1 {
            let dt = piece.t_facility[k + 1] - piece.t_facility[k - 1];
            for j in 0..6 {
                let fd = (piece.q[robot - 1][k + 1][j] - piece.q[robot - 1][k - 1][j]) / dt;
                let v = piece.dq[robot - 1][k][j];
                worst = worst.max((fd - v).abs() / (1e-4 + v.abs()));
            }
        }
        assert!(
            worst < 0.05,
            "robot {robot}: velocities differ from d(positions)/dt by {worst:.3} (relative)"
        );
    }
    // The CSV carries the same numbers under the same names.
    let mut rd = csv::Reader::from_path(dir.path().join("robot/1.1_joints.csv")).unwrap();
    let hdr = rd.headers().unwrap().clone();
    let rows: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), n);
    let c = hdr.iter().position(|h| h == "r2_joint_5_b").unwrap();
    let cv = hdr.iter().position(|h| h == "r1_joint_3_u.velocity").unwrap();
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r[c].parse::<f64>().unwrap(), piece.q[1][k][4]);
        assert_eq!(r[cv].parse::<f64>().unwrap(), piece.dq[0][k][2]);
    }
}

#[test]
fn coordinated_job_replays_the_timing_and_triggers_each_frame() {
    let dir = tempfile::tempdir().unwrap();
    let map = mapped(dir.path(), Some(CALIBRATED));
    let every = 5;
    let o = run_in(
        dir.path(),
        &["robot", "map", "--out", "robot", "--every", &every.to_string()],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("robot/summary.json")).unwrap()).unwrap();
    let piece = read_piece(&map.join("legs/1.1")).unwrap();
    let fac: Facility = piece.facility.clone();
    let cal: ControllerCalibration = fac
        .controller
        .clone()
        .expect("the [controller] table reached facility.toml");
    let n = piece.len();
    let raw = std::fs::read_to_string(dir.path().join("robot/1.1.JBI")).unwrap();
    assert!(
        raw.ends_with("END\r\n") && !raw.replace("\r\n", "").contains('\n'),
        "CRLF lines"
    );
    let lines: Vec<&str> = raw.split("\r\n").collect();
    assert!(!raw.contains("DO NOT RUN"));
    assert!(lines.contains(&"///GROUP1 RB1,BS1") && lines.contains(&"///GROUP2 RB2"));
    assert!(lines.contains(&format!("///NPOS {},{},0,0,0,0", 2 * n, n).as_str()));
    for l in &lines {
        if let Some(c) = l.strip_prefix('\'') {
            assert!(c.len() <= 32, "comment too long: {l}");
        }
    }
    // Positions: robot 1 C0..n-1, robot 2 Cn..2n-1, the rail BC0..n-1.
    let pos = |key: &str| -> Vec<i64> {
        let l = lines
            .iter()
            .find(|l| l.starts_with(&format!("{key}=")))
            .unwrap_or_else(|| panic!("{key}"));
        l[key.len() + 1..].split(',').map(|v| v.parse().unwrap()).collect()
    };
    for k in [0, n / 2, n - 1] {
        assert_eq!(
            pos(&format!("C{k:05}")),
            cal.pulses(Robot::Camera, &piece.q[0][k]).to_vec()
        );
        assert_eq!(
            pos(&format!("C{:05}", n + k)),
            cal.pulses(Robot::Mockup, &piece.q[1][k]).to_vec()
        );
        assert_eq!(pos(&format!("BC{k:05}")), vec![cal.rail_pulses(piece.rail)]);
    }
    // Motion lines: one per segment (plus the approach), both groups on one line, and the VJ
    // of each reproduces the segment's mapped duration.
    let moves: Vec<&&str> = lines.iter().filter(|l| l.starts_with("MOVJ ")).collect();
    assert_eq!(moves.len(), n);
    // Replay the written speeds: each line lasts as long as its slower group.
    let (mut seg_err, mut drift, mut max_drift) = (0.0f64, 0.0f64, 0.0f64);
    for (k, l) in moves.iter().enumerate().skip(1) {
        let seg = k - 1;
        let dt = piece.t_facility[seg + 1] - piece.t_facility[seg];
        assert!(
            l.contains(&format!("C{k:05} BC{k:05}")) && l.contains(&format!("+MOVJ C{:05}", n + k)),
            "{l}"
        );
        let vjs: Vec<f64> = l
            .split_whitespace()
            .filter_map(|w| w.strip_prefix("VJ="))
            .map(|v| v.parse().unwrap())
            .collect();
        let mut t_line: f64 = 0.0;
        for (r, vj) in vjs.iter().enumerate() {
            let need = (0..6)
                .map(|j| (piece.q[r][seg + 1][j] - piece.q[r][seg][j]).abs() / GP12.joints[j].max_speed)
                .fold(0.0, f64::max);
            t_line = t_line.max(need / (vj / 100.0));
        }
        seg_err = seg_err.max((t_line / dt - 1.0).abs());
        drift += t_line - dt;
        max_drift = max_drift.max(drift.abs());
    }
    let job = &summary["pieces"][0]["job"];
    let rel = |a: f64, b: f64| (a - b).abs() <= 1e-6 * (1.0 + b.abs());
    assert!(
        rel(seg_err, job["max_timing_error"].as_f64().unwrap()),
        "{seg_err} vs {job}"
    );
    assert!(
        rel(max_drift, job["max_drift_s"].as_f64().unwrap()),
        "{max_drift} vs {job}"
    );
    let dt_min = piece
        .t_facility
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    // Arrival times stay within a fifth of a sample period of the mapping (no accumulation).
    assert!(
        max_drift < 0.2 * dt_min,
        "drift {max_drift} s, sample period {dt_min} s"
    );
    println!(
        "INFORM replay: segment error {:.1} %, largest drift {max_drift:.4} s over {:.1} s",
        100.0 * seg_err,
        piece.time_from_start(n - 1)
    );
    // Camera trigger: a rising edge of OT#(7) after reaching each frame pose 0, K, 2K, ...
    let on: Vec<usize> = lines
        .iter()
        .enumerate()
        .filter(|(_, l)| **l == "DOUT OT#(7) ON")
        .map(|(i, _)| i)
        .collect();
    assert_eq!(on.len(), (0..n).step_by(every).count());
    let off = lines.iter().filter(|l| **l == "DOUT OT#(7) OFF").count();
    assert_eq!(off, on.len());
    for (f, &i) in on.iter().enumerate() {
        let prev_move = lines[..i].iter().rev().find(|l| l.starts_with("MOVJ ")).unwrap();
        assert!(
            prev_move.starts_with(&format!("MOVJ C{:05} ", f * every)),
            "{prev_move}"
        );
    }
    assert!(lines.contains(&"WAIT IN#(3)=ON"));
}
