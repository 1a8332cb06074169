/*
 * plot/svgplot.c - SVG line plots and heat maps, see svgplot.h.
 *
 * Layout is computed in pixels with fixed plot-area sizes; text widths are
 * estimated from the code-point count (0.6 em per character, about the
 * mean advance of DejaVu Sans / Helvetica), which is enough to reserve
 * margins and to shorten labels that would not fit.
 */
#include "plot/svgplot.h"

#include "io/atomic.h"
#include "kneeopt/status.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------ constants */

#define FONT_FAMILY "DejaVu Sans, Helvetica, Arial, sans-serif"
#define CHAR_EM 0.6   /* estimated advance per character (em) */
#define FIG_PAD 8.0   /* figure margin (px) */
#define FS_TITLE 18.0 /* font sizes (px) */
#define FS_PANEL 14.0
#define FS_LABEL 12.0
#define FS_TICK 11.0
#define FS_LEGEND 11.0
#define TICK_LEN 5.0       /* tick mark length, outward (px) */
#define LEG_ROW 17.0       /* legend row height (px) */
#define LEG_SAMPLE 26.0    /* legend line sample length (px) */
#define LEG_TEXT_MAX 230.0 /* legend text width cap (px), then wrap */
#define LEG_LINE 13.0      /* height of a wrapped legend line (px) */

#define COL_TEXT "#222222"
#define COL_TICKLAB "#444444"
#define COL_FRAME "#4d4d4d"
#define COL_GRID "#e6e6e6"
#define COL_ZERO "#b3b3b3"
#define COL_NODATA "#888888"
#define COL_FAINT "#9A9A9A" /* context series (ko_plot_series.faint) */
#define COL_GAP "#C0392B" /* failed frames: shading and crosses */
#define LEG_CBAR_W 12.0 /* a line plot's colour bar width (px) */

/*
 * Okabe & Ito (2008) palette without its yellow (#F0E442 is too light on
 * white), ordered so that neighbours differ most in hue and lightness.
 */
static const char *const PALETTE[] = {"#0072B2", "#D55E00", "#009E73",
                                      "#CC79A7", "#E69F00", "#56B4E9",
                                      "#000000"};
#define NPALETTE (sizeof PALETTE / sizeof PALETTE[0])

/* Second and later rounds through the palette change dash and marker. */
static const char *const DASHES[] = {NULL, "7 4", "2 3", "9 3 2 3"};
#define NDASHES (sizeof DASHES / sizeof DASHES[0])

/*
 * Viridis (van der Walt & Smith 2015, matplotlib, CC0): 16 of the 256
 * table entries (indices 0, 17, ..., 255) as 8-bit sRGB; interpolating
 * linearly between them stays within 1-2 levels of the full table.
 */
static const unsigned char VIRIDIS[16][3] = {
    {68, 1, 84},    {72, 26, 108},  {71, 47, 125},  {65, 68, 135},
    {57, 86, 140},  {49, 104, 142}, {42, 120, 142}, {35, 136, 142},
    {31, 152, 139}, {34, 168, 132}, {53, 183, 121}, {84, 197, 104},
    {122, 209, 81}, {165, 219, 54}, {210, 226, 27}, {253, 231, 37}};

static void viridis(double t, int rgb[3]);

/* ------------------------------------------------------------ errors */

static void set_err(char *err, size_t errlen, const char *fmt, ...)
{
    va_list ap;

    if (!err || errlen == 0)
        return;
    va_start(ap, fmt);
    vsnprintf(err, errlen, fmt, ap);
    va_end(ap);
}

/* ------------------------------------------------------------ text */

/* printf follows LC_NUMERIC; SVG needs '.' (no grouping occurs here). */
static void fix_decimal_point(char *s)
{
    for (; *s; s++)
        if (*s == ',')
            *s = '.';
}

/*
 * Length of the well-formed UTF-8 sequence at s (1-4, RFC 3629 ranges,
 * no surrogates or overlongs) and its code point, or 0 if s does not start
 * one.  s[0] must not be NUL.
 */
static size_t utf8_seq(const unsigned char *s, unsigned long *cp)
{
    unsigned char c = s[0];
    size_t n, i;
    unsigned char lo = 0x80, hi = 0xBF;

    if (c < 0x80) {
        *cp = c;
        return 1;
    }
    if (c >= 0xC2 && c <= 0xDF) {
        n = 2;
        *cp = c & 0x1Fu;
    } else if (c >= 0xE0 && c <= 0xEF) {
        n = 3;
        *cp = c & 0x0Fu;
        if (c == 0xE0)
            lo = 0xA0;
        if (c == 0xED)
            hi = 0x9F;
    } else if (c >= 0xF0 && c <= 0xF4) {
        n = 4;
        *cp = c & 0x07u;
        if (c == 0xF0)
            lo = 0x90;
        if (c == 0xF4)
            hi = 0x8F;
    } else {
        return 0;
    }
    for (i = 1; i < n; i++) {
        unsigned char b = s[i];
        if (b < lo || b > hi)
            return 0;
        lo = 0x80;
        hi = 0xBF;
        *cp = (*cp << 6) | (b & 0x3Fu);
    }
    return n;
}

/*
 * Number of characters (code points; an invalid byte counts as one) in the
 * first nbytes bytes of s (stops early at a NUL).
 */
static size_t text_len_n(const char *s, size_t nbytes)
{
    const unsigned char *p = (const unsigned char *)s;
    const unsigned char *end = p + nbytes;
    size_t n = 0;
    unsigned long cp;

    if (!s)
        return 0;
    while (p < end && *p) {
        size_t k = utf8_seq(p, &cp);
        p += k ? k : 1;
        n++;
    }
    return n;
}

static size_t text_len(const char *s)
{
    return s ? text_len_n(s, strlen(s)) : 0;
}

static double text_width(const char *s, double fs)
{
    return (double)text_len(s) * CHAR_EM * fs;
}

/*
 * Writes at most maxch characters of the first nbytes bytes of s as XML
 * character data, escaping the five special characters; control
 * characters become spaces and invalid UTF-8 or non-characters U+FFFD, so
 * the file stays well-formed whatever the label holds.  When the text is
 * longer it is cut to maxch-1 characters plus an ellipsis.  maxch == 0:
 * no limit.  nbytes must not split a UTF-8 sequence.
 */
static void put_text_n(FILE *fp, const char *s, size_t nbytes, size_t maxch)
{
    const unsigned char *p = (const unsigned char *)s;
    const unsigned char *end = p + nbytes;
    size_t n = 0;
    int cut;
    unsigned long cp;

    if (!s)
        return;
    cut = maxch > 0 && text_len_n(s, nbytes) > maxch;
    while (p < end && *p) {
        size_t k;
        if (cut && n + 1 >= maxch) {
            fputs("\xE2\x80\xA6", fp); /* U+2026 ellipsis */
            return;
        }
        k = utf8_seq(p, &cp);
        n++;
        if (k == 0) {
            fputs("\xEF\xBF\xBD", fp); /* U+FFFD replacement character */
            p++;
            continue;
        }
        switch (cp) {
        case '&':
            fputs("&amp;", fp);
            break;
        case '<':
            fputs("&lt;", fp);
            break;
        case '>':
            fputs("&gt;", fp);
            break;
        case '"':
            fputs("&quot;", fp);
            break;
        case '\'':
            fputs("&#39;", fp);
            break;
        default:
            if (cp < 0x20)
                fputc(' ', fp); /* not allowed in XML 1.0 (tab/LF ok,
                                   but they would collapse anyway) */
            else if (cp == 0xFFFE || cp == 0xFFFF)
                fputs("\xEF\xBF\xBD", fp);
            else
                fwrite(p, 1, k, fp);
        }
        p += k;
    }
}

static void put_text(FILE *fp, const char *s, size_t maxch)
{
    if (s)
        put_text_n(fp, s, strlen(s), maxch);
}

/*
 * Writes a formatted number for display, with '-' as the typographic minus
 * sign U+2212 (as typeset plots do; a hyphen is shorter and thinner).
 */
static void put_number(FILE *fp, const char *s)
{
    for (; *s; s++) {
        if (*s == '-')
            fputs("\xE2\x88\x92", fp);
        else
            fputc(*s, fp);
    }
}

/*
 * Formats a coordinate: 2 decimals (0.01 px is far below what anyone can
 * see), trailing zeros trimmed, clamped to +-1e6 so that a point far off
 * the axes (clipped anyway) or a non-finite value never prints "inf/nan".
 */
static void fmt_coord(char *buf, size_t n, double v)
{
    size_t len;

    if (!isfinite(v))
        v = 0.0;
    if (v > 1e6)
        v = 1e6;
    if (v < -1e6)
        v = -1e6;
    snprintf(buf, n, "%.2f", v);
    fix_decimal_point(buf);
    len = strlen(buf);
    while (len > 0 && buf[len - 1] == '0')
        buf[--len] = '\0';
    if (len > 0 && buf[len - 1] == '.')
        buf[--len] = '\0';
    if (strcmp(buf, "-0") == 0)
        strcpy(buf, "0");
}

/*
 * A small printf for SVG markup.  Directives:
 *   %n  double, written as a coordinate (fmt_coord)
 *   %s  const char *, written raw (trusted markup: colours, attributes)
 *   %t  const char *, written as escaped text (put_text, no limit)
 *   %m  const char *, a formatted number (put_number: typographic minus)
 *   %d  int       %z  size_t       %%  a percent sign
 * Arguments must have exactly these types (there is no -Wformat check).
 */
