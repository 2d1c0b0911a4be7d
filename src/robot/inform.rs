//! One coordinated Yaskawa INFORM job (`.JBI`) per mapped piece that replays its timing on both
//! robots and the rail.
//!
//! Control groups: `R1` with the rail as its base axis (`///GROUP1 RB1,BS1`), `R2`
//! (`///GROUP2 RB2`). Every sample k is one robot position `C` per robot (pulses, robot 2's
//! after the `///RB2` marker) and one base position `BC` (rail pulses of the rail at sample k:
//! the piece's rail position throughout, or its curve, [`MappedPiece::rail_state`]); sample k+1
//! is reached by one line that starts both groups together:
//!
//! ```text
//! MOVJ C<k+1> BC<k+1> VJ=<v1> PL=<pl> +MOVJ C<n+k+1> VJ=<v2> PL=<pl>
//! ```
//!
//! Per-segment speed from the mapped timing: joint interpolation moves every axis of a group so
//! that the slowest-limited axis runs at VJ percent of its maximum speed, so a segment of duration
//! `dt = t_{k+1} - t_k` needs `VJ = 100 max_j |dq_j| / (vmax_j dt)` (j over the group's axes, the
//! rail's move with `rail_max_speed`; `vmax_j` = the GP12's published maximum joint speeds). VJ has a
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
//! 2K, …; the width rounded to the controller's 0.01 s). With PL > 0 the controller runs the
//! instruction after a motion line as soon as the tool point enters the positioning zone of
//! that line's target (radius `pl_zone_mm`, the controller's parameter for the PL used), before
//! the pose. So each frame's pulse is placed after the motion line `j >= k` whose modelled zone
//! entry (robot 1's flange `pl_zone_mm` of arc before pose `j`, the rail's travel included,
//! time linear in arc between samples) is nearest the frame's time ([`trigger_lines`]); the
//! residual, and the flange travel it means, are [`JobReport::max_trigger_error_s`] and
//! [`JobReport::max_trigger_error_mm`].
//! Frame 0 is at the first pose, reached with PL=0 (the pulse runs on arrival); the last line
//! has PL=0 too. The model (zone measured along robot 1's flange path, VJ timing exact) is
//! an assumption to check on a dry run with the camera's exposure timestamps. When the lamp
//! distance follows a curve a header comment gives the range of the frames' exposure factors
//! (per frame in the run's trigger list). With `ready_input` > 0 the job waits for `IN#(ready_input)`
//! before the first motion (camera ready handshake). Line endings are CRLF; the `///DATE` line is
//! fixed so the output is deterministic.
//!
//! The one INFORM writer of the program is here ([`JobWriter`]: the `//POS` header, the pulse
//! positions with their 32-bit overflow check, the `//INST` header, the comment sanitiser
//! [`comment`] and the job names [`job_name_with_suffix`]); the dataset's per-robot
//! stop-and-dwell jobs ([`crate::dataset::job_file`]) are written through it too.

use crate::kinematics::GP12;
use crate::products::MappedPiece;
use crate::robot::pulses::ControllerCalibration;
use crate::roles::Robot;

/// Why a job cannot be written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InformError {
    #[error("leg {leg}: {message}")]
    Invalid { leg: String, message: String },
}

/// What the job replays and how closely.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct JobReport {
    pub name: String,
    pub positions: usize,
    pub frames: usize,
    /// Sum of the segment durations [s] (facility time of the piece).
    pub duration_s: f64,
    /// Segments whose VJ was raised to the 0.01 % minimum (they run faster than mapped).
    pub clamped_segments: usize,
    /// Largest VJ written per robot [%].
    pub max_vj: [f64; 2],
    /// Largest relative difference between a segment's mapped duration and the duration its
    /// written (0.01-rounded) VJ gives, over both robots and every moving segment.
    pub max_timing_error: f64,
    /// Largest difference between the run's arrival time at a sample (the slower group of each
    /// line, at the written VJ) and the mapped facility time [s]. The rounding error of one
    /// segment is carried into the next segment's target, so it does not accumulate.
    pub max_drift_s: f64,
    /// The placeholder reason when written with placeholder pulses.
    pub placeholder: Option<String>,
    /// Trigger pulse width written (`PULSE OT#(n) T=`, 0.01 s resolution) [s].
    pub pulse_width_s: f64,
    /// Positioning zone radius assumed for the PL of the motion lines [mm].
    pub pl_zone_mm: f64,
    /// Frames whose pulse follows a later motion line than the frame's own (PL lead).
    pub shifted_triggers: usize,
    /// Largest |modelled pulse time - frame time| over the frames [s], and the camera flange's
    /// travel over that time [mm] (the pose error a frame taken then has).
    pub max_trigger_error_s: f64,
    pub max_trigger_error_mm: f64,
    /// Frames whose modelled pulse is more than one sample period from the frame's time (near
    /// the end of a piece, where no later line's zone entry comes late enough), and the largest
    /// error among the others [s].
    pub triggers_off_by_a_sample: usize,
    pub max_trigger_error_within_s: f64,
}

