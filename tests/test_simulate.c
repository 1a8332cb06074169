/*
 * test_simulate.c - the knee-simulator model (issue 10): the zero-phase
 * filter, trial files and their processing, `kneeopt simulate`, and the
 * calibration objective.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmocka.h>

#include "io/trial_read.h"
#include "kneeopt/design.h"
#include "kneeopt/model.h"
#include "kneeopt/problem.h"
#include "kneeopt/simulate.h"
#include "kneeopt/status.h"
#include "support/cli_run.h"

#define SIMULATOR KO_SOURCE_DIR "/problems/hinged_simulator.yaml"
#define CALIBRATION KO_SOURCE_DIR "/problems/hinged_calibration.yaml"

static char tmpdir[256];

static int setup(void **state)
{
    (void)state;
    snprintf(tmpdir, sizeof tmpdir, "/tmp/ko_test_simulate_XXXXXX");
    return mkdtemp(tmpdir) ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    char cmd[512];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpdir);
    return system(cmd) == 0 ? 0 : -1;
}

/* ------------------------------------------------------------ filter */

/* Expected values printed by scipy 1.10.1 (Debian python3-scipy) on
 * 2026-12-18 with
 *   b, a = scipy.signal.butter(4, 5/50)
 *   b2, a2 = scipy.signal.butter(2, 0.3)
 * (repr of the float64 arrays, 17 significant digits). */
static void butter_matches_scipy(void **state)
{
    (void)state;
    static const double b4[5] = {0.0004165992044066, 0.0016663968176264,
                                 0.0024995952264396, 0.0016663968176264,
                                 0.0004165992044066};
    static const double a4[5] = {1.0, -3.180638548874719, 3.8611943489942133,
                                 -2.1121553551109686, 0.43826514226197977};
    static const double b2[3] = {0.13110643991662593, 0.26221287983325187,
                                 0.13110643991662593};
    static const double a2[3] = {1.0, -0.7477891782585034,
                                 0.27221493792500717};
    double b[11], a[11];
    assert_int_equal(ko_butter_lowpass(4, 0.1, b, a), KO_OK);
    /* 1e-13: a few ulps of the largest coefficient after the pole
     * products (repr's 16-17 digits are exact) */
    for (int i = 0; i < 5; i++) {
        assert_true(fabs(b[i] - b4[i]) <= 1e-13 * fabs(b4[i]));
        assert_true(fabs(a[i] - a4[i]) <= 1e-13 * 4.0);
    }
    assert_int_equal(ko_butter_lowpass(2, 0.3, b, a), KO_OK);
    for (int i = 0; i < 3; i++) {
        assert_true(fabs(b[i] - b2[i]) <= 1e-14);
        assert_true(fabs(a[i] - a2[i]) <= 1e-14);
    }
    assert_int_equal(ko_butter_lowpass(0, 0.1, b, a), KO_ERR_ARG);
    assert_int_equal(ko_butter_lowpass(4, 1.0, b, a), KO_ERR_ARG);
}

/* scipy 1.10.1, as above:
 *   t = np.arange(64)/100.0
 *   x = np.sin(2*np.pi*1.5*t) + 0.3*np.cos(2*np.pi*12*t) + 0.5*t
 *   y = scipy.signal.filtfilt(b, a, x)            # padlen 15
 *   y2 = scipy.signal.filtfilt(b, a, x, padlen=30) */
static void filtfilt_matches_scipy(void **state)
{
    (void)state;
    const double pi = 3.14159265358979323846;
    double x[64], y[64], b[5], a[5];
    for (int i = 0; i < 64; i++) {
        double t = i / 100.0;
        x[i] = sin(2 * pi * 1.5 * t) + 0.3 * cos(2 * pi * 12 * t) + 0.5 * t;
    }
    ko_butter_lowpass(4, 0.1, b, a);
    assert_int_equal(ko_filtfilt(b, a, 4, x, 64, -1, y), KO_OK);
    static const struct {
        int i;
        double v;
    } ref[] = {{0, 0.2940788509600501},   {1, 0.32774401518891455},
               {7, 0.6179581231635091},   {31, 0.3717565528928774},
               {62, -0.30099371276392267}, {63, -0.27308545277686486}};
    /* 1e-12: the recursions run 94 samples twice; rounding grows by
     * the poles' gain, a few hundred ulps at most */
    for (size_t k = 0; k < sizeof ref / sizeof ref[0]; k++)
        assert_true(fabs(y[ref[k].i] - ref[k].v) < 1e-12);
    assert_int_equal(ko_filtfilt(b, a, 4, x, 64, 30, y), KO_OK);
    assert_true(fabs(y[0] - 0.30019542372866875) < 1e-12);
    assert_true(fabs(y[31] - 0.3722142565013116) < 1e-12);
    assert_true(fabs(y[63] - (-0.30173920297664997)) < 1e-12);
    /* the padding must be shorter than the signal (scipy's rule) */
    assert_int_equal(ko_filtfilt(b, a, 4, x, 15, -1, y), KO_ERR_ARG);
}

