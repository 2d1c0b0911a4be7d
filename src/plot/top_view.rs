//! The setup plan's top view (`plan_top.png`): the cage seen from above (+z), robot 1's rail and
//! bases, robot 2's base, every lamp candidate and the poses the plan uses, each with an arrow
//! along its lamp axis, a name placed where it hides nothing, and a list of the legs beside it.
//!
//! Contract: the figure draws [`TopView`] only, plain data the caller builds from a plan and
//! its facility (positions in metres in the facility frame F, projected onto x, y); it
//! computes nothing about the plan. x and y share one scale (pixels per metre), so the
//! chart's size follows the cage; used poses at (nearly) the same x, y (stacked in height) are
//! drawn apart, outwards from the cage's centre.

use super::{render_png, series_color, PlotError, FONT};
use crate::roles::{Robot, Roles};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// What the top view draws (metres, facility frame F; (x, y) pairs are the projection onto
/// the floor).
#[derive(Debug, Clone, PartialEq)]
pub struct TopView {
    /// The cage's bounds [m] along x, y and z.
    pub cage_x: [f64; 2],
    pub cage_y: [f64; 2],
    pub cage_z: [f64; 2],
    /// The rail's travel [m].
    pub rail_travel: f64,
    /// The robot the rail carries.
    pub rail_robot: crate::roles::Robot,
    /// Which lab robot has which role (the labels name the lab's robots).
    pub roles: crate::roles::Roles,
    /// The rail robot's base (x, y) [m] at both ends of the rail (0 and the travel).
    pub rail_ends: [(f64, f64); 2],
    /// The rail robot's base at each rail position the plan uses, ascending: (rail [m], (x, y)
    /// [m]).
    pub rail_bases: Vec<(f64, (f64, f64))>,
    /// The other robot's base (x, y) [m].
    pub fixed_base: (f64, f64),
    /// Every lamp candidate's (x, y) [m].
    pub candidates: Vec<(f64, f64)>,
    /// The lamp poses the plan uses, in candidate order.
    pub poses: Vec<PoseShown>,
    /// Every leg, in mission order.
    pub legs: Vec<LegShown>,
    /// Lamp moves between legs.
    pub lamp_moves: usize,
    /// Legs with a setup feasible on every sample.
    pub legs_mapped: usize,
}

/// A lamp pose the plan uses.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseShown {
    pub name: String,
    /// Lamp position [m].
    pub position: [f64; 3],
    /// Lamp axis `s_F` (from the scene towards the lamp; any length).
    pub axis: [f64; 3],
    /// The legs it serves, in mission order.
    pub legs: Vec<String>,
}

/// One leg's row in the list beside the chart.
#[derive(Debug, Clone, PartialEq)]
pub struct LegShown {
    pub leg: String,
    pub lamp_name: String,
    /// Rail position [m].
    pub rail: f64,
    pub feasible: bool,
}

/// Characters per line of the top view's key.
const KEY_WRAP: usize = 52;

/// The key's fixed rows: robot 1, robot 2 (the rail robot's base at each rail position used),
/// the candidates.
fn fixed_keys(rail: Robot, roles: Roles) -> [String; 3] {
    let base = |r: Robot| {
        let used = if r == rail { ", at each rail position used" } else { "" };
        format!("robot {} base ({}){used}", roles.number(r), r.payload())
    };
    let [a, b] = roles.lab_order();
    [
        base(a),
        base(b),
        "lamp candidates (every height at one dot)".to_string(),
    ]
}

/// The candidates' grey.
const CANDIDATE_GREY: RGBColor = RGBColor(170, 170, 170);

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
type Chart<'c, 'a> = ChartContext<'c, BitMapBackend<'a>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
type Drawn<T = ()> = Result<T, Box<dyn std::error::Error>>;

/// The figure's size: pixels per metre (x and y alike), the chart's width and the whole.
struct Layout {
    px_per_m: f64,
    plot_w: u32,
    size: (u32, u32),
}

