/* trial_read.c - knee-simulator trial files: MATLAB .mat (libmatio) and
 * CSV with units in the header.  See io/trial_read.h. */
#include "io/trial_read.h"
#include "io/infile.h"
#include "kneeopt/status.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <matio.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Channels with the time last: KO_NCH + 1 series. */
#define NSER (KO_NCH + 1)

static const char *series_dim(int c)
{
    return c == KO_NCH ? "time" : ko_channel_dimension(c);
}

static const char *series_what(int c)
{
    return c == KO_NCH ? "time" : ko_channel_name(c);
}

/* Checks the samples read: finite, time increasing at the sampling rate.
 * where(c, i) is how the message names sample i of series c. */
static int check_time(const char *path, const double *t, size_t n, double fs,
                      const char *where, const int *lines, char *err,
                      size_t errlen)
{
    const double dt = 1.0 / fs;
    for (size_t i = 1; i < n; i++) {
        double d = t[i] - t[i - 1];
        char at[64];
        if (lines)
            snprintf(at, sizeof at, ":%d", lines[i]);
        else
            snprintf(at, sizeof at, ": variable %s, sample %zu", where, i + 1);
        if (!(d > 0.0)) {
            snprintf(err, errlen,
                     "%s%s: time %.17g s does not increase (the sample "
                     "before is at %.17g s)",
                     path, at, t[i], t[i - 1]);
            return KO_ERR_INPUT;
        }
        /* one part in a thousand of the step: a clock's rounding, not a
         * different rate */
        if (fabs(d - dt) > 1e-3 * dt) {
            snprintf(err, errlen,
                     "%s%s: time step %.6g s; expected 1/simulate.sampling_"
                     "rate = %.6g s (samples at a fixed rate)",
                     path, at, d, dt);
            return KO_ERR_INPUT;
        }
    }
    return KO_OK;
}

/* The range a sample of channel c must lie in, in kneeopt's units, or 0
 * when the channel has none (the time: check_time).  Why: a finite but
 * absurd sample (a sensor spike of 1e308 N, a flexion of 1e5 deg) went
 * through the filter into the comparison unflagged: an RMSE of inf in
 * rmse.csv, left out of the mean without a word, or a trial cut after
 * one frame at a flexion of -7e291 deg, all with exit 0.  The limits are
 * far beyond any knee simulator's readings and keep every square of the
 * RMSE finite: the flexion range a problem file may sweep, a patellar
 * angle of a turn either way, forces up to quadriceps.force's limit,
 * moment arms up to 10 m. */
static int channel_range(int c, double *lo, double *hi, const char **what)
{
    switch (c) {
    case KO_CH_THETA:
        *lo = -90.0, *hi = 180.0;
        *what = "the flexion range a problem may sweep";
        return 1;
    case KO_CH_ALPHA:
        *lo = -360.0, *hi = 360.0, *what = "a turn either way";
        return 1;
    case KO_CH_FQ:
    case KO_CH_FR:
        *lo = -1e12, *hi = 1e12;
        *what = "forces up to quadriceps.force's limit";
        return 1;
    case KO_CH_MAPL:
        *lo = -1e3, *hi = 1e3, *what = "moment arms up to 10 m";
        return 1;
    default:
        return 0;
    }
}

/* Is sample x of series c (converted) in its channel's range? */
static int in_range(int c, double x)
{
    double lo, hi;
    const char *what;
    return !channel_range(c, &lo, &hi, &what) || (x >= lo && x <= hi);
}

/* KO_ERR_INPUT, with "AT: NAME X UNIT is outside LO to HI UNIT (WHY)" in
 * err, for a sample x of series c that is not in_range; AT names the file
 * and the line or variable (formatted only then: the check runs on every
 * sample). */
static int range_error(int c, double x, const char *at, char *err,
                       size_t errlen)
{
    double lo = 0.0, hi = 0.0;
    const char *what = "";
    channel_range(c, &lo, &hi, &what);
    snprintf(err, errlen, "%s: %s %g %s is outside %g to %g %s (%s)", at,
             ko_channel_name(c), x, ko_channel_unit(c), lo, hi,
             ko_channel_unit(c), what);
    return KO_ERR_INPUT;
}

static int alloc_raw(ko_trial_raw *raw, size_t n, int with_time)
{
    raw->n = n;
    for (int c = 0; c < KO_NCH; c++)
        if (!(raw->ch[c] = malloc((n ? n : 1) * sizeof *raw->ch[c])))
            return KO_ERR_NOMEM;
    if (with_time && !(raw->time = malloc((n ? n : 1) * sizeof *raw->time)))
        return KO_ERR_NOMEM;
    return KO_OK;
}

