//! AEM reader (CCSDS 504.0-B, KVN, versions 1.0 and 2.0); layout and rules in the parent doc.

use std::path::Path;

use nalgebra::{Quaternion, Unit, UnitQuaternion, Vector3};

use super::frames::{self, FrameKind};
use super::kvn::{self, any, check_interpolation_degree, err, only, Block, Key, Line};
use super::{
    merged, parse_epoch_at, read_kvn, segment_meta, Aem, AemQuat, AemSegment, KvnSpec, Record, SegmentBody, Spin,
    QUAT_TOL,
};
use crate::mission::MissionError;

const HEADER: [Key; 6] = [
    any("CCSDS_AEM_VERS"),
    any("CREATION_DATE"),
    any("ORIGINATOR"),
    only("MESSAGE_ID", 2, 9, "added in ADM 2.0"),
    only("CLASSIFICATION", 2, 9, "added in ADM 2.0"),
    any("COMMENT"),
];

const META: [Key; 17] = [
    any("OBJECT_NAME"),
    any("OBJECT_ID"),
    any("CENTER_NAME"),
    any("REF_FRAME_A"),
    any("REF_FRAME_B"),
    only(
        "ATTITUDE_DIR",
        1,
        1,
        "ADM 2.0 dropped it: the rotation is always from REF_FRAME_A to REF_FRAME_B",
    ),
    any("TIME_SYSTEM"),
    any("START_TIME"),
    any("USEABLE_START_TIME"),
    any("USEABLE_STOP_TIME"),
    any("STOP_TIME"),
    any("ATTITUDE_TYPE"),
    only(
        "QUATERNION_TYPE",
        1,
        1,
        "ADM 2.0 dropped it: quaternions are always written Q1 Q2 Q3 QC",
    ),
    any("EULER_ROT_SEQ"),
    only("RATE_FRAME", 1, 1, "ADM 2.0 replaced it by ANGVEL_FRAME"),
    only("ANGVEL_FRAME", 2, 9, "added in ADM 2.0 (version 1.0 has RATE_FRAME)"),
    any("INTERPOLATION_METHOD"),
];

const META_EXTRA: [Key; 1] = [any("INTERPOLATION_DEGREE")];

/// The attitude types of the ADM, with the data columns after the epoch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum AttType {
    /// `QUATERNION`, `QUATERNION/DERIVATIVE` (4 derivative columns), `QUATERNION/RATE`
    /// (v1, 3 Euler rates), `QUATERNION/ANGVEL` (v2, 3 angular velocity components).
    Quaternion { extra: usize },
    /// `EULER_ANGLE`, `EULER_ANGLE/RATE` (v1), `EULER_ANGLE/DERIVATIVE` and `/ANGVEL` (v2).
    Euler { extra: usize },
    /// `SPIN` (4 columns), `SPIN/NUTATION` (7), `SPIN/NUTATION_MOM` (v2, 7).
    Spin(SpinKind),
}

/// The three spin-state types.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum SpinKind {
    /// `SPIN_ALPHA SPIN_DELTA SPIN_ANGLE SPIN_ANGLE_VEL`.
    Spin,
    /// The four, then `NUTATION NUTATION_PER NUTATION_PHASE`.
    Nutation,
    /// The four, then `MOMENTUM_ALPHA MOMENTUM_DELTA NUTATION_VEL`.
    Momentum,
}

impl SpinKind {
    fn columns(self) -> &'static [&'static str] {
        match self {
            Self::Spin => &["SPIN_ALPHA", "SPIN_DELTA", "SPIN_ANGLE", "SPIN_ANGLE_VEL"],
            Self::Nutation => &[
                "SPIN_ALPHA",
                "SPIN_DELTA",
                "SPIN_ANGLE",
                "SPIN_ANGLE_VEL",
                "NUTATION",
                "NUTATION_PER",
                "NUTATION_PHASE",
            ],
            Self::Momentum => &[
                "SPIN_ALPHA",
                "SPIN_DELTA",
                "SPIN_ANGLE",
                "SPIN_ANGLE_VEL",
                "MOMENTUM_ALPHA",
                "MOMENTUM_DELTA",
                "NUTATION_VEL",
            ],
        }
    }
}