/* |H(e^{i w})| of one pass. */
static double gain(const double *b, const double *a, int order, double w)
{
    double nr = 0, ni = 0, dr = 0, di = 0;
    for (int k = 0; k <= order; k++) {
        nr += b[k] * cos(-k * w);
        ni += b[k] * sin(-k * w);
        dr += a[k] * cos(-k * w);
        di += a[k] * sin(-k * w);
    }
    return sqrt((nr * nr + ni * ni) / (dr * dr + di * di));
}

/* The Butterworth's defining -3 dB point at the cut-off (one pass), the
 * squared gain (-6 dB) of the forward-backward filter on a sine at the
 * cut-off, and no phase lag: in the middle of a long record, the filtered
 * sine is the input times |H|^2, not shifted. */
static void filter_cutoff_and_zero_phase(void **state)
{
    (void)state;
    const double pi = 3.14159265358979323846, fs = 100.0, fc = 5.0;
    double b[5], a[5];
    ko_butter_lowpass(4, fc / (fs / 2), b, a);
    /* exact by construction (pre-warping): 1e-12 */
    assert_true(fabs(gain(b, a, 4, pi * fc / (fs / 2)) - sqrt(0.5)) < 1e-12);
    assert_true(fabs(gain(b, a, 4, 0.0) - 1.0) < 1e-12);
    enum { N = 4000 };
    static double x[N], y[N];
    const double f[2] = {fc, 1.0};
    for (int s = 0; s < 2; s++) {
        for (int i = 0; i < N; i++)
            x[i] = sin(2 * pi * f[s] * i / fs + 0.3);
        assert_int_equal(ko_filtfilt(b, a, 4, x, N, -1, y), KO_OK);
        double g2 = pow(gain(b, a, 4, pi * f[s] / (fs / 2)), 2);
        if (s == 0)
            assert_true(fabs(g2 - 0.5) < 1e-12);
        /* samples 1000..3000: the transients of the two ends (poles at
         * |z| ~ 0.8 decay by 1e-90 over 1000 samples) are gone, so y must
         * equal g2 * x to rounding; a lag of even 0.01 sample would leave
         * 2 pi f / fs * 0.01 ~ 3e-3 */
        double worst = 0.0;
        for (int i = 1000; i < 3000; i++)
            worst = fmax(worst, fabs(y[i] - g2 * x[i]));
        assert_true(worst < 1e-9);
    }
}

static void units_parse_and_convert(void **state)
{
    (void)state;
    double f;
    assert_true(ko_unit_parse("rad", "angle", &f));
    assert_true(fabs(f - 57.29577951308232) < 1e-13);
    assert_true(ko_unit_parse("kN", "force", &f) && f == 1e3);
    assert_true(ko_unit_parse("mm", "length", &f) && f == 0.1);
    assert_true(ko_unit_parse("m", "length", &f) && f == 100.0);
    assert_true(ko_unit_parse("ms", "time", &f) && f == 1e-3);
    assert_false(ko_unit_parse("N", "angle", &f));  /* wrong dimension */
    assert_false(ko_unit_parse("furlong", "length", &f));
    assert_false(ko_unit_parse("MN", "force", &f)); /* case matters */
}

/* ------------------------------------------------------------ frames */

/* A trial sampled at 1000 Hz with an 8th-order 5 Hz low-pass (wn 0.01)
 * is filtered accurately.  Expected values printed by scipy 1.10.1:
 *   i = arange(3000); x = sin(2 pi 2 i/1000) + 0.3 sin(2 pi 40 i/1000)
 *       + i/1000
 *   y = sosfiltfilt(butter(8, 0.01, output="sos"), x, padlen=27)
 * filtfilt on butter(8, 0.01)'s (b, a) is off from these by up to 1.8e-2
 * (7.8e-4 at sample 0, 1.8e-2 at sample 2999): the polynomial form's
 * rounding, which second-order sections avoid.  1e-10: sosfiltfilt and
 * kneeopt's sections agree to 4e-13 on this signal (both run 3054
 * samples through 4 sections twice); the margin is for other compilers. */
