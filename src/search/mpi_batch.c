/* mpi_batch.c - the batch evaluator over MPI ranks (see mpi_batch.h and
 * docs/mpi.md for the protocol and its scaling model). */
#include "search/mpi_batch.h"
#include "kneeopt/archive.h"
#include "kneeopt/status.h"
#include "search/proposer.h"

#include <mpi.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#ifdef _OPENMP
#include <omp.h>
#endif

/* Message tags (all messages go between rank 0 and one worker). */
enum {
    TAG_MEET = 1,    /* worker -> 0: ready or not (meet_msg) */
    TAG_VERDICT = 2, /* 0 -> worker: go or not (verdict_msg) */
    TAG_CHUNK = 3,   /* 0 -> worker: chunk_hdr + designs */
    TAG_RESULT = 4,  /* worker -> 0: chunk_hdr + evaluations + values */
    TAG_STOP = 5,    /* 0 -> worker: int exit status */
    TAG_TASK = 6,    /* 0 -> worker: uint64 index + a proposer's task */
    TAG_TASK_OUT = 7 /* worker -> 0: uint64 index, int32 status, output */
};

/* Rank 0 evaluates chunks itself between serving requests only in small
 * jobs: in a large one a chunk of its own would keep every worker whose
 * chunk ends meanwhile waiting for its next (docs/mpi.md). */
#define MASTER_EVAL_MAX_RANKS 8
/* Chunks a batch is cut into per rank: enough for the ranks that drew
 * cheap (infeasible, early-stopping) designs to take more. */
#define CHUNKS_PER_RANK 8

typedef struct meet_msg {
    int st;                /* KO_OK: ready */
    int threads;           /* OpenMP threads of the rank */
    int nvars;             /* the problem's design variables */
    int eval_size;         /* sizeof(ko_design_eval): one build */
    unsigned long long hash; /* ko_problem_fingerprint */
    char host[64];
    char msg[1024]; /* why not ready */
} meet_msg;

typedef struct verdict_msg {
    int go; /* 1: every rank ready */
    int rc; /* exit status when not */
} verdict_msg;

typedef struct chunk_hdr {
    uint64_t first; /* index of the chunk's first design in the batch */
    uint32_t n;     /* designs */
    uint32_t nval;  /* smooth values per design (0: none) */
    int32_t status; /* result: KO_OK or the worst status */
    int32_t pad;
} chunk_hdr;

/* The job's state: one per process, like MPI's own (a process joins one
 * MPI job, once), so it is the one module state outside an object. */
static struct {
    int rank, size;
    int initialized; /* MPI_Init_thread was called */
    int met, go, finished;
    int rc;              /* a worker's exit status: rank 0's */
    int width;           /* threads of all ranks */
    int nvars;
    uint64_t *evaluated; /* designs per rank (rank 0), then tasks */
    ko_eval_backend backend;
} job = {0, 1, 0, 0, 0, 0, 0, 1, 0, NULL, {NULL, NULL, NULL, NULL}};

/* MPI_Probe that sleeps while it waits.  Open MPI's blocking calls spin
 * on the CPU: an idle worker (between batches) or rank 0 waiting for the
 * last chunks would take a core from the ranks still evaluating, when
 * ranks share cores.  Polls at once, then after sleeps of 20 us doubling
 * to 1 ms: at most 1 ms late, against chunks of many milliseconds. */
static void probe_wait(int source, int tag, MPI_Status *ms)
{
    long ns = 20000;
    for (int spins = 0;; spins++) {
        int flag = 0;
        MPI_Iprobe(source, tag, MPI_COMM_WORLD, &flag, ms);
        if (flag)
            return;
        if (spins < 50)
            continue;
        struct timespec ts = {0, ns};
        nanosleep(&ts, NULL);
        if (ns < 1000000)
            ns *= 2;
    }
}

