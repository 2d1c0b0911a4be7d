//! The raw command line (`clap`): every command, its flags and their value parsers (typed at
//! the flag: [`Backend`], grid shapes, scales as `f64`, [`Body`], existing files and folders),
//! and [`parse`], the one step from the raw flags to the typed [`Args`] of [`super::typed`].
//! Units as documented per flag: lengths [m], angles [rad] (or with a unit: `deg`, `rad`,
//! `deg/s`, `rad/s`), scales [facility m per mission m].

use super::typed::{self, Args, Command, Kin, Table};
use anyhow::Result;
use clap::{Parser, Subcommand};
use raffaello::explore::{Backend, Grid};
use raffaello::limits;
use raffaello::mapping::DiffScheme;
use raffaello::mission::demo::Body;
use std::path::PathBuf;

use super::values::*;

#[derive(Parser)]
#[command(
    name = "raffaello",
    version,
    about = "Map spacecraft proximity-operation trajectories into the RAFFAELLO two-robot testbed"
)]
pub struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
    /// Replace a non-empty output folder (the whole set is replaced, never mixed).
    #[arg(long, global = true)]
    force: bool,
    /// Print the command's machine-readable report (JSON) as the whole of stdout instead of the
    /// human summary and verdict line (which go to stderr); refused by the commands whose
    /// output is CSV, TOML, Markdown, PNG or URDF (demo, mission, facility, table, snapshot, urdf).
    #[arg(long, global = true)]
    json: bool,
}

