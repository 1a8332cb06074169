/*
 * report.c - the HTML report of a search or a study and the animation of
 * one design (see report.h).
 *
 * The page is report_js / report_css (src/report/assets/, embedded by
 * CMake into report_assets.c) and one JSON document of data.  Numbers are
 * written with the digits a reader needs (curves 5 significant digits,
 * geometry 1 um, forces 5 digits), NaN as null.
 */
#include "report/report.h"
#include "report/cloud.h"
#include "report/csvread.h"
#include "report/jsonscan.h"
#include "io/atomic.h"
#include "io/infile.h"
#include "io/json.h"
#include "io/outdir.h"
#include "kneeopt/design.h"
#include "kneeopt/hinged.h"
#include "kneeopt/load.h"
#include "kneeopt/natural.h"
#include "kneeopt/status.h"
#include "kneeopt/version.h"
#include "solve/frame_columns.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

extern const char ko_report_js[];
extern const char ko_report_css[];

#define SURFACE_SAMPLES 64 /* points drawn of each surface */
#define ANIM_FRAMES 91     /* at most this many animation frames a design */
/* A large front is drawn coarser so that the page stays under 1.5 MB:
 * about this many bytes for all designs' curves and animations. */
#define CURVE_BYTES 480000.0
#define ANIM_BYTES 560000.0
#define MAX_FRONT 200 /* Pareto rows drawn with their curves (the others
                          as points) */

/* ------------------------------------------------------------ escaping */

void ko_report_json_str(FILE *f, const char *s)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *m = open_memstream(&buf, &len);
    if (!m) {
        fputs("\"\"", f);
        return;
    }
    ko_json_str(m, s);
    fclose(m);
    for (size_t i = 0; i < len; i++) {
        unsigned char c = (unsigned char)buf[i];
        if (c == '<')
            fputs("\\u003c", f);
        else if (c == '>')
            fputs("\\u003e", f);
        else if (c == '&')
            fputs("\\u0026", f);
        else if (c == 0xe2 && i + 2 < len && (unsigned char)buf[i + 1] == 0x80 &&
                 ((unsigned char)buf[i + 2] == 0xa8 ||
                  (unsigned char)buf[i + 2] == 0xa9)) {
            fputs((unsigned char)buf[i + 2] == 0xa8 ? "\\u2028" : "\\u2029", f);
            i += 2;
        } else
            fputc(c, f);
    }
    free(buf);
}

/* A checked JSON text copied with '<', '>' and '&' (which valid JSON has
 * only inside strings) as \u escapes. */
static void json_raw(FILE *f, const char *s, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        char c = s[i];
        if (c == '<')
            fputs("\\u003c", f);
        else if (c == '>')
            fputs("\\u003e", f);
        else if (c == '&')
            fputs("\\u0026", f);
        else
            fputc(c, f);
    }
}

void ko_report_html_text(FILE *f, const char *s)
{
    for (; s && *s; s++) {
        switch (*s) {
        case '&': fputs("&amp;", f); break;
        case '<': fputs("&lt;", f); break;
        case '>': fputs("&gt;", f); break;
        case '"': fputs("&quot;", f); break;
        case '\'': fputs("&#39;", f); break;
        default: fputc(*s, f);
        }
    }
}

static void jnum(FILE *f, double v, int digits)
{
    if (!isfinite(v))
        fputs("null", f);
    else if (digits <= 0)
        ko_json_num(f, v);
    else
        fprintf(f, "%.*g", digits, v);
}

/* Fixed point with 4 decimals (1 um in cm), trailing zeros cut. */
static void jfix(FILE *f, double v)
{
    if (!isfinite(v)) {
        fputs("null", f);
        return;
    }
    char b[64];
    snprintf(b, sizeof b, "%.4f", v);
    char *e = b + strlen(b) - 1;
    while (*e == '0')
        *e-- = '\0';
    if (*e == '.')
        *e = '\0';
    if (!strcmp(b, "-0"))
        strcpy(b, "0");
    fputs(b, f);
}

static void jkey(FILE *f, const char *k)
{
    ko_report_json_str(f, k);
    fputc(':', f);
}

/* ------------------------------------------------------------ the page */

static void page_begin(FILE *f, const char *title)
{
    fputs("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta "
          "charset=\"utf-8\">\n<meta name=\"viewport\" "
          "content=\"width=device-width, initial-scale=1\">\n<title>",
          f);
    ko_report_html_text(f, title);
    fputs("</title>\n<style>\n", f);
    fputs(ko_report_css, f);
    fputs("</style>\n</head>\n<body>\n<div id=\"app\"><noscript>This "
          "report needs JavaScript.</noscript></div>\n<script "
          "id=\"ko-data\" type=\"application/json\">",
          f);
}

static void page_end(FILE *f)
{
    fputs("</script>\n<script>\n", f);
    fputs(ko_report_js, f);
    fputs("</script>\n</body>\n</html>\n", f);
}

/* ------------------------------------------------------------ designs */

static const char *const curve_names[] = {"ma_eff", "Fr", "Fpl", "alpha"};
enum { NCURVE = 4 };

static const char *column_unit(const ko_model_class *cls, int col)
{
    if (col >= KO_MAX_X)
        return cls->out_units[col - KO_MAX_X];
    if (col >= 0)
        return cls->x_units[col];
    return "deg";
}

static void emit_columns(FILE *f, const ko_model_class *cls)
{
    fputs("\"cols\":[", f);
    for (int i = 0; i < NCURVE; i++) {
        int col = ko_frames_column(cls, curve_names[i]);
        fprintf(f, "%s{", i ? "," : "");
        jkey(f, "name");
        ko_report_json_str(f, curve_names[i]);
        fputc(',', f);
        jkey(f, "unit");
        ko_report_json_str(f, col == -1 ? "" : column_unit(cls, col));
        fputs("}", f);
    }
    fputs("]", f);
}

/* How finely the designs are drawn: curves at every cstride-th frame
 * (and the last), at most anim_max animation frames. */
typedef struct detail {
    size_t cstride;
    size_t anim_max;
} detail;

static const detail full_detail = {1, ANIM_FRAMES};

/* The detail for n designs of nframes frames each. */
static detail detail_for(size_t n, size_t nframes)
{
    detail d = full_detail;
    if (n == 0 || nframes == 0)
        return d;
    /* about 7 bytes a curve value, 4 curves; 160 bytes an animation frame */
    double pts = CURVE_BYTES / (28.0 * (double)n);
    if (pts < (double)nframes)
        d.cstride = (size_t)ceil((double)nframes / (pts < 46.0 ? 46.0 : pts));
    double fr = ANIM_BYTES / (160.0 * (double)n);
    if (fr < ANIM_FRAMES)
        d.anim_max = fr < 19.0 ? 19 : (size_t)fr;
    return d;
}

static int on_grid(size_t k, size_t n, size_t stride)
{
    return k % stride == 0 || k + 1 == n;
}

static void emit_theta(FILE *f, const ko_problem *p, const detail *dt)
{
    fputs("\"theta\":[", f);
    int first = 1;
    for (size_t k = 0; k < p->nframes; k++) {
        if (!on_grid(k, p->nframes, dt->cstride))
            continue;
        if (!first)
            fputc(',', f);
        first = 0;
        jnum(f, p->theta[k], 8);
    }
    fputs("]", f);
}

