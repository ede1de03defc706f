#!/usr/bin/python3
"""collect.py - one table and the across-runs plots from many tubepath run directories.

    tools/collect.py RUN_DIR [RUN_DIR...] [--keys K1,K2,...] [--out DIR] [--quiet]

Writes into --out (default: the first run directory's parent):
  sweep.csv   one row per run: run, case, the swept keys, p_hat, alpha, the measured onset
              (K_hat_w_medial, K_hat_w_lids, M_hat_w, theta_onset_deg = lid target angle there;
              older summaries call it theta_w_deg), the wrinkle extent at the end of the
              sinusoidal branch (theta_w_deg_at_K, theta_w_tft_deg_at_K, at K_hat_lids_at_theta_w:
              results.theta_w_deg_at_K),
              the theory at that (p_hat, alpha) (tft_K_hat_w = p/2, tft_M_hat_w = pi p/2,
              qiu_kappa_hat_w, qiu_K_hat_w, qiu_M_hat_w), relative differences
              rel = (measured - theory) / theory, the sinusoidal branch (lambda_sin,
              lambda_sin_n, A_sin_end, lambda_sw), the sequence of states (states,
              mws_before_kink), events, stop, status, wall_seconds;
  onset.png   K_hat_w and M_hat_w against p_hat with TFT and Qiu's cubic (tools/plot.py);
  wavelength.png  lambda_sin and A_sin_end against p_hat, with Seide-Weingarten's wavelength
              and the paper's A/R0 = 0.02 at the MWS (NOTES.md section 5), the runs that
              reached an MWS before the kink marked apart from those that did not.
The swept keys are --keys, else every case key ("section.key" in summary.json "keys") whose
value differs between the runs, output.dir excepted. Theory values come from the run's
summary (results.theory), or are computed here with plot.py's formulas when it has none.
A missing value is an empty field. Text fields are quoted when they contain a comma (RFC
4180, Python's csv module).

The wrinkled states (NOTES.md section 5: a sinusoidal regime whose wavelength lambda_sin
falls with p, then a multi-wavelength state (MWS), then a kink):
  lambda_sin     the median of branch.csv's lambda (R0) over the rows of the branch entered
                 by the first event classified "wrinkling" whose switch was found, taking the
                 rows before the next event and with lambda > 0 (0: no ripple measured).
                 That branch is b<k>, k the number of found switches up to and including
                 the event (bend.c starts b1, b2, ... at each; k = its branch_index + 1).
                 The next event (the one after it in events.json, which is in the run's
                 order: after a found switch the next event lies on the new branch) is
                 passed at the first row of the branch whose neg differs from the row
                 before (the inertia change that detects a bifurcation or fold: that row
                 lies past the event even when its theta does not, just past a fold; also
                 an event not yet recorded) or whose theta_deg reaches the next event's (a
                 self-intersection is detected at its row; without a neg column, as in
                 older runs, only theta cuts). Empty when there is no such branch.
  lambda_sin_n   how many rows the median is over (0: the branch has none with lambda > 0);
  A_sin_end      the A (R0) of the last of them: the amplitude at which the sinusoidal
                 regime ends (the paper: about 0.02 for every pressure);
  lambda_sw      Seide-Weingarten's 2 pi sqrt(alpha) R in R0, like lambda_sin:
                 results.theory.lambda_sw (per R) times the pressurized radius (computed
                 from alpha when the summary has no lambda_sw; empty without a radius);
  states         the events' classifications in order, joined by ">" (an event without
                 one gives its kind), e.g. wrinkling>multi-wavelength>kink>self-intersection;
                 bend.c writes wrinkling, multi-wavelength, kink, collapse, secondary
                 bifurcation, fold, restabilisation, "fold (unstable branch)",
                 "bifurcation (unstable branch)", "instability (no stable state found
                 nearby)" and self-intersection;
  mws_before_kink  1 if "multi-wavelength" comes before any "kink" or "collapse" (or an MWS
                 is seen and no kink), 0 if a kink or collapse comes first, and also 0 when
                 neither is classified but the run stopped at a kink (the stop names one,
                 "the innermost line folded (kink)...", "the tube kinked/collapsed...": a
                 row past the last event folded); empty when neither is seen.

Failure modes: a run directory without summary.json, or with a corrupt summary.json,
events.json or branch.csv (tools/plot.py's readers: short rows, non-numbers, non-finite
values; or a branch.csv without the columns branch, theta_deg, lambda and A, or missing
although events.json has a found switch), is reported on stderr naming the file and left
out of the table; the other runs are still collected and the exit status is 2. A run
without branch.csv and without switches (a pressure ramp) is collected with empty wrinkle
fields. No run at all: exit 2, nothing written.
sweep.csv is written to sweep.csv.tmp and renamed.
"""
import argparse
import csv
import io
import math
import os
import re
import statistics
import sys

