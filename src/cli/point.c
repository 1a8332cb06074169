/*
 * point.c - the one design a command looks at (sweep, evaluate, and the
 * report's animation): --set values split into design variables
 * (shape.NAME and the keys of design.variables) and plain overrides of
 * the problem file, the design vector, the point's model and its sweep.
 * Every command that shows one design goes through here, so that a row
 * of pareto.csv given as --set KEY=VALUE... means the same design to
 * each of them.
 */
#include "cli/cli.h"
#include "kneeopt/design.h"
#include "kneeopt/problem.h"
#include "kneeopt/status.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static int find_var(const ko_design_def *d, const char *key, size_t len)
{
    for (int i = 0; d && i < d->nvars; i++)
        if (strlen(d->vars[i].key) == len && !strncmp(d->vars[i].key, key, len))
            return i;
    return -1;
}

void ko_cli_title(const char *name, const char *const *sets, size_t nsets,
                  char *buf, size_t cap)
{
    size_t len = (size_t)snprintf(buf, cap, "%s", name);
    for (size_t i = 0; i < nsets && len < cap; i++) {
        const char *eq = strchr(sets[i], '=');
        char *end;
        double x = strtod(eq + 1, &end);
        int kl = (int)(eq - sets[i]);
        const char *sep = i ? ", " : " (";
        if (end != eq + 1 && !*end && isfinite(x))
            len += (size_t)snprintf(buf + len, cap - len, "%s%.*s=%.6g", sep,
                                    kl, sets[i], x);
        else
            len += (size_t)snprintf(buf + len, cap - len, "%s%s", sep,
                                    sets[i]);
    }
    if (nsets && len + 1 < cap)
        snprintf(buf + len, cap - len, ")");
}

int ko_cli_point_load(FILE *err, const ko_cli_common *c, int need_design,
                      ko_cli_point *pt)
{
    char msg[1024] = "";
    int rc;
    memset(pt, 0, sizeof *pt);
    /* The problem is read first without any --set, to know which keys
     * are design variables; then again with the others. */
    if ((rc = ko_cli_load(err, c->problem, NULL, 0, need_design, &pt->p)) !=
        KO_EXIT_OK)
        return rc;
    const ko_design_def *d = pt->p->design;
    int setv[KO_MAX_DVARS] = {0};
    size_t nplain = 0;
    const char *plain[KO_CLI_MAX_SETS];
    for (size_t i = 0; i < c->nsets; i++) {
        const char *s = c->sets[i];
        size_t kl = (size_t)(strchr(s, '=') - s);
        int j = find_var(d, s, kl);
        if (j < 0 && kl > 6 && !strncmp(s, "shape.", 6)) {
            /* a shape mode is a design variable or nothing: say so
             * rather than "unknown key" from the problem reader */
            fprintf(err,
                    "kneeopt: error: --set %.*s: %s has no design variable "
                    "%.*s (%s); see `kneeopt help problem`\n",
                    (int)kl, s, c->problem, (int)kl, s,
                    d ? "its design.variables do not list it"
                      : "it has no `design:` section with shape modes");
            ko_cli_point_free(pt);
            return KO_EXIT_USAGE;
        }
        if (j < 0) {
            plain[nplain++] = s;
            continue;
        }
        char *end;
        const char *val = s + kl + 1;
        double x = strtod(val, &end);
        if (end == val || *end || !isfinite(x)) {
            fprintf(err,
                    "kneeopt: error: --set %.*s: '%s' is not a finite "
                    "number\n",
                    (int)kl, s, val);
            ko_cli_point_free(pt);
            return KO_EXIT_USAGE;
        }
        if (d->vars[j].kind == KO_DVAR_SCALAR &&
            ko_problem_check_scalar(pt->p, d->vars[j].key, x, msg,
                                    sizeof msg) != KO_OK) {
            fprintf(err, "kneeopt: error: --set %s\n", msg);
            ko_cli_point_free(pt);
            return KO_EXIT_USAGE;
        }
        pt->v[j] = x;
        setv[j] = 1;
        pt->ndesign++;
    }
    if (nplain) {
        ko_problem_destroy(pt->p);
        pt->p = NULL;
        if ((rc = ko_cli_load(err, c->problem, plain, nplain, need_design,
                              &pt->p)) != KO_EXIT_OK)
            return rc;
        d = pt->p->design;
    }
    pt->is_design = d && (need_design || pt->ndesign > 0);
    if (d) {
        double nom[KO_MAX_DVARS];
        ko_design_nominal(pt->p, nom);
        for (int j = 0; j < d->nvars; j++) {
            if (!setv[j])
                pt->v[j] = nom[j];
            else if (!c->quiet && (pt->v[j] < d->vars[j].lower ||
                                   pt->v[j] > d->vars[j].upper))
                fprintf(err,
                        "kneeopt: note: %s = %g is outside its design range "
                        "[%g, %g]\n",
                        d->vars[j].key, pt->v[j], d->vars[j].lower,
                        d->vars[j].upper);
        }
    }
    ko_cli_title(pt->p->name, c->sets, c->nsets, pt->title, sizeof pt->title);
    return KO_EXIT_OK;
}

