//! The controller model behind the camera pulses of the coordinated INFORM job
//! ([`crate::robot::inform::coordinated_job`]): when each `PULSE` runs, where both robots are
//! then, and how far the camera-to-mockup relative pose of the frame taken then is from the
//! frame's label.
//!
//! # The zone model (a stated assumption about the Yaskawa controller)
//!
//! Lines: line 0 moves both groups to sample 0 (PL=0, then the camera handshake), line `k`
//! (`MOVJ C<k> BC<k> … +MOVJ C<n+k> …`) to sample `k`. Job time 0 is the arrival at sample 0.
//! 1. **Motion.** A line moves both groups by joint interpolation, linear in joint space from
//!    the previous target, in the duration its written VJ gives (the slower group; segment `k`
//!    lasts `seg[k]` s, [`crate::robot::inform::segment_vj`]). Between samples the robots are
//!    at the joint-linear interpolation of the commanded (whole-pulse) positions.
//! 2. **PL=0.** The instruction after a PL=0 line runs when both groups have reached its target
//!    (positioning completed): the robots stand at the target. The stop costs `stop_settle_s`
//!    more than the VJ duration (deceleration, positioning completion, re-acceleration; ASSUMED
//!    0.1 s): timing only, no pose error.
//! 3. **PL=n > 0 (zone entry).** The instruction after a PL>0 line runs when robot 1's tool
//!    point (`///TOOL 0`: the flange) enters the positioning zone of the line's target, a
//!    sphere of radius `pl_zone_mm` (the controller's parameter for that PL, S1CxG033..040;
//!    ASSUMED 25 mm). The model takes the entry at the time the flange is `pl_zone_mm` of arc
//!    before the target along its path through the samples (arc and chord agree to a fraction
//!    of a millimetre where the path turns little within the zone), and never before the entry
//!    of the line before (the next line starts only once the previous one's zone is entered).
//! 4. **The next instruction.** A non-motion instruction (`PULSE`, `TIMER`) runs at once when
//!    reached; the motion line after it then starts. `PULSE` does not wait for its width.
//! 5. **The frame.** The camera takes its frame in the window `[fire, fire + exposure_s]` after
//!    the `PULSE` runs (output delay, trigger delay and exposure; `[controller] exposure_s`,
//!    ASSUMED 0.05 s). A frame's pose error is the worst over the start, middle and end of that
//!    window.
//! 6. **Merging.** `PULSE OT#(n) T=w` on an output that is still on (or was switched off less
//!    than `w` ago) gives the camera no new rising edge: two pulses less than `2 w` apart
//!    merge into one, and the second frame is lost.
//!
//! # Placement ([`TriggerPlacement`])
//!
//! - `stop` (default): the line that reaches a frame's pose is written with PL=0, its `PULSE`
//!   right after it, then `TIMER T=hold` (`exposure_s` rounded up to 0.01 s) so that both groups
//!   stand still through the exposure; the other lines keep `position_level`. The pulse fires at
//!   the label's pose by rule 2: the only pose error left is the rounding of the joints to whole
//!   pulses. Its cost is time: `frames x (stop_settle_s + hold)` more than the mapped duration
//!   (reported as `duration_s` against `mapped_duration_s`).
//! - `zone`: every line between poses keeps `position_level`; a frame's pulse goes after the line
//!   `j >= k` whose modelled zone entry (rule 3), plus half the exposure window, is nearest the
//!   frame's arrival time. The robots are then between samples (and within `pl_zone_mm` of the
//!   end of the piece several pulses pile up after the last line and merge); the predicted
//!   error is what refuses such a job.
//!
//! Not chosen: timer-based pulses inside a segment (`TIMER` stops the program flow, so the
//! robot stops too at PL>0 once its zone is entered), and labels moved to the predicted fire pose
//! (they rest on rules 1 and 3 exactly, which only a dry run can confirm).
//!
//! # Error against the label
//!
//! The label of a frame is the camera-to-mockup relative pose of the mapped joints of its sample
//! (FK of both robots, robot 1's base where the rail puts it: what the dataset's labels and the
//! rehearsal use): the target origin in the camera frame `r = C_CF (p_T - p_C)` and the relative
//! attitude `C_CT`. The error of a pulse is `|r_fire - r_label|` [m] and the angle of
//! `C_CT,fire^T C_CT,label` [rad] (reported in mm and deg, facility scale), with the robots where
//! rules 1-5 put them. A job with any frame above `[motion] frame_tolerance_m` or
//! `frame_tolerance_deg`, or with a merged pulse, is refused (not written).
//!
//! # What a technician confirms on the pendant (before trusting the model)
//!
//! - Rule 2: step through a job in teach mode and watch `OT#(camera_output)` on the I/O monitor:
//!   it must go on only after both groups stop at the pose of a PL=0 line.
//! - Rule 3 (`zone` only): the zone radius of the PL used (parameter S1CxG033..040) against
//!   `pl_zone_mm`; on a dry run the camera's exposure timestamps against the predicted
//!   `fire_s` of the summary.
//! - Rule 5: the camera's trigger delay plus exposure against `exposure_s`.
//! - Rule 6: that the camera triggers on the rising edge and how long the line must stay off
//!   between pulses; with `zone` placement count the camera's frames against the job's frames.
//! - The timing: a dry run's duration against `duration_s` (the settle time of a stop is
//!   assumed).

