#!/usr/bin/python3
"""plot.py - pictures of tubepath run directories.

    tools/plot.py RUN_DIR [RUN_DIR...] [--out DIR] [--ry-rows I,J,...] [--quiet]

Writes into each run directory the PNGs its data allow (a plot whose input file or columns
are absent is skipped, with a note):
  torque.png    M_hat against K_hat (medial axis and lids), branches coloured, events marked,
                with tension-field theory (TFT) and Qiu's ovalization model overlaid;
  wrinkles.png  A, lambda and (when branch.csv has theta_w_deg) the wrinkle extent theta_w,
                measured and TFT's, against K_hat, and A^2/lambda^2 against K_hat - K_hat_w
                with the inextensibility prediction (only when an onset is known);
  eigen.png     the smallest Hessian eigenvalues against the lid target angle theta;
  nz.png        innermost axial resultant N_z against K_hat (only if branch.csv has N_z);
  pressure.png  the straight tube's strains against p_hat with linear elasticity;
  modes_NN.png  for each modes/event_NN.vtu, unrolled (z, angle) maps of the critical mode;
  ry.png        R_y(s) - <R_y> from profiles/row_NNNN.csv for up to 6 rows of branch.csv
                (--ry-rows; default: the row nearest each event on its branch, the first row
                of each switched branch, the last row), offset, and their power spectra
                (profiles/spectrum_NNNN.csv) against wavelength with Seide-Weingarten's;
  curvature_NAME.png  for each state VTU with gaussian_curvature (states/NAME.vtu,
                state_final.vtu), the compressed side (within 90 deg of the innermost line)
                unrolled over (z0, angle), coloured by K_G R^2.
With several RUN_DIRs it also writes onset.png (K_hat_w and M_hat_w against p_hat, one
point per run) into --out, by default the first run directory's parent.

Maths (dimensionless: p = p_hat = p R/(E t), K = K_hat = K R medial-axis curvature,
k = kappa_hat = K/(1 - K) innermost-line curvature, M = M/(E t R^2), a = alpha):
  TFT torque: M = pi K for K <= p/2; beyond, theta0 in (0, pi) solves
      2 K (sin theta0 - theta0 cos theta0) = pi p,   M = (theta0 - sin(2 theta0)/2) K,
  whose left side increases monotonically in theta0 (derivative 2 K theta0 sin theta0 > 0),
  so bisection is exact to rounding; wrinkle extent theta_w = pi - theta0.
  TFT onset: K_w = p/2, M_w = pi p/2 (with N_c kept: K_w = p/2 + 2 a).
  Qiu: M = pi [k - k^3 / (8 (a^2 + p/3))]; onset k_w = smallest positive root of
      8 (a^2 + p/3)(p/2 + 2 a - k) + (2k/3 - 4 a) k^2 = 0,
  i.e. of (2/3) k^3 - 4 a k^2 - 8 c k + 8 c (p/2 + 2 a), c = a^2 + p/3 (p = 0: k_w/a = 1.320).
  Wrinkles: A^2/lambda^2 = 2 sin(theta_w)/(pi^2 theta_w) (K - K_w), theta_w TFT's at K
  (limit 2/pi^2 as theta_w -> 0), K_w the measured onset (results.K_hat_w_medial).
  Straight tube, linear elasticity: eps_thth = (1 - nu/2) p, eps_zz = (1/2 - nu) p
  (5/6 and 1/6 for nu = 1/3).
  Theory basis (results.theory: basis, Y_eff_over_Y = f, p_hat_used, alpha_used): the theory
  curves are drawn at the run's p_hat_used and alpha_used, torques and N_z times f, as
  branch.csv's theory columns are (f = 1 and p_hat_used = p_hat for analysis.p_hat_basis = E).
  Wrinkle extent: theta_w_deg from branch.csv (measured; 0 before the first instability is
  located: not drawn) against TFT's pi - theta0 at the axis' K_hat (branch.csv's
  theta_w_tft_deg, at K_hat_lids, when the summary gives no p_hat).
  R_y profiles: drawn over the rings the spectrum analyses (10% of the arc length cut at
  each end, tp_geom_wrinkle_range), minus their mean; spectra only at wavelengths up to that
  length (longer ones are the zero padding's interpolation). lambda_sw (results.theory, per
  R) is drawn times the pressurized radius, in R0 like lambda and s (not drawn without one).
  Curvature maps: K_G R^2 with R the pressurized radius (R0, labelled, if absent), the colour scale
  symmetric about 0 and clipped at the 99th percentile of |K_G| R^2 over the compressed
  side away from the lids (the same 10% end cut: the lid junction's rings fold sharply).
  Mode maps: the radial component of the mode at each body vertex, mode . e_r with e_r the
  unit vector from its hoop's centroid (deformed state) to the vertex, over the reference
  axial position z0 and the generated angle measured from the innermost line (phi0 = -90
  deg, the compressed side y < 0 of mesh.h).

Failure modes: a missing run directory or summary.json, or a file that is unreadable,
malformed (CSV rows of the wrong length, non-numeric or non-finite values, a JSON or XML
syntax error, arrays of the wrong size) is reported on stderr naming the file, and the exit
status is 2; the other run directories are still plotted. Exit status 1 for an unexpected
failure while drawing (TUBEPATH_DEBUG=1 shows the traceback). PNGs are written to
NAME.tmp and renamed, so no reader sees half a picture. Uses /usr/bin/python3 with
matplotlib (Agg backend) and numpy only.
"""
import argparse
import glob
import json
import math
import os
import re
import sys
import xml.etree.ElementTree as ET

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.tri as mtri  # noqa: E402
import numpy as np  # noqa: E402


class InputError(Exception):
    """A missing or corrupt input file; the message names the file."""


# ---- theory ---------------------------------------------------------------------------

def tft_theta0(K, p):
    """TFT's unwrinkled half-angle theta0 at medial curvature K (pi before wrinkling)."""
    if not (K > 0) or K <= p / 2:
        return math.pi
    target = math.pi * p / (2 * K)          # in (0, pi): sin t - t cos t runs over (0, pi)
    lo, hi = 0.0, math.pi
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        if math.sin(mid) - mid * math.cos(mid) < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def tft_M(K, p):
    t0 = tft_theta0(K, p)
    return math.pi * K if t0 >= math.pi else (t0 - math.sin(2 * t0) / 2) * K


def qiu_M(K, p, a):
    c = a * a + p / 3
    if c <= 0 or K >= 1:
        return float("nan")
    k = K / (1 - K)
    return math.pi * (k - k ** 3 / (8 * c))


def qiu_kappa_w(p, a):
    """Smallest positive real root of Qiu's onset cubic, or None."""
    c = a * a + p / 3
    if c <= 0:
        return None
    roots = np.roots([2.0 / 3.0, -4 * a, -8 * c, 8 * c * (p / 2 + 2 * a)])
    pos = [r.real for r in roots if abs(r.imag) <= 1e-10 * max(1.0, abs(r)) and r.real > 0]
    return min(pos) if pos else None


