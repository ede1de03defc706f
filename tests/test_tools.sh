#!/bin/sh
# test_tools.sh - the plotting and sweep tools (tools/plot.py, tools/collect.py, tools/sweep,
# src/cli/cmd_plot.c) on a synthetic run directory written here by hand, and on a small real
# bending run when a tubepath binary is at hand.
#
# Checks:
#  - plot.py writes torque, wrinkles, eigen, nz, pressure and modes_01 PNGs (PNG magic bytes),
#    and onset.png across two runs;
#  - with $TP_BIN, a small real bending run (wrinkling and a switch) writes profiles/ with
#    the documented columns and one row per ring, agreeing with branch.csv and with the
#    spectrum's frequency grid (details at the check), and plot.py draws ry.png and the
#    curvature maps of its two states; a corrupt profile is reported by name;
#  - its theory agrees with closed forms: Qiu's onset at p = 0 is kappa_w = 1.320 alpha
#    (NOTES.md, eq. kappa_w; 1e-3 is the rounding of the quoted 1.320), TFT's torque is
#    continuous at K = p/2 (pi p/2) and tends to pi p as K grows (at K = 1e4 p the deficit is
#    O((p/K)^(2/3)) ~ 2e-3 relative: tolerance 1e-2), and, when $TP_BIN is given, Qiu's
#    onset matches `tubepath theory --json` to 1e-12 relative (same cubic, both to rounding);
#  - a corrupt branch.csv (short row, non-number) and a missing summary.json give a non-zero
#    exit and a message naming the file;
#  - collect.py writes sweep.csv with the relative difference (K_w - p/2)/(p/2) = 0.2 for the
#    synthetic K_w = 0.06 at p = 0.1 (exact in binary to ~1e-15: tolerance 1e-12); the
#    sinusoidal branch's lambda_sin (median of lambda > 0 over b1's rows before the next event,
#    cut there by the inertia change, or by theta when branch.csv has no neg), lambda_sin_n and
#    A_sin_end on runs with known lambdas (the same doubles: compared exactly), Seide-
#    Weingarten's lambda_sw R; states and mws_before_kink for an MWS-then-kink run (1), a
#    wrinkling-then-kink run (0), a run stopped at a folded innermost line (0) and runs with
#    neither (empty); wavelength.png; a corrupt or missing branch.csv named, the run left out;
#  - with $TP_BIN, the program waits passively where OMP_WAIT_POLICY is unset and keeps a
#    value set (tubepath version reports the runtime's threads);
#  - with $TP_BIN, on a pseudo-terminal the run shows its bending and relaxation progress
#    lines, and on a pipe neither;
#  - tools/sweep --slurm writes an array script of 3 x 2 = 6 tasks, a 6-line index, and runs
#    nothing;
#  - tp_cmd_plot (compiled here with a tiny driver, if gcc exists) finds tools/ through
#    ../share/tubepath/tools next to the executable and through $TUBEPATH_TOOLS, and passes
#    the script's exit status through.
# Exit status 0 when every check passes; each failure is printed. Runs in about 20 s.
set -u
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PY=/usr/bin/python3
T=$(mktemp -d "${TMPDIR:-/tmp}/tp_tools.XXXXXX")
[ -n "${TP_TOOLS_KEEP:-}" ] || trap 'rm -rf "$T"' EXIT INT TERM
export MPLCONFIGDIR="$T/mpl" PYTHONDONTWRITEBYTECODE=1
FAILS=0
fail() { echo "FAIL: $*"; FAILS=$((FAILS + 1)); }
ok() { echo "ok:   $*"; }

is_png() {
    [ -f "$1" ] && [ "$(head -c 8 "$1" | od -An -tx1 | tr -d ' \n')" = "89504e470d0a1a0a" ]
}

if ! $PY -c 'import matplotlib, numpy' 2>/dev/null; then
    echo "FAIL: $PY lacks matplotlib or numpy (tools/install-deps.sh installs them)"; exit 1
fi

# ---- a synthetic bending run ---------------------------------------------------------------
R="$T/run"
mkdir -p "$R/modes"
cat > "$R/summary.json" <<'EOF'
{"case": "synthetic",
 "keys": {"pressure.p_hat": 0.1, "material.alpha": 0.02, "output.dir": "run"},
 "units": {"internal": {"alpha": 0.02, "nu": 0.3333333333333333, "p_hat0": 0.1}},
 "results": {"p_hat": 0.1, "R_pressurized": 1.09,
             "theory": {"alpha": 0.0183486, "tft_K_hat_w": 0.05,
                        "tft_M_hat_w": 0.15707963267948966, "lambda_sw": 0.85},
             "K_hat_w_medial": 0.06, "K_hat_w_lids": 0.061, "M_hat_w": 0.185, "theta_onset_deg": 12},
 "stop": "protocol.max_steps reached, as asked", "warnings": [], "status": "completed",
 "wall_seconds": 1.5}
