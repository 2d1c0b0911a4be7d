//! One function per command: each takes its typed arguments ([`super::typed`]), calls the
//! library ([`raffaello::app`] and the exporters), writes through an output set (transactional:
//! a failed run leaves no half folder) and prints the command's data on stdout and a closing
//! hint on stderr. No math and no parsing here.

use super::typed::{self, Args, Command, Kin, Table};
use anyhow::{Context, Result};
use raffaello::app;
use raffaello::io::OutputSet;
use std::path::Path;

/// The commented default facility, also shipped as `examples/facility.toml`.
const COMMENTED_FACILITY: &str = include_str!("../../examples/facility.toml");

/// Run `f` on the staging folder of the output set `out`, then commit it (transactional
/// output, [`raffaello::io::OutputSet`]); text the command returns names the final folder.
fn in_output_set<T>(out: &Path, force: bool, f: impl FnOnce(&Path) -> Result<T>) -> Result<(T, OutputSet)> {
    let set = OutputSet::begin(out, force)?;
    let v = f(set.path())?;
    Ok((v, set))
}

/// Closing summary on stderr (stdout stays the command's data).
fn next_steps(text: &str) {
    eprintln!("done: {text}");
}

fn print_json(v: &serde_json::Value) {
    println!("{}", serde_json::to_string_pretty(v).expect("json"));
}