static void trial_filter_high_order_low_cutoff(void **state)
{
    (void)state;
    ko_sim_opts o;
    ko_sim_opts_default(&o);
    o.fs = 1000.0;
    o.cutoff = 5.0;
    o.order = 8;
    o.stride = 1;
    o.calibration = 1.0;
    o.stop_angle = 1e9; /* keep every sample */
    enum { N = 3000 };
    static double x[KO_NCH][N];
    const double pi = 3.14159265358979323846;
    for (int i = 0; i < N; i++)
        for (int c = 0; c < KO_NCH; c++)
            x[c][i] = sin(2 * pi * 2 * i / 1000.0) +
                      0.3 * sin(2 * pi * 40 * i / 1000.0) + i / 1000.0;
    ko_trial_raw raw = {N, {x[0], x[1], x[2], x[3], x[4]}, NULL};
    ko_trial t = {0};
    char err[256];
    assert_int_equal(ko_trial_process(&o, &raw, &t, err, sizeof err), KO_OK);
    assert_int_equal(t.n, N);
    static const struct {
        size_t i;
        double v;
    } ref[] = {{0, -0.011182923675401586},
               {1000, 0.9999885453705817},
               {1500, 1.4999895652952047},
               {2999, 1.8815729037160978}};
    for (size_t k = 0; k < 4; k++)
        for (int c = 0; c < KO_NCH; c++)
            assert_true(fabs(t.ch[c][ref[k].i] - ref[k].v) < 1e-10);
    ko_trial_free(&t);
}

/* A hand-made trial (no filter): flexion 85 + i deg, so the first sample
 * past 90 deg is i = 6; every 5th from 0 up to it keeps samples 0 and 5.
 * With 80 + i the first is i = 11 and 0, 5, 10 are kept; a trial that
 * never passes 90 deg is kept to its end.  Fq is multiplied by the
 * calibration factor; the other channels are untouched. */
static void frame_selection_and_calibration(void **state)
{
    (void)state;
    ko_sim_opts o;
    ko_sim_opts_default(&o);
    o.cutoff = 0.0;
    enum { N = 20 };
    double th[N], al[N], fq[N], fr[N], ma[N];
    ko_trial_raw raw = {N, {th, al, fq, fr, ma}, NULL};
    static const struct {
        double start;
        size_t end, n, last;
    } c[] = {{85.0, 6, 2, 5}, {80.0, 11, 3, 10}, {50.0, 19, 4, 15}};
    for (size_t k = 0; k < 3; k++) {
        for (int i = 0; i < N; i++) {
            th[i] = c[k].start + i;
            al[i] = 10.0 + i;
            fq[i] = 100.0 * (i + 1);
            fr[i] = 3.0 * i;
            ma[i] = 4.0 + 0.01 * i;
        }
        ko_trial t = {0};
        char err[256];
        assert_int_equal(ko_trial_process(&o, &raw, &t, err, sizeof err),
                         KO_OK);
        assert_int_equal(t.end, c[k].end);
        assert_int_equal(t.n, c[k].n);
        assert_int_equal(t.sample[t.n - 1], c[k].last);
        for (size_t j = 0; j < t.n; j++) {
            size_t i = 5 * j;
            assert_int_equal(t.sample[j], i);
            assert_true(t.ch[KO_CH_THETA][j] == th[i]);
            assert_true(t.ch[KO_CH_FQ][j] == 0.865779 * fq[i]);
            assert_true(t.ch[KO_CH_FR][j] == fr[i]);
            assert_true(t.ch[KO_CH_MAPL][j] == ma[i]);
        }
        ko_trial_free(&t);
    }
}

/* A CSV's units are converted: mm to cm, kN to N, rad to deg, ms. */
static void csv_units_are_converted(void **state)
{
    (void)state;
    const char *text = "# comment\n"
                       "t (ms),th [rad],alpha_vec (deg),Fq_vec (kN),"
                       "PF_vec (N),PTMA_vec (mm),extra (furlong)\n"
                       "0,1,2,0.5,10,47,x\n"
                       "10,1.5,2,0.25,10,48,y\n";
    ko_sim_opts o;
    ko_sim_opts_default(&o);
    snprintf(o.var[KO_CH_THETA], sizeof o.var[0], "th");
    snprintf(o.var[KO_NCH], sizeof o.var[0], "t");
    ko_trial_raw r;
    char err[512];
    /* the unused column's unit and values are not read */
    int st = ko_trial_parse_csv("x.csv", text, strlen(text), &o, 1, &r, err,
                                sizeof err);
    assert_int_equal(st, KO_ERR_INPUT); /* "x" is no number, even unused */
    const char *ok = "t (ms),th [rad],alpha_vec (deg),Fq_vec (kN),"
                     "PF_vec (N),PTMA_vec (mm),extra (furlong)\n"
                     "0,1,2,0.5,10,47,1\n"
                     "10,1.5,2,0.25,10,48,2\n";
    assert_int_equal(ko_trial_parse_csv("x.csv", ok, strlen(ok), &o, 1, &r,
                                        err, sizeof err),
                     KO_OK);
    assert_int_equal(r.n, 2);
    assert_true(fabs(r.ch[KO_CH_THETA][1] - 1.5 * 57.29577951308232) < 1e-12);
    assert_true(r.ch[KO_CH_FQ][0] == 500.0);
    assert_true(fabs(r.ch[KO_CH_MAPL][1] - 4.8) < 1e-15);
    assert_true(fabs(r.time[1] - 0.01) < 1e-18);
    ko_trial_raw_free(&r);
    /* the same file as a spreadsheet saves it: a UTF-8 byte-order mark
     * before the header (without the skip the first column's name would
     * be "\xEF\xBB\xBFt" and the time column missing) */
    char bom[512];
    snprintf(bom, sizeof bom, "\xEF\xBB\xBF%s", ok);
    assert_int_equal(ko_trial_parse_csv("x.csv", bom, strlen(bom), &o, 1, &r,
                                        err, sizeof err),
                     KO_OK);
    assert_int_equal(r.n, 2);
    assert_true(fabs(r.time[1] - 0.01) < 1e-18);
    ko_trial_raw_free(&r);
}