EOF
# The last two columns stand for columns added later: readers must tolerate them.
cat > "$R/branch.csv" <<'EOF'
branch,step,theta_deg,gamma_deg,kappa_hat_lids,K_hat_lids,K_hat_medial,kappa_hat_medial,M_hat,M_hat_tft,M_hat_qiu,E_stretch,E_bend,E_pV,E_hands,E_cm,E_total,Rx,Ry,lambda,A,neg,n_eig,eig1,eig2,newton_iter,ds_deg,residual,wall_s,N_z,future_col
fundamental,0,0,0,0,0,0,0,0,0,0,0.1,0.005,-1.4,0,0,-1.295,1.09,1.09,0,0,0,2,0.002,0.004,0,0,1e-15,1.0,0.05,7
fundamental,1,2,1.9,0.0102,0.01,0.009,0.0091,0.031,0.0314,0.0315,0.1,0.005,-1.4,0,0,-1.295,1.09,1.09,0,0,0,2,0.0018,0.004,3,2,1e-15,1.5,0.04,7
fundamental,2,4,3.9,0.0204,0.02,0.019,0.0194,0.062,0.0628,0.063,0.1,0.005,-1.4,0,0,-1.295,1.09,1.09,0,0,0,2,0.0014,0.0039,3,2,1e-15,2.0,0.03,7
fundamental,3,6,5.9,0.031,0.03,0.029,0.0299,0.093,0.094,0.095,0.1,0.005,-1.4,0,0,-1.295,1.09,1.09,0,0,0,2,0.001,0.0038,3,2,1e-15,2.5,0.02,7
fundamental,4,8,7.9,0.0417,0.04,0.039,0.0406,0.124,0.125,0.127,0.1,0.005,-1.4,0,0,-1.295,1.09,1.09,0,0,0,2,0.0006,0.0037,3,2,1e-15,3.0,0.01,7
fundamental,5,10,9.9,0.0526,0.05,0.049,0.0515,0.154,0.156,0.159,0.1,0.005,-1.4,0,0,-1.295,1.09,1.09,0,0,0,2,0.0002,0.0036,3,2,1e-15,3.5,0.001,7
fundamental,6,12,11.9,0.0638,0.06,0.059,0.0627,0.185,0.18,0.19,0.1,0.005,-1.4,0,0,-1.295,1.09,1.09,0,0,1,2,-0.0001,0.0035,4,2,1e-15,4.0,0,7
b1,7,12.1,12,0.0646,0.0607,0.0597,0.0635,0.186,0.181,0.191,0.1,0.005,-1.4,0,0,-1.295,1.09,1.09,0.5,0.002,0,2,0.0001,0.0035,9,0.1,1e-15,5.0,0,7
b1,8,14,13.9,0.0753,0.07,0.069,0.0741,0.2,0.19,0.21,0.1,0.005,-1.4,0,0,-1.295,1.09,1.09,0.5,0.004,0,2,0.0002,0.0034,5,2,1e-15,5.5,0,7
b1,9,16,15.9,0.087,0.08,0.079,0.0858,0.21,0.2,0.22,0.1,0.005,-1.4,0,0,-1.295,1.09,1.09,0.48,0.006,0,1,0.0003,0,5,2,1e-15,6.0,0,7
EOF
cat > "$R/events.json" <<'EOF'
[{"id": 1, "kind": "bifurcation", "classification": "wrinkling", "theta_deg": 12.05,
  "K_hat_lids": 0.061, "K_hat_medial": 0.06, "M_hat": 0.185, "eigenvalues": [-1e-6, 0.0035],
  "mode": {"z_center_over_L": 0.5, "angular_extent_deg": 40, "axial_wavelength": 0.5},
  "file": "modes/event_01.vtu", "switch": {"found": true}}]
