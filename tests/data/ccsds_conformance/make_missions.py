#!/usr/bin/env python3
"""Write the spin-state AEMs, their hand-computed quaternion twins, and the segmented missions.

Spin states (ADM 504.0-B): the attitude C_N,B (reference frame N to body B) is the 3-1-3
frame-rotation sequence (90 deg + SPIN_ALPHA, 90 deg - SPIN_DELTA, SPIN_ANGLE): body z is the
spin axis at right ascension SPIN_ALPHA, declination SPIN_DELTA. With nutation, the body moves
as a torque-free symmetric top: in a frame I whose z is the angular momentum h,
C_I,B(t) = Rz(e0 + W t) Rx(theta) Rz(e2 + w t) (W = nutation (precession) rate, w = spin angle
rate, theta = nutation angle), so C_N,B(t) = C_N,I C_I,B(t). The motion below is defined that
way, independently of the reader; the spin records are the angles it has at their epochs, and
the quaternion twins sample the same motion at every camera epoch (45 s), Q1 Q2 Q3 QC, A2B.

Segmented missions: a camera OEM (TDB) in two segments with a 30-minute gap between them and a
945 s hole inside the second, sampled every 45 s; a continuous camera OEM; AEMs to go with them.
Run from this folder: python3 make_missions.py
"""
import datetime
import math

D = math.radians


def qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def rz(a):
    return (math.cos(a / 2), 0.0, 0.0, math.sin(a / 2))


def rx(a):
    return (math.cos(a / 2), math.sin(a / 2), 0.0, 0.0)


def rot(q, v):
    """Active rotation of v by the Hamilton quaternion q (w, x, y, z)."""
    w, x, y, z = q
    p = qmul(qmul(q, (0.0,) + tuple(v)), (w, -x, -y, -z))
    return p[1:]


def conj(q):
    return (q[0], -q[1], -q[2], -q[3])


def epoch(s):
    t = datetime.datetime(2025, 3, 1) + datetime.timedelta(seconds=s)
    return t.strftime("%Y-%m-%dT%H:%M:%S")


def spin_angles(q):
    """SPIN_ALPHA, SPIN_DELTA, SPIN_ANGLE [deg] of C_N,B = q."""
    zb = rot(q, (0.0, 0.0, 1.0))
    alpha = math.atan2(zb[1], zb[0])
    delta = math.asin(max(-1.0, min(1.0, zb[2])))
    base = qmul(rz(math.pi / 2 + alpha), rx(math.pi / 2 - delta))
    rest = qmul(conj(base), q)  # = Rz(phi)
    phi = 2.0 * math.atan2(rest[3], rest[0])
    return math.degrees(alpha), math.degrees(delta), math.degrees(phi) % 360.0


def header(vers, comment):
    return (f"CCSDS_AEM_VERS = {vers}\nCOMMENT {comment}\nCREATION_DATE = 2025-001T00:00:00\n"
            "ORIGINATOR = RAFFAELLO-CONFORMANCE\n\n")


def meta(vers, att_type, start, stop, extra="", body="SC_BODY_1", ts="TDB"):
    v1 = "ATTITUDE_DIR = A2B\n" if vers == "1.0" else ""
    return ("META_START\nOBJECT_NAME = ITOKAWA\nOBJECT_ID = 1998-SF36\nCENTER_NAME = ITOKAWA\n"
            f"REF_FRAME_A = EME2000\nREF_FRAME_B = {body}\n{v1}TIME_SYSTEM = {ts}\n"
            f"START_TIME = {epoch(start)}\nSTOP_TIME = {epoch(stop)}\nATTITUDE_TYPE = {att_type}\n{extra}"
            "META_STOP\n\nDATA_START\n")


def num(x):
    return repr(float(x))


T_END = 7200
CAM = list(range(0, T_END + 1, 45))
SPIN_RECS = list(range(0, T_END + 1, 900))

# Pure spin: Itokawa's pole (RA 90.53, Dec -66.30), period 12.132 h, retrograde in the sense
# of the pole convention used here (positive rate about the body z = spin axis).
A0, D0, PHI0, W0 = 90.53, -66.30, 10.0, 360.0 / (12.132 * 3600.0)


def spin_q(t):
    return qmul(qmul(rz(math.pi / 2 + D(A0)), rx(math.pi / 2 - D(D0))), rz(D(PHI0 + W0 * t)))


