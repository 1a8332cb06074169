/* cmd_simulate.c - `kneeopt simulate`: the problem's model driven by the
 * knee-simulator trials of its `simulate:` section (thesis sec. 3.3 and
 * 4.3), predicted against measured Fr, alpha and ma_pl, RMSE per trial
 * and over trials in the layout of the thesis's Table 5. */
#include "cli/cli.h"
#include "io/atomic.h"
#include "io/csv.h"
#include "io/json.h"
#include "io/outdir.h"
#include "plot/svgplot.h"
#include "kneeopt/problem.h"
#include "kneeopt/simulate.h"
#include "kneeopt/solver.h"
#include "kneeopt/status.h"

#include <dirent.h>
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static const char *const q_names[KO_SIM_NQ] = {"Fr", "alpha", "ma_pl"};
static const char *const q_units[KO_SIM_NQ] = {"N", "deg", "cm"};
static const char *const q_titles[KO_SIM_NQ] = {
    "PF contact force Fr", "Patellar angle alpha", "Ligament moment arm ma_pl"};

/* The directory must be empty or hold an earlier simulation's files
 * (its summary.csv starts KO_SIM_SUMMARY_HEAD). */
static int claim_dir(const char *dir, char *err, size_t errlen)
{
    ko_outdir_remove_orphans(dir, NULL);
    DIR *d = opendir(dir);
    if (!d) {
        snprintf(err, errlen, "cannot read directory %s", dir);
        return KO_ERR_IO;
    }
    char other[256] = "", path[4096];
    int own = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..") ||
            !strcmp(e->d_name, KO_OUTDIR_LOCK_NAME))
            continue;
        /* the simulation writes its files in place: a FIFO would block
         * it, a link send the writes elsewhere */
        struct stat sb;
        snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
        if (lstat(path, &sb) == 0 && !S_ISREG(sb.st_mode)) {
            closedir(d);
            snprintf(err, errlen,
                     "%.700s is %s; `kneeopt simulate` writes only regular files "
                     "there and follows no links: move it away or choose "
                     "another directory",
                     path,
                     ko_file_kind(sb.st_mode));
            return KO_ERR_INPUT;
        }
        if (!strcmp(e->d_name, "summary.csv")) {
            own = ko_file_starts_with(path, KO_SIM_SUMMARY_HEAD);
        } else if (!other[0]) {
            snprintf(other, sizeof other, "%s", e->d_name);
        }
    }
    closedir(d);
    if (!own && other[0]) {
        snprintf(err, errlen,
                 "%s is not empty (it holds %s) and holds no simulation: "
                 "`kneeopt simulate` writes into an empty directory or one "
                 "of an earlier simulation; choose another directory",
                 dir, other);
        return KO_ERR_INPUT;
    }
    return KO_OK;
}

static int write_trial_csv(const char *path, const ko_problem *p,
                           const ko_trial *t, const ko_frame *fr, char *err,
                           size_t errlen)
{
    ko_afile *af = NULL;
    int st = ko_afile_open(path, &af, err, errlen);
    if (st != KO_OK)
        return st;
    ko_csv c;
    ko_csv_init(&c, ko_afile_stream(af), 12);
    static const char *const head[] = {
        "frame",          "sample",           "time_s",
        "theta_deg",      "Fq_N",             "Fr_measured_N",
        "Fr_predicted_N", "Fr_error_N",       "alpha_measured_deg",
        "alpha_predicted_deg", "alpha_error_deg", "ma_pl_measured_cm",
        "ma_pl_predicted_cm",  "ma_pl_error_cm",  "Fpl_N",
        "converged",      "reason",           "iterations",
        "residual"};
    ko_csv_row_strs(&c, head, sizeof head / sizeof head[0]);
    int fpl = -1;
    for (int i = 0; i < p->cls->nx; i++)
        if (!strcmp(p->cls->x_names[i], "Fpl"))
            fpl = i;
    for (size_t k = 0; k < t->n; k++) {
        const ko_frame *f = &fr[k];
        ko_csv_row_begin(&c);
        ko_csv_field_int(&c, (long long)k);
        ko_csv_field_int(&c, (long long)t->sample[k]);
        ko_csv_field_num(&c, (double)t->sample[k] / p->sim->opts.fs, 0);
        ko_csv_field_num(&c, t->ch[KO_CH_THETA][k], 0);
        ko_csv_field_num(&c, t->ch[KO_CH_FQ][k], 0);
        for (int q = 0; q < KO_SIM_NQ; q++) {
            double m = t->ch[ko_sim_quantity_channel(q)][k];
            double pv = ko_sim_predicted(p->cls, f, q);
            ko_csv_field_num(&c, m, 0);
            ko_csv_field_num(&c, pv, 0);
            ko_csv_field_num(&c, pv - m, 0);
        }
        ko_csv_field_num(&c, fpl >= 0 && f->converged ? f->x[fpl] : (double)NAN,
                         0);
        ko_csv_field_int(&c, f->converged);
        ko_csv_field_str(&c, ko_reason_token(f->reason));
        ko_csv_field_int(&c, f->iterations);
        ko_csv_field_num(&c, f->residual, 3);
        ko_csv_row_end(&c);
    }
    return ko_afile_commit(af, err, errlen);
}

