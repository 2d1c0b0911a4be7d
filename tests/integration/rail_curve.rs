//! Robot 1's rail as a coordinated axis (docs/method.md §13–14): a mapped piece whose rail
//! follows a curve is planned with the rail blended like a joint, exported with the rail per
//! point (JointTrajectory, joint CSV, INFORM base positions) and judged with robot 1's base
//! where the commanded rail puts it; a piece whose curves are all zeros exports exactly what a
//! piece without curves does, byte for byte.
//!
//! The piece: leg 1.1 of the demo mission mapped at a fixed x with the rail at 0.2 m (feasible
//! there), its `solution.json` or its [`MappedPiece`] then given curves. The mapped joints are
//! those of the standing rail: these tests are about the robot side, which takes the curve as
//! the piece gives it.

use crate::common::run_in;
use raffaello::constraints::{names, Evaluator, Group, GROUP_RANGES};
use raffaello::curves::Curves;
use raffaello::products::{read_piece, MappedPiece, TrajectoryRow};
use raffaello::robot::motion::{self, AxisLimits, Part, PartKind, Poly, AXES};
use raffaello::robot::pulses::{self, ControllerCalibration};
use raffaello::robot::ros::{self, RosFlavour};
use raffaello::robot::{inform, rehearse, urdf};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The rail at 0.2 m and an invented (non-placeholder) controller calibration.
const FACILITY: &str = "[rail]\nposition = 0.2\n\n[controller]\nsource = \"test: invented values\"\n\
r1_pulses_per_degree = [1435.0, 1435.0, 1300.0, 800.0, 800.0, 500.0]\n\
r2_pulses_per_degree = [1436.0, 1434.0, 1301.0, 801.0, 799.0, 501.0]\n\
r1_zero_pulses = [5, 0, 0, 0, 0, -3]\nrail_pulses_per_mm = 200.0\nrail_zero_pulses = 11\n\
camera_output = 7\nready_input = 3\n";

