/*
 * mpi_batch.h - private: the batch evaluator over MPI ranks (built with
 * -DKNEEOPT_WITH_MPI=ON; docs/mpi.md).
 *
 * Every rank runs the same command line.  Rank 0 runs the command as a
 * single process would (it alone claims the output directory, writes the
 * outputs and the store); the others load the same problem, meet rank 0
 * once (ko_mpi_meet) and then only evaluate what rank 0 sends them
 * (ko_mpi_serve) until it releases them (ko_mpi_finish).  They never
 * write a file and never print: a worker's error goes to rank 0, which
 * prints it once.
 *
 * The work of a batch is cut into chunks of consecutive designs, handed
 * out on request (each worker holds up to two, so it never waits for the
 * next), and each chunk's evaluations are written into their own slots:
 * the batch is the same, byte for byte, as one process's, whatever the
 * rank and thread counts and whoever took which chunk.
 *
 * Threads: MPI is called from the main thread only (MPI_THREAD_FUNNELED);
 * each rank evaluates its chunks with its own OpenMP threads.  A batch
 * asked for from inside a parallel region is evaluated locally.
 */
#ifndef KO_SEARCH_MPI_BATCH_H
#define KO_SEARCH_MPI_BATCH_H

#include <stddef.h>
#include <stdint.h>

#include "kneeopt/problem.h"
#include "kneeopt/search.h"

/* MPI_Init_thread with MPI_THREAD_FUNNELED when a launcher (mpirun,
 * srun) started the process; else nothing (a job of one process without
 * MPI).  Returns KO_OK, or an error with a message in err (the library
 * gives less than funneled, or another library's MPI stubs answer). */
int ko_mpi_init(int *argc, char ***argv, char *err, size_t errlen);

/* This process's rank and the number of ranks (0 and 1 before init). */
int ko_mpi_rank(void);
int ko_mpi_size(void);

/*
 * The one meeting of all ranks before the work: each rank says whether
 * it is ready (st == KO_OK, its problem prepared, with its hash and
 * thread count) or why not (msg).  All ranks get the same answer: KO_OK
 * when every rank is ready and holds the same problem, else an error;
 * on rank 0 err then holds the first failure ("rank R (HOST): ...") for
 * the caller to print; a failure of rank 0's own is left for it to print
 * (err empty).  A rank meets once; ko_mpi_finish meets for a rank that
 * exits before it met.
 */
int ko_mpi_meet(int st, const char *msg, const ko_problem *p, int threads,
                char *err, size_t errlen);

/* Rank 0, after a successful meeting: the backend that spreads an
 * evaluator's batches over the ranks (valid until ko_mpi_finish). */
const ko_eval_backend *ko_mpi_backend(void);

/* A worker, after a successful meeting: evaluates the chunks rank 0
 * sends with an evaluator of `threads` threads over p, and runs the
 * proposer tasks it sends (an optimizer's subproblems, with a proposer
 * of its own made from so), until rank 0 releases it.  Returns rank 0's
 * exit status. */
int ko_mpi_serve(const ko_problem *p, int threads, const ko_search_opts *so);

/* A task's runner on a worker (the signature of ko_eval_backend.tasks's
 * local). */
typedef int (*ko_mpi_task_fn)(void *self, const void *in, size_t in_len,
                              void **out, size_t *out_len);

/* A worker, after a successful meeting, for work that is tasks alone (a
 * study's cases, sent through ko_mpi_backend()->tasks): runs each task
 * rank 0 sends with run(self, ...) until rank 0 releases it.  Returns
 * rank 0's exit status. */
int ko_mpi_serve_tasks(const ko_problem *p, ko_mpi_task_fn run, void *self);

/* Designs of batches evaluated by rank r so far (rank 0 only). */
uint64_t ko_mpi_evaluated(int r);
/* Proposer tasks (an optimizer's subproblems) rank r ran so far. */
uint64_t ko_mpi_tasks(int r);

/*
 * Ends the job for this rank: meets if it has not (rc, the messages it
 * printed in text), releases the workers (rank 0, with its exit status
 * rc) and calls MPI_Finalize.  Returns the exit status this process
 * should end with: rc on rank 0; on a worker, rank 0's.
 */
int ko_mpi_finish(int rc, const char *text);

#endif