# Spin with nutation: momentum at (AM, DM); nutation angle TH; precession rate WP [deg/s];
# spin angle rate WS [deg/s]; initial Euler angles E0, E2 in the momentum frame.
AM, DM, TH, WP, WS, E0, E2 = 85.65, -60.17, 7.5, 0.05, 0.2, 20.0, 30.0
C_NI = qmul(rz(math.pi / 2 + D(AM)), rx(math.pi / 2 - D(DM)))
H = rot(C_NI, (0.0, 0.0, 1.0))


def nut_q(t):
    return qmul(C_NI, qmul(qmul(rz(D(E0 + WP * t)), rx(D(TH))), rz(D(E2 + WS * t))))


def nutation_columns(q):
    """NUTATION [deg], NUTATION_PER [s], NUTATION_PHASE [deg]: h in body axes is
    (sin th cos ph, -sin th sin ph, cos th)."""
    hb = rot(conj(q), H)
    th = math.acos(max(-1.0, min(1.0, hb[2])))
    ph = math.atan2(-hb[1], hb[0])
    return math.degrees(th), 360.0 / WP, math.degrees(ph)


def write(path, text):
    with open(path, "w") as f:
        f.write(text)


def quaternion_twin(path, fn, comment):
    lines = []
    for t in CAM:
        q = fn(t)
        lines.append(f"{epoch(t)} {num(q[1])} {num(q[2])} {num(q[3])} {num(q[0])}")
    write(path, header("2.0", comment) + meta("2.0", "QUATERNION", 0, T_END)
          + "\n".join(lines) + "\nDATA_STOP\n")


