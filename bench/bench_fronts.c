/*
 * bench_fronts.c - front quality against cost: hypervolume against design
 * evaluations and against CPU time for the samplers, each NLopt family and
 * Ipopt, measured in one run on one problem.
 *
 *   kneeopt_bench_fronts [DESIGN_PROBLEM] [--out DIR] [--quick]
 *                        [--threads N]
 *
 * Every method runs as `kneeopt optimize` does (ko_search_run, curves off)
 * into a temporary directory; its evaluations.csv is replayed in order
 * into a Pareto archive to give the hypervolume after every evaluation
 * (with the problem's own reference point), and the process CPU time is
 * read after every batch or round.  The cost of one plain design
 * evaluation is the Sobol run's CPU time over its evaluations, so every
 * method's CPU time can be read as "plain evaluations' worth".
 *
 * The reference front is the union of every method's front (all runs of
 * this benchmark); each method's share of its hypervolume is reported,
 * with the evaluations and the CPU cost at which it first reached 99.5 %
 * and 99.9 %.  Writes DIR/table.md, DIR/table.csv, DIR/curves.csv and
 * DIR/hypervolume.svg (default DIR: results/front_quality).
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "kneeopt/archive.h"
#include "kneeopt/design.h"
#include "kneeopt/problem.h"
#include "kneeopt/sampler.h"
#include "kneeopt/search.h"
#include "kneeopt/status.h"
#include "kneeopt/version.h"
#include "io/atomic.h"
#include "plot/svgplot.h"

static double cpu_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double wall_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/*
 * The cost of an evaluation with gradients as a multiple of one without:
 * the first n feasible designs of the Sobol sample, one thread, each
 * evaluated plainly, then evaluated and differentiated (median of 5).
 */
static double gradient_cost(const char *path, size_t n, double *plain_ms)
{
    char err[1024];
    ko_problem *p = NULL;
    if (ko_problem_load(path, NULL, 0, &p, err, sizeof err) != KO_OK ||
        ko_design_prepare(p, NULL, err, sizeof err) != KO_OK)
        return NAN;
    const ko_design_def *d = p->design;
    ko_smooth_layout lay;
    int nl = ko_design_smooth_layout(p, &lay);
    ko_design_ws *ws = NULL;
    ko_design_ws_create(p, &ws);
    double *val = malloc((size_t)nl * sizeof *val),
           *dval = malloc((size_t)nl * (size_t)d->nvars * sizeof *dval),
           *vs = malloc(n * (size_t)d->nvars * sizeof *vs);
    ko_sampler *s = NULL;
    if (ko_sampler_create(KO_SAMPLER_SOBOL, d->nvars, 100 * n, 1, &s) !=
        KO_OK) {
        free(val), free(dval), free(vs);
        ko_design_ws_destroy(ws);
        ko_problem_destroy(p);
        return NAN;
    }
    size_t got = 0;
    for (uint64_t i = 0; got < n && i < 100 * n; i++) {
        double u[KO_MAX_DVARS], *v = vs + got * (size_t)d->nvars;
        ko_design_eval e;
        ko_sampler_point(s, i, u);
        for (int j = 0; j < d->nvars; j++)
            v[j] =
                d->vars[j].lower + u[j] * (d->vars[j].upper - d->vars[j].lower);
        ko_design_evaluate(p, v, ws, &e);
        got += e.feasible;
    }
    if (got == 0) { /* no feasible design in the sample: nothing to time */
        ko_sampler_destroy(s);
        free(val), free(dval), free(vs);
        ko_design_ws_destroy(ws);
        ko_problem_destroy(p);
        return NAN;
    }
    double tp[5], tg[5];
    for (int r = 0; r < 5; r++) {
        double t0 = cpu_now();
        for (size_t k = 0; k < got; k++) {
            ko_design_eval e;
            ko_design_evaluate(p, vs + k * (size_t)d->nvars, ws, &e);
        }
        double t1 = cpu_now();
        for (size_t k = 0; k < got; k++) {
            ko_design_eval e;
            const double *v = vs + k * (size_t)d->nvars;
            ko_design_evaluate(p, v, ws, &e);
            ko_design_smooth_values(p, ws, &e, val);
            ko_design_gradient(p, ws, v, &e, val, dval);
        }
        double t2 = cpu_now();
        tp[r] = t1 - t0;
        tg[r] = t2 - t1;
    }
    /* medians */
    for (int a = 0; a < 5; a++)
        for (int b = a + 1; b < 5; b++) {
            if (tp[b] < tp[a]) {
                double t = tp[a];
                tp[a] = tp[b];
                tp[b] = t;
            }
            if (tg[b] < tg[a]) {
                double t = tg[a];
                tg[a] = tg[b];
                tg[b] = t;
            }
        }
    *plain_ms = 1e3 * tp[2] / (double)got;
    ko_sampler_destroy(s);
    free(val), free(dval), free(vs);
    ko_design_ws_destroy(ws);
    ko_problem_destroy(p);
    return tg[2] / tp[2];
}