/// Run one parsed command.
pub fn run(args: Args) -> Result<()> {
    let force = args.force;
    let json = args.json;
    match args.command {
        Command::Demo { out, backend } => demo(&out, backend, force),
        Command::Kin(k) => {
            match k {
                Kin::Fk(q) => print_json(&app::kin_fk(q)),
                Kin::Ik(pose) => print_json(&app::kin_ik(pose)?),
                Kin::Jac(q) => print_json(&app::kin_jac(q)),
            }
            Ok(())
        }
        Command::MissionDemo { out, body } => {
            let (n, e) = app::mission_demo(&out, body)?;
            println!("wrote {} ({n} samples, {e} injected events)", out.display());
            Ok(())
        }
        Command::MissionExport { mission, out } => {
            let (n, c) = app::mission_export(&mission, &out)?;
            println!(
                "wrote {} ({n} samples{})",
                out.display(),
                if c == 0 {
                    String::new()
                } else {
                    format!(", {c} data cut{} as comments", if c == 1 { "" } else { "s" })
                }
            );
            Ok(())
        }
        Command::Legs { mission, out } => legs(&mission, &out, force),
        Command::FacilityDefault { commented } => {
            if commented {
                print!("{}", COMMENTED_FACILITY)
            } else {
                print!("{}", raffaello::facility::Facility::default().to_toml())
            }
            Ok(())
        }
        Command::ConstraintsList => {
            for n in raffaello::constraints::names() {
                println!("{n}");
            }
            Ok(())
        }
        Command::MapAt(a) => map_at(a, force, json),
        Command::Explore(a) => explore(a, force),
        Command::Plan(a) => plan(a, force),
        Command::Frontier(a) => frontier(a, force),
        Command::Map(a) => map(a, force),
        Command::Snapshot { dir, leg, sample } => {
            print!("{}", app::snapshot(&dir, &leg, sample)?);
            Ok(())
        }
        Command::ValidateKinematics { out, poses } => {
            let (text, set) = in_output_set(&out, force, |o| Ok(app::validate_kinematics(o, poses)?))?;
            let text = set.final_text(&text);
            set.commit()?;
            print!("{text}");
            Ok(())
        }
        Command::Table(t) => {
            match t {
                Table::Scales { a, b } => print!("{}", app::table_scales(&a, &b)?),
                Table::Downsampling { full, downsampled } => {
                    print!("{}", app::table_downsampling(&full, &downsampled)?)
                }
                Table::Fractions { dirs } => print!("{}", app::table_fractions(&dirs)?),
            }
            Ok(())
        }
        Command::Dataset(a) => dataset(a, force, json),
        Command::Robot(a) => robot(a, force, json),
        Command::View {
            map_dir,
            out,
            leg,
            dataset,
        } => {
            let r = raffaello::view::view_cmd(&map_dir, leg.as_deref(), dataset.as_deref(), &out)?;
            if json {
                print_json(&serde_json::to_value(&r)?);
                return Ok(());
            }
            for v in &r {
                println!(
                    "{}: {} ({} samples{})",
                    v.leg,
                    v.page.display(),
                    v.samples,
                    v.replay_png
                        .as_ref()
                        .map(|p| format!(", {} frames in {}", v.embedded_frames, p.display()))
                        .unwrap_or_default()
                );
            }
            let folders: Vec<String> = r.iter().map(|v| v.leg.clone()).collect();
            println!("{}", app::pieces_verdict(&map_dir, &folders)?);
            if let Some(v) = r.first() {
                next_steps(&format!("open a page in a browser, e.g. {}", v.page.display()));
            }
            Ok(())
        }
        Command::Urdf {
            facility,
            scale,
            hemisphere,
            out,
        } => {
            let fac = app::load_facility(facility.as_deref())?;
            if scale.is_some() && hemisphere.is_none() {
                eprintln!(
                    "warning: the mockup r2_mockup is mounted for a northern-hemisphere leg (plug on the south pole); \
                     a southern leg's mockup is turned by pi about its x axis. Pass --hemisphere south for one, \
                     or `--map DIR --leg ID` for a mapped leg's own setup."
                );
            }
            let mockup = scale.map(|scale| raffaello::robot::urdf::MockupPlacement {
                scale,
                hemisphere: hemisphere.unwrap_or(raffaello::roles::Hemisphere::North),
            });
            let path = raffaello::robot::urdf::write(&fac, mockup.as_ref(), &out)?;
            println!("wrote {}", path.display());
            Ok(())
        }
        Command::Relabel {
            map_dir,
            joints,
            leg,
            dataset,
            out,
        } => {
            let (s, set) = in_output_set(&out, force, |o| {
                Ok(raffaello::relabel::relabel_cmd(
                    &map_dir,
                    &joints,
                    leg.as_deref(),
                    dataset.as_deref(),
                    o,
                )?)
            })?;
            set.commit()?;
            print_json(&serde_json::to_value(&s)?);
            Ok(())
        }
        Command::Clean {
            map_dir,
            joints,
            photos,
            dataset,
            leg,
            out,
        } => {
            let (s, set) = in_output_set(&out, force, |o| {
                Ok(raffaello::clean::clean_cmd(
                    &map_dir,
                    &joints,
                    leg.as_deref(),
                    &photos,
                    &dataset,
                    o,
                )?)
            })?;
            set.commit()?;
            if json {
                print_json(&serde_json::to_value(&s)?);
            } else {
                println!("{} photo(s) of leg {} cleaned:", s.frames.len(), s.leg);
                for f in &s.frames {
                    println!(
                        "  {:<14} removed {:>7} px (inpainted {:>5}), asteroid {:>7} px visible, occluded {:.3}{}",
                        f.frame,
                        f.removed_px,
                        f.inpainted_px,
                        f.asteroid_visible_px,
                        f.occluded_fraction,
                        if f.occlusion_flagged { "  FLAGGED" } else { "" }
                    );
                }
                println!(
                    "wrote {}/ (masks/, removal/, cleaned/, labels/, summary.json)",
                    out.display()
                );
            }
            Ok(())
        }
        Command::UrdfLeg { map_dir, leg, out } => {
            let names = raffaello::robot::urdf::write_pieces(&map_dir, Some(&leg), &out)?;
            for n in names {
                println!("wrote {}", out.join(n).display());
            }
            Ok(())
        }
    }
}

