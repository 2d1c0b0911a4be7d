//! `raffaello` command line: parse arguments, call the library, print results or errors.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use raffaello::pipeline;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "raffaello",
    version,
    about = "Map spacecraft proximity-operation trajectories into the RAFFAELLO two-robot testbed"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// The built-in Itokawa mission at 1/2000 with the default facility, end to end.
    Demo {
        /// Output folder (created; its files are replaced).
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
        /// Explorer backend: auto (hardware GPU if any, else CPU), gpu (any wgpu adapter) or cpu.
        #[arg(long, default_value = "auto", value_parser = BACKENDS)]
        backend: String,
    },
    /// GP12 kinematics (JSON on stdout; radians and metres).
    Kin {
        #[command(subcommand)]
        cmd: KinCmd,
    },
    /// Mission inputs.
    Mission {
        #[command(subcommand)]
        cmd: MissionCmd,
    },
    /// Split a mission into legs; writes legs.json and legs.png.
    Legs {
        /// Mission file: CSV, or a CCSDS manifest (.toml) naming OEM/AEM files.
        #[arg(value_parser = mission_file)]
        mission: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Facility configuration.
    Facility {
        #[command(subcommand)]
        cmd: FacilityCmd,
    },
    /// The 161 constraints per sample.
    Constraints {
        #[command(subcommand)]
        cmd: ConstraintsCmd,
    },
    /// Map one leg at a given x without optimising.
    MapAt {
        /// Mission file: CSV, or a CCSDS manifest (.toml) naming OEM/AEM files.
        #[arg(value_parser = mission_file)]
        mission: PathBuf,
        /// Leg id as printed by `raffaello legs` (e.g. 6.2).
        #[arg(long)]
        leg: String,
        /// Decision vector (required): x1 scene rotation about the lamp axis [rad, or with a unit:
        /// 165.8deg], x2 its rate [rad per facility second, or 0.5deg/s], x3 target distance
        /// from the lamp [-] in [0.2, 1] (0.2 = d_min, 1 = d_max).
        #[arg(long, required = true, num_args = 3, allow_negative_numbers = true,
              value_names = ["X1", "X2", "X3"], value_parser = angle_arg)]
        x: Vec<f64>,
        /// Length scale dL [facility m per mission m], at most 1: 1/2000 or 0.0005.
        #[arg(long, value_parser = scale_arg)]
        scale: String,
        /// Facility TOML (every key optional; see `raffaello facility default --commented`).
        #[arg(long, value_parser = existing_file)]
        facility: Option<PathBuf>,
        /// Use the higher-order finite-difference scheme for angular velocities.
        #[arg(long)]
        higher_order: bool,
        /// Output folder (the leg goes to OUT/legs/ID).
        #[arg(long)]
        out: PathBuf,
    },
    /// Feasibility-domain explorer over (x1, x2, x3).
    Explore {
        /// Mission file: CSV, or a CCSDS manifest (.toml) naming OEM/AEM files.
        #[arg(value_parser = mission_file)]
        mission: PathBuf,
        /// Leg id as printed by `raffaello legs` (e.g. 6.2).
        #[arg(long)]
        leg: String,
        /// Length scale dL [facility m per mission m], at most 1: 1/2000 or 0.0005 (ignored
        /// with --compare-scales).
        #[arg(long, default_value = "1/2000", value_parser = scale_arg)]
        scale: String,
        /// Grid N1xN2xN3 [cells] over x1 [-pi, pi), x2 [-x2_max, x2_max], x3 [0.2, 1].
        #[arg(long, default_value = "72x3x33", value_parser = grid_arg)]
        grid: String,
        /// Half-range of x2 [rad per facility second, or with a unit: 1.1deg/s].
        #[arg(long, default_value = "0.02", value_parser = positive_angle_arg)]
        x2_max: f64,
        /// Explorer backend: auto (hardware GPU if any, else CPU), gpu (any wgpu adapter) or cpu.
        #[arg(long, default_value = "auto", value_parser = BACKENDS)]
        backend: String,
        /// Evaluate on M samples of the leg [samples, >= 2; both ends kept].
        #[arg(long, value_parser = count_arg::<2>)]
        downsample: Option<usize>,
        /// Comma-separated length scales drawn side by side with one colour range, e.g. 1/2000,1/669.
        #[arg(long, value_parser = scale_list_arg)]
        compare_scales: Option<String>,
        /// Facility TOML (every key optional; see `raffaello facility default --commented`).
        #[arg(long, value_parser = existing_file)]
        facility: Option<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Map every leg: explore, seed, refine (SQP), slice, validate.
    Map {
        /// Mission file: CSV, or a CCSDS manifest (.toml) naming OEM/AEM files.
        #[arg(value_parser = mission_file)]
        mission: PathBuf,
        /// Length scale dL [facility m per mission m], at most 1: 1/2000 or 0.0005.
        #[arg(long, default_value = "1/2000", value_parser = scale_arg)]
        scale: String,
        /// Facility TOML (every key optional; see `raffaello facility default --commented`).
        #[arg(long, value_parser = existing_file)]
        facility: Option<PathBuf>,
        /// Solve on M samples per leg [samples, >= 2; both ends kept], validate on all.
        #[arg(long, value_parser = count_arg::<2>)]
        downsample: Option<usize>,
        /// Explorer backend: auto (hardware GPU if any, else CPU), gpu (any wgpu adapter) or cpu.
        #[arg(long, default_value = "auto", value_parser = BACKENDS)]
        backend: String,
        /// Output folder (legs go to OUT/legs/ID).
        #[arg(long)]
        out: PathBuf,
    },
    /// Render the digital twin of a mapped leg at one sample.
    Snapshot {
        /// Folder written by `map` or `map-at`.
        #[arg(value_parser = existing_dir)]
        dir: PathBuf,
        /// Leg id (a folder name under DIR/legs).
        #[arg(long)]
        leg: String,
        /// Sample index within the leg [0-based].
        #[arg(long)]
        sample: usize,
    },
    /// FK(IK) on random poses and the thesis' IVK integration check.
    ValidateKinematics {
        /// Output folder for the figures and JSON.
        #[arg(long)]
        out: PathBuf,
        /// Random joint vectors for the FK(IK) check [count, >= 1].
        #[arg(long, default_value_t = 100_000, value_parser = count_arg::<1>)]
        poses: usize,
    },
    /// Markdown tables comparing two `map` runs.
    Table {
        #[command(subcommand)]
        cmd: TableCmd,
    },
    /// Synthetic frames, labels, pose lists and robot job files from a mapped folder.
    Dataset {
        /// Folder written by `map` or `map-at` (reads MAP_DIR/legs/*/).
        #[arg(value_parser = existing_dir)]
        map_dir: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Export every K-th sample of each leg [samples, >= 1].
        #[arg(long, default_value_t = 1, value_parser = count_arg::<1>)]
        every: usize,
        /// Draw the projected target centre (red cross) on the frames; off for training images.
        #[arg(long)]
        overlay: bool,
        /// Also export pieces whose joint solution violates a constraint (flagged in the labels).
        #[arg(long)]
        include_infeasible: bool,
    },
}

