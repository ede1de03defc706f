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

#endif