def amp_lambda_sq(K, Kw, p):
    if K <= Kw:
        return 0.0
    tw = math.pi - tft_theta0(K, p)
    f = 2 / math.pi ** 2 if tw < 1e-8 else 2 * math.sin(tw) / (math.pi ** 2 * tw)
    return f * (K - Kw)


# ---- readers ----------------------------------------------------------------------------

def load_json(path, what):
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except FileNotFoundError:
        raise InputError(f"{path}: missing ({what})")
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot read: {e}")
    except json.JSONDecodeError as e:
        raise InputError(f"{path}: corrupt JSON at line {e.lineno} column {e.colno}: {e.msg}")


def load_summary(run):
    path = os.path.join(run, "summary.json")
    if not os.path.exists(path) and os.path.exists(os.path.join(run, "RUNNING")):
        raise InputError(f"{path}: missing (the run is still going: {run}/RUNNING exists)")
    s = load_json(path, "every run directory has one")
    if not isinstance(s, dict):
        raise InputError(f"{path}: corrupt: the top level is not an object")
    for key in ("results", "units", "pressure_ramp", "keys"):
        if key in s and not isinstance(s[key], dict):
            raise InputError(f"{path}: corrupt: \"{key}\" is not an object")
    return s


def load_events(path):
    if not os.path.exists(path):
        return []
    ev = load_json(path, "events")
    if not isinstance(ev, list) or not all(isinstance(e, dict) for e in ev):
        raise InputError(f"{path}: corrupt: expected a list of event objects")
    for i, e in enumerate(ev):
        for k in ("theta_deg", "K_hat_lids", "K_hat_medial", "K_hat_medial_fit", "M_hat"):
            v = e.get(k)
            if v is not None and (not isinstance(v, (int, float)) or isinstance(v, bool)
                                  or not math.isfinite(v)):
                raise InputError(f"{path}: corrupt: event {i + 1}: \"{k}\" is not a finite number")
    return ev


def load_csv(path, label_cols=("branch",)):
    """Columns by name: floats as numpy arrays, label columns as lists of strings."""
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.read().splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot read: {e}")
    lines = [ln for ln in lines if ln.strip()]
    if not lines:
        raise InputError(f"{path}: corrupt: empty file (no header)")
    names = [n.strip() for n in lines[0].split(",")]
    if any(not n for n in names) or len(set(names)) != len(names):
        raise InputError(f"{path}: corrupt header: empty or repeated column names")
    cols = {n: [] for n in names}
    for ln, row in enumerate(lines[1:], start=2):
        fields = row.split(",")
        if len(fields) != len(names):
            raise InputError(f"{path}: corrupt: line {ln} has {len(fields)} fields, "
                             f"the header has {len(names)}")
        for n, v in zip(names, fields):
            v = v.strip()
            if n in label_cols:
                cols[n].append(v)
                continue
            try:
                x = float(v)
            except ValueError:
                raise InputError(f"{path}: corrupt: line {ln}, column {n}: '{v}' is not a number")
            if not math.isfinite(x):
                raise InputError(f"{path}: corrupt: line {ln}, column {n}: non-finite value '{v}'")
            cols[n].append(x)
    return {n: (c if n in label_cols else np.asarray(c, dtype=float)) for n, c in cols.items()}


def _numbers(da, path, name, count, dtype=float):
    try:
        v = np.array((da.text or "").split(), dtype=dtype)
    except ValueError:
        raise InputError(f"{path}: corrupt: array '{name}' holds a value that is not a number")
    if count is not None and v.size != count:
        raise InputError(f"{path}: corrupt: array '{name}' has {v.size} values, expected {count}")
    if dtype is float and not np.all(np.isfinite(v)):
        raise InputError(f"{path}: corrupt: array '{name}' holds a non-finite value")
    return v


def load_vtu(path):
    """Points (n x 3), triangles, and the PointData arrays of an ASCII VTU file."""
    try:
        root = ET.parse(path).getroot()
    except FileNotFoundError:
        raise InputError(f"{path}: missing")
    except (OSError, ET.ParseError) as e:
        raise InputError(f"{path}: corrupt XML: {e}")
    piece = root.find("UnstructuredGrid/Piece")
    if piece is None:
        raise InputError(f"{path}: corrupt: no UnstructuredGrid/Piece")
    try:
        n = int(piece.get("NumberOfPoints"))
        nc = int(piece.get("NumberOfCells"))
    except (TypeError, ValueError):
        raise InputError(f"{path}: corrupt: bad NumberOfPoints/NumberOfCells")
    pts = piece.find("Points/DataArray")
    if pts is None:
        raise InputError(f"{path}: corrupt: no Points")
    out = {"points": _numbers(pts, path, "Points", 3 * n).reshape(n, 3), "point_data": {}}
    conn = piece.find("Cells/DataArray[@Name='connectivity']")
    if conn is not None:
        c = _numbers(conn, path, "connectivity", 3 * nc, dtype=np.int64)
        if c.size and (c.min() < 0 or c.max() >= n):
            raise InputError(f"{path}: corrupt: connectivity index out of range")
        out["triangles"] = c.reshape(nc, 3)
    for da in piece.findall("PointData/DataArray"):
        name = da.get("Name", "")
        try:
            ncomp = int(da.get("NumberOfComponents", "1"))
        except ValueError:
            raise InputError(f"{path}: corrupt: array '{name}' has a bad NumberOfComponents")
        v = _numbers(da, path, name, ncomp * n)
        out["point_data"][name] = v.reshape(n, ncomp) if ncomp > 1 else v
    return out


# ---- helpers ----------------------------------------------------------------------------

def get(d, *keys, default=None):
    for k in keys:
        if not isinstance(d, dict) or k not in d:
            return default
        d = d[k]
    return d


def num(v):
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) \
        and math.isfinite(v) else None


def radius_R0(s):
    """The pressurized radius in R0, from whichever block of the summary has it, or None."""
    return num(get(s, "results", "R_pressurized")) or num(get(s, "pressure_ramp", "R")) \
        or num(get(s, "results", "R"))


def lambda_sw_R0(s, a=None):
    """Seide-Weingarten's wavelength 2 pi sqrt(alpha) R in R0 (branch.csv's unit), or None.
    results.theory.lambda_sw is per R; without it, alpha a gives it. Without a radius there is
    no value: R0 in its place would be off by the pressurized strain."""
    lsw = num(get(s, "results", "theory", "lambda_sw"))
    if lsw is None and a is not None and a > 0:
        lsw = 2 * math.pi * math.sqrt(a)
    R = radius_R0(s)
    return None if lsw is None or not R else lsw * R


