/*
 * plot/svgplot.h - self-contained SVG line plots and heat maps (private).
 *
 * The output needs nothing but an SVG viewer (a browser): no scripts, no
 * external fonts or style sheets.  It is deterministic: the same input
 * gives the same bytes, so plots can be diffed and kept under test.
 * Files are written atomically through ko_afile (io/atomic.h).
 *
 * Look: panels on a grid, each with a frame, light grid lines, "nice"
 * ticks (steps 1, 2 or 5 times a power of ten) labelled on both axes,
 * axis labels and a title.  Colours come from the Okabe-Ito palette
 * (Okabe & Ito 2008, "Color Universal Design"), which stays
 * distinguishable under the common colour-vision deficiencies; the
 * low-contrast yellow is left out.  Heat maps use viridis (van der Walt &
 * Smith 2015), perceptually uniform and readable in grey scale.
 *
 * All text is XML-escaped (& < > " '); invalid UTF-8 and control
 * characters are replaced, so any label gives a well-formed file.
 * Non-finite values never reach the file as "nan"/"inf".
 */
#ifndef KO_PLOT_SVGPLOT_H
#define KO_PLOT_SVGPLOT_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* How a series is drawn. */
typedef enum ko_plot_style {
    KO_PLOT_LINE = 0,    /* polyline through the points, in order */
    KO_PLOT_MARKERS,     /* one marker per point, no line */
    KO_PLOT_LINE_MARKERS /* both */
} ko_plot_style;

/*
 * One data series: n points (x[i], y[i]), drawn in the given order (x need
 * not be sorted).  A point with a non-finite x or y is missing: it breaks
 * the line (gap), gets no marker and does not widen the axis range.
 * Arrays are borrowed for the duration of the call.
 */
typedef struct ko_plot_series {
    const char *label;   /* legend text; NULL or "" = not in the legend */
    const double *x;     /* n abscissae (may be NULL only if n == 0) */
    const double *y;     /* n ordinates (may be NULL only if n == 0) */
    size_t n;            /* number of points */
    ko_plot_style style; /* line, markers or both */
    int highlight;       /* nonzero: drawn thicker/bigger, on top of the
                            others and listed first in the legend (e.g.
                            the nominal design) */
    const char *annotation; /* written in the plot beside the series' first
                               finite point ("nominal design"); NULL =
                               none */
    double cval; /* in a panel with a colour bar (cbar_label): the value
                    that colours this series */
    int faint;   /* nonzero: grey, small and translucent, behind the
                    others (context such as every feasible design) */
} ko_plot_series;

/* An interval of x where data are missing for a reason worth showing
 * (failed frames of a sweep): lo <= hi, both finite. */
typedef struct ko_plot_gap {
    double lo, hi;
} ko_plot_gap;

/* One panel: axes with its own ranges, a title and a set of series. */
typedef struct ko_plot_panel {
    const char *title;            /* panel title, NULL = none */
    const char *xlabel;           /* x-axis label incl. unit, NULL = none */
    const char *ylabel;           /* y-axis label incl. unit, NULL = none */
    const ko_plot_series *series; /* nseries series (borrowed) */
    size_t nseries;               /* may be 0: an empty "no data" panel */
    const char *note;  /* a line in italics under the title (what the
                          reader must know, e.g. that a front is a
                          projection), NULL = none */
    const ko_plot_gap *gaps; /* ngaps intervals shaded over the plot area
                                and each marked with a cross at its foot;
                                the x range covers them, so a failure at
                                the end of the range is not cropped */
    size_t ngaps;
    const char *gap_label;  /* legend text of the gaps, NULL = none */
    const char *cbar_label; /* non-NULL: the series are coloured by their
                               cval (viridis, lowest to highest) and a
                               colour bar with this label and ticks stands
                               in the legend, which lists only the
                               highlighted series (drawn black): for many
                               series of one varied parameter */
} ko_plot_panel;

