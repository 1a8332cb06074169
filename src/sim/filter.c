/* filter.c - the zero-phase Butterworth low-pass of the trial processing.
 *
 * Design as scipy.signal.butter(N, Wn) (scipy/signal/_filter_design.py:
 * buttap, lp2lp_zpk, bilinear_zpk, zpk2tf); filtering as
 * scipy.signal.filtfilt(b, a, x) with its defaults (padtype "odd", padlen
 * 3 max(len(a), len(b)), initial conditions lfilter_zi times the first
 * input of each pass).  tests/test_simulate.c checks the coefficients and
 * a filtered signal against numbers scipy 1.10.1 printed. */
#include "kneeopt/simulate.h"
#include "kneeopt/status.h"

#include <complex.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define NC (KO_SIM_MAX_ORDER + 1)

/* re + i im, without C11's CMPLX (which clang with glibc lacks) nor the
 * float-typed I: a complex is an array of its two parts (C11 6.2.5). */
static double complex cpx(double re, double im)
{
    double complex z;
    double *p = (double *)&z;
    p[0] = re;
    p[1] = im;
    return z;
}

/* Coefficients of prod_k (z - r_k), highest power first (numpy.poly). */
static void poly_from_roots(const double complex *r, int n, double complex *c)
{
    c[0] = 1.0;
    for (int i = 1; i <= n; i++)
        c[i] = 0.0;
    for (int k = 0; k < n; k++)
        for (int i = k + 1; i >= 1; i--)
            c[i] -= r[k] * c[i - 1];
}

int ko_butter_lowpass(int order, double wn, double *b, double *a)
{
    if (order < 1 || order > KO_SIM_MAX_ORDER || !(wn > 0.0 && wn < 1.0) ||
        !b || !a)
        return KO_ERR_ARG;
    const double pi = 3.14159265358979323846;
    /* buttap: poles on the unit circle's left half, -exp(i pi m / 2N) for
     * m = -N+1, -N+3, ..., N-1 */
    double complex p[KO_SIM_MAX_ORDER], z[KO_SIM_MAX_ORDER], c[NC];
    /* pre-warp for the bilinear transform with fs = 2 (scipy's
     * normalisation): warped = 2 fs tan(pi Wn / fs) */
    const double fs = 2.0, warped = 2.0 * fs * tan(pi * wn / fs);
    double complex kz = 1.0, kp = 1.0;
    for (int k = 0; k < order; k++) {
        double m = (double)(-order + 1 + 2 * k);
        double arg = pi * m / (2.0 * order);
        double complex pa = -cpx(cos(arg), sin(arg)) * warped;
        /* bilinear_zpk: s -> 2 fs (z - 1) / (z + 1) */
        p[k] = (2.0 * fs + pa) / (2.0 * fs - pa);
        z[k] = -1.0; /* the prototype's zeros at infinity go to z = -1 */
        kp *= 2.0 * fs - pa;
        kz *= -pa; /* the prototype's gain: prod(-p) = warped^N */
    }
    double k = creal(kz / kp);
    poly_from_roots(z, order, c);
    for (int i = 0; i <= order; i++)
        b[i] = k * creal(c[i]);
    poly_from_roots(p, order, c);
    for (int i = 0; i <= order; i++)
        a[i] = creal(c[i]);
    return KO_OK;
}

/* lfilter's state after a constant input of 1 forever (scipy lfilter_zi):
 * solves (I - A^T) zi = b[1:] - a[1:] b[0] with A the companion matrix,
 * by Gaussian elimination with partial pivoting (order <= 10). */
