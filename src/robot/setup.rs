//! The manual steps before and between the pieces of an export (`setup_steps.md`), in order:
//! the park pose (joints in deg; rad where the facility file should set it) and its verdict,
//! the lamp stand (position [m], axis in the facility frame F), the mockup mount (hemisphere,
//! scale), the rail move at park (checked by the verdict at every 1 cm of the move; duration
//! [s] within the `[motion]` rail limits), then the run's files.

use crate::products::MappedPiece;
use crate::robot::park::{ParkChoice, PARK_MARGIN};
use crate::robot::poly::rail_move_duration;
use crate::robot::report::{folder_name, PieceExport, NOT_RUNNABLE_DIR};
use crate::robot::verdict::{check_rail_move, worst};
use std::fmt::Write as _;

/// The manual steps before and between the pieces, in order (`setup_steps.md`): lamp stand,
/// mockup mount (hemisphere, scale), the rail move at park (checked by the verdict along the
/// travel), then the run.
pub fn setup_steps(
    pieces: &[MappedPiece],
    exports: &[PieceExport],
    park: Option<&ParkChoice>,
    body_assumed: Option<&str>,
) -> String {
    let mut s = String::new();
    if let Some(why) = body_assumed {
        let _ = writeln!(s, "**BODY ASSUMED:** {why}.\n");
    }
    s.push_str("# Setup steps, in order\n\n");
    if let Some(c) = park {
        park_section(&mut s, c);
    }
    if let Some(p) = pieces.iter().find(|p| p.rail_moves()) {
        let _ = write!(
            s,
            "Every piece starts and ends with both robots at rest at the park pose ([motion] park_r1, park_r2). \
             Between pieces only what changes is listed. Between pieces the rail moves only at park; the park \
             pose is checked by the verdict at every 1 cm of the rail's move. A piece whose rail follows a curve \
             also moves the rail during its run, coordinated with robot {} (from and back to the piece's rail \
             position; checked by the run's verdict and rehearsal).\n\n",
            p.facility.roles.number(p.facility.rail_robot())
        );
    } else {
        s.push_str(
            "Every piece starts and ends with both robots at rest at the park pose ([motion] park_r1, park_r2). \
             Between pieces only what changes is listed. The rail moves only at park; the park pose is checked \
             by the verdict at every 1 cm of the rail's move.\n\n",
        );
    }
    let mut prev: Option<&MappedPiece> = None;
    for (i, p) in pieces.iter().enumerate() {
        piece_section(&mut s, i, p, prev, exports.get(i));
        s.push('\n');
        prev = Some(p);
    }
    s
}

