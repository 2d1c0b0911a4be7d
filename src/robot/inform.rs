//! One coordinated Yaskawa INFORM job (`.JBI`) per mapped piece that replays its timing on both
//! robots and the rail.
//!
//! Control groups: `R1` with the rail as its base axis (`///GROUP1 RB1,BS1`), `R2`
//! (`///GROUP2 RB2`); with the rail under robot 2 (`[rail] robot = 2`) the base axis is R2's
//! (`///GROUP1 RB1`, `///GROUP2 RB2,BS1`: the controller's one base axis B1, configured as R2's,
//! the group R2B1). Every sample k is one robot position `C` per robot
//! (pulses, robot 2's after the `///RB2` marker) and one base position `BC` (rail pulses of the
//! rail at sample k: the piece's rail position throughout, or its curve,
//! [`MappedPiece::rail_state`]); sample k+1 is reached by one line that starts both groups
//! together, `BC` after the position of the rail robot's group:
//!
//! ```text
//! MOVJ C<k+1> BC<k+1> VJ=<v1> PL=<pl> +MOVJ C<n+k+1> VJ=<v2> PL=<pl>     (rail under R1)
//! MOVJ C<k+1> VJ=<v1> PL=<pl> +MOVJ C<n+k+1> BC<k+1> VJ=<v2> PL=<pl>     (rail under R2)
//! ```
//!
//! Per-segment speed from the mapped timing: joint interpolation moves every axis of a group so
//! that the slowest-limited axis runs at VJ percent of its maximum speed, so a segment of duration
//! `dt = t_{k+1} - t_k` needs `VJ = 100 max_j |dq_j| / (vmax_j dt)` (j over the group's axes, the
//! rail's move with `rail_max_speed`; `vmax_j` = the arm's maximum joint speeds). VJ has a
//! 0.01 % resolution, coarse for the slow mapped motions (VJ ~ 0.1 %: up to 10 % per segment),
//! so VJ is rounded up and each segment aims at the mapped arrival time of its end sample: the
//! rounding error of one segment is carried into the next one's target (error diffusion), and the
//! arrival times stay within [`JobReport::max_drift_s`] of the mapping. The next line starts when
//! both groups have arrived (the slower one sets the segment time). VJ is clamped below at the
//! controller's minimum 0.01 % (counted in [`JobReport::clamped_segments`]); above 100 % the job
//! is refused. Acceleration and the PL rounding change the real timing: the
//! technician must compare a dry run's duration with [`JobReport::duration_s`].
//!
//! Camera trigger: one `PULSE OT#(camera_output) T=<trigger_pulse_s>` per frame (samples 0, K,
//! 2K, …; the width rounded up to the controller's 0.01 s), placed by the controller model of
//! [`crate::robot::inform_model`] (its module doc states the zone model and what the technician
//! confirms on the pendant). By default (`[controller] trigger_placement = "stop"`) the line that
//! reaches a frame's pose has PL=0 and is followed by its PULSE and `TIMER T=<exposure_s>`, so
//! the frame is taken with both robots standing at the label's pose; with `"zone"` every line
//! keeps `position_level` and the pulse goes after the line whose modelled zone entry is nearest
//! the frame. For every pulse the report gives the modelled fire time, where the robots are then
//! and the camera-to-mockup relative pose error against the frame's label (FK of the mapped
//! joints) in mm and deg ([`JobReport::pulses`]); a job with a frame over `[job]
//! frame_tolerance_m` / `frame_tolerance_deg` (the run's, `[motion]`), or with pulses that merge, is refused (no text,
//! [`JobReport::refused`] with the numbers and the ROS-side trigger to use instead). The job's
//! modelled duration with its stops and holds is [`JobReport::duration_s`], against
//! [`JobReport::mapped_duration_s`]. Frame 0 is at the first pose, reached with PL=0; the last
//! line has PL=0 too. When the lamp
//! distance follows a curve a header comment gives the range of the frames' exposure factors
//! (per frame in the run's trigger list). With `ready_input` > 0 the job waits for `IN#(ready_input)`
//! before the first motion (camera ready handshake). Line endings are CRLF; the `///DATE` line is
//! fixed so the output is deterministic.
//!
//! The one INFORM writer of the program is here ([`JobWriter`]: the `//POS` header, the pulse
//! positions with their 32-bit overflow check, the `//INST` header, the comment sanitiser
//! [`comment`] and the job names [`job_name_with_suffix`]); the dataset's per-robot
//! stop-and-dwell jobs ([`crate::dataset::job_file`]) are written through it too.

use crate::kinematics::{ArmSpec, Joints};
use crate::leg::LegModel;
use crate::products::MappedPiece;
use crate::robot::inform_model::{plan_pulses, PulsePlan, PulsePrediction, ZoneModel};
use crate::robot::pulses::{ControllerCalibration, TriggerPlacement};
use crate::roles::Robot;
use crate::rotation::Pose;