#[derive(Subcommand)]
enum Cmd {
    /// The built-in Itokawa mission at 1/2000 with the default facility, end to end.
    Demo {
        /// Output folder (created; a previous demo's folder is replaced whole, so the demo runs
        /// twice in a row; any other non-empty folder needs --force).
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
        /// Explorer backend: auto (times both on a short probe, keeps the faster), gpu (any wgpu adapter) or cpu.
        #[arg(long, default_value = "auto", value_parser = backend_arg())]
        backend: Backend,
    },
    /// Arm kinematics: the GP12, the preset --arm names, or the arm of --facility's robots (JSON
    /// on stdout; radians and metres).
    Kin {
        /// The arm: a built-in preset (`kin arms` lists them).
        #[arg(long, global = true, default_value = "gp12", value_parser = arm_preset)]
        arm: String,
        /// A facility TOML: its robots' arm instead of --arm (a preset it names, or an arm it
        /// describes in `[arms.<key>]`; `kin arms` then lists the file's arms after the presets).
        #[arg(long, global = true, value_parser = existing_file, conflicts_with = "arm")]
        facility: Option<PathBuf>,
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
        /// Target body of a mission that names none (a camera inside it is refused as a units
        /// error): itokawa, bennu, semi-axes "A B C" [m] or an OBJ path (a mission file's own
        /// `body` / `# body:` wins; a different one is an error).
        #[arg(long)]
        body: Option<String>,
        /// OBJ shape model of the target (its semi-axes from the model unless --body gives them).
        #[arg(long, value_parser = existing_file)]
        shape: Option<PathBuf>,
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
              value_names = ["X1", "X2", "X3"], value_parser = angle_with_unit_arg)]
        x: Vec<AngleArg>,
        /// Length scale dL [facility m per mission m], at most 1: 1/2000 or 0.0005.
        #[arg(long, value_parser = scale_arg)]
        scale: f64,
        /// Facility TOML (every key optional; see `raffaello facility default --commented`).
        #[arg(long, value_parser = existing_file)]
        facility: Option<PathBuf>,
        /// Target body of a mission that names none: itokawa, bennu, semi-axes "A B C" [m] or an
        /// OBJ path (a mission file's own `body` / `# body:` wins; a different one is an error).
        #[arg(long)]
        body: Option<String>,
        /// OBJ shape model of the target (its semi-axes from the model unless --body gives them).
        #[arg(long, value_parser = existing_file)]
        shape: Option<PathBuf>,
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
        scale: f64,
        /// Grid N1xN2xN3 [cells] over x1 [-pi, pi), x2 [-x2_max, x2_max], x3 [0.2, 1].
        #[arg(long, default_value = "72x3x33", value_parser = grid_arg)]
        grid: [usize; 3],
        /// Half-range of x2 [rad per facility second, or with a unit: 1.1deg/s].
        #[arg(long, default_value = "0.02", value_parser = nonnegative_angle_arg)]
        x2_max: f64,
        /// Explorer backend: auto (times both on a short probe, keeps the faster), gpu (any wgpu adapter) or cpu.
        #[arg(long, default_value = "auto", value_parser = backend_arg())]
        backend: Backend,
        /// Evaluate on M samples of the leg [samples, >= 2; both ends kept].
        #[arg(long, value_parser = count_arg::<2>)]
        downsample: Option<usize>,
        /// Comma-separated length scales drawn side by side with one colour range, e.g. 1/2000,1/669.
        #[arg(long, value_delimiter = ',', value_parser = scale_arg)]
        compare_scales: Option<Vec<f64>>,
        /// Evaluate adaptively: a lattice every 8 cells refined near the feasibility boundary and
        /// the cost minimum; settled cells keep their box's verdict (grey in the maps, absent from
        /// grid.csv).
        #[arg(long)]
        adaptive: bool,
        /// Facility TOML (every key optional; see `raffaello facility default --commented`); a
        /// mapped leg's own `legs/ID/facility.toml` explores on that leg's setup.
        #[arg(long, value_parser = existing_file)]
        facility: Option<PathBuf>,
        /// Target body of a mission that names none: itokawa, bennu, semi-axes "A B C" [m] or an
        /// OBJ path (a mission file's own `body` / `# body:` wins; a different one is an error).
        #[arg(long)]
        body: Option<String>,
        /// OBJ shape model of the target (its semi-axes from the model unless --body gives them).
        #[arg(long, value_parser = existing_file)]
        shape: Option<PathBuf>,
        /// A plan.json from `raffaello plan`: explore on the leg's planned lamp pose and rail (as
        /// `map --plan` maps it). With --compare-scales, one --plan per scale.
        #[arg(long, value_parser = existing_file)]
        plan: Vec<PathBuf>,
        /// A folder written by `map` or `map-at`: mark the leg's mapped optimum on the maps.
        #[arg(long, value_parser = existing_dir)]
        map: Option<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Choose the lamp pose and the rail position of every leg (setup planner).
    Plan {
        /// Mission file: CSV, or a CCSDS manifest (.toml) naming OEM/AEM files.
        #[arg(value_parser = mission_file)]
        mission: PathBuf,
        /// Length scale dL [facility m per mission m], at most 1: 1/2000 or 0.0005.
        #[arg(long, default_value = "1/2000", value_parser = scale_arg)]
        scale: f64,
        /// Facility TOML: its [lamp_poses] and rail.candidates are the choices [m].
        #[arg(long, value_parser = existing_file)]
        facility: Option<PathBuf>,
        /// Explorer backend: auto (times both on a short probe, keeps the faster), gpu (any wgpu adapter) or cpu.
        #[arg(long, default_value = "auto", value_parser = backend_arg())]
        backend: Backend,
        /// Also check the setups screening rejects on every sample (slower; reports how many
        /// it dropped).
        #[arg(long)]
        audit: bool,
        /// Curves for the free DOFs: K coefficients per curve (1..=8); a leg no setup maps with
        /// lines is refined with curves on its least-violating setups; 0 = lines only.
        #[arg(long, default_value_t = 0)]
        curves: usize,
        /// Which DOFs follow curves with --curves: rotation, distance, rail (comma-separated) or all.
        #[arg(long, default_value = "all")]
        curve_dofs: String,
        /// For a leg no lamp pose maps: refine its N least-violating family poses on a lattice
        /// three times finer than the family's steps (up to N refined poses join the
        /// candidates); 0 = the family's own lattice only.
        #[arg(long, default_value_t = 3)]
        lamp_refine: usize,
        /// Target body of a mission that names none: itokawa, bennu, semi-axes "A B C" [m] or an
        /// OBJ path (a mission file's own `body` / `# body:` wins; a different one is an error).
        #[arg(long)]
        body: Option<String>,
        /// OBJ shape model of the target (its semi-axes from the model unless --body gives them).
        #[arg(long, value_parser = existing_file)]
        shape: Option<PathBuf>,
        /// Output folder: plan.json, plan.md, plan_top.png.
        #[arg(long)]
        out: PathBuf,
    },
    /// Each leg's frontier: the dL interval(s) on which the planner maps it whole (log scan,
    /// each boundary bisected to 1 %) and the smallest time scale dT of its joint speeds.
    Frontier {
        /// Mission file: CSV, or a CCSDS manifest (.toml) naming OEM/AEM files.
        #[arg(value_parser = mission_file)]
        mission: PathBuf,
        /// Smallest scanned length scale dL.
        #[arg(long, default_value = "1/10000", value_parser = scale_arg)]
        from: f64,
        /// Largest scanned length scale dL.
        #[arg(long, default_value = "1/200", value_parser = scale_arg)]
        to: f64,
        /// Log-spaced scan points (1/2000 and 1/669 are added).
        #[arg(long, default_value_t = 13)]
        steps: usize,
        /// Facility TOML: its [lamp_poses] and rail.candidates are the planner's choices [m].
        #[arg(long, value_parser = existing_file)]
        facility: Option<PathBuf>,
        /// Explorer backend: auto, gpu or cpu.
        #[arg(long, default_value = "auto", value_parser = backend_arg())]
        backend: Backend,
        /// Target body of a mission that names none (as for `plan`).
        #[arg(long)]
        body: Option<String>,
        /// OBJ shape model of the target.
        #[arg(long, value_parser = existing_file)]
        shape: Option<PathBuf>,
        /// Output folder: frontier.json, frontier.csv, frontier.md, frontier.png.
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
        scale: f64,
        /// Facility TOML (every key optional; see `raffaello facility default --commented`).
        #[arg(long, value_parser = existing_file)]
        facility: Option<PathBuf>,
        /// A plan.json from `raffaello plan`: each leg's lamp pose and rail position.
        #[arg(long, value_parser = existing_file)]
        plan: Option<PathBuf>,
        /// Solve on M samples per leg [samples, >= 2; both ends kept], validate on all.
        #[arg(long, value_parser = count_arg::<2>)]
        downsample: Option<usize>,
        /// Curves for the free DOFs: K coefficients per curve (1..=8), tried on every leg or
        /// piece the lines do not map, before the slicer cuts it; 0 = lines only.
        #[arg(long, default_value_t = 0)]
        curves: usize,
        /// Which DOFs follow curves with --curves: rotation, distance, rail (comma-separated) or all.
        #[arg(long, default_value = "all")]
        curve_dofs: String,
        /// Target body of a mission that names none: itokawa, bennu, semi-axes "A B C" [m] or an
        /// OBJ path (a mission file's own `body` / `# body:` wins; a different one is an error).
        #[arg(long)]
        body: Option<String>,
        /// OBJ shape model of the target (its semi-axes from the model unless --body gives them).
        #[arg(long, value_parser = existing_file)]
        shape: Option<PathBuf>,
        /// Explorer backend: auto (times both on a short probe, keeps the faster), gpu (any wgpu adapter) or cpu.
        #[arg(long, default_value = "auto", value_parser = backend_arg())]
        backend: Backend,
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
        /// Output folder: snapshot_ID_K.png (the mapped folder is only read).
        #[arg(long)]
        out: PathBuf,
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
        /// Write the coordinated INFORM jobs (robot/) even with placeholder pulse calibration.
        #[arg(long)]
        allow_placeholder_pulses: bool,
        /// Draw the projected target centre (red cross) on the frames; off for training images.
        #[arg(long)]
        overlay: bool,
        /// Also export pieces whose joint solution violates a constraint (flagged in the labels).
        #[arg(long)]
        include_infeasible: bool,
        /// Export even when a leg's mockup is not the mission's body (summary.json `body`).
        #[arg(long)]
        allow_body_mismatch: bool,
        /// No LED fiducials: frames without the white dots, labels without LED entries.
        #[arg(long)]
        no_leds: bool,
        /// The target body when the map's mission names none: the mockup the pieces were
        /// mapped with (itokawa, bennu, semi-axes "A B C" [m] or an OBJ path); another body
        /// needs a new map.
        #[arg(long)]
        body: Option<String>,
        /// Accept the facility's mockup as the body of a mission that names none (said in
        /// summary.json `body_assumed` and on the first line of setup_steps.md).
        #[arg(long)]
        assume_body: bool,
        /// The scene of the frames: `mockup` (the mockup and its dots, as always) or `full` (also
        /// the plug, robot 2's links, the cage and the lamp). Masks are written for both.
        #[arg(long, default_value = "mockup", value_parser = scene_arg())]
        scene: raffaello::scene::SceneKind,
        /// Drop frames whose asteroid silhouette is hidden by more than this fraction (plug,
        /// dots, arm) [0..1]; frames above the facility's `[images] occlusion_threshold` are
        /// flagged either way.
        #[arg(long, value_parser = fraction_arg)]
        max_occlusion: Option<f64>,
    },
    /// The lab's photos cleaned of the plug, the dots, the arm, the cage and the lamp: masks from
    /// the recorded joints, the removal mask, the cleaned photo and the relabelled labels.
    Clean {
        /// Folder written by `map` or `map-at` (reads MAP_DIR/legs/*/).
        #[arg(value_parser = existing_dir)]
        map_dir: PathBuf,
        /// The recording `relabel` reads: `time` [s since the piece's first sample], r1_rail [m]
        /// and r1_joint_1_s … r2_joint_6_t [rad].
        #[arg(long, value_parser = existing_file)]
        joints: PathBuf,
        /// The lab's photos, named by frame (`<leg>_<sample:05>.png`).
        #[arg(long, value_parser = existing_dir)]
        photos: PathBuf,
        /// The dataset of the same map: its camera.json and labels/.
        #[arg(long, value_parser = existing_dir)]
        dataset: PathBuf,
        /// The photographed piece (needed when MAP_DIR holds several).
        #[arg(long)]
        leg: Option<String>,
        /// Output folder: masks/, removal/, cleaned/, labels/, labels.json, summary.json.
        #[arg(long)]
        out: PathBuf,
    },
    /// Timed joint trajectories (ROS JointTrajectory YAML, CSV) and the coordinated INFORM job
    /// of every mapped piece.
    Robot {
        /// Folder written by `map` or `map-at` (reads MAP_DIR/legs/*/).
        #[arg(value_parser = existing_dir)]
        map_dir: PathBuf,
        /// Output folder: per piece ID.yaml (coordinated; one JointTrajectory per goal:
        /// approach, run, return), ID_r1.yaml, ID_r2.yaml, ID_joints.csv, ID_run.json,
        /// ID_rehearsal.{json,md,png}, ID.JBI (a run that is not runnable in not_runnable/);
        /// setup_steps.md, summary.json.
        #[arg(long)]
        out: PathBuf,
        /// Camera trigger every K samples [samples, >= 1]. The run's goal (MotoROS2 takes at most
        /// 200 points: [motion] max_goal_points) carries the knots the knot tolerance needs;
        /// frames between knots are held to that tolerance.
        #[arg(long, default_value_t = 1, value_parser = count_arg::<1>)]
        every: usize,
        /// Write the INFORM jobs (marked DO NOT RUN) even with placeholder pulse calibration.
        #[arg(long)]
        allow_placeholder_pulses: bool,
        /// Write ROS 1 messages (`header.seq`, `{secs, nsecs}`) instead of ROS 2.
        #[arg(long)]
        ros1: bool,
        /// Write pieces whose motion check or rehearsal violates a row as runnable all the same.
        #[arg(long)]
        export_violating: bool,
        /// The target body when the map's mission names none: the mockup the pieces were
        /// mapped with (itokawa, bennu, semi-axes "A B C" [m] or an OBJ path); another body
        /// needs a new map.
        #[arg(long)]
        body: Option<String>,
        /// Accept the facility's mockup as the body of a mission that names none (said in
        /// summary.json `body_assumed` and on the first line of setup_steps.md).
        #[arg(long)]
        assume_body: bool,
    },
    /// Labels from what the robots did: joint states recorded at the triggers (CSV: `time` and
    /// the URDF joint names) through FK, against the planned labels, in mm and degrees per frame.
    Relabel {
        /// Folder written by `map` or `map-at` (reads MAP_DIR/legs/*/).
        #[arg(value_parser = existing_dir)]
        map_dir: PathBuf,
        /// The recording: `time` [s since the piece's first sample], r1_rail [m] and
        /// r1_joint_1_s … r2_joint_6_t [rad] (a /joint_states export).
        #[arg(long, value_parser = existing_file)]
        joints: PathBuf,
        /// The recorded piece (needed when MAP_DIR holds several).
        #[arg(long)]
        leg: Option<String>,
        /// A dataset folder of the same map: its labels at the recorded frames are written again
        /// with the recorded poses into OUT/labels/ (the dataset itself is not touched).
        #[arg(long, value_parser = existing_dir)]
        dataset: Option<PathBuf>,
        /// Output folder: relabel.csv, summary.json (and labels/, labels.json with --dataset).
        #[arg(long)]
        out: PathBuf,
    },
    /// A self-contained HTML page per mapped piece that replays it in 3-D (and an animated PNG of
    /// its synthetic frames when --dataset is given).
    View {
        /// Folder written by `map` or `map-at` (reads MAP_DIR/legs/*/).
        #[arg(value_parser = existing_dir)]
        map_dir: PathBuf,
        /// Output folder: one self-contained HTML page per mapped piece.
        #[arg(long)]
        out: PathBuf,
        /// Only this piece (folder name under legs/).
        #[arg(long)]
        leg: Option<String>,
        /// A folder written by `raffaello dataset` (camera-image inset, frame animation).
        #[arg(long)]
        dataset: Option<PathBuf>,
    },
    /// The whole cell (both arms, the rail, lamp, cage, camera, mockup mount) as one URDF.
    Urdf {
        /// Facility TOML (every key optional; see `raffaello facility default --commented`).
        #[arg(long, value_parser = existing_file)]
        facility: Option<PathBuf>,
        /// Also add the mockup at this length scale (e.g. 1/2000) as the link `r2_mockup` (the
        /// target frame T; its mount follows --hemisphere, north when not given, with a warning).
        #[arg(long, value_parser = scale_arg, conflicts_with = "map")]
        scale: Option<f64>,
        /// The camera hemisphere of the leg the --scale mockup is for: north (plug on the south
        /// pole) or south (plug on the north pole).
        #[arg(long, value_parser = hemisphere_arg, requires = "scale")]
        hemisphere: Option<raffaello::roles::Hemisphere>,
        /// A folder written by `map` or `map-at`: the URDF of one leg's setup (its facility.toml,
        /// scale and hemisphere; needs --leg).
        #[arg(long, value_parser = existing_dir, requires = "leg", conflicts_with = "facility")]
        map: Option<PathBuf>,
        /// The leg of --map (a folder name under MAP/legs/).
        #[arg(long, requires = "map")]
        leg: Option<String>,
        /// Output folder: raffaello_cell.urdf (with --map: ID.urdf).
        #[arg(long)]
        out: PathBuf,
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
    /// The built-in arms: joint data, tool0 and the published description each comes from.
    Arms,
    /// FK of every row of a CSV `q1,...,q6` [rad]: CSV of x, y, z [m] and r00..r22 on stdout.
    FkBatch {
        /// CSV with the header `q1,q2,q3,q4,q5,q6`, one joint vector [rad] per row.
        #[arg(value_parser = existing_file)]
        joints: PathBuf,
    },
    /// Every IK branch of every row of a CSV `x,y,z,r00,...,r22`: CSV `pose,branch,q1..q6` on stdout.
    IkBatch {
        /// CSV with the header `x,y,z,r00,...,r22`: the flange position [m] and rotation matrix
        /// (row by row) in base_link per row.
        #[arg(value_parser = existing_file)]
        poses: PathBuf,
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
        #[arg(long, default_value = "itokawa", value_parser = body_arg())]
        body: Body,
    },
    /// Write a mission file (CSV, or a CCSDS manifest naming OEM/AEM files) as mission CSV: the
    /// samples exactly as read (t, r, v, C_NC, C_NT, Sun; shortest round-trip numbers), with the
    /// reader's notes and the legs' data cuts as comment lines (the CSV form has no cuts).
    Export {
        /// Mission file: CSV, or a CCSDS manifest (.toml) naming OEM/AEM files.
        #[arg(value_parser = mission_file)]
        mission: PathBuf,
        /// Output CSV file.
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Subcommand)]
enum FacilityCmd {
    /// Print the built-in default facility, or another built-in cell (TOML).
    Default {
        /// Print it with a comment on every key (its unit and meaning), as examples/facility.toml.
        #[arg(long, conflicts_with = "cell")]
        commented: bool,
        /// A built-in cell: raffaello (the default, two Yaskawa GP12) or kuka_kr16_pair (two KUKA
        /// KR 16-2, robot 1 on a 3 m rail). Save it and pass it as --facility.
        #[arg(long)]
        cell: Option<String>,
    },
}

