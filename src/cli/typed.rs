//! The typed arguments of every command: what [`super::args::parse`] makes of the raw flags
//! in one step, before any work starts. Every value here is checked (finite numbers, limits,
//! a built [`Grid`]); nothing downstream parses a string. Units as on the command line: lengths
//! [m], angles [rad], rates [rad per facility second], scales [facility m per mission m].

use raffaello::explore::{Backend, Grid};
use raffaello::mapping::DiffScheme;
use raffaello::mission::demo::Body;
use std::path::PathBuf;

/// A parsed command line: the global `--force` and one typed command.
pub struct Args {
    /// Replace a non-empty output folder.
    pub force: bool,
    /// Machine output (JSON) on stdout instead of the human summary.
    pub json: bool,
    pub command: Command,
}

/// One command with its typed arguments.
pub enum Command {
    Demo {
        out: PathBuf,
        backend: Backend,
    },
    /// `kin fk | ik | jac`.
    /// `kin`, on a built-in arm.
    Kin {
        arm: &'static raffaello::arms::Preset,
        /// The arms a `--facility` file describes (`kin arms` lists them after the presets).
        described: Vec<&'static raffaello::arms::Preset>,
        what: Kin,
    },
    MissionDemo {
        out: PathBuf,
        body: Body,
    },
    /// `mission export`: a mission file as mission CSV.
    MissionExport {
        mission: PathBuf,
        out: PathBuf,
    },
    Legs {
        mission: PathBuf,
        /// `--body` / `--shape`.
        body: Option<raffaello::mission::body::TargetBody>,
        out: PathBuf,
    },
    FacilityDefault {
        commented: bool,
        /// A built-in cell other than the default (`facility::cells`).
        cell: Option<String>,
    },
    ConstraintsList {
        facility: Option<PathBuf>,
        scale: f64,
    },
    MapAt(MapAt),
    Explore(Explore),
    Plan(Plan),
    Frontier(Frontier),
    Map(Map),
    Snapshot {
        dir: PathBuf,
        leg: String,
        sample: usize,
        out: PathBuf,
    },
    ValidateKinematics {
        out: PathBuf,
        poses: usize,
    },
    Table(Table),
    Dataset(Dataset),
    Robot(Robot),
    View {
        map_dir: PathBuf,
        out: PathBuf,
        leg: Option<String>,
        dataset: Option<PathBuf>,
    },
    Urdf {
        facility: Option<PathBuf>,
        /// Length scale of the mockup link, when added.
        scale: Option<f64>,
        /// The mockup's leg hemisphere (`None`: north, with a warning).
        hemisphere: Option<raffaello::roles::Hemisphere>,
        out: PathBuf,
    },
    /// `clean`: the lab's photos cleaned, with their masks and labels.
    Clean {
        map_dir: PathBuf,
        joints: PathBuf,
        photos: PathBuf,
        dataset: PathBuf,
        leg: Option<String>,
        out: PathBuf,
    },
    /// `relabel`: recorded joint states against the planned labels.
    Relabel {
        map_dir: PathBuf,
        joints: PathBuf,
        leg: Option<String>,
        dataset: Option<PathBuf>,
        out: PathBuf,
    },
    /// `urdf --map DIR --leg ID`: the cell of one mapped leg's setup.
    UrdfLeg {
        map_dir: PathBuf,
        leg: String,
        out: PathBuf,
    },
}

/// `kin`: joints Q1..Q6 [rad], or a flange pose (position [m], unit quaternion w, x, y, z).
pub enum Kin {
    Fk([f64; 6]),
    Ik([f64; 7]),
    Jac([f64; 6]),
    Arms,
    FkBatch(PathBuf),
    IkBatch(PathBuf),
}

/// `map-at`: one leg at a given x.
pub struct MapAt {
    pub mission: PathBuf,
    pub leg: String,
    /// x = (x1 [rad], x2 [rad per facility second], x3 [-]), finite.
    pub x: [f64; 3],
    pub scale: f64,
    pub facility: Option<PathBuf>,
    pub scheme: DiffScheme,
    /// `--body` / `--shape`.
    pub body: Option<raffaello::mission::body::TargetBody>,
    pub out: PathBuf,
}

/// `explore`: the grid built once (x2 half-range included), within the memory limits.
pub struct Explore {
    pub mission: PathBuf,
    pub leg: String,
    /// The scales explored (`--compare-scales`, else `--scale` alone).
    pub scales: Vec<f64>,
    pub grid: Grid,
    pub backend: Backend,
    /// Samples per leg, checked against the limits.
    pub downsample: Option<usize>,
    pub adaptive: bool,
    pub facility: Option<PathBuf>,
    /// `--body` / `--shape`.
    pub body: Option<raffaello::mission::body::TargetBody>,
    /// `--plan` files (one per scale): explore on the planned setup.
    pub plans: Vec<PathBuf>,
    /// `--map`: mark the leg's mapped optima.
    pub map_dir: Option<PathBuf>,
    pub out: PathBuf,
}