/// Why a job cannot be written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InformError {
    #[error("leg {leg}: {message}")]
    Invalid { leg: String, message: String },
}

/// What the job replays, how closely, and where its pulses fire.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct JobReport {
    pub name: String,
    pub positions: usize,
    pub frames: usize,
    /// Whether the `.JBI` was written. When not, `refused` says why, with the numbers.
    pub written: bool,
    pub refused: Option<String>,
    /// The mapped duration of the piece [s] (facility time, first to last sample).
    pub mapped_duration_s: f64,
    /// The job's modelled duration from the first pose to the end [s]: the segments at their
    /// written VJ, the settle of every PL=0 line and the holds after the pulses
    /// ([`crate::robot::inform_model`]); `timing_cost_s` is the difference.
    pub duration_s: f64,
    pub timing_cost_s: f64,
    /// Segments whose VJ was raised to the 0.01 % minimum (they run faster than mapped).
    pub clamped_segments: usize,
    /// Largest VJ written per lab robot (R1, R2) [%].
    pub max_vj: [f64; 2],
    /// Largest relative difference between a segment's mapped duration and the duration its
    /// written (0.01-rounded) VJ gives, over both robots and every moving segment.
    pub max_timing_error: f64,
    /// Largest difference between the run's arrival time at a sample (the slower group of each
    /// line, at the written VJ, stops and holds not counted) and the mapped facility time [s].
    /// The rounding error of one segment is carried into the next segment's target, so it does
    /// not accumulate.
    pub max_drift_s: f64,
    /// The placeholder reason when written with placeholder pulses.
    pub placeholder: Option<String>,
    /// Trigger pulse width written (`PULSE OT#(n) T=`, 0.01 s resolution) [s].
    pub pulse_width_s: f64,
    /// How the pulses are placed, the PL of the lines without a pulse, and the zone radius
    /// assumed for it [mm] (0 at PL=0).
    pub placement: TriggerPlacement,
    pub position_level: u8,
    pub pl_zone_mm: f64,
    /// The exposure window after a PULSE [s], the `TIMER` written after each pulse [s] (0:
    /// none) and the settle time assumed per PL=0 line [s].
    pub exposure_s: f64,
    pub hold_s: f64,
    pub stop_settle_s: f64,
    /// PL=0 lines of the replay (after the first pose).
    pub stops: usize,
    /// The facility's tolerance on a frame's camera-to-mockup relative pose (`[job]`).
    pub frame_tolerance_mm: f64,
    pub frame_tolerance_deg: f64,
    /// Worst camera-to-mockup relative pose error at a pulse against its label [mm], [deg].
    pub worst_relative_mm: f64,
    pub worst_relative_deg: f64,
    /// Frames above either tolerance, and pulses that merge with the one before (lost frames).
    pub frames_over_tolerance: usize,
    pub merged_pulses: usize,
    /// Frames whose pulse follows a later motion line than the frame's own (PL lead).
    pub shifted_triggers: usize,
    /// Largest |pulse time - arrival at the frame's pose| over the frames, job time [s].
    pub max_trigger_error_s: f64,
    /// Every pulse: where it is written, when it fires and how far its frame is from the label.
    pub pulses: Vec<PulsePrediction>,
}

/// Lowest VJ the controller accepts [%].
pub const VJ_MIN: f64 = 0.01;

/// An INFORM comment line: `'` and the text with non-ASCII and control characters dropped, cut
/// to 32 characters (the controller's limit).
pub fn comment(s: &str) -> String {
    let c: String = s
        .chars()
        .filter(|c| c.is_ascii() && !c.is_ascii_control())
        .take(32)
        .collect();
    format!("'{c}")
}

/// `LEG<id><suffix>`: the leg id upper case, characters other than letters and digits replaced
/// by `_`, cut so that the whole name has at most 32 characters (the controller's limit).
pub fn job_name_with_suffix(leg: &str, suffix: &str) -> String {
    let id: String = leg
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_uppercase()
            } else {
                '_'
            }
        })
        .collect();
    let mut name = format!("LEG{id}");
    name.truncate(32 - suffix.len());
    name + suffix
}

/// Job name `LEG<id>_RR` of the coordinated job (upper case, letters and digits, at most 32
/// characters).
pub fn job_name(leg: &str) -> String {
    job_name_with_suffix(leg, "_RR")
}

/// Whether a pulse count fits the controller's 32-bit position field.
pub fn fits(v: i64) -> bool {
    v >= i32::MIN as i64 && v <= i32::MAX as i64
}

/// The one INFORM job writer (`.JBI`, CRLF line endings) of both job kinds: the `//POS` header,
/// the pulse positions with their overflow check, the `//INST` header with the fixed `///DATE`
/// (deterministic output), the sanitised comments and the closing `END`.
#[derive(Debug, Clone)]
pub struct JobWriter {
    lines: Vec<String>,
}

