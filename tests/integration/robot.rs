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

/// `robot map --out robot` of every piece, with placeholder pulses allowed and violating runs
/// written.
const PLACEHOLDER_EXPORT: &[&str] = &[
    "robot",
    "map",
    "--out",
    "robot",
    "--every",
    "5",
    "--allow-placeholder-pulses",
    "--export-violating",
];

/// Map leg 1.1 of the demo mission at a fixed x (no optimisation: fast) into `root/map`.
fn mapped(root: &Path, facility: Option<&str>) -> PathBuf {
    mapped_into(root, facility, "map").0
}

/// [`mapped`], then `robot map --out robot --every K --export-violating` (the job of a fixed-x
/// piece is what the caller tests, runnable or not): the map folder and the export's stderr.
fn exported(root: &Path, facility: Option<&str>, every: usize) -> (PathBuf, String) {
    let map = mapped(root, facility);
    let every = every.to_string();
    let o = run_in(
        root,
        &[
            "robot",
            "map",
            "--out",
            "robot",
            "--every",
            &every,
            "--export-violating",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    (map, String::from_utf8_lossy(&o.stderr).into_owned())
}

/// [`mapped`] into `root/<out>`: the folder and `map-at`'s stdout.
fn mapped_into(root: &Path, facility: Option<&str>, out: &str) -> (PathBuf, String) {
    if !root.join("m.csv").is_file() {
        let o = run_in(root, &["mission", "demo", "--out", "m.csv"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let mut args = crate::common::DEMO_LEG_1_1_AT_X.to_vec();
    args.extend(["--out", out]);
    if let Some(text) = facility {
        std::fs::write(root.join("fac.toml"), text).unwrap();
        args.extend(["--facility", "fac.toml"]);
    }
    let o = run_in(root, &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    (root.join(out), String::from_utf8_lossy(&o.stdout).into_owned())
}

#[test]
fn without_real_pulses_everything_but_the_jbi_is_written() {
    let dir = tempfile::tempdir().unwrap();
    mapped(dir.path(), None);
    let o = run_in(dir.path(), &["robot", "map", "--out", "robot", "--every", "5"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("INFORM jobs (.JBI) not written") && e.contains("no [controller] table"),
        "{e}"
    );
    let r = dir.path().join("robot");
    assert!(!r.join("1.1.JBI").exists());
    for f in [
        "1.1_r1.yaml",
        "1.1_r2.yaml",
        "1.1_joints.csv",
        "1.1_run.json",
        "1.1_rehearsal.json",
        "setup_steps.md",
    ] {
        assert!(r.join(f).is_file(), "{f} missing");
    }
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(r.join("summary.json")).unwrap()).unwrap();
    assert!(summary["jobs_skipped"].as_str().unwrap().contains("no [controller]"));
    // setup_steps.md names only files that exist: no JBI.
    let steps = std::fs::read_to_string(r.join("setup_steps.md")).unwrap();
    assert!(steps.contains("`1.1.yaml`") && !steps.contains("JBI"), "{steps}");
    let o = run_in(dir.path(), &[&["--force"], PLACEHOLDER_EXPORT].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let job = std::fs::read_to_string(dir.path().join("robot/1.1.JBI")).unwrap();
    assert!(job.contains("DO NOT RUN"));
}

fn floats(v: &serde_yaml::Value) -> Vec<f64> {
    v.as_sequence().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

/// The ROS 2 `trajectory_msgs/msg/JointTrajectory` definition, field by field: every file is a
/// stream of three goals (approach, run, return), each parses into the typed message (unknown
/// fields refused, `sec` int32, `nanosec` uint32), its arrays have the joint count, times
/// increase strictly from 0, it starts and ends at rest where the goal before ends, and has at
/// most 200 points; the run is the mapped trajectory at its knots (mapped samples chosen by the
/// knot tolerance; frames may lie between them) between rest at park and rest at park.
#[test]
fn ros2_messages_follow_the_definition_and_carry_the_mapped_trajectory() {
    use raffaello::robot::ros::msg::{check, parse_goals};
    use serde::Deserialize as _;
    let dir = tempfile::tempdir().unwrap();
    let map = mapped(dir.path(), Some(CALIBRATED));
    let o = run_in(dir.path(), &["robot", "map", "--out", "robot", "--every", "5"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let piece = read_piece(&map.join("legs/1.1")).unwrap();
    let n = piece.len();
    let r = dir.path().join("robot");
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(r.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        summary["pieces"][0]["runnable"], true,
        "{}",
        summary["pieces"][0]["refused"]
    );
    let run: serde_json::Value = serde_json::from_slice(&std::fs::read(r.join("1.1_run.json")).unwrap()).unwrap();
    assert_eq!(run["runnable"], true);
    let park = raffaello::facility::MotionConfig::default();
    for (file, want) in [("1.1.yaml", 13usize), ("1.1_r1.yaml", 7), ("1.1_r2.yaml", 6)] {
        let text = std::fs::read_to_string(r.join(file)).unwrap();
        assert!(
            !text.contains("seq:") && !text.contains("secs") && !text.contains("nsecs"),
            "{file}"
        );
        let goals = parse_goals(&text).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(goals.len(), 3, "{file}: approach, run, return");
        for (g, m) in goals.iter().enumerate() {
            check(m).unwrap_or_else(|e| panic!("{file} goal {g}: {e}"));
            assert_eq!(m.joint_names.len(), want, "{file}");
            assert_eq!(m.header.frame_id, "world");
            assert!(m.points.len() >= 2 && m.points.len() <= 200, "{file} goal {g}");
            assert_eq!(m.points[0].time_from_start.ns(), 0, "{file} goal {g} starts at 0");
            for p in &m.points {
                assert_eq!(p.positions.len(), want);
                assert_eq!(p.velocities.len(), want);
                assert_eq!(p.accelerations.len(), want);
                assert!(p.effort.is_empty());
            }
            // Rest at both ends, where the goal before ends.
            for p in [&m.points[0], m.points.last().unwrap()] {
                assert!(
                    p.velocities.iter().chain(&p.accelerations).all(|v| *v == 0.0),
                    "{file} goal {g}: not at rest"
                );
            }
            if g > 0 {
                assert_eq!(m.points[0].positions, goals[g - 1].points.last().unwrap().positions);
            }
        }
        if want == 13 {
            for doc in serde_yaml::Deserializer::from_str(&text) {
                let y = serde_yaml::Value::deserialize(doc).unwrap();
                assert!(y["header"]["stamp"]["sec"].is_i64() && y["header"]["stamp"]["nanosec"].is_u64());
            }
            let mut names: Vec<String> = vec![RAIL_JOINT.into()];
            names.extend(JOINT_NAMES[0].iter().chain(&JOINT_NAMES[1]).map(|s| s.to_string()));
            assert_eq!(goals[1].joint_names, names);
            let first = &goals[0].points[0].positions;
            assert_eq!(first[0], piece.rail);
            assert_eq!(&first[1..7], &park.park_r1[..]);
            assert_eq!(&first[7..13], &park.park_r2[..]);
            assert_eq!(&goals[2].points.last().unwrap().positions[..], &first[..]);
            // The approach and return: one point per move end (rest-to-rest quintics).
            for (g, path) in [(0usize, &run["run"]["paths"][0]), (2, &run["run"]["paths"][1])] {
                assert_eq!(goals[g].points.len() as u64, 1 + path["moves"].as_u64().unwrap());
            }
            // The mapped samples at the knots, as mapped, at t0 + (t_k - t_0) of the run.
            let parts = run["run"]["parts"].as_array().unwrap();
            let mapped = parts.iter().find(|p| p["part"] == "mapped").unwrap();
            let t0 = mapped["t0"].as_f64().unwrap();
            let g0 = run["run"]["goals"][1]["t0"].as_f64().unwrap();
            let mut knots = Vec::new();
            for p in &goals[1].points[1..goals[1].points.len() - 1] {
                let t = g0 + p.time_from_start.ns() as f64 * 1e-9;
                let k = (0..n)
                    .find(|&k| (t - t0 - piece.time_from_start(k)).abs() < 1e-6)
                    .expect("a knot is a mapped sample");
                for j in 0..6 {
                    assert_eq!(p.positions[1 + j], piece.q[0][k][j]);
                    assert_eq!(p.positions[7 + j], piece.q[1][k][j]);
                    assert_eq!(p.velocities[1 + j], piece.dq[0][k][j]);
                    assert_eq!(p.velocities[7 + j], piece.dq[1][k][j]);
                }
                knots.push(k);
            }
            assert_eq!(knots.first(), Some(&0));
            assert_eq!(knots.last(), Some(&(n - 1)));
            assert_eq!(knots.len() as u64, run["run"]["knots"]["knots"].as_u64().unwrap());
            // Triggers only inside the mapped span, at its samples 0, 5, 10, ..., every one a knot.
            let tr = run["triggers"].as_array().unwrap();
            assert_eq!(tr.len(), (0..n).step_by(5).count());
            for (f, x) in tr.iter().enumerate() {
                assert_eq!(x["sample"].as_u64().unwrap() as usize, 5 * f);
                assert_eq!(x["goal"], "run");
                let t = x["time_from_start"].as_f64().unwrap();
                assert!(t >= t0 - 1e-12 && t <= mapped["t1"].as_f64().unwrap() + 1e-12);
                assert!((x["goal_time_from_start"].as_f64().unwrap() - (t - g0)).abs() < 1e-9);
            }
            assert!(knots.len() < n, "samples between the knots were dropped");
        }
    }
    // The velocities of the mapped span are the derivative of its positions (central
    // differences, interior samples).
    let mut worst = 0.0f64;
    for k in 1..n - 1 {
        let dt = piece.t_facility[k + 1] - piece.t_facility[k - 1];
        for r in 0..2 {
            for j in 0..6 {
                let fd = (piece.q[r][k + 1][j] - piece.q[r][k - 1][j]) / dt;
                worst = worst.max((fd - piece.dq[r][k][j]).abs() / (1e-4 + piece.dq[r][k][j].abs()));
            }
        }
    }
    assert!(
        worst < 0.05,
        "velocities differ from d(positions)/dt by {worst:.3} (relative)"
    );
    // The CSV carries the same points under the same names.
    let mut rd = csv::Reader::from_path(r.join("1.1_joints.csv")).unwrap();
    let hdr = rd.headers().unwrap().clone();
    let rows: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
    let c = hdr.iter().position(|h| h == "r2_joint_5_b").unwrap();
    let cs = hdr.iter().position(|h| h == "sample").unwrap();
    let cv = hdr.iter().position(|h| h == "r1_joint_3_u.velocity").unwrap();
    let cg = hdr.iter().position(|h| h == "goal").unwrap();
    let mut seen = 0;
    for row in &rows {
        if let Ok(k) = row[cs].parse::<usize>() {
            assert_eq!(&row[cg], "run");
            assert_eq!(row[c].parse::<f64>().unwrap(), piece.q[1][k][4]);
            assert_eq!(row[cv].parse::<f64>().unwrap(), piece.dq[0][k][2]);
            seen += 1;
        }
    }
    assert_eq!(seen as u64, run["run"]["knots"]["knots"].as_u64().unwrap());
    let goals = parse_goals(&std::fs::read_to_string(r.join("1.1.yaml")).unwrap()).unwrap();
    assert_eq!(rows.len(), goals.iter().map(|g| g.points.len()).sum::<usize>());
    // ROS 1 only behind --ros1.
    let o = run_in(dir.path(), &["--force", "robot", "map", "--out", "robot", "--ros1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let ros1 = if r.join("1.1_r2.yaml").is_file() {
        r.join("1.1_r2.yaml")
    } else {
        r.join("not_runnable/1.1_r2.yaml")
    };
    let text = std::fs::read_to_string(ros1).unwrap();
    let y = serde_yaml::Value::deserialize(serde_yaml::Deserializer::from_str(&text).next().unwrap()).unwrap();
    assert_eq!(y["header"]["seq"].as_i64(), Some(0));
    assert!(y["points"][0]["time_from_start"]["secs"].is_u64());
    assert!(parse_goals(&text).is_err(), "ROS 1 layout must not pass as ROS 2");
    let _ = floats(&y["points"][0]["positions"]);
}

/// A park pose that collides is refused with the row and the time, the YAML written as
/// NOT_RUNNABLE and no JBI; `--export-violating` writes it as runnable, marked forced.
#[test]
fn a_colliding_park_is_refused_with_its_row_and_time() {
    let dir = tempfile::tempdir().unwrap();
    // Both arms at zero reach towards each other: their forearms and payloads meet.
    let fac = format!(
        "{CALIBRATED}\n[motion]\npark_r1 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\npark_r2 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n"
    );
    mapped(dir.path(), Some(&fac));
    let o = run_in(dir.path(), &["robot", "map", "--out", "robot"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("NOT runnable") && e.contains("approach: row robots.robot1."),
        "{e}"
    );
    assert!(e.contains("at t = 0.000 s"), "{e}");
    // The facility file's park is the lab's: kept, and a park that holds is suggested.
    assert!(
        e.contains("the facility file's park violates") && e.contains("a park that holds"),
        "{e}"
    );
    let r = dir.path().join("robot");
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(r.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["park"]["park_r2"][1].as_f64(), Some(0.0), "kept");
    assert!(summary["park"]["replaced"].is_null() && summary["park"]["suggested"].is_array());
    assert!(std::fs::read_to_string(r.join("setup_steps.md"))
        .unwrap()
        .contains("VIOLATED"));
    // The refused run's files are in not_runnable/, none in the folder itself, no JBI.
    let nr = r.join("not_runnable");
    for f in [
        "1.1.yaml",
        "1.1_r1.yaml",
        "1.1_r2.yaml",
        "1.1_joints.csv",
        "1.1_run.json",
        "1.1_rehearsal.json",
    ] {
        assert!(nr.join(f).is_file() && !r.join(f).exists(), "{f}");
    }
    assert!(!r.join("1.1.JBI").exists() && !nr.join("1.1.JBI").exists());
    let text = std::fs::read_to_string(nr.join("1.1.yaml")).unwrap();
    assert!(
        text.contains("# NOT RUNNABLE: approach: row robots.robot1"),
        "{}",
        &text[..1200]
    );
    // The one honest line, last: no run, the first refused piece, its worst row and part.
    let out = String::from_utf8_lossy(&o.stdout);
    let last = out.lines().last().unwrap();
    assert!(
        last.starts_with("NOT RUNNABLE: 0 of 1 runs runnable; first refused 1.1: robots.robot1.")
            && last.contains(" m at t = ")
            && last.contains("not_runnable/"),
        "{out}"
    );
    assert_eq!(out.lines().filter(|l| l.contains("RUNNABLE")).count(), 1, "{out}");
    // Every violated row of every part, with its value, unit, time and part: the park
    // collides at both ends of the run.
    let run: serde_json::Value = serde_json::from_slice(&std::fs::read(nr.join("1.1_run.json")).unwrap()).unwrap();
    assert_eq!(run["runnable"], false);
    let v = run["violations"].as_array().unwrap();
    assert!(v.len() > 2, "{v:?}");
    for part in ["approach", "return"] {
        let rows: Vec<&serde_json::Value> = v
            .iter()
            .filter(|x| x["part"] == part && x["group"] == "robot_robot")
            .collect();
        assert!(rows.len() >= 2, "{part}: {v:?}");
        for x in rows {
            assert!(x["value"].as_f64().unwrap() > 0.0 && x["unit"] == "m" && x["t"].is_f64());
        }
    }
    assert_eq!(summary["runnable"], 0);
    assert_eq!(summary["verdict"].as_str(), Some(last));
    let rep: serde_json::Value =
        serde_json::from_slice(&std::fs::read(nr.join("1.1_rehearsal.json")).unwrap()).unwrap();
    let approach = &rep["parts"][0];
    assert_eq!(approach["part"], "approach");
    assert!(approach["first_violation"]["value"].as_f64().unwrap() > 0.0);
    let o = run_in(
        dir.path(),
        &["--force", "robot", "map", "--out", "robot", "--export-violating"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(r.join("1.1.yaml").is_file() && r.join("1.1.JBI").is_file());
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(r.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["pieces"][0]["forced"], true);
    // Forced is not runnable: the line still says so.
    assert_eq!(summary["pieces"][0]["runnable"], false);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.lines().last().unwrap().starts_with("NOT RUNNABLE: 0 of 1") && out.contains("--export-violating"),
        "{out}"
    );
}

/// The rehearsal of the exported message: the trigger poses are the labels' (FK of the mapped
/// joints) to 1e-9 m, the mapped span between samples stays near the mission, every part has
/// its group margins and peaks.
#[test]
fn rehearsal_reproduces_the_labels_at_the_triggers() {
    let dir = tempfile::tempdir().unwrap();
    mapped(dir.path(), Some(CALIBRATED));
    let o = run_in(dir.path(), &["robot", "map", "--out", "robot", "--every", "7"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = dir.path().join("robot");
    let rep: serde_json::Value = serde_json::from_slice(&std::fs::read(r.join("1.1_rehearsal.json")).unwrap()).unwrap();
    assert_eq!(rep["rate_hz"].as_f64(), Some(250.0));
    assert!(rep["interpolation"].as_str().unwrap().starts_with("quintic"));
    // Frames may lie between knots: there the replay keeps the knot tolerance (defaults
    // 1e-4 m, 0.01 deg), above rounding but well inside the frame tolerance (1 mm, 0.1 deg).
    let m = raffaello::facility::Facility::default().motion;
    for k in ["camera_m", "mockup_m"] {
        let v = rep["trigger_vs_labels"][k].as_f64().unwrap();
        assert!(v <= m.knot_tolerance_m, "{k}: {v}");
        let v = rep["trigger_vs_mapped"][k].as_f64().unwrap();
        assert!(v <= m.knot_tolerance_m, "{k}: {v}");
        // Between samples the replay leaves the interpolated mission by well under a millimetre.
        let v = rep["between_samples"][k].as_f64().unwrap();
        assert!(v > 0.0 && v < 1e-4, "{k}: {v}");
    }
    let parts: Vec<&str> = rep["parts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["part"].as_str().unwrap())
        .collect();
    assert_eq!(parts, ["approach", "lead_in", "mapped", "lead_out", "return"]);
    for p in rep["parts"].as_array().unwrap() {
        let groups: Vec<&str> = p["groups"]
            .as_array()
            .unwrap()
            .iter()
            .map(|g| g["group"].as_str().unwrap())
            .collect();
        let mapped = p["part"] == "mapped";
        assert_eq!(groups.contains(&"no_shadow"), mapped, "{groups:?}");
        assert_eq!(groups.len(), if mapped { 7 } else { 6 });
        assert!(p["peak_acceleration"]["ratio"].as_f64().unwrap() <= 1.0 + 1e-9);
        assert!(p["peak_jerk"]["ratio"].as_f64().unwrap() <= 1.0 + 1e-9);
    }
    let md = std::fs::read_to_string(r.join("1.1_rehearsal.md")).unwrap();
    assert!(md.contains("| lead_in |") && md.contains("| approach |"));
    assert!(r.join("1.1_rehearsal.png").is_file());
    let steps = std::fs::read_to_string(r.join("setup_steps.md")).unwrap();
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(r.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["pieces"][0]["runnable"], true);
    // Only files that exist: the JBI named where it was written.
    assert!(
        steps.contains("send the goals of `1.1.yaml` in order") && steps.contains("approach ("),
        "{steps}"
    );
    assert!(r.join("1.1.JBI").is_file() && steps.contains("`1.1.JBI`"), "{steps}");
    // The frames: the camera-to-mockup relative pose at every trigger, within the tolerance.
    let frames = rep["frames"].as_array().unwrap();
    assert_eq!(frames.len(), rep["triggers"].as_u64().unwrap() as usize);
    for f in frames {
        assert!(
            f["position_mm"].as_f64().unwrap() <= 1.0 && f["angle_deg"].as_f64().unwrap() <= 0.1,
            "{f}"
        );
    }
    assert!(
        rep["worst_frame_mm"].as_f64().unwrap() <= 0.1,
        "frames within the knot tolerance: {}",
        rep["worst_frame_mm"]
    );
    assert_eq!(rep["frame_tolerance_mm"].as_f64(), Some(1.0));
    // The knots' tolerance reached, at the dropped samples, judged by the replay.
    let kd = &rep["knots"]["at_dropped"];
    assert!(rep["knots"]["dropped"].as_u64().unwrap() > 0);
    assert!(
        kd["camera_m"].as_f64().unwrap() <= 1e-4 && kd["mockup_m"].as_f64().unwrap() <= 1e-4,
        "{kd}"
    );
    assert!(
        steps.contains("Place the lamp stand") && steps.contains("Set the rail to"),
        "{steps}"
    );
}

#[test]
fn coordinated_job_replays_the_timing_and_triggers_each_frame() {
    let dir = tempfile::tempdir().unwrap();
    let map = mapped(dir.path(), Some(CALIBRATED));
    let every = 5;
    let o = run_in(
        dir.path(),
        // The job of this fixed-x piece is what is tested here, runnable or not.
        &[
            "robot",
            "map",
            "--out",
            "robot",
            "--every",
            &every.to_string(),
            "--export-violating",
        ],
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
            cal.pulses(raffaello::roles::Roles::BUILT_IN, Robot::Camera, &piece.q[0][k])
                .to_vec()
        );
        assert_eq!(
            pos(&format!("C{:05}", n + k)),
            cal.pulses(raffaello::roles::Roles::BUILT_IN, Robot::Mockup, &piece.q[1][k])
                .to_vec()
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
    // Camera trigger (default `stop` placement): one PULSE of the stated width per frame, right
    // after the PL=0 line that reaches the frame's pose, then the hold through the exposure.
    let pulses: Vec<usize> = lines
        .iter()
        .enumerate()
        .filter(|(_, l)| **l == "PULSE OT#(7) T=0.02")
        .map(|(i, _)| i)
        .collect();
    assert_eq!(pulses.len(), (0..n).step_by(every).count());
    assert!(!lines.iter().any(|l| l.starts_with("DOUT OT#(7)")));
    for (f, &i) in pulses.iter().enumerate().skip(1) {
        let prev = lines[i - 1];
        assert!(
            prev.starts_with(&format!("MOVJ C{:05} ", f * every)) && prev.ends_with("PL=0"),
            "frame {f}: pulse after {prev}"
        );
        assert_eq!(lines[i + 1], "TIMER T=0.05");
    }
    assert_eq!(job["written"].as_bool(), Some(true));
    assert_eq!(job["max_trigger_error_s"].as_f64(), Some(0.0));
    assert_eq!(job["pulse_width_s"].as_f64(), Some(0.02));
    // The timing cost: a settle per stop and a hold per frame, on top of the written VJ.
    let cost = job["duration_s"].as_f64().unwrap() - job["mapped_duration_s"].as_f64().unwrap();
    let stops = job["stops"].as_f64().unwrap();
    let expected = stops * 0.1 + pulses.len() as f64 * 0.05;
    assert!(
        (cost - expected).abs() <= max_drift + 1e-9,
        "cost {cost} s, stops and holds {expected} s"
    );
    assert!(lines.contains(&"WAIT IN#(3)=ON"));
}

/// The camera-to-mockup relative pose of joints `q` with the rail at `rail` (the dataset's FK).
fn relative(
    fac: &Facility,
    scale: f64,
    h: raffaello::roles::Hemisphere,
    q: [[f64; 6]; 2],
    rail: f64,
) -> raffaello::rotation::Pose {
    let (c, t) = raffaello::mapping::payload_poses_on_rail(fac, scale, h, &q[0], &q[1], rail);
    c.inverse().compose(&t)
}

/// Every PULSE of a written JBI (`lines`, CRLF split) against its label: the sample of the
/// `MOVJ` line before it (asserted to stop, `PL=0`), that line's rail [m] and the camera-to-mockup
/// error [mm, deg] of its whole pulses (both robots and the rail), converted back to joints,
/// against the label's relative pose (FK of the mapped joints).
fn pulses_against_labels(lines: &[&str], piece: &raffaello::robot::ros::MappedPiece) -> Vec<(usize, f64, f64, f64)> {
    let fac = &piece.facility;
    let cal = fac.controller.clone().expect("a [controller] table");
    let n = piece.len();
    let pos = |key: &str| -> Vec<i64> {
        let l = lines.iter().find(|l| l.starts_with(&format!("{key}="))).unwrap();
        l[key.len() + 1..].split(',').map(|v| v.parse().unwrap()).collect()
    };
    let mut out = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        if !l.starts_with("PULSE ") {
            continue;
        }
        let prev = lines[..i].iter().rev().find(|l| l.starts_with("MOVJ ")).unwrap();
        assert!(prev.ends_with("PL=0"), "{prev}");
        let k: usize = prev[6..11].parse().unwrap();
        let c1: [i64; 6] = pos(&format!("C{k:05}")).try_into().unwrap();
        let c2: [i64; 6] = pos(&format!("C{:05}", n + k)).try_into().unwrap();
        let rail = cal.rail_position(pos(&format!("BC{k:05}"))[0]);
        // GROUP1 is lab robot 1, GROUP2 lab robot 2, each converted with its own row.
        let roles = fac.roles;
        let [g1, g2] = roles.lab_order();
        let q = roles.from_lab([cal.joints(roles, g1, &c1), cal.joints(roles, g2, &c2)]);
        let at = relative(fac, piece.scale, piece.hemisphere, q, rail);
        let label = relative(
            fac,
            piece.scale,
            piece.hemisphere,
            [piece.q[0][k], piece.q[1][k]],
            piece.rail_state(k)[0],
        );
        let mm = 1000.0 * (at.p - label.p).norm();
        let deg = raffaello::rotation::angle_between(&at.r, &label.r).to_degrees();
        out.push((k, rail, mm, deg));
    }
    out
}

#[test]
fn every_frame_of_the_job_is_within_tolerance_or_the_job_is_refused() {
    let every = 10;
    // Default placement: each frame is taken at a PL=0 stop at its pose. Checked here from the
    // written JBI alone: the whole pulses of the line before each PULSE, converted back to joints,
    // give the label's relative pose (FK of the mapped joints) within the tolerance.
    let dir = tempfile::tempdir().unwrap();
    let (map, _) = exported(dir.path(), Some(CALIBRATED), every);
    let piece = read_piece(&map.join("legs/1.1")).unwrap();
    let fac = piece.facility.clone();
    let cal = fac.controller.clone().unwrap();
    let (tol_mm, tol_deg) = (1e3 * fac.motion.frame_tolerance_m, fac.motion.frame_tolerance_deg);
    assert_eq!((tol_mm, tol_deg), (1.0, 0.1));
    let n = piece.len();
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("robot/summary.json")).unwrap()).unwrap();
    let job = &summary["pieces"][0]["job"];
    let raw = std::fs::read_to_string(dir.path().join("robot/1.1.JBI")).unwrap();
    let lines: Vec<&str> = raw.split("\r\n").collect();
    let reported = job["pulses"].as_array().unwrap();
    let mut frame = 0;
    let mut worst: [f64; 2] = [0.0, 0.0];
    for (k, _, mm, deg) in pulses_against_labels(&lines, &piece) {
        assert_eq!(k, frame * every);
        assert!(mm <= tol_mm && deg <= tol_deg, "frame {frame}: {mm} mm, {deg} deg");
        // The report says the same of this pulse (the robots stand still through the exposure).
        let rep = &reported[frame];
        assert_eq!(rep["sample"].as_u64(), Some(k as u64));
        assert!(
            (rep["relative_mm"].as_f64().unwrap() - mm).abs() < 1e-7,
            "{rep} vs {mm}"
        );
        assert!(
            (rep["relative_deg"].as_f64().unwrap() - deg).abs() < 1e-7,
            "{rep} vs {deg}"
        );
        worst = [worst[0].max(mm), worst[1].max(deg)];
        frame += 1;
    }
    assert_eq!(frame, (0..n).step_by(every).count());
    assert!((job["worst_relative_mm"].as_f64().unwrap() - worst[0]).abs() < 1e-7);
    println!(
        "INFORM stop placement: worst camera-to-mockup error at a pulse {:.2e} mm, {:.2e} deg; {:.2} s over {:.2} s mapped",
        worst[0],
        worst[1],
        job["duration_s"].as_f64().unwrap(),
        job["mapped_duration_s"].as_f64().unwrap()
    );

    // `zone` placement (PL=3 throughout, 25 mm zone): the pulses fire between samples and pile
    // up near the end; the job is refused, and what it reports is the error of the robots at the
    // modelled fire point (checked here with the exposure window closed to that point).
    let zone = format!("{CALIBRATED}trigger_placement = \"zone\"\nexposure_s = 0.0\n");
    let dir = tempfile::tempdir().unwrap();
    let (map, e) = exported(dir.path(), Some(&zone), every);
    assert!(e.contains("INFORM job not written") && e.contains("ROS side"), "{e}");
    assert!(!dir.path().join("robot/1.1.JBI").exists());
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("robot/summary.json")).unwrap()).unwrap();
    let job = &summary["pieces"][0]["job"];
    assert_eq!(job["written"].as_bool(), Some(false));
    assert!(job["refused"].as_str().unwrap().contains("frame_tolerance_m"), "{job}");
    let run: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("robot/1.1_run.json")).unwrap()).unwrap();
    assert_eq!(&run["job"], job);
    let piece = read_piece(&map.join("legs/1.1")).unwrap();
    let commanded = |r: usize, k: usize| {
        cal.joints(
            raffaello::roles::Roles::BUILT_IN,
            Robot::BOTH[r],
            &cal.pulses(raffaello::roles::Roles::BUILT_IN, Robot::BOTH[r], &piece.q[r][k]),
        )
    };
    let pulses = job["pulses"].as_array().unwrap();
    let mut over = 0;
    for p in pulses {
        let k = p["sample"].as_u64().unwrap() as usize;
        let x = p["fire_at_sample"].as_f64().unwrap();
        let i = (x.floor() as usize).min(n - 2);
        let u = x - i as f64;
        let q: [[f64; 6]; 2] = std::array::from_fn(|r| {
            let (a, b) = (commanded(r, i), commanded(r, i + 1));
            std::array::from_fn(|j| a[j] + u * (b[j] - a[j]))
        });
        let rail = cal.rail_position(cal.rail_pulses(piece.rail));
        let at = relative(&fac, piece.scale, piece.hemisphere, q, rail);
        let label = relative(
            &fac,
            piece.scale,
            piece.hemisphere,
            [piece.q[0][k], piece.q[1][k]],
            piece.rail,
        );
        let mm = 1000.0 * (at.p - label.p).norm();
        let deg = raffaello::rotation::angle_between(&at.r, &label.r).to_degrees();
        assert!((p["relative_mm"].as_f64().unwrap() - mm).abs() < 1e-6, "{p} vs {mm}");
        assert!((p["relative_deg"].as_f64().unwrap() - deg).abs() < 1e-6, "{p} vs {deg}");
        over += usize::from(mm > tol_mm || deg > tol_deg);
    }
    assert!(over > 0);
    assert_eq!(job["frames_over_tolerance"].as_u64(), Some(over as u64));
    println!(
        "INFORM zone placement: worst camera-to-mockup error at a pulse {:.2} mm, {:.2} deg, {over} of {} frames over",
        job["worst_relative_mm"].as_f64().unwrap(),
        job["worst_relative_deg"].as_f64().unwrap(),
        pulses.len()
    );
}

/// Plan the legs of `lm` on `fac` at `scale`, map them on the plan into `dir/name` (asserting
/// that every leg maps whole) and export the robots into `dir/name_robot`.
fn plan_map_export(
    lm: &raffaello::app::LoadedMission,
    fac: &Facility,
    scale: f64,
    engine: &mut raffaello::explore::Engine,
    dir: &Path,
    name: &str,
) -> (
    Vec<raffaello::products::LegReport>,
    raffaello::robot::ros::RobotExportSummary,
    PathBuf,
    PathBuf,
) {
    use raffaello::app::{map_mission, MapOptions};
    use raffaello::plan::{plan, PlanSettings};
    let p = plan(
        engine,
        &lm.mission,
        &lm.legs,
        fac,
        scale,
        &PlanSettings::default(),
        &|_, _| {},
    )
    .unwrap();
    assert!(p.legs.iter().all(|l| l.feasible), "{name}: every leg has a setup");
    let out = dir.join(name);
    let opts = MapOptions {
        plan: Some(p),
        ..Default::default()
    };
    let reports = map_mission(lm, fac, scale, engine, &opts, &out).unwrap();
    assert!(
        reports.len() == lm.legs.len() && reports.iter().all(|r| r.feasible),
        "{name}: mapped whole"
    );
    let robot = dir.join(format!("{name}_robot"));
    let r = raffaello::robot::ros::export_all(
        &out,
        &robot,
        10,
        raffaello::robot::ros::JobPolicy::SkipPlaceholder,
        None,
    )
    .unwrap();
    // Every goal of every demo piece fits MotoROS2.
    for p in &r.pieces {
        let goals = &p.run.as_ref().expect("a planned run").goals;
        assert!(
            goals.len() == 3 && goals.iter().all(|g| g.points <= 200),
            "{name} {}: {goals:?}",
            p.leg
        );
    }
    (reports, r, out, robot)
}

/// `[motion] end_reserve`: leg 2.1 of the demo at 1/669 on its planned setup ends on
/// `cage.floor.robot1.forearm` (margin -1e-6), and its approach and lead-in cross it by
/// micrometres, so the run is refused; mapped with a 2 mm reserve at the piece's first and last
/// sample, every row there is at least 2 mm inside (less the SQP's back-off), the piece still
/// maps on every sample, and the run is accepted.
#[test]
fn an_end_reserve_leaves_the_lead_in_room_and_the_run_is_accepted() {
    use raffaello::app::{load_mission, mission_demo};
    use raffaello::explore::{Backend, Engine};
    let dir = tempfile::tempdir().unwrap();
    let m = dir.path().join("itokawa.csv");
    mission_demo(&m, raffaello::mission::demo::Body::Itokawa).unwrap();
    let mut lm = load_mission(&m).unwrap();
    lm.legs.retain(|l| l.id == "2.1");
    let scale = 1.0 / 669.0;
    let mut engine = Engine::new(Backend::Cpu).unwrap();
    let run = |reserve: f64, name: &str, engine: &mut Engine| {
        let mut fac = Facility::default();
        fac.motion.end_reserve = reserve;
        // The thesis' verdict at the samples (no between-samples reserve, which also leaves the
        // lead-in room): the end reserve alone is tested here.
        fac.motion.path_rows = false;
        let (reports, r, out, _) = plan_map_export(&lm, &fac, scale, engine, dir.path(), name);
        let hint = r.hint.clone();
        (
            reports.into_iter().next().unwrap(),
            r.pieces.into_iter().next().unwrap(),
            out,
            hint,
        )
    };
    let (lines, piece0, _, hint) = run(0.0, "plain", &mut engine);
    println!("no reserve: runnable {} {:?}", piece0.runnable, piece0.refused.first());
    assert!(lines.feasible && !piece0.runnable, "the case this reserve is for");
    assert!(
        hint.is_some_and(|h| h.contains("end_reserve = 0.002")),
        "the export says what helps"
    );
    let (res, piece, out, hint) = run(0.002, "reserve", &mut engine);
    assert_eq!(hint, None);
    println!(
        "2 mm reserve: runnable {} {:?}, cost {} vs {}",
        piece.runnable,
        piece.refused.first(),
        res.cost,
        lines.cost
    );
    assert!(res.feasible && piece.runnable, "{:?}", piece.refused);
    assert!((res.cost - lines.cost).abs() < 0.01 * lines.cost);
    // The rows of the first and last sample, judged afresh on the piece's own setup.
    let fac = Facility::load(&out.join("legs/2.1/facility.toml")).unwrap();
    assert_eq!(fac.motion.end_reserve, 0.002, "facility.toml carries the reserve");
    let leg = &lm.legs[0];
    let d = raffaello::mapping::LegData::new(leg.samples(&lm.mission), &fac, leg.hemisphere);
    let ev = raffaello::constraints::Evaluator::new(&fac, scale, leg.hemisphere);
    let e = raffaello::verdict::evaluate(&ev, &d, res.x, None, raffaello::verdict::BranchChoice::Best);
    for k in [0, d.len() - 1] {
        let worst = e.rows[k].iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        assert!(worst <= -0.002 + 1e-6 + 1e-9, "sample {k}: worst row {worst}");
    }
}

/// The park for a large mockup: Bennu at 1/669 is 0.37 m across its largest semi-axis, and the
/// facility's park puts it 0.116 m into the floor margin, so every run would be refused at
/// t = 0. The export scans a park that keeps the margin and lets the approach and return pass,
/// uses it for every part it writes (the run starts and ends there), and says so; the park it
/// chose, judged afresh over the whole rail travel, holds. A facility park that holds (the
/// Itokawa mockup) is kept as it is.
#[test]
fn a_park_that_puts_the_mockup_in_the_floor_is_replaced_and_said() {
    use raffaello::app::{load_mission, mission_demo};
    use raffaello::explore::{Backend, Engine};
    use raffaello::robot::motion::{rows_at, PARK_MARGIN};
    let dir = tempfile::tempdir().unwrap();
    let scale = 1.0 / 669.0;
    let mut engine = Engine::new(Backend::Cpu).unwrap();
    let mut export = |body, name: &str, ids: &[&str]| {
        let m = dir.path().join(format!("{name}.csv"));
        mission_demo(&m, body).unwrap();
        let mut lm = load_mission(&m).unwrap();
        lm.legs.retain(|l| ids.contains(&l.id.as_str()));
        // The built-in facility with the mission's body as the mockup (as the commands do).
        let fac = lm.facility(None).unwrap();
        let (_, r, out, robot) = plan_map_export(&lm, &fac, scale, &mut engine, dir.path(), name);
        (r, out, robot, lm, fac)
    };
    let (r, _, robot, _, fac) = export(raffaello::mission::demo::Body::Itokawa, "itokawa", &["1.2"]);
    let park = r.park.expect("a park");
    assert!(park.replaced.is_none(), "{park:?}");
    assert_eq!([park.park_r1, park.park_r2], [fac.motion.park_r1, fac.motion.park_r2]);
    assert!(!std::fs::read_to_string(robot.join("setup_steps.md"))
        .unwrap()
        .contains("not the default park"));

    let (r, out, robot, lm, fac) = export(raffaello::mission::demo::Body::Bennu, "bennu", &["1.2", "2.1"]);
    let park = r.park.clone().expect("a park");
    println!("bennu 1/669 park: {park:?}");
    let why = park.replaced.as_deref().expect("replaced");
    assert!(why.contains("cage.floor.robot2.payload"), "{why}");
    assert_ne!(park.park_r2, fac.motion.park_r2);
    assert!(park.worst_value <= -PARK_MARGIN, "{park:?}");
    assert_eq!(park.approaches_hold, Some([2, 2]));
    for piece in &r.pieces {
        assert!(piece.runnable, "{}: {:?}", piece.leg, piece.refused);
    }
    // The park belongs to the map: an export of one of its pieces (as `dataset` makes) parks alike.
    let one = raffaello::robot::ros::export_all(
        &out,
        &dir.path().join("bennu_one"),
        10,
        raffaello::robot::ros::JobPolicy::SkipPlaceholder,
        Some(&["2.1".to_string()]),
    )
    .unwrap();
    assert_eq!(one.pieces.len(), 1);
    assert_eq!(one.park, r.park);
    // The replay page plans its run from the same park: its first step (the approach at park).
    let views = dir.path().join("bennu_view");
    raffaello::view::view_cmd(&out, Some("1.2"), None, &views).unwrap();
    let html = std::fs::read_to_string(views.join("1.2.html")).unwrap();
    let json = html
        .split("<script id=\"replay-data\" type=\"application/json\">")
        .nth(1)
        .and_then(|t| t.split("</script>").next())
        .unwrap()
        .replace("<\\/", "</");
    let data: serde_json::Value = serde_json::from_str(&json).unwrap();
    let step0 = &data["run"]["steps"][0];
    assert_eq!(step0["part"], "approach");
    for (r, park_r) in [park.park_r1, park.park_r2].iter().enumerate() {
        let q: Vec<f64> = step0["q"][r]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(q.as_slice(), park_r.as_slice(), "robot {} on the page", r + 1);
    }
    // Judged afresh: the piece's own setup (its lamp, mockup and hemisphere), the rail at every
    // 5 cm of its travel, both robots at rest at the chosen park; the facility's park fails.
    let pfac = Facility::load(&out.join("legs/1.2/facility.toml")).unwrap();
    let worst_over_travel = |q: [[f64; 6]; 2]| {
        let end = raffaello::constraints::GROUP_RANGES[raffaello::constraints::Group::NoShadow.index()].0;
        (0..=40)
            .map(|k| {
                let mut f = pfac.clone();
                f.rail.position = f.rail.travel * k as f64 / 40.0;
                let ev = raffaello::constraints::Evaluator::new(&f, scale, lm.legs[0].hemisphere);
                rows_at(&ev, &q, &[[0.0; 6]; 2], None).0[..end]
                    .iter()
                    .cloned()
                    .fold(f64::NEG_INFINITY, f64::max)
            })
            .fold(f64::NEG_INFINITY, f64::max)
    };
    assert!(worst_over_travel([park.park_r1, park.park_r2]) <= -PARK_MARGIN + 1e-12);
    assert!(worst_over_travel([pfac.motion.park_r1, pfac.motion.park_r2]) > 0.1);
    // The written run starts and ends at the chosen park (positions of the first and last point).
    let yaml = std::fs::read_to_string(robot.join("1.2.yaml")).unwrap();
    let goals = raffaello::robot::ros::msg::parse_goals(&yaml).unwrap();
    for pt in [&goals[0].points[0], goals[2].points.last().unwrap()] {
        let pos = &pt.positions;
        for j in 0..6 {
            assert!(
                (pos[1 + j] - park.park_r1[j]).abs() < 1e-9 && (pos[7 + j] - park.park_r2[j]).abs() < 1e-9,
                "{pos:?}"
            );
        }
    }
    let steps = std::fs::read_to_string(robot.join("setup_steps.md")).unwrap();
    assert!(
        steps.contains("This is not the default park") && steps.contains("park_r2 = ["),
        "{steps}"
    );
}

/// Goals MotoROS2 accepts: at `--every 10` and at the default `--every 1` every goal of a demo
/// piece of more than 198 samples has at most 200 points (the approach and return one per move
/// end, the run the knots the tolerance needs: frames may lie between knots); a facility's
/// `max_goal_points` is the limit, and a goal that cannot fit it is refused with the count, the
/// limit and what to change.
#[test]
fn every_goal_fits_motoros2_and_a_goal_that_cannot_is_refused_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let o = run_in(root, &["mission", "demo", "--out", "m.csv"]);
    assert!(o.status.success());
    let o = run_in(
        root,
        &[
            "map-at", "m.csv", "--leg", "5.2", "--x", "-2.87", "0.0012", "0.78", "--scale", "1/2000", "--out", "map",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // One verdict: the piece `map-at` calls feasible is the one `robot` must run.
    let line = String::from_utf8_lossy(&o.stdout)
        .lines()
        .last()
        .unwrap_or("")
        .to_string();
    assert!(line.starts_with("FEASIBLE"), "{line}");
    let piece = read_piece(&root.join("map/legs/5.2")).unwrap();
    let n = piece.len();
    assert!(n > 198, "{n} samples: one goal per sample would not fit");
    let points_of = |dir: &Path| -> Vec<usize> {
        let f = if dir.join("5.2.yaml").is_file() {
            dir.join("5.2.yaml")
        } else {
            dir.join("not_runnable/5.2.yaml")
        };
        raffaello::robot::ros::msg::parse_goals(&std::fs::read_to_string(f).unwrap())
            .unwrap()
            .iter()
            .map(|g| g.points.len())
            .collect()
    };
    let summary = |dir: &Path| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap()
    };
    let o = run_in(root, &["robot", "map", "--out", "r10", "--every", "10"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let pts = points_of(&root.join("r10"));
    println!("--every 10: goals of {pts:?} points for {n} samples");
    assert_eq!(pts.len(), 3);
    assert!(pts.iter().all(|p| *p <= 200), "{pts:?}");
    // The knots are chosen by the knot tolerance, not by the frames: fewer than the samples.
    assert!(pts[1] >= 3 && pts[1] < n.div_ceil(10) + 2, "{pts:?}");
    let s = summary(&root.join("r10"));
    assert!(s["longest_goal_points"].as_u64().unwrap() <= 200 && s["max_goal_points"] == 200);
    assert!(s["pieces"][0]["violations"]
        .as_array()
        .unwrap()
        .iter()
        .all(|v| v["row"] != "goal.points"));

    // Every sample a frame (the default): the frames between knots keep the knot tolerance.
    let o = run_in(root, &["robot", "map", "--out", "r1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = summary(&root.join("r1"));
    assert_eq!(s["pieces"][0]["runnable"], true, "{}", s["pieces"][0]["violations"]);
    let pts = points_of(&root.join("r1"));
    println!("--every 1: goals of {pts:?} points for {n} samples");
    assert!(pts.iter().all(|p| *p <= 200), "{pts:?}");
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.lines().last().unwrap().starts_with("RUNNABLE: 1 of 1"), "{out}");

    // The facility's limit (another driver's, made tiny): 4 points.
    let fpath = root.join("map/legs/5.2/facility.toml");
    let mut f = Facility::load(&fpath).unwrap();
    f.motion.max_goal_points = 4;
    std::fs::write(&fpath, f.to_toml()).unwrap();
    let o = run_in(root, &["robot", "map", "--out", "r4", "--every", "10"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = summary(&root.join("r4"));
    assert_eq!(s["pieces"][0]["runnable"], false);
    let v = s["pieces"][0]["violations"]
        .as_array()
        .unwrap()
        .iter()
        .find(|v| v["row"] == "goal.points" && v["limit"].as_f64() == Some(4.0))
        .cloned()
        .expect("the goal is too long");
    assert!(v["value"].as_f64().unwrap() > 4.0, "{v}");
    assert!(v["text"].as_str().unwrap().contains("point-queue"), "{v}");
    assert!(root.join("r4/not_runnable/5.2.yaml").is_file() && !root.join("r4/5.2.yaml").exists());
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.lines().last().unwrap().starts_with("NOT RUNNABLE: 0 of 1"), "{out}");
}

/// Approach and return that find their way: from the default park, the straight joint-space
/// move to leg 1.1's lead-in start brings robot 1's forearm into robot 2's payload; the export
/// plans around it (another joint order or a retract), every move an exact rest-to-rest quintic
/// through the written via-points, and the run is runnable. Judged afresh every millisecond:
/// the straight move violates a robot–robot row, the written path holds every row.
#[test]
fn an_approach_that_collides_when_straight_is_planned_around_it() {
    use raffaello::robot::motion::{
        check_segments, park_axes, plan_blends, rest_move, AxisLimits, PartKind, Segment, AXES,
    };
    let dir = tempfile::tempdir().unwrap();
    let map = mapped(dir.path(), None);
    let o = run_in(dir.path(), &["robot", "map", "--out", "robot", "--every", "10"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = dir.path().join("robot");
    let run: serde_json::Value = serde_json::from_slice(&std::fs::read(r.join("1.1_run.json")).unwrap()).unwrap();
    assert_eq!(run["runnable"], true, "{}", run["violations"]);
    let path = &run["run"]["paths"][0];
    println!("approach: {path}");
    assert_eq!(path["part"], "approach");
    let sv = &path["straight_violation"];
    assert!(sv["row"].as_str().unwrap().starts_with("robots.") && sv["value"].as_f64().unwrap() > 0.0);
    assert!(path["how"] != "straight" && path["passed"] == true && path["tried"].as_u64().unwrap() >= 1);
    let goals = raffaello::robot::ros::msg::parse_goals(&std::fs::read_to_string(r.join("1.1.yaml")).unwrap()).unwrap();
    let approach = &goals[0];
    assert_eq!(approach.points.len() as u64, 1 + path["moves"].as_u64().unwrap());
    assert!(approach.points.len() >= 3, "a via-point");
    let rep: serde_json::Value = serde_json::from_slice(&std::fs::read(r.join("1.1_rehearsal.json")).unwrap()).unwrap();
    assert!(rep["parts"][0]["first_violation"].is_null());

    let piece = read_piece(&map.join("legs/1.1")).unwrap();
    let m = &piece.facility.motion;
    let lim = AxisLimits::of(m, &piece.facility.arm_preset().spec);
    let ev = raffaello::constraints::Evaluator::new(&piece.facility, piece.scale, piece.hemisphere);
    let b = plan_blends(&piece).unwrap();
    let park = park_axes([m.park_r1, m.park_r2], piece.rail);
    let straight = Segment {
        t0_ns: 0,
        polys: rest_move(&park, &b.start, m, &lim),
    };
    let c = check_segments(&ev, PartKind::Approach, &[straight], 0.001, false);
    assert!(
        c.first_violation.as_ref().is_some_and(|v| v.group == "robot_robot"),
        "{:?}",
        c.first_violation
    );
    let poses: Vec<[f64; AXES]> = approach
        .points
        .iter()
        .map(|p| std::array::from_fn(|i| p.positions[i]))
        .collect();
    assert_eq!(poses[0], park);
    let mut t = 0;
    let moves: Vec<Segment> = poses
        .windows(2)
        .map(|w| {
            let s = Segment {
                t0_ns: t,
                polys: rest_move(&w[0], &w[1], m, &lim),
            };
            t = s.t1_ns();
            s
        })
        .collect();
    // The written times are the moves' (each an exact quintic between its two points).
    for (p, s) in approach.points[1..].iter().zip(&moves) {
        assert_eq!(p.time_from_start.ns(), s.t1_ns());
    }
    let c = check_segments(&ev, PartKind::Approach, &moves, 0.001, false);
    assert!(c.passed(), "{:?}", c.first_violation);
}

/// The body is never assumed silently: a map of a mission without a `# body:` line is refused
/// by `robot` and `dataset` unless `--body` names the mockup it was mapped with or
/// `--assume-body` accepts it, and then every product says so.
#[test]
fn a_map_whose_mission_names_no_body_needs_body_or_assume_body() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let o = run_in(root, &["mission", "demo", "--out", "full.csv"]);
    assert!(o.status.success());
    let text = std::fs::read_to_string(root.join("full.csv")).unwrap();
    let stripped: Vec<&str> = text.lines().filter(|l| !l.starts_with("# body:")).collect();
    std::fs::write(root.join("n.csv"), stripped.join("\n") + "\n").unwrap();
    let o = run_in(
        root,
        &[
            "map-at", "n.csv", "--leg", "1.1", "--x", "2.58", "0.00145", "0.2", "--scale", "1/2000", "--out", "map",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sol: serde_json::Value =
        serde_json::from_slice(&std::fs::read(root.join("map/legs/1.1/solution.json")).unwrap()).unwrap();
    assert_eq!(sol["body"]["mission"], "unspecified");
    assert_eq!(sol["body_assumed"], true);
    for args in [
        vec!["robot", "map", "--out", "r", "--every", "10"],
        vec!["dataset", "map", "--out", "d", "--every", "80"],
    ] {
        let o = run_in(root, &args);
        assert!(!o.status.success(), "{args:?} must refuse");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            e.contains("names no target body") && e.contains("--body itokawa") && e.contains("--assume-body"),
            "{e}"
        );
        assert!(!root.join(args[3]).exists(), "nothing written");
    }
    // Another body than the mockup the pieces were mapped with needs a new map.
    let o = run_in(
        root,
        &["robot", "map", "--out", "r", "--every", "10", "--body", "bennu"],
    );
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("mapped with the mockup itokawa") && e.contains("bennu"),
        "{e}"
    );
    // Confirmed: not an assumption.
    let o = run_in(
        root,
        &["robot", "map", "--out", "r", "--every", "10", "--body", "itokawa"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(root.join("r/summary.json")).unwrap()).unwrap();
    assert_eq!(s["body_assumed"], false);
    assert!(!std::fs::read_to_string(root.join("r/setup_steps.md"))
        .unwrap()
        .contains("ASSUMED"));
    // Assumed: said in the summary, on the first line of the setup steps, in the dataset.
    let o = run_in(
        root,
        &[
            "--force",
            "robot",
            "map",
            "--out",
            "r",
            "--every",
            "10",
            "--assume-body",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("body assumed"));
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(root.join("r/summary.json")).unwrap()).unwrap();
    assert_eq!(s["body_assumed"], true);
    let steps = std::fs::read_to_string(root.join("r/setup_steps.md")).unwrap();
    let first = steps.lines().next().unwrap();
    assert!(
        first.starts_with("**BODY ASSUMED:**") && first.contains("itokawa"),
        "{first}"
    );
    let o = run_in(
        root,
        &["dataset", "map", "--out", "d", "--every", "80", "--assume-body"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d: serde_json::Value = serde_json::from_slice(&std::fs::read(root.join("d/summary.json")).unwrap()).unwrap();
    assert_eq!(d["body_assumed"], true);
    assert!(d["body_notice"].as_str().unwrap().contains("itokawa"));
    let dr: serde_json::Value =
        serde_json::from_slice(&std::fs::read(root.join("d/robot/summary.json")).unwrap()).unwrap();
    assert_eq!(dr["body_assumed"], true);
    assert!(std::fs::read_to_string(root.join("d/robot/setup_steps.md"))
        .unwrap()
        .starts_with("**BODY ASSUMED:**"));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.lines().last().unwrap().contains("RUNNABLE: "), "{out}");
}

/// Frames taken where their labels say: with a frame tolerance below the rounding of the
/// relative pose at the triggers (and every sample a knot, so nothing else refuses), every
/// frame is off and the run is refused, the worst frame named.
#[test]
fn a_frame_off_its_label_by_more_than_the_tolerance_refuses_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let fac = format!(
        "{CALIBRATED}\n[motion]\nframe_tolerance_deg = 1e-18\nknot_tolerance_deg = 1e-18\nmax_goal_points = 1000\n"
    );
    mapped(dir.path(), Some(&fac));
    let o = run_in(dir.path(), &["robot", "map", "--out", "robot", "--every", "5"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = dir.path().join("robot/not_runnable");
    let run: serde_json::Value = serde_json::from_slice(&std::fs::read(r.join("1.1_run.json")).unwrap()).unwrap();
    let v = run["violations"].as_array().unwrap();
    let f = v
        .iter()
        .find(|x| x["row"] == "frame.relative_pose")
        .expect("frames refused");
    assert!(f["text"].as_str().unwrap().contains("frames' labels are off"), "{f}");
    let rep: serde_json::Value = serde_json::from_slice(&std::fs::read(r.join("1.1_rehearsal.json")).unwrap()).unwrap();
    assert!(rep["worst_frame_deg"].as_f64().unwrap() > 1e-18);
    assert!(
        rep["worst_frame_mm"].as_f64().unwrap() < 1e-9,
        "still exact to rounding"
    );
    assert!(!dir.path().join("robot/1.1.JBI").exists() && !r.join("1.1.JBI").exists());
}

/// Every file below `d` (relative paths).
fn files_below(d: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(d).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(files_below(&p));
        } else {
            out.push(p);
        }
    }
    out
}

/// The second built-in cell (two KUKA KR 16-2): the goals, the joint CSV and the URDF carry the
/// description's joint names, and no INFORM job is written, even with placeholder pulses
/// allowed; the summary names the ROS 2 driver instead.
#[test]
fn a_kuka_cell_exports_its_joint_names_and_no_vendor_job() {
    let dir = tempfile::tempdir().unwrap();
    let fac = raffaello::facility::cells::kuka_kr16_pair().to_toml();
    mapped(dir.path(), Some(&fac));
    let o = run_in(dir.path(), PLACEHOLDER_EXPORT);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = dir.path().join("robot");
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(r.join("summary.json")).unwrap()).unwrap();
    let why = summary["jobs_skipped"].as_str().unwrap();
    assert!(
        why.contains("no vendor job was written") && why.contains("KUKA KR 16-2") && why.contains("kuka_drivers"),
        "{why}"
    );
    let files = files_below(&r);
    assert!(
        !files.iter().any(|f| f.extension().is_some_and(|e| e == "JBI")),
        "{files:?}"
    );
    let yaml = files
        .iter()
        .find(|f| f.file_name().is_some_and(|n| n.to_string_lossy().ends_with("_r2.yaml")))
        .expect("robot 2's goals");
    let text = std::fs::read_to_string(yaml).unwrap();
    assert!(
        text.contains("joint_names: [r2_joint_a1, r2_joint_a2, r2_joint_a3, r2_joint_a4, r2_joint_a5, r2_joint_a6]"),
        "{text:.400}"
    );
    assert!(!text.contains("joint_1_s"));
    let o = run_in(dir.path(), &["urdf", "--map", "map", "--leg", "1.1", "--out", "u"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let urdf = std::fs::read_to_string(dir.path().join("u/1.1.urdf")).unwrap();
    assert!(
        urdf.contains("two KUKA KR 16-2") && urdf.contains("kuka_kr16_support"),
        "{urdf:.600}"
    );
    for n in ["r1_joint_a1", "r2_joint_a6", "r1_link_a6-tool0"] {
        assert!(urdf.contains(&format!("\"{n}\"")), "{n}");
    }
}

/// `map` says what `robot` will say of the runs (one verdict): with a park where the arms meet,
/// its closing lines name every feasible piece whose run from the park `robot` refuses, with the
/// first reason, and its verdict line counts the runs that hold; the robot export then refuses
/// the same pieces for the same reasons. With the default park every run holds and the verdict
/// line says so.
#[test]
fn map_names_the_feasible_pieces_robot_refuses() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = run_in(d, &["mission", "demo", "--out", "m.csv"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let colliding = format!(
        "{CALIBRATED}\n[motion]\npark_r1 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\npark_r2 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n"
    );
    std::fs::write(d.join("fac.toml"), colliding).unwrap();
    let map = |out: &str, fac: Option<&str>| {
        let mut args = vec!["map", "m.csv", "--scale", "1/2000", "--downsample", "25", "--out", out];
        if let Some(f) = fac {
            args.extend(["--facility", f]);
        }
        let o = run_in(d, &args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let text = map("map", Some("fac.toml"));
    let last = text.lines().last().unwrap();
    let refusals = text
        .lines()
        .find(|l| l.starts_with("robot would refuse "))
        .unwrap_or_else(|| panic!("no refusal line:\n{text}"));
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("map/summary.json")).unwrap()).unwrap();
    let feasible = summary["feasible_pieces"].as_u64().unwrap() as usize;
    assert!(feasible > 0, "{text}");
    assert!(last.contains(&format!("; 0 of {feasible} run from the park")), "{last}");
    assert!(
        refusals.contains(&format!("{feasible} of {feasible} feasible pieces")),
        "{refusals}"
    );
    // The robot export's verdict on the same pieces.
    let o = run_in(d, &["robot", "map", "--out", "robot"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("robot/summary.json")).unwrap()).unwrap();
    let mut compared = 0;
    for p in r["pieces"].as_array().unwrap() {
        let first = p["refused"][0].as_str().unwrap_or("");
        let leg = p["leg"].as_str().unwrap();
        let feasible_piece = summary["pieces"]
            .as_array()
            .unwrap()
            .iter()
            .any(|s| s["leg"] == leg && s["feasible"] == true);
        if feasible_piece {
            assert!(!p["runnable"].as_bool().unwrap(), "{leg}");
            assert!(
                refusals.contains(&format!("{leg} ({first})")),
                "{leg}: {first}\n{refusals}"
            );
            compared += 1;
        }
    }
    assert_eq!(compared, feasible);
    // The built-in park: every feasible run holds, and the verdict line says so; with --json the
    // report is summary.json with the same verdict as data (`runs_from_park`) and the verdict
    // line on stderr.
    let o = run_in(
        d,
        &[
            "map",
            "m.csv",
            "--scale",
            "1/2000",
            "--downsample",
            "25",
            "--out",
            "map_default",
            "--json",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (text, err) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(!err.contains("robot would refuse"), "{err}");
    let file = std::fs::read_to_string(d.join("map_default/summary.json")).unwrap();
    let s: serde_json::Value = serde_json::from_str(&file).unwrap();
    let n = s["feasible_pieces"].as_u64().unwrap();
    assert!(n > 0);
    let verdict = err
        .lines()
        .find(|l| l.contains("FEASIBLE: "))
        .unwrap_or_else(|| panic!("{err}"));
    assert!(
        verdict.ends_with(&format!("; {n} of {n} run from the park")),
        "{verdict}"
    );
    let mut printed: serde_json::Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}: {text}"));
    let runs = printed
        .as_object_mut()
        .unwrap()
        .remove("runs_from_park")
        .expect("runs_from_park");
    assert_eq!(printed, s, "the rest is summary.json");
    assert!(
        text.starts_with(file.trim_end().strip_suffix('}').unwrap().trim_end()),
        "in the file's key order"
    );
    assert_eq!(
        (runs["checked"].as_u64(), runs["runnable"].as_u64()),
        (Some(n), Some(n)),
        "{runs}"
    );
    assert!(runs["pieces"]
        .as_array()
        .unwrap()
        .iter()
        .all(|p| p["refused"] == serde_json::json!([])));
    // `map-at` says it of its one piece too.
    let colliding = std::fs::read_to_string(d.join("fac.toml")).unwrap();
    let (_, t) = mapped_into(d, Some(&colliding), "one");
    assert!(
        t.contains("robot would refuse 1 of 1 feasible pieces (the run from the park): 1.1 (approach: "),
        "{t}"
    );
    assert!(t.lines().last().unwrap().ends_with("; 0 of 1 run from the park"), "{t}");
    let mut args = crate::common::DEMO_LEG_1_1_AT_X.to_vec();
    args.extend(["--out", "one_json", "--facility", "fac.toml", "--json"]);
    let o = run_in(d, &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let runs = &v["runs_from_park"];
    assert_eq!(
        (runs["checked"].as_u64(), runs["runnable"].as_u64()),
        (Some(1), Some(0)),
        "{runs}"
    );
    let first = runs["pieces"][0]["refused"][0].as_str().unwrap();
    assert!(t.contains(&format!("1.1 ({first})")), "{first}\n{t}");
}

/// The rail under robot 2 (`examples/facility_rail_r2.toml`, `rail.robot = 2`): the rail goes
/// with robot 2 into every export. The INFORM job puts the base axis in robot 2's group
/// (`///GROUP2 RB2,BS1`) and `BC` after robot 2's `C` on each motion line; robot 2's
/// JointTrajectory goals lead with `r2_rail` and robot 1's carry no rail; the URDF hangs robot 2
/// from `r2_rail_carriage`; and every frame of the job, its whole pulses converted back to joints
/// and the rail, gives the label's relative pose within the tolerance.
#[test]
fn the_rail_under_robot_2_goes_with_robot_2_into_every_export() {
    use raffaello::robot::ros::msg::parse_goals;
    let every = 10;
    let dir = tempfile::tempdir().unwrap();
    let (map, _) = exported(
        dir.path(),
        Some(include_str!("../../examples/facility_rail_r2.toml")),
        every,
    );
    let piece = read_piece(&map.join("legs/1.1")).unwrap();
    let fac = piece.facility.clone();
    assert_eq!(fac.rail_robot(), Robot::Mockup);
    let n = piece.len();
    let r = dir.path().join("robot");
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(r.join("summary.json")).unwrap()).unwrap();
    println!(
        "rail under robot 2: leg 1.1 at a fixed x, runnable {} ({})",
        summary["pieces"][0]["runnable"], summary["pieces"][0]["refused"]
    );

    // ROS: the rail leads robot 2's message and the coordinated one (rail, robot 1, robot 2).
    for (file, first, rail) in [
        ("1.1_r1.yaml", "r1_joint_1_s", false),
        ("1.1_r2.yaml", "r2_rail", true),
        ("1.1.yaml", "r2_rail", true),
    ] {
        let goals = parse_goals(&std::fs::read_to_string(r.join(file)).unwrap()).unwrap();
        for m in &goals {
            assert_eq!(m.joint_names[0], first, "{file}");
            assert_eq!(m.joint_names.iter().any(|j| j == "r2_rail"), rail, "{file}");
            assert!(!m.joint_names.iter().any(|j| j == RAIL_JOINT), "{file}: no r1_rail");
        }
    }
    let coordinated = parse_goals(&std::fs::read_to_string(r.join("1.1.yaml")).unwrap()).unwrap();
    let names = &coordinated[1].joint_names;
    assert_eq!(names.len(), 13);
    assert_eq!(names[1], "r1_joint_1_s", "{names:?}");
    // The run goal's rail column is the piece's rail at every point.
    let k = names.iter().position(|j| j == "r2_rail").unwrap();
    for p in &coordinated[1].points {
        assert!(
            (p.positions[k] - piece.rail).abs() < 1e-9,
            "{} vs {}",
            p.positions[k],
            piece.rail
        );
    }

    // INFORM: the base axis is robot 2's; robot 1's group has none.
    let raw = std::fs::read_to_string(r.join("1.1.JBI")).unwrap();
    let lines: Vec<&str> = raw.split("\r\n").collect();
    assert!(
        lines.contains(&"///GROUP1 RB1") && lines.contains(&"///GROUP2 RB2,BS1"),
        "{raw:.600}"
    );
    assert!(!raw.contains("RB1,BS1"));
    let moves: Vec<&&str> = lines.iter().filter(|l| l.starts_with("MOVJ ")).collect();
    assert_eq!(moves.len(), n);
    for (k, l) in moves.iter().enumerate() {
        assert!(
            l.starts_with(&format!("MOVJ C{k:05} VJ=")) && l.contains(&format!("+MOVJ C{:05} BC{k:05} VJ=", n + k)),
            "{l}"
        );
    }
    let mut worst: [f64; 2] = [0.0, 0.0];
    let pulses = pulses_against_labels(&lines, &piece);
    for &(k, rail, mm, deg) in &pulses {
        // The base axis carries the piece's rail (to the pulse, 1/200 mm).
        assert!(
            (rail - piece.rail_state(k)[0]).abs() <= 0.5e-5,
            "sample {k}: rail {rail}"
        );
        assert!(
            mm <= 1e3 * fac.motion.frame_tolerance_m && deg <= fac.motion.frame_tolerance_deg,
            "sample {k}: {mm} mm, {deg} deg"
        );
        worst = [worst[0].max(mm), worst[1].max(deg)];
    }
    let frames = pulses.len();
    assert_eq!(frames, (0..n).step_by(every).count());
    println!(
        "rail under robot 2: worst camera-to-mockup error at a pulse {:.2e} mm, {:.2e} deg",
        worst[0], worst[1]
    );

    // The per-piece URDF: robot 2's base hangs from the carriage of its rail.
    let o = run_in(dir.path(), &["urdf", "--map", "map", "--leg", "1.1", "--out", "u"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let urdf = std::fs::read_to_string(dir.path().join("u/1.1.urdf")).unwrap();
    for n in ["r2_rail", "r2_rail_carriage", "r2_rail_base"] {
        assert!(urdf.contains(&format!("\"{n}\"")), "{n}");
    }
    assert!(!urdf.contains("\"r1_rail\""));
}

/// The roles swapped (`examples/facility_roles_r2.toml`: lab robot 2 carries the camera and the
/// rail at the built-in robot 1's place, lab robot 1 the mockup at the built-in robot 2's), against
/// the built-in cell with the same controller rows on the same arms: the same numbers under the
/// lab's names. trajectory.csv's `q1_*` are the mockup arm's; the JointTrajectory goals carry the
/// same positions under `r2_` names for the camera arm; the INFORM job's GROUP1 is the mockup arm
/// (its pulses the built-in job's group 2, `///GROUP2 RB2,BS1`); the URDF's camera link is
/// `r2_camera`; and every frame of the swapped job is within tolerance of its label.
#[test]
fn swapped_roles_give_the_built_in_numbers_under_the_lab_names() {
    use raffaello::products::TrajectoryRow;
    use raffaello::robot::ros::msg::parse_goals;
    use raffaello::roles::Roles;
    let every = 10;
    let swapped_text = include_str!("../../examples/facility_roles_r2.toml");
    // The built-in cell with the example's calibration rows on the same arms.
    let built_in_text = swapped_text
        .split("\n[controller]\n")
        .nth(1)
        .unwrap()
        .replace("r1_pulses", "rX_pulses")
        .replace("r2_pulses", "r1_pulses")
        .replace("rX_pulses", "r2_pulses")
        .replace("r2_zero", "r1_zero");
    let built_in_text = format!("[controller]\n{built_in_text}");
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let (map_a, _) = exported(a.path(), Some(&built_in_text), every);
    let (map_b, _) = exported(b.path(), Some(swapped_text), every);
    let (pa, pb) = (
        read_piece(&map_a.join("legs/1.1")).unwrap(),
        read_piece(&map_b.join("legs/1.1")).unwrap(),
    );
    assert_eq!(pa.facility.roles, Roles::BUILT_IN);
    assert_eq!(pb.facility.roles, Roles { camera: 2 });
    assert_eq!(
        (pa.facility.rail_robot(), pb.facility.rail_robot()),
        (Robot::Camera, Robot::Camera)
    );
    // The mapped piece: bit for bit the same by role, swapped in the lab's columns.
    assert_eq!(pa.q, pb.q);
    let rows = |m: &Path| TrajectoryRow::read_all(&m.join("legs/1.1/trajectory.csv")).unwrap();
    let (ra, rb) = (rows(&map_a), rows(&map_b));
    assert_eq!(ra.len(), rb.len());
    for (x, y) in ra.iter().zip(&rb) {
        let ([a1, a2], [b1, b2]) = (x.q_lab(), y.q_lab());
        assert_eq!((a1, a2), (b2, b1), "q1_* of the swapped cell are the mockup arm's");
        assert_eq!((x.rail, x.g_max), (y.rail, y.g_max));
        assert_eq!((x.camera().p, x.target().p), (y.camera().p, y.target().p));
    }
    let head = |m: &Path| {
        let t = std::fs::read_to_string(m.join("legs/1.1/trajectory.csv")).unwrap();
        t.lines().next().unwrap().to_string()
    };
    assert_eq!(head(&map_a), head(&map_b), "the same columns, numbered by lab robot");
    // The export's verdict: the same, its rows named by lab number.
    let summary = |r: &Path| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(r.join("robot/summary.json")).unwrap()).unwrap()
    };
    let (sa, sb) = (summary(a.path()), summary(b.path()));
    assert_eq!(sa["pieces"][0]["runnable"], sb["pieces"][0]["runnable"]);
    println!(
        "roles swapped: leg 1.1 runnable {} in both cells",
        sb["pieces"][0]["runnable"]
    );
    // JointTrajectory: the same positions, the camera arm's joints under r2_.
    for (fa, fb) in [
        ("1.1.yaml", "1.1.yaml"),
        ("1.1_r1.yaml", "1.1_r2.yaml"),
        ("1.1_r2.yaml", "1.1_r1.yaml"),
    ] {
        let ga = parse_goals(&std::fs::read_to_string(a.path().join("robot").join(fa)).unwrap()).unwrap();
        let gb = parse_goals(&std::fs::read_to_string(b.path().join("robot").join(fb)).unwrap()).unwrap();
        assert_eq!(ga.len(), gb.len(), "{fa} vs {fb}");
        for (x, y) in ga.iter().zip(&gb) {
            let renamed: Vec<String> = x
                .joint_names
                .iter()
                .map(|n| n.replace("r1_", "rX_").replace("r2_", "r1_").replace("rX_", "r2_"))
                .collect();
            assert_eq!(renamed, y.joint_names, "{fa} vs {fb}");
            assert_eq!(x.points.len(), y.points.len());
            for (p, q) in x.points.iter().zip(&y.points) {
                assert_eq!(p.positions, q.positions, "{fa} vs {fb}");
            }
        }
    }
    // INFORM: GROUP1 is lab robot 1 in both; the base axis goes with the camera arm (robot 2 here).
    let jbi = |r: &Path| std::fs::read_to_string(r.join("robot/1.1.JBI")).unwrap();
    let (ja, jb) = (jbi(a.path()), jbi(b.path()));
    let (la, lb): (Vec<&str>, Vec<&str>) = (ja.split("\r\n").collect(), jb.split("\r\n").collect());
    assert!(la.contains(&"///GROUP1 RB1,BS1") && la.contains(&"///GROUP2 RB2"));
    assert!(
        lb.contains(&"///GROUP1 RB1") && lb.contains(&"///GROUP2 RB2,BS1"),
        "{jb:.600}"
    );
    let n = pa.len();
    let pos = |lines: &[&str], key: &str| -> String {
        let l = lines.iter().find(|l| l.starts_with(&format!("{key}="))).unwrap();
        l[key.len() + 1..].to_string()
    };
    for k in [0, n / 2, n - 1] {
        let (c, m) = (format!("C{k:05}"), format!("C{:05}", n + k));
        assert_eq!(
            pos(&la, &c),
            pos(&lb, &m),
            "camera arm at {k}: group 1 there, group 2 here"
        );
        assert_eq!(pos(&la, &m), pos(&lb, &c), "mockup arm at {k}");
        assert_eq!(pos(&la, &format!("BC{k:05}")), pos(&lb, &format!("BC{k:05}")));
    }
    let moves: Vec<&&str> = lb.iter().filter(|l| l.starts_with("MOVJ ")).collect();
    assert_eq!(moves.len(), n);
    for (k, l) in moves.iter().enumerate() {
        assert!(l.contains(&format!("+MOVJ C{:05} BC{k:05} VJ=", n + k)), "{l}");
    }
    let frames = pulses_against_labels(&lb, &pb);
    assert_eq!(frames.len(), (0..n).step_by(every).count());
    let worst = frames.iter().fold([0.0f64; 2], |w, f| [w[0].max(f.2), w[1].max(f.3)]);
    assert!(
        worst[0] <= 1e3 * pb.facility.motion.frame_tolerance_m && worst[1] <= pb.facility.motion.frame_tolerance_deg,
        "{worst:?}"
    );
    println!(
        "roles swapped: worst camera-to-mockup error at a pulse {:.2e} mm, {:.2e} deg",
        worst[0], worst[1]
    );
    // The URDF: the camera link is robot 2's, the mockup robot 1's, the rail robot 2's.
    let urdf = std::fs::read_to_string(b.path().join("robot/1.1.urdf")).unwrap();
    for l in ["r2_camera", "r1_mockup", "r2_rail", "r2_rail_carriage"] {
        assert!(urdf.contains(&format!("\"{l}\"")), "{l}");
    }
    for l in ["r1_camera", "r2_mockup", "r1_rail"] {
        assert!(!urdf.contains(&format!("\"{l}\"")), "{l}");
    }
}

/// The roles swapped with the rail under the mockup arm (lab robot 1 here): the built-in cell
/// with the rail under robot 2 (`examples/facility_rail_r2.toml`) with its robots renumbered. The
/// mapped joints are the same bit for bit; the rail goes with robot 1 into the exports
/// (`///GROUP1 RB1,BS1`, `r1_rail` in the URDF beside `r2_camera`); every frame's whole pulses
/// give the label within tolerance.
#[test]
fn swapped_roles_with_the_rail_under_the_mockup_arm() {
    use raffaello::roles::Roles;
    let every = 10;
    let rail_r2 = include_str!("../../examples/facility_rail_r2.toml");
    let calibration = rail_r2.split("\n[controller]\n").nth(1).unwrap();
    let swapped = format!(
        "[roles]\ncamera = 2\n[robot1]\nposition = [1.0, -1.0, 0.0]\nyaw_deg = 180.0\n[robot2]\nposition = [-1.0, 0.0, 0.0]\n\
         yaw_deg = 0.0\n[rail]\nrobot = 1\naxis = [0.0, 1.0, 0.0]\ntravel = 2.0\nposition = 1.0\n[controller]\n{}",
        calibration
            .replace("r1_", "rX_")
            .replace("r2_", "r1_")
            .replace("rX_", "r2_")
    );
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let (map_a, _) = exported(a.path(), Some(rail_r2), every);
    let (map_b, _) = exported(b.path(), Some(&swapped), every);
    let (pa, pb) = (
        read_piece(&map_a.join("legs/1.1")).unwrap(),
        read_piece(&map_b.join("legs/1.1")).unwrap(),
    );
    assert_eq!(pb.facility.roles, Roles { camera: 2 });
    assert_eq!(
        (pa.facility.rail_robot(), pb.facility.rail_robot()),
        (Robot::Mockup, Robot::Mockup)
    );
    assert_eq!(pa.q, pb.q, "the same mapped joints by role");
    let jbi = std::fs::read_to_string(b.path().join("robot/1.1.JBI")).unwrap();
    let lines: Vec<&str> = jbi.split("\r\n").collect();
    assert!(
        lines.contains(&"///GROUP1 RB1,BS1") && lines.contains(&"///GROUP2 RB2"),
        "{jbi:.600}"
    );
    let n = pb.len();
    for (k, l) in lines.iter().filter(|l| l.starts_with("MOVJ ")).enumerate() {
        assert!(l.starts_with(&format!("MOVJ C{k:05} BC{k:05} VJ=")), "{l}");
    }
    let frames = pulses_against_labels(&lines, &pb);
    assert_eq!(frames.len(), (0..n).step_by(every).count());
    for &(k, rail, mm, deg) in &frames {
        assert!((rail - pb.rail_state(k)[0]).abs() <= 0.5e-5, "sample {k}: rail {rail}");
        assert!(
            mm <= 1e3 * pb.facility.motion.frame_tolerance_m && deg <= pb.facility.motion.frame_tolerance_deg,
            "sample {k}: {mm} mm, {deg} deg"
        );
    }
    let urdf = std::fs::read_to_string(b.path().join("robot/1.1.urdf")).unwrap();
    for l in ["r1_rail", "r1_rail_carriage", "r2_camera", "r1_mockup"] {
        assert!(urdf.contains(&format!("\"{l}\"")), "{l}");
    }
    assert!(!urdf.contains("\"r2_rail\""));
}