/* ------------------------------------------------------------ synthetic */

/* The nominal model of hinged_simulator.yaml, with offsets added to
 * hinge.x, hinge.y, ligament.length (cm). */
static ko_model *rig(const ko_problem *p, double dx, double dy, double dl)
{
    void *params = malloc(p->cls->params_size);
    memcpy(params, p->params, p->cls->params_size);
    double fq = p->fq, v;
    ko_problem_get_scalar(p, params, fq, "hinge.x", &v);
    ko_problem_set_scalar(p, params, &fq, "hinge.x", v + dx);
    ko_problem_get_scalar(p, params, fq, "hinge.y", &v);
    ko_problem_set_scalar(p, params, &fq, "hinge.y", v + dy);
    ko_problem_get_scalar(p, params, fq, "ligament.length", &v);
    ko_problem_set_scalar(p, params, &fq, "ligament.length", v + dl);
    ko_model *m = NULL;
    char err[256];
    assert_int_equal(ko_model_create(p->cls, params, &m, err, sizeof err),
                     KO_OK);
    free(params);
    return m;
}

static ko_synth_opts squat(void)
{
    ko_synth_opts o = {0};
    o.duration = 6.0;
    o.theta0 = 20.0;
    o.theta1 = 96.0;
    o.fq0 = 170.0;
    o.fq1 = 540.0;
    o.fq_wobble = 15.0;
    o.calibration = 0.865779;
    o.seed = 7;
    return o;
}

/* Runs the nominal model of p on a synthetic trial of `truth` processed
 * with options po; rmse and the frame count out. */
static size_t run_synthetic(const ko_problem *p, const ko_model *truth,
                            const ko_synth_opts *so, const ko_sim_opts *po,
                            double *rmse)
{
    ko_trial_raw raw;
    ko_trial t = {0};
    char err[512];
    assert_int_equal(ko_trial_synthesize(truth, p->x0, p->fq, p->weights,
                                         &p->solver, po->fs, so, &raw, err,
                                         sizeof err),
                     KO_OK);
    assert_int_equal(ko_trial_process(po, &raw, &t, err, sizeof err), KO_OK);
    ko_trial_raw_free(&raw);
    ko_model *m = NULL;
    assert_int_equal(ko_problem_model(p, &m, err, sizeof err), KO_OK);
    ko_frame *fr = malloc(t.n * sizeof *fr);
    ko_sim_trial_result r;
    assert_int_equal(ko_sim_trial_run(m, &t, p->x0, p->fq, p->weights,
                                      &p->solver, fr, &r),
                     KO_OK);
    assert_int_equal(r.nfailed, 0);
    memcpy(rmse, r.rmse, sizeof r.rmse);
    size_t n = t.n;
    free(fr);
    ko_model_destroy(m);
    ko_trial_free(&t);
    return n;
}

/* No noise, no drift, the true rig the nominal one, no filter (a low-pass
 * of the measured channels changes them where the model would not): the
 * model reproduces its own trial to the solver's tolerance (1e-9 on the
 * weighted residual, i.e. about 1e-9 relative), far below 1e-6. */
static void noise_free_unperturbed_trial_has_zero_rmse(void **state)
{
    (void)state;
    ko_problem *p = NULL;
    char err[1024];
    assert_int_equal(ko_problem_load(SIMULATOR, NULL, 0, &p, err, sizeof err),
                     KO_OK);
    ko_model *truth = rig(p, 0, 0, 0);
    ko_synth_opts so = squat();
    ko_sim_opts po;
    ko_sim_opts_default(&po);
    po.cutoff = 0.0;
    double rmse[3];
    size_t n = run_synthetic(p, truth, &so, &po, rmse);
    assert_true(n > 90); /* 99: frames to 90 deg at 4.9 s, every 5th */
    for (int q = 0; q < 3; q++)
        assert_true(rmse[q] < 1e-6);
    ko_model_destroy(truth);
    ko_problem_destroy(p);
}

/* Known white noise on the compared channels only: the RMSE is the
 * noise's sample RMS, whose relative SD over N frames is 1/sqrt(2N)
 * (chi distribution); it must match the SD within 4 of those.  Every
 * frame kept (stride 1) and no filter, so that N is some 490. */
