/* case.h - one scene, as read from a case file (INI) and --set overrides.
 *
 * The single options table (options.c) lists every key: section.name, type,
 * default, unit, valid range, one-line help, and the field of tp_case it
 * fills. The parser, --set, `tubepath help keys` and the README's key
 * reference all come from that table. Parsing errors name the file, the
 * line, the key and what is allowed, and return TP_ERR_INPUT (exit status 2)
 * before any work starts.
 */
#ifndef TP_CASE_H
#define TP_CASE_H

#include <stdio.h>

#include "core/core.h"

enum { TP_SCENE_PRESSURIZE = 0, TP_SCENE_BEND = 1 };
enum { TP_SOLVER_NEWTON = 0, TP_SOLVER_CG = 1 };
enum { TP_PMETHOD_STEPS = 0, TP_PMETHOD_ARCLENGTH = 1 };
enum { TP_INDEF_SHIFT = 0, TP_INDEF_STOP = 1 };
enum { TP_DESCENT_LBFGS = 0,       /* relaxation: L-BFGS on the factored Hessian, then Newton */
       TP_DESCENT_NEWTON = 1 };    /* relaxation: shifted Newton alone */
enum { TP_PRECOND_SHIFT = 0,       /* L-BFGS's P on an indefinite H: H + mu I, mu by the shift ladder */
       TP_PRECOND_FLIP = 1 };      /* L-BFGS's P on an indefinite H: its negative curvatures flipped */
enum { TP_HANDS_DURING_RAMP = 0,   /* pressurize with the hands on at theta = 0 */
       TP_HANDS_AFTER_RAMP = 1 };  /* reference protocol: hands off while pressurizing */
enum { TP_PBASIS_E = 0,            /* theory at p_hat = p R / (E t), E the input modulus */
       TP_PBASIS_E_EFF = 1 };      /* theory at p R / (E_eff t), E_eff from the run's own ramp */

typedef struct tp_case {
    char name[128];          /* case name (file stem unless set) */
    char source[1024];       /* case file path ("" for defaults only) */
    /* [geometry] */
    double R0_um;            /* physical radius, used for unit conversion */
    double L_over_R0;        /* body length L0 / R0 */
    /* [mesh] */
    double edge;             /* target edge length / R0 (used when nvert = 0) */
    long nvert;              /* target vertex count (0: use edge) */
    int align;               /* TP_ALIGN_* */
    /* [material] */
    double E_MPa, t_nm;      /* 3D modulus and thickness (physical) */
    double alpha;            /* dimensionless thickness; > 0 overrides E/t */
    double lid_factor;       /* lid reinforcement (multiplies ks, kb on lids) */
    int rim_stiff;           /* rim hinges stiff (1) or free (0) */
    /* [pressure] */
    int pressure_on;
    double p_atm;            /* target pressure (physical) */
    double p_hat;            /* target p R0 / (E t); > 0 overrides p_atm */
    int p_steps;             /* ramp steps */
    int p_method;            /* TP_PMETHOD_*: Newton at equal steps, or arclength continuation in p */
    /* [hands] */
    int hands_on;
    double K_tau;
    int hands_protocol;      /* TP_HANDS_* */
    /* [cm] */
    int cm_on;
    double K_cm;
    /* [protocol] */
    int scene;               /* TP_SCENE_* */
    double theta_max_deg;    /* bending: largest lid target angle */
    int max_steps;           /* continuation: step cap */
    double kappa_max;        /* continuation: stop at this K_hat */
    double ds0, ds_min, ds_max; /* continuation step (degrees of theta-equivalent arc length) */
    /* [solver] */
    int solver;              /* TP_SOLVER_* */
    double ftol;             /* RMS force per vertex, dimensionless (units Y R0) */
    double xtol;             /* RMS step per vertex / R0 */
    int maxiter;             /* Newton iterations (CG: x 100) */
    int indefinite;          /* TP_INDEF_*: shifted Newton or report and stop */
    /* [analysis] */
    int eigen_on;            /* eigenpairs at each point */
    int nev;                 /* eigenpairs wanted */
    double eig_tol;
    double event_tol;        /* relative tolerance on theta of located events */
    int switch_on;           /* branch switching at instabilities */
    double switch_amp;       /* RMS perturbation, in mean edges */
    double switch_dtheta_deg;/* relaxation angle past the event */
    int switch_ref_max_neg;  /* known-branch reference only up to this many negative modes */
    int switch_follow;       /* points of the bifurcated branch followed before relaxing (0: relax) */
    long relax_maxiter;      /* CG iterations per relaxation */
    int relax_descent;       /* TP_DESCENT_*: the relaxation's descent after CG */
    int relax_precond;       /* TP_PRECOND_*: L-BFGS's P where H is indefinite */
    int curvature_on;        /* hoop curvature and theta_w in every bending row */
    int p_hat_basis;         /* TP_PBASIS_*: the modulus the theory comparisons use */
    int profiles_on;         /* profiles/row_NNNN.csv (R_y(s)) and its spectrum per bending row */
    /* [output] */
    char outdir[1024];       /* run directory ("" -> runs/<name>) */
    int write_states;        /* final/event states as VTU */
    int write_hessian;       /* MatrixMarket Hessian at the final point */
    int threads;             /* OpenMP threads (0: runtime default) */
} tp_case;

