/* cmd_evaluate.c - `kneeopt evaluate`: one design's objectives. */
#include "cli/cli.h"
#include "io/atomic.h"
#include "io/csv.h"
#include "io/json.h"
#include "io/frames.h"
#include "plot/sweep_plot.h"
#include "kneeopt/design.h"
#include "kneeopt/problem.h"
#include "kneeopt/status.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static void write_csv(FILE *fp, const ko_design_def *d, size_t nframes,
                      const double *v, const ko_design_eval *e)
{
    ko_csv c;
    ko_csv_init(&c, fp, KO_CSV_DIGITS_EXACT);
    ko_csv_row_begin(&c);
    for (int j = 0; j < d->nvars; j++)
        ko_csv_field_str(&c, d->vars[j].key);
    ko_csv_field_str(&c, "feasible");
    ko_csv_field_str(&c, "reason");
    for (int j = 0; j < d->nobj; j++)
        ko_csv_field_str(&c, d->obj[j].name);
    for (int j = 0; j < d->ncons; j++)
        ko_csv_field_str(&c, d->cons_names[j]);
    ko_csv_field_str(&c, "frames_converged");
    ko_csv_field_str(&c, "frames_not_reached");
    ko_csv_field_str(&c, "assembly");
    ko_csv_field_str(&c, "detail");
    ko_csv_row_end(&c);
    ko_csv_row_begin(&c);
    for (int j = 0; j < d->nvars; j++)
        ko_csv_field_num(&c, v[j], 0);
    ko_csv_field_int(&c, e->feasible);
    ko_csv_field_str(&c, ko_dreason_token(e->reason));
    for (int j = 0; j < d->nobj; j++)
        ko_csv_field_num(&c, e->obj[j], 0);
    for (int j = 0; j < d->ncons; j++)
        ko_csv_field_num(&c, e->cons[j], 0);
    ko_csv_field_int(&c, (long long)e->nconverged);
    ko_csv_field_int(&c, (long long)(nframes - e->nconverged - e->nfailed));
    ko_csv_field_str(&c, ko_assembly_token(e->assembly));
    ko_csv_field_str(&c, e->detail);
    ko_csv_row_end(&c);
}

static void write_json(FILE *fp, const ko_problem *p, const double *v,
                       const ko_design_eval *e)
{
    const ko_design_def *d = p->design;
    fprintf(fp, "{\"problem\": ");
    ko_json_str(fp, p->path);
    fprintf(fp, ", \"variables\": {");
    for (int j = 0; j < d->nvars; j++) {
        fprintf(fp, "%s", j ? ", " : "");
        ko_json_str(fp, d->vars[j].key);
        fputs(": ", fp);
        ko_json_num(fp, v[j]);
    }
    fprintf(fp, "}, \"feasible\": %s, \"reason\": ",
            e->feasible ? "true" : "false");
    ko_json_str(fp, ko_dreason_token(e->reason));
    fprintf(fp, ", \"detail\": ");
    ko_json_str(fp, e->detail);
    fprintf(fp, ", \"objectives\": {");
    for (int j = 0; j < d->nobj; j++) {
        fprintf(fp, "%s", j ? ", " : "");
        ko_json_str(fp, d->obj[j].name);
        fputs(": ", fp);
        ko_json_num(fp, e->obj[j]);
    }
    fprintf(fp, "}, \"constraints\": {");
    for (int j = 0; j < d->ncons; j++) {
        fprintf(fp, "%s", j ? ", " : "");
        ko_json_str(fp, d->cons_names[j]);
        fputs(": ", fp);
        ko_json_num(fp, e->cons[j]);
    }
    fprintf(fp,
            "}, \"frames\": %zu, \"frames_converged\": %zu, "
            "\"frames_failed\": %zu, \"frames_not_reached\": %zu, "
            "\"assembly\": \"%s\"}\n",
            p->nframes, e->nconverged, e->nfailed,
            p->nframes - e->nconverged - e->nfailed,
            ko_assembly_token(e->assembly));
}

