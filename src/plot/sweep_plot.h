/* sweep_plot.h - private: a picture of one sweep. */
#ifndef KO_PLOT_SWEEP_PLOT_H
#define KO_PLOT_SWEEP_PLOT_H

#include <stddef.h>

#include "kneeopt/model.h"
#include "kneeopt/solver.h"

/*
 * Writes an SVG of one sweep against flexion: the forces (Fr, Fpl), the
 * moment arms (every output whose name starts with "ma_") and the
 * patellar angle (alpha), each panel drawn only if the model has those
 * quantities.  Frames without a solution (failed, or not reached after a
 * design's sweep stopped) are gaps in the lines, shaded and marked with a
 * cross in every panel, with a legend entry counting them; the flexion
 * axis spans every frame, so a failure at the end is not cropped away.
 * title: the figure's (NULL = none).  Returns KO_OK or an error with err
 * naming the path.
 */
int ko_sweep_plot(const char *path, const char *title,
                  const ko_model_class *cls, const ko_frame *frames, size_t n,
                  char *err, size_t errlen);

#endif