int ko_mpi_init(int *argc, char ***argv, char *err, size_t errlen)
{
    int provided = 0;
    /* Started by hand, not by a launcher (mpirun, srun): a process of
     * its own, without MPI.  MPI_Init would make it a "singleton" and
     * start an Open MPI daemon for it, a second at every start. */
    static const char *const launched[] = {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK",
                                           "PMI_RANK", "PMI_SIZE"};
    int by_launcher = 0;
    for (size_t i = 0; i < sizeof launched / sizeof launched[0]; i++)
        by_launcher |= getenv(launched[i]) != NULL;
    if (!by_launcher)
        return KO_OK;
    job.initialized = 1;
    if (MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided) !=
        MPI_SUCCESS) {
        snprintf(err, errlen, "MPI_Init_thread failed");
        return KO_ERR_INTERNAL;
    }
    MPI_Comm_rank(MPI_COMM_WORLD, &job.rank);
    MPI_Comm_size(MPI_COMM_WORLD, &job.size);
    /* the launcher says each process its rank: a different one from
     * MPI_Comm_rank means a stub answered (the sequential MUMPS under
     * Ipopt exports one; CMakeLists.txt links Open MPI before it).
     * mpirun sets OMPI_COMM_WORLD_RANK; srun's direct launch only the
     * PMIx or PMI variable. */
    static const char *const rank_vars[] = {"OMPI_COMM_WORLD_RANK",
                                            "PMIX_RANK", "PMI_RANK"};
    const char *env = NULL;
    for (size_t i = 0; !env && i < sizeof rank_vars / sizeof rank_vars[0]; i++)
        env = getenv(rank_vars[i]);
    if (env && atoi(env) != job.rank) {
        snprintf(err, errlen,
                 "MPI_Comm_rank gives rank %d where the launcher started "
                 "rank %s: the program was linked with another library's "
                 "MPI stubs before Open MPI",
                 job.rank, env);
        return KO_ERR_INTERNAL;
    }
    if (provided < MPI_THREAD_FUNNELED) {
        /* OpenMP threads beside MPI need at least funneled */
        snprintf(err, errlen,
                 "the MPI library gives thread level %d, below "
                 "MPI_THREAD_FUNNELED",
                 provided);
        return KO_ERR_INTERNAL;
    }
    return KO_OK;
}

int ko_mpi_rank(void)
{
    return job.rank;
}

int ko_mpi_size(void)
{
    return job.size;
}

uint64_t ko_mpi_evaluated(int r)
{
    return job.evaluated && r >= 0 && r < job.size ? job.evaluated[r] : 0;
}

uint64_t ko_mpi_tasks(int r)
{
    return job.evaluated && r >= 0 && r < job.size
               ? job.evaluated[job.size + r]
               : 0;
}

/* ------------------------------------------------------------ meeting */

static void fill_meet(meet_msg *m, int st, const char *msg,
                      const ko_problem *p, int threads)
{
    memset(m, 0, sizeof *m);
    m->st = st;
#ifdef _OPENMP
    m->threads = threads > 0 ? threads : omp_get_max_threads();
#else
    (void)threads;
    m->threads = 1;
#endif
    m->nvars = p && p->design ? p->design->nvars : 0;
    m->eval_size = (int)sizeof(ko_design_eval);
    m->hash = p ? p->hash : 0;
    if (gethostname(m->host, sizeof m->host - 1) != 0)
        snprintf(m->host, sizeof m->host, "?");
    snprintf(m->msg, sizeof m->msg, "%s", msg ? msg : "");
}

/* A worker's message without its "kneeopt: error: " and trailing lines. */
static void first_line(const char *in, char *out, size_t len)
{
    const char *s = in;
    const char *pre = "kneeopt: error: ";
    if (!strncmp(s, pre, strlen(pre)))
        s += strlen(pre);
    size_t n = strcspn(s, "\n");
    if (n >= len)
        n = len - 1;
    memcpy(out, s, n);
    out[n] = '\0';
}