/// The park pose, its verdict, and where it replaced the default park or suggests one.
fn park_section(s: &mut String, c: &ParkChoice) {
    let deg = |q: &[f64; 6]| {
        q.iter()
            .map(|v| format!("{:.1}", v.to_degrees()))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let rad = |q: &[f64; 6]| q.iter().map(|v| format!("{v}")).collect::<Vec<_>>().join(", ");
    let held = match c.approaches_hold {
        Some([n, h]) => format!(
            " and, of the nearest such poses, lets the most pieces' approach and return pass the verdict ({h} of {n})"
        ),
        None => String::new(),
    };
    let _ = writeln!(
        s,
        "Park: robot 1 ({}) deg, robot 2 ({}) deg, joints S, L, U, R, B, T; worst row at park over every piece's setup and the whole rail travel: {} = {}{}.\n",
        deg(&c.park_r1),
        deg(&c.park_r2),
        c.worst_row,
        crate::constraints::value_text(c.worst_value),
        if c.worst_value > 0.0 { " (VIOLATED: the runs from it are refused)" } else { "" }
    );
    if let Some(why) = &c.replaced {
        let _ = writeln!(
            s,
            "**This is not the default park:** {why}. The export parks at a pose of a scan of joints L, U and B near it that keeps {} inside every row{held}. Teach it as the park on the controller, or set `[motion] park_r1 = [{}]` and `park_r2 = [{}]` (rad) in the facility file.\n",
            PARK_MARGIN,
            rad(&c.park_r1),
            rad(&c.park_r2)
        );
    }
    if let Some(q) = &c.suggested {
        let _ = writeln!(
            s,
            "**The facility file's park violates a row for these setups** and is kept (the lab's park is not replaced). A park near it that keeps {} inside every row{held}: `[motion] park_r1 = [{}]`, `park_r2 = [{}]` (rad).\n",
            PARK_MARGIN,
            rad(&q[0]),
            rad(&q[1])
        );
    }
}

/// The steps of piece `i` (`p`; `prev` the piece before, `export` what was written of it).
fn piece_section(s: &mut String, i: usize, p: &MappedPiece, prev: Option<&MappedPiece>, export: Option<&PieceExport>) {
    let _ = writeln!(s, "## {}. Piece {} ({})\n", i + 1, p.leg, folder_name(&p.dir));
    let mut n = 0;
    let mut step = |s: &mut String, text: String| {
        n += 1;
        let _ = writeln!(s, "{n}. {text}");
    };
    let f = &p.facility;
    let lamp_changed =
        prev.is_none_or(|q| q.facility.lamp.position != f.lamp.position || q.facility.lamp.axis != f.lamp.axis);
    let mount_changed = prev.is_none_or(|q| q.hemisphere != p.hemisphere || q.scale != p.scale);
    if prev.is_none() {
        step(
            s,
            "Both robots at park; servo power on; the camera and lamp connected.".into(),
        );
    }
    if lamp_changed {
        let a = f.lamp_axis();
        step(
            s,
            format!(
                "Robots at park. Place the lamp stand: emitting face at ({:.3}, {:.3}, {:.3}) m, aimed along ({:.4}, {:.4}, {:.4}) (towards the lamp from the scene).",
                f.lamp.position[0], f.lamp.position[1], f.lamp.position[2], a.x, a.y, a.z
            ),
        );
    }
    if mount_changed {
        step(
            s,
            format!(
                "Robots at park. Mount the {} mockup at scale {} on robot {} with the plug on its {} pole (camera over the {} hemisphere).",
                f.mockup.body,
                scale_label(p.scale),
                f.roles.number(crate::roles::Robot::Mockup),
                match p.hemisphere {
                    crate::roles::Hemisphere::North => "south",
                    crate::roles::Hemisphere::South => "north",
                },
                match p.hemisphere {
                    crate::roles::Hemisphere::North => "northern",
                    crate::roles::Hemisphere::South => "southern",
                }
            ),
        );
    }
    if prev.is_none() {
        let c = check_rail_move(f, p.scale, p.hemisphere, p.rail, p.rail, 0.01);
        step(
            s,
            format!(
                "Robots at park. Set the rail to {:.3} m{}.",
                p.rail,
                match &c.first_violation {
                    None => String::new(),
                    Some(v) => format!(
                        " (REFUSED: the park pose violates {} = {} there)",
                        v.row,
                        crate::constraints::value_text(v.value)
                    ),
                }
            ),
        );
    }
    let from = prev.map(|q| q.rail).unwrap_or(p.rail);
    if from != p.rail {
        let c = check_rail_move(f, p.scale, p.hemisphere, from, p.rail, 0.01);
        let verdict = match &c.first_violation {
            None => format!(
                "park holds along the move (worst row {:.3})",
                c.groups.iter().map(|g| g.value).fold(f64::NEG_INFINITY, f64::max)
            ),
            Some(v) => format!(
                "REFUSED: at rail {:.3} m the park pose violates {} = {}",
                v.t,
                v.row,
                crate::constraints::value_text(v.value)
            ),
        };
        step(
            s,
            format!(
                "Robots at park. Move the rail from {from:.3} m to {:.3} m (rest to rest, {:.1} s within [motion] rail limits); {verdict}.",
                p.rail,
                rail_move_duration(&f.motion, p.rail - from)
            ),
        );
    }
    let stem = crate::products::file_stem(&p.leg);
    let rail_note = if p.rail_moves() {
        " The rail follows the leg's curve during the run (it leaves park at the piece's rail position and comes back to it)."
    } else {
        ""
    };
    // Only the files that exist: the export's list of this piece.
    let has = |e: &PieceExport, f: &str| e.files.iter().any(|x| x == f);
    match export {
        Some(e) if !e.runnable && !e.forced => step(
            s,
            format!(
                "Do not run: the piece is NOT runnable ({}); {}",
                worst(&e.violations)
                    .map(|v| v.short())
                    .unwrap_or_else(|| "see summary.json".into()),
                if e.files.is_empty() {
                    "no run could be planned, so no file was written.".to_string()
                } else {
                    format!("its files are in `{NOT_RUNNABLE_DIR}/` for inspection only.")
                }
            ),
        ),
        Some(e) => {
            let goals = e
                .run
                .as_ref()
                .map(|r| {
                    r.goals
                        .iter()
                        .map(|g| format!("{} ({} points)", g.goal.name(), g.points))
                        .collect::<Vec<_>>()
                        .join(", ")
                })
                .unwrap_or_default();
            let job = if has(e, &format!("{stem}.JBI")) {
                format!(" Or run the INFORM job `{stem}.JBI`.")
            } else {
                String::new()
            };
            let forced = if e.forced {
                format!(
                    " FORCED by --export-violating: the run is NOT runnable ({}).",
                    worst(&e.violations).map(|v| v.short()).unwrap_or_default()
                )
            } else {
                String::new()
            };
            step(
                s,
                format!(
                    "Check `{stem}_rehearsal.md`, then send the goals of `{stem}.yaml` in order, each when the one before has finished: {goals}.{job}{rail_note}{forced}"
                ),
            )
        }
        None => step(s, format!("No export of piece {} was made.", p.leg)),
    }
}

/// `1/N` for a length scale that is the inverse of a whole number, else the number.
fn scale_label(scale: f64) -> String {
    let inv = 1.0 / scale;
    if (inv - inv.round()).abs() < crate::tolerance::RELATIVE * inv {
        format!("1/{}", inv.round())
    } else {
        format!("{scale}")
    }
}