/// `demo`: the whole chain on the built-in mission.
fn demo(out: &Path, backend: raffaello::explore::Backend, force: bool) -> Result<()> {
    let (report, set) = in_output_set(out, force, |o| app::demo(o, backend).context("demo failed"))?;
    let report = set.final_text(&report);
    set.commit()?;
    println!("{report}");
    next_steps(&format!(
        "outputs in {o}/ (mission.csv, explore/, compare/, map/). Next: a dataset from the mapped legs:\n  raffaello dataset {o}/map --out {o}/dataset --every 10",
        o = out.display()
    ));
    Ok(())
}

/// `legs`: the leg table, `legs.json` and `legs.png`.
fn legs(mission: &Path, out: &Path, force: bool) -> Result<()> {
    let (table, set) = in_output_set(out, force, |o| Ok(app::legs(mission, o)?))?;
    set.commit()?;
    print!("{table}");
    println!("wrote {}/legs.json and {}/legs.png", out.display(), out.display());
    next_steps(&format!(
        "plan the lamp pose and rail of every leg, then map on that plan:\n  raffaello plan {m} --scale 1/2000 --out PLAN\n  \
         raffaello map {m} --scale 1/2000 --plan PLAN/plan.json --out MAP\n  \
         (add --facility F to both for your own cell; one leg's domain: raffaello explore {m} --leg ID --scale 1/2000 --plan PLAN/plan.json --out DIR)",
        m = mission.display()
    ));
    Ok(())
}

/// `map-at`: one leg at a given x; the report names the final folder. Exits 0 either way, but
/// says the verdict (last stdout line) and hints by it.
fn map_at(a: typed::MapAt, force: bool, json: bool) -> Result<()> {
    let (mut r, set) = in_output_set(&a.out, force, |o| {
        Ok(app::map_at(
            &a.mission,
            &a.leg,
            a.x,
            a.scale,
            a.facility.as_deref(),
            a.scheme,
            a.body.as_ref(),
            o,
        )?)
    })?;
    // The report names the final folder, not the staging one.
    let staged = r.folder.clone();
    r.folder = set.final_path(&staged);
    raffaello::io::write_json(&staged.join("solution.json"), &r)?;
    set.commit()?;
    if json {
        print_json(&serde_json::to_value(&r)?);
    } else {
        print!("{}", app::map_at_text(&r));
    }
    let fac = a
        .facility
        .as_ref()
        .map(|f| format!(" --facility {}", f.display()))
        .unwrap_or_default();
    let scale = app::scale_label(a.scale);
    if r.feasible {
        next_steps(&format!(
            "leg folder {o}/legs/{leg}/ (trajectory.csv, constraints.png, joints_robot*.png). Next:\n  raffaello dataset {o} --out DIR\n  raffaello robot {o} --out DIR\n  raffaello view {o} --out DIR",
            o = a.out.display(),
            leg = a.leg
        ));
    } else {
        next_steps(&format!(
            "this x fails the verdict (see {o}/legs/{leg}/constraints.png); `dataset` skips the piece unless --include-infeasible. \
             Find a feasible x on this leg's domain, or let the planner and the optimiser choose:\n  \
             raffaello explore {m} --leg {leg} --scale {scale}{fac} --out DIR\n  \
             raffaello plan {m} --scale {scale}{fac} --out PLAN && raffaello map {m} --scale {scale}{fac} --plan PLAN/plan.json --out MAP",
            o = a.out.display(),
            leg = a.leg,
            m = a.mission.display(),
        ));
    }
    Ok(())
}