#[derive(Subcommand)]
enum ConstraintsCmd {
    /// Print the 161 constraint names, then the path rows, one per line; with --facility each
    /// with what bounds it in that cell (tab-separated: name, bound, unit, the inequality).
    List {
        /// Facility TOML: print each row's bound in that cell (its arm's joint limits and
        /// speeds, its capsule radii and margins).
        #[arg(long, value_parser = existing_file)]
        facility: Option<PathBuf>,
        /// Length scale dL for the mockup capsule's radius in the bounds (with --facility).
        #[arg(long, default_value = "1/2000", value_parser = scale_arg, requires = "facility")]
        scale: f64,
    },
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

/// Turn the raw flags into typed arguments in one step, before any work: every value check
/// that a command needs (finite vectors, the grid built with its x2 half-range, memory and
/// downsampling limits, counts) happens here.
pub fn parse(cli: Cli) -> Result<Args> {
    let command = match cli.cmd {
        Cmd::Demo { out, backend } => Command::Demo { out, backend },
        Cmd::Kin { arm, facility, cmd } => {
            let (arm, described) = match &facility {
                Some(path) => {
                    let f = raffaello::facility::Facility::load(path)?;
                    let described = f
                        .arms
                        .iter()
                        .map(|(k, a)| raffaello::arms::opw::intern(k, a))
                        .collect::<Result<Vec<_>, _>>()?;
                    (f.arm_preset(), described)
                }
                None => (raffaello::arms::preset(&arm)?, Vec::new()),
            };
            Command::Kin {
                arm,
                described,
                what: match cmd {
                    KinCmd::Fk { q } => Kin::Fk(finite::<6>(&q, "joints")?),
                    KinCmd::Ik { pose } => Kin::Ik(finite::<7>(&pose, "pose")?),
                    KinCmd::Jac { q } => Kin::Jac(finite::<6>(&q, "joints")?),
                    KinCmd::Arms => Kin::Arms,
                    KinCmd::FkBatch { joints } => Kin::FkBatch(joints),
                    KinCmd::IkBatch { poses } => Kin::IkBatch(poses),
                },
            }
        }
        Cmd::Mission {
            cmd: MissionCmd::Demo { out, body },
        } => Command::MissionDemo { out, body },
        Cmd::Mission {
            cmd: MissionCmd::Export { mission, out },
        } => Command::MissionExport { mission, out },
        Cmd::Legs {
            mission,
            body,
            shape,
            out,
        } => Command::Legs {
            mission,
            body: body_flags(body.as_deref(), shape.as_deref())?,
            out,
        },
        Cmd::Facility {
            cmd: FacilityCmd::Default { commented, cell },
        } => Command::FacilityDefault { commented, cell },
        Cmd::Constraints {
            cmd: ConstraintsCmd::List { facility, scale },
        } => Command::ConstraintsList { facility, scale },
        Cmd::MapAt {
            mission,
            leg,
            x,
            scale,
            facility,
            body,
            shape,
            higher_order,
            out,
        } => Command::MapAt(typed::MapAt {
            mission,
            leg,
            x: finite::<3>(&checked_x(&x)?, "--x")?,
            scale,
            facility,
            body: body_flags(body.as_deref(), shape.as_deref())?,
            scheme: if higher_order {
                DiffScheme::HigherOrder
            } else {
                DiffScheme::Thesis
            },
            out,
        }),
        Cmd::Explore {
            mission,
            leg,
            scale,
            grid,
            x2_max,
            backend,
            downsample,
            compare_scales,
            adaptive,
            facility,
            body,
            shape,
            plan,
            map,
            out,
        } => {
            let [n1, n2, n3] = grid;
            let grid = Grid::new(n1, n2, n3, x2_max)?;
            limits::check_grid_memory(grid_shape(&grid), adaptive)?;
            let downsample = limits::check_downsample(downsample)?;
            Command::Explore(typed::Explore {
                mission,
                leg,
                scales: compare_scales.unwrap_or_else(|| vec![scale]),
                grid,
                backend,
                downsample,
                adaptive,
                facility,
                body: body_flags(body.as_deref(), shape.as_deref())?,
                plans: plan,
                map_dir: map,
                out,
            })
        }
        Cmd::Plan {
            mission,
            scale,
            facility,
            backend,
            audit,
            curves,
            curve_dofs,
            lamp_refine,
            body,
            shape,
            out,
        } => Command::Plan(typed::Plan {
            mission,
            scale,
            facility,
            backend,
            audit,
            curves: curve_spec(curves, &curve_dofs)?,
            lamp_refine,
            body: body_flags(body.as_deref(), shape.as_deref())?,
            out,
        }),
        Cmd::Frontier {
            mission,
            from,
            to,
            steps,
            facility,
            backend,
            body,
            shape,
            out,
        } => Command::Frontier(typed::Frontier {
            mission,
            settings: raffaello::frontier::FrontierSettings {
                from,
                to,
                steps,
                ..Default::default()
            },
            facility,
            backend,
            body: body_flags(body.as_deref(), shape.as_deref())?,
            out,
        }),
        Cmd::Map {
            mission,
            scale,
            facility,
            plan,
            downsample,
            curves,
            curve_dofs,
            body,
            shape,
            backend,
            out,
        } => Command::Map(typed::Map {
            mission,
            scale,
            facility,
            plan,
            downsample: limits::check_downsample(downsample)?,
            curves: curve_spec(curves, &curve_dofs)?,
            backend,
            body: body_flags(body.as_deref(), shape.as_deref())?,
            out,
        }),
        Cmd::Snapshot { dir, leg, sample, out } => Command::Snapshot { dir, leg, sample, out },
        Cmd::ValidateKinematics { out, poses } => {
            if !(1..=MAX_POSES).contains(&poses) {
                anyhow::bail!("--poses: {poses} must lie in 1..={MAX_POSES}");
            }
            Command::ValidateKinematics { out, poses }
        }
        Cmd::Table { cmd } => Command::Table(match cmd {
            TableCmd::Scales { a, b } => Table::Scales { a, b },
            TableCmd::Downsampling { full, downsampled } => Table::Downsampling { full, downsampled },
            TableCmd::Fractions { dirs } => Table::Fractions { dirs },
        }),
        Cmd::Dataset {
            map_dir,
            out,
            every,
            allow_placeholder_pulses,
            overlay,
            include_infeasible,
            allow_body_mismatch,
            no_leds,
            body,
            assume_body,
            scene,
            max_occlusion,
        } => Command::Dataset(typed::Dataset {
            map_dir,
            out,
            every: at_least_one_every(every)?,
            allow_placeholder_pulses,
            overlay,
            include_infeasible,
            allow_body_mismatch,
            no_leds,
            body: body_flags(body.as_deref(), None)?,
            assume_body,
            scene,
            max_occlusion,
        }),
        Cmd::Clean {
            map_dir,
            joints,
            photos,
            dataset,
            leg,
            out,
        } => Command::Clean {
            map_dir,
            joints,
            photos,
            dataset,
            leg,
            out,
        },
        Cmd::Robot {
            map_dir,
            out,
            every,
            allow_placeholder_pulses,
            ros1,
            export_violating,
            body,
            assume_body,
        } => Command::Robot(typed::Robot {
            map_dir,
            out,
            every: at_least_one_every(every)?,
            allow_placeholder_pulses,
            ros1,
            export_violating,
            body: body_flags(body.as_deref(), None)?,
            assume_body,
        }),
        Cmd::View {
            map_dir,
            out,
            leg,
            dataset,
        } => Command::View {
            map_dir,
            out,
            leg,
            dataset,
        },
        Cmd::Relabel {
            map_dir,
            joints,
            leg,
            dataset,
            out,
        } => Command::Relabel {
            map_dir,
            joints,
            leg,
            dataset,
            out,
        },
        Cmd::Urdf {
            facility,
            scale,
            hemisphere,
            map,
            leg,
            out,
        } => match (map, leg) {
            (Some(map_dir), Some(leg)) => Command::UrdfLeg { map_dir, leg, out },
            _ => Command::Urdf {
                facility,
                scale,
                hemisphere,
                out,
            },
        },
    };
    if cli.json {
        if let Some(why) = command.json_refusal() {
            anyhow::bail!("--json has no meaning here: {why}; run it without --json");
        }
    }
    Ok(Args {
        force: cli.force,
        json: cli.json,
        command,
    })
}

/// The grid's cell counts (N1, N2, N3).
fn grid_shape(g: &Grid) -> [usize; 3] {
    [g.n1, g.n2, g.n3]
}

/// `--every`: at least 1.
fn at_least_one_every(every: usize) -> Result<usize> {
    if every == 0 {
        anyhow::bail!("--every must be at least 1");
    }
    Ok(every)
}

/// `--curves K --curve-dofs LIST` typed: `None` for K = 0 (the lines).
fn curve_spec(k: usize, dofs: &str) -> anyhow::Result<Option<raffaello::curves::CurveSpec>> {
    if k == 0 {
        return Ok(None);
    }
    let d = raffaello::curves::CurveDofs::parse(dofs).map_err(|e| anyhow::anyhow!("--curve-dofs: {e}"))?;
    Ok(Some(
        raffaello::curves::CurveSpec::new(k, d).map_err(|e| anyhow::anyhow!("--curves: {e}"))?,
    ))
}

/// Fuzzing of the argument parser: proptest-driven mutations of the argument vectors in
/// `tests/data/fuzz/cli/args.txt` (arguments replaced, inserted, deleted, duplicated or
/// byte-mutated, with boundary tokens), parsed with `try_parse_from`; what parses then goes
/// through the typed parse step ([`parse`]) (limits, finite numbers, scales). Executions per run:
/// `RAFFAELLO_FUZZ_CASES` (default 3000); `scripts/fuzz.sh` runs many more.
#[cfg(test)]
mod fuzz_args {
    use super::*;
    use proptest::prelude::*;
    use proptest::test_runner::{Config, TestRunner};