static int lfilter_zi(const double *b, const double *a, int order, double *zi)
{
    const int n = order;
    double M[KO_SIM_MAX_ORDER][KO_SIM_MAX_ORDER + 1];
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            /* companion(a).T: row 0 of companion is -a[1:]/a[0], with
             * ones on its subdiagonal; its transpose has -a[i+1] in
             * column 0 and ones on the superdiagonal */
            double cT = (j == 0 ? -a[i + 1] : 0.0) + (j == i + 1 ? 1.0 : 0.0);
            M[i][j] = (i == j ? 1.0 : 0.0) - cT;
        }
        M[i][n] = b[i + 1] - a[i + 1] * b[0];
    }
    for (int c = 0; c < n; c++) {
        int piv = c;
        for (int r = c + 1; r < n; r++)
            if (fabs(M[r][c]) > fabs(M[piv][c]))
                piv = r;
        if (M[piv][c] == 0.0)
            return KO_ERR_SINGULAR;
        if (piv != c)
            for (int j = 0; j <= n; j++) {
                double t = M[c][j];
                M[c][j] = M[piv][j];
                M[piv][j] = t;
            }
        for (int r = c + 1; r < n; r++) {
            double f = M[r][c] / M[c][c];
            for (int j = c; j <= n; j++)
                M[r][j] -= f * M[c][j];
        }
    }
    for (int r = n - 1; r >= 0; r--) {
        double s = M[r][n];
        for (int j = r + 1; j < n; j++)
            s -= M[r][j] * zi[j];
        zi[r] = s / M[r][r];
    }
    return KO_OK;
}

/* Direct form II transposed (scipy lfilter), state z (order values). */
static void lfilter(const double *b, const double *a, int order, double *x,
                    size_t n, double *z)
{
    for (size_t i = 0; i < n; i++) {
        double xi = x[i], yi = b[0] * xi + z[0];
        for (int k = 0; k < order - 1; k++)
            z[k] = b[k + 1] * xi + z[k + 1] - a[k + 1] * yi;
        z[order - 1] = b[order] * xi - a[order] * yi;
        x[i] = yi;
    }
}

int ko_filtfilt(const double *b, const double *a, int order, const double *x,
                size_t n, int padlen, double *y)
{
    if (!b || !a || !x || !y || order < 1 || order > KO_SIM_MAX_ORDER ||
        a[0] != 1.0)
        return KO_ERR_ARG;
    size_t pad = padlen < 0 ? (size_t)(3 * (order + 1)) : (size_t)padlen;
    /* scipy: "The length of the input vector x must be greater than
     * padlen" */
    if (n < 2 || pad >= n)
        return KO_ERR_ARG;
    double zi[KO_SIM_MAX_ORDER], z[KO_SIM_MAX_ORDER];
    int st = lfilter_zi(b, a, order, zi);
    if (st != KO_OK)
        return st;
    size_t ne = n + 2 * pad;
    double *e = malloc(ne * sizeof *e);
    if (!e)
        return KO_ERR_NOMEM;
    /* odd extension about each end value */
    for (size_t i = 0; i < pad; i++) {
        e[i] = 2.0 * x[0] - x[pad - i];
        e[pad + n + i] = 2.0 * x[n - 1] - x[n - 2 - i];
    }
    memcpy(e + pad, x, n * sizeof *x);
    for (int k = 0; k < order; k++)
        z[k] = zi[k] * e[0];
    lfilter(b, a, order, e, ne, z);
    /* backward over the forward result */
    for (size_t i = 0; i < ne / 2; i++) {
        double t = e[i];
        e[i] = e[ne - 1 - i];
        e[ne - 1 - i] = t;
    }
    for (int k = 0; k < order; k++)
        z[k] = zi[k] * e[0];
    lfilter(b, a, order, e, ne, z);
    for (size_t i = 0; i < n; i++)
        y[i] = e[ne - 1 - pad - i];
    free(e);
    return KO_OK;
}

/* The same design as ko_butter_lowpass, kept as a cascade of second-order
 * sections (and one first-order section for an odd order), each with unit
 * gain at DC, as scipy.signal.butter(..., output="sos").  Expanding the
 * poles into one polynomial (b, a) loses accuracy fast as the order rises
 * and wn falls: against scipy's sosfiltfilt, filtfilt on (b, a) is off by
 * 2e-2 of the signal at order 6 and wn 0.002 and by 6e-3 at order 8 and
 * wn 0.01 (e.g. 1000 Hz sampling, 5 Hz cut-off), and at order 8 and wn
 * 0.005 its rounded poles leave the unit circle.  sec[s] = {b0, b1, b2,
 * a1, a2}. */
