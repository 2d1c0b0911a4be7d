//! One function per command: each takes its typed arguments ([`super::typed`]), calls the
//! library ([`raffaello::app`] and the exporters), writes through an output set (transactional:
//! a failed run leaves no half folder) and prints the command's data on stdout and a closing
//! hint on stderr. No math and no parsing here.

use super::output::{out, outln};
use super::typed::{self, Args, Command, Kin, Table};
use anyhow::{Context, Result};
use raffaello::app;
use raffaello::app::{JobPolicy, RobotExportSummary, RosFlavour};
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

fn print_json(v: &serde_json::Value) -> Result<()> {
    outln!("{}", serde_json::to_string_pretty(v).expect("json"))
}

/// `--json`: the JSON report a command wrote (`path`, in its committed output folder) as the
/// whole of stdout.
fn print_json_file(path: &Path) -> Result<()> {
    let text = std::fs::read_to_string(path).with_context(|| format!("{}: cannot read the report", path.display()))?;
    out!("{}", if text.ends_with('\n') { text } else { text + "\n" })
}

/// The human text of a command, or with `--json` its JSON report (`report`) as stdout and the
/// text's closing verdict line on stderr (stdout stays parseable).
fn print_text_or_json(text: &str, json: bool, report: &Path) -> Result<()> {
    if !json {
        return out!("{text}");
    }
    print_json_file(report)?;
    if let Some(v) = text.lines().rev().find(|l| !l.trim().is_empty()) {
        eprintln!("{v}");
    }
    Ok(())
}