/// Map leg 1.1 of the demo mission at a fixed x into `root/<name>`; returns the piece's folder.
fn mapped(root: &Path, name: &str) -> PathBuf {
    if !root.join("m.csv").is_file() {
        let o = run_in(root, &["mission", "demo", "--out", "m.csv"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::write(root.join("fac.toml"), FACILITY).unwrap();
    }
    let mut args = crate::common::DEMO_LEG_1_1_AT_X.to_vec();
    args.extend(["--facility", "fac.toml", "--out", name]);
    let o = run_in(root, &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    root.join(name).join("legs/1.1")
}

/// Write `curves` into the piece's `solution.json` (as the mapping writes them).
fn put_curves(piece_dir: &Path, curves: &Curves) {
    let path = piece_dir.join("solution.json");
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    v["curves"] = serde_json::to_value(curves).unwrap();
    std::fs::write(&path, serde_json::to_string_pretty(&v).unwrap()).unwrap();
}

/// The leg's facility duration [s].
fn duration(p: &MappedPiece) -> f64 {
    p.time_from_start(p.len() - 1)
}

/// A rail curve that takes the rail 5–7 cm towards 0 and back (the exact range depends on the
/// curve's basis, [`raffaello::curves`]; every expectation here is read from
/// [`MappedPiece::rail_state`]), moving at both ends of the leg.
fn rail_curve(p: &MappedPiece) -> Curves {
    Curves {
        duration: duration(p),
        rail: RAIL.to_vec(),
        ..Curves::default()
    }
}

/// The rail curve's coefficients [m].
const RAIL: [f64; 3] = [-0.06, -0.12, 0.02];

fn with_curves(p: &MappedPiece, c: Curves) -> MappedPiece {
    let mut q = p.clone();
    q.curves = Some(c);
    q
}

fn calibration(p: &MappedPiece) -> ControllerCalibration {
    let (c, placeholder) = pulses::check(p.facility.controller.as_ref(), false).unwrap();
    assert!(placeholder.is_none());
    c
}

fn spread(v: impl Iterator<Item = f64>) -> f64 {
    let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    hi - lo
}

/// (a) The planned run's rail at every mapped sample is the curve's position, speed and
/// acceleration there; (b) the blends take it from and back to rest within the rail's limits
/// and the travel, and the run starts and ends with the rail at park (the piece's position).
#[test]
fn the_planned_rail_is_the_curve_and_its_blends_keep_the_rail_limits() {
    let dir = tempfile::tempdir().unwrap();
    let base = read_piece(&mapped(dir.path(), "map")).unwrap();
    let p = with_curves(&base, rail_curve(&base));
    assert!(p.rail_moves());
    let run = motion::plan_run(&p, 5).unwrap();
    let n = p.len();
    let mut seen = 0;
    for pt in &run.points {
        if let Some(k) = pt.sample {
            let [x, v, a] = p.rail_state(k);
            assert_eq!((pt.pos[0], pt.vel[0], pt.acc[0]), (x, v, a), "sample {k}");
            seen += 1;
        }
    }
    assert_eq!(seen, n);
    // The rail really moves in the mapped span, and moves at its first and last sample.
    let mapped_rail = run.points.iter().filter(|pt| pt.sample.is_some()).map(|pt| pt.pos[0]);
    assert!(spread(mapped_rail) > 0.04);
    let (v0, v1) = (p.rail_state(0)[1], p.rail_state(n - 1)[1]);
    assert!(v0.abs() > 1e-4 && v1.abs() > 1e-4, "{v0} {v1}");

    // (b) The blends and the moves to and from park, per part, exactly (Poly::peaks).
    let lim = AxisLimits::of(&p.facility.motion, &p.facility.arm_preset().spec);
    let travel = p.facility.rail.travel;
    for part in run.parts.iter().filter(|pt| pt.kind != PartKind::Mapped) {
        for seg in &part.segments {
            let rail = &seg.polys[0];
            let [v, a, j] = rail.peaks();
            assert!(v <= lim.speed[0], "{:?}: rail speed {v}", part.kind);
            assert!(a <= lim.acc[0], "{:?}: rail acceleration {a}", part.kind);
            assert!(j <= lim.jerk[0], "{:?}: rail jerk {j}", part.kind);
            let [lo, hi] = motion::position_range(rail);
            assert!(lo >= 0.0 && hi <= travel, "{:?}: rail over [{lo}, {hi}]", part.kind);
        }
    }
    // The lead-in starts the rail at rest away from the curve's start and meets its state; the
    // lead-out leaves the curve's last state and stops.
    let li = &run.part(PartKind::LeadIn).segments[0].polys[0];
    let [x0, s0, a0, _] = li.eval(0.0);
    assert!(s0 == 0.0 && a0 == 0.0);
    let want = p.rail_state(0);
    assert!(
        (x0 - want[0]).abs() > 1e-4,
        "the lead-in moves the rail ({x0} vs {})",
        want[0]
    );
    let [x, v, a, _] = li.eval(li.dur);
    assert!((x - want[0]).abs() < 1e-12 && (v - want[1]).abs() < 1e-12 && (a - want[2]).abs() < 1e-12);
    let lo = &run.part(PartKind::LeadOut).segments[0].polys[0];
    let want = p.rail_state(n - 1);
    let e = lo.eval(0.0);
    assert!((e[0] - want[0]).abs() < 1e-12 && (e[1] - want[1]).abs() < 1e-12);
    let e = lo.eval(lo.dur);
    assert!(e[1].abs() < 1e-12 && e[2].abs() < 1e-12);
    // Park at both ends of the run: the piece's rail position, at rest.
    for pt in [run.points.first().unwrap(), run.points.last().unwrap()] {
        assert_eq!((pt.pos[0], pt.vel[0], pt.acc[0]), (p.rail, 0.0, 0.0));
    }
    // Every exported point of the added parts within the rail's speed limit.
    for pt in run.points.iter().filter(|pt| pt.part != PartKind::Mapped) {
        assert!(pt.vel[0].abs() <= lim.speed[0] && pt.acc[0].abs() <= lim.acc[0]);
    }
}

/// A rail curve that leaves the travel, or one faster than the rail may go, is refused with the
/// rail named.
#[test]
fn a_rail_curve_outside_the_travel_or_its_speed_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let base = read_piece(&mapped(dir.path(), "map")).unwrap();
    let t = duration(&base);
    // 0.2 m - 0.5 * 1 m: 0.3 m below the rail's end.
    let p = with_curves(
        &base,
        Curves {
            duration: t,
            rail: vec![-1.0],
            ..Curves::default()
        },
    );
    let e = motion::plan_run(&p, 5).unwrap_err().to_string();
    assert!(e.contains("rail") && e.contains("travel"), "{e}");
    // Within the travel but faster than a rail limited to 1 mm/s (the curve moves at up to
    // about 2 mm/s).
    let mut f = base.clone();
    f.facility.motion.rail_max_speed = 0.001;
    let p = with_curves(&f, rail_curve(&f));
    let e = motion::plan_run(&p, 5).unwrap_err().to_string();
    assert!(e.contains("rail") && e.contains("speed"), "{e}");
}

/// (c) The exported JointTrajectory (coordinated and robot 1's) and the joint CSV carry the
/// rail of the plan: the curve at the mapped samples, varying; the messages follow the
/// definition.
#[test]
fn the_exported_joint_trajectory_carries_the_rail_curve() {
    let dir = tempfile::tempdir().unwrap();
    let base = read_piece(&mapped(dir.path(), "map")).unwrap();
    let p = with_curves(&base, rail_curve(&base));
    let run = motion::plan_run(&p, 5).unwrap();
    let out = dir.path().join("out");
    let files = ros::write_run(&p, &run, &out, "1.1", RosFlavour::Ros2, None).unwrap();
    assert!(files.contains(&"1.1.yaml".to_string()) && files.contains(&"1.1_r1.yaml".to_string()));
    for file in ["1.1.yaml", "1.1_r1.yaml"] {
        let text = std::fs::read_to_string(out.join(file)).unwrap();
        assert!(text.contains("r1_rail follows the leg's rail curve"), "{file}");
        let goals = ros::msg::parse_goals(&text).unwrap();
        assert_eq!(goals.len(), run.goals.len());
        let mut mapped = Vec::new();
        for (m, g) in goals.iter().zip(&run.goals) {
            ros::msg::check(m).unwrap();
            assert_eq!(m.joint_names[0], "r1_rail");
            assert_eq!(m.points.len(), g.points.len());
            for (mp, pt) in m.points.iter().zip(&g.points) {
                assert_eq!(mp.positions[0], pt.pos[0]);
                assert_eq!(mp.velocities[0], pt.vel[0]);
                assert_eq!(mp.accelerations[0], pt.acc[0]);
                if let Some(k) = pt.sample {
                    let [x, v, a] = p.rail_state(k);
                    assert_eq!((mp.positions[0], mp.velocities[0], mp.accelerations[0]), (x, v, a));
                    mapped.push(x);
                }
            }
        }
        assert_eq!(mapped.len(), run.knots.knots);
        let mut distinct = mapped.clone();
        distinct.sort_by(f64::total_cmp);
        distinct.dedup();
        assert!(
            distinct.len() > mapped.len() / 2,
            "{file}: {} distinct rail positions",
            distinct.len()
        );
        assert!(spread(mapped.into_iter()) > 0.04);
    }
    // The joint CSV: the same rail positions and speeds at the mapped samples.
    let mut rd = csv::Reader::from_path(out.join("1.1_joints.csv")).unwrap();
    let h = rd.headers().unwrap().clone();
    let col = |name: &str| h.iter().position(|x| x == name).unwrap();
    let (cs, cr, cv) = (col("sample"), col("r1_rail"), col("r1_rail.velocity"));
    let mut rows = 0;
    for rec in rd.records() {
        let rec = rec.unwrap();
        if let Ok(k) = rec[cs].parse::<usize>() {
            let [x, v, _] = p.rail_state(k);
            assert_eq!(rec[cr].parse::<f64>().unwrap(), x);
            assert_eq!(rec[cv].parse::<f64>().unwrap(), v);
            rows += 1;
        }
    }
    assert_eq!(rows, run.knots.knots);
}

/// (d) The INFORM job's base positions are the rail's pulses at every sample, and robot 1's
/// VJ pays for the rail's move per segment.
#[test]
fn the_inform_job_moves_the_base_axis_with_the_rail() {
    let dir = tempfile::tempdir().unwrap();
    let base = read_piece(&mapped(dir.path(), "map")).unwrap();
    let p = with_curves(&base, rail_curve(&base));
    let cal = calibration(&p);
    let (text, rep) = inform::coordinated_job(&p, &cal, 5, None).unwrap();
    let text = text.expect("the job is written");
    // Its frames are taken at their labels' poses, the base where the rail curve puts it.
    assert!(
        rep.worst_relative_mm <= rep.frame_tolerance_mm && rep.worst_relative_deg <= rep.frame_tolerance_deg,
        "{rep:?}"
    );
    let bc: BTreeMap<usize, i64> = text
        .lines()
        .filter_map(|l| l.strip_prefix("BC"))
        .map(|l| {
            let (k, v) = l.split_once('=').unwrap();
            (k.parse().unwrap(), v.parse().unwrap())
        })
        .collect();
    assert_eq!(bc.len(), p.len());
    for (k, v) in &bc {
        assert_eq!(*v, cal.rail_pulses(p.rail_state(*k)[0]), "BC{k:05}");
    }
    let mut distinct: Vec<i64> = bc.values().copied().collect();
    distinct.sort();
    distinct.dedup();
    assert!(
        distinct.len() > p.len() / 2,
        "{} distinct base positions",
        distinct.len()
    );
    assert!(text.contains("(CURVE)") && !text.contains("(CONSTANT)"));
    // With a slow rail the rail sets robot 1's VJ: the job with the curve needs more of it than
    // the job with the rail standing, at least the rail's own share of the fastest segment.
    let mut slow = cal.clone();
    slow.rail_max_speed = 0.01;
    let (_, moving) = inform::coordinated_job(&p, &slow, 5, None).unwrap();
    let (_, standing) = inform::coordinated_job(&base, &slow, 5, None).unwrap();
    let need = (0..p.len() - 1)
        .map(|k| {
            let dr = p.rail_state(k + 1)[0] - p.rail_state(k)[0];
            100.0 * dr.abs() / (slow.rail_max_speed * (p.t_facility[k + 1] - p.t_facility[k]))
        })
        .fold(0.0, f64::max);
    assert!(need > 1.0, "{need}");
    assert!(
        moving.max_vj[0] > standing.max_vj[0],
        "{:?} vs {:?}",
        moving.max_vj,
        standing.max_vj
    );
    assert!(moving.max_vj[0] >= 0.9 * need, "{} vs {need}", moving.max_vj[0]);
    assert!(moving.max_drift_s < 0.05, "{}", moving.max_drift_s);
}

/// Every file a piece's export writes, by name.
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect()
}

/// (e) Curves of zeros (rail, distance) are the standing rail and the constant distance: the
/// plan, every exported file (JointTrajectory, per-robot messages, CSV, run and rehearsal
/// reports, figure, INFORM job, setup steps, summary), the URDF and the view's data are the
/// same bytes as for the piece without curves.
#[test]
fn curves_of_zeros_export_exactly_what_a_piece_without_curves_does() {
    let dir = tempfile::tempdir().unwrap();
    let plain_dir = mapped(dir.path(), "plain");
    let zero_dir = mapped(dir.path(), "zero");
    let plain = read_piece(&plain_dir).unwrap();
    let zeros = Curves {
        duration: duration(&plain),
        rail: vec![0.0, 0.0],
        distance: vec![0.0],
        ..Curves::default()
    };
    put_curves(&zero_dir, &zeros);
    let zero = read_piece(&zero_dir).unwrap();
    assert_eq!(zero.curves.as_ref(), Some(&zeros), "the curves are read back");
    // Zero coefficients do not move anything.
    assert!(!zero.rail_moves() && !zero.distance_moves());
    assert!(!zero.rail_moves() && !zero.distance_moves());
    assert!(plain.curves.is_none());

    let (a, b) = (
        motion::plan_run(&plain, 5).unwrap(),
        motion::plan_run(&zero, 5).unwrap(),
    );
    assert_eq!(a.points, b.points);
    assert_eq!(a.triggers, b.triggers);
    assert!(a.triggers.iter().all(|t| t.exposure.is_none()));
    let cal = calibration(&plain);
    assert_eq!(
        inform::coordinated_job(&plain, &cal, 5, None).unwrap().0,
        inform::coordinated_job(&zero, &cal, 5, None).unwrap().0
    );
    assert_eq!(urdf::piece_urdf(&plain), urdf::piece_urdf(&zero));
    assert_eq!(
        raffaello::view::replay_data(&plain, &[]).unwrap().0,
        raffaello::view::replay_data(&zero, &[]).unwrap().0
    );
    // The whole export, through the command.
    for (map, out) in [("plain", "robot_plain"), ("zero", "robot_zero")] {
        let o = run_in(
            dir.path(),
            &["robot", map, "--out", out, "--every", "5", "--export-violating"],
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let (fa, fb) = (
        files(&dir.path().join("robot_plain")),
        files(&dir.path().join("robot_zero")),
    );
    assert_eq!(fa.keys().collect::<Vec<_>>(), fb.keys().collect::<Vec<_>>());
    assert!(fa.contains_key("1.1.JBI") && fa.contains_key("1.1_run.json") && fa.contains_key("1.1_rehearsal.png"));
    for (name, bytes) in &fa {
        assert!(bytes == &fb[name], "{name} differs");
    }
    let run_json = String::from_utf8(fa["1.1_run.json"].clone()).unwrap();
    // No frame carries an exposure factor (the job's report names its `exposure_s` window).
    assert!(!run_json.contains("\"exposure\""));
}

/// The trigger schedule (`<stem>_run.json`) gives every frame its exposure factor when the lamp
/// distance follows a curve (read back from `solution.json`), and the INFORM job states their
/// range; the rail curve reaches the JointTrajectory through the whole command too.
#[test]
fn the_trigger_schedule_carries_the_exposure_of_a_distance_curve() {
    let dir = tempfile::tempdir().unwrap();
    let piece_dir = mapped(dir.path(), "map");
    let plain = read_piece(&piece_dir).unwrap();
    let curves = Curves {
        duration: duration(&plain),
        distance: vec![0.04, 0.02],
        rail: RAIL.to_vec(),
        ..Curves::default()
    };
    put_curves(&piece_dir, &curves);
    let p = read_piece(&piece_dir).unwrap();
    assert_eq!(p.curves.as_ref(), Some(&curves));
    let o = run_in(
        dir.path(),
        &["robot", "map", "--out", "robot", "--every", "5", "--export-violating"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = dir.path().join("robot");
    let run: serde_json::Value = serde_json::from_slice(&std::fs::read(r.join("1.1_run.json")).unwrap()).unwrap();
    let triggers = run["triggers"].as_array().unwrap();
    assert_eq!(triggers.len(), p.len().div_ceil(5));
    let mut factors = Vec::new();
    for t in triggers {
        let k = t["sample"].as_u64().unwrap() as usize;
        let e = t["exposure"].as_f64().unwrap();
        assert_eq!(e, p.exposure(k), "frame at sample {k}");
        let d_ref = p.facility.distance_of(p.x.unwrap()[2]);
        assert!((e - (p.distance(k).unwrap() / d_ref).powi(2)).abs() < 1e-15);
        factors.push(e);
    }
    assert_eq!(factors[0], 1.0, "the curve starts at the reference distance");
    assert!(spread(factors.iter().copied()) > 0.01, "{factors:?}");
    let job = std::fs::read_to_string(r.join("1.1.JBI")).unwrap();
    assert!(job.contains("'EXPOSURE 1.000-"), "the job states the range");
    assert!(job.contains("(CURVE)"));
    // The coordinated message as written carries the rail curve at the mapped samples.
    // (--export-violating: the run's files are in the folder itself whatever its verdict.)
    let goals = ros::msg::parse_goals(&std::fs::read_to_string(r.join("1.1.yaml")).unwrap()).unwrap();
    let planned = motion::plan_run(&p, 5).unwrap();
    let mut seen = 0;
    for (m, g) in goals.iter().zip(&planned.goals) {
        for (mp, pt) in m.points.iter().zip(&g.points) {
            if let Some(k) = pt.sample {
                assert_eq!(mp.positions[0], p.rail_state(k)[0]);
                seen += 1;
            }
        }
    }
    assert_eq!(seen, planned.knots.knots);
    // The rehearsal reports the rail's travel and speed.
    let reh: serde_json::Value = serde_json::from_slice(&std::fs::read(r.join("1.1_rehearsal.json")).unwrap()).unwrap();
    let rail = &reh["rail"];
    assert!(rail["min_m"].as_f64().unwrap() < p.rail - 0.04 && rail["max_m"].as_f64().unwrap() >= p.rail);
    assert!(rail["speed_ratio"].as_f64().unwrap() < 1.0);
}

/// (f) The verdict places robot 1's base at the commanded rail: the rows with the rail at `x`
/// are those of the facility whose rail stands at `x`; robot 1's capsule rows change with it,
/// robot 2's do not; and the check of a part that moves the rail follows it step by step.
#[test]
fn the_verdict_moves_robot_1_with_the_commanded_rail() {
    let dir = tempfile::tempdir().unwrap();
    let p = read_piece(&mapped(dir.path(), "map")).unwrap();
    let ev = Evaluator::new(&p.facility, p.scale, p.hemisphere);
    let at_rail = |x: f64| {
        let mut f = p.facility.clone();
        f.rail.position = x;
        Evaluator::new(&f, p.scale, p.hemisphere)
    };
    let q = [p.q[0][0], p.q[1][0]];
    let qd = [p.dq[0][0], p.dq[1][0]];
    let x = p.rail + 0.3;
    let (moved, phase_moved) = motion::rows_on_rail(&ev, x, 0.02, &q, &qd, None);
    let (fixed, phase_fixed) = motion::rows_at(&ev, &q, &qd, None);
    let (there, phase_there) = motion::rows_at(&at_rail(x), &q, &qd, None);
    for (i, (a, b)) in moved.iter().zip(&there).enumerate() {
        assert!(
            (a - b).abs() < 1e-12,
            "{}: {a} vs {b}",
            names(raffaello::roles::Roles::BUILT_IN)[i]
        );
    }
    assert!((phase_moved - phase_there).abs() < 1e-12 && (phase_moved - phase_fixed).abs() > 1e-4);
    let n = names(raffaello::roles::Roles::BUILT_IN);
    let groups = [Group::RobotRobot, Group::RobotCage, Group::RobotLamp].map(|g| GROUP_RANGES[g.index()]);
    let mut changed = 0;
    for (a, b) in groups {
        for i in a..b {
            if n[i].contains("robot1") {
                changed += usize::from((moved[i] - fixed[i]).abs() > 1e-6);
            } else {
                assert_eq!(moved[i], fixed[i], "{}", n[i]);
            }
        }
    }
    assert!(changed >= 20, "{changed} of robot 1's capsule rows moved with the rail");
    // Robot-2-only rows and every joint row are the same wherever the rail is.
    for (i, name) in n.iter().enumerate() {
        if name.starts_with("robot2.") || (name.starts_with("cage.") && name.contains("robot2")) {
            assert_eq!(moved[i], fixed[i], "{name}");
        }
    }

    // A part that moves the rail to 0 with the joints standing (robot 1 0.2 m towards robot 2
    // along the rail axis -x): its verdict is, step by step, that of the facility with the rail
    // where the part has it, and not that of the rail standing.
    let dur = 10.0;
    let polys: [Poly; AXES] = std::array::from_fn(|i| match i {
        0 => Poly::rest_to_rest(p.rail, 0.0, dur),
        i if i < 7 => Poly::rest_to_rest(q[0][i - 1], q[0][i - 1], dur),
        i => Poly::rest_to_rest(q[1][i - 7], q[1][i - 7], dur),
    });
    let part = Part {
        kind: PartKind::Approach,
        t0_ns: 0,
        t1_ns: motion::ns(dur),
        segments: vec![motion::Segment { t0_ns: 0, polys }],
    };
    let step = 0.5;
    let check = motion::check_part(&ev, &part, step);
    let mut standing = part.clone();
    standing.segments[0].polys[0] = Poly::rest_to_rest(p.rail, p.rail, dur);
    let check_standing = motion::check_part(&ev, &standing, step);
    let mut worst = BTreeMap::new();
    for k in 0..=20 {
        let s = k as f64 * step;
        let (g, _) = motion::rows_at(&at_rail(polys[0].eval(s)[0]), &q, &[[0.0; 6]; 2], None);
        for (gi, (a, b)) in GROUP_RANGES.iter().enumerate() {
            let v = g[*a..*b].iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let w = worst.entry(gi).or_insert(f64::NEG_INFINITY);
            *w = f64::max(*w, v);
        }
    }
    assert_eq!(check.groups.len(), 6, "every group but the no-shadow row");
    for g in &check.groups {
        let gi = raffaello::constraints::GROUP_NAMES
            .iter()
            .position(|x| *x == g.group)
            .unwrap();
        assert!(
            (g.value - worst[&gi]).abs() < 1e-9,
            "{}: {} vs {}",
            g.group,
            g.value,
            worst[&gi]
        );
    }
    // Robot 1 closer to robot 2: the robot-robot rows are worse at the part's end than with the
    // rail standing (where they are the same at every step).
    let rr = |c: &motion::SpanCheck| c.groups.iter().find(|g| g.group == "robot_robot").unwrap().clone();
    let (moving_rr, standing_rr) = (rr(&check), rr(&check_standing));
    assert!(
        moving_rr.value > standing_rr.value + 0.05,
        "{moving_rr:?} vs {standing_rr:?}"
    );
    assert!((moving_rr.t - dur).abs() < 1e-9 && standing_rr.t == 0.0);
}

/// The URDF replay of a sample (its joint values with the rail there) puts robot 1's tool where
/// the verdict's shifted base does; the view's data carry the rail per sample; the rehearsal's
/// trigger poses are the labels with the rail at each frame.
#[test]
fn urdf_view_and_rehearsal_replay_the_rail_per_sample() {
    let dir = tempfile::tempdir().unwrap();
    let base = read_piece(&mapped(dir.path(), "map")).unwrap();
    let p = with_curves(&base, rail_curve(&base));
    let ev = Evaluator::new(&p.facility, p.scale, p.hemisphere);
    let cell = urdf::piece_cell(&p);
    let arm = raffaello::kinematics::Arm::gp12();
    for k in [0, p.len() / 3, p.len() / 2, p.len() - 1] {
        let vals: BTreeMap<&str, f64> = urdf::sample_joint_values(&p, k).into_iter().collect();
        assert_eq!(vals.len(), 13);
        assert_eq!(vals[urdf::RAIL_JOINT], p.rail_state(k)[0]);
        let poses = cell.link_poses(&|n: &str| vals.get(n).copied().unwrap_or(0.0));
        let tool = poses.iter().find(|(n, _)| n == "r1_tool0").unwrap().1;
        let want = motion::base_on_rail(&ev, p.rail_state(k)[0]).compose(&arm.fk(&p.q[0][k]));
        assert!(
            (tool.p - want.p).norm() < 1e-12 && (tool.r - want.r).norm() < 1e-12,
            "sample {k}"
        );
    }
    assert!(urdf::piece_urdf(&p).contains("follows the leg's rail curve"));

    let (data, _) = raffaello::view::replay_data(&p, &[]).unwrap();
    let rs: Vec<f64> = data["rail_samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(rs, (0..p.len()).map(|k| p.rail_state(k)[0]).collect::<Vec<_>>());
    assert_eq!(data["rail"].as_f64(), Some(p.rail));
    let steps = data["run"]["steps"].as_array().unwrap();
    let lead_in: Vec<f64> = steps
        .iter()
        .filter(|s| s["part"] == "lead_in")
        .map(|s| s["rail"].as_f64().unwrap())
        .collect();
    assert!(spread(lead_in.into_iter()) > 1e-4, "the lead-in steps move the rail");
    let (plain, _) = raffaello::view::replay_data(&base, &[]).unwrap();
    assert!(plain.get("rail_samples").is_none());

    // Rehearsal: the replayed FK at each trigger is the label (FK of the mapped joints with the
    // rail at that sample), within the knot tolerance (frames may lie between knots).
    let run = motion::plan_run(&p, 5).unwrap();
    let text = ros::run_yaml(&run, &(0..AXES).collect::<Vec<_>>(), RosFlavour::Ros2, &[]).unwrap();
    let m = ros::msg::parse_goals(&text).unwrap();
    let rows = TrajectoryRow::read_all(&p.dir.join("trajectory.csv")).unwrap();
    let (r, trace) = rehearse::rehearse(&p, &rows, &run, &m).unwrap();
    let m = &p.facility.motion;
    let t = &r.trigger_vs_labels;
    assert!(
        t.camera_m <= m.knot_tolerance_m && t.mockup_m <= m.knot_tolerance_m,
        "{t:?}"
    );
    assert!(
        t.camera_rad.max(t.mockup_rad) <= m.knot_tolerance_deg.to_radians() * 1.0001,
        "{t:?}"
    );
    // The mapped poses were mapped for the standing rail: the camera is off them by the rail's
    // offset at the frames, which the rehearsal reports.
    let offset = (0..p.len())
        .step_by(5)
        .map(|k| (p.rail_state(k)[0] - p.rail).abs())
        .fold(0.0, f64::max);
    assert!(offset > 0.04);
    assert!(
        (r.trigger_vs_mapped.camera_m - offset).abs() < 1e-6,
        "{:?} vs {offset}",
        r.trigger_vs_mapped
    );
    let rail = r.rail.as_ref().unwrap();
    assert!(rail.min_m < p.rail - 0.04 && rail.max_m >= p.rail && rail.speed_ratio > 0.0);
    assert_eq!(trace.rail_speed_ratio.len(), trace.t.len());
    // Without the curve: no rail report, no rail trace.
    let run0 = motion::plan_run(&base, 5).unwrap();
    let text0 = ros::run_yaml(&run0, &(0..AXES).collect::<Vec<_>>(), RosFlavour::Ros2, &[]).unwrap();
    let m0 = ros::msg::parse_goals(&text0).unwrap();
    let (r0, trace0) = rehearse::rehearse(&base, &rows, &run0, &m0).unwrap();
    assert!(r0.rail.is_none() && trace0.rail_speed_ratio.is_empty());
}

/// (g) A rail along any horizontal axis moves the robot it carries along that axis: with the
/// rail commanded at `x` the 161 rows are those of the facility whose rail robot stands at
/// `position + x * axis` with the rail at 0, and so are the camera and the target; the rail
/// robot's capsule rows move with it, the other robot's stay (random axes in the floor plane,
/// rail positions and joints; the rail under robot 1, then under robot 2).
#[test]
fn a_rail_along_any_horizontal_axis_moves_its_robot_along_it() {
    use nalgebra::Vector3;
    use raffaello::facility::Facility;
    use raffaello::kinematics::GP12;
    use raffaello::roles::{Hemisphere, Robot};
    let mut rng = raffaello::rng::XorShift64::new(41);
    let (scale, hemi) = (1.0 / 2000.0, Hemisphere::North);
    let roles = raffaello::roles::Roles::BUILT_IN;
    let n = names(roles);
    for on in Robot::BOTH {
        let (mut worst, mut worst_pose) = (0.0f64, 0.0f64);
        let (mine, theirs) = (roles.name(on), roles.name(on.other()));
        for case in 0..40 {
            let th = rng.uniform(-std::f64::consts::PI, std::f64::consts::PI);
            let mut fac = Facility::default();
            fac.rail.axis = [th.cos(), th.sin(), 0.0];
            fac.rail.travel = 0.8;
            fac.rail.robot = roles.number(on);
            fac.validate(Path::new("case.toml"))
                .unwrap_or_else(|e| panic!("{mine}, case {case}: {e}"));
            assert_eq!(fac.rail_robot(), on);
            let x = rng.uniform(0.0, fac.rail.travel);
            let mut there = fac.clone();
            let a = Vector3::from(fac.rail.axis);
            let base = match on {
                Robot::Camera => &mut there.robot1,
                Robot::Mockup => &mut there.robot2,
            };
            base.position = (Vector3::from(base.position) + a * x).into();
            there.rail.position = 0.0;
            let (ev, ev_there) = (Evaluator::new(&fac, scale, hemi), Evaluator::new(&there, scale, hemi));
            let q: [[f64; 6]; 2] = std::array::from_fn(|_| {
                std::array::from_fn(|j| rng.uniform(GP12.joints[j].lower, GP12.joints[j].upper))
            });
            let still = [[0.0; 6]; 2];
            let (on_rail, phase_on) = motion::rows_on_rail(&ev, x, 0.0, &q, &still, None);
            let (standing, phase_there) = motion::rows_at(&ev_there, &q, &still, None);
            let (at_zero, _) = motion::rows_at(&ev, &q, &still, None);
            for (i, (a, b)) in on_rail.iter().zip(&standing).enumerate() {
                let d = (a - b).abs();
                assert!(
                    d < 1e-12,
                    "{mine}, case {case} ({th:.3} rad, rail at {x:.3} m): {}: {a} vs {b}",
                    n[i]
                );
                worst = worst.max(d);
            }
            assert!((phase_on - phase_there).abs() < 1e-12);
            let (cam, tgt) = motion::payload_on_rail(&ev, x, &q);
            let (cam2, tgt2) = raffaello::mapping::payload_poses(&there, scale, hemi, &q[0], &q[1]);
            worst_pose = worst_pose
                .max((cam.p - cam2.p).norm())
                .max((cam.r - cam2.r).norm())
                .max((tgt.p - tgt2.p).norm())
                .max((tgt.r - tgt2.r).norm());
            // The robot off the rail: its own rows (joints, reach, its links against the cage)
            // do not move; the rail robot's capsules do.
            let moved = |who: &str, pair: bool| {
                n.iter()
                    .zip(on_rail.iter().zip(&at_zero))
                    .filter(|(name, (a, b))| {
                        name.contains(who) && (pair || !name.contains("robots.")) && (*a - *b).abs() > 1e-6
                    })
                    .count()
            };
            if x > 0.05 {
                let m = moved(&mine, true);
                assert!(
                    m >= 10,
                    "{mine}, case {case}: {m} of its rows moved with the rail at {x:.3} m"
                );
            }
            // The other robot's own rows (not the pairs with the rail robot, not its payload
            // against the rail robot's links): unchanged bit for bit apart from the shared rows.
            let own: Vec<usize> = (0..n.len())
                .filter(|&i| n[i].contains(&theirs) && !n[i].contains(&mine) && !n[i].contains("robots."))
                .collect();
            assert!(!own.is_empty());
            for i in own {
                assert_eq!(on_rail[i], at_zero[i], "{mine}, case {case}: {} moved", n[i]);
            }
        }
        assert!(worst_pose < 1e-12, "{mine}: camera or target {worst_pose:e} m apart");
        println!(
            "rail under {mine} along random horizontal axes: worst row difference {worst:e}, pose {worst_pose:e} m"
        );
    }
}
