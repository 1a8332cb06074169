/*
 * nearest.h - private: which of a curve's samples is nearest a point, the
 * search of the hinged model's overlap check (src/model/hinged.c), here so
 * that tests/test_nearest.c can reach it.  Inline, compiled with the
 * model: as a file of its own it measured 3-6 % slower a design in CPU
 * time on kneeopt_bench_designs, with fewer instructions (the code's
 * placement, not its work).
 *
 * A plain scan costs the hinged model's overlap check most of its time:
 * 42 searches a call over 33 samples each.  The samples come in blocks of
 * KO_NEAREST_BLOCK with bounding boxes; a block whose box is farther from
 * q than the nearest sample found so far holds no sample as near and is
 * skipped, and so are two neighbouring blocks whose joint box is.  From a
 * start near the nearest (the nearest of the last patellar point), most
 * blocks are: a window of the overlap check (16 samples either side of
 * the start) reaches at most two blocks on either side of the start's,
 * which one joint box covers.
 */
#ifndef KO_GEOM_NEAREST_H
#define KO_GEOM_NEAREST_H

#include <math.h>
#include <stddef.h>

enum { KO_NEAREST_BLOCK = 8 }; /* samples a bounding box */

/* The doubles of box data ko_nearest_boxes writes for n samples. */
static inline size_t ko_nearest_boxes_len(int n)
{
    return 8 * (size_t)((n + KO_NEAREST_BLOCK - 1) / KO_NEAREST_BLOCK);
}

/* The bounding boxes of the n samples s (x, y interleaved) that
 * ko_nearest_sample searches with: for each block of KO_NEAREST_BLOCK
 * samples its own (xmin, ymin, xmax, ymax), then that of it and the next
 * block together.  A NaN coordinate is left out (its sample's distance is
 * NaN, never the nearest). */
static inline void ko_nearest_boxes(const double *s, int n, double *boxes)
{
    const int nb = (n + KO_NEAREST_BLOCK - 1) / KO_NEAREST_BLOCK;
    for (int b = 0; b < nb; b++) {
        /* in locals: stores to the boxes could alias the samples */
        double x0 = HUGE_VAL, y0 = HUGE_VAL, x1 = -HUGE_VAL, y1 = -HUGE_VAL;
        const int k1 =
            (b + 1) * KO_NEAREST_BLOCK < n ? (b + 1) * KO_NEAREST_BLOCK : n;
        for (int k = b * KO_NEAREST_BLOCK; k < k1; k++) {
            const double x = s[2 * k], y = s[2 * k + 1];
            x0 = x < x0 ? x : x0;
            y0 = y < y0 ? y : y0;
            x1 = x > x1 ? x : x1;
            y1 = y > y1 ? y : y1;
        }
        double *box = boxes + 8 * b;
        box[0] = x0;
        box[1] = y0;
        box[2] = x1;
        box[3] = y1;
    }
    for (int b = 0; b < nb; b++) {
        double *box = boxes + 8 * b;
        const double *next = b + 1 < nb ? box + 8 : box;
        for (int c = 0; c < 2; c++) {
            box[4 + c] = next[c] < box[c] ? next[c] : box[c];
            box[6 + c] = next[2 + c] > box[2 + c] ? next[2 + c] : box[2 + c];
        }
    }
}

/* The squared distance of q from sample k, as the search compares it. */
static inline double ko_nearest_d2_(const double *s, const double *q, int k)
{
    const double dx = s[2 * k] - q[0], dy = s[2 * k + 1] - q[1];
    return dx * dx + dy * dy;
}

/* A lower bound on ko_nearest_d2_ of every sample in the bounding box `box`
 * (xmin, ymin, xmax, ymax) whose distance is not NaN: the squared distance
 * of q from the box, computed so that it is no more than the sample's also in
 * floating point.  Where q is left of the box, xmin - q0 <= x - q0 for
 * every sample x in it, and rounding, squaring and adding are monotone, so
 * each rounded term is at most the sample's; where q is inside the box's x
 * range the term is 0.  (The same for y.)  This needs both sums rounded
 * term by term, as -ffp-contract=off compiles them (every target that
 * includes this header has it, CMakeLists.txt): a fused multiply-add,
 * placed differently in the two functions, can put a box's bound 1 ulp
 * above a sample's (seen with -ffp-contract=fast -mfma, where
 * tests/test_nearest.c then fails). */
static inline double ko_nearest_box_bound_(const double *box,
                                           const double *q)
{
    const double tx = box[0] - q[0], ux = q[0] - box[2];
    const double ty = box[1] - q[1], uy = q[1] - box[3];
    double dx = tx > ux ? tx : ux, dy = ty > uy ? ty : uy;
    dx = dx > 0.0 ? dx : 0.0;
    dy = dy > 0.0 ? dy : 0.0;
    return dx * dx + dy * dy;
}

