/*
 * cloud.c - the report's sample of a search's evaluations (cloud.h), and
 * its reading from the store evaluations.bin.
 *
 * The store is read only through its own reader (search/store.h: block
 * checks, the dictionary of detail texts, row decoding), so that there is
 * one parser of the format.  Two passes keep memory bounded (a night's
 * store holds 10^8 rows): the first counts, the second keeps the sample;
 * the second stops at the byte where the first did, so a store that a
 * live run is still appending to is read as it was.
 */
#include "report/cloud.h"
#include "kneeopt/sampler.h"
#include "kneeopt/status.h"
#include "search/proposer.h"
#include "search/store.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------ sampling */

void ko_cloud_init(ko_cloud *c, const ko_design_def *d)
{
    memset(c, 0, sizeof *c);
    c->nvars = d->nvars;
    c->nobj = d->nobj;
    c->pass = 1;
    c->variables = 1;
}

void ko_cloud_free(ko_cloud *c)
{
    for (size_t i = 0; c->inf_detail && i < c->ni; i++)
        free(c->inf_detail[i]);
    free(c->inf_detail);
    free(c->feas);
    free(c->inf);
    c->inf_detail = NULL;
    c->feas = c->inf = NULL;
    c->nf = c->ni = 0;
}

static size_t stride_of(size_t n, size_t cap)
{
    return n > cap ? (n + cap - 1) / cap : 1;
}

int ko_cloud_plan(ko_cloud *c)
{
    const size_t w = (size_t)(c->nvars + c->nobj) + 1;
    c->sf = stride_of(c->nfeas, KO_CLOUD_FEASIBLE);
    c->si = stride_of(c->ninf, KO_CLOUD_INFEASIBLE);
    c->capf = (c->nfeas + c->sf - 1) / c->sf;
    c->capi = (c->ninf + c->si - 1) / c->si;
    c->feas = malloc((c->capf ? c->capf : 1) * w * sizeof *c->feas);
    c->inf = malloc((c->capi ? c->capi : 1) * w * sizeof *c->inf);
    c->inf_detail = calloc(c->capi ? c->capi : 1, sizeof *c->inf_detail);
    c->pass = 2;
    return c->feas && c->inf && c->inf_detail ? KO_OK : KO_ERR_NOMEM;
}

double *ko_cloud_row(ko_cloud *c, int feasible, int reason, int finite,
                     const double *v, const double *obj, const char *detail,
                     int *st)
{
    *st = KO_OK;
    if (reason < 0 || reason > KO_DREASON_COUNT)
        reason = KO_DREASON_COUNT;
    if (c->pass == 1) {
        c->nrows++;
        c->counts[reason]++;
        if (feasible)
            c->nfeas++;
        else if (finite)
            c->ninf++;
        return NULL;
    }
    if (c->seen_rows++ >= c->nrows)
        return NULL; /* past the end pass 1 saw */
    double *row;
    if (feasible) {
        if (c->seen_f++ % c->sf || c->nf >= c->capf)
            return NULL;
        row = c->feas + c->nf++ * (size_t)(c->nvars + c->nobj + 1);
    } else if (finite) {
        if (c->seen_i++ % c->si || c->ni >= c->capi)
            return NULL;
        if (!(c->inf_detail[c->ni] = strdup(detail ? detail : ""))) {
            *st = KO_ERR_NOMEM;
            return NULL;
        }
        row = c->inf + c->ni++ * (size_t)(c->nvars + c->nobj + 1);
    } else {
        return NULL;
    }
    for (int j = 0; j < c->nvars; j++)
        row[j] = v ? v[j] : (double)NAN;
    memcpy(row + c->nvars, obj, (size_t)c->nobj * sizeof *obj);
    row[c->nvars + c->nobj] = reason;
    return row;
}

/* ------------------------------------------------------------ the store */

/* The value of " key=" in the fingerprint line fp (up to the next
 * space) into out; 0, or -1 if absent. */