def run_params(s):
    """p_hat, alpha, nu and the case name from a summary (older layouts tolerated)."""
    p = num(get(s, "results", "p_hat"))
    if p is None:
        p = num(get(s, "pressure_ramp", "p_hat"))
    a = num(get(s, "results", "theory", "alpha"))
    if a is None:                         # alpha ~ t/R: rescale R0's value to the pressurized R
        a0 = num(get(s, "units", "internal", "alpha"))
        R = radius_R0(s)
        a = None if a0 is None else (a0 / R if R else a0)
    nu = num(get(s, "units", "internal", "nu"))
    return p, a, (1.0 / 3.0 if nu is None else nu), str(s.get("case", "run"))


def theory_basis(s, p, a):
    """(p_hat, alpha, f) the run's theory columns were evaluated with: f = Y_eff/Y converts
    their torques and resultants back to units of E t."""
    th = get(s, "results", "theory", default={}) or {}
    pu, au, f = num(th.get("p_hat_used")), num(th.get("alpha_used")), num(th.get("Y_eff_over_Y"))
    return (p if pu is None else pu), (a if au is None else au), (1.0 if not f else f)


def save(fig, path, written):
    tmp = path + ".tmp"
    fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    os.replace(tmp, path)
    written.append(path)


def branch_groups(br):
    """(label, row indices) in order of appearance."""
    labels = br.get("branch") or ["fundamental"] * len(next(iter(br.values())))
    order = []
    for lab in labels:
        if lab not in order:
            order.append(lab)
    return [(lab, np.array([i for i, x in enumerate(labels) if x == lab], dtype=int))
            for lab in order]


def colour(i):
    return plt.get_cmap("tab10")(i % 10)


def fmt(v, spec=".4g"):
    return "?" if v is None else format(v, spec)


# ---- per-run plots ----------------------------------------------------------------------

# The curvature the per-run plots use, best first: the medial axis's turning-rate fit over
# the central half (K_hat_medial_fit: the wrinkles' ripple cancels in it, geometry.h), the
# central 10% mean (K_hat_medial: rectifies the ripple once wrinkled; runs before the fit),
# the lids.
K_COLS = {"K_hat_medial_fit": "medial axis, central half", "K_hat_medial": "central medial axis",
          "K_hat_lids": "lids"}


def kcol_of(br):
    """The K column a plot of branch.csv uses, or None."""
    return next((k for k in K_COLS if br is not None and k in br), None)


def plot_torque(run, br, ev, p, a, case, written, f=1.0):
    km = kcol_of(br)
    if "M_hat" not in br or km is None:
        return "torque.png: branch.csv lacks M_hat or K_hat columns"
    fig, ax = plt.subplots(figsize=(7.5, 5.2))
    kmax = 0.0
    curves = [(km, "-", ".", K_COLS[km])] + \
        ([("K_hat_lids", "--", "", K_COLS["K_hat_lids"])] if km != "K_hat_lids" else [])
    for i, (lab, idx) in enumerate(branch_groups(br)):
        for kcol, ls, mk, what in curves:
            ax.plot(br[kcol][idx], br["M_hat"][idx], ls, marker=mk, ms=3, color=colour(i),
                    label=f"{lab}: K from the {what}")
            kmax = max(kmax, float(np.max(br[kcol][idx], initial=0)))
    kmax = max(kmax * 1.05, 1e-3)
    if p is not None:
        K = np.linspace(0, kmax, 400)
        ax.plot(K, [f * tft_M(k, p) for k in K], ":", color="k", lw=1.5,
                label=r"TFT: $\pi\hat K$, then $(\theta_0-\sin 2\theta_0/2)\hat K$")
        if p > 0:
            ax.axhline(f * math.pi * p, color="0.6", lw=0.8, ls=(0, (1, 3)),
                       label=r"TFT collapse bound $\pi\hat p$")
        if p / 2 <= kmax:
            ax.plot([p / 2], [f * math.pi * p / 2], "kx", ms=8, label=r"TFT onset $\hat p/2$")
        if a is not None:
            q = np.array([f * qiu_M(k, p, a) for k in K])
            kw = qiu_kappa_w(p, a)
            Kw = kmax if kw is None else kw / (1 + kw)
            ok = np.isfinite(q) & (q >= 0)          # past its maximum the cubic term dominates
            pre = ok & (K <= Kw)
            ax.plot(K[pre], q[pre], "-.", color="tab:green", lw=1.2,
                    label=r"Qiu: $\pi[\hat\kappa-\hat\kappa^3/(8(\alpha^2+\hat p/3))]$")
            ax.plot(K[ok & (K > Kw)], q[ok & (K > Kw)], "-.", color="tab:green", lw=0.6,
                    alpha=0.5, label="Qiu past its onset (outside its validity)")
            if kw is not None and Kw <= kmax:
                ax.plot([Kw], [f * qiu_M(Kw, p, a)], "x", color="tab:green", ms=8,
                        label=r"Qiu onset $\hat\kappa_w$ (cubic root)")
    mark_events(ax, ev, "M_hat", km)
    ax.set_xlim(0, kmax)
    ax.set_xlabel(r"$\hat K = K R$ (" + K_COLS[km] + (" and lids" if km != "K_hat_lids" else "") + ")")
    ax.set_ylabel(r"$\hat M = M / (E t R^2)$")
    if f == 1:
        ax.set_title(f"{case}: torque, $\\hat p$ = {fmt(p)}, $\\alpha$ = {fmt(a)}")
    else:
        ax.set_title(f"{case}: torque, theory at $\\hat p_{{eff}}$ = {fmt(p)}, $\\alpha_{{eff}}$ = {fmt(a)}, "
                     f"times $E_{{eff}}/E$ = {f:.4g}", fontsize=10)
    ax.legend(fontsize=7, loc="best")
    ax.grid(alpha=0.3)
    save(fig, os.path.join(run, "torque.png"), written)
    return None


def mark_events(ax, ev, ycol, kcol="K_hat_medial"):
    """Events at (K, y): K from kcol (the plot's medial column; the event's K_hat_medial where it
    lacks kcol) and from the lids."""
    first = True
    for e in ev:
        y = num(e.get(ycol))
        if y is None:
            continue
        km = num(e.get(kcol if kcol in e else "K_hat_medial"))
        kl = num(e.get("K_hat_lids"))
        if km is not None:
            ax.plot([km], [y], "o", color="tab:red", ms=7, mfc="none", mew=1.5,
                    label="events (K medial)" if first else None)
        if kl is not None:
            ax.plot([kl], [y], "s", color="tab:red", ms=6, mfc="none", mew=1,
                    label="events (K lids)" if first else None)
        x = km if km is not None else kl
        if x is not None:
            ax.annotate(f"#{e.get('id', '?')} {e.get('classification', e.get('kind', ''))}",
                        (x, y), textcoords="offset points", xytext=(5, 6), fontsize=7,
                        color="tab:red")
        first = False


def wrinkling_value(ev, key):
    """key of the first event classified wrinkling that has it, or None."""
    return next((num(e[key]) for e in ev
                 if e.get("classification") == "wrinkling" and num(e.get(key)) is not None), None)


