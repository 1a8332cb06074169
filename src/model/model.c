/* model.c - the model registry, parameter table helpers and reasons. */
#include "kneeopt/model.h"
#include "kneeopt/status.h"
#include "model/registry.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const reason_tokens[] = {
#define KO_REASON_TOK_(name, tok, msg) tok,
    KO_REASON_LIST(KO_REASON_TOK_)
#undef KO_REASON_TOK_
};
static const char *const reason_messages[] = {
#define KO_REASON_MSG_(name, tok, msg) msg,
    KO_REASON_LIST(KO_REASON_MSG_)
#undef KO_REASON_MSG_
};

const char *ko_reason_token(int reason)
{
    if (reason < 0 || reason >= KO_REASON_COUNT)
        return "unknown";
    return reason_tokens[reason];
}

const char *ko_reason_message(int reason)
{
    if (reason < 0 || reason >= KO_REASON_COUNT)
        return "unknown reason";
    return reason_messages[reason];
}

static const ko_model_class *const classes[] = {&ko_model_class_hinged,
                                                &ko_model_class_natural,
                                                &ko_model_class_analytic, NULL};

const ko_model_class *const *ko_model_classes(void)
{
    return classes;
}

const ko_model_class *ko_model_class_find(const char *name)
{
    if (!name)
        return NULL;
    for (size_t i = 0; classes[i]; i++)
        if (strcmp(classes[i]->name, name) == 0)
            return classes[i];
    return NULL;
}

int ko_model_is_bound_reason(const ko_model_class *cls, int r)
{
    if (r == KO_REASON_OK || !cls->bound_reason)
        return 0;
    for (int i = 0; i < cls->nx; i++)
        if (cls->bound_reason[i] == r)
            return 1;
    return 0;
}

const ko_param_desc *ko_param_find(const ko_model_class *cls, const char *path)
{
    for (size_t i = 0; i < cls->nparams; i++)
        if (strcmp(cls->params[i].path, path) == 0)
            return &cls->params[i];
    return NULL;
}

double *ko_param_real(const ko_param_desc *d, void *params)
{
    return (double *)((char *)params + d->offset);
}

size_t *ko_param_count(const ko_param_desc *d, void *params)
{
    return (size_t *)((char *)params + d->count_offset);
}

double *ko_param_address(const ko_model_class *cls, void *params,
                         const char *path)
{
    const ko_param_desc *d = ko_param_find(cls, path);
    if (d)
        return d->kind == KO_PARAM_REAL ? ko_param_real(d, params) : NULL;
    /* "femur.points[i][j]": one coordinate of one point of a POINTS entry */
    const char *br = strchr(path, '[');
    if (!br)
        return NULL;
    size_t len = (size_t)(br - path);
    for (size_t i = 0; i < cls->nparams; i++) {
        d = &cls->params[i];
        if (d->kind != KO_PARAM_POINTS || strlen(d->path) != len ||
            strncmp(d->path, path, len) != 0)
            continue;
        unsigned long pi, ci;
        char tail;
        if (sscanf(br, "[%lu][%lu]%c", &pi, &ci, &tail) != 2 || ci > 1 ||
            !isdigit((unsigned char)br[1]))
            return NULL;
        if (pi >= *ko_param_count(d, params))
            return NULL;
        return ko_param_real(d, params) + 2 * pi + ci;
    }
    return NULL;
}

int ko_model_create(const ko_model_class *cls, const void *params,
                    ko_model **out, char *err, size_t errlen)
{
    ko_model *m = NULL;
    int st;

    if (!cls || !params || !out)
        return KO_ERR_ARG;
    *out = NULL;
    for (size_t i = 0; i < cls->nparams; i++) {
        const ko_param_desc *d = &cls->params[i];
        if (d->kind == KO_PARAM_REAL) {
            double v = *ko_param_real(d, (void *)params);
            if (!isfinite(v)) {
                snprintf(err, errlen, "%s: value is not a finite number",
                         d->path);
                return KO_ERR_NONFINITE;
            }
            if (v < d->min || (d->min_exclusive && v <= d->min) || v > d->max) {
                snprintf(err, errlen,
                         "%s = %g is out of range: expected %s "
                         "%g%s",
                         d->path, v, d->min_exclusive ? ">" : ">=", d->min,
                         d->max < HUGE_VAL ? " and below the maximum" : "");
                return KO_ERR_RANGE;
            }
        } else if (d->kind == KO_PARAM_TABLE) {
            size_t n = *ko_param_count(d, (void *)params);
            const double *t = ko_param_real(d, (void *)params);
            if (n < d->min_count || n > KO_MAX_TABLE_ROWS) {
                snprintf(err, errlen, "%s: %zu rows, expected %zu to %d",
                         d->path, n, d->min_count, KO_MAX_TABLE_ROWS);
                return KO_ERR_INPUT;
            }
            for (size_t k = 0; k < n; k++) {
                if (!isfinite(t[2 * k]) || !isfinite(t[2 * k + 1])) {
                    snprintf(err, errlen, "%s: row %zu is not finite", d->path,
                             k + 1);
                    return KO_ERR_NONFINITE;
                }
                if ((k > 0 && !(t[2 * k] > t[2 * k - 2])) ||
                    t[2 * k + 1] < d->min || t[2 * k + 1] > d->max) {
                    snprintf(err, errlen,
                             "%s: row %zu: first column not "
                             "increasing or second outside %g..%g",
                             d->path, k + 1, d->min, d->max);
                    return KO_ERR_RANGE;
                }
            }
        } else {
            size_t n = *ko_param_count(d, (void *)params);
            const double *pts = ko_param_real(d, (void *)params);
            if (n < d->min_count || n > KO_MAX_SPLINE_POINTS) {
                snprintf(err, errlen,
                         "%s: %zu points given, expected %zu "
                         "to %d",
                         d->path, n, d->min_count, KO_MAX_SPLINE_POINTS);
                return KO_ERR_INPUT;
            }
            for (size_t k = 0; k < 2 * n; k++)
                if (!isfinite(pts[k])) {
                    snprintf(err, errlen,
                             "%s[%zu][%zu]: value is not a "
                             "finite number",
                             d->path, k / 2, k % 2);
                    return KO_ERR_NONFINITE;
                }
        }
    }
    m = calloc(1, sizeof *m);
    if (!m)
        return KO_ERR_NOMEM;
    m->cls = cls;
    st = cls->create(params, &m->self, err, errlen);
    if (st != KO_OK) {
        free(m);
        return st;
    }
    *out = m;
    return KO_OK;
}

int ko_model_frame_scratch(const ko_model *m, double theta, double fq,
                           ko_model_scratch *scratch, ko_frame_ctx *ctx)
{
    ctx->theta = theta;
    ctx->fq = fq;
    ctx->scratch = scratch;
    return m->cls->frame ? m->cls->frame(m->self, ctx) : 0;
}

int ko_model_frame(const ko_model *m, double theta, double fq,
                   ko_frame_ctx *ctx)
{
    return ko_model_frame_scratch(m, theta, fq, NULL, ctx);
}

int ko_model_residual(const ko_model *m, double theta, double fq,
                      const double *x, double *f, double *J)
{
    ko_frame_ctx ctx;
    int rc = ko_model_frame(m, theta, fq, &ctx);
    if (rc != 0)
        return rc;
    return m->cls->residual(m->self, &ctx, x, f, J);
}

void ko_model_destroy(ko_model *m)
{
    if (!m)
        return;
    m->cls->destroy(m->self);
    free(m);
}

int ko_unit_is_force(const char *unit)
{
    return unit && strcmp(unit, "N") == 0;
}
