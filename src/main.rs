//! `raffaello` command line: parse arguments, call the library, print results or errors.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use raffaello::io::OutputSet;
use raffaello::limits;
use raffaello::pipeline;
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(
    name = "raffaello",
    version,
    about = "Map spacecraft proximity-operation trajectories into the RAFFAELLO two-robot testbed"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
    /// Replace a non-empty output folder (the whole set is replaced, never mixed).
    #[arg(long, global = true)]
    force: bool,
}

#[derive(Subcommand)]
enum Cmd {
    /// The built-in Itokawa mission at 1/2000 with the default facility, end to end.
    Demo {
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
        /// Explorer backend: auto, gpu or cpu.
        #[arg(long, default_value = "auto")]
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
        mission: PathBuf,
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
        mission: PathBuf,
        #[arg(long)]
        leg: String,
        /// x1 [rad], x2 [rad/s facility], x3 [-] in [0.2, 1].
        #[arg(long, num_args = 3, allow_negative_numbers = true, value_names = ["X1", "X2", "X3"])]
        x: Vec<f64>,
        /// Length scale, e.g. 1/2000.
        #[arg(long)]
        scale: String,
        #[arg(long)]
        facility: Option<PathBuf>,
        /// Use the higher-order finite-difference scheme for angular velocities.
        #[arg(long)]
        higher_order: bool,
        #[arg(long)]
        out: PathBuf,
    },
    /// Feasibility-domain explorer over (x1, x2, x3).
    Explore {
        mission: PathBuf,
        #[arg(long)]
        leg: String,
        /// Length scale, e.g. 1/2000 (ignored with --compare-scales).
        #[arg(long, default_value = "1/2000")]
        scale: String,
        /// Grid N1xN2xN3 over x1, x2, x3.
        #[arg(long, default_value = "72x3x33")]
        grid: String,
        /// Half-range of x2 [rad per facility second].
        #[arg(long, default_value_t = 0.02)]
        x2_max: f64,
        #[arg(long, default_value = "auto")]
        backend: String,
        /// Evaluate on M samples (both ends kept).
        #[arg(long)]
        downsample: Option<usize>,
        /// Comma-separated scales drawn side by side, e.g. 1/2000,1/669.
        #[arg(long)]
        compare_scales: Option<String>,
        #[arg(long)]
        facility: Option<PathBuf>,
        #[arg(long)]
        out: PathBuf,
    },
    /// Choose the lamp pose and robot 1's rail position of every leg (setup planner).
    Plan {
        /// Mission file (CSV or CCSDS manifest TOML).
        mission: PathBuf,
        /// Length scale, e.g. 1/2000.
        #[arg(long, default_value = "1/2000")]
        scale: String,
        /// Facility TOML (its [lamp_poses] and rail.candidates are the choices).
        #[arg(long)]
        facility: Option<PathBuf>,
        /// auto, gpu or cpu.
        #[arg(long, default_value = "auto")]
        backend: String,
        /// Also check the setups screening rejects on every sample (slower; reports how many
        /// it dropped).
        #[arg(long)]
        audit: bool,
        /// Output folder: plan.json, plan.md, plan_top.png.
        #[arg(long)]
        out: PathBuf,
    },
    /// Map every leg: explore, seed, refine (SQP), slice, validate.
    Map {
        mission: PathBuf,
        #[arg(long, default_value = "1/2000")]
        scale: String,
        #[arg(long)]
        facility: Option<PathBuf>,
        /// A plan.json from `raffaello plan`: each leg's lamp pose and rail position.
        #[arg(long)]
        plan: Option<PathBuf>,
        #[arg(long)]
        downsample: Option<usize>,
        #[arg(long, default_value = "auto")]
        backend: String,
        #[arg(long)]
        out: PathBuf,
    },
    /// Render the digital twin of a mapped leg at one sample.
    Snapshot {
        /// Folder written by `map` or `map-at`.
        dir: PathBuf,
        #[arg(long)]
        leg: String,
        #[arg(long)]
        sample: usize,
    },
    /// FK(IK) on random poses and the thesis' IVK integration check.
    ValidateKinematics {
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value_t = 100_000)]
        poses: usize,
    },
    /// Markdown tables comparing two `map` runs.
    Table {
        #[command(subcommand)]
        cmd: TableCmd,
    },
    /// Synthetic frames, labels, pose lists and robot job files from a mapped folder.
    Dataset {
        map_dir: PathBuf,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value_t = 1)]
        every: usize,
        /// Write the coordinated INFORM jobs (robot/) even with placeholder pulse calibration.
        #[arg(long)]
        allow_placeholder_pulses: bool,
    },
    /// Timed joint trajectories (ROS JointTrajectory YAML, CSV) and the coordinated INFORM job
    /// of every mapped piece.
    Robot {
        map_dir: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Camera trigger every K samples.
        #[arg(long, default_value_t = 1)]
        every: usize,
        /// Write the INFORM jobs (marked DO NOT RUN) even with placeholder pulse calibration.
        #[arg(long)]
        allow_placeholder_pulses: bool,
    },
    /// A self-contained HTML page per mapped piece that replays it in 3-D (and an animated PNG of
    /// its synthetic frames when --dataset is given).
    View {
        map_dir: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Only this piece (folder name under legs/).
        #[arg(long)]
        leg: Option<String>,
        /// A folder written by `raffaello dataset` (camera-image inset, frame animation).
        #[arg(long)]
        dataset: Option<PathBuf>,
    },
    /// The whole cell (two GP12, the rail, lamp, cage, camera, mockup mount) as one URDF.
    Urdf {
        #[arg(long)]
        facility: Option<PathBuf>,
        /// Also add the mockup at this length scale (e.g. 1/2000) as the link `r2_mockup` (the
        /// target frame T of a northern-hemisphere leg: plug on the south pole).
        #[arg(long)]
        scale: Option<String>,
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Subcommand)]
enum KinCmd {
    /// Flange (tool0) pose in base_link for joints Q1..Q6 [rad].
    Fk {
        #[arg(num_args = 6, allow_negative_numbers = true)]
        q: Vec<f64>,
    },
    /// Every IK solution for position X Y Z [m] and quaternion QW QX QY QZ.
    Ik {
        #[arg(num_args = 7, allow_negative_numbers = true)]
        pose: Vec<f64>,
    },
    /// Geometric Jacobian and manipulability indicators for joints Q1..Q6 [rad].
    Jac {
        #[arg(num_args = 6, allow_negative_numbers = true)]
        q: Vec<f64>,
    },
}

