/*
 * search.c - design-space searches: propose, evaluate in batches, keep the
 * Pareto archive, log every evaluation, resume after a crash.
 *
 * Where the designs come from is a proposer (search/proposer.h): a
 * sampler, NLopt subproblems or an Ipopt chain.  Determinism: a proposer's
 * designs depend only on the problem, its options and the results of its
 * earlier batches; evaluations are pure functions of the design; the
 * archive is a set with ties broken by index.  So the front depends only
 * on which designs were evaluated, not on thread counts, batch sizes or
 * interruptions.
 *
 * The record of a run is the evaluation store (evaluations.bin,
 * search/store.h): checksummed binary blocks, one per batch, every number
 * bit for bit, about 38 bytes a design on the hinged design problem.  A
 * writer thread encodes each batch (and formats evaluations.csv, when the
 * run keeps it) while the workers evaluate the next, and pushes it to the
 * kernel; the store is synced to disk every few seconds.  After a kill -9
 * its last block may be cut: --resume drops it and re-evaluates from
 * there.  A damaged block before the end stops the resume (exit 2) with
 * its file and block, unless --truncate-damaged cuts the store there.
 */
#include "kneeopt/search.h"
#include "search/proposer.h"
#include "kneeopt/archive.h"
#include "kneeopt/status.h"
#include "kneeopt/version.h"
#include "io/atomic.h"
#include "io/outdir.h"
#include "io/csv.h"
#include "io/json.h"
#include "io/frames.h"
#include "io/clock.h"
#include "search/store.h"

#include <dirent.h>
#include <errno.h>
#include <pthread.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#define LOG_MAGIC "# kneeopt evaluation store v2"
enum { SAMPLE_MAX = 4000 }; /* front.svg's feasible designs drawn */

typedef struct run {
    ko_problem *p;
    const ko_design_def *d;
    const ko_search_opts *o;
    const ko_proposer_class *pc;
    void *prop;
    ko_prop_env env;
    double *all;    /* every logged design, when the proposer cannot
                       make one again (pc->design_at NULL) */
    size_t all_cap; /* designs room in all */
    ko_archive *archive;
    ko_evaluator *ev;
    ko_design_eval nominal;
    double ref_min[KO_MAX_OBJ]; /* reference point, minimisation space */
    uint64_t total, done, feasible;
    uint64_t resumed_from; /* designs read back from the store */
    ko_store_layout layout;
    ko_store_dict dict; /* the store's detail texts */
    int csv;            /* 1: keep evaluations.csv */
    /* front.svg's sample of the feasible designs (first two objectives),
     * kept here rather than read back from the store at the end: every
     * stride-th feasible design in order; when it fills, every other one
     * is dropped and the stride doubles.  It depends only on the order of
     * the designs, so a resumed run (whose replay takes the stored ones
     * in order) draws the same sample as an uninterrupted one. */
    double *sample; /* SAMPLE_MAX pairs */
    size_t nsample;
    uint64_t sample_stride, feasible_seen;
    uint64_t infeasible[KO_DREASON_COUNT]; /* designs per ko_dreason */
    double t0;           /* ko_now() at the start of this process */
    uint64_t start_done; /* r->done when the loop started */
    char *dir;
    char path[1024];
    char *err;
    size_t errlen;
} run;

static const char *dpath(run *r, const char *name)
{
    snprintf(r->path, sizeof r->path, "%s/%s", r->dir, name);
    return r->path;
}

/* Design i (of the store) in the problem's units. */
static int design_point(const run *r, uint64_t i, double *v)
{
    if (r->pc->design_at)
        return r->pc->design_at(r->prop, i, v);
    if (i >= r->done)
        return KO_ERR_ARG;
    memcpy(v, r->all + i * (size_t)r->d->nvars,
           (size_t)r->d->nvars * sizeof *v);
    return KO_OK;
}

static int core_design_of(void *core, uint64_t id, double *v)
{
    return design_point(core, id, v);
}

/* Keeps design index r->done in memory (when the proposer cannot make it
 * again); call before r->done++. */
static int remember(run *r, const double *v)
{
    if (r->pc->design_at)
        return KO_OK;
    size_t nv = (size_t)r->d->nvars;
    if (r->done >= r->all_cap) {
        size_t cap = r->all_cap ? 2 * r->all_cap : 1024;
        double *a = realloc(r->all, cap * nv * sizeof *a);
        if (!a)
            return KO_ERR_NOMEM;
        r->all = a;
        r->all_cap = cap;
    }
    memcpy(r->all + r->done * nv, v, nv * sizeof *v);
    return KO_OK;
}

static void fingerprint(const run *r, char *buf, size_t len)
{
    /* a budget that does not change the designs (Sobol) is left out, so
     * that --resume --budget N can extend the run */
    char budget[48] = "";
    if (!r->pc->extendable || !r->pc->extendable(r->prop))
        snprintf(budget, sizeof budget, "budget=%llu ",
                 (unsigned long long)r->o->budget);
    int n = snprintf(buf, len,
                     "%s version=%s problem_hash=%016llx algorithm=%s "
                     "seed=%llu %snvars=%d nobj=%d",
                     LOG_MAGIC, KO_VERSION_STRING, r->p->hash,
                     r->pc->name(r->prop), (unsigned long long)r->o->seed,
                     budget, r->d->nvars, r->d->nobj);
    /* the options change the designs proposed: they are part of it, in a
     * canonical form (the last of a key, keys in order, numbers as
     * numbers), so that a resume may give them in another order or
     * spelling (1e-2 for 0.01) */
    const char *const *op = r->o->options;
    int no = r->o->noptions,
        *order = malloc((size_t)(no > 0 ? no : 1) * sizeof *order);
    int nk = 0;
    for (int i = no - 1; order && i >= 0; i--) { /* the last of each key */
        size_t kl = strcspn(op[i], "=");
        int seen = 0;
        for (int j = 0; j < nk && !seen; j++)
            seen = strcspn(op[order[j]], "=") == kl &&
                   !strncmp(op[order[j]], op[i], kl);
        if (!seen)
            order[nk++] = i;
    }
    for (int a = 1; order && a < nk; a++) /* by key (insertion sort) */
        for (int b = a; b > 0 && strcmp(op[order[b]], op[order[b - 1]]) < 0;
             b--) {
            int t = order[b];
            order[b] = order[b - 1];
            order[b - 1] = t;
        }
    for (int k = 0; order && k < nk && n > 0 && (size_t)n < len; k++) {
        const char *kv = op[order[k]], *val = strchr(kv, '=');
        size_t kl = val ? (size_t)(val - kv) : strlen(kv);
        char *end;
        double x = val ? strtod(val + 1, &end) : 0.0;
        if (val && end != val + 1 && !*end && isfinite(x))
            n += snprintf(buf + n, len - (size_t)n, " opt:%.*s=%.17g", (int)kl,
                          kv, x);
        else
            n += snprintf(buf + n, len - (size_t)n, " opt:%s", kv);
    }
    free(order);
}

static void write_header(const run *r, ko_csv *c)
{
    ko_csv_row_begin(c);
    ko_csv_field_str(c, "index");
    for (int j = 0; j < r->d->nvars; j++)
        ko_csv_field_str(c, r->d->vars[j].key);
    ko_csv_field_str(c, "feasible");
    ko_csv_field_str(c, "reason");
    for (int j = 0; j < r->d->nobj; j++)
        ko_csv_field_str(c, r->d->obj[j].name);
    for (int j = 0; j < r->d->ncons; j++)
        ko_csv_field_str(c, r->d->cons_names[j]);
    ko_csv_field_str(c, "frames_converged");
    ko_csv_field_str(c, "detail");
    ko_csv_row_end(c);
}

static void write_row(const run *r, ko_csv *c, uint64_t index, const double *v,
                      const ko_design_eval *e)
{
    ko_csv_row_begin(c);
    ko_csv_field_int(c, (long long)index);
    for (int j = 0; j < r->d->nvars; j++)
        ko_csv_field_num(c, v[j], KO_CSV_DIGITS_EXACT);
    ko_csv_field_int(c, e->feasible);
    ko_csv_field_str(c, ko_dreason_token(e->reason));
    for (int j = 0; j < r->d->nobj; j++)
        ko_csv_field_num(c, e->obj[j], KO_CSV_DIGITS_EXACT);
    for (int j = 0; j < r->d->ncons; j++)
        ko_csv_field_num(c, e->cons[j], KO_CSV_DIGITS_EXACT);
    ko_csv_field_int(c, (long long)e->nconverged);
    ko_csv_field_str(c, e->detail);
    ko_csv_row_end(c);
}

