/*
 * load_read.c - the `load:` section of a problem file (kneeopt/load.h):
 * the load mode, the measured table of Fq against flexion (a CSV file
 * with a header naming columns and units) and the virtual rig's
 * geometry.  Errors name the file, the line and the key (or the CSV
 * file and its line).
 */
#include "io/loader.h"
#include "io/infile.h"
#include "kneeopt/design.h"
#include "kneeopt/status.h"
#include "solve/frame_columns.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DEG (3.14159265358979323846 / 180.0)

/* Most columns of a load table (the others than flexion and Fq are
 * skipped, so that a trial's CSV with more channels can serve). */
#define MAX_COLS 64

/* One header field "NAME (UNIT)" or "NAME [UNIT]" split in place. */
static int split_field(char *f, char **name, char **unit)
{
    size_t len = strlen(f);
    while (len && (f[len - 1] == ' ' || f[len - 1] == '\t'))
        f[--len] = '\0';
    f += strspn(f, " \t");
    *name = f;
    *unit = NULL;
    char *o = strpbrk(f, "([");
    if (!o)
        return 0;
    char close = *o == '(' ? ')' : ']';
    len = strlen(o);
    if (o[len - 1] != close)
        return -1;
    o[len - 1] = '\0';
    char *e = o;
    while (e > f && (e[-1] == ' ' || e[-1] == '\t'))
        e--;
    *e = '\0';
    *unit = o + 1 + strspn(o + 1, " \t");
    len = strlen(*unit);
    while (len && ((*unit)[len - 1] == ' ' || (*unit)[len - 1] == '\t'))
        (*unit)[--len] = '\0';
    return 0;
}

/* Splits a line at commas in place; returns the number of fields, or -1
 * beyond MAX_COLS. */
static int split_commas(char *s, char **f)
{
    int n = 0;
    for (;;) {
        if (n == MAX_COLS)
            return -1;
        f[n++] = s;
        char *c = strchr(s, ',');
        if (!c)
            return n;
        *c = '\0';
        s = c + 1;
    }
}

/* Reads the CSV file at `path` into the problem's table.  Errors:
 * "PATH:LINE: what (load.table)". */