EOF
cat > "$R/pressure.csv" <<'EOF'
step,p,p_hat0,p_hat,R,L,eps_thth,eps_zz,E_total,iterations,frms
1,0.05,0.05,0.052,1.0418,4.0418,0.0418,0.0104,-0.6,6,1e-15
2,0.1,0.1,0.1087,1.0872,4.0966,0.0872,0.0242,-1.4,5,1e-15
EOF
# Three hoops of four vertices (phi0 = -90, 0, 90, 180 deg) at z = 0, 1, 2; the mode is a
# unit radial push of the innermost vertex of the middle hoop.
cat > "$R/modes/event_01.vtu" <<'EOF'
<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian">
  <UnstructuredGrid>
    <Piece NumberOfPoints="12" NumberOfCells="16">
      <PointData>
        <DataArray type="Int32" Name="lid" format="ascii">0 0 0 0 0 0 0 0 0 0 0 0</DataArray>
        <DataArray type="Int32" Name="ring" format="ascii">0 0 0 0 1 1 1 1 2 2 2 2</DataArray>
        <DataArray type="Float64" Name="phi0" NumberOfComponents="1" format="ascii">
          -1.5707963267948966 0 1.5707963267948966 3.141592653589793
          -1.5707963267948966 0 1.5707963267948966 3.141592653589793
          -1.5707963267948966 0 1.5707963267948966 3.141592653589793</DataArray>
        <DataArray type="Float64" Name="mode" NumberOfComponents="3" format="ascii">
          0 0 0  0 0 0  0 0 0  0 0 0   0 -1 0  0 0 0  0 0 0  0 0 0   0 0 0  0 0 0  0 0 0  0 0 0
        </DataArray>
        <DataArray type="Float64" Name="mode_magnitude" NumberOfComponents="1" format="ascii">
          0 0 0 0 1 0 0 0 0 0 0 0</DataArray>
        <DataArray type="Float64" Name="displacement" NumberOfComponents="3" format="ascii">
          0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0</DataArray>
      </PointData>
      <Points>
        <DataArray type="Float64" Name="Points" NumberOfComponents="3" format="ascii">
          0 -1 0  1 0 0  0 1 0  -1 0 0   0 -1 1  1 0 1  0 1 1  -1 0 1   0 -1 2  1 0 2  0 1 2  -1 0 2
        </DataArray>
      </Points>
      <Cells>
        <DataArray type="Int32" Name="connectivity" format="ascii">
          0 1 4  1 5 4  1 2 5  2 6 5  2 3 6  3 7 6  3 0 7  0 4 7
          4 5 8  5 9 8  5 6 9  6 10 9  6 7 10  7 11 10  7 4 11  4 8 11</DataArray>
        <DataArray type="Int32" Name="offsets" format="ascii">
          3 6 9 12 15 18 21 24 27 30 33 36 39 42 45 48</DataArray>
        <DataArray type="UInt8" Name="types" format="ascii">5 5 5 5 5 5 5 5 5 5 5 5 5 5 5 5</DataArray>
      </Cells>
    </Piece>
  </UnstructuredGrid>
</VTKFile>
EOF

# ---- per-run plots -------------------------------------------------------------------------
if $PY "$ROOT/tools/plot.py" --quiet "$R" > "$T/out" 2>&1; then ok "plot.py on the synthetic run"
else fail "plot.py on the synthetic run: $(cat "$T/out")"; fi
for f in torque wrinkles eigen nz pressure modes_01; do
    if is_png "$R/$f.png"; then ok "$f.png is a PNG"; else fail "$f.png missing or not a PNG"; fi
done

# ---- theory inside plot.py against closed forms --------------------------------------------
if (cd "$ROOT/tools" && $PY - <<'EOF'
import math, plot
a, p = 0.01, 0.1
assert abs(plot.qiu_kappa_w(0.0, a) / a - 1.320) < 1e-3, plot.qiu_kappa_w(0.0, a) / a
assert abs(plot.tft_M(p / 2, p) - math.pi * p / 2) < 1e-15
assert abs(plot.tft_M(p / 2 * (1 + 1e-9), p) - math.pi * p / 2) < 1e-6
assert abs(plot.tft_M(1e4 * p, p) / (math.pi * p) - 1) < 1e-2
t0 = plot.tft_theta0(0.2, p)          # the force balance it solves, to rounding
assert abs(2 * 0.2 * (math.sin(t0) - t0 * math.cos(t0)) - math.pi * p) < 1e-14
EOF
); then ok "plot.py theory (Qiu p = 0 root 1.320 alpha, TFT continuity and limit)"
else fail "plot.py theory against closed forms"; fi

