#!/usr/bin/env python3
"""Write four test missions of our own making (issue #37): nothing here was tuned to the mapping,
the robots or the facility; every path is a simple kinematic law chosen before any run.

- far_bennu.csv: a far survey of Bennu (`# body: bennu`), 2-5 km from the centre, 30 h:
  r = 3500 - 1500 cos(2 pi t / 30 h), latitude 40 deg sin(2 pi t / 20 h + 0.4) (equator
  crossings at 8.7, 18.7 and 28.7 h), longitude 75 + 25 sin(2 pi t / 26 h) deg.
- close_bennu_pass.csv: three straight fly-over passes of Bennu at constant speed 0.05 m/s, each
  a chord of the 800 m sphere whose closest approach is 420 m, alternately north-to-south and
  south-to-north, each starting where the last ended (the turn at 800 m is an impulsive
  manoeuvre: a velocity jump the leg splitter cuts at), 22.7 h.
- didymos_flyby.csv: a slow fly-by of a Didymos-sized body (`# body: didymos 425.5 424.5 310`,
  the semi-axes of Didymos' 851 x 849 x 620 m extents, Daly et al. 2023) at 0.15 m/s, closest
  approach 1000 m, from and back to 3000 m: out along one chord, a turn, back along another
  (two equator crossings), 21 h; the body spins with Didymos' 2.26 h period.
- itokawa_hover.csv: a hover over Itokawa (`# body: itokawa`) with a slow descent from 2500 m to
  1000 m from the centre over 30 h (r = 1750 + 750 cos(pi t / 30 h)), the hover point drifting
  in latitude 30 deg cos(2 pi t / 16 h) (crossings at 4, 12, 20, 28 h) and in longitude
  60 + 10 sin(2 pi t / 30 h) deg; Itokawa's 12.13 h spin.

Frames and units as every raffaello mission CSV (scripts/close_missions.py, whose helpers this
reuses): N target-centred inertial axes, t [s] every 60 s, r [m], v [m/s] (the analytic
derivative of r), C_NC and C_NT as Hamilton quaternions (w first), Sun direction s (unit, in N).
The body's pole is N's z axis (C_NT = Rz(2 pi t / P)), so the camera's body latitude is its N
latitude and every equator crossing ends a leg; the camera's boresight z_C = -r/|r| and image
up (-y_C) towards the pole; the Sun is fixed along N's x axis and every path stays at
longitudes 50-151 deg from it, so the phase angle acos(cos lat cos lon) stays within 50-145 deg
(above the facility's 20 deg no-shadow margin). Ranges, latitudes and speeds as written:
far_bennu 2000-5000 m, +-40 deg, 0.07-0.29 m/s; close_bennu_pass 420-800 m, +-58 deg,
0.05 m/s; didymos_flyby 1000-3000 m, -78..63 deg, 0.15 m/s; itokawa_hover 1000-2500 m,
+-30 deg, 0.01-0.14 m/s.
Deterministic: the same files on every run (no randomness, repr of every float).

Usage: missions.py OUT_DIR  (writes the four CSV files)
"""
import math
import os
import sys

sys.dont_write_bytecode = True  # no scripts/__pycache__ from the import below
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from close_missions import cross, norm, quat_of  # noqa: E402

DT = 60.0  # s between samples (as the demo)
H = 3600.0


def sph(r, lat, lon):
    return [r * math.cos(lat) * math.cos(lon), r * math.cos(lat) * math.sin(lon), r * math.sin(lat)]


def sph_vel(r, lat, lon, dr, dlat, dlon):
    cl, sl, co, so = math.cos(lat), math.sin(lat), math.cos(lon), math.sin(lon)
    return [
        dr * cl * co - r * sl * dlat * co - r * cl * so * dlon,
        dr * cl * so - r * sl * dlat * so + r * cl * co * dlon,
        dr * sl + r * cl * dlat,
    ]


def write(path, name, body, note, duration, spin_h, state):
    """Write the mission: `state(t)` gives (r, v) in N; the body spins about N's z with period
    spin_h hours; the camera points at the centre with image up towards the pole."""
    pole = [0.0, 0.0, 1.0]
    n = int(round(duration / DT)) + 1
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write(f"# raffaello mission: {name}\n# body: {body}\n")
        f.write("# units: t [s], r [m], v [m/s]; qc = C_NC, qt = C_NT (Hamilton, w first); s unit, in N\n")
        f.write(f"# made by scripts/missions.py: {note}\n")
        f.write("t,rx,ry,rz,vx,vy,vz,qc_w,qc_x,qc_y,qc_z,qt_w,qt_x,qt_y,qt_z,sx,sy,sz\n")
        for k in range(n):
            t = k * DT
            r, v = state(t)
            z = norm([-c for c in r])
            pz = sum(a * b for a, b in zip(pole, z))
            y = norm([-(p - pz * zc) for p, zc in zip(pole, z)])
            x = cross(y, z)
            c_nc = [[x[i], y[i], z[i]] for i in range(3)]
            wt = 2 * math.pi * t / (spin_h * H)
            c, s = math.cos(wt), math.sin(wt)
            c_nt = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
            qc, qt = quat_of(c_nc), quat_of(c_nt)
            row = [t, *r, *v, *qc, *qt, 1.0, 0.0, 0.0]
            f.write(",".join(repr(float(a)) if i else str(int(t)) for i, a in enumerate(row)) + "\n")
    os.replace(tmp, path)