static int write_trial_svg(const char *path, const ko_problem *p,
                           const ko_trial *t, const ko_frame *fr, char *err,
                           size_t errlen)
{
    double *pred = malloc(KO_SIM_NQ * (t->n ? t->n : 1) * sizeof *pred);
    if (!pred)
        return KO_ERR_NOMEM;
    ko_plot_series s[KO_SIM_NQ][2];
    ko_plot_panel pan[KO_SIM_NQ];
    char yl[KO_SIM_NQ][64], title[128];
    for (int q = 0; q < KO_SIM_NQ; q++) {
        double *pq = pred + (size_t)q * t->n;
        for (size_t k = 0; k < t->n; k++)
            pq[k] = ko_sim_predicted(p->cls, &fr[k], q);
        s[q][0] = (ko_plot_series){.label = "model (predicted)",
                                   .x = t->ch[KO_CH_THETA],
                                   .y = pq,
                                   .n = t->n,
                                   .style = KO_PLOT_LINE,
                                   .highlight = 1};
        s[q][1] = (ko_plot_series){.label = "experiment (measured)",
                                   .x = t->ch[KO_CH_THETA],
                                   .y = t->ch[ko_sim_quantity_channel(q)],
                                   .n = t->n,
                                   .style = KO_PLOT_MARKERS};
        snprintf(yl[q], sizeof yl[q], "%s (%s)", q_names[q], q_units[q]);
        pan[q] = (ko_plot_panel){.title = q_titles[q],
                                 .xlabel = "knee flexion theta (deg)",
                                 .ylabel = yl[q],
                                 .series = s[q],
                                 .nseries = 2};
    }
    snprintf(title, sizeof title, "%s: trial %s, model vs experiment",
             p->name, t->name);
    int st = ko_svg_plot(path, title, pan, KO_SIM_NQ, KO_SIM_NQ, err, errlen);
    free(pred);
    return st;
}