impl JobWriter {
    /// `/JOB`, `//NAME`, `//POS`, `///NPOS c,bc,0,0,0,0` (robot and base positions), the pulse
    /// position type; positions follow.
    pub fn new(name: &str, npos: [usize; 2]) -> Self {
        Self {
            lines: vec![
                "/JOB".into(),
                format!("//NAME {name}"),
                "//POS".into(),
                format!("///NPOS {},{},0,0,0,0", npos[0], npos[1]),
                "///TOOL 0".into(),
                "///POSTYPE PULSE".into(),
                "///PULSE".into(),
            ],
        }
    }

    /// `C<index:05>=p1,...,p6`; `Err` with the pulses when one of them overflows 32 bits.
    pub fn position(&mut self, index: usize, p: &[i64; 6]) -> Result<(), [i64; 6]> {
        if !p.iter().all(|v| fits(*v)) {
            return Err(*p);
        }
        self.lines.push(format!(
            "C{index:05}={},{},{},{},{},{}",
            p[0], p[1], p[2], p[3], p[4], p[5]
        ));
        Ok(())
    }

    /// `//INST`, the fixed `///DATE 2000/01/01 00:00`, `///COMM <comm>`, `///ATTR SC,RW`, the
    /// group lines and `NOP`; instructions follow.
    pub fn instructions(&mut self, comm: &str, groups: &[&str]) {
        self.lines.push("//INST".into());
        self.lines.push("///DATE 2000/01/01 00:00".into());
        self.lines.push(format!("///COMM {comm}"));
        self.lines.push("///ATTR SC,RW".into());
        self.lines.extend(groups.iter().map(|g| g.to_string()));
        self.lines.push("NOP".into());
    }

    /// One comment line ([`comment`]).
    pub fn comment(&mut self, s: &str) {
        self.lines.push(comment(s));
    }

    /// Any other line, as is.
    pub fn line(&mut self, s: impl Into<String>) {
        self.lines.push(s.into());
    }

    /// `END` and the text with CRLF line endings.
    pub fn finish(mut self) -> String {
        self.lines.push("END".into());
        self.lines.join("\r\n") + "\r\n"
    }
}

/// VJ [%] that moves `arm` from `a` to `b` (with the rail move `ds`, robot 1 only) in `dt`
/// seconds.
pub fn segment_vj(arm: &ArmSpec, a: &[f64; 6], b: &[f64; 6], ds: Option<(f64, f64)>, dt: f64) -> f64 {
    let mut need: f64 = 0.0;
    for (j, spec) in arm.joints.iter().enumerate() {
        need = need.max((b[j] - a[j]).abs() / (spec.max_speed * dt));
    }
    if let Some((d, vmax)) = ds {
        need = need.max(d.abs() / (vmax * dt));
    }
    100.0 * need
}

/// 0.01 s resolution of PULSE widths and TIMERs, at least 0.01 s.
fn hundredths_up(t: f64) -> f64 {
    ((t * 100.0 - crate::tolerance::GRID).ceil() / 100.0).max(0.01)
}

/// The coordinated job of a piece. `every` selects the frame poses (samples 0, K, 2K, …);
/// `placeholder` is the reason the calibration is a placeholder (the job then says DO NOT RUN).
/// Returns the job's text, or `None` when it is refused (a segment needs VJ > 100 %, or a frame
/// misses the `[job]` frame tolerance or merges with the pulse before under the zone model of
/// [`crate::robot::inform_model`]; [`JobReport::refused`] says which, with the numbers), and
/// the report. Errors are what the job cannot express: too many positions, pulse overflow.
/// Compiles the piece's model; [`coordinated_job_on`] takes one the caller has.
pub fn coordinated_job(
    p: &MappedPiece,
    cal: &ControllerCalibration,
    every: usize,
    placeholder: Option<&str>,
) -> Result<(Option<String>, JobReport), InformError> {
    coordinated_job_on(p, &p.model(), cal, every, placeholder)
}