typedef struct method {
    const char *algorithm;
    const char *label;
    uint64_t budget;
    const char *opts[4];
    /* results */
    double cpu, wall;
    size_t n;       /* evaluations */
    double *hv;     /* hv[k]: after k+1 evaluations */
    double *cpu_at; /* CPU seconds after k+1 evaluations */
    double *front;  /* its front, (f0, f1) minimisation pairs */
    size_t nfront;
    int ok;
} method;

/* (done, cpu) after every batch, to spread CPU over the evaluations. */
typedef struct trace {
    size_t n, cap;
    double *done, *cpu;
} trace;

static double trace_c0;

static void on_progress(void *ctx, const ko_search_progress *pr)
{
    trace *t = ctx;
    if (t->n == t->cap) {
        t->cap = t->cap ? 2 * t->cap : 256;
        t->done = realloc(t->done, t->cap * sizeof *t->done);
        t->cpu = realloc(t->cpu, t->cap * sizeof *t->cpu);
    }
    t->done[t->n] = (double)pr->done;
    t->cpu[t->n] = cpu_now() - trace_c0;
    t->n++;
}

/* Column of a name in a CSV header line. */
static int column(const char *header, const char *name)
{
    int col = 0;
    size_t len = strlen(name);
    for (const char *s = header; *s && *s != '\n'; col++) {
        size_t f = strcspn(s, ",\n");
        if (f == len && !strncmp(s, name, len))
            return col;
        s += f;
        if (*s == ',')
            s++;
    }
    return -1;
}

static const char *nth(const char *line, int col)
{
    for (int i = 0; i < col && line; i++) {
        line = strchr(line, ',');
        if (line)
            line++;
    }
    return line;
}

/* Replays evaluations.csv: hypervolume after each evaluation. */
static int replay(const char *dir, const ko_design_def *d, const double *ref,
                  method *m)
{
    char path[1400], *line = NULL;
    size_t cap = 0;
    snprintf(path, sizeof path, "%s/evaluations.csv", dir);
    FILE *f = fopen(path, "r");
    if (!f)
        return -1;
    ko_archive *a = NULL;
    ko_archive_create(2, &a);
    if (getline(&line, &cap, f) <= 0) {
        fclose(f);
        return -1;
    }
    int cfe = column(line, "feasible"), c0 = column(line, d->obj[0].name),
        c1 = column(line, d->obj[1].name);
    size_t cap_hv = 1024;
    m->hv = malloc(cap_hv * sizeof *m->hv);
    m->n = 0;
    double hv = 0.0;
    while (getline(&line, &cap, f) > 0) {
        if (m->n == cap_hv) {
            cap_hv *= 2;
            m->hv = realloc(m->hv, cap_hv * sizeof *m->hv);
        }
        if (atoi(nth(line, cfe)) == 1) {
            double fv[2] = {
                ko_design_min_value(d, 0, strtod(nth(line, c0), NULL)),
                ko_design_min_value(d, 1, strtod(nth(line, c1), NULL))};
            int entered = 0;
            ko_archive_add(a, fv, m->n, &entered);
            if (entered) {
                size_t na = ko_archive_size(a);
                double *pts = malloc(2 * na * sizeof *pts);
                for (size_t k = 0; k < na; k++) {
                    const double *fk;
                    ko_archive_get(a, k, &fk, NULL);
                    pts[2 * k] = fk[0];
                    pts[2 * k + 1] = fk[1];
                }
                hv = ko_hypervolume_2d(pts, na, ref);
                free(pts);
            }
        }
        m->hv[m->n++] = hv;
    }
    free(line);
    fclose(f);
    m->nfront = ko_archive_size(a);
    m->front = malloc((m->nfront ? m->nfront : 1) * 2 * sizeof *m->front);
    for (size_t k = 0; k < m->nfront; k++) {
        const double *fk;
        ko_archive_get(a, k, &fk, NULL);
        m->front[2 * k] = fk[0];
        m->front[2 * k + 1] = fk[1];
    }
    ko_archive_destroy(a);
    return 0;
}