#[derive(Subcommand)]
enum KinCmd {
    /// Flange (tool0) pose in base_link for joints Q1..Q6 [rad].
    Fk {
        /// Joint angles Q1..Q6 [rad].
        #[arg(num_args = 6, allow_negative_numbers = true, required = true)]
        q: Vec<f64>,
    },
    /// Every IK solution for position X Y Z [m] and quaternion QW QX QY QZ.
    Ik {
        /// Flange position X Y Z [m] in base_link, then unit quaternion QW QX QY QZ [-].
        #[arg(num_args = 7, allow_negative_numbers = true, required = true)]
        pose: Vec<f64>,
    },
    /// Geometric Jacobian and manipulability indicators for joints Q1..Q6 [rad].
    Jac {
        /// Joint angles Q1..Q6 [rad].
        #[arg(num_args = 6, allow_negative_numbers = true, required = true)]
        q: Vec<f64>,
    },
}

#[derive(Subcommand)]
enum TableCmd {
    /// Two scales (e.g. 1/2000 and 1/669): per leg status, x, cost, worst constraint, time.
    Scales {
        /// First `map` output folder (e.g. at 1/2000).
        #[arg(value_parser = existing_dir)]
        a: PathBuf,
        /// Second `map` output folder (e.g. at 1/669).
        #[arg(value_parser = existing_dir)]
        b: PathBuf,
    },
    /// Full against downsampled (thesis table 2).
    Downsampling {
        /// `map` output folder solved on every sample.
        #[arg(value_parser = existing_dir)]
        full: PathBuf,
        /// `map` output folder solved with --downsample.
        #[arg(value_parser = existing_dir)]
        downsampled: PathBuf,
    },
    /// Feasible fractions from `explore --compare-scales` folders, one per leg.
    Fractions {
        /// `explore --compare-scales` output folders, one per leg.
        #[arg(required = true, value_parser = existing_dir)]
        dirs: Vec<PathBuf>,
    },
}