static void emit(FILE *fp, const char *fmt, ...)
{
    va_list ap;
    char buf[48];
    const char *p;

    va_start(ap, fmt);
    for (p = fmt; *p; p++) {
        if (*p != '%') {
            fputc(*p, fp);
            continue;
        }
        switch (*++p) {
        case 'n':
            fmt_coord(buf, sizeof buf, va_arg(ap, double));
            fputs(buf, fp);
            break;
        case 's':
            fputs(va_arg(ap, const char *), fp);
            break;
        case 't':
            put_text(fp, va_arg(ap, const char *), 0);
            break;
        case 'm':
            put_number(fp, va_arg(ap, const char *));
            break;
        case 'd':
            fprintf(fp, "%d", va_arg(ap, int));
            break;
        case 'z':
            fprintf(fp, "%zu", va_arg(ap, size_t));
            break;
        case '%':
            fputc('%', fp);
            break;
        default: /* programming error; keep the output well-formed */
            if (*p == '\0')
                p--;
            break;
        }
    }
    va_end(ap);
}

/*
 * A <text> element at (x, y) with font size fs, text-anchor `anchor`
 * (start, middle, end) and extra raw attributes `attrs` ("" for none),
 * shortened with an ellipsis to fit maxw px (maxw <= 0: no limit).
 * rot != 0 rotates it by -90 degrees about (x, y) (reads bottom to top).
 */
static void text_el(FILE *fp, double x, double y, double fs, const char *anchor,
                    const char *attrs, const char *s, double maxw, int rot)
{
    size_t maxch = 0;

    if (!s || !*s)
        return;
    if (maxw > 0) {
        double m = floor(maxw / (CHAR_EM * fs));
        maxch = m < 2.0 ? 2 : (size_t)m;
    }
    emit(fp, "<text x=\"%n\" y=\"%n\" font-size=\"%n\"", x, y, fs);
    if (strcmp(anchor, "start") != 0)
        emit(fp, " text-anchor=\"%s\"", anchor);
    if (rot)
        emit(fp, " transform=\"rotate(-90 %n %n)\"", x, y);
    if (*attrs)
        emit(fp, " %s", attrs);
    fputc('>', fp);
    put_text(fp, s, maxch);
    fputs("</text>\n", fp);
}

/* ------------------------------------------------------------ axes */

/* One axis: shown range and its ticks at k*step, k integral in [k0, k1]. */
typedef struct axis {
    double lo, hi; /* range shown (data units), lo < hi */
    double step;   /* tick spacing (data units) */
    double k0, k1; /* first and last tick index */
    int dec;       /* decimals of fixed-notation labels; -1: scientific */
    int sig;       /* mantissa decimals of scientific labels */
} axis;

/*
 * Widens a degenerate range: a constant (or constant to 12 digits) gets
 * +-10% of its value around it, or +-1 around 0, so nothing divides by 0.
 * Huge values are clamped so that hi - lo cannot overflow.
 */
static void range_widen(double *lo, double *hi)
{
    double m;

    *lo = fmax(*lo, -1e306);
    *hi = fmin(*hi, 1e306);
    m = fmax(fabs(*lo), fabs(*hi));
    if (!(*hi - *lo > 1e-12 * m)) {
        double c = 0.5 * *lo + 0.5 * *hi;
        double d = c == 0.0 ? 1.0 : 0.1 * fabs(c);
        *lo = c - d;
        *hi = c + d;
    }
}

/*
 * Chooses a "nice" tick step (1, 2 or 5 times a power of ten) giving about
 * nint intervals over [lo, hi], and the label format: fixed notation with
 * as many decimals as the step needs, scientific for magnitudes >= 1e6 or
 * < 1e-3.
 */
static void axis_ticks(axis *a, int nint)
{
    double raw = (a->hi - a->lo) / nint;
    double e = floor(log10(raw));
    double f = raw / pow(10.0, e);
    double m, maxabs;

    /* Break points at the geometric means 1-2-5-10 (sqrt 2, 10, 50). */
    m = f < 1.4142 ? 1.0 : f < 3.1623 ? 2.0 : f < 7.0711 ? 5.0 : 10.0;
    if (m == 10.0) {
        m = 1.0;
        e += 1.0;
    }
    a->step = m * pow(10.0, e);
    a->k0 = ceil(a->lo / a->step - 1e-9);
    a->k1 = floor(a->hi / a->step + 1e-9);
    /* Cannot happen after range_widen(); keeps every tick loop finite. */
    if (!(a->k1 - a->k0 <= 100.0)) {
        a->k0 = 0.0;
        a->k1 = -1.0;
    }
    maxabs = fmax(fabs(a->lo), fabs(a->hi));
    if (maxabs >= 1e6 || maxabs < 1e-3) {
        a->dec = -1;
        a->sig = (int)(floor(log10(maxabs)) - e);
        a->sig = a->sig < 0 ? 0 : a->sig > 12 ? 12 : a->sig;
    } else {
        a->dec = e < 0.0 ? (int)-e : 0;
        a->dec = a->dec > 12 ? 12 : a->dec;
        a->sig = 0;
    }
}

/* "1.5e+06" -> "1.5e6", "2e-05" -> "2e-5", in place. */
static void compress_exponent(char *s)
{
    char *q = strchr(s, 'e');

    if (!q)
        return;
    q++;
    if (*q == '+')
        memmove(q, q + 1, strlen(q));
    else if (*q == '-')
        q++;
    while (q[0] == '0' && q[1] != '\0')
        memmove(q, q + 1, strlen(q));
}

/* Tick label text of value v. */
static void axis_label(const axis *a, double v, char *buf, size_t n)
{
    v += 0.0; /* -0 -> +0 */
    if (v == 0.0) {
        snprintf(buf, n, "0");
    } else if (a->dec >= 0) {
        snprintf(buf, n, "%.*f", a->dec, v);
    } else {
        snprintf(buf, n, "%.*e", a->sig, v);
        compress_exponent(buf);
    }
    fix_decimal_point(buf);
}

static double tick_value(const axis *a, double k)
{
    return k * a->step;
}

/* Widest tick label (px) at font size fs. */
static double axis_label_width(const axis *a, double fs)
{
    char buf[48];
    double k, w = 0.0;

    for (k = a->k0; k <= a->k1; k += 1.0) {
        axis_label(a, tick_value(a, k), buf, sizeof buf);
        w = fmax(w, text_width(buf, fs));
    }
    return w;
}

/*
 * Fits an axis to data range [lo, hi] (finite, lo <= hi) with margin pad
 * (fraction of the range on each side) for an axis `len` px long.
 * horizontal: labels sit side by side, so fewer ticks are taken until
 * they no longer touch.
 */
static void axis_fit(axis *a, double lo, double hi, double pad, double len,
                     int horizontal)
{
    int nint = len >= 400.0 ? 7 : len >= 250.0 ? 6 : 4;
    double span;

    range_widen(&lo, &hi);
    span = hi - lo;
    a->lo = lo - pad * span;
    a->hi = hi + pad * span;
    for (;; nint--) {
        double px;
        axis_ticks(a, nint);
        if (!horizontal || nint <= 2)
            break;
        px = a->step / (a->hi - a->lo) * len;
        if (axis_label_width(a, FS_TICK) + 10.0 <= px)
            break;
    }
}

/* Data value -> pixel along an axis starting at p0 with signed length. */
static double axis_map(const axis *a, double v, double p0, double len)
{
    return p0 + (v - a->lo) / (a->hi - a->lo) * len;
}

/*
 * Light grid lines at the ticks of ax/ay over the plot area with top-left
 * corner (x0, y0) and size w x h.
 */
static void draw_grid(FILE *fp, const axis *ax, const axis *ay, double x0,
                      double y0, double w, double h)
{
    double k;

    emit(fp,
         "<path fill=\"none\" stroke=\"%s\" stroke-width=\"1\" "
         "shape-rendering=\"crispEdges\" d=\"",
         COL_GRID);
    for (k = ax->k0; k <= ax->k1; k += 1.0)
        emit(fp, "M%n %nV%n", axis_map(ax, tick_value(ax, k), x0, w), y0,
             y0 + h);
    for (k = ay->k0; k <= ay->k1; k += 1.0)
        emit(fp, "M%n %nH%n", x0, axis_map(ay, tick_value(ay, k), y0 + h, -h),
             x0 + w);
    fputs("\"/>\n", fp);
}

/*
 * Frame, outward tick marks and tick labels of a plot area at (x0, y0)
 * of size w x h.  ax NULL: frame only; ay NULL: no y ticks.
 */