static void known_noise_gives_its_rmse(void **state)
{
    (void)state;
    ko_problem *p = NULL;
    char err[1024];
    assert_int_equal(ko_problem_load(SIMULATOR, NULL, 0, &p, err, sizeof err),
                     KO_OK);
    ko_model *truth = rig(p, 0, 0, 0);
    ko_synth_opts so = squat();
    so.noise[KO_CH_FR] = 5.0;
    so.noise[KO_CH_ALPHA] = 0.5;
    so.noise[KO_CH_MAPL] = 0.02;
    ko_sim_opts po;
    ko_sim_opts_default(&po);
    po.cutoff = 0.0;
    po.stride = 1;
    double rmse[3];
    size_t n = run_synthetic(p, truth, &so, &po, rmse);
    const double sigma[3] = {5.0, 0.5, 0.02}, tol = 4.0 / sqrt(2.0 * n);
    assert_true(n > 450);
    for (int q = 0; q < 3; q++)
        assert_true(fabs(rmse[q] / sigma[q] - 1.0) < tol);
    ko_model_destroy(truth);
    ko_problem_destroy(p);
}

/* ------------------------------------------------------------ files */

/* A problem file over the shipped simulator problem with other trials. */
static void problem_with_trials(const char *path, const char *trials,
                                const char *extra)
{
    char text[4096];
    snprintf(text, sizeof text,
             "base: %s\nsimulate:\n  trials: [%s]\n%s", SIMULATOR, trials,
             extra ? extra : "");
    write_file(path, text);
}

/* The .mat and CSV copies of a shipped trial give the same processed
 * frames and the same simulation, bit for bit (the generator writes the
 * doubles the CSV's text reads back as). */
static void mat_and_csv_copies_agree(void **state)
{
    (void)state;
    char pm[512], pc[512], err[1024];
    snprintf(pm, sizeof pm, "%s/mat.yaml", tmpdir);
    snprintf(pc, sizeof pc, "%s/csv.yaml", tmpdir);
    problem_with_trials(pm, KO_SOURCE_DIR "/problems/data/simulator/trial2.mat",
                        NULL);
    problem_with_trials(pc, KO_SOURCE_DIR "/problems/data/simulator/trial2.csv",
                        NULL);
    ko_problem *a = NULL, *b = NULL;
    assert_int_equal(ko_problem_load(pm, NULL, 0, &a, err, sizeof err), KO_OK);
    assert_int_equal(ko_problem_load(pc, NULL, 0, &b, err, sizeof err), KO_OK);
    const ko_trial *ta = &a->sim->trials[0], *tb = &b->sim->trials[0];
    assert_int_equal(ta->nraw, 651);
    assert_int_equal(ta->n, tb->n);
    for (int c = 0; c < KO_NCH; c++)
        assert_memory_equal(ta->ch[c], tb->ch[c], ta->n * sizeof(double));
    ko_model *m = NULL;
    assert_int_equal(ko_problem_model(a, &m, err, sizeof err), KO_OK);
    ko_frame *fa = malloc(ta->n * sizeof *fa), *fb = malloc(ta->n * sizeof *fb);
    ko_sim_trial_result ra, rb;
    assert_int_equal(ko_sim_trial_run(m, ta, a->x0, a->fq, a->weights,
                                      &a->solver, fa, &ra),
                     KO_OK);
    assert_int_equal(ko_sim_trial_run(m, tb, b->x0, b->fq, b->weights,
                                      &b->solver, fb, &rb),
                     KO_OK);
    assert_memory_equal(ra.rmse, rb.rmse, sizeof ra.rmse);
    assert_true(ra.rmse[0] > 0.0);
    free(fa);
    free(fb);
    ko_model_destroy(m);
    ko_problem_destroy(a);
    ko_problem_destroy(b);
}

/* Each bad trial file is refused with exit 2, naming the file and the
 * line or variable. */