static double *series_ptr(ko_trial_raw *raw, int c)
{
    return c == KO_NCH ? raw->time : raw->ch[c];
}

/* ------------------------------------------------------------------ CSV */

/* Splits "NAME (UNIT)" / "NAME [UNIT]" (spaces around allowed) into name
 * and unit; returns 0 if the field has no unit in brackets. */
static int header_field(const char *f, size_t n, char *name, size_t nl,
                        char *unit, size_t ul)
{
    while (n && isspace((unsigned char)*f))
        f++, n--;
    while (n && isspace((unsigned char)f[n - 1]))
        n--;
    if (n >= 2 && f[0] == '"' && f[n - 1] == '"')
        f++, n -= 2;
    if (n < 3 || (f[n - 1] != ')' && f[n - 1] != ']'))
        return 0;
    char open = f[n - 1] == ')' ? '(' : '[';
    size_t o = n - 1;
    while (o > 0 && f[o - 1] != open)
        o--;
    if (o == 0)
        return 0;
    size_t ne = o - 1;
    while (ne && isspace((unsigned char)f[ne - 1]))
        ne--;
    size_t us = o, ue = n - 1;
    while (us < ue && isspace((unsigned char)f[us]))
        us++;
    while (ue > us && isspace((unsigned char)f[ue - 1]))
        ue--;
    if (ne == 0 || ne >= nl || ue - us >= ul)
        return 0;
    memcpy(name, f, ne);
    name[ne] = '\0';
    memcpy(unit, f + us, ue - us);
    unit[ue - us] = '\0';
    return 1;
}

