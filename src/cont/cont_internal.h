/* cont_internal.h - the continuation object, shared by arclength.c,
 * events.c and branch.c (not part of any public interface). */
#ifndef TP_CONT_INTERNAL_H
#define TP_CONT_INTERNAL_H

#include "cont/cont.h"

struct tp_cont {
    tp_cont_ops ops;
    tp_cont_opts o;
    int n;
    double w;                      /* weight of x in the arclength norm */
    double ds, ds_taken;
    double ds_cap;                 /* 0, or the most the next accepted step may grow to
                                      (the memory of a failed corrector, arclength.c) */
    double *x, *tx, lam, tl;       /* current point and unit tangent */
    double *x_prev, *tx_prev, lam_prev, tl_prev;
    tp_cont_point cur, prev;
    int have_tangent;
    double *xn, *txn;              /* trial point */
    double *g, *dg, *a, *b, *xp, *xk; /* work (xk: the corrector's last iterate) */
    double *xbest, lbest, rbest;   /* the corrector's lowest iterate below ftol (keep_best) */
    int corr_neg;                  /* inertia of the corrector's last fresh factorization (-1: none) */
    int corr_crossed;              /* the corrector stopped on it (TPC_STOP_ON_CROSSINGS) */
    double *warm;                  /* last critical mode (eigen warm start) */
    double *evecs;                 /* a point's eigenvectors (nev x n, tpc_describe_at) */
    double *soft, *soft_z;         /* the soft mode phi (unit) and F^-1 phi (soft.c) */
    double soft_gain;              /* s / (1 - s phi.F^-1 phi) for the factorization in place */
    int soft_on;                   /* phi set: the last point's lowest eigenvalue is near zero */
    int soft_ready, soft_use;      /* soft_z is the factorization in place's; it is corrected */
    char why[240];                 /* the last rejection's reason */
};

double tpc_dot(const double *a, const double *b, int n);
double tpc_rms(const tp_cont *c, const double *v);
int tpc_tangent(tp_cont *c, const double *x, double lam, const double *txo, double tlo, double *tx,
                double *tl);
/* tpc_correct's flags. TPC_FRESH: factor at the predictor first (the last
 * factorization is from elsewhere); otherwise start with the one in place
 * (chord). TPC_KEEP_CONVERGED: a corrector that fails after one of its
 * iterates met ftol returns that iterate, converged (a step's corrector;
 * not the event location's, arclength.c keep_best). TPC_STOP_ON_CROSSINGS:
 * a fresh factorization whose inertia differs from the current point's by
 * more than one stops the corrector there, not converged, with
 * c->corr_crossed set (a step's corrector while several crossings are
 * retried shorter, arclength.c). */
enum { TPC_FRESH = 1, TPC_KEEP_CONVERGED = 2, TPC_STOP_ON_CROSSINGS = 4 };
int tpc_correct(tp_cont *c, const double *x0, double l0, const double *tx0, double tl0, double s, int flags,
                double *x, double *lam, int *iters, double *res, int *ok);
int tpc_describe_at(tp_cont *c, const double *x, double lam, tp_cont_point *pt);
/* soft.c: the solves of the continuation with the floor shift taken back
 * along the soft mode. tpc_soft_set takes the lowest eigenpair of a
 * point's eigen-solve (phi NULL: none); tpc_soft_forget is called after
 * every factorization the continuation makes or causes; tpc_solve is
 * ops.solve with the correction. */
void tpc_soft_set(tp_cont *c, const double *phi, double mu);
void tpc_soft_forget(tp_cont *c);
int tpc_solve(tp_cont *c, const double *y, double *v);

#endif