/// [`coordinated_job`] on the piece's model `model` ([`MappedPiece::model`]).
pub fn coordinated_job_on(
    p: &MappedPiece,
    model: &LegModel,
    cal: &ControllerCalibration,
    every: usize,
    placeholder: Option<&str>,
) -> Result<(Option<String>, JobReport), InformError> {
    let err = |message: String| InformError::Invalid {
        leg: p.leg.clone(),
        message,
    };
    let n = p.len();
    if every == 0 {
        return Err(err("every must be at least 1".into()));
    }
    if n < 2 {
        return Err(err(format!("{n} sample(s): a replay needs at least two")));
    }
    if 2 * n > 9999 {
        return Err(err(format!("{n} samples: two robots' positions exceed 9999")));
    }
    let name = job_name(&p.leg);
    let mut l = JobWriter::new(&name, [2 * n, n]);
    let Commanded {
        joints: commanded,
        rail,
        rail_at: rail_commanded,
    } = write_positions(&mut l, p, cal)?;
    l.instructions(
        if placeholder.is_some() {
            "PLACEHOLDER PULSES - DO NOT RUN"
        } else {
            "RAFFAELLO COORDINATED REPLAY"
        },
        group_lines(p.facility.roles.number(p.facility.rail_robot())),
    );
    let mapped_duration = p.time_from_start(n - 1);
    let frame_samples: Vec<usize> = (0..n).step_by(every).collect();
    let frames = frame_samples.len();
    let tp = TriggerPulses::of(cal);
    let (width, stop, hold, pl) = (tp.width, tp.stop, tp.hold, cal.position_level);
    for h in &job_head(p, cal, every, placeholder, &rail, &frame_samples, &tp) {
        l.comment(h);
    }
    let sp = speeds(p, cal, &rail);
    let mut refused = sp.refused.clone();
    // Robot 1's flange path (the zone's tool point), in its base frame at the piece's rail
    // position, the rail's travel along its axis added when it moves.
    let ev = model.evaluator();
    let arc = flange_arc(ev, p, &rail);
    // The labels, and the relative pose of the commanded joints at a fractional sample index.
    let labels: Vec<Option<Pose>> = {
        let mut v = vec![None; n];
        for &k in &frame_samples {
            v[k] = Some(crate::robot::frames::relative_pose(
                ev,
                rail[k],
                &[p.q[0][k], p.q[1][k]],
            ));
        }
        v
    };
    let at = |x: f64, k: usize| -> [f64; 2] {
        let i = (x.floor() as usize).min(n - 2);
        let u = x - i as f64;
        let lerp = |a: &Joints, b: &Joints| -> Joints { std::array::from_fn(|j| a[j] + u * (b[j] - a[j])) };
        let q = [
            lerp(&commanded[0][i], &commanded[0][i + 1]),
            lerp(&commanded[1][i], &commanded[1][i + 1]),
        ];
        let r = rail_commanded[i] + u * (rail_commanded[i + 1] - rail_commanded[i]);
        let e = crate::robot::frames::relative_pose_error(ev, r, &q, labels[k].as_ref().expect("a frame's label"));
        [e.position_m, e.angle_rad]
    };
    let model = ZoneModel {
        placement: cal.trigger_placement,
        position_level: pl,
        zone_m: if pl == 0 { 0.0 } else { cal.pl_zone_mm / 1000.0 },
        width_s: width,
        exposure_s: cal.exposure_s,
        hold_s: hold,
        stop_settle_s: cal.stop_settle_s,
    };
    let plan = plan_pulses(&model, &sp.seg, &arc, &p.t_facility, &frame_samples, at);
    // The run's frame tolerance, the same for every trigger path (the ROS side too).
    let tol = [
        1e3 * p.facility.motion.frame_tolerance_m,
        p.facility.motion.frame_tolerance_deg,
    ];
    let over: Vec<&PulsePrediction> = plan
        .pulses
        .iter()
        .filter(|x| x.relative_mm > tol[0] || x.relative_deg > tol[1])
        .collect();
    let merged = plan.pulses.iter().filter(|x| x.merged).count();
    refused.extend(pulse_refusals(cal, &tp, &over, merged, frames, tol));
    let refused = refusal(&p.leg, &refused, stop);
    let worst = |f: fn(&PulsePrediction) -> f64| plan.pulses.iter().map(f).fold(0.0, f64::max);
    let (worst_mm, worst_deg) = (worst(|x| x.relative_mm), worst(|x| x.relative_deg));
    let report = JobReport {
        name,
        positions: n,
        frames,
        written: refused.is_none(),
        refused: refused.clone(),
        mapped_duration_s: mapped_duration,
        duration_s: plan.duration_s(),
        timing_cost_s: plan.duration_s() - mapped_duration,
        clamped_segments: sp.clamped,
        max_vj: p.facility.roles.to_lab(sp.max_vj),
        max_timing_error: sp.timing_error,
        max_drift_s: sp.max_drift,
        placeholder: placeholder.map(String::from),
        pulse_width_s: width,
        placement: cal.trigger_placement,
        position_level: pl,
        pl_zone_mm: model.zone_m * 1000.0,
        exposure_s: cal.exposure_s,
        hold_s: hold,
        stop_settle_s: cal.stop_settle_s,
        stops: plan.stops,
        frame_tolerance_mm: tol[0],
        frame_tolerance_deg: tol[1],
        worst_relative_mm: worst_mm,
        worst_relative_deg: worst_deg,
        frames_over_tolerance: over.len(),
        merged_pulses: merged,
        shifted_triggers: plan.pulses.iter().filter(|x| x.after_line != x.sample).count(),
        max_trigger_error_s: plan
            .pulses
            .iter()
            .map(|x| (x.fire_s - x.arrival_s).abs())
            .fold(0.0, f64::max),
        pulses: plan.pulses.clone(),
    };
    if refused.is_some() {
        return Ok((None, report));
    }
    write_motion(
        &mut l,
        cal,
        &plan,
        &sp.vjs,
        &tp,
        p.facility.roles.lab_order(),
        p.facility.rail_robot(),
    );
    Ok((Some(l.finish()), report))
}