#[derive(Subcommand)]
enum TableCmd {
    /// Two scales (e.g. 1/2000 and 1/669): per leg status, x, cost, worst constraint, time.
    Scales { a: PathBuf, b: PathBuf },
    /// Full against downsampled (thesis table 2).
    Downsampling { full: PathBuf, downsampled: PathBuf },
    /// Feasible fractions from `explore --compare-scales` folders, one per leg.
    Fractions { dirs: Vec<PathBuf> },
}

#[derive(Subcommand)]
enum MissionCmd {
    /// Write the built-in demo mission as CSV.
    Demo {
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value = "itokawa")]
        body: String,
    },
}

#[derive(Subcommand)]
enum FacilityCmd {
    /// Print the built-in default facility (TOML).
    Default,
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

/// Most poses `validate-kinematics --poses` takes.
const MAX_POSES: usize = 10_000_000;

fn print_json(v: &serde_json::Value) {
    println!("{}", serde_json::to_string_pretty(v).expect("json"));
}

/// The error and its causes on one line, each cause once (a cause whose text the message
/// already contains, such as the OS error inside an I/O message, is not repeated).
fn error_text(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for c in e.chain() {
        let s = c.to_string();
        if out.contains(&s) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&s);
    }
    out
}

/// Run `f` on the staging folder of the output set `out`, then commit it (transactional
/// output, [`raffaello::io::OutputSet`]); text the command returns names the final folder.
fn in_output_set<T>(out: &Path, force: bool, f: impl FnOnce(&Path) -> Result<T>) -> Result<(T, OutputSet)> {
    let set = OutputSet::begin(out, force)?;
    let v = f(set.path())?;
    Ok((v, set))
}