/// `explore`: one scale or several side by side.
fn explore(a: typed::Explore, force: bool) -> Result<()> {
    let fac = a
        .facility
        .as_ref()
        .map(|f| format!(" --facility {}", f.display()))
        .unwrap_or_default();
    let scale = app::scale_label(a.scales[0]);
    let plan = a
        .plans
        .first()
        .map(|p| format!(" --plan {}", p.display()))
        .unwrap_or_else(|| " --plan PLAN/plan.json".into());
    let hint = format!(
        "maps in {}/ (domain_x2_*.png, cost_x2_*.png, grid.csv). Next: map every leg on its planned setup (SQP from these seeds), or one leg at a best cell above:\n  \
         raffaello map {m} --scale {scale}{fac}{plan} --out MAP\n  \
         raffaello map-at {m} --leg {} --x X1deg X2 X3 --scale {scale}{fac} --out DIR",
        a.out.display(),
        a.leg,
        m = a.mission.display(),
    );
    let out = a.out.clone();
    let (text, set) = in_output_set(&out, force, |o| {
        let req = app::ExploreRequest {
            mission: a.mission,
            leg: a.leg,
            scales: a.scales,
            grid: a.grid,
            backend: a.backend,
            downsample: a.downsample,
            adaptive: a.adaptive.then(raffaello::explore::adaptive::AdaptiveSettings::default),
            facility: a.facility,
            plans: a.plans,
            map_dir: a.map_dir,
            out: o.to_path_buf(),
        };
        Ok(app::explore_cmd(&req)?)
    })?;
    let text = set.final_text(&text);
    set.commit()?;
    print!("{text}");
    next_steps(&hint);
    Ok(())
}

/// `plan`: lamp pose and rail position per leg.
fn plan(a: typed::Plan, force: bool) -> Result<()> {
    let (text, set) = in_output_set(&a.out, force, |o| {
        Ok(app::plan_cmd(
            &a.mission,
            a.scale,
            a.facility.as_deref(),
            a.backend,
            &raffaello::plan::PlanSettings {
                audit: a.audit,
                curves: a.curves,
                lamp_refine: a.lamp_refine,
                ..Default::default()
            },
            a.body.as_ref(),
            o,
        )?)
    })?;
    let text = set.final_text(&text);
    set.commit()?;
    print!("{text}");
    let fac = a
        .facility
        .as_ref()
        .map(|f| format!(" --facility {}", f.display()))
        .unwrap_or_default();
    next_steps(&format!(
        "map every leg on its planned setup:\n  raffaello map {} --scale {}{fac} --plan {}/plan.json --out MAP",
        a.mission.display(),
        app::scale_label(a.scale),
        a.out.display()
    ));
    Ok(())
}

/// `frontier`: each leg's scale and time frontier.
fn frontier(a: typed::Frontier, force: bool) -> Result<()> {
    a.settings.validate()?;
    let (text, set) = in_output_set(&a.out, force, |o| {
        Ok(app::frontier_cmd(
            &a.mission,
            a.facility.as_deref(),
            a.backend,
            a.body.as_ref(),
            &a.settings,
            o,
        )?)
    })?;
    let text = set.final_text(&text);
    set.commit()?;
    print!("{text}");
    Ok(())
}

/// `map`: every leg (explore, seed, refine, slice, validate).
fn map(a: typed::Map, force: bool) -> Result<()> {
    let (text, set) = in_output_set(&a.out, force, |o| {
        Ok(app::map_cmd(
            &a.mission,
            a.scale,
            a.facility.as_deref(),
            a.plan.as_deref(),
            a.downsample,
            a.curves,
            a.backend,
            a.body.as_ref(),
            o,
        )?)
    })?;
    let text = set.final_text(&text);
    set.commit()?;
    print!("{text}");
    let plan_hint = if a.plan.is_none() {
        let fac = a
            .facility
            .as_ref()
            .map(|f| format!(" --facility {}", f.display()))
            .unwrap_or_default();
        format!(
            "\n  (mapped on the facility's own lamp and rail; the planner chooses both per leg: raffaello plan {} --scale {}{fac} --out PLAN, then map --plan PLAN/plan.json)",
            a.mission.display(),
            app::scale_label(a.scale)
        )
    } else {
        String::new()
    };
    next_steps(&format!(
        "legs in {o}/legs/ and {o}/summary.json. Next:\n  raffaello dataset {o} --out DIR --every 10\n  raffaello robot {o} --out DIR\n  raffaello view {o} --out DIR\n  raffaello snapshot {o} --leg ID --sample K{plan_hint}",
        o = a.out.display()
    ));
    Ok(())
}

