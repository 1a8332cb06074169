/*
 * kneeopt/simulate.h - the thesis's third model (sec. 3.3, 4.3): a model
 * driven by trials measured on a knee simulator.
 *
 * A trial is a set of time series sampled at a fixed rate: knee flexion
 * theta, the patellar angle alpha, the quadriceps force Fq, the
 * patellofemoral contact force Fr and the patellar-ligament moment arm
 * ma_pl.  Processing follows the thesis's driver: every channel is
 * low-pass filtered without phase lag, the frames up to the first one past
 * the stop angle are kept, every stride-th of them, and Fq is multiplied
 * by a calibration factor.  Each kept frame is then solved with its
 * measured Fq, warm-started from the frame before (ko_sweep_run), and the
 * predicted Fr, alpha and ma_pl are compared with the measured ones by
 * their root-mean-square error.
 *
 * The filter is a digital Butterworth low-pass (bilinear transform with a
 * pre-warped cut-off, as scipy.signal.butter designs it) run forward and
 * backward with odd-reflection padding at both ends and steady-state
 * initial conditions (as scipy.signal.filtfilt with padtype "odd").
 *
 * Units inside kneeopt: deg, N, cm, s.  Trial files may use others
 * (ko_unit_parse).
 */
#ifndef KNEEOPT_SIMULATE_H
#define KNEEOPT_SIMULATE_H

#include <stddef.h>

#include "kneeopt/model.h"
#include "kneeopt/solver.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The channels of a trial, in this order. */
enum {
    KO_CH_THETA, /* knee flexion (deg) */
    KO_CH_ALPHA, /* patellar angle (deg) */
    KO_CH_FQ,    /* quadriceps force (N) */
    KO_CH_FR,    /* patellofemoral contact force (N) */
    KO_CH_MAPL,  /* patellar-ligament moment arm (cm) */
    KO_NCH
};

/* The compared quantities: Fr, alpha, ma_pl (channels 3, 1, 4). */
#define KO_SIM_NQ 3

#define KO_SIM_MAX_TRIALS 64
#define KO_SIM_MAX_ORDER 10
#define KO_SIM_NAME_MAX 64
/* Largest trial file read (bytes): a 100 Hz trial of an hour in CSV is
 * about 30 MB. */
#define KO_MAX_TRIAL_FILE_BYTES (64u << 20)

/* The kneeopt name of channel c ("theta", "alpha", "Fq", "Fr", "ma_pl"),
 * its kneeopt unit ("deg", "deg", "N", "N", "cm") and its dimension
 * ("angle", "angle", "force", "force", "length"). */
const char *ko_channel_name(int c);
const char *ko_channel_unit(int c);
const char *ko_channel_dimension(int c);

/* The channel of compared quantity q (0 Fr, 1 alpha, 2 ma_pl). */
int ko_sim_quantity_channel(int q);

/*
 * Parses a unit and gives the factor to kneeopt's unit of its dimension:
 * angle (deg, degree(s), rad, radian(s)), force (N, kN, mN, lbf), length
 * (mm, cm, m, in), time (s, ms).  dimension is "angle", "force", "length"
 * or "time".  Case matters ("mN" is not "MN").  Returns 1 with *factor
 * (value in kneeopt's unit = factor * value in this unit), or 0 when the
 * unit is unknown or of another dimension.
 */
int ko_unit_parse(const char *unit, const char *dimension, double *factor);

/*
 * Designs a digital Butterworth low-pass filter of the given order
 * (1..KO_SIM_MAX_ORDER) with cut-off wn, a fraction of the Nyquist
 * frequency in (0, 1): the analog prototype's poles pre-warped to
 * 2 tan(pi wn / 2) and mapped by the bilinear transform (as
 * scipy.signal.butter(order, wn)).  b and a receive order+1 coefficients
 * each, a[0] = 1; the gain at zero frequency is 1 and |H| = 1/sqrt(2)
 * (-3 dB) at wn.  Returns KO_OK or KO_ERR_ARG.
 */
int ko_butter_lowpass(int order, double wn, double *b, double *a);