fn run(cli: Cli) -> Result<()> {
    let force = cli.force;
    match cli.cmd {
        Cmd::Demo { out, backend } => {
            let (report, set) = in_output_set(&out, force, |o| {
                raffaello::pipeline::demo(o, &backend).context("demo failed")
            })?;
            let report = set.final_text(&report);
            set.commit()?;
            println!("{report}");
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
            let (table, set) = in_output_set(&out, force, |o| Ok(pipeline::legs(&mission, o)?))?;
            set.commit()?;
            print!("{table}");
            println!("wrote {}/legs.json and {}/legs.png", out.display(), out.display());
        }
        Cmd::Facility {
            cmd: FacilityCmd::Default,
        } => print!("{}", raffaello::facility::Facility::default().to_toml()),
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
            let scale = limits::check_scale(pipeline::parse_scale(&scale)?, "--scale")?;
            let scheme = if higher_order {
                raffaello::mapping::DiffScheme::HigherOrder
            } else {
                raffaello::mapping::DiffScheme::Thesis
            };
            let (mut r, set) = in_output_set(&out, force, |o| {
                Ok(pipeline::map_at(
                    &mission,
                    &leg,
                    x,
                    scale,
                    facility.as_deref(),
                    scheme,
                    o,
                )?)
            })?;
            // The report names the final folder, not the staging one.
            let staged = r.folder.clone();
            r.folder = set.final_path(&staged);
            raffaello::io::write_json(&staged.join("solution.json"), &r)?;
            set.commit()?;
            print_json(&serde_json::to_value(&r)?);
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
            limits::check_grid(&grid)?;
            let downsample = limits::check_downsample(downsample)?;
            let scales = match compare_scales {
                Some(list) => list
                    .split(',')
                    .map(|s| Ok(limits::check_scale(pipeline::parse_scale(s)?, "--compare-scales")?))
                    .collect::<Result<Vec<_>>>()?,
                None => vec![limits::check_scale(pipeline::parse_scale(&scale)?, "--scale")?],
            };
            let backend = backend.parse()?;
            let (text, set) = in_output_set(&out, force, |o| {
                let req = pipeline::ExploreRequest {
                    mission,
                    leg,
                    scales,
                    grid,
                    x2_max,
                    backend,
                    downsample,
                    facility,
                    out: o.to_path_buf(),
                };
                Ok(pipeline::explore_cmd(&req)?)
            })?;
            let text = set.final_text(&text);
            set.commit()?;
            print!("{text}");
        }
        Cmd::Plan {
            mission,
            scale,
            facility,
            backend,
            audit,
            out,
        } => {
            let scale = limits::check_scale(pipeline::parse_scale(&scale)?, "--scale")?;
            let backend = backend.parse()?;
            let (text, set) = in_output_set(&out, force, |o| {
                Ok(pipeline::plan_cmd(&mission, scale, facility.as_deref(), backend, audit, o)?)
            })?;
            let text = set.final_text(&text);
            set.commit()?;
            print!("{text}");
        }
        Cmd::Map {
            mission,
            scale,
            facility,
            plan,
            downsample,
            backend,
            out,
        } => {
            let scale = limits::check_scale(pipeline::parse_scale(&scale)?, "--scale")?;
            let downsample = limits::check_downsample(downsample)?;
            let backend = backend.parse()?;
            let (text, set) = in_output_set(&out, force, |o| {
                Ok(pipeline::map_cmd(
                    &mission,
                    scale,
                    facility.as_deref(),
                    plan.as_deref(),
                    downsample,
                    backend,
                    o,
                )?)
            })?;
            let text = set.final_text(&text);
            set.commit()?;
            print!("{text}");
        }
        Cmd::Snapshot { dir, leg, sample } => {
            let text = pipeline::snapshot(&dir, &leg, sample)?;
            print!("{text}");
        }
        Cmd::ValidateKinematics { out, poses } => {
            if !(1..=MAX_POSES).contains(&poses) {
                anyhow::bail!("--poses: {poses} must lie in 1..={MAX_POSES}");
            }
            let (text, set) = in_output_set(&out, force, |o| Ok(pipeline::validate_kinematics(o, poses)?))?;
            let text = set.final_text(&text);
            set.commit()?;
            print!("{text}");
        }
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
            allow_placeholder_pulses,
        } => {
            if every == 0 {
                anyhow::bail!("--every must be at least 1");
            }
            let (s, set) = in_output_set(&out, force, |o| Ok(raffaello::dataset::export(&map_dir, o, every)?))?;
            set.commit()?;
            print_json(&serde_json::to_value(&s)?);
            let policy = if allow_placeholder_pulses {
                raffaello::robot_export::JobPolicy::AllowPlaceholder
            } else {
                raffaello::robot_export::JobPolicy::SkipPlaceholder
            };
            let r = raffaello::robot_export::export_all(&map_dir, &out.join("robot"), every, policy)?;
            if let Some(why) = &r.jobs_skipped {
                eprintln!("note: coordinated INFORM jobs not written: {why}");
            }
        }
        Cmd::Robot {
            map_dir,
            out,
            every,
            allow_placeholder_pulses,
        } => {
            if every == 0 {
                anyhow::bail!("--every must be at least 1");
            }
            let policy = if allow_placeholder_pulses {
                raffaello::robot_export::JobPolicy::AllowPlaceholder
            } else {
                raffaello::robot_export::JobPolicy::Require
            };
            let r = raffaello::robot_export::export_all(&map_dir, &out, every, policy)?;
            print_json(&serde_json::to_value(&r)?);
        }
        Cmd::View {
            map_dir,
            out,
            leg,
            dataset,
        } => {
            let r = raffaello::view::view_cmd(&map_dir, leg.as_deref(), dataset.as_deref(), &out)?;
            print_json(&serde_json::to_value(&r)?);
        }
        Cmd::Urdf { facility, scale, out } => {
            let fac = pipeline::load_facility(facility.as_deref())?;
            let mockup = match scale {
                Some(s) => Some(raffaello::urdf::MockupPlacement {
                    scale: pipeline::parse_scale(&s)?,
                    hemisphere: 1.0,
                }),
                None => None,
            };
            let path = raffaello::urdf::write(&fac, mockup.as_ref(), &out)?;
            println!("wrote {}", path.display());
        }
    }
    Ok(())
}

