/*
 * problem.c - reading problem files into ko_problem.
 *
 * The YAML tree (io/ydoc) keeps file and line for every node; this layer
 * walks the generic keys and the model's parameter table, checks each value
 * and marks what it consumed, so that anything left over is reported as an
 * unknown key.  Every message has the form "FILE:LINE: KEY: what is wrong;
 * expected ...".
 */
#include "kneeopt/problem.h"
#include "kneeopt/design.h"
#include "kneeopt/status.h"
#include "io/ydoc.h"
#include "io/loader.h"
#include "io/infile.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Most frames in one sweep: 0..90 deg in 1e-4 deg steps. */
#define KO_MAX_FRAMES 1000000
/* Most values along one study axis. */
#define KO_MAX_AXIS 10000
/* Largest residual solver.tolerance / weight lets an equation keep at
 * convergence, in the equation's units (N, cm, or none): the models'
 * defaults keep 1e-9 (hinged) to 1e-6 (natural). */
#define KO_MAX_ACCEPTED 1e-4
/* Largest solver.weights value.  Why: Newton's merit sums the squares of
 * the n <= KO_MAX_X = 16 weighted residuals, and its Levenberg-Marquardt
 * fallback sums products of the weighted Jacobian's entries, so a frame
 * fails as nonfinite, whatever the design, once some |w_i F_i| passes
 * sqrt(DBL_MAX / 16) = 3.3e153.  The residuals' scale is the model's
 * force scale: a model with forces (hinged, natural: fq_ref > 0) solves
 * every frame at its reference load (1000 N hinged, 250 N natural;
 * ko_sweep_run), whatever the frame's own load is (quadriceps.force, a
 * load table, simulate's measured Fq of up to 1e12 N times a
 * calibration of up to 1e12), and scales the forces to that load only
 * afterwards; its equations are forces of that order, moments of them
 * about lever arms of centimetres (up to 1e5 N cm for arms of 100 cm)
 * and lengths.  A weight of 1e100 keeps such a residual below 1e105,
 * and overflows only for residuals above 3e53, some 1e48 times that
 * scale, which leaves room for the far iterates of a poor start.
 * Measured on hinged_thesis.yaml (one weight set, Fr or alpha): 1e101
 * to 1e150 stall its frames, from 1e153 (Fr) or 1e155 (alpha) on
 * (1e308 was accepted before) all 451 are nonfinite; simulate of hinged_simulator.yaml
 * with calibration 1e12 and Fr's weight 1e100 has no nonfinite frame
 * either.  The bound only keeps the arithmetic
 * finite: weights far below it are useless too, since tolerance /
 * weight below the rounding of the equation's values cannot be reached
 * (alpha's equation, a ligament length of 6.9 cm: 1e6 converges all
 * 451 frames, 1e7 to 1e10 stall 3 or 4, 1e20 all of them).  The models'
 * own weights are at most 5000. */
#define KO_MAX_WEIGHT 1e100

/* Error at a node: "FILE:LINE: KEY: message". */
int ko_ld_fail_at(loader *L, const ko_ynode *n, const char *key, int status,
                  const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (n && n->line > 0)
        snprintf(L->err, L->errlen, "%s:%d: %s: %s", n->file, n->line, key,
                 msg);
    else if (n)
        snprintf(L->err, L->errlen, "%s %s: %s", n->file, key, msg);
    else
        snprintf(L->err, L->errlen, "%s: %s: %s", L->file, key, msg);
    return status;
}

/* The line where the key of a path is written ("ligament:"), which for a
 * mapping is more telling than its value's line (its first child). */
static int ko_ld_key_line_of(loader *L, const char *path, const ko_ynode *n)
{
    char gp[KO_KEY_MAX * 2];
    snprintf(gp, sizeof gp, "%s", path);
    char *dot = strrchr(gp, '.');
    const char *key = path;
    const ko_ynode *g = L->root;
    if (dot) {
        *dot = '\0';
        key = path + (dot - gp) + 1;
        g = ko_ynode_get(L->root, gp);
    }
    if (g && g->kind == KO_YNODE_MAP)
        for (size_t i = 0; i < g->n; i++)
            if (strcmp(g->keys[i], key) == 0 && g->key_lines[i] > 0)
                return g->key_lines[i];
    return n->line;
}

/* A required key that is missing may be there misspelt: below the deepest
 * node of `key` that exists, an unread key that is no known key itself
 * and is close to the missing step.  Reports it as unknown, with the key
 * it stands for, and returns 1; else 0. */