def onset_K(s, ev, kcol="K_hat_medial"):
    """The measured onset K_hat_w: in kcol's definition where kcol is the fit (the first
    wrinkling event's K_hat_medial_fit, so that K - K_w on a plot is in one definition),
    else the summary's K_hat_w_medial (the wrinkling event's K_hat_medial without one)."""
    Kw = wrinkling_value(ev, kcol) if kcol == "K_hat_medial_fit" else None
    if Kw is None:
        Kw = num(get(s, "results", "K_hat_w_medial"))
    return Kw if Kw is not None else wrinkling_value(ev, "K_hat_medial")


def plot_wrinkles(run, br, ev, s, p, a, case, written):
    kcol = kcol_of(br)
    if kcol is None or "A" not in br or "lambda" not in br:
        return "wrinkles.png: branch.csv lacks A, lambda or K_hat columns"
    Kw = onset_K(s, ev, kcol)
    has_tw = "theta_w_deg" in br
    npan = 2 + has_tw + (Kw is not None and p is not None)
    fig, axs = plt.subplots(1, npan, figsize=(5 * npan, 4.2))
    groups = branch_groups(br)
    for i, (lab, idx) in enumerate(groups):
        axs[0].plot(br[kcol][idx], br["A"][idx], ".-", ms=3, color=colour(i), label=lab)
        lam = br["lambda"][idx]
        m = lam > 0
        axs[1].plot(br[kcol][idx][m], lam[m], ".-", ms=3, color=colour(i), label=lab)
    lsw = lambda_sw_R0(s)
    if lsw is not None:
        axs[1].axhline(lsw, color="k", ls=":", label=r"Seide-Weingarten $2\pi\sqrt{\alpha}R$")
    if has_tw:
        ax = axs[2]
        for i, (lab, idx) in enumerate(groups):
            tw = br["theta_w_deg"][idx]
            m = tw > 0                     # 0: before the first instability was located
            ax.plot(br[kcol][idx][m], tw[m], ".-", ms=3, color=colour(i), label=lab)
        if p is not None:                  # at the axis' K, in the run's theory basis
            K = np.linspace(0, max(float(np.max(br[kcol], initial=0)) * 1.05, 1e-3), 200)
            ax.plot(K, [math.degrees(math.pi - tft_theta0(k, p)) for k in K], "k:",
                    label=r"TFT $\pi-\theta_0$")
        elif "theta_w_tft_deg" in br and "K_hat_lids" in br:
            o = np.argsort(br["K_hat_lids"])
            ax.plot(br["K_hat_lids"][o], br["theta_w_tft_deg"][o], "k:",
                    label=r"TFT $\pi-\theta_0$ (branch.csv, at $\hat K_{lids}$)")
        ax.set_ylabel(r"wrinkle extent $\theta_w$ (deg from the innermost line)")
        ax.set_title(f"{case}: wrinkle extent")
    for ax in axs[:2 + has_tw]:
        if Kw is not None:
            ax.axvline(Kw, color="tab:red", ls="--", lw=0.8, label=r"measured onset $\hat K_w$")
        ax.set_xlabel(r"$\hat K = K R$ (" + K_COLS[kcol] + ")")
    axs[0].set_ylabel(r"wrinkle amplitude $A / R_0$")
    axs[1].set_ylabel(r"wrinkle wavelength $\lambda / R_0$ (0 = no wrinkle: not shown)")
    axs[0].set_title(f"{case}: amplitude")
    axs[1].set_title(f"{case}: wavelength")
    if Kw is not None and p is not None:
        ax = axs[-1]
        xmax = 0.0
        for i, (lab, idx) in enumerate(groups):
            K, A, lam = br[kcol][idx], br["A"][idx], br["lambda"][idx]
            m = (K > Kw) & (lam > 0)
            if np.any(m):
                ax.plot(K[m] - Kw, (A[m] / lam[m]) ** 2, "o", ms=3, color=colour(i), label=lab)
                xmax = max(xmax, float(np.max(K[m] - Kw)))
        xmax = xmax if xmax > 0 else max(0.5 * Kw, 1e-3)
        x = np.linspace(0, xmax, 200)
        ax.plot(x, [amp_lambda_sq(Kw + d, Kw, p) for d in x], "k:",
                label=r"$2\sin\theta_w/(\pi^2\theta_w)(\hat K-\hat K_w)$, TFT $\theta_w$")
        ax.set_xlabel(r"$\hat K - \hat K_w$ ($\hat K_w$ = " + fmt(Kw) + ", measured)")
        ax.set_ylabel(r"$A^2/\lambda^2$")
        ax.set_title(f"{case}: sinusoidal regime")
    for ax in axs:
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    save(fig, os.path.join(run, "wrinkles.png"), written)
    return None


def plot_eigen(run, br, ev, case, written):
    eigs = sorted((int(m.group(1)), n) for n in br for m in [re.fullmatch(r"eig(\d+)", n)] if m)
    if not eigs or "theta_deg" not in br:
        return "eigen.png: branch.csv has no eig1.. or theta_deg columns"
    neig = br.get("n_eig")
    fig, ax = plt.subplots(figsize=(7.5, 5))
    cmap = plt.get_cmap("viridis")
    styles = ["-", "--", "-.", ":"]
    groups = branch_groups(br)
    for gi, (lab, idx) in enumerate(groups):
        th = br["theta_deg"][idx]
        for j, (k, name) in enumerate(eigs):
            v = br[name][idx].copy()
            if neig is not None:           # eigenvalues ARPACK did not deliver are written as 0
                v[neig[idx] < k] = np.nan
            ax.plot(th, v, styles[gi % 4], marker=".", ms=2,
                    color=cmap(j / max(1, len(eigs) - 1)),
                    label=f"eig{k}" if gi == 0 else None)
        if len(groups) > 1:
            ax.plot([], [], styles[gi % 4], color="0.3", label=f"branch {lab}")
    ax.axhline(0, color="k", lw=0.7)
    first = True
    for e in ev:
        t = num(e.get("theta_deg"))
        if t is None:
            continue
        ax.axvline(t, color="tab:red", ls="--", lw=0.8, label="events" if first else None)
        ax.annotate(f"#{e.get('id', '?')} {e.get('kind', '')}: {e.get('classification', '')}",
                    (t, 1), xycoords=("data", "axes fraction"), rotation=90, va="top",
                    ha="right", fontsize=7, color="tab:red")
        first = False
    ax.set_xlabel(r"lid target angle $\theta$ (deg)")
    ax.set_ylabel("smallest Hessian eigenvalues (internal units: $E t = R_0 = 1$)")
    ax.set_title(f"{case}: stability (an eigenvalue through 0 is an instability)")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    save(fig, os.path.join(run, "eigen.png"), written)
    return None


