/*
 * make_trials.c - writes the five SYNTHETIC knee-simulator trials of
 * problems/data/simulator/ (trial1..5, each as .mat and .csv).
 *
 *   build/kneeopt_make_trials [PROBLEM [OUTDIR]]
 *     PROBLEM  the nominal model (default problems/hinged_simulator.yaml)
 *     OUTDIR   where to write (default problems/data/simulator)
 *
 * The thesis's measured trials are not public; these are made from the
 * model itself (docs/simulate.md, "Example data"):
 *   - the "true" rig is the nominal geometry moved by TRUE_* below
 *     (hinge 1.2 mm more posterior and 0.8 mm lower, ligament 1.0 mm
 *     longer), so the nominal model does not fit it exactly and
 *     `kneeopt optimize problems/hinged_calibration.yaml` can find it;
 *   - each trial is a smooth squat from about 20 to about 97 deg of
 *     flexion at 100 Hz, with a quadriceps force rising from about
 *     170 N to 560 N and a 0.7 Hz wobble;
 *   - the true rig is solved at every sample; white Gaussian sensor noise
 *     (SD below) and a linear drift of the force and angle sensors are
 *     added; Fq is divided by the calibration factor 0.865779, which the
 *     processing multiplies back.
 * Values are written with 9 significant digits, and the .mat holds
 * exactly the doubles the CSV's text reads back as, so both copies of a
 * trial give identical results.
 */
#include "kneeopt/model.h"
#include "kneeopt/problem.h"
#include "kneeopt/simulate.h"
#include "kneeopt/status.h"

#include <matio.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The true rig's offsets from the nominal geometry (cm). */
#define TRUE_HINGE_X 0.12
#define TRUE_HINGE_Y (-0.08)
#define TRUE_LIGAMENT 0.10

#define NTRIALS 5

static const char *const vars[KO_NCH] = {"theta_vec", "alpha_vec", "Fq_vec",
                                         "PF_vec", "PTMA_vec"};
static const char *const units[KO_NCH] = {"deg", "deg", "N", "N", "mm"};
/* kneeopt unit -> file unit */
static const double to_file[KO_NCH] = {1.0, 1.0, 1.0, 1.0, 10.0};

static int write_var(mat_t *mat, const char *name, double *v, size_t n)
{
    size_t dims[2] = {n, 1};
    matvar_t *mv =
        Mat_VarCreate(name, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, v, 0);
    if (!mv)
        return -1;
    int rc = Mat_VarWrite(mat, mv, MAT_COMPRESSION_NONE);
    Mat_VarFree(mv);
    return rc;
}

static int write_text(mat_t *mat, const char *name, const char *s)
{
    size_t dims[2] = {1, strlen(s)};
    matvar_t *mv = Mat_VarCreate(name, MAT_C_CHAR, MAT_T_UTF8, 2, dims,
                                 (void *)s, 0);
    if (!mv)
        return -1;
    int rc = Mat_VarWrite(mat, mv, MAT_COMPRESSION_NONE);
    Mat_VarFree(mv);
    return rc;
}