#[derive(Subcommand)]
enum MissionCmd {
    /// Write the built-in demo mission as CSV.
    Demo {
        /// Output CSV file.
        #[arg(long)]
        out: PathBuf,
        /// Body: itokawa or bennu.
        #[arg(long, default_value = "itokawa", value_parser = ["itokawa", "bennu"])]
        body: String,
    },
}

#[derive(Subcommand)]
enum FacilityCmd {
    /// Print the built-in default facility (TOML).
    Default {
        /// Print it with a comment on every key (its unit and meaning), as examples/facility.toml.
        #[arg(long)]
        commented: bool,
    },
}

#[derive(Subcommand)]
enum ConstraintsCmd {
    /// Print the 161 constraint names, one per line.
    List,
}

fn finite<const N: usize>(v: &[f64], what: &str) -> Result<[f64; N]> {
    let a: [f64; N] = v
        .try_into()
        .map_err(|_| anyhow::anyhow!("{what}: expected {N} numbers, got {}", v.len()))?;
    if let Some(bad) = a.iter().find(|x| !x.is_finite()) {
        anyhow::bail!("{what}: every value must be a finite number, got {bad}");
    }
    Ok(a)
}

// ---- argument parsing and console helpers (issue 16) ----

/// The commented default facility, also shipped as `examples/facility.toml`.
const COMMENTED_FACILITY: &str = include_str!("../examples/facility.toml");

/// Explorer backends accepted by `--backend`.
const BACKENDS: [&str; 3] = ["auto", "gpu", "cpu"];

/// A length scale: `1/2000` or `0.0005`, finite, > 0 and at most 1 (the facility is smaller
/// than the mission). A value above 1 is refused with the reciprocal as a hint.
fn scale_arg(s: &str) -> Result<String, String> {
    let v = pipeline::parse_scale(s).map_err(|e| e.to_string())?;
    if v > 1.0 {
        return Err(format!(
            "a length scale is facility metres per mission metre and must be at most 1; did you mean 1/{}?",
            s.trim()
        ));
    }
    Ok(s.to_string())
}

/// A comma-separated list of [`scale_arg`]s.
fn scale_list_arg(s: &str) -> Result<String, String> {
    for part in s.split(',') {
        scale_arg(part)?;
    }
    Ok(s.to_string())
}

/// A grid `N1xN2xN3`, checked by the explorer's own parser.
fn grid_arg(s: &str) -> Result<String, String> {
    raffaello::explore::Grid::parse(s, 0.02).map_err(|e| e.to_string())?;
    Ok(s.to_string())
}

/// An angle or angular rate: a plain number is radians (per facility second for a rate); a
/// unit may be given: `165.8deg`, `165.8°`, `2.9rad`, `0.5deg/s`, `0.01rad/s`.
fn angle_arg(s: &str) -> Result<f64, String> {
    let t = s.trim();
    let (num, factor) = [
        ("deg/s", std::f64::consts::PI / 180.0),
        ("rad/s", 1.0),
        ("deg", std::f64::consts::PI / 180.0),
        ("°", std::f64::consts::PI / 180.0),
        ("rad", 1.0),
    ]
    .iter()
    .find_map(|(u, f)| t.strip_suffix(u).map(|n| (n.trim(), *f)))
    .unwrap_or((t, 1.0));
    let v: f64 = num
        .parse()
        .map_err(|_| format!("expected a number with an optional unit (deg, rad, deg/s, rad/s), got `{s}`"))?;
    if !v.is_finite() {
        return Err(format!("must be finite, got `{s}`"));
    }
    Ok(v * factor)
}

/// [`angle_arg`] that must be > 0.
fn positive_angle_arg(s: &str) -> Result<f64, String> {
    let v = angle_arg(s)?;
    if v <= 0.0 {
        return Err(format!("must be > 0, got `{s}`"));
    }
    Ok(v)
}

/// A whole number of at least `MIN`.
fn count_arg<const MIN: usize>(s: &str) -> Result<usize, String> {
    let v: usize = s
        .trim()
        .parse()
        .map_err(|_| format!("expected a whole number, got `{s}`"))?;
    if v < MIN {
        return Err(format!("must be at least {MIN}, got {v}"));
    }
    Ok(v)
}

/// An input file that exists (checked before any work starts).
fn existing_file(s: &str) -> Result<PathBuf, String> {
    let p = PathBuf::from(s);
    match std::fs::metadata(&p) {
        Ok(m) if m.is_file() => Ok(p),
        Ok(_) => Err(format!("{s}: not a file")),
        Err(e) => Err(format!("{s}: {e}")),
    }
}