/* A frame's drawing, either model: the patella and femur poses, the
 * quadriceps (origin side, insertion) and ligament (patella, tibia)
 * lines, the contact point, the forces and a tibial line (hinged: from
 * the ligament's insertion to the hinge; natural: the plateau). */
typedef struct drawing {
    double pa, po[2], fa, fo[2];
    double qo[2], qi[2], lo[2], li[2], cp[2];
    double Fq[2], Fpl[2], Fr[2];
    double tib[2][2];
} drawing;

#define CP2(d, s) ((d)[0] = (s)[0], (d)[1] = (s)[1])
/* The fields ko_hinged_pose and ko_natural_pose share, by name. */
#define POSE_TO_DRAWING(d, ps)                                               \
    ((d)->pa = (ps).patella_angle, CP2((d)->po, (ps).patella_origin),       \
     (d)->fa = (ps).femur_angle, CP2((d)->fo, (ps).femur_origin),           \
     CP2((d)->qo, (ps).quad[0]), CP2((d)->qi, (ps).quad[1]),                \
     CP2((d)->lo, (ps).lig[0]), CP2((d)->li, (ps).lig[1]),                  \
     CP2((d)->cp, (ps).contact), CP2((d)->Fq, (ps).Fq),                     \
     CP2((d)->Fpl, (ps).Fpl), CP2((d)->Fr, (ps).Fr))

static int drawing_of(const ko_model *m, const ko_frame *a, drawing *d)
{
    if (!a->converged)
        return -1;
    if (m->cls == ko_hinged_class()) {
        ko_hinged_pose ps;
        if (ko_hinged_pose_of(m, a->theta, a->fq, a->x, &ps) != KO_OK)
            return -1;
        POSE_TO_DRAWING(d, ps);
        CP2(d->tib[0], ps.lig[1]);
        CP2(d->tib[1], ps.femur_origin);
        return 0;
    }
    if (m->cls == ko_natural_class()) {
        ko_natural_pose ps;
        if (ko_natural_pose_of(m, a->theta, a->fq, a->x, &ps) != KO_OK)
            return -1;
        POSE_TO_DRAWING(d, ps);
        CP2(d->tib[0], ps.plateau[0]);
        CP2(d->tib[1], ps.plateau[1]);
        return 0;
    }
    return -1;
}

static void emit_anim_frame(FILE *f, const ko_model *m, const ko_frame *a,
                            int col_ma, int first)
{
    drawing d;
    memset(&d, 0, sizeof d);
    int ok = drawing_of(m, a, &d) == 0;
    fputs(first ? "[" : ",[", f);
    jnum(f, a->theta, 8);
    fprintf(f, ",%d", ok);
    if (ok) {
        const double geo[] = {d.pa,     d.po[0],  d.po[1],  d.fo[0],
                              d.fo[1],  d.qo[0],  d.qo[1],  d.qi[0],
                              d.qi[1],  d.lo[0],  d.lo[1],  d.li[0],
                              d.li[1],  d.cp[0],  d.cp[1]};
        const double force[] = {d.Fq[0], d.Fq[1], d.Fpl[0],
                                d.Fpl[1], d.Fr[0], d.Fr[1]};
        const double tib[] = {d.tib[0][0], d.tib[0][1], d.tib[1][0],
                              d.tib[1][1]};
        for (size_t i = 0; i < sizeof geo / sizeof geo[0]; i++) {
            fputc(',', f);
            jfix(f, geo[i]);
        }
        for (size_t i = 0; i < sizeof force / sizeof force[0]; i++) {
            fputc(',', f);
            jnum(f, force[i], 5);
        }
        for (size_t i = 0; i < sizeof tib / sizeof tib[0]; i++) {
            fputc(',', f);
            jfix(f, tib[i]);
        }
        fputc(',', f);
        jnum(f, col_ma == -1 ? (double)NAN : ko_frames_value(a, col_ma), 6);
    }
    fputc(',', f);
    ko_report_json_str(f, ko_reason_token(a->reason));
    fputc(']', f);
}

static void emit_xy(FILE *f, const char *key, const double *xy, size_t n)
{
    fprintf(f, "\"%s\":[", key);
    for (size_t k = 0; k < 2 * n; k++) {
        if (k)
            fputc(',', f);
        jfix(f, xy[k]);
    }
    fputc(']', f);
}

/* The animation of frames (model m): the bodies' outlines once, then a
 * frame every `stride`, each [theta, ok, alpha, patella origin, femur
 * origin (hinge), quadriceps origin side and insertion, ligament on the
 * patella and on the tibia, contact, Fq, Fpl, Fr, tibial line (two
 * points), ma_eff, reason]. */
static int emit_anim(FILE *f, const ko_model *m, const ko_frame *fr, size_t n,
                     size_t anim_max)
{
    double fem[2 * SURFACE_SAMPLES], fem2[2 * SURFACE_SAMPLES];
    double pat[2 * SURFACE_SAMPLES];
    const int hinged = m->cls == ko_hinged_class();
    size_t npat = hinged ? SURFACE_SAMPLES : 5;
    if (hinged ? ko_hinged_surface(m, 0, SURFACE_SAMPLES, fem) != KO_OK ||
                     ko_hinged_surface(m, 1, SURFACE_SAMPLES, pat) != KO_OK
               : ko_natural_outline(m, 0, SURFACE_SAMPLES, fem) != KO_OK ||
                     ko_natural_outline(m, 1, SURFACE_SAMPLES, fem2) != KO_OK ||
                     ko_natural_outline(m, 2, npat, pat) != KO_OK) {
        fputs("null", f);
        return KO_OK;
    }
    fprintf(f, "{\"model\":\"%s\",", hinged ? "hinged" : "natural");
    emit_xy(f, "fem", fem, SURFACE_SAMPLES);
    fputc(',', f);
    if (!hinged) {
        emit_xy(f, "fem2", fem2, SURFACE_SAMPLES);
        fputc(',', f);
    }
    emit_xy(f, "pat", pat, npat);
    fputs(",\"f\":[", f);
    int col_ma = ko_frames_column(m->cls, "ma_eff");
    size_t stride = n > anim_max ? (n - 2) / (anim_max - 1) + 1 : 1;
    for (size_t k = 0; k < n; k += stride) {
        /* a failed frame inside the step is shown rather than skipped */
        size_t pick = k;
        for (size_t j = k; j < k + stride && j < n; j++)
            if (!fr[j].converged || fr[j].reason != KO_REASON_OK) {
                pick = j;
                break;
            }
        emit_anim_frame(f, m, &fr[pick], col_ma, k == 0);
        if (k + stride >= n && k != n - 1 && pick != n - 1)
            emit_anim_frame(f, m, &fr[n - 1], col_ma, 0); /* the last angle */
    }
    fputs("]}", f);
    return KO_OK;
}

/* One design: its label, variables, objectives, verdict, curves and
 * animation. */
