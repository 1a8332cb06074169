/*
 * test_overlap.c - the hinged model's overlap check (ko_model_class
 * .penetration) returns, bit for bit, what the algorithm it replaced
 * returned: every patellar sample refined by Newton on the femoral spline
 * whenever it lies within 0.05 cm of its nearest femoral sample's tangent.
 * The faster check puts off the refinement of samples that a bound shows
 * cannot be the deepest (src/model/hinged.c, penetration); the reference
 * copy below is the old algorithm, kept apart from the library's code (its
 * own splines and samples from the same control points), so that the two
 * are independent computations of one specified result.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "kneeopt/hinged.h"
#include "kneeopt/model.h"
#include "kneeopt/solver.h"
#include "kneeopt/spline.h"
#include "kneeopt/status.h"

#define DEG (3.14159265358979323846 / 180.0)

/* ------------------------------------------- the old algorithm, verbatim */

enum { PF = 8, PP = 4 }; /* samples per control interval */

typedef struct ref {
    ko_spline *pat, *fem;
    int nfs, nps;
    double fs[2 * (KO_MAX_SPLINE_POINTS - 1) * PF + 2];
    double fn[2 * (KO_MAX_SPLINE_POINTS - 1) * PF + 2];
    double ps[2 * (KO_MAX_SPLINE_POINTS - 1) * PP + 2];
    double hinge[2];
} ref;

static double norm2(const double *v) { return sqrt(v[0] * v[0] + v[1] * v[1]); }

static void ref_init(ref *r, const ko_hinged_params *p)
{
    assert_int_equal(ko_spline_create(p->patella, p->n_patella, &r->pat), KO_OK);
    assert_int_equal(ko_spline_create(p->femur, p->n_femur, &r->fem), KO_OK);
    r->nfs = (int)(p->n_femur - 1) * PF + 1;
    r->nps = (int)(p->n_patella - 1) * PP + 1;
    r->hinge[0] = p->hinge[0];
    r->hinge[1] = p->hinge[1];
    for (int k = 0; k < r->nfs; k++) {
        double F1[2] = {0.0, 0.0};
        ko_spline_eval(r->fem, (double)k / PF, r->fs + 2 * k, F1, NULL);
        double g = norm2(F1);
        r->fn[2 * k] = g > 0.0 ? -F1[1] / g : 0.0;
        r->fn[2 * k + 1] = g > 0.0 ? F1[0] / g : 0.0;
    }
    for (int k = 0; k < r->nps; k++)
        ko_spline_eval(r->pat, (double)k / PP, r->ps + 2 * k, NULL, NULL);
}

static void ref_free(ref *r)
{
    ko_spline_destroy(r->pat);
    ko_spline_destroy(r->fem);
}

static int ref_nearest(const ref *h, const double *q, int lo, int hi)
{
    int best = lo;
    double bd = HUGE_VAL;
    for (int k = lo; k <= hi; k++) {
        double dx = h->fs[2 * k] - q[0], dy = h->fs[2 * k + 1] - q[1];
        double d2 = dx * dx + dy * dy;
        if (d2 < bd) {
            bd = d2;
            best = k;
        }
    }
    return best;
}

