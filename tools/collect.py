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
              rel = (measured - theory) / theory, events, stop, status, wall_seconds;
  onset.png   K_hat_w and M_hat_w against p_hat with TFT and Qiu's cubic (tools/plot.py).
The swept keys are --keys, else every case key ("section.key" in summary.json "keys") whose
value differs between the runs, output.dir excepted. Theory values come from the run's
summary (results.theory), or are computed here with plot.py's formulas when it has none.
A missing value is an empty field. Text fields are quoted when they contain a comma (RFC
4180, Python's csv module).

Failure modes: a run directory without summary.json, or with a corrupt summary.json or
events.json, is reported on stderr naming the file and left out of the table; the other runs
are still collected and the exit status is 2. No run at all: exit 2, nothing written.
sweep.csv is written to sweep.csv.tmp and renamed.
"""
import argparse
import csv
import io
import math
import os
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


def row_of(run, s, ev):
    p, a, _, case = plot.run_params(s)
    o = plot.onset_row(s, ev)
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
    r["events"] = len(ev)
    r["stop"] = s.get("stop", "")
    r["status"] = s.get("status", "")
    r["wall_seconds"] = plot.num(s.get("wall_seconds"))
    return r


COLS = ("p_hat", "alpha", "K_hat_w_medial", "K_hat_w_lids", "M_hat_w", "theta_onset_deg") + THEORY + (
    "rel_K_medial_vs_tft", "rel_K_medial_vs_qiu", "rel_M_vs_tft", "rel_M_vs_qiu",
    "K_hat_lids_at_theta_w", "theta_w_deg_at_K", "theta_w_tft_deg_at_K", "events",
    "stop", "status", "wall_seconds")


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


def main(argv=None):
    ap = argparse.ArgumentParser(description="Merge tubepath runs' summary.json into sweep.csv "
                                 "and draw onset.png (see the header of tools/collect.py).")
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
            got.append((run, s, ev))
        except plot.InputError as e:
            print(f"collect.py: error: {e}", file=sys.stderr)
            status = 2
    if not got:
        print("collect.py: error: no run could be read", file=sys.stderr)
        return 2
    keys = [k for k in args.keys.split(",") if k] if args.keys else swept_keys([g[1] for g in got])
    out = args.out or os.path.dirname(os.path.abspath(args.runs[0].rstrip("/")))
    os.makedirs(out, exist_ok=True)
    rows = [row_of(run, s, ev) for run, s, ev in got]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["run", "case"] + keys + list(COLS))
    for (run, s, _), r in zip(got, rows):
        kv = s.get("keys") or {}
        w.writerow([r["run"], r["case"]] + [cell(kv.get(k)) for k in keys]
                   + [cell(r[c]) for c in COLS])
    path = os.path.join(out, "sweep.csv")
    with open(path + ".tmp", "w", encoding="utf-8") as f:
        f.write(buf.getvalue())
    os.replace(path + ".tmp", path)
    written = [path]
    note = plot.plot_onsets([plot.onset_row(s, ev) for _, s, ev in got], out, written)
    if not args.quiet:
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