static void bad_trial_files_exit_2_naming_them(void **state)
{
    (void)state;
    static const struct {
        const char *name, *text, *expect;
    } bad[] = {
        {"nocol.csv",
         "time (s),theta_vec (deg),alpha_vec (deg),Fq_vec (N),PF_vec (N)\n"
         "0,20,3,100,50\n",
         "nocol.csv:1: no column 'PTMA_vec'"},
        {"unit.csv",
         "theta_vec (deg),alpha_vec (deg),Fq_vec (N),PF_vec (N),"
         "PTMA_vec (furlong)\n0,20,3,100,50\n",
         "unit.csv:1: column 'PTMA_vec': unknown unit 'furlong'"},
        {"nounit.csv",
         "theta_vec,alpha_vec (deg),Fq_vec (N),PF_vec (N),PTMA_vec (mm)\n",
         "nounit.csv:1: column 1 header 'theta_vec'"},
        {"time.csv",
         "# a comment\ntime (s),theta_vec (deg),alpha_vec (deg),Fq_vec (N),"
         "PF_vec (N),PTMA_vec (mm)\n0,20,3,100,50,47\n0.01,20,3,100,50,47\n"
         "0.01,20,3,100,50,47\n",
         "time.csv:5: time 0.01"},
        {"nan.csv",
         "theta_vec (deg),alpha_vec (deg),Fq_vec (N),PF_vec (N),"
         "PTMA_vec (mm)\n20,3,100,50,47\n20,nan,100,50,47\n",
         "nan.csv:3: column 2: 'nan' is not a finite number"},
        {"empty.csv", "", "empty.csv: empty"},
        /* fuzz_trial_csv found: 4e307 kN is finite, its newtons are not */
        {"overflow.csv",
         "theta_vec (deg),alpha_vec (deg),Fq_vec (kN),PF_vec (N),"
         "PTMA_vec (mm)\n20,3,4e307,50,47\n",
         "overflow.csv:2: column 3: 4e+307 overflows when converted to N"},
        {"rows.csv",
         "theta_vec (deg),alpha_vec (deg),Fq_vec (N),PF_vec (N),"
         "PTMA_vec (mm)\n",
         "rows.csv: no samples after the header"},
        /* finite but absurd samples: before, each went through the
         * filter with exit 0 (an RMSE of inf in rmse.csv, left out of
         * the mean; a trial cut after one frame at -7e291 deg) */
        {"spike_fr.csv",
         "theta_vec (deg),alpha_vec (deg),Fq_vec (N),PF_vec (N),"
         "PTMA_vec (mm)\n20,3,100,50,47\n21,3,100,1e308,47\n",
         "spike_fr.csv:3: column 4: Fr 1e+308 N is outside -1e+12 to "
         "1e+12 N"},
        {"spike_theta.csv",
         "theta_vec (deg),alpha_vec (deg),Fq_vec (N),PF_vec (N),"
         "PTMA_vec (mm)\n20,3,100,50,47\n1e5,3,100,50,47\n",
         "spike_theta.csv:3: column 1: theta 100000 deg is outside -90 to "
         "180 deg"},
        {"spike_alpha.csv",
         "theta_vec (deg),alpha_vec (deg),Fq_vec (N),PF_vec (N),"
         "PTMA_vec (mm)\n20,-400,100,50,47\n",
         "spike_alpha.csv:2: column 2: alpha -400 deg is outside -360 to "
         "360 deg"},
        {"spike_mapl.csv",
         "theta_vec (deg),alpha_vec (deg),Fq_vec (N),PF_vec (N),"
         "PTMA_vec (m)\n20,3,100,50,47\n",
         "spike_mapl.csv:2: column 5: ma_pl 4700 cm is outside -1000 to "
         "1000 cm"},
        {"short.csv",
         "theta_vec (deg),alpha_vec (deg),Fq_vec (N),PF_vec (N),"
         "PTMA_vec (mm)\n20,3,100,50\n",
         "short.csv:2: 4 fields; expected 5"},
        {"fake.mat", "this is no MATLAB file\n",
         "fake.mat: not a MATLAB .mat file"},
        {"empty.mat", "", "empty.mat: empty; not a MATLAB .mat file"},
        {"trial.txt", "x\n", "trial.txt: unknown trial format"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        char tf[512], pf[512];
        snprintf(tf, sizeof tf, "%s/%s", tmpdir, bad[i].name);
        write_file(tf, bad[i].text);
        snprintf(pf, sizeof pf, "%s/bad%zu.yaml", tmpdir, i);
        problem_with_trials(pf, tf, NULL);
        cli_result r = cli_run("simulate", pf, "-o", tmpdir, NULL);
        if (r.status != 2 || !strstr(r.err, bad[i].expect))
            fprintf(stderr, "case %s: status %d: %s\n", bad[i].name, r.status,
                    r.err);
        assert_int_equal(r.status, 2);
        assert_non_null(strstr(r.err, bad[i].expect));
        /* the problem file and the key are named too */
        assert_non_null(strstr(r.err, "simulate.trials[0]"));
        cli_free(&r);
    }
    /* a .mat without one of the variables names it */
    char pf[512];
    snprintf(pf, sizeof pf, "%s/var.yaml", tmpdir);
    problem_with_trials(pf, KO_SOURCE_DIR "/problems/data/simulator/trial1.mat",
                        "  variables: {Fq: Fquad}\n");
    cli_result r = cli_run("simulate", pf, "-o", tmpdir, NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "trial1.mat: no variable 'Fquad'"));
    cli_free(&r);
    /* a .mat cut short inside its last variable (an interrupted copy):
     * libmatio 1.5.23 reads it without an error and leaves the missing
     * samples uninitialised (valgrind showed it), so the file's own tags
     * must be checked; cut inside the PTMA_vec element, whose tag is at
     * byte 24920 of the 29792 (MATLAB level-5 layout) */
    {
        FILE *in = fopen(KO_SOURCE_DIR "/problems/data/simulator/trial1.mat",
                         "rb");
        assert_non_null(in);
        static char buf[40000];
        size_t n = fread(buf, 1, sizeof buf, in);
        fclose(in);
        assert_int_equal(n, 29792);
        char tf[512];
        snprintf(tf, sizeof tf, "%s/cut.mat", tmpdir);
        FILE *out = fopen(tf, "wb");
        assert_non_null(out);
        assert_int_equal(fwrite(buf, 1, n - 300, out), n - 300);
        fclose(out);
        problem_with_trials(pf, tf, NULL);
        r = cli_run("simulate", pf, "-o", tmpdir, NULL);
        assert_int_equal(r.status, 2);
        assert_non_null(strstr(r.err, "cut.mat: truncated: the variable at "
                                      "byte 24920 runs past the end"));
        assert_non_null(strstr(r.err, "simulate.trials[0]"));
        cli_free(&r);
    }
    /* a .mat sample out of its channel's range names the variable and
     * the sample: the shipped trial's moment arms (mm) read as metres */
    problem_with_trials(pf, KO_SOURCE_DIR "/problems/data/simulator/trial1.mat",
                        "  units: {ma_pl: m}\n");
    r = cli_run("simulate", pf, "-o", tmpdir, NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "trial1.mat: variable 'PTMA_vec', sample 1: "
                                  "ma_pl "));
    assert_non_null(strstr(r.err, "cm is outside -1000 to 1000 cm"));
    cli_free(&r);
    /* an unknown unit in the problem file names its key */
    problem_with_trials(pf, KO_SOURCE_DIR "/problems/data/simulator/trial1.mat",
                        "  units: {ma_pl: furlong}\n");
    r = cli_run("simulate", pf, "-o", tmpdir, NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "simulate.units.ma_pl: unknown unit"));
    cli_free(&r);
}