static void draw_axes(FILE *fp, const axis *ax, const axis *ay, double x0,
                      double y0, double w, double h)
{
    char buf[48];
    double k;

    emit(fp,
         "<rect x=\"%n\" y=\"%n\" width=\"%n\" height=\"%n\" "
         "fill=\"none\" stroke=\"%s\" stroke-width=\"1\" "
         "shape-rendering=\"crispEdges\"/>\n",
         x0, y0, w, h, COL_FRAME);
    if (!ax)
        return;
    emit(fp,
         "<path fill=\"none\" stroke=\"%s\" stroke-width=\"1\" "
         "shape-rendering=\"crispEdges\" d=\"",
         COL_FRAME);
    for (k = ax->k0; k <= ax->k1; k += 1.0)
        emit(fp, "M%n %nv%n", axis_map(ax, tick_value(ax, k), x0, w), y0 + h,
             TICK_LEN);
    for (k = ay ? ay->k0 : 1.0; ay && k <= ay->k1; k += 1.0)
        emit(fp, "M%n %nh%n", x0, axis_map(ay, tick_value(ay, k), y0 + h, -h),
             -TICK_LEN);
    fputs("\"/>\n", fp);

    emit(fp, "<g font-size=\"%n\" fill=\"%s\">\n", FS_TICK, COL_TICKLAB);
    for (k = ax->k0; k <= ax->k1; k += 1.0) {
        axis_label(ax, tick_value(ax, k), buf, sizeof buf);
        emit(fp, "<text x=\"%n\" y=\"%n\" text-anchor=\"middle\">%m</text>\n",
             axis_map(ax, tick_value(ax, k), x0, w),
             y0 + h + TICK_LEN + FS_TICK + 1.0, buf);
    }
    for (k = ay ? ay->k0 : 1.0; ay && k <= ay->k1; k += 1.0) {
        axis_label(ay, tick_value(ay, k), buf, sizeof buf);
        emit(fp, "<text x=\"%n\" y=\"%n\" text-anchor=\"end\">%m</text>\n",
             x0 - TICK_LEN - 3.0,
             axis_map(ay, tick_value(ay, k), y0 + h, -h) + 0.35 * FS_TICK, buf);
    }
    fputs("</g>\n", fp);
}

/*
 * Panel title above the plot area, x label below it and y label left of
 * the y tick labels (ylabw px wide).
 */
static void draw_labels(FILE *fp, const char *title, const char *xlabel,
                        const char *ylabel, double x0, double y0, double w,
                        double h, double ylabw, int note)
{
    char attrs[64];

    snprintf(attrs, sizeof attrs, "font-weight=\"bold\" fill=\"%s\"", COL_TEXT);
    text_el(fp, x0 + 0.5 * w, y0 - (note ? 24.0 : 10.0), FS_PANEL, "middle",
            attrs, title,
            w + 40.0, 0);
    snprintf(attrs, sizeof attrs, "fill=\"%s\"", COL_TEXT);
    text_el(fp, x0 + 0.5 * w, y0 + h + TICK_LEN + FS_TICK + 6.0 + FS_LABEL,
            FS_LABEL, "middle", attrs, xlabel, w, 0);
    text_el(fp, x0 - TICK_LEN - 3.0 - ylabw - 8.0, y0 + 0.5 * h, FS_LABEL,
            "middle", attrs, ylabel, h, 1);
}

/* "no data" in the middle of a plot area. */
static void draw_nodata(FILE *fp, double x0, double y0, double w, double h)
{
    char attrs[64];

    snprintf(attrs, sizeof attrs, "font-style=\"italic\" fill=\"%s\"",
             COL_NODATA);
    text_el(fp, x0 + 0.5 * w, y0 + 0.5 * h + 5.0, 14.0, "middle", attrs,
            "no data", 0.0, 0);
}

static void svg_begin(FILE *fp, double w, double h)
{
    emit(fp,
         "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%n\" "
         "height=\"%n\" viewBox=\"0 0 %n %n\" font-family=\"%s\">\n",
         w, h, w, h, FONT_FAMILY);
    emit(fp,
         "<rect x=\"0\" y=\"0\" width=\"%n\" height=\"%n\" "
         "fill=\"#ffffff\"/>\n",
         w, h);
}

static void svg_title(FILE *fp, const char *title, double figw)
{
    char attrs[64];

    snprintf(attrs, sizeof attrs, "font-weight=\"bold\" fill=\"%s\"", COL_TEXT);
    text_el(fp, 0.5 * figw, 28.0, FS_TITLE, "middle", attrs, title,
            figw - 2.0 * FIG_PAD, 0);
}

static int grid_cols(size_t npanels, int ncols)
{
    size_t c;

    if (ncols <= 0) {
        c = 1;
        while (c * c < npanels)
            c++;
    } else {
        c = (size_t)ncols;
    }
    return (int)(c > npanels ? npanels : c);
}

static int has_text(const char *s)
{
    return s && *s;
}

/* ------------------------------------------------------------ line plots */

#define PLOT_W 440.0 /* plot area of one panel (px) */
#define PLOT_H 280.0
#define MARGIN_B 52.0 /* below the plot area: tick labels, x label */

/* Per-panel layout computed before drawing. */
typedef struct plot_info {
    axis ax, ay;
    int has_data; /* at least one finite point */
    int gaps_only; /* no finite point but gaps: the x axis spans them */
    double ylabw; /* widest y tick label (px) */
    double legw;  /* legend width (px), 0 = no legend */
    int cbar;     /* 1: series coloured by cval over [clo, chi] */
    double clo, chi;
} plot_info;

/* Colour of series i ("#rrggbb" in buf): the palette's, or in a colour-bar
 * panel viridis of its cval (highlighted series black). */
static const char *series_col(const plot_info *pi, const ko_plot_series *s,
                              size_t i, char buf[8])
{
    if (s->faint)
        return COL_FAINT;
    if (!pi || !pi->cbar)
        return PALETTE[i % NPALETTE];
    if (s->highlight)
        return "#000000";
    int rgb[3];
    double t = pi->chi > pi->clo ? (s->cval - pi->clo) / (pi->chi - pi->clo)
                                 : 0.5;
    viridis(isfinite(t) ? t : 0.5, rgb);
    snprintf(buf, 8, "#%02X%02X%02X", rgb[0] & 255, rgb[1] & 255,
             rgb[2] & 255);
    return buf;
}

static int point_ok(const ko_plot_series *s, size_t i)
{
    return isfinite(s->x[i]) && isfinite(s->y[i]);
}

static int series_has_data(const ko_plot_series *s)
{
    size_t i;

    for (i = 0; i < s->n; i++)
        if (point_ok(s, i))
            return 1;
    return 0;
}

static int validate_plot(const ko_plot_panel *panels, size_t npanels, char *err,
                         size_t errlen)
{
    size_t p, i;

    for (p = 0; p < npanels; p++) {
        const ko_plot_panel *pa = &panels[p];
        if (pa->nseries > 0 && !pa->series) {
            set_err(err, errlen, "svg plot: panel %zu: series is NULL", p);
            return KO_ERR_ARG;
        }
        for (i = 0; i < pa->nseries; i++) {
            const ko_plot_series *s = &pa->series[i];
            if (s->n > 0 && (!s->x || !s->y)) {
                set_err(err, errlen,
                        "svg plot: panel %zu series %zu: x or y is NULL", p, i);
                return KO_ERR_ARG;
            }
            if (s->style != KO_PLOT_LINE && s->style != KO_PLOT_MARKERS &&
                s->style != KO_PLOT_LINE_MARKERS) {
                set_err(err, errlen,
                        "svg plot: panel %zu series %zu: unknown style %d", p,
                        i, (int)s->style);
                return KO_ERR_ARG;
            }
        }
    }
    return KO_OK;
}

/*
 * More series than distinct colour/dash styles: they can no longer be told
 * apart, so the panel is drawn as an ensemble, the others thin, solid and
 * translucent (a band) and the highlighted ones on top.  Dashes would
 * only line up across neighbouring curves into stripes.
 */
static int is_ensemble(const ko_plot_panel *pa)
{
    return pa->nseries > NPALETTE * NDASHES || has_text(pa->cbar_label);
}

/* Legend text of a series: its label, plus why it is not visible. */
static void legend_text(const ko_plot_series *s, char *buf, size_t n)
{
    snprintf(buf, n, "%s%s", s->label, series_has_data(s) ? "" : " (no data)");
}

/* Characters that fit in one legend line textw px wide. */
static size_t legend_maxch(double textw, int highlight)
{
    double m = floor(textw / (CHAR_EM * FS_LEGEND * (highlight ? 1.1 : 1.0)));
    return m < 4.0 ? 4 : (size_t)m;
}

/*
 * Splits legend text t into at most two lines of at most maxch characters,
 * breaking after the last ", " (else at the last space) that keeps line 1
 * short enough but not shorter than a third of it; a label of several
 * "key = value" parts thus wraps between parts.  Returns the byte length
 * of line 1; *rest is the start of line 2, or NULL if t fits on one line.
 */
static size_t legend_split(const char *t, size_t maxch, const char **rest)
{
    const unsigned char *p = (const unsigned char *)t;
    size_t n = 0, comma = 0, space = 0, cut;
    unsigned long cp;
    const char *r;

    *rest = NULL;
    if (text_len(t) <= maxch)
        return strlen(t);
    while (*p && n < maxch) {
        size_t k = utf8_seq(p, &cp);
        size_t at = (size_t)((const char *)p - t);
        if (*p == ',' && p[1] == ' ' && n + 1 >= maxch / 3)
            comma = at + 1; /* the comma stays on line 1 */
        else if (*p == ' ' && n >= maxch / 3)
            space = at;
        p += k ? k : 1;
        n++;
    }
    cut = comma ? comma : space ? space : (size_t)((const char *)p - t);
    r = t + cut;
    while (*r == ' ')
        r++;
    *rest = *r ? r : NULL;
    return cut;
}

