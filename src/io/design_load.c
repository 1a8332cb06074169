/*
 * design_load.c - the `design:` section of a problem file: design
 * variables, spline shape modes, objectives, constraints and the
 * hypervolume reference point.  Errors name file, line and key.
 */
#include "io/loader.h"
#include "io/frames.h"
#include "kneeopt/design.h"
#include "kneeopt/search.h"
#include "kneeopt/spline.h"
#include "kneeopt/status.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int find_mode(const ko_design_def *d, const char *name)
{
    for (int m = 0; m < d->nmodes; m++)
        if (strcmp(d->modes[m].name, name) == 0)
            return m;
    return -1;
}

/* Unit normals of the nominal surface at the mode's control points. */
static int mode_normals(loader *L, const ko_problem *p, ko_shape_mode *m,
                        const char *key)
{
    const ko_param_desc *d = m->surface;
    const double *pts = ko_param_real(d, p->params);
    size_t n = *ko_param_count(d, p->params);
    ko_spline *s = NULL;
    if (ko_spline_create(pts, n, &s) != KO_OK)
        return ko_ld_fail_at(L, ko_ynode_get(L->root, key), key, KO_ERR_INPUT,
                             "cannot fit the surface's spline");
    for (size_t k = 0; k < m->npts; k++) {
        double q[2], t[2];
        ko_spline_eval(s, (double)m->idx[k], q, t, NULL);
        double len = hypot(t[0], t[1]);
        if (!(len > 0.0)) {
            ko_spline_destroy(s);
            return ko_ld_fail_at(L, ko_ynode_get(L->root, key), key,
                                 KO_ERR_INPUT,
                                 "the surface has no tangent "
                                 "at point %zu",
                                 m->idx[k]);
        }
        /* left normal (-y', x'), flipped to face the opposing surface */
        double sgn = (double)d->normal_side;
        m->normal[2 * k] = -sgn * t[1] / len;
        m->normal[2 * k + 1] = sgn * t[0] / len;
    }
    ko_spline_destroy(s);
    return KO_OK;
}

