/* front_plot.c - front.svg: the Pareto front of a search. */
#include "plot/front_plot.h"
#include "plot/svgplot.h"
#include "kneeopt/design.h"
#include "kneeopt/status.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* "NAME (UNIT, maximise)": objective i's axis label. */
static void axis_label(const ko_problem *p, int i, char *buf, size_t len)
{
    const ko_objective *o = &p->design->obj[i];
    const ko_model_class *c = p->cls;
    const char *u = "";
    if (o->column == -2)
        u = "deg";
    else if (o->column >= 0 && o->column < KO_MAX_X)
        u = c->x_units ? c->x_units[o->column] : "";
    else if (o->column >= KO_MAX_X && c->out_units)
        u = c->out_units[o->column - KO_MAX_X];
    char unit[48];
    if (o->per_fq)
        snprintf(unit, sizeof unit, "%s%sper N", u, *u ? " " : "");
    else
        snprintf(unit, sizeof unit, "%s", *u ? u : "-");
    snprintf(buf, len, "%s (%s, %s)", o->name, unit,
             o->maximize ? "maximise" : "minimise");
}


int ko_front_plot(void *ctx, const char *path, const ko_search_front *f,
                  char *err, size_t errlen)
{
    const char *name = ctx ? (const char *)ctx : f->p->name;
    const ko_design_def *d = f->p->design;
    const size_t n = f->n, no = (size_t)d->nobj;
    if (no < 2) {
        snprintf(err, errlen, "%s: a front needs two objectives", path);
        return KO_ERR_ARG;
    }
    double *fx = malloc((n + 1) * sizeof *fx), *fy = malloc((n + 1) * sizeof *fy);
    double *sx = malloc((f->nsample + 1) * sizeof *sx),
           *sy = malloc((f->nsample + 1) * sizeof *sy);
    size_t *ord = malloc((n + 1) * sizeof *ord);
    int st = KO_ERR_NOMEM;
    if (!fx || !fy || !sx || !sy || !ord) {
        snprintf(err, errlen, "%s: out of memory", path);
        goto done;
    }
    /* in the order of the first objective, so that the line of a
     * two-objective front runs along it (insertion sort: fronts are small
     * and nearly sorted; no static state for qsort) */
    for (size_t k = 0; k < n; k++) {
        size_t j = k;
        ord[k] = k;
        while (j > 0 && (f->obj[ord[j - 1] * no] > f->obj[ord[j] * no] ||
                         (f->obj[ord[j - 1] * no] == f->obj[ord[j] * no] &&
                          f->obj[ord[j - 1] * no + 1] >
                              f->obj[ord[j] * no + 1]))) {
            size_t t = ord[j];
            ord[j] = ord[j - 1];
            ord[j - 1] = t;
            j--;
        }
    }
    for (size_t k = 0; k < n; k++) {
        fx[k] = f->obj[ord[k] * no];
        fy[k] = f->obj[ord[k] * no + 1];
    }
    for (size_t k = 0; k < f->nsample; k++) {
        sx[k] = f->sample[2 * k];
        sy[k] = f->sample[2 * k + 1];
    }
    double nx = f->nominal[0], ny = f->nominal[1];
    const int projected = no > 2;
    ko_plot_series ser[3] = {
        {.label = "feasible designs (sample)",
         .x = sx,
         .y = sy,
         .n = f->nsample,
         .style = KO_PLOT_MARKERS,
         .faint = 1},
        {.label = "Pareto front",
         .x = fx,
         .y = fy,
         .n = n,
         .style = projected ? KO_PLOT_MARKERS : KO_PLOT_LINE_MARKERS},
        {.label = "nominal design",
         .x = &nx,
         .y = &ny,
         .n = 1,
         .style = KO_PLOT_MARKERS,
         .highlight = 1,
         .annotation = "nominal design"}};
    char xl[160], yl[160], title[640], note[320];
    axis_label(f->p, 0, xl, sizeof xl);
    axis_label(f->p, 1, yl, sizeof yl);
    snprintf(title, sizeof title, "%s: %zu Pareto designs of %llu evaluated",
             name, n, (unsigned long long)f->evaluated);
    /* what the projection hides: the objectives not on the axes */
    char hidden[200] = "";
    for (size_t j = 2, len = 0; j < no && len < sizeof hidden; j++)
        len += (size_t)snprintf(hidden + len, sizeof hidden - len, "%s%s",
                                j > 2 ? ", " : "", d->obj[j].name);
    snprintf(note, sizeof note,
             "projection of %zu objectives: a design dominated here may "
             "be better in %s",
             no, hidden);
    ko_plot_panel panel = {.title = projected ? "Pareto front (projection)"
                                              : "Pareto front",
                           .xlabel = xl,
                           .ylabel = yl,
                           .series = ser,
                           .nseries = 3,
                           .note = projected ? note : NULL};
    st = ko_svg_plot(path, title, &panel, 1, 1, err, errlen);
done:
    free(fx);
    free(fy);
    free(sx);
    free(sy);
    free(ord);
    return st;
}
