/*
 * io/trial_read.h - reading knee-simulator trial files (private).
 *
 * Two formats, told apart by the file name's extension:
 *   .mat  MATLAB files (v4, v5, v7.3/HDF5), read with libmatio: one real
 *         numeric vector per channel, named by opts->var[c], in the unit
 *         opts->unit[c]; an optional time vector likewise;
 *   .csv  text: optional comment lines starting with '#', then a header
 *         whose every field is "NAME (UNIT)" (or "NAME [UNIT]"), then one
 *         row of numbers per sample.  Columns are found by name
 *         (opts->var), in any order; others are ignored.  The unit of each
 *         comes from the header.
 * Every value is converted to kneeopt's units (deg, N, cm, s) and checked
 * finite; a time, when present, must increase strictly and match the
 * sampling rate.
 *
 * Errors (KO_ERR_IO, KO_ERR_PARSE, KO_ERR_INPUT) carry a message in err
 * that starts with the file's name and, where one applies, its line
 * ("trial.csv:12: ...") or variable ("trial.mat: variable Fq_vec: ...").
 */
#ifndef KO_IO_TRIAL_READ_H
#define KO_IO_TRIAL_READ_H

#include <stddef.h>

#include "kneeopt/simulate.h"

/* Reads trial file `path` into *raw (arrays malloc'd; free with
 * ko_trial_raw_free).  time_required: 1 when the time channel must be
 * there (its name was given), else it is read only if present. */
int ko_trial_read(const char *path, const ko_sim_opts *opts,
                  int time_required, ko_trial_raw *raw, char *err,
                  size_t errlen);

/* As ko_trial_read for a CSV text already in memory (for the fuzzer);
 * `path` only names it in messages. */
int ko_trial_parse_csv(const char *path, const char *text, size_t len,
                       const ko_sim_opts *opts, int time_required,
                       ko_trial_raw *raw, char *err, size_t errlen);

#endif