static int archive_add(run *r, uint64_t index, const double *obj)
{
    double f[KO_MAX_OBJ];
    int entered;
    for (int j = 0; j < r->d->nobj; j++)
        f[j] = ko_design_min_value(r->d, j, obj[j]);
    return ko_archive_add(r->archive, f, index, &entered);
}

static double hypervolume(const run *r)
{
    if (r->d->nobj != 2)
        return NAN;
    size_t n = ko_archive_size(r->archive);
    double *f = malloc((n ? n : 1) * 2 * sizeof *f);
    if (!f)
        return NAN;
    for (size_t k = 0; k < n; k++) {
        const double *fk;
        uint64_t id;
        ko_archive_get(r->archive, k, &fk, &id);
        f[2 * k] = fk[0];
        f[2 * k + 1] = fk[1];
    }
    double hv = ko_hypervolume_2d(f, n, r->ref_min);
    free(f);
    return hv;
}

/* A feasible design into front.svg's sample (see run.sample). */
static void sample_add(run *r, const double *obj)
{
    if (!r->sample || r->d->nobj < 2)
        return;
    if (r->feasible_seen++ % r->sample_stride != 0)
        return;
    if (r->nsample == SAMPLE_MAX) {
        for (size_t k = 0; 2 * k < SAMPLE_MAX; k++) {
            r->sample[2 * k] = r->sample[4 * k];
            r->sample[2 * k + 1] = r->sample[4 * k + 1];
        }
        r->nsample = SAMPLE_MAX / 2;
        r->sample_stride *= 2;
        if ((r->feasible_seen - 1) % r->sample_stride != 0)
            return;
    }
    r->sample[2 * r->nsample] = obj[0];
    r->sample[2 * r->nsample + 1] = obj[1];
    r->nsample++;
}

/* Takes a design into the run: remembered, counted, archived. */
static int take(run *r, const double *v, int feasible, int reason,
                const double *obj)
{
    int st = remember(r, v);
    if (st == KO_OK && feasible) {
        st = archive_add(r, r->done, obj);
        r->feasible++;
        sample_add(r, obj);
    } else if (st == KO_OK && reason > 0 && reason < KO_DREASON_COUNT) {
        r->infeasible[reason]++;
    }
    if (st == KO_OK)
        r->done++;
    return st;
}

/* A logged row read back: its design, feasibility and objectives. */
typedef struct logged {
    double v[KO_MAX_DVARS];
    int feasible;
    int reason; /* ko_dreason, for the counts per reason */
    double obj[KO_MAX_OBJ];
} logged;

/* Where a store read back ends: the last block that closes what it
 * holds (a batch; for a proposer with rounds, a round's last marker). */
typedef struct good_point {
    int repaired;     /* --truncate-damaged cut a damaged store here */
    long long end;    /* bytes */
    uint64_t csv_len; /* evaluations.csv's length there */
    size_t ndict;     /* detail texts before it */
} good_point;

/* 1 if the fingerprint text p[0, n) names a budget. */
static int memmem_budget(const unsigned char *p, size_t n)
{
    static const char key[] = " budget=";
    for (size_t i = 0; i + sizeof key - 1 <= n; i++)
        if (!memcmp(p + i, key, sizeof key - 1))
            return 1;
    return 0;
}

/* The message for a damaged store: what and where, and the repair. */
static int damage(run *r, const char *path, const char *what,
                  const good_point *g)
{
    snprintf(r->err, r->errlen,
             "--resume: %s\n  the store is damaged before its end, so it "
             "cannot be trusted past it.  Its first %llu designs (%lld "
             "bytes) are sound: to keep them and evaluate the rest again, "
             "run the same command with --resume --truncate-damaged (or "
             "move %s away and start afresh)",
             what, (unsigned long long)r->done, g->end, path);
    return KO_ERR_INPUT;
}

/* Reads the store for --resume: checks its fingerprint and every block,
 * rebuilds the archive from its rows (for a proposer with rounds: the
 * rows up to its last closed round) and says where it ends soundly in
 * *g.  Returns KO_OK, 1 (no store, or killed before its first block: start
 * afresh), or a status with a message. */
