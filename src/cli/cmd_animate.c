/* cmd_animate.c - `kneeopt animate`: one design in motion, as HTML. */
#include "cli/cli.h"
#include "kneeopt/design.h"
#include "kneeopt/problem.h"
#include "kneeopt/status.h"
#include "report/report.h"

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

int ko_cmd_animate(int argc, char *const *argv, FILE *out, FILE *err)
{
    ko_args a = {argc, argv, 1, NULL, NULL, 0, ""};
    ko_cli_common c = {.cmd = "animate"};
    const char *o;

    while ((o = ko_args_next(&a, KO_CLI_COMMON_VALUES))) {
        int h = ko_cli_common_opt(&a, o, &c, out, err);
        if (h < 0)
            return c.exit;
        if (h > 0)
            continue;
        return ko_cli_usage_error(err, "animate", "unknown option '%s'",
                                  a.opt);
    }
    int rc = ko_cli_common_check(&c, 1, "HTML file", err);
    if (rc != KO_EXIT_OK)
        return rc;
    if ((rc = ko_cli_refuse_problem_output(err, "animate", c.problem, "-o",
                                           c.output)) != KO_EXIT_OK)
        return rc;

    /* As `evaluate`: a --set of a design variable goes to the design
     * vector, the others override the file. */
    ko_problem *p = NULL;
    if ((rc = ko_cli_load(err, c.problem, NULL, 0, 0, &p)) != KO_EXIT_OK)
        return rc;
    double v[KO_MAX_DVARS];
    int setv[KO_MAX_DVARS] = {0};
    const char *plain[KO_CLI_MAX_SETS];
    size_t nplain = 0;
    char msg[1024] = "";
    for (size_t i = 0; i < c.nsets; i++) {
        size_t kl = (size_t)(strchr(c.sets[i], '=') - c.sets[i]);
        int j = p->design ? find_var(p->design, c.sets[i], kl) : -1;
        if (j < 0) {
            plain[nplain++] = c.sets[i];
            continue;
        }
        char *end;
        const char *val = c.sets[i] + kl + 1;
        double x = strtod(val, &end);
        if (end == val || *end || !isfinite(x)) {
            fprintf(err, "kneeopt: error: --set %.*s: '%s' is not a finite "
                    "number\n", (int)kl, c.sets[i], val);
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
        if ((rc = ko_cli_load(err, c.problem, plain, nplain, 0, &p)) !=
            KO_EXIT_OK)
            return rc;
    }
    if (p->design) {
        double nom[KO_MAX_DVARS];
        ko_design_nominal(p, nom);
        for (int j = 0; j < p->design->nvars; j++)
            if (!setv[j])
                v[j] = nom[j];
    }
    /* the title names the problem and every --set */
    char title[1024];
    size_t tl = (size_t)snprintf(title, sizeof title, "kneeopt animate: %s",
                                 p->name);
    for (size_t i = 0; i < c.nsets && tl < sizeof title; i++)
        tl += (size_t)snprintf(title + tl, sizeof title - tl, "%s%s",
                               i ? ", " : " (", c.sets[i]);
    if (c.nsets && tl < sizeof title - 1)
        strcat(title, ")");
    ko_report_info info;
    int st = ko_report_animate(p, p->design ? v : NULL, title, c.output, &info,
                               msg, sizeof msg);
    if (st != KO_OK) {
        fprintf(err, "kneeopt: error: %s\n", msg[0] ? msg : ko_status_str(st));
        rc = st == KO_ERR_IO || st == KO_ERR_NOMEM ? KO_EXIT_FAILURE
                                                   : KO_EXIT_USAGE;
    } else {
        if (!c.quiet)
            fprintf(err, "kneeopt: wrote %s (%.0f kB)\n", c.output,
                    info.bytes / 1024.0);
        rc = KO_EXIT_OK;
    }
    ko_problem_destroy(p);
    return rc;
}
