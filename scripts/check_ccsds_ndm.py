#!/usr/bin/env python3
"""Outside check of raffaello's CCSDS reader against an independent writer: ccsds-ndm (PyPI).

    python3 scripts/check_ccsds_ndm.py --raffaello target/release/raffaello --out results/ccsds

Writes, with ccsds-ndm's models and writers only (none of raffaello's code or example writer), a
small mission of its own: a probe on a slow hyperbolic fly-by 434-541 m from the centre of a
~250 m asteroid, crossing its equator from south to north; the asteroid spins (4.3 h) about a
pole at RA 85 deg, Dec -60 deg; the Sun moves linearly (1.2 AU, 29 km/s). 41 camera states (60 s),
41 camera attitudes, 21 target attitudes (120 s: every other camera epoch is interpolated),
6 Sun states (600 s, in TDB while the rest is in UTC). Four CCSDS files per set:

- `kvn/`: OEM 2.0 and AEM 1.0 in KVN (NDM/XML 2.0 models). Camera AEM `A2B`,
  `QUATERNION_TYPE = LAST`; target AEM `B2A` (body to EME2000), `QUATERNION_TYPE = FIRST`.
- `xml/`: OEM 3.0 and AEM 2.0 in NDM/XML (NDM/XML 4.0 models). Camera AEM A = EME2000 to
  B = SC_BODY_1; target AEM A = SC_BODY_1 to B = EME2000 (ADM 2.0 always rotates A to B).
- `kvn-adm2/`: the same ADM 2.0 objects as `xml/`, written by ccsds-ndm's KVN writer.

Every quaternion is first checked against the ADM's own definition (the direction cosine
matrix of 504.0-B annex, `v_to = M(q) v_from`), independently of raffaello's documentation.

Each manifest is read by `raffaello mission export` (the samples exactly as read, as mission
CSV) and `raffaello legs`; t, r, v, C_NC, C_NT and the Sun direction are compared with the
values written, at every camera epoch (worst differences in s, m, m/s, rad), and the legs with
the hemisphere changes computed here. Refusals: a 360 s hole in the camera AEM (written by
ccsds-ndm) with `in_segment_gap = "refuse"` must be refused naming the file, the line after the
hole and `EPOCH` (and with the default policy the legs must be cut, with a note naming it); an
XML target AEM with a quaternion of norm 1.01 must be refused naming the file, the line of its
EPOCH and `quaternion`. Controls that must fail: the comparison against a conjugated target
attitude and a 1 mm position offset. ccsds-ndm 3.1.1's KVN writer puts QC first in ADM 2.0 data
lines (it defaults the ADM 1.0 keyword QUATERNION_TYPE, which ADM 2.0 removed, to FIRST), where
504.0-B-2 fixes `Q1 Q2 Q3 QC`: raffaello reads the standard's order, so the `kvn-adm2` attitudes
must come out wrong and its camera field-of-view warning must name the camera AEM (if a later
ccsds-ndm writes Q1 Q2 Q3 QC, the set must instead read as written).

Writes OUT/files/... (the CCSDS files and manifests, small), OUT/check.json and OUT/check.md.
Deterministic (fixed creation dates, no timings, paths relative to OUT). Exit 1 when a check
fails, 2 when it cannot run.
"""
import argparse
import csv
import importlib.metadata
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile

from ccsds_ndm.mapping import NDMFileFormats
from ccsds_ndm.models import ndmxml2 as m2
from ccsds_ndm.models import ndmxml4 as m4
from ccsds_ndm.ndm_io import NdmIo

# --------------------------------------------------------------------------- the mission
GM = 5.2                      # m^3/s^2: a 250 m sphere of 1190 kg/m^3
RADII = (265.0, 250.0, 235.0)  # m, the manifest's body
N_CAM, DT = 41, 60.0           # camera states, step [s]
T0 = (2026, 4, 14, 9, 0, 0)    # UTC
POLE_RA, POLE_DEC = math.radians(85.0), math.radians(-60.0)
SPIN = 2 * math.pi / (4.3 * 3600.0)   # rad/s
PHI0 = math.radians(30.0)
TT_MINUS_UTC = 37 + 32.184      # s, 2026 (no leap second since 2017)
SUN_KM = 1.2 * 1.495978707e8
CREATION = "2026-04-14T08:00:00.000"
ORIGINATOR = "RAFFAELLO CCSDS-NDM CHECK"

# tolerances: what an exact reader of these numbers may differ by (float products), and the
# Sun (the TDB - TT periodic term is modelled here to ~30 us: 30 km/s over 1.8e8 km * 30 us)
TOL = {"t_s": 1e-9, "r_m": 1e-9, "v_mps": 1e-12, "camera_rad": 1e-12, "target_rad": 1e-12, "sun_rad": 1e-9}


def vadd(a, b):
    return [x + y for x, y in zip(a, b)]


def vscale(a, s):
    return [x * s for x in a]


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def norm(a):
    return math.sqrt(dot(a, a))


def unit(a):
    n = norm(a)
    return [x / n for x in a]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def transpose(a):
    return [[a[j][i] for j in range(3)] for i in range(3)]


def matvec(a, v):
    return [dot(a[i], v) for i in range(3)]


