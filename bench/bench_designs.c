/*
 * bench_designs.c - design-evaluation throughput of the batch evaluator on
 * 1 and 2 threads, measured in one run.
 *
 *   kneeopt_bench_designs [DESIGN_PROBLEM] [--batch N] [--rounds N] [--json]
 *
 * The batch is the first N points of the Sobol sample `kneeopt optimize`
 * uses (seed 1), feasible and infeasible designs alike, so the figure is
 * what an overnight search sees.  Rounds alternate between 1 and 2
 * threads; the median round of each is reported.  The two runs'
 * evaluations are compared bit for bit.
 *
 * No SIMD (lockstep) evaluator is built.  The bench measures what one
 * would face, from one more (untimed) scalar pass over the batch: the
 * iterations W lanes would spend in lockstep (designs grouped W at a
 * time in index order; at each frame after the first a group costs W
 * times its slowest lane's Newton iterations) against the iterations the
 * scalar sweeps spend, and the share of designs that would have to leave
 * the lockstep path for the scalar evaluator at least (a failed frame, a
 * fold, a first frame not assembled from the warm start; backtracking,
 * LM steps and pivot changes inside Newton are not visible from here, so
 * the true share is larger).
 */
#define _DEFAULT_SOURCE /* syscall(), for perf_event_open */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "kneeopt/design.h"
#include "kneeopt/problem.h"
#include "kneeopt/sampler.h"
#include "kneeopt/search.h"
#include "io/clock.h"
#include "kneeopt/status.h"
#include "kneeopt/version.h"
#include "perfcount.h"

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The lockstep estimate above, for lanes of width 2, 4 and 8: ratio[j]
 * for width 2 << j, and *leave the share of designs that leave the
 * lockstep path at least.  Returns 0, or 1 when out of memory. */
enum { LOCK_WIDTHS = 3 };

static int lockstep_estimate(const ko_problem *p, const double *v,
                             size_t batch, double ratio[LOCK_WIDTHS],
                             double *leave)
{
    const size_t nf = p->nframes;
    const int nv = p->design->nvars;
    ko_design_ws *ws = NULL;
    int *its = malloc(batch * nf * sizeof *its);
    if (!its || ko_design_ws_create(p, &ws) != KO_OK) {
        free(its);
        return 1;
    }
    size_t nleave = 0;
    for (size_t i = 0; i < batch; i++) {
        ko_design_eval e;
        int st = ko_design_evaluate(p, v + i * (size_t)nv, ws, &e);
        const ko_frame *fr = ko_design_ws_frames(ws);
        int left = st != KO_OK || e.assembly != KO_ASSEMBLY_WARM;
        for (size_t k = 0; k < nf; k++) {
            int ok = st == KO_OK && fr[k].converged;
            its[i * nf + k] = ok ? fr[k].iterations : 0;
            left |= !ok || !isnan(fr[k].fold_theta);
        }
        nleave += (size_t)left;
    }
    for (int j = 0; j < LOCK_WIDTHS; j++) {
        const size_t w = (size_t)2 << j;
        double lock = 0.0, scalar = 0.0;
        for (size_t g = 0; g < batch; g += w) {
            for (size_t k = 1; k < nf; k++) {
                int mx = 0;
                for (size_t i = g; i < g + w && i < batch; i++) {
                    int it = its[i * nf + k];
                    scalar += it;
                    mx = it > mx ? it : mx;
                }
                lock += (double)w * mx;
            }
        }
        ratio[j] = scalar > 0.0 ? lock / scalar : (double)NAN;
    }
    *leave = (double)nleave / (double)batch;
    ko_design_ws_destroy(ws);
    free(its);
    return 0;
}