static int emit_design(FILE *f, const ko_problem *p, const char *label,
                       long long index, const double *v, const double *obj,
                       const ko_design_eval *e, const ko_frame *fr,
                       const ko_model *m, const detail *dt)
{
    const ko_design_def *d = p->design;
    fputc('{', f);
    jkey(f, "label");
    ko_report_json_str(f, label);
    fprintf(f, ",\"index\":%lld", index);
    if (d) {
        fputs(",\"v\":[", f);
        for (int j = 0; j < d->nvars; j++) {
            if (j)
                fputc(',', f);
            jnum(f, v[j], 0);
        }
        fputs("],\"o\":[", f);
        for (int j = 0; j < d->nobj; j++) {
            if (j)
                fputc(',', f);
            jnum(f, obj[j], 0);
        }
        fputs("]", f);
    }
    if (e) {
        fprintf(f, ",\"feasible\":%d,\"reason\":", e->feasible);
        ko_report_json_str(f, ko_dreason_token(e->reason));
        fputs(",\"detail\":", f);
        ko_report_json_str(f, e->detail);
    }
    fputs(",\"c\":[", f);
    for (int i = 0; i < NCURVE; i++) {
        int col = ko_frames_column(p->cls, curve_names[i]);
        fputs(i ? ",[" : "[", f);
        for (size_t k = 0; k < p->nframes; k++) {
            if (!on_grid(k, p->nframes, dt->cstride))
                continue;
            if (k)
                fputc(',', f);
            jnum(f, col == -1 || !fr[k].converged ? (double)NAN
                                                  : ko_frames_value(&fr[k], col),
                 5);
        }
        fputc(']', f);
    }
    fputs("],\"fail\":[", f);
    int first = 1;
    for (size_t k = 0; k < p->nframes; k++)
        if (!fr[k].converged || fr[k].reason != KO_REASON_OK) {
            fputs(first ? "[" : ",[", f);
            jnum(f, fr[k].theta, 8);
            fputc(',', f);
            ko_report_json_str(f, ko_reason_token(fr[k].reason));
            fputc(',', f);
            jnum(f, fr[k].fold_theta, 8);
            fputc(']', f);
            first = 0;
        }
    fputs("],\"anim\":", f);
    if (m && (m->cls == ko_hinged_class() || m->cls == ko_natural_class()))
        emit_anim(f, m, fr, p->nframes, dt->anim_max);
    else
        fputs("null", f);
    fputc('}', f);
    return KO_OK;
}

/* Evaluates design v of p (or, v NULL / no design, sweeps the problem's
 * own model) and writes it; e receives the evaluation. */
static int design_run(FILE *f, ko_problem *p, ko_design_ws *ws,
                      const detail *dt, const char *label, long long index,
                      const double *v, ko_design_eval *e, char *err,
                      size_t errlen)
{
    ko_model *m = NULL;
    int st;
    if (p->design && v) {
        if ((st = ko_design_evaluate(p, v, ws, e)) != KO_OK) {
            snprintf(err, errlen, "%s: evaluation failed: %s", label,
                     ko_status_str(st));
            return st;
        }
        double fq;
        char msg[512] = "";
        if (ko_design_model(p, v, &m, &fq, msg, sizeof msg) != KO_OK)
            m = NULL; /* invalid geometry: drawn without an animation */
        st = emit_design(f, p, label, index, v, e->obj, e,
                         ko_design_ws_frames(ws), m, dt);
        ko_model_destroy(m);
        return st;
    }
    ko_frame *fr = malloc(p->nframes * sizeof *fr);
    if (!fr)
        return KO_ERR_NOMEM;
    if ((st = ko_problem_model(p, &m, err, errlen)) != KO_OK) {
        free(fr);
        return KO_ERR_INPUT;
    }
    st = ko_sweep_run(m, p->theta, NULL, p->fq, p->nframes, p->x0, p->weights,
                      &p->solver, fr, NULL);
    if (st == KO_OK) /* load.mode measured or rig: each frame's Fq */
        st = ko_load_apply(&p->load, p->cls, fr, p->nframes,
                           p->solver.stop_on_failure, NULL);
    if (st != KO_OK) {
        snprintf(err, errlen, "sweep failed: %s", ko_status_str(st));
    } else {
        st = emit_design(f, p, label, index, NULL, NULL, NULL, fr, m, dt);
    }
    ko_model_destroy(m);
    free(fr);
    return st;
}

static const char *var_unit(const ko_problem *p, const ko_design_var *dv)
{
    if (dv->kind == KO_DVAR_MODE)
        return "cm";
    for (size_t i = 0; i < p->cls->nparams; i++)
        if (!strcmp(p->cls->params[i].path, dv->key))
            return p->cls->params[i].unit ? p->cls->params[i].unit : "";
    return "";
}

static void emit_design_def(FILE *f, const ko_problem *p,
                            const ko_design_eval *nominal)
{
    const ko_design_def *d = p->design;
    double nom[KO_MAX_DVARS];
    ko_design_nominal(p, nom);
    fputs("\"vars\":[", f);
    for (int j = 0; j < d->nvars; j++) {
        fputs(j ? ",{" : "{", f);
        jkey(f, "key");
        ko_report_json_str(f, d->vars[j].key);
        fputs(",\"lower\":", f);
        jnum(f, d->vars[j].lower, 0);
        fputs(",\"upper\":", f);
        jnum(f, d->vars[j].upper, 0);
        fputs(",\"nominal\":", f);
        jnum(f, nom[j], 0);
        fputs(",\"unit\":", f);
        ko_report_json_str(f, var_unit(p, &d->vars[j]));
        fputc('}', f);
    }
    fputs("],\"objs\":[", f);
    for (int j = 0; j < d->nobj; j++) {
        fputs(j ? ",{" : "{", f);
        jkey(f, "name");
        ko_report_json_str(f, d->obj[j].name);
        fputs(",\"sense\":", f);
        ko_report_json_str(f, d->obj[j].maximize ? "maximize" : "minimize");
        fputs(",\"unit\":", f);
        const char *u = column_unit(p->cls, d->obj[j].column);
        char unit[48];
        snprintf(unit, sizeof unit, "%s%s", d->obj[j].per_fq && !strcmp(u, "N") ? "" : u,
                 d->obj[j].per_fq && strcmp(u, "N") ? "/N" : "");
        ko_report_json_str(f, unit);
        fputs(",\"nominal\":", f);
        jnum(f, nominal ? nominal->obj[j] : (double)NAN, 0);
        fputc('}', f);
    }
    fputs("]", f);
}

/* ------------------------------------------------------------ files */

static int open_out(const char *out, ko_afile **af, char *err, size_t errlen)
{
    return ko_afile_open(out, af, err, errlen);
}

static int close_out(ko_afile *af, const char *out, ko_report_info *info,
                     char *err, size_t errlen)
{
    int st = ko_afile_commit(af, err, errlen);
    if (st != KO_OK)
        return st;
    struct stat sb;
    if (info && stat(out, &sb) == 0)
        info->bytes = (long)sb.st_size;
    return KO_OK;
}

static char *path_join(const char *a, const char *b)
{
    size_t n = strlen(a) + strlen(b) + 2;
    char *s = malloc(n);
    if (s)
        snprintf(s, n, "%s/%s", a, b);
    return s;
}

static int is_regular(const char *path)
{
    struct stat sb;
    return stat(path, &sb) == 0 && S_ISREG(sb.st_mode);
}

/* Does the command line [s, s + n) of run.json hold a --set (or --set=)? */
static int has_set_option(const char *s, size_t n)
{
    for (size_t i = 0; i + 6 <= n; i++)
        if (!memcmp(s + i, " --set", 6) &&
            (i + 6 == n || s[i + 6] == ' ' || s[i + 6] == '='))
            return 1;
    return 0;
}