def far_bennu(t):
    w_r, w_lat, w_lon = 2 * math.pi / (30 * H), 2 * math.pi / (20 * H), 2 * math.pi / (26 * H)
    amp_lat, amp_lon = math.radians(40.0), math.radians(25.0)
    r, dr = 3500.0 - 1500.0 * math.cos(w_r * t), 1500.0 * w_r * math.sin(w_r * t)
    lat, dlat = amp_lat * math.sin(w_lat * t + 0.4), amp_lat * w_lat * math.cos(w_lat * t + 0.4)
    lon = math.radians(75.0) + amp_lon * math.sin(w_lon * t)
    dlon = amp_lon * w_lon * math.cos(w_lon * t)
    return sph(r, lat, lon), sph_vel(r, lat, lon, dr, dlat, dlon)


def itokawa_hover(t):
    d = 30 * H
    w_lat, w_lon = 2 * math.pi / (16 * H), 2 * math.pi / d
    amp_lat, amp_lon = math.radians(30.0), math.radians(10.0)
    r, dr = 1750.0 + 750.0 * math.cos(math.pi * t / d), -750.0 * (math.pi / d) * math.sin(math.pi * t / d)
    lat, dlat = amp_lat * math.cos(w_lat * t), -amp_lat * w_lat * math.sin(w_lat * t)
    lon = math.radians(60.0) + amp_lon * math.sin(w_lon * t)
    dlon = amp_lon * w_lon * math.cos(w_lon * t)
    return sph(r, lat, lon), sph_vel(r, lat, lon, dr, dlat, dlon)


def chords(radius, closest, speed, start_lat_deg, start_lon_deg, tilts_deg):
    """Consecutive straight passes, each a chord of the sphere of `radius` whose midpoint is
    `closest` from the centre, the first from (start_lat, start_lon); pass i leaves its start
    towards the pole it is not over (south from the north, north from the south), its direction
    on the sphere turned east by tilts_deg[i]. Returns the state function and the duration."""
    alpha = 2.0 * math.acos(closest / radius)  # arc between a chord's ends
    passes = []
    s = sph(radius, math.radians(start_lat_deg), math.radians(start_lon_deg))
    t0 = 0.0
    for tilt in tilts_deg:
        u = norm(s)
        east = norm(cross([0.0, 0.0, 1.0], u))
        north = cross(u, east)
        toward = [-c for c in north] if u[2] >= 0 else north
        g = math.radians(tilt)
        tang = [math.cos(g) * a + math.sin(g) * b for a, b in zip(toward, east)]
        e = [radius * (math.cos(alpha) * a + math.sin(alpha) * b) for a, b in zip(u, tang)]
        length = math.dist(s, e)
        d = [(b - a) / length for a, b in zip(s, e)]
        dur = length / speed
        passes.append((t0, dur, s, d))
        t0 += dur
        s = e

    def state(t):
        for i, (ta, dur, p0, d) in enumerate(passes):
            # the sample at a turn carries the next pass's velocity (the manoeuvre's)
            if t < ta + dur or i == len(passes) - 1:
                tau = min(t - ta, dur)
                return [a + speed * tau * b for a, b in zip(p0, d)], [speed * b for b in d]
        raise AssertionError

    return state, t0


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "."
    os.makedirs(out, exist_ok=True)
    write(os.path.join(out, "far_bennu.csv"), "far-bennu", "bennu",
          "far survey 2-5 km, latitude +-40 deg, 30 h", 30 * H, 4.296, far_bennu)
    st, dur = chords(800.0, 420.0, 0.05, 58.0, 70.0, [10.0, 10.0, 10.0])
    write(os.path.join(out, "close_bennu_pass.csv"), "close-bennu-pass", "bennu",
          "three straight passes 800 -> 420 -> 800 m at 0.05 m/s", math.floor(dur / DT) * DT, 4.296, st)
    st, dur = chords(3000.0, 1000.0, 0.15, 60.0, 80.0, [15.0, 15.0])
    write(os.path.join(out, "didymos_flyby.csv"), "didymos-flyby", "didymos 425.5 424.5 310",
          "fly-by and return, 3000 -> 1000 -> 3000 m at 0.15 m/s", math.floor(dur / DT) * DT, 2.26, st)
    write(os.path.join(out, "itokawa_hover.csv"), "itokawa-hover", "itokawa",
          "hover descending 2500 -> 1000 m over 30 h, latitude +-30 deg", 30 * H, 12.13, itokawa_hover)


if __name__ == "__main__":
    main()
