//! The controller rehearsal's figure (`<stem>_rehearsal.png`): the worst row of every
//! constraint group per controller step (`g <= 0` holds; the rows in m, deg and deg/s), and the
//! peak |acceleration| and |jerk| over the 13 axes relative to their `[motion]` limits (and
//! the rail's speed ratio where its rail follows a curve), against time from the run's start
//! [s]. The data are the rehearsal's ([`crate::robot::rehearse::rehearse`]).

use crate::constraints::GROUP_NAMES;
use crate::robot::poly::{secs, PartKind};
use crate::robot::rehearse::{Rehearsal, Trace};
use crate::robot::run::Run;

/// The rehearsal figure: worst row per group and the acceleration and jerk ratios over time.
pub fn figure(path: &std::path::Path, r: &Rehearsal, tr: &Trace, run: &Run) -> Result<(), crate::plot::PlotError> {
    use crate::plot::{render_lines, LinePanel, Series};
    // At most ~3000 points per series: the max over each bin (the worst is kept).
    let bins = 3000usize;
    let stride = tr.t.len().div_ceil(bins).max(1);
    let binned = |f: &dyn Fn(usize) -> f64| -> Vec<(f64, f64)> {
        (0..tr.t.len())
            .step_by(stride)
            .map(|a| {
                let b = (a + stride).min(tr.t.len());
                let v = (a..b).map(f).fold(f64::NEG_INFINITY, f64::max);
                (tr.t[a], v)
            })
            .collect()
    };
    let (x0, x1) = (0.0, r.duration_s);
    let zero = |x0: f64, x1: f64| Series {
        label: "limit".into(),
        points: vec![(x0, 0.0), (x1, 0.0)],
        color: 3,
        dashed: true,
    };
    // The axis range of a panel: every solid series and the limit line `limit` (a dashed
    // series does not set the range by itself, so a limit far from the data would fall off the
    // axes), padded by 5 %.
    let with_limit = |series: &[Series], limit: f64| -> Option<(f64, f64)> {
        let (lo, hi) = series
            .iter()
            .filter(|s| !s.dashed)
            .flat_map(|s| s.points.iter().map(|p| p.1))
            .filter(|v| v.is_finite())
            .fold((limit, limit), |(a, b), v| (a.min(v), b.max(v)));
        let pad = 0.05 * (hi - lo).max(1e-12);
        Some((lo - pad, hi + pad))
    };
    let bounds: Vec<String> = run
        .parts
        .iter()
        .map(|p| format!("{} {:.1}", p.part_label(), secs(p.t1_ns)))
        .collect();
    let mapped = run
        .parts
        .iter()
        .find(|p| p.kind == PartKind::Mapped)
        .map(|p| (secs(p.t0_ns), secs(p.t1_ns)));
    // One panel per unit: the rows in metres, the joint angles and the joint speeds (shown in
    // degrees and degrees per second).
    let unit_panel = |unit: &str, shown: &str, factor: f64, title: String| -> LinePanel {
        let mut series: Vec<Series> = (0..GROUP_NAMES.len())
            .filter(|&gi| crate::constraints::LAYOUT[gi].unit == unit)
            .map(|gi| {
                let mut points = binned(&|k| tr.group_worst[k][gi] * factor);
                // The no-shadow row is about a frame: it applies in the mapped span only (the
                // verdict does not judge it outside), so it is drawn there only.
                if gi == crate::constraints::Group::NoShadow.index() {
                    if let Some((a, b)) = mapped {
                        points.retain(|p| p.0 >= a && p.0 <= b);
                    }
                }
                Series {
                    label: GROUP_NAMES[gi].to_string(),
                    points,
                    color: gi,
                    dashed: false,
                }
            })
            .collect();
        series.push(zero(x0, x1));
        let y_range = with_limit(&series, 0.0);
        LinePanel {
            title,
            x_label: "time from start [s]".into(),
            y_label: format!("g (<= 0 holds) [{shown}]"),
            series,
            y_axis: crate::plot::YAxis::Linear,
            y_range,
        }
    };
    let deg = 180.0 / std::f64::consts::PI;
    let ratio_series: Vec<Series> = vec![
        Series {
            label: "acceleration".into(),
            points: binned(&|k| tr.acc_ratio[k]),
            color: 0,
            dashed: false,
        },
        Series {
            label: "jerk".into(),
            points: binned(&|k| tr.jerk_ratio[k]),
            color: 1,
            dashed: false,
        },
    ]
    .into_iter()
    // The rail's speed, when it follows a curve (its speed is no row of the verdict).
    .chain((tr.rail_speed_ratio.len() == tr.t.len()).then(|| Series {
        label: "rail speed".into(),
        points: binned(&|k| tr.rail_speed_ratio[k]),
        color: 2,
        dashed: false,
    }))
    .chain([Series {
        label: "limit".into(),
        points: vec![(x0, 1.0), (x1, 1.0)],
        color: 3,
        dashed: true,
    }])
    .collect();
    let ratio_range = with_limit(&ratio_series, 1.0);
    let panels = vec![
        unit_panel("m", "m", 1.0, "distance rows: worst per group".into()),
        unit_panel("rad", "deg", deg, "angle rows: worst per group".into()),
        unit_panel("rad/s", "deg/s", deg, "joint speed rows: worst per group".into()),
        LinePanel {
            title: "peak over the 13 axes, relative to the [motion] limit".into(),
            x_label: "time from start [s]".into(),
            y_label: "|value| / limit [-]".into(),
            series: ratio_series,
            y_axis: crate::plot::YAxis::Linear,
            y_range: ratio_range,
        },
    ];
    render_lines(
        path,
        &panels,
        2,
        2,
        &format!(
            "Controller rehearsal of leg {}: {} - {} at {} Hz; parts end at [s]: {}",
            r.leg,
            if r.passed() { "runnable" } else { "NOT RUNNABLE" },
            if r.interpolation.starts_with("quintic") {
                "quintic"
            } else {
                "cubic"
            },
            r.rate_hz,
            bounds.join(", ")
        ),
    )
}