    const SEEDS: &str = include_str!("../../tests/data/fuzz/cli/args.txt");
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

    /// The value checks applied before any work: the typed parse step itself.
    fn check_values(cli: Cli) {
        let _ = parse(cli);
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
    fn negative_x_values_with_units_are_values() {
        let dir = tempfile::tempdir().unwrap();
        let m = dir.path().join("m.csv");
        std::fs::write(&m, "t\n").unwrap();
        let m = m.to_str().unwrap();
        let argv = |v: &[&str]| -> Vec<std::ffi::OsString> { v.iter().map(|s| s.into()).collect() };
        let given = argv(&[
            "raffaello",
            "map-at",
            m,
            "--leg",
            "5.1",
            "--x",
            "-30deg",
            "-0.1deg/s",
            "0.5",
            "--scale",
            "1/2000",
            "--out",
            "o",
        ]);
        let prot = protect_negative_x(given.clone());
        assert_eq!(prot[6], " -30deg");
        assert_eq!(prot[7], " -0.1deg/s");
        let changed: Vec<usize> = (0..given.len()).filter(|&i| given[i] != prot[i]).collect();
        assert_eq!(
            changed,
            vec![6, 7],
            "only the values of --x that start with a minus change"
        );
        let cli = Cli::try_parse_from(prot).expect("parses");
        let Command::MapAt(a) = parse(cli).expect("typed").command else {
            panic!("map-at expected")
        };
        assert!((a.x[0] + 30f64.to_radians()).abs() < 1e-15 && (a.x[1] + 0.1f64.to_radians()).abs() < 1e-15);
        // Without the protection clap takes `-30deg` for a flag.
        let raw = given;
        let e = Cli::try_parse_from(raw).err().expect("refused");
        assert_eq!(e.kind(), clap::error::ErrorKind::UnknownArgument, "{e}");
    }

    #[test]
    fn fuzz_cli_parser() {
        // The seeds name inputs that the parser checks exist: give them a folder to run in
        // (this test binary has no other test, so changing its working folder is safe).
        let tmp = std::env::temp_dir().join(format!("raffaello-fuzz-cli-{}", std::process::id()));
        std::fs::create_dir_all(&tmp).expect("temp folder");
        for f in ["m.csv", "f.toml"] {
            std::fs::write(tmp.join(f), "").expect("seed input file");
        }
        for d in ["mapped", "a", "b", "c", "mp"] {
            std::fs::create_dir_all(tmp.join(d)).expect("seed input folder");
        }
        std::env::set_current_dir(&tmp).expect("enter the temp folder");
        let seeds: Vec<Vec<String>> = SEEDS
            .lines()
            .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
            .map(|l| l.split(' ').map(String::from).collect())
            .collect();
        for s in &seeds {
            let cli = Cli::try_parse_from(std::iter::once("raffaello".to_string()).chain(s.clone()))
                .unwrap_or_else(|e| panic!("seed {s:?} must parse: {e}"));
            check_values(cli);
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
                    check_values(cli);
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