static int resume_store(run *r, good_point *g)
{
    const char *path = dpath(r, KO_STORE_FILE);
    char pathc[1024];
    snprintf(pathc, sizeof pathc, "%s", path);
    ko_store_reader *rd;
    char want[4096], why[256], what[1400];
    int st = ko_store_reader_open(pathc, &rd, what, sizeof what);
    if (st != KO_OK) {
        if (st != 1)
            snprintf(r->err, r->errlen, "--resume: %s", what);
        return st;
    }
    size_t npend = 0, pcap = 0;
    logged *pend = NULL; /* rows of the round not yet closed by a marker */
    char **marks = NULL; /* its marker lines so far */
    size_t nmarks = 0;
    int torn = 0, header = 0;
    ko_store_block b;
    memset(g, 0, sizeof *g);
    fingerprint(r, want, sizeof want);
    while (st == KO_OK) {
        int got = ko_store_read(rd, &b, &torn, what, sizeof what);
        if (got == 0)
            break;
        if (got == KO_ERR_INPUT) {
            if (r->o->truncate_damaged) {
                st = 2; /* cut at the last good point below */
                break;
            }
            st = damage(r, pathc, what, g);
            break;
        }
        if (got < 0) {
            snprintf(r->err, r->errlen, "--resume: %s", what);
            st = got;
            break;
        }
        if (b.number == 0 || b.type == KO_STORE_FINGERPRINT) {
            size_t fl = strnlen((const char *)b.payload, b.len);
            const char *nl = memchr(b.payload, '\n', b.len);
            if (nl)
                fl = (size_t)(nl - (const char *)b.payload);
            if (b.number != 0 || b.type != KO_STORE_FINGERPRINT) {
                /* a second fingerprint is damage past the sound part, as
                 * any other bad block (--truncate-damaged cuts it off);
                 * a first block that is none leaves nothing sound */
                snprintf(what, sizeof what, "%s: block %llu: %s", pathc,
                         (unsigned long long)b.number,
                         b.number ? "a second fingerprint block"
                                  : "the first block is no fingerprint");
                st = b.number && r->o->truncate_damaged
                         ? 2
                         : damage(r, pathc, what, g);
                break;
            }
            if (fl != strlen(want) || memcmp(b.payload, want, fl)) {
                snprintf(r->err, r->errlen,
                         "--resume: %s: the store was written for another "
                         "problem, other options or another version of "
                         "kneeopt\n  store: %.*s\n  this:  %s%s",
                         pathc, (int)(fl < 2000 ? fl : 2000),
                         (const char *)b.payload, want,
                         memmem_budget(b.payload, fl)
                             ? "\n(a grid's or Latin hypercube's designs "
                               "depend on --budget: resume it with its "
                               "own; a sobol run may be extended with a "
                               "larger one)"
                             : "");
                st = KO_ERR_INPUT;
                break;
            }
            header = 1;
            g->end = b.end;
            g->csv_len = b.csv_len;
            continue;
        }
        if (b.type == KO_STORE_DETAIL) {
            if (b.first != r->dict.n + 1 ||
                (st = ko_store_texts(&b, &r->dict)) == KO_ERR_INPUT) {
                snprintf(what, sizeof what,
                         "%s: block %llu: detail texts %llu.. out of order, "
                         "not as many as it says or not inflating",
                         pathc, (unsigned long long)b.number,
                         (unsigned long long)b.first);
                st = r->o->truncate_damaged ? 2 : damage(r, pathc, what, g);
                break;
            }
            continue;
        }
        if (b.type == KO_STORE_MARKER) {
            /* a round's markers; the round counts once its closing
             * "... end" line is read: its rows, then its markers */
            if (!r->pc->rounds || !r->pc->restore) {
                snprintf(r->err, r->errlen,
                         "--resume: %s: block %llu: a round marker in the "
                         "store of a search without rounds",
                         pathc, (unsigned long long)b.number);
                st = KO_ERR_INPUT;
                break;
            }
            int closed = 0;
            const char *s = (const char *)b.payload, *e = s + b.len;
            while (s < e && st == KO_OK) {
                const char *nl = memchr(s, '\n', (size_t)(e - s));
                size_t ll = nl ? (size_t)(nl - s) : (size_t)(e - s);
                char *copy = malloc(ll + 1);
                char **nm = realloc(marks, (nmarks + 1) * sizeof *nm);
                if (!copy || !nm) {
                    free(copy);
                    if (nm)
                        marks = nm;
                    st = KO_ERR_NOMEM;
                    break;
                }
                memcpy(copy, s, ll);
                copy[ll] = '\0';
                marks = nm;
                marks[nmarks++] = copy;
                closed = ll >= 4 && !memcmp(s + ll - 4, " end", 4);
                s += ll + (nl != NULL);
            }
            if (st != KO_OK || !closed)
                continue;
            uint64_t claimed = 0;
            for (size_t k = 0; k < npend && st == KO_OK; k++)
                st = take(r, pend[k].v, pend[k].feasible, pend[k].reason,
                          pend[k].obj);
            for (size_t k = 0; k < nmarks && st == KO_OK; k++)
                if ((st = r->pc->restore(r->prop, marks[k], &claimed)) != KO_OK)
                    snprintf(r->err, r->errlen,
                             "--resume: %s: block %llu: a marker this run "
                             "did not write: %.80s",
                             pathc, (unsigned long long)b.number, marks[k]);
            if (st == KO_OK && claimed != npend) {
                snprintf(r->err, r->errlen,
                         "--resume: %s: block %llu: this round stored %zu "
                         "designs but its markers say %llu: the store was "
                         "edited or damaged",
                         pathc, (unsigned long long)b.number, npend,
                         (unsigned long long)claimed);
                st = KO_ERR_INPUT;
            }
            npend = 0;
            for (size_t k = 0; k < nmarks; k++)
                free(marks[k]);
            nmarks = 0;
            g->end = b.end;
            g->csv_len = b.csv_len;
            g->ndict = r->dict.n;
            continue;
        }
        /* rows */
        uint64_t expect = r->done + npend;
        if (b.first != expect) {
            snprintf(what, sizeof what,
                     "%s: block %llu holds designs from %llu; expected %llu",
                     pathc, (unsigned long long)b.number,
                     (unsigned long long)b.first, (unsigned long long)expect);
            st = r->o->truncate_damaged ? 2 : damage(r, pathc, what, g);
            break;
        }
        if (r->pc->design_at && b.rows && b.first + b.rows > r->total) {
            snprintf(r->err, r->errlen,
                     "--resume: %s: the store holds design %llu, more than "
                     "--budget %llu: give a budget of at least the designs "
                     "stored (a run is extended, never cut)",
                     pathc, (unsigned long long)(b.first + b.rows - 1),
                     (unsigned long long)r->o->budget);
            st = KO_ERR_INPUT;
            break;
        }
        /* the rows wait until the whole block is checked (and, for a
         * proposer with rounds, until the round is closed) */
        ko_store_cursor pos;
        ko_store_cursor_init(&pos);
        for (uint32_t k = 0; k < b.rows && st == KO_OK; k++) {
            ko_design_eval e;
            uint64_t idx = b.first + k;
            if (npend == pcap) {
                pcap = pcap ? 2 * pcap : 1024;
                logged *np = realloc(pend, pcap * sizeof *np);
                if (!np) {
                    st = KO_ERR_NOMEM;
                    break;
                }
                pend = np;
            }
            logged *row = &pend[npend];
            if (ko_store_row(&b, &pos, &r->layout, &r->dict, row->v, &e, why,
                             sizeof why) != KO_OK) {
                snprintf(what, sizeof what,
                         "%s: block %llu (at byte %lld), design %llu: %s",
                         pathc, (unsigned long long)b.number, b.offset,
                         (unsigned long long)idx, why);
                st = 2;
                break;
            }
            /* (a proposer that makes its designs again from their index
             * keeps none in memory: row->v is not needed then; the
             * fingerprint has made sure it is the same sequence) */
            row->feasible = e.feasible;
            row->reason = e.reason;
            memcpy(row->obj, e.obj, sizeof row->obj);
            npend++;
        }
        if (st == KO_OK && pos.pos != b.len) {
            snprintf(what, sizeof what,
                     "%s: block %llu (at byte %lld): %u bytes after its "
                     "%u rows",
                     pathc, (unsigned long long)b.number, b.offset,
                     b.len - (unsigned)pos.pos, b.rows);
            st = 2;
        }
        if (st == 2) {
            /* its checksum holds but its rows do not: nothing of it (or
             * of its open round) was taken */
            if (!r->o->truncate_damaged)
                st = damage(r, pathc, what, g);
            break;
        }
        if (st == KO_OK && !r->pc->rounds) {
            for (size_t k = 0; k < npend && st == KO_OK; k++)
                st = take(r, pend[k].v, pend[k].feasible, pend[k].reason,
                          pend[k].obj);
            npend = 0;
            g->end = b.end;
            g->csv_len = b.csv_len;
            g->ndict = r->dict.n;
        }
    }
    if (st == 2) { /* --truncate-damaged: cut at the last good point */
        st = KO_OK;
        g->repaired = 1;
    }
    ko_store_reader_close(rd);
    free(pend);
    for (size_t k = 0; k < nmarks; k++)
        free(marks[k]);
    free(marks);
    if (st == KO_OK && !header)
        st = 1; /* no complete fingerprint: the run never got going */
    if (st == KO_OK)
        ko_store_dict_truncate(&r->dict, g->ndict);
    return st;
}

/* ------------------------------------------------------------ outputs */

static int write_run_json(run *r, const char *status, double seconds, double hv)
{
    ko_afile *af;
    int st = ko_afile_open(dpath(r, "run.json"), &af, r->err, r->errlen);
    if (st != KO_OK)
        return st;
    FILE *f = ko_afile_stream(af);
    fprintf(f, "{\n  \"kneeopt_version\": ");
    ko_json_str(f, KO_VERSION_STRING);
    fprintf(f, ",\n  \"status\": ");
    ko_json_str(f, status);
    /* who writes, and when: a reader can tell a live run from one that
     * was killed before it could say so (the next run marks that one
     * interrupted: mark_stale_running) */
    char when[32] = "";
    time_t now = time(NULL);
    struct tm tm;
    if (gmtime_r(&now, &tm))
        strftime(when, sizeof when, "%Y-%m-%dT%H:%M:%SZ", &tm);
    fprintf(f, ",\n  \"pid\": %ld,\n  \"updated\": ", (long)getpid());
    ko_json_str(f, when);
    fprintf(f, ",\n  \"problem\": ");
    ko_json_str(f, r->p->path);
    fprintf(f,
            ",\n  \"problem_hash\": \"%016llx\",\n  \"command\": ", r->p->hash);
    ko_json_str(f, r->o->command);
    fprintf(f, ",\n  \"algorithm\": ");
    ko_json_str(f, r->o->algorithm ? r->o->algorithm : "sobol");
    fprintf(f, ",\n  \"options\": [");
    for (int i = 0; i < r->o->noptions; i++) {
        fprintf(f, "%s", i ? ", " : "");
        ko_json_str(f, r->o->options[i]);
    }
    /* the --set overrides the problem was loaded with: `kneeopt report`
     * loads it with them again */
    fprintf(f, "],\n  \"sets\": [");
    for (size_t i = 0; i < r->p->nsets; i++) {
        fprintf(f, "%s", i ? ", " : "");
        ko_json_str(f, r->p->sets[i]);
    }
    fprintf(f, "],\n");
    if (r->pc->write_json)
        r->pc->write_json(r->prop, f);
    fprintf(f,
            "  \"budget\": %llu,\n  \"planned\": %llu,\n  \"seed\": "
            "%llu,\n  \"threads\": %d,\n  \"evaluations\": %llu,\n  "
            "\"feasible\": %llu,\n  \"front_size\": %zu,\n  "
            "\"resumed_from\": %llu,\n  \"wall_time_s\": %.3f,\n  ",
            (unsigned long long)r->o->budget, (unsigned long long)r->total,
            (unsigned long long)r->o->seed, ko_evaluator_nthreads(r->ev),
            (unsigned long long)r->done, (unsigned long long)r->feasible,
            ko_archive_size(r->archive), (unsigned long long)r->resumed_from,
            seconds);
    /* designs per second in this process, and the time left at that rate
     * (for an optimizer at most: it may finish sooner) */
    double rate = (double)(r->done - r->start_done) / fmax(seconds, 1e-9);
    fprintf(f, "\"rate_per_s\": ");
    ko_json_num(f, seconds > 0 ? rate : (double)NAN);
    fprintf(f, ",\n  \"eta_s\": ");
    ko_json_num(f, strcmp(status, "running") || !(rate > 0)
                       ? (double)NAN
                       : (double)(r->total > r->done ? r->total - r->done : 0) /
                             rate);
    fprintf(f, ",\n  \"infeasible\": {");
    for (int k = 1, first = 1; k < KO_DREASON_COUNT; k++)
        if (r->infeasible[k]) {
            fprintf(f, "%s", first ? "" : ", ");
            ko_json_str(f, ko_dreason_token(k));
            fprintf(f, ": %llu", (unsigned long long)r->infeasible[k]);
            first = 0;
        }
    fprintf(f, "},\n  \"variables\": [");
    for (int j = 0; j < r->d->nvars; j++) {
        const ko_design_var *v = &r->d->vars[j];
        fprintf(f, "%s\n    {\"key\": ", j ? "," : "");
        ko_json_str(f, v->key);
        fprintf(f, ", \"lower\": ");
        ko_json_num(f, v->lower);
        fprintf(f, ", \"upper\": ");
        ko_json_num(f, v->upper);
        fprintf(f, ", \"nominal\": ");
        ko_json_num(f, v->nominal);
        fputc('}', f);
    }
    fprintf(f, "\n  ],\n  \"objectives\": [");
    for (int j = 0; j < r->d->nobj; j++) {
        fprintf(f, "%s\n    {\"name\": ", j ? "," : "");
        ko_json_str(f, r->d->obj[j].name);
        fprintf(f, ", \"sense\": ");
        ko_json_str(f, r->d->obj[j].maximize ? "maximize" : "minimize");
        fprintf(f, ", \"nominal\": ");
        ko_json_num(f, r->nominal.obj[j]);
        fprintf(f, ", \"reference\": ");
        ko_json_num(f, ko_design_min_value(r->d, j, r->ref_min[j]));
        fputc('}', f);
    }
    fprintf(f, "\n  ],\n  \"hypervolume\": ");
    ko_json_num(f, hv);
    fprintf(f, ",\n  \"hypervolume_reference\": \"%s\"\n}\n",
            r->d->has_ref ? "design.reference_point"
                          : "10% worse than the nominal design in each "
                            "objective");
    return ko_afile_commit(af, r->err, r->errlen);
}