/* Defaults from the options table. */
void tp_case_defaults(tp_case *c);
/* Reads an INI file into c (on top of what c already holds). */
int tp_case_read(tp_case *c, const char *path);
/* Applies "section.key=value" (or "key=value" when the key is unique). */
int tp_case_set(tp_case *c, const char *assignment);
/* tp_case_set for a resumed run: refuses (TP_ERR_INPUT, c unchanged) an
 * assignment that changes a key whose option is not resumable. */
int tp_case_set_resumed(tp_case *c, const char *assignment);
/* Cross-field checks (L0 >= 2 R0, edge < R0, pressure within the lattice's
 * validity...), run after all overrides. */
int tp_case_validate(const tp_case *c);
/* The options table, printed as text (help keys) or as a Markdown table. */
void tp_case_print_keys(FILE *f, int markdown);
/* Writes the values of every key as JSON object members into a cJSON object
 * (void * to keep cJSON out of this header). */
void tp_case_to_json(const tp_case *c, void *cjson_object);

/* ---- The options table (options.c) -------------------------------------
 * Exposed so that the parser, help, docs and tests share one description of
 * every key. A numeric value v is allowed when min (<= or <) v (<= or <) max,
 * each bound optional, or when zero_ok and v == 0 (the "0 = derive / use the
 * other key" convention of mesh.nvert and material.alpha). */
typedef enum { TP_OPT_DOUBLE, TP_OPT_LONG, TP_OPT_INT, TP_OPT_BOOL, TP_OPT_ENUM,
               TP_OPT_STRING } tp_opt_type;
typedef enum { TP_BOUND_NONE = 0, TP_BOUND_INCL, TP_BOUND_EXCL } tp_opt_bound;
typedef struct tp_opt_choice { const char *name; int value; } tp_opt_choice;
typedef struct tp_option {
    const char *section, *name;
    tp_opt_type type;
    const char *def;              /* default, written as in a case file */
    const char *unit;             /* "R0", "um", "deg", ...; "1" dimensionless, "-" not a number */
    double min, max;
    tp_opt_bound min_kind, max_kind;
    int zero_ok;
    int resumable;                /* a resume may change it: the checkpoint's state does not
                                   * depend on it (protocol limits, step sizes, analysis and
                                   * output settings) */
    const tp_opt_choice *choices; /* enum: names and values, ended by a NULL name */
    const char *help;             /* one line */
    size_t offset, size;          /* the field of tp_case the key fills */
} tp_option;
/* The table in print order (grouped by section); *n receives its length. */
const tp_option *tp_options(int *n);

#endif