# ---- which curvature the per-run plots use ---------------------------------------------------
# The fit (K_hat_medial_fit) where branch.csv has it, and then the onset K_w in the same
# definition (the wrinkling event's K_hat_medial_fit, not the summary's central-10% value), so
# that K - K_w is one definition; older runs fall back to K_hat_medial, then to the lids.
if (cd "$ROOT/tools" && $PY - <<'EOF'
import plot
new = {"K_hat_lids": 1, "K_hat_medial": 1, "K_hat_medial_fit": 1}
assert plot.kcol_of(new) == "K_hat_medial_fit"
assert plot.kcol_of({"K_hat_lids": 1, "K_hat_medial": 1}) == "K_hat_medial"
assert plot.kcol_of({"K_hat_lids": 1}) == "K_hat_lids"
assert plot.kcol_of({"M_hat": 1}) is None and plot.kcol_of(None) is None
s = {"results": {"K_hat_w_medial": 0.061}}
ev = [{"classification": "wrinkling", "K_hat_medial": 0.061, "K_hat_medial_fit": 0.066}]
assert plot.onset_K(s, ev, "K_hat_medial_fit") == 0.066
assert plot.onset_K(s, ev, "K_hat_medial") == 0.061
assert plot.onset_K(s, [{"classification": "wrinkling", "K_hat_medial": 0.061}], "K_hat_medial_fit") == 0.061
EOF
); then ok "plot.py: K column (fit, central 10%, lids) and its onset in the same definition"
else fail "plot.py: K column choice"; fi

# A pressure series has one alpha per run (at its pressurized R): beyond three, onset.png
# draws one theory curve, at the median alpha, and Qiu's value at each run's own alpha.
mkdir -p "$T/series"
if (cd "$ROOT/tools" && $PY - "$T/series" <<'EOF'
import sys, plot
rows = [{"case": "s", "p_hat": p, "alpha": a, "K_w_medial": p / 2 + 2 * a, "K_w_lids": None,
         "M_w": 1.6 * p} for p, a in ((0.013, 0.00242), (0.026, 0.00240), (0.09, 0.00227),
                                       (0.13, 0.00220), (0.19, 0.00212))]
w = []
assert plot.plot_onsets(rows, sys.argv[1], w) is None
assert len(w) == 1 and w[0].endswith("onset.png"), w
EOF
) && is_png "$T/series/onset.png"; then ok "plot.py across five runs of five alphas: onset.png"
else fail "plot.py onset.png over five alphas"; fi

BIN=${TP_BIN:-$ROOT/build/tubepath}
if [ -x "$BIN" ] && "$BIN" theory --p_hat 0.1 --alpha 0.0183486 --json > "$T/th.json" 2>/dev/null; then
    if (cd "$ROOT/tools" && $PY - "$T/th.json" <<'EOF'
import json, sys, plot
on = json.load(open(sys.argv[1]))["onset"]
k = plot.qiu_kappa_w(0.1, 0.0183486)
assert abs(k / on["qiu_kappa_w"] - 1) < 1e-12, (k, on["qiu_kappa_w"])
assert abs(plot.qiu_M(k / (1 + k), 0.1, 0.0183486) / on["qiu_M_w"] - 1) < 1e-12
EOF
    ); then ok "plot.py's Qiu onset equals tubepath theory's"
    else fail "plot.py's Qiu onset differs from tubepath theory's"; fi
else
    echo "skip: no usable tubepath binary for the theory cross-check"
fi

# The program's threads (src/cli/main.c): with OMP_WAIT_POLICY unset it runs itself again with
# passive waiting (libgomp reads the variable only when it loads); a value set is kept; the
# OpenMP and OpenBLAS counts are those asked for.
if [ -x "$BIN" ]; then
    v1=$(env -u OMP_WAIT_POLICY OMP_NUM_THREADS=2 OPENBLAS_NUM_THREADS=1 "$BIN" version | sed -n 2p)
    v2=$(OMP_WAIT_POLICY=active OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=2 "$BIN" version | sed -n 2p)
    if [ "$v1" = "threads: OpenMP 2 (OMP_WAIT_POLICY passive), OpenBLAS 1" ] \
       && [ "$v2" = "threads: OpenMP 1 (OMP_WAIT_POLICY active), OpenBLAS 2" ]; then
        ok "threads: passive waiting where OMP_WAIT_POLICY is unset, a set value kept"
    else fail "threads: version reports '$v1' and '$v2'"; fi
fi

# ---- a real bending run: profiles/ on disk, ry.png and the curvature maps -------------------
# L = 3 R0, edge 0.3 R0 (13 rings of 20): the wrinkling bifurcation at step 12, the switch onto
# b1, 15 steps in about 5 s. Its states (event_01_switched, state_final) carry
# gaussian_curvature.
B="$T/bend"
if [ -x "$BIN" ]; then
    cat > "$T/bend.ini" <<EOF