/* "NAME (unit, maximise)": the objective's quantity's unit, per N when
 * divided by the quadriceps force. */
/* The files and folders a search writes into its directory: what makes a
 * directory "hold a run" (a new run refuses it without --resume or
 * --force) and what --force removes.  Other files (a README) are kept. */
static const char *const run_outputs[] = {
    "evaluations.bin", "evaluations.log", "evaluations.csv", "pareto.csv",
    "run.json",        "front.svg",       "curves"};
enum { NRUN_OUTPUTS = sizeof run_outputs / sizeof run_outputs[0] };

static int cmp_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return (x > y) - (x < y);
}

/* Is `name` a design's curve file, design_N.csv?  *id becomes N. */
static int is_curve_file(const char *name, unsigned long long *id)
{
    char tail[8];
    return sscanf(name, "design_%llu%7s", id, tail) == 2 &&
           strcmp(tail, ".csv") == 0;
}

/* Removes dir/curves/design_N.csv for every N not in keep[0..nkeep-1]
 * (sorted; NULL keeps none); with rm also the folder (then empty, unless
 * the user put files of their own in it). */
static void remove_curves_but(const char *dir, const uint64_t *keep,
                              size_t nkeep, int rm)
{
    char sub[1100];
    snprintf(sub, sizeof sub, "%s/curves", dir);
    DIR *d = opendir(sub);
    struct dirent *e;
    while (d && (e = readdir(d)) != NULL) {
        unsigned long long id;
        char path[1400];
        uint64_t key;
        if (!is_curve_file(e->d_name, &id))
            continue;
        key = id;
        if (keep && bsearch(&key, keep, nkeep, sizeof *keep, cmp_u64))
            continue;
        snprintf(path, sizeof path, "%s/%s", sub, e->d_name);
        unlink(path);
    }
    if (d)
        closedir(d);
    if (rm)
        rmdir(sub);
}

/* Removes curves/design_N.csv of every N not on the front now (all of
 * them, and curves/ itself, when curves are not written). */
static void prune_curves(run *r)
{
    if (!r->o->curves) {
        remove_curves_but(r->dir, NULL, 0, 1);
        return;
    }
    size_t n = ko_archive_size(r->archive);
    uint64_t *ids = malloc((n + 1) * sizeof *ids);
    if (!ids)
        return;
    for (size_t k = 0; k < n; k++) {
        const double *f;
        ko_archive_get(r->archive, k, &f, &ids[k]);
    }
    qsort(ids, n, sizeof *ids, cmp_u64);
    remove_curves_but(r->dir, ids, n, 0);
    free(ids);
}

/* pareto.csv, curves/ and front.svg, from the archive's members
 * re-evaluated (evaluation is deterministic: the same numbers). */
static int write_front(run *r, ko_design_ws *ws)
{
    const ko_design_def *d = r->d;
    size_t n = ko_archive_size(r->archive);
    ko_afile *af;
    int st = ko_afile_open(dpath(r, "pareto.csv"), &af, r->err, r->errlen);
    if (st != KO_OK)
        return st;
    ko_csv c;
    ko_csv_init(&c, ko_afile_stream(af), KO_CSV_DIGITS_EXACT);
    ko_csv_row_begin(&c);
    ko_csv_field_str(&c, "index");
    for (int j = 0; j < d->nvars; j++)
        ko_csv_field_str(&c, d->vars[j].key);
    for (int j = 0; j < d->nobj; j++)
        ko_csv_field_str(&c, d->obj[j].name);
    for (int j = 0; j < d->ncons; j++)
        ko_csv_field_str(&c, d->cons_names[j]);
    ko_csv_field_str(&c, "curves");
    ko_csv_row_end(&c);
    const size_t no = (size_t)d->nobj;
    double *fo = malloc((n + 1) * no * sizeof *fo);
    if (!fo) {
        ko_afile_abort(af);
        return KO_ERR_NOMEM;
    }
    if (r->o->curves) {
        char sub[1024];
        snprintf(sub, sizeof sub, "%s/curves", r->dir);
        if ((st = ko_mkdir_p(sub, r->err, r->errlen)) != KO_OK) {
            ko_afile_abort(af);
            free(fo);
            return st;
        }
    }
    for (size_t k = 0; k < n && st == KO_OK; k++) {
        const double *f;
        uint64_t id;
        double v[KO_MAX_DVARS];
        ko_design_eval e;
        char cname[64];
        ko_archive_get(r->archive, k, &f, &id);
        if ((st = design_point(r, id, v)) != KO_OK)
            break;
        st = ko_design_evaluate(r->p, v, ws, &e);
        if (st != KO_OK)
            break;
        memcpy(fo + k * no, e.obj, no * sizeof *fo);
        snprintf(cname, sizeof cname, "curves/design_%06llu.csv",
                 (unsigned long long)id);
        ko_csv_row_begin(&c);
        ko_csv_field_int(&c, (long long)id);
        for (int j = 0; j < d->nvars; j++)
            ko_csv_field_num(&c, v[j], 0);
        for (int j = 0; j < d->nobj; j++)
            ko_csv_field_num(&c, e.obj[j], 0);
        for (int j = 0; j < d->ncons; j++)
            ko_csv_field_num(&c, e.cons[j], 0);
        ko_csv_field_str(&c, r->o->curves ? cname : "");
        ko_csv_row_end(&c);
        struct stat sb;
        /* a design's curves depend on the design only, and a file that
         * exists was written whole (atomically) by this run: the refresh
         * writes only the designs new on the front */
        if (r->o->curves && lstat(dpath(r, cname), &sb) == 0 &&
            S_ISREG(sb.st_mode))
            continue;
        if (r->o->curves) {
            ko_afile *cf;
            st = ko_afile_open(dpath(r, cname), &cf, r->err, r->errlen);
            if (st == KO_OK) {
                ko_frames_write_csv(ko_afile_stream(cf), r->p->cls,
                                    ko_design_ws_frames(ws), r->p->nframes);
                st = ko_afile_commit(cf, r->err, r->errlen);
            }
        }
    }
    if (st != KO_OK || c.status != KO_OK) {
        ko_afile_abort(af);
        free(fo);
        return st != KO_OK ? st : c.status;
    }
    st = ko_afile_commit(af, r->err, r->errlen);

    /* curves/ as an uninterrupted run leaves it: the files of designs
     * that have left the front since an earlier write go */
    if (st == KO_OK)
        prune_curves(r);

    /* front.svg (drawn by the caller's plot/, see ko_search_front): the
     * front, a sample of the feasible designs (run.sample), the nominal
     * design */
    if (st == KO_OK && d->nobj >= 2 && r->o->plot_front) {
        ko_search_front fv = {r->p,
                              n,
                              fo,
                              r->sample ? r->nsample : 0,
                              r->sample,
                              r->nominal.obj,
                              r->done};
        st = r->o->plot_front(r->o->plot_ctx, dpath(r, "front.svg"), &fv,
                              r->err, r->errlen);
    }
    free(fo);
    return st;
}