/// The attitude `C_ref,body` and motion of a spin-state record (parent doc, "Spin states");
/// `x` in the file's units (degrees, degrees per second, seconds).
fn spin_state(kind: SpinKind, x: &[f64]) -> Result<(UnitQuaternion<f64>, Spin), (usize, String)> {
    let (alpha, delta, phi) = (x[0].to_radians(), x[1].to_radians(), x[2].to_radians());
    let q = axis_rot(2, std::f64::consts::FRAC_PI_2 + alpha)
        * axis_rot(0, std::f64::consts::FRAC_PI_2 - delta)
        * axis_rot(2, phi);
    let q = UnitQuaternion::new_normalize(q.into_inner());
    let spin_rate = x[3].to_radians();
    let (h, nutation_rate) = match kind {
        SpinKind::Spin => (q * Vector3::z(), 0.0),
        SpinKind::Nutation => {
            let (theta, period, psi) = (x[4].to_radians(), x[5], x[6].to_radians());
            if period == 0.0 {
                return Err((5, "NUTATION_PER = 0: a nutation period must not be zero".into()));
            }
            let m_body = Vector3::new(theta.sin() * psi.cos(), -theta.sin() * psi.sin(), theta.cos());
            (q * m_body, std::f64::consts::TAU / period)
        }
        SpinKind::Momentum => {
            let (a, d) = (x[4].to_radians(), x[5].to_radians());
            (
                Vector3::new(a.cos() * d.cos(), a.sin() * d.cos(), d.sin()),
                x[6].to_radians(),
            )
        }
    };
    Ok((
        q,
        Spin {
            h,
            spin_rate,
            nutation_rate,
        },
    ))
}

/// Why an `ATTITUDE_TYPE` value is refused (the caller names the file, line and field).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
enum AttTypeError {
    /// Not an ADM attitude type (the value as written).
    #[error("`{value}` is not an ADM attitude type")]
    Unknown { value: String },
    /// A type of another ADM version; `alt` names the type this version has, if any.
    #[error("{name} is not an attitude type of ADM version {version}.0{alt}")]
    Version {
        name: &'static str,
        version: u8,
        alt: &'static str,
    },
}

fn att_type(value: &str, v: u8) -> Result<(AttType, &'static str), AttTypeError> {
    let u = value.trim().to_ascii_uppercase();
    let (t, name, from, to) = match u.as_str() {
        "QUATERNION" => (AttType::Quaternion { extra: 0 }, "QUATERNION", 1, 9),
        "QUATERNION/DERIVATIVE" => (AttType::Quaternion { extra: 4 }, "QUATERNION/DERIVATIVE", 1, 9),
        "QUATERNION/RATE" => (AttType::Quaternion { extra: 3 }, "QUATERNION/RATE", 1, 1),
        "QUATERNION/ANGVEL" => (AttType::Quaternion { extra: 3 }, "QUATERNION/ANGVEL", 2, 9),
        "EULER_ANGLE" => (AttType::Euler { extra: 0 }, "EULER_ANGLE", 1, 9),
        "EULER_ANGLE/RATE" => (AttType::Euler { extra: 3 }, "EULER_ANGLE/RATE", 1, 1),
        "EULER_ANGLE/DERIVATIVE" => (AttType::Euler { extra: 3 }, "EULER_ANGLE/DERIVATIVE", 2, 9),
        "EULER_ANGLE/ANGVEL" => (AttType::Euler { extra: 3 }, "EULER_ANGLE/ANGVEL", 2, 9),
        "SPIN" => (AttType::Spin(SpinKind::Spin), "SPIN", 1, 9),
        "SPIN/NUTATION" => (AttType::Spin(SpinKind::Nutation), "SPIN/NUTATION", 1, 9),
        "SPIN/NUTATION_MOM" => (AttType::Spin(SpinKind::Momentum), "SPIN/NUTATION_MOM", 2, 9),
        _ => {
            return Err(AttTypeError::Unknown {
                value: value.to_string(),
            })
        }
    };
    if v < from || v > to {
        let alt = match name {
            "QUATERNION/RATE" => " (ADM 2.0 has QUATERNION/ANGVEL)",
            "EULER_ANGLE/RATE" => " (ADM 2.0 has EULER_ANGLE/DERIVATIVE)",
            "QUATERNION/ANGVEL" => " (ADM 1.0 has QUATERNION/RATE)",
            "EULER_ANGLE/DERIVATIVE" => " (ADM 1.0 has EULER_ANGLE/RATE)",
            "SPIN/NUTATION_MOM" => " (ADM 1.0 has SPIN/NUTATION)",
            _ => "",
        };
        return Err(AttTypeError::Version { name, version: v, alt });
    }
    Ok((t, name))
}