/* The first and last sample of block b within lo..hi. */
static inline void ko_nearest_block_range_(int b, int lo, int hi, int *k0,
                                           int *k1)
{
    *k0 = b * KO_NEAREST_BLOCK > lo ? b * KO_NEAREST_BLOCK : lo;
    *k1 = b * KO_NEAREST_BLOCK + KO_NEAREST_BLOCK - 1 < hi
              ? b * KO_NEAREST_BLOCK + KO_NEAREST_BLOCK - 1
              : hi;
}

/* The sample of lo..hi (0 <= lo <= hi < n) nearest q, searched from sample
 * `start` (lo <= start <= hi; a sample near the nearest is fastest);
 * *d2min becomes its squared distance (dx * dx + dy * dy).  The result is
 * that of a scan in index order keeping the first strict minimum, bit for
 * bit and for every q: the nearest sample, the first of equally near ones,
 * and lo with *d2min = HUGE_VAL when no distance is below HUGE_VAL (a NaN
 * q, every distance overflowing).
 *
 * The start's block is scanned first, in index order; then the blocks
 * before it, each from its last sample down, where a sample as near as the
 * nearest so far has a lower index and takes its place; then the blocks
 * after it, in index order, where it does not.  A box bound above the
 * nearest distance so far skips its blocks: their samples are all farther.
 * When the start's block has no distance below HUGE_VAL, the whole range
 * is scanned in index order instead (no bound is below the distance so far
 * then, and the scan down would let an equal HUGE_VAL move the answer off
 * lo). */
static inline int ko_nearest_sample(const double *s, const double *boxes,
                                    const double *q, int lo, int hi, int start,
                                    double *d2min)
{
    /* unsigned: the indices are not negative, and the divisions are shifts */
    const int sb = (int)((unsigned)start / KO_NEAREST_BLOCK);
    const int blo = (int)((unsigned)lo / KO_NEAREST_BLOCK);
    const int bhi = (int)((unsigned)hi / KO_NEAREST_BLOCK);
    int best = lo, k0, k1;
    double bd = HUGE_VAL;
    ko_nearest_block_range_(sb, lo, hi, &k0, &k1);
    for (int k = k0; k <= k1; k++) {
        const double d2 = ko_nearest_d2_(s, q, k);
        if (d2 < bd) {
            bd = d2;
            best = k;
        }
    }
    if (!(bd < HUGE_VAL)) {
        for (int k = lo; k <= hi; k++) {
            const double d2 = ko_nearest_d2_(s, q, k);
            if (d2 < bd) {
                bd = d2;
                best = k;
            }
        }
        *d2min = bd;
        return best;
    }
    for (int b = sb - 1; b >= blo; b--) {
        if (b > blo && ko_nearest_box_bound_(boxes + 8 * (b - 1) + 4, q) > bd) {
            b--; /* blocks b - 1 and b */
            continue;
        }
        if (ko_nearest_box_bound_(boxes + 8 * b, q) > bd)
            continue;
        ko_nearest_block_range_(b, lo, hi, &k0, &k1);
        for (int k = k1; k >= k0; k--) {
            const double d2 = ko_nearest_d2_(s, q, k);
            if (d2 <= bd) {
                bd = d2;
                best = k;
            }
        }
    }
    for (int b = sb + 1; b <= bhi; b++) {
        if (b < bhi && ko_nearest_box_bound_(boxes + 8 * b + 4, q) > bd) {
            b++; /* blocks b and b + 1 */
            continue;
        }
        if (ko_nearest_box_bound_(boxes + 8 * b, q) > bd)
            continue;
        ko_nearest_block_range_(b, lo, hi, &k0, &k1);
        for (int k = k0; k <= k1; k++) {
            const double d2 = ko_nearest_d2_(s, q, k);
            if (d2 < bd) {
                bd = d2;
                best = k;
            }
        }
    }
    *d2min = bd;
    return best;
}

/* The same over all n samples, from the block nearest q by its box. */
static inline int ko_nearest_sample_all(const double *s, const double *boxes,
                                        int n, const double *q, double *d2min)
{
    const int nb = (n + KO_NEAREST_BLOCK - 1) / KO_NEAREST_BLOCK;
    int bb = 0;
    double lb = HUGE_VAL;
    for (int b = 0; b < nb; b++) {
        const double l = ko_nearest_box_bound_(boxes + 8 * b, q);
        if (l < lb) {
            lb = l;
            bb = b;
        }
    }
    return ko_nearest_sample(s, boxes, q, 0, n - 1, bb * KO_NEAREST_BLOCK,
                             d2min);
}

#endif