use crate::robot::pulses::TriggerPlacement;

/// The controller settings the model uses (from `[controller]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZoneModel {
    pub placement: TriggerPlacement,
    /// PL of the motion lines that carry no pulse (every line between poses with `zone`).
    pub position_level: u8,
    /// Zone radius of that PL [m] (robot 1's tool point); not used at PL=0.
    pub zone_m: f64,
    /// Written pulse width [s].
    pub width_s: f64,
    /// From the PULSE instruction to the end of the exposure [s].
    pub exposure_s: f64,
    /// `TIMER T=` written after a pulse with `stop` placement [s] (0: none).
    pub hold_s: f64,
    /// Time a PL=0 line adds to its VJ duration [s].
    pub stop_settle_s: f64,
}

/// The modelled pulse of one frame.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PulsePrediction {
    pub frame: usize,
    /// The frame's sample (its label).
    pub sample: usize,
    /// The motion line after which the PULSE is written (the sample that line reaches), and
    /// that line's PL.
    pub after_line: usize,
    pub pl: u8,
    /// Mapped time of the frame's sample from the piece's first sample [s].
    pub label_time_s: f64,
    /// Job time from the first pose [s] at which the robots reach the frame's pose.
    pub arrival_s: f64,
    /// Job time [s] at which the PULSE runs (the window of rule 5 starts).
    pub fire_s: f64,
    /// Where both robots are when it runs: the fractional sample index of the job's joint
    /// interpolation (`12.4`: 40 % of the way from sample 12 to 13; a whole number: at rest or
    /// passing that sample).
    pub fire_at_sample: f64,
    /// Worst over the exposure window: camera-to-mockup relative position error [mm] and
    /// relative attitude error [deg] against the label.
    pub relative_mm: f64,
    pub relative_deg: f64,
    /// Less than two pulse widths after the previous pulse: the camera sees no new edge.
    pub merged: bool,
}

/// What the job writes and when the model says it happens.
#[derive(Debug, Clone, PartialEq)]
pub struct PulsePlan {
    /// PL of every motion line (line 0: the move to sample 0; line k: to sample k).
    pub pl: Vec<u8>,
    /// Pulses written after each line.
    pub pulses_after: Vec<usize>,
    /// `TIMER T=` written after the pulses of each line [s] (0: none).
    pub hold_after: Vec<f64>,
    /// Job time [s] at which the robots reach sample k (positioning completed on PL=0 lines)
    /// and leave it.
    pub arrive: Vec<f64>,
    pub depart: Vec<f64>,
    /// One per frame, in frame order.
    pub pulses: Vec<PulsePrediction>,
    /// PL=0 lines after line 0.
    pub stops: usize,
}

