/* study_out.h - private: writing a study's results to a directory. */
#ifndef KO_IO_STUDY_OUT_H
#define KO_IO_STUDY_OUT_H

#include <stddef.h>

#include "kneeopt/study.h"

/*
 * Writes into dir (created if missing):
 *   summary.csv     a row per case: varied values and offsets, frame
 *                   counts, summary figures, the case's CSV file name;
 *   case_NNN.csv    every frame of each case (ko_frames_write_csv);
 * Every file is written atomically.  Afterwards the files an earlier
 * study left in dir that this one does not write (case_NNN.csv beyond its
 * cases; with plot == 0 its pictures, which the caller draws otherwise
 * with ko_study_plot) are removed: dir then holds what a study into an
 * empty directory would.  Returns KO_OK or KO_ERR_IO /
 * KO_ERR_NOMEM with err naming the path.
 */
int ko_study_write(const ko_problem *p, const ko_study_result *r,
                   const char *dir, int plot, char *err, size_t errlen);

/*
 * Checks that a study may write into dir (which exists, and whose lock
 * the caller holds): dir must be empty, or a study's own (it holds a
 * summary.csv a study wrote); any other file or folder in it is left
 * alone, but a dir with no study in it and something else is refused, so
 * that a study never mixes its files with another run's.  The problem
 * file being read must not be one of the files a study writes there.
 * Also removes the temporaries a killed study left.
 *
 * Returns KO_OK, or KO_ERR_INPUT with err naming dir and what is in it.
 */
int ko_study_claim_dir(const ko_problem *p, const char *dir, char *err,
                       size_t errlen);

/* Writes the summary table (summary.csv's content) to fp. */
int ko_study_write_summary(FILE *fp, const ko_problem *p,
                           const ko_study_result *r);

#endif