static int misspelt(loader *L, const char *key)
{
    const ko_model_class *cls = L->prob ? L->prob->cls : NULL;
    char pre[KO_KEY_MAX * 2];
    const ko_ynode *a = L->root;
    size_t alen = 0, klen = strlen(key);
    if (klen >= sizeof pre)
        return 0;
    /* the deepest existing prefix, ending before a '.' */
    for (size_t q = 0; q <= klen; q++) {
        if (key[q] != '.' && key[q] != '\0')
            continue;
        memcpy(pre, key, q);
        pre[q] = '\0';
        const ko_ynode *n = ko_ynode_get(L->root, pre);
        if (!n)
            break;
        a = n;
        alen = q;
    }
    if (a->kind != KO_YNODE_MAP)
        return 0;
    const char *step = key + (alen ? alen + 1 : 0);
    size_t sl = strcspn(step, ".["), best = (size_t)-1, bi = 0;
    for (size_t i = 0; i < a->n; i++) {
        if (a->items[i]->used)
            continue;
        char full[KO_KEY_MAX * 2];
        snprintf(full, sizeof full, "%.*s%s%s", (int)alen, key, alen ? "." : "",
                 a->keys[i]);
        if (ko_ld_key_known(L->prob, cls, full))
            continue; /* a key of its own, not read yet */
        /* is the missing step the nearest known key to this one? */
        char near[2 * KO_KEY_MAX + 16], want[KO_KEY_MAX * 2 + 4];
        snprintf(want, sizeof want, "`%.*s`", (int)(step - key + sl), key);
        if (!ko_ld_key_nearest(L->prob, cls, full, near, sizeof near) ||
            !strstr(near, want))
            continue;
        /* several may stand for it: the closest in length */
        size_t d = strlen(a->keys[i]) > sl ? strlen(a->keys[i]) - sl
                                           : sl - strlen(a->keys[i]);
        if (d < best) {
            best = d;
            bi = i;
        }
    }
    if (best == (size_t)-1)
        return 0;
    char full[KO_KEY_MAX * 2];
    snprintf(full, sizeof full, "%.*s%s%s", (int)alen, key, alen ? "." : "",
             a->keys[bi]);
    const ko_ynode *n = a->items[bi];
    int line = a->key_lines[bi] > 0 ? a->key_lines[bi] : n->line;
    char at[KO_PATH_MAX + 16];
    if (line > 0)
        snprintf(at, sizeof at, "%s:%d", n->file, line);
    else
        snprintf(at, sizeof at, "%s", n->file);
    snprintf(L->err, L->errlen,
             "%s: %s: unknown key%s%s%s; did you mean `%.*s`?", at, full,
             cls ? " for a " : "", cls ? cls->name : "", cls ? " problem" : "",
             (int)(step - key + sl), key);
    return 1;
}

/* Error for a missing key: points at the nearest existing parent, unless
 * the key is there misspelt. */
int ko_ld_fail_missing(loader *L, const char *key, const char *what)
{
    if (misspelt(L, key))
        return KO_ERR_INPUT;
    char parent[KO_KEY_MAX * 2];
    snprintf(parent, sizeof parent, "%s", key);
    const ko_ynode *n = NULL;
    for (char *dot = strrchr(parent, '.'); dot; dot = strrchr(parent, '.')) {
        *dot = '\0';
        n = ko_ynode_get(L->root, parent);
        if (n)
            break;
    }
    if (n && n->line > 0)
        snprintf(L->err, L->errlen,
                 "%s:%d: %s: missing key (in '%s' here); expected %s", n->file,
                 ko_ld_key_line_of(L, parent, n), key, parent, what);
    else
        snprintf(L->err, L->errlen, "%s: %s: missing key; expected %s", L->file,
                 key, what);
    return KO_ERR_INPUT;
}

const char *ko_ld_kind_name(const ko_ynode *n)
{
    return n->kind == KO_YNODE_MAP   ? "a mapping"
           : n->kind == KO_YNODE_SEQ ? "a list"
                                     : "a scalar";
}

/* A number at node n (already found); range [lo, hi], lo exclusive if
 * lo_excl. */
int ko_ld_number_at(loader *L, const ko_ynode *n, const char *key,
                    const char *unit, double lo, int lo_excl, double hi,
                    double *out)
{
    double v;
    int st = ko_ynode_number(n, &v);
    if (st == KO_ERR_NONFINITE)
        return ko_ld_fail_at(
            L, n, key, st, "'%s' is not a finite number; expected a number%s%s",
            n->value, *unit ? " in " : "", unit);
    if (st != KO_OK)
        return ko_ld_fail_at(
            L, n, key, KO_ERR_INPUT, "found %s%s%s%s; expected a number%s%s",
            n->kind == KO_YNODE_SCALAR ? "'" : ko_ld_kind_name(n),
            n->kind == KO_YNODE_SCALAR ? n->value : "",
            n->kind == KO_YNODE_SCALAR ? "'" : "",
            n->kind == KO_YNODE_SCALAR && n->quoted ? " (quoted)" : "",
            *unit ? " in " : "", unit);
    if (v < lo || (lo_excl && v <= lo) || v > hi) {
        char want[128];
        if (hi < HUGE_VAL && lo > -HUGE_VAL)
            snprintf(want, sizeof want, "a value from %g to %g", lo, hi);
        else if (lo > -HUGE_VAL)
            snprintf(want, sizeof want, "a value %s %g",
                     lo_excl ? ">" : ">=", lo);
        else
            snprintf(want, sizeof want, "a value <= %g", hi);
        return ko_ld_fail_at(L, n, key, KO_ERR_RANGE,
                             "%g is out of range; expected "
                             "%s%s%s",
                             v, want, *unit ? " " : "", unit);
    }
    *out = v;
    return KO_OK;
}

/* A required (or optional, when dflt is not NULL) number at a key path. */
int ko_ld_number(loader *L, const char *key, const char *unit, double lo,
                 int lo_excl, double hi, const double *dflt, double *out)
{
    ko_ynode *n = ko_ynode_use(L->root, key);
    if (!n) {
        if (dflt) {
            *out = *dflt;
            return KO_OK;
        }
        char what[128];
        snprintf(what, sizeof what, "a number%s%s", *unit ? " in " : "", unit);
        return ko_ld_fail_missing(L, key, what);
    }
    return ko_ld_number_at(L, n, key, unit, lo, lo_excl, hi, out);
}

int ko_ld_integer(loader *L, const char *key, int lo, int hi, int dflt,
                  int *out)
{
    double v = 0.0, d = dflt;
    int st = ko_ld_number(L, key, "", lo, 0, hi, &d, &v);
    if (st != KO_OK)
        return st;
    if (v != floor(v))
        return ko_ld_fail_at(L, ko_ynode_get(L->root, key), key, KO_ERR_INPUT,
                             "%g is not a whole number", v);
    *out = (int)v;
    return KO_OK;
}