/* The shipped example runs, and its results do not depend on the
 * thread count. */
static void simulate_runs_and_is_thread_independent(void **state)
{
    (void)state;
    char d1[512], d2[512], f1[600], f2[600];
    snprintf(d1, sizeof d1, "%s/run1", tmpdir);
    snprintf(d2, sizeof d2, "%s/run2", tmpdir);
    cli_result r = cli_run("simulate", SIMULATOR, "-o", d1, "--threads", "1",
                           "-q", NULL);
    assert_int_equal(r.status, 0);
    assert_non_null(strstr(r.out, "PF contact force Fr"));
    cli_free(&r);
    r = cli_run("simulate", SIMULATOR, "-o", d2, "--threads", "2", "-q",
                "--no-plot", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    static const char *const files[] = {"summary.csv", "summary.json",
                                        "rmse.csv", "trial3.csv"};
    for (size_t i = 0; i < 4; i++) {
        snprintf(f1, sizeof f1, "%s/%s", d1, files[i]);
        snprintf(f2, sizeof f2, "%s/%s", d2, files[i]);
        char *a = slurp_file(f1), *b = slurp_file(f2);
        assert_non_null(a);
        assert_non_null(b);
        assert_string_equal(a, b);
        free(a);
        free(b);
    }
    snprintf(f1, sizeof f1, "%s/trial1.svg", d1);
    assert_int_equal(access(f1, F_OK), 0);
    /* a directory holding something else is refused */
    snprintf(f1, sizeof f1, "%s/run3", tmpdir);
    mkdir(f1, 0700);
    snprintf(f2, sizeof f2, "%s/run3/notes.txt", tmpdir);
    write_file(f2, "mine\n");
    r = cli_run("simulate", SIMULATOR, "-o", f1, "-q", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "holds no simulation"));
    cli_free(&r);
    /* a FIFO where it writes summary.csv: refused before it is opened
     * (opening it for writing blocked the run for ever) */
    snprintf(f1, sizeof f1, "%s/run4", tmpdir);
    mkdir(f1, 0700);
    snprintf(f2, sizeof f2, "%s/run4/summary.csv", tmpdir);
    assert_int_equal(mkfifo(f2, 0644), 0);
    r = cli_run("simulate", SIMULATOR, "-o", f1, "-q", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "summary.csv is a FIFO"));
    cli_free(&r);
}

/* ------------------------------------------------------------ calibration */

/* Writes a synthetic trial of `truth` as CSV with round-trip digits. */
static void write_trial_csv(const char *path, const ko_problem *p,
                            const ko_model *truth, const ko_synth_opts *so)
{
    ko_trial_raw raw;
    char err[512];
    assert_int_equal(ko_trial_synthesize(truth, p->x0, p->fq, p->weights,
                                         &p->solver, 100.0, so, &raw, err,
                                         sizeof err),
                     KO_OK);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "# synthetic (test_simulate.c)\ntime (s),theta_vec (deg),"
               "alpha_vec (deg),Fq_vec (N),PF_vec (N),PTMA_vec (cm)\n");
    for (size_t i = 0; i < raw.n; i++) {
        fprintf(f, "%.17g", raw.time[i]);
        for (int c = 0; c < KO_NCH; c++)
            fprintf(f, ",%.17g", raw.ch[c][i]);
        fputc('\n', f);
    }
    assert_int_equal(fclose(f), 0);
    ko_trial_raw_free(&raw);
}

