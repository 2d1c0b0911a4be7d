//! Where the lamp may stand (`[lamp_poses]`): named stands and a parametric family, resolved
//! into the candidate lamp poses the setup planner chooses from ([`Facility::lamp_candidates`]),
//! each checked against the facility ([`Facility::lamp_pose_problem`]).
//!
//! Frame F, metres and degrees as written in the file. A pose is a position `p` and the unit
//! axis `s_F = (p - aim) / |p - aim|` (from the scene towards the lamp). A family pose at
//! azimuth `phi`, horizontal distance `d` and height `h` stands at
//! `centre + (d cos phi, d sin phi, 0)` with z = h, aimed at `aim` (default: the point of the
//! vertical line through `centre` at the lamp's own height). A pose fits when the lamp body
//! (a capsule of the lamp radius from `p` along `s_F` over the lamp length) stays inside the
//! cage, its foot clears both robot bases (robot 1 over its whole rail travel) by the base
//! radius plus the lamp radius, and the target centre `p - d s_F` stays inside the cage over
//! the whole target-distance range.

use super::{v3, Facility, FacilityError};
use crate::roles::Robot;
use crate::tolerance::GRID;
use nalgebra::Vector3;
use std::path::Path;

/// One possible lamp pose: where the lamp stands and the point it is aimed at.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LampStand {
    pub name: String,
    /// Centre of the emitting face in F [m].
    pub position: [f64; 3],
    /// The point the lamp axis passes through [m] (the axis `s_F` points from it to the lamp).
    pub aim: [f64; 3],
}

/// A parametric family of lamp poses (docs/method.md §12): azimuth `phi` about a vertical line through
/// `centre`, horizontal distance from that line and height above the floor, each
/// `[first, last, step]`; every pose aimed at `aim`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LampFamily {
    /// Foot of the vertical line [m] (default: midway between the robot bases, on the floor).
    #[serde(default)]
    pub centre: Option<[f64; 3]>,
    /// Azimuth from +x towards +y [deg]: first, last, step.
    pub azimuth_deg: [f64; 3],
    /// Horizontal distance from the line [m]: first, last, step.
    pub distance: [f64; 3],
    /// Height of the lamp [m]: first, last, step.
    pub height: [f64; 3],
    /// Aim point [m] (default: on the line at the lamp's own height, so the axis is horizontal).
    #[serde(default)]
    pub aim: Option<[f64; 3]>,
}

impl Default for LampFamily {
    fn default() -> Self {
        Self {
            centre: None,
            azimuth_deg: [0.0, 330.0, 30.0],
            distance: [1.6, 2.2, 0.3],
            height: [0.9, 1.5, 0.3],
            aim: None,
        }
    }
}

/// Where the lamp may stand (`[lamp_poses]`): named stands, a family, or both. A facility file
/// that sets `[lamp]` and no `[lamp_poses]` offers its single lamp (a family of one); the
/// built-in facility offers [`LampFamily::default`]. The `[lamp]` pose is always a candidate.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LampPoses {
    pub stands: Vec<LampStand>,
    pub family: Option<LampFamily>,
}

/// A resolved lamp pose: position and axis `s_F` (from the scene towards the lamp; unit for
/// generated poses, as configured for `[lamp]`, normalised where used).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LampPose {
    pub name: String,
    pub position: [f64; 3],
    pub axis: [f64; 3],
    /// The family parameters (azimuth [deg], distance [m], height [m]) of a family pose, for
    /// [`Facility::lamp_refinements`]; not written (a plan's poses are final).
    #[serde(skip)]
    pub family: Option<[f64; 3]>,
}