static int ref_distance(const ref *h, const double *q, int *hint, double *d)
{
    enum { WIN = 2 * PF };
    int best;
    if (*hint >= 0) {
        int lo = *hint > WIN ? *hint - WIN : 0;
        int hi = *hint + WIN < h->nfs - 1 ? *hint + WIN : h->nfs - 1;
        best = ref_nearest(h, q, lo, hi);
        if ((best == lo && lo > 0) || (best == hi && hi < h->nfs - 1))
            best = ref_nearest(h, q, 0, h->nfs - 1);
    } else {
        best = ref_nearest(h, q, 0, h->nfs - 1);
    }
    *hint = best;
    {
        const double dx = q[0] - h->fs[2 * best], dy = q[1] - h->fs[2 * best + 1];
        const double da = dx * h->fn[2 * best] + dy * h->fn[2 * best + 1];
        if (da > 0.05) {
            *d = da;
            return 0;
        }
    }
    const double tmax = ko_spline_tmax(h->fem), h1 = 1.0 / PF;
    const double lo = fmax(0.0, (best - 1) * h1), hi = fmin(tmax, (best + 1) * h1);
    double u = best * h1, F[2], F1[2], F2[2];
    for (int it = 0; it < 6; it++) {
        if (ko_spline_eval(h->fem, u, F, F1, F2) != KO_OK)
            return 1;
        const double r[2] = {F[0] - q[0], F[1] - q[1]};
        const double g = r[0] * F1[0] + r[1] * F1[1];
        double gp = F1[0] * F1[0] + F1[1] * F1[1] + r[0] * F2[0] + r[1] * F2[1];
        if (!(gp > 0.0))
            gp = F1[0] * F1[0] + F1[1] * F1[1];
        u = fmin(hi, fmax(lo, u - g / gp));
    }
    if (u <= 0.0 || u >= tmax || ko_spline_eval(h->fem, u, F, F1, NULL))
        return 1;
    *d = ((q[0] - F[0]) * -F1[1] + (q[1] - F[1]) * F1[0]) / norm2(F1);
    return 0;
}

static double ref_depth(const ref *h, const double *x, double ct, double st,
                        double ca, double sa, double t, const double *P0,
                        int *hint)
{
    double P[2], w[2], q[2], d;
    if (P0) {
        P[0] = P0[0];
        P[1] = P0[1];
    } else if (ko_spline_eval(h->pat, t, P, NULL, NULL) != KO_OK) {
        return -HUGE_VAL;
    }
    w[0] = ca * P[0] + sa * P[1];
    w[1] = -sa * P[0] + ca * P[1];
    w[0] += x[KO_HX_TX] - h->hinge[0];
    w[1] += x[KO_HX_TY] - h->hinge[1];
    q[0] = ct * w[0] - st * w[1];
    q[1] = st * w[0] + ct * w[1];
    return ref_distance(h, q, hint, &d) == 0 ? -d : -HUGE_VAL;
}

static double ref_penetration(const ref *h, double ct, double st,
                              const double *x)
{
    const double ca = cos(x[KO_HX_ALPHA] * DEG), sa = sin(x[KO_HX_ALPHA] * DEG);
    const double hs = 1.0 / PP;
    double worst = -HUGE_VAL, dm = -HUGE_VAL, dp = -HUGE_VAL, prev = -HUGE_VAL;
    int best = -1, hint = -1, hbest = -1;
    for (int k = 0; k < h->nps; k++) {
        double dk = ref_depth(h, x, ct, st, ca, sa, k * hs, h->ps + 2 * k, &hint);
        if (k == best + 1 && best >= 0)
            dp = dk;
        if (dk > worst) {
            worst = dk;
            best = k;
            hbest = hint;
            dm = prev;
            dp = -HUGE_VAL;
        }
        prev = dk;
    }
    if (best > 0 && best + 1 < h->nps && dm > -HUGE_VAL && dp > -HUGE_VAL) {
        const double den = dm - 2.0 * worst + dp;
        if (den < 0.0) {
            double off = 0.5 * (dm - dp) / den;
            double dr =
                ref_depth(h, x, ct, st, ca, sa, (best + off) * hs, NULL, &hbest);
            worst = fmax(worst, dr);
        }
    }
    return worst > 0.0 ? worst : 0.0;
}

/* ------------------------------------------------------------- the test */

static double urand(uint64_t *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return (double)(*s >> 11) / 9007199254740992.0;
}

typedef struct tally {
    long calls, overlapping, clear;
} tally;