int main(int argc, char **argv)
{
    const char *problem = argc > 1 ? argv[1] : "problems/hinged_simulator.yaml";
    const char *outdir = argc > 2 ? argv[2] : "problems/data/simulator";
    char err[1024];
    ko_problem *p = NULL;
    if (ko_problem_load(problem, NULL, 0, &p, err, sizeof err) != KO_OK) {
        fprintf(stderr, "make_trials: %s\n", err);
        return 2;
    }
    /* the true rig */
    void *params = malloc(p->cls->params_size);
    memcpy(params, p->params, p->cls->params_size);
    double fq = p->fq, v;
    ko_problem_get_scalar(p, params, fq, "hinge.x", &v);
    ko_problem_set_scalar(p, params, &fq, "hinge.x", v + TRUE_HINGE_X);
    ko_problem_get_scalar(p, params, fq, "hinge.y", &v);
    ko_problem_set_scalar(p, params, &fq, "hinge.y", v + TRUE_HINGE_Y);
    ko_problem_get_scalar(p, params, fq, "ligament.length", &v);
    ko_problem_set_scalar(p, params, &fq, "ligament.length", v + TRUE_LIGAMENT);
    ko_model *truth = NULL;
    if (ko_model_create(p->cls, params, &truth, err, sizeof err) != KO_OK) {
        fprintf(stderr, "make_trials: the true rig: %s\n", err);
        return 1;
    }
    /* per trial: duration (s), start and end flexion (deg), start and end
     * force (N), wobble (N) */
    static const double spec[NTRIALS][6] = {
        {6.0, 20.0, 96.0, 170.0, 540.0, 15.0},
        {6.5, 19.0, 97.0, 160.0, 580.0, 12.0},
        {5.5, 21.0, 95.0, 180.0, 520.0, 18.0},
        {7.0, 20.0, 98.0, 175.0, 560.0, 10.0},
        {6.2, 22.0, 96.5, 165.0, 550.0, 20.0},
    };
    for (int k = 0; k < NTRIALS; k++) {
        ko_synth_opts o = {0};
        o.duration = spec[k][0];
        o.theta0 = spec[k][1];
        o.theta1 = spec[k][2];
        o.fq0 = spec[k][3];
        o.fq1 = spec[k][4];
        o.fq_wobble = spec[k][5];
        /* sensor noise (SD): encoder 0.2 deg, patellar angle 0.5 deg,
         * load cells 4 N (Fq) and 6 N (PF), moment arm 0.2 mm */
        o.noise[KO_CH_THETA] = 0.2;
        o.noise[KO_CH_ALPHA] = 0.5;
        o.noise[KO_CH_FQ] = 4.0;
        o.noise[KO_CH_FR] = 6.0;
        o.noise[KO_CH_MAPL] = 0.02;
        /* drift over the trial: PF load cell +5 N, patellar angle +0.3 deg */
        o.drift[KO_CH_FR] = 5.0;
        o.drift[KO_CH_ALPHA] = 0.3;
        o.calibration = 0.865779;
        o.seed = 20261218ull + (unsigned long long)k;
        ko_trial_raw raw;
        ko_solver_opts so = p->solver;
        int st = ko_trial_synthesize(truth, p->x0, p->fq, p->weights, &so,
                                     100.0, &o, &raw, err, sizeof err);
        if (st != KO_OK) {
            fprintf(stderr, "make_trials: trial %d: %s (%s)\n", k + 1, err,
                    ko_status_str(st));
            return 1;
        }
        char path[1024], desc[768];
        snprintf(desc, sizeof desc,
                 "SYNTHETIC trial %d, not a measurement: made by "
                 "tools/make_trials.c from the hinged model of "
                 "problems/hinged_simulator.yaml with the true rig's hinge.x "
                 "%+g cm, hinge.y %+g cm, ligament.length %+g cm; 100 Hz; "
                 "noise SD theta 0.2 deg, alpha 0.5 deg, Fq 4 N, PF 6 N, "
                 "PTMA 0.2 mm; drift PF +5 N, alpha +0.3 deg; Fq divided by "
                 "0.865779; seed %llu",
                 k + 1, TRUE_HINGE_X, TRUE_HINGE_Y, TRUE_LIGAMENT, o.seed);
        snprintf(path, sizeof path, "%s/trial%d.csv", outdir, k + 1);
        FILE *f = fopen(path, "w");
        if (!f) {
            perror(path);
            return 1;
        }
        fprintf(f, "# %s\n", desc);
        fprintf(f, "time (s)");
        for (int c = 0; c < KO_NCH; c++)
            fprintf(f, ",%s (%s)", vars[c], units[c]);
        fputc('\n', f);
        double *col[KO_NCH + 1];
        for (int c = 0; c <= KO_NCH; c++)
            col[c] = malloc(raw.n * sizeof *col[c]);
        for (size_t i = 0; i < raw.n; i++) {
            char buf[64];
            snprintf(buf, sizeof buf, "%.9g", raw.time[i]);
            col[KO_NCH][i] = strtod(buf, NULL);
            fputs(buf, f);
            for (int c = 0; c < KO_NCH; c++) {
                snprintf(buf, sizeof buf, "%.9g", raw.ch[c][i] * to_file[c]);
                col[c][i] = strtod(buf, NULL); /* what the CSV reads back */
                fprintf(f, ",%s", buf);
            }
            fputc('\n', f);
        }
        if (fclose(f) != 0) {
            perror(path);
            return 1;
        }
        snprintf(path, sizeof path, "%s/trial%d.mat", outdir, k + 1);
        remove(path);
        /* a fixed header (libmatio's default holds the time of day), so
         * that the files come out the same at every run */
        mat_t *mat = Mat_CreateVer(
            path, "MATLAB 5.0 MAT-file, SYNTHETIC knee-simulator trial, "
                  "kneeopt tools/make_trials.c",
            MAT_FT_MAT5);
        if (!mat) {
            fprintf(stderr, "make_trials: cannot create %s\n", path);
            return 1;
        }
        int rc = write_text(mat, "description", desc);
        rc |= write_var(mat, "time", col[KO_NCH], raw.n);
        for (int c = 0; c < KO_NCH; c++)
            rc |= write_var(mat, vars[c], col[c], raw.n);
        Mat_Close(mat);
        if (rc) {
            fprintf(stderr, "make_trials: writing %s failed\n", path);
            return 1;
        }
        printf("trial%d: %zu samples, %.1f s\n", k + 1, raw.n, o.duration);
        for (int c = 0; c <= KO_NCH; c++)
            free(col[c]);
        ko_trial_raw_free(&raw);
    }
    ko_model_destroy(truth);
    free(params);
    ko_problem_destroy(p);
    return 0;
}