def plot_nz(run, br, p, case, written, f=1.0, a=None):
    kcol = kcol_of(br)
    if "N_z" not in br or kcol is None:
        return None                        # no N_z column yet: nothing to say
    fig, ax = plt.subplots(figsize=(7, 4.8))
    for i, (lab, idx) in enumerate(branch_groups(br)):
        ax.plot(br[kcol][idx], br["N_z"][idx], ".-", ms=3, color=colour(i), label=lab)
    if p is not None:
        K = np.linspace(0, max(float(np.max(br[kcol], initial=0)) * 1.05, 1e-3), 200)
        ax.plot(K, f * (p / 2 - K), "k:", label=r"linear: $\hat p/2 - \hat K$")
        ax.plot(K, f * np.maximum(p / 2 - K, 0), "k--", lw=0.8, label="TFT (0 once wrinkled)")
    if a is not None and a > 0:
        # the critical compressive resultant N_c = 2 sqrt(B Y) / R = 2 alpha E t (eq. sigma_c)
        ax.axhline(-2 * a * f, color="tab:red", ls="-.", lw=0.9, label=r"$-N_c = -2\alpha\,Et$")
    ax.set_xlabel(r"$\hat K = K R$ (" + K_COLS[kcol] + ")")
    ax.set_ylabel(r"innermost axial resultant $N_z / (E t)$")
    ax.set_title(f"{case}: axial stress on the compressed line")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    save(fig, os.path.join(run, "nz.png"), written)
    return None


def plot_pressure(run, pr, nu, case, written):
    need = ("p_hat", "eps_thth", "eps_zz")
    if any(c not in pr for c in need):
        return "pressure.png: pressure.csv lacks p_hat, eps_thth or eps_zz"
    fig, ax = plt.subplots(figsize=(6.5, 4.6))
    ph = np.concatenate([[0.0], pr["p_hat"]])
    ax.plot(pr["p_hat"], pr["eps_thth"], "o-", ms=4, color="tab:blue",
            label=r"$\varepsilon_{\theta\theta} = R/R_0 - 1$")
    ax.plot(pr["p_hat"], pr["eps_zz"], "s-", ms=4, color="tab:orange",
            label=r"$\varepsilon_{zz} = L/L_0 - 1$")
    ax.plot(ph, (1 - nu / 2) * ph, ":", color="tab:blue",
            label=rf"linear: $(1-\nu/2)\hat p$ = {1 - nu / 2:.4g} $\hat p$")
    ax.plot(ph, (0.5 - nu) * ph, ":", color="tab:orange",
            label=rf"linear: $(1/2-\nu)\hat p$ = {0.5 - nu:.4g} $\hat p$")
    ax.set_xlabel(r"$\hat p = p R / (E t)$ ($R$ the pressurized radius)")
    ax.set_ylabel("strain of the straight tube's body")
    ax.set_title(f"{case}: pressure ramp ($\\nu$ = {nu:.4g})")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save(fig, os.path.join(run, "pressure.png"), written)
    return None


def unroll(d, path):
    """(body mask, z0/R0, angle from the innermost line in deg) of a VTU written by tubepath:
    the reference axial position (points minus displacement) and the generated angle phi0
    measured from the innermost line (phi0 = -90 deg, the compressed side y < 0 of mesh.h),
    on the body vertices (ring >= 0)."""
    pd, x = d["point_data"], d["points"]
    ring = pd.get("ring")
    if ring is None:
        raise InputError(f"{path}: corrupt: no point array 'ring'")
    ring = ring.astype(int)
    u = pd.get("displacement")
    x0 = x - u if u is not None and np.ndim(u) == 2 else x
    body = ring >= 0
    if np.count_nonzero(body) < 3:
        raise InputError(f"{path}: corrupt: fewer than 3 body vertices (ring >= 0)")
    phi0 = pd.get("phi0")
    if phi0 is None:
        phi0 = np.arctan2(x0[:, 1], x0[:, 0])
    psi = np.degrees(np.angle(np.exp(1j * (phi0[body] + math.pi / 2))))
    return body, x0[body, 2], psi


def unrolled_triangulation(z, psi):
    """Triangulation of an unrolled (z0, angle) point set, Delaunay on (z, arc length) so
    that triangles are not skewed by the axis units."""
    tri = mtri.Triangulation(z, np.radians(psi)).triangles
    return mtri.Triangulation(z, psi, triangles=tri)


def mode_fields(path):
    """(z0/R0, angle from the innermost line in deg, radial mode component, |mode|) on the
    body vertices of a modes/event_NN.vtu file."""
    d = load_vtu(path)
    pd, x = d["point_data"], d["points"]
    mode = pd.get("mode")
    if mode is None or np.ndim(mode) != 2 or mode.shape[1] != 3:
        raise InputError(f"{path}: corrupt: no 3-component point array 'mode'")
    body, z, psi = unroll(d, path)
    ring = pd["ring"].astype(int)
    # Hoop centroids in the deformed state give the local radial direction even where the
    # tube is rotated by the bending.
    nr = int(ring.max()) + 1
    cnt = np.bincount(ring[body], minlength=nr).astype(float)
    cen = np.stack([np.bincount(ring[body], weights=x[body, c], minlength=nr) for c in range(3)],
                   axis=1) / np.maximum(cnt, 1)[:, None]
    er = x[body] - cen[ring[body]]
    nrm = np.linalg.norm(er, axis=1)
    nrm[nrm == 0] = 1
    ur = np.sum(mode[body] * er, axis=1) / nrm
    mag = pd.get("mode_magnitude")
    mag = np.linalg.norm(mode, axis=1) if mag is None else mag
    return z, psi, ur, mag[body]


def plot_mode(run, vtu, ev, case, written):
    z, psi, ur, mag = mode_fields(vtu)
    m = re.search(r"event_(\d+)\.vtu$", vtu)
    nn = m.group(1) if m else os.path.splitext(os.path.basename(vtu))[0]
    rel = os.path.relpath(vtu, run)
    e = next((e for e in ev if e.get("file") == rel), None)
    if e is None and m:
        e = next((e for e in ev if str(e.get("id")) == str(int(nn))), None)
    # The map is periodic in the angle: copies of the vertices within 90 deg of the seam,
    # shifted by 360 deg, fill the band at +-180 that a plain triangulation leaves empty.
    hi, lo = psi > 90, psi < -90
    z = np.concatenate([z, z[hi], z[lo]])
    psi = np.concatenate([psi, psi[hi] - 360, psi[lo] + 360])
    ur = np.concatenate([ur, ur[hi], ur[lo]])
    mag = np.concatenate([mag, mag[hi], mag[lo]])
    T = unrolled_triangulation(z, psi)
    fig, axs = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    s = float(np.max(np.abs(ur))) or 1.0
    im0 = axs[0].tripcolor(T, ur / s, shading="gouraud", cmap="RdBu_r", vmin=-1, vmax=1)
    im1 = axs[1].tripcolor(T, mag / (float(np.max(mag)) or 1.0), shading="gouraud",
                           cmap="viridis", vmin=0, vmax=1)
    fig.colorbar(im0, ax=axs[0], label="radial component / max |radial|")
    fig.colorbar(im1, ax=axs[1], label="mode_magnitude / max")
    for ax in axs:
        ax.axhline(0, color="k", ls="--", lw=0.8, label="innermost line (compressed side, y < 0)")
        ax.set_ylabel("angle from the innermost line (deg)")
        ax.set_ylim(-180, 180)
        ax.set_yticks(range(-180, 181, 90))
        ax.legend(fontsize=7, loc="upper right")
    axs[1].set_xlabel(r"reference axial position $z_0 / R_0$")
    desc = ""
    if e is not None:
        desc = (f": {e.get('kind', '')} ({e.get('classification', '')}) at "
                f"$\\theta$ = {fmt(num(e.get('theta_deg')))} deg, "
                f"$\\hat K_{{medial}}$ = {fmt(num(e.get('K_hat_medial')))}")
    axs[0].set_title(f"{case}, event {nn}{desc}\nunrolled (z, angle) map of the critical "
                     "mode's radial component (top) and magnitude (bottom)", fontsize=9)
    save(fig, os.path.join(run, f"modes_{nn}.png"), written)
    return None