/// Draw the top view into `path`.
pub fn plot_top_view(path: &Path, v: &TopView) -> Result<(), PlotError> {
    // The key below the list: three fixed rows and one per pose used (with its legs), wrapped.
    let pose_keys: Vec<String> = v
        .poses
        .iter()
        .map(|u| format!("{}: legs {}", u.name, u.legs.join(", ")))
        .collect();
    let lay = layout(v, &pose_keys);
    let shown = spread_stacked(v, lay.px_per_m);
    render_png(path, lay.size, |root| {
        let (plot, legend) = root.split_horizontally(lay.plot_w);
        let mut chart = frame(&plot, v)?;
        draw_cage(&mut chart, v)?;
        draw_robots(&mut chart, v)?;
        // Every candidate (grey), the used ones coloured with an arrow along the lamp axis
        // (horizontal part, towards the scene) and their name.
        chart.draw_series(
            v.candidates
                .iter()
                .map(|&(x, y)| Circle::new((x, y), 4, CANDIDATE_GREY.filled())),
        )?;
        // Arrows and markers first; the names after, each placed where it overlaps no marker,
        // arrow or earlier name (the first of a few offsets around its marker that fits).
        let marks = draw_poses(&mut chart, v, &shown)?;
        draw_names(&plot, &mut chart, v, &marks)?;
        draw_legend(&legend, v, &pose_keys)
    })
}

/// Equal scales on x and y: the chart's pixel size follows the cage; the list beside it is as
/// tall as its rows and the wrapped key.
fn layout(v: &TopView, pose_keys: &[String]) -> Layout {
    let (span_x, span_y) = (v.cage_x[1] - v.cage_x[0], v.cage_y[1] - v.cage_y[0]);
    let px_per_m = (900.0 / span_x).min(640.0 / span_y);
    let (pw, ph) = (
        (span_x * px_per_m) as u32 + 30 + 60,
        (span_y * px_per_m) as u32 + 30 + 50 + 40,
    );
    let list_w = 430u32;
    let key_h: u32 = fixed_keys(v.rail_robot, v.roles)
        .iter()
        .map(String::as_str)
        .chain(pose_keys.iter().map(String::as_str))
        .map(|t| 22 + 19 * (wrap_words(t, KEY_WRAP).len() as u32 - 1))
        .sum();
    let list_h = 60 + 24 * (v.legs.len() as u32 + 9) + 20 + key_h;
    Layout {
        px_per_m,
        plot_w: pw,
        size: (pw + list_w, ph.max(list_h)),
    }
}

/// Where each used pose is drawn: at its (x, y), except that poses at (nearly) the same x, y
/// (stacked in height) are drawn apart: each later one is moved by a fixed step along the
/// direction away from the cage centre.
fn spread_stacked(v: &TopView, px_per_m: f64) -> Vec<(f64, f64)> {
    let mut shown: Vec<(f64, f64)> = Vec::new();
    for l in &v.poses {
        let (mut x, mut y) = (l.position[0], l.position[1]);
        let same = shown
            .iter()
            .zip(&v.poses)
            .filter(|(_, o)| {
                let q = &o.position;
                (q[0] - l.position[0]).hypot(q[1] - l.position[1]) < 0.05
            })
            .count();
        if same > 0 {
            let (cx, cy) = ((v.cage_x[0] + v.cage_x[1]) / 2.0, (v.cage_y[0] + v.cage_y[1]) / 2.0);
            let (dx, dy) = (x - cx, y - cy);
            let n = dx.hypot(dy).max(crate::tolerance::LENGTH_M);
            let step = 28.0 / px_per_m * same as f64;
            x += dx / n * step;
            y += dy / n * step;
        }
        shown.push((x, y));
    }
    shown
}

/// A text style of `size` px anchored at (`h`, `v`).
fn text(size: u32, h: HPos, v: VPos) -> TextStyle<'static> {
    TextStyle::from((FONT, size).into_font()).pos(Pos::new(h, v))
}

/// A robot's colour (the robots keep the first two series colours).
fn robot_color(r: Robot) -> RGBColor {
    series_color(r.index())
}

/// The colour of the `k`-th used pose (after the robots' two).
fn pose_color(k: usize) -> RGBColor {
    series_color(2 + k % 8)
}