/*
 * Writes a figure of line/marker plots to `path` (atomically).
 *
 * title    figure title above all panels, NULL = none.
 * panels   npanels panels (npanels >= 1), placed row by row on a grid of
 *          ncols columns; ncols <= 0 picks ceil(sqrt(npanels)), ncols is
 *          capped at npanels.
 * Series i of a panel gets palette colour i mod 7; series beyond the
 * palette also change dash pattern (and marker shape), so every series
 * of a panel with up to 28 series looks different.  A panel with more
 * than 28 series is drawn as an ensemble: the non-highlighted series
 * thin, solid and translucent (a band), the highlighted ones bold on top.
 * The legend sits to the right of each plot area: highlighted series
 * first, then the others in order; labels longer than ~35 characters wrap
 * onto a second line (after ", " if possible, so "a = 1, b = 2" labels
 * stay readable) and are cut with an ellipsis beyond that; when not all
 * entries fit beside the plot, the last row says "+ N more" (a panel of
 * many series should use cbar_label instead).  Markers and lines carry
 * data-series="LABEL", gaps class="gap" and their crosses
 * class="gap-marker", annotations class="annotation", so that tests and
 * scripts can read the picture back.  Axis ranges
 * cover the finite data with small margins; a constant series gets a
 * range around its value; a panel without finite data shows its frame
 * and "no data" (and, if it has gaps, an x axis over them with the gaps,
 * their crosses and their legend entry: a sweep whose every frame failed
 * still says where and how many).
 *
 * Returns KO_OK; KO_ERR_ARG for NULL path/panels, npanels == 0, a series
 * with n > 0 and NULL x or y, or an unknown style (err says which panel
 * and series); KO_ERR_NOMEM; KO_ERR_IO from writing the file (err names
 * the path and the OS error).
 */
int ko_svg_plot(const char *path, const char *title,
                const ko_plot_panel *panels, size_t npanels, int ncols,
                char *err, size_t errlen);

/*
 * One heat-map panel: a value z over a grid of nx by ny cells.
 * x[0..nx-1] and y[0..ny-1] are the cell centres, each finite and strictly
 * monotonic (increasing or decreasing); cell edges lie half-way between
 * neighbouring centres.  z has ny*nx values in row-major order:
 * z[j*nx + i] is the value at (x[i], y[j]).  A non-finite z is missing and
 * drawn as a grey hatched cell.  Arrays are borrowed for the call.
 * nx == 0 or ny == 0 gives an empty "no data" panel.
 */
typedef struct ko_heat_panel {
    const char *title;  /* panel title, NULL = none */
    const char *xlabel; /* x-axis label incl. unit, NULL = none */
    const char *ylabel; /* y-axis label incl. unit, NULL = none */
    size_t nx, ny;      /* number of cells along x and y */
    const double *x;    /* nx cell centres along x */
    const double *y;    /* ny cell centres along y */
    const double *z;    /* ny*nx values, z[j*nx + i] at (x[i], y[j]) */
} ko_heat_panel;

/*
 * Writes a figure of heat maps to `path` (atomically).
 *
 * title, panels, npanels, ncols: as ko_svg_plot().
 * zlabel   label of the colour bar (the value and its unit), NULL = none.
 * The colour scale is SHARED by all panels: it spans the minimum to the
 * maximum finite z over every panel, so equal colours mean equal values
 * across panels.  One colour bar with ticks stands to the right of the
 * grid; a hatched "missing" swatch is added below it when any z is
 * missing.  When a panel has at most 12 x 12 cells each cell also shows its
 * value in small text (white or black, whichever contrasts), unless the
 * cells are too small to hold it legibly.
 *
 * Returns KO_OK; KO_ERR_ARG for NULL path/panels, npanels == 0 or NULL
 * x, y or z with nx, ny > 0; KO_ERR_NONFINITE for a non-finite centre;
 * KO_ERR_INPUT for centres that are not strictly monotonic (err names the
 * panel and axis); KO_ERR_NOMEM; KO_ERR_IO from writing the file.
 */
int ko_svg_heatmap(const char *path, const char *title,
                   const ko_heat_panel *panels, size_t npanels, int ncols,
                   const char *zlabel, char *err, size_t errlen);

#ifdef __cplusplus
}
#endif
#endif /* KO_PLOT_SVGPLOT_H */
