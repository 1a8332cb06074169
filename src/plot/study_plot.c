/* study_plot.c - a study's pictures: curves.svg and the heat maps. */
#include "plot/study_plot.h"
#include "io/frames.h"
#include "plot/svgplot.h"
#include "kneeopt/status.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The unit of a study key: its parameter's (a point of a surface is in
 * cm), "N" for the load, "" when unknown. */
static const char *key_unit(const ko_problem *p, const char *key)
{
    char base[KO_KEY_MAX];
    if (!strcmp(key, "quadriceps.force"))
        return "N";
    snprintf(base, sizeof base, "%s", key);
    base[strcspn(base, "[")] = '\0';
    const ko_param_desc *d = ko_param_find(p->cls, base);
    return d && d->unit ? d->unit : "";
}

/* "key (unit)", or the key alone when it has no unit. */
static void key_label(const ko_problem *p, const char *key, char *buf,
                      size_t len)
{
    const char *u = key_unit(p, key);
    snprintf(buf, len, *u ? "%s (%s)" : "%s", key, u);
}

/* The curves plot: one panel per quantity, one line per case. */
static int write_curves(const char *path, const char *name,
                        const ko_problem *p, const ko_study_result *r,
                        char *err, size_t errlen)
{
    static const char *const qty[] = {"Fr", "ma_eff", "ma_eff_thesis"};
    static const char *const ylab[] = {"PF contact force Fr (N)",
                                       "effective moment arm ma_eff (cm)",
                                       "ma_eff, thesis definition (cm)"};
    enum { NQ = 3 };
    const ko_study_def *sd = &p->study;
    const size_t nc = r->ncases, nf = r->nframes;
    const int by_colour = nc > KO_STUDY_PLOT_LEGEND_MAX && sd->naxes > 0;
    /* the colour key: the first, unless it holds one value only (every
     * case would have the same colour); then the second */
    const int ck = sd->naxes == 2 && sd->axes[0].n < 2 ? 1 : 0;
    int st = KO_ERR_NOMEM;
    double *x = malloc(nf * sizeof *x);
    double *y = malloc(NQ * nc * nf * sizeof *y);
    char(*labels)[160] = malloc(nc * sizeof *labels);
    ko_plot_series *ser = calloc(NQ * nc, sizeof *ser);
    ko_plot_panel panels[NQ] = {{0}};
    char cbar[KO_KEY_MAX + 16] = "", note[400] = "";
    size_t np = 0;
    if (!x || !y || !labels || !ser) {
        snprintf(err, errlen, "%s: out of memory", path);
        goto done;
    }
    for (size_t k = 0; k < nf; k++)
        x[k] = p->theta[k];
    for (size_t i = 0; i < nc; i++) {
        const ko_study_case *c = &r->cases[i];
        int len = 0;
        labels[i][0] = '\0';
        if (by_colour && (long)i == r->nominal)
            len = snprintf(labels[i], sizeof labels[i], "nominal: ");
        /* (a label cut at its size, never written past it) */
        for (int a = 0; a < sd->naxes && (size_t)len < sizeof labels[i]; a++)
            len += snprintf(labels[i] + len, sizeof labels[i] - (size_t)len,
                            "%s%s = %.5g (%+.3g)", a ? ", " : "",
                            sd->axes[a].key, c->values[a], c->offsets[a]);
    }
    if (by_colour) {
        key_label(p, sd->axes[ck].key, cbar, sizeof cbar);
        if (sd->naxes == 2)
            snprintf(note, sizeof note,
                     "%zu cases by colour of %s, %zu of %s each%s", nc,
                     sd->axes[ck].key, sd->axes[1 - ck].n,
                     sd->axes[1 - ck].key,
                     sd->nangles > 0 ? " (heat maps: both)" : "");
        else
            snprintf(note, sizeof note, "%zu cases, by colour of %s", nc,
                     sd->axes[0].key);
    }
    for (int q = 0; q < NQ; q++) {
        int col = ko_frames_column(p->cls, qty[q]);
        if (col < 0)
            continue;
        for (size_t i = 0; i < nc; i++) {
            const ko_study_case *c = &r->cases[i];
            double *yy = y + ((size_t)q * nc + i) * nf;
            for (size_t k = 0; k < nf; k++)
                yy[k] = c->frames[k].converged
                            ? ko_frames_value(&c->frames[k], col)
                            : (double)NAN; /* failed frames are gaps */
            ko_plot_series *s = &ser[(size_t)q * nc + i];
            s->label = labels[i];
            s->x = x;
            s->y = yy;
            s->n = nf;
            s->style = KO_PLOT_LINE;
            s->highlight = (long)i == r->nominal;
            s->cval = sd->naxes > 0 ? c->values[ck] : 0.0;
        }
        panels[np].title = qty[q];
        panels[np].xlabel = "knee flexion theta (deg)";
        panels[np].ylabel = ylab[q];
        panels[np].series = &ser[(size_t)q * nc];
        panels[np].nseries = nc;
        panels[np].cbar_label = by_colour ? cbar : NULL;
        panels[np].note = by_colour && np == 0 ? note : NULL;
        np++;
    }
    {
        char title[640];
        snprintf(title, sizeof title, "%s: %s", name, sd->name);
        st = ko_svg_plot(path, title, panels, np, np > 1 ? 2 : 1, err, errlen);
    }
done:
    free(x);
    free(y);
    free(labels);
    free(ser);
    return st;
}