/// Why the job of `leg` is not written (`None`: it is), from its reasons; `stop`: the triggers
/// already stop at each frame.
fn refusal(leg: &str, reasons: &[String], stop: bool) -> Option<String> {
    let stem = crate::products::file_stem(leg);
    let instead = if stop {
        ""
    } else {
        ", or set [controller] trigger_placement = \"stop\""
    };
    (!reasons.is_empty()).then(|| {
        format!(
            "INFORM job not written: {}. Trigger the camera from the ROS side instead (the frame times of the \
             run's trigger list, `{stem}_run.json`){instead}",
            reasons.join("; ")
        )
    })
}

/// The commanded positions of a job: both robots' joints per sample (the written whole pulses,
/// converted back) [rad], the rail per sample (its curve, or the piece's position) [m] and the
/// rail as commanded (its whole pulses converted back) [m].
struct Commanded {
    joints: [Vec<Joints>; 2],
    rail: Vec<f64>,
    rail_at: Vec<f64>,
}

/// Both robots' pulse positions (robot 1's `C0..`, robot 2's after it) and the rail's base
/// positions `BC..`; an overflow is an error.
fn write_positions(l: &mut JobWriter, p: &MappedPiece, cal: &ControllerCalibration) -> Result<Commanded, InformError> {
    let err = |message: String| InformError::Invalid {
        leg: p.leg.clone(),
        message,
    };
    let n = p.len();
    // The commanded joints: the written whole pulses, converted back.
    // In group order: lab robot 1's positions C00000.., then `///RB2` and lab robot 2's.
    let roles = p.facility.roles;
    let mut commanded: [Vec<Joints>; 2] = [Vec::with_capacity(n), Vec::with_capacity(n)];
    for (g, robot) in roles.lab_order().into_iter().enumerate() {
        if g == 1 {
            l.line("///RB2");
        }
        let r = robot.index();
        for (k, q) in p.q[r].iter().enumerate() {
            let c = cal.pulses(roles, robot, q);
            l.position(g * n + k, &c)
                .map_err(|c| err(format!("sample {k} robot {}: pulses {c:?} overflow", g + 1)))?;
            commanded[r].push(cal.joints(roles, robot, &c));
        }
    }
    l.line("///BASE");
    l.line("///POSTYPE PULSE");
    l.line("///PULSE");
    // The rail per sample: its curve, or the piece's position throughout.
    let rail: Vec<f64> = (0..n).map(|k| p.rail_state(k)[0]).collect();
    let rail_moves = p.rail_moves();
    let mut rail_commanded = Vec::with_capacity(n);
    for (k, r) in rail.iter().enumerate() {
        let bc = cal.rail_pulses(if rail_moves { *r } else { p.rail });
        if !fits(bc) {
            return Err(err(format!("sample {k}: rail pulses {bc} overflow")));
        }
        l.line(format!("BC{k:05}={bc}"));
        rail_commanded.push(cal.rail_position(bc));
    }
    Ok(Commanded {
        joints: commanded,
        rail,
        rail_at: rail_commanded,
    })
}

/// The camera trigger's pulses: the output, the pulse width and the hold after it [s] (0.01 s
/// resolution), whether the frames' lines stop (PL=0).
struct TriggerPulses {
    out: u32,
    width: f64,
    stop: bool,
    hold: f64,
}

impl TriggerPulses {
    fn of(cal: &ControllerCalibration) -> Self {
        let stop = cal.trigger_placement == TriggerPlacement::Stop;
        TriggerPulses {
            out: cal.camera_output,
            width: hundredths_up(cal.trigger_pulse_s),
            stop,
            hold: if stop && cal.exposure_s > 0.0 {
                hundredths_up(cal.exposure_s)
            } else {
                0.0
            },
        }
    }
}

/// The job's control groups: both lab robots, the rail the base axis B1 of the group of the lab
/// robot `rail` it carries (R1B1 or R2B1).
fn group_lines(rail: u8) -> &'static [&'static str] {
    match rail {
        1 => &["///GROUP1 RB1,BS1", "///GROUP2 RB2"],
        _ => &["///GROUP1 RB1", "///GROUP2 RB2,BS1"],
    }
}