int main(int argc, char **argv)
{
    const char *path = KO_SOURCE_DIR "/problems/hinge_design.yaml";
    int json = 0, rounds = 5;
    size_t batch = 4096;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--json"))
            json = 1;
        else if (!strcmp(argv[i], "--rounds") && i + 1 < argc)
            rounds = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--batch") && i + 1 < argc)
            batch = (size_t)atol(argv[++i]);
        else if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
            printf("usage: kneeopt_bench_designs [DESIGN_PROBLEM] [--batch N] "
                   "[--rounds N] [--json]\n");
            return 0;
        } else
            path = argv[i];
    }
    if (rounds < 1)
        rounds = 1;
    if (batch < 1)
        batch = 1;

    char err[1024];
    ko_problem *p = NULL;
    if (ko_problem_load(path, NULL, 0, &p, err, sizeof err) != KO_OK ||
        !p->design || ko_design_prepare(p, NULL, err, sizeof err) != KO_OK) {
        fprintf(stderr, "kneeopt_bench_designs: %s\n",
                p && !p->design ? "not a design problem" : err);
        return 2;
    }
    const int nv = p->design->nvars;
    ko_sampler *s = NULL;
    if (ko_sampler_create(KO_SAMPLER_SOBOL, nv, batch, 1, &s) != KO_OK)
        return 2;
    double *v = malloc(batch * (size_t)nv * sizeof *v);
    ko_design_eval *e1 = malloc(batch * sizeof *e1);
    ko_design_eval *e2 = malloc(batch * sizeof *e2);
    double *t1 = malloc((size_t)rounds * sizeof *t1);
    double *t2 = malloc((size_t)rounds * sizeof *t2);
    if (!v || !e1 || !e2 || !t1 || !t2)
        return 1;
    for (size_t i = 0; i < batch; i++) {
        double u[64];
        ko_sampler_point(s, i, u);
        for (int j = 0; j < nv; j++) {
            const ko_design_var *dv = &p->design->vars[j];
            v[i * (size_t)nv + (size_t)j] =
                dv->lower + u[j] * (dv->upper - dv->lower);
        }
    }
    ko_evaluator *ev1 = NULL, *ev2 = NULL;
    if (ko_evaluator_create(p, 1, &ev1) != KO_OK ||
        ko_evaluator_create(p, 2, &ev2) != KO_OK)
        return 1;
    ko_evaluator_run(ev2, v, batch < 64 ? batch : 64, e2); /* warm-up */
    for (int k = 0; k < rounds; k++) {
        double t0 = ko_now();
        ko_evaluator_run(ev1, v, batch, e1);
        t1[k] = ko_now() - t0;
        t0 = ko_now();
        ko_evaluator_run(ev2, v, batch, e2);
        t2[k] = ko_now() - t0;
    }
    /* Instructions and cycles a design on one thread, where exposed. */
    perfcount pc;
    perf_init(&pc);
    int have_pc = 0;
    if (pc.fd[0] >= 0) { /* one more run only when it can be counted */
        perf_start(&pc);
        ko_evaluator_run(ev1, v, batch, e1);
        have_pc = perf_stop(&pc);
    }
    perf_close(&pc);
    char ipd_s[32], cpd_s[32];
    json_num_or_null(ipd_s, sizeof ipd_s, have_pc,
                     (double)pc.val[0] / (double)batch);
    json_num_or_null(cpd_s, sizeof cpd_s, perf_cycles_ok(&pc, have_pc),
                     (double)pc.val[1] / (double)batch);
       double lock_ratio[LOCK_WIDTHS], lock_leave;
    if (lockstep_estimate(p, v, batch, lock_ratio, &lock_leave))
        return 1;
    int same = 1;
    size_t feasible = 0;
    for (size_t i = 0; i < batch; i++) {
        same &= memcmp(e1[i].obj, e2[i].obj, sizeof e1[i].obj) == 0 &&
                memcmp(e1[i].cons, e2[i].cons, sizeof e1[i].cons) == 0 &&
                e1[i].feasible == e2[i].feasible;
        feasible += (size_t)e1[i].feasible;
    }
    qsort(t1, (size_t)rounds, sizeof *t1, cmp_double);
    qsort(t2, (size_t)rounds, sizeof *t2, cmp_double);
    double d1 = (double)batch / t1[rounds / 2];
    double d2 = (double)batch / t2[rounds / 2];
    if (json) {
        printf("{\"kneeopt_version\": \"%s\", \"problem\": \"%s\", "
               "\"frames_per_design\": %zu, \"batch\": %zu, \"rounds\": %d, "
               "\"feasible_fraction\": %.4f, \"designs_per_second_1\": %.1f, "
               "\"designs_per_second_2\": %.1f, \"speedup_2\": %.3f, "
               "\"us_per_design_1\": %.2f, \"identical_1_vs_2\": %s, "
               "\"designs_per_second_per_core_scalar\": %.1f, "
               "\"designs_per_second_per_core_scalar_2_threads\": %.1f, "
               "\"designs_per_second_per_core_simd\": null, "
               "\"simd\": \"not built (the evaluator solves one design at "
               "a time; see lockstep_*)\", "
               "\"lockstep_iterations_ratio_2\": %.3f, "
               "\"lockstep_iterations_ratio_4\": %.3f, "
               "\"lockstep_iterations_ratio_8\": %.3f, "
               "\"lockstep_leave_fraction_min\": %.4f, "
               "\"instructions_per_design\": %s, \"cycles_per_design\": %s, "
               "\"counters\": \"%s\"}\n",
               KO_VERSION_STRING, p->path, p->nframes, batch, rounds,
               (double)feasible / (double)batch, d1, d2, d2 / d1, 1e6 / d1,
               same ? "true" : "false", d1, 0.5 * d2, lock_ratio[0],
               lock_ratio[1], lock_ratio[2], lock_leave, ipd_s, cpd_s,
               perf_source(&pc, have_pc));
    } else {
        printf("kneeopt %s batch-evaluator benchmark: %s\n", KO_VERSION_STRING,
               p->path);
        printf("  %zu designs (Sobol, %.1f %% feasible), %zu frames each, "
               "median of %d rounds\n",
               batch, 100.0 * (double)feasible / (double)batch, p->nframes,
               rounds);
        printf("  1 thread : %8.0f designs/s  (%.1f us a design)\n", d1,
               1e6 / d1);
        printf("  2 threads: %8.0f designs/s  speedup %.2f\n", d2, d2 / d1);
        printf("  results identical on 1 and 2 threads: %s\n",
               same ? "yes" : "NO");
        printf("  per core: %.0f designs/s (scalar; no SIMD evaluator built)\n",
               d1);
        printf("  lockstep estimate: lanes in index order would spend %.2fx "
               "(2 lanes), %.2fx (4), %.2fx (8) the scalar Newton "
               "iterations;\n  at least %.1f %% of the designs would leave "
               "the lockstep path\n",
               lock_ratio[0], lock_ratio[1], lock_ratio[2],
               100.0 * lock_leave);
        if (have_pc)
            printf("  %s instructions, %s cycles a design (1 thread)\n",
                   ipd_s, cpd_s);
        else
            printf("  instructions and cycles a design: %s\n", pc.why);
    }
    ko_evaluator_destroy(ev1);
    ko_evaluator_destroy(ev2);
    ko_sampler_destroy(s);
    free(v);
    free(e1);
    free(e2);
    free(t1);
    free(t2);
    ko_problem_destroy(p);
    return same ? 0 : 1;
}