/* ------------------------------------------------------------ writing */

/* The writer thread: encodes each batch into the store (and formats its
 * rows into evaluations.csv) while the workers evaluate the next one, so
 * that no evaluation waits for a row to be written.  One batch is in its
 * hands at a time; the loop hands over the next only when it is done. */
typedef struct writer {
    run *r;
    ko_store *store;
    FILE *csv; /* NULL: the run keeps no evaluations.csv */
    ko_csv c;
    uint64_t csv_len;
    pthread_t th;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    int started, quit, mu_ready;
    const ko_prop_batch *item; /* being written, or NULL */
    uint64_t first;            /* the index of its first design */
    double last_sync;
    int st;
    char csvpath[1024]; /* (not r->path: the loop's thread uses that) */
    char err[1400];
} writer;

static int write_batch(writer *w, const ko_prop_batch *b, uint64_t first)
{
    run *r = w->r;
    int st;
    if (w->csv) {
        for (size_t i = 0; i < b->n; i++)
            write_row(r, &w->c, first + i, b->designs + i * (size_t)r->d->nvars,
                      &b->evals[i]);
        if (fflush(w->csv) != 0 || w->c.status != KO_OK) {
            snprintf(w->err, sizeof w->err, "writing %s failed: %s", w->csvpath,
                     strerror(errno));
            return KO_ERR_IO;
        }
        w->csv_len = (uint64_t)ftello(w->csv);
    }
    uint64_t cl = w->csv ? w->csv_len : KO_STORE_NO_CSV;
    if (b->n && (st = ko_store_put_rows(w->store, first, b->n, b->designs,
                                        b->evals, cl)) != KO_OK)
        goto fail;
    if (b->marker &&
        (st = ko_store_put(w->store, KO_STORE_MARKER, first + b->n, 0, cl,
                           b->marker, strlen(b->marker))) != KO_OK)
        goto fail;
    int sync = ko_now() - w->last_sync > 5.0;
    if ((st = ko_store_flush(w->store, sync)) != KO_OK)
        goto fail;
    if (sync) {
        if (w->csv)
            fsync(fileno(w->csv));
        w->last_sync = ko_now();
    }
    return KO_OK;
fail:
    snprintf(w->err, sizeof w->err, "%s",
             st == KO_ERR_NOMEM ? "out of memory writing the store"
                                : ko_store_error(w->store));
    return st;
}

static void *writer_main(void *arg)
{
    writer *w = arg;
    pthread_mutex_lock(&w->mu);
    for (;;) {
        while (!w->item && !w->quit)
            pthread_cond_wait(&w->cv, &w->mu);
        if (!w->item)
            break;
        const ko_prop_batch *b = w->item;
        uint64_t first = w->first;
        pthread_mutex_unlock(&w->mu);
        int st = w->st == KO_OK ? write_batch(w, b, first) : w->st;
        pthread_mutex_lock(&w->mu);
        w->st = st;
        w->item = NULL;
        pthread_cond_broadcast(&w->cv);
    }
    pthread_mutex_unlock(&w->mu);
    return NULL;
}

/* Waits until the writer holds no batch; its status. */
static int writer_idle(writer *w)
{
    pthread_mutex_lock(&w->mu);
    while (w->item)
        pthread_cond_wait(&w->cv, &w->mu);
    int st = w->st;
    pthread_mutex_unlock(&w->mu);
    return st;
}

/* Hands b (designs first ..) to the writer once it has finished the one
 * before; b must stay untouched until the next writer_post/writer_idle. */
static int writer_post(writer *w, const ko_prop_batch *b, uint64_t first)
{
    if (!w->started)
        return (w->st = write_batch(w, b, first)); /* no thread: inline */
    pthread_mutex_lock(&w->mu);
    while (w->item)
        pthread_cond_wait(&w->cv, &w->mu);
    int st = w->st;
    if (st == KO_OK) {
        w->item = b;
        w->first = first;
        pthread_cond_broadcast(&w->cv);
    }
    pthread_mutex_unlock(&w->mu);
    return st;
}

/* Stops the thread after its last batch; closes the files.  KO_OK or the
 * first failure (message in w->err). */
static int writer_close(writer *w)
{
    int st = KO_OK;
    if (w->started) {
        writer_idle(w);
        pthread_mutex_lock(&w->mu);
        w->quit = 1;
        pthread_cond_broadcast(&w->cv);
        pthread_mutex_unlock(&w->mu);
        pthread_join(w->th, NULL);
        w->started = 0;
    }
    if (w->started == 0 && w->mu_ready) {
        pthread_mutex_destroy(&w->mu);
        pthread_cond_destroy(&w->cv);
        w->mu_ready = 0;
    }
    st = w->st;
    if (w->csv) {
        if ((fflush(w->csv) != 0 || fsync(fileno(w->csv)) != 0 ||
             fclose(w->csv) != 0) &&
            st == KO_OK) {
            snprintf(w->err, sizeof w->err, "writing %s failed: %s", w->csvpath,
                     strerror(errno));
            st = KO_ERR_IO;
        }
        w->csv = NULL;
    }
    if (w->store) {
        int s2 = ko_store_close(w->store);
        if (s2 != KO_OK && st == KO_OK) {
            snprintf(w->err, sizeof w->err, "%s", "closing the store failed");
            st = s2;
        }
        w->store = NULL;
    }
    return st;
}

static int writer_start(writer *w)
{
    if (pthread_mutex_init(&w->mu, NULL) != 0)
        return KO_OK; /* no thread: batches are written inline */
    if (pthread_cond_init(&w->cv, NULL) != 0) {
        pthread_mutex_destroy(&w->mu);
        return KO_OK;
    }
    w->mu_ready = 1;
    w->started = pthread_create(&w->th, NULL, writer_main, w) == 0;
    return KO_OK;
}

/* evaluations.csv from the store up to byte upto (the run kept none, or
 * less than the store holds): the header and every row, in order. */
static int csv_from_store(run *r, writer *w, long long upto)
{
    char path[1024], msg[1400];
    snprintf(path, sizeof path, "%s", dpath(r, KO_STORE_FILE));
    ko_store_reader *rd;
    ko_store_dict dict = {0};
    int st = ko_store_reader_open(path, &rd, msg, sizeof msg), torn;
    if (st != KO_OK) {
        snprintf(r->err, r->errlen, "%s", msg);
        return st == 1 ? KO_ERR_IO : st;
    }
    write_header(r, &w->c);
    ko_store_block b;
    double v[KO_MAX_DVARS];
    ko_design_eval e;
    while (st == KO_OK &&
           (st = ko_store_read(rd, &b, &torn, msg, sizeof msg)) == 1 &&
           b.end <= upto) {
        st = KO_OK;
        if (b.type == KO_STORE_DETAIL)
            st = ko_store_texts(&b, &dict);
        ko_store_cursor pos;
        ko_store_cursor_init(&pos);
        for (uint32_t k = 0;
             b.type == KO_STORE_ROWS && k < b.rows && st == KO_OK; k++) {
            if ((st = ko_store_row(&b, &pos, &r->layout, &dict, v, &e, msg,
                                   sizeof msg)) == KO_OK &&
                !r->layout.designs)
                st = design_point(r, b.first + k, v);
            if (st == KO_OK)
                write_row(r, &w->c, b.first + k, v, &e);
        }
    }
    if (st == 1 || st == 0)
        st = KO_OK;
    else if (!r->err[0])
        snprintf(r->err, r->errlen, "%s", msg);
    ko_store_reader_close(rd);
    ko_store_dict_free(&dict);
    if (st == KO_OK && (fflush(w->csv) != 0 || w->c.status != KO_OK)) {
        snprintf(r->err, r->errlen, "writing %s failed: %s",
                 dpath(r, "evaluations.csv"), strerror(errno));
        st = KO_ERR_IO;
    }
    w->csv_len = (uint64_t)ftello(w->csv);
    return st;
}

