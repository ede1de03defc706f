/* tube_ops.h - the tube as a tp_cont_ops problem in a load parameter (the
 * lid angle theta, or the pressure p: the same continuation code follows
 * either), and its relaxation (for branch switching). */
#ifndef TP_TUBE_OPS_H
#define TP_TUBE_OPS_H

#include "cont/cont.h"
#include "run/run.h"

enum { TP_PARAM_THETA = 0, TP_PARAM_P = 1 };
typedef struct tube_ctx { tp_run *r; int param; } tube_ctx;

tp_cont_ops tp_tube_ops(tube_ctx *t);
/* tp_relax_fn: CG at fixed theta to 1e3 times the scene's tolerances. */
int tp_tube_relax(void *ctx, double *x, double lam);

#endif