/// The comment lines at the head of the job.
fn job_head(
    p: &MappedPiece,
    cal: &ControllerCalibration,
    every: usize,
    placeholder: Option<&str>,
    rail: &[f64],
    frame_samples: &[usize],
    tp: &TriggerPulses,
) -> Vec<String> {
    let n = p.len();
    let mapped_duration = p.time_from_start(n - 1);
    let frames = frame_samples.len();
    let (out, width, hold, pl) = (tp.out, tp.width, tp.hold, cal.position_level);
    let mut head = vec![
        "RAFFAELLO COORDINATED REPLAY".to_string(),
        format!("LEG {}", p.leg),
        {
            let (fac, rail) = (&p.facility, p.facility.rail_robot());
            let group = |r: Robot| {
                let on = if r == rail { "+RAIL" } else { "" };
                format!("R{} {}{on}", fac.roles.number(r), r.payload().to_uppercase())
            };
            fac.roles.lab_order().map(group).join(", ")
        },
        format!("{n} SAMPLES, {mapped_duration:.2} S"),
        if p.rail_moves() {
            let (lo, hi) = rail
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
            format!("RAIL {lo:.4}-{hi:.4} M (CURVE)")
        } else {
            format!("RAIL {:.4} M (CONSTANT)", p.rail)
        },
        format!("{frames} FRAMES, EVERY {every}"),
        format!("TRIGGER PULSE OT#({out}) T={width:.2}"),
        "SPEEDS VJ FROM MAPPED TIMING".to_string(),
    ];
    if tp.stop {
        head.push(format!("PL=0 AT FRAMES, PL={pl} BETWEEN"));
        if hold > 0.0 {
            head.push(format!("HOLD T={hold:.2} AFTER EACH PULSE"));
        }
    } else {
        head.push(format!("PL={pl} BETWEEN POSES"));
        head.push("PULSES BY MODELLED ZONE ENTRY".to_string());
    }
    match placeholder {
        Some(_) => head.extend(
            [
                "!!! PLACEHOLDER PULSES !!!",
                "PULSES/DEG ARE NOT THE",
                "CONTROLLER'S VALUES.",
                "!!! DO NOT RUN AS IS !!!",
            ]
            .map(String::from),
        ),
        None => head.push(format!("PULSES: {}", cal.source)),
    }
    if p.distance_moves() {
        // The frames' exposure factors (d/d_ref)^2: per frame in the run's trigger list.
        let (lo, hi) = frame_samples
            .iter()
            .map(|&k| p.exposure(k))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
        head.push(format!("EXPOSURE {lo:.3}-{hi:.3} (RUN.JSON)"));
    }
    head
}

/// The job's speeds: VJ per segment and both groups, the segments' durations at them [s], and
/// what they cost.
struct Speeds {
    /// A segment that needs VJ > 100 % (the first), as a refusal.
    refused: Vec<String>,
    vjs: Vec<[f64; 2]>,
    seg: Vec<f64>,
    clamped: usize,
    max_vj: [f64; 2],
    timing_error: f64,
    max_drift: f64,
}

/// Speeds: VJ per segment from the mapped timing, rounded up, the rounding carried over.
fn speeds(p: &MappedPiece, cal: &ControllerCalibration, rail: &[f64]) -> Speeds {
    let n = p.len();
    let mut refused: Vec<String> = vec![];
    let mut vjs = Vec::with_capacity(n - 1);
    let mut seg = Vec::with_capacity(n - 1);
    let mut clamped = 0;
    let mut max_vj = [0.0f64; 2];
    let mut timing_error = 0.0f64;
    // Cumulative time difference (run - mapped) [s] at the current sample.
    let mut drift = 0.0f64;
    let mut max_drift = 0.0f64;
    let arm = &p.facility.arm_preset().spec;
    let rail_slot = p.facility.rail_robot().index();
    for k in 0..n - 1 {
        let dt = p.t_facility[k + 1] - p.t_facility[k];
        // Aim at the mapped arrival time of sample k+1 (error diffusion of the VJ rounding).
        let target = (dt - drift).max(0.5 * dt);
        let mut vj = [0.0; 2];
        let mut actual: f64 = 0.0;
        for r in 0..2 {
            // The rail robot's group moves the rail (its base axis) from sample k to k+1 too.
            let ds = (r == rail_slot).then(|| (rail[k + 1] - rail[k], cal.rail_max_speed));
            let v = segment_vj(arm, &p.q[r][k], &p.q[r][k + 1], ds, target);
            if v > 100.0 && refused.is_empty() {
                refused.push(format!(
                    "segment {k}->{}: robot {} needs VJ={v:.2} % (> 100 %) to keep the mapped timing",
                    k + 1,
                    p.facility.roles.number(Robot::BOTH[r])
                ));
            }
            // Round up to the 0.01 % resolution: no group is later than the target.
            let up = ((v * 100.0 - crate::tolerance::GRID).ceil() / 100.0).min(100.0);
            if up < VJ_MIN {
                clamped += 1;
            }
            vj[r] = up.max(VJ_MIN);
            max_vj[r] = max_vj[r].max(vj[r]);
            // Duration of this group's move at the written VJ.
            actual = actual.max(target * v / vj[r]);
        }
        // The next line starts when both groups have arrived.
        timing_error = timing_error.max((actual / dt - 1.0).abs());
        drift += actual - dt;
        max_drift = max_drift.max(drift.abs());
        vjs.push(vj);
        seg.push(actual);
    }
    Speeds {
        refused,
        vjs,
        seg,
        clamped,
        max_vj,
        timing_error,
        max_drift,
    }
}

