/* cmd_study.c - `kneeopt study`: a sensitivity study to a directory. */
#include "cli/cli.h"
#include "plot/study_plot.h"
#include "io/atomic.h"
#include "io/outdir.h"
#include "io/study_out.h"
#include "kneeopt/problem.h"
#include "kneeopt/status.h"
#include "kneeopt/study.h"
#include "io/clock.h"

#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

typedef struct progress {
    FILE *err;
    double t0;
    int tty;     /* a terminal: one line rewritten in place */
    double last; /* when the last line was written (not a terminal) */
} progress;

static void on_progress(void *ctx, size_t done, size_t total)
{
    progress *p = ctx;
    double now = ko_now(), dt = now - p->t0;
    double left = done ? dt * (double)(total - done) / (double)done : 0.0;
    /* a log file gets whole lines, no carriage returns, one every 10 s */
    if (!p->tty && done != total && now - p->last < 10.0)
        return;
    p->last = now;
    fprintf(p->err, "%skneeopt: case %zu/%zu, %.1f s elapsed, ~%.0f s left%s",
            p->tty ? "\r" : "", done, total, dt, left, p->tty ? " " : "\n");
    if (p->tty && done == total)
        fputc('\n', p->err);
    fflush(p->err);
}

int ko_cmd_study(int argc, char *const *argv, FILE *out, FILE *err)
{
    ko_args a = {.argc = argc, .argv = argv, .i = 1};
    ko_cli_common c = {.cmd = "study"};
    int force_progress = 0, plot = 1, threads = 0;
    const char *o;

    while ((o = ko_args_next(&a, KO_CLI_COMMON_VALUES "|j|threads"))) {
        int h = ko_cli_common_opt(&a, o, &c, out, err);
        if (h < 0)
            return c.exit;
        if (h > 0)
            continue;
        if (!strcmp(o, "j") || !strcmp(o, "threads")) {
            int trc =
                ko_cli_threads_value(err, "study", a.opt, a.value, &threads);
            if (trc != KO_EXIT_OK)
                return trc;
        } else if (!strcmp(o, "no-plot") && !a.value) {
            plot = 0;
        } else if (!strcmp(o, "progress") && !a.value) {
            force_progress = 1;
        } else {
            return ko_cli_usage_error(err, "study", "unknown option '%s'",
                                      a.arg);
        }
    }
    int rc = ko_cli_common_check(&c, 1, "output directory", err);
    if (rc != KO_EXIT_OK)
        return rc;
    if (force_progress && c.quiet)
        return ko_cli_usage_error(err, "study",
                                  "--progress and --quiet contradict each "
                                  "other: give one of them");
    ko_cli_note_threads(err, threads, c.quiet);
    const char *problem = c.problem, *dir = c.output;
    const int quiet = c.quiet;

    char msg[1024];
    ko_problem *p = NULL;
    ko_study_result *r = NULL;
    ko_outdir_lock *lock = NULL;
    int st;

    if ((rc = ko_cli_load(err, problem, c.sets, c.nsets, 0, &p)) != KO_EXIT_OK)
        return rc;
    rc = KO_EXIT_FAILURE;
    if (p->study.naxes < 1) {
        fprintf(err,
                "kneeopt: error: %s: no `study:` section; see "
                "`kneeopt help problem`\n",
                problem);
        rc = KO_EXIT_USAGE;
        goto done;
    }
    /* A study keeps every frame of every case: say what it would take
     * rather than reserve it. */
    if (ko_study_bytes(p) > KO_STUDY_MAX_BYTES) {
        size_t ncases = 1;
        for (int k = 0; k < p->study.naxes; k++)
            ncases *= p->study.axes[k].n;
        fprintf(err,
                "kneeopt: error: %s: study.vary: %zu cases x %zu frames "
                "would keep %.1f GB in memory; a study keeps every frame of "
                "every case and may take at most %zu GiB; use fewer values, "
                "a larger flexion.step, or several studies\n",
                p->study.where, ncases, p->nframes,
                1e-9 * (double)ko_study_bytes(p), KO_STUDY_MAX_BYTES >> 30);
        rc = KO_EXIT_USAGE;
        goto done;
    }
    /* an MPI job: rank 0 goes on with the cases handed out over the
     * ranks, a worker runs the cases it is given until the study is done
     * (and writes nothing) */
    ko_study_spread spread;
    int served = 0;
    rc = ko_cli_distribute_study(err, p, threads, &spread, &served);
    if (served || rc != KO_EXIT_OK)
        goto done;
    rc = KO_EXIT_FAILURE;
    /* Fail on an unwritable directory before the work, not after. */
    st = ko_mkdir_p(dir, msg, sizeof msg);
    if (st != KO_OK) {
        fprintf(err, "kneeopt: error: %s\n", msg);
        goto done;
    }
    /* one run per directory, held until the last file is written */
    if ((st = ko_outdir_lock_take(dir, &lock, msg, sizeof msg)) == KO_OK)
        st = ko_study_claim_dir(p, dir, msg, sizeof msg);
    if (st != KO_OK) {
        fprintf(err, "kneeopt: error: %s\n", msg);
        rc = st == KO_ERR_INPUT ? KO_EXIT_USAGE : KO_EXIT_FAILURE;
        goto done;
    }
    progress pr = {err, ko_now(), isatty(fileno(err)), 0.0};
    int show = ko_cli_show_progress(err, force_progress, quiet);
    st = ko_study_run_spread(p, threads, &spread, show ? on_progress : NULL,
                             &pr, &r);
    ko_cli_distribute_study_note(err, quiet);
    if (st != KO_OK) {
        fprintf(err, "kneeopt: error: study failed: %s\n", ko_status_str(st));
        goto done;
    }
    st = ko_study_write(p, r, dir, plot, msg, sizeof msg);
    if (st == KO_OK && plot) {
        char name[512];
        ko_cli_title(p->name, c.sets, c.nsets, name, sizeof name);
        st = ko_study_plot(p, r, dir, name, msg, sizeof msg);
    }
    if (st != KO_OK) {
        fprintf(err, "kneeopt: error: %s\n", msg);
        goto done;
    }
    size_t bad = 0, notrun = 0;
    for (size_t i = 0; i < r->ncases; i++) {
        if (r->cases[i].status != KO_OK)
            notrun++;
        else if (r->cases[i].summary.nconverged < r->nframes)
            bad++;
    }
    for (size_t i = 0; i < r->ncases; i++)
        if (r->cases[i].status != KO_OK)
            fprintf(err, "kneeopt: warning: case %zu did not run: %s\n", i,
                    r->cases[i].err);
    if (bad)
        fprintf(err,
                "kneeopt: warning: %zu of %zu cases have frames that "
                "did not converge (see the `converged` column of "
                "%s/summary.csv)\n",
                bad, r->ncases, dir);
    if (!quiet)
        fprintf(err,
                "kneeopt: %zu cases x %zu frames in %.2f s; wrote "
                "%s/summary.csv\n",
                r->ncases, r->nframes, ko_now() - pr.t0, dir);
    rc = (bad || notrun) ? KO_EXIT_FAILURE : KO_EXIT_OK;
done:
    ko_outdir_lock_release(lock);
    ko_study_result_destroy(r);
    ko_problem_destroy(p);
    return rc;
}
