//! Validation of a facility file: every float finite, every fixed-size array of its exact
//! length, every number in its physical range ([`super::range`], metres, degrees, rad/s),
//! vectors normalisable, and the geometry consistent in the facility frame F (bases, lamp and
//! target inside the cage, bases apart, the lamp poses fitting). Every error names the file,
//! the field and, when the value is in the file, its 1-based line (from the TOML spans).

use super::{range, unit_vector, v3, Facility, FacilityError, LampPoses};
use crate::roles::Robot;
use std::path::Path;

/// 1-based line of byte offset `at` in `text`.
pub(super) fn line_at(text: &str, at: usize) -> usize {
    text.as_bytes()[..at.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// The TOML document with spans, for line numbers of fields.
pub(super) struct Spans<'a> {
    pub(super) text: &'a str,
    pub(super) doc: Option<toml_edit::ImDocument<&'a str>>,
}

impl Spans<'_> {
    /// Line of the value of `field` (dotted path, e.g. `lamp.axis`), when the file has it.
    fn line(&self, field: &str) -> Option<usize> {
        let doc = self.doc.as_ref()?;
        let mut table: &dyn toml_edit::TableLike = doc.as_table();
        let keys: Vec<&str> = field.split('.').collect();
        let mut best = None;
        for (i, k) in keys.iter().enumerate() {
            let item = table.get(k)?;
            if let Some(sp) = item.span() {
                best = Some(line_at(self.text, sp.start));
            }
            if i + 1 < keys.len() {
                table = item.as_table_like()?;
            }
        }
        best
    }
}

/// Dotted path of the innermost key whose value spans byte `at` (for serde errors, which give
/// a span but not the field).
pub(super) fn field_at(table: &dyn toml_edit::TableLike, prefix: &str, at: usize) -> Option<String> {
    for (k, item) in table.iter() {
        let field = if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        };
        if let Some(t) = item.as_table_like() {
            if let Some(f) = field_at(t, &field, at) {
                return Some(f);
            }
        }
        if item.span().is_some_and(|s| s.contains(&at)) {
            return Some(field);
        }
    }
    None
}

/// Every float in the document must be finite; names the first that is not.
pub(super) fn check_finite_items(
    table: &dyn toml_edit::TableLike,
    prefix: &str,
    text: &str,
    path: &Path,
) -> Result<(), FacilityError> {
    fn value(v: &toml_edit::Value, field: &str, text: &str, path: &Path) -> Result<(), FacilityError> {
        match v {
            toml_edit::Value::Float(f) if !f.value().is_finite() => Err(FacilityError::Invalid {
                path: path.to_path_buf(),
                line: v.span().map(|s| line_at(text, s.start)),
                field: field.to_string(),
                message: format!("`{}` is not a finite number", f.value()),
            }),
            toml_edit::Value::Array(a) => a.iter().try_for_each(|x| value(x, field, text, path)),
            toml_edit::Value::InlineTable(t) => check_finite_items(t, field, text, path),
            _ => Ok(()),
        }
    }
    for (k, item) in table.iter() {
        let field = if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        };
        match item {
            toml_edit::Item::Value(v) => value(v, &field, text, path)?,
            toml_edit::Item::Table(t) => check_finite_items(t, &field, text, path)?,
            toml_edit::Item::ArrayOfTables(a) => {
                for t in a.iter() {
                    check_finite_items(t, &field, text, path)?;
                }
            }
            toml_edit::Item::None => {}
        }
    }
    Ok(())
}

/// Fixed-size arrays must have exactly the length of the configuration type (serde would
/// silently drop extra entries): compared with the shape of the default configuration.
/// The facility's lists of any length (every other array has a fixed length).
const VARIABLE_LENGTH: [&str; 2] = ["rail.candidates", "lamp_poses.stands"];

