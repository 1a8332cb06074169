/* frames.h - private: sweep frames as CSV. */
#ifndef KO_IO_FRAMES_H
#define KO_IO_FRAMES_H

#include <stdio.h>

#include "kneeopt/model.h"
#include "kneeopt/solver.h"
#include "solve/frame_columns.h"

/* Significant digits of curve CSVs: far below the solver tolerance's
 * noise, short enough to read. */
#define KO_FRAMES_DIGITS 12

/*
 * Writes a header and one row per frame:
 *   theta, <unknowns>, <lead outputs>, residual, iterations, converged,
 *   reason, <other outputs>
 * Returns KO_OK or KO_ERR_IO.
 */
int ko_frames_write_csv(FILE *fp, const ko_model_class *cls,
                        const ko_frame *frames, size_t n);

/* The same with `digits` significant digits (KO_CSV_DIGITS_EXACT: the
 * shortest text that reads back to the same double). */
int ko_frames_write_csv_digits(FILE *fp, const ko_model_class *cls,
                               const ko_frame *frames, size_t n, int digits);

#endif