static int read_modes(loader *L, ko_problem *p, ko_design_def *d)
{
    ko_ynode *ms = ko_ynode_use(L->root, "design.shape_modes");
    int st;
    if (!ms)
        return KO_OK;
    if (ms->kind != KO_YNODE_SEQ || ms->n > KO_MAX_MODES)
        return ko_ld_fail_at(L, ms, "design.shape_modes", KO_ERR_INPUT,
                             "expected a list of at most %d shape modes",
                             KO_MAX_MODES);
    for (size_t i = 0; i < ms->n; i++) {
        ko_shape_mode *m = &d->modes[i];
        char k[96], base[48];
        const char *s;
        snprintf(base, sizeof base, "design.shape_modes[%zu]", i);
        snprintf(k, sizeof k, "%s.name", base);
        if ((st = ko_ld_string(L, k, 1, &s)))
            return st;
        if (strlen(s) >= sizeof m->name || find_mode(d, s) >= 0)
            return ko_ld_fail_at(L, ko_ynode_get(L->root, k), k, KO_ERR_INPUT,
                                 "'%s' is too long or used twice", s);
        snprintf(m->name, sizeof m->name, "%s", s);
        snprintf(k, sizeof k, "%s.surface", base);
        if ((st = ko_ld_string(L, k, 1, &s)))
            return st;
        m->surface = ko_param_find(p->cls, s);
        if (!m->surface || m->surface->kind != KO_PARAM_POINTS ||
            m->surface->normal_side == 0) {
            char names[256] = "";
            for (size_t j = 0; j < p->cls->nparams; j++)
                if (p->cls->params[j].kind == KO_PARAM_POINTS &&
                    p->cls->params[j].normal_side) {
                    strncat(names, *names ? ", " : "",
                            sizeof names - strlen(names) - 1);
                    strncat(names, p->cls->params[j].path,
                            sizeof names - strlen(names) - 1);
                }
            return ko_ld_fail_at(L, ko_ynode_get(L->root, k), k, KO_ERR_INPUT,
                                 "'%s' is not a surface of a %s model; "
                                 "expected one of: %s",
                                 s, p->cls->name, names);
        }
        size_t npts_surface = *ko_param_count(m->surface, p->params);
        snprintf(k, sizeof k, "%s.points", base);
        ko_ynode *pn = ko_ynode_use(L->root, k);
        if (!pn)
            return ko_ld_fail_missing(L, k,
                                      "a list of control-point "
                                      "indices");
        if (pn->kind != KO_YNODE_SEQ || pn->n < 1 || pn->n > npts_surface)
            return ko_ld_fail_at(L, pn, k, KO_ERR_INPUT,
                                 "expected a list of 1 to %zu control-point "
                                 "indices",
                                 npts_surface);
        m->npts = pn->n;
        for (size_t j = 0; j < pn->n; j++) {
            char kj[128];
            double v;
            snprintf(kj, sizeof kj, "%s[%zu]", k, j);
            pn->items[j]->used = 1;
            if ((st = ko_ld_number_at(L, pn->items[j], kj, "", -HUGE_VAL, 0,
                                      HUGE_VAL, &v)))
                return st;
            if (v != floor(v) || v < 0 || v >= (double)npts_surface)
                return ko_ld_fail_at(L, pn->items[j], kj, KO_ERR_INPUT,
                                     "%g is not a control point of %s, which "
                                     "has points 0 to %zu",
                                     v, m->surface->path, npts_surface - 1);
            m->idx[j] = (size_t)v;
            for (size_t q = 0; q < j; q++)
                if (m->idx[q] == m->idx[j])
                    return ko_ld_fail_at(L, pn->items[j], kj, KO_ERR_INPUT,
                                         "point %zu is listed twice",
                                         m->idx[j]);
            m->weight[j] = 1.0;
        }
        snprintf(k, sizeof k, "%s.weights", base);
        ko_ynode *wn = ko_ynode_use(L->root, k);
        if (wn) {
            if (wn->kind != KO_YNODE_SEQ || wn->n != m->npts)
                return ko_ld_fail_at(L, wn, k, KO_ERR_INPUT,
                                     "expected %zu weights, one per point",
                                     m->npts);
            for (size_t j = 0; j < wn->n; j++) {
                char kj[128];
                snprintf(kj, sizeof kj, "%s[%zu]", k, j);
                wn->items[j]->used = 1;
                if ((st = ko_ld_number_at(L, wn->items[j], kj, "", -HUGE_VAL, 0,
                                          HUGE_VAL, &m->weight[j])))
                    return st;
            }
        }
        snprintf(k, sizeof k, "%s.surface", base);
        if ((st = mode_normals(L, p, m, k)))
            return st;
        d->nmodes++;
    }
    return KO_OK;
}

