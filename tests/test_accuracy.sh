#!/bin/sh
# test_accuracy.sh - tools/accuracy's analysis and orchestration, on synthetic run directories
# and a stand-in tubepath written here (no real run: a few seconds in all).
#
# The synthetic runs follow exact power laws in the mesh size h (= mesh.edge_mean = mesh.edge):
#   K_w_medial = 0.08 + 0.05 h^2,  K_w_lids = 0.09 + 0.08 h^2,  M_w = 0.24 + 0.1 h^2,
#   lambda_sin = 0.9 + 0.5 h^2,     K_mws_medial = 0.12 + 0.1 h^2,
# written with 17 significant digits. Checks:
#  - from three levels (h = 0.14, 0.1, 0.07: unequal ratios 1.4, 1.43) the observed order is 2
#    and the limits are the constants: the order solves a monotone equation by bisection to
#    rounding, the data carry ~1e-17 relative rounding, amplified by 1/(ratio^2 - 1) ~ 1 and by
#    the conditioning of p ~ 1/|d21| ~ 1e3: errors ~1e-13, so 1e-9 on limits and 1e-6 on p are
#    safe yet would catch any wrong formula (a first-order or a p = 2 shortcut on the wrong
#    pair is off by ~1e-3);
#  - the estimated error of an exactly quadratic limit is ~0 (< 1e-9); oscillating levels are
#    not extrapolated (the finest value, the range as its error, no recommendation: the
#    error bound of every run, |v - f0| + range, exceeds 1%);
#  - a failed run and a run without summary.json are rows with their status, excluded from
#    the extrapolation (3 levels, not 5);
#  - the recommendation: largest error over K_w_medial, M_w against the limit is 2.5%/1.225%/
#    0.625%/0.306% at h = 0.2/0.14/0.1/0.07 (K_w_medial dominates: 0.05 h^2/0.08 against
#    0.1 h^2/0.24), so 1% picks e0.1 (25 s); 0.5% picks the loose-ftol run at h = 0.07 (45 s,
#    error 0.306% + 2.5e-5) over the tight one (60 s); 0.1% is met by none and the edge needed
#    is h with 0.05 h^2 = 0.001 x 0.08, h = 0.04 (M_w would need 0.049): 1e-9 relative;
#  - the solver error of the loose-ftol run against the tight run at its mesh is 2e-6/K exactly
#    (1e-9 relative to it), and its error against Qiu's K_w is (K - 0.073398)/0.073398;
#  - pareto.png is a PNG; accuracy.md states the recommendation and, for two levels, that
#    p = 2 is assumed, for one level that there is no extrapolation;
#  - the run mode with a stand-in tubepath: the planned runs (3 edges + 1 looser ftol), their
#    --set arguments, the limits from what it wrote; a failing run gives exit 1 with the run
#    reported; an existing --out exits 2 untouched, --force moves it to DIR.old.1; a run whose
#    input tubepath rejects (exit 2) stops the study (exit 2, the other runs not started);
#  - bad arguments (non-number, edge >= 1, a value twice, --jobs 0, a ladder key in --set, an
#    unknown key, no case file) exit 2 and create nothing; --dry-run prints the commands only.
# Exit status 0 when every check passes; each failure is printed.
set -u
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PY=/usr/bin/python3
ACC="$ROOT/tools/accuracy"
T=$(mktemp -d "${TMPDIR:-/tmp}/tp_accuracy.XXXXXX")
[ -n "${TP_TEST_KEEP:-}" ] || trap 'rm -rf "$T"' EXIT INT TERM
export MPLCONFIGDIR="$T/mpl" PYTHONDONTWRITEBYTECODE=1
FAILS=0
fail() { echo "FAIL: $*"; FAILS=$((FAILS + 1)); }
ok() { echo "ok:   $*"; }

if ! $PY -c 'import matplotlib' 2>/dev/null; then
    echo "FAIL: $PY lacks matplotlib (tools/install-deps.sh installs it)"; exit 1