/// Run one parsed command.
pub fn run(args: Args) -> Result<()> {
    let force = args.force;
    let json = args.json;
    match args.command {
        Command::Demo { out, backend } => demo(&out, backend, force),
        Command::Kin { arm, described, what } => {
            let a = arm.arm().with_context(|| format!("arm {}", arm.key))?;
            match what {
                Kin::Fk(q) => print_json(&app::kin_fk(&a, q))?,
                Kin::Ik(pose) => print_json(&app::kin_ik(&a, pose)?)?,
                Kin::Jac(q) => print_json(&app::kin_jac(&a, q))?,
                Kin::Arms => print_json(&app::kin_arms(&described))?,
                Kin::FkBatch(p) => out!("{}", app::kin_fk_batch(&a, &p)?)?,
                Kin::IkBatch(p) => out!("{}", app::kin_ik_batch(&a, &p)?)?,
            }
            Ok(())
        }
        Command::MissionDemo { out, body } => {
            raffaello::io::check_new_file(&out, force)?;
            let (n, e) = app::mission_demo(&out, body)?;
            outln!(
                "wrote {} ({n} samples; {e} injected events: the manoeuvres and equator crossings the generator put in, where `legs` cuts)",
                out.display()
            )?;
            Ok(())
        }
        Command::MissionExport { mission, out } => {
            raffaello::io::check_new_file(&out, force)?;
            let (n, c) = app::mission_export(&mission, &out)?;
            outln!(
                "wrote {} ({n} samples{})",
                out.display(),
                if c == 0 {
                    String::new()
                } else {
                    format!(", {c} data cut{} as comments", if c == 1 { "" } else { "s" })
                }
            )?;
            Ok(())
        }
        Command::Legs { mission, body, out } => legs(&mission, body.as_ref(), &out, force, json),
        Command::FacilityDefault { commented, cell } => {
            if commented {
                out!("{}", COMMENTED_FACILITY)?
            } else {
                let f = match cell {
                    Some(name) => raffaello::facility::cells::cell(&name)?,
                    None => raffaello::facility::Facility::default(),
                };
                out!("{}", f.to_toml())?
            }
            Ok(())
        }
        Command::ConstraintsList {
            facility: Some(path),
            scale,
        } => {
            let fac = raffaello::facility::Facility::load(&path)?;
            let rows = app::rows::row_bounds(&fac, scale);
            if json {
                return print_json(&serde_json::to_value(&rows)?);
            }
            for r in rows {
                outln!("{}\t{}\t{}\t{}", r.name, r.bound, r.unit, r.what)?;
            }
            Ok(())
        }
        Command::ConstraintsList { facility: None, .. } => {
            // The thesis' 161 rows per sample, then the path rows per segment between samples
            // (docs/method.md §6.1).
            let names = raffaello::constraints::all_names(raffaello::roles::Roles::BUILT_IN);
            if json {
                let rows: Vec<serde_json::Value> = names
                    .iter()
                    .map(|n| serde_json::json!({"name": n, "unit": app::row_unit(n)}))
                    .collect();
                return print_json(&serde_json::Value::Array(rows));
            }
            for n in names {
                outln!("{n}")?;
            }
            Ok(())
        }
        Command::MapAt(a) => map_at(a, force, json),
        Command::Explore(a) => explore(a, force, json),
        Command::Plan(a) => plan(a, force, json),
        Command::Frontier(a) => frontier(a, force, json),
        Command::Map(a) => map(a, force, json),
        Command::Snapshot { dir, leg, sample, out } => {
            let (text, set) = in_output_set(&out, force, |o| Ok(app::snapshot(&dir, &leg, sample, o)?))?;
            let text = set.final_text(&text);
            set.commit()?;
            out!("{text}")?;
            Ok(())
        }
        Command::ValidateKinematics { out, poses } => {
            let (text, set) = in_output_set(&out, force, |o| Ok(app::validate_kinematics(o, poses)?))?;
            let text = set.final_text(&text);
            set.commit()?;
            if json {
                return print_json_file(&out.join("kinematics.json"));
            }
            out!("{text}")?;
            Ok(())
        }
        Command::Table(t) => {
            match t {
                Table::Scales { a, b } => out!("{}", app::table_scales(&a, &b)?)?,
                Table::Downsampling { full, downsampled } => out!("{}", app::table_downsampling(&full, &downsampled)?)?,
                Table::Fractions { dirs } => out!("{}", app::table_fractions(&dirs)?)?,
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
            let (mut r, set) = in_output_set(&out, force, |o| {
                Ok(app::view_cmd(&map_dir, leg.as_deref(), dataset.as_deref(), o)?)
            })?;
            for v in &mut r {
                v.page = set.final_path(&v.page);
                for p in [&mut v.replay_png, &mut v.replay_mp4].into_iter().flatten() {
                    *p = set.final_path(p);
                }
            }
            set.commit()?;
            if json {
                print_json(&serde_json::to_value(&r)?)?;
                return Ok(());
            }
            for v in &r {
                outln!(
                    "{}: {} ({} samples{})",
                    v.leg,
                    v.page.display(),
                    v.samples,
                    v.replay_png
                        .as_ref()
                        .map(|p| format!(", {} frames in {}", v.embedded_frames, p.display()))
                        .unwrap_or_default()
                )?;
            }
            let folders: Vec<String> = r.iter().map(|v| v.leg.clone()).collect();
            outln!("{}", app::pieces_verdict(&map_dir, &folders)?)?;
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
            let (path, set) = in_output_set(&out, force, |o| Ok(app::urdf_cmd(&fac, scale, hemisphere, o)?))?;
            let path = set.final_path(&path);
            set.commit()?;
            outln!("wrote {}", path.display())?;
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
                let run = app::RecordedRun {
                    map_dir: &map_dir,
                    joints: &joints,
                    leg: leg.as_deref(),
                };
                Ok(app::relabel_cmd(run, dataset.as_deref(), o)?)
            })?;
            set.commit()?;
            print_json(&serde_json::to_value(&s)?)?;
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
                let run = app::RecordedRun {
                    map_dir: &map_dir,
                    joints: &joints,
                    leg: leg.as_deref(),
                };
                Ok(app::clean_cmd(run, &photos, &dataset, o)?)
            })?;
            set.commit()?;
            if json {
                print_json(&serde_json::to_value(&s)?)?;
            } else {
                outln!("{} photo(s) of leg {} cleaned:", s.frames.len(), s.leg)?;
                for f in &s.frames {
                    outln!(
                        "  {:<14} removed {:>7} px (inpainted {:>5}), asteroid {:>7} px visible, occluded {:.3}{}",
                        f.frame,
                        f.removed_px,
                        f.inpainted_px,
                        f.asteroid_visible_px,
                        f.occluded_fraction,
                        if f.occlusion_flagged { "  FLAGGED" } else { "" }
                    )?;
                }
                outln!(
                    "wrote {}/ (masks/, removal/, cleaned/, labels/, summary.json)",
                    out.display()
                )?;
                // The one verdict line.
                let flagged = s.frames.iter().filter(|f| f.occlusion_flagged).count();
                let worst = s
                    .frames
                    .iter()
                    .max_by(|a, b| a.occluded_fraction.total_cmp(&b.occluded_fraction));
                outln!(
                    "CLEANED: {} photo(s) of leg {}; {flagged} above the occlusion threshold{}",
                    s.frames.len(),
                    s.leg,
                    worst.map_or(String::new(), |w| format!(
                        "; most occluded {} ({:.3} of the asteroid's silhouette hidden)",
                        w.frame, w.occluded_fraction
                    ))
                )?;
            }
            Ok(())
        }
        Command::UrdfLeg { map_dir, leg, out } => {
            let (names, set) = in_output_set(&out, force, |o| Ok(app::urdf_leg_cmd(&map_dir, &leg, o)?))?;
            set.commit()?;
            for n in names {
                outln!("wrote {}", out.join(n).display())?;
            }
            Ok(())
        }
    }
}

