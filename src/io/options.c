/* options.c - the one options table: every key of a case file.
 *
 * Each entry gives section.name, type, default (as case-file text, so the
 * defaults go through the same parser as user input and cannot drift from
 * their own ranges), unit, valid range, one-line help and the tp_case field
 * it fills. The parser, --set, `tubepath help keys`, the README's key
 * reference and summary.json all read this table; nothing else lists keys.
 *
 * Ranges: GT/GE give an exclusive/inclusive lower bound, LT/LE an upper one;
 * ZERO_OK admits 0 besides the range ("0 = derive it / use the other key").
 * RESUME marks a key `--resume --set` may change: the saved state does not
 * depend on it (where the protocol stops, step sizes, event and switch
 * analysis, what is written). Every other key shaped the mesh, the energy or
 * the path already traced, and a resume refuses to change it.
 * Every int key has both bounds inside int, so the parser's long -> int
 * narrowing is always exact.
 *
 * Failure modes: none at run time (static data). A wrong offset/size pair or
 * a default outside its range is a programming error; tests/test_case.c
 * checks field sizes against types and parses every default.
 */
#include <stddef.h>

#include "io/case.h"
#include "mesh/mesh.h"

#define F(f) .offset = offsetof(tp_case, f), .size = sizeof(((tp_case *)0)->f)
#define GT(v) .min = (v), .min_kind = TP_BOUND_EXCL
#define GE(v) .min = (v), .min_kind = TP_BOUND_INCL
#define LT(v) .max = (v), .max_kind = TP_BOUND_EXCL
#define LE(v) .max = (v), .max_kind = TP_BOUND_INCL
#define ZERO_OK .zero_ok = 1
#define RESUME .resumable = 1

static const tp_opt_choice align_names[] = {
    {"circumferential", TP_ALIGN_CIRCUMFERENTIAL}, {"longitudinal", TP_ALIGN_LONGITUDINAL},
    {NULL, 0}};
static const tp_opt_choice hands_names[] = {
    {"during_ramp", TP_HANDS_DURING_RAMP}, {"after_ramp", TP_HANDS_AFTER_RAMP}, {NULL, 0}};
static const tp_opt_choice pmethod_names[] = {
    {"steps", TP_PMETHOD_STEPS}, {"arclength", TP_PMETHOD_ARCLENGTH}, {NULL, 0}};
static const tp_opt_choice scene_names[] = {
    {"pressurize", TP_SCENE_PRESSURIZE}, {"bend", TP_SCENE_BEND}, {NULL, 0}};
static const tp_opt_choice solver_names[] = {
    {"newton", TP_SOLVER_NEWTON}, {"cg", TP_SOLVER_CG}, {NULL, 0}};
static const tp_opt_choice indef_names[] = {
    {"shift", TP_INDEF_SHIFT}, {"stop", TP_INDEF_STOP}, {NULL, 0}};

static const tp_opt_choice descent_names[] = {
    {"lbfgs", TP_DESCENT_LBFGS}, {"newton", TP_DESCENT_NEWTON}, {NULL, 0}};
static const tp_opt_choice precond_names[] = {
    {"shift", TP_PRECOND_SHIFT}, {"flip", TP_PRECOND_FLIP}, {NULL, 0}};
static const tp_opt_choice pbasis_names[] = {
    {"E", TP_PBASIS_E}, {"E_eff", TP_PBASIS_E_EFF}, {NULL, 0}};