def rot(axis, ang):
    """Active rotation matrix about x (0), y (1) or z (2)."""
    c, s = math.cos(ang), math.sin(ang)
    i, j = (axis + 1) % 3, (axis + 2) % 3
    m = [[0.0] * 3 for _ in range(3)]
    m[axis][axis] = 1.0
    m[i][i], m[i][j], m[j][i], m[j][j] = c, -s, s, c
    return m


def columns(x, y, z):
    return [[x[i], y[i], z[i]] for i in range(3)]


def hamilton(m):
    """Hamilton (w, x, y, z) of the rotation matrix m (w >= 0)."""
    tr = m[0][0] + m[1][1] + m[2][2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = [0.25 * s, (m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s]
    elif m[0][0] > m[1][1] and m[0][0] > m[2][2]:
        s = math.sqrt(1.0 + m[0][0] - m[1][1] - m[2][2]) * 2
        q = [(m[2][1] - m[1][2]) / s, 0.25 * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s]
    elif m[1][1] > m[2][2]:
        s = math.sqrt(1.0 + m[1][1] - m[0][0] - m[2][2]) * 2
        q = [(m[0][2] - m[2][0]) / s, (m[0][1] + m[1][0]) / s, 0.25 * s, (m[1][2] + m[2][1]) / s]
    else:
        s = math.sqrt(1.0 + m[2][2] - m[0][0] - m[1][1]) * 2
        q = [(m[1][0] - m[0][1]) / s, (m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25 * s]
    n = norm(q)
    q = [x / n for x in q]
    return [-x for x in q] if q[0] < 0 else q


def hamilton_matrix(q):
    w, x, y, z = q
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]


def adm_dcm(q1, q2, q3, qc):
    """The ADM's direction cosine matrix of a quaternion rotating frame X into frame Y:
    v_Y = M v_X (504.0-B, annex on quaternions)."""
    return [
        [q1 * q1 - q2 * q2 - q3 * q3 + qc * qc, 2 * (q1 * q2 + q3 * qc), 2 * (q1 * q3 - q2 * qc)],
        [2 * (q1 * q2 - q3 * qc), -q1 * q1 + q2 * q2 - q3 * q3 + qc * qc, 2 * (q2 * q3 + q1 * qc)],
        [2 * (q1 * q3 + q2 * qc), 2 * (q2 * q3 - q1 * qc), -q1 * q1 - q2 * q2 + q3 * q3 + qc * qc],
    ]


def mat_err(a, b):
    return max(abs(a[i][j] - b[i][j]) for i in range(3) for j in range(3))


def quat_angle(a, b):
    """Angle [rad] between two rotations given as Hamilton (w, x, y, z)."""
    d = abs(dot(a, b)) / (norm(a) * norm(b))
    # 2 atan2(|vector part of a^-1 b|, |scalar|): accurate near zero
    w = d
    s = math.sqrt(max(0.0, 1.0 - min(1.0, w * w)))
    if s < 1e-6:  # use the vector part directly where acos / sqrt lose digits
        aw, ax, ay, az = a
        bw, bx, by, bz = b
        v = [aw * bx - ax * bw - ay * bz + az * by,
             aw * by + ax * bz - ay * bw - az * bx,
             aw * bz - ax * by + ay * bx - az * bw]
        s = norm(v) / (norm(a) * norm(b))
    return 2 * math.atan2(s, w)


def vec_angle(a, b):
    return math.atan2(norm(cross(a, b)), dot(a, b))


def conj(q):
    return [q[0], -q[1], -q[2], -q[3]]


def epoch_text(t):
    """UTC text of T0 + t seconds (t a whole number of seconds below a day)."""
    s = int(round(t))
    y, mo, d, h, mi, se = T0
    total = ((h * 60 + mi) * 60 + se) + s
    hh, mm, ss = total // 3600, (total // 60) % 60, total % 60
    return f"{y:04d}-{mo:02d}-{d:02d}T{hh:02d}:{mm:02d}:{ss:02d}.000"


def tdb_minus_tt(t_utc):
    """TDB - TT [s] at T0 + t_utc (the 1.657 ms annual term, ~30 us)."""
    jd_tt = 2461144.5 + (9 * 3600 + t_utc + TT_MINUS_UTC) / 86400.0  # 2026-04-14 00:00 = JD 2461144.5
    g = math.radians(357.53 + 0.98560028 * (jd_tt - 2451545.0))
    return 0.001657 * math.sin(g + 0.01671 * math.sin(g))


def pole():
    return [math.cos(POLE_DEC) * math.cos(POLE_RA), math.cos(POLE_DEC) * math.sin(POLE_RA), math.sin(POLE_DEC)]


def c_nt(t):
    """Target attitude C_NT at t: body z along the pole, spin phase PHI0 + SPIN t (the ADM's spin
    convention Rz(90 + alpha) Rx(90 - delta) Rz(phi))."""
    return matmul(matmul(rot(2, math.pi / 2 + POLE_RA), rot(0, math.pi / 2 - POLE_DEC)), rot(2, PHI0 + SPIN * t))


def trajectory():
    """41 states [m, m/s] in EME2000, RK4 with 1 s steps under the point-mass gravity."""
    a_pole = matmul(rot(2, math.pi / 2 + POLE_RA), rot(0, math.pi / 2 - POLE_DEC))  # pole frame P -> N
    # Start 20 min before closest approach of the straight line r_ca + v t, in the pole frame.
    v_p = vscale([0.0, math.cos(math.radians(50)), math.sin(math.radians(50))], 0.25)
    r_p = vadd([450.0, 0.0, 0.0], vscale(v_p, -1200.0))
    r, v = matvec(a_pole, r_p), matvec(a_pole, v_p)

    def acc(x):
        d = norm(x)
        return vscale(x, -GM / d ** 3)

    out = []
    for k in range(N_CAM):
        out.append((k * DT, list(r), list(v)))
        for _ in range(int(DT)):
            h = 1.0
            k1r, k1v = v, acc(r)
            k2r, k2v = vadd(v, vscale(k1v, h / 2)), acc(vadd(r, vscale(k1r, h / 2)))
            k3r, k3v = vadd(v, vscale(k2v, h / 2)), acc(vadd(r, vscale(k2r, h / 2)))
            k4r, k4v = vadd(v, vscale(k3v, h)), acc(vadd(r, vscale(k3r, h)))
            r = [r[i] + h / 6 * (k1r[i] + 2 * k2r[i] + 2 * k3r[i] + k4r[i]) for i in range(3)]
            v = [v[i] + h / 6 * (k1v[i] + 2 * k2v[i] + 2 * k3v[i] + k4v[i]) for i in range(3)]
    return out


def c_nc(r):
    """Camera attitude C_NC: boresight (+z) at the target centre, image x along pole x boresight."""
    z = unit(vscale(r, -1.0))
    x = unit(cross(pole(), z))
    return columns(x, cross(z, x), z)


SUN0_DIR = unit([-0.55, 0.72, 0.42])
SUN_V = vscale(unit(cross(SUN0_DIR, [0.0, 0.0, 1.0])), 29.0)  # km/s, perpendicular to the line


def sun_km(tau_tdb):
    """Sun position [km] relative to the target at TDB label T0 + tau (linear motion)."""
    return vadd(vscale(SUN0_DIR, SUN_KM), vscale(SUN_V, tau_tdb))


# --------------------------------------------------------------------------- ccsds-ndm objects
def written_quaternion(c_n_body, n_is_source):
    """(q1, q2, q3, qc) of the rotation from the source to the destination frame, checked
    against the ADM's own DCM: v_to = M v_from."""
    h = hamilton(c_n_body)
    q = conj(h) if not n_is_source else h  # R(q) = C_from,to  (M = R(q)^T = C_to,from)
    w, x, y, z = q
    m = adm_dcm(x, y, z, w)
    want = transpose(c_n_body) if n_is_source else c_n_body  # C_body,N or C_N,body
    e = mat_err(m, want)
    assert e < 1e-14, f"quaternion convention check failed ({e})"
    return x, y, z, w


class Mission:
    """The numbers written (the expectation): per camera epoch t, r, v, C_NC, C_NT, Sun."""

    def __init__(self):
        self.states = trajectory()
        # the files hold km and km/s as Python floats: those are the numbers written
        self.r_km = [[x / 1000.0 for x in r] for _, r, _ in self.states]
        self.v_kms = [[x / 1000.0 for x in v] for _, _, v in self.states]
        self.t = [t for t, _, _ in self.states]
        self.cam = [c_nc(r) for _, r, _ in self.states]
        self.target_t = [2 * DT * k for k in range(N_CAM // 2 + 1)]
        self.tgt = [c_nt(t) for t in self.target_t]
        self.sun_tau = [600.0 * k for k in range(6)]

    def expected(self):
        rows = []
        for k, t in enumerate(self.t):
            tau = t + TT_MINUS_UTC + tdb_minus_tt(t)
            rows.append({
                "t": t,
                "r": [x * 1000.0 for x in self.r_km[k]],
                "v": [x * 1000.0 for x in self.v_kms[k]],
                "qc": hamilton(self.cam[k]),
                "qt": hamilton(c_nt(t)),
                "sun": unit(sun_km(tau)),
            })
        return rows


def oem_objects(mis, m, version):
    """Camera and Sun OEMs as ccsds-ndm objects of the models module m (ndmxml2 or ndmxml4)."""
    P, V = m.PositionType if version == 2 else m.PositionTypeUo, m.VelocityType if version == 2 else m.VelocityTypeUo
    km, kms = m.PositionUnits("km"), m.VelocityUnits("km/s")

    def header(what):
        c = [f"{what}: written by ccsds-ndm for raffaello's outside check"]
        if version == 2:
            return m.NdmHeader(comment=c, creation_date=CREATION, originator=ORIGINATOR)
        return m.OdmHeader(comment=c, creation_date=CREATION, originator=ORIGINATOR,
                           message_id=f"RCHK-{what.split()[0].upper()}-OEM-0001")

    def sv(ep, r, v):
        return m.StateVectorAccType(epoch=ep, x=P(value=r[0], units=km), y=P(value=r[1], units=km),
                                    z=P(value=r[2], units=km), x_dot=V(value=v[0], units=kms),
                                    y_dot=V(value=v[1], units=kms), z_dot=V(value=v[2], units=kms))

    def meta(name, oid, ts, start, stop, comment):
        return m.OemMetadata(comment=[comment], object_name=name, object_id=oid, center_name="ASTEROID-X250",
                             ref_frame="EME2000", time_system=ts, start_time=start, stop_time=stop,
                             interpolation="LAGRANGE", interpolation_degree=5)

    cam = m.Oem(header=header("camera OEM"), body=m.OemBody(segment=[m.OemSegment(
        metadata=meta("PROBE-1", "2026-042A", "UTC", epoch_text(0), epoch_text(mis.t[-1]),
                      "probe relative to the asteroid centre, ballistic fly-by"),
        data=m.OemData(comment=["x y z [km] vx vy vz [km/s]"],
                       state_vector=[sv(epoch_text(t), mis.r_km[k], mis.v_kms[k]) for k, t in enumerate(mis.t)]))]))
    sun_states = [sv(epoch_text(tau), sun_km(tau), SUN_V) for tau in mis.sun_tau]
    sun = m.Oem(header=header("Sun OEM"), body=m.OemBody(segment=[m.OemSegment(
        metadata=meta("SUN", "SUN", "TDB", epoch_text(0), epoch_text(mis.sun_tau[-1]),
                      "Sun relative to the asteroid centre (planetary ephemeris, TDB)"),
        data=m.OemData(state_vector=sun_states))]))
    return cam, sun


def aem_v1(mis, records, n_is_a, a2b, first, obj, oid, comment, drop=()):
    """An ADM 1.0 AEM (ndmxml2 models): `records` = [(t, C_N,body)]."""
    m = m2
    src_is_n = n_is_a == a2b
    states = []
    for k, (t, c) in enumerate(records):
        if k in drop:
            continue
        q1, q2, q3, qc = written_quaternion(c, src_is_n)
        states.append(m.AttitudeStateType(quaternion_state=m.QuaternionEphemerisType(
            epoch=epoch_text(t), quaternion=m.QuaternionType(q1=q1, q2=q2, q3=q3, qc=qc))))
    fa, fb = ("EME2000", "SC_BODY_1") if n_is_a else ("SC_BODY_1", "EME2000")
    md = m.AemMetadata(comment=[comment], object_name=obj, object_id=oid, center_name="ASTEROID-X250",
                       ref_frame_a=fa, ref_frame_b=fb,
                       attitude_dir=m.RotDirectionType("A2B" if a2b else "B2A"),
                       time_system=m.TimeSystemType("UTC"), start_time=epoch_text(records[0][0]),
                       stop_time=epoch_text(records[-1][0]), attitude_type=m.AttitudeTypeType("QUATERNION"),
                       quaternion_type=m.QuaternionTypeType("FIRST" if first else "LAST"),
                       interpolation_method="SLERP", interpolation_degree=1)
    return m.Aem(header=m.NdmHeader(comment=[f"{obj} attitude: written by ccsds-ndm"], creation_date=CREATION,
                                    originator=ORIGINATOR),
                 body=m.AemBody(segment=[m.AemSegment(metadata=md, data=m.AemData(attitude_state=states))]))


def aem_v2(mis, records, n_is_a, obj, oid, comment, scale_at=None):
    """An ADM 2.0 AEM (ndmxml4 models), rotating A to B; `scale_at` = (k, f) multiplies record
    k's quaternion by f (a bad field)."""
    m = m4
    states = []
    for k, (t, c) in enumerate(records):
        q1, q2, q3, qc = written_quaternion(c, n_is_a)
        if scale_at and scale_at[0] == k:
            q1, q2, q3, qc = (x * scale_at[1] for x in (q1, q2, q3, qc))
        states.append(m.AttitudeStateType(quaternion_ephemeris=m.QuaternionEphemerisType(
            epoch=epoch_text(t), quaternion=m.QuaternionType(q1=q1, q2=q2, q3=q3, qc=qc))))
    fa, fb = ("EME2000", "SC_BODY_1") if n_is_a else ("SC_BODY_1", "EME2000")
    md = m.AemMetadata(comment=[comment], object_name=obj, object_id=oid, center_name="ASTEROID-X250",
                       ref_frame_a=fa, ref_frame_b=fb, time_system="UTC", start_time=epoch_text(records[0][0]),
                       stop_time=epoch_text(records[-1][0]), attitude_type=m.AttitudeTypeType("QUATERNION"),
                       interpolation_method="SLERP", interpolation_degree=1)
    return m.Aem(header=m.AdmHeader(comment=[f"{obj} attitude: written by ccsds-ndm"], creation_date=CREATION,
                                    originator=ORIGINATOR, message_id=f"RCHK-AEM-{oid}"),
                 body=m.AemBody(segment=[m.AemSegment(metadata=md, data=m.AemData(attitude_state=states))]))


def write(obj, fmt, path):
    text = NdmIo().to_string(obj, fmt)
    with open(path, "w") as f:
        f.write(text if text.endswith("\n") else text + "\n")
    return text


def manifest(path, files, extra=""):
    with open(path, "w") as f:
        f.write("# written by scripts/check_ccsds_ndm.py (CCSDS files by ccsds-ndm)\n")
        for k in ("camera_oem", "camera_aem", "target_aem", "sun_oem"):
            f.write(f'{k} = "{files[k]}"\n')
        f.write(f'body = "ASTEROID-X250 {RADII[0]} {RADII[1]} {RADII[2]}"\n')
        f.write(extra)


# --------------------------------------------------------------------------- raffaello
def run(bin_, args, cwd):
    p = subprocess.run([bin_] + args, cwd=cwd, capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr


def read_export(path):
    rows = []
    with open(path) as f:
        lines = [l for l in f if not l.lstrip().startswith("#") and l.strip()]
    for rec in csv.DictReader(lines):
        x = {k: float(v) for k, v in rec.items()}
        rows.append({
            "t": x["t"],
            "r": [x["rx"], x["ry"], x["rz"]],
            "v": [x["vx"], x["vy"], x["vz"]],
            "qc": [x["qc_w"], x["qc_x"], x["qc_y"], x["qc_z"]],
            "qt": [x["qt_w"], x["qt_x"], x["qt_y"], x["qt_z"]],
            "sun": [x["sx"], x["sy"], x["sz"]],
        })
    return rows


def compare(read, want):
    """Worst differences between what raffaello read and what was written (per quantity, with
    the camera sample where it occurs)."""
    out = {"samples_read": len(read), "samples_written": len(want)}
    if len(read) != len(want):
        return out
    worst = {k: (0.0, 0) for k in TOL}
    for k, (a, b) in enumerate(zip(read, want)):
        vals = {
            "t_s": abs(a["t"] - b["t"]),
            "r_m": norm([x - y for x, y in zip(a["r"], b["r"])]),
            "v_mps": norm([x - y for x, y in zip(a["v"], b["v"])]),
            "camera_rad": quat_angle(a["qc"], b["qc"]),
            "target_rad": quat_angle(a["qt"], b["qt"]),
            "sun_rad": vec_angle(a["sun"], b["sun"]),
        }
        for q, v in vals.items():
            if v > worst[q][0] or (math.isnan(v)):
                worst[q] = (v, k)
    for q, (v, k) in worst.items():
        out[q] = {"worst": float(f"{v:.3e}"), "at_sample": k, "tol": TOL[q], "ok": v <= TOL[q]}
    return out


def comparison_ok(c):
    return c["samples_read"] == c["samples_written"] and all(c[q]["ok"] for q in TOL)


def expected_legs(want):
    """The hemisphere of every sample, z of C_TN r (legs.rs), and the first samples of a change."""
    hem = []
    for w in want:
        rt = matvec(transpose(hamilton_matrix(w["qt"])), w["r"])
        hem.append("North" if rt[2] >= 0 else "South")
    changes = [k for k in range(1, len(hem)) if hem[k] != hem[k - 1]]
    return hem, changes


def legs_summary(legs_json):
    with open(legs_json) as f:
        d = json.load(f)
    return [{k: l[k] for k in ("id", "start", "end", "hemisphere", "ended_by")} for l in d["legs"]]


def legs_ok(legs, hem, changes):
    starts = [l["start"] for l in legs[1:]]
    return starts == changes and all(hem[l["start"]] == l["hemisphere"] for l in legs)


# --------------------------------------------------------------------------- main
def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--raffaello", required=True, help="the raffaello binary (with `mission export`)")
    ap.add_argument("--out", required=True, help="output folder (files/, check.json, check.md)")
    a = ap.parse_args()
    bin_ = os.path.abspath(a.raffaello)
    out = os.path.abspath(a.out)
    rc, _, err = run(bin_, ["mission", "export", "--help"], out if os.path.isdir(out) else ".")
    if rc != 0:
        sys.exit(f"error: {a.raffaello} has no `mission export` command ({err.strip()[:200]})")
    files = os.path.join(out, "files")
    shutil.rmtree(files, ignore_errors=True)
    for d in ("kvn", "xml", "kvn-adm2", "refuse-gap", "cut-gap", "refuse-norm"):
        os.makedirs(os.path.join(files, d))

    mis = Mission()
    want = mis.expected()
    KVN, XML = NDMFileFormats.KVN, NDMFileFormats.XML
    cam_recs = list(zip(mis.t, mis.cam))
    tgt_recs = list(zip(mis.target_t, mis.tgt))
    names = {"camera_oem": "camera.oem", "camera_aem": "camera.aem", "target_aem": "target.aem", "sun_oem": "sun.oem"}

    # kvn/: OEM 2.0, AEM 1.0
    cam2, sun2 = oem_objects(mis, m2, 2)
    write(cam2, KVN, f"{files}/kvn/camera.oem")
    write(sun2, KVN, f"{files}/kvn/sun.oem")
    cam_aem_kw = dict(obj="PROBE-1", oid="2026-042A", comment="camera frame SC_BODY_1: x right, y down, z boresight")
    write(aem_v1(mis, cam_recs, n_is_a=True, a2b=True, first=False, **cam_aem_kw), KVN, f"{files}/kvn/camera.aem")
    tgt_kw = dict(obj="ASTEROID-X250", oid="2099-001", comment="body frame SC_BODY_1: z = north pole")
    write(aem_v1(mis, tgt_recs, n_is_a=True, a2b=False, first=True, **tgt_kw), KVN, f"{files}/kvn/target.aem")
    manifest(f"{files}/kvn/mission.toml", names)

    # xml/: OEM 3.0, AEM 2.0
    cam4, sun4 = oem_objects(mis, m4, 4)
    xnames = {"camera_oem": "camera_oem.xml", "camera_aem": "camera_aem.xml", "target_aem": "target_aem.xml",
              "sun_oem": "sun_oem.xml"}
    write(cam4, XML, f"{files}/xml/camera_oem.xml")
    write(sun4, XML, f"{files}/xml/sun_oem.xml")
    cam_aem2 = aem_v2(mis, cam_recs, n_is_a=True, **cam_aem_kw)
    tgt_aem2 = aem_v2(mis, tgt_recs, n_is_a=False, **tgt_kw)
    write(cam_aem2, XML, f"{files}/xml/camera_aem.xml")
    write(tgt_aem2, XML, f"{files}/xml/target_aem.xml")
    manifest(f"{files}/xml/mission.toml", xnames)

    # kvn-adm2/: the ADM 2.0 objects through ccsds-ndm's KVN writer (with OEM 3.0 KVN)
    write(cam4, KVN, f"{files}/kvn-adm2/camera.oem")
    write(sun4, KVN, f"{files}/kvn-adm2/sun.oem")
    adm2_cam_text = write(cam_aem2, KVN, f"{files}/kvn-adm2/camera.aem")
    write(tgt_aem2, KVN, f"{files}/kvn-adm2/target.aem")
    manifest(f"{files}/kvn-adm2/mission.toml", names)

    # refusals: a 360 s hole in the camera AEM (records 15..19 dropped); a non-unit quaternion
    gap_text = write(aem_v1(mis, cam_recs, n_is_a=True, a2b=True, first=False, drop=range(15, 20), **cam_aem_kw),
                     KVN, f"{files}/refuse-gap/camera.aem")
    shutil.copy(f"{files}/refuse-gap/camera.aem", f"{files}/cut-gap/camera.aem")
    up = {"camera_oem": "../kvn/camera.oem", "camera_aem": "camera.aem", "target_aem": "../kvn/target.aem",
          "sun_oem": "../kvn/sun.oem"}
    manifest(f"{files}/refuse-gap/mission.toml", up, 'in_segment_gap = "refuse"\n')
    manifest(f"{files}/cut-gap/mission.toml", up)
    bad_k = 7
    norm_text = write(aem_v2(mis, tgt_recs, n_is_a=False, scale_at=(bad_k, 1.01), **tgt_kw), XML,
                      f"{files}/refuse-norm/target_aem.xml")
    manifest(f"{files}/refuse-norm/mission.toml",
             {"camera_oem": "../xml/camera_oem.xml", "camera_aem": "../xml/camera_aem.xml",
              "target_aem": "target_aem.xml", "sun_oem": "../xml/sun_oem.xml"})

    checks = []
    report = {
        "command": "python3 scripts/check_ccsds_ndm.py --raffaello target/release/raffaello --out results/ccsds",
        "ccsds_ndm_version": importlib.metadata.version("ccsds-ndm"),
        "python": sys.version.split()[0],
        "raffaello": run(bin_, ["--version"], out)[1].strip(),
        "mission": {
            "camera_states": N_CAM, "step_s": DT, "target_attitudes": len(tgt_recs), "sun_states": len(mis.sun_tau),
            "distance_m": [round(min(norm(r) for _, r, _ in mis.states), 1),
                           round(max(norm(r) for _, r, _ in mis.states), 1)],
            "body_semi_axes_m": list(RADII), "time_systems": "camera OEM/AEM, target AEM: UTC; Sun OEM: TDB",
        },
        "tolerances": TOL,
    }
    hem, changes = expected_legs(want)
    report["mission"]["hemisphere_changes_at_sample"] = changes

    def check(name, ok, **detail):
        checks.append({"check": name, "ok": bool(ok), **detail})
        return ok

    tmp = tempfile.mkdtemp(prefix="check_ccsds_ndm_")
    try:
        sets = {}
        for s in ("kvn", "xml", "kvn-adm2"):
            man = f"files/{s}/mission.toml"
            csv_path = os.path.join(tmp, f"{s}.csv")
            rc, so, se = run(bin_, ["mission", "export", man, "--out", csv_path], out)
            entry = {"export_exit": rc, "stderr": [l for l in se.splitlines() if l.strip()]}
            if rc == 0:
                entry["comparison"] = compare(read_export(csv_path), want)
            rc2, so2, se2 = run(bin_, ["legs", man, "--out", os.path.join(tmp, f"legs-{s}")], out)
            entry["legs_exit"] = rc2
            if rc2 == 0:
                entry["legs"] = legs_summary(os.path.join(tmp, f"legs-{s}", "legs.json"))
            sets[s] = entry
        report["sets"] = sets

        for s in ("kvn", "xml"):
            e = sets[s]
            check(f"{s}: raffaello reads every record (mission export exit 0)", e["export_exit"] == 0)
            if "comparison" in e:
                check(f"{s}: t, r, v, C_NC, C_NT, Sun as written, within tolerance", comparison_ok(e["comparison"]),
                      worst={q: e["comparison"][q]["worst"] for q in TOL if q in e["comparison"]})
            check(f"{s}: no warning", not any("warning" in l for l in e["stderr"]))
            check(f"{s}: legs split at the hemisphere changes computed here {changes}",
                  e.get("legs") is not None and legs_ok(e["legs"], hem, changes), legs=e.get("legs"))

        # ccsds-ndm's KVN writer and ADM 2.0: which column is QC?
        first_data = next(l for l in adm2_cam_text.splitlines() if l[:4].isdigit())
        cols = [float(x) for x in first_data.split()[1:]]
        q1, q2, q3, qc = written_quaternion(mis.cam[0], True)
        scalar_first = max(abs(c - w) for c, w in zip(cols, (qc, q1, q2, q3))) == 0.0
        scalar_last = max(abs(c - w) for c, w in zip(cols, (q1, q2, q3, qc))) == 0.0
        e = sets["kvn-adm2"]
        adm2 = {"first_data_line": first_data, "writer_column_order": "QC Q1 Q2 Q3" if scalar_first else
                ("Q1 Q2 Q3 QC" if scalar_last else "neither")}
        if "comparison" in e:
            c = e["comparison"]
            adm2["camera_rad_worst"] = c["camera_rad"]["worst"]
            adm2["target_rad_worst"] = c["target_rad"]["worst"]
        fov = [l for l in e["stderr"] if "warning" in l and "boresight" in l]
        adm2["raffaello_warning"] = fov
        report["adm2_kvn_writer"] = adm2
        if scalar_first:
            # The standard (504.0-B-2 table 4-4, QUATERNION_TYPE removed) fixes Q1 Q2 Q3 QC:
            # raffaello reads the columns so; the attitude must then differ and the camera's
            # field-of-view warning must say so.
            check("kvn-adm2: ccsds-ndm writes QC first in ADM 2.0 KVN; raffaello reads Q1 Q2 Q3 QC (the "
                  "standard) and warns that the camera does not look at the target",
                  "comparison" in e and e["comparison"]["camera_rad"]["worst"] > 0.1 and len(fov) == 1,
                  detail=adm2)
        else:
            check("kvn-adm2: ccsds-ndm writes Q1 Q2 Q3 QC; raffaello reads it as written",
                  "comparison" in e and comparison_ok(e["comparison"]), detail=adm2)

        # controls that must fail: the comparison is able to see a convention or offset error
        kread = read_export(os.path.join(tmp, "kvn.csv")) if sets["kvn"]["export_exit"] == 0 else []
        wrong_t = [dict(w, qt=conj(w["qt"])) for w in want]
        wrong_r = [dict(w, r=vadd(w["r"], [1e-3, 0.0, 0.0])) for w in want]
        c1, c2 = compare(kread, wrong_t), compare(kread, wrong_r)
        check("control: a conjugated target attitude (B2A read as A2B) is detected",
              bool(kread) and not c1["target_rad"]["ok"], target_rad=c1.get("target_rad", {}).get("worst"))
        check("control: a 1 mm position offset is detected",
              bool(kread) and not c2["r_m"]["ok"], r_m=c2.get("r_m", {}).get("worst"))

        # refusal 1: a hole in the camera AEM, in_segment_gap = "refuse"
        lines = gap_text.splitlines()
        after = epoch_text(mis.t[20])
        before = epoch_text(mis.t[14])
        line_after = next(i + 1 for i, l in enumerate(lines) if l.startswith(after))
        line_before = next(i + 1 for i, l in enumerate(lines) if l.startswith(before))
        rc, so, se = run(bin_, ["legs", "files/refuse-gap/mission.toml", "--out", os.path.join(tmp, "r1")], out)
        want_at = f"files/refuse-gap/camera.aem:{line_after}: field `EPOCH`"
        check("refusal: a 360 s hole in the camera AEM with in_segment_gap = \"refuse\" is refused naming "
              "file, line and field", rc != 0 and want_at in se and f"after line {line_before}" in se,
              exit=rc, expected=want_at, message=se.strip())
        # the same hole with the default policy: the legs are cut there, with a note
        rc, so, se = run(bin_, ["legs", "files/cut-gap/mission.toml", "--out", os.path.join(tmp, "r2")], out)
        notes = [l for l in se.splitlines() if "camera.aem" in l]
        cut_legs = legs_summary(os.path.join(tmp, "r2", "legs.json")) if rc == 0 else None
        check("cut: the same hole with the default policy cuts the legs and the note names the file",
              rc == 0 and any("legs cut before sample" in l and "files/cut-gap/camera.aem" in l for l in notes)
              and cut_legs is not None and any(l["ended_by"] == "DataGap" for l in cut_legs),
              notes=notes, legs=cut_legs)
        # refusal 2: a quaternion of norm 1.01 in an XML AEM
        xl = norm_text.splitlines()
        ep = epoch_text(mis.target_t[bad_k])
        xline = next(i + 1 for i, l in enumerate(xl) if f"<EPOCH>{ep}</EPOCH>" in l)
        rc, so, se = run(bin_, ["legs", "files/refuse-norm/mission.toml", "--out", os.path.join(tmp, "r3")], out)
        want_at = f"files/refuse-norm/target_aem.xml:{xline}: field `quaternion`"
        check("refusal: an XML AEM quaternion of norm 1.01 is refused naming file, line and field",
              rc != 0 and want_at in se and "norm" in se, exit=rc, expected=want_at, message=se.strip())
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    # For information (not a check of raffaello): does ccsds-ndm read its own files back?
    self_read = {}
    for d in sorted(os.listdir(files)):
        for fn in sorted(os.listdir(os.path.join(files, d))):
            if fn.endswith(".toml"):
                continue
            try:
                NdmIo().from_path(os.path.join(files, d, fn))
                self_read[f"{d}/{fn}"] = "ok"
            except Exception as e:  # noqa: BLE001 - reported as found
                self_read[f"{d}/{fn}"] = f"{type(e).__name__}: {str(e)[:120]}"
    report["ccsds_ndm_reads_its_own_files"] = self_read

    report["checks"] = checks
    report["ok"] = all(c["ok"] for c in checks)
    with open(os.path.join(out, "check.json"), "w") as f:
        json.dump(report, f, indent=1)
        f.write("\n")
    with open(os.path.join(out, "check.md"), "w") as f:
        f.write(markdown(report))
    for c in checks:
        print(("ok    " if c["ok"] else "FAIL  ") + c["check"])
    print(f"{sum(c['ok'] for c in checks)} of {len(checks)} checks passed; wrote {a.out}/check.json, check.md")
    sys.exit(0 if report["ok"] else 1)


def markdown(r):
    L = ["# raffaello's CCSDS reader against ccsds-ndm", "",
         f"`{r['command']}`  ", f"ccsds-ndm {r['ccsds_ndm_version']}, Python {r['python']}, {r['raffaello']}.", "",
         "Files written by ccsds-ndm's models and writers (`files/`): " + (
             f"{r['mission']['camera_states']} camera states every {r['mission']['step_s']:.0f} s, "
             f"{r['mission']['target_attitudes']} target attitudes, {r['mission']['sun_states']} Sun states; "
             f"{r['mission']['distance_m'][0]}-{r['mission']['distance_m'][1]} m from the centre of a "
             f"{'/'.join(str(int(x)) for x in r['mission']['body_semi_axes_m'])} m body; "
             f"{r['mission']['time_systems']}."), "",
         "Worst difference between what raffaello read (`raffaello mission export`) and what was written, "
         "over every camera epoch:", "",
         "| set | samples | t [s] | r [m] | v [m/s] | C_NC [rad] | C_NT [rad] | Sun [rad] |",
         "|---|---|---|---|---|---|---|---|"]
    for s, e in r["sets"].items():
        c = e.get("comparison")
        if not c or "t_s" not in c:
            L.append(f"| {s} | not read | | | | | | |")
            continue
        name = f"{s} (scalar first, see below)" if s == "kvn-adm2" else s
        L.append(f"| {name} | {c['samples_read']} | " + " | ".join(f"{c[q]['worst']:.1e}" for q in TOL) + " |")
    L += ["", "Tolerances: " + ", ".join(f"{q} {v:g}" for q, v in r["tolerances"].items()) + ".", "",
          "`kvn-adm2` is the ADM 2.0 AEM written by ccsds-ndm's KVN writer: " +
          f"its data lines are `{r['adm2_kvn_writer']['writer_column_order']}` "
          f"(first line `{r['adm2_kvn_writer']['first_data_line']}`)."]
    if r["adm2_kvn_writer"]["writer_column_order"] == "QC Q1 Q2 Q3":
        L += ["", "Who is right: ADM 2.0 (CCSDS 504.0-B-2) removed `QUATERNION_TYPE` and fixes the AEM "
              "quaternion columns as `Q1 Q2 Q3 QC` (its table 4-4); Orekit's AEM parser, for one, refuses "
              "`QUATERNION_TYPE = FIRST` in version 2.0 and reads scalar last. ccsds-ndm's KVN writer takes the "
              "column order from `QUATERNION_TYPE` and defaults it to `FIRST` when absent "
              "(`kvn_builder._att_column_template`), so each ADM 2.0 KVN it writes is scalar first (its NDM/XML, "
              "with named elements, is right); raffaello reads the standard's order. Its field-of-view warning "
              "catches the camera AEM; nothing in a target AEM can show the swap."]
    L += ["", "| check | result |", "|---|---|"]
    for c in r["checks"]:
        L.append(f"| {c['check']} | {'ok' if c['ok'] else '**FAIL**'} |")
    L += ["", "Messages:", ""]
    for c in r["checks"]:
        if "message" in c:
            L.append(f"- `{c['message']}`")
        for n in c.get("notes", []):
            L.append(f"- `{n}`")
    for w in r["adm2_kvn_writer"].get("raffaello_warning", []):
        L.append(f"- `{w}`")
    bad = {k: v for k, v in r["ccsds_ndm_reads_its_own_files"].items() if v != "ok"}
    L += ["", f"ccsds-ndm reads back {len(r['ccsds_ndm_reads_its_own_files']) - len(bad)} of "
          f"{len(r['ccsds_ndm_reads_its_own_files'])} of its own files" + (":" if bad else ".")]
    L += [f"- `{k}`: `{v}`" for k, v in bad.items()]
    return "\n".join(L) + "\n"


if __name__ == "__main__":
    main()
