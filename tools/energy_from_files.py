#!/usr/bin/env python3
"""energy_from_files.py - recompute every energy term of a tubepath state from files alone.

    E = E_s + E_b - p V + E_tau + E_cm        (NOTES.md section 1, conventions of src/model/model.h)

  E_s   = sum_edges ks_e/2 (|x_i - x_j| - l0_ij)^2, l0 from the reference VTU's points;
          ks_e = ks * lid_factor on lid-interior edges (both adjacent triangles are lid
          triangles), ks elsewhere (rim edges included).
  E_b   = sum_hinges kb_h (1 - n_a . n_b), a hinge per edge, n the outward unit normals
          (x1 - x0) x (x2 - x0) / |.|; kb_h = kb (body), kb * lid_factor (both triangles
          lid: lid hinge), kb if rim_stiff else 0 (one lid, one body triangle: rim hinge).
  -pV   with V = 1/6 sum_t x0 . (x1 x x2).
  E_tau = ktau sum_{lid triangles} (1 - n_t . n0), n0 = (0, -sin theta, -cos theta) on the
          left lid (lid 1), (0, -sin theta, cos theta) on the right lid (lid 2).
  E_cm  = kcm/2 [(Cx_1 - Cx_2)^2 + (Cy_1 - Cy_2)^2], C the mean of a lid's vertices (rim
          included: every vertex with point "lid" = 1 or 2).

Terms not listed in summary["internal"]["terms"] are reported as 0 and left out of the
total, as tp_model_energy does. theta is in radians. Only the Python standard library is
used. The VTU files must be those written by tubepath (ASCII, %.17g: values are read back
exactly). Exit status: 0 ok, 2 bad input (message on stderr), 3 non-finite result.
"""
import argparse
import json
import math
import sys
import xml.etree.ElementTree as ET

TERMS = ("stretch", "bend", "pressure", "hands", "cm")
PARAMS = ("ks", "kb", "p", "ktau", "kcm", "theta", "lid_factor", "rim_stiff", "terms")


class InputError(Exception):
    pass


def _array(parent, name, path, conv):
    for da in parent.findall("DataArray"):
        if name is None or da.get("Name") == name:
            try:
                return [conv(s) for s in (da.text or "").split()]
            except ValueError as e:
                raise InputError(f"{path}: array '{name}': {e}")
    raise InputError(f"{path}: no DataArray '{name}' in <{parent.tag}>")