/// `dataset`: frames, labels, jobs, then the robot trajectories and coordinated jobs.
fn dataset(a: typed::Dataset, force: bool, json: bool) -> Result<()> {
    let opts = raffaello::dataset::ExportOptions {
        every: a.every,
        include_infeasible: a.include_infeasible,
        allow_body_mismatch: a.allow_body_mismatch,
        leds: a.no_leds.then(Vec::new),
        scene: a.scene,
        max_occlusion: a.max_occlusion,
        render: raffaello::camera::RenderOptions {
            centre_marker: a.overlay,
            ..Default::default()
        },
        ..Default::default()
    };
    let policy = if a.allow_placeholder_pulses {
        raffaello::robot::ros::JobPolicy::AllowPlaceholder
    } else {
        raffaello::robot::ros::JobPolicy::SkipPlaceholder
    };
    // Frames, labels and jobs, then the robot trajectories and cells of the same pieces (a piece
    // the dataset skipped gets none), all in one output set: nothing is left half-written.
    let ((s, r), set) = in_output_set(&a.out, force, |o| {
        let s = raffaello::dataset::export_with(&a.map_dir, o, &opts)?;
        let folders: Vec<String> = s.legs.iter().map(|l| l.folder.clone()).collect();
        if folders.is_empty() {
            return Ok((s, None));
        }
        let robot = o.join("robot");
        let r = raffaello::robot::ros::export_all(&a.map_dir, &robot, a.every, policy, Some(&folders))?;
        for f in &folders {
            raffaello::robot::urdf::write_pieces(&a.map_dir, Some(f), &robot)?;
        }
        Ok((s, Some(r)))
    })?;
    set.commit()?;
    if !s.missing_verdict.is_empty() {
        eprintln!(
            "warning: {} solution.json without a `feasible` verdict (written by an older version): treated as infeasible{}: {}",
            s.missing_verdict.len(),
            if a.include_infeasible { "" } else { " and skipped" },
            s.missing_verdict.join(", ")
        );
    }
    if let Some(why) = r.as_ref().and_then(|r| r.jobs_skipped.as_ref()) {
        eprintln!("note: coordinated INFORM jobs not written: {why}");
    }
    if let Some(r) = &r {
        park_note(r);
    }
    if json {
        print_json(&serde_json::to_value(&s)?);
    } else {
        println!(
            "{} frames of {} piece(s) (every {}): {}x{} px",
            s.frames,
            s.legs.len(),
            s.every,
            s.image_size[0],
            s.image_size[1]
        );
        for l in &s.legs {
            println!(
                "  {:<8} {:>5} frames  pointing error max {}  joint-limit violations {}",
                l.leg,
                l.frames,
                l.max_pointing_error_px
                    .map(|e| format!("{e:.2} px"))
                    .unwrap_or_else(|| "n/a (target behind the camera)".into()),
                l.joint_limit_violations.len()
            );
        }
        if !s.skipped_infeasible.is_empty() {
            println!(
                "skipped (failed the constraint verdict or carry none; --include-infeasible exports them): {}",
                s.skipped_infeasible.join(", ")
            );
        }
        println!(
            "wrote {}/ (summary.json has every number; --json prints it)",
            a.out.display()
        );
    }
    let folders: Vec<String> = s.legs.iter().map(|l| l.folder.clone()).collect();
    if json {
        // stdout is the JSON alone.
    } else if folders.is_empty() {
        println!(
            "INFEASIBLE: no piece exported; every piece failed the verdict or carries none ({})",
            s.skipped_infeasible.join(", ")
        );
    } else {
        println!("{}", app::pieces_verdict(&a.map_dir, &folders)?);
    }
    next_steps(&format!(
        "{} frames in {o}/frames, labels in {o}/labels.json, camera in {o}/camera.json, robot trajectories and jobs in {o}/robot",
        s.frames,
        o = a.out.display()
    ));
    Ok(())
}