static int read_vars(loader *L, ko_problem *p, ko_design_def *d)
{
    ko_ynode *vs = ko_ynode_use(L->root, "design.variables");
    int st;
    if (!vs)
        return ko_ld_fail_missing(L, "design.variables",
                                  "a list of {key, lower, upper}");
    if (vs->kind != KO_YNODE_SEQ || vs->n < 1 || vs->n > KO_MAX_DVARS)
        return ko_ld_fail_at(L, vs, "design.variables", KO_ERR_INPUT,
                             "expected a list of 1 to %d {key, lower, upper}",
                             KO_MAX_DVARS);
    for (size_t i = 0; i < vs->n; i++) {
        ko_design_var *v = &d->vars[i];
        char k[96], base[48];
        const char *key;
        snprintf(base, sizeof base, "design.variables[%zu]", i);
        snprintf(k, sizeof k, "%s.key", base);
        if ((st = ko_ld_string(L, k, 1, &key)))
            return st;
        const ko_ynode *kn = ko_ynode_get(L->root, k);
        if (strlen(key) >= sizeof v->key)
            return ko_ld_fail_at(L, kn, k, KO_ERR_INPUT, "key too long");
        snprintf(v->key, sizeof v->key, "%s", key);
        if (strncmp(key, "shape.", 6) == 0) {
            v->kind = KO_DVAR_MODE;
            v->mode = find_mode(d, key + 6);
            if (v->mode < 0)
                return ko_ld_fail_at(L, kn, k, KO_ERR_INPUT,
                                     "no shape mode '%s' in "
                                     "design.shape_modes",
                                     key + 6);
            v->nominal = 0.0;
        } else {
            v->kind = KO_DVAR_SCALAR;
            if (ko_problem_get_scalar(p, p->params, p->fq, key, &v->nominal) !=
                KO_OK)
                return ko_ld_fail_at(L, kn, k, KO_ERR_INPUT,
                                     "'%s' is not a scalar key of a %s "
                                     "problem (nor shape.NAME); see `kneeopt "
                                     "help problem`",
                                     key, p->cls->name);
        }
        for (size_t j = 0; j < i; j++)
            if (strcmp(d->vars[j].key, v->key) == 0)
                return ko_ld_fail_at(L, kn, k, KO_ERR_INPUT,
                                     "'%s' is a design variable twice", key);
        char kl[96], ku[96];
        snprintf(kl, sizeof kl, "%s.lower", base);
        snprintf(ku, sizeof ku, "%s.upper", base);
        if ((st = ko_ld_number(L, kl, "", -HUGE_VAL, 0, HUGE_VAL, NULL,
                               &v->lower)) ||
            (st = ko_ld_number(L, ku, "", -HUGE_VAL, 0, HUGE_VAL, NULL,
                               &v->upper)))
            return st;
        if (!(v->lower < v->upper))
            return ko_ld_fail_at(L, ko_ynode_get(L->root, kl), kl, KO_ERR_RANGE,
                                 "lower bound %g is not below the upper "
                                 "bound %g",
                                 v->lower, v->upper);
        if (!isfinite(v->upper - v->lower))
            return ko_ld_fail_at(L, ko_ynode_get(L->root, ku), ku, KO_ERR_RANGE,
                                 "the range [%g, %g] is too wide to sample",
                                 v->lower, v->upper);
        if (v->kind == KO_DVAR_SCALAR) {
            /* both ends must be values the key may take (its ranges are
             * intervals, so everything between is valid too) */
            char msg[200];
            int sl = ko_problem_check_scalar(p, key, v->lower, msg, sizeof msg);
            if (sl != KO_OK)
                return ko_ld_fail_at(L, ko_ynode_get(L->root, kl), kl, sl, "%s",
                                     msg);
            int su = ko_problem_check_scalar(p, key, v->upper, msg, sizeof msg);
            if (su != KO_OK)
                return ko_ld_fail_at(L, ko_ynode_get(L->root, ku), ku, su, "%s",
                                     msg);
        }
        d->nvars++;
    }
    /* every mode must be driven by a variable, or it is a typo */
    for (int m = 0; m < d->nmodes; m++) {
        int used = 0;
        for (int i = 0; i < d->nvars; i++)
            used |= d->vars[i].kind == KO_DVAR_MODE && d->vars[i].mode == m;
        if (!used) {
            char k[64];
            snprintf(k, sizeof k, "design.shape_modes[%d].name", m);
            return ko_ld_fail_at(L, ko_ynode_get(L->root, k), k, KO_ERR_INPUT,
                                 "shape mode '%s' is not a design variable "
                                 "(add {key: shape.%s, lower, upper})",
                                 d->modes[m].name, d->modes[m].name);
        }
    }
    return KO_OK;
}