/// `EULER_ROT_SEQ` as three axis indices (0 = x): digits (`312`) or letters (`ZXY`), adjacent
/// axes different (the 12 Euler and Tait–Bryan sequences).
fn rot_seq(s: &str) -> Option<[usize; 3]> {
    let b = s.trim().as_bytes();
    if b.len() != 3 {
        return None;
    }
    let mut axes = [0; 3];
    for (k, c) in b.iter().enumerate() {
        axes[k] = match c.to_ascii_uppercase() {
            b'1' | b'X' => 0,
            b'2' | b'Y' => 1,
            b'3' | b'Z' => 2,
            _ => return None,
        };
    }
    (axes[0] != axes[1] && axes[1] != axes[2]).then_some(axes)
}

/// Normalise a quaternion `(w, x, y, z)` within [`QUAT_TOL`] of unit norm.
fn unit(wxyz: [f64; 4], path: &Path, line: usize) -> Result<UnitQuaternion<f64>, MissionError> {
    let q = Quaternion::new(wxyz[0], wxyz[1], wxyz[2], wxyz[3]);
    let n = q.norm();
    if !(n.is_finite() && (n - 1.0).abs() <= QUAT_TOL) {
        return Err(err(
            path,
            line,
            "quaternion",
            format!("quaternion norm {n} differs from 1 by more than {QUAT_TOL}"),
        ));
    }
    Ok(UnitQuaternion::new_normalize(q))
}

/// The frames of one segment: (source, destination) of the rotation, whether the source is
/// the reference (not the body) frame, and the line of `REF_FRAME_A`.
struct Frames {
    src: String,
    dst: String,
    src_is_reference: bool,
    line: usize,
}

fn segment_frames(meta: &Block, v: u8, path: &Path) -> Result<Frames, MissionError> {
    let a = meta.need("REF_FRAME_A", path)?;
    let b = meta.need("REF_FRAME_B", path)?;
    let (ka, kb) = (frames::classify(&a.value), frames::classify(&b.value));
    for (e, k) in [(a, &ka), (b, &kb)] {
        match k {
            FrameKind::Unknown => {
                return Err(err(
                    path,
                    e.line,
                    &e.key,
                    format!(
                        "`{}` is not a reference frame or spacecraft body frame of the ADM",
                        e.value
                    ),
                ))
            }
            FrameKind::Rotating(_) | FrameKind::OrbitRelative => {
                return Err(err(
                    path,
                    e.line,
                    &e.key,
                    frames::not_inertial_reason(&e.value).unwrap_or_default(),
                ))
            }
            _ => {}
        }
    }
    match (&ka, &kb) {
        (FrameKind::Body, FrameKind::Body) => {
            return Err(err(
                path,
                b.line,
                "REF_FRAME_B",
                "both REF_FRAME_A and REF_FRAME_B are spacecraft body frames: one must be a reference frame",
            ))
        }
        (FrameKind::Inertial(_), FrameKind::Inertial(_)) => {
            return Err(err(
                path,
                b.line,
                "REF_FRAME_B",
                "neither REF_FRAME_A nor REF_FRAME_B is a spacecraft body frame",
            ))
        }
        _ => {}
    }
    let a2b = if v == 1 {
        let d = meta.need("ATTITUDE_DIR", path)?;
        match d.value.to_ascii_uppercase().as_str() {
            "A2B" => true,
            "B2A" => false,
            _ => {
                return Err(err(
                    path,
                    d.line,
                    "ATTITUDE_DIR",
                    format!("`{}` (expected A2B or B2A)", d.value),
                ))
            }
        }
    } else {
        true
    };
    let (fa, fb) = (frames::key(&a.value), frames::key(&b.value));
    let a_is_reference = ka != FrameKind::Body;
    Ok(if a2b {
        Frames {
            src: fa,
            dst: fb,
            src_is_reference: a_is_reference,
            line: a.line,
        }
    } else {
        Frames {
            src: fb,
            dst: fa,
            src_is_reference: !a_is_reference,
            line: a.line,
        }
    })
}