/// A mission file that exists: `.csv`, or a `.toml` CCSDS manifest. A bare OEM/AEM gets a hint.
fn mission_file(s: &str) -> Result<PathBuf, String> {
    let p = existing_file(s)?;
    let ext = p
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "csv" | "toml" => Ok(p),
        "oem" | "aem" | "kvn" | "txt" => Err(format!(
            "{s}: a CCSDS OEM/AEM is one of the four files of a mission: name them (camera_oem, camera_aem, \
             target_aem, sun_oem) in a .toml manifest, as in examples/ccsds/mission.toml"
        )),
        _ => Err(format!(
            "{s}: unknown mission file type (expected .csv or a .toml CCSDS manifest)"
        )),
    }
}

/// An input folder that exists.
fn existing_dir(s: &str) -> Result<PathBuf, String> {
    let p = PathBuf::from(s);
    match std::fs::metadata(&p) {
        Ok(m) if m.is_dir() => Ok(p),
        Ok(_) => Err(format!("{s}: not a folder")),
        Err(e) => Err(format!("{s}: {e}")),
    }
}

/// The error and its causes joined by `: `, each printed once: a cause whose text its
/// predecessor already contains (an error that formats its source into its own message) is
/// skipped.
fn error_chain(e: &anyhow::Error) -> String {
    let mut parts: Vec<String> = Vec::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if parts.last().is_some_and(|p| p.contains(&text)) {
            continue;
        }
        parts.push(text);
    }
    parts.join(": ")
}

/// Mesa's loaders (probed by wgpu when a command looks for a GPU) print `XDG_RUNTIME_DIR is
/// invalid or not set` on headless machines. Point the variable at a private, empty folder when
/// it is unset or not a folder; returns that folder so that `main` removes it at the end.
fn quiet_gpu_loader() -> Option<PathBuf> {
    let valid = std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| std::path::Path::new(&d).is_dir());
    if valid {
        return None;
    }
    let dir = std::env::temp_dir().join(format!("raffaello-runtime-{}", std::process::id()));
    let mut b = std::fs::DirBuilder::new();
    #[cfg(unix)]
    std::os::unix::fs::DirBuilderExt::mode(&mut b, 0o700);
    b.create(&dir).ok()?;
    // Single-threaded here: nothing else reads the environment yet.
    std::env::set_var("XDG_RUNTIME_DIR", &dir);
    Some(dir)
}

/// Closing summary on stderr (stdout stays the command's data).
fn next_steps(text: &str) {
    eprintln!("done: {text}");
}

fn print_json(v: &serde_json::Value) {
    println!("{}", serde_json::to_string_pretty(v).expect("json"));
}