fn main() {
    let cli = Cli::parse();
    raffaello::io::install_signal_cleanup();
    if let Err(e) = run(cli) {
        eprintln!("error: {}", error_text(&e));
        std::process::exit(2);
    }
}

/// Fuzzing of the argument parser: proptest-driven mutations of the argument vectors in
/// `tests/data/fuzz/cli/args.txt` (arguments replaced, inserted, deleted, duplicated or
/// byte-mutated, with boundary tokens), parsed with `try_parse_from`; what parses then goes
/// through the same value checks as `run` (limits, finite numbers, scales). Executions per run:
/// `RAFFAELLO_FUZZ_CASES` (default 3000); `scripts/fuzz.sh` runs many more.
#[cfg(test)]
mod fuzz_args {
    use super::*;
    use proptest::prelude::*;
    use proptest::test_runner::{Config, TestRunner};

    const SEEDS: &str = include_str!("../tests/data/fuzz/cli/args.txt");
    const TOKENS: &[&str] = &[
        "--out",
        "--force",
        "--grid",
        "0x0x0",
        "4294967296x4294967296x1",
        "5000x500x500",
        "--scale",
        "1e300",
        "nan",
        "-inf",
        "inf",
        "--x",
        "--",
        "-",
        "",
        "--downsample",
        "0",
        "1",
        "18446744073709551616",
        "-1",
        "--leg",
        "--help",
        "--version",
        "é",
        "\u{0}",
        "=",
        "--out=",
        "map",
        "explore",
        "kin",
        "fk",
        "ik",
        "--compare-scales",
        ",,",
        "1/0",
        "--poses",
        "--every",
        "--sample",
        "--backend",
        "gpu",
        "--x2-max",
        "1e308",
    ];