/// The chart over the cage's x, y with its caption and mesh.
fn frame<'c, 'a>(plot: &'c Area<'a>, v: &TopView) -> Drawn<Chart<'c, 'a>> {
    let mut chart = ChartBuilder::on(plot)
        .caption(
            format!(
                "Setup plan, top view: {} lamp pose(s), {} move(s), {} of {} legs mapped",
                v.poses.len(),
                v.lamp_moves,
                v.legs_mapped,
                v.legs.len()
            ),
            (FONT, 22),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(v.cage_x[0]..v.cage_x[1], v.cage_y[0]..v.cage_y[1])?;
    chart
        .configure_mesh()
        .x_desc("x [m] (facility frame F)")
        .y_desc("y [m]")
        .label_style((FONT, 16))
        .light_line_style(RGBColor(238, 238, 238))
        .draw()?;
    Ok(chart)
}

/// Cage outline, labelled.
fn draw_cage(chart: &mut Chart, v: &TopView) -> Drawn {
    let (cx, cy, cz) = (v.cage_x, v.cage_y, v.cage_z);
    chart.draw_series(std::iter::once(PathElement::new(
        vec![
            (cx[0], cy[0]),
            (cx[1], cy[0]),
            (cx[1], cy[1]),
            (cx[0], cy[1]),
            (cx[0], cy[0]),
        ],
        BLACK.stroke_width(3),
    )))?;
    chart.draw_series(std::iter::once(
        EmptyElement::at((cx[0], cy[1]))
            + Text::new(
                format!(
                    "cage wall: x {:.2} to {:.2} m, y {:.2} to {:.2} m, z {:.2} to {:.2} m",
                    cx[0], cx[1], cy[0], cy[1], cz[0], cz[1]
                ),
                (8, 8),
                text(15, HPos::Left, VPos::Top),
            ),
    ))?;
    Ok(())
}

/// The rail (travel) with its two ends labelled, the rail robot's bases at the rail positions
/// the plan uses, and the other robot's base.
fn draw_robots(chart: &mut Chart, v: &TopView) -> Drawn {
    let [r1a, r1b] = v.rail_ends;
    let grey = RGBColor(120, 120, 120);
    chart.draw_series(std::iter::once(PathElement::new(vec![r1a, r1b], grey.stroke_width(8))))?;
    for (pt, label) in [
        (r1a, "rail 0 m".to_string()),
        (r1b, format!("rail {:.2} m", v.rail_travel)),
    ] {
        chart.draw_series(std::iter::once(
            EmptyElement::at(pt)
                + PathElement::new(vec![(0, -10), (0, 10)], grey.stroke_width(3))
                + Text::new(label, (0, 14), text(15, HPos::Center, VPos::Top)),
        ))?;
    }
    let on = v.rail_robot;
    let (c1, c2) = (robot_color(on), robot_color(on.other()));
    for (i, (r, b)) in v.rail_bases.iter().enumerate() {
        // One name per base, stacked upwards so that neighbouring bases do not share a line.
        let label = if i == 0 {
            format!("robot {} ({}) at rail {r:.2} m", v.roles.number(on), on.payload())
        } else {
            format!("robot {} at rail {r:.2} m", v.roles.number(on))
        };
        chart.draw_series(std::iter::once(
            EmptyElement::at(*b)
                + Circle::new((0, 0), 14, c1.filled())
                + Text::new(label, (0, -20 - 20 * i as i32), text(15, HPos::Center, VPos::Bottom)),
        ))?;
    }
    chart.draw_series(std::iter::once(
        EmptyElement::at(v.fixed_base)
            + Circle::new((0, 0), 14, c2.filled())
            + Text::new(
                format!("robot {} ({})", v.roles.number(on.other()), on.other().payload()),
                (0, -20),
                text(15, HPos::Center, VPos::Bottom),
            ),
    ))?;
    Ok(())
}

/// A pose's name to place: the text, the (x, y) [m] it belongs to, its colour.
type Name = (String, (f64, f64), RGBColor);

/// What the drawn poses leave for their names.
struct PoseMarks {
    /// The names to place.
    names: Vec<Name>,
    /// The pixels the names should not cover (arrows and markers).
    obstacles: Vec<(i32, i32)>,
}

/// Each used pose at its shown (x, y): an arrow along the lamp axis (horizontal part, towards
/// the scene; 0.6 m times its share) and a marker.
fn draw_poses(chart: &mut Chart, v: &TopView, shown: &[(f64, f64)]) -> Drawn<PoseMarks> {
    let mut names: Vec<Name> = Vec::new();
    let mut obstacles: Vec<(i32, i32)> = Vec::new();
    for (k, (l, &(x, y))) in v.poses.iter().zip(shown).enumerate() {
        let color = pose_color(k);
        let (ax, ay) = (-l.axis[0], -l.axis[1]);
        let horiz = ax.hypot(ay);
        let at = chart.backend_coord(&(x, y));
        if horiz > 1e-6 {
            let len = 0.6 * horiz / l.axis.iter().map(|a| a * a).sum::<f64>().sqrt().max(1e-12);
            let (ux, uy) = (ax / horiz, ay / horiz);
            let tip = (x + len * ux, y + len * uy);
            let head = 0.14f64.min(0.5 * len);
            let back = (tip.0 - head * ux, tip.1 - head * uy);
            let (nx, ny) = (-uy * head * 0.45, ux * head * 0.45);
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x, y), back],
                color.stroke_width(4),
            )))?;
            chart.draw_series(std::iter::once(Polygon::new(
                vec![tip, (back.0 + nx, back.1 + ny), (back.0 - nx, back.1 - ny)],
                color.filled(),
            )))?;
            let end = chart.backend_coord(&tip);
            for i in 0..=20 {
                let f = i as f64 / 20.0;
                obstacles.push((
                    at.0 + ((end.0 - at.0) as f64 * f) as i32,
                    at.1 + ((end.1 - at.1) as f64 * f) as i32,
                ));
            }
        }
        chart.draw_series(std::iter::once(Circle::new((x, y), 10, color.filled())))?;
        for (dx, dy) in [(-10, -10), (10, -10), (-10, 10), (10, 10), (0, 0)] {
            obstacles.push((at.0 + dx, at.1 + dy));
        }
        names.push((format!("{} (z {:.2} m)", l.name, l.position[2]), (x, y), color));
    }
    Ok(PoseMarks { names, obstacles })
}

