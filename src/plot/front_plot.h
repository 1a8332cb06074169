/* front_plot.h - private: front.svg, a search's Pareto front. */
#ifndef KO_PLOT_FRONT_PLOT_H
#define KO_PLOT_FRONT_PLOT_H

#include <stddef.h>

#include "kneeopt/search.h"

/*
 * Draws a search's front into path (a ko_search_plot_fn; ctx: NULL, or
 * the name the title starts with instead of the problem's, such as
 * "hinge_design (flexion.step=1)").
 * The first two objectives are the axes, each labelled with its name,
 * unit and sense ("Fr_max (N, minimise)"); the feasible sample faint, the
 * Pareto designs as one marker each, joined by a line in the order of the
 * first objective when there are two objectives; with three or more the
 * picture is a projection, so the designs are markers only and a note
 * under the title says so (a design that looks dominated there is better
 * in another objective).  The nominal design is a large marker with its
 * label written beside it.  Returns KO_OK or a status with err naming
 * path.
 */
int ko_front_plot(void *ctx, const char *path, const ko_search_front *f,
                  char *err, size_t errlen);

#endif