/// Hamilton quaternion of an active rotation by `angle` about axis `k`.
fn axis_rot(k: usize, angle: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Unit::new_unchecked(Vector3::ith(k, 1.0)), angle)
}

/// Where the AEM reader is after a META block.
#[derive(PartialEq)]
enum St {
    Between,
    Data,
    After,
}

/// How the data lines of the current segment are read (set at `META_STOP`).
struct Layout {
    ty: AttType,
    scalar_first: bool,
    seq: [usize; 3],
    frames: Frames,
}

/// The AEM's segment bodies: one `DATA_START .. DATA_STOP` block each.
struct AemBody<'p> {
    v: u8,
    path: &'p Path,
    st: St,
    segments: Vec<AemSegment>,
    layout: Option<Layout>,
    dups: super::Duplicates,
}

impl AemBody<'_> {
    fn data_line(&mut self, line: usize, t: &str) -> Result<(), MissionError> {
        let path = self.path;
        let lay = self.layout.as_ref().expect("layout set at META_STOP");
        let seg = self.segments.last_mut().expect("segment");
        let f: Vec<&str> = t.split_whitespace().collect();
        let (base, extra, what) = match lay.ty {
            AttType::Quaternion { extra } => (4, extra, "4 quaternion components"),
            AttType::Euler { extra } => (3, extra, "3 Euler angles"),
            AttType::Spin(SpinKind::Spin) => (4, 0, "the spin axis, angle and rate"),
            AttType::Spin(_) => (7, 0, "the spin axis, angle and rate and 3 nutation columns"),
        };
        if f.len() != 1 + base + extra {
            return Err(err(
                path,
                line,
                "DATA",
                format!(
                    "{} fields, expected {}: the epoch, {what}{} for {}",
                    f.len(),
                    1 + base + extra,
                    if extra > 0 {
                        format!(" and {extra} rate columns")
                    } else {
                        String::new()
                    },
                    seg.attitude_type
                ),
            ));
        }
        let epoch = parse_epoch_at(f[0], seg.meta.time_system, path, line, "EPOCH")?;
        let mut raw = Vec::with_capacity(f.len() - 1);
        let mut spin = None;
        let q = match lay.ty {
            AttType::Quaternion { .. } => {
                let names = if lay.scalar_first {
                    ["QC", "Q1", "Q2", "Q3"]
                } else {
                    ["Q1", "Q2", "Q3", "QC"]
                };
                let mut x = [0.0; 4];
                for k in 0..4 {
                    x[k] = kvn::number(f[k + 1], path, line, names[k])?;
                }
                raw.extend_from_slice(&x);
                let wxyz = if lay.scalar_first { x } else { [x[3], x[0], x[1], x[2]] };
                unit(wxyz, path, line)?
            }
            AttType::Euler { .. } => {
                let mut a = [0.0; 3];
                for k in 0..3 {
                    a[k] = kvn::number(f[k + 1], path, line, &format!("ANGLE_{}", k + 1))?;
                }
                raw.extend_from_slice(&a);
                let a = a.map(f64::to_radians);
                let q = axis_rot(lay.seq[0], a[0]) * axis_rot(lay.seq[1], a[1]) * axis_rot(lay.seq[2], a[2]);
                UnitQuaternion::new_normalize(q.into_inner())
            }
            AttType::Spin(kind) => {
                let names = kind.columns();
                for (k, name) in names.iter().enumerate() {
                    raw.push(kvn::number(f[k + 1], path, line, name)?);
                }
                let (q, s) = spin_state(kind, &raw).map_err(|(k, m)| err(path, line, names[k], m))?;
                spin = Some(s);
                q
            }
        };
        for k in 0..extra {
            raw.push(kvn::number(f[1 + base + k], path, line, &format!("RATE_{}", k + 1))?);
        }
        let rec = Record {
            epoch,
            epoch_text: f[0].to_string(),
            line,
            value: AemQuat {
                q,
                src: lay.frames.src.clone(),
                dst: lay.frames.dst.clone(),
                frame_line: lay.frames.line,
                spin,
            },
        };
        super::push_sorted(&mut seg.records, rec, raw, &mut self.dups, path)
    }
}