static int fp_value(const char *fp, const char *key, char *out, size_t outlen)
{
    size_t kl = strlen(key);
    for (const char *s = fp; (s = strstr(s, key)); s += kl) {
        if ((s != fp && s[-1] != ' ') || s[kl] != '=')
            continue;
        const char *v = s + kl + 1;
        size_t n = strcspn(v, " \n");
        if (n >= outlen)
            return -1;
        memcpy(out, v, n);
        out[n] = '\0';
        return 0;
    }
    return -1;
}

typedef struct store_read {
    const char *path;
    const ko_problem *p;
    const ko_cloud_run *run;
    ko_cloud *c;
    const ko_cloud_progress *prog;
    ko_store_layout L;
    /* the fingerprint's */
    char algorithm[128];
    unsigned long long seed, budget;
    int have_budget;
    /* the designs made again (rows that keep none), or NULL */
    ko_sampler *sampler;
    int regen;         /* 1: rows keep no design; made again from their index */
    int changed;       /* 1: the problem's hash is not the store's */
    char hash[64];     /* the store's problem_hash */
    long long torn_at; /* a block cut short there, or -1 */
    uint64_t rows;     /* rows read */
    char *note;
    size_t notelen;
    char *err;
    size_t errlen;
} store_read;

/* Checks the fingerprint line (the first block) against the problem and
 * run.json, and sets the layout the rows are decoded with. */
static int check_fingerprint(store_read *s, const ko_store_block *b)
{
    const ko_design_def *d = s->p->design;
    char fp[4096], val[128];
    size_t n = b->len < sizeof fp - 1 ? b->len : sizeof fp - 1;
    memcpy(fp, b->payload, n);
    fp[n] = '\0';
    fp[strcspn(fp, "\n")] = '\0';
    if (strncmp(fp, "# kneeopt evaluation store ", 27) != 0 ||
        fp_value(fp, "algorithm", s->algorithm, sizeof s->algorithm) ||
        fp_value(fp, "seed", val, sizeof val)) {
        snprintf(s->err, s->errlen,
                 "%s: block 0 (at byte 0) is not a search's fingerprint line "
                 "(\"%.80s\"): not an evaluation store of kneeopt optimize",
                 s->path, fp);
        return KO_ERR_INPUT;
    }
    s->seed = strtoull(val, NULL, 10);
    s->have_budget = fp_value(fp, "budget", val, sizeof val) == 0;
    s->budget = s->have_budget ? strtoull(val, NULL, 10) : 0;
    char nv[32] = "", no[32] = "", *hash = s->hash, mine[32];
    fp_value(fp, "nvars", nv, sizeof nv);
    fp_value(fp, "nobj", no, sizeof no);
    fp_value(fp, "problem_hash", hash, sizeof s->hash);
    snprintf(mine, sizeof mine, "%016llx", s->p->hash);
    s->changed = strcmp(hash, mine) != 0;
    if (atoi(nv) != d->nvars || atoi(no) != d->nobj) {
        snprintf(s->err, s->errlen,
                 "%s: written for a problem of %s design variables and %s "
                 "objectives; %s has %d and %d: not this problem's store "
                 "(give the run's problem file with --problem)",
                 s->path, nv, no, s->p->path, d->nvars, d->nobj);
        return KO_ERR_INPUT;
    }
    if (s->run->hash && strcmp(hash, s->run->hash)) {
        snprintf(s->err, s->errlen,
                 "%s is not of the run run.json describes: its problem_hash "
                 "is %s, run.json's %s (the directory mixes two runs)",
                 s->path, hash, s->run->hash);
        return KO_ERR_INPUT;
    }
    if (s->run->have_seed && s->seed != s->run->seed) {
        snprintf(s->err, s->errlen,
                 "%s is not of the run run.json describes: its seed is %llu, "
                 "run.json's %llu (the directory mixes two runs)",
                 s->path, s->seed, s->run->seed);
        return KO_ERR_INPUT;
    }
    if (s->run->algorithm && strcmp(s->algorithm, s->run->algorithm)) {
        snprintf(s->err, s->errlen,
                 "%s is not of the run run.json describes: it was written by "
                 "algorithm %s, run.json's is %s (the directory mixes two "
                 "runs)",
                 s->path, s->algorithm, s->run->algorithm);
        return KO_ERR_INPUT;
    }
    if (s->have_budget && s->run->budget && s->budget != s->run->budget) {
        snprintf(s->err, s->errlen,
                 "%s is not of the run run.json describes: its budget is "
                 "%llu, run.json's %llu (the directory mixes two runs)",
                 s->path, s->budget, s->run->budget);
        return KO_ERR_INPUT;
    }
    const char *name;
    const ko_proposer_class *pc = ko_proposer_find(s->algorithm, &name);
    if (!pc) {
        snprintf(s->err, s->errlen,
                 "%s: written by algorithm '%s', which this kneeopt does not "
                 "know (its rows cannot be decoded without it)",
                 s->path, s->algorithm);
        return KO_ERR_INPUT;
    }
    s->L.nvars = d->nvars;
    s->L.nobj = d->nobj;
    s->L.ncons = d->ncons;
    s->L.designs = pc->design_at == NULL; /* as search.c writes them */
    s->L.nframes = s->p->nframes;
    s->regen = !s->L.designs;
    return KO_OK;
}