pub(super) fn check_array_lengths(
    table: &dyn toml_edit::TableLike,
    shape: &toml::Table,
    prefix: &str,
    text: &str,
    path: &Path,
) -> Result<(), FacilityError> {
    for (k, item) in table.iter() {
        let field = if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        };
        match (shape.get(k), item) {
            (Some(toml::Value::Array(want)), toml_edit::Item::Value(toml_edit::Value::Array(got)))
                if got.len() != want.len() && !VARIABLE_LENGTH.contains(&field.as_str()) =>
            {
                return Err(FacilityError::Invalid {
                    path: path.to_path_buf(),
                    line: item.span().map(|s| line_at(text, s.start)),
                    field,
                    message: format!("expected exactly {} numbers, got {}", want.len(), got.len()),
                });
            }
            (Some(toml::Value::Table(sub)), _) => {
                if let Some(t) = item.as_table_like() {
                    check_array_lengths(t, sub, &field, text, path)?;
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// One facility checked against one source: every failure names the file, the field and (with
/// spans) its line.
struct Checker<'a> {
    path: &'a Path,
    spans: &'a Spans<'a>,
}

impl Checker<'_> {
    fn bad(&self, field: &str, message: String) -> FacilityError {
        FacilityError::Invalid {
            path: self.path.to_path_buf(),
            line: self.spans.line(field),
            field: field.into(),
            message,
        }
    }

    /// Every capsule radius of `l` in `(0, PART]` m (fields `{prefix}.base`, ...).
    fn radii(&self, prefix: &str, l: &crate::arms::LinkRadii) -> Result<(), FacilityError> {
        for (name, v) in l.fields() {
            if !(v > 0.0 && v <= range::PART) {
                return Err(self.bad(
                    &format!("{prefix}.{name}"),
                    format!("radius {v} m must lie in (0, {}] m", range::PART),
                ));
            }
        }
        Ok(())
    }

    /// `lo <= v <= hi` (NaN fails).
    fn within(&self, field: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<(), FacilityError> {
        if v >= lo && v <= hi {
            Ok(())
        } else {
            Err(self.bad(field, format!("{v} {unit} is outside [{lo}, {hi}] {unit}")))
        }
    }

    /// Every coordinate finite and within the lab.
    fn coords(&self, field: &str, a: &[f64]) -> Result<(), FacilityError> {
        if a.iter().all(|x| x.is_finite() && x.abs() <= range::LAB) {
            Ok(())
        } else {
            Err(self.bad(
                field,
                format!(
                    "{a:?}: every coordinate must be a finite number within ±{} m",
                    range::LAB
                ),
            ))
        }
    }
}

impl Facility {
    /// Every number finite and in its physical range ([`range`]), vectors normalisable, the
    /// geometry consistent (bases, lamp and targets inside the cage), in this order; the first
    /// failure is the error.
    pub(super) fn validate_spans(&self, path: &Path, spans: &Spans) -> Result<(), FacilityError> {
        let c = Checker { path, spans };
        self.check_cage_and_bases(&c)?;
        self.check_margins_and_links(&c)?;
        self.check_rail(&c)?;
        self.check_lamp_and_target(&c)?;
        self.check_mounts(&c)?;
        self.check_camera_and_job(&c)?;
        self.check_lamp_poses(&c)
    }

    /// The cage (min < max, within the lab) and both bases (within the lab, yaw within ±360 deg).
    fn check_cage_and_bases(&self, c: &Checker) -> Result<(), FacilityError> {
        if !self.roles.is_valid() {
            return Err(c.bad(
                "roles.camera",
                format!(
                    "must be 1 or 2 (the lab robot that carries the camera; the other carries the mockup), got {}",
                    self.roles.camera
                ),
            ));
        }
        for (name, a) in [
            ("cage.x", self.cage.x),
            ("cage.y", self.cage.y),
            ("cage.z", self.cage.z),
        ] {
            c.coords(name, &a)?;
            if a[0] >= a[1] {
                return Err(c.bad(name, format!("needs min < max, got {a:?}")));
            }
        }
        for (name, b) in [("robot1", &self.robot1), ("robot2", &self.robot2)] {
            c.coords(&format!("{name}.position"), &b.position)?;
            c.within(
                &format!("{name}.yaw_deg"),
                b.yaw_deg,
                -range::ANGLE_DEG,
                range::ANGLE_DEG,
                "deg",
            )?;
            if !self.arms.contains_key(&b.arm) {
                if let Err(e) = crate::arms::preset(&b.arm) {
                    let own = self.arms.keys().map(|k| k.as_str()).collect::<Vec<_>>();
                    let more = if own.is_empty() {
                        String::new()
                    } else {
                        format!(", and the file describes {}", own.join(", "))
                    };
                    return Err(c.bad(&format!("{name}.arm"), format!("{e}{more}")));
                }
            }
        }
        for (key, a) in &self.arms {
            if crate::arms::preset(key).is_ok() {
                return Err(c.bad(
                    &format!("arms.{key}"),
                    "a built-in arm's key: give the description a key of its own".into(),
                ));
            }
            if let Err(e) = a.arm() {
                return Err(c.bad(&format!("arms.{key}.{}", e.field), e.message));
            }
            c.radii(&format!("arms.{key}.links"), &a.links)?;
        }
        if self.robot1.arm != self.robot2.arm {
            return Err(c.bad(
                "robot2.arm",
                format!(
                    "{:?} differs from robot1.arm {:?}: a cell of two different arms is not built; both robots name the same arm",
                    self.robot2.arm, self.robot1.arm
                ),
            ));
        }
        Ok(())
    }

    /// The safety margins and the link capsule radii within their ranges.
    fn check_margins_and_links(&self, c: &Checker) -> Result<(), FacilityError> {
        let m = &self.margins;
        c.within("margins.joint_angle_deg", m.joint_angle_deg, 0.0, 90.0, "deg")?;
        c.within("margins.joint_speed", m.joint_speed, 0.0, range::JOINT_SPEED, "rad/s")?;
        c.within("margins.distance", m.distance, 0.0, range::PART, "m")?;
        c.within("margins.robot", m.robot, 0.0, range::PART, "m")?;
        c.within("margins.phase_deg", m.phase_deg, 0.0, 180.0, "deg")?;
        c.radii("links", &self.links)
    }

    /// The rail: a horizontal unit axis (F's z is up: the rail lies on the floor), its travel,
    /// the rail positions within it, robot 1 inside the cage over the whole travel (at both
    /// ends: the cage is a box, and the park scan and the rail curves use all of it), robot 2
    /// inside the cage, the bases apart by two base radii over the travel.
    fn check_rail(&self, c: &Checker) -> Result<(), FacilityError> {
        let r = &self.rail;
        let Some(axis) = unit_vector(r.axis) else {
            return Err(c.bad(
                "rail.axis",
                format!("must be a finite non-zero vector, got {:?}", r.axis),
            ));
        };
        if axis.z.abs() > crate::tolerance::RELATIVE {
            return Err(c.bad(
                "rail.axis",
                format!(
                    "must be horizontal (in F's x-y plane; z is up): got {:?}, {:.3} deg from the floor",
                    r.axis,
                    axis.z.clamp(-1.0, 1.0).asin().to_degrees()
                ),
            ));
        }
        c.within("rail.travel", r.travel, 0.0, range::LAB, "m")?;
        if self.roles.robot(r.robot).is_none() {
            let lab = |n: u8| self.roles.robot(n).map_or("", |x| x.payload());
            return Err(c.bad(
                "rail.robot",
                format!(
                    "must be lab robot 1 (the {} arm) or 2 (the {} arm), got {}",
                    lab(1),
                    lab(2),
                    r.robot
                ),
            ));
        }
        if r.candidates.as_ref().is_some_and(|c| c.is_empty()) {
            return Err(c.bad("rail.candidates", "needs at least one rail position".into()));
        }
        let mut positions = vec![("rail.position".to_string(), r.position)];
        positions.extend(
            r.candidate_positions()
                .iter()
                .map(|p| ("rail.candidates".to_string(), *p)),
        );
        for (name, p) in &positions {
            if !(0.0..=r.travel).contains(p) {
                return Err(c.bad(name, format!("{p} m is outside the rail travel [0, {}] m", r.travel)));
            }
        }
        // The listed positions lie within the travel, so both ends inside the (convex) cage hold
        // every one of them. The robot off the rail stands where its table puts it.
        let on = self.rail_robot();
        for robot in Robot::BOTH {
            let ends: &[f64] = if robot == on { &[0.0, r.travel] } else { &[0.0] };
            for &rail_pos in ends {
                let p = self.base_position(robot, rail_pos);
                let at = if robot != on {
                    String::new()
                } else if rail_pos == 0.0 {
                    format!(" (rail at {rail_pos} m, its zero end)")
                } else {
                    format!(" (rail at {rail_pos} m, the end of its travel)")
                };
                let field = format!("{}.position", self.roles.name(robot));
                if !self.cage.contains(&p) {
                    return Err(c.bad(&field, format!("base at {:?}{at} is outside the cage", p.as_slice())));
                }
                // The base capsule (radius `links.base`, about the vertical through the origin)
                // stays inside the walls: the verdict has no row for it (a base does not move
                // within a piece).
                let walls = self.cage.planes().into_iter().zip(super::CAGE_PLANES).skip(2);
                for ((n, off), wall) in walls {
                    let d = n.dot(&p) - off;
                    if d < self.links.base {
                        return Err(c.bad(
                            &field,
                            format!(
                                "base at {:?}{at} stands {d:.3} m from the cage's {wall}, inside its radius \
                                 links.base = {} m",
                                p.as_slice(),
                                self.links.base
                            ),
                        ));
                    }
                }
            }
        }
        let fixed = self.base_position(on.other(), 0.0);
        for rail_pos in [0.0, r.travel] {
            let d = (self.base_position(on, rail_pos) - fixed).norm();
            if d < 2.0 * self.links.base {
                return Err(c.bad(
                    &format!("{}.position", self.roles.name(on)),
                    format!(
                        "bases overlap: {d:.3} m apart (rail at {rail_pos} m), need at least {:.3} m",
                        2.0 * self.links.base
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The lamp (unit axis, inside the cage, its size), the target distance range (target inside the cage at both ends) and the time scale.
    fn check_lamp_and_target(&self, c: &Checker) -> Result<(), FacilityError> {
        if unit_vector(self.lamp.axis).is_none() {
            return Err(c.bad(
                "lamp.axis",
                format!("must be a finite non-zero vector, got {:?}", self.lamp.axis),
            ));
        }
        if !self.lamp.position.iter().all(|x| x.is_finite()) || !self.cage.contains(&v3(self.lamp.position)) {
            return Err(c.bad("lamp.position", format!("{:?} is outside the cage", self.lamp.position)));
        }
        c.within("lamp.radius", self.lamp.radius, 0.0, range::PART, "m")?;
        c.within("lamp.length", self.lamp.length, 0.0, range::PART, "m")?;
        let [dmin, dmax] = self.target_distance;
        if !(dmin > 0.0 && dmin < dmax && dmax <= range::LAB) {
            return Err(c.bad(
                "target_distance",
                format!("needs 0 < d_min < d_max <= {} m, got [{dmin}, {dmax}]", range::LAB),
            ));
        }
        for d in [dmin, dmax] {
            let p = self.target_centre(d);
            if !self.cage.contains(&p) {
                return Err(c.bad(
                    "target_distance",
                    format!("target at d = {d} m, {:?}, is outside the cage", p.as_slice()),
                ));
            }
        }
        if !(self.time_scale > 0.0 && self.time_scale <= range::TIME_SCALE) {
            return Err(c.bad(
                "time_scale",
                format!("must lie in (0, {}], got {}", range::TIME_SCALE, self.time_scale),
            ));
        }
        Ok(())
    }

    /// The mockup (semi-axes, plug), the camera mount and the wrist preference signs.
    fn check_mounts(&self, c: &Checker) -> Result<(), FacilityError> {
        if !(self.mockup.semi_axes.iter().all(|a| *a > 0.0 && *a <= range::BODY)) {
            return Err(c.bad(
                "mockup.semi_axes",
                format!(
                    "must be positive and at most {} m, got {:?}",
                    range::BODY,
                    self.mockup.semi_axes
                ),
            ));
        }
        c.within("mockup.plug_length", self.mockup.plug_length, 0.0, range::PART, "m")?;
        if !(self.mockup.plug_radius > 0.0 && self.mockup.plug_radius <= range::PART) {
            return Err(c.bad(
                "mockup.plug_radius",
                format!("{} m must lie in (0, {}] m", self.mockup.plug_radius, range::PART),
            ));
        }
        c.within(
            "images.occlusion_threshold",
            self.images.occlusion_threshold,
            0.0,
            1.0,
            "",
        )?;
        if self.images.removal_margin_px > super::ImageConfig::MAX_MARGIN_PX {
            return Err(c.bad(
                "images.removal_margin_px",
                format!(
                    "{} px is more than {} px",
                    self.images.removal_margin_px,
                    super::ImageConfig::MAX_MARGIN_PX
                ),
            ));
        }
        let cm = &self.camera_mount;
        if !cm.translation.iter().all(|x| x.is_finite() && x.abs() <= range::PART) {
            return Err(c.bad(
                "camera_mount.translation",
                format!("{:?}: must be finite and within ±{} m", cm.translation, range::PART),
            ));
        }
        if !cm.rpy_deg.iter().all(|x| x.is_finite() && x.abs() <= range::ANGLE_DEG) {
            return Err(c.bad(
                "camera_mount.rpy_deg",
                format!("{:?}: must be finite and within ±{} deg", cm.rpy_deg, range::ANGLE_DEG),
            ));
        }
        c.within("camera_mount.body_radius", cm.body_radius, 0.0, range::PART, "m")?;
        if self.wrist.q5_sign.abs() != 1.0 || self.wrist.direction.abs() != 1.0 {
            return Err(c.bad("wrist", "q5_sign and direction must be +1 or -1".into()));
        }
        Ok(())
    }

    /// The camera model (image size, intrinsics) and the `[job]` settings.
    fn check_camera_and_job(&self, c: &Checker) -> Result<(), FacilityError> {
        for (name, v) in [
            ("camera.width", self.camera.width),
            ("camera.height", self.camera.height),
        ] {
            if v == 0 || v as u64 > crate::limits::MAX_IMAGE_SIDE {
                return Err(c.bad(
                    name,
                    format!("{v} px must lie in 1..={}", crate::limits::MAX_IMAGE_SIDE),
                ));
            }
        }
        self.camera.validate().map_err(|e| c.bad("camera", e.to_string()))?;
        self.job.validate().map_err(|e| c.bad("job", e.to_string()))?;
        self.motion
            .validate(&self.arm_preset().spec)
            .map_err(|(f, m)| c.bad(&format!("motion.{f}"), m))?;
        Ok(())
    }

    /// Every lamp stand fits and the family's ranges are valid (errors carry the line of the field); a family of which no pose fits is an error.
    fn check_lamp_poses(&self, c: &Checker) -> Result<(), FacilityError> {
        // Every stand must fit and the family's ranges be valid: the errors carry the line of
        // the field in the file.
        let (all, dropped) = self.lamp_candidates(c.path).map_err(|e| match e {
            FacilityError::Invalid { field, message, .. } => {
                let key = field.split('[').next().unwrap_or(&field).to_string();
                FacilityError::Invalid {
                    path: c.path.to_path_buf(),
                    line: c.spans.line(&field).or_else(|| c.spans.line(&key)),
                    field,
                    message,
                }
            }
            other => other,
        })?;
        if let Some(LampPoses {
            stands,
            family: Some(_),
        }) = &self.lamp_poses
        {
            if all.len() == 1 + stands.len() && dropped > 0 {
                return Err(c.bad(
                    "lamp_poses.family",
                    format!("none of its {dropped} poses fits the facility (cage, robot bases, target range)"),
                ));
            }
        }
        Ok(())
    }
}
