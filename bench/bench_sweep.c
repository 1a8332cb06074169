/*
 * bench_sweep.c - inner-solver throughput on the thesis sweep, against
 * MINPACK's lmder1 and hybrj1 on the same residual, the same analytic
 * Jacobian and the same warm starts, measured in the same run.  Each
 * MINPACK solver is timed at its matched tolerance (the loosest at which
 * it still meets kneeopt's own convergence criterion on every frame,
 * found here) and lmder1 also at tol 1e-10, the setting quoted before.
 *
 *   kneeopt_bench [PROBLEM] [--json] [--rounds N] [--sweeps N]
 *
 * Both solvers sweep the problem's flexion range (thesis: 0:0.2:90, 451
 * frames) one frame after another.  Each frame starts from the quartic
 * predictor through the solver's own five previous solutions (the rule
 * ko_sweep_run uses), the first frame from the converged state at
 * flexion.start, so neither pays for the first assembly.  Rounds
 * alternate between the two solvers and the median round is reported,
 * which keeps a shared, noisy machine from favouring either.
 */
#define _DEFAULT_SOURCE /* syscall(), for perf_event_open */
#include <cminpack.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/utsname.h>
#include <time.h>

#include "kneeopt/hinged.h"
#include "kneeopt/problem.h"
#include "kneeopt/solver.h"
#include "io/clock.h"
#include "kneeopt/status.h"
#include "kneeopt/version.h"
#include "perfcount.h"

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

typedef struct lm_ctx {
    const ko_model *m;
    const double *w;
    ko_frame_ctx frame; /* the same per-frame constants Newton uses */
    long nfev, njev;
} lm_ctx;

/* MINPACK callback: the weighted residual (iflag 1) or its Jacobian
 * (iflag 2, column-major with leading dimension ldfjac). */
static int lm_fcn(void *p, int m, int n, const double *x, double *fvec,
                  double *fjac, int ldfjac, int iflag)
{
    lm_ctx *c = p;
    double f[KO_MAX_X], J[KO_MAX_X * KO_MAX_X];
    (void)m;
    if (iflag == 1) {
        c->nfev++;
        if (c->m->cls->residual(c->m->self, &c->frame, x, f, NULL))
            return -1;
        for (int i = 0; i < n; i++)
            fvec[i] = c->w[i] * f[i];
    } else if (iflag == 2) {
        c->njev++;
        if (c->m->cls->residual(c->m->self, &c->frame, x, f, J))
            return -1;
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++)
                fjac[i + j * ldfjac] = c->w[i] * J[i * n + j];
    }
    return 0;
}

/* The sweep's predictor (src/solve/sweep.c, predict()): Lagrange
 * extrapolation through the newest solutions, up to five (quartic), on the
 * sweep's uniform steps. */
static void predict(int n, size_t k, const double *th, const double *X,
                    double *x)
{
    int m = k < 5 ? (int)k : 5;
    const size_t first = k - (size_t)m;
    /* the sweep's exact binomial weights one even step past five states */
    static const double binom[5] = {1.0, -5.0, 10.0, -10.0, 5.0};
    int even = m == 5;
    for (size_t j = first + 1; even && j <= k; j++)
        even = fabs((th[j] - th[j - 1]) - (th[k - 1] - th[k - 2])) <=
               1e-9 * fabs(th[k - 1] - th[k - 2]);
    for (int d = 0; d < n; d++)
        x[d] = 0.0;
    for (int i = 0; i < m; i++) {
        double L = 1.0;
        if (even)
            L = binom[i];
        else
            for (int j = 0; j < m; j++)
                if (j != i)
                    L *= (th[k] - th[first + (size_t)j]) /
                         (th[first + (size_t)i] - th[first + (size_t)j]);
        for (int d = 0; d < n; d++)
            x[d] += L * X[(first + (size_t)i) * KO_MAX_X + (size_t)d];
    }
}

typedef struct run {
    double seconds, max_resid;
    long iters, nfev, njev;
    size_t nconv;
} run;

static run sweep_newton(const ko_model *m, const ko_problem *p,
                        const double *xs, ko_frame *fr)
{
    run r = {0};
    ko_sweep_stats st;
    double t0 = ko_now();
    ko_sweep_run(m, p->theta, NULL, p->fq, p->nframes, xs, p->weights,
                 &p->solver, fr, &st);
    r.seconds = ko_now() - t0;
    r.iters = st.iterations;
    r.nfev = st.nfev;
    r.nconv = st.nconverged;
    for (size_t k = 0; k < p->nframes; k++)
        r.max_resid = fmax(r.max_resid, fr[k].residual);
    return r;
}