int ko_cmd_simulate(int argc, char *const *argv, FILE *out, FILE *err)
{
    ko_args a = {.argc = argc, .argv = argv, .i = 1};
    ko_cli_common c = {.cmd = "simulate"};
    int threads = 0, plot = 1;
    const char *o;

    while ((o = ko_args_next(&a, KO_CLI_COMMON_VALUES "|j|threads"))) {
        int h = ko_cli_common_opt(&a, o, &c, out, err);
        if (h < 0)
            return c.exit;
        if (h > 0)
            continue;
        if (!strcmp(o, "j") || !strcmp(o, "threads")) {
            int trc =
                ko_cli_threads_value(err, "simulate", a.opt, a.value, &threads);
            if (trc != KO_EXIT_OK)
                return trc;
        } else if (!strcmp(o, "no-plot") && !a.value) {
            plot = 0;
        } else {
            return ko_cli_usage_error(err, "simulate", "unknown option '%s'",
                                      a.arg);
        }
    }
    int rc = ko_cli_common_check(&c, 1, "output directory", err);
    if (rc != KO_EXIT_OK)
        return rc;
    ko_cli_note_threads(err, threads, c.quiet);
    const char *dir = c.output;

    char msg[1024] = "";
    ko_problem *p = NULL;
    ko_model *m = NULL;
    ko_outdir_lock *lock = NULL;
    ko_frame **frames = NULL;
    ko_sim_trial_result *res = NULL;
    int st;

    if ((rc = ko_cli_load(err, c.problem, c.sets, c.nsets, 0, &p)) !=
        KO_EXIT_OK)
        return rc;
    rc = KO_EXIT_FAILURE;
    if (!p->sim) {
        fprintf(err,
                "kneeopt: error: %s: no `simulate:` section; see `kneeopt "
                "help problem` (Simulator keys)\n",
                c.problem);
        rc = KO_EXIT_USAGE;
        goto done;
    }
    if ((st = ko_problem_model(p, &m, msg, sizeof msg)) != KO_OK) {
        fprintf(err, "kneeopt: error: %s: %s\n", c.problem, msg);
        rc = KO_EXIT_USAGE;
        goto done;
    }
    if ((st = ko_mkdir_p(dir, msg, sizeof msg)) != KO_OK) {
        fprintf(err, "kneeopt: error: %s\n", msg);
        goto done;
    }
    if ((st = ko_outdir_lock_take(dir, &lock, msg, sizeof msg)) == KO_OK)
        st = claim_dir(dir, msg, sizeof msg);
    if (st != KO_OK) {
        fprintf(err, "kneeopt: error: %s\n", msg);
        rc = st == KO_ERR_INPUT ? KO_EXIT_USAGE : KO_EXIT_FAILURE;
        goto done;
    }
    const ko_sim_def *sd = p->sim;
    const int nt = (int)sd->ntrials;
    frames = calloc(sd->ntrials, sizeof *frames);
    res = calloc(sd->ntrials, sizeof *res);
    int *tst = calloc(sd->ntrials, sizeof *tst);
    if (!frames || !res || !tst) {
        free(tst);
        fprintf(err, "kneeopt: error: out of memory\n");
        goto done;
    }
    for (int i = 0; i < nt; i++)
        if (!(frames[i] = malloc(sd->trials[i].n * sizeof *frames[i]))) {
            free(tst);
            fprintf(err, "kneeopt: error: out of memory\n");
            goto done;
        }
    /* trials in parallel: each writes its own slots, so the results do
     * not depend on the thread count */
    int nth = threads > 0 ? threads : omp_get_max_threads();
#pragma omp parallel for schedule(dynamic, 1) num_threads(nth)
    for (int i = 0; i < nt; i++)
        tst[i] = ko_sim_trial_run(m, &sd->trials[i], p->x0, p->fq, p->weights,
                                  &p->solver, frames[i], &res[i]);
    for (int i = 0; i < nt; i++)
        if (tst[i] != KO_OK) {
            fprintf(err, "kneeopt: error: trial %s: %s\n", sd->trials[i].name,
                    ko_status_str(tst[i]));
            free(tst);
            goto done;
        }
    free(tst);

    /* per-trial files */
    for (int i = 0; i < nt; i++) {
        const ko_trial *t = &sd->trials[i];
        char path[4096];
        snprintf(path, sizeof path, "%s/%s.csv", dir, t->name);
        if ((st = write_trial_csv(path, p, t, frames[i], msg, sizeof msg)) !=
            KO_OK) {
            fprintf(err, "kneeopt: error: %s\n", msg);
            goto done;
        }
        snprintf(path, sizeof path, "%s/%s.svg", dir, t->name);
        if (plot && (st = write_trial_svg(path, p, t, frames[i], msg,
                                          sizeof msg)) != KO_OK) {
            fprintf(err, "kneeopt: error: %s\n", msg);
            goto done;
        }
    }
    /* over the trials: mean and SD of each RMSE (thesis Table 5) */
    double mean[KO_SIM_NQ], sdv[KO_SIM_NQ];
    size_t cnt[KO_SIM_NQ], nframes = 0, nfailed = 0;
    double *col = malloc((size_t)nt * sizeof *col);
    if (!col) {
        fprintf(err, "kneeopt: error: out of memory\n");
        goto done;
    }
    for (int q = 0; q < KO_SIM_NQ; q++) {
        for (int i = 0; i < nt; i++)
            col[i] = res[i].rmse[q];
        ko_sim_mean_sd(col, (size_t)nt, &mean[q], &sdv[q], &cnt[q]);
    }
    free(col);
    for (int i = 0; i < nt; i++) {
        nframes += res[i].nframes;
        nfailed += res[i].nfailed;
    }
    char path[4096];
    ko_afile *af = NULL;
    snprintf(path, sizeof path, "%s/rmse.csv", dir);
    if ((st = ko_afile_open(path, &af, msg, sizeof msg)) == KO_OK) {
        ko_csv cv;
        ko_csv_init(&cv, ko_afile_stream(af), 0);
        static const char *const h[] = {"trial",      "file",
                                        "frames",     "failed",
                                        "rmse_Fr_N",  "rmse_alpha_deg",
                                        "rmse_ma_pl_cm"};
        ko_csv_row_strs(&cv, h, 7);
        for (int i = 0; i < nt; i++) {
            ko_csv_row_begin(&cv);
            ko_csv_field_str(&cv, sd->trials[i].name);
            ko_csv_field_str(&cv, sd->trials[i].path);
            ko_csv_field_int(&cv, (long long)res[i].nframes);
            ko_csv_field_int(&cv, (long long)res[i].nfailed);
            for (int q = 0; q < KO_SIM_NQ; q++)
                ko_csv_field_num(&cv, res[i].rmse[q], 0);
            ko_csv_row_end(&cv);
        }
        st = ko_afile_commit(af, msg, sizeof msg);
    }
    if (st == KO_OK) {
        snprintf(path, sizeof path, "%s/summary.csv", dir);
        if ((st = ko_afile_open(path, &af, msg, sizeof msg)) == KO_OK) {
            ko_csv cv;
            ko_csv_init(&cv, ko_afile_stream(af), 0);
            static const char *const h[] = {"quantity",  "unit",
                                            "rmse_mean", "rmse_sd",
                                            "trials",    "frames",
                                            "frames_failed"};
            ko_csv_row_strs(&cv, h, 7);
            for (int q = 0; q < KO_SIM_NQ; q++) {
                ko_csv_row_begin(&cv);
                ko_csv_field_str(&cv, q_names[q]);
                ko_csv_field_str(&cv, q_units[q]);
                ko_csv_field_num(&cv, mean[q], 0);
                ko_csv_field_num(&cv, sdv[q], 0);
                ko_csv_field_int(&cv, (long long)cnt[q]);
                ko_csv_field_int(&cv, (long long)nframes);
                ko_csv_field_int(&cv, (long long)nfailed);
                ko_csv_row_end(&cv);
            }
            st = ko_afile_commit(af, msg, sizeof msg);
        }
    }
    if (st == KO_OK) {
        snprintf(path, sizeof path, "%s/summary.json", dir);
        if ((st = ko_afile_open(path, &af, msg, sizeof msg)) == KO_OK) {
            FILE *f = ko_afile_stream(af);
            fputs("{\n  \"problem\": ", f);
            ko_json_str(f, p->path);
            fprintf(f, ",\n  \"frames\": %zu,\n  \"frames_failed\": %zu,\n"
                       "  \"summary\": {",
                    nframes, nfailed);
            for (int q = 0; q < KO_SIM_NQ; q++) {
                fprintf(f, "%s\n    \"%s\": {\"unit\": \"%s\", \"rmse_mean\": ",
                        q ? "," : "", q_names[q], q_units[q]);
                ko_json_num(f, mean[q]);
                fputs(", \"rmse_sd\": ", f);
                ko_json_num(f, sdv[q]);
                fprintf(f, ", \"trials\": %zu}", cnt[q]);
            }
            fputs("\n  },\n  \"trials\": [", f);
            for (int i = 0; i < nt; i++) {
                fprintf(f, "%s\n    {\"name\": ", i ? "," : "");
                ko_json_str(f, sd->trials[i].name);
                fputs(", \"file\": ", f);
                ko_json_str(f, sd->trials[i].path);
                fprintf(f, ", \"frames\": %zu, \"failed\": %zu",
                        res[i].nframes, res[i].nfailed);
                for (int q = 0; q < KO_SIM_NQ; q++) {
                    fprintf(f, ", \"rmse_%s\": ", q_names[q]);
                    ko_json_num(f, res[i].rmse[q]);
                }
                fputc('}', f);
            }
            fputs("\n  ]\n}\n", f);
            st = ko_afile_commit(af, msg, sizeof msg);
        }
    }
    if (st != KO_OK) {
        fprintf(err, "kneeopt: error: %s\n", msg);
        goto done;
    }

    /* the Table 5 layout */
    fprintf(out,
            "Model vs knee simulator: RMSE over %d trial%s (mean and SD)\n"
            "\n"
            "  %-28s %12s %12s  %s\n",
            nt, nt == 1 ? "" : "s", "quantity", "RMSE mean", "RMSE SD",
            "unit");
    for (int q = 0; q < KO_SIM_NQ; q++)
        fprintf(out, "  %-28s %12.4g %12.4g  %s\n", q_titles[q], mean[q],
                sdv[q], q_units[q]);
    fprintf(out,
            "\n%zu frames solved, %zu failed (flagged in DIR/TRIAL.csv, left "
            "out of the RMSE)\n",
            nframes, nfailed);
    if (!c.quiet)
        fprintf(err, "kneeopt: wrote %s/summary.csv, summary.json, rmse.csv "
                     "and a CSV%s per trial\n",
                dir, plot ? " and an SVG" : "");
    rc = nfailed ? KO_EXIT_FAILURE : KO_EXIT_OK;
    if (nfailed)
        fprintf(err,
                "kneeopt: warning: %zu of %zu frames did not converge; they "
                "are flagged (converged = 0, reason) and left out of the "
                "RMSE\n",
                nfailed, nframes);
done:
    for (int i = 0; frames && i < (int)p->sim->ntrials; i++)
        free(frames[i]);
    free(frames);
    free(res);
    ko_outdir_lock_release(lock);
    ko_model_destroy(m);
    ko_problem_destroy(p);
    return rc;
}
