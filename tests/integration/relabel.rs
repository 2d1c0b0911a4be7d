//! `relabel`: joint states recorded at the triggers against the planned labels, with a synthetic
//! recording built from the planned joints plus a known perturbation.

use crate::common::run_in;
use raffaello::products::TrajectoryRow;
use raffaello::relabel::joint_columns;
use std::path::Path;

fn ok(o: &std::process::Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Leg 1.1 of the demo mission mapped at the reference map's x into `root/map`.
fn mapped(root: &Path) -> Vec<TrajectoryRow> {
    ok(&run_in(root, &["mission", "demo", "--out", "m.csv"]));
    ok(&run_in(
        root,
        &[
            "map-at",
            "m.csv",
            "--leg",
            "1.1",
            "--x",
            "2.583376828335062",
            "0.0014513426391123442",
            "0.2",
            "--scale",
            "1/2000",
            "--out",
            "map",
        ],
    ));
    TrajectoryRow::read_all(&root.join("map/legs/1.1/trajectory.csv")).unwrap()
}

/// A recording of every `every`-th sample: the planned joints, the rail moved by `d_rail` [m] and
/// robot 2's joint 6 turned by `d_q26` [rad]; columns in the order `cols` (names of
/// [`joint_columns`], optionally suffixed), plus velocity columns.
fn recording(rows: &[TrajectoryRow], every: usize, d_rail: f64, d_q26: f64) -> String {
    use raffaello::roles::{Robot, Roles};
    recording_for(rows, Roles::BUILT_IN, Robot::Camera, every, d_rail, d_q26)
}

/// [`recording`] of a cell with `roles` and the rail under `rail`: the mockup arm's joint 6
/// turned by `d_q6`; columns under the lab's names, the mockup arm's first.
fn recording_for(
    rows: &[TrajectoryRow],
    roles: raffaello::roles::Roles,
    rail: raffaello::roles::Robot,
    every: usize,
    d_rail: f64,
    d_q6: f64,
) -> String {
    let mut s = String::from("# a synthetic /joint_states export\n");
    let names = joint_columns(&raffaello::kinematics::GP12, roles, rail);
    // The mockup arm first and `.position` suffixes: the order and the suffix are free.
    let order: Vec<usize> = (7..13).chain(0..7).collect();
    let mut head = vec!["time".to_string()];
    head.extend(order.iter().map(|&i| format!("{}.position", names[i])));
    head.push(format!("{}.velocity", names[3]));
    s.push_str(&head.join(","));
    s.push('\n');
    let t0 = rows[0].t_facility;
    for r in rows.iter().step_by(every) {
        let mut v = vec![r.rail + d_rail];
        let [camera, mut mockup] = r.q(roles);
        v.extend(camera);
        mockup[5] += d_q6;
        v.extend(mockup);
        let mut line = vec![format!("{}", r.t_facility - t0)];
        line.extend(order.iter().map(|&i| format!("{}", v[i])));
        line.push("0.1".into());
        s.push_str(&line.join(","));
        s.push('\n');
    }
    s
}

/// With the roles swapped (`examples/facility_roles_r2.toml`: robot 2 carries the camera and the
/// rail), a recording under the lab's names (`r2_rail`, `r2_joint_*` for the camera arm,
/// `r1_joint_*` for the mockup arm) is read by them: the rail 2 mm on moves the camera by 2 mm,
/// robot 1's joint 6 turns the target, and the exact record relabels to zero.
#[test]
fn relabel_reads_the_lab_names_when_robot_2_carries_the_camera() {
    use raffaello::roles::{Robot, Roles};
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    std::fs::write(
        root.join("fac.toml"),
        include_str!("../../examples/facility_roles_r2.toml"),
    )
    .unwrap();
    ok(&run_in(root, &["mission", "demo", "--out", "m.csv"]));
    let mut args = crate::common::DEMO_LEG_1_1_AT_X.to_vec();
    args.extend(["--facility", "fac.toml", "--out", "map"]);
    ok(&run_in(root, &args));
    let rows = TrajectoryRow::read_all(&root.join("map/legs/1.1/trajectory.csv")).unwrap();
    let roles = Roles { camera: 2 };
    let names = joint_columns(&raffaello::kinematics::GP12, roles, Robot::Camera);
    assert_eq!(
        (names[0], names[1], names[7]),
        ("r2_rail", "r2_joint_1_s", "r1_joint_1_s")
    );
    for (file, d_rail, d_q6, out) in [("same.csv", 0.0, 0.0, "r0"), ("rec.csv", 0.002, 0.01, "r1")] {
        std::fs::write(
            root.join(file),
            recording_for(&rows, roles, Robot::Camera, 10, d_rail, d_q6),
        )
        .unwrap();
        ok(&run_in(root, &["relabel", "map", "--joints", file, "--out", out]));
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(root.join(out).join("summary.json")).unwrap()).unwrap();
        let max = |k: &str| s[k]["max"].as_f64().unwrap();
        println!(
            "roles swapped, {file}: camera {:.3e} mm {:.3e} deg, target {:.3e} deg",
            max("camera_mm"),
            max("camera_deg"),
            max("target_deg")
        );
        assert!((max("camera_mm") - 1e3 * d_rail).abs() < 1e-9, "{s}");
        assert!(max("camera_deg") < 1e-9, "{s}");
        assert!((max("target_deg") - d_q6.to_degrees()).abs() < 1e-9, "{s}");
    }
}