/* hybrj1's callback: the same system, square. */
static int hy_fcn(void *p, int n, const double *x, double *fvec, double *fjac,
                  int ldfjac, int iflag)
{
    return lm_fcn(p, n, n, x, fvec, fjac, ldfjac, iflag);
}

enum { LMDER1, HYBRJ1 };

/* A MINPACK sweep (lmder1 or hybrj1) at tolerance tol; use_predictor = 0
 * starts each frame from the previous solution, as the thesis's driver
 * did (x01 = x_opt).  max_resid is kneeopt's criterion, the largest
 * weighted residual max_i |w_i F_i| over every frame; nconv counts the
 * frames the solver itself calls converged. */
static run sweep_minpack(int solver, const ko_model *m, const ko_problem *p,
                         const double *xs, double *X, double tol,
                         int use_predictor)
{
    const int n = m->cls->nx;
    run r = {0};
    double x[KO_MAX_X], fvec[KO_MAX_X], fjac[KO_MAX_X * KO_MAX_X];
    double wa[(KO_MAX_X * (3 * KO_MAX_X + 13)) / 2 + 5 * KO_MAX_X +
              KO_MAX_X * KO_MAX_X];
    int ipvt[KO_MAX_X];
    lm_ctx c = {.m = m, .w = p->weights};
    double t0 = ko_now();
    for (size_t k = 0; k < p->nframes; k++) {
        if (k == 0)
            memcpy(x, xs, (size_t)n * sizeof *x);
        else if (use_predictor)
            predict(n, k, p->theta, X, x);
        else
            memcpy(x, X + (k - 1) * KO_MAX_X, (size_t)n * sizeof *x);
        ko_model_frame(m, p->theta[k], p->fq, &c.frame);
        int info =
            solver == LMDER1
                ? lmder1(lm_fcn, &c, n, n, x, fvec, fjac, n, tol, ipvt, wa,
                         (int)(sizeof wa / sizeof wa[0]))
                : hybrj1(hy_fcn, &c, n, x, fvec, fjac, n, tol, wa,
                         (int)(sizeof wa / sizeof wa[0]));
        /* the residual at the returned x (lmder1 leaves fvec there;
         * hybrj1 may not), as kneeopt's criterion measures it */
        lm_fcn(&c, n, n, x, fvec, NULL, n, 1);
        c.nfev--;
        for (int i = 0; i < n; i++)
            r.max_resid = fmax(r.max_resid, fabs(fvec[i]));
        r.nconv += solver == LMDER1 ? (info >= 1 && info <= 3) : info == 1;
        memcpy(X + k * KO_MAX_X, x, (size_t)n * sizeof *x);
    }
    r.seconds = ko_now() - t0;
    r.nfev = c.nfev;
    r.njev = c.njev;
    return r;
}

/* The loosest tolerance of 1e-10, 1e-9.5, ... 1e-3 at which the solver
 * still meets kneeopt's criterion (max |w_i F_i| <= ftol) on every frame,
 * every tighter one meeting it too; 0 if even 1e-10 does not. */
static double matched_tol(int solver, const ko_model *m, const ko_problem *p,
                          const double *xs, double *X, double ftol)
{
    double best = 0.0;
    for (int e = 0; e <= 14; e++) {
        double tol = pow(10.0, -10.0 + 0.5 * e);
        run r = sweep_minpack(solver, m, p, xs, X, tol, 1);
        if (!(r.max_resid <= ftol) || r.nconv < p->nframes)
            break;
        best = tol;
    }
    return best;
}

static double median_us(double *t, int rounds, size_t nf)
{
    qsort(t, (size_t)rounds, sizeof *t, cmp_double);
    return 1e6 * t[rounds / 2] / (double)nf;
}