/* Is the evaluations.csv kept at f, len bytes long where the store says
 * the run left it, still the run's own: its header as write_header
 * writes it, and its last line ending at len the row of design
 * r->done - 1?  A file changed since (opened in a spreadsheet and saved,
 * rows deleted or sorted) fails, and is written again from the store:
 * appending to it would mix the edit with the run's rows. */
static int csv_is_the_runs(const run *r, FILE *f, uint64_t len)
{
    char *head = NULL, tail[8192], want[32];
    size_t hl = 0;
    int ok = 0;
    FILE *m = open_memstream(&head, &hl);
    if (!m)
        return 0;
    ko_csv c;
    ko_csv_init(&c, m, KO_CSV_DIGITS_EXACT);
    write_header(r, &c);
    if (fclose(m) != 0 || c.status != KO_OK || !head)
        goto out;
    char *got = malloc(hl ? hl : 1);
    ok = got && (uint64_t)hl <= len && fseeko(f, 0, SEEK_SET) == 0 &&
         fread(got, 1, hl, f) == hl && memcmp(got, head, hl) == 0;
    free(got);
    if (!ok || r->done == 0) {
        ok = ok && len == (uint64_t)hl;
        goto out;
    }
    /* the last row, with the newline before it (the header's last byte
     * at the least): a row of up to sizeof tail - 1 bytes fits whole */
    uint64_t from = len - ((uint64_t)hl - 1) > sizeof tail
                        ? len - sizeof tail
                        : (uint64_t)hl - 1;
    size_t n = (size_t)(len - from);
    ok = fseeko(f, (off_t)from, SEEK_SET) == 0 && fread(tail, 1, n, f) == n &&
         n > 1 && tail[n - 1] == '\n';
    if (ok) {
        size_t at = n - 1;
        while (at > 0 && tail[at - 1] != '\n')
            at--;
        /* a row cut by the window's start has no newline before it */
        ok = at > 0;
        int wl = snprintf(want, sizeof want, "%llu,",
                          (unsigned long long)(r->done - 1));
        ok = ok && n - at > (size_t)wl && !memcmp(tail + at, want, (size_t)wl);
    }
out:
    free(head);
    return ok;
}

/* Opens evaluations.csv for a run that keeps it: fresh (header only), or
 * on resume cut back to the length the store's last good block records,
 * or written again from the store when it is shorter (the disk lost its
 * tail), changed since (csv_is_the_runs) or the run before kept none. */
static int open_csv(run *r, writer *w, int fresh, const good_point *g,
                    int *rewritten)
{
    char *path = w->csvpath;
    snprintf(path, sizeof w->csvpath, "%s", dpath(r, "evaluations.csv"));
    if (!r->csv) {
        /* an earlier csv would be stale beside this run's store */
        if (unlink(path) != 0 && errno != ENOENT) {
            snprintf(r->err, r->errlen, "cannot remove %s: %s", path,
                     strerror(errno));
            return KO_ERR_IO;
        }
        return KO_OK;
    }
    struct stat sb;
    const int had = !fresh && g->csv_len != KO_STORE_NO_CSV &&
                    stat(path, &sb) == 0 && S_ISREG(sb.st_mode);
    int keep = had && (uint64_t)sb.st_size >= g->csv_len;
    *rewritten = had && !keep; /* cut short since */
    if (keep) {
        FILE *f = fopen(path, "r");
        keep = f && csv_is_the_runs(r, f, g->csv_len);
        if (f)
            fclose(f);
        *rewritten = !keep;
    }
    w->csv = fopen(path, keep ? "r+" : "w");
    if (!w->csv || (keep && (ftruncate(fileno(w->csv), (off_t)g->csv_len) ||
                             fseeko(w->csv, 0, SEEK_END)))) {
        snprintf(r->err, r->errlen, "cannot write %s: %s", path,
                 strerror(errno));
        return KO_ERR_IO;
    }
    setvbuf(w->csv, NULL, _IOFBF, 1 << 16);
    ko_csv_init(&w->c, w->csv, KO_CSV_DIGITS_EXACT);
    if (keep) {
        w->csv_len = g->csv_len;
        return KO_OK;
    }
    if (fresh) {
        write_header(r, &w->c);
        fflush(w->csv);
        w->csv_len = (uint64_t)ftello(w->csv);
        return w->c.status;
    }
    return csv_from_store(r, w, g->end);
}

/* ------------------------------------------------------------ the run */

/* A run.json that says "running" while nobody holds the directory's lock
 * was left by a run that could not say it stopped (kill -9, a power cut):
 * it is marked "interrupted", the truth.  Best effort. */
static void mark_stale_running(const char *dir)
{
    static const char running[] = "\"status\": \"running\"";
    char path[1100];
    snprintf(path, sizeof path, "%s/run.json", dir);
    FILE *f = fopen(path, "r");
    if (!f)
        return;
    char *text = malloc(1 << 20);
    size_t n = text ? fread(text, 1, (1 << 20) - 1, f) : 0;
    fclose(f);
    if (!text)
        return;
    text[n] = '\0';
    char *at = strstr(text, running);
    ko_afile *af;
    if (at && n < (1 << 20) - 1 && ko_afile_open(path, &af, NULL, 0) == KO_OK) {
        FILE *o = ko_afile_stream(af);
        fwrite(text, 1, (size_t)(at - text), o);
        fputs("\"status\": \"interrupted\"", o);
        fputs(at + strlen(running), o);
        ko_afile_commit(af, NULL, 0);
    }
    free(text);
}

/* Called with the directory locked: removes the temporaries of a killed
 * run, and refuses a directory that holds an earlier run's outputs unless
 * it is continued (--resume) or replaced (--force).  Never touches the
 * problem file being read, wherever it sits. */