static int butter_sections(int order, double wn, double sec[][5])
{
    const double pi = 3.14159265358979323846;
    const double fs = 2.0, warped = 2.0 * fs * tan(pi * wn / fs);
    int ns = 0;
    /* poles k and order-1-k are conjugates; k = (order-1)/2 is real when
     * the order is odd */
    for (int k = 0; k < order / 2; k++) {
        double m = (double)(-order + 1 + 2 * k);
        double arg = pi * m / (2.0 * order);
        double complex pa = -cpx(cos(arg), sin(arg)) * warped;
        double complex p = (2.0 * fs + pa) / (2.0 * fs - pa);
        double a1 = -2.0 * creal(p), a2 = creal(p) * creal(p) +
                                          cimag(p) * cimag(p);
        double g = (1.0 + a1 + a2) / 4.0; /* zeros at -1, -1: b = g (1 2 1) */
        double *s = sec[ns++];
        s[0] = g;
        s[1] = 2.0 * g;
        s[2] = g;
        s[3] = a1;
        s[4] = a2;
    }
    if (order % 2) {
        /* m = 0: the real pole -warped */
        double complex p = (2.0 * fs - warped) / (2.0 * fs + warped);
        double a1 = -creal(p), g = (1.0 + a1) / 2.0;
        double *s = sec[ns++];
        s[0] = g;
        s[1] = g;
        s[2] = 0.0;
        s[3] = a1;
        s[4] = 0.0;
    }
    return ns;
}

/* The sections in turn over e (DF2T), each starting in its steady state
 * for the constant input e[0]: with unit DC gain every section's input and
 * output are then e[0] (scipy sosfilt_zi times e[0]). */
static void sosfilt(double sec[][5], int ns, double *e, size_t n)
{
    for (int s = 0; s < ns; s++) {
        const double *c = sec[s];
        double z1 = (c[2] - c[4]) * e[0];
        double z0 = (c[1] - c[3]) * e[0] + z1;
        for (size_t i = 0; i < n; i++) {
            double xi = e[i], yi = c[0] * xi + z0;
            z0 = c[1] * xi - c[3] * yi + z1;
            z1 = c[2] * xi - c[4] * yi;
            e[i] = yi;
        }
    }
}

int ko_butter_filtfilt(int order, double wn, const double *x, size_t n,
                       int padlen, double *y)
{
    if (order < 1 || order > KO_SIM_MAX_ORDER || !(wn > 0.0 && wn < 1.0) ||
        !x || !y)
        return KO_ERR_ARG;
    size_t pad = padlen < 0 ? (size_t)(3 * (order + 1)) : (size_t)padlen;
    if (n < 2 || pad >= n)
        return KO_ERR_ARG;
    double sec[(KO_SIM_MAX_ORDER + 1) / 2][5];
    int ns = butter_sections(order, wn, sec);
    size_t ne = n + 2 * pad;
    double *e = malloc(ne * sizeof *e);
    if (!e)
        return KO_ERR_NOMEM;
    for (size_t i = 0; i < pad; i++) {
        e[i] = 2.0 * x[0] - x[pad - i];
        e[pad + n + i] = 2.0 * x[n - 1] - x[n - 2 - i];
    }
    memcpy(e + pad, x, n * sizeof *x);
    sosfilt(sec, ns, e, ne);
    for (size_t i = 0; i < ne / 2; i++) {
        double t = e[i];
        e[i] = e[ne - 1 - i];
        e[ne - 1 - i] = t;
    }
    sosfilt(sec, ns, e, ne);
    for (size_t i = 0; i < n; i++)
        y[i] = e[ne - 1 - pad - i];
    free(e);
    return KO_OK;
}