#[test]
fn relabel_reports_a_known_perturbation_and_relabels_the_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let rows = mapped(root);
    // The exact record: every difference is zero to rounding.
    std::fs::write(root.join("same.csv"), recording(&rows, 10, 0.0, 0.0)).unwrap();
    ok(&run_in(
        root,
        &["relabel", "map", "--joints", "same.csv", "--out", "r0"],
    ));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("r0/summary.json")).unwrap()).unwrap();
    let n = rows.len().div_ceil(10);
    assert_eq!(s["frames"].as_u64(), Some(n as u64));
    for k in [
        "camera_mm",
        "target_mm",
        "relative_mm",
        "camera_deg",
        "target_deg",
        "relative_deg",
    ] {
        assert!(s[k]["max"].as_f64().unwrap() < 1e-9, "{k}: {}", s[k]);
    }
    // The rail 2 mm on and robot 2's joint 6 turned by 0.01 rad: the camera translates by exactly
    // 2 mm without turning; the target turns by 0.01 rad (0.573 deg); so does the relative pose.
    std::fs::write(root.join("rec.csv"), recording(&rows, 10, 0.002, 0.01)).unwrap();
    ok(&run_in(root, &["dataset", "map", "--out", "ds", "--every", "10"]));
    ok(&run_in(
        root,
        &[
            "relabel",
            "map",
            "--joints",
            "rec.csv",
            "--leg",
            "1.1",
            "--dataset",
            "ds",
            "--out",
            "r1",
        ],
    ));
    let csv = std::fs::read_to_string(root.join("r1/relabel.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let mut count = 0;
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        let v = |name: &str| f[col(name)].parse::<f64>().unwrap();
        assert!((v("camera_mm") - 2.0).abs() < 1e-9, "{l}");
        assert!(v("camera_deg") < 1e-9, "{l}");
        assert!((v("target_deg") - 0.01f64.to_degrees()).abs() < 1e-9, "{l}");
        assert!((v("relative_deg") - 0.01f64.to_degrees()).abs() < 1e-6, "{l}");
        assert!(v("relative_mm") > 1.0, "the relative position moves with the rail: {l}");
        assert_eq!(f[col("relabelled")], "true");
        count += 1;
    }
    assert_eq!(count, n);
    // The relabelled labels beside the originals: recorded joints and rail, another quaternion;
    // the dataset's own label is unchanged.
    let name = "1.1_00010.json";
    let orig: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("ds/labels").join(name)).unwrap()).unwrap();
    let new: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("r1/labels").join(name)).unwrap()).unwrap();
    let j = |v: &serde_json::Value| v["joints_robot2"][5].as_f64().unwrap();
    assert!((j(&new) - j(&orig) - 0.01).abs() < 1e-12);
    assert!((new["rail_position"].as_f64().unwrap() - orig["rail_position"].as_f64().unwrap() - 0.002).abs() < 1e-12);
    assert_ne!(new["q_vbs2tango_true"], orig["q_vbs2tango_true"]);
    assert_eq!(new["filename"], orig["filename"]);
    assert_eq!(orig["joints_robot2"][5].as_f64().unwrap(), rows[10].q_lab()[1][5]);
    // A second run into the same folder is refused (no silent overwrite).
    let o = run_in(
        root,
        &[
            "relabel",
            "map",
            "--joints",
            "rec.csv",
            "--dataset",
            "ds",
            "--out",
            "r1",
        ],
    );
    assert!(!o.status.success());
}

#[test]
fn relabel_refuses_bad_recordings_naming_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let rows = mapped(root);
    let good = recording(&rows, 50, 0.0, 0.0);
    let cases: Vec<(String, &str)> = vec![
        (
            good.replacen("r2_joint_3_u.position", "r2_joint_3_u.torque", 1),
            "rec.csv:2: field `r2_joint_3_u.torque`",
        ),
        (good.replacen(",r1_rail.position", "", 1), "rec.csv:2: field `r1_rail`"),
        (good.replacen("time,", "stamp,", 1), "rec.csv:2: field `stamp`"),
        (
            {
                let mut l: Vec<String> = good.lines().map(String::from).collect();
                let mut f: Vec<String> = l[2].split(',').map(String::from).collect();
                f[1] = "abc".into();
                l[2] = f.join(",");
                l.join("\n")
            },
            "rec.csv:3: field `r2_joint_1_s.position`",
        ),
        (
            {
                let mut l: Vec<String> = good.lines().map(String::from).collect();
                let mut f: Vec<String> = l[3].split(',').map(String::from).collect();
                f[0] = format!(
                    "{}",
                    f[0].parse::<f64>().unwrap() + 0.37 * (rows[1].t_facility - rows[0].t_facility)
                );
                l[3] = f.join(",");
                l.join("\n")
            },
            "rec.csv:4: field `time`",
        ),
        (
            {
                let mut l: Vec<String> = good.lines().map(String::from).collect();
                let dup = l[2].clone();
                l.push(dup);
                l.join("\n")
            },
            "field `time`: sample 0 was already recorded on line 3",
        ),
    ];
    for (text, want) in cases {
        std::fs::write(root.join("rec.csv"), &text).unwrap();
        let o = run_in(
            root,
            &["relabel", "map", "--joints", "rec.csv", "--out", "r", "--force"],
        );
        assert!(!o.status.success(), "accepted:\n{text}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains(want), "want `{want}` in: {e}");
    }
}