impl SegmentBody for AemBody<'_> {
    fn open(&mut self, meta: &Block) -> Result<(), MissionError> {
        let (path, v) = (self.path, self.v);
        let sm = segment_meta(meta, false, path)?;
        let frames = segment_frames(meta, v, path)?;
        let at = meta.need("ATTITUDE_TYPE", path)?;
        let (ty, ty_name) = att_type(&at.value, v).map_err(|m| err(path, at.line, "ATTITUDE_TYPE", m.to_string()))?;
        let because = format!("ATTITUDE_TYPE = {ty_name}");
        let mut scalar_first = false;
        let mut seq = [2, 1, 0];
        match ty {
            AttType::Quaternion { .. } => {
                if v == 1 {
                    let q = meta.need_because("QUATERNION_TYPE", &because, path)?;
                    scalar_first = match q.value.to_ascii_uppercase().as_str() {
                        "FIRST" => true,
                        "LAST" => false,
                        _ => {
                            return Err(err(
                                path,
                                q.line,
                                "QUATERNION_TYPE",
                                format!("`{}` (expected FIRST or LAST)", q.value),
                            ))
                        }
                    };
                }
                if let Some(e) = meta.get("EULER_ROT_SEQ") {
                    if rot_seq(&e.value).is_none() {
                        return Err(err(
                            path,
                            e.line,
                            "EULER_ROT_SEQ",
                            format!("`{}` is not a rotation sequence", e.value),
                        ));
                    }
                }
            }
            AttType::Spin(_) => {}
            AttType::Euler { .. } => {
                let e = meta.need_because("EULER_ROT_SEQ", &because, path)?;
                seq = rot_seq(&e.value).ok_or_else(|| {
                    err(
                        path,
                        e.line,
                        "EULER_ROT_SEQ",
                        format!(
                            "`{}` is not a rotation sequence (three axes such as 312 or ZXY, adjacent axes different)",
                            e.value
                        ),
                    )
                })?;
            }
        }
        if matches!(ty, AttType::Spin(_)) && !frames.src_is_reference {
            return Err(err(
                path,
                at.line,
                "ATTITUDE_TYPE",
                format!(
                    "{ty_name} from a body frame to a reference frame is not supported: the spin axis is given \
                     in the reference frame, so the rotation must go from it to the body; here it goes from {} \
                     to {} (a frame convention this reader will not guess)",
                    frames.src, frames.dst
                ),
            ));
        }
        if ty_name.ends_with("/ANGVEL") {
            meta.need_because("ANGVEL_FRAME", &because, path)?;
        }
        if let Some(e) = meta.get("RATE_FRAME") {
            let u = e.value.to_ascii_uppercase();
            if u != "REF_FRAME_A" && u != "REF_FRAME_B" {
                return Err(err(
                    path,
                    e.line,
                    "RATE_FRAME",
                    format!("`{}` (expected REF_FRAME_A or REF_FRAME_B)", e.value),
                ));
            }
        }
        check_interpolation_degree(meta, path)?;
        self.segments.push(AemSegment {
            meta: sm,
            attitude_type: ty_name.to_string(),
            records: Vec::new(),
        });
        self.layout = Some(Layout {
            ty,
            scalar_first,
            seq,
            frames,
        });
        self.st = St::Between;
        Ok(())
    }

    fn may_close(&self) -> bool {
        self.st == St::After
    }

    fn close(&mut self) -> Result<(), MissionError> {
        Ok(())
    }

    fn line(&mut self, line: usize, l: Line<'_>) -> Result<(), MissionError> {
        let path = self.path;
        match (&self.st, l) {
            (St::Between, Line::Other("DATA_START")) => self.st = St::Data,
            (St::Data, Line::Other("DATA_STOP")) => {
                let seg = self.segments.last().expect("segment");
                if seg.records.is_empty() {
                    return Err(err(path, line, "DATA_STOP", "data block without attitude lines"));
                }
                self.st = St::After;
            }
            (St::Data, Line::Other(t)) => self.data_line(line, t)?,
            (St::Between, Line::Other(t)) => return Err(err(path, line, kvn::first_word(t), "expected DATA_START")),
            (St::After, Line::Other(t)) => {
                return Err(err(
                    path,
                    line,
                    kvn::first_word(t),
                    "expected META_START or the end of the file",
                ))
            }
            (St::Between | St::After, Line::Keyword(k, _)) => {
                return Err(err(path, line, k, "keyword outside a META block"))
            }
            (St::Data, Line::Keyword(k, _)) => {
                return Err(err(path, line, k, "keyword inside attitude data (DATA_STOP missing?)"))
            }
            (_, Line::Blank | Line::Comment) => {}
        }
        Ok(())
    }

    fn end(&mut self, last: usize) -> Result<(), MissionError> {
        match self.st {
            St::Between => Err(err(self.path, last, "DATA_START", "segment without a data block")),
            St::Data => Err(err(self.path, last, "DATA_STOP", "DATA block not closed")),
            St::After => Ok(()),
        }
    }
}