/// Robot 1's flange path length [m] at every sample (the zone's tool point), in its base frame
/// at the piece's rail position, the rail's travel along its axis added when it moves robot 1.
fn flange_arc(ev: &crate::constraints::Evaluator, p: &MappedPiece, rail: &[f64]) -> Vec<f64> {
    let n = p.len();
    let mut flange: Vec<nalgebra::Vector3<f64>> = p.q[0].iter().map(|q| ev.arm.fk(q).p).collect();
    if p.rail_moves() && p.facility.rail_robot() == Robot::Camera {
        let axis = p.facility.base_pose(Robot::Camera).r.transpose() * p.facility.rail_axis();
        for (f, r) in flange.iter_mut().zip(rail) {
            *f += axis * (r - p.rail);
        }
    }
    let mut arc = vec![0.0; n];
    for k in 1..n {
        arc[k] = arc[k - 1] + (flange[k] - flange[k - 1]).norm();
    }
    arc
}

/// Why the modelled pulses refuse the job: frames `over` the frame tolerance `tol` [mm, deg] at
/// their pulse, `merged` pulses too close to the one before.
fn pulse_refusals(
    cal: &ControllerCalibration,
    tp: &TriggerPulses,
    over: &[&PulsePrediction],
    merged: usize,
    frames: usize,
    tol: [f64; 2],
) -> Vec<String> {
    let (hold, width, pl) = (tp.hold, tp.width, cal.position_level);
    let mut refused = Vec::new();
    let how = match cal.trigger_placement {
        TriggerPlacement::Stop => format!("`stop` placement (PL=0 at the frames, hold {hold:.2} s)"),
        TriggerPlacement::Zone => format!(
            "`zone` placement (PL={pl}, zone {} mm, exposure window {} s)",
            cal.pl_zone_mm, cal.exposure_s
        ),
    };
    if let Some(w) = over.iter().max_by(|a, b| {
        (a.relative_mm / tol[0])
            .max(a.relative_deg / tol[1])
            .total_cmp(&(b.relative_mm / tol[0]).max(b.relative_deg / tol[1]))
    }) {
        refused.push(format!(
            "{} of {frames} frames are off their labels by more than the frame tolerance, {} mm / {} deg ([motion] frame_tolerance_m, frame_tolerance_deg), \
             at the modelled pulse under {how}; the worst, frame {} (sample {}), fires at sample {:.2}, \
             {:.3} mm and {:.4} deg from its camera-to-mockup label",
            over.len(),
            tol[0],
            tol[1],
            w.frame,
            w.sample,
            w.fire_at_sample,
            w.relative_mm,
            w.relative_deg
        ));
    }
    if merged > 0 {
        refused.push(format!(
            "{merged} of {frames} pulses come less than two pulse widths ({:.2} s) after the one before under {how}: \
             the camera sees one edge for both",
            2.0 * width
        ));
    }
    refused
}

