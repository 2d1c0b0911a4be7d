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
    /// Map every leg: explore, seed, refine (SQP), slice, validate.
    Map {
        mission: PathBuf,
        #[arg(long, default_value = "1/2000")]
        scale: String,
        #[arg(long)]
        facility: Option<PathBuf>,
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

fn print_json(v: &serde_json::Value) {
    println!("{}", serde_json::to_string_pretty(v).expect("json"));
}

fn run(cli: Cli) -> Result<()> {
    match cli.cmd {
        Cmd::Demo { out, backend } => {
            let report = raffaello::pipeline::demo(&out, &backend).context("demo failed")?;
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
            let table = pipeline::legs(&mission, &out)?;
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
            let scale = pipeline::parse_scale(&scale)?;
            let scheme = if higher_order {
                raffaello::mapping::DiffScheme::HigherOrder
            } else {
                raffaello::mapping::DiffScheme::Thesis
            };
            let r = pipeline::map_at(&mission, &leg, x, scale, facility.as_deref(), scheme, &out)?;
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
            allow_placeholder_pulses,
        } => {
            if every == 0 {
                anyhow::bail!("--every must be at least 1");
            }
            let s = raffaello::dataset::export(&map_dir, &out, every)?;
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
    if let Err(e) = run(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}