static int read_table(loader *L, ko_problem *p, const ko_ynode *n,
                      const char *path)
{
    char *text = NULL, why[160];
    size_t tlen = 0;
    int errnum = 0;
    const char *verb = "open";
    int st = ko_infile_read(path, KO_MAX_TABLE_FILE_BYTES, "a table", &text,
                            &tlen, &errnum, &verb, why, sizeof why);
    if (st == KO_ERR_IO && errnum)
        return ko_ld_fail_at(L, n, "load.table", st, "cannot %s '%s': %s", verb,
                             path, strerror(errnum));
    if (st == KO_ERR_IO)
        return ko_ld_fail_at(L, n, "load.table", st, "'%s' %s", path, why);
    if (st != KO_OK)
        return st;

    double *th = NULL, *fq = NULL;
    size_t nrows = 0, cap = 0;
    int ncols = 0, cth = -1, cfq = -1, header_line = 0;
    double th_scale = 1.0, fq_scale = 1.0;
    const char *cl;
    size_t len;
    ko_lines it;
    /* a UTF-8 byte-order mark, as spreadsheets write, is no column name */
    size_t bom = tlen >= 3 && !memcmp(text, "\xEF\xBB\xBF", 3) ? 3 : 0;
    ko_lines_init(&it, text + bom, tlen - bom);
#define FAIL(status, ...)                                                      \
    do {                                                                       \
        int o_ = snprintf(L->err, L->errlen, "%s:%d: ", path, it.lineno);      \
        if (o_ > 0 && (size_t)o_ < L->errlen)                                  \
            o_ += snprintf(L->err + o_, L->errlen - (size_t)o_, __VA_ARGS__);  \
        if (o_ > 0 && (size_t)o_ < L->errlen)                                  \
            snprintf(L->err + o_, L->errlen - (size_t)o_, " (load.table)");    \
        st = status;                                                           \
        goto done;                                                             \
    } while (0)
    while (ko_lines_next(&it, &cl, &len)) {
        char *line = (char *)cl; /* in our own copy of the file */
        if (memchr(line, '\0', len))
            FAIL(KO_ERR_INPUT, "contains a NUL byte; expected text");
        line[len] = '\0';
        char *s = line + strspn(line, " \t");
        if (*s == '#' || *s == '\0')
            continue; /* comments and blank lines */
        char *f[MAX_COLS];
        int nf = split_commas(s, f);
        if (nf < 0)
            FAIL(KO_ERR_INPUT, "more than %d columns", MAX_COLS);
        if (!header_line) {
            /* the header: every column named, the two needed with units */
            header_line = it.lineno;
            ncols = nf;
            for (int c = 0; c < nf; c++) {
                char *name, *unit;
                if (split_field(f[c], &name, &unit) != 0)
                    FAIL(KO_ERR_INPUT,
                         "column %d '%s': expected NAME (UNIT), e.g. "
                         "'theta (deg)'",
                         c + 1, f[c]);
                int is_th = !strcmp(name, "theta") || !strcmp(name, "flexion");
                int is_fq = !strcmp(name, "Fq");
                if (!is_th && !is_fq)
                    continue;
                if ((is_th && cth >= 0) || (is_fq && cfq >= 0))
                    FAIL(KO_ERR_INPUT, "column %d: a second '%s' column",
                         c + 1, name);
                if (!unit || !*unit)
                    FAIL(KO_ERR_INPUT,
                         "column %d '%s' has no unit; expected '%s (%s)'",
                         c + 1, name, name, is_th ? "deg" : "N");
                if (is_th) {
                    cth = c;
                    if (!strcmp(unit, "deg"))
                        th_scale = 1.0;
                    else if (!strcmp(unit, "rad"))
                        th_scale = 1.0 / DEG;
                    else
                        FAIL(KO_ERR_INPUT,
                             "column %d '%s': unknown unit '%s'; expected "
                             "deg or rad",
                             c + 1, name, unit);
                } else {
                    cfq = c;
                    if (!strcmp(unit, "N"))
                        fq_scale = 1.0;
                    else if (!strcmp(unit, "kN"))
                        fq_scale = 1e3;
                    else
                        FAIL(KO_ERR_INPUT,
                             "column %d '%s': unknown unit '%s'; expected N "
                             "or kN",
                             c + 1, name, unit);
                }
            }
            if (cth < 0 || cfq < 0)
                FAIL(KO_ERR_INPUT,
                     "no '%s' column in the header; expected columns "
                     "'theta (deg)' (or 'flexion (deg)') and 'Fq (N)'",
                     cth < 0 ? "theta" : "Fq");
            continue;
        }
        if (nf != ncols)
            FAIL(KO_ERR_INPUT, "%d fields; the header has %d", nf, ncols);
        double v[2];
        const int want[2] = {cth, cfq};
        for (int q = 0; q < 2; q++) {
            char *b = f[want[q]], *end;
            b += strspn(b, " \t");
            v[q] = strtod(b, &end);
            if (end == b || end[strspn(end, " \t")] != '\0')
                FAIL(KO_ERR_INPUT, "column %d: '%s' is not a number",
                     want[q] + 1, b);
            if (!isfinite(v[q]))
                FAIL(KO_ERR_NONFINITE, "column %d: '%s' is not a finite number",
                     want[q] + 1, b);
        }
        v[0] *= th_scale;
        v[1] *= fq_scale;
        if (nrows > 0 && !(v[0] > th[nrows - 1]))
            FAIL(KO_ERR_INPUT,
                 "flexion %g deg does not increase on the row before (%g "
                 "deg); expected strictly increasing flexion",
                 v[0], th[nrows - 1]);
        if (v[1] < 0.0)
            FAIL(KO_ERR_RANGE, "Fq = %g N; expected a force >= 0", v[1]);
        /* the bound of quadriceps.force: beyond it the scaled forces
         * approach overflow (1e308 N gave Fpl = 1.04e308 N) */
        if (v[1] > KO_FQ_MAX)
            FAIL(KO_ERR_RANGE, "Fq = %g N; expected at most %g N", v[1],
                 KO_FQ_MAX);
        if (nrows == cap) {
            size_t nc = cap ? 2 * cap : 256;
            double *a = realloc(th, nc * sizeof *a);
            if (a)
                th = a;
            double *b = a ? realloc(fq, nc * sizeof *b) : NULL;
            if (!a || !b) {
                st = KO_ERR_NOMEM;
                goto done;
            }
            fq = b;
            cap = nc;
        }
        th[nrows] = v[0];
        fq[nrows] = v[1];
        nrows++;
    }
    if (!header_line) {
        snprintf(L->err, L->errlen,
                 "%s: empty; expected a header 'theta (deg),Fq (N)' and at "
                 "least 2 rows (load.table)",
                 path);
        st = KO_ERR_INPUT;
        goto done;
    }
    if (nrows < 2) {
        snprintf(L->err, L->errlen,
                 "%s:%d: %zu data rows after the header; expected at least 2 "
                 "(load.table)",
                 path, header_line, nrows);
        st = KO_ERR_INPUT;
        goto done;
    }
    {
        char msg[200];
        st = ko_fq_table_set(&p->load.table, th, fq, nrows, msg, sizeof msg);
        if (st != KO_OK && st != KO_ERR_NOMEM)
            snprintf(L->err, L->errlen, "%s: %s (load.table)", path, msg);
    }
#undef FAIL
done:
    free(th);
    free(fq);
    free(text);
    return st;
}