/* A string scalar; NULL *out if absent and optional. */
int ko_ld_string(loader *L, const char *key, int required, const char **out)
{
    ko_ynode *n = ko_ynode_use(L->root, key);
    *out = NULL;
    if (!n)
        return required ? ko_ld_fail_missing(L, key, "a name") : KO_OK;
    if (n->kind != KO_YNODE_SCALAR)
        return ko_ld_fail_at(L, n, key, KO_ERR_INPUT,
                             "found %s; expected a name", ko_ld_kind_name(n));
    *out = n->value;
    return KO_OK;
}

/* A mapping that must be one if present. */
int ko_ld_mapping_or_absent(loader *L, const char *key, ko_ynode **out)
{
    ko_ynode *n = ko_ynode_use(L->root, key);
    *out = n;
    if (n && n->kind != KO_YNODE_MAP)
        return ko_ld_fail_at(L, n, key, KO_ERR_INPUT,
                             "found %s; expected a mapping of keys",
                             ko_ld_kind_name(n));
    return KO_OK;
}

/* A list of [x, y] points into pts (2*max doubles). */
static int points(loader *L, const ko_param_desc *d, double *pts, size_t *count)
{
    ko_ynode *n = ko_ynode_use(L->root, d->path);
    if (!n)
        return ko_ld_fail_missing(L, d->path, "a list of [x, y] points in cm");
    if (n->kind != KO_YNODE_SEQ)
        return ko_ld_fail_at(L, n, d->path, KO_ERR_INPUT,
                             "found %s; expected a list of [x, y] points",
                             ko_ld_kind_name(n));
    if (n->n < d->min_count)
        return ko_ld_fail_at(
            L, n, d->path, KO_ERR_INPUT,
            "%zu points given; a not-a-knot cubic spline needs at "
            "least %zu",
            n->n, d->min_count);
    if (n->n > KO_MAX_SPLINE_POINTS)
        return ko_ld_fail_at(L, n, d->path, KO_ERR_INPUT,
                             "%zu points given; at most %d are supported", n->n,
                             KO_MAX_SPLINE_POINTS);
    for (size_t i = 0; i < n->n; i++) {
        ko_ynode *p = n->items[i];
        char key[KO_KEY_MAX + 32];
        snprintf(key, sizeof key, "%s[%zu]", d->path, i);
        p->used = 1;
        if (p->kind != KO_YNODE_SEQ || p->n != 2)
            return ko_ld_fail_at(
                L, p, key, KO_ERR_INPUT, "found %s%s; expected a point [x, y]",
                ko_ld_kind_name(p),
                p->kind == KO_YNODE_SEQ ? " of the wrong length" : "");
        for (int c = 0; c < 2; c++) {
            char ck[KO_KEY_MAX + 48];
            snprintf(ck, sizeof ck, "%s[%d]", key, c);
            p->items[c]->used = 1;
            int st = ko_ld_number_at(L, p->items[c], ck, d->unit, -HUGE_VAL, 0,
                                     HUGE_VAL, &pts[2 * i + c]);
            if (st != KO_OK)
                return st;
        }
    }
    /* Consecutive equal points make the spline's parameter meaningless. */
    for (size_t i = 1; i < n->n; i++)
        if (pts[2 * i] == pts[2 * i - 2] && pts[2 * i + 1] == pts[2 * i - 1]) {
            char key[KO_KEY_MAX + 32];
            snprintf(key, sizeof key, "%s[%zu]", d->path, i);
            return ko_ld_fail_at(
                L, n->items[i], key, KO_ERR_INPUT,
                "repeats the previous point; expected distinct "
                "consecutive points");
        }
    *count = n->n;
    return KO_OK;
}

/* Reads a two-column CSV table named by the key's value (a path relative
 * to the directory of the file that gives it; relative to the working
 * directory when it comes from --set).  Errors name the CSV file and
 * line, or the problem file's line for a missing file. */