/* Both checks on one model and pose; their bits must agree. */
static void compare_at(const ko_model *m, const ref *r, double theta,
                       const double *x, tally *t)
{
    ko_frame_ctx ctx;
    assert_int_equal(ko_model_frame(m, theta, 1000.0, &ctx), 0);
    const double got = m->cls->penetration(m->self, &ctx, x);
    const double want = ref_penetration(r, cos(theta * DEG), sin(theta * DEG), x);
    if (memcmp(&got, &want, sizeof got) != 0)
        fail_msg("theta %.17g x (%.17g %.17g %.17g): %.17g, the old check %.17g",
                 theta, x[KO_HX_TX], x[KO_HX_TY], x[KO_HX_ALPHA], got, want);
    t->calls++;
    t->overlapping += want > 0.0;
    t->clear += want == 0.0;
}

/* The solved sweep of params p (every 5 deg), each pose also moved by up to
 * 0.002, 0.03, 0.3 and 1.5 cm and 4 deg (20 at the most): overlaps of every depth, near contact and clear gaps. */
static void compare_design(const ko_hinged_params *p, uint64_t *seed, tally *t)
{
    ko_model *m = NULL;
    char err[256];
    if (ko_model_create(ko_hinged_class(), p, &m, err, sizeof err) != KO_OK)
        return; /* a shape the spline refuses: nothing to check */
    ref r;
    ref_init(&r, p);
    enum { NF = 19 };
    double theta[NF], w[KO_MAX_X], x0[KO_MAX_X];
    ko_frame fr[NF];
    for (int i = 0; i < NF; i++)
        theta[i] = 5.0 * i;
    m->cls->defaults(m->self, w, x0);
    assert_true(ko_sweep_run(m, theta, NULL, 1000.0, NF, x0, w, NULL, fr, NULL) >=
                0);
    for (int i = 0; i < NF; i++) {
        double x[KO_MAX_X];
        memcpy(x, fr[i].x, sizeof x);
        if (!fr[i].converged)
            continue;
        compare_at(m, &r, theta[i], x, t);
        for (int j = 0; j < 24; j++) {
            double y[KO_MAX_X];
            memcpy(y, x, sizeof y);
            /* tiny, small, large and far moves */
            const double s = j < 6 ? 0.002 : j < 12 ? 0.03 : j < 18 ? 0.3 : 1.5;
            y[KO_HX_TX] += s * (2.0 * urand(seed) - 1.0);
            y[KO_HX_TY] += s * (2.0 * urand(seed) - 1.0);
            y[KO_HX_ALPHA] += fmin(s / 0.3, 5.0) * 4.0 * (2.0 * urand(seed) - 1.0);
            compare_at(m, &r, theta[i], y, t);
        }
    }
    ref_free(&r);
    ko_model_destroy(m);
}

static void overlap_check_matches_the_old_algorithm_bit_for_bit(void **state)
{
    (void)state;
    uint64_t seed = 0x2545F4914F6CDD1Dull;
    tally t = {0, 0, 0};
    for (int d = 0; d < 160; d++) {
        ko_hinged_params p;
        if (d % 2)
            ko_hinged_params_thesis(&p);
        else
            ko_hinged_params_simulator(&p);
        /* bumps on both surfaces (the first designs unchanged), up to
         * 0.12 cm on the femur and 0.06 cm on the patella */
        const double bf = d < 2 ? 0.0 : 0.12, bp = d < 2 ? 0.0 : 0.06;
        for (size_t i = 0; i < 2 * p.n_femur; i++)
            p.femur[i] += bf * (2.0 * urand(&seed) - 1.0);
        for (size_t i = 0; i < 2 * p.n_patella; i++)
            p.patella[i] += bp * (2.0 * urand(&seed) - 1.0);
        compare_design(&p, &seed, &t);
    }
    print_message("%ld poses: %ld overlapping, %ld clear\n", t.calls,
                  t.overlapping, t.clear);
    /* the comparison saw both verdicts, many times each */
    assert_true(t.calls > 20000);
    assert_true(t.overlapping > 2000);
    assert_true(t.clear > 2000);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(overlap_check_matches_the_old_algorithm_bit_for_bit),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