int ko_report_dir_kind(const char *dir)
{
    struct stat sb;
    if (stat(dir, &sb) != 0 || !S_ISDIR(sb.st_mode))
        return KO_REPORT_NONE;
    char *a = path_join(dir, "run.json"), *b = path_join(dir, "pareto.csv");
    char *c = path_join(dir, "summary.csv");
    char *r = path_join(dir, "rmse.csv"); /* kneeopt simulate's */
    int k = KO_REPORT_NONE;
    if (a && b && (is_regular(a) || is_regular(b)))
        k = KO_REPORT_SEARCH;
    else if (r && is_regular(r))
        k = KO_REPORT_SIMULATE;
    else if (c && is_regular(c))
        k = KO_REPORT_STUDY;
    free(a);
    free(b);
    free(c);
    free(r);
    return k;
}

/* ------------------------------------------------------------ search */

typedef struct front_row {
    long long index;
    double v[KO_MAX_DVARS];
    double o[KO_MAX_OBJ];
} front_row;

/* The design variables' and objectives' columns of a header. */
static int map_header(const ko_design_def *d, char *const *h, size_t nh,
                      int *vc, int *oc, const char *path, char *err,
                      size_t errlen)
{
    for (int j = 0; j < d->nvars; j++)
        if ((vc[j] = ko_csvr_col(h, nh, d->vars[j].key)) < 0) {
            snprintf(err, errlen,
                     "%s:1: no column '%s' (the problem's design variable): "
                     "not a run of this problem",
                     path, d->vars[j].key);
            return KO_ERR_PARSE;
        }
    for (int j = 0; j < d->nobj; j++)
        if ((oc[j] = ko_csvr_col(h, nh, d->obj[j].name)) < 0) {
            snprintf(err, errlen,
                     "%s:1: no column '%s' (the problem's objective): not a "
                     "run of this problem",
                     path, d->obj[j].name);
            return KO_ERR_PARSE;
        }
    return KO_OK;
}

static int read_front(const char *path, const ko_design_def *d,
                      front_row **rows, size_t *nrows, char *err,
                      size_t errlen)
{
    ko_csvr r;
    int st = ko_csvr_open(&r, path, err, errlen), got;
    char **h = NULL;
    size_t nh = 0, cap = 0;
    *rows = NULL;
    *nrows = 0;
    if (st != KO_OK)
        return KO_ERR_INPUT;
    if ((st = ko_csvr_header(&r, &h, &nh, err, errlen)) != KO_OK)
        goto done;
    int vc[KO_MAX_DVARS], oc[KO_MAX_OBJ], ic = ko_csvr_col(h, nh, "index");
    if ((st = map_header(d, h, nh, vc, oc, path, err, errlen)) != KO_OK)
        goto done;
    if (ic < 0) {
        snprintf(err, errlen, "%s:1: no column 'index': not a pareto.csv",
                 path);
        st = KO_ERR_PARSE;
        goto done;
    }
    while ((got = ko_csvr_next(&r, err, errlen)) > 0) {
        if (r.nf == 1 && !r.f[0][0])
            continue; /* a blank line */
        if (r.nf != nh) {
            snprintf(err, errlen, "%s:%d: %zu fields, the header has %zu",
                     path, r.line, r.nf, nh);
            st = KO_ERR_PARSE;
            goto done;
        }
        if (*nrows == cap) {
            cap = cap ? 2 * cap : 64;
            front_row *nr = realloc(*rows, cap * sizeof *nr);
            if (!nr) {
                st = KO_ERR_NOMEM;
                goto done;
            }
            *rows = nr;
        }
        front_row *fr = &(*rows)[*nrows];
        double x;
        if (ko_csvr_num(r.f[ic], &x) || !isfinite(x) || x < 0 ||
            x != floor(x)) {
            snprintf(err, errlen, "%s:%d: index: '%s' is not a design index",
                     path, r.line, r.f[ic]);
            st = KO_ERR_PARSE;
            goto done;
        }
        fr->index = (long long)x;
        for (int pass = 0; pass < 2; pass++) {
            int n = pass ? d->nobj : d->nvars;
            for (int j = 0; j < n; j++) {
                int c = pass ? oc[j] : vc[j];
                double *dst = pass ? &fr->o[j] : &fr->v[j];
                if (ko_csvr_num(r.f[c], dst) || !isfinite(*dst)) {
                    snprintf(err, errlen,
                             "%s:%d: %s: '%s' is not a finite number", path,
                             r.line, h[c], r.f[c]);
                    st = KO_ERR_PARSE;
                    goto done;
                }
            }
        }
        (*nrows)++;
    }
    if (got < 0)
        st = KO_ERR_PARSE;
done:
    ko_csvr_header_free(h, nh);
    ko_csvr_close(&r);
    if (st != KO_OK) {
        free(*rows);
        *rows = NULL;
        *nrows = 0;
    }
    return st;
}

static int push(double **a, size_t *n, size_t *cap, const double *row,
                size_t w)
{
    if (*n == *cap) {
        size_t nc = *cap ? 2 * *cap : 1024;
        double *na = realloc(*a, nc * w * sizeof *na);
        if (!na)
            return -1;
        *a = na;
        *cap = nc;
    }
    memcpy(*a + *n * w, row, w * sizeof *row);
    (*n)++;
    return 0;
}

static int reason_of(const char *tok)
{
    for (int r = 0; r < KO_DREASON_COUNT; r++)
        if (!strcmp(ko_dreason_token(r), tok))
            return r;
    return KO_DREASON_COUNT;
}

/* One pass of the cloud (report/cloud.h) over evaluations.csv. */
static int read_cloud_pass(const char *path, const ko_design_def *d,
                           ko_cloud *c, char *err, size_t errlen)
{
    ko_csvr r;
    int st = ko_csvr_open(&r, path, err, errlen), got;
    if (st != KO_OK)
        return KO_ERR_INPUT;
    char **h = NULL;
    size_t nh = 0;
    if ((st = ko_csvr_header(&r, &h, &nh, err, errlen)) != KO_OK) {
        ko_csvr_close(&r);
        return st;
    }
    int vc[KO_MAX_DVARS], oc[KO_MAX_OBJ];
    int fc = ko_csvr_col(h, nh, "feasible");
    int rc = ko_csvr_col(h, nh, "reason");
    int dc = ko_csvr_col(h, nh, "detail");
    st = map_header(d, h, nh, vc, oc, path, err, errlen);
    if (st == KO_OK && (fc < 0 || rc < 0)) {
        snprintf(err, errlen,
                 "%s:1: no column 'feasible' or 'reason': not an "
                 "evaluations.csv",
                 path);
        st = KO_ERR_PARSE;
    }
    double v[KO_MAX_DVARS], o[KO_MAX_OBJ];
    while (st == KO_OK && (got = ko_csvr_next(&r, err, errlen)) > 0) {
        if (r.nf == 1 && !r.f[0][0])
            continue;
        if (r.nf != nh) {
            /* the last row of a run killed while writing is cut short:
             * the store (evaluations.bin) has it; the sample goes without */
            int next = getc(r.fp);
            if (next == EOF && !ferror(r.fp)) {
                c->cut = r.line;
                break;
            }
            ungetc(next, r.fp);
            snprintf(err, errlen, "%s:%d: %zu fields, the header has %zu",
                     path, r.line, r.nf, nh);
            st = KO_ERR_PARSE;
            break;
        }
        int bad = 0, finite = 1;
        for (int j = 0; j < d->nvars; j++)
            bad |= ko_csvr_num(r.f[vc[j]], &v[j]);
        for (int j = 0; j < d->nobj; j++) {
            bad |= ko_csvr_num(r.f[oc[j]], &o[j]);
            finite &= isfinite(o[j]) != 0;
        }
        int feas = !strcmp(r.f[fc], "1");
        if (bad || (!feas && strcmp(r.f[fc], "0")) || (feas && !finite)) {
            snprintf(err, errlen, "%s:%d: a malformed row (a number or the "
                     "feasible flag)", path, r.line);
            st = KO_ERR_PARSE;
            break;
        }
        ko_cloud_row(c, feas, reason_of(r.f[rc]), finite, v, o,
                     dc >= 0 ? r.f[dc] : "", &st);
    }
    if (st == KO_OK && got < 0)
        st = KO_ERR_PARSE;
    ko_csvr_header_free(h, nh);
    ko_csvr_close(&r);
    return st;
}