static int table(loader *L, const ko_param_desc *d, void *params)
{
    ko_ynode *n = ko_ynode_use(L->root, d->path);
    if (!n)
        return ko_ld_fail_missing(L, d->path, "the name of a CSV file");
    if (n->kind != KO_YNODE_SCALAR || !n->value[0])
        return ko_ld_fail_at(L, n, d->path, KO_ERR_INPUT,
                             "expected the name of a CSV file with columns %s",
                             d->columns);
    char *path = (char *)params + d->path_offset;
    const char *slash = strrchr(n->file, '/');
    int from_set = n->line == 0;
    int plen;
    if (n->value[0] == '/' || from_set || !slash)
        plen = snprintf(path, KO_PATH_MAX, "%s", n->value);
    else
        plen = snprintf(path, KO_PATH_MAX, "%.*s/%s", (int)(slash - n->file),
                        n->file, n->value);
    /* a cut name could open another file */
    if (plen < 0 || plen >= KO_PATH_MAX)
        return ko_ld_fail_at(L, n, d->path, KO_ERR_INPUT,
                             "the table's path is %d bytes; at most %d are "
                             "supported",
                             plen, KO_PATH_MAX - 1);
    /* Read whole (capped), so that a line of any length is one line: a
     * long comment is never split into a comment and a data row. */
    char *text = NULL, why[160];
    size_t tlen = 0;
    int errnum = 0;
    const char *verb = "open";
    int st = ko_infile_read(path, KO_MAX_TABLE_FILE_BYTES, "a table", &text,
                            &tlen, &errnum, &verb, why, sizeof why);
    if (st == KO_ERR_IO && errnum)
        return ko_ld_fail_at(L, n, d->path, st, "cannot %s '%s': %s", verb,
                             path, strerror(errnum));
    if (st == KO_ERR_IO)
        return ko_ld_fail_at(L, n, d->path, st, "'%s' %s", path, why);
    if (st != KO_OK)
        return st;
    double *rows = (double *)((char *)params + d->offset);
    size_t *count = (size_t *)((char *)params + d->count_offset);
    size_t nrows = 0, len;
    const char *cl;
    ko_lines it;
    ko_lines_init(&it, text, tlen);
    while (st == KO_OK && ko_lines_next(&it, &cl, &len)) {
        int lineno = it.lineno;
        char *line = (char *)cl; /* in our own copy of the file */
        if (memchr(line, '\0', len)) {
            snprintf(L->err, L->errlen,
                     "%s:%d: contains a NUL byte; expected text (table of "
                     "%s)",
                     path, lineno, d->path);
            st = KO_ERR_INPUT;
            break;
        }
        /* end the line here, so that strtod cannot run on into the next
         * one (it skips newlines as white space) */
        line[len] = '\0';
        char *s = line + strspn(line, " \t");
        if (*s == '#' || *s == '\0')
            continue; /* comments and blank lines */
        double a, b;
        char *end;
        a = strtod(s, &end);
        if (end == s) {
            /* a header is allowed as the first row */
            if (nrows == 0 && strncmp(s, d->columns, strlen(d->columns)) == 0)
                continue;
            snprintf(L->err, L->errlen,
                     "%s:%d: expected two numbers "
                     "'%s' (table of %s)",
                     path, lineno, d->columns, d->path);
            st = KO_ERR_INPUT;
            break;
        }
        s = end + strspn(end, " \t");
        if (*s == ',')
            s++;
        s += strspn(s, " \t");
        b = strtod(s, &end);
        if (end == s || end[strspn(end, " \t")] != '\0') {
            snprintf(L->err, L->errlen,
                     "%s:%d: expected two numbers "
                     "'%s' (table of %s)",
                     path, lineno, d->columns, d->path);
            st = KO_ERR_INPUT;
            break;
        }
        if (!isfinite(a) || !isfinite(b)) {
            snprintf(L->err, L->errlen,
                     "%s:%d: not a finite number (table "
                     "of %s)",
                     path, lineno, d->path);
            st = KO_ERR_NONFINITE;
            break;
        }
        if (nrows > 0 && !(a > rows[2 * nrows - 2])) {
            snprintf(L->err, L->errlen,
                     "%s:%d: %g does not increase on the "
                     "row before (%g); the first column must be strictly "
                     "increasing (table of %s)",
                     path, lineno, a, rows[2 * nrows - 2], d->path);
            st = KO_ERR_INPUT;
            break;
        }
        if (b < d->min || b > d->max) {
            snprintf(L->err, L->errlen,
                     "%s:%d: %g is out of range; expected "
                     "a value from %g to %g (table of %s)",
                     path, lineno, b, d->min, d->max, d->path);
            st = KO_ERR_RANGE;
            break;
        }
        if (nrows == KO_MAX_TABLE_ROWS) {
            snprintf(L->err, L->errlen,
                     "%s:%d: more than %d rows (table of "
                     "%s)",
                     path, lineno, KO_MAX_TABLE_ROWS, d->path);
            st = KO_ERR_INPUT;
            break;
        }
        rows[2 * nrows] = a;
        rows[2 * nrows + 1] = b;
        nrows++;
    }
    free(text);
    if (st == KO_OK && nrows < d->min_count) {
        snprintf(L->err, L->errlen,
                 "%s: %zu rows; the spline through the "
                 "table of %s needs at least %zu",
                 path, nrows, d->path, d->min_count);
        st = KO_ERR_INPUT;
    }
    *count = nrows;
    return st;
}

/* Reads a list of values: a sequence of numbers, or a mapping
 * {start, stop, step} or {start, stop, count}. */