int ko_trial_parse_csv(const char *path, const char *text, size_t len,
                       const ko_sim_opts *opts, int time_required,
                       ko_trial_raw *raw, char *err, size_t errlen)
{
    ko_lines it;
    const char *line;
    size_t ll;
    int col[NSER], ncols = 0, st = KO_OK, *lines = NULL;
    double fac[NSER];
    size_t cap = 0, n = 0;

    memset(raw, 0, sizeof *raw);
    if (memchr(text, '\0', len)) {
        snprintf(err, errlen, "%s: contains a NUL byte; expected a CSV text",
                 path);
        return KO_ERR_PARSE;
    }
    /* a UTF-8 byte-order mark before the header (spreadsheets write one) */
    if (len >= 3 && !memcmp(text, "\xEF\xBB\xBF", 3)) {
        text += 3;
        len -= 3;
    }
    ko_lines_init(&it, text, len);
    /* the header: the first line that is neither blank nor a comment */
    int have_header = 0, hline = 0;
    while (ko_lines_next(&it, &line, &ll)) {
        size_t s = 0;
        while (s < ll && isspace((unsigned char)line[s]))
            s++;
        if (s == ll || line[s] == '#')
            continue;
        have_header = 1;
        hline = it.lineno;
        break;
    }
    if (!have_header) {
        snprintf(err, errlen,
                 "%s: empty; expected a header line naming each column and "
                 "its unit, e.g. \"theta_vec (deg)\", then one row per sample",
                 path);
        return KO_ERR_INPUT;
    }
    for (int c = 0; c < NSER; c++)
        col[c] = -1;
    {
        size_t a = 0;
        int k = 0;
        while (a <= ll) {
            size_t b = a;
            while (b < ll && line[b] != ',')
                b++;
            char name[KO_SIM_NAME_MAX], unit[32];
            if (!header_field(line + a, b - a, name, sizeof name, unit,
                              sizeof unit)) {
                snprintf(err, errlen,
                         "%s:%d: column %d header '%.*s': expected "
                         "\"NAME (UNIT)\", e.g. \"theta_vec (deg)\"",
                         path, hline, k + 1, (int)(b - a > 64 ? 64 : b - a),
                         line + a);
                return KO_ERR_INPUT;
            }
            for (int c = 0; c < NSER; c++) {
                if (!opts->var[c][0] || strcmp(name, opts->var[c]))
                    continue;
                if (col[c] >= 0) {
                    snprintf(err, errlen,
                             "%s:%d: column '%s' appears twice (columns %d "
                             "and %d)",
                             path, hline, name, col[c] + 1, k + 1);
                    return KO_ERR_INPUT;
                }
                if (!ko_unit_parse(unit, series_dim(c), &fac[c])) {
                    snprintf(err, errlen,
                             "%s:%d: column '%s': unknown unit '%s' for %s "
                             "(%s); expected %s",
                             path, hline, name, unit, series_what(c),
                             series_dim(c),
                             c == KO_NCH ? "s or ms"
                             : !strcmp(series_dim(c), "angle")
                                 ? "deg or rad"
                             : !strcmp(series_dim(c), "force")
                                 ? "N, kN, mN or lbf"
                                 : "mm, cm, m or in");
                    return KO_ERR_INPUT;
                }
                col[c] = k;
            }
            k++;
            a = b + 1;
        }
        ncols = k;
    }
    for (int c = 0; c < NSER; c++)
        if (col[c] < 0 && (c < KO_NCH || time_required)) {
            snprintf(err, errlen,
                     "%s:%d: no column '%s' (%s); the header must name it "
                     "with its unit, e.g. \"%s (%s)\" (names: "
                     "simulate.variables.%s)",
                     path, hline, opts->var[c], series_what(c), opts->var[c],
                     c == KO_NCH ? "s" : ko_channel_unit(c), series_what(c));
            return KO_ERR_INPUT;
        }
    int with_time = col[KO_NCH] >= 0;
    double *v = malloc((size_t)ncols * sizeof *v);
    if (!v)
        return KO_ERR_NOMEM;
    while (ko_lines_next(&it, &line, &ll)) {
        size_t s = 0;
        while (s < ll && isspace((unsigned char)line[s]))
            s++;
        if (s == ll || line[s] == '#')
            continue;
        if (n == cap) {
            size_t nc = cap ? 2 * cap : 1024;
            for (int c = 0; c < NSER; c++) {
                if (c == KO_NCH && !with_time)
                    continue;
                double **pp = c == KO_NCH ? &raw->time : &raw->ch[c];
                double *q = realloc(*pp, nc * sizeof *q);
                if (!q) {
                    st = KO_ERR_NOMEM;
                    goto done;
                }
                *pp = q;
            }
            int *q = realloc(lines, nc * sizeof *q);
            if (!q) {
                st = KO_ERR_NOMEM;
                goto done;
            }
            lines = q;
            cap = nc;
        }
        /* the fields of this line; a copy so strtod stops at its end */
        size_t a = 0;
        int k = 0;
        while (a <= ll) {
            size_t b = a;
            while (b < ll && line[b] != ',')
                b++;
            if (k >= ncols) {
                k++;
                break;
            }
            char buf[64];
            size_t fl = b - a;
            while (fl && isspace((unsigned char)line[a]))
                a++, fl--;
            while (fl && isspace((unsigned char)line[a + fl - 1]))
                fl--;
            char *end = NULL;
            double x = (double)NAN;
            if (fl > 0 && fl < sizeof buf) {
                memcpy(buf, line + a, fl);
                buf[fl] = '\0';
                errno = 0;
                x = strtod(buf, &end);
                if (*end != '\0' || end == buf)
                    end = NULL;
            }
            if (!end || !isfinite(x)) {
                int used = 0;
                for (int c = 0; c < NSER; c++)
                    used |= col[c] == k;
                if (used || !end) {
                    snprintf(err, errlen,
                             "%s:%d: column %d: '%.*s' is not a finite "
                             "number",
                             path, it.lineno, k + 1, (int)(fl > 40 ? 40 : fl),
                             line + a);
                    st = KO_ERR_INPUT;
                    goto done;
                }
            }
            v[k++] = x;
            a = b + 1;
        }
        if (k != ncols) {
            snprintf(err, errlen,
                     "%s:%d: %d fields; expected %d, one per header column",
                     path, it.lineno, k, ncols);
            st = KO_ERR_INPUT;
            goto done;
        }
        for (int c = 0; c < NSER; c++) {
            if (col[c] < 0)
                continue;
            double x = fac[c] * v[col[c]];
            if (!isfinite(x)) {
                snprintf(err, errlen,
                         "%s:%d: column %d: %g overflows when converted to "
                         "%s",
                         path, it.lineno, col[c] + 1, v[col[c]],
                         c == KO_NCH ? "s" : ko_channel_unit(c));
                st = KO_ERR_INPUT;
                goto done;
            }
            if (!in_range(c, x)) {
                char at[1100];
                snprintf(at, sizeof at, "%s:%d: column %d", path, it.lineno,
                         col[c] + 1);
                st = range_error(c, x, at, err, errlen);
                goto done;
            }
            (c == KO_NCH ? raw->time : raw->ch[c])[n] = x;
        }
        lines[n] = it.lineno;
        n++;
    }
    raw->n = n;
    if (n == 0) {
        snprintf(err, errlen, "%s: no samples after the header (line %d)",
                 path, hline);
        st = KO_ERR_INPUT;
        goto done;
    }
    if (with_time)
        st = check_time(path, raw->time, n, opts->fs, NULL, lines, err,
                        errlen);
done:
    free(v);
    free(lines);
    if (st != KO_OK)
        ko_trial_raw_free(raw);
    return st;
}