/* The cloud of evaluations.csv: counted, then sampled (cloud.h). */
static int read_cloud(const char *path, const ko_design_def *d, ko_cloud *c,
                      char *err, size_t errlen)
{
    int st = read_cloud_pass(path, d, c, err, errlen);
    if (st == KO_OK)
        st = ko_cloud_plan(c);
    if (st == KO_OK)
        st = read_cloud_pass(path, d, c, err, errlen);
    return st;
}

static void emit_cloud_rows(FILE *f, const ko_cloud *c, int infeasible)
{
    const double *a = infeasible ? c->inf : c->feas;
    size_t n = infeasible ? c->ni : c->nf,
           w = (size_t)(c->nvars + c->nobj) + 1;
    for (size_t i = 0; i < n; i++) {
        const double *row = a + i * w;
        fputs(i ? ",[" : "[", f);
        for (size_t j = 0; j + 1 < w; j++) {
            if (j)
                fputc(',', f);
            jnum(f, row[j], 6);
        }
        if (infeasible) {
            fputc(',', f);
            int r = (int)row[w - 1];
            ko_report_json_str(f, r < KO_DREASON_COUNT ? ko_dreason_token(r)
                                                       : "other");
            fputc(',', f);
            ko_report_json_str(f, c->inf_detail[i]);
        }
        fputc(']', f);
    }
}

/* The problem file of a run: as run.json names it (relative to the
 * current directory), else relative to dir and its parents. */
static char *find_problem(const char *dir, const char *named)
{
    if (is_regular(named) || named[0] == '/')
        return strdup(named);
    const char *ups[] = {"", "..", "../..", "../../.."};
    for (size_t i = 0; i < sizeof ups / sizeof ups[0]; i++) {
        size_t n = strlen(dir) + strlen(named) + 16;
        char *s = malloc(n);
        if (!s)
            return NULL;
        snprintf(s, n, "%s/%s%s%s", dir, ups[i], *ups[i] ? "/" : "", named);
        if (is_regular(s))
            return s;
        free(s);
    }
    return strdup(named);
}

