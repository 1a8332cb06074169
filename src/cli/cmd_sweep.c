/* cmd_sweep.c - `kneeopt sweep`: one flexion sweep to CSV. */
#include "cli/cli.h"
#include "io/atomic.h"
#include "io/csv.h"
#include "io/frames.h"
#include "plot/sweep_plot.h"
#include "kneeopt/problem.h"
#include "kneeopt/solver.h"
#include "kneeopt/status.h"
#include "io/clock.h"

#include <stdlib.h>
#include <string.h>
#include <time.h>

int ko_cmd_sweep(int argc, char *const *argv, FILE *out, FILE *err)
{
    ko_args a = {.argc = argc, .argv = argv, .i = 1};
    ko_cli_common c = {.cmd = "sweep"};
    const char *o, *plot = NULL;
    int exact = 0;

    while ((o = ko_args_next(&a, KO_CLI_COMMON_VALUES "|plot"))) {
        int h = ko_cli_common_opt(&a, o, &c, out, err);
        if (h < 0)
            return c.exit;
        if (h > 0)
            continue;
        if (!strcmp(o, "exact") && !a.value) {
            exact = 1;
            continue;
        }
        if (strcmp(o, "plot") != 0)
            return ko_cli_usage_error(err, "sweep", "unknown option '%s'",
                                      a.arg);
        if (!a.value || !*a.value)
            return ko_cli_usage_error(err, "sweep", "--plot needs a file");
        if (!strcmp(a.value, "-"))
            return ko_cli_usage_error(err, "sweep",
                                      "--plot -: the plot goes to a file "
                                      "(standard output is the CSV's); "
                                      "name an SVG file");
        plot = a.value;
    }
    int rc = ko_cli_common_check(&c, 0, NULL, err);
    if (rc != KO_EXIT_OK)
        return rc;
    const char *problem = c.problem, *output = c.output;
    const int quiet = c.quiet;
    if (output && strcmp(output, "-") == 0)
        output = NULL; /* standard output */
    if ((rc = ko_cli_refuse_problem_output(err, "sweep", problem, "-o",
                                           output)) != KO_EXIT_OK ||
        (rc = ko_cli_refuse_problem_output(err, "sweep", problem, "--plot",
                                           plot)) != KO_EXIT_OK ||
        (rc = ko_cli_refuse_same_output(err, "sweep", "-o", output, "--plot",
                                        plot)) != KO_EXIT_OK)
        return rc;

    char msg[1024] = "";
    ko_cli_point pt;
    ko_problem *p;
    ko_frame *frames = NULL;
    ko_afile *af = NULL;
    ko_design_eval e;
    int st;

    if ((rc = ko_cli_point_load(err, &c, 0, &pt)) != KO_EXIT_OK)
        return rc;
    p = pt.p;
    rc = KO_EXIT_FAILURE;
    frames = malloc(p->nframes * sizeof *frames);
    if (!frames) {
        fprintf(err, "kneeopt: error: out of memory\n");
        goto done;
    }
    /* Open the output before solving, so that an unwritable path fails
     * at once rather than after the work. */
    FILE *fp = out;
    /* an unwritable plot fails now, not after the work */
    if (ko_cli_probe_output(err, plot) != KO_EXIT_OK)
        goto done;
    if (output) {
        st = ko_afile_open(output, &af, msg, sizeof msg);
        if (st != KO_OK) {
            fprintf(err, "kneeopt: error: %s\n", msg);
            goto done;
        }
        fp = ko_afile_stream(af);
    }
    ko_sweep_stats stats;
    double t0 = ko_now();
    if ((rc = ko_cli_point_sweep(err, &pt, frames, &stats, &e)) !=
        KO_EXIT_OK)
        goto done;
    rc = KO_EXIT_FAILURE;
    double dt = ko_now() - t0;
    if (pt.is_design && e.reason == KO_DREASON_GEOMETRY) {
        fprintf(err, "kneeopt: error: %s: the design makes no model: %s\n",
                problem, e.detail);
        rc = KO_EXIT_USAGE;
        goto done;
    }
    if (ko_frames_write_csv_digits(fp, p->cls, frames, p->nframes,
                                   exact ? KO_CSV_DIGITS_EXACT
                                         : KO_FRAMES_DIGITS) != KO_OK) {
        /* (standard output is checked, and reported, by ko_cli_main) */
        if (af)
            fprintf(err, "kneeopt: error: writing %s failed\n", output);
        goto done;
    }
    if (af) {
        st = ko_afile_commit(af, msg, sizeof msg);
        af = NULL;
        if (st != KO_OK) {
            fprintf(err, "kneeopt: error: %s\n", msg);
            goto done;
        }
    } else {
        fflush(fp);
    }
    if (plot && (st = ko_sweep_plot(plot, pt.title, p->cls, frames, p->nframes,
                                    msg, sizeof msg)) != KO_OK) {
        fprintf(err, "kneeopt: error: %s\n", msg);
        goto done;
    }
    if (stats.nconverged < stats.nframes) {
        const ko_frame *f = &frames[stats.first_failed];
        fprintf(err,
                "kneeopt: warning: %zu of %zu frames did not converge; the "
                "first at theta = %g deg: %s (%s).  Every frame is written, "
                "failed ones with converged = 0%s.\n",
                stats.nframes - stats.nconverged, stats.nframes, f->theta,
                ko_reason_token(f->reason), ko_reason_message(f->reason),
                pt.is_design ? " (a design's sweep stops at its first "
                               "failed frame: the later ones are "
                               "not_reached)"
                             : "");
        rc = KO_EXIT_FAILURE;
    } else {
        if (!quiet)
            fprintf(err,
                    "kneeopt: %zu frames converged in %.3g ms (%.2f "
                    "iterations a frame)%s%s\n",
                    stats.nframes, 1e3 * dt,
                    stats.nframes
                        ? (double)stats.iterations / (double)stats.nframes
                        : 0.0,
                    output ? "; wrote " : "", output ? output : "");
        rc = KO_EXIT_OK;
    }
    if (pt.is_design && !e.feasible && !quiet)
        fprintf(err, "kneeopt: note: the design is infeasible: %s (%s)\n",
                ko_dreason_token(e.reason), e.detail);
done:
    ko_afile_abort(af);
    free(frames);
    ko_cli_point_free(&pt);
    return rc;
}
