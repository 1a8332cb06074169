/* cmd_animate.c - `kneeopt animate`: one design in motion, as HTML. */
#include "cli/cli.h"
#include "kneeopt/design.h"
#include "kneeopt/hinged.h"
#include "kneeopt/model.h"
#include "kneeopt/natural.h"
#include "kneeopt/problem.h"
#include "kneeopt/solver.h"
#include "kneeopt/status.h"
#include "report/report.h"

#include <stdlib.h>
#include <string.h>

int ko_cmd_animate(int argc, char *const *argv, FILE *out, FILE *err)
{
    ko_args a = {.argc = argc, .argv = argv, .i = 1};
    ko_cli_common c = {.cmd = "animate"};
    const char *o;

    while ((o = ko_args_next(&a, KO_CLI_COMMON_VALUES))) {
        int h = ko_cli_common_opt(&a, o, &c, out, err);
        if (h < 0)
            return c.exit;
        if (h > 0)
            continue;
        return ko_cli_usage_error(err, "animate", "unknown option '%s'",
                                  a.arg);
    }
    int rc = ko_cli_common_check(&c, 1, "HTML file", err);
    if (rc != KO_EXIT_OK)
        return rc;
    if ((rc = ko_cli_refuse_problem_output(err, "animate", c.problem, "-o",
                                           c.output)) != KO_EXIT_OK)
        return rc;

    /* The design is the one sweep and evaluate see for the same --set
     * values (point.c).  A problem with a `design:` section is animated
     * as a design (its nominal one unless --set names its variables), so
     * that the page shows its variables against their bounds. */
    ko_cli_point pt;
    if ((rc = ko_cli_point_load(err, &c, 0, &pt)) != KO_EXIT_OK)
        return rc;
    ko_problem *p = pt.p;
    pt.is_design = p->design != NULL;
    ko_frame *frames = NULL;
    ko_model *m = NULL;
    ko_design_eval e;
    char msg[1024] = "";
    rc = KO_EXIT_FAILURE;
    if (!(frames = malloc(p->nframes * sizeof *frames))) {
        fprintf(err, "kneeopt: error: out of memory\n");
        goto done;
    }
    if (p->cls != ko_hinged_class() && p->cls != ko_natural_class()) {
        fprintf(err, "kneeopt: error: %s: model %s: the animation draws the "
                "hinged and natural models only\n", p->path, p->cls->name);
        rc = KO_EXIT_USAGE;
        goto done;
    }
    /* an unwritable page fails now, not after the work */
    if ((rc = ko_cli_probe_output(err, c.output)) != KO_EXIT_OK ||
        (rc = ko_cli_point_sweep(err, &pt, frames, NULL, &e)) != KO_EXIT_OK)
        goto done;
    /* a design whose geometry is invalid has no model: its page says so
     * and draws no bodies */
    if ((!pt.is_design || e.reason != KO_DREASON_GEOMETRY) &&
        (rc = ko_cli_point_model(err, &pt, &m)) != KO_EXIT_OK)
        goto done;
    char title[sizeof pt.title + 32];
    snprintf(title, sizeof title, "kneeopt animate: %s", pt.title);
    ko_report_info info;
    int st = ko_report_animate(p, pt.is_design ? pt.v : NULL,
                               pt.is_design ? &e : NULL, frames, m, title,
                               c.output, &info, msg, sizeof msg);
    if (st != KO_OK) {
        fprintf(err, "kneeopt: error: %s\n", msg[0] ? msg : ko_status_str(st));
        rc = st == KO_ERR_IO || st == KO_ERR_NOMEM ? KO_EXIT_FAILURE
                                                   : KO_EXIT_USAGE;
        goto done;
    }
    if (!c.quiet)
        fprintf(err, "kneeopt: wrote %s (%.0f kB)\n", c.output,
                info.bytes / 1024.0);
    rc = KO_EXIT_OK;
done:
    ko_model_destroy(m);
    free(frames);
    ko_cli_point_free(&pt);
    return rc;
}
