/* study_out.c - a study's CSV files (its pictures: plot/study_plot.c). */
#include "io/study_out.h"
#include "io/atomic.h"
#include "io/outdir.h"
#include "io/csv.h"
#include "io/frames.h"
#include "kneeopt/status.h"

#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static void case_file(size_t i, char *buf, size_t len)
{
    snprintf(buf, len, "case_%03zu.csv", i);
}

/* Whether name is one a study writes; *icase = NNN of case_NNN.csv (else
 * SIZE_MAX). */
static int study_file(const char *name, size_t *icase)
{
    static const char *const fixed[] = {"summary.csv", "curves.svg",
                                        "heatmap_ma_eff.svg",
                                        "heatmap_ma_eff_thesis.svg"};
    unsigned long long k;
    char tail[8];
    int n = 0;
    *icase = (size_t)-1;
    for (size_t i = 0; i < sizeof fixed / sizeof fixed[0]; i++)
        if (!strcmp(name, fixed[i]))
            return 1;
    if (sscanf(name, "case_%3llu%n", &k, &n) == 1 && n == 8 &&
        sscanf(name + n, "%7s", tail) == 1 && !strcmp(tail, ".csv")) {
        *icase = (size_t)k;
        return 1;
    }
    if (sscanf(name, "case_%llu%7s", &k, tail) == 2 && !strcmp(tail, ".csv") &&
        k >= 1000) {
        *icase = (size_t)k; /* more than 999 cases: wider numbers */
        return 1;
    }
    return 0;
}

int ko_study_claim_dir(const ko_problem *p, const char *dir, char *err,
                       size_t errlen)
{
    ko_outdir_remove_orphans(dir, NULL);
    DIR *d = opendir(dir);
    if (!d) {
        snprintf(err, errlen, "cannot read directory %s", dir);
        return KO_ERR_IO;
    }
    size_t dl = strlen(dir);
    char *path = malloc(dl + 300), other[256] = "";
    int own = 0, st = KO_OK;
    struct dirent *e;
    if (!path) {
        closedir(d);
        return KO_ERR_NOMEM;
    }
    while (st == KO_OK && (e = readdir(d)) != NULL) {
        size_t k;
        if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..") ||
            !strcmp(e->d_name, KO_OUTDIR_LOCK_NAME))
            continue;
        snprintf(path, dl + 300, "%s/%s", dir, e->d_name);
        if (!study_file(e->d_name, &k)) {
            if (!other[0])
                snprintf(other, sizeof other, "%s", e->d_name);
            continue;
        }
        /* the study writes its files in place: a FIFO would block it,
         * a link send the writes elsewhere (as a search refuses them) */
        struct stat sb;
        if (lstat(path, &sb) == 0 && !S_ISREG(sb.st_mode)) {
            snprintf(err, errlen,
                     "%s is %s; a study writes only regular files there and "
                     "follows no links: move it away or choose another "
                     "directory",
                     path,
                     ko_file_kind(sb.st_mode));
            st = KO_ERR_INPUT;
            break;
        }
        if (ko_same_file(path, p->path)) {
            snprintf(err, errlen,
                     "%s: the problem file is where this study writes its "
                     "output (%s); choose another output directory",
                     p->path, path);
            st = KO_ERR_INPUT;
        }
        if (!strcmp(e->d_name, "summary.csv")) {
            /* a study's own: its header, as ko_study_write_summary
             * writes it */
            own = ko_file_starts_with(path, KO_STUDY_SUMMARY_HEAD);
        }
    }
    closedir(d);
    free(path);
    if (st == KO_OK && !own && other[0]) {
        snprintf(err, errlen,
                 "%s is not empty (it holds %s) and holds no study: a study "
                 "writes into an empty directory or one of an earlier "
                 "study; choose another directory",
                 dir, other);
        st = KO_ERR_INPUT;
    }
    return st;
}

/* After a study is written: removes the files of an earlier one that this
 * one did not write: cases from ncases on, the plots not drawn. */
static void remove_stale(const char *dir, size_t ncases, int plot, int heat)
{
    DIR *d = opendir(dir);
    size_t dl = strlen(dir);
    char *path = malloc(dl + 300);
    struct dirent *e;
    while (d && path && (e = readdir(d)) != NULL) {
        size_t k;
        if (!study_file(e->d_name, &k))
            continue;
        int stale = k != (size_t)-1
                        ? k >= ncases
                        : (!strcmp(e->d_name, "curves.svg") && !plot) ||
                              (!strncmp(e->d_name, "heatmap_", 8) && !heat);
        if (stale) {
            snprintf(path, dl + 300, "%s/%s", dir, e->d_name);
            unlink(path);
        }
    }
    if (d)
        closedir(d);
    free(path);
}