/*
 * Zero-phase filtering: the filter (b, a; order+1 coefficients each, a[0]
 * = 1) run forward, then backward over the result, so the phase shifts
 * cancel and the gain is |H|^2 (-6 dB at a Butterworth's cut-off).  The
 * signal is first extended at each end by padlen samples reflected about
 * its end value (2 x[0] - x[padlen..1], as scipy.signal.filtfilt with
 * padtype "odd"), and each pass starts in the filter's steady state for
 * its first input (scipy.signal.lfilter_zi).  padlen < 0 means
 * 3 (order + 1), scipy's default.  x and y (n values each) may be the
 * same array.  Returns KO_OK, KO_ERR_ARG (padlen >= n, n < 2),
 * KO_ERR_NOMEM or KO_ERR_SINGULAR (no steady state: a filter with a pole
 * at 1).
 */
int ko_filtfilt(const double *b, const double *a, int order, const double *x,
                size_t n, int padlen, double *y);

/*
 * ko_filtfilt of the Butterworth low-pass ko_butter_lowpass(order, wn)
 * (same padding, same steady-state start), run as a cascade of second-
 * order sections (scipy.signal.sosfiltfilt) rather than on (b, a), whose
 * polynomial loses accuracy at high orders and low wn (at order 8 and wn
 * 0.01 filtfilt on (b, a) is off by 6e-3 of the signal).  The trial
 * processing uses this.  Returns KO_OK, KO_ERR_ARG (order, wn, padlen >=
 * n, n < 2) or KO_ERR_NOMEM.
 */
int ko_butter_filtfilt(int order, double wn, const double *x, size_t n,
                       int padlen, double *y);

/* How trials are processed (the `simulate:` section of a problem file). */
typedef struct ko_sim_opts {
    double fs;          /* sampling rate (Hz) */
    double cutoff;      /* low-pass cut-off (Hz); 0: no filter */
    int order;          /* Butterworth order */
    int padlen;         /* padding samples at each end; < 0: 3 (order+1) */
    double calibration; /* factor applied to the measured Fq */
    double stop_angle;  /* keep the frames up to the first with
                           theta > stop_angle (deg) */
    int stride;         /* keep every stride-th of them, from the first */
    /* Variable names in .mat files and column names in CSV files of each
     * channel, and of the time (index KO_NCH; "" = none in .mat files) */
    char var[KO_NCH + 1][KO_SIM_NAME_MAX];
    /* Units of each channel (and time) in .mat files, which carry none;
     * CSV files name theirs in the header */
    char unit[KO_NCH + 1][16];
} ko_sim_opts;

/* The thesis's processing: 100 Hz, 4th-order Butterworth at 5 Hz (see
 * docs/simulate.md for how it differs from the thesis's `lowpass`), Fq
 * times 0.865779, stop at 90 deg, every 5th frame, the variables
 * theta_vec, alpha_vec, Fq_vec, PF_vec, PTMA_vec in deg, deg, N, N, mm. */
void ko_sim_opts_default(ko_sim_opts *o);

/* A trial's samples as read, in kneeopt units (deg, N, cm), before any
 * processing. */
typedef struct ko_trial_raw {
    size_t n;              /* samples */
    double *ch[KO_NCH];    /* n values each */
    double *time;          /* n times (s), or NULL if the file had none */
} ko_trial_raw;

/* Frees the arrays of a raw trial (not the struct); NULL is a no-op. */
void ko_trial_raw_free(ko_trial_raw *r);

/* A processed trial: the kept frames. */
typedef struct ko_trial {
    char name[KO_SIM_NAME_MAX]; /* the file's base name without extension */
    char path[KO_PATH_MAX];     /* the file read */
    size_t nraw;                /* samples in the file */
    size_t end;                 /* index of the first sample past the stop
                                   angle, or nraw - 1 if none is */
    size_t n;                   /* kept frames */
    size_t *sample;             /* n: the sample index of each frame */
    double *ch[KO_NCH];         /* n values each: filtered, calibrated */
} ko_trial;

/*
 * Filters, cuts and calibrates a raw trial into t (whose name and path the
 * caller fills).  Returns KO_OK, KO_ERR_NOMEM, or KO_ERR_INPUT with a
 * message in err (too few samples for the filter's padding, no frame
 * kept).
 */
int ko_trial_process(const ko_sim_opts *o, const ko_trial_raw *raw,
                     ko_trial *t, char *err, size_t errlen);