/// `demo`: the whole chain on the built-in mission. A folder that holds a previous demo's set
/// and nothing else ([`app::demo::is_demo_set`]) is replaced without `--force`, so the first
/// command of the README runs twice in a row; any other non-empty folder needs `--force`.
fn demo(out: &Path, backend: raffaello::explore::Backend, force: bool) -> Result<()> {
    let replace = force || app::demo::is_demo_set(out);
    let (report, set) = in_output_set(out, replace, |o| app::demo(o, backend).context("demo failed"))?;
    let report = set.final_text(&report);
    set.commit()?;
    outln!("{report}")?;
    next_steps(&format!(
        "outputs in {o}/ (mission.csv, explore/, compare/, map/). Next: a dataset from the mapped legs:\n  raffaello dataset {o}/map --out {o}/dataset --every 10",
        o = out.display()
    ));
    Ok(())
}

/// `legs`: the leg table, `legs.json` and `legs.png`, and the verdict line (`LEGS: ...`).
fn legs(
    mission: &Path,
    body: Option<&raffaello::mission::body::TargetBody>,
    out: &Path,
    force: bool,
    json: bool,
) -> Result<()> {
    let ((table, verdict), set) = in_output_set(out, force, |o| Ok(app::legs(mission, body, o)?))?;
    set.commit()?;
    let text = format!(
        "{table}wrote {o}/legs.json and {o}/legs.png\n{verdict}\n",
        o = out.display()
    );
    print_text_or_json(&text, json, &out.join("legs.json"))?;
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
    let (r, set) = in_output_set(&a.out, force, |o| {
        let req = app::MapAtRequest {
            mission: &a.mission,
            leg: &a.leg,
            x: a.x,
            scale: a.scale,
            facility: a.facility.as_deref(),
            scheme: a.scheme,
            body: a.body.as_ref(),
        };
        let r = app::map_at(&req, o)?;
        // The robot export's verdict on the piece's run from the park (a feasible piece).
        let legs: Vec<String> = r.feasible.then(|| r.leg.clone()).into_iter().collect();
        let runs = app::runs_of(o, &legs)?;
        Ok((r, runs))
    })?;
    let (mut r, runs) = r;
    // The report names the final folder, not the staging one.
    let staged = r.folder.clone();
    r.folder = set.final_path(&staged);
    raffaello::io::write_json(&staged.join("solution.json"), &r)?;
    set.commit()?;
    if json {
        // solution.json as written, with the robot export's verdict on the piece's run.
        let mut v = serde_json::to_value(&r)?;
        v["runs_from_park"] = app::runs_json(&runs);
        print_json(&v)?;
    } else {
        out!("{}", app::map_at_text(&r, &runs))?;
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
fn explore(a: typed::Explore, force: bool, json: bool) -> Result<()> {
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
            body: a.body,
            plans: a.plans,
            map_dir: a.map_dir,
            out: o.to_path_buf(),
        };
        Ok(app::explore_cmd(&req)?)
    })?;
    let text = set.final_text(&text);
    set.commit()?;
    let report = if out.join("compare_scales.json").exists() {
        out.join("compare_scales.json")
    } else {
        out.join("summary.json")
    };
    print_text_or_json(&text, json, &report)?;
    next_steps(&hint);
    Ok(())
}