/// The motion lines: to the first pose slowly and exactly, the wait for the camera, then every
/// segment at its VJ with the camera pulses after the lines the model puts them.
fn write_motion(
    l: &mut JobWriter,
    cal: &ControllerCalibration,
    plan: &PulsePlan,
    vjs: &[[f64; 2]],
    tp: &TriggerPulses,
    groups: [Robot; 2],
    rail: Robot,
) {
    let n = vjs.len() + 1;
    let (out, width) = (tp.out, tp.width);
    // Go to the first pose slowly and exactly, then wait for the camera.
    // The base position `BC` follows the robot position of the rail robot's group.
    let bc = |k: usize| format!(" BC{k:05}");
    let on = |g: usize, k: usize| if groups[g] == rail { bc(k) } else { String::new() };
    // `vjs` are in role order; the line is in group (lab) order.
    let [a, b] = groups.map(|r| r.index());
    l.line(format!(
        "MOVJ C00000{} VJ=5.00 PL=0 +MOVJ C{n:05}{} VJ=5.00 PL=0",
        on(0, 0),
        on(1, 0)
    ));
    if cal.ready_input > 0 {
        l.line(format!("WAIT IN#({})=ON", cal.ready_input));
    }
    // Camera triggers: one pulse of the stated width per frame, after the line the model puts
    // it (module doc), then the hold.
    let pulse = |l: &mut JobWriter, j: usize| {
        for _ in 0..plan.pulses_after[j] {
            l.line(format!("PULSE OT#({out}) T={width:.2}"));
        }
        if plan.pulses_after[j] > 0 && plan.hold_after[j] > 0.0 {
            l.line(format!("TIMER T={:.2}", plan.hold_after[j]));
        }
    };
    pulse(l, 0);
    for (k, vj) in vjs.iter().enumerate() {
        let plk = plan.pl[k + 1];
        l.line(format!(
            "MOVJ C{:05}{} VJ={:.2} PL={plk} +MOVJ C{:05}{} VJ={:.2} PL={plk}",
            k + 1,
            on(0, k + 1),
            vj[a],
            n + k + 1,
            on(1, k + 1),
            vj[b]
        ));
        pulse(l, k + 1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::GP12;

    #[test]
    fn vj_gives_the_segment_duration() {
        let a = [0.0; 6];
        let mut b = [0.0; 6];
        // Joint 4 moves half its max speed for 1 s: VJ 50 %.
        b[3] = 0.5 * GP12.joints[3].max_speed;
        assert!((segment_vj(&GP12, &a, &b, None, 1.0) - 50.0).abs() < 1e-12);
        // The rail is the slowest: 0.2 m in 1 s at 0.5 m/s max: 40 %.
        assert!((segment_vj(&GP12, &a, &[0.0; 6], Some((0.2, 0.5)), 1.0) - 40.0).abs() < 1e-12);
    }

    /// A piece of `n` samples 0.6 s apart in the default facility: robot 1 turns its first axis
    /// by 0.5 mrad per sample, robot 2 stands.
    fn piece(n: usize) -> MappedPiece {
        let q1 = |k: usize| [0.1 + 5e-4 * k as f64, 0.3, -0.8, 0.2, 1.5, -1.2];
        let q2 = [0.0, 0.2, -0.7, 2.8, -1.8, 2.9];
        MappedPiece {
            leg: "9.1".into(),
            dir: std::path::PathBuf::new(),
            facility: crate::facility::Facility::default(),
            scale: 1.0 / 2000.0,
            hemisphere: crate::roles::Hemisphere::North,
            t_facility: (0..n).map(|k| 0.6 * k as f64).collect(),
            q: [(0..n).map(q1).collect(), vec![q2; n]],
            dq: [vec![[5e-4 / 0.6, 0.0, 0.0, 0.0, 0.0, 0.0]; n], vec![[0.0; 6]; n]],
            g_max: None,
            rail: crate::facility::Facility::default().rail.position,
            x: None,
            curves: None,
        }
    }

    #[test]
    fn a_zone_placed_job_above_the_tolerance_is_refused_and_a_stop_placed_one_is_written() {
        let p = piece(60);
        let mut cal = ControllerCalibration {
            trigger_placement: TriggerPlacement::Zone,
            ..Default::default()
        };
        let (text, rep) = coordinated_job(&p, &cal, 10, Some("test")).unwrap();
        // The flange moves well under a millimetre per sample: a 25 mm zone is entered dozens of
        // lines early, so most pulses pile up after the last lines, frames away from their poses.
        assert!(text.is_none() && !rep.written);
        assert!(rep.worst_relative_deg > 0.1, "{rep:?}");
        assert!(rep.frames_over_tolerance > 0);
        let why = rep.refused.as_deref().unwrap();
        assert!(why.contains("frame_tolerance_m") && why.contains("ROS side"), "{why}");
        // Every pulse over the tolerance is counted, and the worst is the largest pulse's.
        let over = rep
            .pulses
            .iter()
            .filter(|x| x.relative_mm > 1.0 || x.relative_deg > 0.1)
            .count();
        assert_eq!(over, rep.frames_over_tolerance);
        // Stop placement: PL=0 at each frame, the pulse there; only the pulse rounding is left.
        cal.trigger_placement = TriggerPlacement::Stop;
        let (text, rep) = coordinated_job(&p, &cal, 10, Some("test")).unwrap();
        let text = text.expect("written");
        assert!(rep.written && rep.refused.is_none());
        assert!(
            rep.worst_relative_mm < 0.05 && rep.worst_relative_deg < 0.005,
            "{rep:?}"
        );
        assert_eq!(text.matches("PULSE OT#(1) T=0.02\r\nTIMER T=0.05\r\n").count(), 6);
        let lines: Vec<&str> = text.split("\r\n").collect();
        // Every replay line (after the move to the first pose and the camera handshake).
        for (i, l) in lines
            .iter()
            .enumerate()
            .filter(|(_, l)| l.starts_with("MOVJ C000"))
            .skip(1)
        {
            let k: usize = l[6..11].parse().unwrap();
            let frame_line = k % 10 == 0 || k == 59;
            assert_eq!(l.ends_with("PL=0"), frame_line, "{l}");
            assert_eq!(lines[i + 1].starts_with("PULSE"), k % 10 == 0, "{l}");
        }
        // The cost: 6 stops (5 frames and the last line) and 6 holds over 35.4 s mapped.
        assert!((rep.duration_s - rep.mapped_duration_s - (6.0 * 0.1 + 6.0 * 0.05)).abs() <= rep.max_drift_s + 1e-9);
    }

    #[test]
    fn job_name_fits_the_controller() {
        assert_eq!(job_name("5.2"), "LEG5_2_RR");
        assert!(job_name(&"9".repeat(60)).len() <= 32);
    }
}