static void plot_layout(const ko_plot_panel *pa, plot_info *pi)
{
    double xlo = HUGE_VAL, xhi = -HUGE_VAL, ylo = HUGE_VAL, yhi = -HUGE_VAL;
    double tw = 0.0;
    size_t i, j, nleg = 0;
    char buf[512];

    pi->cbar = has_text(pa->cbar_label);
    pi->clo = HUGE_VAL;
    pi->chi = -HUGE_VAL;
    for (i = 0; i < pa->nseries; i++) {
        const ko_plot_series *s = &pa->series[i];
        for (j = 0; j < s->n; j++) {
            if (!point_ok(s, j))
                continue;
            xlo = fmin(xlo, s->x[j]);
            xhi = fmax(xhi, s->x[j]);
            ylo = fmin(ylo, s->y[j]);
            yhi = fmax(yhi, s->y[j]);
        }
        if (pi->cbar && !s->highlight && isfinite(s->cval)) {
            pi->clo = fmin(pi->clo, s->cval);
            pi->chi = fmax(pi->chi, s->cval);
        }
        if (pi->cbar && !s->highlight)
            continue; /* the colour bar stands for them */
        if (has_text(s->label)) {
            /* width of the longer line after wrapping at the cap */
            double f = CHAR_EM * FS_LEGEND * (s->highlight ? 1.1 : 1.0);
            size_t maxch = legend_maxch(LEG_TEXT_MAX, s->highlight);
            const char *rest;
            size_t len1;
            legend_text(s, buf, sizeof buf);
            len1 = legend_split(buf, maxch, &rest);
            tw = fmax(tw, f * (double)text_len_n(buf, len1));
            if (rest) {
                size_t n2 = text_len(rest);
                tw = fmax(tw, f * (double)(n2 < maxch ? n2 : maxch));
            }
            nleg++;
        }
    }
    pi->has_data = xlo <= xhi;
    /* the gaps widen the x range; with no finite point they make it (a
     * sweep whose every frame failed still shows where and how many) */
    for (i = 0; i < pa->ngaps; i++)
        if (isfinite(pa->gaps[i].lo) && isfinite(pa->gaps[i].hi)) {
            xlo = fmin(xlo, pa->gaps[i].lo);
            xhi = fmax(xhi, pa->gaps[i].hi);
        }
    pi->gaps_only = !pi->has_data && xlo <= xhi;
    if (pa->ngaps && has_text(pa->gap_label)) {
        tw = fmax(tw, CHAR_EM * FS_LEGEND *
                          (double)text_len(pa->gap_label));
        nleg++;
    }
    if (pi->cbar) {
        if (!(pi->clo <= pi->chi))
            pi->clo = pi->chi = 0.0;
        tw = fmax(tw, fmin(CHAR_EM * FS_LEGEND *
                               (double)text_len(pa->cbar_label),
                           LEG_TEXT_MAX));
        tw = fmax(tw, 70.0); /* the bar and its tick labels */
        nleg++;
    }
    if (pi->has_data) {
        axis_fit(&pi->ax, xlo, xhi, 0.04, PLOT_W, 1);
        axis_fit(&pi->ay, ylo, yhi, 0.06, PLOT_H, 0);
        pi->ylabw = axis_label_width(&pi->ay, FS_TICK);
    } else {
        if (pi->gaps_only)
            axis_fit(&pi->ax, xlo, xhi, 0.04, PLOT_W, 1);
        pi->ylabw = 0.0;
    }
    pi->legw = nleg > 0 && (pi->has_data || pi->gaps_only)
                   ? LEG_SAMPLE + 8.0 + fmin(tw, LEG_TEXT_MAX)
                   : 0.0;
}

/*
 * Stroke attributes of series i: colour, width, dash.  In an ensemble
 * (ens) nothing is dashed and the others are faint: thin and translucent
 * (unless opaque is set, for the legend).
 */
static void series_stroke(FILE *fp, size_t i, int highlight, int ens,
                          int opaque, const char *col)
{
    const char *dash = ens ? NULL : DASHES[(i / NPALETTE) % NDASHES];

    if (ens && !highlight) {
        emit(fp, " stroke=\"%s\" stroke-width=\"1.1\"%s", col,
             opaque == 1   ? ""
             : opaque == 2 ? " stroke-opacity=\"0.8\""
                           : " stroke-opacity=\"0.5\"");
        return;
    }
    emit(fp, " stroke=\"%s\" stroke-width=\"%s\"", col,
         highlight ? "2.8" : "1.6");
    if (dash)
        emit(fp, " stroke-dasharray=\"%s\"", dash);
}

/*
 * Polyline of series s (index i) through its finite points; a missing
 * point ends the subpath ("M" starts the next), an isolated point becomes
 * a zero-length segment that round caps draw as a dot.
 */
static void draw_line(FILE *fp, const ko_plot_series *s, size_t i,
                      const plot_info *pi, double x0, double y0, int ens)
{
    size_t j, run = 0;

    if (!series_has_data(s))
        return;
    if (s->highlight) /* white halo so the highlight stands out */
        emit(fp, "<path class=\"halo\" stroke=\"#ffffff\" "
                 "stroke-width=\"5.5\" stroke-opacity=\"0.85\" d=\"");
    for (int pass = s->highlight ? 0 : 1; pass < 2; pass++) {
        if (pass == 1) {
            char cb[8];
            fputs("<path class=\"line\"", fp);
            if (has_text(s->label))
                emit(fp, " data-series=\"%t\"", s->label);
            series_stroke(fp, i, s->highlight, ens, pi->cbar ? 2 : 0,
                          series_col(pi, s, i, cb));
            fputs(" d=\"", fp);
        }
        run = 0;
        for (j = 0; j < s->n; j++) {
            if (!point_ok(s, j)) {
                if (run == 1)
                    fputs("h0", fp);
                run = 0;
                continue;
            }
            emit(fp,
                 run == 0   ? "M%n %n"
                 : run == 1 ? "L%n %n"
                            : " %n %n",
                 axis_map(&pi->ax, s->x[j], x0, PLOT_W),
                 axis_map(&pi->ay, s->y[j], y0 + PLOT_H, -PLOT_H));
            run++;
        }
        if (run == 1)
            fputs("h0", fp);
        fputs("\"/>\n", fp);
    }
}

/* One marker of shape `shape` (0 circle, 1 square, 2 diamond, 3 triangle). */
static void marker(FILE *fp, int shape, double x, double y, double r)
{
    switch (shape) {
    case 1:
        emit(fp, "<rect x=\"%n\" y=\"%n\" width=\"%n\" height=\"%n\"/>",
             x - 0.9 * r, y - 0.9 * r, 1.8 * r, 1.8 * r);
        break;
    case 2:
        r *= 1.25;
        emit(fp, "<path d=\"M%n %nl%n %nl%n %nl%n %nz\"/>", x, y - r, r, r, -r,
             r, -r, -r);
        break;
    case 3:
        r *= 1.2;
        emit(fp, "<path d=\"M%n %nl%n %nh%nz\"/>", x, y - r, 0.866 * r, 1.5 * r,
             -1.732 * r);
        break;
    default:
        emit(fp, "<circle cx=\"%n\" cy=\"%n\" r=\"%n\"/>", x, y, r);
    }
    fputc('\n', fp);
}

/* Shapes change with the dash pattern; an ensemble uses circles only. */
static int marker_shape(size_t i, int ens)
{
    return ens ? 0 : (int)((i / NPALETTE) % 4);
}

static void draw_markers(FILE *fp, const ko_plot_series *s, size_t i,
                         const plot_info *pi, double x0, double y0, int ens)
{
    int faint = (ens && !s->highlight) || s->faint;
    double r = s->highlight ? 5.5 : s->faint ? 2.0 : faint ? 2.2 : 3.0;
    size_t j;
    char cb[8];

    if (!series_has_data(s))
        return;
    emit(fp, "<g class=\"markers\"");
    if (has_text(s->label))
        emit(fp, " data-series=\"%t\"", s->label);
    emit(fp, " fill=\"%s\"%s stroke=\"%s\" stroke-width=\"%s\">\n",
         series_col(pi, s, i, cb),
         s->faint ? " fill-opacity=\"0.45\""
         : faint  ? " fill-opacity=\"0.5\""
                  : "",
         s->highlight ? COL_TEXT : s->faint ? "none" : "#ffffff",
         s->highlight ? "1.4" : "0.8");
    for (j = 0; j < s->n; j++)
        if (point_ok(s, j))
            marker(fp, marker_shape(i, ens),
                   axis_map(&pi->ax, s->x[j], x0, PLOT_W),
                   axis_map(&pi->ay, s->y[j], y0 + PLOT_H, -PLOT_H), r);
    fputs("</g>\n", fp);
}

