#!/usr/bin/env python3
"""Write close-approach test missions of our own making (issue #28's "close missions"): a camera
400-800 m from the centre of a Bennu-size body (`# body: bennu`, semi-axes 282.5 x 267.5 x 254 m),
on a kinematic survey path that crosses the equator several times, so that the legs alternate
hemispheres. Nothing here was tuned to the mapping: the path is a sum of slow sinusoids.

Frames and units as every raffaello mission CSV: N target-centred inertial axes, t [s], r [m],
v [m/s], C_NC and C_NT as Hamilton quaternions (w first), Sun direction s (unit, in N).
- the body's pole is N's z axis, spin period P (`C_NT = Rz(2 pi t / P)`), so the camera's body
  latitude is its N latitude and each equator crossing ends a leg;
- camera: r = R(t) (cos lat cos lon, cos lat sin lon, sin lat), v = dr/dt (analytic);
  boresight z_C = -r/|r|, image up (-y_C) towards the pole;
- Sun fixed along N's x axis; longitude measured from it, so the phase angle is
  acos(cos lat cos lon), within about 40-110 deg.
Usage: close_missions.py OUT_DIR  (writes close_a.csv, close_b.csv)
"""
import math
import os
import sys

DT = 60.0  # s between samples (as the demo)


def quat_of(m):
    """Hamilton quaternion (w, x, y, z) of a rotation matrix (rows of columns)."""
    tr = m[0][0] + m[1][1] + m[2][2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x, y, z = 0.25 * s, (m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s
    elif m[0][0] > m[1][1] and m[0][0] > m[2][2]:
        s = math.sqrt(1.0 + m[0][0] - m[1][1] - m[2][2]) * 2
        w, x, y, z = (m[2][1] - m[1][2]) / s, 0.25 * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s
    elif m[1][1] > m[2][2]:
        s = math.sqrt(1.0 + m[1][1] - m[0][0] - m[2][2]) * 2
        w, x, y, z = (m[0][2] - m[2][0]) / s, (m[0][1] + m[1][0]) / s, 0.25 * s, (m[1][2] + m[2][1]) / s
    else:
        s = math.sqrt(1.0 + m[2][2] - m[0][0] - m[1][1]) * 2
        w, x, y, z = (m[1][0] - m[0][1]) / s, (m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25 * s
    if w < 0:
        w, x, y, z = -w, -x, -y, -z
    return w, x, y, z


def norm(a):
    n = math.sqrt(sum(c * c for c in a))
    return [c / n for c in a]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def write(path, name, hours, spin_h, t_lat_h, lat_amp_deg, r_phase, lon_phase):
    w_r = 2 * math.pi / (9.0 * 3600)
    w_lat = 2 * math.pi / (t_lat_h * 3600)
    w_lon = 2 * math.pi / (11.0 * 3600)
    amp = math.radians(lat_amp_deg)

    def pos(t):
        r = 600.0 + 200.0 * math.sin(w_r * t + r_phase)
        lat = amp * math.sin(w_lat * t + 0.3)
        lon = math.radians(70.0) + math.radians(30.0) * math.sin(w_lon * t + lon_phase)
        return [r * math.cos(lat) * math.cos(lon), r * math.cos(lat) * math.sin(lon), r * math.sin(lat)]

    def vel(t):
        r = 600.0 + 200.0 * math.sin(w_r * t + r_phase)
        dr = 200.0 * w_r * math.cos(w_r * t + r_phase)
        lat = amp * math.sin(w_lat * t + 0.3)
        dlat = amp * w_lat * math.cos(w_lat * t + 0.3)
        lon = math.radians(70.0) + math.radians(30.0) * math.sin(w_lon * t + lon_phase)
        dlon = math.radians(30.0) * w_lon * math.cos(w_lon * t + lon_phase)
        cl, sl, co, so = math.cos(lat), math.sin(lat), math.cos(lon), math.sin(lon)
        return [
            dr * cl * co - r * sl * dlat * co - r * cl * so * dlon,
            dr * cl * so - r * sl * dlat * so + r * cl * co * dlon,
            dr * sl + r * cl * dlat,
        ]

    pole = [0.0, 0.0, 1.0]
    with open(path, "w") as f:
        f.write(f"# raffaello mission: {name}\n# body: bennu\n")
        f.write("# units: t [s], r [m], v [m/s]; qc = C_NC, qt = C_NT (Hamilton, w first); s unit, in N\n")
        f.write("# made by scripts/close_missions.py (kinematic survey 400-800 m from the centre, pole = N z)\n")
        f.write("t,rx,ry,rz,vx,vy,vz,qc_w,qc_x,qc_y,qc_z,qt_w,qt_x,qt_y,qt_z,sx,sy,sz\n")
        n = int(hours * 3600 / DT) + 1
        for k in range(n):
            t = k * DT
            r, v = pos(t), vel(t)
            z = norm([-c for c in r])
            pz = sum(a * b for a, b in zip(pole, z))
            y = norm([-(p - pz * zc) for p, zc in zip(pole, z)])
            x = cross(y, z)
            c_nc = [[x[i], y[i], z[i]] for i in range(3)]
            wt = 2 * math.pi * t / (spin_h * 3600)
            c, s = math.cos(wt), math.sin(wt)
            c_nt = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
            qc, qt = quat_of(c_nc), quat_of(c_nt)
            row = [t, *r, *v, *qc, *qt, 1.0, 0.0, 0.0]
            f.write(",".join(repr(float(a)) if i else str(int(t)) for i, a in enumerate(row)) + "\n")


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "."
    os.makedirs(out, exist_ok=True)
    write(os.path.join(out, "close_a.csv"), "close-a", 16.0, 4.296, 7.0, 35.0, 0.0, 0.0)
    write(os.path.join(out, "close_b.csv"), "close-b", 14.0, -4.296, 6.0, 45.0, 2.0, 1.5)


if __name__ == "__main__":
    main()