[geometry]
L_over_R0 = 3
[mesh]
edge = 0.3
[material]
alpha = 0.03
[pressure]
p_hat = 0.1
steps = 2
[protocol]
scene = bend
ds0 = 2
ds_max = 2
max_steps = 15
[analysis]
nev = 1
event_tol = 1e-3
[output]
dir = $B
EOF
    if OMP_NUM_THREADS=1 "$BIN" run "$T/bend.ini" --quiet > "$T/out" 2>&1; then
        ok "a small bending run"
        # Against the run's own numbers:
        #  - row_0000.csv has the columns ring, s, K_hat, R_y and one line per ring
        #    (summary.json mesh.rings), rings 0.., s[0] = 0 and s increasing; every row of
        #    branch.csv has its row_NNNN.csv, and profiles.writes counts two files a row;
        #  - the last row's K_hat averaged over the central rings (tp_geom_axis: |i - (n-1)/2|
        #    <= 0.1 (n-1)/2, interior) is branch.csv's K_hat_medial: the same doubles, printed
        #    with %.17g both ways, so 1e-12;
        #  - spectrum_0000.csv has f, wavelength, power at bins j = 1 .. nfft/2, nfft = 4 m with
        #    m the rings with s in [0.1 S, 0.9 S], f_j = j / (nfft ds), ds = (s_last - s_first)
        #    / (m - 1) over those rings: f_1 to 1e-12 relative (the same s, round-tripped), and
        #    f_j = j f_1, f wavelength = 1 to 1e-14 (a few roundings).
        if $PY - "$B" <<'PYEOF'
import csv, json, os, sys
R = sys.argv[1]
s = json.load(open(f"{R}/summary.json"))
br = list(csv.DictReader(open(f"{R}/branch.csv")))
prof = lambda k: list(csv.DictReader(open(f"{R}/profiles/row_{k:04d}.csv")))
p0 = prof(0)
assert list(p0[0].keys()) == ["ring", "s", "K_hat", "R_y"], list(p0[0].keys())
assert len(p0) == s["mesh"]["rings"], (len(p0), s["mesh"]["rings"])
assert [int(r["ring"]) for r in p0] == list(range(len(p0)))
sv = [float(r["s"]) for r in p0]
assert sv[0] == 0 and all(b > a for a, b in zip(sv, sv[1:]))
have = sorted(x for x in os.listdir(f"{R}/profiles") if x.startswith("row_"))
assert have == [f"row_{k:04d}.csv" for k in range(len(br))], have
assert s["counters"]["profiles.writes"] == 2 * len(br), s["counters"]["profiles.writes"]
pl = prof(len(br) - 1)
n = len(pl)
c = (n - 1) / 2
cen = [float(r["K_hat"]) for i, r in enumerate(pl) if abs(i - c) <= 0.1 * c + 1e-12 and 0 < i < n - 1]
K = sum(cen) / len(cen)
assert abs(K / float(br[-1]["K_hat_medial"]) - 1) < 1e-12, (K, br[-1]["K_hat_medial"])
sp = list(csv.DictReader(open(f"{R}/profiles/spectrum_0000.csv")))
assert list(sp[0].keys()) == ["f", "wavelength", "power"]
reg = [x for x in sv if 0.1 * sv[-1] <= x <= 0.9 * sv[-1]]
m = len(reg)
assert len(sp) == 2 * m, (len(sp), m)
f1 = (m - 1) / (4 * m * (reg[-1] - reg[0]))
assert abs(float(sp[0]["f"]) / f1 - 1) < 1e-12, (sp[0]["f"], f1)
for j, r in enumerate(sp, start=1):
    f, w, P = float(r["f"]), float(r["wavelength"]), float(r["power"])
    assert abs(f / (j * float(sp[0]["f"])) - 1) < 1e-14 and abs(f * w - 1) < 1e-14 and P >= 0
PYEOF
        then ok "profiles/: columns, nring rows, a file per row, K_hat against branch.csv, spectrum grid"
        else fail "profiles/ content"; fi
        if $PY "$ROOT/tools/plot.py" --quiet "$B" > "$T/out" 2>&1; then
            for f in ry curvature_event_01_switched curvature_state_final; do
                if is_png "$B/$f.png"; then ok "bending run: $f.png is a PNG"
                else fail "bending run: $f.png missing or not a PNG"; fi
            done
        else fail "plot.py on the bending run: $(cat "$T/out")"; fi
    else fail "the small bending run: $(cat "$T/out")"; fi
else
    echo "skip: no usable tubepath binary for the bending run (profiles, ry.png, curvature maps)"
fi