/* Frees the arrays of a trial (not the struct); NULL is a no-op. */
void ko_trial_free(ko_trial *t);

/* What `simulate:` defines: the processing and the trials, processed. */
typedef struct ko_sim_def {
    ko_sim_opts opts;
    size_t ntrials;
    ko_trial trials[KO_SIM_MAX_TRIALS];
} ko_sim_def;

/* Frees a simulate definition and its trials; NULL is a no-op. */
void ko_sim_def_destroy(ko_sim_def *s);

/* One trial's comparison. */
typedef struct ko_sim_trial_result {
    size_t nframes;       /* frames solved */
    size_t nfailed;       /* frames that did not converge (left out) */
    double rmse[KO_SIM_NQ]; /* Fr (N), alpha (deg), ma_pl (cm) over the
                               converged frames; NaN if none converged */
} ko_sim_trial_result;

/*
 * Solves every kept frame of trial t with its measured Fq: one sweep over
 * the trial's flexion angles (in their order), each frame warm-started
 * from the one before, not stopping at a failed frame.
 *   m:      a model with the unknowns Fr and alpha and the output ma_pl
 *           (hinged), else KO_ERR_ARG.
 *   x0, w:  the initial guess (forces at the problem's quadriceps force
 *           fq0, rescaled to the first frame's Fq here) and weights.
 *   frames: t->n caller-owned slots.
 * Returns KO_OK (frames may have failed: res->nfailed), KO_ERR_ARG, or a
 * fatal model status.  Deterministic: no state is shared.
 */
int ko_sim_trial_run(const ko_model *m, const ko_trial *t, const double *x0,
                     double fq0, const double *w, const ko_solver_opts *opts,
                     ko_frame *frames, ko_sim_trial_result *res);

/* The predicted value of compared quantity q (0 Fr, 1 alpha, 2 ma_pl) in
 * frame f of model class cls; NaN if the frame did not converge. */
double ko_sim_predicted(const ko_model_class *cls, const ko_frame *f, int q);

/* Mean and sample standard deviation (n - 1; 0 for one value) of the
 * finite values among n; *count receives how many there were.  NaN for
 * none. */
void ko_sim_mean_sd(const double *v, size_t n, double *mean, double *sd,
                    size_t *count);


/* Synthetic trials (the example data and the tests): a "true" rig, a
 * model whose geometry may differ from the nominal one, driven through a
 * flexion-time profile, with sensor noise and drift added to what it
 * "measures". */
typedef struct ko_synth_opts {
    double duration;       /* s */
    double theta0, theta1; /* flexion at start and end (deg); the profile
                              is theta0 + (theta1 - theta0) (1 - cos(pi
                              t / duration)) / 2, a smooth squat */
    double fq0, fq1;       /* true quadriceps force (N) at start and end,
                              along the same profile */
    double fq_wobble;      /* N: amplitude of a 0.7 Hz oscillation of Fq
                              (the actuator's control loop) */
    double noise[KO_NCH];  /* sensor noise: SD of white Gaussian noise
                              (deg, N, cm) added to each channel */
    double drift[KO_NCH];  /* sensor drift: a linear offset reaching this
                              value at the trial's end (deg, N, cm) */
    double calibration;    /* the file's Fq = measured Fq / calibration,
                              so that processing recovers it */
    unsigned long long seed; /* of the noise (splitmix64 + Box-Muller) */
} ko_synth_opts;

/*
 * Makes a synthetic trial: samples at fs (Hz) over o->duration, the true
 * rig `truth` solved at every sample (one sweep from x0, forces at fq_x0
 * N, weights w, options so), then noise and drift added.  raw receives the
 * channels and the time (malloc'd; ko_trial_raw_free).  Returns KO_OK,
 * KO_ERR_NOMEM, KO_ERR_ARG, or KO_ERR_NOCONV with err naming the first
 * sample the true rig could not be solved at.
 */
int ko_trial_synthesize(const ko_model *truth, const double *x0, double fq_x0,
                        const double *w, const ko_solver_opts *so, double fs,
                        const ko_synth_opts *o, ko_trial_raw *raw, char *err,
                        size_t errlen);

#ifdef __cplusplus
}
#endif
#endif /* KNEEOPT_SIMULATE_H */
