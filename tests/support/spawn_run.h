/*
 * spawn_run.h - test helpers: run the real kneeopt executable in the
 * background (to race, stop and kill it), and look into its output
 * directory.  Include after cmocka.h and cli_run.h.
 */
#ifndef KO_TEST_SPAWN_RUN_H
#define KO_TEST_SPAWN_RUN_H

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>

extern char **environ;

/* Starts KO_KNEEOPT_EXE with args (NULL-terminated, args[0] the command),
 * its standard error into errfile (or /dev/null). */
static inline pid_t spawn_kneeopt(const char *const *args, const char *errfile)
{
    const char *argv[40] = {KO_KNEEOPT_EXE};
    int n = 1;
    while (*args && n < 39)
        argv[n++] = *args++;
    argv[n] = NULL;
    pid_t pid;
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 2, errfile ? errfile : "/dev/null",
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    int rc = posix_spawn(&pid, KO_KNEEOPT_EXE, &fa, NULL, (char *const *)argv,
                         environ);
    posix_spawn_file_actions_destroy(&fa);
    assert_int_equal(rc, 0);
    return pid;
}

/* Its exit status, or 128 + the signal that ended it. */
static inline int wait_exit(pid_t pid)
{
    int status;
    assert_int_equal(waitpid(pid, &status, 0), pid);
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

/* The content of dir/name (malloc'd), or NULL. */
static inline char *read_in(const char *dir, const char *name)
{
    char p[600];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return slurp_file(p);
}

/* 0 if dir a and dir b hold the same name (file, or folder: diff -r). */
static inline int same_in(const char *a, const char *b, const char *name)
{
    char cmd[1400];
    snprintf(cmd, sizeof cmd, "diff -r '%s/%s' '%s/%s' >/dev/null 2>&1", a,
             name, b, name);
    return system(cmd);
}

#endif