impl PulsePlan {
    /// The job's duration from the first pose to the end of the last pose's hold [s].
    pub fn duration_s(&self) -> f64 {
        *self.depart.last().unwrap_or(&0.0)
    }

    /// Where the robots are at job time `t` [s], as a fractional sample index.
    pub fn position_at(&self, seg: &[f64], t: f64) -> f64 {
        let n = self.arrive.len();
        if n < 2 || t <= self.depart[0] {
            return 0.0;
        }
        // The last sample whose departure is before t: the robots are in its segment or past.
        let i = self.depart.partition_point(|d| *d < t) - 1;
        if i >= n - 1 {
            return (n - 1) as f64;
        }
        let u = if seg[i] > 0.0 {
            (t - self.depart[i]) / seg[i]
        } else {
            1.0
        };
        i as f64 + u.clamp(0.0, 1.0)
    }
}

/// Plan and predict the pulses of a job of `n = seg.len() + 1` samples: `seg[k]` the duration of
/// segment `k -> k+1` at its written VJ [s], `arc[k]` robot 1's flange arc length at sample k
/// [m] (its path through the samples), `t_mapped[k]` the mapped facility time [s], `frames` the
/// frame samples (increasing) and `error(x, k)` the relative pose error [m, rad] of the robots at
/// fractional sample index `x` against the label of sample `k`.
pub fn plan_pulses(
    m: &ZoneModel,
    seg: &[f64],
    arc: &[f64],
    t_mapped: &[f64],
    frames: &[usize],
    error: impl Fn(f64, usize) -> [f64; 2],
) -> PulsePlan {
    let n = seg.len() + 1;
    assert!(
        arc.len() == n && t_mapped.len() == n,
        "one arc length and time per sample"
    );
    let is_frame = {
        let mut v = vec![false; n];
        for &k in frames {
            v[k] = true;
        }
        v
    };
    let stop = m.placement == TriggerPlacement::Stop;
    // PL per line: line 0 and the last line stop; with `stop` every frame's line too.
    let pl: Vec<u8> = (0..n)
        .map(|j| {
            if j == 0 || j == n - 1 || (stop && is_frame[j]) {
                0
            } else {
                m.position_level
            }
        })
        .collect();
    let hold_after: Vec<f64> = (0..n)
        .map(|j| if stop && is_frame[j] { m.hold_s } else { 0.0 })
        .collect();
    // Timeline (rules 1, 2): arrival, departure after the hold, VJ duration, settle of a stop.
    let mut arrive = vec![0.0; n];
    let mut depart = vec![0.0; n];
    for j in 0..n {
        if j > 0 {
            arrive[j] = depart[j - 1] + seg[j - 1] + if pl[j] == 0 { m.stop_settle_s } else { 0.0 };
        }
        depart[j] = arrive[j] + hold_after[j];
    }
    // When the instruction after line j runs (rules 2, 3).
    let time_at_arc = |x: f64| -> f64 {
        if x <= arc[0] {
            return 0.0;
        }
        let i = arc.partition_point(|s| *s < x).clamp(1, n - 1) - 1;
        let d = arc[i + 1] - arc[i];
        let u = if d > 0.0 {
            ((x - arc[i]) / d).clamp(0.0, 1.0)
        } else {
            1.0
        };
        depart[i] + u * seg[i]
    };
    let mut next_runs = vec![0.0; n];
    for j in 1..n {
        next_runs[j] = if pl[j] == 0 || m.zone_m <= 0.0 {
            arrive[j]
        } else {
            time_at_arc(arc[j] - m.zone_m).max(next_runs[j - 1])
        };
    }
    // Placement.
    let placed: Vec<usize> = frames
        .iter()
        .map(|&k| {
            if stop || k == 0 {
                return k;
            }
            let mut best = (n - 1, f64::INFINITY);
            for (j, runs) in next_runs.iter().enumerate().skip(k) {
                let e = runs + 0.5 * m.exposure_s - arrive[k];
                if e.abs() < best.1.abs() {
                    best = (j, e);
                }
                if e > 0.0 {
                    break;
                }
            }
            best.0
        })
        .collect();
    let mut pulses_after = vec![0; n];
    let mut plan = PulsePlan {
        pl,
        pulses_after: vec![],
        hold_after,
        arrive,
        depart,
        pulses: vec![],
        stops: 0,
    };
    let mut prev_fire: Option<f64> = None;
    for (f, (&k, &j)) in frames.iter().zip(&placed).enumerate() {
        pulses_after[j] += 1;
        let fire = next_runs[j];
        let window = [fire, fire + 0.5 * m.exposure_s, fire + m.exposure_s];
        let (mut e_m, mut e_rad) = (0.0f64, 0.0f64);
        for t in window {
            let [a, b] = error(plan.position_at(seg, t), k);
            e_m = e_m.max(a);
            e_rad = e_rad.max(b);
        }
        let merged = prev_fire.is_some_and(|p| fire - p < 2.0 * m.width_s);
        prev_fire = Some(fire);
        plan.pulses.push(PulsePrediction {
            frame: f,
            sample: k,
            after_line: j,
            pl: plan.pl[j],
            label_time_s: t_mapped[k] - t_mapped[0],
            arrival_s: plan.arrive[k],
            fire_s: fire,
            fire_at_sample: plan.position_at(seg, fire),
            relative_mm: 1000.0 * e_m,
            relative_deg: e_rad.to_degrees(),
            merged,
        });
    }
    plan.pulses_after = pulses_after;
    plan.stops = plan.pl[1..].iter().filter(|p| **p == 0).count();
    plan
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Uniform motion: `mm` millimetres of flange travel per sample, 1 s per segment, 20
    /// samples: the segment durations, arc lengths and mapped times.
    fn line(mm: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = 20;
        let seg = vec![1.0; n - 1];
        let arc: Vec<f64> = (0..n).map(|k| 1e-3 * mm * k as f64).collect();
        let t: Vec<f64> = (0..n).map(|k| k as f64).collect();
        (seg, arc, t)
    }

    /// The relative pose error of that motion: the distance along the line (`mm` per sample),
    /// and 0.01 deg per mm.
    fn error(mm: f64) -> impl Fn(f64, usize) -> [f64; 2] {
        move |x: f64, k: usize| {
            let d = 1e-3 * mm * (x - k as f64).abs();
            [d, (0.01 * 1e3 * d).to_radians()]
        }
    }

    fn model(placement: TriggerPlacement) -> ZoneModel {
        ZoneModel {
            placement,
            position_level: 3,
            zone_m: 0.025,
            width_s: 0.02,
            exposure_s: 0.05,
            hold_s: 0.05,
            stop_settle_s: 0.1,
        }
    }

    #[test]
    fn a_pulse_after_a_pl0_line_fires_at_its_pose() {
        let (seg, arc, t) = line(2.0);
        let err = error(2.0);
        let frames = [0, 5, 10, 19];
        let p = plan_pulses(&model(TriggerPlacement::Stop), &seg, &arc, &t, &frames, err);
        for (pulse, &k) in p.pulses.iter().zip(&frames) {
            assert_eq!((pulse.after_line, pulse.pl), (k, 0));
            assert_eq!(pulse.fire_s, pulse.arrival_s);
            assert_eq!(pulse.fire_at_sample, k as f64);
            // The robots hold still through the exposure: no error at all.
            assert_eq!((pulse.relative_mm, pulse.relative_deg), (0.0, 0.0));
            assert!(!pulse.merged);
        }
        // Frames' lines stop, the others keep PL=3; each stop costs settle + hold (frame 0 and
        // the last line: the hold of frame 0 and the settle of the last line once each).
        assert_eq!(p.pl[5], 0);
        assert_eq!(p.pl[6], 3);
        assert_eq!(p.stops, 3);
        let cost = p.duration_s() - 19.0;
        assert!((cost - (3.0 * 0.1 + 4.0 * 0.05)).abs() < 1e-12, "{cost}");
        // Without a hold the robots leave the pose during the exposure: the error is that travel.
        let mut m = model(TriggerPlacement::Stop);
        m.hold_s = 0.0;
        let p = plan_pulses(&m, &seg, &arc, &t, &frames[..3], error(2.0));
        assert!((p.pulses[1].relative_mm - 2.0 * 0.05).abs() < 1e-9, "{:?}", p.pulses[1]);
    }

    #[test]
    fn zone_entry_leads_and_the_error_is_predicted() {
        // 10 mm per sample, a 25 mm zone: the instruction after line j runs 2.5 s before the
        // robots reach sample j.
        let (seg, arc, t) = line(10.0);
        let err = error(10.0);
        let mut m = model(TriggerPlacement::Zone);
        m.exposure_s = 0.0;
        let p = plan_pulses(&m, &seg, &arc, &t, &[0, 5, 10], err);
        assert_eq!(p.pl[1..18].iter().filter(|x| **x == 3).count(), 17);
        assert_eq!(p.stops, 1);
        assert_eq!(p.pulses[0].relative_mm, 0.0);
        for (pulse, k) in p.pulses[1..].iter().zip([5usize, 10]) {
            assert!(pulse.after_line == k + 2 || pulse.after_line == k + 3, "{pulse:?}");
            // Half a sample from the pose: 5 mm, 0.05 deg.
            assert!((pulse.relative_mm - 5.0).abs() < 1e-9, "{pulse:?}");
            assert!((pulse.relative_deg - 0.05).abs() < 1e-9, "{pulse:?}");
            assert!(((pulse.fire_s - pulse.arrival_s).abs() - 0.5).abs() < 1e-9, "{pulse:?}");
        }
    }

    #[test]
    fn pulses_near_the_end_pile_up_and_merge() {
        // 2 mm per sample and a 25 mm zone: the zone of line j is entered 12.5 s before the
        // robots reach sample j, and no line after 18 enters its zone later than 5.5 s (the last
        // line stops: its next instruction runs at 19.1 s, after the settle).
        let (seg, arc, t) = line(2.0);
        let err = error(2.0);
        let p = plan_pulses(&model(TriggerPlacement::Zone), &seg, &arc, &t, &[0, 4, 8, 12, 16], err);
        let [_, f4, f8, f12, f16] = &p.pulses[..] else { panic!() };
        assert_eq!((f4.after_line, f4.merged), (16, false));
        // Frames 8 and 12 both go after line 18: the same instant, one edge.
        assert_eq!((f8.after_line, f12.after_line), (18, 18));
        assert_eq!(f8.fire_s, f12.fire_s);
        assert!(f12.merged && !f8.merged);
        assert!((f8.relative_mm - 5.0).abs() < 1e-9, "{f8:?}");
        // Frame 16 fires at the last pose, 3 samples on.
        assert_eq!(f16.after_line, 19);
        assert!((f16.fire_s - 19.1).abs() < 1e-12);
        assert!((f16.relative_mm - 6.0).abs() < 1e-9, "{f16:?}");
    }

    #[test]
    fn position_follows_holds_and_segments() {
        let (seg, arc, t) = line(2.0);
        let err = error(2.0);
        let p = plan_pulses(&model(TriggerPlacement::Stop), &seg, &arc, &t, &[0, 5], err);
        // At rest at 0 through the hold, then moving.
        assert_eq!(p.position_at(&seg, 0.03), 0.0);
        assert!((p.position_at(&seg, 0.05 + 0.5) - 0.5).abs() < 1e-12);
        // Past the end: the last sample.
        assert_eq!(p.position_at(&seg, 1e6), 19.0);
    }
}