impl Facility {
    /// Why a lamp pose does not fit this facility (`None`: it fits): the lamp body inside the
    /// cage, clear of both robot bases (robot 1 over its whole rail travel), and the target
    /// centre inside the cage over the whole target-distance range.
    pub fn lamp_pose_problem(&self, l: &LampPose) -> Option<String> {
        let p = v3(l.position);
        let a = v3(l.axis);
        let r = self.lamp.radius;
        let c = &self.cage;
        let inside = |q: &Vector3<f64>, m: f64| {
            q.x >= c.x[0] + m
                && q.x <= c.x[1] - m
                && q.y >= c.y[0] + m
                && q.y <= c.y[1] - m
                && q.z >= c.z[0]
                && q.z <= c.z[1] - m
        };
        for q in [p, p + a * self.lamp.length] {
            if !inside(&q, r) {
                return Some(format!("the lamp body at {:?} leaves the cage", [q.x, q.y, q.z]));
            }
        }
        let clear = self.links.base + r;
        let seg_dist = |a0: Vector3<f64>, b0: Vector3<f64>| {
            let (a2, b2, p2) = (a0.xy(), b0.xy(), p.xy());
            let d = b2 - a2;
            let t = if d.norm_squared() > 0.0 {
                ((p2 - a2).dot(&d) / d.norm_squared()).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (p2 - (a2 + d * t)).norm()
        };
        // Each base over the whole rail travel (the robot off the rail stands still).
        let [r1, r2] =
            Robot::BOTH.map(|r| seg_dist(self.base_position(r, 0.0), self.base_position(r, self.rail.travel)));
        if r1.min(r2) < clear {
            return Some(format!(
                "the lamp stands {:.2} m from a robot base (needs {clear:.2} m)",
                r1.min(r2)
            ));
        }
        for d in self.target_distance {
            let t = p - a * d;
            if !inside(&t, 0.0) {
                return Some(format!(
                    "the target at d = {d} m from the lamp, {:?}, leaves the cage",
                    [t.x, t.y, t.z]
                ));
            }
        }
        None
    }

    /// Every lamp pose the planner may choose: `[lamp]` first, then the named stands (each must
    /// fit, else an error naming its field), then the family's poses that fit (the number dropped
    /// is returned too).
    pub fn lamp_candidates(&self, path: &Path) -> Result<(Vec<LampPose>, usize), FacilityError> {
        let bad = |field: String, message: String| FacilityError::Invalid {
            path: path.to_path_buf(),
            line: None,
            field,
            message,
        };
        let mut out = vec![self.lamp_pose()];
        let mut dropped = 0;
        let Some(lp) = &self.lamp_poses else {
            return Ok((out, 0));
        };
        let pose = |name: String, position: [f64; 3], aim: [f64; 3]| aimed(name, position, aim, None);
        for (i, st) in lp.stands.iter().enumerate() {
            let field = format!("lamp_poses.stands[{i}]");
            if !(st.position.iter().chain(&st.aim).all(|v| v.is_finite())) {
                return Err(bad(field, "position and aim must be finite".into()));
            }
            let Some(l) = pose(st.name.clone(), st.position, st.aim) else {
                return Err(bad(
                    format!("{field}.aim"),
                    "the aim point coincides with the position".into(),
                ));
            };
            if let Some(why) = self.lamp_pose_problem(&l) {
                return Err(bad(format!("{field}.position"), format!("stand `{}`: {why}", st.name)));
            }
            out.push(l);
        }
        if let Some(f) = &lp.family {
            let range = |field: &str, r: [f64; 3]| -> Result<Vec<f64>, FacilityError> {
                let [a, b, step] = r;
                if !(a.is_finite() && b.is_finite() && step.is_finite() && step > 0.0 && a <= b) {
                    return Err(bad(
                        format!("lamp_poses.family.{field}"),
                        format!("needs [first, last, step] with first <= last and step > 0, got {r:?}"),
                    ));
                }
                let n = ((b - a) / step + GRID).floor() as usize;
                if n > 10_000 {
                    return Err(bad(
                        format!("lamp_poses.family.{field}"),
                        format!("{} values is too many", n + 1),
                    ));
                }
                Ok((0..=n).map(|k| a + step * k as f64).collect())
            };
            let az = range("azimuth_deg", f.azimuth_deg)?;
            let dist = range("distance", f.distance)?;
            let height = range("height", f.height)?;
            let centre = self.family_centre(f);
            for (field, v) in [("centre", Some(centre)), ("aim", f.aim)] {
                if let Some(v) = v {
                    if !v.iter().all(|x| x.is_finite()) {
                        return Err(bad(
                            format!("lamp_poses.family.{field}"),
                            format!("must be finite, got {v:?}"),
                        ));
                    }
                }
            }
            for &h in &height {
                for &d in &dist {
                    for &phi in &az {
                        let name = format!("az{phi:.0}-d{d:.2}-h{h:.2}");
                        match self.family_pose(f, name, [phi, d, h]) {
                            Some(l) if self.lamp_pose_problem(&l).is_none() => out.push(l),
                            _ => dropped += 1,
                        }
                    }
                }
            }
        }
        Ok((out, dropped))
    }

    /// The foot of the family's vertical line (default: midway between the robot bases, the rail
    /// at its configured position, on the floor).
    fn family_centre(&self, f: &LampFamily) -> [f64; 3] {
        f.centre.unwrap_or_else(|| {
            let m = (self.base_position(Robot::Camera, self.rail.position)
                + self.base_position(Robot::Mockup, self.rail.position))
                * 0.5;
            [m.x, m.y, 0.0]
        })
    }

    /// The family pose at `[azimuth deg, distance, height]` (`None`: its aim coincides with it).
    fn family_pose(&self, f: &LampFamily, name: String, [phi, d, h]: [f64; 3]) -> Option<LampPose> {
        let centre = self.family_centre(f);
        let (sn, cs) = phi.to_radians().sin_cos();
        let position = [centre[0] + d * cs, centre[1] + d * sn, h];
        let aim = f.aim.unwrap_or([centre[0], centre[1], h]);
        aimed(name, position, aim, Some([phi, d, h]))
    }

    /// The family poses around a family pose `seed` on a lattice `div` times finer than the
    /// family's steps: azimuth, distance and height each offset by -1, 0 or +1 fine step (the
    /// 26 neighbours), within the family's ranges (the azimuth wraps when the family covers the
    /// whole circle) and fitting the facility ([`Facility::lamp_pose_problem`]). The setup
    /// planner screens them for a leg that no candidate maps: a region of lamp poses narrower
    /// than the family's steps is found where one is near the least-violating candidates.
    /// Empty for a pose that is not a family member, or without a family.
    pub fn lamp_refinements(&self, seed: &LampPose, div: u32) -> Vec<LampPose> {
        let (Some(f), Some([phi0, d0, h0])) = (self.lamp_poses.as_ref().and_then(|l| l.family.as_ref()), seed.family)
        else {
            return Vec::new();
        };
        if div < 2 {
            return Vec::new();
        }
        let fine = |r: [f64; 3]| r[2] / f64::from(div);
        let within = |v: f64, r: [f64; 3]| v >= r[0] - GRID && v <= r[1] + GRID;
        let [a0, a1, astep] = f.azimuth_deg;
        let full_circle = a1 + astep >= a0 + 360.0 - GRID;
        let mut out = Vec::new();
        for i in -1i32..=1 {
            for j in -1i32..=1 {
                for k in -1i32..=1 {
                    if (i, j, k) == (0, 0, 0) {
                        continue;
                    }
                    let mut phi = phi0 + f64::from(i) * fine(f.azimuth_deg);
                    if full_circle {
                        phi = a0 + (phi - a0).rem_euclid(360.0);
                    } else if !within(phi, f.azimuth_deg) {
                        continue;
                    }
                    let d = d0 + f64::from(j) * fine(f.distance);
                    let h = h0 + f64::from(k) * fine(f.height);
                    if !within(d, f.distance) || !within(h, f.height) {
                        continue;
                    }
                    let name = format!("az{}-d{}-h{}", trimmed(phi, 0), trimmed(d, 2), trimmed(h, 2));
                    if let Some(l) = self.family_pose(f, name, [phi, d, h]) {
                        if self.lamp_pose_problem(&l).is_none() {
                            out.push(l);
                        }
                    }
                }
            }
        }
        out
    }

    /// The lamp pose of `[lamp]`.
    pub fn lamp_pose(&self) -> LampPose {
        // The axis as configured (normalised where it is used, [`Facility::lamp_axis`]), so
        // that a plan keeping this pose reproduces the facility exactly.
        LampPose {
            name: "lamp".into(),
            position: self.lamp.position,
            axis: self.lamp.axis,
            family: None,
        }
    }
}

/// The pose at `position` aimed at `aim` (`s_F` the unit vector from the aim to the lamp;
/// `None` where the two coincide).
fn aimed(name: String, position: [f64; 3], aim: [f64; 3], family: Option<[f64; 3]>) -> Option<LampPose> {
    let d = v3(position) - v3(aim);
    let n = d.norm();
    (n.is_finite() && n > crate::tolerance::RELATIVE * (1.0 + v3(position).norm())).then(|| LampPose {
        name,
        position,
        axis: (d / n).into(),
        family,
    })
}

/// `v` with at least `min` decimals and up to 4, trailing zeros trimmed beyond `min`: a refined
/// pose's name tells its fine offsets apart (`az70`, `d1.70`, `az65.5`, `d1.633`).
fn trimmed(v: f64, min: usize) -> String {
    let s = format!("{v:.4}");
    let (int, frac) = s.split_once('.').expect("formatted with decimals");
    let frac = frac.trim_end_matches('0');
    let frac = if frac.len() < min {
        format!("{frac:0<min$}")
    } else {
        frac.to_string()
    };
    if frac.is_empty() {
        int.to_string()
    } else {
        format!("{int}.{frac}")
    }
}