int main(int argc, char **argv)
{
    const char *path = KO_SOURCE_DIR "/problems/hinged_thesis.yaml";
    int json = 0, rounds = 7, sweeps = 0;
    double tol = 1e-10;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--json"))
            json = 1;
        else if (!strcmp(argv[i], "--rounds") && i + 1 < argc)
            rounds = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--sweeps")) {
            /* a count, not atoi's guess: "x", -3 or 1e11 would have run
             * the timed bench or sweeps for days */
            char *end = NULL;
            long v = i + 1 < argc ? strtol(argv[++i], &end, 10) : 0;
            if (!end || end == argv[i] || *end || v < 1 || v > 100000) {
                fprintf(stderr,
                        "kneeopt_bench: --sweeps takes a whole number from "
                        "1 to 100000\n");
                return 2;
            }
            sweeps = (int)v;
        }
        else if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
            printf("usage: kneeopt_bench [PROBLEM] [--json] [--rounds N] "
                   "[--sweeps N]\n"
                   "Times the inner solver on one thread against MINPACK "
                   "lmder1 (same residual,\nJacobian and warm starts).\n"
                   "--sweeps N runs N of kneeopt's sweeps only, untimed, "
                   "for an instruction count:\n  valgrind --tool=callgrind "
                   "--toggle-collect=ko_sweep_run kneeopt_bench --sweeps 20\n"
                   "  (instructions a frame: the count / (N x frames); the "
                   "first frame's assembly is in it once)\n");
            return 0;
        } else
            path = argv[i];
    }
    if (rounds < 1)
        rounds = 1;

    char err[1024];
    ko_problem *p = NULL;
    ko_model *m = NULL;
    if (ko_problem_load(path, NULL, 0, &p, err, sizeof err) != KO_OK ||
        ko_problem_model(p, &m, err, sizeof err) != KO_OK) {
        fprintf(stderr, "kneeopt_bench: %s\n", err);
        return 2;
    }
    const size_t nf = p->nframes;
    ko_frame *fr = malloc(nf * sizeof *fr);
    double *X = malloc(nf * KO_MAX_X * sizeof *X);
    if (!fr || !X)
        return 1;

    /* The converged first frame: both sweeps start from it. */
    ko_sweep_run(m, p->theta, NULL, p->fq, 1, p->x0, p->weights, &p->solver, fr,
                 NULL);
    double xs[KO_MAX_X];
    memcpy(xs, fr[0].x, sizeof xs);
    if (sweeps > 0) {
        long its = 0, nfev = 0;
        for (int i = 0; i < sweeps; i++) {
            run r = sweep_newton(m, p, xs, fr);
            its += r.iters;
            nfev += r.nfev;
        }
        const double nfr = (double)sweeps * (double)nf;
        printf("%d sweeps of %zu frames: %.3f iterations, %.3f evaluations "
               "a frame\n",
               sweeps, nf, (double)its / nfr, (double)nfev / nfr);
        free(fr);
        free(X);
        ko_model_destroy(m);
        ko_problem_destroy(p);
        return 0;
    }

    /* The matched tolerances, found here: the loosest at which each
     * MINPACK solver still meets kneeopt's own criterion on every frame. */
    ko_solver_opts so;
    ko_solver_opts_resolve(&p->solver, &so);
    const double tol_lm = matched_tol(LMDER1, m, p, xs, X, so.ftol);
    const double tol_hy = matched_tol(HYBRJ1, m, p, xs, X, so.ftol);

    /* Five timed sweeps, rounds alternating between them: kneeopt;
     * lmder1 and hybrj1 at their matched tolerances; lmder1 at tol 1e-10
     * (150 times past kneeopt's criterion) with the same predictor, and
     * from the previous solution as the thesis driver did. */
    enum { NEWTON, LM_MATCHED, HY_MATCHED, LM_TIGHT, LM_PREV, NRUNS };
    const int solver_of[NRUNS] = {-1, LMDER1, HYBRJ1, LMDER1, LMDER1};
    const double tol_of[NRUNS] = {0, tol_lm > 0 ? tol_lm : tol,
                                  tol_hy > 0 ? tol_hy : tol, tol, tol};
    const int pred_of[NRUNS] = {1, 1, 1, 1, 0};
    run res[NRUNS];
    int reps[NRUNS];
    double *t[NRUNS];
    for (int j = 0; j < NRUNS; j++) {
        run r = j == NEWTON ? sweep_newton(m, p, xs, fr)
                            : sweep_minpack(solver_of[j], m, p, xs, X,
                                            tol_of[j], pred_of[j]);
        /* repetitions per round so that a round lasts about 0.2 s */
        reps[j] = (int)fmax(1.0, 0.2 / fmax(r.seconds, 1e-6));
        t[j] = malloc((size_t)rounds * sizeof *t[j]);
        if (!t[j])
            return 1;
    }
    for (int k = 0; k < rounds; k++)
        for (int j = 0; j < NRUNS; j++) {
            double sum = 0.0;
            for (int i = 0; i < reps[j]; i++) {
                res[j] = j == NEWTON ? sweep_newton(m, p, xs, fr)
                                     : sweep_minpack(solver_of[j], m, p, xs,
                                                     X, tol_of[j], pred_of[j]);
                sum += res[j].seconds;
            }
            t[j][k] = sum / reps[j];
        }
    /* X holds the last run's solutions: lmder1 at 1e-10 from the previous
     * frame; redo the tight predictor run for the agreement check */
    sweep_minpack(LMDER1, m, p, xs, X, tol, 1);
    double us[NRUNS];
    for (int j = 0; j < NRUNS; j++)
        us[j] = median_us(t[j], rounds, nf);
    const run rn = res[NEWTON], rl = res[LM_TIGHT], rp = res[LM_PREV];
    const run rm = res[LM_MATCHED], rh = res[HY_MATCHED];
    const double us_n = us[NEWTON], us_l = us[LM_TIGHT], us_p = us[LM_PREV];

    /* Instructions and cycles a frame of kneeopt's sweep, where the
     * processor's counters are exposed. */
    perfcount pc;
    perf_init(&pc);
    const int counted = 20;
    int have_pc = 0;
    if (pc.fd[0] >= 0) {
        perf_start(&pc);
        for (int i = 0; i < counted; i++)
            sweep_newton(m, p, xs, fr);
        have_pc = perf_stop(&pc);
    }
    perf_close(&pc);
    const double ipf = (double)pc.val[0] / ((double)counted * (double)nf);
    const double cpf = (double)pc.val[1] / ((double)counted * (double)nf);
    char ipf_s[32], cpf_s[32];
    json_num_or_null(ipf_s, sizeof ipf_s, have_pc, ipf);
    json_num_or_null(cpf_s, sizeof cpf_s, perf_cycles_ok(&pc, have_pc), cpf);
    /* The arithmetic floor of a hinged frame (issue 12's count: about 960
     * flops, 25 divisions or square roots and 3-4 sincos; 0.17 us on the
     * serial Newton chain, 0.21 us by throughput, at about 3.5 GHz): an
     * estimate, not a measurement; none for the other models. */
    const int hinged = strcmp(m->cls->name, "hinged") == 0;
    const double floor_us = 0.21;
    char floor_s[32], to_floor_s[32];
    snprintf(floor_s, sizeof floor_s, hinged ? "%.2f" : "null", floor_us);
    snprintf(to_floor_s, sizeof to_floor_s, hinged ? "%.2f" : "null",
             us_n / floor_us);

    /* Agreement of the two sweeps' solutions (largest difference in Fr). */
    double dfr = 0.0;
    for (size_t k = 0; k < nf; k++)
        dfr = fmax(dfr, fabs(fr[k].x[0] - X[k * KO_MAX_X]));

    struct utsname u;
    char machine[256] = "unknown", cpu[128] = "";
    FILE *ci = fopen("/proc/cpuinfo", "r");
    if (ci) {
        char line[256];
        while (fgets(line, sizeof line, ci))
            if (strncmp(line, "model name", 10) == 0) {
                char *c = strchr(line, ':');
                if (c) {
                    snprintf(cpu, sizeof cpu, "%s", c + 2);
                    cpu[strcspn(cpu, "\n\"")] = '\0';
                }
                break;
            }
        fclose(ci);
    }
    if (uname(&u) == 0)
        snprintf(machine, sizeof machine, "%s %s%s%s", u.sysname, u.machine,
                 *cpu ? ", " : "", cpu);
    if (json) {
        printf("{\"kneeopt_version\": \"%s\", \"problem\": \"%s\", "
               "\"machine\": \"%s\", \"threads\": 1, \"frames\": %zu, "
               "\"rounds\": %d, \"us_per_frame\": %.4f, "
               "\"frames_per_second\": %.0f, \"iterations_per_frame\": %.3f, "
               "\"evaluations_per_frame\": %.3f, \"max_residual\": %.3g, "
               "\"converged\": %zu, \"criterion\": %g, "
               "\"lmder1_matched_tol\": %g, "
               "\"lmder1_matched_us_per_frame\": %.4f, "
               "\"lmder1_matched_fev_per_frame\": %.3f, "
               "\"lmder1_matched_jev_per_frame\": %.3f, "
               "\"lmder1_matched_max_residual\": %.3g, "
               "\"speedup_vs_lmder1_matched\": %.2f, "
               "\"hybrj1_matched_tol\": %g, "
               "\"hybrj1_matched_us_per_frame\": %.4f, "
               "\"hybrj1_matched_max_residual\": %.3g, "
               "\"speedup_vs_hybrj1_matched\": %.2f, "
               "\"lmder1_us_per_frame\": %.4f, "
               "\"lmder1_frames_per_second\": %.0f, \"lmder1_tol\": %g, "
               "\"lmder1_fev_per_frame\": %.3f, \"lmder1_jev_per_frame\": "
               "%.3f, \"lmder1_max_residual\": %.3g, \"lmder1_converged\": "
               "%zu, \"speedup_vs_lmder1\": %.2f, "
               "\"lmder1_prev_us_per_frame\": %.4f, "
               "\"lmder1_prev_fev_per_frame\": %.3f, "
               "\"lmder1_prev_jev_per_frame\": %.3f, "
               "\"speedup_vs_lmder1_prev\": %.2f, \"max_abs_diff_Fr\": "
               "%.3g, \"instructions_per_frame\": %s, \"cycles_per_frame\": "
               "%s, \"counters\": \"%s\", "
               "\"floor_us_per_frame_estimate\": %s, "
               "\"times_floor\": %s}\n",
               KO_VERSION_STRING, p->path, machine, nf, rounds, us_n,
               1e6 / us_n, (double)rn.iters / (double)nf,
               (double)rn.nfev / (double)nf, rn.max_resid, rn.nconv, so.ftol,
               tol_lm, us[LM_MATCHED], (double)rm.nfev / (double)nf,
               (double)rm.njev / (double)nf, rm.max_resid,
               us[LM_MATCHED] / us_n, tol_hy, us[HY_MATCHED], rh.max_resid,
               us[HY_MATCHED] / us_n, us_l, 1e6 / us_l, tol,
               (double)rl.nfev / (double)nf, (double)rl.njev / (double)nf,
               rl.max_resid, rl.nconv, us_l / us_n, us_p,
               (double)rp.nfev / (double)nf, (double)rp.njev / (double)nf,
               us_p / us_n, dfr, ipf_s, cpf_s,
               perf_source(&pc, have_pc), floor_s,
               to_floor_s);
    } else {
        printf("kneeopt %s inner-solver benchmark, %s, 1 thread\n",
               KO_VERSION_STRING, machine);
        printf("problem %s: %zu frames, median of %d rounds; criterion max "
               "|w_i F_i| <= %g on every frame\n",
               p->path, nf, rounds, so.ftol);
        printf("  kneeopt Newton:    %8.3f us/frame  %9.0f frames/s  "
               "%.2f it/frame  max residual %.2g  %zu/%zu converged\n",
               us_n, 1e6 / us_n, (double)rn.iters / (double)nf, rn.max_resid,
               rn.nconv, nf);
        printf("  MINPACK lmder1 at its matched tol %-7g %8.3f us/frame  "
               "%.2f f + %.2f J evals/frame  max residual %.2g  -> %.1fx\n",
               tol_lm, us[LM_MATCHED], (double)rm.nfev / (double)nf,
               (double)rm.njev / (double)nf, rm.max_resid,
               us[LM_MATCHED] / us_n);
        printf("  MINPACK hybrj1 at its matched tol %-7g %8.3f us/frame  "
               "max residual %.2g  -> %.1fx\n",
               tol_hy, us[HY_MATCHED], rh.max_resid, us[HY_MATCHED] / us_n);
        printf("  (matched tol: the loosest of 1e-10, 10^-9.5, ... 1e-3 that "
               "still meets the criterion on every frame; 0 = none)\n");
        printf("  MINPACK lmder1 at tol %g:  %8.3f us/frame  %.2f f + %.2f J "
               "evals/frame  max residual %.2g  -> %.1fx\n",
               tol, us_l, (double)rl.nfev / (double)nf,
               (double)rl.njev / (double)nf, rl.max_resid, us_l / us_n);
        printf("  MINPACK lmder1 at tol %g from the previous solution "
               "(thesis driver): %8.3f us/frame  -> %.1fx\n",
               tol, us_p, us_p / us_n);
        printf("  (largest |dFr| between kneeopt and lmder1 at tol %g: "
               "%.2g N)\n",
               tol, dfr);
        if (have_pc)
            printf("  kneeopt: %.0f instructions, %s cycles a frame\n", ipf,
                   cpf_s);
        else
            printf("  instructions and cycles a frame: %s\n", pc.why);
        if (hinged)
            printf("  arithmetic floor (an estimate, not measured): about "
                   "%.2f us a frame; kneeopt at %.2fx it\n",
                   floor_us, us_n / floor_us);
    }
    for (int j = 0; j < NRUNS; j++)
        free(t[j]);
    free(fr);
    free(X);
    ko_model_destroy(m);
    ko_problem_destroy(p);
    return 0;
}