/* ------------------------------------------------------------------ MAT */

/* matio reports through a log function; kneeopt's messages come from the
 * return values instead, so its own are not printed. */
static void quiet_log(int level, char *message)
{
    (void)level;
    (void)message;
}

/* A level-5 .mat file is a 128-byte header and then data elements, each
 * an 8-byte tag (type, byte count) and its bytes: miMATRIX (14), padded
 * to 8 bytes, or miCOMPRESSED (15).  libmatio 1.5.23 reads a variable cut
 * short by the end of the file without an error, leaving the rest of its
 * buffer uninitialised, so the tags are walked here: 0 if one runs past
 * the end of the file (*at its offset), else 1.  The walk stops at the
 * first tag of another type, whatever follows (it only finds truncation). */
static int mat5_complete(const char *text, size_t len, size_t *at)
{
    if (len < 128)
        return 0;
    int swap = text[126] == 'M' && text[127] == 'I';
    size_t off = 128;
    while (len - off >= 8) {
        const unsigned char *u = (const unsigned char *)text + off;
        unsigned long type, nbytes;
        if (swap) {
            type = (unsigned long)u[0] << 24 | (unsigned long)u[1] << 16 |
                   (unsigned long)u[2] << 8 | u[3];
            nbytes = (unsigned long)u[4] << 24 | (unsigned long)u[5] << 16 |
                     (unsigned long)u[6] << 8 | u[7];
        } else {
            type = (unsigned long)u[3] << 24 | (unsigned long)u[2] << 16 |
                   (unsigned long)u[1] << 8 | u[0];
            nbytes = (unsigned long)u[7] << 24 | (unsigned long)u[6] << 16 |
                     (unsigned long)u[5] << 8 | u[4];
        }
        if (type != 14 && type != 15)
            return 1;
        if (nbytes > len - off - 8) {
            *at = off;
            return 0;
        }
        off += 8 + (size_t)nbytes;
        if (type == 14 && off % 8)
            off += 8 - off % 8;
        if (off >= len)
            return 1;
    }
    return 1;
}