static void draw_series(FILE *fp, const ko_plot_panel *pa, const plot_info *pi,
                        double x0, double y0, size_t clip_id)
{
    int ens = is_ensemble(pa), pass;
    size_t i;

    /* Lines first (clipped to the plot area), the highlighted on top. */
    emit(fp,
         "<g clip-path=\"url(#clip%z)\" fill=\"none\" "
         "stroke-linejoin=\"round\" stroke-linecap=\"round\">\n",
         clip_id);
    for (pass = 0; pass < 2; pass++)
        for (i = 0; i < pa->nseries; i++) {
            const ko_plot_series *s = &pa->series[i];
            if ((s->highlight != 0) == pass && s->style != KO_PLOT_MARKERS)
                draw_line(fp, s, i, pi, x0, y0, ens);
        }
    fputs("</g>\n", fp);
    for (pass = 0; pass < 2; pass++)
        for (i = 0; i < pa->nseries; i++) {
            const ko_plot_series *s = &pa->series[i];
            if ((s->highlight != 0) == pass && s->style != KO_PLOT_LINE)
                draw_markers(fp, s, i, pi, x0, y0, ens);
        }
    /* annotations: beside the first finite point, towards the middle of
     * the plot so that the text stays inside it */
    for (i = 0; i < pa->nseries; i++) {
        const ko_plot_series *s = &pa->series[i];
        size_t j;
        if (!has_text(s->annotation))
            continue;
        for (j = 0; j < s->n && !point_ok(s, j); j++)
            ;
        if (j == s->n)
            continue;
        double px = axis_map(&pi->ax, s->x[j], x0, PLOT_W);
        double py = axis_map(&pi->ay, s->y[j], y0 + PLOT_H, -PLOT_H);
        int right = px < x0 + 0.6 * PLOT_W, below = py < y0 + 0.25 * PLOT_H;
        double tx = px + (right ? 18.0 : -18.0);
        double ty = py + (below ? 26.0 : -18.0);
        char attrs[160];
        snprintf(attrs, sizeof attrs,
                 "class=\"annotation\" font-weight=\"bold\" fill=\"%s\" "
                 "stroke=\"#ffffff\" stroke-width=\"3\" "
                 "paint-order=\"stroke\"",
                 COL_TEXT);
        /* a leader from the marker's edge to the text's corner */
        emit(fp,
             "<path fill=\"none\" stroke=\"%s\" stroke-width=\"1.2\" "
             "d=\"M%n %nL%n %n\"/>\n",
             COL_TEXT, px + (right ? 5.0 : -5.0), py + (below ? 5.0 : -5.0),
             tx + (right ? -2.0 : 2.0), ty + (below ? -12.0 : 3.0));
        text_el(fp, tx, ty, FS_LEGEND + 1.0, right ? "start" : "end", attrs,
                s->annotation, 0.5 * PLOT_W, 0);
    }
}

/* The gaps (failed frames): shading over the plot area, under the data. */
static void draw_gaps(FILE *fp, const ko_plot_panel *pa, const plot_info *pi,
                      double x0, double y0)
{
    for (size_t i = 0; i < pa->ngaps; i++) {
        const ko_plot_gap *g = &pa->gaps[i];
        if (!isfinite(g->lo) || !isfinite(g->hi))
            continue;
        double a = axis_map(&pi->ax, g->lo, x0, PLOT_W);
        double b = axis_map(&pi->ax, g->hi, x0, PLOT_W);
        if (b - a < 3.0) { /* one frame: still visible */
            double c = 0.5 * (a + b);
            a = c - 1.5;
            b = c + 1.5;
        }
        emit(fp,
             "<rect class=\"gap\" x=\"%n\" y=\"%n\" width=\"%n\" "
             "height=\"%n\" fill=\"%s\" fill-opacity=\"0.13\"/>\n",
             a, y0, b - a, PLOT_H, COL_GAP);
    }
}

/* A cross (x) of half-size r at (x, y). */
static void gap_cross(FILE *fp, double x, double y, double r)
{
    emit(fp,
         "<path class=\"gap-marker\" fill=\"none\" stroke=\"%s\" "
         "stroke-width=\"2\" stroke-linecap=\"round\" "
         "d=\"M%n %nl%n %nm0 %nl%n %n\"/>\n",
         COL_GAP, x - r, y - r, 2.0 * r, 2.0 * r, -2.0 * r, -2.0 * r,
         2.0 * r);
}

/* Each gap's cross at the foot of the plot area, over the data. */
static void draw_gap_marks(FILE *fp, const ko_plot_panel *pa,
                           const plot_info *pi, double x0, double y0)
{
    for (size_t i = 0; i < pa->ngaps; i++) {
        const ko_plot_gap *g = &pa->gaps[i];
        if (!isfinite(g->lo) || !isfinite(g->hi))
            continue;
        gap_cross(fp, axis_map(&pi->ax, 0.5 * g->lo + 0.5 * g->hi, x0, PLOT_W),
                  y0 + PLOT_H - 8.0, 4.0);
    }
}

/*
 * One legend entry for series i: symbol and text (line 1 = the first len1
 * bytes of t, line 2 = rest cut to maxch characters) with the first
 * baseline at y.
 */
static void legend_row(FILE *fp, const plot_info *pi, const ko_plot_series *s,
                       size_t i, double x, double y, const char *t, size_t len1,
                       const char *rest, size_t maxch, int ens)
{
    double ym = y - 0.35 * FS_LEGEND, xt = x + LEG_SAMPLE + 8.0;
    char cb[8];
    const char *col = series_col(pi, s, i, cb);

    if (s->style != KO_PLOT_MARKERS) {
        emit(fp, "<path fill=\"none\" stroke-linecap=\"round\"");
        series_stroke(fp, i, s->highlight, ens, 1, col);
        emit(fp, " d=\"M%n %nh%n\"/>\n", x + 1.0, ym, LEG_SAMPLE - 2.0);
    }
    if (s->style != KO_PLOT_LINE) {
        emit(fp, "<g fill=\"%s\" stroke=\"%s\" stroke-width=\"%s\">", col,
             s->highlight ? COL_TEXT : "#ffffff", s->highlight ? "1.4" : "0.8");
        marker(fp, marker_shape(i, ens), x + 0.5 * LEG_SAMPLE, ym,
               s->highlight ? 5.5 : 3.0);
        fputs("</g>\n", fp);
    }
    emit(fp, "<text x=\"%n\" y=\"%n\" font-size=\"%n\" fill=\"%s\"%s>", xt, y,
         FS_LEGEND, COL_TEXT, s->highlight ? " font-weight=\"bold\"" : "");
    put_text_n(fp, t, len1, 0);
    if (rest) {
        emit(fp, "<tspan x=\"%n\" dy=\"%n\">", xt, LEG_LINE);
        put_text(fp, rest, maxch);
        fputs("</tspan>", fp);
    }
    fputs("</text>\n", fp);
}

/*
 * Legend right of the plot area: highlighted series first, then the rest
 * in order; long labels wrap onto a second line; entries that do not fit
 * beside the plot collapse into "+ N more".  Then the gaps' entry, and in
 * a colour-bar panel the bar (for the series not highlighted).
 */
static void draw_legend(FILE *fp, const ko_plot_panel *pa, const plot_info *pi,
                        size_t p, double x, double y0, double textw)
{
    size_t nleg = 0, shown = 0, i;
    double ytop = y0 + 2.0;
    int pass, ens = is_ensemble(pa);
    char buf[512];
    const int gaps = pa->ngaps > 0 && has_text(pa->gap_label);

    for (i = 0; i < pa->nseries; i++)
        if (has_text(pa->series[i].label) &&
            (!pi->cbar || pa->series[i].highlight))
            nleg++;
    if (nleg == 0 && !gaps && !pi->cbar)
        return;
    emit(fp, "<g class=\"legend\">\n");
    for (pass = 0; pass < (pi->cbar ? 1 : 2); pass++)
        for (i = 0; i < pa->nseries; i++) {
            const ko_plot_series *s = &pa->series[i];
            size_t maxch, len1;
            const char *rest;
            double h;
            if (!has_text(s->label) || (s->highlight != 0) == pass)
                continue; /* pass 0: highlighted, pass 1: the others */
            legend_text(s, buf, sizeof buf);
            maxch = legend_maxch(textw, s->highlight);
            len1 = legend_split(buf, maxch, &rest);
            h = LEG_ROW + (rest ? LEG_LINE : 0.0);
            /* room for this entry and, if more follow, the "+ N" row */
            if (ytop + h + (nleg - shown > 1 ? LEG_ROW : 0.0) +
                    (gaps ? LEG_ROW : 0.0) >
                y0 + PLOT_H) {
                char more[48], attrs[64];
                snprintf(more, sizeof more, "+ %zu more", nleg - shown);
                snprintf(attrs, sizeof attrs,
                         "font-style=\"italic\" fill=\"%s\"", COL_NODATA);
                text_el(fp, x + LEG_SAMPLE + 8.0, ytop + 12.0, FS_LEGEND,
                        "start", attrs, more, 0.0, 0);
                ytop += LEG_ROW;
                pass = 2;
                break;
            }
            legend_row(fp, pi, s, i, x, ytop + 12.0, buf, len1, rest, maxch,
                       ens);
            ytop += h;
            shown++;
        }
    if (gaps) {
        double ym = ytop + 12.0 - 0.35 * FS_LEGEND;
        emit(fp,
             "<rect x=\"%n\" y=\"%n\" width=\"%n\" height=\"%n\" "
             "fill=\"%s\" fill-opacity=\"0.13\"/>\n",
             x + 1.0, ym - 7.0, LEG_SAMPLE - 2.0, 14.0, COL_GAP);
        gap_cross(fp, x + 0.5 * LEG_SAMPLE, ym, 4.0);
        text_el(fp, x + LEG_SAMPLE + 8.0, ytop + 12.0, FS_LEGEND, "start",
                "fill=\"" COL_TEXT "\"", pa->gap_label, textw, 0);
        ytop += LEG_ROW;
    }
    if (pi->cbar) {
        /* the label (up to two lines), then the bar down to the foot */
        const char *rest;
        size_t maxch = legend_maxch(textw + LEG_SAMPLE, 0);
        size_t len1 = legend_split(pa->cbar_label, maxch, &rest);
        emit(fp, "<text class=\"cbar-label\" x=\"%n\" y=\"%n\" "
                 "font-size=\"%n\" fill=\"%s\">",
             x, ytop + 14.0, FS_LEGEND, COL_TEXT);
        put_text_n(fp, pa->cbar_label, len1, 0);
        if (rest) {
            emit(fp, "<tspan x=\"%n\" dy=\"%n\">", x, LEG_LINE);
            put_text(fp, rest, maxch);
            fputs("</tspan>", fp);
        }
        fputs("</text>\n", fp);
        ytop += 28.0 + (rest ? LEG_LINE : 0.0);
        double yb = y0 + PLOT_H, len = yb - ytop;
        if (len >= 40.0) {
            axis a;
            char lab[48];
            emit(fp,
                 "<linearGradient id=\"cbar%z\" x1=\"0\" y1=\"1\" "
                 "x2=\"0\" y2=\"0\">",
                 p);
            for (int k = 0; k < 16; k++)
                emit(fp, "<stop offset=\"%n\" stop-color=\"#%s\"/>",
                     k / 15.0,
                     (snprintf(lab, sizeof lab, "%02X%02X%02X",
                               VIRIDIS[k][0], VIRIDIS[k][1], VIRIDIS[k][2]),
                      lab));
            fputs("</linearGradient>\n", fp);
            emit(fp,
                 "<rect class=\"cbar\" x=\"%n\" y=\"%n\" width=\"%n\" "
                 "height=\"%n\" fill=\"url(#cbar%z)\" stroke=\"%s\" "
                 "stroke-width=\"0.8\"/>\n",
                 x + 1.0, ytop, LEG_CBAR_W, len, p, COL_FRAME);
            axis_fit(&a, pi->clo, pi->chi, 0.0, len, 0);
            emit(fp, "<g font-size=\"%n\" fill=\"%s\">\n", FS_TICK,
                 COL_TICKLAB);
            for (double k = a.k0; k <= a.k1; k += 1.0) {
                double v = tick_value(&a, k);
                double yy = axis_map(&a, v, yb, -len);
                if (yy < ytop - 0.5 || yy > yb + 0.5)
                    continue;
                axis_label(&a, v, lab, sizeof lab);
                emit(fp,
                     "<path stroke=\"%s\" d=\"M%n %nh%n\"/><text x=\"%n\" "
                     "y=\"%n\">%m</text>\n",
                     COL_FRAME, x + 1.0 + LEG_CBAR_W, yy, TICK_LEN,
                     x + 4.0 + LEG_CBAR_W + TICK_LEN, yy + 0.35 * FS_TICK, lab);
            }
            fputs("</g>\n", fp);
        }
    }
    fputs("</g>\n", fp);
}

