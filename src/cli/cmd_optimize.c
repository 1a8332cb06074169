/* cmd_optimize.c - `kneeopt optimize`: a design-space search. */
#include "cli/cli.h"
#include "plot/front_plot.h"
#include "kneeopt/design.h"
#include "kneeopt/problem.h"
#include "kneeopt/sampler.h"
#include "kneeopt/search.h"
#include "kneeopt/status.h"
#include "io/clock.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

/* The only mutable static in the program: a signal handler can reach
 * nothing else.  It is set by SIGINT, SIGTERM and SIGHUP and polled
 * between batches. */
static volatile sig_atomic_t stop_requested;

static void on_signal(int sig)
{
    (void)sig;
    stop_requested = 1;
}

typedef struct progress {
    FILE *err;
    int tty;
    double last;
} progress;

static void on_progress(void *ctx, const ko_search_progress *pr)
{
    progress *p = ctx;
    double t = ko_now();
    int last = pr->done == pr->total;
    /* a terminal gets a live line; a log file a line every 10 s */
    if (!last && t - p->last < (p->tty ? 0.25 : 10.0))
        return;
    p->last = t;
    double left =
        pr->rate > 0 ? (double)(pr->total - pr->done) / pr->rate : 0.0;
    int h = (int)(left / 3600), m = (int)(fmod(left, 3600) / 60),
        s = (int)fmod(left, 60);
    char hv[32] = "n/a"; /* defined for two objectives only */
    if (isfinite(pr->hypervolume))
        snprintf(hv, sizeof hv, "%.6g", pr->hypervolume);
    /* an optimizer's budget is a ceiling: "at most", and time left at most */
    fprintf(p->err,
            "%skneeopt: %llu%s%llu designs (%.1f%%), %.0f/s, %llu "
            "feasible, front %zu, HV %s, %s%d:%02d:%02d left%s",
            p->tty ? "\r" : "", (unsigned long long)pr->done,
            pr->ceiling ? " of at most " : "/", (unsigned long long)pr->total,
            100.0 * (double)pr->done / (double)pr->total, pr->rate,
            (unsigned long long)pr->feasible, pr->front, hv,
            pr->ceiling ? "at most " : "", h, m, s, p->tty ? "  " : "\n");
    if (p->tty && last)
        fputc('\n', p->err);
    fflush(p->err);
}

/* A number of designs: digits (100000), or a decimal or scientific form
 * that is a whole number (1e6, 2.5e5).  Returns 1 with *n set, or 0. */
static int parse_designs(const char *s, unsigned long long *n)
{
    char *end;
    if (!s || !*s || s[strspn(s, "0123456789")] == '\0') {
        errno = 0;
        unsigned long long v = s && *s ? strtoull(s, &end, 10) : 0;
        if (!s || !*s || errno == ERANGE || v < 1)
            return 0;
        *n = v;
        return 1;
    }
    /* no sign, hex, inf or nan: only what a count is written with */
    if (s[strspn(s, "0123456789.eE+")] != '\0' || !isdigit((unsigned char)*s))
        return 0;
    double v = strtod(s, &end);
    /* 2^53: every whole number up to it is exact in a double */
    if (*end || !(v >= 1.0) || v > 9007199254740992.0 || v != floor(v))
        return 0;
    *n = (unsigned long long)v;
    return 1;
}

static int optimize(int argc, char *const *argv, FILE *out, FILE *err,
                    char *hint_drop);

/* " WORD", quoted for a POSIX shell where it needs it. */
static void put_shell_word(FILE *err, const char *w)
{
    if (w[0] && !w[strspn(w, "abcdefghijklmnopqrstuvwxyz"
                             "ABCDEFGHIJKLMNOPQRSTUVWXYZ"
                             "0123456789_-+=.,:/@%")]) {
        fprintf(err, " %s", w);
        return;
    }
    fputs(" '", err);
    for (; *w; w++)
        if (*w == '\'')
            fputs("'\\''", err);
        else
            fputc(*w, err);
    fputc('\'', err);
}

int ko_cmd_optimize(int argc, char *const *argv, FILE *out, FILE *err)
{
    /* the arguments the resume hint leaves out: it gives the options the
     * fingerprint checks itself, with the values this run used */
    char *hint_drop = calloc((size_t)argc + 1, 1);
    if (!hint_drop)
        return KO_EXIT_FAILURE;
    int rc = optimize(argc, argv, out, err, hint_drop);
    free(hint_drop);
    return rc;
}