void ko_cli_point_free(ko_cli_point *pt)
{
    if (!pt)
        return;
    ko_problem_destroy(pt->p);
    pt->p = NULL;
}

int ko_cli_point_model(FILE *err, const ko_cli_point *pt, ko_model **out)
{
    char msg[1024] = "";
    double fq;
    int st = pt->is_design ? ko_design_model(pt->p, pt->v, out, &fq, msg,
                                             sizeof msg)
                           : ko_problem_model(pt->p, out, msg, sizeof msg);
    if (st == KO_OK)
        return KO_EXIT_OK;
    if (st == KO_ERR_NOMEM) {
        fprintf(err, "kneeopt: error: out of memory\n");
        return KO_EXIT_FAILURE;
    }
    fprintf(err, "kneeopt: error: %s: %s\n", pt->p->path, msg);
    return KO_EXIT_USAGE;
}

/* Totals of a design's frames, as ko_sweep_run reports them. */
static void frame_stats(const ko_frame *fr, size_t n, ko_sweep_stats *s)
{
    memset(s, 0, sizeof *s);
    s->nframes = n;
    s->first_failed = n;
    s->first_fold = NAN;
    for (size_t k = 0; k < n; k++) {
        s->iterations += fr[k].iterations;
        if (fr[k].converged)
            s->nconverged++;
        else if (s->first_failed == n)
            s->first_failed = k;
    }
}

int ko_cli_point_sweep(FILE *err, ko_cli_point *pt, ko_frame *frames,
                       ko_sweep_stats *stats, ko_design_eval *e)
{
    char msg[1024] = "";
    ko_problem *p = pt->p;
    int st;
    if (!pt->is_design) {
        ko_model *m = NULL;
        int rc = ko_cli_point_model(err, pt, &m);
        if (rc != KO_EXIT_OK)
            return rc;
        st = ko_sweep_run(m, p->theta, NULL, p->fq, p->nframes, p->x0,
                          p->weights, &p->solver, frames, stats);
        if (st == KO_OK) /* load.mode measured or rig: each frame's Fq */
            st = ko_load_apply(&p->load, p->cls, frames, p->nframes,
                               p->solver.stop_on_failure, stats);
        ko_model_destroy(m);
        if (st != KO_OK) {
            fprintf(err, "kneeopt: error: sweep failed: %s\n",
                    ko_status_str(st));
            return KO_EXIT_FAILURE;
        }
        return KO_EXIT_OK;
    }
    ko_design_ws *ws = NULL;
    ko_design_eval ev;
    if (!p->design->prepared &&
        (st = ko_design_prepare(p, NULL, msg, sizeof msg)) != KO_OK) {
        fprintf(err, "kneeopt: error: %s\n", msg);
        return st == KO_ERR_NOMEM ? KO_EXIT_FAILURE : KO_EXIT_USAGE;
    }
    if ((st = ko_design_ws_create(p, &ws)) != KO_OK ||
        (st = ko_design_evaluate(p, pt->v, ws, &ev)) != KO_OK) {
        fprintf(err, "kneeopt: error: evaluation failed: %s\n",
                ko_status_str(st));
        ko_design_ws_destroy(ws);
        return KO_EXIT_FAILURE;
    }
    if (ev.reason == KO_DREASON_GEOMETRY) {
        /* no model, so no sweep: every frame unsolved */
        for (size_t k = 0; k < p->nframes; k++)
            ko_frame_unsolved(&frames[k], p->theta[k], p->fq,
                              KO_REASON_NOT_REACHED, NAN, 0);
    } else {
        memcpy(frames, ko_design_ws_frames(ws), p->nframes * sizeof *frames);
    }
    ko_design_ws_destroy(ws);
    if (stats)
        frame_stats(frames, p->nframes, stats);
    if (e)
        *e = ev;
    return KO_EXIT_OK;
}