# ---- R_y(s) profiles and spectra (profiles/) -----------------------------------------------

END_FRAC = 0.10        # tp_geom_opts.end_frac: the arc length cut at each end before the spectrum
MAX_RY = 6             # curves in ry.png


def load_profile(path, cols):
    d = load_csv(path, label_cols=())
    miss = [c for c in cols if c not in d]
    if miss:
        raise InputError(f"{path}: corrupt: no column {', '.join(miss)}")
    if len(d[cols[0]]) < 2:
        raise InputError(f"{path}: corrupt: fewer than 2 rows")
    return d


def ry_default_rows(br, ev):
    """Row indices of branch.csv: the rows at events (of the event's branch, nearest in
    theta), the first row of each switched branch and the last row, at most MAX_RY."""
    n = len(br["theta_deg"])
    labels = br.get("branch") or ["fundamental"] * n
    chosen = []

    def add(i):
        if i not in chosen:
            chosen.append(i)
    for e in ev:
        t, bi = num(e.get("theta_deg")), e.get("branch_index")
        if t is None:
            continue
        lab = None if not isinstance(bi, int) or isinstance(bi, bool) else \
            ("fundamental" if bi == 0 else f"b{bi}")
        idx = [i for i in range(n) if labels[i] == lab] or list(range(n))
        add(min(idx, key=lambda i: abs(br["theta_deg"][i] - t)))
    for lab, idx in branch_groups(br):
        if lab != "fundamental":
            add(int(idx[0]))
    if len(chosen) >= MAX_RY:
        chosen = chosen[:MAX_RY - 1]
    add(n - 1)
    return sorted(chosen)


def plot_ry(run, br, ev, s, case, written, rows=None):
    pdir = os.path.join(run, "profiles")
    if not os.path.isdir(pdir):
        return "ry.png: no profiles/ directory (analysis.profiles = false, or no bending rows)"
    if br is None or "theta_deg" not in br or len(br["theta_deg"]) == 0:
        return "ry.png: branch.csv has no rows to name the profiles by"
    n = len(br["theta_deg"])
    if rows is None:
        rows = ry_default_rows(br, ev)
    else:
        bad = [i for i in rows if not 0 <= i < n]
        if bad:
            raise InputError(f"{run}/branch.csv: --ry-rows {bad[0]}: the table has rows 0..{n - 1}")
        rows = rows[:MAX_RY]
    rows = [i for i in rows if os.path.exists(os.path.join(pdir, f"row_{i:04d}.csv"))]
    if not rows:
        return "ry.png: none of the chosen rows has a profiles/row_NNNN.csv (folded states have none)"
    labels = br.get("branch") or ["fundamental"] * n
    kcol = kcol_of(br)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 5.2))
    curves = []
    for i in rows:
        d = load_profile(os.path.join(pdir, f"row_{i:04d}.csv"), ("ring", "s", "K_hat", "R_y"))
        sv, ry = d["s"], d["R_y"]
        # The rings the spectrum analyses (tp_geom_wrinkle_range): R_y falls steeply towards
        # the lids, which would swamp the wrinkles' scale.
        m = (sv >= END_FRAC * sv[-1]) & (sv <= (1 - END_FRAC) * sv[-1])
        if np.count_nonzero(m) < 2:
            m = np.ones_like(sv, dtype=bool)
        y = ry[m] - float(np.mean(ry[m]))
        curves.append((i, sv[m], y))
    step = 1.3 * max(float(np.ptp(y)) for _, _, y in curves) or 1e-6
    lsw_R0 = lambda_sw_R0(s)
    nspec, lmax = 0, 0.0
    for k, (i, sv, y) in enumerate(curves):
        desc = (f"row {i}: {labels[i]} step {fmt(num(br['step'][i]) if 'step' in br else None, '.0f')}, "
                f"$\\theta$ = {fmt(float(br['theta_deg'][i]), '.4g')} deg, "
                f"$\\hat K$ = {fmt(float(br[kcol][i]) if kcol else None)}")
        ax1.plot(sv, y + k * step, "-", color=colour(k), lw=1.2, label=desc)
        ax1.axhline(k * step, color=colour(k), lw=0.4, ls=":")
        sp = os.path.join(pdir, f"spectrum_{i:04d}.csv")
        if os.path.exists(sp):
            d = load_profile(sp, ("f", "wavelength", "power"))
            w, P = d["wavelength"], d["power"]
            # wavelengths beyond the analysed length are the zero padding's interpolation
            keep = (P > 0) & (w <= float(sv[-1] - sv[0]) * 1.0001)
            ax2.plot(w[keep], P[keep], "-", color=colour(k), lw=1.1, label=f"row {i}")
            lam = num(float(br["lambda"][i])) if "lambda" in br else None
            if lam and lam > 0:
                ax2.axvline(lam, color=colour(k), lw=0.6, ls="--")
            nspec += 1
            lmax = max(lmax, float(sv[-1] - sv[0]))
    ax1.set_xlabel(r"arc length $s / R_0$ along the medial axis (10% cut at each end, as analysed)")
    ax1.set_ylabel(r"$R_y(s) - \langle R_y\rangle$ ($R_0$), offset by " + fmt(step, ".2g"))
    ax1.set_title(f"{case}: innermost distance $R_y(s)$", fontsize=10)
    ax1.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0, -0.13), ncol=1)
    ax1.grid(alpha=0.3)
    if nspec:
        ax2.set_xscale("log")
        ax2.set_yscale("log")
        if lsw_R0 is not None:
            ax2.axvline(lsw_R0, color="k", ls=":", lw=1.2,
                        label=r"Seide-Weingarten $\lambda_{sw} = 2\pi\sqrt{\alpha}R$")
        ax2.plot([], [], "--", color="0.4", lw=0.6, label=r"branch.csv $\lambda$ of the row")
        ax2.set_xlabel(r"wavelength $1/f$ ($R_0$; up to the analysed length " + fmt(lmax, ".3g") + ")")
        ax2.set_ylabel(r"power of $R_y$ (Hann window; amplitude $a$ on a bin: $a^2/4$)")
        ax2.legend(fontsize=7)
        ax2.grid(alpha=0.3, which="both")
    else:
        ax2.text(0.5, 0.5, "no spectrum: fewer than 8 rings between the end cuts",
                 ha="center", va="center", transform=ax2.transAxes)
        ax2.set_axis_off()
    ax2.set_title("power spectra of $R_y(s)$ (profiles/spectrum_NNNN.csv)", fontsize=10)
    save(fig, os.path.join(run, "ry.png"), written)
    return None