static void plot_panel(FILE *fp, const ko_plot_panel *pa, const plot_info *pi,
                       size_t p, double px, double py, double ml, double mt,
                       double legx, int any_note)
{
    double x0 = ml, y0 = mt;

    emit(fp, "<g class=\"panel\" transform=\"translate(%n %n)\">\n", px, py);
    if (pi->has_data) {
        draw_grid(fp, &pi->ax, &pi->ay, x0, y0, PLOT_W, PLOT_H);
        if (pi->ay.lo < 0.0 && pi->ay.hi > 0.0)
            emit(fp,
                 "<path fill=\"none\" stroke=\"%s\" stroke-width=\"1\" "
                 "shape-rendering=\"crispEdges\" d=\"M%n %nH%n\"/>\n",
                 COL_ZERO, x0, axis_map(&pi->ay, 0.0, y0 + PLOT_H, -PLOT_H),
                 x0 + PLOT_W);
        emit(fp,
             "<clipPath id=\"clip%z\"><rect x=\"%n\" y=\"%n\" "
             "width=\"%n\" height=\"%n\"/></clipPath>\n",
             p, x0, y0, PLOT_W, PLOT_H);
        draw_gaps(fp, pa, pi, x0, y0);
        draw_series(fp, pa, pi, x0, y0, p);
        draw_gap_marks(fp, pa, pi, x0, y0);
        draw_axes(fp, &pi->ax, &pi->ay, x0, y0, PLOT_W, PLOT_H);
        if (pi->legw > 0.0)
            draw_legend(fp, pa, pi, p, legx, y0, LEG_TEXT_MAX); /* as laid out */
    } else if (pi->gaps_only) {
        /* nothing solved: the gaps over an x axis of their own, the
         * legend counting them, no y axis to read */
        draw_gaps(fp, pa, pi, x0, y0);
        draw_gap_marks(fp, pa, pi, x0, y0);
        draw_axes(fp, &pi->ax, NULL, x0, y0, PLOT_W, PLOT_H);
        draw_nodata(fp, x0, y0, PLOT_W, PLOT_H);
        if (pi->legw > 0.0)
            draw_legend(fp, pa, pi, p, legx, y0, LEG_TEXT_MAX);
    } else {
        draw_axes(fp, NULL, NULL, x0, y0, PLOT_W, PLOT_H);
        draw_nodata(fp, x0, y0, PLOT_W, PLOT_H);
    }
    draw_labels(fp, pa->title, pa->xlabel, pa->ylabel, x0, y0, PLOT_W, PLOT_H,
                pi->ylabw, any_note);
    if (has_text(pa->note)) {
        char attrs[96];
        snprintf(attrs, sizeof attrs,
                 "class=\"note\" font-style=\"italic\" fill=\"%s\"",
                 COL_TICKLAB);
        text_el(fp, x0, y0 - 8.0, FS_LEGEND, "start", attrs, pa->note,
                PLOT_W + pi->legw, 0);
    }
    fputs("</g>\n", fp);
}

int ko_svg_plot(const char *path, const char *title,
                const ko_plot_panel *panels, size_t npanels, int ncols,
                char *err, size_t errlen)
{
    plot_info *info = NULL;
    ko_afile *af = NULL;
    FILE *fp;
    double ylabw = 0.0, legw = 0.0, ml, mt, mr, cw, ch, th, figw, figh;
    int any_title = 0, any_ylabel = 0, any_note = 0, cols, rows, st;
    size_t p;

    if (!path || !*path || !panels || npanels == 0) {
        set_err(err, errlen, "svg plot: %s",
                !path || !*path ? "no file name" : "no panels");
        return KO_ERR_ARG;
    }
    st = validate_plot(panels, npanels, err, errlen);
    if (st != KO_OK)
        return st;
    info = calloc(npanels, sizeof *info);
    if (!info) {
        set_err(err, errlen, "svg plot '%s': out of memory", path);
        return KO_ERR_NOMEM;
    }
    for (p = 0; p < npanels; p++) {
        plot_layout(&panels[p], &info[p]);
        ylabw = fmax(ylabw, info[p].ylabw);
        legw = fmax(legw, info[p].legw);
        any_title |= has_text(panels[p].title);
        any_ylabel |= has_text(panels[p].ylabel);
        any_note |= has_text(panels[p].note);
    }
    /* Same cell size for every panel, so the grid lines up. */
    cols = grid_cols(npanels, ncols);
    rows = (int)((npanels + (size_t)cols - 1) / (size_t)cols);
    ml = 12.0 + (any_ylabel ? FS_LABEL + 10.0 : 0.0) + ylabw + TICK_LEN + 3.0;
    mt = (any_title ? 34.0 : 14.0) + (any_note ? 14.0 : 0.0);
    mr = legw > 0.0 ? 16.0 + legw + 10.0 : 24.0;
    cw = ml + PLOT_W + mr;
    ch = mt + PLOT_H + MARGIN_B;
    th = has_text(title) ? 40.0 : FIG_PAD;
    figw = 2.0 * FIG_PAD + cols * cw;
    figh = th + rows * ch + FIG_PAD;

    st = ko_afile_open(path, &af, err, errlen);
    if (st != KO_OK) {
        free(info);
        return st;
    }
    fp = ko_afile_stream(af);
    svg_begin(fp, figw, figh);
    svg_title(fp, title, figw);
    for (p = 0; p < npanels; p++) {
        int r = (int)(p / (size_t)cols), c = (int)(p % (size_t)cols);
        plot_panel(fp, &panels[p], &info[p], p, FIG_PAD + c * cw, th + r * ch,
                   ml, mt, ml + PLOT_W + 16.0, any_note);
    }
    fputs("</svg>\n", fp);
    free(info);
    return ko_afile_commit(af, err, errlen);
}

/* ------------------------------------------------------------ heat maps */

#define HEAT_W 320.0 /* plot area of one heat-map panel (px) */
#define HEAT_H 280.0
#define CBAR_W 18.0        /* colour bar width (px) */
#define MAX_VALUE_CELLS 12 /* print values up to 12 x 12 cells */

/* Viridis colour at t in [0, 1] (8-bit sRGB). */
static void viridis(double t, int rgb[3])
{
    double u, f;
    int i, c;

    t = t < 0.0 ? 0.0 : t > 1.0 ? 1.0 : t;
    u = t * 15.0;
    i = (int)floor(u);
    if (i > 14)
        i = 14;
    f = u - i;
    for (c = 0; c < 3; c++)
        rgb[c] = (int)lround(VIRIDIS[i][c] +
                             f * (VIRIDIS[i + 1][c] - VIRIDIS[i][c]));
}