sys.dont_write_bytecode = True      # no __pycache__ in the tools directory
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import plot  # noqa: E402  (tools/plot.py: readers, theory, onset plot)

THEORY = ("tft_K_hat_w", "tft_M_hat_w", "qiu_kappa_hat_w", "qiu_K_hat_w", "qiu_M_hat_w")


def theory_at(s, p, a):
    th = plot.get(s, "results", "theory", default={}) or {}
    out = {k: plot.num(th.get(k)) for k in THEORY}
    if p is not None:
        out["tft_K_hat_w"] = out["tft_K_hat_w"] if out["tft_K_hat_w"] is not None else p / 2
        if out["tft_M_hat_w"] is None:
            out["tft_M_hat_w"] = math.pi * p / 2
        if a is not None and out["qiu_kappa_hat_w"] is None:
            k = plot.qiu_kappa_w(p, a)
            if k is not None:
                out["qiu_kappa_hat_w"] = k
                out["qiu_K_hat_w"] = k / (1 + k)
                out["qiu_M_hat_w"] = plot.qiu_M(k / (1 + k), p, a)
    return out


def rel(meas, theo):
    return None if meas is None or not theo else (meas - theo) / theo


MWS = "multi-wavelength"
KINKS = ("kink", "collapse")
# bend.c's stops at a kink that no event classified: "the innermost line folded (kink): ...";
# the others ("the tube kinked/collapsed", "... folded innermost line (kink)") follow an event
# classified kink or collapse, which decides first.
KINK_STOP = re.compile(r"\bkink|\bcollaps")
BRANCH_COLS = ("branch", "theta_deg", "lambda", "A")


def classification(e):
    return str(e.get("classification") or e.get("kind") or "unclassified")


def states_of(s, ev):
    """states (the classifications joined by '>') and mws_before_kink (1, 0 or None)."""
    classes = [classification(e) for e in ev]
    mws = None
    for c in classes:
        if c == MWS or c in KINKS:
            mws = 1 if c == MWS else 0
            break
    else:
        if KINK_STOP.search(str(s.get("stop") or "")):
            mws = 0
    return {"states": ">".join(classes), "mws_before_kink": mws}


def sinusoidal(br, ev, bpath):
    """lambda_sin, lambda_sin_n, A_sin_end over the branch the first found wrinkling switch
    entered (see the module docstring); all None when there is no such switch."""
    out = {"lambda_sin": None, "lambda_sin_n": None, "A_sin_end": None}
    k, at = 0, None
    for i, e in enumerate(ev):
        sw = e.get("switch")
        if isinstance(sw, dict) and sw.get("found") is True:
            k += 1
            if classification(e) == "wrinkling":
                at = i
                break
    if at is None:
        return out
    label = f"b{k}"
    if br is None:
        raise plot.InputError(f"{bpath}: missing (events.json: event {ev[at].get('id', at + 1)} "
                              f"switched onto {label})")
    nxt = ev[at + 1] if at + 1 < len(ev) else {}
    th_next = plot.num(nxt.get("theta_deg"))
    theta, lam, amp, neg = br["theta_deg"], br["lambda"], br["A"], br.get("neg")
    rows, prev = [], None
    for j, b in enumerate(br["branch"]):
        if b != label:
            continue
        # an inertia change is an event, recorded or not (a run killed while locating it)
        if prev is not None and neg is not None and neg[j] != neg[prev]:
            break
        if th_next is not None and theta[j] >= th_next:
            break
        rows.append(j)
        prev = j
    rows = [j for j in rows if lam[j] > 0]
    out["lambda_sin_n"] = len(rows)
    if rows:
        out["lambda_sin"] = float(statistics.median([float(lam[j]) for j in rows]))
        out["A_sin_end"] = float(amp[rows[-1]])
    return out


