/*
 * report/report.h - private: the HTML report of a search or a study and
 * the animation of one design (kneeopt report, kneeopt animate).
 *
 * Each writes one self-contained HTML file: the page's script and style
 * (src/report/assets/, embedded into the library at build time) and the
 * data as one JSON document in a <script type="application/json"> block,
 * every string escaped so that no byte of it can close the block.  Nothing
 * is fetched when the page is opened.
 */
#ifndef KO_REPORT_REPORT_H
#define KO_REPORT_REPORT_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "kneeopt/design.h"
#include "kneeopt/problem.h"

/* What a directory holds: a search (run.json or pareto.csv), a study
 * (summary.csv), or a `kneeopt simulate` output (rmse.csv, beside a
 * summary.csv of its own), which is not reported yet. */
enum {
    KO_REPORT_NONE = 0,
    KO_REPORT_SEARCH = 1,
    KO_REPORT_STUDY = 2,
    KO_REPORT_SIMULATE = 3
};
int ko_report_dir_kind(const char *dir);

/* Figures of a report written, for the command's summary. */
typedef struct ko_report_info {
    size_t designs;   /* designs drawn (front, or cases of a study) */
    size_t cloud;     /* other evaluations drawn (a sample) */
    char cloud_from[32]; /* the file they came from ("evaluations.bin"), or "" */
    size_t recomputed;/* designs swept again for curves and animation */
    long bytes;       /* size of the HTML file */
    char note[1536];  /* a warning for the user, or "" */
} ko_report_info;

/* Progress of a long read of the store: pass (1 or 2) of 2, bytes read
 * of total (-1 if not known), designs read so far.  Called once a block. */
typedef struct ko_report_progress {
    void (*fn)(void *ctx, int pass, long long done, long long total,
               uint64_t designs);
    void *ctx;
} ko_report_progress;

/*
 * The report of the search in dir (pareto.csv, run.json, and
 * evaluations.csv when kept, else the store evaluations.bin) into the
 * HTML file out.  problem: the design problem file, or NULL to take the
 * one run.json names (looked up as written, then from dir and its
 * parents).  prog: NULL, or called while the store is read.  Returns
 * KO_OK; KO_ERR_INPUT / KO_ERR_PARSE with a message naming the file (and
 * line; for the store the block and its byte offset) for a directory that
 * is not a run or a damaged file; KO_ERR_IO when out cannot be written;
 * KO_ERR_NOMEM.
 */
int ko_report_search(const char *dir, const char *problem, const char *out,
                     const ko_report_progress *prog, ko_report_info *info,
                     char *err, size_t errlen);

/* The report of the study in dir (summary.csv, case_NNN.csv). */
int ko_report_study(const char *dir, const char *out, ko_report_info *info,
                    char *err, size_t errlen);

/*
 * The animation of one design of problem p (a hinged or natural model),
 * already swept: frames its p->nframes frames, m its model (NULL when the
 * design makes none: drawn without the bodies).  v and e: the design
 * vector (p->design->nvars values) and its evaluation, or both NULL for
 * the problem's own parameters.  title names it.  The command splits
 * --set and sweeps through the same helpers as sweep and evaluate
 * (src/cli/point.c).  Returns KO_OK, KO_ERR_INPUT for a model that cannot
 * be drawn, KO_ERR_IO, KO_ERR_NOMEM.
 */
int ko_report_animate(ko_problem *p, const double *v,
                      const ko_design_eval *e, const struct ko_frame *frames,
                      const struct ko_model *m, const char *title,
                      const char *out, ko_report_info *info, char *err,
                      size_t errlen);

/* JSON string for embedding in HTML: as ko_json_str, and '<', '>', '&',
 * U+2028 and U+2029 written as \u escapes. */
void ko_report_json_str(FILE *f, const char *s);
/* Text for HTML element content or an attribute value: &<>"' escaped. */
void ko_report_html_text(FILE *f, const char *s);

#endif