int ko_ld_value_list(loader *L, const char *key, double **out, size_t *nout)
{
    ko_ynode *n = ko_ynode_use(L->root, key);
    double *v = NULL;
    size_t cnt = 0;
    if (!n)
        return ko_ld_fail_missing(L, key,
                                  "a list of numbers or {start, stop, "
                                  "step}");
    if (n->kind == KO_YNODE_SEQ) {
        if (n->n == 0 || n->n > KO_MAX_AXIS)
            return ko_ld_fail_at(L, n, key, KO_ERR_INPUT,
                                 "%zu values given; "
                                 "expected 1 to %d",
                                 n->n, KO_MAX_AXIS);
        v = malloc(n->n * sizeof *v);
        if (!v)
            return KO_ERR_NOMEM;
        for (size_t i = 0; i < n->n; i++) {
            char k[KO_KEY_MAX + 32];
            snprintf(k, sizeof k, "%s[%zu]", key, i);
            n->items[i]->used = 1;
            int st = ko_ld_number_at(L, n->items[i], k, "", -HUGE_VAL, 0,
                                     HUGE_VAL, &v[i]);
            if (st != KO_OK) {
                free(v);
                return st;
            }
        }
        cnt = n->n;
    } else if (n->kind == KO_YNODE_MAP) {
        char k[KO_KEY_MAX + 16];
        double a, b, s;
        int st;
        snprintf(k, sizeof k, "%s.start", key);
        if ((st = ko_ld_number(L, k, "", -HUGE_VAL, 0, HUGE_VAL, NULL, &a)))
            return st;
        snprintf(k, sizeof k, "%s.stop", key);
        if ((st = ko_ld_number(L, k, "", a, 0, HUGE_VAL, NULL, &b)))
            return st;
        char ks[KO_KEY_MAX + 16], kc[KO_KEY_MAX + 16];
        snprintf(ks, sizeof ks, "%s.step", key);
        snprintf(kc, sizeof kc, "%s.count", key);
        int has_step = ko_ynode_get(L->root, ks) != NULL;
        int has_count = ko_ynode_get(L->root, kc) != NULL;
        if (has_step == has_count)
            return ko_ld_fail_at(L, n, key, KO_ERR_INPUT,
                                 "expected exactly one of 'step' and 'count'");
        if (has_step) {
            if ((st = ko_ld_number(L, ks, "", 0.0, 1, HUGE_VAL, NULL, &s)))
                return st;
            double c = floor((b - a) / s + 1e-9) + 1.0;
            if (c > KO_MAX_AXIS)
                return ko_ld_fail_at(L, n, key, KO_ERR_INPUT,
                                     "%g values; expected "
                                     "at most %d",
                                     c, KO_MAX_AXIS);
            cnt = (size_t)c;
        } else {
            int c;
            if ((st = ko_ld_integer(L, kc, 1, KO_MAX_AXIS, 0, &c)))
                return st;
            if (c < 1)
                return ko_ld_fail_missing(L, kc, "a count >= 1");
            cnt = (size_t)c;
            s = cnt > 1 ? (b - a) / (double)(cnt - 1) : 0.0;
        }
        v = malloc(cnt * sizeof *v);
        if (!v)
            return KO_ERR_NOMEM;
        /* start + i*step, not repeated addition: no drift (MATLAB's colon
         * and linspace do the same). */
        for (size_t i = 0; i < cnt; i++)
            v[i] = a + (double)i * s;
        if (!has_step && cnt > 1)
            v[cnt - 1] = b;
        for (size_t i = 0; i < cnt; i++)
            if (!isfinite(v[i])) {
                free(v);
                return ko_ld_fail_at(L, n, key, KO_ERR_RANGE,
                                     "value %zu overflows; expected a "
                                     "narrower range",
                                     i);
            }
    } else {
        return ko_ld_fail_at(L, n, key, KO_ERR_INPUT,
                             "found a scalar; expected a "
                             "list of numbers or {start, stop, step}");
    }
    *out = v;
    *nout = cnt;
    return KO_OK;
}

int ko_ld_bool(loader *L, const char *key, int *out)
{
    ko_ynode *n = ko_ynode_use(L->root, key);
    if (!n)
        return KO_OK;
    if (n->kind != KO_YNODE_SCALAR ||
        (strcmp(n->value, "true") && strcmp(n->value, "false")))
        return ko_ld_fail_at(L, n, key, KO_ERR_INPUT, "expected true or false");
    *out = !strcmp(n->value, "true");
    return KO_OK;
}

int ko_ld_frame_index(loader *L, const ko_problem *p, const ko_ynode *n,
                      const char *key, double v, size_t *frame)
{
    double fi = (v - p->flex_start) / p->flex_step;
    double r = floor(fi + 0.5);
    if (fabs(fi - r) > 1e-6 || r < 0.0 || r >= (double)p->nframes)
        return ko_ld_fail_at(L, n, key, KO_ERR_INPUT,
                             "%g deg is not one of the sweep's angles "
                             "(flexion.start + i * flexion.step)",
                             v);
    *frame = (size_t)r;
    return KO_OK;
}

/* Is `path` a scalar the study may vary?  (Same set as
 * ko_problem_set_scalar.) */
static int scalar_key_ok(const ko_problem *p, const char *path)
{
    double v;
    return ko_problem_get_scalar(p, p->params, p->fq, path, &v) == KO_OK;
}