int ko_report_search(const char *dir, const char *problem, const char *out,
                     const ko_report_progress *prog, ko_report_info *info,
                     char *err, size_t errlen)
{
    ko_report_info dummy;
    if (!info)
        info = &dummy;
    memset(info, 0, sizeof *info);
    char *runp = path_join(dir, "run.json"), *parp = path_join(dir, "pareto.csv");
    char *evp = path_join(dir, "evaluations.csv");
    char *binp = path_join(dir, "evaluations.bin");
    char *text = NULL, *probpath = NULL, **sets = NULL;
    size_t nsets_held = 0;
    front_row *rows = NULL;
    size_t nrows = 0;
    ko_cloud cl;
    memset(&cl, 0, sizeof cl);
    const char *cloud_from = NULL; /* the file the cloud was read from */
    struct stat lsb;
    long long *check_index = NULL;
    double *check_v = NULL;
    ko_problem *p = NULL;
    ko_design_ws *ws = NULL;
    ko_afile *af = NULL;
    int st = KO_ERR_NOMEM;
    if (!runp || !parp || !evp || !binp)
        goto done;
    if (ko_report_dir_kind(dir) != KO_REPORT_SEARCH) {
        snprintf(err, errlen,
                 "%s: not a search directory (no run.json or pareto.csv: "
                 "kneeopt optimize writes them)",
                 dir);
        st = KO_ERR_INPUT;
        goto done;
    }
    /* run.json: checked JSON, embedded whole; its problem file named */
    size_t len = 0;
    int errnum = 0;
    const char *verb = NULL;
    char why[256] = "";
    st = ko_infile_read(runp, 1u << 20, "a run record", &text, &len, &errnum,
                        &verb, why, sizeof why);
    if (st != KO_OK) {
        if (errnum)
            snprintf(err, errlen, "%s: cannot %s: %s", runp, verb,
                     strerror(errnum));
        else
            snprintf(err, errlen, "%s %s", runp, why);
        st = st == KO_ERR_NOMEM ? st : KO_ERR_INPUT;
        goto done;
    }
    size_t at = 0, b, e;
    if (ko_jscan_check(text, len, &at) != 0) {
        snprintf(err, errlen, "%s: damaged: not valid JSON at byte %zu", runp,
                 at);
        st = KO_ERR_PARSE;
        goto done;
    }
    char named[1024];
    if (ko_jscan_get(text, len, "problem", &b, &e) != 0 ||
        ko_jscan_string(text, b, e, named, sizeof named) != 0 || !*named) {
        snprintf(err, errlen, "%s: no \"problem\" (the problem file): not a "
                 "run record", runp);
        st = KO_ERR_PARSE;
        goto done;
    }
    probpath = problem ? strdup(problem) : find_problem(dir, named);
    if (!probpath) {
        st = KO_ERR_NOMEM;
        goto done;
    }
    if (ko_same_file(out, probpath)) {
        snprintf(err, errlen,
                 "%s is the problem file of the run (%s names it), which the "
                 "report would overwrite; name another file",
                 out, runp);
        st = KO_ERR_INPUT;
        goto done;
    }
    /* the --set overrides of the run (run.json's "sets"), applied again */
    size_t nsets = 0;
    if (ko_jscan_get(text, len, "sets", &b, &e) == 0) {
        size_t ib, ie;
        if (text[b] != '[') { /* [b, e) is the value, without spaces */
            snprintf(err, errlen,
                     "%s: \"sets\" is not an array of strings: not a run "
                     "record",
                     runp);
            st = KO_ERR_PARSE;
            goto done;
        }
        while (ko_jscan_item(text, b, e, nsets, &ib, &ie) == 0)
            nsets++;
        if (nsets && !(sets = calloc(nsets, sizeof *sets))) {
            st = KO_ERR_NOMEM;
            goto done;
        }
        for (size_t k = 0; k < nsets; k++) {
            ko_jscan_item(text, b, e, k, &ib, &ie);
            if (!(sets[k] = malloc(ie - ib + 1))) {
                st = KO_ERR_NOMEM;
                goto done;
            }
            nsets_held = k + 1;
            if (ko_jscan_string(text, ib, ie, sets[k], ie - ib + 1) != 0) {
                snprintf(err, errlen,
                         "%s: \"sets\" item %zu is not a string: not a run "
                         "record",
                         runp, k + 1);
                st = KO_ERR_PARSE;
                goto done;
            }
        }
    } else if (ko_jscan_get(text, len, "command", &b, &e) == 0 &&
               has_set_option(text + b, e - b)) {
        snprintf(info->note, sizeof info->note,
                 "the run was made with --set (see run.json's command), "
                 "which its run.json (an older kneeopt's) does not list: "
                 "curves and animation are of %s without them",
                 probpath);
    }
    if ((st = ko_problem_load(probpath, (const char *const *)sets, nsets, &p,
                              err, errlen)) != KO_OK) {
        if (!problem && !is_regular(probpath)) {
            snprintf(err, errlen,
                     "%s names the problem file %s, which is not found (from "
                     "here, nor from %s): give it with --problem FILE",
                     runp, named, dir);
        } else if (nsets && !strncmp(err, "--set ", 6)) {
            size_t l = strlen(err);
            snprintf(err + l, errlen - l, " (a --set of the run, from %s)",
                     runp);
        }
        st = st == KO_ERR_NOMEM ? st : KO_ERR_INPUT;
        goto done;
    }
    if (!p->design) {
        snprintf(err, errlen, "%s: no `design:` section: not the problem of a "
                 "search", probpath);
        st = KO_ERR_INPUT;
        goto done;
    }
    if (ko_jscan_get(text, len, "problem_hash", &b, &e) == 0) {
        char hash[64], mine[32];
        snprintf(mine, sizeof mine, "%016llx", p->hash);
        if (ko_jscan_string(text, b, e, hash, sizeof hash) == 0 &&
            strcmp(hash, mine) && !info->note[0])
            snprintf(info->note, sizeof info->note,
                     "%s has changed since the run (hash %s, the run's %s): "
                     "curves and animation are of the problem as it is now",
                     probpath, mine, hash);
    }
    if ((st = read_front(parp, p->design, &rows, &nrows, err, errlen)) !=
        KO_OK)
        goto done;
    ko_design_eval nominal;
    if ((st = ko_design_prepare(p, &nominal, err, errlen)) != KO_OK) {
        st = KO_ERR_INPUT;
        goto done;
    }
    /* the cloud: from evaluations.csv, or from the store when the run
     * kept none (a budget above 1,000,000, or --no-csv) */
    ko_cloud_init(&cl, p->design);
    if (is_regular(evp)) {
        cloud_from = evp;
        if ((st = read_cloud(evp, p->design, &cl, err, errlen)) != KO_OK)
            goto done;
        if (cl.cut && !info->note[0])
            snprintf(info->note, sizeof info->note,
                     "%s:%d: the last row is cut short (a run stopped while "
                     "writing it): left out of the sample",
                     evp, cl.cut);
    } else if (lstat(binp, &lsb) == 0 && !is_regular(binp)) {
        /* every run has its store: one that is not a file is damage, not
         * a run without the other evaluations */
        snprintf(err, errlen,
                 "%s: not a regular file (a directory, a device or a link to "
                 "nothing), where the run keeps its store: move it away to "
                 "report without the other evaluations",
                 binp);
        st = KO_ERR_INPUT;
        goto done;
    } else if (is_regular(binp)) {
        ko_cloud_run rj = {0};
        char rhash[64] = "";
        if (ko_jscan_get(text, len, "problem_hash", &b, &e) == 0 &&
            ko_jscan_string(text, b, e, rhash, sizeof rhash) == 0)
            rj.hash = rhash;
        char ralg[128] = "";
        if (ko_jscan_get(text, len, "algorithm", &b, &e) == 0 &&
            ko_jscan_string(text, b, e, ralg, sizeof ralg) == 0)
            rj.algorithm = ralg;
        if (ko_jscan_get(text, len, "seed", &b, &e) == 0) {
            rj.seed = strtoull(text + b, NULL, 10);
            rj.have_seed = 1;
        }
        if (ko_jscan_get(text, len, "budget", &b, &e) == 0)
            rj.budget = strtoull(text + b, NULL, 10);
        /* pareto.csv's designs, to check designs made again against */
        const int nv = p->design->nvars;
        check_index = malloc((nrows ? nrows : 1) * sizeof *check_index);
        check_v = malloc((nrows ? nrows : 1) * (size_t)nv * sizeof *check_v);
        if (!check_index || !check_v) {
            st = KO_ERR_NOMEM;
            goto done;
        }
        for (size_t k = 0; k < nrows; k++) {
            check_index[k] = rows[k].index;
            memcpy(check_v + k * (size_t)nv, rows[k].v,
                   (size_t)nv * sizeof *check_v);
        }
        rj.ncheck = nrows;
        rj.check_index = check_index;
        rj.check_v = check_v;
        ko_cloud_progress cp = {prog ? prog->fn : NULL,
                                prog ? prog->ctx : NULL};
        char note[sizeof info->note];
        cloud_from = binp;
        if ((st = ko_cloud_from_store(binp, p, &rj, &cl, &cp, note,
                                      sizeof note, err, errlen)) != KO_OK)
            goto done;
        if (note[0]) { /* after the note of a changed problem file */
            size_t n = strlen(info->note);
            snprintf(info->note + n, sizeof info->note - n, "%s%s",
                     n ? "; " : "", note);
        }
    }
    if ((st = ko_design_ws_create(p, &ws)) != KO_OK)
        goto done;
    if ((st = open_out(out, &af, err, errlen)) != KO_OK)
        goto done;
    FILE *f = ko_afile_stream(af);
    char title[256];
    snprintf(title, sizeof title, "kneeopt report: %s", p->name);
    page_begin(f, title);
    const ko_design_def *d = p->design;
    fputs("{\"kind\":\"search\",\"title\":", f);
    ko_report_json_str(f, title);
    fputs(",\"version\":", f);
    ko_report_json_str(f, KO_VERSION_STRING);
    fputs(",\"dir\":", f);
    ko_report_json_str(f, dir);
    fputs(",\"problem\":", f);
    ko_report_json_str(f, probpath);
    fputs(",\"note\":", f);
    ko_report_json_str(f, info->note);
    fputs(",\"run\":", f);
    json_raw(f, text, len);
    fputc(',', f);
    emit_design_def(f, p, &nominal);
    fputc(',', f);
    emit_columns(f, p->cls);
    fputc(',', f);
    size_t nshow = nrows > MAX_FRONT ? MAX_FRONT : nrows;
    const detail dt = detail_for(nshow + 1, p->nframes);
    emit_theta(f, p, &dt);
    fprintf(f, ",\"curve_stride\":%zu,\"anim_frames\":%zu", dt.cstride,
            dt.anim_max);
    fputs(",\"nominal\":", f);
    double nom[KO_MAX_DVARS];
    ko_design_nominal(p, nom);
    ko_design_eval ev;
    if ((st = design_run(f, p, ws, &dt, "nominal", -1, nom, &ev, err,
                         errlen)) !=
        KO_OK)
        goto done;
    fputs(",\"front\":[", f);
    size_t mismatch = 0;
    for (size_t i = 0; i < nshow; i++) {
        char label[64];
        snprintf(label, sizeof label, "design %lld", rows[i].index);
        if (i)
            fputc(',', f);
        if ((st = design_run(f, p, ws, &dt, label, rows[i].index, rows[i].v,
                             &ev, err, errlen)) != KO_OK)
            goto done;
        for (int j = 0; j < d->nobj; j++)
            if (!(fabs(ev.obj[j] - rows[i].o[j]) <=
                  1e-9 * (1.0 + fabs(rows[i].o[j]))))
                mismatch++;
        info->recomputed++;
    }
    fputs("],\"front_rows\":[", f);
    /* every row's objectives and variables as pareto.csv has them (the
     * points drawn) */
    for (size_t i = 0; i < nrows; i++) {
        fprintf(f, "%s[%lld", i ? "," : "", rows[i].index);
        for (int j = 0; j < d->nobj; j++) {
            fputc(',', f);
            jnum(f, rows[i].o[j], 0);
        }
        for (int j = 0; j < d->nvars; j++) {
            fputc(',', f);
            jnum(f, rows[i].v[j], 0);
        }
        fputc(']', f);
    }
    fputs("]", f);
    if (mismatch && !info->note[0])
        snprintf(info->note, sizeof info->note,
                 "%zu objective values of pareto.csv differ from a "
                 "re-evaluation with %s: the problem file may have changed "
                 "since the run",
                 mismatch, probpath);
    fputs(",\"note2\":", f);
    ko_report_json_str(f, mismatch ? info->note : "");
    fputs(",\"cloud_source\":", f);
    if (cloud_from)
        ko_report_json_str(f, cloud_from + strlen(dir) + 1);
    else
        fputs("null", f);
    fputs(",\"cloud\":", f);
    if (cloud_from) {
        fprintf(f,
                "{\"rows\":%zu,\"feasible_rows\":%zu,\"variables\":%s,"
                "\"feasible\":[",
                cl.nrows, cl.nfeas, cl.variables ? "true" : "false");
        emit_cloud_rows(f, &cl, 0);
        fputs("],\"infeasible\":[", f);
        emit_cloud_rows(f, &cl, 1);
        fputs("],\"counts\":{", f);
        int first = 1;
        for (int r = 1; r <= KO_DREASON_COUNT; r++)
            if (cl.counts[r]) {
                fprintf(f, "%s", first ? "" : ",");
                jkey(f, r < KO_DREASON_COUNT ? ko_dreason_token(r) : "other");
                fprintf(f, "%zu", cl.counts[r]);
                first = 0;
            }
        fputs("}}", f);
        info->cloud = cl.nf + cl.ni;
        snprintf(info->cloud_from, sizeof info->cloud_from, "%s",
                 cloud_from + strlen(dir) + 1);
    } else {
        fputs("null", f);
    }
    fputs("}", f);
    page_end(f);
    info->designs = nrows;
    st = close_out(af, out, info, err, errlen);
    af = NULL;
done:
    if (af)
        ko_afile_abort(af);
    ko_design_ws_destroy(ws);
    ko_problem_destroy(p);
    ko_cloud_free(&cl);
    free(check_index);
    free(check_v);
    free(rows);
    for (size_t k = 0; k < nsets_held; k++)
        free(sets[k]);
    free(sets);
    free(text);
    free(probpath);
    free(runp);
    free(parp);
    free(evp);
    free(binp);
    return st;
}