/// `plan`: lamp pose and rail position per leg.
fn plan(a: typed::Plan, force: bool, json: bool) -> Result<()> {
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
    print_text_or_json(&text, json, &a.out.join("plan.json"))?;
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
fn frontier(a: typed::Frontier, force: bool, json: bool) -> Result<()> {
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
    print_text_or_json(&text, json, &a.out.join("frontier.json"))?;
    next_steps(&format!(
        "frontier in {o}/ (frontier.md, frontier.png, frontier.csv, frontier.json)",
        o = a.out.display()
    ));
    Ok(())
}

/// `map`: every leg (explore, seed, refine, slice, validate).
fn map(a: typed::Map, force: bool, json: bool) -> Result<()> {
    let (text, set) = in_output_set(&a.out, force, |o| {
        let req = app::MapRequest {
            mission: &a.mission,
            scale: a.scale,
            facility: a.facility.as_deref(),
            plan: a.plan.as_deref(),
            downsample: a.downsample,
            curves: a.curves,
            backend: a.backend,
            body: a.body.as_ref(),
        };
        Ok(app::map_cmd(&req, o)?)
    })?;
    let (text, runs) = text;
    let text = set.final_text(&text);
    set.commit()?;
    if json {
        // summary.json as written (its keys in its order), with the robot export's verdict on
        // the feasible pieces' runs (what the text's closing lines say) as a last key: it is no
        // product of the map.
        let path = a.out.join("summary.json");
        let file =
            std::fs::read_to_string(&path).with_context(|| format!("{}: cannot read the report", path.display()))?;
        let body = file
            .trim_end()
            .strip_suffix('}')
            .with_context(|| format!("{}: not a JSON object", path.display()))?;
        let runs = serde_json::to_string_pretty(&app::runs_json(&runs))?.replace('\n', "\n  ");
        out!("{},\n  \"runs_from_park\": {runs}\n}}\n", body.trim_end())?;
        if let Some(l) = text.lines().rev().find(|l| !l.trim().is_empty()) {
            eprintln!("{l}");
        }
    } else {
        out!("{text}")?;
    }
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
    // The body is never assumed silently: a map whose mission names none needs --body or
    // --assume-body.
    let body = app::export_body(&a.map_dir, a.body.as_ref(), a.assume_body)?;
    if let Some(n) = &body.notice {
        eprintln!("warning: body assumed: {n}");
    }
    let opts = raffaello::dataset::ExportOptions {
        every: a.every,
        include_infeasible: a.include_infeasible,
        allow_body_mismatch: a.allow_body_mismatch,
        body_assumed: body.notice.clone(),
        leds: a.no_leds.then(Vec::new),
        scene: a.scene,
        max_occlusion: a.max_occlusion,
        render: raffaello::camera::RenderOptions {
            centre_marker: a.overlay,
            ..Default::default()
        },
        ..Default::default()
    };
    let req = app::DatasetRequest {
        map_dir: &a.map_dir,
        images: opts,
        body: &body,
        policy: job_policy(a.allow_placeholder_pulses),
    };
    // Frames, labels and jobs, then the robot trajectories and cells of the same pieces (a piece
    // the dataset skipped gets none), all in one output set: nothing is left half-written.
    let (app::DatasetExport { images: s, robot: r }, set) =
        in_output_set(&a.out, force, |o| Ok(app::dataset_cmd(&req, o)?))?;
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
        job_notes(r);
    }
    if json {
        print_json(&serde_json::to_value(&s)?)?;
    } else {
        outln!(
            "{} frames of {} piece(s) (every {}): {}x{} px",
            s.frames,
            s.legs.len(),
            s.every,
            s.image_size[0],
            s.image_size[1]
        )?;
        for l in &s.legs {
            outln!(
                "  {:<8} {:>5} frames  pointing error max {}  joint-limit violations {}",
                l.leg,
                l.frames,
                l.max_pointing_error_px
                    .map(|e| format!("{e:.2} px"))
                    .unwrap_or_else(|| "n/a (target behind the camera)".into()),
                l.joint_limit_violations.len()
            )?;
        }
        if !s.skipped_infeasible.is_empty() {
            outln!(
                "skipped (failed the constraint verdict or carry none; --include-infeasible exports them): {}",
                s.skipped_infeasible.join(", ")
            )?;
        }
        outln!(
            "wrote {}/ (summary.json has every number; --json prints it)",
            a.out.display()
        )?;
    }
    if let Some(r) = &r {
        refused_notes(r);
    }
    if json {
        // stdout is the JSON alone.
    } else {
        // The one verdict line, last: the runs of the exported pieces.
        match &r {
            Some(r) => outln!("{}", r.verdict)?,
            None => outln!(
                "NOT RUNNABLE: 0 of 0 runs: no piece exported, every piece INFEASIBLE or without a verdict ({})",
                s.skipped_infeasible.join(", ")
            )?,
        }
    }
    next_steps(&format!(
        "{} frames in {o}/frames, labels in {o}/labels.json, camera in {o}/camera.json, robot trajectories and jobs in {o}/robot",
        s.frames,
        o = a.out.display()
    ));
    if s.frames == 0 {
        // Nothing the run was asked for: a non-zero exit with the reason (the verdict line
        // above stays as it is).
        return Err(super::output::NothingProduced(format!(
            "dataset: 0 frames written from {} (no piece passed the verdict; --include-infeasible exports the others)",
            a.map_dir.display()
        ))
        .into());
    }
    Ok(())
}