int ko_study_write_summary(FILE *fp, const ko_problem *p,
                           const ko_study_result *r)
{
    const ko_study_def *s = &p->study;
    ko_csv c;
    ko_csv_init(&c, fp, 10);
    ko_csv_row_begin(&c);
    ko_csv_field_str(&c, "case");
    for (int a = 0; a < s->naxes; a++) {
        char k[KO_KEY_MAX + 16];
        ko_csv_field_str(&c, s->axes[a].key);
        snprintf(k, sizeof k, "%s_offset", s->axes[a].key);
        ko_csv_field_str(&c, k);
    }
    static const char *const cols[] = {"frames",
                                       "converged",
                                       "first_failed_theta",
                                       "Fr_start",
                                       "Fr_start_change_pct",
                                       "Fr_max",
                                       "Fr_mean",
                                       "ma_eff_mean",
                                       "ma_eff_max",
                                       "ma_eff_peak_theta",
                                       "ma_eff_thesis_max",
                                       "ma_eff_thesis_peak_theta",
                                       "file",
                                       "error"};
    for (size_t i = 0; i + 2 < sizeof cols / sizeof cols[0]; i++)
        ko_csv_field_str(&c, cols[i]);
    static const char *const q[3] = {"Fr", "ma_eff", "ma_eff_thesis"};
    for (size_t a = 0; a < s->nangles; a++)
        for (int j = 0; j < 3; j++) {
            char k[64];
            snprintf(k, sizeof k, "%s_at_%g", q[j], s->angles[a]);
            ko_csv_field_str(&c, k);
        }
    ko_csv_field_str(&c, cols[sizeof cols / sizeof cols[0] - 2]);
    ko_csv_field_str(&c, cols[sizeof cols / sizeof cols[0] - 1]);
    ko_csv_row_end(&c);
    for (size_t i = 0; i < r->ncases; i++) {
        const ko_study_case *k = &r->cases[i];
        const ko_case_summary *m = &k->summary;
        char f[32];
        ko_csv_row_begin(&c);
        ko_csv_field_int(&c, (long long)i);
        for (int a = 0; a < s->naxes; a++) {
            /* the varied values exactly, so that a case can be re-run with
             * --set and give the same numbers */
            ko_csv_field_num(&c, k->values[a], KO_CSV_DIGITS_EXACT);
            ko_csv_field_num(&c, k->offsets[a], 10);
        }
        ko_csv_field_int(&c, (long long)r->nframes);
        ko_csv_field_int(&c, (long long)m->nconverged);
        ko_csv_field_num(&c, m->first_failed_theta, 0);
        ko_csv_field_num(&c, m->fr_start, 0);
        ko_csv_field_num(&c, m->fr_start_change_pct, 0);
        ko_csv_field_num(&c, m->fr_max, 0);
        ko_csv_field_num(&c, m->fr_mean, 0);
        ko_csv_field_num(&c, m->ma_eff_mean, 0);
        ko_csv_field_num(&c, m->ma_eff_max, 0);
        ko_csv_field_num(&c, m->ma_eff_peak_theta, 0);
        ko_csv_field_num(&c, m->ma_thesis_max, 0);
        ko_csv_field_num(&c, m->ma_thesis_peak_theta, 0);
        for (size_t an = 0; an < s->nangles; an++)
            for (int j = 0; j < 3; j++)
                ko_csv_field_num(&c, m->at[an][j], 0);
        case_file(i, f, sizeof f);
        ko_csv_field_str(&c, f);
        ko_csv_field_str(&c, k->status == KO_OK ? "" : k->err);
        ko_csv_row_end(&c);
    }
    return c.status;
}

static int write_one(const char *path, int (*fn)(FILE *, const void *),
                     const void *arg, char *err, size_t errlen)
{
    ko_afile *f = NULL;
    int st = ko_afile_open(path, &f, err, errlen);
    if (st != KO_OK)
        return st;
    st = fn(ko_afile_stream(f), arg);
    if (st != KO_OK) {
        ko_afile_abort(f);
        snprintf(err, errlen, "%s: write failed", path);
        return st;
    }
    return ko_afile_commit(f, err, errlen);
}

typedef struct case_arg {
    const ko_problem *p;
    const ko_study_case *c;
    size_t n;
} case_arg;

static int write_case(FILE *fp, const void *arg)
{
    const case_arg *a = arg;
    return ko_frames_write_csv(fp, a->p->cls, a->c->frames, a->n);
}

typedef struct sum_arg {
    const ko_problem *p;
    const ko_study_result *r;
} sum_arg;

static int write_sum(FILE *fp, const void *arg)
{
    const sum_arg *a = arg;
    return ko_study_write_summary(fp, a->p, a->r);
}

int ko_study_write(const ko_problem *p, const ko_study_result *r,
                   const char *dir, int plot, char *err, size_t errlen)
{
    size_t dl = strlen(dir);
    char *path = malloc(dl + 64);
    int st;
    if (!path)
        return KO_ERR_NOMEM;
    st = ko_mkdir_p(dir, err, errlen);
    for (size_t i = 0; st == KO_OK && i < r->ncases; i++) {
        char f[32];
        case_file(i, f, sizeof f);
        snprintf(path, dl + 64, "%s/%s", dir, f);
        case_arg a = {p, &r->cases[i], r->nframes};
        st = write_one(path, write_case, &a, err, errlen);
    }
    if (st == KO_OK) {
        snprintf(path, dl + 64, "%s/summary.csv", dir);
        sum_arg a = {p, r};
        st = write_one(path, write_sum, &a, err, errlen);
    }
    const int heat = plot && p->study.naxes == 2 && p->study.nangles > 0;
    if (st == KO_OK)
        remove_stale(dir, r->ncases, plot, heat);
    free(path);
    return st;
}
