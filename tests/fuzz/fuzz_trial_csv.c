/*
 * fuzz_trial_csv.c - libFuzzer target: the CSV reader of knee-simulator
 * trials (io/trial_read.h) and the processing after it.
 *
 * An input is a trial file's text, read with the default variable names
 * and a time column allowed.  A trial the reader accepts must hold
 * finite samples with a time that increases; processing it (5 Hz
 * low-pass, stop at 90 deg, every 5th frame) must give finite frames or
 * a refusal.  Every refusal names the file.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io/trial_read.h"
#include "kneeopt/simulate.h"
#include "kneeopt/status.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define NAME "input.csv"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size > 64 * 1024)
        return -1;
    ko_sim_opts o;
    ko_sim_opts_default(&o);
    snprintf(o.var[KO_NCH], sizeof o.var[KO_NCH], "time");
    ko_trial_raw raw;
    char err[2048];
    int st = ko_trial_parse_csv(NAME, (const char *)data, size, &o, 0, &raw,
                                err, sizeof err);
    if (st != KO_OK) {
        if (st != KO_ERR_NOMEM && strncmp(err, NAME, strlen(NAME)) != 0) {
            fprintf(stderr, "fuzz: a refusal does not name the file: %s\n",
                    err);
            abort();
        }
        return 0;
    }
    if (raw.n == 0)
        abort();
    for (size_t i = 0; i < raw.n; i++) {
        for (int c = 0; c < KO_NCH; c++)
            if (!isfinite(raw.ch[c][i]))
                abort();
        if (raw.time && (!isfinite(raw.time[i]) ||
                         (i && !(raw.time[i] > raw.time[i - 1]))))
            abort();
    }
    ko_trial t = {0};
    st = ko_trial_process(&o, &raw, &t, err, sizeof err);
    if (st == KO_OK) {
        if (t.n == 0 || t.n > raw.n)
            abort();
        for (size_t k = 0; k < t.n; k++)
            for (int c = 0; c < KO_NCH; c++)
                if (!isfinite(t.ch[c][k]))
                    abort();
    } else if (st != KO_ERR_INPUT && st != KO_ERR_NOMEM) {
        fprintf(stderr, "fuzz: processing returned %d\n", st);
        abort();
    }
    ko_trial_free(&t);
    ko_trial_raw_free(&raw);
    return 0;
}