# ---- Gaussian curvature of the compressed side (state VTUs) --------------------------------

def state_desc(run, vtu, br, ev):
    """A title fragment for a state file: theta and K_hat where events.json or branch.csv
    know them, else ''."""
    rel = os.path.relpath(vtu, run)
    kcol = kcol_of(br)
    if rel == "state_final.vtu" and br is not None and "theta_deg" in br and len(br["theta_deg"]):
        lab = (br.get("branch") or ["?"])[-1]
        return (f"final state ({lab}): $\\theta$ = {fmt(float(br['theta_deg'][-1]))} deg, "
                f"$\\hat K$ = {fmt(float(br[kcol][-1]) if kcol else None)}")
    for e in ev:
        sw = e.get("switch")
        if not isinstance(sw, dict) or sw.get("file") != rel:
            continue
        th = num(sw.get("theta_deg"))
        what = f"event {e.get('id', '?')} ({e.get('classification', e.get('kind', ''))})"
        if sw.get("runaway"):
            return (f"runaway state past {what}: $\\theta$ = {fmt(th)} deg "
                    f"(event at $\\hat K$ = {fmt(num(e.get('K_hat_medial')))})")
        bi = e.get("branch_index")
        K = None
        if isinstance(bi, int) and br is not None and kcol:     # the switched branch's first row
            lab = f"b{bi + 1}"
            idx = [i for i, x in enumerate(br.get("branch") or []) if x == lab]
            if idx:
                K = float(br[kcol][idx[0]])
        return f"switched state past {what}: $\\theta$ = {fmt(th)} deg, $\\hat K$ = {fmt(K)}"
    return ""


def plot_curvature(run, vtu, br, ev, s, case, written):
    name = os.path.splitext(os.path.basename(vtu))[0]
    d = load_vtu(vtu)
    Kg = d["point_data"].get("gaussian_curvature")
    if Kg is None or np.ndim(Kg) != 1:
        return (f"curvature_{name}.png: {os.path.relpath(vtu, run)} has no point array "
                "gaussian_curvature")
    body, z, psi = unroll(d, vtu)
    R = radius_R0(s)
    KR2 = Kg[body] * (R * R if R else 1.0)
    # The compressed side, with a margin so that the triangulation reaches +-90 deg.
    m = np.abs(psi) <= 100
    if np.count_nonzero(m) < 3:
        raise InputError(f"{vtu}: corrupt: fewer than 3 body vertices within 90 deg of the "
                         "innermost line")
    # The colour scale comes from the body away from the lids (END_FRAC of the length cut at
    # each end, as the wrinkle analysis does): the rings at the lid junction fold sharply,
    # carry |K| an order of magnitude above the wrinkles', and are more than 1% of the
    # vertices of a coarse tube.
    zs, Lz = z[m], float(np.ptp(z[m]))
    inside = (np.abs(psi[m]) <= 90) & (zs >= zs.min() + END_FRAC * Lz) & (zs <= zs.max() - END_FRAC * Lz)
    if not np.any(inside):
        inside = np.abs(psi[m]) <= 90
    c = float(np.percentile(np.abs(KR2[m][inside]), 99)) if np.any(inside) else 0.0
    c = c if c > 0 else 1.0                 # a flat or cylindrical surface: K = 0 everywhere
    T = unrolled_triangulation(z[m], psi[m])
    fig, ax = plt.subplots(figsize=(10, 4.2))
    im = ax.tripcolor(T, np.clip(KR2[m], -c, c), shading="gouraud", cmap="RdBu_r", vmin=-c, vmax=c)
    fig.colorbar(im, ax=ax, extend="both",
                 label=r"Gaussian curvature $K_G R^2$" + ("" if R else r" ($R = R_0$)"))
    ax.axhline(0, color="k", ls="--", lw=0.8, label="innermost line")
    ax.set_ylim(-90, 90)
    ax.set_yticks(range(-90, 91, 45))
    ax.set_ylabel("angle from the innermost line (deg)")
    ax.set_xlabel(r"reference axial position $z_0 / R_0$")
    ax.legend(fontsize=7, loc="upper right")
    desc = state_desc(run, vtu, br, ev)
    ax.set_title(f"{case}, {os.path.relpath(vtu, run)}" + (f": {desc}" if desc else "")
                 + "\ncompressed side unrolled, coloured by Gaussian curvature (saddles < 0 < "
                 f"domes), clipped at {c:.3g}: the 99th percentile of $|K_G| R^2$ away from the lids",
                 fontsize=9)
    save(fig, os.path.join(run, f"curvature_{name}.png"), written)
    return None


def plot_run(run, quiet=False, ry_rows=None):
    """All per-run pictures; returns (written paths, summary, events)."""
    if not os.path.isdir(run):
        raise InputError(f"{run}: not a directory")
    s = load_summary(run)
    ev = load_events(os.path.join(run, "events.json"))
    bpath, ppath = os.path.join(run, "branch.csv"), os.path.join(run, "pressure.csv")
    br = load_csv(bpath) if os.path.exists(bpath) else None
    pr = load_csv(ppath, label_cols=()) if os.path.exists(ppath) else None
    modes = sorted(glob.glob(os.path.join(run, "modes", "event_*.vtu")))
    states = sorted(glob.glob(os.path.join(run, "states", "*.vtu")))
    if os.path.exists(os.path.join(run, "state_final.vtu")):
        states.append(os.path.join(run, "state_final.vtu"))
    p, a, nu, case = run_params(s)
    pu, au, f = theory_basis(s, p, a)
    written, notes = [], []
    if br is not None and len(next(iter(br.values()))) > 0:
        notes.append(plot_torque(run, br, ev, pu, au, case, written, f))
        notes.append(plot_wrinkles(run, br, ev, s, pu, au, case, written))
        notes.append(plot_eigen(run, br, ev, case, written))
        notes.append(plot_nz(run, br, pu, case, written, f, au))
    elif br is not None:
        notes.append(f"{bpath}: no rows yet")
    if pr is not None and len(next(iter(pr.values()))) > 0:
        notes.append(plot_pressure(run, pr, nu, case, written))
    for v in modes:
        notes.append(plot_mode(run, v, ev, case, written))
    if br is not None or os.path.isdir(os.path.join(run, "profiles")):
        notes.append(plot_ry(run, br, ev, s, case, written, ry_rows))
    for v in states:
        notes.append(plot_curvature(run, v, br, ev, s, case, written))
    if not quiet:
        for n in notes:
            if n:
                print(f"plot.py: {run}: skipped {n}", file=sys.stderr)
    return written, s, ev