/// Where the pulse of each frame goes: after the motion line that reaches sample `j`, chosen so
/// that the modelled zone entry of `j` (robot 1's tool point `zone` metres of arc before pose
/// `j`, from the arc length `s` of its flange path through the samples at times `t`) falls
/// nearest the frame's time. Returns `(j, entry time - frame time)` per frame; with no zone the
/// pulse runs on arrival at the frame's own pose (`j = k`, error 0).
pub fn trigger_lines(s: &[f64], t: &[f64], frames: &[usize], zone: f64) -> Vec<(usize, f64)> {
    let n = s.len();
    // Time at arc length x (linear in arc between samples; clamped to the path).
    let time_at = |x: f64| -> f64 {
        if x <= s[0] {
            return t[0];
        }
        for k in 1..n {
            if x <= s[k] {
                let d = s[k] - s[k - 1];
                let u = if d > 0.0 { (x - s[k - 1]) / d } else { 1.0 };
                return t[k - 1] + u * (t[k] - t[k - 1]);
            }
        }
        t[n - 1]
    };
    frames
        .iter()
        .map(|&k| {
            if zone <= 0.0 || k == 0 {
                // Sample 0 is reached with PL=0 (the job stops there before the replay).
                return (k, 0.0);
            }
            let mut best = (n - 1, f64::INFINITY);
            for j in k..n {
                // The last line has PL=0: its next instruction runs on arrival.
                let entry = if j == n - 1 { t[j] } else { time_at(s[j] - zone) };
                let e = entry - t[k];
                if e.abs() < best.1.abs() {
                    best = (j, e);
                }
                if e > 0.0 {
                    break;
                }
            }
            best
        })
        .collect()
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

/// VJ [%] that moves from `a` to `b` (with the rail move `ds`, robot 1 only) in `dt` seconds.
pub fn segment_vj(a: &[f64; 6], b: &[f64; 6], ds: Option<(f64, f64)>, dt: f64) -> f64 {
    let mut need: f64 = 0.0;
    for (j, spec) in GP12.joints.iter().enumerate() {
        need = need.max((b[j] - a[j]).abs() / (spec.max_speed * dt));
    }
    if let Some((d, vmax)) = ds {
        need = need.max(d.abs() / (vmax * dt));
    }
    100.0 * need
}

/// The coordinated job of a piece. `every` selects the frame poses (samples 0, K, 2K, …);
/// `placeholder` is the reason the calibration is a placeholder (the job then says DO NOT RUN).
pub fn coordinated_job(
    p: &MappedPiece,
    cal: &ControllerCalibration,
    every: usize,
    placeholder: Option<&str>,
) -> Result<(String, JobReport), InformError> {
    let err = |message: String| InformError::Invalid {
        leg: p.leg.clone(),
        message,
    };
    let n = p.len();
    if every == 0 {
        return Err(err("every must be at least 1".into()));
    }
    if 2 * n > 9999 {
        return Err(err(format!("{n} samples: two robots' positions exceed 9999")));
    }
    let name = job_name(&p.leg);
    let mut l = JobWriter::new(&name, [2 * n, n]);
    for (k, q) in p.q[0].iter().enumerate() {
        l.position(k, &cal.pulses(Robot::Camera, q))
            .map_err(|c| err(format!("sample {k} robot 1: pulses {c:?} overflow")))?;
    }
    l.line("///RB2");
    for (k, q) in p.q[1].iter().enumerate() {
        l.position(n + k, &cal.pulses(Robot::Mockup, q))
            .map_err(|c| err(format!("sample {k} robot 2: pulses {c:?} overflow")))?;
    }
    l.line("///BASE");
    l.line("///POSTYPE PULSE");
    l.line("///PULSE");
    // The rail per sample: its curve, or the piece's position throughout.
    let rail: Vec<f64> = (0..n).map(|k| p.rail_state(k)[0]).collect();
    let rail_moves = p.rail_moves();
    if rail_moves {
        for (k, r) in rail.iter().enumerate() {
            let bc = cal.rail_pulses(*r);
            if !fits(bc) {
                return Err(err(format!("sample {k}: rail pulses {bc} overflow")));
            }
            l.line(format!("BC{k:05}={bc}"));
        }
    } else {
        let bc = cal.rail_pulses(p.rail);
        if !fits(bc) {
            return Err(err(format!("rail pulses {bc} overflow")));
        }
        for k in 0..n {
            l.line(format!("BC{k:05}={bc}"));
        }
    }
    l.instructions(
        if placeholder.is_some() {
            "PLACEHOLDER PULSES - DO NOT RUN"
        } else {
            "RAFFAELLO COORDINATED REPLAY"
        },
        &["///GROUP1 RB1,BS1", "///GROUP2 RB2"],
    );
    let duration = p.time_from_start(n - 1);
    let frames = (0..n).step_by(every).count();
    let out = cal.camera_output;
    let mut head = vec![
        "RAFFAELLO COORDINATED REPLAY".to_string(),
        format!("LEG {}", p.leg),
        format!("R1 CAMERA+RAIL, R2 MOCKUP"),
        format!("{n} SAMPLES, {duration:.2} S"),
        if rail_moves {
            let (lo, hi) = rail
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
            format!("RAIL {lo:.4}-{hi:.4} M (CURVE)")
        } else {
            format!("RAIL {:.4} M (CONSTANT)", p.rail)
        },
        format!("{frames} FRAMES, EVERY {every}"),
        format!(
            "TRIGGER PULSE OT#({out}) T={:.2}",
            (cal.trigger_pulse_s * 100.0).round().max(1.0) / 100.0
        ),
        format!("SPEEDS VJ FROM MAPPED TIMING"),
        format!("PL={} BETWEEN POSES", cal.position_level),
    ];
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
        let (lo, hi) = (0..n)
            .step_by(every)
            .map(|k| p.exposure(k))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
        head.push(format!("EXPOSURE {lo:.3}-{hi:.3} (RUN.JSON)"));
    }
    for h in &head {
        l.comment(h);
    }
    let pl = cal.position_level;
    // Go to the first pose slowly and exactly, then wait for the camera.
    l.line(format!("MOVJ C00000 BC00000 VJ=5.00 PL=0 +MOVJ C{n:05} VJ=5.00 PL=0"));
    if cal.ready_input > 0 {
        l.line(format!("WAIT IN#({})=ON", cal.ready_input));
    }
    // Camera triggers: one pulse of the stated width per frame, after the motion line whose
    // modelled zone entry is nearest the frame's time (module doc).
    let width = (cal.trigger_pulse_s * 100.0).round().max(1.0) / 100.0;
    let frame_samples: Vec<usize> = (0..n).step_by(every).collect();
    let arm = crate::kinematics::Arm::gp12();
    let mut flange: Vec<nalgebra::Vector3<f64>> = p.q[0].iter().map(|q| arm.fk(q).p).collect();
    if rail_moves {
        // Robot 1's base moves with the rail: the flange path (in the base frame at the piece's
        // rail position) gains the rail's travel along its axis.
        let axis = p.facility.base_pose(Robot::Camera).r.transpose() * p.facility.rail_axis();
        for (f, r) in flange.iter_mut().zip(&rail) {
            *f += axis * (r - p.rail);
        }
    }
    let mut arc = vec![0.0; n];
    for k in 1..n {
        arc[k] = arc[k - 1] + (flange[k] - flange[k - 1]).norm();
    }
    let zone = if cal.position_level == 0 {
        0.0
    } else {
        cal.pl_zone_mm / 1000.0
    };
    let placed = trigger_lines(&arc, &p.t_facility, &frame_samples, zone);
    let mut after: Vec<usize> = vec![0; n];
    let (mut shifted, mut worst_s, mut worst_m) = (0usize, 0.0f64, 0.0f64);
    let (mut off, mut worst_within) = (0usize, 0.0f64);
    for (&k, &(j, e)) in frame_samples.iter().zip(&placed) {
        // The mean sample period of the piece.
        let period = (p.t_facility[n - 1] - p.t_facility[0]) / (n - 1) as f64;
        if e.abs() > period {
            off += 1;
        } else {
            worst_within = worst_within.max(e.abs());
        }
        after[j] += 1;
        shifted += usize::from(j != k);
        worst_s = worst_s.max(e.abs());
        // Flange travel over the timing error (speed of the segment around the frame).
        let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
        let v = (arc[b] - arc[a]) / (p.t_facility[b] - p.t_facility[a]).max(f64::MIN_POSITIVE);
        worst_m = worst_m.max(v * e.abs());
    }
    let pulse = |l: &mut JobWriter, count: usize| {
        for _ in 0..count {
            l.line(format!("PULSE OT#({out}) T={width:.2}"));
        }
    };
    pulse(&mut l, after[0]);
    let mut clamped = 0;
    let mut max_vj = [0.0f64; 2];
    let mut timing_error = 0.0f64;
    // Cumulative time difference (run - mapped) [s] at the current sample.
    let mut drift = 0.0f64;
    let mut max_drift = 0.0f64;
    for k in 0..n - 1 {
        let dt = p.t_facility[k + 1] - p.t_facility[k];
        // Aim at the mapped arrival time of sample k+1 (error diffusion of the VJ rounding).
        let target = (dt - drift).max(0.5 * dt);
        let mut vj = [0.0; 2];
        let mut actual: f64 = 0.0;
        for r in 0..2 {
            // Robot 1's group moves the rail (its base axis) from sample k to k+1 too.
            let ds = if r == 0 {
                Some((rail[k + 1] - rail[k], cal.rail_max_speed))
            } else {
                None
            };
            let v = segment_vj(&p.q[r][k], &p.q[r][k + 1], ds, target);
            if v > 100.0 {
                return Err(err(format!(
                    "segment {k}->{}: robot {} needs VJ={v:.2} % (> 100 %) to keep the mapped timing",
                    k + 1,
                    r + 1
                )));
            }
            // Round up to the 0.01 % resolution: no group is later than the target.
            let up = ((v * 100.0 - 1e-9).ceil() / 100.0).min(100.0);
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
        let last = k + 1 == n - 1;
        let plk = if last { 0 } else { pl };
        l.line(format!(
            "MOVJ C{:05} BC{:05} VJ={:.2} PL={plk} +MOVJ C{:05} VJ={:.2} PL={plk}",
            k + 1,
            k + 1,
            vj[0],
            n + k + 1,
            vj[1]
        ));
        pulse(&mut l, after[k + 1]);
    }
    let report = JobReport {
        name,
        positions: n,
        frames,
        duration_s: duration,
        clamped_segments: clamped,
        max_vj,
        max_timing_error: timing_error,
        max_drift_s: max_drift,
        placeholder: placeholder.map(String::from),
        pulse_width_s: width,
        pl_zone_mm: zone * 1000.0,
        shifted_triggers: shifted,
        max_trigger_error_s: worst_s,
        max_trigger_error_mm: worst_m * 1000.0,
        triggers_off_by_a_sample: off,
        max_trigger_error_within_s: worst_within,
    };
    Ok((l.finish(), report))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vj_gives_the_segment_duration() {
        let a = [0.0; 6];
        let mut b = [0.0; 6];
        // Joint 4 moves half its max speed for 1 s: VJ 50 %.
        b[3] = 0.5 * GP12.joints[3].max_speed;
        assert!((segment_vj(&a, &b, None, 1.0) - 50.0).abs() < 1e-12);
        // The rail is the slowest: 0.2 m in 1 s at 0.5 m/s max: 40 %.
        assert!((segment_vj(&a, &[0.0; 6], Some((0.2, 0.5)), 1.0) - 40.0).abs() < 1e-12);
    }

    #[test]
    fn trigger_moves_later_by_the_zone_lead() {
        // Uniform motion: 10 mm per sample, 1 s per sample; a 25 mm zone.
        let s: Vec<f64> = (0..20).map(|k| 0.01 * k as f64).collect();
        let t: Vec<f64> = (0..20).map(|k| k as f64).collect();
        let placed = trigger_lines(&s, &t, &[0, 5, 10], 0.025);
        assert_eq!(placed[0], (0, 0.0));
        // Entry of the zone of pose j is at arc s_j - 25 mm, i.e. at time j - 2.5 s: the pulse
        // after line 7 or 8 runs 0.5 s from the frame's time.
        for (&(j, e), k) in placed[1..].iter().zip([5usize, 10]) {
            assert!(j == k + 2 || j == k + 3, "{j}");
            assert!((e.abs() - 0.5).abs() < 1e-12, "{e}");
        }
        // No zone (PL=0): on arrival.
        assert_eq!(trigger_lines(&s, &t, &[5], 0.0), vec![(5, 0.0)]);
    }

    #[test]
    fn job_name_fits_the_controller() {
        assert_eq!(job_name("5.2"), "LEG5_2_RR");
        assert!(job_name(&"9".repeat(60)).len() <= 32);
    }
}
