/*
 * problem_text.c - a problem in canonical text, and its fingerprint.
 *
 * A search's log records a fingerprint of its problem so that --resume
 * continues the same problem.  Hashing the file's bytes made a comment,
 * a reindented line, `1000` spelt `1e3` or a key moved into a base file
 * refuse a resume of what is the same problem.  The canonical text is
 * what the loader made of the files: every value it resolved, in a fixed
 * order and spelling, so two problems that compute the same things have
 * the same text, and any value that changes a result changes it.
 */
#include "kneeopt/problem.h"
#include "kneeopt/design.h"
#include "kneeopt/simulate.h"
#include "kneeopt/status.h"
#include "io/csv.h"

#include <stdio.h>
#include <stdlib.h>

/* The shortest text that reads back to the same double, with '.' as the
 * decimal point whatever the locale (ko_csv_num). */
static void num(FILE *f, double v)
{
    ko_csv_num(f, v, KO_CSV_DIGITS_EXACT);
}

static void pairs(FILE *f, const double *v, size_t n)
{
    fputc('[', f);
    for (size_t i = 0; i < n; i++) {
        fputs(i ? ", [" : "[", f);
        num(f, v[2 * i]);
        fputs(", ", f);
        num(f, v[2 * i + 1]);
        fputc(']', f);
    }
    fputc(']', f);
}

static void list(FILE *f, const double *v, size_t n)
{
    fputc('[', f);
    for (size_t i = 0; i < n; i++) {
        if (i)
            fputs(", ", f);
        num(f, v[i]);
    }
    fputc(']', f);
}

/* The simulate section: its processing, and each trial's kept frames
 * (what the comparison uses), not the file names. */
static void sim_text(FILE *f, const ko_sim_def *s)
{
    const ko_sim_opts *o = &s->opts;
    fputs("simulate.sampling_rate: ", f);
    num(f, o->fs);
    fputs("\nsimulate.filter: {cutoff: ", f);
    num(f, o->cutoff);
    fprintf(f, ", order: %d, padding: %d}\nsimulate.calibration: ", o->order,
            o->padlen < 0 ? 3 * (o->order + 1) : o->padlen);
    num(f, o->calibration);
    fputs("\nsimulate.stop_angle: ", f);
    num(f, o->stop_angle);
    fprintf(f, "\nsimulate.stride: %d\n", o->stride);
    for (size_t i = 0; i < s->ntrials; i++) {
        const ko_trial *t = &s->trials[i];
        fprintf(f, "simulate.trials[%zu]: {name: %s, frames: %zu", i, t->name,
                t->n);
        for (int c = 0; c < KO_NCH; c++) {
            fprintf(f, ", %s: ", ko_channel_name(c));
            list(f, t->ch[c], t->n);
        }
        fputs("}\n", f);
    }
}

static void design_text(FILE *f, const ko_design_def *d)
{
    static const char *const agg[] = {"mean", "max", "min", "at"};
    for (int i = 0; i < d->nvars; i++) {
        fprintf(f, "design.variables[%d]: {key: %s, lower: ", i,
                d->vars[i].key);
        num(f, d->vars[i].lower);
        fputs(", upper: ", f);
        num(f, d->vars[i].upper);
        fputs("}\n", f);
    }
    for (int m = 0; m < d->nmodes; m++) {
        const ko_shape_mode *s = &d->modes[m];
        fprintf(f, "design.shape_modes[%d]: {name: %s, surface: %s, points: [",
                m, s->name, s->surface ? s->surface->path : "");
        for (size_t j = 0; j < s->npts; j++)
            fprintf(f, "%s%zu", j ? ", " : "", s->idx[j]);
        fputs("], weights: ", f);
        list(f, s->weight, s->npts);
        fputs("}\n", f);
    }
    for (int i = 0; i < d->nobj; i++) {
        const ko_objective *o = &d->obj[i];
        fprintf(f, "design.objectives[%d]: {name: %s, quantity: %s, ", i,
                o->name, o->quantity);
        fprintf(f, "aggregate: %s, ",
                o->agg >= 0 && o->agg <= 3 ? agg[o->agg] : "?");
        if (o->agg == KO_AGG_AT) {
            fputs("angle: ", f);
            num(f, o->angle);
            fputs(", ", f);
        }
        fprintf(f, "sense: %s, per_fq: %d}\n",
                o->maximize ? "maximize" : "minimize", o->per_fq);
    }
    fputs("design.constraints.contact_margin: ", f);
    num(f, d->contact_margin);
    fputc('\n', f);
    if (d->alpha_limits) {
        fputs("design.constraints.patellar_angle: {min: ", f);
        num(f, d->alpha_min);
        fputs(", max: ", f);
        num(f, d->alpha_max);
        fputs("}\n", f);
    }
    fprintf(f, "design.constraints.curvature_sign: %d\n", d->curvature_check);
    fprintf(f, "design.constraints.branch_jump: %s\n",
            d->allow_jumps ? "allowed" : "infeasible");
    if (d->overlap_check) {
        fputs("design.constraints.overlap: ", f);
        num(f, d->overlap_tol);
        fputc('\n', f);
    }
    if (d->has_ref) {
        fputs("design.reference_point: ", f);
        list(f, d->ref, (size_t)d->nobj);
        fputc('\n', f);
    }
    /* design.optimizer is left out: the search fingerprints the algorithm
     * and options it runs with, wherever they were given. */
}

