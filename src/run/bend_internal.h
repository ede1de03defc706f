/* bend_internal.h - the bending scene's state, shared by its modules (not
 * part of any public interface):
 *   bend.c          the scene: set-up, resume, the continuation loop;
 *   bend_observe.c  a state's observables (obs), theta_w's reference;
 *   bend_output.c   branch.csv rows, profiles/, events.json, modes/;
 *   bend_event.c    an event located, described and classified;
 *   bend_switch.c   its branch switch: the known branch's reference, the
 *                   mirror-image signs, the switched state's outcome. */
#ifndef TP_BEND_INTERNAL_H
#define TP_BEND_INTERNAL_H

#include <cjson/cJSON.h>

#include "analysis/geometry.h"
#include "analysis/intersect.h"
#include "analysis/theory.h"
#include "cont/cont.h"
#include "io/output.h"
#include "run/run.h"
#include "run/tube_ops.h"

#define DEG (M_PI / 180.0)
#define MAXEV 16

/* One state's observables (bend_observe.c). */
typedef struct obs {
    double gamma, kappa_lids, K_lids, K_med, kappa_med, M, Rx, Ry, lambda, A;
    double K_fit;      /* K_hat of the medial axis's turning-rate fit, central half (geometry.h) */
    double N_z;        /* axial stress resultant / (E t) on the innermost line, central half */
    double kthth_inner;/* R kappa_thth on the innermost line, central half (analysis.curvature) */
    double theta_w;    /* wrinkle extent (radians); 0 until the reference exists */
    long isect;        /* self-intersecting triangle pairs (0: none) */
    double isect_z0;   /* reference z / L0 of the first ones */
    int multi, folded;
} obs;

typedef struct bend {
    tp_run *r;
    tube_ctx tc;
    tp_cont_ops ops;
    tp_cont_opts co;
    tp_csv *csv;
    cJSON *events;
    tp_theory_onset on;
    double p_hat;
    int nev, nevent, step;
    tp_geom_profile *prof;
    tp_wrinkle_ws *ws;
    tp_isect_ws *isect;
    double *Nzz;       /* nv: per-vertex N_zz of the current row */
    int curv;          /* analysis.curvature: the kappa_thth_inner and theta_w columns */
    double *kth, *kref;/* nv: kappa_thth of the current state and of the reference */
    double *axt;       /* 3 nring: medial-axis tangents for kappa_thth */
    int have_ref;      /* kref holds the first instability's located state */
    int sinus;         /* the first instability was wrinkling: b1 is the sinusoidal branch */
    double ye;         /* Y_eff / Y of the theory basis (1 with analysis.p_hat_basis = E) */
    int profiles;      /* analysis.profiles: profiles/row_NNNN.csv per row */
    int fold_w;        /* tp_geom_opts.fold_window: rings per Seide-Weingarten wavelength, odd */
    long rows0;        /* rows branch.csv held before this process (resume) */
    int *mirror;       /* the mesh's mirror map z -> L0 - z (mirror.c), NULL without the symmetry */
} bend;

/* What the event loop keeps across events: the instabilities so far, and
 * the last switched state's wrinkle wavelength (the multi-wavelength test). */
typedef struct bend_history {
    int nfirst;
    double last_lambda;
} bend_history;

/* A switch's result: *switched = 1 with the new state in xs at lam_s;
 * why_stop set when the run ends there (a kink, a folded state). */
typedef struct bend_switched {
    double *xs, lam_s;
    int switched;
    const char *why_stop;
} bend_switched;

/* (a - b) / b, 0 where b is 0: a measurement against its theory */
static inline double bend_rel(double a, double b) { return b != 0 ? (a - b) / b : 0; }

/* bend_observe.c: the observables of x at theta (the model's theta set). */
int bend_observe(bend *b, const double *x, double dEdl, obs *o);
/* theta_w's reference: kappa_thth of the first instability's state. */
int bend_set_reference(bend *b, const double *x);

/* bend_output.c */
int bend_open_csv(bend *b, int append);
int bend_write_row(bend *b, const char *label, const double *x, const tp_cont_point *pt, const obs *o);
int bend_write_events(bend *b);
int bend_write_mode(bend *b, int id, const double *x, const double *mode);

/* bend_event.c: an event detected by the last step of c, on branch
 * `branch` (0 the fundamental): located, described, exported and, for an
 * instability off a stable branch, switched from (bend_switch), under the
 * phases "event location" and "branch switching". */
int bend_handle_event(bend *b, tp_cont *c, int kind, int branch, bend_history *h, bend_switched *out);

/* bend_switch.c: the switch from the located event ev (its state o, its
 * events.json entry e). The classification *cls is refined from the
 * switched state (collapse, kink, wrinkling, multi-wavelength). */
int bend_switch(bend *b, tp_cont *c, int kind, tp_event *ev, const obs *o, cJSON *e, int id,
                bend_history *h, bend_switched *out, const char **cls);

#endif
