/*
 * problem.c - the in-memory problem (kneeopt/problem.h): a scalar by key
 * path, checked against the model's parameter table, and the problem's
 * lifetime.  Reading problem files is io/problem.c's; this part is what
 * the design and study layers use, below every file format.
 */
#include "kneeopt/problem.h"
#include "kneeopt/design.h"
#include "kneeopt/simulate.h"
#include "kneeopt/status.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int ko_problem_check_scalar(const ko_problem *p, const char *path, double value,
                            char *msg, size_t len)
{
    if (!isfinite(value)) {
        snprintf(msg, len, "%s = %g is not a finite number", path, value);
        return KO_ERR_NONFINITE;
    }
    if (strcmp(path, "quadriceps.force") == 0) {
        if (!(value >= KO_FQ_MIN && value <= KO_FQ_MAX)) {
            snprintf(msg, len,
                     "quadriceps.force = %g is out of range; "
                     "expected %g to %g N",
                     value, KO_FQ_MIN, KO_FQ_MAX);
            return KO_ERR_RANGE;
        }
        return KO_OK;
    }
    const ko_param_desc *d = ko_param_find(p->cls, path);
    if (!d) {
        double v;
        if (ko_problem_get_scalar(p, p->params, p->fq, path, &v) != KO_OK) {
            snprintf(msg, len, "'%s' is not a scalar key of a %s problem", path,
                     p->cls->name);
            return KO_ERR_INPUT;
        }
        return KO_OK; /* a spline coordinate: any finite value */
    }
    if (value < d->min || (d->min_exclusive && value <= d->min) ||
        value > d->max) {
        const char *u = d->unit, *sp = *d->unit ? " " : "";
        if (d->max < HUGE_VAL && d->min > -HUGE_VAL)
            snprintf(msg, len,
                     "%s = %g is out of range; expected a value from %g to "
                     "%g%s%s",
                     path, value, d->min, d->max, sp, u);
        else if (d->min > -HUGE_VAL)
            snprintf(msg, len,
                     "%s = %g is out of range; expected a value %s %g%s%s",
                     path, value, d->min_exclusive ? ">" : ">=", d->min, sp,
                     u);
        else
            snprintf(msg, len,
                     "%s = %g is out of range; expected a value <= %g%s%s",
                     path, value, d->max, sp, u);
        return KO_ERR_RANGE;
    }
    return KO_OK;
}

int ko_problem_get_scalar(const ko_problem *p, const void *params, double fq,
                          const char *path, double *value)
{
    if (strcmp(path, "quadriceps.force") == 0) {
        *value = fq;
        return KO_OK;
    }
    const double *a = ko_param_address(p->cls, (void *)params, path);
    if (!a)
        return KO_ERR_INPUT;
    *value = *a;
    return KO_OK;
}

int ko_problem_set_scalar(const ko_problem *p, void *params, double *fq,
                          const char *path, double value)
{
    char msg[160];
    int st = ko_problem_check_scalar(p, path, value, msg, sizeof msg);
    if (st != KO_OK)
        return st;
    if (strcmp(path, "quadriceps.force") == 0) {
        *fq = value;
        return KO_OK;
    }
    double *a = ko_param_address(p->cls, params, path);
    if (!a)
        return KO_ERR_INPUT;
    *a = value;
    return KO_OK;
}

int ko_problem_model(const ko_problem *p, ko_model **out, char *err,
                     size_t errlen)
{
    return ko_model_create(p->cls, p->params, out, err, errlen);
}

void ko_problem_destroy(ko_problem *p)
{
    if (!p)
        return;
    for (int a = 0; a < KO_STUDY_MAX_KEYS; a++) {
        free(p->study.axes[a].values);
        free(p->study.axes[a].offsets);
    }
    free(p->design);
    ko_fq_table_clear(&p->load.table);
    ko_sim_def_destroy(p->sim);
    free(p->theta);
    free(p->params);
    for (size_t i = 0; i < p->nsets; i++)
        free(p->sets[i]);
    free(p->sets);
    free(p->path);
    free(p);
}

