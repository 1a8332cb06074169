/*
 * bench_mpi.c - the inputs of the MPI scaling model of docs/mpi.md,
 * measured on this machine, and the model's answers.
 *
 *   mpirun -n 2 kneeopt_bench_mpi [DESIGN_PROBLEM] [--designs N]
 *
 * Measures (ranks 0 and 1):
 *   - the one-way time of a message of the sizes the batch evaluator
 *     sends (a chunk's header, a chunk of designs, a chunk of
 *     evaluations), as half the round trip of a ping-pong, median of 7
 *     runs of 200 round trips: latency alpha and bandwidth beta;
 *   - t_d, the time to evaluate one design on one thread (rank 0, the
 *     first N points of the Sobol sample, feasible and infeasible
 *     alike, as a search sees them).
 * Then prints, for P ranks of one thread, the communication share of a
 * batch of B designs and the smallest batch that keeps it under 5 %, with
 * the measured alpha and beta and with a cluster's (2 us, 10 GB/s).
 */
#include <math.h>
#include <mpi.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io/clock.h"
#include "kneeopt/design.h"
#include "kneeopt/problem.h"
#include "kneeopt/sampler.h"
#include "kneeopt/search.h"
#include "kneeopt/status.h"

/* As src/search/mpi_batch.c. */
#define CHUNKS_PER_RANK 8
#define HDR 24

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* One-way seconds of a message of n bytes (ranks 0 and 1). */
static double one_way(int rank, size_t n, char *buf)
{
    double t[7];
    const int reps = 200;
    for (int r = 0; r < 7; r++) {
        MPI_Barrier(MPI_COMM_WORLD);
        double t0 = MPI_Wtime();
        for (int i = 0; i < reps; i++) {
            if (rank == 0) {
                MPI_Send(buf, (int)n, MPI_BYTE, 1, 1, MPI_COMM_WORLD);
                MPI_Recv(buf, (int)n, MPI_BYTE, 1, 1, MPI_COMM_WORLD,
                         MPI_STATUS_IGNORE);
            } else if (rank == 1) {
                MPI_Recv(buf, (int)n, MPI_BYTE, 0, 1, MPI_COMM_WORLD,
                         MPI_STATUS_IGNORE);
                MPI_Send(buf, (int)n, MPI_BYTE, 0, 1, MPI_COMM_WORLD);
            }
        }
        t[r] = (MPI_Wtime() - t0) / (2.0 * reps);
    }
    qsort(t, 7, sizeof t[0], cmp_double);
    return t[3];
}

/* Communication share of a batch of B designs on P ranks of T threads:
 * rank 0 sends and receives 2 k P messages (k chunks a rank) and B (s_in
 * + s_out) bytes, against the ranks' evaluation time B t_d / (P T). */
static double share(double B, double P, double T, double a, double bw,
                    double td, double bytes)
{
    double comm = 2.0 * CHUNKS_PER_RANK * P * a + B * bytes / bw;
    double eval = B * td / (P * T);
    return comm / (comm + eval);
}

/* Smallest B with share <= 5 %, or INFINITY when rank 0's bandwidth
 * alone exceeds it. */
static double batch_for_5pct(double P, double T, double a, double bw,
                             double td, double bytes)
{
    double r = 0.05 / 0.95; /* comm <= r * eval */
    double den = r * td / (P * T) - bytes / bw;
    return den > 0 ? 2.0 * CHUNKS_PER_RANK * P * a / den : (double)INFINITY;
}

static void model(const char *what, double a, double bw, double td,
                  double bytes)
{
    printf("model (%s: alpha %.2f us, beta %.2f GB/s, t_d %.1f us, %.0f "
           "bytes a design):\n",
           what, a * 1e6, bw / 1e9, td * 1e6, bytes);
    printf("  %6s %14s %14s %16s\n", "ranks", "share B=256P", "share B=2048P",
           "B for 5 %");
    const double ps[] = {2, 16, 128, 1000, 4000};
    for (size_t i = 0; i < sizeof ps / sizeof ps[0]; i++) {
        double P = ps[i];
        double b5 = batch_for_5pct(P, 1, a, bw, td, bytes);
        char b5s[48];
        if (isfinite(b5))
            snprintf(b5s, sizeof b5s, "%.0f (%.0f/rank)", ceil(b5),
                     ceil(b5 / P));
        else
            snprintf(b5s, sizeof b5s, "none");
        printf("  %6.0f %13.2f%% %13.2f%% %16s\n", P,
               100 * share(256 * P, P, 1, a, bw, td, bytes),
               100 * share(2048 * P, P, 1, a, bw, td, bytes), b5s);
    }
    printf("  ranks at which rank 0's link alone takes 5 %%: %.0f\n",
           0.05 / 0.95 * td * bw / bytes);
}

