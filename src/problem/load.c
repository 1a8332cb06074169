/*
 * load.c - load modes (kneeopt/load.h): a table of Fq against flexion,
 * the virtual Oxford rig's flexion moment, and frames solved at one load
 * rescaled to another.
 */
#include "kneeopt/load.h"
#include "kneeopt/status.h"
#include "solve/frame_columns.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DEG (3.14159265358979323846 / 180.0)

const char *ko_load_mode_token(int mode)
{
    switch (mode) {
    case KO_LOAD_CONSTANT:
        return "constant";
    case KO_LOAD_MEASURED:
        return "measured";
    case KO_LOAD_RIG:
        return "rig";
    default:
        return "unknown";
    }
}

void ko_fq_table_clear(ko_fq_table *t)
{
    if (!t)
        return;
    free(t->theta);
    free(t->fq);
    t->theta = t->fq = NULL;
    t->n = 0;
}

int ko_fq_table_set(ko_fq_table *t, const double *theta, const double *fq,
                    size_t n, char *err, size_t errlen)
{
    if (!t || (n && (!theta || !fq)))
        return KO_ERR_ARG;
    ko_fq_table_clear(t);
    if (n < 2) {
        snprintf(err, errlen,
                 "%zu rows; a table of Fq against flexion needs at least 2",
                 n);
        return KO_ERR_INPUT;
    }
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(theta[i]) || !isfinite(fq[i])) {
            snprintf(err, errlen, "row %zu: not a finite number", i);
            return KO_ERR_NONFINITE;
        }
        if (i > 0 && !(theta[i] > theta[i - 1])) {
            snprintf(err, errlen,
                     "row %zu: flexion %g deg does not increase on the row "
                     "before (%g deg); flexion must be strictly increasing",
                     i, theta[i], theta[i - 1]);
            return KO_ERR_INPUT;
        }
        if (fq[i] < 0.0) {
            snprintf(err, errlen,
                     "row %zu: Fq = %g N; a quadriceps force is >= 0 (it "
                     "pulls)",
                     i, fq[i]);
            return KO_ERR_INPUT;
        }
    }
    t->theta = malloc(n * sizeof *t->theta);
    t->fq = malloc(n * sizeof *t->fq);
    if (!t->theta || !t->fq) {
        ko_fq_table_clear(t);
        return KO_ERR_NOMEM;
    }
    memcpy(t->theta, theta, n * sizeof *theta);
    memcpy(t->fq, fq, n * sizeof *fq);
    t->n = n;
    return KO_OK;
}

int ko_fq_table_eval(const ko_fq_table *t, double theta, double *fq)
{
    if (!t || t->n < 2 || !(theta >= t->theta[0]) ||
        !(theta <= t->theta[t->n - 1]))
        return KO_ERR_RANGE;
    /* the interval [theta[lo], theta[lo+1]] holding theta, by bisection */
    size_t lo = 0, hi = t->n - 1;
    while (hi - lo > 1) {
        size_t mid = lo + (hi - lo) / 2;
        if (t->theta[mid] <= theta)
            lo = mid;
        else
            hi = mid;
    }
    const double a = t->theta[lo], b = t->theta[hi];
    if (theta == a) { /* the rows themselves exactly */
        *fq = t->fq[lo];
        return KO_OK;
    }
    if (theta == b) {
        *fq = t->fq[hi];
        return KO_OK;
    }
    const double s = (theta - a) / (b - a);
    *fq = t->fq[lo] + s * (t->fq[hi] - t->fq[lo]);
    return KO_OK;
}

int ko_rig_moment(const ko_rig *r, double theta, double *moment)
{
    /* docs/loads.md: hip H on a vertical guide at horizontal distance e
     * from the ankle A, knee K between them.  The leg, pinned at H and A
     * and loaded only there, is a two-force member: the force on it acts
     * along H-A, with vertical part `load`, so its size is
     * load * |HA| / y_H.  Its moment about K is that size times the
     * distance of K from line H-A, 2 * area(HKA) / |HA| =
     * thigh * shank * sin(theta) / |HA| (the angle at K is 180 - theta). */
    const double c = cos(theta * DEG), s = sin(theta * DEG);
    const double ha2 =
        r->thigh * r->thigh + r->shank * r->shank + 2.0 * r->thigh * r->shank * c;
    const double yh2 = ha2 - r->hip_offset * r->hip_offset;
    if (!(yh2 > 0.0))
        return KO_ERR_RANGE;
    const double m = r->load * r->thigh * r->shank * s / sqrt(yh2);
    if (!isfinite(m))
        return KO_ERR_RANGE;
    *moment = m;
    return KO_OK;
}

