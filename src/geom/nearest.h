/* nearest.h - private: which of a curve's samples is nearest a point, the
 * search of the hinged model's overlap check, sped up by bounding boxes of
 * blocks of samples (nearest.c). */
#ifndef KO_GEOM_NEAREST_H
#define KO_GEOM_NEAREST_H

#include <stddef.h>

enum { KO_NEAREST_BLOCK = 8 }; /* samples a bounding box */

/* The doubles of box data ko_nearest_boxes writes for n samples. */
size_t ko_nearest_boxes_len(int n);

/* The bounding boxes of the n samples s (x, y interleaved) that
 * ko_nearest_sample searches with: for each block of KO_NEAREST_BLOCK
 * samples its own (xmin, ymin, xmax, ymax), then that of it and the next
 * block together.  A NaN coordinate is left out (its sample's distance is
 * NaN, never the nearest). */
void ko_nearest_boxes(const double *s, int n, double *boxes);

/* The sample of lo..hi (0 <= lo <= hi < n) nearest q, searched from sample
 * `start` (lo <= start <= hi; a sample near the nearest is fastest);
 * *d2min becomes its squared distance (dx * dx + dy * dy).  The result is
 * that of a scan in index order keeping the first strict minimum, bit for
 * bit and for every q: the nearest sample, the first of equally near ones,
 * and lo with *d2min = HUGE_VAL when no distance is below HUGE_VAL (a NaN
 * q, every distance overflowing). */
int ko_nearest_sample(const double *s, const double *boxes, const double *q,
                      int lo, int hi, int start, double *d2min);

/* The same over all n samples, from the block nearest q by its box. */
int ko_nearest_sample_all(const double *s, const double *boxes, int n,
                          const double *q, double *d2min);

#endif