static int meet(int st, const char *msg, const ko_problem *p, int threads,
                int rc, char *err, size_t errlen)
{
    if (err && errlen)
        err[0] = '\0';
    job.met = 1;
    meet_msg me;
    fill_meet(&me, st, msg, p, threads);
    verdict_msg v = {0, rc};
    if (job.rank > 0) {
        MPI_Send(&me, (int)sizeof me, MPI_BYTE, 0, TAG_MEET, MPI_COMM_WORLD);
        MPI_Recv(&v, (int)sizeof v, MPI_BYTE, 0, TAG_VERDICT, MPI_COMM_WORLD,
                 MPI_STATUS_IGNORE);
        job.go = v.go;
        job.rc = v.rc;
        job.nvars = me.nvars;
        return v.go ? KO_OK : KO_ERR_INPUT;
    }
    /* rank 0: every worker's word, the lowest failing rank reported */
    int go = st == KO_OK, bad = -1, width = me.threads;
    meet_msg *all = calloc((size_t)job.size, sizeof *all);
    if (!all)
        MPI_Abort(MPI_COMM_WORLD, 1); /* cannot even say why to the others */
    for (int k = 1; k < job.size; k++) {
        MPI_Status ms;
        meet_msg m;
        MPI_Recv(&m, (int)sizeof m, MPI_BYTE, MPI_ANY_SOURCE, TAG_MEET,
                 MPI_COMM_WORLD, &ms);
        all[ms.MPI_SOURCE] = m;
    }
    for (int r = 1; r < job.size; r++) {
        meet_msg *m = &all[r];
        width += m->threads;
        char why[1100] = "";
        if (m->st != KO_OK) {
            first_line(m->msg[0] ? m->msg : "stopped before the work", why,
                       sizeof why);
        } else if (st == KO_OK &&
                   (m->hash != me.hash || m->nvars != me.nvars ||
                    m->eval_size != me.eval_size)) {
            snprintf(why, sizeof why,
                     "its problem (hash %016llx, %d variables) is not rank "
                     "0's (hash %016llx, %d variables): every rank must "
                     "read the same problem file with the same kneeopt",
                     m->hash, m->nvars, me.hash, me.nvars);
        }
        if (why[0]) {
            go = 0;
            if (bad < 0) {
                bad = r;
                if (st == KO_OK && err && errlen)
                    snprintf(err, errlen, "rank %d (%s): %s", r, m->host,
                             why);
            }
        }
    }
    free(all);
    v.go = go;
    if (!go && st == KO_OK)
        v.rc = 2; /* rank 0 reports the worker's input error: exit 2 */
    for (int r = 1; r < job.size; r++)
        MPI_Send(&v, (int)sizeof v, MPI_BYTE, r, TAG_VERDICT, MPI_COMM_WORLD);
    job.go = go;
    job.width = width;
    job.nvars = me.nvars;
    if (go) {
        job.evaluated = calloc(2 * (size_t)job.size, sizeof *job.evaluated);
        if (!job.evaluated)
            MPI_Abort(MPI_COMM_WORLD, 1);
    }
    return go ? KO_OK : KO_ERR_INPUT;
}

int ko_mpi_meet(int st, const char *msg, const ko_problem *p, int threads,
                char *err, size_t errlen)
{
    if (job.met)
        return KO_ERR_ARG;
    return meet(st, msg, p, threads, 0, err, errlen);
}

/* ------------------------------------------------------------ rank 0 */

typedef struct dispatch {
    const double *designs;
    ko_design_eval *results;
    double *vals;
    size_t n, nval, chunk, nchunks, next, done;
    int nv;
    int status;
    char *out;      /* packed chunk messages, one slot per chunk */
    size_t out_len; /* bytes of a slot */
    MPI_Request *req;
    char *in; /* one received result */
    size_t in_len;
} dispatch;

static void send_chunk(dispatch *d, int w)
{
    size_t k = d->next++;
    size_t first = k * d->chunk;
    size_t cnt = d->n - first < d->chunk ? d->n - first : d->chunk;
    char *slot = d->out + k * d->out_len;
    chunk_hdr h = {first, (uint32_t)cnt, (uint32_t)d->nval, KO_OK, 0};
    memcpy(slot, &h, sizeof h);
    size_t bytes = cnt * (size_t)d->nv * sizeof(double);
    memcpy(slot + sizeof h, d->designs + first * (size_t)d->nv, bytes);
    MPI_Isend(slot, (int)(sizeof h + bytes), MPI_BYTE, w, TAG_CHUNK,
              MPI_COMM_WORLD, &d->req[k]);
}