def load_branch(run):
    """branch.csv's columns, or None when the run has none; InputError when it is corrupt."""
    path = os.path.join(run, "branch.csv")
    if not os.path.exists(path):
        return None, path
    br = plot.load_csv(path)
    miss = [c for c in BRANCH_COLS if c not in br]
    if miss:
        raise plot.InputError(f"{path}: corrupt: no column {', '.join(miss)}")
    return br, path


def row_of(run, s, ev, o, br=None, bpath="branch.csv"):
    """sweep.csv's row of one run; o is its plot.onset_row."""
    p, a, _, case = plot.run_params(s)
    th = theory_at(s, p, a)
    r = {"run": run, "case": case, "p_hat": p, "alpha": a,
         "K_hat_w_medial": o["K_w_medial"], "K_hat_w_lids": o["K_w_lids"], "M_hat_w": o["M_w"],
         "theta_onset_deg": plot.num(plot.get(s, "results", "theta_onset_deg"))}
    if r["theta_onset_deg"] is None:        # summaries before the rename
        r["theta_onset_deg"] = plot.num(plot.get(s, "results", "theta_w_deg"))
    tw = plot.get(s, "results", "theta_w_deg_at_K", default={}) or {}
    r["theta_w_deg_at_K"] = plot.num(tw.get("measured"))
    r["theta_w_tft_deg_at_K"] = plot.num(tw.get("tft"))
    r["K_hat_lids_at_theta_w"] = plot.num(tw.get("K_hat_lids"))
    r.update(th)
    r["rel_K_medial_vs_tft"] = rel(r["K_hat_w_medial"], th["tft_K_hat_w"])
    r["rel_K_medial_vs_qiu"] = rel(r["K_hat_w_medial"], th["qiu_K_hat_w"])
    r["rel_M_vs_tft"] = rel(r["M_hat_w"], th["tft_M_hat_w"])
    r["rel_M_vs_qiu"] = rel(r["M_hat_w"], th["qiu_M_hat_w"])
    r.update(sinusoidal(br, ev, bpath))
    r["lambda_sw"] = plot.lambda_sw_R0(s, a)
    r.update(states_of(s, ev))
    r["events"] = len(ev)
    r["stop"] = s.get("stop", "")
    r["status"] = s.get("status", "")
    r["wall_seconds"] = plot.num(s.get("wall_seconds"))
    return r


COLS = ("p_hat", "alpha", "K_hat_w_medial", "K_hat_w_lids", "M_hat_w", "theta_onset_deg") + THEORY + (
    "rel_K_medial_vs_tft", "rel_K_medial_vs_qiu", "rel_M_vs_tft", "rel_M_vs_qiu",
    "K_hat_lids_at_theta_w", "theta_w_deg_at_K", "theta_w_tft_deg_at_K",
    "lambda_sin", "lambda_sin_n", "A_sin_end", "lambda_sw", "states", "mws_before_kink",
    "events", "stop", "status", "wall_seconds")


def swept_keys(summaries):
    seen = {}
    for s in summaries:
        for k, v in (s.get("keys") or {}).items():
            seen.setdefault(k, set()).add(repr(v))
    return sorted(k for k, vals in seen.items() if len(vals) > 1 and k != "output.dir")


def cell(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)          # shortest string that reads back as the same double
    return str(v)


# mws_before_kink -> marker, colour, legend
MARKS = {1: ("o", "tab:blue", "an MWS before the kink"),
         0: ("s", "tab:red", "a kink with no MWS before it"),
         None: ("^", "0.45", "neither an MWS nor a kink seen")}
A_MWS = 0.02        # NOTES.md section 5: the MWS begins at A/R0 about 0.02, for every pressure