static int read_objectives(loader *L, ko_problem *p, ko_design_def *d)
{
    ko_ynode *os = ko_ynode_use(L->root, "design.objectives");
    int st;
    if (!os)
        return ko_ld_fail_missing(L, "design.objectives",
                                  "a list of {name, quantity, aggregate, "
                                  "sense}");
    if (os->kind != KO_YNODE_SEQ || os->n < 1 || os->n > KO_MAX_OBJ)
        return ko_ld_fail_at(L, os, "design.objectives", KO_ERR_INPUT,
                             "expected a list of 1 to %d objectives",
                             KO_MAX_OBJ);
    for (size_t i = 0; i < os->n; i++) {
        ko_objective *o = &d->obj[i];
        char k[96], base[48];
        const char *s;
        snprintf(base, sizeof base, "design.objectives[%zu]", i);
        snprintf(k, sizeof k, "%s.quantity", base);
        if ((st = ko_ld_string(L, k, 1, &s)))
            return st;
        o->column = ko_frames_column(p->cls, s);
        o->sim = 0;
        static const char *const rq[] = {"rmse_Fr", "rmse_alpha",
                                         "rmse_ma_pl", "rmse_total"};
        for (int q = 0; q < 4; q++)
            if (!strcmp(s, rq[q]))
                o->sim = q + 1;
        if (o->sim && !p->sim)
            return ko_ld_fail_at(L, ko_ynode_get(L->root, k), k, KO_ERR_INPUT,
                                 "'%s' compares the model with simulator "
                                 "trials; the problem needs a `simulate:` "
                                 "section",
                                 s);
        if (o->sim)
            o->column = -1;
        else if (o->column < 0 || strlen(s) >= sizeof o->quantity)
            return ko_ld_fail_at(L, ko_ynode_get(L->root, k), k, KO_ERR_INPUT,
                                 "'%s' is not a quantity of the %s model (an "
                                 "unknown or an output column)",
                                 s, p->cls->name);
        snprintf(o->quantity, sizeof o->quantity, "%s", s);
        snprintf(k, sizeof k, "%s.aggregate", base);
        if ((st = ko_ld_string(L, k, 1, &s)))
            return st;
        if (!strcmp(s, "mean"))
            o->agg = KO_AGG_MEAN;
        else if (!strcmp(s, "max"))
            o->agg = KO_AGG_MAX;
        else if (!strcmp(s, "min"))
            o->agg = KO_AGG_MIN;
        else if (!strcmp(s, "at"))
            o->agg = KO_AGG_AT;
        else
            return ko_ld_fail_at(L, ko_ynode_get(L->root, k), k, KO_ERR_INPUT,
                                 "'%s'; expected mean, max, min or at", s);
        if (o->sim && o->agg != KO_AGG_MEAN)
            return ko_ld_fail_at(L, ko_ynode_get(L->root, k), k, KO_ERR_INPUT,
                                 "'%s'; an RMSE against the trials is "
                                 "averaged over them: expected mean",
                                 s);
        if (o->sim)
            snprintf(k, sizeof k, "%s.sense", base);
        if (o->sim && ko_ynode_get(L->root, k)) {
            const char *sv = NULL;
            ko_ld_string(L, k, 0, &sv);
            if (sv && strcmp(sv, "minimize") && strcmp(sv, "minimise"))
                return ko_ld_fail_at(L, ko_ynode_get(L->root, k), k,
                                     KO_ERR_INPUT,
                                     "'%s'; an RMSE is minimized", sv);
        }
        if (o->agg == KO_AGG_AT) {
            snprintf(k, sizeof k, "%s.angle", base);
            if ((st = ko_ld_number(L, k, "deg", p->flex_start, 0, p->flex_stop,
                                   NULL, &o->angle)))
                return st;
            if ((st = ko_ld_frame_index(L, p, ko_ynode_get(L->root, k), k,
                                        o->angle, &o->frame)))
                return st;
        }
        snprintf(k, sizeof k, "%s.sense", base);
        if ((st = ko_ld_string(L, k, 1, &s)))
            return st;
        if (!strcmp(s, "maximize") || !strcmp(s, "maximise"))
            o->maximize = 1;
        else if (!strcmp(s, "minimize") || !strcmp(s, "minimise"))
            o->maximize = 0;
        else
            return ko_ld_fail_at(L, ko_ynode_get(L->root, k), k, KO_ERR_INPUT,
                                 "'%s'; expected maximize or minimize", s);
        snprintf(k, sizeof k, "%s.per_fq", base);
        if ((st = ko_ld_bool(L, k, &o->per_fq)))
            return st;
        if (o->sim && o->per_fq)
            return ko_ld_fail_at(L, ko_ynode_get(L->root, k), k, KO_ERR_INPUT,
                                 "an RMSE against the trials is not divided "
                                 "by the quadriceps force");
        snprintf(k, sizeof k, "%s.name", base);
        if ((st = ko_ld_string(L, k, 0, &s)))
            return st;
        if (s)
            snprintf(o->name, sizeof o->name, "%s", s);
        else
            snprintf(o->name, sizeof o->name, "%s_%s%s", o->quantity,
                     o->agg == KO_AGG_MEAN  ? "mean"
                     : o->agg == KO_AGG_MAX ? "max"
                     : o->agg == KO_AGG_MIN ? "min"
                                            : "at",
                     o->per_fq ? "_per_fq" : "");
        for (size_t j = 0; j < i; j++)
            if (!strcmp(d->obj[j].name, o->name))
                return ko_ld_fail_at(L, os->items[i], base, KO_ERR_INPUT,
                                     "objective name '%s' used twice", o->name);
        d->nobj++;
    }
    return KO_OK;
}