static int read_study(loader *L, ko_problem *p)
{
    ko_ynode *s;
    int st = ko_ld_mapping_or_absent(L, "study", &s);
    if (st != KO_OK || !s)
        return st;
    const char *name;
    if ((st = ko_ld_string(L, "study.name", 0, &name)))
        return st;
    snprintf(p->study.name, sizeof p->study.name, "%s", name ? name : p->name);
    ko_ynode *vary = ko_ynode_use(L->root, "study.vary");
    if (!vary)
        return ko_ld_fail_missing(L, "study.vary",
                                  "a list of one or two "
                                  "{key, values | offsets}");
    if (vary->line > 0)
        snprintf(p->study.where, sizeof p->study.where, "%s:%d", vary->file,
                 ko_ld_key_line_of(L, "study.vary", vary));
    else
        snprintf(p->study.where, sizeof p->study.where, "%s", vary->file);
    if (vary->kind != KO_YNODE_SEQ || vary->n < 1 ||
        vary->n > KO_STUDY_MAX_KEYS)
        return ko_ld_fail_at(L, vary, "study.vary", KO_ERR_INPUT,
                             "expected a list of one or two {key, values | "
                             "offsets}");
    for (size_t a = 0; a < vary->n; a++) {
        ko_study_axis *ax = &p->study.axes[a];
        char k[64], kv[64], ko[64];
        const char *key;
        snprintf(k, sizeof k, "study.vary[%zu].key", a);
        if ((st = ko_ld_string(L, k, 1, &key)))
            return st;
        if (!scalar_key_ok(p, key))
            return ko_ld_fail_at(
                L, ko_ynode_get(L->root, k), k, KO_ERR_INPUT,
                "'%s' is not a scalar key of a %s problem; see "
                "`kneeopt help problem`",
                key, p->cls->name);
        for (size_t b = 0; b < a; b++)
            if (strcmp(p->study.axes[b].key, key) == 0)
                return ko_ld_fail_at(L, ko_ynode_get(L->root, k), k,
                                     KO_ERR_INPUT, "'%s' is varied twice", key);
        snprintf(ax->key, sizeof ax->key, "%s", key);
        snprintf(kv, sizeof kv, "study.vary[%zu].values", a);
        snprintf(ko, sizeof ko, "study.vary[%zu].offsets", a);
        int hv = ko_ynode_get(L->root, kv) != NULL;
        int ho = ko_ynode_get(L->root, ko) != NULL;
        if (hv == ho)
            return ko_ld_fail_at(
                L, vary->items[a], k, KO_ERR_INPUT,
                "expected exactly one of 'values' and 'offsets'");
        double base = 0.0, *vals = NULL;
        size_t n = 0;
        ko_problem_get_scalar(p, p->params, p->fq, key, &base);
        if ((st = ko_ld_value_list(L, hv ? kv : ko, &vals, &n)))
            return st;
        ax->n = n;
        ax->values = vals;
        ax->offsets = malloc(n * sizeof *ax->offsets);
        if (!ax->offsets)
            return KO_ERR_NOMEM;
        for (size_t i = 0; i < n; i++) {
            if (ho) {
                ax->offsets[i] = vals[i];
                vals[i] = base + vals[i];
            } else {
                ax->offsets[i] = vals[i] - base;
            }
            char msg[200];
            if ((st = ko_problem_check_scalar(p, key, vals[i], msg,
                                              sizeof msg)) != KO_OK ||
                !isfinite(ax->offsets[i]))
                return ko_ld_fail_at(L, ko_ynode_get(L->root, hv ? kv : ko),
                                     hv ? kv : ko, st ? st : KO_ERR_RANGE,
                                     "value %zu: %s", i,
                                     st ? msg : "not a finite number");
        }
        p->study.naxes = (int)a + 1;
    }
    /* Angles at which the summary reports values (and the heat maps of a
     * two-key study are drawn): each must be one of the sweep's frames. */
    ko_ynode *an = ko_ynode_use(L->root, "study.summary_angles");
    if (an) {
        if (an->kind != KO_YNODE_SEQ || an->n < 1 ||
            an->n > KO_STUDY_MAX_ANGLES)
            return ko_ld_fail_at(L, an, "study.summary_angles", KO_ERR_INPUT,
                                 "expected a list of 1 to %d flexion angles",
                                 KO_STUDY_MAX_ANGLES);
        for (size_t i = 0; i < an->n; i++) {
            char k[64];
            double v;
            snprintf(k, sizeof k, "study.summary_angles[%zu]", i);
            an->items[i]->used = 1;
            if ((st = ko_ld_number_at(L, an->items[i], k, "deg", p->flex_start,
                                      0, p->flex_stop, &v)))
                return st;
            size_t fr = 0;
            if ((st = ko_ld_frame_index(L, p, an->items[i], k, v, &fr)))
                return st;
            p->study.angles[i] = p->theta[fr];
            p->study.angle_frame[i] = fr;
        }
        p->study.nangles = an->n;
        /* the heat maps of a two-key study need each axis in order */
        for (int a = 0; p->study.naxes == 2 && a < 2; a++) {
            const ko_study_axis *ax = &p->study.axes[a];
            int up = 1, down = 1;
            for (size_t i = 1; i < ax->n; i++) {
                up &= ax->values[i] > ax->values[i - 1];
                down &= ax->values[i] < ax->values[i - 1];
            }
            if (!up && !down) {
                char k[64];
                snprintf(k, sizeof k, "study.vary[%d]", a);
                return ko_ld_fail_at(L, ko_ynode_get(L->root, k), k,
                                     KO_ERR_INPUT,
                                     "the values of %s are not in increasing "
                                     "or decreasing order, which the heat "
                                     "maps of study.summary_angles need",
                                     ax->key);
            }
        }
    }
    return KO_OK;
}

/* Maps a model-create message "KEY: text" back to the node of KEY. */
static int model_error(loader *L, int st, const char *msg)
{
    char key[KO_KEY_MAX];
    size_t k = strcspn(msg, ": ");
    if (k >= sizeof key)
        k = sizeof key - 1;
    memcpy(key, msg, k);
    key[k] = '\0';
    /* femur.points[3][1] -> the node itself; hinge.x -> its node */
    const ko_ynode *n = ko_ynode_get(L->root, key);
    if (!n) {
        char *br = strchr(key, '[');
        if (br)
            *br = '\0';
        n = ko_ynode_get(L->root, key);
    }
    if (n && n->line > 0)
        snprintf(L->err, L->errlen, "%s:%d: %s", n->file, n->line, msg);
    else if (n)
        snprintf(L->err, L->errlen, "%s %s", n->file, msg);
    else
        snprintf(L->err, L->errlen, "%s: %s", L->file, msg);
    return st;
}