def main():
    # ---- spin AEMs (valid conformance files) and their twins
    rows = []
    for t in SPIN_RECS:
        a, d, p = spin_angles(spin_q(t))
        rows.append(f"{epoch(t)} {num(a)} {num(d)} {num(p)} {num(W0)}")
    write("aem/v2_spin.aem", header("2.0", "SPIN: Itokawa's rotation, one record every 15 min.")
          + meta("2.0", "SPIN", 0, T_END) + "\n".join(rows) + "\nDATA_STOP\n")
    rows = []
    for t in SPIN_RECS:
        a, d, p = spin_angles(spin_q(t))
        rows.append(f"{epoch(t)} {num(a)} {num(d)} {num(p)} {num(W0)}")
    write("aem/v1_spin.aem", header("1.0", "SPIN in ADM 1.0 (ATTITUDE_DIR = A2B).")
          + meta("1.0", "SPIN", 0, T_END) + "\n".join(rows) + "\nDATA_STOP\n")
    quaternion_twin("mission/spin_q.aem", spin_q, "The SPIN motion of v2_spin.aem as quaternions every 45 s.")

    rows_n, rows_m = [], []
    for t in SPIN_RECS:
        q = nut_q(t)
        a, d, p = spin_angles(q)
        th, per, ph = nutation_columns(q)
        rows_n.append(f"{epoch(t)} {num(a)} {num(d)} {num(p)} {num(WS)} {num(th)} {num(per)} {num(ph)}")
        rows_m.append(f"{epoch(t)} {num(a)} {num(d)} {num(p)} {num(WS)} {num(AM)} {num(DM)} {num(WP)}")
    write("aem/v1_spin_nutation.aem", header("1.0", "SPIN/NUTATION: a nutating spinner, every 15 min.")
          + meta("1.0", "SPIN/NUTATION", 0, T_END) + "\n".join(rows_n) + "\nDATA_STOP\n")
    write("aem/v2_spin_nutation.aem", header("2.0", "SPIN/NUTATION in ADM 2.0.")
          + meta("2.0", "SPIN/NUTATION", 0, T_END) + "\n".join(rows_n) + "\nDATA_STOP\n")
    write("aem/v2_spin_nutation_mom.aem", header("2.0", "SPIN/NUTATION_MOM: the same motion, by its momentum.")
          + meta("2.0", "SPIN/NUTATION_MOM", 0, T_END) + "\n".join(rows_m) + "\nDATA_STOP\n")
    quaternion_twin("mission/nutation_q.aem", nut_q, "The nutating motion as quaternions every 45 s.")

    # ---- camera OEMs (TDB): r = (1 km, 0.02 m/s * t, 100 m), v = (0, 0.02 m/s, 0)
    def state(t):
        return f"{epoch(t)} 1.0 {num(2e-5 * t)} 0.1 0.0 2e-05 0.0"

    def oem_meta(start, stop):
        return ("META_START\nOBJECT_NAME = PROBE\nOBJECT_ID = 2025-999A\nCENTER_NAME = ITOKAWA\n"
                f"REF_FRAME = EME2000\nTIME_SYSTEM = TDB\nSTART_TIME = {epoch(start)}\nSTOP_TIME = {epoch(stop)}\n"
                "META_STOP\n")

    oem_head = ("CCSDS_OEM_VERS = 2.0\nCOMMENT {c}\nCREATION_DATE = 2025-001T00:00:00\n"
                "ORIGINATOR = RAFFAELLO-CONFORMANCE\n\n")
    seg1 = [t for t in CAM if t <= 1800]
    seg2 = [t for t in CAM if t >= 3600 and not (4500 < t < 5445)]
    write("mission/camera_segments.oem",
          oem_head.format(c="Two segments (a 30-minute gap at 00:30-01:00), a 945 s hole at 01:15 in the second.")
          + oem_meta(0, 1800) + "\n".join(state(t) for t in seg1) + "\n\n"
          + oem_meta(3600, T_END) + "\n".join(state(t) for t in seg2) + "\n")
    write("mission/camera_continuous.oem",
          oem_head.format(c="One segment, every 45 s, 00:00 to 02:00 TDB.")
          + oem_meta(0, T_END) + "\n".join(state(t) for t in CAM) + "\n")
    # A fixed camera looking along -x (boresight at the target), in TT: converted to TDB.
    write("mission/camera_tt.aem", header("2.0", "Fixed camera attitude, boresight along -x, in TT.")
          + meta("2.0", "QUATERNION", -60, T_END + 60, body="INSTRUMENT_CAMERA", ts="TT")
          + "2025-02-28T23:59:00 -0.5 -0.5 0.5 0.5\n2025-03-01T02:01:00 -0.5 -0.5 0.5 0.5\nDATA_STOP\n")
    # Target fixed to N, every 45 s, with a 945 s hole at 00:45.
    tgt = [t for t in CAM if not (2700 < t < 3645)]
    write("mission/target_hole.aem", header("2.0", "Target attitude every 45 s with a 945 s hole at 00:45.")
          + meta("2.0", "QUATERNION", 0, T_END) + "\n".join(f"{epoch(t)} 0.0 0.0 0.0 1.0" for t in tgt)
          + "\nDATA_STOP\n")
    write("mission/target_fixed.aem", header("2.0", "Target attitude fixed to N.")
          + meta("2.0", "QUATERNION", 0, T_END) + f"{epoch(0)} 0.0 0.0 0.0 1.0\n{epoch(T_END)} 0.0 0.0 0.0 1.0\nDATA_STOP\n")
    write("mission/sun_tdb.oem", oem_head.format(c="The Sun along +x, far away.")
          + oem_meta(0, T_END) + f"{epoch(0)} 1.5e8 0.0 0.0 0.0 0.0 0.0\n{epoch(T_END)} 1.5e8 0.0 0.0 0.0 0.0 0.0\n")
    man = 'camera_oem = "{}"\ncamera_aem = "camera_tt.aem"\ntarget_aem = "{}"\nsun_oem = "sun_tdb.oem"\n'
    write("mission/segments.toml", man.format("camera_segments.oem", "target_fixed.aem"))
    write("mission/segments_refuse.toml", man.format("camera_segments.oem", "target_fixed.aem")
          + 'in_segment_gap = "refuse"\n')
    write("mission/segments_factor.toml", man.format("camera_segments.oem", "target_fixed.aem")
          + "gap_factor = 25\n")
    write("mission/aem_hole.toml", man.format("camera_continuous.oem", "target_hole.aem"))
    for name, aem in [("spin", "../aem/v2_spin.aem"), ("spin_v1", "../aem/v1_spin.aem"), ("spin_q", "spin_q.aem"),
                      ("nutation", "../aem/v2_spin_nutation.aem"), ("nutation_v1", "../aem/v1_spin_nutation.aem"),
                      ("nutation_mom", "../aem/v2_spin_nutation_mom.aem"), ("nutation_q", "nutation_q.aem")]:
        write(f"mission/{name}.toml", man.format("camera_continuous.oem", aem))


if __name__ == "__main__":
    main()