/// The offsets tried for a name, in order: right-below, right-above, left-below, left-above,
/// then further out.
const NAME_OFFSETS: [(i32, i32, HPos, VPos); 8] = [
    (14, 12, HPos::Left, VPos::Top),
    (14, -12, HPos::Left, VPos::Bottom),
    (-14, 12, HPos::Right, VPos::Top),
    (-14, -12, HPos::Right, VPos::Bottom),
    (14, 30, HPos::Left, VPos::Top),
    (14, -30, HPos::Left, VPos::Bottom),
    (-14, 30, HPos::Right, VPos::Top),
    (-14, -30, HPos::Right, VPos::Bottom),
];

/// Each pose's name in its colour, at the first offset around its marker that hits nothing,
/// else at the one that hits least (a name over a name, or outside the cage, counts most).
fn draw_names(plot: &Area, chart: &mut Chart, v: &TopView, marks: &PoseMarks) -> Drawn {
    let (names, obstacles) = (&marks.names, &marks.obstacles);
    let name_style = TextStyle::from((FONT, 14).into_font());
    let (tl, br) = (
        chart.backend_coord(&(v.cage_x[0], v.cage_y[1])),
        chart.backend_coord(&(v.cage_x[1], v.cage_y[0])),
    );
    let mut placed: Vec<[i32; 4]> = Vec::new();
    for (label, (x, y), color) in names {
        let (w, h) = plot.estimate_text_size(label, &name_style)?;
        let (w, h) = (w as i32, h as i32);
        let at = chart.backend_coord(&(*x, *y));
        let rect = |dx: i32, dy: i32, hp: HPos, vp: VPos| {
            let x0 = if matches!(hp, HPos::Left) {
                at.0 + dx
            } else {
                at.0 + dx - w
            };
            let y0 = if matches!(vp, VPos::Top) {
                at.1 + dy
            } else {
                at.1 + dy - h
            };
            [x0, y0, x0 + w, y0 + h]
        };
        let mut best: Option<(usize, (i32, i32, HPos, VPos))> = None;
        for (dx, dy, hp, vp) in NAME_OFFSETS {
            let r = rect(dx, dy, hp, vp);
            let inside = r[0] >= tl.0 && r[2] <= br.0 && r[1] >= tl.1 && r[3] <= br.1;
            let hits = obstacles
                .iter()
                .filter(|(ox, oy)| *ox >= r[0] && *ox <= r[2] && *oy >= r[1] && *oy <= r[3])
                .count()
                + 100
                    * placed
                        .iter()
                        .filter(|o| o[0] < r[2] && r[0] < o[2] && o[1] < r[3] && r[1] < o[3])
                        .count()
                + if inside { 0 } else { 10_000 };
            if best.is_none_or(|(b, _)| hits < b) {
                best = Some((hits, (dx, dy, hp, vp)));
            }
            if hits == 0 {
                break;
            }
        }
        let (_, (dx, dy, hp, vp)) = best.expect("offsets");
        placed.push(rect(dx, dy, hp, vp));
        chart.draw_series(std::iter::once(
            // In the pose's colour, so that a name placed away from its marker still says whose.
            EmptyElement::at((*x, *y)) + Text::new(label.clone(), (dx, dy), text(14, hp, vp).color(color)),
        ))?;
    }
    Ok(())
}