/* The sampler that made the rows' designs (after pass 1: a Sobol run's
 * budget is its rows); c->variables 0 and a note when there is none. */
static int make_sampler(store_read *s)
{
    const char *name;
    ko_sampler_kind kind;
    const ko_proposer_class *pc = ko_proposer_find(s->algorithm, &name);
    if (pc != &ko_proposer_sampler || ko_sampler_parse(name, &kind) != KO_OK) {
        s->c->variables = 0;
        snprintf(s->note, s->notelen,
                 "%s keeps no design variables for algorithm %s and this "
                 "kneeopt cannot make them again: the other evaluations are "
                 "drawn with their objectives only",
                 s->path, s->algorithm);
        return KO_OK;
    }
    /* a grid's levels and a Latin hypercube's strata depend on the budget,
     * which the fingerprint then holds; Sobol point i does not */
    uint64_t budget = s->have_budget             ? s->budget
                      : s->run->budget > s->rows ? s->run->budget
                                                 : s->rows;
    if (budget < 1)
        budget = 1;
    if (ko_sampler_create(kind, s->p->design->nvars, budget, s->seed,
                          &s->sampler) != KO_OK) {
        snprintf(s->err, s->errlen,
                 "%s: cannot make the %s sample of %llu designs its rows were "
                 "drawn from",
                 s->path, name, (unsigned long long)budget);
        return KO_ERR_INPUT;
    }
    /* the designs are points of the bounds: with the problem file changed
     * since the run (its bounds, perhaps) they would not be the designs
     * evaluated, so they are checked against the ones pareto.csv gives,
     * and none are shown rather than wrong ones */
    const ko_design_def *d = s->p->design;
    const ko_cloud_run *r = s->run;
    char why[600] = "";
    size_t checked = 0;
    for (size_t k = 0; k < r->ncheck && !why[0]; k++) {
        double v[KO_MAX_DVARS];
        const double *want = r->check_v + k * (size_t)d->nvars;
        if (r->check_index[k] < 0 || (uint64_t)r->check_index[k] >= s->rows ||
            ko_prop_sampler_design(s->sampler, d, (uint64_t)r->check_index[k],
                                   v) != KO_OK)
            continue;
        checked++;
        for (int j = 0; j < d->nvars && !why[0]; j++)
            if (!(fabs(v[j] - want[j]) <=
                  1e-12 * fmax(1.0, fabs(want[j])))) /* %.17g round trip */
                snprintf(why, sizeof why,
                         "design %lld made again from its index has %s = "
                         "%.17g, pareto.csv's %.17g",
                         r->check_index[k], d->vars[j].key, v[j], want[j]);
    }
    if (!why[0] && !checked && s->changed)
        snprintf(why, sizeof why,
                 "no design of pareto.csv to check them against, and the "
                 "problem's hash %016llx is not the store's %s",
                 s->p->hash, s->hash);
    if (why[0]) {
        s->c->variables = 0;
        ko_sampler_destroy(s->sampler);
        s->sampler = NULL;
        snprintf(s->note, s->notelen,
                 "%s keeps no design variables, and made again from %s they "
                 "are not the run's (%s: the bounds have changed since the "
                 "run, or pareto.csv is of another run): the other evaluations "
                 "are drawn with their objectives only",
                 s->path, s->p->path, why);
    }
    return KO_OK;
}