def plot_wavelengths(rows, out_dir, written):
    """wavelength.png: lambda_sin and A_sin_end against p_hat, one point per run."""
    have = [r for r in rows if r["p_hat"] is not None and r["lambda_sin"] is not None]
    if not have:
        return "wavelength.png: no run has p_hat and a wrinkled branch with lambda > 0"
    plt = plot.plt
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
    pmax = max(r["p_hat"] for r in have) * 1.15
    sw = sorted((r["p_hat"], r["lambda_sw"]) for r in have if r["lambda_sw"] is not None)
    if sw:
        # alpha = t/R and R both move with p: the reference is each run's own, not one curve
        ax1.plot([x for x, _ in sw], [y for _, y in sw], "k--", marker="+", ms=9,
                 label=r"Seide-Weingarten $2\pi\sqrt{\alpha}R$ of each run")
    ax2.axhline(A_MWS, color="k", ls=":", lw=1.2, label=r"$A/R_0 = 0.02$: the paper's MWS onset")
    for m, (mk, col, lab) in MARKS.items():
        sel = [r for r in have if r["mws_before_kink"] == m]
        if not sel:
            continue
        ax1.plot([r["p_hat"] for r in sel], [r["lambda_sin"] for r in sel], mk, color=col,
                 ms=7, label="runs: " + lab)
        sa = [r for r in sel if r["A_sin_end"] is not None]
        ax2.plot([r["p_hat"] for r in sa], [r["A_sin_end"] for r in sa], mk, color=col, ms=7,
                 label="runs: " + lab)
    for r in have:
        ax1.annotate(f"n={r['lambda_sin_n']}", (r["p_hat"], r["lambda_sin"]), fontsize=6,
                     xytext=(4, 3), textcoords="offset points")
    nmiss = len(rows) - len(have)
    note = f" ({nmiss} of {len(rows)} runs without one)" if nmiss else ""
    ax1.set_ylabel(r"$\lambda_{sin}$ ($R_0$): median of $\lambda$ over the sinusoidal branch")
    ax2.set_ylabel(r"$A$ ($R_0$) at the sinusoidal branch's last row")
    ax1.set_title("wavelength of the sinusoidal wrinkles" + note, fontsize=9)
    ax2.set_title("amplitude where the sinusoidal regime ends", fontsize=9)
    amax = max([r["A_sin_end"] for r in have if r["A_sin_end"] is not None] + [A_MWS])
    ax2.set_ylim(0, 1.15 * amax)
    for ax in (ax1, ax2):
        ax.set_xlabel(r"$\hat p = p R / (E t)$")
        ax.set_xlim(0, pmax)
        ax.set_ylim(bottom=0)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    plot.save(fig, os.path.join(out_dir, "wavelength.png"), written)
    return None


def main(argv=None):
    ap = argparse.ArgumentParser(description="Merge tubepath runs' summary.json into sweep.csv "
                                 "and draw onset.png and wavelength.png (see the header of "
                                 "tools/collect.py).")
    ap.add_argument("runs", nargs="+", metavar="RUN_DIR")
    ap.add_argument("--keys", help="comma-separated swept keys (default: the keys that differ)")
    ap.add_argument("--out", help="output directory (default: the first run directory's parent)")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    status, got = 0, []
    for run in args.runs:
        try:
            if not os.path.isdir(run):
                raise plot.InputError(f"{run}: not a directory")
            s = plot.load_summary(run)
            ev = plot.load_events(os.path.join(run, "events.json"))
            br, bpath = load_branch(run)
            o = plot.onset_row(s, ev)
            got.append((run, s, o, row_of(run, s, ev, o, br, bpath)))
        except plot.InputError as e:
            print(f"collect.py: error: {e}", file=sys.stderr)
            status = 2
    if not got:
        print("collect.py: error: no run could be read", file=sys.stderr)
        return 2
    keys = [k for k in args.keys.split(",") if k] if args.keys else swept_keys([g[1] for g in got])
    out = args.out or os.path.dirname(os.path.abspath(args.runs[0].rstrip("/")))
    os.makedirs(out, exist_ok=True)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["run", "case"] + keys + list(COLS))
    for run, s, _, r in got:
        kv = s.get("keys") or {}
        w.writerow([r["run"], r["case"]] + [cell(kv.get(k)) for k in keys]
                   + [cell(r[c]) for c in COLS])
    path = os.path.join(out, "sweep.csv")
    with open(path + ".tmp", "w", encoding="utf-8") as f:
        f.write(buf.getvalue())
    os.replace(path + ".tmp", path)
    written = [path]
    notes = [plot.plot_onsets([o for _, _, o, _ in got], out, written),
             plot_wavelengths([r for _, _, _, r in got], out, written)]
    if not args.quiet:
        for note in notes:
            if note:
                print(f"collect.py: skipped {note}", file=sys.stderr)
        for p in written:
            print(p)
    return status


if __name__ == "__main__":
    try:
        sys.exit(main())
    except Exception as e:
        print(f"collect.py: error: unexpected failure: {type(e).__name__}: {e}", file=sys.stderr)
        sys.exit(1)