fi
is_png() {
    [ -f "$1" ] && [ "$(head -c 8 "$1" | od -An -tx1 | tr -d ' \n')" = "89504e470d0a1a0a" ]
}
# jget FILE EXPR: a Python expression over the JSON document d.
jget() { $PY -c "import json,sys; d=json.load(open(sys.argv[1])); print($2)" "$1"; }
# close A B TOL: |A - B| <= TOL.
close() { awk -v a="$1" -v b="$2" -v t="$3" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(d <= t) }'; }
# csvget FILE RUN COLUMN
csvget() {
    $PY -c "import csv,sys; r=[x for x in csv.DictReader(open(sys.argv[1])) if x['run']==sys.argv[2]]; print(r[0][sys.argv[3]] if r else 'missing')" "$1" "$2" "$3"
}

# ---- the synthetic run directory (summary.json and events.json as src/run writes them) ----
cat > "$T/mkrun.sh" <<'EOF'
# mkrun DIR EDGE FTOL EVTOL DS DK WALL STATUS [MWS]: a bending run at mesh size EDGE whose
# quantities follow the power laws of the test's header, shifted by DK (solver error).
# STATUS "failed" writes a failed run without results; MWS "no" leaves out the MWS event.
mkrun() {
    d=$1 e=$2 f=$3 t=$4 s=$5 dk=$6 w=$7 st=$8 mws=${9:-yes}
    mkdir -p "$d/modes" "$d/states"
    eval "$(awk -v e="$e" -v dk="$dk" 'BEGIN {
        printf "km=%.17g kl=%.17g m=%.17g lam=%.17g kw=%.17g\n", 0.08 + 0.05*e*e + dk,
            0.09 + 0.08*e*e + dk, 0.24 + 0.1*e*e + dk, 0.9 + 0.5*e*e + dk, 0.12 + 0.1*e*e + dk }')"
    if [ "$st" = failed ]; then
        res='"events": 0, "steps": 3'
        tail=', "error": "newton: the corrector did not converge"'
        printf '[]\n' > "$d/events.json"
    else
        res="\"K_hat_w_medial\": $km, \"K_hat_w_lids\": $kl, \"M_hat_w\": $m, \"theta_onset_deg\": 19.5, \"events\": 2, \"steps\": 30"
        tail=''
        ev2=''
        [ "$mws" = yes ] && ev2=", {\"id\": 2, \"kind\": \"bifurcation\", \"branch\": \"switched\", \"branch_index\": 1, \"theta_deg\": 24, \"K_hat_lids\": $kw, \"K_hat_medial\": $kw, \"kappa_hat_lids\": 0.14, \"kappa_hat_medial\": 0.14, \"M_hat\": 0.26, \"neg_before\": 0, \"neg_after\": 1, \"multiplicity\": 1, \"eigenvalues\": [-1e-6, 1e-5], \"switch\": {\"found\": true, \"theta_deg\": 24.5, \"M_hat\": 0.259, \"torque_drop\": 0.004, \"lambda\": 1.3, \"A\": 0.03}, \"classification\": \"multi-wavelength\"}"
        cat > "$d/events.json" <<EOJ
[{"id": 1, "kind": "bifurcation", "branch": "fundamental", "branch_index": 0, "theta_deg": 19.5,
  "theta_bracket_deg_lo": 19.5, "theta_bracket_deg_hi": 19.50001, "location_evaluations": 9,
  "gamma_deg": 19.3, "kappa_hat_lids": 0.1, "K_hat_lids": $kl, "K_hat_medial": $km,
  "kappa_hat_medial": 0.09, "M_hat": $m, "neg_before": 0, "neg_after": 2, "multiplicity": 2,
  "eigenvalues": [1e-9, 2e-8, 1e-5, 7e-5],
  "mode": {"z_center_over_L": 0.5, "z_width_over_L": 0.07, "phi_peak_deg": -90,
           "angular_extent_deg": 22, "axial_wavelength": $lam, "axial_wavenumber": 7.0,
           "multi_wavelength": false},
  "file": "modes/event_01.vtu",
  "switch": {"found": true, "theta_deg": 20, "energy_below_known_branch": 1e-10,
             "M_hat": 0.25, "torque_drop": -0.02, "lambda": $lam, "A": 0.009},
  "classification": "wrinkling",
  "theory": {"tft_K_hat_w": 0.04, "tft_M_hat_w": 0.12566370614359174,
             "tft_nc_K_hat_w": 0.08, "qiu_kappa_hat_w": 0.0792121, "qiu_K_hat_w": 0.073398,
             "qiu_M_hat_w": 0.241641}}$ev2]