/* Cell edges e[0..n] half-way between the n centres c[] (monotonic). */
static void cell_edges(const double *c, size_t n, double *e)
{
    size_t i;

    if (n == 1) {
        double h = c[0] != 0.0 ? 0.05 * fabs(c[0]) : 0.5;
        e[0] = c[0] - h;
        e[1] = c[0] + h;
        return;
    }
    e[0] = c[0] - 0.5 * (c[1] - c[0]);
    for (i = 1; i < n; i++)
        e[i] = 0.5 * c[i - 1] + 0.5 * c[i];
    e[n] = c[n - 1] + 0.5 * (c[n - 1] - c[n - 2]);
}

static int check_centres(const double *c, size_t n, size_t p, const char *name,
                         char *err, size_t errlen)
{
    size_t i;
    int up = 0, down = 0;

    for (i = 0; i < n; i++) {
        if (!isfinite(c[i])) {
            set_err(err, errlen,
                    "svg heatmap: panel %zu: %s[%zu] is not "
                    "finite",
                    p, name, i);
            return KO_ERR_NONFINITE;
        }
        if (i > 0) {
            up += c[i] > c[i - 1];
            down += c[i] < c[i - 1];
        }
    }
    if (n > 1 && (size_t)(up > down ? up : down) != n - 1) {
        set_err(err, errlen,
                "svg heatmap: panel %zu: %s centres are not strictly "
                "increasing or decreasing",
                p, name);
        return KO_ERR_INPUT;
    }
    return KO_OK;
}

static int validate_heat(const ko_heat_panel *panels, size_t npanels, char *err,
                         size_t errlen)
{
    size_t p;
    int st;

    for (p = 0; p < npanels; p++) {
        const ko_heat_panel *h = &panels[p];
        if (h->nx == 0 || h->ny == 0)
            continue;
        if (!h->x || !h->y || !h->z) {
            set_err(err, errlen, "svg heatmap: panel %zu: x, y or z is NULL",
                    p);
            return KO_ERR_ARG;
        }
        st = check_centres(h->x, h->nx, p, "x", err, errlen);
        if (st == KO_OK)
            st = check_centres(h->y, h->ny, p, "y", err, errlen);
        if (st != KO_OK)
            return st;
    }
    return KO_OK;
}

/* Shared format of the cell values: decimals to show ~3 digits. */
typedef struct cell_fmt {
    int dec; /* decimals, or -1: "%.2e" */
} cell_fmt;

static void cell_text(const cell_fmt *cf, double v, char *buf, size_t n)
{
    v += 0.0; /* -0 -> +0 */
    if (cf->dec < 0) {
        snprintf(buf, n, "%.2e", v);
        compress_exponent(buf);
    } else {
        snprintf(buf, n, "%.*f", cf->dec, v);
        /* a tiny negative rounds to "-0.00": drop the sign */
        if (buf[0] == '-' && strspn(buf + 1, "0.,") == strlen(buf + 1))
            memmove(buf, buf + 1, strlen(buf));
    }
    fix_decimal_point(buf);
}

/*
 * Three significant digits for the largest magnitude, and enough decimals
 * to tell the extremes apart (a range of 100.0..100.5 needs "100.25").
 */
static cell_fmt cell_format(double zlo, double zhi)
{
    cell_fmt cf;
    double maxabs = fmax(fabs(zlo), fabs(zhi));
    double span = zhi - zlo;
    int d;

    if (maxabs == 0.0) {
        cf.dec = 0;
        return cf;
    }
    if (maxabs >= 1e5 || maxabs < 1e-3) {
        cf.dec = -1;
        return cf;
    }
    d = 2 - (int)floor(log10(maxabs));
    if (span > 0.0)
        d = (int)fmax(d, 1.0 - floor(log10(span)));
    cf.dec = d < 0 ? 0 : d > 6 ? 6 : d;
    return cf;
}

/*
 * Shared definitions of a heat-map figure: the hatch pattern of missing
 * cells and the viridis gradient of the colour bar.
 */
static void heat_defs(FILE *fp)
{
    int k;

    fputs("<defs>\n<pattern id=\"hatch\" width=\"6\" height=\"6\" "
          "patternUnits=\"userSpaceOnUse\"><rect width=\"6\" height=\"6\" "
          "fill=\"#e3e3e3\"/><path d=\"M0 6L6 0M-1 1L1 -1M5 7L7 5\" "
          "stroke=\"#a0a0a0\" stroke-width=\"1\"/></pattern>\n",
          fp);
    fputs("<linearGradient id=\"cbar\" x1=\"0\" y1=\"1\" x2=\"0\" y2=\"0\">\n",
          fp);
    for (k = 0; k < 16; k++)
        fprintf(fp, "<stop offset=\"%d%%\" stop-color=\"#%02x%02x%02x\"/>\n",
                (k * 100 + 7) / 15, VIRIDIS[k][0], VIRIDIS[k][1],
                VIRIDIS[k][2]);
    fputs("</linearGradient>\n</defs>\n", fp);
}

/* Axis over the cell edges e[0..n], no margin. */
static void heat_axis(axis *a, const double *e, size_t n, double len,
                      int horizontal)
{
    axis_fit(a, fmin(e[0], e[n]), fmax(e[0], e[n]), 0.0, len, horizontal);
}

typedef struct heat_scale {
    double zlo, zhi; /* colour range, zlo < zhi after widening */
    int any;         /* some finite z exists */
    cell_fmt cf;
} heat_scale;

static void heat_cells(FILE *fp, const ko_heat_panel *h, const heat_scale *hs,
                       const axis *ax, const axis *ay, const double *ex,
                       const double *ey, double x0, double y0)
{
    size_t i, j;
    double minw = HUGE_VAL, minh = HUGE_VAL;
    double xs[2 * MAX_VALUE_CELLS + 2];
    int rgb[3];
    char buf[48];
    int show;

    fputs("<g class=\"cells\" shape-rendering=\"crispEdges\">\n", fp);
    for (j = 0; j < h->ny; j++) {
        double ya = axis_map(ay, ey[j], y0 + HEAT_H, -HEAT_H);
        double yb = axis_map(ay, ey[j + 1], y0 + HEAT_H, -HEAT_H);
        for (i = 0; i < h->nx; i++) {
            double xa = axis_map(ax, ex[i], x0, HEAT_W);
            double xb = axis_map(ax, ex[i + 1], x0, HEAT_W);
            double z = h->z[j * h->nx + i];
            emit(fp,
                 "<rect class=\"cell\" x=\"%n\" y=\"%n\" width=\"%n\" "
                 "height=\"%n\" fill=\"",
                 fmin(xa, xb), fmin(ya, yb), fabs(xb - xa), fabs(yb - ya));
            if (isfinite(z)) {
                viridis((z - hs->zlo) / (hs->zhi - hs->zlo), rgb);
                fprintf(fp, "#%02x%02x%02x\"/>\n", rgb[0], rgb[1], rgb[2]);
            } else {
                fputs("url(#hatch)\"/>\n", fp);
            }
            minw = fmin(minw, fabs(xb - xa));
        }
        minh = fmin(minh, fabs(yb - ya));
    }
    fputs("</g>\n", fp);

    /* Values: one font size for the panel, fitted to the smallest cell. */
    show = h->nx <= MAX_VALUE_CELLS && h->ny <= MAX_VALUE_CELLS && hs->any;
    if (show) {
        size_t maxch = 1;
        double fs;
        for (j = 0; j < h->ny * h->nx; j++)
            if (isfinite(h->z[j])) {
                cell_text(&hs->cf, h->z[j], buf, sizeof buf);
                maxch = strlen(buf) > maxch ? strlen(buf) : maxch;
            }
        fs = fmin(10.0,
                  fmin(0.45 * minh, (minw - 3.0) / (CHAR_EM * (double)maxch)));
        if (fs < 6.5)
            return; /* too small to read: the colour bar has to do */
        for (i = 0; i <= h->nx; i++)
            xs[i] = axis_map(ax, ex[i], x0, HEAT_W);
        emit(fp,
             "<g class=\"values\" font-size=\"%n\" "
             "text-anchor=\"middle\">\n",
             fs);
        for (j = 0; j < h->ny; j++) {
            double yc = axis_map(ay, 0.5 * ey[j] + 0.5 * ey[j + 1], y0 + HEAT_H,
                                 -HEAT_H);
            for (i = 0; i < h->nx; i++) {
                double z = h->z[j * h->nx + i];
                double lum;
                if (!isfinite(z))
                    continue;
                viridis((z - hs->zlo) / (hs->zhi - hs->zlo), rgb);
                /* Rec. 709 luma of the fill: light text on dark cells */
                lum = 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2];
                cell_text(&hs->cf, z, buf, sizeof buf);
                emit(fp, "<text x=\"%n\" y=\"%n\" fill=\"%s\">%m</text>\n",
                     0.5 * xs[i] + 0.5 * xs[i + 1], yc + 0.35 * fs,
                     lum < 140.0 ? "#ffffff" : "#1a1a1a", buf);
            }
        }
        fputs("</g>\n", fp);
    }
}

/* Per-panel layout computed before drawing. */
typedef struct heat_info {
    axis ax, ay;
    double *ex, *ey; /* nx+1 and ny+1 cell edges (owned) */
    int has_cells;   /* nx, ny > 0 */
    int has_data;    /* some finite z */
    double ylabw;
} heat_info;

