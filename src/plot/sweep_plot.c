/* sweep_plot.c - a picture of one sweep. */
#include "plot/sweep_plot.h"
#include "io/frames.h"
#include "plot/svgplot.h"
#include "kneeopt/status.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { MAXQ = 8 };

int ko_sweep_plot(const char *path, const char *title,
                  const ko_model_class *cls, const ko_frame *frames, size_t n,
                  char *err, size_t errlen)
{
    /* the quantities of each panel, by name */
    const char *forces[MAXQ], *arms[MAXQ], *angles[MAXQ];
    int nf = 0, na = 0, ng = 0;
    if (ko_frames_column(cls, "Fr") >= 0)
        forces[nf++] = "Fr";
    if (ko_frames_column(cls, "Fpl") >= 0)
        forces[nf++] = "Fpl";
    /* the quadriceps force too when it varies (a measured or rig load,
     * kneeopt/load.h); a constant one would only be a flat line */
    int vary = 0;
    for (size_t k = 1; k < n && !vary; k++)
        vary = frames[k].fq != frames[0].fq;
    if (vary && ko_frames_column(cls, "Fq") >= 0)
        forces[nf++] = "Fq";
    for (int j = 0; j < cls->nout && na < MAXQ; j++)
        if (strncmp(cls->out_names[j], "ma_", 3) == 0)
            arms[na++] = cls->out_names[j];
    if (ko_frames_column(cls, "alpha") >= 0)
        angles[ng++] = "alpha";

    const char **groups[3] = {forces, arms, angles};
    const int counts[3] = {nf, na, ng};
    static const char *const titles[3] = {"forces", "moment arms",
                                          "patellar angle"};
    static const char *const ylabels[3] = {"force (N)", "moment arm (cm)",
                                           "alpha (deg)"};
    int nser = nf + na + ng, st = KO_ERR_NOMEM;
    double *x = malloc((n ? n : 1) * sizeof *x);
    double *y = malloc((n ? n : 1) * (size_t)(nser ? nser : 1) * sizeof *y);
    ko_plot_series ser[3 * MAXQ];
    ko_plot_panel panels[3] = {{0}};
    ko_plot_gap *gaps = malloc((n ? n : 1) * sizeof *gaps);
    size_t np = 0;
    if (!x || !y || !gaps) {
        snprintf(err, errlen, "%s: out of memory", path);
        goto done;
    }
    for (size_t k = 0; k < n; k++)
        x[k] = frames[k].theta;
    /* the frames without a solution, run by run: gaps marked in every
     * panel, over the whole flexion range (not cropped to the solved
     * frames) */
    size_t ngaps = 0, nfailed = 0, nunreached = 0;
    for (size_t k = 0; k < n; k++) {
        if (frames[k].converged)
            continue;
        if (frames[k].reason == KO_REASON_NOT_REACHED)
            nunreached++;
        else
            nfailed++;
        if (k == 0 || frames[k - 1].converged)
            gaps[ngaps++] = (ko_plot_gap){frames[k].theta, frames[k].theta};
        else
            gaps[ngaps - 1].hi = frames[k].theta;
    }
    char gap_label[96];
    if (nfailed && nunreached)
        snprintf(gap_label, sizeof gap_label,
                 "%zu failed + %zu not reached frames", nfailed, nunreached);
    else
        snprintf(gap_label, sizeof gap_label, "%s frames (%zu)",
                 nfailed ? "failed" : "not reached",
                 nfailed ? nfailed : nunreached);
    int s = 0;
    for (int g = 0; g < 3; g++) {
        if (!counts[g])
            continue;
        panels[np].title = titles[g];
        panels[np].xlabel = "knee flexion theta (deg)";
        panels[np].ylabel = ylabels[g];
        panels[np].series = &ser[s];
        panels[np].nseries = (size_t)counts[g];
        panels[np].gaps = gaps;
        panels[np].ngaps = ngaps;
        panels[np].gap_label = ngaps ? gap_label : NULL;
        for (int q = 0; q < counts[g]; q++, s++) {
            int col = ko_frames_column(cls, groups[g][q]);
            double *yy = y + (size_t)s * n;
            for (size_t k = 0; k < n; k++)
                yy[k] = frames[k].converged ? ko_frames_value(&frames[k], col)
                                            : (double)NAN;
            ser[s] = (ko_plot_series){.label = groups[g][q],
                                      .x = x,
                                      .y = yy,
                                      .n = n,
                                      .style = KO_PLOT_LINE,
                                      .highlight = q == 0};
        }
        np++;
    }
    if (np == 0) {
        snprintf(err, errlen, "%s: the %s model has nothing to plot", path,
                 cls->name);
        st = KO_ERR_ARG;
        goto done;
    }
    st = ko_svg_plot(path, title, panels, np, np > 1 ? 2 : 1, err, errlen);
done:
    free(x);
    free(y);
    free(gaps);
    return st;
}