static int read_mat(const char *path, const char *text, size_t tlen,
                    const ko_sim_opts *opts, int time_required,
                    ko_trial_raw *raw, char *err, size_t errlen)
{
    Mat_LogInitFunc("kneeopt", quiet_log);
    mat_t *mat = Mat_Open(path, MAT_ACC_RDONLY);
    int st = KO_OK;
    if (!mat) {
        snprintf(err, errlen,
                 "%s: not a MATLAB .mat file (libmatio cannot open it)", path);
        return KO_ERR_PARSE;
    }
    size_t cut = 0;
    if (Mat_GetVersion(mat) == MAT_FT_MAT5 && !mat5_complete(text, tlen, &cut)) {
        snprintf(err, errlen,
                 "%s: truncated: the variable at byte %zu runs past the end "
                 "of the file (%zu bytes); copy the file again",
                 path, cut, tlen);
        Mat_Close(mat);
        return KO_ERR_PARSE;
    }
    size_t n = 0;
    int with_time = 0;
    for (int c = 0; c < NSER && st == KO_OK; c++) {
        const char *name = opts->var[c];
        if (c == KO_NCH && !name[0])
            break;
        matvar_t *v = Mat_VarRead(mat, name);
        if (!v) {
            if (c == KO_NCH && !time_required)
                break;
            snprintf(err, errlen,
                     "%s: no variable '%s' (%s); set its name with "
                     "simulate.variables.%s",
                     path, name, series_what(c), series_what(c));
            st = KO_ERR_INPUT;
            break;
        }
        size_t len = 0;
        int vec = v->rank == 2 && (v->dims[0] == 1 || v->dims[1] == 1);
        if (vec)
            len = v->dims[0] * v->dims[1];
        if (!vec || v->isComplex || v->data_type == MAT_T_UNKNOWN ||
            (v->class_type != MAT_C_DOUBLE && v->class_type != MAT_C_SINGLE) ||
            !v->data) {
            snprintf(err, errlen,
                     "%s: variable '%s': expected a real double or single "
                     "vector (%s)",
                     path, name, series_what(c));
            st = KO_ERR_INPUT;
        } else if (len == 0) {
            snprintf(err, errlen, "%s: variable '%s': empty", path, name);
            st = KO_ERR_INPUT;
        } else if (c > 0 && len != n) {
            snprintf(err, errlen,
                     "%s: variable '%s': %zu samples; expected %zu as '%s'",
                     path, name, len, n, opts->var[0]);
            st = KO_ERR_INPUT;
        } else {
            double fac = 1.0;
            if (c == 0) {
                n = len;
                if ((st = alloc_raw(raw, n, 1)) != KO_OK) {
                    Mat_VarFree(v);
                    break;
                }
            }
            if (!ko_unit_parse(opts->unit[c], series_dim(c), &fac)) {
                /* the loader checks simulate.units; kept for safety */
                snprintf(err, errlen, "%s: variable '%s': unknown unit '%s'",
                         path, name, opts->unit[c]);
                st = KO_ERR_INPUT;
            }
            double *dst = series_ptr(raw, c);
            for (size_t i = 0; st == KO_OK && i < n; i++) {
                double x = v->class_type == MAT_C_DOUBLE
                               ? ((const double *)v->data)[i]
                               : (double)((const float *)v->data)[i];
                if (!isfinite(x) || !isfinite(fac * x)) {
                    snprintf(err, errlen,
                             "%s: variable '%s', sample %zu: %g is not "
                             "finite%s",
                             path, name, i + 1, x,
                             isfinite(x) ? " once converted" : "");
                    st = KO_ERR_INPUT;
                } else if (c < KO_NCH && !in_range(c, fac * x)) {
                    char at[1100];
                    snprintf(at, sizeof at, "%s: variable '%s', sample %zu",
                             path, name, i + 1);
                    st = range_error(c, fac * x, at, err, errlen);
                }
                dst[i] = fac * x;
            }
            if (c == KO_NCH)
                with_time = 1;
        }
        Mat_VarFree(v);
    }
    Mat_Close(mat);
    if (st == KO_OK && !with_time) {
        free(raw->time);
        raw->time = NULL;
    }
    if (st == KO_OK && with_time)
        st = check_time(path, raw->time, n, opts->fs, opts->var[KO_NCH], NULL,
                        err, errlen);
    if (st != KO_OK)
        ko_trial_raw_free(raw);
    return st;
}

static int has_ext(const char *path, const char *ext)
{
    size_t pl = strlen(path), el = strlen(ext);
    if (pl <= el)
        return 0;
    for (size_t i = 0; i < el; i++)
        if (tolower((unsigned char)path[pl - el + i]) != ext[i])
            return 0;
    return 1;
}

int ko_trial_read(const char *path, const ko_sim_opts *opts,
                  int time_required, ko_trial_raw *raw, char *err,
                  size_t errlen)
{
    char why[256] = "", *text = NULL;
    size_t len = 0;
    int errnum = 0;
    const char *verb = "open";

    memset(raw, 0, sizeof *raw);
    int mat = has_ext(path, ".mat"), csv = has_ext(path, ".csv");
    if (!mat && !csv) {
        snprintf(err, errlen,
                 "%s: unknown trial format; expected a file name ending in "
                 ".mat (MATLAB) or .csv",
                 path);
        return KO_ERR_INPUT;
    }
    /* the same refusals as every input (devices, FIFOs, size cap) before
     * the file is handed to libmatio */
    int st = ko_infile_read(path, KO_MAX_TRIAL_FILE_BYTES, "a trial file",
                            &text, &len, &errnum, &verb, why, sizeof why);
    if (st == KO_ERR_IO && errnum) {
        snprintf(err, errlen, "cannot %s trial file '%s': %s", verb, path,
                 strerror(errnum));
        return st;
    }
    if (st == KO_ERR_IO) {
        snprintf(err, errlen, "%s %s", path, why);
        return st;
    }
    if (st != KO_OK)
        return st;
    if (csv) {
        st = ko_trial_parse_csv(path, text, len, opts, time_required, raw, err,
                                errlen);
    } else if (len == 0) {
        snprintf(err, errlen, "%s: empty; not a MATLAB .mat file", path);
        st = KO_ERR_PARSE;
    } else {
        st = read_mat(path, text, len, opts, time_required, raw, err, errlen);
    }
    free(text);
    return st;
}
