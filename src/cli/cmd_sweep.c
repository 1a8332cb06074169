/* cmd_sweep.c - `kneeopt sweep`: one flexion sweep to CSV. */
#include "cli/cli.h"
#include "io/atomic.h"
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
    ko_args a = {argc, argv, 1, NULL, NULL, 0, ""};
    ko_cli_common c = {.cmd = "sweep"};
    const char *o, *plot = NULL;

    while ((o = ko_args_next(&a, KO_CLI_COMMON_VALUES "|plot"))) {
        int h = ko_cli_common_opt(&a, o, &c, out, err);
        if (h < 0)
            return c.exit;
        if (h > 0)
            continue;
        if (strcmp(o, "plot") != 0)
            return ko_cli_usage_error(err, "sweep", "unknown option '%s'",
                                      a.opt);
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
                                           plot)) != KO_EXIT_OK)
        return rc;

    char msg[1024] = "";
    ko_problem *p = NULL;
    ko_model *m = NULL;
    ko_frame *frames = NULL;
    ko_afile *af = NULL;
    int st;

    if ((rc = ko_cli_load(err, problem, c.sets, c.nsets, 0, &p)) != KO_EXIT_OK)
        return rc;
    rc = KO_EXIT_FAILURE;
    st = ko_problem_model(p, &m, msg, sizeof msg);
    if (st != KO_OK) {
        fprintf(err, "kneeopt: error: %s: %s\n", problem, msg);
        rc = KO_EXIT_USAGE;
        goto done;
    }
    frames = malloc(p->nframes * sizeof *frames);
    if (!frames) {
        fprintf(err, "kneeopt: error: out of memory\n");
        goto done;
    }
    /* Open the output before solving, so that an unwritable path fails
     * at once rather than after the work. */
    FILE *fp = out;
    if (plot) {
        /* an unwritable plot fails now, not after the work */
        ko_afile *probe = NULL;
        if (ko_afile_open(plot, &probe, msg, sizeof msg) != KO_OK) {
            fprintf(err, "kneeopt: error: %s\n", msg);
            goto done;
        }
        ko_afile_abort(probe);
    }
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
    st = ko_sweep_run(m, p->theta, NULL, p->fq, p->nframes, p->x0, p->weights,
                      &p->solver, frames, &stats);
    if (st == KO_OK) /* load.mode measured or rig: each frame's Fq */
        st = ko_load_apply(&p->load, p->cls, frames, p->nframes,
                           p->solver.stop_on_failure, &stats);
    double dt = ko_now() - t0;
    if (st != KO_OK) {
        fprintf(err, "kneeopt: error: sweep failed: %s\n", ko_status_str(st));
        goto done;
    }
    if (ko_frames_write_csv(fp, p->cls, frames, p->nframes) != KO_OK) {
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
    if (plot && (st = ko_sweep_plot(plot, p->name, p->cls, frames, p->nframes,
                                    msg, sizeof msg)) != KO_OK) {
        fprintf(err, "kneeopt: error: %s\n", msg);
        goto done;
    }
    if (stats.nconverged < stats.nframes) {
        const ko_frame *f = &frames[stats.first_failed];
        fprintf(err,
                "kneeopt: warning: %zu of %zu frames did not converge; the "
                "first at theta = %g deg: %s (%s).  Every frame is written, "
                "failed ones with converged = 0.\n",
                stats.nframes - stats.nconverged, stats.nframes, f->theta,
                ko_reason_token(f->reason), ko_reason_message(f->reason));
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
done:
    ko_afile_abort(af);
    free(frames);
    ko_model_destroy(m);
    ko_problem_destroy(p);
    return rc;
}