int ko_cmd_evaluate(int argc, char *const *argv, FILE *out, FILE *err)
{
    ko_args a = {.argc = argc, .argv = argv, .i = 1};
    ko_cli_common c = {.cmd = "evaluate"};
    const char *curves = NULL, *plot = NULL;
    int json = 0;
    const char *o;

    while ((o = ko_args_next(&a, KO_CLI_COMMON_VALUES "|curves|plot"))) {
        int h = ko_cli_common_opt(&a, o, &c, out, err);
        if (h < 0)
            return c.exit;
        if (h > 0)
            continue;
        if (!strcmp(o, "curves")) {
            if (!a.value || !*a.value)
                return ko_cli_usage_error(err, "evaluate",
                                          "--curves needs a file");
            if (!strcmp(a.value, "-"))
                return ko_cli_usage_error(err, "evaluate",
                                          "--curves -: the curves go to a "
                                          "file (standard output is the "
                                          "evaluation's); name a CSV file");
            curves = a.value;
        } else if (!strcmp(o, "plot")) {
            if (!a.value || !*a.value)
                return ko_cli_usage_error(err, "evaluate",
                                          "--plot needs a file");
            if (!strcmp(a.value, "-"))
                return ko_cli_usage_error(err, "evaluate",
                                          "--plot -: the plot goes to a "
                                          "file (standard output is the "
                                          "evaluation's); name an SVG file");
            plot = a.value;
        } else if (!strcmp(o, "json") && !a.value) {
            json = 1;
        } else {
            return ko_cli_usage_error(err, "evaluate", "unknown option '%s'",
                                      a.arg);
        }
    }
    int rc = ko_cli_common_check(&c, 0, NULL, err);
    if (rc != KO_EXIT_OK)
        return rc;
    const char *problem = c.problem, *output = c.output;
    if ((rc = ko_cli_refuse_problem_output(err, "evaluate", problem, "-o",
                                           output)) != KO_EXIT_OK ||
        (rc = ko_cli_refuse_problem_output(err, "evaluate", problem, "--curves",
                                           curves)) != KO_EXIT_OK ||
        (rc = ko_cli_refuse_problem_output(err, "evaluate", problem, "--plot",
                                           plot)) != KO_EXIT_OK ||
        (rc = ko_cli_refuse_same_output(err, "evaluate", "-o", output,
                                        "--curves", curves)) != KO_EXIT_OK ||
        (rc = ko_cli_refuse_same_output(err, "evaluate", "-o", output,
                                        "--plot", plot)) != KO_EXIT_OK ||
        (rc = ko_cli_refuse_same_output(err, "evaluate", "--curves", curves,
                                        "--plot", plot)) != KO_EXIT_OK)
        return rc;

    /* Design-variable --set values go to the design vector; the others
     * override the problem file (point.c, shared with sweep). */
    char msg[1024] = "";
    ko_cli_point pt;
    ko_frame *frames = NULL;
    ko_design_eval e;
    ko_afile *af = NULL;
    int st;
    if ((rc = ko_cli_point_load(err, &c, 1, &pt)) != KO_EXIT_OK)
        return rc;
    const ko_problem *p = pt.p;
    const ko_design_def *d = p->design;
    const double *v = pt.v;
    rc = KO_EXIT_FAILURE;
    if (!(frames = malloc(p->nframes * sizeof *frames))) {
        fprintf(err, "kneeopt: error: out of memory\n");
        goto done;
    }
    /* every output that cannot be written fails now, not after the work */
    if ((rc = ko_cli_probe_output(err, output)) != KO_EXIT_OK ||
        (rc = ko_cli_probe_output(err, curves)) != KO_EXIT_OK ||
        (rc = ko_cli_probe_output(err, plot)) != KO_EXIT_OK)
        goto done;
    if ((rc = ko_cli_point_sweep(err, &pt, frames, NULL, &e)) != KO_EXIT_OK)
        goto done;
    rc = KO_EXIT_FAILURE;
    FILE *fp = out;
    if (output && strcmp(output, "-") != 0) {
        if ((st = ko_afile_open(output, &af, msg, sizeof msg)) != KO_OK) {
            fprintf(err, "kneeopt: error: %s\n", msg);
            goto done;
        }
        fp = ko_afile_stream(af);
    }
    if (json)
        write_json(fp, p, v, &e);
    else
        write_csv(fp, d, p->nframes, v, &e);
    if (af) {
        st = ko_afile_commit(af, msg, sizeof msg);
        af = NULL;
        if (st != KO_OK) {
            fprintf(err, "kneeopt: error: %s\n", msg);
            goto done;
        }
    }
    if (curves) {
        ko_afile *cf;
        if ((st = ko_afile_open(curves, &cf, msg, sizeof msg)) != KO_OK) {
            fprintf(err, "kneeopt: error: %s\n", msg);
            goto done;
        }
        ko_frames_write_csv(ko_afile_stream(cf), p->cls, frames, p->nframes);
        if ((st = ko_afile_commit(cf, msg, sizeof msg)) != KO_OK) {
            fprintf(err, "kneeopt: error: %s\n", msg);
            goto done;
        }
    }
    if (plot && (st = ko_sweep_plot(plot, pt.title, p->cls, frames,
                                    p->nframes, msg, sizeof msg)) != KO_OK) {
        fprintf(err, "kneeopt: error: %s\n", msg);
        goto done;
    }
    if (!e.feasible) {
        fprintf(err, "kneeopt: the design is infeasible: %s (%s)\n",
                ko_dreason_token(e.reason), e.detail);
        rc = KO_EXIT_FAILURE;
    } else {
        rc = KO_EXIT_OK;
    }
done:
    ko_afile_abort(af);
    free(frames);
    ko_cli_point_free(&pt);
    return rc;
}
