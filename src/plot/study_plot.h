/* study_plot.h - private: the pictures of a sensitivity study. */
#ifndef KO_PLOT_STUDY_PLOT_H
#define KO_PLOT_STUDY_PLOT_H

#include <stddef.h>

#include "kneeopt/study.h"

/* A study with more cases than this is coloured by its first key with a
 * colour bar instead of a legend entry per case. */
#define KO_STUDY_PLOT_LEGEND_MAX 12

/*
 * Draws into dir (which exists; every file atomically):
 *   curves.svg   Fr, ma_eff and ma_eff_thesis against flexion, a line per
 *                case, the nominal case black and thick.  Up to
 *                KO_STUDY_PLOT_LEGEND_MAX cases each has its colour and a
 *                legend entry with its values; a larger study colours
 *                every case by its value of the study's first key
 *                (viridis, with a colour bar labelled with the key and its
 *                unit), so that 110 cases read as one trend rather than a
 *                legend cut to "+ 102 more"; a note says what the colour
 *                is and, for two keys, that the heat maps show the second.
 *                Failed frames are gaps.
 *   heatmap_ma_eff.svg, heatmap_ma_eff_thesis.svg
 *                for a two-key study with summary_angles: both moment arms
 *                over the grid, a panel per angle.
 * name: what the titles start with (NULL = the problem's name).
 * Returns KO_OK or KO_ERR_IO / KO_ERR_NOMEM with err naming the path.
 */
int ko_study_plot(const ko_problem *p, const ko_study_result *r,
                  const char *dir, const char *name, char *err, size_t errlen);

#endif