# ---- progress lines on a terminal ------------------------------------------------------------
# The same run on a pseudo-terminal (script(1), util-linux): the bending progress line (bend.c,
# "~N s left") and, during the switch, the relaxation's (tube_ops.c, "relax: L-BFGS iteration 1",
# shown at once, then at most once a second); on a pipe neither, the log lines alone.
if [ -x "$BIN" ] && command -v script > /dev/null 2>&1 && script -qec true /dev/null > /dev/null 2>&1; then
    sed "s|^dir = .*|dir = $T/bend_pty|" "$T/bend.ini" > "$T/bend_pty.ini"
    if script -qec "OMP_NUM_THREADS=1 '$BIN' run '$T/bend_pty.ini'" /dev/null > "$T/pty.out" 2>&1 \
       && grep -q ' s left' "$T/pty.out" && grep -q 'relax: L-BFGS iteration 1 ' "$T/pty.out"; then
        ok "on a terminal: the bending and relaxation progress lines"
    else fail "on a terminal: no progress lines in $(tr '\r' '\n' < "$T/pty.out" | head -5)"; fi
    sed "s|^dir = .*|dir = $T/bend_pipe|" "$T/bend.ini" > "$T/bend_pipe.ini"
    if OMP_NUM_THREADS=1 "$BIN" run "$T/bend_pipe.ini" > "$T/pipe.out" 2>&1 \
       && grep -q 'relax: .* L-BFGS iterations' "$T/pipe.out" \
       && ! grep -q -e ' s left' -e 'relax: L-BFGS iteration' "$T/pipe.out"; then
        ok "on a pipe: log lines, no progress lines"
    else fail "on a pipe: progress lines, or no relaxation log line"; fi
else
    echo "skip: no tubepath binary, or no script(1) with a pseudo-terminal, for the progress lines"
fi

# ---- corrupt and missing inputs ------------------------------------------------------------
expect_error() { # name dir pattern
    if $PY "$ROOT/tools/plot.py" --quiet "$2" > "$T/err" 2>&1; then
        fail "$1: exit status 0"
    elif grep -q "$3" "$T/err"; then ok "$1: non-zero exit, message names $3"
    else fail "$1: message does not name $3: $(cat "$T/err")"; fi
}
cp -r "$R" "$T/bad1"
sed -i '4s/,0.062,/,/' "$T/bad1/branch.csv"
expect_error "short row in branch.csv" "$T/bad1" "bad1/branch.csv"
cp -r "$R" "$T/bad2"
sed -i '5s/,0.093,/,zero,/' "$T/bad2/branch.csv"
expect_error "non-number in branch.csv" "$T/bad2" "bad2/branch.csv"
cp -r "$R" "$T/bad3"
rm "$T/bad3/summary.json"
expect_error "missing summary.json" "$T/bad3" "bad3/summary.json"
cp -r "$R" "$T/bad4"
printf '[{"id": 1,' > "$T/bad4/events.json"
expect_error "truncated events.json" "$T/bad4" "bad4/events.json"
if [ -d "$B/profiles" ]; then
    cp -r "$B" "$T/bad5"
    last=$(ls "$T/bad5/profiles" | grep '^row_' | tail -1)
    sed -i '3s/.*/1,0.1/' "$T/bad5/profiles/$last"
    expect_error "short row in a profile" "$T/bad5" "bad5/profiles/$last"
fi

# ---- across runs ---------------------------------------------------------------------------
R2="$T/run2"
mkdir -p "$R2"
sed -e 's/"p_hat": 0.1,/"p_hat": 0.2,/' -e 's/"K_hat_w_medial": 0.06/"K_hat_w_medial": 0.11/' \
    -e 's/"tft_K_hat_w": 0.05/"tft_K_hat_w": 0.1/' \
    "$R/summary.json" > "$R2/summary.json"
cp "$R/pressure.csv" "$R2/"
mkdir -p "$T/across"
if $PY "$ROOT/tools/plot.py" --quiet --out "$T/across" "$R" "$R2" > "$T/out" 2>&1 \
   && is_png "$T/across/onset.png"; then ok "plot.py across runs: onset.png"
else fail "plot.py across runs: $(cat "$T/out")"; fi
# R3: wrinkling -> multi-wavelength -> kink. b1's rows before the fold (event 2, theta 6.2)
# carry lambda 0.31 0.29 0.30 0.28 0.27 and a 0 (no ripple: left out); the fold's detecting
# row (theta 6.1 < 6.2, past the fold) is told by its neg 1, and its lambda 0.9 would move the
# median to 0.295: lambda_sin = 0.29 exactly, n = 5, A_sin_end = 0.019 (the 0.27 row's).
R3="$T/run3"
mkdir -p "$R3"
sed -e 's/"p_hat": 0.1,/"p_hat": 0.05,/' -e 's/"stop": "[^"]*"/"stop": "the surface intersects itself"/' \
    "$R/summary.json" > "$R3/summary.json"