int main(int argc, char **argv)
{
    int provided, rank, size;
    MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    if (size < 2) {
        fprintf(stderr, "bench_mpi: run with mpirun -n 2\n");
        MPI_Finalize();
        return 2;
    }
    const char *path = KO_SOURCE_DIR "/problems/hinge_design.yaml";
    size_t nd = 400;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--designs") && i + 1 < argc)
            nd = (size_t)strtoul(argv[++i], NULL, 10);
        else
            path = argv[i];
    }
    ko_problem *p = NULL;
    char err[1024];
    int st = ko_problem_load(path, NULL, 0, &p, err, sizeof err);
    if (st == KO_OK && p->design)
        st = ko_design_prepare(p, NULL, err, sizeof err);
    if (st != KO_OK || !p->design) {
        if (rank == 0)
            fprintf(stderr, "bench_mpi: %s\n", st ? err : "no design");
        MPI_Abort(MPI_COMM_WORLD, 2);
    }
    const int nv = p->design->nvars;
    const size_t c = 16; /* a chunk of 16 designs */
    size_t sizes[3] = {HDR, HDR + c * (size_t)nv * sizeof(double),
                       HDR + c * sizeof(ko_design_eval)};
    char *buf = calloc(1, sizes[2]);
    double t[3];
    for (int k = 0; k < 3; k++)
        t[k] = one_way(rank, sizes[k], buf);
    free(buf);
    if (rank == 0) {
        /* t_d on one thread */
        ko_sampler *g = NULL;
        ko_evaluator *ev = NULL;
        double *v = malloc(nd * (size_t)nv * sizeof *v);
        ko_design_eval *e = malloc(nd * sizeof *e);
        if (!v || !e ||
            ko_sampler_create(KO_SAMPLER_SOBOL, nv, nd, 1, &g) != KO_OK ||
            ko_evaluator_create(p, 1, &ev) != KO_OK)
            MPI_Abort(MPI_COMM_WORLD, 1);
        for (size_t i = 0; i < nd; i++) {
            double u[64];
            ko_sampler_point(g, i, u);
            for (int j = 0; j < nv; j++) {
                const ko_design_var *dv = &p->design->vars[j];
                v[i * (size_t)nv + (size_t)j] =
                    dv->lower + u[j] * (dv->upper - dv->lower);
            }
        }
        double t0 = ko_now();
        ko_evaluator_run_local(ev, v, nd, e, NULL, 0);
        double td = (ko_now() - t0) / (double)nd;
        size_t feas = 0;
        for (size_t i = 0; i < nd; i++)
            feas += (size_t)e[i].feasible;
        double alpha = t[0];
        double beta = (double)(sizes[2] - sizes[0]) / fmax(t[2] - t[0], 1e-12);
        double bytes = (double)nv * sizeof(double) + sizeof(ko_design_eval);
        printf("messages (one way, median): %zu B %.2f us, %zu B %.2f us, "
               "%zu B %.2f us\n",
               sizes[0], 1e6 * t[0], sizes[1], 1e6 * t[1], sizes[2],
               1e6 * t[2]);
        printf("per design: %d variables out (%d B), one evaluation back "
               "(%zu B)\n",
               nv, nv * (int)sizeof(double), sizeof(ko_design_eval));
        printf("t_d: %.1f us a design on one thread (%zu designs, %zu "
               "feasible)\n",
               1e6 * td, nd, feas);
        model("measured here", alpha, beta, td, bytes);
        model("a cluster", 2e-6, 10e9, td, bytes);
        free(v);
        free(e);
        ko_evaluator_destroy(ev);
        ko_sampler_destroy(g);
    }
    ko_problem_destroy(p);
    MPI_Finalize();
    return 0;
}