static const tp_option table[] = {
    /* [geometry] */
    {"geometry", "R0_um", TP_OPT_DOUBLE, "0.25", "um", GT(0), F(R0_um),
     .help = "radius R0 of the unpressurized tube (converts physical units)"},
    {"geometry", "L_over_R0", TP_OPT_DOUBLE, "24", "R0", GE(2), F(L_over_R0),
     .help = "body length L0 / R0 (the lids need L0 >= 2 R0)"},
    /* [mesh] */
    {"mesh", "edge", TP_OPT_DOUBLE, "0.1", "R0", GT(0), LT(1), F(edge),
     .help = "target edge length / R0 (used when mesh.nvert = 0)"},
    {"mesh", "nvert", TP_OPT_LONG, "0", "1", GE(200), ZERO_OK, F(nvert),
     .help = "target vertex count (0: use mesh.edge)"},
    {"mesh", "align", TP_OPT_ENUM, "circumferential", "-", .choices = align_names, F(align),
     .help = "lattice orientation: one edge family along the hoops or along the axis"},
    /* [material] */
    {"material", "E_MPa", TP_OPT_DOUBLE, "50", "MPa", GT(0), F(E_MPa),
     .help = "3D Young modulus E of the wall"},
    {"material", "t_nm", TP_OPT_DOUBLE, "2", "nm", GT(0), F(t_nm),
     .help = "wall thickness t"},
    {"material", "alpha", TP_OPT_DOUBLE, "0", "1", GE(1e-5), LE(0.2), ZERO_OK, F(alpha),
     .help = "dimensionless thickness (t/R0)/sqrt(12(1-nu^2)), nu = 1/3 (0: derive from t_nm, R0_um)"},
    {"material", "lid_factor", TP_OPT_DOUBLE, "1", "1", GT(0), LE(1000), F(lid_factor),
     .help = "lid reinforcement: multiplies ks and kb on the lid triangles"},
    {"material", "rim_stiff", TP_OPT_BOOL, "false", "-", F(rim_stiff),
     .help = "rim hinges (the lid-body fold) keep kb (false: free, as in the reference code)"},
    /* [pressure] */
    {"pressure", "on", TP_OPT_BOOL, "true", "-", F(pressure_on),
     .help = "pressure term -p V"},
    {"pressure", "p_atm", TP_OPT_DOUBLE, "0.1", "atm", GE(0), F(p_atm),
     .help = "target pressure p (used when pressure.p_hat = 0)"},
    {"pressure", "p_hat", TP_OPT_DOUBLE, "0", "1", GE(0), LE(0.2), F(p_hat),
     .help = "target p R0 / (E t) (0: from pressure.p_atm)"},
    {"pressure", "steps", TP_OPT_INT, "10", "1", GE(1), LE(10000), F(p_steps),
     .help = "steps of the pressure ramp"},
    {"pressure", "method", TP_OPT_ENUM, "steps", "-", .choices = pmethod_names, F(p_method),
     .help = "ramp by Newton at equal steps, or by arclength continuation in p (the bending code)"},
    /* [hands] */
    {"hands", "on", TP_OPT_BOOL, "true", "-", F(hands_on),
     .help = "virtual hands: springs pulling the lid normals to the target angle"},
    {"hands", "K_tau", TP_OPT_DOUBLE, "14", "ks*l0^2", GT(0), LE(1e4), F(K_tau),
     .help = "hand stiffness, k_tau = K_tau ks l0^2 (l0: mean rest edge)"},
    {"hands", "protocol", TP_OPT_ENUM, "during_ramp", "-", .choices = hands_names,
     F(hands_protocol),
     .help = "hands on while pressurizing at theta = 0, or only after the ramp (reference)"},
    /* [cm] */
    {"cm", "on", TP_OPT_BOOL, "true", "-", F(cm_on),
     .help = "lid centre-of-mass alignment (keeps the kink from wandering)"},
    {"cm", "K_cm", TP_OPT_DOUBLE, "0.5", "ks", GE(0), F(K_cm),
     .help = "alignment stiffness, k_cm = K_cm ks"},
    /* [protocol] */
    {"protocol", "scene", TP_OPT_ENUM, "pressurize", "-", .choices = scene_names, F(scene),
     .help = "what to run: the pressure ramp only, or the ramp then bending"},
    {"protocol", "theta_max_deg", TP_OPT_DOUBLE, "60", "deg", GE(0), LE(170),
     F(theta_max_deg), RESUME, .help = "bending: largest lid target angle theta"},
    {"protocol", "max_steps", TP_OPT_INT, "400", "1", GE(1), LE(1e6), F(max_steps),
     RESUME, .help = "continuation: cap on accepted steps"},
    {"protocol", "kappa_max", TP_OPT_DOUBLE, "0.5", "1", GT(0), F(kappa_max),
     RESUME, .help = "continuation: stop when K_hat = K R0 reaches this"},
    {"protocol", "ds0", TP_OPT_DOUBLE, "0.5", "deg", GT(0), F(ds0),
     RESUME, .help = "initial continuation step (arc length in degrees of theta)"},
    {"protocol", "ds_min", TP_OPT_DOUBLE, "1e-4", "deg", GT(0), F(ds_min),
     RESUME, .help = "smallest continuation step before giving up"},
    {"protocol", "ds_max", TP_OPT_DOUBLE, "2", "deg", GT(0), F(ds_max),
     RESUME, .help = "largest continuation step"},
    /* [solver] */
    {"solver", "method", TP_OPT_ENUM, "newton", "-", .choices = solver_names, F(solver),
     .help = "equilibrium solver: Newton with CHOLMOD, or nonlinear CG"},
    {"solver", "ftol", TP_OPT_DOUBLE, "1e-9", "Y*R0", GT(0), F(ftol),
     .help = "convergence: RMS force per vertex"},
    {"solver", "xtol", TP_OPT_DOUBLE, "1e-10", "R0", GT(0), F(xtol),
     .help = "convergence: RMS step per vertex"},
    {"solver", "maxiter", TP_OPT_INT, "50", "1", GE(1), LE(1e6), F(maxiter),
     RESUME, .help = "Newton iteration cap (CG: 100 times this)"},
    {"solver", "indefinite", TP_OPT_ENUM, "shift", "-", .choices = indef_names, F(indefinite),
     .help = "indefinite Hessian: shifted Newton, or report and stop"},
    /* [analysis] */
    {"analysis", "eigen", TP_OPT_BOOL, "true", "-", F(eigen_on),
     .help = "lowest Hessian eigenpairs at every continuation point"},
    {"analysis", "nev", TP_OPT_INT, "6", "1", GE(1), LE(64), F(nev),
     .help = "eigenpairs wanted"},
    {"analysis", "eig_tol", TP_OPT_DOUBLE, "1e-10", "1", GE(0), F(eig_tol),
     .help = "ARPACK relative tolerance (0: machine precision)"},
    {"analysis", "event_tol", TP_OPT_DOUBLE, "1e-6", "1", GT(0), F(event_tol),
     RESUME, .help = "relative tolerance on theta of located events"},
    {"analysis", "switch", TP_OPT_BOOL, "true", "-", F(switch_on),
     RESUME, .help = "at an instability, switch onto the stable branch nearby (the physical path)"},
    {"analysis", "switch_amp", TP_OPT_DOUBLE, "0.1", "edge", GT(0), LE(10), F(switch_amp),
     RESUME, .help = "RMS perturbation along the critical mode, in mean edge lengths"},
    {"analysis", "switch_dtheta_deg", TP_OPT_DOUBLE, "0.5", "deg", GT(0), LE(10), F(switch_dtheta_deg),
     RESUME, .help = "lid angle past the event at which the perturbed state is relaxed"},
    {"analysis", "switch_reference_max_neg", TP_OPT_INT, "8", "1", GE(0), LE(1e6), F(switch_ref_max_neg),
     RESUME, .help = "switching: follow the known branch as the reference only while it has at most this many negative eigenvalues"},
    {"analysis", "switch_follow", TP_OPT_INT, "0", "1", GE(0), LE(100000), F(switch_follow),
     RESUME, .help = "switching at a bifurcation: follow the bifurcated branch from the critical mode (through its fold, if subcritical) for up to this many points to a stable state past the switch angle, relaxing only if that gives up (0: relax at once)"},
    {"analysis", "relax_maxiter", TP_OPT_LONG, "300", "1", GE(1), LE(1e8), F(relax_maxiter),
     RESUME, .help = "nonlinear CG iterations of a relaxation before the Newton polish"},
    {"analysis", "relax_descent", TP_OPT_ENUM, "lbfgs", "-", .choices = descent_names, F(relax_descent),
     RESUME, .help = "a relaxation's descent after CG: L-BFGS on the factored Hessian (then shifted Newton where it stopped short), or shifted Newton alone"},
    {"analysis", "relax_precond", TP_OPT_ENUM, "shift", "-", .choices = precond_names, F(relax_precond),
     RESUME, .help = "L-BFGS's factored Hessian where it is indefinite: shifted until definite, or its lowest negative eigenvalues flipped (ARPACK)"},
    {"analysis", "curvature", TP_OPT_BOOL, "true", "-", F(curvature_on),
     .help = "bending rows: hoop curvature of the innermost line and the wrinkle extent theta_w"},
    {"analysis", "p_hat_basis", TP_OPT_ENUM, "E", "-", .choices = pbasis_names, F(p_hat_basis),
     .help = "theory at p R/(E t), or at p R/(E_eff t) with E_eff from this run's pressure ramp"},
    {"analysis", "profiles", TP_OPT_BOOL, "true", "-", F(profiles_on),
     .help = "bending rows: write R_y(s) and its power spectrum to profiles/row_NNNN.csv, spectrum_NNNN.csv"},
    /* [output] */
    {"output", "dir", TP_OPT_STRING, "", "-", F(outdir),
     .help = "run directory (empty: runs/NAME, NAME the case file's stem)"},
    {"output", "states", TP_OPT_BOOL, "true", "-", F(write_states),
     RESUME, .help = "write the final and event states as VTU"},
    {"output", "hessian", TP_OPT_BOOL, "false", "-", F(write_hessian),
     RESUME, .help = "write the Hessian at the final point (MatrixMarket)"},
    {"output", "threads", TP_OPT_INT, "0", "1", GE(0), LE(256), F(threads),
     RESUME, .help = "OpenMP threads (0: the runtime's default)"},
};

const tp_option *tp_options(int *n)
{
    if (n) *n = (int)(sizeof table / sizeof table[0]);
    return table;
}