cat > "$R3/branch.csv" <<'EOF'
branch,step,theta_deg,lambda,A,neg
fundamental,0,0,0,0,0
fundamental,1,1,0,0,0
fundamental,2,2,0,0,0
fundamental,3,3.1,0.2,0.0001,2
b1,3,3.5,0.31,0.004,0
b1,4,4,0.29,0.008,0
b1,5,4.5,0.30,0.012,0
b1,6,5,0.28,0.015,0
b1,7,5.5,0.27,0.019,0
b1,8,5.9,0,0,0
b1,9,6.1,0.9,0.03,1
b2,9,6.5,1.5,0.035,0
b2,10,7,1.6,0.04,0
b2,11,7.4,1.7,0.045,1
b3,11,7.9,0.8,0.06,0
EOF
cat > "$R3/events.json" <<'EOF'
[{"id": 1, "kind": "bifurcation", "branch_index": 0, "classification": "wrinkling",
  "theta_deg": 3.05, "switch": {"found": true}},
 {"id": 2, "kind": "fold", "branch_index": 1, "classification": "multi-wavelength",
  "theta_deg": 6.2, "switch": {"found": true}},
 {"id": 3, "kind": "fold", "branch_index": 2, "classification": "kink",
  "theta_deg": 7.5, "switch": {"found": true}},
 {"id": 4, "kind": "self-intersection", "classification": "self-intersection", "theta_deg": 7.9}]
EOF
# R4: wrinkling -> kink (a runaway), branch.csv without neg: the bifurcation at theta 5.25 cuts
# b1 by theta, leaving 0.6 0.4 0.5 (median 0.5, A_sin_end 0.009; with the row at 5.4 it
# would be 0.45 and 0.012).
R4="$T/run4"
mkdir -p "$R4"
STOP4="the tube kinked (no stable state near the branch; the branch beyond is unstable)"
sed -e 's/"p_hat": 0.1,/"p_hat": 0.15,/' -e "s/\"stop\": \"[^\"]*\"/\"stop\": \"$STOP4\"/" \
    "$R/summary.json" > "$R4/summary.json"
cat > "$R4/branch.csv" <<'EOF'
branch,step,theta_deg,lambda,A
fundamental,0,0,0,0
fundamental,1,2,0,0
fundamental,2,4.2,0,0
b1,2,4.5,0.6,0.003
b1,3,4.8,0.4,0.006
b1,4,5.1,0.5,0.009
b1,5,5.4,0.35,0.012
EOF
cat > "$R4/events.json" <<'EOF'
[{"id": 1, "kind": "bifurcation", "branch_index": 0, "classification": "wrinkling",
  "theta_deg": 4.1, "switch": {"found": true}},
 {"id": 2, "kind": "bifurcation", "branch_index": 1, "classification": "kink",
  "theta_deg": 5.25, "switch": {"found": false, "runaway": true}}]
EOF
# R5: the synthetic run stopped at a folded innermost line with no event classified kink.
R5="$T/run5"
cp -r "$R" "$R5"
sed -i 's/"stop": "[^"]*"/"stop": "the innermost line folded (kink): the model is not physical beyond it"/' \
    "$R5/summary.json"
rm -f "$T/across/wavelength.png"
if $PY "$ROOT/tools/collect.py" --quiet --out "$T/across" "$R" "$R2" "$R3" "$R4" "$R5" > "$T/out" 2>&1; then
    if $PY - "$T/across/sweep.csv" <<'EOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
assert len(rows) == 5, len(rows)
assert float(rows[1]["p_hat"]) == 0.2                      # the second run, as written
assert abs(float(rows[1]["rel_K_medial_vs_tft"]) - 0.1) < 1e-12   # (0.11 - 0.1) / 0.1
assert abs(float(rows[0]["rel_K_medial_vs_tft"]) - 0.2) < 1e-12, rows[0]["rel_K_medial_vs_tft"]
assert rows[0]["stop"] == "protocol.max_steps reached, as asked"
assert float(rows[0]["qiu_K_hat_w"]) > 0 and rows[0]["status"] == "completed"
# the wrinkled branches: medians of the very doubles in branch.csv, so ==
got = [(r["lambda_sin"], r["lambda_sin_n"], r["A_sin_end"]) for r in rows]
want = [("0.5", "3", "0.006"), ("", "", ""), ("0.29", "5", "0.019"), ("0.5", "3", "0.009"),
        ("0.5", "3", "0.006")]
assert got == want, got
assert float(rows[0]["lambda_sw"]) == 0.85 * 1.09, rows[0]["lambda_sw"]   # per R, times R
got = [(r["states"], r["mws_before_kink"]) for r in rows]
want = [("wrinkling", ""), ("", ""), ("wrinkling>multi-wavelength>kink>self-intersection", "1"),
        ("wrinkling>kink", "0"), ("wrinkling", "0")]