static int claim_dir(const ko_problem *p, const ko_search_opts *o, char *err,
                     size_t errlen)
{
    char path[1100], parent[1100];
    const char *pp = p->path ? p->path : "";
    const char *slash = strrchr(pp, '/');
    snprintf(parent, sizeof parent, "%.*s", slash ? (int)(slash - pp) : 1,
             slash ? pp : ".");
    snprintf(path, sizeof path, "%s/curves", o->dir);
    int in_curves = ko_same_file(parent, path);
    for (int i = 0; i < NRUN_OUTPUTS; i++) {
        snprintf(path, sizeof path, "%s/%s", o->dir, run_outputs[i]);
        if (in_curves || ko_same_file(pp, path)) {
            snprintf(err, errlen,
                     "%s: the problem file is where this search writes its "
                     "output (%s); choose another output directory",
                     pp, in_curves ? "curves/" : run_outputs[i]);
            return KO_ERR_INPUT;
        }
    }
    /* A study's or a simulation's directory is not a search's: their
     * outputs would mix (and `kneeopt report` could not tell which run
     * the directory holds).  --force replaces a search, never those.
     * They are told by their files' headers, as `kneeopt study` and
     * `kneeopt simulate` tell their own: a summary.csv of the user's
     * beside a search is another file, kept like a README. */
    static const char *const foreign[][3] = {
        {"summary.csv", KO_STUDY_SUMMARY_HEAD,
         "a study (summary.csv, case_NNN.csv)"},
        {"summary.csv", KO_SIM_SUMMARY_HEAD,
         "a simulation (summary.csv, rmse.csv)"},
        {"rmse.csv", KO_SIM_RMSE_HEAD, "a simulation (summary.csv, rmse.csv)"}};
    for (size_t i = 0; i < sizeof foreign / sizeof foreign[0]; i++) {
        snprintf(path, sizeof path, "%s/%s", o->dir, foreign[i][0]);
        if (ko_file_starts_with(path, foreign[i][1])) {
            snprintf(err, errlen,
                     "%s holds the output of %s, not of a search: a search "
                     "writes into an empty directory or one of an earlier "
                     "search; choose another directory",
                     o->dir, foreign[i][2]);
            return KO_ERR_INPUT;
        }
    }
    /* Only regular files (and the curves/ directory) are a run's outputs:
     * a symbolic link would send the writes, a truncation or --force's
     * removals to another directory, and a FIFO or device would block the
     * run or take its data.  Refused before anything is opened. */
    int have_store = 0, have_other = 0;
    const char *other = NULL;
    for (int i = 0; i < NRUN_OUTPUTS; i++) {
        struct stat sb;
        snprintf(path, sizeof path, "%s/%s", o->dir, run_outputs[i]);
        if (lstat(path, &sb) != 0)
            continue;
        const int dir = !strcmp(run_outputs[i], "curves");
        if (S_ISLNK(sb.st_mode) ||
            !(dir ? S_ISDIR(sb.st_mode) : S_ISREG(sb.st_mode))) {
            snprintf(err, errlen,
                     "%s is %s; kneeopt writes only %s there and follows no "
                     "links: move it away or choose another directory",
                     path,
                     ko_file_kind(sb.st_mode),
                     dir ? "a directory of its own" : "regular files");
            return KO_ERR_INPUT;
        }
        if (!strcmp(run_outputs[i], "evaluations.bin"))
            have_store = 1;
        else if (!other)
            other = run_outputs[i], have_other = 1;
    }
    /* A design's curves are written by the same rename, in the refresh
     * after the work: a link (or FIFO) among the design_N.csv of a run
     * continued would fail it then, so it is refused now, as the run's
     * other outputs are (--force, the other way, removes them). */
    if (o->resume) {
        char sub[1100];
        snprintf(sub, sizeof sub, "%s/curves", o->dir);
        DIR *cd = opendir(sub);
        struct dirent *e;
        while (cd && (e = readdir(cd)) != NULL) {
            unsigned long long id;
            char cpath[1400];
            struct stat sb;
            if (!is_curve_file(e->d_name, &id))
                continue;
            snprintf(cpath, sizeof cpath, "%s/%s", sub, e->d_name);
            if (lstat(cpath, &sb) == 0 && !S_ISREG(sb.st_mode)) {
                snprintf(err, errlen,
                         "%s is %s; kneeopt writes only regular files "
                         "there and follows no links: move it away or "
                         "choose another directory",
                         cpath, ko_file_kind(sb.st_mode));
                closedir(cd);
                return KO_ERR_INPUT;
            }
        }
        if (cd)
            closedir(cd);
    }
    if (o->resume && !have_store && have_other) {
        /* nothing to continue, and a fresh run would replace the outputs
         * there: refuse as a new run without --force is refused */
        snprintf(err, errlen,
                 "--resume: %s holds outputs of a run (%s) but no "
                 "evaluations.bin to continue from; replace them with "
                 "--force, or choose another directory",
                 o->dir, other);
        return KO_ERR_INPUT;
    }
    ko_outdir_remove_orphans(o->dir, "curves");
    mark_stale_running(o->dir);
    if (o->resume)
        return KO_OK;
    for (int i = 0; i < NRUN_OUTPUTS; i++) {
        struct stat sb;
        snprintf(path, sizeof path, "%s/%s", o->dir, run_outputs[i]);
        if (lstat(path, &sb) != 0)
            continue;
        if (!o->force) {
            snprintf(err, errlen,
                     "%s already holds a run (%s); continue it with "
                     "--resume, replace it with --force, or choose another "
                     "directory",
                     o->dir, path);
            return KO_ERR_INPUT;
        }
        if (!strcmp(run_outputs[i], "curves"))
            remove_curves_but(o->dir, NULL, 0, 1);
        else if (unlink(path) != 0) {
            snprintf(err, errlen, "--force: cannot remove %s: %s", path,
                     strerror(errno));
            return KO_ERR_IO;
        }
    }
    return KO_OK;
}

static int search_locked(ko_problem *p, const ko_search_opts *o,
                         ko_search_result *res, char *err, size_t errlen);

int ko_search_run(ko_problem *p, const ko_search_opts *o, ko_search_result *res,
                  char *err, size_t errlen)
{
    memset(res, 0, sizeof *res);
    if (err && errlen)
        err[0] = '\0';
    if (!p || !p->design || !o || !o->dir || o->budget == 0)
        return KO_ERR_ARG;
    if (strlen(o->dir) > 1024 - 64) {
        snprintf(err, errlen,
                 "output directory name too long (%zu characters; at most "
                 "%d)",
                 strlen(o->dir), 1024 - 64);
        return KO_ERR_INPUT;
    }
    /* one run per directory, for the whole run: a second one (or a
     * --resume of a live one) would interleave its rows with ours */
    ko_outdir_lock *lock;
    int st = ko_mkdir_p(o->dir, err, errlen);
    if (st == KO_OK)
        st = ko_outdir_lock_take(o->dir, &lock, err, errlen);
    if (st != KO_OK)
        return st;
    if ((st = claim_dir(p, o, err, errlen)) == KO_OK)
        st = search_locked(p, o, res, err, errlen);
    ko_outdir_lock_release(lock);
    return st;
}