/// The coordinated INFORM jobs' policy where the pulses are placeholders.
fn job_policy(allow_placeholder_pulses: bool) -> JobPolicy {
    if allow_placeholder_pulses {
        JobPolicy::AllowPlaceholder
    } else {
        JobPolicy::SkipPlaceholder
    }
}

/// A note per coordinated INFORM job refused for its pulses (the reason names the numbers and
/// the ROS-side trigger).
fn job_notes(r: &RobotExportSummary) {
    for p in &r.pieces {
        if let Some(why) = p.job.as_ref().and_then(|j| j.refused.as_ref()) {
            eprintln!("note: leg {}: {why}", p.leg);
        }
    }
}

/// A warning where the export does not park at the facility's park pose, and the export's hint.
fn park_note(r: &RobotExportSummary) {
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
            "warning: {} violates {} = {:.4} for these setups: the runs from it are refused{}",
            if c.built_in {
                "the built-in park of the arm ([motion] park_r1, park_r2 not set in the facility file)"
            } else {
                "the facility file's park"
            },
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

/// A note per run that is not runnable, with every reason.
fn refused_notes(r: &RobotExportSummary) {
    for p in r.pieces.iter().filter(|p| !p.runnable) {
        eprintln!(
            "note: leg {} is NOT runnable ({}): {}",
            p.leg,
            if p.forced {
                "written as runnable all the same: --export-violating"
            } else {
                "its files are in not_runnable/, no JBI; --export-violating forces it"
            },
            p.refused.join("; ")
        );
    }
}

/// `robot`: ROS trajectories, joint CSV and coordinated INFORM job of every piece.
fn robot(a: typed::Robot, force: bool, json: bool) -> Result<()> {
    // The body is never assumed silently: a map whose mission names none needs --body or
    // --assume-body.
    let body = app::export_body(&a.map_dir, a.body.as_ref(), a.assume_body)?;
    if let Some(n) = &body.notice {
        eprintln!("warning: body assumed: {n}");
    }
    let req = app::RobotRequest {
        map_dir: &a.map_dir,
        every: a.every,
        policy: job_policy(a.allow_placeholder_pulses),
        flavour: if a.ros1 { RosFlavour::Ros1 } else { RosFlavour::Ros2 },
        export_violating: a.export_violating,
        body: &body,
    };
    let ((r, urdfs), set) = in_output_set(&a.out, force, |out| Ok(app::robot_cmd(&req, out)?))?;
    set.commit()?;
    if let Some(why) = &r.jobs_skipped {
        eprintln!("note: INFORM jobs (.JBI) not written: {why}");
    }
    park_note(&r);
    refused_notes(&r);
    job_notes(&r);
    if json {
        print_json(&serde_json::to_value(&r)?)?;
    } else {
        for p in &r.pieces {
            let goals = p
                .run
                .as_ref()
                .map(|r| {
                    r.goals
                        .iter()
                        .map(|g| g.points.to_string())
                        .collect::<Vec<_>>()
                        .join("+")
                })
                .unwrap_or_else(|| "-".into());
            outln!(
                "{}: {} samples, {:.1} s, goals {} points, {} files{}{}",
                p.leg,
                p.samples,
                p.duration_s,
                goals,
                p.files.len(),
                match &p.job {
                    Some(j) if j.written => " (INFORM job)",
                    Some(_) => " (INFORM job refused: see the note)",
                    None => "",
                },
                if p.runnable {
                    ""
                } else if p.forced {
                    ", NOT runnable (forced)"
                } else {
                    ", NOT runnable (in not_runnable/)"
                }
            )?;
        }
        outln!("wrote {} per-leg URDFs (ID.urdf) in {}", urdfs.len(), a.out.display())?;
        outln!("wrote {}/ (summary.json; --json prints it)", a.out.display())?;
        // The one verdict line, last.
        outln!("{}", r.verdict)?;
    }
    Ok(())
}