assert got == want, got
EOF
    then ok "collect.py: sweep.csv rows, relative differences, lambda_sin, states, mws_before_kink"
    else fail "collect.py: sweep.csv content"; fi
    if is_png "$T/across/wavelength.png"; then ok "collect.py: wavelength.png is a PNG"
    else fail "collect.py: wavelength.png missing or not a PNG"; fi
else fail "collect.py: $(cat "$T/out")"; fi
# A corrupt branch.csv (bad1: a short row) and a found switch without branch.csv: each named,
# its run left out, the others collected, exit status 2.
R6="$T/nobranch"
cp -r "$R" "$R6"
rm "$R6/branch.csv"
mkdir -p "$T/across2"
$PY "$ROOT/tools/collect.py" --quiet --out "$T/across2" "$R" "$T/bad1" "$R6" > "$T/out" 2>&1
rc=$?
if [ $rc -eq 2 ] && grep -q "bad1/branch.csv" "$T/out" && grep -q "nobranch/branch.csv: missing" "$T/out" \
   && [ "$(wc -l < "$T/across2/sweep.csv")" -eq 2 ]; then
    ok "collect.py: corrupt and missing branch.csv named, those runs left out, exit 2"
else fail "collect.py with a bad branch.csv: exit $rc: $(cat "$T/out")"; fi

# ---- sweep --slurm (dry) -------------------------------------------------------------------
printf '[protocol]\nscene = pressurize\n' > "$T/c.ini"
if $PY "$ROOT/tools/sweep" "$T/c.ini" pressure.p_hat=0.02,0.04,0.06 mesh.edge=0.2,0.3 \
       --slurm "$T/s.slurm" --out "$T/sw" --bin /bin/true > "$T/out" 2>&1 \
   && grep -qx '#SBATCH --array=1-6' "$T/s.slurm" && [ "$(wc -l < "$T/s.slurm.tasks")" -eq 6 ] \
   && grep -q 'output.dir=.*/sw/c_pressure.p_hat_0.06_mesh.edge_0.3' "$T/s.slurm.tasks" \
   && [ "$(ls "$T/sw")" = "logs" ] && sh -n "$T/s.slurm"; then
    ok "sweep --slurm: 6-task array script and index, nothing run"
else fail "sweep --slurm: $(cat "$T/out")"; fi
if $PY "$ROOT/tools/sweep" "$T/c.ini" pressure.p_hat --slurm "$T/x.slurm" > "$T/out" 2>&1; then
    fail "sweep accepted KEY without values"
else ok "sweep rejects KEY without values"; fi

# ---- tp_cmd_plot ---------------------------------------------------------------------------
if command -v gcc > /dev/null 2>&1; then
    mkdir -p "$T/inst/bin" "$T/inst/share/tubepath"
    ln -s "$ROOT/tools" "$T/inst/share/tubepath/tools"
    printf '#include "cli/cli.h"\nint main(int c, char **v) { return tp_cmd_plot(c - 1, v + 1); }\n' \
        > "$T/drv.c"
    if gcc -std=c11 -Wall -Wextra -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE -I"$ROOT/src" \
           "$T/drv.c" "$ROOT/src/cli/cmd_plot.c" -o "$T/inst/bin/drv" 2> "$T/out"; then
        rm -f "$R2"/*.png
        if (unset TUBEPATH_TOOLS; "$T/inst/bin/drv" plot --quiet "$R2") && is_png "$R2/pressure.png"
        then ok "tp_cmd_plot via ../share/tubepath/tools"; else fail "tp_cmd_plot via share/"; fi
        TUBEPATH_TOOLS="$ROOT/tools" "$T/inst/bin/drv" plot --quiet "$T/bad1" 2> /dev/null
        rc=$?
        if [ $rc -eq 2 ]; then ok "tp_cmd_plot passes plot.py's exit status (2)"
        else fail "tp_cmd_plot returned $rc for a corrupt run, expected 2"; fi
        TUBEPATH_TOOLS="$T/nowhere" "$T/inst/bin/drv" plot "$R2" 2> /dev/null
        rc=$?
        if [ $rc -eq 1 ]; then ok "tp_cmd_plot: bad TUBEPATH_TOOLS fails with 1"
        else fail "tp_cmd_plot returned $rc for a bad TUBEPATH_TOOLS"; fi
    else fail "cmd_plot.c does not compile: $(cat "$T/out")"; fi
else
    echo "skip: no gcc for the tp_cmd_plot driver"
fi

if [ $FAILS -eq 0 ]; then echo "test_tools.sh: all checks passed"; exit 0; fi
echo "test_tools.sh: $FAILS check(s) failed"
exit 1
