#!/usr/bin/env python3
"""Write NDM/XML (CCSDS 505.0-B) twins of valid KVN conformance files into xml/.

The element names are the KVN keywords; OEM states are <stateVector>s, covariances
<covarianceMatrix>es of the 21 lower-triangle elements, AEM records <attitudeState>s holding the
element of their attitude type. The two annex examples of the NDM/XML standard (G2, spin; G3,
Euler angles with rates) are kept beside them by hand (xml/aem_annex_g2_spin.xml,
xml/aem_annex_g3_euler_rate.xml). Run from this folder: python3 make_xml.py
"""
from xml.sax.saxutils import escape

TWINS = ["oem/v1_annex.oem", "oem/v2_accel_cov.oem", "aem/v1_quaternion_annex.aem",
         "aem/v1_quaternion_first_b2a.aem", "aem/v2_quaternion.aem", "aem/v1_euler.aem",
         "aem/v2_spin_nutation.aem", "aem/v2_spin_nutation_mom.aem"]
STATE = ["X", "Y", "Z", "X_DOT", "Y_DOT", "Z_DOT", "X_DDOT", "Y_DDOT", "Z_DDOT"]
COV = ["X", "Y", "Z", "X_DOT", "Y_DOT", "Z_DOT"]
SPIN = ["SPIN_ALPHA", "SPIN_DELTA", "SPIN_ANGLE", "SPIN_ANGLE_VEL"]
EXTRA = {"SPIN/NUTATION": ["NUTATION", "NUTATION_PER", "NUTATION_PHASE"],
         "SPIN/NUTATION_MOM": ["MOMENTUM_ALPHA", "MOMENTUM_DELTA", "NUTATION_VEL"], "SPIN": []}
ELEMENT = {"SPIN": "spin", "SPIN/NUTATION": "spinNutation", "SPIN/NUTATION_MOM": "spinNutationMom"}


def convert(path):
    kind = path.split(".")[-1]
    lines = open(path).read().split("\n")
    out = ['<?xml version="1.0" encoding="UTF-8"?>']
    version = lines[0].split("=")[1].strip()
    out.append(f'<{kind} id="CCSDS_{kind.upper()}_VERS" version="{version}">')
    out.append("  <header>")
    i = 1
    meta = {}
    state = "header"
    cov_rows = []
    for raw in lines[1:]:
        t = raw.strip()
        if not t:
            continue
        if t.startswith("COMMENT"):
            tag = "    " if state in ("header",) else "      "
            out.append(f"{tag}<COMMENT>{escape(t[7:].strip())}</COMMENT>")
            continue
        if t == "META_START":
            if state == "header":
                out += ["  </header>", "  <body>"]
            elif state in ("data", "after"):
                out += ["      </data>", "    </segment>"]
            out += ["    <segment>", "      <metadata>"]
            state, meta = "meta", {}
            continue
        if t == "META_STOP":
            out += ["      </metadata>", "      <data>"]
            state = "data"
            continue
        if t in ("DATA_START", "DATA_STOP", "COVARIANCE_START", "COVARIANCE_STOP"):
            if t == "COVARIANCE_STOP" and cov_rows:
                out += cov_close(cov_rows)
                cov_rows = []
            state = "cov" if t == "COVARIANCE_START" else state
            continue
        if "=" in t and state in ("header", "meta"):
            k, v = [x.strip() for x in t.split("=", 1)]
            meta[k] = v
            ind = "    " if state == "header" else "        "
            out.append(f"{ind}<{k}>{escape(v)}</{k}>")
            continue
        if state == "cov":
            if "=" in t:
                k, v = [x.strip() for x in t.split("=", 1)]
                if k == "EPOCH":
                    if cov_rows:
                        out += cov_close(cov_rows)
                    cov_rows = [("EPOCH", v)]
                else:
                    cov_rows.append((k, v))
            else:
                cov_rows.append(("ROW", t.split()))
            continue
        f = t.split()
        if kind == "oem":
            out.append("        <stateVector>")
            out.append(f"          <EPOCH>{f[0]}</EPOCH>")
            for n, v in zip(STATE, f[1:]):
                out.append(f"          <{n}>{v}</{n}>")
            out.append("        </stateVector>")
        else:
            ty = meta["ATTITUDE_TYPE"]
            out.append("        <attitudeState>")
            if ty == "QUATERNION":
                q = f[1:5]
                if meta.get("QUATERNION_TYPE") == "FIRST":
                    q = q[1:] + q[:1]
                out += ["          <quaternionState>", f"            <EPOCH>{f[0]}</EPOCH>", "            <quaternion>"]
                out += [f"              <{n}>{v}</{n}>" for n, v in zip(["Q1", "Q2", "Q3", "QC"], q)]
                out += ["            </quaternion>", "          </quaternionState>"]
            elif ty == "EULER_ANGLE":
                axes = {"1": "X", "2": "Y", "3": "Z"}
                seq = meta["EULER_ROT_SEQ"]
                out += ["          <eulerAngle>", f"            <EPOCH>{f[0]}</EPOCH>", "            <rotationAngles>"]
                for k in range(3):
                    a = axes.get(seq[k], seq[k])
                    out.append(f'              <rotation{k + 1} angle="{a}_ANGLE" units="deg">{f[1 + k]}</rotation{k + 1}>')
                out += ["            </rotationAngles>", "          </eulerAngle>"]
            else:
                names = SPIN + EXTRA[ty]
                out += [f"          <{ELEMENT[ty]}>", f"            <EPOCH>{f[0]}</EPOCH>"]
                out += [f"            <{n}>{v}</{n}>" for n, v in zip(names, f[1:])]
                out.append(f"          </{ELEMENT[ty]}>")
            out.append("        </attitudeState>")
    out += ["      </data>", "    </segment>", "  </body>", f"</{kind}>", ""]
    return "\n".join(out)


def cov_close(rows):
    out = ["        <covarianceMatrix>"]
    r = 0
    for k, v in rows:
        if k == "ROW":
            for j, x in enumerate(v):
                n = f"C{COV[r]}_{COV[j]}"
                out.append(f"          <{n}>{x}</{n}>")
            r += 1
        else:
            out.append(f"          <{k}>{v}</{k}>")
    out.append("        </covarianceMatrix>")
    return out


def main():
    for p in TWINS:
        kind, name = p.split("/")
        with open(f"xml/{kind}_{name.split('.')[0]}.xml", "w") as fh:
            fh.write(convert(p))


main()