/* Heat maps of a two-key study: quantity q over the grid, one panel per
 * summary angle. */
static int write_heatmap(const char *path, const char *name,
                         const ko_problem *p, const ko_study_result *r, int q,
                         const char *zlabel, char *err, size_t errlen)
{
    const ko_study_def *s = &p->study;
    const size_t nx = s->axes[1].n, ny = s->axes[0].n, na = s->nangles;
    double *z = malloc(na * nx * ny * sizeof *z);
    ko_heat_panel *pan = malloc(na * sizeof *pan);
    char(*titles)[64] = malloc(na * sizeof *titles);
    char xl[KO_KEY_MAX + 16], yl[KO_KEY_MAX + 16];
    int st = KO_ERR_NOMEM;
    if (!z || !pan || !titles) {
        snprintf(err, errlen, "%s: out of memory", path);
        goto done;
    }
    key_label(p, s->axes[1].key, xl, sizeof xl);
    key_label(p, s->axes[0].key, yl, sizeof yl);
    for (size_t a = 0; a < na; a++) {
        for (size_t j = 0; j < ny; j++)
            for (size_t i = 0; i < nx; i++)
                z[a * nx * ny + j * nx + i] =
                    r->cases[j * nx + i].summary.at[a][q];
        snprintf(titles[a], sizeof titles[a], "theta = %g deg", s->angles[a]);
        pan[a].title = titles[a];
        pan[a].xlabel = xl;
        pan[a].ylabel = yl;
        pan[a].nx = nx;
        pan[a].ny = ny;
        pan[a].x = s->axes[1].values;
        pan[a].y = s->axes[0].values;
        pan[a].z = z + a * nx * ny;
    }
    {
        char title[640];
        snprintf(title, sizeof title, "%s: %s", name, zlabel);
        st = ko_svg_heatmap(path, title, pan, na, na > 1 ? 2 : 1, zlabel, err,
                            errlen);
    }
done:
    free(z);
    free(pan);
    free(titles);
    return st;
}

int ko_study_plot(const ko_problem *p, const ko_study_result *r,
                  const char *dir, const char *name, char *err, size_t errlen)
{
    size_t dl = strlen(dir);
    char *path = malloc(dl + 64);
    int st;
    if (!path)
        return KO_ERR_NOMEM;
    if (!name)
        name = p->name;
    snprintf(path, dl + 64, "%s/curves.svg", dir);
    st = write_curves(path, name, p, r, err, errlen);
    if (st == KO_OK && p->study.naxes == 2 && p->study.nangles > 0) {
        snprintf(path, dl + 64, "%s/heatmap_ma_eff.svg", dir);
        st = write_heatmap(path, name, p, r, 1, "ma_eff (cm)", err, errlen);
        if (st == KO_OK) {
            snprintf(path, dl + 64, "%s/heatmap_ma_eff_thesis.svg", dir);
            st = write_heatmap(path, name, p, r, 2, "ma_eff_thesis (cm)", err,
                               errlen);
        }
    }
    free(path);
    return st;
}