EOJ
    fi
    cat > "$d/summary.json" <<EOJ
{"program": "tubepath", "case": "synthetic", "case_file": "synthetic.ini",
 "keys": {"geometry.L_over_R0": 6, "mesh.edge": $e, "mesh.nvert": 0, "material.alpha": 0.02,
          "pressure.p_hat": 0.08, "protocol.scene": "bend", "protocol.ds0": $s,
          "protocol.ds_min": 0.0001, "protocol.ds_max": $s, "solver.ftol": $f,
          "solver.xtol": 1e-10, "analysis.event_tol": $t, "output.dir": "$d"},
 "warnings": [], "threads": 1,
 "mesh": {"vertices": 1000, "triangles": 1996, "edges": 2994, "hinges": 2994, "rings": 31,
          "per_ring": 32, "edge_mean": $e, "edge_ratio": 1.4, "angle_min_deg": 45,
          "body_edge_ratio": 1.0, "body_angle_min_deg": 59.8, "align": "circumferential"},
 "results": {"p_hat": 0.0871, "R_pressurized": 1.089, "L_pressurized": 6.1,
             "theory": {"alpha": 0.0183, "tft_K_hat_w": 0.04, "tft_M_hat_w": 0.12566370614359174,
                        "qiu_kappa_hat_w": 0.0792121, "qiu_K_hat_w": 0.073398,
                        "qiu_M_hat_w": 0.241641, "lambda_sw": 0.888577},
             $res},
 "stop": "protocol.max_steps reached", "wall_seconds": $w, "peak_memory_MB": 40,
 "status": "$st"$tail,
 "counters": {"hess.factor": 120, "newton.iter": 14, "cont.corrector_iter": 250,
              "cont.steps": 30, "eigs.calls": 31},
 "timers": {"cont.step": 1.0}}
EOJ
}
EOF
. "$T/mkrun.sh"