static int read_constraints(loader *L, ko_problem *p, ko_design_def *d)
{
    ko_ynode *cn;
    int st;
    if ((st = ko_ld_mapping_or_absent(L, "design.constraints", &cn)))
        return st;
    double dm = 0.0;
    if ((st = ko_ld_number(L, "design.constraints.contact_margin", "", 0.0, 0,
                           HUGE_VAL, &dm, &d->contact_margin)))
        return st;
    ko_ynode *an;
    if ((st = ko_ld_mapping_or_absent(L, "design.constraints.patellar_angle",
                                      &an)))
        return st;
    if (an) {
        if ((st = ko_ld_number(L, "design.constraints.patellar_angle.min",
                               "deg", -180, 0, 180, NULL, &d->alpha_min)) ||
            (st =
                 ko_ld_number(L, "design.constraints.patellar_angle.max", "deg",
                              d->alpha_min, 0, 180, NULL, &d->alpha_max)))
            return st;
        d->alpha_column = ko_frames_column(p->cls, "alpha");
        if (d->alpha_column < 0)
            return ko_ld_fail_at(L, an, "design.constraints.patellar_angle",
                                 KO_ERR_INPUT, "the %s model has no alpha",
                                 p->cls->name);
        d->alpha_limits = 1;
    }
    d->curvature_check = 1;
    if ((st = ko_ld_bool(L, "design.constraints.curvature_sign",
                         &d->curvature_check)))
        return st;
    d->overlap_check = p->cls->penetration != NULL;
    d->overlap_tol = 1e-3;
    if ((st = ko_ld_number(L, "design.constraints.overlap", "cm", 0.0, 0,
                           HUGE_VAL, &d->overlap_tol, &d->overlap_tol)))
        return st;
    const char *bj = NULL;
    if ((st = ko_ld_string(L, "design.constraints.branch_jump", 0, &bj)))
        return st;
    d->allow_jumps = 0;
    if (bj && !strcmp(bj, "allowed"))
        d->allow_jumps = 1;
    else if (bj && strcmp(bj, "infeasible"))
        return ko_ld_fail_at(
            L, ko_ynode_use(L->root, "design.constraints.branch_jump"),
            "design.constraints.branch_jump", KO_ERR_INPUT,
            "'%s' is not one of: infeasible, allowed", bj);
    /* the margins reported, in a fixed order */
    int n = 0;
    snprintf(d->cons_names[n++], sizeof d->cons_names[0], "frames_failed");
    const int *br = p->cls->bound_reason;
    for (int i = 0; br && i < p->cls->nx; i++)
        if (br[i] != KO_REASON_OK)
            snprintf(d->cons_names[n++], sizeof d->cons_names[0], "%s_margin",
                     p->cls->x_names[i]);
    if (d->alpha_limits)
        snprintf(d->cons_names[n++], sizeof d->cons_names[0], "alpha_margin");
    if (d->curvature_check && d->nmodes > 0)
        snprintf(d->cons_names[n++], sizeof d->cons_names[0],
                 "curvature_margin");
    if (d->overlap_check)
        snprintf(d->cons_names[n++], sizeof d->cons_names[0],
                 "overlap_margin");
    d->ncons = n;
    return KO_OK;
}