static int row_error(store_read *s, const ko_store_block *b, uint64_t idx,
                     const char *why)
{
    char mine[32];
    snprintf(mine, sizeof mine, "%016llx", s->p->hash);
    snprintf(s->err, s->errlen,
             "%s: block %llu (at byte %lld), design %llu: %s%s", s->path,
             (unsigned long long)b->number, b->offset, (unsigned long long)idx,
             why,
             s->run->hash && strcmp(s->run->hash, mine)
                 ? " (the problem file has changed since the run: give the "
                   "run's with --problem)"
                 : "");
    return KO_ERR_INPUT;
}

/* One pass over the store (s->c->pass says which). */
static int store_pass(store_read *s)
{
    ko_cloud *c = s->c;
    ko_store_reader *rd = NULL;
    ko_store_dict dict = {0};
    ko_store_block b;
    char msg[1400], why[256];
    int st = ko_store_reader_open(s->path, &rd, msg, sizeof msg), torn = 0;
    if (st != KO_OK) {
        if (st == 1)
            snprintf(msg, sizeof msg, "%s: cannot open: %s", s->path,
                     strerror(ENOENT));
        snprintf(s->err, s->errlen, "%s", msg);
        return st == KO_ERR_NOMEM ? st : KO_ERR_IO;
    }
    long long size = -1;
    FILE *sf = fopen(s->path, "rb");
    if (sf && fseeko(sf, 0, SEEK_END) == 0)
        size = (long long)ftello(sf);
    if (sf)
        fclose(sf);
    uint64_t next = 0; /* the index the next row must have */
    double v[KO_MAX_DVARS];
    ko_design_eval e;
    int header = 0;
    st = KO_OK;
    while (st == KO_OK) {
        if (c->pass == 2 && header && next >= s->rows)
            break; /* where pass 1 ended */
        int got = ko_store_read(rd, &b, &torn, msg, sizeof msg);
        if (got == 0) {
            if (c->pass == 1)
                s->torn_at = torn ? b.offset : -1;
            break;
        }
        if (got < 0) {
            snprintf(s->err, s->errlen, "%s", msg);
            st = got == KO_ERR_INPUT   ? KO_ERR_INPUT
                 : got == KO_ERR_NOMEM ? KO_ERR_NOMEM
                                       : KO_ERR_IO;
            break;
        }
        if (b.number == 0 || b.type == KO_STORE_FINGERPRINT) {
            if (b.number != 0 || b.type != KO_STORE_FINGERPRINT) {
                snprintf(s->err, s->errlen,
                         "%s: block %llu (at byte %lld) is damaged: %s",
                         s->path, (unsigned long long)b.number, b.offset,
                         b.number ? "a second fingerprint block"
                                  : "the first block is no fingerprint");
                st = KO_ERR_INPUT;
            } else if (c->pass == 1) {
                st = check_fingerprint(s, &b);
            }
            header = 1;
        } else if (b.type == KO_STORE_DETAIL) {
            int ts = b.first == dict.n + 1 ? ko_store_texts(&b, &dict)
                                           : KO_ERR_INPUT;
            if (ts == KO_ERR_INPUT) {
                snprintf(s->err, s->errlen,
                         "%s: block %llu (at byte %lld) is damaged: detail "
                         "texts %llu.. out of order, not as many as it says "
                         "or not inflating",
                         s->path, (unsigned long long)b.number, b.offset,
                         (unsigned long long)b.first);
            }
            st = ts;
        } else if (b.type == KO_STORE_ROWS) {
            if (b.first != next) {
                snprintf(s->err, s->errlen,
                         "%s: block %llu (at byte %lld) is damaged: it holds "
                         "designs from %llu; expected %llu",
                         s->path, (unsigned long long)b.number, b.offset,
                         (unsigned long long)b.first, (unsigned long long)next);
                st = KO_ERR_INPUT;
                break;
            }
            ko_store_cursor cur;
            ko_store_cursor_init(&cur);
            for (uint32_t k = 0; k < b.rows && st == KO_OK; k++, next++) {
                if (ko_store_row(&b, &cur, &s->L, &dict, v, &e, why,
                                 sizeof why) != KO_OK) {
                    st = row_error(s, &b, next, why);
                    break;
                }
                int finite = 1;
                for (int j = 0; j < s->L.nobj; j++)
                    finite &= isfinite(e.obj[j]) != 0;
                double *row =
                    ko_cloud_row(c, e.feasible, e.reason, finite,
                                 s->L.designs ? v : NULL, e.obj, e.detail, &st);
                if (row && s->sampler &&
                    ko_prop_sampler_design(s->sampler, s->p->design, next,
                                           row) != KO_OK) {
                    snprintf(s->err, s->errlen,
                             "%s: design %llu is beyond the %s sample its "
                             "run drew",
                             s->path, (unsigned long long)next, s->algorithm);
                    st = KO_ERR_INPUT;
                }
            }
            if (st == KO_OK && cur.pos != b.len) {
                snprintf(why, sizeof why, "%u bytes after its %u rows",
                         b.len - (unsigned)cur.pos, b.rows);
                st = row_error(s, &b, next, why);
            }
        } /* 'M': an optimizer's round markers, nothing to draw */
        if (st == KO_OK && c->pass == 1)
            s->rows = next;
        if (st == KO_OK && s->prog && s->prog->fn)
            s->prog->fn(s->prog->ctx, c->pass, b.end, size, next);
    }
    if (st == KO_OK && !header) {
        snprintf(s->err, s->errlen,
                 "%s: %s: no fingerprint block (a run stopped before it "
                 "wrote one), nothing to draw",
                 s->path, size == 0 ? "empty" : "cut short");
        st = KO_ERR_INPUT;
    }
    ko_store_reader_close(rd);
    ko_store_dict_free(&dict);
    return st;
}