/* ------------------------------------------------------------ study */

/* One case file's theta and curve columns, written as a design. */
static int emit_case(FILE *f, const char *path, const char *label,
                     long long index, char *err, size_t errlen)
{
    ko_csvr r;
    int st = ko_csvr_open(&r, path, err, errlen), got;
    if (st != KO_OK)
        return KO_ERR_INPUT;
    if ((got = ko_csvr_next(&r, err, errlen)) <= 0) {
        if (!got)
            snprintf(err, errlen, "%s: empty file (no header)", path);
        ko_csvr_close(&r);
        return KO_ERR_PARSE;
    }
    int tc = ko_csvr_col(r.f, r.nf, "theta");
    int cc = ko_csvr_col(r.f, r.nf, "converged");
    int rc = ko_csvr_col(r.f, r.nf, "reason");
    int col[NCURVE];
    size_t nh = r.nf;
    for (int i = 0; i < NCURVE; i++)
        col[i] = ko_csvr_col(r.f, r.nf, curve_names[i]);
    if (tc < 0 || cc < 0) {
        snprintf(err, errlen, "%s:1: no column 'theta' or 'converged': not "
                 "a sweep's curves", path);
        ko_csvr_close(&r);
        return KO_ERR_PARSE;
    }
    double *val = NULL;
    size_t n = 0, cap = 0;
    char *fails = NULL;
    size_t flen = 0;
    FILE *fl = open_memstream(&fails, &flen);
    if (!fl) {
        ko_csvr_close(&r);
        return KO_ERR_NOMEM;
    }
    st = KO_OK;
    while ((got = ko_csvr_next(&r, err, errlen)) > 0) {
        if (r.nf != nh) {
            snprintf(err, errlen, "%s:%d: %zu fields, the header has %zu",
                     path, r.line, r.nf, nh);
            st = KO_ERR_PARSE;
            break;
        }
        double row[NCURVE + 1];
        int bad = ko_csvr_num(r.f[tc], &row[0]) || !isfinite(row[0]);
        for (int i = 0; i < NCURVE; i++)
            if (col[i] < 0)
                row[i + 1] = NAN;
            else
                bad |= ko_csvr_num(r.f[col[i]], &row[i + 1]);
        if (bad) {
            snprintf(err, errlen, "%s:%d: a field is not a number", path,
                     r.line);
            st = KO_ERR_PARSE;
            break;
        }
        int conv = !strcmp(r.f[cc], "1");
        if (!conv || (rc >= 0 && strcmp(r.f[rc], "ok"))) {
            fputs(ftell(fl) ? ",[" : "[", fl);
            jnum(fl, row[0], 8);
            fputc(',', fl);
            ko_report_json_str(fl, rc >= 0 ? r.f[rc] : "not_converged");
            fputs(",null]", fl);
        }
        if (!conv)
            for (int i = 1; i <= NCURVE; i++)
                row[i] = NAN;
        if (push(&val, &n, &cap, row, NCURVE + 1)) {
            st = KO_ERR_NOMEM;
            break;
        }
    }
    if (st == KO_OK && got < 0)
        st = KO_ERR_PARSE;
    fclose(fl);
    ko_csvr_close(&r);
    if (st == KO_OK) {
        fputs("{\"label\":", f);
        ko_report_json_str(f, label);
        fprintf(f, ",\"index\":%lld,\"theta\":[", index);
        for (size_t k = 0; k < n; k++) {
            if (k)
                fputc(',', f);
            jnum(f, val[k * (NCURVE + 1)], 8);
        }
        fputs("],\"c\":[", f);
        for (int i = 0; i < NCURVE; i++) {
            fputs(i ? ",[" : "[", f);
            for (size_t k = 0; k < n; k++) {
                if (k)
                    fputc(',', f);
                jnum(f, val[k * (NCURVE + 1) + 1 + i], 6);
            }
            fputc(']', f);
        }
        fputs("],\"fail\":[", f);
        if (fails)
            fputs(fails, f);
        fputs("],\"anim\":null}", f);
    }
    free(fails);
    free(val);
    return st;
}

