/* cmd_report.c - `kneeopt report`: the HTML report of a search or study. */
#include "cli/cli.h"
#include "io/clock.h"
#include "io/outdir.h"
#include "kneeopt/status.h"
#include "report/report.h"

#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

/* Whether out is a file of the directory being reported (in it or in its
 * curves/) other than an HTML page: the run's or the study's own files
 * (pareto.csv, run.json, summary.csv, case_NNN.csv, ...) or the user's
 * beside them, which a report written over would destroy.  A FIFO is
 * not opened (stat: not a regular file, refused as one of the files). */
static int is_a_file_of(const char *dir, const char *out)
{
    struct stat sb;
    if (stat(out, &sb) != 0 || S_ISDIR(sb.st_mode))
        return 0;
    size_t n = strlen(out);
    if (n >= 5 && !strcmp(out + n - 5, ".html"))
        return 0;
    /* an earlier report under another name is written again */
    static const char page[] = "<!DOCTYPE html>";
    char head[sizeof page - 1];
    FILE *f = S_ISREG(sb.st_mode) ? fopen(out, "r") : NULL;
    int report = f && fread(head, 1, sizeof head, f) == sizeof head &&
                 !memcmp(head, page, sizeof head);
    if (f)
        fclose(f);
    if (report)
        return 0;
    const char *slash = strrchr(out, '/');
    char *parent = malloc(n + 2), *curves = malloc(strlen(dir) + 8);
    int in = 0;
    if (parent && curves) {
        snprintf(parent, n + 2, "%.*s", slash ? (int)(slash - out) + 1 : 1,
                 slash ? out : ".");
        snprintf(curves, strlen(dir) + 8, "%s/curves", dir);
        in = ko_same_file(parent, dir) || ko_same_file(parent, curves);
    }
    free(parent);
    free(curves);
    return in;
}

/* The store's read, on stderr: a line every 2 s once it has taken 1 s
 * (a store of 10^8 designs takes minutes; a small one says nothing). */
typedef struct progress {
    FILE *err;
    double t0, last;
} progress;

static void show_progress(void *ctx, int pass, long long done,
                          long long total, uint64_t designs)
{
    progress *pg = ctx;
    double now = ko_now();
    if (now - pg->t0 < 1.0 || now - pg->last < 2.0)
        return;
    pg->last = now;
    if (total > 0)
        fprintf(pg->err,
                "kneeopt: reading evaluations.bin, pass %d of 2: %.0f %% "
                "(%llu designs)\n",
                pass, 100.0 * (double)done / (double)total,
                (unsigned long long)designs);
    else
        fprintf(pg->err,
                "kneeopt: reading evaluations.bin, pass %d of 2: %llu "
                "designs\n",
                pass, (unsigned long long)designs);
}

int ko_cmd_report(int argc, char *const *argv, FILE *out, FILE *err)
{
    ko_args a = {.argc = argc, .argv = argv, .i = 1};
    ko_cli_common c = {.cmd = "report"};
    const char *o, *problem = NULL;

    while ((o = ko_args_next(&a, KO_CLI_COMMON_VALUES "|problem"))) {
        int h = ko_cli_common_opt(&a, o, &c, out, err);
        if (h < 0)
            return c.exit;
        if (h > 0)
            continue;
        if (strcmp(o, "problem") != 0)
            return ko_cli_usage_error(err, "report", "unknown option '%s'",
                                      a.arg);
        if (!a.value || !*a.value)
            return ko_cli_usage_error(err, "report", "--problem needs a file");
        problem = a.value;
    }
    if (!c.problem)
        return ko_cli_usage_error(err, "report", "no DIR given");
    if (c.nsets)
        return ko_cli_usage_error(err, "report",
                                  "--set: a report shows a run as it was; "
                                  "use `kneeopt animate` for another design");
    if (c.output && !strcmp(c.output, "-"))
        return ko_cli_usage_error(err, "report",
                                  "-o -: the report goes to a file");
    int rc;
    if ((rc = ko_cli_refuse_problem_output(err, "report", problem, "-o",
                                           c.output)) != KO_EXIT_OK)
        return rc;
    const char *dir = c.problem;
    int kind = ko_report_dir_kind(dir);
    if (kind == KO_REPORT_NONE) {
        fprintf(err,
                "kneeopt: error: %s: not a search or study directory (a "
                "search has run.json and pareto.csv, a study summary.csv)\n",
                dir);
        return KO_EXIT_USAGE;
    }
    if (kind == KO_REPORT_SIMULATE) {
        fprintf(err,
                "kneeopt: error: %s: a `kneeopt simulate` output (it has "
                "rmse.csv), which kneeopt report does not show yet; its "
                "TRIAL.svg files plot each trial's predicted and measured "
                "Fr, alpha and ma_pl, and rmse.csv and summary.csv hold the "
                "RMSE\n",
                dir);
        return KO_EXIT_USAGE;
    }
    if (problem && kind != KO_REPORT_SEARCH)
        return ko_cli_usage_error(err, "report",
                                  "--problem is for a search directory");
    if (c.output && is_a_file_of(dir, c.output))
        return ko_cli_usage_error(err, "report",
                                  "-o %s is a file of %s, which the report "
                                  "would overwrite; name another file (the "
                                  "default is %s/report.html)",
                                  c.output, dir, dir);
    char *deflt = NULL;
    const char *output = c.output;
    if (!output) {
        size_t n = strlen(dir) + 16;
        if (!(deflt = malloc(n))) {
            fprintf(err, "kneeopt: error: out of memory\n");
            return KO_EXIT_FAILURE;
        }
        snprintf(deflt, n, "%s/report.html", dir);
        output = deflt;
    }
    /* an unwritable page fails now, not after reading the run (a store
     * of 10^8 designs takes minutes) */
    if ((rc = ko_cli_probe_output(err, output)) != KO_EXIT_OK) {
        free(deflt);
        return rc;
    }
    char msg[1024] = "";
    ko_report_info info;
    double t0 = ko_now();
    progress pg = {err, t0, 0.0};
    ko_report_progress prog = {show_progress, &pg};
    int st = kind == KO_REPORT_SEARCH
                 ? ko_report_search(dir, problem, output,
                                    c.quiet ? NULL : &prog, &info, msg,
                                    sizeof msg)
                 : ko_report_study(dir, output, &info, msg, sizeof msg);
    double dt = ko_now() - t0;
    if (st != KO_OK) {
        fprintf(err, "kneeopt: error: %s\n", msg[0] ? msg : ko_status_str(st));
        rc = st == KO_ERR_IO || st == KO_ERR_NOMEM ? KO_EXIT_FAILURE
                                                   : KO_EXIT_USAGE;
    } else {
        if (info.note[0])
            fprintf(err, "kneeopt: warning: %s\n", info.note);
        if (!c.quiet)
            fprintf(err,
                    "kneeopt: wrote %s (%.0f kB; %zu %s, %zu other "
                    "evaluations drawn%s%s, %zu designs swept again) in "
                    "%.2f s\n",
                    output, info.bytes / 1024.0, info.designs,
                    kind == KO_REPORT_SEARCH ? "Pareto designs" : "cases",
                    info.cloud, info.cloud_from[0] ? " from " : "",
                    info.cloud_from, info.recomputed, dt);
        rc = KO_EXIT_OK;
    }
    free(deflt);
    return rc;
}