/* Receives one result (blocking) and hands its sender the next chunk. */
static void take_result(dispatch *d)
{
    MPI_Status ms;
    int bytes = 0;
    probe_wait(MPI_ANY_SOURCE, TAG_RESULT, &ms);
    MPI_Get_count(&ms, MPI_BYTE, &bytes);
    if ((size_t)bytes > d->in_len) {
        /* a worker of another build: refused by the meeting, cannot be */
        MPI_Abort(MPI_COMM_WORLD, 1);
    }
    MPI_Recv(d->in, bytes, MPI_BYTE, ms.MPI_SOURCE, TAG_RESULT,
             MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    chunk_hdr h;
    memcpy(&h, d->in, sizeof h);
    if (h.first + h.n > d->n ||
        (size_t)bytes != sizeof h + h.n * (sizeof(ko_design_eval) +
                                           (size_t)h.nval * sizeof(double)))
        MPI_Abort(MPI_COMM_WORLD, 1);
    memcpy(d->results + h.first, d->in + sizeof h,
           h.n * sizeof(ko_design_eval));
    if (d->vals && h.nval)
        memcpy(d->vals + h.first * d->nval,
               d->in + sizeof h + h.n * sizeof(ko_design_eval),
               (size_t)h.n * d->nval * sizeof(double));
    if (h.status != KO_OK)
        d->status = h.status;
    job.evaluated[ms.MPI_SOURCE] += h.n;
    d->done++;
    if (d->next < d->nchunks)
        send_chunk(d, ms.MPI_SOURCE);
}

static int mpi_run(void *ctx, ko_evaluator *local, const double *designs,
                   size_t n, ko_design_eval *results, double *vals,
                   size_t nval)
{
    (void)ctx;
    int main_thread = 0;
    MPI_Is_thread_main(&main_thread);
#ifdef _OPENMP
    if (omp_in_parallel())
        main_thread = 0;
#endif
    if (!main_thread || job.size < 2 || !job.go || n == 0)
        return ko_evaluator_run_local(local, designs, n, results, vals, nval);
    dispatch d = {0};
    d.designs = designs;
    d.results = results;
    d.vals = vals;
    d.n = n;
    d.nval = vals ? nval : 0;
    d.nv = job.nvars;
    d.status = KO_OK;
    size_t parts = (size_t)job.size * CHUNKS_PER_RANK;
    d.chunk = (n + parts - 1) / parts;
    d.nchunks = (n + d.chunk - 1) / d.chunk;
    d.out_len = sizeof(chunk_hdr) + d.chunk * (size_t)d.nv * sizeof(double);
    d.in_len = sizeof(chunk_hdr) +
               d.chunk * (sizeof(ko_design_eval) + d.nval * sizeof(double));
    d.out = malloc(d.nchunks * d.out_len);
    d.in = malloc(d.in_len);
    d.req = malloc(d.nchunks * sizeof *d.req);
    if (!d.out || !d.in || !d.req) {
        free(d.out);
        free(d.in);
        free(d.req);
        return KO_ERR_NOMEM;
    }
    for (size_t k = 0; k < d.nchunks; k++)
        d.req[k] = MPI_REQUEST_NULL;
    /* two chunks each: one to work on, one waiting, so that a worker
     * never waits for rank 0 between chunks */
    for (int depth = 0; depth < 2; depth++)
        for (int w = 1; w < job.size && d.next < d.nchunks; w++)
            send_chunk(&d, w);
    const int self = job.size <= MASTER_EVAL_MAX_RANKS;
    while (d.done < d.nchunks) {
        int flag = 1;
        while (flag && d.done < d.nchunks) {
            MPI_Iprobe(MPI_ANY_SOURCE, TAG_RESULT, MPI_COMM_WORLD, &flag,
                       MPI_STATUS_IGNORE);
            if (flag)
                take_result(&d);
        }
        if (self && d.next < d.nchunks) {
            size_t k = d.next++;
            size_t first = k * d.chunk;
            size_t cnt = n - first < d.chunk ? n - first : d.chunk;
            int st = ko_evaluator_run_local(
                local, designs + first * (size_t)d.nv, cnt, results + first,
                d.vals ? d.vals + first * d.nval : NULL, nval);
            if (st != KO_OK)
                d.status = st;
            job.evaluated[0] += cnt;
            d.done++;
        } else if (d.done < d.nchunks) {
            take_result(&d);
        }
    }
    MPI_Waitall((int)d.nchunks, d.req, MPI_STATUSES_IGNORE);
    free(d.out);
    free(d.in);
    free(d.req);
    return d.status;
}

/* A task message: its index and status, then its bytes. */
typedef struct task_hdr {
    uint64_t k;
    int32_t status;
    int32_t pad;
} task_hdr;

static void send_task(size_t k, int w, const void *const *in,
                      const size_t *in_len, char **buf, MPI_Request *req)
{
    task_hdr h = {k, KO_OK, 0};
    buf[k] = malloc(sizeof h + in_len[k]);
    if (!buf[k])
        MPI_Abort(MPI_COMM_WORLD, 1);
    memcpy(buf[k], &h, sizeof h);
    memcpy(buf[k] + sizeof h, in[k], in_len[k]);
    MPI_Isend(buf[k], (int)(sizeof h + in_len[k]), MPI_BYTE, w, TAG_TASK,
              MPI_COMM_WORLD, &req[k]);
}

/* An optimizer's round of independent tasks: one task at a time to each
 * worker (a task is a whole local optimization, seconds long: holding a
 * second one back would only leave another rank idle at the end). */
static int mpi_tasks(void *ctx, size_t n, const void *const *in,
                     const size_t *in_len, void **out, size_t *out_len,
                     int (*local)(void *self, const void *in, size_t in_len,
                                  void **out, size_t *out_len),
                     void *self)
{
    (void)ctx;
    int main_thread = 0;
    MPI_Is_thread_main(&main_thread);
#ifdef _OPENMP
    if (omp_in_parallel())
        main_thread = 0;
#endif
    if (!main_thread || job.size < 2 || !job.go)
        return KO_ERR_ARG;
    char **buf = calloc(n, sizeof *buf);
    MPI_Request *req = malloc(n * sizeof *req);
    if (!buf || !req) {
        free(buf);
        free(req);
        return KO_ERR_NOMEM;
    }
    for (size_t k = 0; k < n; k++) {
        req[k] = MPI_REQUEST_NULL;
        out[k] = NULL;
        out_len[k] = 0;
    }
    size_t next = 0, done = 0;
    int status = KO_OK;
    for (int w = 1; w < job.size && next < n; w++, next++)
        send_task(next, w, in, in_len, buf, req);
    const int self_runs = job.size <= MASTER_EVAL_MAX_RANKS;
    while (done < n) {
        int flag = 0;
        MPI_Status ms;
        if (self_runs && next < n)
            MPI_Iprobe(MPI_ANY_SOURCE, TAG_TASK_OUT, MPI_COMM_WORLD, &flag,
                       &ms);
        if (self_runs && next < n && !flag) {
            size_t k = next++;
            int st = local(self, in[k], in_len[k], &out[k], &out_len[k]);
            job.evaluated[job.size]++;
            if (st != KO_OK && status == KO_OK)
                status = st;
            done++;
            continue;
        }
        if (!flag)
            probe_wait(MPI_ANY_SOURCE, TAG_TASK_OUT, &ms);
        int bytes = 0;
        MPI_Get_count(&ms, MPI_BYTE, &bytes);
        char *b = malloc((size_t)bytes);
        if (!b || (size_t)bytes < sizeof(task_hdr))
            MPI_Abort(MPI_COMM_WORLD, 1);
        MPI_Recv(b, bytes, MPI_BYTE, ms.MPI_SOURCE, TAG_TASK_OUT,
                 MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        task_hdr h;
        memcpy(&h, b, sizeof h);
        if (h.k >= n || out[h.k])
            MPI_Abort(MPI_COMM_WORLD, 1);
        if (h.status != KO_OK && status == KO_OK)
            status = h.status;
        out_len[h.k] = (size_t)bytes - sizeof h;
        out[h.k] = malloc(out_len[h.k] ? out_len[h.k] : 1);
        if (!out[h.k])
            MPI_Abort(MPI_COMM_WORLD, 1);
        memcpy(out[h.k], b + sizeof h, out_len[h.k]);
        free(b);
        job.evaluated[job.size + ms.MPI_SOURCE]++;
        done++;
        if (next < n)
            send_task(next++, ms.MPI_SOURCE, in, in_len, buf, req);
    }
    MPI_Waitall((int)n, req, MPI_STATUSES_IGNORE);
    for (size_t k = 0; k < n; k++)
        free(buf[k]);
    free(buf);
    free(req);
    return status;
}

static int mpi_width(void *ctx)
{
    (void)ctx;
    return job.width;
}

const ko_eval_backend *ko_mpi_backend(void)
{
    if (job.rank != 0 || !job.go)
        return NULL;
    job.backend.run = mpi_run;
    job.backend.width = mpi_width;
    job.backend.tasks = mpi_tasks;
    job.backend.ctx = NULL;
    return &job.backend;
}

/* ------------------------------------------------------------ workers */

/* The test hook of docs/mpi.md: KNEEOPT_MPI_TEST_KILL=RANK:CHUNKS kills
 * rank RANK (SIGKILL, as a crashed node) before its chunk CHUNKS + 1. */
static long kill_after(void)
{
    const char *s = getenv("KNEEOPT_MPI_TEST_KILL");
    int r;
    long c;
    if (s && sscanf(s, "%d:%ld", &r, &c) == 2 && r == job.rank && r > 0)
        return c;
    return -1;
}

static int no_design(void *core, uint64_t id, double *v)
{
    (void)core;
    (void)id;
    (void)v;
    return KO_ERR_ARG;
}

/* A worker's copy of the search's proposer, for its tasks: made from the
 * same problem and options as rank 0's (the archive it starts from is
 * empty; a task is given all it reads from rank 0's). */
typedef struct worker_prop {
    const ko_proposer_class *pc;
    void *self;
    ko_prop_env env;
    ko_archive *archive;
    ko_design_eval nominal;
    double ref_min[KO_MAX_OBJ];
} worker_prop;

static int worker_prop_make(worker_prop *w, const ko_problem *p,
                            const ko_search_opts *so, ko_evaluator *ev)
{
    const char *name;
    char err[512];
    double v[KO_MAX_DVARS];
    ko_design_ws *ws = NULL;
    if (!so || !(w->pc = ko_proposer_find(so->algorithm, &name)) ||
        !w->pc->run_task)
        return KO_ERR_ARG;
    int st = ko_design_ws_create(p, &ws);
    if (st == KO_OK) {
        ko_design_nominal(p, v);
        st = ko_design_evaluate(p, v, ws, &w->nominal);
    }
    ko_design_ws_destroy(ws);
    if (st == KO_OK)
        st = ko_archive_create(p->design->nobj, &w->archive);
    if (st != KO_OK)
        return st;
    ko_design_ref_min(p, &w->nominal, w->ref_min);
    w->env.p = p;
    w->env.o = so;
    w->env.ev = ev;
    w->env.archive = w->archive;
    w->env.ref_min = w->ref_min;
    w->env.nominal = &w->nominal;
    w->env.design_of = no_design;
    w->env.core = NULL;
    return w->pc->create(&w->env, name, &w->self, err, sizeof err);
}

static void worker_prop_free(worker_prop *w)
{
    if (w->pc && w->self)
        w->pc->destroy(w->self);
    ko_archive_destroy(w->archive);
}

/* Runs one task message of in (bytes long) and sends its output. */
static void serve_task(worker_prop *w, int *made, const ko_problem *p,
                       const ko_search_opts *so, ko_evaluator *ev,
                       const char *in, int bytes, ko_mpi_task_fn run,
                       void *run_self)
{
    task_hdr h;
    memcpy(&h, in, sizeof h);
    void *out = NULL;
    size_t out_len = 0;
    if (run) {
        h.status = run(run_self, in + sizeof h, (size_t)bytes - sizeof h,
                       &out, &out_len);
    } else if (!*made) {
        h.status = worker_prop_make(w, p, so, ev);
        *made = h.status == KO_OK ? 1 : -1;
    } else if (*made < 0) {
        h.status = KO_ERR_ARG;
    }
    if (!run && *made > 0)
        h.status = w->pc->run_task(w->self, in + sizeof h,
                                   (size_t)bytes - sizeof h, &out, &out_len);
    if (h.status != KO_OK)
        out_len = 0;
    char *b = malloc(sizeof h + out_len);
    if (!b)
        MPI_Abort(MPI_COMM_WORLD, 1);
    memcpy(b, &h, sizeof h);
    if (out_len)
        memcpy(b + sizeof h, out, out_len);
    free(out);
    MPI_Send(b, (int)(sizeof h + out_len), MPI_BYTE, 0, TAG_TASK_OUT,
             MPI_COMM_WORLD);
    free(b);
}

/* Serves rank 0: chunks with an evaluator over p and tasks with so's
 * proposer, or (run given) tasks only, each run by run(run_self, ...). */
static int serve(const ko_problem *p, int threads, const ko_search_opts *so,
                 ko_mpi_task_fn run, void *run_self)
{
    worker_prop wp;
    memset(&wp, 0, sizeof wp);
    int made = 0;
    ko_evaluator *ev = NULL;
    const int nv = run ? 0 : p->design->nvars;
    if (!run && ko_evaluator_create(p, threads, &ev) != KO_OK)
        MPI_Abort(MPI_COMM_WORLD, 1);
    long die = kill_after(), chunks = 0;
    char *in = NULL, *out[2] = {NULL, NULL};
    size_t in_cap = 0, out_cap[2] = {0, 0};
    MPI_Request req[2] = {MPI_REQUEST_NULL, MPI_REQUEST_NULL};
    int cur = 0, rc = 0;
    for (;;) {
        MPI_Status ms;
        int bytes = 0;
        probe_wait(0, MPI_ANY_TAG, &ms);
        MPI_Get_count(&ms, MPI_BYTE, &bytes);
        if (ms.MPI_TAG == TAG_STOP) {
            MPI_Recv(&rc, 1, MPI_INT, 0, TAG_STOP, MPI_COMM_WORLD,
                     MPI_STATUS_IGNORE);
            job.rc = rc;
            break;
        }
        if ((size_t)bytes > in_cap) {
            free(in);
            in_cap = (size_t)bytes;
            if (!(in = malloc(in_cap)))
                MPI_Abort(MPI_COMM_WORLD, 1);
        }
        MPI_Recv(in, bytes, MPI_BYTE, 0, ms.MPI_TAG, MPI_COMM_WORLD,
                 MPI_STATUS_IGNORE);
        if (ms.MPI_TAG == TAG_TASK && (size_t)bytes >= sizeof(task_hdr)) {
            if (die >= 0 && chunks == die)
                raise(SIGKILL);
            chunks++;
            serve_task(&wp, &made, p, so, ev, in, bytes, run, run_self);
            continue;
        }
        chunk_hdr h;
        memcpy(&h, in, sizeof h);
        if (ms.MPI_TAG != TAG_CHUNK || !ev ||
            (size_t)bytes != sizeof h + (size_t)h.n * (size_t)nv * sizeof(double))
            MPI_Abort(MPI_COMM_WORLD, 1);
        if (die >= 0 && chunks == die)
            raise(SIGKILL);
        chunks++;
        /* the result buffer sent two chunks ago is free again */
        MPI_Wait(&req[cur], MPI_STATUS_IGNORE);
        size_t need = sizeof h + (size_t)h.n * (sizeof(ko_design_eval) +
                                                h.nval * sizeof(double));
        if (need > out_cap[cur]) {
            free(out[cur]);
            out_cap[cur] = need;
            if (!(out[cur] = malloc(need)))
                MPI_Abort(MPI_COMM_WORLD, 1);
        }
        ko_design_eval *ev_out = (ko_design_eval *)(void *)(out[cur] + sizeof h);
        double *vals = h.nval ? (double *)(void *)(out[cur] + sizeof h +
                                                   h.n * sizeof(ko_design_eval))
                              : NULL;
        /* out[cur] is malloc'd: aligned for both; the offsets are
         * multiples of 8 (chunk_hdr is 24 bytes, ko_design_eval holds
         * doubles) */
        h.status = ko_evaluator_run_local(ev, (const double *)(void *)(in + sizeof h),
                                          h.n, ev_out, vals, h.nval);
        memcpy(out[cur], &h, sizeof h);
        MPI_Isend(out[cur], (int)need, MPI_BYTE, 0, TAG_RESULT, MPI_COMM_WORLD,
                  &req[cur]);
        cur ^= 1;
    }
    MPI_Waitall(2, req, MPI_STATUSES_IGNORE);
    free(in);
    free(out[0]);
    free(out[1]);
    worker_prop_free(&wp);
    ko_evaluator_destroy(ev);
    return rc;
}

int ko_mpi_serve(const ko_problem *p, int threads, const ko_search_opts *so)
{
    return serve(p, threads, so, NULL, NULL);
}

int ko_mpi_serve_tasks(const ko_problem *p, ko_mpi_task_fn run, void *self)
{
    return serve(p, 0, NULL, run, self);
}

/* ------------------------------------------------------------ the end */

int ko_mpi_finish(int rc, const char *text)
{
    if (job.finished)
        return rc;
    job.finished = 1;
    if (job.size > 1 && !job.met) {
        /* left before the meeting (an error, --help): say so */
        meet(rc ? rc : 1, text && *text ? text : "left before the work", NULL,
             0, rc, NULL, 0);
    } else if (job.size > 1 && job.rank == 0 && job.go) {
        for (int r = 1; r < job.size; r++)
            MPI_Send(&rc, 1, MPI_INT, r, TAG_STOP, MPI_COMM_WORLD);
    }
    if (job.size > 1 && job.rank > 0)
        rc = job.rc;
    free(job.evaluated);
    job.evaluated = NULL;
    if (job.initialized)
        MPI_Finalize();
    return rc;
}