# ---- analysis of existing runs ------------------------------------------------------------
R="$T/study/runs"
mkrun "$R/e0.2" 0.2 1e-9 1e-6 1 0 5 failed
mkrun "$R/e0.14" 0.14 1e-9 1e-6 1 0 10 completed
mkrun "$R/e0.1" 0.1 1e-9 1e-6 1 0 25 completed
mkrun "$R/e0.07" 0.07 1e-9 1e-6 1 0 60 completed no
mkrun "$R/e0.07_ftol1e-07" 0.07 1e-7 1e-6 1 2e-6 45 completed
mkrun "$R/e0.07_evtol0.0001" 0.07 1e-9 1e-4 1 1e-5 50 completed
mkdir -p "$R/e0.05" && : > "$R/e0.05/RUNNING"
OUT="$T/study"
"$ACC" --from-runs "$R"/* --targets 0.01,0.005,0.001 > "$T/a.out" 2> "$T/a.err"
rc=$?
[ $rc -eq 0 ] && ok "--from-runs exit 0" || { fail "--from-runs exit $rc"; cat "$T/a.err"; }
J="$OUT/richardson.json"
if [ -f "$J" ]; then
    for q in "K_w_medial 0.08" "K_w_lids 0.09" "M_w 0.24" "lambda_sin 0.9" "lambda_mode 0.9"; do
        set -- $q
        lim=$(jget "$J" "d['quantities']['$1']['limit']")
        close "$lim" "$2" 1e-9 && ok "$1: limit $lim = $2" || fail "$1: limit $lim, expected $2"
        p=$(jget "$J" "d['quantities']['$1']['p']")
        close "$p" 2 1e-6 && ok "$1: order $p = 2" || fail "$1: order $p, expected 2"
    done
    [ "$(jget "$J" "d['quantities']['K_w_medial']['p_observed']")" = True ] \
        && ok "order observed" || fail "order not marked observed"
    n=$(jget "$J" "len(d['quantities']['K_w_medial']['levels'])")
    [ "$n" = 3 ] && ok "failed and unfinished runs excluded (3 levels)" || fail "$n levels, expected 3"
    err=$(jget "$J" "d['quantities']['K_w_medial']['limit_err']")
    close "$err" 0 1e-9 && ok "limit error estimate $err ~ 0" || fail "limit error estimate $err"
    # The MWS: e0.07 has none, so two levels (0.14, 0.1) remain, p = 2 assumed.
    n=$(jget "$J" "len(d['quantities']['K_mws_medial']['levels'])")
    lim=$(jget "$J" "d['quantities']['K_mws_medial']['limit']")
    obs=$(jget "$J" "d['quantities']['K_mws_medial']['p_observed']")
    [ "$n" = 2 ] && [ "$obs" = False ] && close "$lim" 0.12 1e-9 \
        && ok "K_mws from two levels, p = 2 assumed: $lim" || fail "K_mws: $n levels, observed $obs, limit $lim"
    r1=$(jget "$J" "d['recommendations'][0]['run']")
    r2=$(jget "$J" "d['recommendations'][1]['run']")
    r3=$(jget "$J" "d['recommendations'][2]['run']")
    h3=$(jget "$J" "d['recommendations'][2]['needed_mesh_edge']")
    [ "$r1" = e0.1 ] && ok "1%: $r1" || fail "1%: $r1, expected e0.1"
    [ "$r2" = e0.07_ftol1e-07 ] && ok "0.5%: $r2" || fail "0.5%: $r2, expected e0.07_ftol1e-07"
    [ "$r3" = None ] && close "$h3" 0.04 4e-11 && ok "0.1%: none, edge needed $h3" \
        || fail "0.1%: $r3, edge needed $h3 (expected None, 0.04)"
else
    fail "no richardson.json"
fi
C="$OUT/accuracy.csv"
if [ -f "$C" ]; then
    s=$(csvget "$C" e0.2 status); [ "$s" = failed ] && ok "failed run in the table" || fail "e0.2 status '$s'"
    s=$(csvget "$C" e0.05 status)
    case "$s" in "no summary.json"*) ok "unfinished run in the table: $s" ;; *) fail "e0.05 status '$s'" ;; esac
    v=$(csvget "$C" e0.2 K_w_medial); [ "$v" = n/a ] && ok "failed run: K_w n/a" || fail "failed run K_w '$v'"
    er=$(csvget "$C" e0.07_ftol1e-07 err_ref_K_w_medial)
    ex=$(awk 'BEGIN { printf "%.17g", 2e-6 / (0.08 + 0.05 * 0.07 * 0.07) }')
    close "$er" "$ex" 1e-15 && ok "solver error vs reference run $er" || fail "err_ref $er, expected $ex"
    eq=$(csvget "$C" e0.1 err_qiu_K_w_medial)
    ex=$(awk 'BEGIN { printf "%.17g", (0.0805 - 0.073398) / 0.073398 }')
    close "$eq" "$ex" 1e-12 && ok "error vs Qiu $eq" || fail "err_qiu $eq, expected $ex"
    ro=$(csvget "$C" e0.07_ftol1e-07 role); [ "$ro" = ftol ] && ok "role ftol" || fail "role '$ro'"
    fr=$(csvget "$C" e0.07_evtol0.0001 pareto_front); [ "$fr" = no ] && ok "dominated run off the front" || fail "evtol run front '$fr'"
else
    fail "no accuracy.csv"
fi
is_png "$OUT/pareto.png" && ok "pareto.png" || fail "pareto.png missing or not a PNG"
grep -q "e0.1 " "$OUT/accuracy.md" && grep -q "no run meets it" "$OUT/accuracy.md" \
    && ok "accuracy.md states the recommendations" || fail "accuracy.md lacks the recommendations"
grep -q "1% accuracy.*run e0.1 " "$T/a.out" && ok "recommendation printed" || fail "recommendation not printed"

# Two and one successful levels.
"$ACC" --from-runs "$R/e0.14" "$R/e0.1" --out "$T/two" --no-plot > "$T/b.out" 2>&1
lim=$(jget "$T/two/richardson.json" "d['quantities']['K_w_medial']['limit']" 2>/dev/null)
close "${lim:-0}" 0.08 1e-9 && grep -q "p = 2 assumed" "$T/two/accuracy.md" \
    && ok "two levels: limit $lim, p = 2 assumed (said)" || fail "two levels: limit '$lim'"
"$ACC" --from-runs "$R/e0.1" --out "$T/one" --no-plot > "$T/c.out" 2>&1
l1=$(jget "$T/one/richardson.json" "d['quantities']['K_w_medial']['limit']" 2>/dev/null)
[ "$l1" = None ] && grep -q "no extrapolation" "$T/one/accuracy.md" && grep -q "no Richardson limit" "$T/c.out" \
    && ok "one level: no extrapolation, said" || fail "one level: limit '$l1'"

# Oscillating levels (K_w_medial shifted by +0.002 at h = 0.1 only): no order, so no
# extrapolation: the finest value 0.080245 is the limit, the range 0.002255 its error (both
# sums of 17-digit decimals: 1e-12), and no mesh size is predicted.
O="$T/osc/runs"
mkrun "$O/e0.14" 0.14 1e-9 1e-6 1 0 10 completed
mkrun "$O/e0.1" 0.1 1e-9 1e-6 1 0.002 25 completed
mkrun "$O/e0.07" 0.07 1e-9 1e-6 1 0 60 completed
"$ACC" --from-runs "$O"/* --no-plot > "$T/o.out" 2>&1
J="$T/osc/richardson.json"
lim=$(jget "$J" "d['quantities']['K_w_medial']['limit']" 2>/dev/null)
err=$(jget "$J" "d['quantities']['K_w_medial']['limit_err']" 2>/dev/null)
p=$(jget "$J" "d['quantities']['K_w_medial']['p']" 2>/dev/null)
r1=$(jget "$J" "d['recommendations'][0]['run']" 2>/dev/null)
close "${lim:-0}" 0.080245 1e-12 && close "${err:-0}" 0.002255 1e-12 && [ "$p" = None ] && [ "$r1" = None ] \
    && grep -q "oscillate" "$T/osc/accuracy.md" \
    && ok "oscillating levels: limit $lim +- $err, not extrapolated, nothing recommended" \
    || fail "oscillating levels: limit '$lim', error '$err', p '$p', 1% '$r1'"

# ---- the run mode, with a stand-in tubepath -------------------------------------------
FAKE="$T/tubepath"
cat > "$FAKE" <<EOF
#!/bin/sh
. "$T/mkrun.sh"
EOF
cat >> "$FAKE" <<'EOF'
if [ "$1" = help ]; then
    for k in mesh.edge mesh.nvert solver.ftol solver.xtol analysis.event_tol protocol.ds0 \
             protocol.ds_max protocol.theta_max_deg output.dir; do
        echo "$k                 double  1            1        x > 0"
    done
    exit 0
fi
[ "$1" = run ] || exit 2
shift 2
e= f=1e-9 t=1e-6 s=1 o= args="$*"
while [ $# -gt 0 ]; do
    case "$2" in
        mesh.edge=*) e=${2#*=} ;; solver.ftol=*) f=${2#*=} ;; output.dir=*) o=${2#*=} ;;
        protocol.theta_max_deg=999) echo "tubepath: error: bad value" >&2; exit 2 ;;
    esac
    shift 2
done
[ -e "$o" ] && exit 2
mkdir -p "$o" && echo "$args" > "$o/args.txt"
dk=0; [ "$f" = 1e-09 ] || dk=2e-6
if [ "$e" = 0.05 ]; then mkrun "$o" "$e" "$f" "$t" "$s" 0 1 failed; exit 1; fi
mkrun "$o" "$e" "$f" "$t" "$s" "$dk" 1 completed
EOF
chmod +x "$FAKE"
CASE="$T/synthetic.ini"
printf '[protocol]\nscene = bend\n' > "$CASE"
D="$T/run1"
"$ACC" "$CASE" --edges 0.14,0.1,0.07 --ftol 1e-9,1e-7 --set protocol.theta_max_deg=25 \
    --bin "$FAKE" --out "$D" --jobs 2 --no-plot > "$T/d.out" 2>&1
rc=$?
n=$(ls "$D/runs" 2>/dev/null | wc -l)
[ $rc -eq 0 ] && [ "$n" -eq 4 ] && ok "run mode: 4 runs, exit 0" || { fail "run mode: exit $rc, $n runs"; cat "$T/d.out"; }
a=$(cat "$D/runs/e0.07_ftol1e-07/args.txt" 2>/dev/null)
case "$a" in
    *"protocol.theta_max_deg=25"*"mesh.nvert=0 --set mesh.edge=0.07 --set solver.ftol=1e-07 --set solver.xtol=1e-08"*)
        ok "run mode: --set arguments" ;;
    *) fail "run mode: arguments '$a'" ;;
esac
lim=$(jget "$D/richardson.json" "d['quantities']['K_w_medial']['limit']" 2>/dev/null)
close "${lim:-0}" 0.08 1e-9 && ok "run mode: limit $lim" || fail "run mode: limit '$lim'"
[ -f "$D/commands.txt" ] && [ "$(wc -l < "$D/commands.txt")" -eq 4 ] && ok "commands.txt" || fail "commands.txt"
"$ACC" "$CASE" --edges 0.14,0.1 --bin "$FAKE" --out "$D" > "$T/e.out" 2>&1
rc=$?
[ $rc -eq 2 ] && [ ! -e "$D.old.1" ] && [ -f "$D/runs/e0.07/summary.json" ] \
    && ok "existing --out: exit 2, untouched" || fail "existing --out: exit $rc"
"$ACC" "$CASE" --edges 0.1,0.07,0.05 --bin "$FAKE" --out "$D" --force --no-plot > "$T/f.out" 2>&1
rc=$?
s=$(csvget "$D/accuracy.csv" e0.05 status 2>/dev/null)
[ $rc -eq 1 ] && [ -d "$D.old.1/runs" ] && [ "$s" = failed ] \
    && ok "--force moved the old study aside; a failed run: exit 1, status '$s'" \
    || fail "--force / failed run: exit $rc, status '$s'"
n=$(jget "$D/richardson.json" "len(d['quantities']['K_w_medial']['levels'])" 2>/dev/null)
[ "$n" = 2 ] && ok "failed run left out (2 levels)" || fail "$n levels after a failed run"

"$ACC" "$CASE" --edges 0.2,0.1 --set protocol.theta_max_deg=999 --bin "$FAKE" --out "$T/rej" \
    --no-plot > "$T/h.out" 2>&1
rc=$?
s=$(csvget "$T/rej/accuracy.csv" e0.1 status 2>/dev/null)
[ $rc -eq 2 ] && [ "$s" = "not started" ] && ok "input rejected by tubepath: exit 2, the rest not started" \
    || fail "rejected input: exit $rc, e0.1 '$s'"

# ---- bad arguments and --dry-run ----------------------------------------------------------
for bad in "--edges 0.1,abc" "--edges 0.2,1.5" "--edges 0.1,0.1" "--jobs 0" \
           "--set mesh.edge=0.1" "--set bogus.key=1" "--ftol 1e-9 --set solver.ftol=1e-8" \
           "--targets 2" "--criterion K_w"; do
    # shellcheck disable=SC2086
    "$ACC" "$CASE" --edges 0.2,0.1 $bad --bin "$FAKE" --out "$T/bad" > /dev/null 2>&1
    rc=$?
    [ $rc -eq 2 ] && [ ! -e "$T/bad" ] && ok "bad '$bad': exit 2, nothing made" || fail "bad '$bad': exit $rc"
done
"$ACC" "$T/nosuch.ini" --bin "$FAKE" --out "$T/bad" > /dev/null 2>&1
[ $? -eq 2 ] && [ ! -e "$T/bad" ] && ok "no case file: exit 2" || fail "no case file"
"$ACC" "$CASE" --edges 0.2,0.14,0.1 --evtol 1e-6,1e-4 --ds 1,2 --bin "$FAKE" --out "$T/dry" --dry-run > "$T/g.out" 2>&1
rc=$?
n=$(grep -c "$FAKE run " "$T/g.out")
[ $rc -eq 0 ] && [ "$n" -eq 5 ] && [ ! -e "$T/dry" ] && ok "--dry-run: 5 commands, nothing run" \
    || fail "--dry-run: exit $rc, $n commands"

if [ "$FAILS" -ne 0 ]; then echo "test_accuracy.sh: $FAILS failure(s)"; exit 1; fi
echo "test_accuracy.sh: all passed"