static int optimize(int argc, char *const *argv, FILE *out, FILE *err,
                    char *hint_drop)
{
    ko_args a = {.argc = argc, .argv = argv, .i = 1};
    ko_cli_common c = {.cmd = "optimize"};
    ko_search_opts so = {0};
    int force_progress = 0;
    const char *o;

    so.algorithm = NULL; /* the problem file's, else sobol */
    int budget_given = 0;
    const char *opts[64], *cli_opts[64];
    const char *where[64 + KO_MAX_DOPTS];
    int ncli = 0;
    so.seed = 1;
    so.curves = 1;
    int arg_at = a.i;
    for (; (o = ko_args_next(&a, KO_CLI_COMMON_VALUES
                             "|algorithm|a|budget|n|threads|j|seed|opt"));
         arg_at = a.i) {
        if (!strcmp(o, "a") || !strcmp(o, "algorithm") || !strcmp(o, "n") ||
            !strcmp(o, "budget") || !strcmp(o, "seed") ||
            !strcmp(o, "resume") || !strcmp(o, "force"))
            for (int k = arg_at; k < a.i; k++)
                hint_drop[k] = 1;
        int h = ko_cli_common_opt(&a, o, &c, out, err);
        if (h < 0)
            return c.exit;
        if (h > 0)
            continue;
        char *end;
        if (!strcmp(o, "a") || !strcmp(o, "algorithm")) {
            if (!a.value || ko_search_algorithm_check(a.value) != KO_OK)
                return ko_cli_value_error(
                    err, "optimize", a.opt, a.value,
                    "unknown algorithm; expected one of: %s",
                    ko_search_algorithms());
            so.algorithm = a.value;
        } else if (!strcmp(o, "n") || !strcmp(o, "budget")) {
            unsigned long long b = 0;
            if (!parse_designs(a.value, &b))
                return ko_cli_value_error(
                    err, "optimize", a.opt, a.value,
                    "expected a whole number of designs >= 1, such as "
                    "100000, 1e6 or 2.5e5 (a sampler's limits: lhs at most "
                    "%u, sobol at most %u, grid at least 2^variables)",
                    KO_SAMPLER_LHS_MAX_POINTS, KO_SAMPLER_SOBOL_MAX_POINTS);
            so.budget = b;
            budget_given = 1;
        } else if (!strcmp(o, "j") || !strcmp(o, "threads")) {
            int trc = ko_cli_threads_value(err, "optimize", a.opt, a.value,
                                           &so.threads);
            if (trc != KO_EXIT_OK)
                return trc;
        } else if (!strcmp(o, "seed")) {
            errno = 0;
            unsigned long long sd = a.value ? strtoull(a.value, &end, 10) : 0;
            if (!a.value || !*a.value || *end || a.value[0] == '-' ||
                errno == ERANGE)
                return ko_cli_usage_error(err, "optimize",
                                          "--seed needs a whole number >= 0");
            so.seed = sd;
        } else if (!strcmp(o, "opt")) {
            if (!a.value || !strchr(a.value, '=') || a.value[0] == '=')
                return ko_cli_usage_error(
                    err, "optimize",
                    "--opt %s: expected KEY=VALUE (the keys: "
                    "kneeopt optimize --help, docs/optimizers.md)",
                    a.value ? a.value : "");
            if (ncli ==
                (int)(sizeof cli_opts / sizeof cli_opts[0]) - KO_MAX_DOPTS)
                return ko_cli_usage_error(
                    err, "optimize", "at most %d --opt options",
                    (int)(sizeof cli_opts / sizeof cli_opts[0]) - KO_MAX_DOPTS);
            cli_opts[ncli++] = a.value;
        } else if (!strcmp(o, "resume") && !a.value) {
            so.resume = 1;
        } else if (!strcmp(o, "force") && !a.value) {
            so.force = 1;
        } else if (!strcmp(o, "truncate-damaged") && !a.value) {
            so.truncate_damaged = 1;
        } else if (!strcmp(o, "csv") && !a.value) {
            so.csv = 1;
        } else if (!strcmp(o, "no-csv") && !a.value) {
            so.csv = -1;
        } else if (!strcmp(o, "no-curves") && !a.value) {
            so.curves = 0;
        } else if (!strcmp(o, "progress") && !a.value) {
            force_progress = 1;
        } else {
            return ko_cli_usage_error(err, "optimize", "unknown option '%s'",
                                      a.arg);
        }
    }
    int st = ko_cli_common_check(&c, 1, "output directory", err);
    if (st != KO_EXIT_OK)
        return st;
    if (force_progress && c.quiet)
        return ko_cli_usage_error(err, "optimize",
                                  "--progress and --quiet contradict each "
                                  "other: give one of them");
    if (so.resume && so.force)
        return ko_cli_usage_error(err, "optimize",
                                  "--resume continues the run in %s and "
                                  "--force replaces it: give one of them",
                                  c.output);
    if (so.truncate_damaged && !so.resume)
        return ko_cli_usage_error(err, "optimize",
                                  "--truncate-damaged repairs a run's store "
                                  "for --resume; give both");
    const char *problem = c.problem, *dir = c.output;
    const int quiet = c.quiet;
    ko_cli_note_threads(err, so.threads, quiet);

    char msg[2048] = "", cmd[2048] = "kneeopt";
    for (int i = 0; i < argc; i++) {
        strncat(cmd, " ", sizeof cmd - strlen(cmd) - 1);
        strncat(cmd, argv[i], sizeof cmd - strlen(cmd) - 1);
    }
    ko_problem *p = NULL;
    st = ko_cli_load(err, problem, c.sets, c.nsets, 1, &p);
    if (st != KO_EXIT_OK)
        return st;
    /* design.optimizer gives defaults; the command line overrides them
     * (its options come last: the last of a key wins) */
    const ko_design_def *dd = p->design;
    if (!so.algorithm)
        so.algorithm = dd->opt_algorithm[0] ? dd->opt_algorithm : "sobol";
    /* the file's options belong to the file's algorithm: another one
     * given with --algorithm starts from its own defaults */
    int file_opts =
        !dd->opt_algorithm[0] || !strcmp(so.algorithm, dd->opt_algorithm);
    for (int i = 0; file_opts && i < dd->nopts; i++) {
        opts[so.noptions] = dd->opt_kv[i];
        where[so.noptions++] = dd->opt_where[i];
    }
    for (int i = 0; i < ncli; i++) {
        opts[so.noptions] = cli_opts[i];
        where[so.noptions++] = NULL;
    }
    so.options = opts;
    so.option_where = where;
    /* a sampler's budget is its sample; an optimizer's a ceiling */
    if (!budget_given)
        so.budget = strchr(so.algorithm, ':') || !strcmp(so.algorithm, "ipopt")
                        ? 5000
                        : 10000;
    /* A sampler's size limits, said before any work (or any file). */
    ko_sampler_kind kind;
    if (ko_sampler_parse(so.algorithm, &kind) == KO_OK) {
        char why[256];
        if (ko_sampler_check(kind, dd->nvars, so.budget, why, sizeof why) !=
            KO_OK) {
            fprintf(err,
                    "kneeopt: error: --budget %llu: %s\n"
                    "Try 'kneeopt optimize --help' for more information.\n",
                    (unsigned long long)so.budget, why);
            ko_problem_destroy(p);
            return KO_EXIT_USAGE;
        }
        ko_sampler *g = NULL;
        if (kind == KO_SAMPLER_GRID && !quiet &&
            ko_sampler_create(kind, dd->nvars, so.budget, 0, &g) == KO_OK) {
            /* the largest full grid n^d <= budget: say what is left out */
            uint64_t size = ko_sampler_size(g);
            double lv = floor(pow((double)size, 1.0 / dd->nvars) + 0.5);
            if (size < so.budget)
                fprintf(err,
                        "kneeopt: note: a full grid of %d variables at %.0f "
                        "levels is %llu designs, %llu fewer than the budget "
                        "of %llu (the next, %.0f levels, is %.0f)\n",
                        dd->nvars, lv, (unsigned long long)size,
                        (unsigned long long)(so.budget - size),
                        (unsigned long long)so.budget, lv + 1.0,
                        pow(lv + 1.0, dd->nvars));
            ko_sampler_destroy(g);
        }
    }
    progress pr = {err, isatty(fileno(err)), 0.0};
    so.dir = dir;
    so.command = cmd;
    so.stop = &stop_requested;
    if (ko_cli_show_progress(err, force_progress, quiet)) {
        so.progress = on_progress;
        so.progress_ctx = &pr;
    }
    /* for tests and the impatient: how often the outputs are refreshed
     * while running (documented in docs/optimizers.md) */
    const char *rs = getenv("KNEEOPT_REFRESH_SECONDS");
    if (rs && *rs) {
        char *end;
        double v = strtod(rs, &end);
        if (*end || !(v > 0) || v > 1e6)
            return ko_cli_usage_error(err, "optimize",
                                      "KNEEOPT_REFRESH_SECONDS=%s: expected "
                                      "a number of seconds > 0",
                                      rs);
        so.refresh_seconds = v;
    }
    /* an MPI job: rank 0 goes on with the workers' backend, a worker
     * serves rank 0 until the search is done */
    int served = 0;
    st = ko_cli_distribute(err, p, &so, &so.backend, &served);
    if (served || st != KO_EXIT_OK) {
        ko_problem_destroy(p);
        return st;
    }
    struct sigaction sa, old_int, old_term, old_hup;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    stop_requested = 0;
    sigaction(SIGINT, &sa, &old_int);
    sigaction(SIGTERM, &sa, &old_term);
    /* a dropped terminal (or ssh session) stops the run cleanly too */
    sigaction(SIGHUP, &sa, &old_hup);

    ko_search_result res;
    char front_title[512];
    ko_cli_title(p->name, c.sets, c.nsets, front_title, sizeof front_title);
    so.plot_front = ko_front_plot;
    so.plot_ctx = front_title;
    st = ko_search_run(p, &so, &res, msg, sizeof msg);

    sigaction(SIGINT, &old_int, NULL);
    sigaction(SIGTERM, &old_term, NULL);
    sigaction(SIGHUP, &old_hup, NULL);
    int rc;
    ko_cli_distribute_note(err, quiet);
    if (st != KO_OK) {
        fprintf(err, "kneeopt: error: %s\n", msg);
        rc = (st == KO_ERR_INPUT || st == KO_ERR_RANGE) ? KO_EXIT_USAGE
                                                        : KO_EXIT_FAILURE;
    } else {
        char hv[48] = "n/a (not two objectives)";
        if (isfinite(res.hypervolume))
            snprintf(hv, sizeof hv, "%.6g", res.hypervolume);
        if (!quiet || res.interrupted)
            fprintf(err,
                    "kneeopt: %s: %llu designs evaluated%s, %llu "
                    "feasible, %zu on the Pareto front, hypervolume %s; "
                    "wrote %s/pareto.csv\n",
                    res.interrupted ? "interrupted" : "done",
                    (unsigned long long)res.evaluated,
                    res.resumed_from ? " (resumed)" : "",
                    (unsigned long long)res.feasible, res.front, hv, dir);
        if (res.repaired)
            fprintf(err,
                    "kneeopt: note: the damaged store was cut after its "
                    "first %llu designs; the rest were evaluated again\n",
                    (unsigned long long)res.resumed_from);
        if (res.csv_rewritten)
            fprintf(err,
                    "kneeopt: note: %s/evaluations.csv had been changed since "
                    "the run wrote it; it was written again from the store "
                    "(a copy you edit is best kept under another name)\n",
                    dir);
        if (!quiet && !res.csv) {
            char why[64] = "--no-csv";
            if (so.csv == 0)
                snprintf(why, sizeof why, "a budget above %d",
                         KO_SEARCH_CSV_AUTO);
            fprintf(err,
                    "kneeopt: evaluations.csv not kept (%s); the same "
                    "command with --resume --csv writes it from "
                    "%s/evaluations.bin\n",
                    why, dir);
        }
        uint64_t bad = res.evaluated - res.feasible;
        if (bad && (!quiet || !res.feasible)) {
            /* why the designs were infeasible, the commonest first */
            fprintf(err, "kneeopt: %llu infeasible:", (unsigned long long)bad);
            int shown[KO_DREASON_COUNT] = {0};
            for (int n = 0;; n++) {
                int best = -1;
                for (int k = 1; k < KO_DREASON_COUNT; k++)
                    if (!shown[k] && res.infeasible[k] &&
                        (best < 0 || res.infeasible[k] > res.infeasible[best]))
                        best = k;
                if (best < 0)
                    break;
                shown[best] = 1;
                fprintf(err, "%s %llu %s", n ? "," : "",
                        (unsigned long long)res.infeasible[best],
                        ko_dreason_token(best));
            }
            if (res.csv)
                fprintf(err,
                        " (the `reason` and `detail` columns of "
                        "%s/evaluations.csv)\n",
                        dir);
            else
                fprintf(err,
                        " (`kneeopt report %s` shows them; `--resume --csv` "
                        "writes evaluations.csv with its `reason` and "
                        "`detail` columns)\n",
                        dir);
        }
        if (res.interrupted) {
            /* pasteable: every option the run's fingerprint checks, with
             * the value this run used (a default included), then the rest
             * of the command line as given */
            char budget[32], seed[32];
            snprintf(budget, sizeof budget, "%llu",
                     (unsigned long long)so.budget);
            snprintf(seed, sizeof seed, "%llu", (unsigned long long)so.seed);
            fprintf(err, "kneeopt: continue with:\n  kneeopt");
            for (int i = 0; i < argc; i++)
                if (!hint_drop[i])
                    put_shell_word(err, argv[i]);
            const char *fixed[] = {"--algorithm", so.algorithm, "--budget",
                                   budget,        "--seed",     seed};
            for (size_t i = 0; i < sizeof fixed / sizeof fixed[0]; i++)
                put_shell_word(err, fixed[i]);
            fprintf(err, " --resume\n");
            rc = 130;
        } else if (res.feasible == 0) {
            fprintf(err,
                    "kneeopt: error: none of the %llu designs is feasible: "
                    "there is no Pareto front (see the reasons above; "
                    "widen the design ranges or relax the constraints)\n",
                    (unsigned long long)res.evaluated);
            rc = KO_EXIT_FAILURE;
        } else {
            rc = KO_EXIT_OK;
        }
    }
    ko_problem_destroy(p);
    return rc;
}