/* First evaluation count (1-based) at which hv reaches share * ref; 0 if
 * never. */
static size_t first_reach(const method *m, double target)
{
    for (size_t k = 0; k < m->n; k++)
        if (m->hv[k] >= target)
            return k + 1;
    return 0;
}

int main(int argc, char **argv)
{
    const char *path = KO_SOURCE_DIR "/problems/hinge_design.yaml";
    const char *out = KO_SOURCE_DIR "/results/front_quality";
    int quick = 0, threads = 2;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--quick"))
            quick = 1;
        else if (!strcmp(argv[i], "--out") && i + 1 < argc)
            out = argv[++i];
        else if (!strcmp(argv[i], "--threads") && i + 1 < argc)
            threads = atoi(argv[++i]);
        else if (argv[i][0] != '-')
            path = argv[i];
        else {
            fprintf(stderr,
                    "usage: kneeopt_bench_fronts [DESIGN_PROBLEM] [--out DIR] "
                    "[--quick] [--threads N]\n");
            return 2;
        }
    }
#define M(alg, lab, bud, opt)                                                  \
    {                                                                          \
        .algorithm = alg, .label = lab, .budget = bud, .opts = { opt, NULL }   \
    }
    method ms[] = {
        M("sobol", "Sobol", quick ? 10000 : 100000, NULL),
        M("nlopt:slsqp", "NLopt SLSQP (exact gradients)", 5000, NULL),
        M("nlopt:slsqp", "NLopt SLSQP (finite differences)", 5000,
          "gradient=differences"),
        M("nlopt:slsqp", "NLopt SLSQP, budget 200", 200, NULL),
        M("nlopt:slsqp", "NLopt SLSQP, budget 300", 300, NULL),
        M("nlopt:mma", "NLopt MMA (exact gradients)", 5000, NULL),
        M("nlopt:ccsaq", "NLopt CCSAQ (exact gradients)", 5000, NULL),
        M("nlopt:cobyla", "NLopt COBYLA", 5000, NULL),
        M("nlopt:bobyqa", "NLopt BOBYQA (in AUGLAG)", 5000, NULL),
        M("nlopt:direct-l", "NLopt DIRECT-L", 5000, NULL),
        M("nlopt:isres", "NLopt ISRES", 5000, NULL),
        M("nlopt:mlsl", "NLopt MLSL + LBFGS (in AUGLAG)", 5000, NULL),
        M("ipopt", "Ipopt (epsilon continuation)", 5000, NULL),
        M("ipopt", "Ipopt (finite differences)", 5000, "gradient=differences"),
    };