static void heat_panel(FILE *fp, const ko_heat_panel *h, const heat_info *hi,
                       const heat_scale *hs, double px, double py, double ml,
                       double mt)
{
    double x0 = ml, y0 = mt;

    emit(fp, "<g class=\"panel\" transform=\"translate(%n %n)\">\n", px, py);
    if (hi->has_cells) {
        heat_cells(fp, h, hs, &hi->ax, &hi->ay, hi->ex, hi->ey, x0, y0);
        draw_axes(fp, &hi->ax, &hi->ay, x0, y0, HEAT_W, HEAT_H);
    } else {
        draw_axes(fp, NULL, NULL, x0, y0, HEAT_W, HEAT_H);
    }
    if (!hi->has_data) {
        if (hi->has_cells) /* a plate so the note reads over the hatch */
            emit(fp,
                 "<rect x=\"%n\" y=\"%n\" width=\"80\" height=\"26\" "
                 "rx=\"3\" fill=\"#ffffff\" fill-opacity=\"0.9\"/>\n",
                 x0 + 0.5 * HEAT_W - 40.0, y0 + 0.5 * HEAT_H - 13.0);
        draw_nodata(fp, x0, y0, HEAT_W, HEAT_H);
    }
    draw_labels(fp, h->title, h->xlabel, h->ylabel, x0, y0, HEAT_W, HEAT_H,
                hi->ylabw, 0);
    fputs("</g>\n", fp);
}

/* Colour bar with ticks at (x, ytop), height len; a swatch if missing. */
static void colour_bar(FILE *fp, const heat_scale *hs, const axis *az, double x,
                       double ytop, double len, double zlabw,
                       const char *zlabel, int any_missing)
{
    char buf[48], attrs[64];
    double k;

    if (hs->any) {
        emit(fp,
             "<g class=\"colorbar\">\n<rect x=\"%n\" y=\"%n\" "
             "width=\"%n\" height=\"%n\" fill=\"url(#cbar)\" "
             "stroke=\"%s\" stroke-width=\"1\" "
             "shape-rendering=\"crispEdges\"/>\n",
             x, ytop, CBAR_W, len, COL_FRAME);
        emit(fp,
             "<path fill=\"none\" stroke=\"%s\" stroke-width=\"1\" "
             "shape-rendering=\"crispEdges\" d=\"",
             COL_FRAME);
        for (k = az->k0; k <= az->k1; k += 1.0)
            emit(fp, "M%n %nh%n", x + CBAR_W,
                 axis_map(az, tick_value(az, k), ytop + len, -len), TICK_LEN);
        fputs("\"/>\n", fp);
        emit(fp, "<g font-size=\"%n\" fill=\"%s\">\n", FS_TICK, COL_TICKLAB);
        for (k = az->k0; k <= az->k1; k += 1.0) {
            axis_label(az, tick_value(az, k), buf, sizeof buf);
            emit(fp, "<text x=\"%n\" y=\"%n\">%m</text>\n",
                 x + CBAR_W + TICK_LEN + 3.0,
                 axis_map(az, tick_value(az, k), ytop + len, -len) +
                     0.35 * FS_TICK,
                 buf);
        }
        fputs("</g>\n", fp);
        snprintf(attrs, sizeof attrs, "fill=\"%s\"", COL_TEXT);
        text_el(fp, x + CBAR_W + TICK_LEN + 3.0 + zlabw + 8.0 + FS_LABEL,
                ytop + 0.5 * len, FS_LABEL, "middle", attrs, zlabel, len, 1);
        fputs("</g>\n", fp);
    }
    if (any_missing) {
        double ys = ytop + len + (hs->any ? 14.0 : 0.0);
        emit(fp,
             "<rect x=\"%n\" y=\"%n\" width=\"%n\" height=\"12\" "
             "fill=\"url(#hatch)\" stroke=\"%s\" stroke-width=\"1\" "
             "shape-rendering=\"crispEdges\"/>\n",
             x, ys, CBAR_W, COL_FRAME);
        snprintf(attrs, sizeof attrs, "fill=\"%s\"", COL_TICKLAB);
        text_el(fp, x + CBAR_W + 6.0, ys + 10.0, FS_TICK, "start", attrs,
                "missing", 0.0, 0);
    }
}

static void heat_info_free(heat_info *info, size_t n)
{
    size_t p;

    if (!info)
        return;
    for (p = 0; p < n; p++) {
        free(info[p].ex);
        free(info[p].ey);
    }
    free(info);
}

int ko_svg_heatmap(const char *path, const char *title,
                   const ko_heat_panel *panels, size_t npanels, int ncols,
                   const char *zlabel, char *err, size_t errlen)
{
    heat_info *info = NULL;
    heat_scale hs;
    axis az;
    ko_afile *af = NULL;
    FILE *fp;
    double ylabw = 0.0, zlabw = 0.0, ml, mt, cw, ch, th, cbw, figw, figh;
    double cbtop, cblen;
    int any_title = 0, any_ylabel = 0, any_missing = 0, cols, rows, st;
    size_t p, k;

    if (!path || !*path || !panels || npanels == 0) {
        set_err(err, errlen, "svg heatmap: %s",
                !path || !*path ? "no file name" : "no panels");
        return KO_ERR_ARG;
    }
    st = validate_heat(panels, npanels, err, errlen);
    if (st != KO_OK)
        return st;
    info = calloc(npanels, sizeof *info);
    if (!info)
        goto nomem;

    /* One colour scale over all panels. */
    hs.zlo = HUGE_VAL;
    hs.zhi = -HUGE_VAL;
    for (p = 0; p < npanels; p++) {
        const ko_heat_panel *h = &panels[p];
        heat_info *hi = &info[p];
        hi->has_cells = h->nx > 0 && h->ny > 0;
        if (!hi->has_cells)
            continue;
        for (k = 0; k < h->nx * h->ny; k++) {
            if (isfinite(h->z[k])) {
                hs.zlo = fmin(hs.zlo, h->z[k]);
                hs.zhi = fmax(hs.zhi, h->z[k]);
                hi->has_data = 1;
            } else {
                any_missing = 1;
            }
        }
        hi->ex = malloc((h->nx + 1) * sizeof *hi->ex);
        hi->ey = malloc((h->ny + 1) * sizeof *hi->ey);
        if (!hi->ex || !hi->ey)
            goto nomem;
        cell_edges(h->x, h->nx, hi->ex);
        cell_edges(h->y, h->ny, hi->ey);
        heat_axis(&hi->ax, hi->ex, h->nx, HEAT_W, 1);
        heat_axis(&hi->ay, hi->ey, h->ny, HEAT_H, 0);
        hi->ylabw = axis_label_width(&hi->ay, FS_TICK);
        ylabw = fmax(ylabw, hi->ylabw);
    }
    for (p = 0; p < npanels; p++) {
        any_title |= has_text(panels[p].title);
        any_ylabel |= has_text(panels[p].ylabel);
    }
    hs.any = hs.zlo <= hs.zhi;
    if (!hs.any) {
        hs.zlo = 0.0;
        hs.zhi = 1.0;
    }
    hs.cf = cell_format(hs.zlo, hs.zhi);
    range_widen(&hs.zlo, &hs.zhi);

    cols = grid_cols(npanels, ncols);
    rows = (int)((npanels + (size_t)cols - 1) / (size_t)cols);
    ml = 12.0 + (any_ylabel ? FS_LABEL + 10.0 : 0.0) + ylabw + TICK_LEN + 3.0;
    mt = any_title ? 34.0 : 14.0;
    cw = ml + HEAT_W + 20.0;
    ch = mt + HEAT_H + MARGIN_B;
    th = has_text(title) ? 40.0 : FIG_PAD;

    /* Colour bar spans the plot areas of the first to the last row. */
    cbtop = th + mt;
    cblen = (rows - 1) * ch + HEAT_H - (any_missing && hs.any ? 26.0 : 0.0);
    az.lo = hs.zlo;
    az.hi = hs.zhi;
    axis_ticks(&az, cblen >= 400.0 ? 8 : 5);
    zlabw = hs.any ? axis_label_width(&az, FS_TICK) : 0.0;
    cbw = 10.0 + CBAR_W + TICK_LEN + 3.0 +
          fmax(zlabw, any_missing ? text_width("missing", FS_TICK) : 0.0) +
          (has_text(zlabel) && hs.any ? 8.0 + FS_LABEL + 4.0 : 0.0) + 12.0;
    figw = 2.0 * FIG_PAD + cols * cw + cbw;
    figh = th + rows * ch + FIG_PAD;

    st = ko_afile_open(path, &af, err, errlen);
    if (st != KO_OK) {
        heat_info_free(info, npanels);
        return st;
    }
    fp = ko_afile_stream(af);
    svg_begin(fp, figw, figh);
    heat_defs(fp);
    svg_title(fp, title, figw);
    for (p = 0; p < npanels; p++) {
        int r = (int)(p / (size_t)cols), c = (int)(p % (size_t)cols);
        heat_panel(fp, &panels[p], &info[p], &hs, FIG_PAD + c * cw, th + r * ch,
                   ml, mt);
    }
    colour_bar(fp, &hs, &az, FIG_PAD + cols * cw + 10.0, cbtop, cblen, zlabw,
               zlabel, any_missing);
    fputs("</svg>\n", fp);
    heat_info_free(info, npanels);
    return ko_afile_commit(af, err, errlen);

nomem:
    heat_info_free(info, npanels);
    set_err(err, errlen, "svg heatmap '%s': out of memory", path);
    return KO_ERR_NOMEM;
}