int ko_problem_load(const char *path, const char *const *sets, size_t nsets,
                    ko_problem **out, char *err, size_t errlen)
{
    loader L = {0};
    ko_problem *p = NULL;
    ko_model *m = NULL;
    int st;
    const char *s;

    if (!path || !out || !err)
        return KO_ERR_ARG;
    *out = NULL;
    err[0] = '\0';
    L.file = path;
    L.err = err;
    L.errlen = errlen;
    st = ko_ydoc_load(path, &L.doc, err, errlen);
    if (st != KO_OK)
        return st;
    L.root = ko_ydoc_root(L.doc);

    for (size_t i = 0; i < nsets; i++) {
        const char *eq = strchr(sets[i], '=');
        char key[KO_KEY_MAX * 2];
        if (!eq || eq == sets[i] || (size_t)(eq - sets[i]) >= sizeof key) {
            snprintf(err, errlen, "--set %s: expected KEY=VALUE", sets[i]);
            st = KO_ERR_INPUT;
            goto fail;
        }
        memcpy(key, sets[i], (size_t)(eq - sets[i]));
        key[eq - sets[i]] = '\0';
        st = ko_ydoc_set(L.doc, key, eq + 1, err, errlen);
        if (st != KO_OK)
            goto fail;
    }

    p = calloc(1, sizeof *p);
    if (!p) {
        st = KO_ERR_NOMEM;
        goto fail;
    }
    L.prob = p;
    p->path = malloc(strlen(path) + 1);
    if (!p->path) {
        st = KO_ERR_NOMEM;
        goto fail;
    }
    strcpy(p->path, path);
    if (nsets && !(p->sets = calloc(nsets, sizeof *p->sets))) {
        st = KO_ERR_NOMEM;
        goto fail;
    }
    for (size_t i = 0; i < nsets; i++, p->nsets++)
        if (!(p->sets[i] = strdup(sets[i]))) {
            st = KO_ERR_NOMEM;
            goto fail;
        }

    if ((st = ko_ld_string(&L, "model", 1, &s)))
        goto fail;
    p->cls = ko_model_class_find(s);
    if (!p->cls) {
        char names[256] = "";
        const ko_model_class *const *c = ko_model_classes();
        for (size_t i = 0; c[i]; i++) {
            strncat(names, i ? ", " : "", sizeof names - strlen(names) - 1);
            strncat(names, c[i]->name, sizeof names - strlen(names) - 1);
        }
        st = ko_ld_fail_at(&L, ko_ynode_get(L.root, "model"), "model",
                           KO_ERR_INPUT,
                           "unknown model '%s'; expected one of: %s", s, names);
        goto fail;
    }
    if ((st = ko_ld_string(&L, "name", 0, &s)))
        goto fail;
    if (s) {
        snprintf(p->name, sizeof p->name, "%s", s);
    } else {
        const char *b = strrchr(path, '/');
        b = b ? b + 1 : path;
        snprintf(p->name, sizeof p->name, "%.*s", (int)strcspn(b, "."), b);
    }
    if ((st = ko_ld_string(&L, "description", 0, &s)))
        goto fail;

    /* Model parameters: every key of the model's table is required, so
     * that no geometry is ever silently defaulted. */
    p->params = calloc(1, p->cls->params_size);
    if (!p->params) {
        st = KO_ERR_NOMEM;
        goto fail;
    }
    for (size_t i = 0; i < p->cls->nparams; i++) {
        const ko_param_desc *d = &p->cls->params[i];
        if (d->kind == KO_PARAM_REAL) {
            st = ko_ld_number(&L, d->path, d->unit, d->min, d->min_exclusive,
                              d->max, NULL, ko_param_real(d, p->params));
        } else if (d->kind == KO_PARAM_TABLE) {
            st = table(&L, d, p->params);
        } else {
            st = points(&L, d, ko_param_real(d, p->params),
                        ko_param_count(d, p->params));
        }
        if (st != KO_OK)
            goto fail;
    }

    /* Load and flexion range. */
    /* forces scale with it: any load in range gives the same geometry; a
     * vanishing, denormal or absurd one is a typing error */
    if ((st = ko_ld_load(&L, p)))
        goto fail;
    if (p->load.mode == KO_LOAD_CONSTANT) {
        if ((st = ko_ld_number(&L, "quadriceps.force", "N", KO_FQ_MIN, 0,
                               KO_FQ_MAX, NULL, &p->fq)))
            goto fail;
    } else {
        /* not the load (a base file may give it): sweeps are solved at
         * the model's reference load and rescaled per frame.  Asked for
         * on the command line it would be ignored: refused. */
        const ko_ynode *qn = ko_ynode_get(L.root, "quadriceps.force");
        if (qn && qn->line == 0) {
            st = ko_ld_fail_at(&L, qn, "quadriceps.force", KO_ERR_INPUT,
                               "not the load under load.mode %s (each "
                               "frame's Fq comes from load.*); set load.* "
                               "instead",
                               ko_load_mode_token(p->load.mode));
            goto fail;
        }
        double unused;
        if ((st = ko_ld_number(&L, "quadriceps.force", "N", KO_FQ_MIN, 0,
                               KO_FQ_MAX, &p->cls->fq_ref, &unused)))
            goto fail;
        p->fq = p->cls->fq_ref;
    }
    if ((st = ko_ld_number(&L, "flexion.start", "deg", -90.0, 0, 180.0, NULL,
                           &p->flex_start)) ||
        (st = ko_ld_number(&L, "flexion.stop", "deg", p->flex_start, 0, 180.0,
                           NULL, &p->flex_stop)) ||
        (st = ko_ld_number(&L, "flexion.step", "deg", 0.0, 1, HUGE_VAL, NULL,
                           &p->flex_step)))
        goto fail;
    {
        double c = floor((p->flex_stop - p->flex_start) / p->flex_step + 1e-9);
        if (c + 1.0 > KO_MAX_FRAMES) {
            st = ko_ld_fail_at(&L, ko_ynode_get(L.root, "flexion.step"),
                               "flexion.step", KO_ERR_RANGE,
                               "%g frames; expected at most %d", c + 1.0,
                               KO_MAX_FRAMES);
            goto fail;
        }
        p->nframes = (size_t)c + 1;
        p->theta = malloc(p->nframes * sizeof *p->theta);
        if (!p->theta) {
            st = KO_ERR_NOMEM;
            goto fail;
        }
        for (size_t i = 0; i < p->nframes; i++)
            p->theta[i] = p->flex_start + (double)i * p->flex_step;
    }

    /* The model itself: cross-field checks and the splines. */
    st = ko_model_create(p->cls, p->params, &m, err, errlen);
    if (st != KO_OK) {
        char msg[512];
        snprintf(msg, sizeof msg, "%s", err);
        st = model_error(&L, st, msg);
        goto fail;
    }

    /* Solver settings: model defaults, overridden key by key. */
    {
        ko_ynode *sv, *wn, *gn;
        double w[KO_MAX_X], x0[KO_MAX_X];
        m->cls->defaults(m->self, w, x0);
        if ((st = ko_ld_mapping_or_absent(&L, "solver", &sv)) ||
            (st = ko_ld_mapping_or_absent(&L, "solver.weights", &wn)) ||
            (st = ko_ld_mapping_or_absent(&L, "solver.initial_guess", &gn)))
            goto fail;
        double lb[KO_MAX_X], ub[KO_MAX_X];
        m->cls->bounds(m->self, lb, ub);
        for (int i = 0; i < p->cls->nx; i++) {
            char k[96];
            snprintf(k, sizeof k, "solver.weights.%s", p->cls->x_names[i]);
            if ((st = ko_ld_number(&L, k, "", 0.0, 1, HUGE_VAL, &w[i],
                                   &p->weights[i])))
                goto fail;
            if (p->weights[i] > KO_MAX_WEIGHT) {
                st = ko_ld_fail_at(
                    &L, ko_ynode_get(L.root, k), k, KO_ERR_RANGE,
                    "%g is out of range; expected a weight > 0 and at "
                    "most %g (above it the weighted residuals can "
                    "overflow)",
                    p->weights[i], KO_MAX_WEIGHT);
                goto fail;
            }
            snprintf(k, sizeof k, "solver.initial_guess.%s",
                     p->cls->x_names[i]);
            if ((st = ko_ld_number(&L, k, p->cls->x_units[i], lb[i], 0, ub[i],
                                   &x0[i], &p->x0[i])))
                goto fail;
        }
        /* The guess's forces, the model's default or the file's, are read
         * at the model's reference load and scale with the problem's (a
         * sweep solves at the reference load): the same start at any
         * quadriceps.force. */
        for (int i = 0; m->cls->fq_ref > 0.0 && i < p->cls->nx; i++)
            if (ko_unit_is_force(p->cls->x_units[i]))
                p->x0[i] *= p->fq / m->cls->fq_ref;
        ko_solver_opts o = {0};
        double zero = 0.0;
        if ((st = ko_ld_number(&L, "solver.tolerance", "", 0.0, 1, HUGE_VAL,
                               &zero, &o.ftol)) == KO_OK &&
            (st = ko_ld_integer(&L, "solver.max_iterations", 1, 100000, 0,
                                &o.max_iter)) == KO_OK &&
            (st = ko_ld_integer(&L, "solver.assembly_iterations", 1, 1000000, 0,
                                &o.assembly_iter)) == KO_OK)
            st = ko_ld_integer(&L, "solver.max_halvings", 1, 50, 0,
                               &o.max_halvings);
        if (st != KO_OK)
            goto fail;
        ko_solver_opts_resolve(&o, &p->solver);
        /* A frame converges when every |w_i F_i| <= tolerance: each
         * equation may keep a residual of tolerance / w_i in its own
         * units (N, cm, ...).  Beyond KO_MAX_ACCEPTED that verdict says
         * nothing (a weight of 1e-300 lets a frame converge wherever it
         * starts), so such a pair is refused at the key that set it. */
        for (int i = 0; i < p->cls->nx; i++) {
            const double acc = p->solver.ftol / p->weights[i];
            if (acc <= KO_MAX_ACCEPTED)
                continue;
            char k[96];
            snprintf(k, sizeof k, "solver.weights.%s", p->cls->x_names[i]);
            /* at the weight when it is not the model's own, else at the
             * tolerance */
            const ko_ynode *n =
                p->weights[i] != w[i] ? ko_ynode_get(L.root, k) : NULL;
            const char *key = k;
            if (!n) {
                key = "solver.tolerance";
                n = ko_ynode_get(L.root, key);
            }
            st = ko_ld_fail_at(
                &L, n, key, KO_ERR_RANGE,
                "weight %g of %s's equation with solver.tolerance %g "
                "accepts a residual of %g there (tolerance / weight); at "
                "most %g makes convergence a verdict (raise the weight or "
                "lower the tolerance)",
                p->weights[i], p->cls->x_names[i], p->solver.ftol, acc,
                KO_MAX_ACCEPTED);
            goto fail;
        }
    }

    if ((st = read_study(&L, p)) || (st = ko_ld_simulate(&L, p)) ||
        (st = ko_ld_design(&L, p)) || (st = ko_ld_load_check(&L, p)))
        goto fail;

    /* Anything not consumed is a key this program does not know. */
    {
        char kp[256];
        const ko_ynode *n;
        int kl = 0;
        if (ko_ydoc_first_unused(L.doc, kp, sizeof kp, &n, &kl)) {
            char hint[2 * KO_KEY_MAX + 64] = "see `kneeopt help problem` "
                                             "for the keys";
            char near[2 * KO_KEY_MAX + 16];
            if (ko_ld_key_nearest(p, p->cls, kp, near, sizeof near))
                snprintf(hint, sizeof hint, "did you mean %s?", near);
            if (kl > 0)
                snprintf(err, errlen,
                         "%s:%d: %s: unknown key for a %s problem; %s", n->file,
                         kl, kp, p->cls->name, hint);
            else
                snprintf(err, errlen, "%s %s: unknown key for a %s problem; %s",
                         n->file, kp, p->cls->name, hint);
            st = KO_ERR_INPUT;
            goto fail;
        }
    }

    p->hash = ko_problem_fingerprint(p);
    ko_model_destroy(m);
    ko_ydoc_destroy(L.doc);
    *out = p;
    return KO_OK;

fail:
    ko_model_destroy(m);
    ko_problem_destroy(p);
    ko_ydoc_destroy(L.doc);
    return st;
}
