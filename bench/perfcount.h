/* perfcount.h - instructions and cycles of a stretch of one thread's
 * work, from the processor's counters through perf_event_open (Linux).
 * Where the kernel or a virtual machine does not expose them (the
 * syscall fails, or counts nothing) the counters say so and the benches
 * report null with the reason. */
#ifndef KO_BENCH_PERFCOUNT_H
#define KO_BENCH_PERFCOUNT_H

#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>
#if defined(__linux__)
#include <linux/perf_event.h>
#include <sys/ioctl.h>
#include <sys/syscall.h>
#endif

typedef struct perfcount {
    int fd[2];       /* instructions, cycles; -1 when not open */
    char why[128];   /* why not, when fd[0] < 0 */
    uint64_t val[2]; /* the last stretch's counts */
} perfcount;

static int perf_open_one(uint64_t config, char *why, size_t n)
{
#if defined(__linux__) && defined(SYS_perf_event_open)
    struct perf_event_attr a;
    memset(&a, 0, sizeof a);
    a.size = sizeof a;
    a.type = PERF_TYPE_HARDWARE;
    a.config = config;
    a.disabled = 1;
    a.exclude_kernel = 1;
    a.exclude_hv = 1;
    int fd = (int)syscall(SYS_perf_event_open, &a, 0, -1, -1, 0);
    if (fd < 0)
        snprintf(why, n, "not exposed (perf_event_open: %s)", strerror(errno));
    return fd;
#else
    (void)config;
    snprintf(why, n, "not exposed (no perf_event_open on this system)");
    return -1;
#endif
}

static void perf_init(perfcount *pc)
{
    memset(pc, 0, sizeof *pc);
    pc->fd[0] = pc->fd[1] = -1;
#if defined(__linux__)
    pc->fd[0] = perf_open_one(PERF_COUNT_HW_INSTRUCTIONS, pc->why,
                              sizeof pc->why);
    if (pc->fd[0] >= 0)
        pc->fd[1] =
            perf_open_one(PERF_COUNT_HW_CPU_CYCLES, pc->why, sizeof pc->why);
#else
    snprintf(pc->why, sizeof pc->why, "not exposed (not Linux)");
#endif
}

static void perf_start(perfcount *pc)
{
#if defined(__linux__)
    for (int i = 0; i < 2; i++)
        if (pc->fd[i] >= 0) {
            ioctl(pc->fd[i], PERF_EVENT_IOC_RESET, 0);
            ioctl(pc->fd[i], PERF_EVENT_IOC_ENABLE, 0);
        }
#else
    (void)pc;
#endif
}

/* Stops the counters; returns 1 if pc->val holds counts, else 0. */
static int perf_stop(perfcount *pc)
{
    int ok = pc->fd[0] >= 0;
#if defined(__linux__)
    for (int i = 0; i < 2; i++) {
        pc->val[i] = 0;
        if (pc->fd[i] < 0)
            continue;
        ioctl(pc->fd[i], PERF_EVENT_IOC_DISABLE, 0);
        if (read(pc->fd[i], &pc->val[i], sizeof pc->val[i]) !=
            (ssize_t)sizeof pc->val[i])
            pc->val[i] = 0;
    }
    if (ok && pc->val[0] == 0) {
        snprintf(pc->why, sizeof pc->why,
                 "not exposed (the instruction counter counts nothing)");
        ok = 0;
    }
#endif
    return ok;
}

static void perf_close(perfcount *pc)
{
    for (int i = 0; i < 2; i++)
        if (pc->fd[i] >= 0)
            close(pc->fd[i]);
}

/* Whether the cycles of the last stretch were counted (a virtual machine
 * may open the counter and count nothing). */
static int perf_cycles_ok(const perfcount *pc, int have_pc)
{
    return have_pc && pc->fd[1] >= 0 && pc->val[1] > 0;
}

/* Where the counts come from, or why there are none. */
static const char *perf_source(const perfcount *pc, int have_pc)
{
    if (!have_pc)
        return pc->why;
    return perf_cycles_ok(pc, have_pc)
               ? "perf_event_open, user space"
               : "perf_event_open, user space; cycles not exposed";
}

/* A JSON number, or null. */
static void json_num_or_null(char *buf, size_t n, int ok, double v)
{
    if (ok)
        snprintf(buf, n, "%.1f", v);
    else
        snprintf(buf, n, "null");
}

#endif