    /// The value checks `run` applies before doing any work.
    fn check_values(cli: &Cli) {
        match &cli.cmd {
            Cmd::Kin { cmd } => {
                let _ = match cmd {
                    KinCmd::Fk { q } | KinCmd::Jac { q } => finite::<6>(q, "joints").map(|_| ()),
                    KinCmd::Ik { pose } => finite::<7>(pose, "pose").map(|_| ()),
                };
            }
            Cmd::MapAt { x, scale, .. } => {
                let _ = finite::<3>(x, "--x");
                if let Ok(s) = pipeline::parse_scale(scale) {
                    let _ = limits::check_scale(s, "--scale");
                }
            }
            Cmd::Explore {
                grid,
                scale,
                downsample,
                compare_scales,
                x2_max,
                ..
            } => {
                if let Ok(n) = limits::check_grid(grid) {
                    let _ = raffaello::explore::Grid::new(n[0], n[1], n[2], *x2_max);
                }
                let _ = limits::check_downsample(*downsample);
                for s in std::iter::once(scale.as_str()).chain(compare_scales.iter().flat_map(|c| c.split(','))) {
                    if let Ok(v) = pipeline::parse_scale(s) {
                        let _ = limits::check_scale(v, "--scale");
                    }
                }
            }
            Cmd::Map { scale, downsample, .. } => {
                let _ = pipeline::parse_scale(scale).map(|s| limits::check_scale(s, "--scale"));
                let _ = limits::check_downsample(*downsample);
            }
            Cmd::Mission {
                cmd: MissionCmd::Demo { body, .. },
            } => {
                let _ = body.parse::<raffaello::mission::demo::Body>();
            }
            _ => {}
        }
    }

    fn apply(mut argv: Vec<String>, muts: &[(u8, usize, usize, u8)]) -> Vec<String> {
        for &(kind, pos, tok, byte) in muts {
            let n = argv.len();
            let at = if n == 0 { 0 } else { pos % n };
            let t = TOKENS[tok].to_string();
            match kind {
                0 if n > 0 => argv[at] = t,
                1 => argv.insert(pos % (n + 1), t),
                2 if n > 0 => {
                    argv.remove(at);
                }
                3 if n > 0 => {
                    let mut s: Vec<char> = argv[at].chars().collect();
                    let i = (pos / 7) % (s.len() + 1);
                    s.insert(i, byte as char);
                    argv[at] = s.into_iter().collect();
                }
                4 if n > 0 => {
                    let a = argv[at].clone();
                    argv.insert(at, a);
                }
                _ => {}
            }
        }
        argv
    }

    #[test]
    fn fuzz_cli_parser() {
        let seeds: Vec<Vec<String>> = SEEDS
            .lines()
            .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
            .map(|l| l.split(' ').map(String::from).collect())
            .collect();
        for s in &seeds {
            let cli = Cli::try_parse_from(std::iter::once("raffaello".to_string()).chain(s.clone()))
                .unwrap_or_else(|e| panic!("seed {s:?} must parse: {e}"));
            check_values(&cli);
        }
        let cases = std::env::var("RAFFAELLO_FUZZ_CASES")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(3000);
        let mut runner = TestRunner::new(Config {
            cases,
            failure_persistence: None,
            ..Config::default()
        });
        let parsed = std::cell::Cell::new(0u64);
        let t0 = std::time::Instant::now();
        let strat = (
            any::<usize>(),
            prop::collection::vec((0u8..5, any::<usize>(), 0..TOKENS.len(), any::<u8>()), 1..4),
        );
        let result = runner.run(&strat, |(k, muts)| {
            let argv = apply(seeds[k % seeds.len()].clone(), &muts);
            match Cli::try_parse_from(std::iter::once("raffaello".to_string()).chain(argv)) {
                Ok(cli) => {
                    parsed.set(parsed.get() + 1);
                    check_values(&cli);
                }
                Err(e) => {
                    let _ = e.render().to_string();
                }
            }
            Ok(())
        });
        if let Err(e) = result {
            panic!("fuzz cli: finding: {e}");
        }
        println!(
            "fuzz cli: {cases} executions, {} parsed, {} rejected by the parser, 0 panics, {:.1} s",
            parsed.get(),
            cases as u64 - parsed.get(),
            t0.elapsed().as_secs_f64()
        );
    }
}
