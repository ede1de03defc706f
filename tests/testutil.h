/* testutil.h - shared helpers for the cmocka unit tests. */
#ifndef TP_TESTUTIL_H
#define TP_TESTUTIL_H

#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <cmocka.h>

/* |a - b| <= tol, with both values printed on failure. */
#define assert_close(a, b, tol)                                                              \
    do {                                                                                     \
        double a_ = (a), b_ = (b), t_ = (tol);                                               \
        if (!(fabs(a_ - b_) <= t_)) fail_msg("%s = %.15g, %s = %.15g, |diff| %.3g > %.3g", #a, \
                                             a_, #b, b_, fabs(a_ - b_), t_);                 \
    } while (0)

/* |a - b| <= rtol |b|. */
#define assert_rel(a, b, rtol) assert_close((a), (b), (rtol) * fabs((double)(b)))

/* A deterministic uniform in [-1, 1) (xorshift), so tests never depend on rand(). */
static inline double tu_rand(uint64_t *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return (double)(*s >> 11) / (double)(1ull << 52) - 1.0;
}

#endif