/* 1 when n or a node under it was given by --set. */
static int from_set(const ko_ynode *n)
{
    if (n->line == 0)
        return 1;
    for (size_t i = 0; i < n->n; i++)
        if (from_set(n->items[i]))
            return 1;
    return 0;
}

static void use_all(ko_ynode *n)
{
    n->used = 1;
    for (size_t i = 0; i < n->n; i++)
        use_all(n->items[i]);
}

/* A key of `load` that only one mode reads, given under another.  It
 * contradicts the mode when both stand in one file, or when it is asked
 * for on the command line (it would be ignored): refused.  When a later
 * layer chose the mode (--set load.mode=constant on a rig problem, or a
 * file whose base has a rig), the other mode's keys are left unused, as
 * a base file's quadriceps.force is under the rig. */
static int only_under(loader *L, const char *key, const char *mode)
{
    ko_ynode *n = ko_ynode_get(L->root, key);
    if (!n)
        return KO_OK;
    const ko_ynode *mn = ko_ynode_get(L->root, "load.mode");
    if (mn && !from_set(n) &&
        (mn->line == 0 || strcmp(mn->file, n->file) != 0)) {
        use_all(n);
        return KO_OK;
    }
    return ko_ld_fail_at(L, n, key, KO_ERR_INPUT,
                         "read only under load.mode: %s (the mode here is "
                         "%s)",
                         mode, ko_load_mode_token(L->prob->load.mode));
}

int ko_ld_load(loader *L, ko_problem *p)
{
    ko_ynode *ln;
    const char *s;
    int st = ko_ld_mapping_or_absent(L, "load", &ln);
    if (st != KO_OK || !ln)
        return st;
    if ((st = ko_ld_string(L, "load.mode", 0, &s)))
        return st;
    ko_load *ld = &p->load;
    if (!s || !strcmp(s, "constant"))
        ld->mode = KO_LOAD_CONSTANT;
    else if (!strcmp(s, "measured"))
        ld->mode = KO_LOAD_MEASURED;
    else if (!strcmp(s, "rig"))
        ld->mode = KO_LOAD_RIG;
    else
        return ko_ld_fail_at(L, ko_ynode_get(L->root, "load.mode"), "load.mode",
                             KO_ERR_INPUT,
                             "unknown load mode '%s'; expected constant, "
                             "measured or rig",
                             s);
    if (ld->mode != KO_LOAD_CONSTANT && !(p->cls->fq_ref > 0.0))
        return ko_ld_fail_at(L, ko_ynode_get(L->root, "load.mode"), "load.mode",
                             KO_ERR_INPUT,
                             "the %s model's forces are not linear in the "
                             "quadriceps force; load.mode %s needs a model "
                             "that is (hinged, natural)",
                             p->cls->name, s);
    if (ld->mode != KO_LOAD_MEASURED &&
        (st = only_under(L, "load.table", "measured")))
        return st;
    if (ld->mode != KO_LOAD_RIG && (st = only_under(L, "load.rig", "rig")))
        return st;
    if (ld->mode == KO_LOAD_MEASURED) {
        ko_ynode *n = ko_ynode_use(L->root, "load.table");
        if (!n)
            return ko_ld_fail_missing(L, "load.table",
                                      "the name of a CSV file with columns "
                                      "'theta (deg)' and 'Fq (N)'");
        if (n->kind != KO_YNODE_SCALAR || !n->value[0])
            return ko_ld_fail_at(L, n, "load.table", KO_ERR_INPUT,
                                 "expected the name of a CSV file with "
                                 "columns 'theta (deg)' and 'Fq (N)'");
        /* relative to the file that names it (to the working directory
         * from --set), as the model's tables */
        const char *slash = strrchr(n->file, '/');
        int plen;
        if (n->value[0] == '/' || n->line == 0 || !slash)
            plen = snprintf(ld->path, sizeof ld->path, "%s", n->value);
        else
            plen = snprintf(ld->path, sizeof ld->path, "%.*s/%s",
                            (int)(slash - n->file), n->file, n->value);
        if (plen < 0 || (size_t)plen >= sizeof ld->path)
            return ko_ld_fail_at(L, n, "load.table", KO_ERR_INPUT,
                                 "the table's path is %d bytes; at most %d "
                                 "are supported",
                                 plen, KO_PATH_MAX - 1);
        if ((st = read_table(L, p, n, ld->path)))
            return st;
    }
    if (ld->mode == KO_LOAD_RIG) {
        if (ko_frames_column(p->cls, "ma_eff") < 0)
            return ko_ld_fail_at(L, ko_ynode_get(L->root, "load.mode"),
                                 "load.mode", KO_ERR_INPUT,
                                 "the %s model has no ma_eff output to "
                                 "balance the rig with",
                                 p->cls->name);
        ko_ynode *rn;
        if ((st = ko_ld_mapping_or_absent(L, "load.rig", &rn)))
            return st;
        if (!rn)
            return ko_ld_fail_missing(L, "load.rig",
                                      "a mapping {load, thigh, shank}");
        double zero = 0.0;
        if ((st = ko_ld_number(L, "load.rig.load", "N", 0.0, 1, KO_FQ_MAX,
                               NULL, &ld->rig.load)) ||
            (st = ko_ld_number(L, "load.rig.thigh", "cm", 0.0, 1, 1e4, NULL,
                               &ld->rig.thigh)) ||
            (st = ko_ld_number(L, "load.rig.shank", "cm", 0.0, 1, 1e4, NULL,
                               &ld->rig.shank)) ||
            (st = ko_ld_number(L, "load.rig.hip_offset", "cm", -1e4, 0, 1e4,
                               &zero, &ld->rig.hip_offset)))
            return st;
    }
    return KO_OK;
}