int ko_problem_write_canonical(FILE *f, const ko_problem *p)
{
    if (!f || !p || !p->cls)
        return KO_ERR_ARG;
    const ko_model_class *c = p->cls;
    fprintf(f, "kneeopt canonical problem 1\nmodel: %s\n", c->name);
    for (size_t i = 0; i < c->nparams; i++) {
        const ko_param_desc *d = &c->params[i];
        double *v = ko_param_real(d, p->params);
        fprintf(f, "%s: ", d->path);
        if (d->kind == KO_PARAM_REAL) {
            num(f, *v);
            fputc('\n', f);
        } else {
            /* a table by its rows, not its file name: the same rows read
             * from another path are the same problem */
            pairs(f, v, *ko_param_count(d, p->params));
            fputc('\n', f);
        }
    }
    fputs("quadriceps.force: ", f);
    num(f, p->fq);
    /* the load mode only when it is not constant: a problem without a
     * `load:` section keeps the text (and the fingerprint) it had */
    if (p->load.mode == KO_LOAD_MEASURED) {
        fputs("\nload.mode: measured\nload.table: [", f);
        for (size_t i = 0; i < p->load.table.n; i++) {
            fputs(i ? ", [" : "[", f);
            num(f, p->load.table.theta[i]);
            fputs(", ", f);
            num(f, p->load.table.fq[i]);
            fputc(']', f);
        }
        fputc(']', f);
    } else if (p->load.mode == KO_LOAD_RIG) {
        const ko_rig *r = &p->load.rig;
        fputs("\nload.mode: rig\nload.rig: {load: ", f);
        num(f, r->load);
        fputs(", thigh: ", f);
        num(f, r->thigh);
        fputs(", shank: ", f);
        num(f, r->shank);
        fputs(", hip_offset: ", f);
        num(f, r->hip_offset);
        fputc('}', f);
    }
    /* the angles are start + i * step, i < frames: these three say
     * which (a stop of 90 or 90.1 with a step of 0.2 is one sweep) */
    fputs("\nflexion: {start: ", f);
    num(f, p->flex_start);
    fputs(", step: ", f);
    num(f, p->flex_step);
    fprintf(f, ", frames: %zu}\n", p->nframes);
    for (int i = 0; i < c->nx; i++) {
        fprintf(f, "solver.weights.%s: ", c->x_names[i]);
        num(f, p->weights[i]);
        fprintf(f, "\nsolver.initial_guess.%s: ", c->x_names[i]);
        num(f, p->x0[i]);
        fputc('\n', f);
    }
    const ko_solver_opts *s = &p->solver;
    fputs("solver.tolerance: ", f);
    num(f, s->ftol);
    fputs("\nsolver.xtol: ", f);
    num(f, s->xtol);
    fprintf(f,
            "\nsolver.max_iterations: %d\nsolver.assembly_iterations: %d\n"
            "solver.max_halvings: %d\nsolver.stop_on_failure: %d\n"
            "solver.allow_jumps: %d\n",
            s->max_iter, s->assembly_iter, s->max_halvings, s->stop_on_failure,
            s->allow_jumps);
    for (int a = 0; a < p->study.naxes; a++) {
        const ko_study_axis *ax = &p->study.axes[a];
        fprintf(f, "study.vary[%d].key: %s\nstudy.vary[%d].values: ", a,
                ax->key, a);
        list(f, ax->values, ax->n);
        fputc('\n', f);
    }
    if (p->study.nangles) {
        fputs("study.summary_angles: ", f);
        list(f, p->study.angles, p->study.nangles);
        fputc('\n', f);
    }
    if (p->sim)
        sim_text(f, p->sim);
    if (p->design)
        design_text(f, p->design);
    return ferror(f) ? KO_ERR_IO : KO_OK;
}

/* FNV-1a, 64-bit (Fowler, Noll, Vo). */
static unsigned long long fnv1a(const char *s, size_t n)
{
    unsigned long long h = 14695981039346656037ull;
    for (size_t i = 0; i < n; i++) {
        h ^= (unsigned char)s[i];
        h *= 1099511628211ull;
    }
    return h;
}

unsigned long long ko_problem_fingerprint(const ko_problem *p)
{
    char *text = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&text, &len);
    if (!f)
        return 0;
    int st = ko_problem_write_canonical(f, p);
    if (fclose(f) != 0 || st != KO_OK) {
        free(text);
        return 0;
    }
    unsigned long long h = fnv1a(text, len);
    free(text);
    return h;
}