/// Parse an AEM in KVN; `path` is used in messages.
pub(super) fn parse_aem_kvn(text: &str, path: &Path) -> Result<Aem, MissionError> {
    let meta_table: Vec<Key> = META.iter().chain(META_EXTRA.iter()).copied().collect();
    let spec = KvnSpec {
        version_key: "CCSDS_AEM_VERS",
        versions: &[1, 2],
        kind: "AEM",
        header: &HEADER,
        meta: &meta_table,
    };
    let (body, version) = read_kvn(text, path, &spec, |v| AemBody {
        v,
        path,
        st: St::Between,
        segments: Vec::new(),
        layout: None,
        dups: Default::default(),
    })?;
    let duplicates = body.dups.lines;
    let segments = body.segments;
    let records = merged(segments.iter().map(|s| (&s.meta, s.records.as_slice())));
    Ok(Aem {
        path: path.to_path_buf(),
        duplicates,
        version,
        time_system: segments[0].meta.time_system.name().to_string(),
        records,
        segments,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_sequences() {
        assert_eq!(rot_seq("312"), Some([2, 0, 1]));
        assert_eq!(rot_seq("zxz"), Some([2, 0, 2]));
        assert_eq!(rot_seq("113"), None);
        assert_eq!(rot_seq("12"), None);
        assert_eq!(rot_seq("1X4"), None);
    }

    #[test]
    fn euler_composition_is_intrinsic() {
        // ZYX (90, 0, 0) and XYZ (0, 0, 90) are both a +90 deg turn about z.
        let h = std::f64::consts::FRAC_PI_2;
        let a = axis_rot(2, h) * axis_rot(1, 0.0) * axis_rot(0, 0.0);
        assert!(((a * Vector3::x()) - Vector3::y()).norm() < 1e-15);
        // 3-1-3 with (90, 90, 0): R = Rz(90) Rx(90), so z_B = Rz(90) (Rx(90) z) = Rz(90) (-y) = x.
        let b = axis_rot(2, h) * axis_rot(0, h) * axis_rot(2, 0.0);
        assert!(((b * Vector3::z()) - Vector3::x()).norm() < 1e-15);
    }
}