int ko_ld_load_check(loader *L, ko_problem *p)
{
    ko_load *ld = &p->load;
    const double a = p->theta[0], b = p->theta[p->nframes - 1];
    if (ld->mode == KO_LOAD_MEASURED) {
        const ko_fq_table *t = &ld->table;
        if (a < t->theta[0] || b > t->theta[t->n - 1])
            return ko_ld_fail_at(L, ko_ynode_get(L->root, "load.table"),
                                 "load.table",
                                 KO_ERR_RANGE,
                                 "%s covers flexion %.12g to %.12g deg; the "
                                 "sweep runs from %.12g to %.12g deg (no "
                                 "extrapolation: narrow flexion.* or extend "
                                 "the table)",
                                 ld->path, t->theta[0], t->theta[t->n - 1], a,
                                 b);
    }
    if (ld->mode == KO_LOAD_RIG && a < 0.0)
        /* sin(theta) < 0: the rig's load would extend the knee, and the
         * quadriceps (Fq >= 0) cannot hold that */
        return ko_ld_fail_at(L, ko_ynode_get(L->root, "flexion.start"),
                             "flexion.start", KO_ERR_RANGE,
                             "%g deg: under load.mode rig the flexion must "
                             "be >= 0 (in hyperextension the rig's load "
                             "extends the knee, which no quadriceps force "
                             "balances)",
                             a);
    if (ld->mode == KO_LOAD_RIG)
        for (size_t k = 0; k < p->nframes; k++) {
            double m;
            if (ko_rig_moment(&ld->rig, p->theta[k], &m) != KO_OK)
                return ko_ld_fail_at(
                    L, ko_ynode_get(L->root, "load.rig"), "load.rig",
                    KO_ERR_RANGE,
                    "at flexion %g deg the hip cannot reach its guide: "
                    "hip to ankle %g cm is no more than |hip_offset| = %g cm",
                    p->theta[k],
                    sqrt(ld->rig.thigh * ld->rig.thigh +
                         ld->rig.shank * ld->rig.shank +
                         2.0 * ld->rig.thigh * ld->rig.shank *
                             cos(p->theta[k] * DEG)),
                    fabs(ld->rig.hip_offset));
        }
    if (ld->mode == KO_LOAD_CONSTANT)
        return KO_OK;
    /* the quadriceps force is not the load: it may not be varied */
    for (int i = 0; i < p->study.naxes; i++)
        if (!strcmp(p->study.axes[i].key, "quadriceps.force"))
            return ko_ld_fail_at(L, ko_ynode_get(L->root, "study.vary"),
                                 "study.vary", KO_ERR_INPUT,
                                 "quadriceps.force is not the load under "
                                 "load.mode %s (each frame's Fq comes from "
                                 "load.*); it cannot be varied",
                                 ko_load_mode_token(ld->mode));
    const ko_design_def *d = p->design;
    for (int i = 0; d && i < d->nvars; i++)
        if (!strcmp(d->vars[i].key, "quadriceps.force"))
            return ko_ld_fail_at(L, ko_ynode_get(L->root, "design.variables"),
                                 "design.variables", KO_ERR_INPUT,
                                 "quadriceps.force is not the load under "
                                 "load.mode %s (each frame's Fq comes from "
                                 "load.*); it cannot be a design variable",
                                 ko_load_mode_token(ld->mode));
    for (int i = 0; d && i < d->nobj; i++)
        if (d->obj[i].per_fq)
            return ko_ld_fail_at(L, ko_ynode_get(L->root, "design.objectives"),
                                 "design.objectives", KO_ERR_INPUT,
                                 "%s: per_fq divides by one quadriceps force, "
                                 "which load.mode %s does not have; use the "
                                 "quantity Fr_over_Fq, or Fq itself",
                                 d->obj[i].name, ko_load_mode_token(ld->mode));
    return KO_OK;
}