/// `plan`: the setup planner.
pub struct Plan {
    pub mission: PathBuf,
    pub scale: f64,
    pub facility: Option<PathBuf>,
    pub backend: Backend,
    pub audit: bool,
    /// `--curves K --curve-dofs LIST` (`None`: the lines only).
    pub curves: Option<raffaello::curves::CurveSpec>,
    /// `--lamp-refine N` ([`raffaello::plan::PlanSettings::lamp_refine`]).
    pub lamp_refine: usize,
    /// `--body` / `--shape`.
    pub body: Option<raffaello::mission::body::TargetBody>,
    pub out: PathBuf,
}

/// `frontier`: each leg's scale and time frontier.
pub struct Frontier {
    pub mission: PathBuf,
    pub settings: raffaello::frontier::FrontierSettings,
    pub facility: Option<PathBuf>,
    pub backend: Backend,
    pub body: Option<raffaello::mission::body::TargetBody>,
    pub out: PathBuf,
}

/// `map`: every leg.
pub struct Map {
    pub mission: PathBuf,
    pub scale: f64,
    pub facility: Option<PathBuf>,
    pub plan: Option<PathBuf>,
    pub downsample: Option<usize>,
    /// `--curves K --curve-dofs LIST` (`None`: the lines only).
    pub curves: Option<raffaello::curves::CurveSpec>,
    pub backend: Backend,
    /// `--body` / `--shape`.
    pub body: Option<raffaello::mission::body::TargetBody>,
    pub out: PathBuf,
}

/// `table scales | downsampling | fractions`.
pub enum Table {
    Scales { a: PathBuf, b: PathBuf },
    Downsampling { full: PathBuf, downsampled: PathBuf },
    Fractions { dirs: Vec<PathBuf> },
}

/// `dataset`.
pub struct Dataset {
    pub map_dir: PathBuf,
    pub out: PathBuf,
    /// Every K-th sample, K >= 1.
    pub every: usize,
    pub allow_placeholder_pulses: bool,
    pub overlay: bool,
    pub include_infeasible: bool,
    pub allow_body_mismatch: bool,
    /// No LED fiducials in the frames and labels.
    pub no_leds: bool,
    /// The target body of a map whose mission names none (`--body`), or its assumption.
    pub body: Option<raffaello::mission::body::TargetBody>,
    pub assume_body: bool,
    /// The frames' scene (`--scene`).
    pub scene: raffaello::scene::SceneKind,
    /// Frames hidden by more than this fraction are dropped (`--max-occlusion`).
    pub max_occlusion: Option<f64>,
}

/// `robot`.
pub struct Robot {
    pub map_dir: PathBuf,
    pub out: PathBuf,
    /// Camera trigger every K samples, K >= 1.
    pub every: usize,
    pub allow_placeholder_pulses: bool,
    /// ROS 1 message layout instead of ROS 2.
    pub ros1: bool,
    /// Write violating pieces as runnable all the same.
    pub export_violating: bool,
    /// The target body of a map whose mission names none (`--body`), or its assumption.
    pub body: Option<raffaello::mission::body::TargetBody>,
    pub assume_body: bool,
}

impl Command {
    /// Why `--json` has no meaning for this command (its output is a CSV, TOML, Markdown, PNG
    /// or URDF file, or a whole folder of them); `None` where `--json` prints the command's
    /// report (the JSON file it wrote, or its JSON summary) as the whole of stdout.
    pub fn json_refusal(&self) -> Option<&'static str> {
        match self {
            Command::Demo { .. } => Some(
                "`demo` writes a folder of products; their JSON reports are OUT/map/summary.json, OUT/plan/plan.json and OUT/explore/ID/summary.json",
            ),
            Command::MissionDemo { .. } | Command::MissionExport { .. } => {
                Some("`mission demo` and `mission export` write a mission CSV")
            }
            Command::FacilityDefault { .. } => Some("`facility default` prints the facility as TOML"),
            Command::Table(_) => Some("`table` prints a Markdown table"),
            Command::Snapshot { .. } => Some("`snapshot` draws a PNG and lists five rows"),
            Command::Urdf { .. } | Command::UrdfLeg { .. } => Some("`urdf` writes URDF files"),
            Command::Kin { .. }
            | Command::ConstraintsList { .. }
            | Command::Legs { .. }
            | Command::MapAt(_)
            | Command::Explore(_)
            | Command::Plan(_)
            | Command::Frontier(_)
            | Command::Map(_)
            | Command::ValidateKinematics { .. }
            | Command::Dataset(_)
            | Command::Robot(_)
            | Command::View { .. }
            | Command::Relabel { .. }
            | Command::Clean { .. } => None,
        }
    }
}