/* Calibration recovers the true rig from two noise-free trials of a rig
 * moved by (+0.12, -0.08, +0.10) cm: `kneeopt optimize` on
 * hinged_calibration.yaml's design (SLSQP on forward differences) lands
 * within 0.01 cm of it in every variable, and the RMSE there is small.
 * The tolerance: the RMSE has a shallow valley along hinge.y and
 * ligament.length together (docs/simulate.md), where the optimizer's
 * tolerances stop it short; on this data it stops 1.2e-3 cm from the
 * truth (hinge.y and ligament.length both low by that). */
static void calibration_recovers_the_perturbation(void **state)
{
    (void)state;
    ko_problem *p = NULL;
    char err[1024];
    assert_int_equal(ko_problem_load(SIMULATOR, NULL, 0, &p, err, sizeof err),
                     KO_OK);
    const double d[3] = {0.12, -0.08, 0.10};
    ko_model *truth = rig(p, d[0], d[1], d[2]);
    char t1[512], t2[512], pf[512], out[512], text[4096];
    snprintf(t1, sizeof t1, "%s/cal1.csv", tmpdir);
    snprintf(t2, sizeof t2, "%s/cal2.csv", tmpdir);
    ko_synth_opts so = squat();
    write_trial_csv(t1, p, truth, &so);
    so.duration = 5.0;
    so.fq1 = 600.0;
    so.theta1 = 99.0;
    write_trial_csv(t2, p, truth, &so);
    snprintf(pf, sizeof pf, "%s/cal.yaml", tmpdir);
    snprintf(text, sizeof text,
             "base: %s\nsimulate:\n  trials: [%s, %s]\n"
             "  variables: {time: time}\n",
             CALIBRATION, t1, t2);
    write_file(pf, text);
    snprintf(out, sizeof out, "%s/calrun", tmpdir);
    cli_result r = cli_run("optimize", pf, "-o", out, "-q", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    char path[600];
    snprintf(path, sizeof path, "%s/pareto.csv", out);
    char *csv = slurp_file(path);
    assert_non_null(csv);
    const char *row = strchr(csv, '\n') + 1;
    double v[4];
    assert_int_equal(sscanf(strchr(row, ',') + 1, "%lf,%lf,%lf,%lf", &v[0],
                            &v[1], &v[2], &v[3]),
                     4);
    const char *keys[3] = {"hinge.x", "hinge.y", "ligament.length"};
    for (int i = 0; i < 3; i++) {
        double nominal;
        ko_problem_get_scalar(p, p->params, p->fq, keys[i], &nominal);
        fprintf(stderr, "calibration: %s %.6f, true %.6f\n", keys[i], v[i],
                nominal + d[i]);
        assert_true(fabs(v[i] - (nominal + d[i])) < 0.01);
    }
    /* rmse_total (a sum of RMSEs scaled by 10 N, 1 deg, 0.1 cm) */
    assert_true(v[3] < 0.05);
    free(csv);
    /* exact gradients do not cover the trials: refused, not wrong */
    snprintf(pf, sizeof pf, "%s/exact.yaml", tmpdir);
    snprintf(text, sizeof text,
             "base: %s\nflexion: {start: 20, stop: 90, step: 5}\n"
             "design:\n  variables:\n"
             "    - {key: hinge.x, lower: 3.5, upper: 4.0}\n"
             "  objectives:\n"
             "    - {quantity: rmse_Fr, aggregate: mean, sense: minimize}\n",
             SIMULATOR);
    write_file(pf, text);
    snprintf(out, sizeof out, "%s/exactrun", tmpdir);
    r = cli_run("optimize", pf, "-o", out, "-q", "--algorithm", "nlopt:slsqp",
                "--budget", "10", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "has no exact gradient"));
    cli_free(&r);
    ko_model_destroy(truth);
    ko_problem_destroy(p);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(butter_matches_scipy),
        cmocka_unit_test(filtfilt_matches_scipy),
        cmocka_unit_test(filter_cutoff_and_zero_phase),
        cmocka_unit_test(trial_filter_high_order_low_cutoff),
        cmocka_unit_test(units_parse_and_convert),
        cmocka_unit_test(frame_selection_and_calibration),
        cmocka_unit_test(csv_units_are_converted),
        cmocka_unit_test(noise_free_unperturbed_trial_has_zero_rmse),
        cmocka_unit_test(known_noise_gives_its_rmse),
        cmocka_unit_test(mat_and_csv_copies_agree),
        cmocka_unit_test(bad_trial_files_exit_2_naming_them),
        cmocka_unit_test(simulate_runs_and_is_thread_independent),
        cmocka_unit_test(calibration_recovers_the_perturbation),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