static int search_locked(ko_problem *p, const ko_search_opts *o,
                         ko_search_result *res, char *err, size_t errlen)
{
    run R = {0}, *r = &R;
    writer W = {0};
    ko_design_ws *ws = NULL;
    ko_prop_batch batch[2] = {{0}, {0}};
    int st, running_json = 0;

    memset(res, 0, sizeof *res);
    if (err && errlen)
        err[0] = '\0';
    if (!p || !p->design || !o || !o->dir || o->budget == 0)
        return KO_ERR_ARG;
    r->p = p;
    r->d = p->design;
    r->o = o;
    r->err = err;
    r->errlen = errlen;
    r->dir = (char *)o->dir;
    double t0 = ko_now();
    r->t0 = t0;
    if (strlen(o->dir) > sizeof r->path - 64) {
        snprintf(err, errlen,
                 "output directory name too long (%zu characters; at most "
                 "%zu)",
                 strlen(o->dir), sizeof r->path - 64);
        return KO_ERR_INPUT;
    }

    if ((st = ko_mkdir_p(o->dir, err, errlen)) != KO_OK)
        return st;
    if (!p->design->prepared &&
        (st = ko_design_prepare(p, &r->nominal, err, errlen)) != KO_OK)
        return st;
    if (p->design->prepared && r->nominal.nconverged == 0) {
        /* prepared by the caller: evaluate the nominal design again */
        double v[KO_MAX_DVARS];
        ko_design_ws *w0;
        if ((st = ko_design_ws_create(p, &w0)) != KO_OK)
            return st;
        ko_design_nominal(p, v);
        st = ko_design_evaluate(p, v, w0, &r->nominal);
        ko_design_ws_destroy(w0);
        if (st != KO_OK)
            return st;
    }
    ko_design_ref_min(p, &r->nominal, r->ref_min);
    for (int j = 0; r->d->nobj == 2 && j < r->d->nobj; j++)
        if (!isfinite(r->ref_min[j]) ||
            (!r->d->has_ref && r->nominal.obj[j] == 0.0)) {
            /* without a usable nominal the hypervolume would be 0 */
            int undefined = !isfinite(r->nominal.obj[j]);
            snprintf(err, errlen,
                     "%s: the nominal design %s, so no hypervolume "
                     "reference can be derived from it; give "
                     "design.reference_point (the worst value of each "
                     "objective that still counts)",
                     p->path,
                     undefined ? "has no objective values (is infeasible: "
                                 "not every frame converges)"
                               : "has an objective equal to 0");
            if (undefined) {
                size_t l = strlen(err);
                snprintf(err + l, errlen - l, " (%s: %s)",
                         ko_dreason_token(r->nominal.reason),
                         r->nominal.detail);
            }
            return KO_ERR_INPUT;
        }

    const char *aname;
    if (!(r->pc = ko_proposer_find(o->algorithm, &aname))) {
        snprintf(err, errlen, "unknown algorithm '%s' (expected one of: %s)",
                 o->algorithm, ko_search_algorithms());
        return KO_ERR_INPUT;
    }
    r->sample = malloc(2 * SAMPLE_MAX * sizeof *r->sample);
    r->sample_stride = 1;
    if (!r->sample) {
        st = KO_ERR_NOMEM;
        goto done;
    }
    if ((st = ko_archive_create(r->d->nobj, &r->archive)) != KO_OK ||
        (st = ko_evaluator_create(p, o->threads, &r->ev)) != KO_OK ||
        (st = ko_design_ws_create(p, &ws)) != KO_OK)
        goto done;
    ko_evaluator_set_backend(r->ev, o->backend);
    r->env.p = p;
    r->env.o = o;
    r->env.ev = r->ev;
    r->env.archive = r->archive;
    r->env.ref_min = r->ref_min;
    r->env.nominal = &r->nominal;
    r->env.design_of = core_design_of;
    r->env.core = r;
    if ((st = r->pc->create(&r->env, aname, &r->prop, err, errlen)) != KO_OK)
        goto done;
    r->total = r->pc->planned(r->prop);

    /* the store: continue it, or start it (claim_dir has refused an
     * earlier run's outputs without --resume or --force) */
    r->layout.nvars = r->d->nvars;
    r->layout.nobj = r->d->nobj;
    r->layout.ncons = r->d->ncons;
    r->layout.designs = r->pc->design_at == NULL;
    r->layout.nframes = p->nframes;
    r->csv = o->csv > 0 || (o->csv == 0 && o->budget <= KO_SEARCH_CSV_AUTO);
    char sp[1024];
    snprintf(sp, sizeof sp, "%s/" KO_STORE_FILE, o->dir);
    int fresh = !o->resume;
    good_point g = {0};
    if (o->resume) {
        char old[1024];
        snprintf(old, sizeof old, "%s/evaluations.log", o->dir);
        if (access(sp, F_OK) != 0 && access(old, F_OK) == 0) {
            snprintf(err, errlen,
                     "--resume: %s was written by an earlier kneeopt (a "
                     "text log), which this version cannot continue: start "
                     "the run again in another directory (or with --force)",
                     old);
            st = KO_ERR_INPUT;
            goto done;
        }
        st = resume_store(r, &g);
        if (st == 1) {
            fresh = 1; /* nothing to continue: start the store again */
            memset(&g, 0, sizeof g);
        } else if (st != KO_OK) {
            goto done;
        } else {
            res->resumed_from = r->done;
            r->resumed_from = r->done;
            res->repaired = g.repaired;
        }
    }
    W.r = r;
    if ((st = ko_store_open(sp, fresh ? 0 : g.end, &r->layout, &r->dict,
                            &W.store, err, errlen)) != KO_OK)
        goto done;
    if ((st = open_csv(r, &W, fresh, &g, &res->csv_rewritten)) != KO_OK)
        goto done;
    if (fresh) {
        /* the fingerprint, on disk before any design: a kill during the
         * first batch then leaves a store that --resume starts from */
        char fp[8192];
        fingerprint(r, fp, sizeof fp);
        size_t l = strlen(fp);
        snprintf(fp + l, sizeof fp - l, "\n");
        if ((st = ko_store_put(W.store, KO_STORE_FINGERPRINT, 0, 0,
                               W.csv ? W.csv_len : KO_STORE_NO_CSV, fp,
                               strlen(fp))) != KO_OK ||
            (st = ko_store_flush(W.store, 1)) != KO_OK) {
            snprintf(err, errlen, "%s", ko_store_error(W.store));
            goto done;
        }
    }
    W.last_sync = ko_now();
    writer_start(&W);
    r->start_done = r->done;
    if ((st = write_run_json(r, "running", 0.0, hypervolume(r))) != KO_OK)
        goto done;
    running_json = 1;

    const int nv = r->d->nvars;
    batch[0].nvars = batch[1].nvars = nv;
    /* the outputs so far, after the first batch (so that `kneeopt report`
     * of a run in its first minute finds a pareto.csv) and then every
     * refresh seconds, between batches: the evaluator never waits for
     * them.  A refresh re-evaluates the front (as the final write does),
     * so with a large front it is spaced out to at most a twentieth of
     * the run's time. */
    double last_refresh = -HUGE_VAL;
    double refresh = o->refresh_seconds > 0 ? o->refresh_seconds : 60.0,
           refresh_cost = 0.0;
    int finished = 0, cur = 0;
    while (!(o->stop && *o->stop)) {
        /* two batches in turn: the writer writes one while the next is
         * proposed and evaluated */
        ko_prop_batch *bt = &batch[cur];
        ko_prop_batch_clear(bt);
        if ((st = r->pc->next_batch(r->prop, r->done, bt, err, errlen)) !=
            KO_OK)
            goto done;
        if (bt->n == 0) {
            /* an optimizer stopped by a signal inside its round returns
             * nothing: not finished */
            finished = !(o->stop && *o->stop);
            break;
        }
        if (!bt->evaluated && (st = ko_evaluator_run(r->ev, bt->designs, bt->n,
                                                     bt->evals)) != KO_OK)
            goto done;
        uint64_t first = r->done;
        for (size_t i = 0; i < bt->n; i++) {
            const double *v = bt->designs + i * (size_t)nv;
            if ((st = take(r, v, bt->evals[i].feasible, bt->evals[i].reason,
                           bt->evals[i].obj)) != KO_OK)
                goto done;
        }
        if ((st = writer_post(&W, bt, first)) != KO_OK)
            goto done;
        cur ^= 1;
        if (o->progress) {
            ko_search_progress pr;
            pr.done = r->done;
            pr.total = r->total > r->done ? r->total : r->done;
            pr.ceiling = r->pc->rounds;
            pr.feasible = r->feasible;
            pr.elapsed = ko_now() - t0;
            pr.rate =
                (double)(r->done - r->start_done) / fmax(pr.elapsed, 1e-9);
            pr.front = ko_archive_size(r->archive);
            pr.hypervolume = hypervolume(r);
            o->progress(o->progress_ctx, &pr);
        }
        double now = ko_now();
        if (now - last_refresh >= fmax(refresh, 20.0 * refresh_cost) &&
            !(o->stop && *o->stop)) {
            if ((st = write_front(r, ws)) != KO_OK ||
                (st = write_run_json(r, "running", now - t0, hypervolume(r))) !=
                    KO_OK)
                goto done;
            last_refresh = ko_now();
            refresh_cost = last_refresh - now;
        }
    }
    if ((st = writer_close(&W)) != KO_OK)
        goto done;

    res->interrupted = !finished;
    res->evaluated = r->done;
    res->feasible = r->feasible;
    res->front = ko_archive_size(r->archive);
    res->hypervolume = hypervolume(r);
    res->csv = r->csv;
    for (int j = 0; j < r->d->nobj; j++)
        res->ref[j] = ko_design_min_value(r->d, j, r->ref_min[j]);
    if ((st = write_front(r, ws)) != KO_OK)
        goto done;
    res->seconds = ko_now() - t0;
    for (int k = 0; k < KO_DREASON_COUNT; k++)
        res->infeasible[k] = r->infeasible[k];
    st = write_run_json(r, res->interrupted ? "interrupted" : "complete",
                        res->seconds, res->hypervolume);
    running_json = 0;
done:
    if (W.store || W.csv || W.started) {
        int s2 = writer_close(&W);
        if (st == KO_OK && s2 != KO_OK)
            st = s2;
    }
    if (st != KO_OK && err && errlen && !err[0] && W.err[0])
        snprintf(err, errlen, "%s", W.err);
    if (running_json) {
        /* a failure stops the run: run.json must not say it goes on (the
         * error, not this write's, is the one reported) */
        char e2[256];
        char *e = r->err;
        size_t el = r->errlen;
        r->err = e2;
        r->errlen = sizeof e2;
        write_run_json(r, "interrupted", ko_now() - t0, hypervolume(r));
        r->err = e;
        r->errlen = el;
    }
    if (st != KO_OK && err && errlen && !err[0])
        snprintf(err, errlen, "search failed: %s", ko_status_str(st));
    ko_prop_batch_free(&batch[0]);
    ko_prop_batch_free(&batch[1]);
    if (r->pc && r->prop)
        r->pc->destroy(r->prop);
    free(r->all);
    free(r->sample);
    ko_store_dict_free(&r->dict);
    ko_design_ws_destroy(ws);
    ko_evaluator_destroy(r->ev);
    ko_archive_destroy(r->archive);
    return st;
}