fn run(cli: Cli) -> Result<()> {
    match cli.cmd {
        Cmd::Demo { out, backend } => {
            let report = raffaello::pipeline::demo(&out, &backend).context("demo failed")?;
            println!("{report}");
            next_steps(&format!(
                "outputs in {o}/ (mission.csv, explore/, compare/, map/). Next: a dataset from the mapped legs:\n  raffaello dataset {o}/map --out {o}/dataset --every 10",
                o = out.display()
            ));
        }
        Cmd::Kin { cmd } => match cmd {
            KinCmd::Fk { q } => print_json(&pipeline::kin_fk(finite::<6>(&q, "joints")?)),
            KinCmd::Ik { pose } => print_json(&pipeline::kin_ik(finite::<7>(&pose, "pose")?)?),
            KinCmd::Jac { q } => print_json(&pipeline::kin_jac(finite::<6>(&q, "joints")?)),
        },
        Cmd::Mission { cmd } => match cmd {
            MissionCmd::Demo { out, body } => {
                let body: raffaello::mission::demo::Body = body.parse().map_err(|e| anyhow::anyhow!("{e}"))?;
                let (n, e) = pipeline::mission_demo(&out, body)?;
                println!("wrote {} ({n} samples, {e} injected events)", out.display());
            }
        },
        Cmd::Legs { mission, out } => {
            let table = pipeline::legs(&mission, &out)?;
            print!("{table}");
            println!("wrote {}/legs.json and {}/legs.png", out.display(), out.display());
            next_steps(&format!(
                "explore one leg: raffaello explore {} --leg ID --out DIR   (or map them all: raffaello map {} --out DIR)",
                mission.display(),
                mission.display()
            ));
        }
        Cmd::Facility {
            cmd: FacilityCmd::Default { commented },
        } => {
            if commented {
                print!("{}", COMMENTED_FACILITY)
            } else {
                print!("{}", raffaello::facility::Facility::default().to_toml())
            }
        }
        Cmd::Constraints {
            cmd: ConstraintsCmd::List,
        } => {
            for n in raffaello::constraints::names() {
                println!("{n}");
            }
        }
        Cmd::MapAt {
            mission,
            leg,
            x,
            scale,
            facility,
            higher_order,
            out,
        } => {
            let x = finite::<3>(&x, "--x")?;
            let scale = pipeline::parse_scale(&scale)?;
            let scheme = if higher_order {
                raffaello::mapping::DiffScheme::HigherOrder
            } else {
                raffaello::mapping::DiffScheme::Thesis
            };
            let r = pipeline::map_at(&mission, &leg, x, scale, facility.as_deref(), scheme, &out)?;
            print_json(&serde_json::to_value(&r)?);
            next_steps(&format!(
                "leg folder {o}/legs/{leg}/ (trajectory.csv, constraints.png, joints_robot*.png). Next:\n  raffaello snapshot {o} --leg {leg} --sample 0\n  raffaello dataset {o} --out DIR",
                o = out.display()
            ));
        }
        Cmd::Explore {
            mission,
            leg,
            scale,
            grid,
            x2_max,
            backend,
            downsample,
            compare_scales,
            facility,
            out,
        } => {
            let req = pipeline::ExploreRequest {
                mission,
                leg,
                scales: match compare_scales {
                    Some(list) => list
                        .split(',')
                        .map(pipeline::parse_scale)
                        .collect::<Result<Vec<_>, _>>()?,
                    None => vec![pipeline::parse_scale(&scale)?],
                },
                grid,
                x2_max,
                backend: backend.parse()?,
                downsample,
                facility,
                out,
            };
            let text = pipeline::explore_cmd(&req)?;
            print!("{text}");
            next_steps(&format!(
                "maps in {}/ (domain_x2_*.png, cost_x2_*.png, grid.csv). Next: map-at a best cell above, e.g.\n  raffaello map-at {} --leg {} --x X1 X2 X3 --scale S --out DIR",
                req.out.display(),
                req.mission.display(),
                req.leg
            ));
        }
        Cmd::Map {
            mission,
            scale,
            facility,
            downsample,
            backend,
            out,
        } => {
            let scale = pipeline::parse_scale(&scale)?;
            let text = pipeline::map_cmd(&mission, scale, facility.as_deref(), downsample, backend.parse()?, &out)?;
            print!("{text}");
            next_steps(&format!(
                "legs in {o}/legs/ and {o}/summary.json. Next:\n  raffaello dataset {o} --out DIR --every 10\n  raffaello snapshot {o} --leg ID --sample K",
                o = out.display()
            ));
        }
        Cmd::Snapshot { dir, leg, sample } => {
            let text = pipeline::snapshot(&dir, &leg, sample)?;
            print!("{text}");
        }
        Cmd::ValidateKinematics { out, poses } => print!("{}", pipeline::validate_kinematics(&out, poses)?),
        Cmd::Table { cmd } => match cmd {
            TableCmd::Scales { a, b } => print!("{}", pipeline::table_scales(&a, &b)?),
            TableCmd::Downsampling { full, downsampled } => {
                print!("{}", pipeline::table_downsampling(&full, &downsampled)?)
            }
            TableCmd::Fractions { dirs } => print!("{}", pipeline::table_fractions(&dirs)?),
        },
        Cmd::Dataset {
            map_dir,
            out,
            every,
            overlay,
            include_infeasible,
        } => {
            if every == 0 {
                anyhow::bail!("--every must be at least 1");
            }
            let opts = raffaello::dataset::ExportOptions {
                every,
                include_infeasible,
                render: raffaello::camera::RenderOptions {
                    centre_marker: overlay,
                    ..Default::default()
                },
                ..Default::default()
            };
            let s = raffaello::dataset::export_with(&map_dir, &out, &opts)?;
            print_json(&serde_json::to_value(&s)?);
            let skipped = if s.skipped_infeasible.is_empty() {
                String::new()
            } else {
                format!(
                    "\n  skipped (failed the constraint verdict; --include-infeasible exports them): {}",
                    s.skipped_infeasible.join(", ")
                )
            };
            next_steps(&format!(
                "{} frames in {o}/frames, labels in {o}/labels.json, camera in {o}/camera.json, jobs in {o}/jobs (placeholder pulse conversion: set [job] from the controller){skipped}",
                s.frames,
                o = out.display()
            ));
        }
    }
    Ok(())
}

fn main() {
    let cli = Cli::parse();
    let runtime_dir = quiet_gpu_loader();
    let result = run(cli);
    if let Some(d) = runtime_dir {
        let _ = std::fs::remove_dir(d);
    }
    if let Err(e) = result {
        eprintln!("error: {}", error_chain(&e));
        std::process::exit(2);
    }
}
