#!/usr/bin/env python3
"""Writes the worked CCSDS example (mission.toml and its four KVN files) in this folder.

A camera spacecraft on a ballistic arc 1 km from 25143 Itokawa (GM 2.34 m^3/s^2), crossing the
equator northwards (so `raffaello legs` cuts two legs at the hemisphere change), pointed at the
centre; the asteroid spins about its z axis (taken along EME2000 z here for simplicity) with its
12.132 h period; the Sun is fixed 1.3 AU away. 121 states, one per minute, in EME2000 / TDB.
Only the standard library is used: `python3 make_example.py` rewrites the same bytes.
"""
import math, os

GM = 2.34
N, DT = 121, 60.0
T0 = (2026, 3, 1, 0, 0, 0)  # 2026-03-01T00:00:00 TDB
OMEGA = 2 * math.pi / (12.132 * 3600)
here = os.path.dirname(os.path.abspath(__file__))

def epoch(t):
    s = int(round(t))
    h, m, sec = s // 3600, (s // 60) % 60, s % 60
    return f"2026-03-01T{h:02d}:{m:02d}:{sec:02d}.000"

def acc(r):
    d = math.sqrt(sum(x * x for x in r))
    return [-GM * x / d**3 for x in r]

# Initial state: 1 km, latitude -4 deg, inclined circular-speed orbit (i = 60 deg).
lat, inc, r0 = math.radians(-4.0), math.radians(60.0), 1000.0
r = [r0 * math.cos(lat), 0.0, r0 * math.sin(lat)]
vc = math.sqrt(GM / r0)
v = [0.0, vc * math.cos(inc), vc * math.sin(inc)]
states = []
h = 1.0
for k in range(N):
    states.append((k * DT, list(r), list(v)))
    for _ in range(int(DT / h)):  # velocity Verlet, 1 s steps
        a = acc(r)
        r = [r[i] + v[i] * h + 0.5 * a[i] * h * h for i in range(3)]
        a2 = acc(r)
        v = [v[i] + 0.5 * (a[i] + a2[i]) * h for i in range(3)]

def norm(x):
    n = math.sqrt(sum(c * c for c in x))
    return [c / n for c in x]

def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]

def mat_to_quat(c):
    """Hamilton (w, x, y, z) of a rotation matrix given by columns c[0..2]."""
    m = [[c[j][i] for j in range(3)] for i in range(3)]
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
    if q[0] < 0:
        q = [-x for x in q]
    return q

header = lambda kind: (
    f"CCSDS_{kind}_VERS = 2.0\n"
    "COMMENT Worked example for raffaello (examples/ccsds/make_example.py)\n"
    "CREATION_DATE = 2026-03-01T00:00:00\n"
    "ORIGINATOR = RAFFAELLO-EXAMPLE\n\n"
)
start, stop = epoch(0), epoch((N - 1) * DT)

with open(os.path.join(here, "camera.oem"), "w") as f:
    f.write(header("OEM"))
    f.write("META_START\nOBJECT_NAME = NAVCAM-SAT\nOBJECT_ID = 2026-999A\nCENTER_NAME = ITOKAWA\n"
            f"REF_FRAME = EME2000\nTIME_SYSTEM = TDB\nSTART_TIME = {start}\nSTOP_TIME = {stop}\nMETA_STOP\n\n")
    f.write("COMMENT epoch x y z [km] vx vy vz [km/s]\n")
    for t, r, v in states:
        f.write(epoch(t) + " " + " ".join(f"{x / 1000:.12e}" for x in r) + " "
                + " ".join(f"{x / 1000:.12e}" for x in v) + "\n")

with open(os.path.join(here, "camera.aem"), "w") as f:
    f.write(header("AEM"))
    f.write("META_START\nOBJECT_NAME = NAVCAM-SAT\nOBJECT_ID = 2026-999A\nCENTER_NAME = ITOKAWA\n"
            "REF_FRAME_A = EME2000\nREF_FRAME_B = SC_BODY_1\nTIME_SYSTEM = TDB\n"
            f"START_TIME = {start}\nSTOP_TIME = {stop}\nATTITUDE_TYPE = QUATERNION\nMETA_STOP\n\n")
    f.write("COMMENT camera frame = SC_BODY_1 (OpenCV axes: x right, y down, z boresight); Q1 Q2 Q3 QC\n")
    f.write("DATA_START\n")
    for t, r, _ in states:
        z = norm([-x for x in r])              # boresight at the centre
        x = norm(cross([0.0, 0.0, 1.0], z))    # image x horizontal
        y = cross(z, x)
        w, qx, qy, qz = mat_to_quat([x, y, z])  # C_NC, columns = camera axes in N
        f.write(f"{epoch(t)} {qx:.15f} {qy:.15f} {qz:.15f} {w:.15f}\n")
    f.write("DATA_STOP\n")

with open(os.path.join(here, "target.aem"), "w") as f:
    f.write(header("AEM"))
    f.write("META_START\nOBJECT_NAME = ITOKAWA\nOBJECT_ID = 25143\nCENTER_NAME = ITOKAWA\n"
            "REF_FRAME_A = EME2000\nREF_FRAME_B = SC_BODY_2\nTIME_SYSTEM = TDB\n"
            f"START_TIME = {start}\nSTOP_TIME = {stop}\nATTITUDE_TYPE = QUATERNION\nMETA_STOP\n\n")
    f.write("COMMENT spin about z with the 12.132 h period; Q1 Q2 Q3 QC\nDATA_START\n")
    for t, _, _ in states:
        a = OMEGA * t
        f.write(f"{epoch(t)} 0.000000000000000 0.000000000000000 {math.sin(a / 2):.15f} {math.cos(a / 2):.15f}\n")
    f.write("DATA_STOP\n")

au = 1.495978707e8 * 1.3
sun = norm([0.3, -0.9, 0.2])
with open(os.path.join(here, "sun.oem"), "w") as f:
    f.write(header("OEM"))
    f.write("META_START\nOBJECT_NAME = SUN\nOBJECT_ID = SUN\nCENTER_NAME = ITOKAWA\n"
            f"REF_FRAME = EME2000\nTIME_SYSTEM = TDB\nSTART_TIME = {start}\nSTOP_TIME = {stop}\nMETA_STOP\n\n")
    for t in (0.0, (N - 1) * DT):
        f.write(epoch(t) + " " + " ".join(f"{c * au:.6e}" for c in sun) + " 0.0 0.0 0.0\n")

with open(os.path.join(here, "mission.toml"), "w") as f:
    f.write("# CCSDS mission manifest: four KVN files, paths relative to this file.\n"
            "camera_oem = \"camera.oem\"   # OEM: camera position/velocity relative to the target centre\n"
            "camera_aem = \"camera.aem\"   # AEM: camera attitude (body frame = camera frame C, OpenCV axes)\n"
            "target_aem = \"target.aem\"   # AEM: target attitude (body frame = target frame T, z north)\n"
            "sun_oem = \"sun.oem\"         # OEM: Sun position relative to the target centre (direction used)\n")
