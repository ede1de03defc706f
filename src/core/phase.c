/* phase.c - per-phase accounting on top of the counters and timers (core.h).
 *
 * A run is a sequence of phases (set-up, the pressure ramp, each branch,
 * event location, branch switching, ...). tp_phase_enter closes the current
 * phase and opens the next: the registry's values are snapshotted at each
 * boundary, and the differences are added to the phase of that name, so a
 * phase entered many times (every event's location) accumulates. The sum
 * over phases of any counter or timer is its total since the first
 * tp_phase_enter, and the phases' wall times add up to the time covered.
 *
 * Storage: up to TP_MAXPHASE names, each with one slot per registry entry
 * (TP_MAXCNT in core.c; new entries registered mid-phase start from 0).
 * Failure modes: none reported; a phase beyond TP_MAXPHASE is merged into
 * the last one ("other"), which the report names.
 */
#include "core/core.h"

#include <stdlib.h>
#include <string.h>

#define TP_MAXPHASE 24
#define TP_MAXSLOT 256

static struct {
    char name[48];
    int entries;
    double wall, v[TP_MAXSLOT];
} g_ph[TP_MAXPHASE];
static int g_nph, g_cur = -1;
static double g_t0, g_snap[TP_MAXSLOT];

static void snapshot(double *s)
{
    int n = tp_counters_n();
    for (int i = 0; i < TP_MAXSLOT; i++) {
        int is_timer;
        double v = 0;
        if (i < n) tp_counter_name(i, &is_timer, &v);
        s[i] = v;
    }
}

static int phase_find(const char *name)
{
    for (int i = 0; i < g_nph; i++)
        if (!strcmp(g_ph[i].name, name)) return i;
    if (g_nph == TP_MAXPHASE) return TP_MAXPHASE - 1;
    memset(&g_ph[g_nph], 0, sizeof g_ph[g_nph]);
    snprintf(g_ph[g_nph].name, sizeof g_ph[g_nph].name, "%s", g_nph == TP_MAXPHASE - 1 ? "other" : name);
    return g_nph++;
}

static void phase_close(void)
{
    if (g_cur < 0) return;
    double now[TP_MAXSLOT];
    snapshot(now);
    for (int i = 0; i < TP_MAXSLOT; i++) g_ph[g_cur].v[i] += now[i] - g_snap[i];
    g_ph[g_cur].wall += tp_wtime() - g_t0;
}

const char *tp_phase_enter(const char *name)
{
    const char *prev = g_cur >= 0 ? g_ph[g_cur].name : NULL;
    phase_close();
    g_cur = name ? phase_find(name) : -1;
    if (g_cur >= 0) g_ph[g_cur].entries++;
    snapshot(g_snap);
    g_t0 = tp_wtime();
    return prev;
}

void tp_phases_reset(void) { g_nph = 0; g_cur = -1; }

int tp_phases_n(void) { return g_nph; }

const char *tp_phase_info(int p, double *wall, int *entries)
{
    if (p < 0 || p >= g_nph) return NULL;
    /* The open phase: report it up to now without closing it. */
    double w = g_ph[p].wall + (p == g_cur ? tp_wtime() - g_t0 : 0);
    if (wall) *wall = w;
    if (entries) *entries = g_ph[p].entries;
    return g_ph[p].name;
}

double tp_phase_value(int p, int i)
{
    if (p < 0 || p >= g_nph || i < 0 || i >= TP_MAXSLOT) return 0;
    double v = g_ph[p].v[i];
    if (p == g_cur && i < tp_counters_n()) {
        int is_timer;
        double now = 0;
        tp_counter_name(i, &is_timer, &now);
        v += now - g_snap[i];
    }
    return v;
}

static double by_name(int p, const char *name, int timer)
{
    for (int i = 0; i < tp_counters_n(); i++) {
        int is_timer;
        double v;
        const char *n = tp_counter_name(i, &is_timer, &v);
        if (is_timer == timer && !strcmp(n, name)) return tp_phase_value(p, i);
    }
    return 0;
}

void tp_phases_print(FILE *f, int detail)
{
    if (!g_nph) return;
    double total = 0;
    for (int p = 0; p < g_nph; p++) {
        double w;
        tp_phase_info(p, &w, NULL);
        total += w;
    }
    fprintf(f, "%-22s %7s %10s %6s %9s %9s %8s %9s\n", "phase", "entries", "wall s", "%", "factor", "newton",
            "eigs", "cg iter");
    for (int p = 0; p < g_nph; p++) {
        double w;
        int e;
        const char *name = tp_phase_info(p, &w, &e);
        fprintf(f, "%-22s %7d %10.3f %6.1f %9.0f %9.0f %8.0f %9.0f\n", name, e, w, total > 0 ? 100 * w / total : 0,
                by_name(p, "hess.factor", 0), by_name(p, "newton.iter", 0) + by_name(p, "cont.corrector_iter", 0),
                by_name(p, "eigs.calls", 0), by_name(p, "nlcg.iter", 0));
        if (!detail) continue;
        for (int i = 0; i < tp_counters_n(); i++) {
            int is_timer;
            double v;
            const char *n = tp_counter_name(i, &is_timer, &v);
            double d = tp_phase_value(p, i);
            if (d == 0) continue;
            if (is_timer) fprintf(f, "    %-34s %12.4f s\n", n, d);
            else fprintf(f, "    %-34s %12.0f\n", n, d);
        }
    }
}