static int read_reference(loader *L, ko_design_def *d)
{
    ko_ynode *rn;
    int st;
    if ((st = ko_ld_mapping_or_absent(L, "design.reference_point", &rn)))
        return st;
    if (!rn)
        return KO_OK;
    for (int i = 0; i < d->nobj; i++) {
        char k[128];
        snprintf(k, sizeof k, "design.reference_point.%s", d->obj[i].name);
        if ((st = ko_ld_number(L, k, "", -HUGE_VAL, 0, HUGE_VAL, NULL,
                               &d->ref[i])))
            return st;
    }
    d->has_ref = 1;
    return KO_OK;
}

/* design.optimizer: algorithm and options, the search's defaults. */
static int read_optimizer(loader *L, ko_design_def *d)
{
    ko_ynode *on, *opts;
    const char *alg;
    int st;
    if ((st = ko_ld_mapping_or_absent(L, "design.optimizer", &on)) || !on)
        return st;
    if ((st = ko_ld_string(L, "design.optimizer.algorithm", 0, &alg)))
        return st;
    if (alg) {
        if (ko_search_algorithm_check(alg) != KO_OK ||
            strlen(alg) >= sizeof d->opt_algorithm)
            return ko_ld_fail_at(
                L, ko_ynode_get(L->root, "design.optimizer.algorithm"),
                "design.optimizer.algorithm", KO_ERR_INPUT,
                "unknown algorithm '%s'; expected one of: %s", alg,
                ko_search_algorithms());
        snprintf(d->opt_algorithm, sizeof d->opt_algorithm, "%s", alg);
    }
    if ((st = ko_ld_mapping_or_absent(L, "design.optimizer.options", &opts)) ||
        !opts)
        return st;
    for (size_t i = 0; i < opts->n; i++) {
        char k[192];
        const ko_ynode *v = opts->items[i];
        snprintf(k, sizeof k, "design.optimizer.options.%s", opts->keys[i]);
        if (d->nopts == KO_MAX_DOPTS)
            return ko_ld_fail_at(L, v, k, KO_ERR_INPUT, "at most %d options",
                                 KO_MAX_DOPTS);
        if (v->kind != KO_YNODE_SCALAR || !v->value[0] ||
            strchr(opts->keys[i], '=') ||
            strlen(opts->keys[i]) + strlen(v->value) + 2 > sizeof d->opt_kv[0])
            return ko_ld_fail_at(L, v, k, KO_ERR_INPUT,
                                 "expected a single value (a number or a "
                                 "word, as --opt KEY=VALUE takes)");
        ko_ynode_use(L->root, k);
        snprintf(d->opt_kv[d->nopts], sizeof d->opt_kv[0], "%s=%s",
                 opts->keys[i], v->value);
        if (v->line > 0)
            snprintf(d->opt_where[d->nopts], sizeof d->opt_where[0],
                     "%s:%d: %s = %s", v->file, v->line, k, v->value);
        else /* a --set override */
            snprintf(d->opt_where[d->nopts], sizeof d->opt_where[0],
                     "--set %s=%s", k, v->value);
        d->nopts++;
    }
    return KO_OK;
}

int ko_ld_design(loader *L, ko_problem *p)
{
    ko_ynode *dn;
    int st = ko_ld_mapping_or_absent(L, "design", &dn);
    if (st != KO_OK || !dn)
        return st;
    ko_design_def *d = calloc(1, sizeof *d);
    if (!d)
        return KO_ERR_NOMEM;
    p->design = d;
    if ((st = read_modes(L, p, d)) || (st = read_vars(L, p, d)) ||
        (st = read_objectives(L, p, d)) || (st = read_constraints(L, p, d)) ||
        (st = read_reference(L, d)) || (st = read_optimizer(L, d)))
        return st;
    return KO_OK;
}