int ko_load_fq(const ko_load *ld, double theta, double ma_eff, double *fq)
{
    switch (ld->mode) {
    case KO_LOAD_MEASURED:
        return ko_fq_table_eval(&ld->table, theta, fq);
    case KO_LOAD_RIG: {
        double m;
        int st = ko_rig_moment(&ld->rig, theta, &m);
        if (st != KO_OK)
            return st;
        /* The shank is held by the ankle force, the hinge and the
         * patellar ligament; about the hinge the ligament's moment
         * Fpl * ma_pl = Fq * ma_eff (ma_eff's definition, thesis sec. 3.2)
         * must equal the rig's flexion moment. */
        /* theta < 0: the load extends the knee, and no quadriceps force
         * (>= 0, it pulls) balances that; the problem file is refused
         * for it (ko_ld_load_check), this guards the API */
        if (m < 0.0)
            return KO_ERR_RANGE;
        if (!isfinite(ma_eff))
            return 1;
        if (m == 0.0) { /* a straight leg: no load to hold, whatever ma_eff */
            *fq = 0.0;
            return KO_OK;
        }
        if (!(ma_eff > 0.0))
            return 1;
        *fq = m / ma_eff;
        return isfinite(*fq) ? KO_OK : 1;
    }
    default:
        return KO_ERR_ARG;
    }
}

/* Frame k cannot carry the load: marked failed (and, stopping, the rest
 * not reached), the totals updated. */
static void fail_frame(ko_frame *frames, size_t k, size_t n, int stop,
                       ko_sweep_stats *st)
{
    ko_frame *f = &frames[k];
    ko_frame_unsolved(f, f->theta, f->fq, KO_REASON_NO_LEVER, f->residual,
                      f->iterations);
    if (st) {
        st->nconverged--;
        if (k < st->first_failed)
            st->first_failed = k;
    }
    if (!stop)
        return;
    for (size_t j = k + 1; j < n; j++) {
        if (st && frames[j].converged)
            st->nconverged--;
        ko_frame_unsolved(&frames[j], frames[j].theta, frames[j].fq,
                          KO_REASON_NOT_REACHED, NAN, 0);
    }
}

int ko_load_apply(const ko_load *ld, const ko_model_class *cls,
                  ko_frame *frames, size_t n, int stop_on_failure,
                  ko_sweep_stats *stats)
{
    if (!ld || !cls || (n && !frames))
        return KO_ERR_ARG;
    if (ld->mode == KO_LOAD_CONSTANT)
        return KO_OK;
    const int cma = ko_frames_column(cls, "ma_eff");
    const int cfq = ko_frames_column(cls, "Fq");
    if (!(cls->fq_ref > 0.0) || (ld->mode == KO_LOAD_RIG && cma < 0))
        return KO_ERR_ARG;
    for (size_t k = 0; k < n; k++) {
        ko_frame *f = &frames[k];
        if (!f->converged)
            continue;
        double fq = NAN;
        int st = ko_load_fq(ld, f->theta,
                            cma >= 0 ? ko_frames_value(f, cma) : (double)NAN,
                            &fq);
        if (st < 0)
            return st;
        if (st > 0) {
            fail_frame(frames, k, n, stop_on_failure, stats);
            if (stop_on_failure)
                break;
            continue;
        }
        /* forces are linear in the load: scale them (the geometry,
         * ma_eff included, stays as solved) */
        const double sc = fq / f->fq;
        for (int i = 0; i < cls->nx; i++)
            if (ko_unit_is_force(cls->x_units[i]))
                f->x[i] *= sc;
        for (int j = 0; j < cls->nout; j++)
            if (ko_unit_is_force(cls->out_units[j]))
                f->out[j] *= sc;
        if (cfq >= KO_MAX_X)
            f->out[cfq - KO_MAX_X] = fq; /* exactly, not fq0 * sc */
        f->fq = fq;
    }
    return KO_OK;
}