/// A warning where the export does not park at the facility's park pose, and the export's hint.
fn park_note(r: &raffaello::robot::ros::RobotExportSummary) {
    if let Some(h) = &r.hint {
        eprintln!("hint: {h}");
    }
    let Some(c) = &r.park else { return };
    if let Some(why) = &c.replaced {
        eprintln!(
            "warning: {why}; every run parks at robot 1 {:?} rad, robot 2 {:?} rad instead (worst row at park {} = {:.4}; setup_steps.md says how to make it the facility's)",
            c.park_r1, c.park_r2, c.worst_row, c.worst_value
        );
    } else if c.worst_value > 0.0 {
        eprintln!(
            "warning: the facility file's park violates {} = {:.4} for these setups: the runs from it are refused{}",
            c.worst_row,
            c.worst_value,
            match &c.suggested {
                Some(q) => format!(
                    "; a park that holds: [motion] park_r1 = {:?}, park_r2 = {:?}",
                    q[0], q[1]
                ),
                None => "; no scanned park holds".into(),
            }
        );
    }
}

/// `robot`: ROS trajectories, joint CSV and coordinated INFORM job of every piece.
fn robot(a: typed::Robot, force: bool, json: bool) -> Result<()> {
    let policy = if a.allow_placeholder_pulses {
        raffaello::robot::ros::JobPolicy::AllowPlaceholder
    } else {
        raffaello::robot::ros::JobPolicy::SkipPlaceholder
    };
    let o = raffaello::robot::ros::RobotOptions {
        every: a.every,
        policy,
        flavour: if a.ros1 {
            raffaello::robot::ros::RosFlavour::Ros1
        } else {
            raffaello::robot::ros::RosFlavour::Ros2
        },
        export_violating: a.export_violating,
        pieces: None,
    };
    let ((r, urdfs), set) = in_output_set(&a.out, force, |out| {
        let r = raffaello::robot::ros::export_all_with(&a.map_dir, out, &o)?;
        // The cell of every piece's setup (lamp pose, rail, the mockup in its hemisphere's mount).
        let urdfs = raffaello::robot::urdf::write_pieces(&a.map_dir, None, out)?;
        Ok((r, urdfs))
    })?;
    set.commit()?;
    if let Some(why) = &r.jobs_skipped {
        eprintln!("note: INFORM jobs (.JBI) not written: {why}");
    }
    park_note(&r);
    for p in r.pieces.iter().filter(|p| !p.runnable) {
        eprintln!(
            "note: leg {} is NOT runnable (written as .NOT_RUNNABLE.yaml, no JBI; --export-violating forces it): {}",
            p.leg,
            p.refused.join("; ")
        );
    }
    if json {
        print_json(&serde_json::to_value(&r)?);
    } else {
        for p in &r.pieces {
            println!(
                "{}: {} samples, {:.1} s, {} files{}{}",
                p.leg,
                p.samples,
                p.duration_s,
                p.files.len(),
                if p.job.is_some() { " (INFORM job)" } else { "" },
                if p.runnable { "" } else { ", NOT runnable" }
            );
        }
        println!("wrote {} per-leg URDFs (ID.urdf) in {}", urdfs.len(), a.out.display());
        println!("wrote {}/ (summary.json; --json prints it)", a.out.display());
        let folders: Vec<String> = r.pieces.iter().map(|p| p.folder.clone()).collect();
        println!("{}", app::pieces_verdict(&a.map_dir, &folders)?);
    }
    Ok(())
}