def read_vtu(path):
    """Points (list of 3-tuples), triangles, cell lid and point lid of a tubepath VTU."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as e:
        raise InputError(f"{path}: {e}")
    piece = root.find("UnstructuredGrid/Piece")
    if piece is None:
        raise InputError(f"{path}: no UnstructuredGrid/Piece")
    nv, nt = int(piece.get("NumberOfPoints", "-1")), int(piece.get("NumberOfCells", "-1"))
    sect = {tag: piece.find(tag) for tag in ("Points", "Cells", "PointData", "CellData")}
    for tag, el in sect.items():
        if el is None:
            raise InputError(f"{path}: no <{tag}>")
    xs = _array(sect["Points"], None, path, float)
    conn = _array(sect["Cells"], "connectivity", path, int)
    tlid = _array(sect["CellData"], "lid", path, int)
    vlid = _array(sect["PointData"], "lid", path, int)
    if len(xs) != 3 * nv or len(conn) != 3 * nt or len(tlid) != nt or len(vlid) != nv:
        raise InputError(f"{path}: array sizes do not match {nv} points and {nt} cells")
    if not all(math.isfinite(v) for v in xs):
        raise InputError(f"{path}: non-finite coordinate")
    if any(i < 0 or i >= nv for i in conn):
        raise InputError(f"{path}: connectivity index out of range")
    pts = [tuple(xs[3 * i:3 * i + 3]) for i in range(nv)]
    tri = [tuple(conn[3 * t:3 * t + 3]) for t in range(nt)]
    return pts, tri, tlid, vlid


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def unit_normal(x, t):
    n = cross(sub(x[t[1]], x[t[0]]), sub(x[t[2]], x[t[0]]))
    s = math.sqrt(dot(n, n))
    if not s > 0:
        raise InputError(f"degenerate triangle {t}")
    return (n[0] / s, n[1] / s, n[2] / s)


def edge_triangles(tri):
    """{(i, j), i < j: [triangles]}; a closed manifold has exactly two per edge."""
    et = {}
    for t, (a, b, c) in enumerate(tri):
        for i, j in ((a, b), (b, c), (c, a)):
            et.setdefault((min(i, j), max(i, j)), []).append(t)
    for e, ts in et.items():
        if len(ts) != 2:
            raise InputError(f"edge {e} has {len(ts)} triangles: the surface is not closed")
    return et


def energy(ref, state, par):
    x0, tri, tlid, vlid = ref
    x, tri_s = state[0], state[1]
    if len(x) != len(x0) or tri_s != tri:
        raise InputError("state and reference VTU have different meshes")
    active = set(par["terms"])
    lf, ks, kb = par["lid_factor"], par["ks"], par["kb"]
    out = dict.fromkeys(TERMS, 0.0)
    et = edge_triangles(tri)
    normals = [unit_normal(x, t) for t in tri] if active & {"bend", "hands"} else None

    if "stretch" in active:
        terms = []
        for (i, j), (ta, tb) in et.items():
            k = ks * lf if (tlid[ta] and tlid[tb]) else ks
            d = math.sqrt(dot(sub(x[i], x[j]), sub(x[i], x[j])))
            d0 = math.sqrt(dot(sub(x0[i], x0[j]), sub(x0[i], x0[j])))
            terms.append(0.5 * k * (d - d0) ** 2)
        out["stretch"] = math.fsum(terms)
    if "bend" in active:
        terms = []
        for ta, tb in et.values():
            nlid = (tlid[ta] != 0) + (tlid[tb] != 0)
            k = kb * lf if nlid == 2 else (kb if (nlid == 0 or par["rim_stiff"]) else 0.0)
            terms.append(k * (1.0 - dot(normals[ta], normals[tb])))
        out["bend"] = math.fsum(terms)
    if "pressure" in active:
        vol = math.fsum(dot(x[a], cross(x[b], x[c])) for a, b, c in tri) / 6.0
        out["pressure"] = -par["p"] * vol
    if "hands" in active:
        s, c = math.sin(par["theta"]), math.cos(par["theta"])
        target = {1: (0.0, -s, -c), 2: (0.0, -s, c)}
        out["hands"] = par["ktau"] * math.fsum(
            1.0 - dot(normals[t], target[tlid[t]]) for t in range(len(tri)) if tlid[t])
    if "cm" in active:
        cen = []
        for lid in (1, 2):
            vs = [x[v] for v in range(len(x)) if vlid[v] == lid]
            if not vs:
                raise InputError(f"lid {lid} has no vertices")
            cen.append([math.fsum(p[k] for p in vs) / len(vs) for k in range(3)])
        dx, dy = cen[0][0] - cen[1][0], cen[0][1] - cen[1][1]
        out["cm"] = 0.5 * par["kcm"] * (dx * dx + dy * dy)
    out["total"] = math.fsum(out[t] for t in TERMS)
    return out


def read_params(path):
    try:
        with open(path) as f:
            summary = json.load(f)
    except (OSError, ValueError) as e:
        raise InputError(f"{path}: {e}")
    par = summary.get("internal") if isinstance(summary, dict) else None
    if not isinstance(par, dict):
        raise InputError(f"{path}: no \"internal\" object")
    missing = [k for k in PARAMS if k not in par]
    if missing:
        raise InputError(f"{path}: \"internal\" lacks {', '.join(missing)}")
    bad = [t for t in par["terms"] if t not in TERMS]
    if bad:
        raise InputError(f"{path}: unknown terms {bad}; known: {list(TERMS)}")
    for k in PARAMS[:-1]:
        v = par[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InputError(f"{path}: \"internal\".{k} is not a finite number")
    return par


def main(argv=None):
    ap = argparse.ArgumentParser(
        description="Recompute the energy terms of a tubepath state from its files and print "
                    "them as JSON: {\"stretch\", \"bend\", \"pressure\" (= -pV), \"hands\", \"cm\", "
                    "\"total\"}.",
        epilog="summary.json must hold \"internal\": {ks, kb, p, ktau, kcm, theta (radians), "
               "lid_factor, rim_stiff, terms: [stretch, bend, pressure, hands, cm]} in internal "
               "units. Inactive terms print as 0. Exit: 0 ok, 2 bad input, 3 non-finite result.")
    ap.add_argument("reference", help="reference (undeformed) mesh VTU: rest lengths, lid flags")
    ap.add_argument("state", help="state VTU written by tubepath on the same mesh")
    ap.add_argument("summary", help="the run's summary.json")
    ap.add_argument("--indent", type=int, default=None, help="pretty-print the JSON")
    a = ap.parse_args(argv)
    try:
        out = energy(read_vtu(a.reference), read_vtu(a.state), read_params(a.summary))
    except InputError as e:
        print(f"energy_from_files: {e}", file=sys.stderr)
        return 2
    if not all(math.isfinite(v) for v in out.values()):
        print(f"energy_from_files: non-finite energy {out}", file=sys.stderr)
        return 3
    print(json.dumps(out, indent=a.indent))
    return 0


if __name__ == "__main__":
    sys.exit(main())