# ---- across runs ------------------------------------------------------------------------

def onset_row(s, ev):
    p, a, _, case = run_params(s)
    return {"case": case, "p_hat": p, "alpha": a, "K_w_medial": onset_K(s, ev),
            "K_w_lids": num(get(s, "results", "K_hat_w_lids")),
            "M_w": num(get(s, "results", "M_hat_w"))}


def plot_onsets(rows, out_dir, written):
    """onset.png: K_hat_w and M_hat_w against p_hat, one point per run, with theory."""
    rows = [r for r in rows if r["p_hat"] is not None]
    if not rows:
        return "onset.png: no run has p_hat"
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
    pmax = max(r["p_hat"] for r in rows) * 1.15 or 0.1
    P = np.linspace(0, pmax, 200)
    ax1.plot(P, P / 2, "k--", label=r"TFT $\hat K_w = \hat p/2$")
    ax2.plot(P, math.pi * P / 2, "k--", label=r"TFT $\hat M_w = \pi\hat p/2$")
    alphas = sorted({round(r["alpha"], 12) for r in rows if r["alpha"] is not None})
    # One theory curve per alpha up to three; beyond (a pressure series: alpha at each run's
    # pressurized R), the curve at the median alpha, labelled with the range, and Qiu's value
    # at each run's own (p_hat, alpha) as a cross beside its point.
    curves = alphas if len(alphas) <= 3 else [alphas[len(alphas) // 2]]
    for j, a in enumerate(curves):
        kw = [qiu_kappa_w(p, a) for p in P]
        Kq = np.array([np.nan if k is None else k / (1 + k) for k in kw])
        Mq = np.array([np.nan if k is None else qiu_M(k / (1 + k), p, a) for k, p in zip(kw, P)])
        lab = f" ($\\alpha$ = {a:.4g})" if len(curves) == len(alphas) else \
            f" ($\\alpha$ = {a:.4g}; the runs' {alphas[0]:.4g}-{alphas[-1]:.4g})"
        ax1.plot(P, Kq, "-", color=colour(j + 2), label="Qiu's cubic" + lab)
        ax1.plot(P, P / 2 + 2 * a, ":", color=colour(j + 2),
                 label=r"TFT with $N_c$: $\hat p/2+2\alpha$" + lab)
        ax2.plot(P, Mq, "-", color=colour(j + 2), label="Qiu" + lab)
    if len(curves) < len(alphas):
        own = [(r["p_hat"], qiu_kappa_w(r["p_hat"], r["alpha"]), r["alpha"]) for r in rows
               if r["alpha"] is not None]
        own = [(p, k, a) for p, k, a in own if k is not None]
        ax1.plot([p for p, _, _ in own], [k / (1 + k) for _, k, _ in own], "x", color="tab:green",
                 ms=7, label="Qiu at each run's own alpha")
        ax2.plot([p for p, _, _ in own], [qiu_M(k / (1 + k), p, a) for p, k, a in own], "x",
                 color="tab:green", ms=7, label="Qiu at each run's own alpha")
    have = [r for r in rows if r["K_w_medial"] is not None or r["K_w_lids"] is not None]
    if have:
        ax1.plot([r["p_hat"] for r in have if r["K_w_medial"] is not None],
                 [r["K_w_medial"] for r in have if r["K_w_medial"] is not None], "o",
                 color="tab:red", label="runs: central medial axis")
        ax1.plot([r["p_hat"] for r in have if r["K_w_lids"] is not None],
                 [r["K_w_lids"] for r in have if r["K_w_lids"] is not None], "s", mfc="none",
                 color="tab:red", label="runs: from the lids")
    mw = [r for r in rows if r["M_w"] is not None]
    if mw:
        ax2.plot([r["p_hat"] for r in mw], [r["M_w"] for r in mw], "o", color="tab:red",
                 label="runs")
    nmiss = len(rows) - len(have)
    note = f" ({nmiss} of {len(rows)} runs without an instability)" if nmiss else ""
    ax1.set_xlabel(r"$\hat p = p R / (E t)$")
    ax2.set_xlabel(r"$\hat p = p R / (E t)$")
    ax1.set_ylabel(r"onset curvature $\hat K_w = K_w R$ "
                   r"(medial axis; Qiu: $\hat\kappa_w/(1+\hat\kappa_w)$)")
    ax2.set_ylabel(r"onset torque $\hat M_w = M_w / (E t R^2)$")
    ax1.set_title("onset of the first instability" + note, fontsize=9)
    ax2.set_title("torque at the onset", fontsize=9)
    for ax in (ax1, ax2):
        ax.set_xlim(0, pmax)
        ax.set_ylim(bottom=0)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    save(fig, os.path.join(out_dir, "onset.png"), written)
    return None


def main(argv=None):
    ap = argparse.ArgumentParser(description="PNG plots of tubepath run directories "
                                 "(see the header of tools/plot.py).")
    ap.add_argument("runs", nargs="+", metavar="RUN_DIR")
    ap.add_argument("--out", help="directory for the across-runs plot (default: the first "
                    "run directory's parent)")
    ap.add_argument("--quiet", action="store_true", help="print only errors")
    ap.add_argument("--ry-rows", metavar="I,J,...", help="rows of branch.csv (0-based) whose "
                    "profiles ry.png draws, at most 6 (default: the rows at events, the first "
                    "row of each switched branch and the last row)")
    args = ap.parse_args(argv)
    ry_rows = None
    if args.ry_rows:
        try:
            ry_rows = [int(v) for v in args.ry_rows.split(",") if v.strip()]
        except ValueError:
            ap.error(f"--ry-rows {args.ry_rows}: expected comma-separated row numbers")
    status, rows, written = 0, [], []
    for run in args.runs:
        try:
            w, s, ev = plot_run(run, args.quiet, ry_rows)
            written += w
            rows.append(onset_row(s, ev))
        except InputError as e:
            print(f"plot.py: error: {e}", file=sys.stderr)
            status = 2
    if len(args.runs) > 1 and rows:
        out = args.out or os.path.dirname(os.path.abspath(args.runs[0].rstrip("/")))
        os.makedirs(out, exist_ok=True)
        n = plot_onsets(rows, out, written)
        if n and not args.quiet:
            print(f"plot.py: skipped {n}", file=sys.stderr)
    if not args.quiet:
        for w in written:
            print(w)
    return status


if __name__ == "__main__":
    try:
        sys.exit(main())
    except InputError as e:
        print(f"plot.py: error: {e}", file=sys.stderr)
        sys.exit(2)
    except Exception as e:  # drawing failed: say so briefly (TUBEPATH_DEBUG=1: traceback)
        if os.environ.get("TUBEPATH_DEBUG"):
            raise
        print(f"plot.py: error: unexpected failure: {type(e).__name__}: {e}", file=sys.stderr)
        sys.exit(1)