#undef M
    size_t nm = sizeof ms / sizeof ms[0];
    if (quick)
        nm = 3; /* CI: Sobol and SLSQP both ways */
    double plain_ms = NAN,
           gcost = gradient_cost(path, quick ? 100 : 500, &plain_ms);
    fprintf(stderr,
            "bench_fronts: an evaluation with gradients costs %.2f "
            "evaluations without (one thread, %.3f ms each)\n",
            gcost, plain_ms);
    char tmpl[] = "/tmp/kneeopt_bench_fronts_XXXXXX";
    if (!mkdtemp(tmpl)) {
        perror("mkdtemp");
        return 1;
    }
    char err[2048];
    double ref[2] = {0, 0};
    const ko_design_def *d0 = NULL;
    ko_problem *keep = NULL;
    for (size_t i = 0; i < nm; i++) {
        method *m = &ms[i];
        ko_problem *p = NULL;
        if (ko_problem_load(path, NULL, 0, &p, err, sizeof err) != KO_OK) {
            fprintf(stderr, "%s\n", err);
            return 2;
        }
        if (!p->design || p->design->nobj != 2) {
            fprintf(stderr,
                    "%s: needs a design problem with two "
                    "objectives\n",
                    path);
            return 2;
        }
        char dir[1200];
        snprintf(dir, sizeof dir, "%s/m%02zu", tmpl, i);
        trace tr = {0};
        int nopt = 0;
        while (nopt < 4 && m->opts[nopt])
            nopt++;
        ko_search_opts so = {0};
        so.algorithm = m->algorithm;
        so.options = m->opts;
        so.noptions = nopt;
        so.budget = m->budget;
        so.threads = threads;
        so.seed = 1;
        so.dir = dir;
        so.curves = 0;
        so.command = "kneeopt_bench_fronts";
        so.progress = on_progress;
        so.progress_ctx = &tr;
        ko_search_result res;
        trace_c0 = cpu_now();
        double w0 = wall_now();
        int st = ko_search_run(p, &so, &res, err, sizeof err);
        m->cpu = cpu_now() - trace_c0;
        m->wall = wall_now() - w0;
        if (st != KO_OK) {
            fprintf(stderr, "%s: %s\n", m->label, err);
            ko_problem_destroy(p);
            continue;
        }
        for (int j = 0; j < 2; j++)
            ref[j] = ko_design_min_value(p->design, j, res.ref[j]);
        if (replay(dir, p->design, ref, m) == 0)
            m->ok = 1;
        /* CPU after evaluation k: interpolated between batch ends */
        m->cpu_at = malloc((m->n ? m->n : 1) * sizeof *m->cpu_at);
        for (size_t k = 0; k < m->n; k++) {
            double done = (double)(k + 1), c = m->cpu;
            for (size_t b = 0; b < tr.n; b++)
                if (tr.done[b] >= done) {
                    double d0b = b ? tr.done[b - 1] : 0.0,
                           c0b = b ? tr.cpu[b - 1] : 0.0;
                    c = c0b + (tr.cpu[b] - c0b) * (done - d0b) /
                                  fmax(tr.done[b] - d0b, 1.0);
                    break;
                }
            m->cpu_at[k] = c;
        }
        free(tr.done);
        free(tr.cpu);
        fprintf(stderr,
                "bench_fronts: %-36s %6zu evaluations, HV %.4f, "
                "%.2f s CPU, %.2f s wall\n",
                m->label, m->n, m->n ? m->hv[m->n - 1] : 0.0, m->cpu, m->wall);
        if (!keep) {
            keep = p;
            d0 = p->design;
        } else {
            ko_problem_destroy(p);
        }
    }
    /* the reference front: the union of every method's front */
    size_t nu = 0;
    for (size_t i = 0; i < nm; i++)
        nu += ms[i].ok ? ms[i].nfront : 0;
    double *u = malloc((nu ? nu : 1) * 2 * sizeof *u);
    nu = 0;
    for (size_t i = 0; i < nm; i++)
        if (ms[i].ok) {
            memcpy(u + 2 * nu, ms[i].front, 2 * ms[i].nfront * sizeof *u);
            nu += ms[i].nfront;
        }
    double hv_ref = ko_hypervolume_2d(u, nu, ref);
    free(u);
    double c_plain =
        ms[0].ok && ms[0].n ? ms[0].cpu / (double)ms[0].n : (double)NAN;

    char p_md[1300], p_csv[1300], p_cur[1300], p_svg[1300];
    if (ko_mkdir_p(out, err, sizeof err) != KO_OK) {
        fprintf(stderr, "%s\n", err);
        return 1;
    }
    snprintf(p_md, sizeof p_md, "%s/table.md", out);
    snprintf(p_csv, sizeof p_csv, "%s/table.csv", out);
    snprintf(p_cur, sizeof p_cur, "%s/curves.csv", out);
    snprintf(p_svg, sizeof p_svg, "%s/hypervolume.svg", out);
    FILE *md = fopen(p_md, "w"), *csv = fopen(p_csv, "w"),
         *cur = fopen(p_cur, "w");
    if (!md || !csv || !cur) {
        fprintf(stderr, "cannot write into %s\n", out);
        return 1;
    }
    char host[256] = "?";
    gethostname(host, sizeof host);
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    fprintf(md,
            "Front quality on `%s` (kneeopt %s, %ld cores, %d threads).\n"
            "Reference: the union of every method's front below, "
            "hypervolume %.4f\n(the problem's own reference point: "
            "%s %.6g, %s %.6g).  One plain design evaluation costs "
            "%.3f ms of CPU (the Sobol run).\n"
            "\"CPU cost\" is CPU time in plain evaluations' worth.  An "
            "evaluation with exact gradients costs %.2f evaluations without "
            "(one thread, feasible designs).\n\n",
            strncmp(path, KO_SOURCE_DIR "/", strlen(KO_SOURCE_DIR "/"))
                ? path
                : path + strlen(KO_SOURCE_DIR "/"),
            KO_VERSION_STRING, ncpu, threads, hv_ref, d0 ? d0->obj[0].name : "",
            d0 ? ko_design_min_value(d0, 0, ref[0]) : 0,
            d0 ? d0->obj[1].name : "", d0 ? ref[1] : 0, 1e3 * c_plain, gcost);
    fprintf(md,
            "| method | evaluations | CPU s | CPU cost | wall s | "
            "hypervolume | share | 99.5 %% at evals (CPU cost) | "
            "99.9 %% at evals (CPU cost) |\n|---|---|---|---|---|---|---|---"
            "|---|\n");
    fprintf(csv, "method,algorithm,evaluations,cpu_s,cpu_cost_plain_evals,"
                 "wall_s,hypervolume,share,evals_to_99.5,cost_to_99.5,"
                 "evals_to_99.9,cost_to_99.9\n");
    fprintf(cur, "method,evaluations,cpu_s,cpu_cost_plain_evals,hypervolume,"
                 "share\n");
    for (size_t i = 0; i < nm; i++) {
        method *m = &ms[i];
        if (!m->ok || m->n == 0)
            continue;
        double hv = m->hv[m->n - 1];
        size_t k5 = first_reach(m, 0.995 * hv_ref),
               k9 = first_reach(m, 0.999 * hv_ref);
        char s5[64] = "-", s9[64] = "-";
        if (k5)
            snprintf(s5, sizeof s5, "%zu (%.0f)", k5,
                     m->cpu_at[k5 - 1] / c_plain);
        if (k9)
            snprintf(s9, sizeof s9, "%zu (%.0f)", k9,
                     m->cpu_at[k9 - 1] / c_plain);
        fprintf(md,
                "| %s | %zu | %.2f | %.0f | %.2f | %.4f | %.2f %% | %s | "
                "%s |\n",
                m->label, m->n, m->cpu, m->cpu / c_plain, m->wall, hv,
                100.0 * hv / hv_ref, s5, s9);
        fprintf(csv,
                "\"%s\",%s,%zu,%.4f,%.1f,%.4f,%.6f,%.6f,%zu,%.1f,%zu,"
                "%.1f\n",
                m->label, m->algorithm, m->n, m->cpu, m->cpu / c_plain, m->wall,
                hv, hv / hv_ref, k5,
                k5 ? m->cpu_at[k5 - 1] / c_plain : (double)NAN, k9,
                k9 ? m->cpu_at[k9 - 1] / c_plain : (double)NAN);
        /* curves: about 200 points a method, log-spaced */
        size_t last = 0;
        for (size_t k = 1; k <= m->n; k++) {
            if (k != m->n && (double)k < 1.03 * (double)last + 1)
                continue;
            last = k;
            fprintf(cur, "\"%s\",%zu,%.4f,%.1f,%.6f,%.6f\n", m->label, k,
                    m->cpu_at[k - 1], m->cpu_at[k - 1] / c_plain, m->hv[k - 1],
                    m->hv[k - 1] / hv_ref);
        }
    }
    fclose(md);
    fclose(csv);
    fclose(cur);
    /* the plot: share of the reference against log10 CPU cost */
    ko_plot_series ser[16];
    double *xs[16] = {0}, *ys[16] = {0};
    size_t ns = 0;
    for (size_t i = 0; i < nm && ns < 16; i++) {
        method *m = &ms[i];
        if (!m->ok || m->n == 0)
            continue;
        xs[ns] = malloc(m->n * sizeof(double));
        ys[ns] = malloc(m->n * sizeof(double));
        size_t np = 0, last = 0;
        for (size_t k = 1; k <= m->n; k++) {
            if (k != m->n && (double)k < 1.03 * (double)last + 1)
                continue;
            last = k;
            if (m->hv[k - 1] <= 0.0)
                continue;
            xs[ns][np] = log10(fmax(m->cpu_at[k - 1] / c_plain, 1.0));
            ys[ns][np] = 100.0 * m->hv[k - 1] / hv_ref;
            np++;
        }
        ser[ns] =
            (ko_plot_series){.label = m->label, .x = xs[ns], .y = ys[ns],
                             .n = np, .style = KO_PLOT_LINE};
        ns++;
    }
    /* the same, zoomed on the last 5 %: where the methods part */
    ko_plot_series zser[16];
    double *zx[16] = {0}, *zy[16] = {0};
    for (size_t i = 0; i < ns; i++) {
        zx[i] = malloc((ser[i].n ? ser[i].n : 1) * sizeof(double));
        zy[i] = malloc((ser[i].n ? ser[i].n : 1) * sizeof(double));
        size_t nz = 0;
        for (size_t k = 0; k < ser[i].n; k++)
            if (ser[i].y[k] >= 95.0) {
                zx[i][nz] = ser[i].x[k];
                zy[i][nz++] = ser[i].y[k];
            }
        zser[i] = ser[i];
        zser[i].x = zx[i];
        zser[i].y = zy[i];
        zser[i].n = nz;
    }
    ko_plot_panel panels[2] = {
        {.title = "Hypervolume against CPU cost",
         .xlabel = "log10 CPU cost (plain design evaluations)",
         .ylabel = "hypervolume (% of the reference front)",
         .series = ser,
         .nseries = ns},
        {.title = "The last 5 %",
         .xlabel = "log10 CPU cost (plain design evaluations)",
         .ylabel = "hypervolume (% of the reference front)",
         .series = zser,
         .nseries = ns}};
    char title[256];
    snprintf(title, sizeof title, "Front quality on %s (%d threads)",
             keep ? keep->name : "", threads);
    if (ko_svg_plot(p_svg, title, panels, 2, 1, err, sizeof err) != KO_OK)
        fprintf(stderr, "%s\n", err);
    for (size_t i = 0; i < ns; i++) {
        free(xs[i]);
        free(ys[i]);
        free(zx[i]);
        free(zy[i]);
    }
    char cmd[1400];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpl);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", tmpl);
    /* the table on standard output too */
    FILE *t = fopen(p_md, "r");
    int c;
    while (t && (c = fgetc(t)) != EOF)
        putchar(c);
    if (t)
        fclose(t);
    for (size_t i = 0; i < nm; i++) {
        free(ms[i].hv);
        free(ms[i].cpu_at);
        free(ms[i].front);
    }
    ko_problem_destroy(keep);
    return 0;
}