/// The list beside the chart: every leg's lamp pose and rail, the notes on names and arrows,
/// then the key (robots, candidates, every pose used with its legs, wrapped).
fn draw_legend(legend: &Area, v: &TopView, pose_keys: &[String]) -> Drawn {
    let style = TextStyle::from((FONT, 15).into_font());
    let mut y = 30;
    legend.draw(&Text::new("Legs: lamp pose, rail [m]", (10, y), style.clone()))?;
    for l in &v.legs {
        y += 24;
        legend.draw(&Text::new(
            format!(
                "{:<8} {:<18} {:.2} {}",
                l.leg,
                l.lamp_name,
                l.rail,
                if l.feasible { "" } else { "UNMAPPABLE" }
            ),
            (10, y),
            style.clone(),
        ))?;
    }
    y += 36;
    for line in [
        "Pose names azA-dD-hH: azimuth A deg about",
        "the robots' midpoint (from +x towards +y),",
        "horizontal distance D m from it, height H m",
        "(named stands keep the facility's names).",
        "Arrows: the lamp axis towards the scene,",
        "horizontal part (length 0.6 m x its share).",
        "Poses at one x, y drawn apart, outwards.",
    ] {
        legend.draw(&Text::new(line, (10, y), style.clone()))?;
        y += 22;
    }
    // The key: robots, candidates, then every pose used with its legs (wrapped).
    y += 20;
    let key_style = TextStyle::from((FONT, 14).into_font());
    let keys = fixed_keys(v.rail_robot, v.roles);
    let [a, b] = v.roles.lab_order();
    let key_rows = [
        (robot_color(a), 6u32, keys[0].as_str()),
        (robot_color(b), 6, keys[1].as_str()),
        (CANDIDATE_GREY, 4, keys[2].as_str()),
    ]
    .into_iter()
    .chain(
        pose_keys
            .iter()
            .enumerate()
            .map(|(k, t)| (pose_color(k), 6, t.as_str())),
    );
    for (color, r, t) in key_rows {
        legend.draw(&Circle::new((18, y + 8), r, color.filled()))?;
        let lines = wrap_words(t, KEY_WRAP);
        for (i, line) in lines.iter().enumerate() {
            if i > 0 {
                y += 19;
            }
            legend.draw(&Text::new(line.clone(), (32, y), key_style.clone()))?;
        }
        y += 22;
    }
    Ok(())
}

/// `t` broken at spaces into lines of at most `width` characters (a longer word stands alone).
fn wrap_words(t: &str, width: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in t.split(' ') {
        let line = lines.last_mut().expect("one line");
        if !line.is_empty() && line.len() + 1 + word.len() > width {
            lines.push(word.to_string());
        } else {
            if !line.is_empty() {
                line.push(' ');
            }
            line.push_str(word);
        }
    }
    lines
}
