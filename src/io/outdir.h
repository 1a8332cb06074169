/*
 * io/outdir.h - one owner per output directory, and what a directory
 * already holds (private).
 *
 * A run (`optimize`, `study`) takes an exclusive lock on DIR/.kneeopt.lock
 * for its whole life, so that a second run, or a --resume of a live run,
 * stops with an error instead of mixing its rows and files with the
 * first's.  The lock is flock(2): the kernel drops it when the process
 * ends, however it ends (kill -9 included), so a stale lock file never
 * blocks the next run.  The file holds the owner's process id, for the
 * message that the second run prints.
 *
 * Errors: kneeopt statuses with a message in a caller-supplied buffer
 * `err` of `errlen` bytes, naming the directory or file.
 */
#ifndef KNEEOPT_IO_OUTDIR_H
#define KNEEOPT_IO_OUTDIR_H

#include <stddef.h>

/* The lock file's name inside the directory. */
#define KO_OUTDIR_LOCK_NAME ".kneeopt.lock"

typedef struct ko_outdir_lock ko_outdir_lock;

/*
 * Takes the lock of directory `dir` (which must exist) without waiting.
 *
 * Returns KO_OK with *out set; KO_ERR_INPUT when another process holds it,
 * with `err` naming the directory and the holder's process id; KO_ERR_IO
 * when the lock file cannot be made; KO_ERR_NOMEM.
 */
int ko_outdir_lock_take(const char *dir, ko_outdir_lock **out, char *err,
                        size_t errlen);

/* Removes the lock file and releases the lock; NULL is a no-op. */
void ko_outdir_lock_release(ko_outdir_lock *l);

/*
 * Removes the temporary files that ko_afile_open makes ("NAME.tmp.XXXXXX")
 * and that a killed run left behind, in `dir` and in `dir`/`sub` (sub may
 * be NULL).  Call it only while holding the directory's lock: another
 * live run's temporaries would be removed too.  Best effort; returns the
 * number of files removed.
 */
int ko_outdir_remove_orphans(const char *dir, const char *sub);

/* How a study's and a simulation's outputs begin: their summary.csv
 * headers (and a simulation's rmse.csv), by which `kneeopt study`,
 * `kneeopt simulate` and `kneeopt optimize` tell whose a directory is. */
#define KO_STUDY_SUMMARY_HEAD "case,"
#define KO_SIM_SUMMARY_HEAD "quantity,unit,rmse_mean"
#define KO_SIM_RMSE_HEAD "trial,file,frames,failed,rmse_"

/* 1 if path is a regular file (not through a link; a FIFO is never
 * opened) whose first bytes are head (at most 64 of them), else 0. */
int ko_file_starts_with(const char *path, const char *head);

/* What a file that is not a regular one is, for messages: "a symbolic
 * link", "a directory", "a FIFO", "a device", "a socket" or "not a
 * regular file" (st_mode as stat or lstat gives it). */
const char *ko_file_kind(unsigned mode);

/* 1 if a and b name the same existing file (device and inode), else 0. */
int ko_same_file(const char *a, const char *b);

#endif /* KNEEOPT_IO_OUTDIR_H */
