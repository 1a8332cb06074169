/* cli_mpi.c - the commands' seam into the MPI build (docs/mpi.md); without
 * MPI a job is one process and these do nothing. */
#include "cli/cli.h"
#include "kneeopt/design.h"
#include "kneeopt/problem.h"
#include "kneeopt/search.h"
#include "kneeopt/status.h"
#include "kneeopt/study.h"

#ifdef KNEEOPT_WITH_MPI
#include "search/mpi_batch.h"
#endif

#include <stdio.h>

int ko_cli_distribute(FILE *err, ko_problem *p, const ko_search_opts *so,
                      const ko_eval_backend **backend, int *served)
{
    *backend = NULL;
    *served = 0;
#ifdef KNEEOPT_WITH_MPI
    if (ko_mpi_size() < 2)
        return KO_EXIT_OK;
    char msg[1024] = "";
    int st = KO_OK;
    if (!p->design->prepared)
        st = ko_design_prepare(p, NULL, msg, sizeof msg);
    if (ko_mpi_rank() == 0 && st != KO_OK) {
        /* rank 0's own error: printed here, the workers are released by
         * ko_mpi_finish */
        fprintf(err, "kneeopt: error: %s\n", msg);
        return KO_EXIT_USAGE;
    }
    char why[1200] = "";
    int met = ko_mpi_meet(st, msg, p, so->threads, why, sizeof why);
    if (ko_mpi_rank() > 0) {
        *served = 1;
        if (met != KO_OK)
            return KO_EXIT_USAGE; /* ko_mpi_finish gives rank 0's status */
        return ko_mpi_serve(p, so->threads, so);
    }
    if (met != KO_OK) {
        fprintf(err, "kneeopt: error: %s\n", why);
        return KO_EXIT_USAGE;
    }
    *backend = ko_mpi_backend();
#else
    (void)err;
    (void)p;
    (void)so;
#endif
    return KO_EXIT_OK;
}

int ko_cli_distribute_study(FILE *err, ko_problem *p, int threads,
                            ko_study_spread *sp, int *served)
{
    sp->tasks = NULL;
    sp->ctx = NULL;
    sp->procs = 1;
    *served = 0;
#ifdef KNEEOPT_WITH_MPI
    if (ko_mpi_size() < 2)
        return KO_EXIT_OK;
    char why[1200] = "";
    int met = ko_mpi_meet(KO_OK, "", p, threads, why, sizeof why);
    if (ko_mpi_rank() > 0) {
        *served = 1;
        if (met != KO_OK)
            return KO_EXIT_USAGE; /* ko_mpi_finish gives rank 0's status */
        ko_study_worker w = {p, threads};
        return ko_mpi_serve_tasks(p, ko_study_task, &w);
    }
    if (met != KO_OK) {
        fprintf(err, "kneeopt: error: %s\n", why);
        return KO_EXIT_USAGE;
    }
    const ko_eval_backend *b = ko_mpi_backend();
    sp->tasks = b->tasks;
    sp->ctx = b->ctx;
    sp->procs = ko_mpi_size();
#else
    (void)err;
    (void)p;
    (void)threads;
#endif
    return KO_EXIT_OK;
}

void ko_cli_distribute_study_note(FILE *err, int quiet)
{
#ifdef KNEEOPT_WITH_MPI
    if (quiet || ko_mpi_size() < 2 || ko_mpi_rank() != 0)
        return;
    fprintf(err, "kneeopt: mpi: %d ranks; tasks of cases run by each:",
            ko_mpi_size());
    for (int r = 0; r < ko_mpi_size(); r++)
        fprintf(err, " %llu", (unsigned long long)ko_mpi_tasks(r));
    fprintf(err, "\n");
#else
    (void)err;
    (void)quiet;
#endif
}

void ko_cli_distribute_note(FILE *err, int quiet)
{
#ifdef KNEEOPT_WITH_MPI
    if (quiet || ko_mpi_size() < 2 || ko_mpi_rank() != 0)
        return;
    uint64_t tasks = 0;
    for (int r = 0; r < ko_mpi_size(); r++)
        tasks += ko_mpi_tasks(r);
    fprintf(err, "kneeopt: mpi: %d ranks; batch designs evaluated by each:",
            ko_mpi_size());
    for (int r = 0; r < ko_mpi_size(); r++)
        fprintf(err, " %llu", (unsigned long long)ko_mpi_evaluated(r));
    if (tasks) {
        fprintf(err, "; subproblems run by each:");
        for (int r = 0; r < ko_mpi_size(); r++)
            fprintf(err, " %llu", (unsigned long long)ko_mpi_tasks(r));
    }
    fprintf(err, "\n");
#else
    (void)err;
    (void)quiet;
#endif
}
