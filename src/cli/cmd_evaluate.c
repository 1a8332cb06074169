/* cmd_evaluate.c - `kneeopt evaluate`: one design's objectives. */
#include "cli/cli.h"
#include "io/atomic.h"
#include "io/csv.h"
#include "io/json.h"
#include "io/frames.h"
#include "kneeopt/design.h"
#include "kneeopt/problem.h"
#include "kneeopt/status.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static int find_var(const ko_design_def *d, const char *key, size_t len)
{
    for (int i = 0; i < d->nvars; i++)
        if (strlen(d->vars[i].key) == len && !strncmp(d->vars[i].key, key, len))
            return i;
    return -1;
}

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
    ko_args a = {argc, argv, 1, NULL, NULL, 0, ""};
    ko_cli_common c = {.cmd = "evaluate"};
    const char *curves = NULL;
    int json = 0;
    const char *o;

    while ((o = ko_args_next(&a, KO_CLI_COMMON_VALUES "|curves"))) {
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
        } else if (!strcmp(o, "json") && !a.value) {
            json = 1;
        } else {
            return ko_cli_usage_error(err, "evaluate", "unknown option '%s'",
                                      a.opt);
        }
    }
    int rc = ko_cli_common_check(&c, 0, NULL, err);
    if (rc != KO_EXIT_OK)
        return rc;
    const char *problem = c.problem, *output = c.output;
    const char *const *sets = c.sets;
    const size_t nsets = c.nsets;
    if ((rc = ko_cli_refuse_problem_output(err, "evaluate", problem, "-o",
                                           output)) != KO_EXIT_OK ||
        (rc = ko_cli_refuse_problem_output(err, "evaluate", problem, "--curves",
                                           curves)) != KO_EXIT_OK)
        return rc;

    /* Design-variable --set values go to the design vector; the others
     * override the problem file.  The problem is read first without the
     * design ones, to know which keys are design variables. */
    char msg[1024] = "";
    ko_problem *p = NULL;
    int st;
    if ((rc = ko_cli_load(err, problem, NULL, 0, 1, &p)) != KO_EXIT_OK)
        return rc;
    rc = KO_EXIT_FAILURE;
    double v[KO_MAX_DVARS];
    int setv[KO_MAX_DVARS] = {0};
    size_t nplain = 0;
    const char *plain[KO_CLI_MAX_SETS];
    for (size_t i = 0; i < nsets; i++) {
        size_t kl = (size_t)(strchr(sets[i], '=') - sets[i]);
        int j = find_var(p->design, sets[i], kl);
        if (j < 0) {
            plain[nplain++] = sets[i];
            continue;
        }
        char *end;
        const char *val = sets[i] + kl + 1;
        double x = strtod(val, &end);
        if (end == val || *end || !isfinite(x)) {
            fprintf(err,
                    "kneeopt: error: --set %.*s: '%s' is not a finite "
                    "number\n",
                    (int)kl, sets[i], val);
            ko_problem_destroy(p);
            return KO_EXIT_USAGE;
        }
        if (p->design->vars[j].kind == KO_DVAR_SCALAR &&
            ko_problem_check_scalar(p, p->design->vars[j].key, x, msg,
                                    sizeof msg) != KO_OK) {
            fprintf(err, "kneeopt: error: --set %s\n", msg);
            ko_problem_destroy(p);
            return KO_EXIT_USAGE;
        }
        v[j] = x;
        setv[j] = 1;
    }
    if (nplain) {
        ko_problem_destroy(p);
        p = NULL;
        if ((rc = ko_cli_load(err, problem, plain, nplain, 1, &p)) !=
            KO_EXIT_OK)
            return rc;
        rc = KO_EXIT_FAILURE;
    }
    ko_design_def *d = p->design;
    double nom[KO_MAX_DVARS];
    ko_design_nominal(p, nom);
    for (int j = 0; j < d->nvars; j++) {
        if (!setv[j])
            v[j] = nom[j];
        else if (!c.quiet &&
                 (v[j] < d->vars[j].lower || v[j] > d->vars[j].upper))
            fprintf(err,
                    "kneeopt: note: %s = %g is outside its design range "
                    "[%g, %g]\n",
                    d->vars[j].key, v[j], d->vars[j].lower, d->vars[j].upper);
    }

    ko_design_ws *ws = NULL;
    ko_design_eval e;
    ko_afile *af = NULL;
    if ((st = ko_design_prepare(p, NULL, msg, sizeof msg)) != KO_OK) {
        fprintf(err, "kneeopt: error: %s\n", msg);
        rc = KO_EXIT_USAGE;
        goto done;
    }
    if ((st = ko_design_ws_create(p, &ws)) != KO_OK ||
        (st = ko_design_evaluate(p, v, ws, &e)) != KO_OK) {
        fprintf(err, "kneeopt: error: evaluation failed: %s\n",
                ko_status_str(st));
        goto done;
    }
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
        ko_frames_write_csv(ko_afile_stream(cf), p->cls,
                            ko_design_ws_frames(ws), p->nframes);
        if ((st = ko_afile_commit(cf, msg, sizeof msg)) != KO_OK) {
            fprintf(err, "kneeopt: error: %s\n", msg);
            goto done;
        }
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
    ko_design_ws_destroy(ws);
    ko_problem_destroy(p);
    return rc;
}