int ko_report_study(const char *dir, const char *out, ko_report_info *info,
                    char *err, size_t errlen)
{
    ko_report_info dummy;
    if (!info)
        info = &dummy;
    memset(info, 0, sizeof *info);
    char *sum = path_join(dir, "summary.csv");
    ko_afile *af = NULL;
    ko_csvr r;
    memset(&r, 0, sizeof r);
    int st = KO_ERR_NOMEM, got;
    char **h = NULL;
    size_t nh = 0;
    if (!sum)
        goto done;
    if ((st = ko_csvr_open(&r, sum, err, errlen)) != KO_OK) {
        st = KO_ERR_INPUT;
        goto done;
    }
    if ((st = ko_csvr_header(&r, &h, &nh, err, errlen)) != KO_OK)
        goto done;
    int casec = ko_csvr_col(h, nh, "case"), filec = ko_csvr_col(h, nh, "file");
    int framesc = ko_csvr_col(h, nh, "frames");
    if (casec != 0 || filec < 0 || framesc < 1) {
        snprintf(err, errlen, "%s:1: not a study summary (its columns start "
                 "with case, the varied keys, frames; and it has file)", sum);
        st = KO_ERR_PARSE;
        goto done;
    }
    if ((st = open_out(out, &af, err, errlen)) != KO_OK)
        goto done;
    FILE *f = ko_afile_stream(af);
    const char *base = strrchr(dir, '/');
    char title[256];
    snprintf(title, sizeof title, "kneeopt study report: %s",
             base && base[1] ? base + 1 : dir);
    page_begin(f, title);
    fputs("{\"kind\":\"study\",\"title\":", f);
    ko_report_json_str(f, title);
    fputs(",\"version\":", f);
    ko_report_json_str(f, KO_VERSION_STRING);
    fputs(",\"dir\":", f);
    ko_report_json_str(f, dir);
    /* the varied keys: the columns between case and frames, values and
     * their offsets from the base */
    fputs(",\"keys\":[", f);
    int nk = 0;
    for (int i = 1; i < framesc; i++) {
        size_t l = strlen(h[i]);
        if (l > 7 && !strcmp(h[i] + l - 7, "_offset"))
            continue;
        fprintf(f, "%s", nk ? "," : "");
        ko_report_json_str(f, h[i]);
        nk++;
    }
    fputs("],\"summary_cols\":[", f);
    for (size_t i = 0; i < nh; i++) {
        if (i)
            fputc(',', f);
        ko_report_json_str(f, h[i]);
    }
    fputs("],\"cols\":[", f);
    for (int i = 0; i < NCURVE; i++) {
        fprintf(f, "%s{\"name\":", i ? "," : "");
        ko_report_json_str(f, curve_names[i]);
        fprintf(f, ",\"unit\":\"%s\"}", i == 0 ? "cm" : i == 3 ? "deg" : "N");
    }
    fputs("],\"cases\":[", f);
    size_t ncase = 0;
    while ((got = ko_csvr_next(&r, err, errlen)) > 0) {
        if (r.nf == 1 && !r.f[0][0])
            continue;
        if (r.nf != nh) {
            snprintf(err, errlen, "%s:%d: %zu fields, the header has %zu",
                     sum, r.line, r.nf, nh);
            st = KO_ERR_PARSE;
            goto done;
        }
        double x;
        if (ko_csvr_num(r.f[casec], &x) || !isfinite(x) || x < 0 ||
            x != floor(x)) {
            snprintf(err, errlen, "%s:%d: case: '%s' is not a case number",
                     sum, r.line, r.f[casec]);
            st = KO_ERR_PARSE;
            goto done;
        }
        const char *file = r.f[filec];
        if (!*file || strchr(file, '/') || !strcmp(file, "..")) {
            snprintf(err, errlen, "%s:%d: file: '%s' is not a case file of "
                     "this directory", sum, r.line, file);
            st = KO_ERR_PARSE;
            goto done;
        }
        fprintf(f, "%s{\"row\":[", ncase ? "," : "");
        for (size_t i = 0; i < nh; i++) {
            if (i)
                fputc(',', f);
            double v;
            if (i != (size_t)filec && !ko_csvr_num(r.f[i], &v))
                jnum(f, v, 0);
            else
                ko_report_json_str(f, r.f[i]);
        }
        fputs("],\"curves\":", f);
        char *cp = path_join(dir, file);
        char label[64];
        snprintf(label, sizeof label, "case %lld", (long long)x);
        if (!cp) {
            st = KO_ERR_NOMEM;
            goto done;
        }
        if (is_regular(cp)) {
            st = emit_case(f, cp, label, (long long)x, err, errlen);
        } else {
            fputs("null", f); /* a failed case keeps no file */
            st = KO_OK;
        }
        free(cp);
        if (st != KO_OK)
            goto done;
        fputc('}', f);
        ncase++;
    }
    if (got < 0) {
        st = KO_ERR_PARSE;
        goto done;
    }
    fputs("]}", f);
    page_end(f);
    info->designs = ncase;
    st = close_out(af, out, info, err, errlen);
    af = NULL;
done:
    if (af)
        ko_afile_abort(af);
    ko_csvr_header_free(h, nh);
    ko_csvr_close(&r);
    free(sum);
    return st;
}

/* ------------------------------------------------------------ animate */

int ko_report_animate(ko_problem *p, const double *v,
                      const ko_design_eval *e, const ko_frame *frames,
                      const ko_model *m, const char *title, const char *out,
                      ko_report_info *info, char *err, size_t errlen)
{
    ko_report_info dummy;
    if (!info)
        info = &dummy;
    memset(info, 0, sizeof *info);
    if (p->cls != ko_hinged_class() && p->cls != ko_natural_class()) {
        snprintf(err, errlen, "%s: model %s: the animation draws the hinged "
                 "and natural models only", p->path, p->cls->name);
        return KO_ERR_INPUT;
    }
    const int design = p->design && v && e;
    ko_afile *af = NULL;
    int st;
    if ((st = open_out(out, &af, err, errlen)) != KO_OK)
        return st;
    FILE *f = ko_afile_stream(af);
    page_begin(f, title);
    fputs("{\"kind\":\"animate\",\"title\":", f);
    ko_report_json_str(f, title);
    fputs(",\"version\":", f);
    ko_report_json_str(f, KO_VERSION_STRING);
    fputs(",\"problem\":", f);
    ko_report_json_str(f, p->path);
    fputc(',', f);
    emit_columns(f, p->cls);
    fputc(',', f);
    emit_theta(f, p, &full_detail);
    if (design) {
        fputc(',', f);
        emit_design_def(f, p, NULL);
    }
    fputs(",\"nominal\":", f);
    if ((st = emit_design(f, p, title, -1, design ? v : NULL,
                          design ? e->obj : NULL, design ? e : NULL, frames,
                          m, &full_detail)) != KO_OK) {
        ko_afile_abort(af);
        return st;
    }
    fputs("}", f);
    page_end(f);
    info->designs = 1;
    return close_out(af, out, info, err, errlen);
}