int ko_cloud_from_store(const char *path, const ko_problem *p,
                        const ko_cloud_run *run, ko_cloud *c,
                        const ko_cloud_progress *prog, char *note,
                        size_t notelen, char *err, size_t errlen)
{
    store_read s;
    memset(&s, 0, sizeof s);
    s.path = path;
    s.p = p;
    s.run = run;
    s.c = c;
    s.prog = prog;
    s.torn_at = -1;
    s.note = note;
    s.notelen = notelen;
    s.err = err;
    s.errlen = errlen;
    if (note && notelen)
        note[0] = '\0';
    int st = store_pass(&s);
    if (st == KO_OK && s.regen)
        st = make_sampler(&s);
    if (st == KO_OK)
        st = ko_cloud_plan(c);
    if (st == KO_OK) {
        st = store_pass(&s);
    }
    if (st == KO_OK && c->nf + c->ni != c->capf + c->capi) {
        snprintf(err, errlen,
                 "%s changed while it was read (a second read found other "
                 "rows): make the report again",
                 path);
        st = KO_ERR_INPUT;
    }
    size_t nl = note ? strlen(note) : 0;
    if (st == KO_OK && s.torn_at >= 0 && nl + 1 < notelen)
        snprintf(note + nl, notelen - nl,
                 "%s%s ends in a block cut short at byte %lld (a run stopped "
                 "while writing it): the %llu designs before it are drawn",
                 nl ? "; " : "", path, s.torn_at, (unsigned long long)s.rows);
    ko_sampler_destroy(s.sampler);
    return st;
}
