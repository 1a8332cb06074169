/* reference.c - the problem-file reference, generated from the same
 * tables the loader reads, so that it cannot drift from the code.
 * docs/problem-file.md is this text; a test compares the two.  The same
 * tables say which keys exist, for the loader's "did you mean" hints. */
#include "kneeopt/problem.h"
#include "kneeopt/design.h"
#include "kneeopt/simulate.h"
#include "io/loader.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* Starts a row; its meaning follows, written by the caller straight to
 * the stream (no buffer to outgrow), then end_row. */
static void begin_row(FILE *out, const char *key, const char *unit,
                      const char *req)
{
    fprintf(out, "| `%s` | %s | %s | ", key, *unit ? unit : "-", req);
}

static void end_row(FILE *out)
{
    fputs(" |\n", out);
}

static void row(FILE *out, const char *key, const char *unit, const char *req,
                const char *doc)
{
    begin_row(out, key, unit, req);
    fputs(doc, out);
    end_row(out);
}

/* A documented key: the rows of the reference, and the keys the loader
 * knows besides the model's own (ko_ld_key_known, ko_ld_key_nearest).
 * [i] stands for any sequence index, NAME for an unknown's name (of an
 * objective under design.reference_point), KEY for any key. */
typedef struct key_row {
    const char *key, *unit, *req, *doc;
} key_row;

static const key_row common_rows[] = {
    {"base", "", "no",
     "another problem file (path relative to this one) whose keys this "
     "file extends and overrides; mappings merge key by key"},
    {"model", "", "yes", NULL}, /* the models' names, printed */
    {"name", "", "no",
     "a short name for outputs (default: the file "
     "name)"},
    {"description", "", "no", "free text"},
    {"quadriceps.force", "N", "yes (load.mode constant)",
     "quadriceps force Fq, 1e-30 to 1e12; forces scale linearly with "
     "it, and every frame is solved at the model's reference load "
     "(hinged 1000 N, natural 250 N) and scaled, so moment arms, "
     "positions and angles do not depend on it"},
    {"flexion.start", "deg", "yes", "first flexion angle (-90..180)"},
    {"flexion.stop", "deg", "yes",
     "last flexion angle (>= start); angles are start + i*step <= stop"},
    {"flexion.step", "deg", "yes", "flexion increment (> 0)"},
    {"solver.weights.NAME", "", "no",
     "weight of the residual of unknown NAME's equation (> 0, at most "
     "1e100, above which the weighted residuals can overflow; frames "
     "stall long before, once tolerance / weight is below the rounding "
     "of the equation's values, about 1e-15 for lengths of centimetres "
     "and 1e-13 for forces of 1,000 N); "
     "default: "
     "the model's (for `hinged` the thesis's sensitivity-study weights). "
     "tolerance / weight, the residual the equation may keep, must be at "
     "most 1e-4"},
    {"solver.initial_guess.NAME", "unit of NAME", "no",
     "initial guess of unknown NAME for the first frame; a force (N) is "
     "read at the model's reference load (hinged 1000 N, natural 250 N) "
     "and scales with quadriceps.force, so the start is the same at any "
     "load"},
    {"solver.tolerance", "", "no",
     "a frame converges when max |weight_i * residual_i| <= tolerance "
     "(default 1e-9)"},
    {"solver.max_iterations", "", "no",
     "Newton iterations per frame (default 40)"},
    {"solver.assembly_iterations", "", "no",
     "Levenberg-Marquardt iterations for the first frame (default 1000; "
     "a design candidate, which starts from the nominal design's first "
     "frame, gets at most 200)"},
    {"solver.max_halvings", "", "no",
     "flexion-step halvings before a frame is declared failed (default "
     "10)"},
};

static const key_row load_rows[] = {
    {"load.mode", "", "no",
     "`constant` (default): every frame at quadriceps.force; "
     "`measured`: Fq against flexion from load.table; `rig`: at each "
     "frame the Fq that balances a virtual Oxford rig's flexion moment "
     "about the knee, Fq = M_rig / ma_eff (docs/loads.md).  Under "
     "measured and rig, quadriceps.force is not the load (it may stay in "
     "a base file, unused; it may not be varied or given with --set) and "
     "no objective may be per_fq; the frames' forces are the solved ones scaled, no new "
     "solve; hinged and natural models.  Another mode's keys (load.table, "
     "load.rig) are refused beside the mode in one file or with --set; "
     "when --set load.mode or a file over a base chooses the mode, the "
     "base's other keys are unused"},
    {"load.table", "", "with measured",
     "a CSV file (path relative to the problem file; with --set, to the "
     "working directory): a header naming "
     "the columns with units, `theta (deg)` (or `flexion`; deg or rad) "
     "and `Fq (N)` (N or kN), other columns ignored, then rows with "
     "flexion strictly increasing and Fq from 0 to 1e12 N; linear "
     "between rows, and the table must cover the flexion range"},
    {"load.rig.load", "N", "with rig",
     "vertical load pushing the hip towards the ankle (> 0); the rig "
     "needs flexion.start >= 0 (in hyperextension its load extends the "
     "knee) and gives Fq = 0 at 0 deg"},
    {"load.rig.thigh", "cm", "with rig",
     "hip centre to knee centre (> 0)"},
    {"load.rig.shank", "cm", "with rig",
     "knee centre to ankle centre (> 0)"},
    {"load.rig.hip_offset", "cm", "no",
     "horizontal distance of the hip's vertical guide from the ankle "
     "centre (default 0); the hip must reach the guide at every frame"},
};

static const key_row study_rows[] = {
    {"study.name", "", "no", "name of the study"},
    {"study.vary", "", "yes",
     "a list of one or two axes; with two, every combination is run"},
    {"study.vary[i].key", "", "yes",
     "the scalar key varied: any model key below, a spline coordinate "
     "such as `femur.points[3][0]`, or `quadriceps.force`"},
    {"study.vary[i].values", "unit of key", "one of",
     "absolute values: a list `[a, b, ...]`, or `{start, stop, step}`, or "
     "`{start, stop, count}` (evenly spaced, like linspace)"},
    {"study.vary[i].offsets", "unit of key", "one of",
     "offsets added to the file's value of the key, in the same forms"},
    {"study.summary_angles", "deg", "no",
     "flexion angles (each one of the sweep's) at which summary.csv "
     "gives Fr, ma_eff and ma_eff_thesis; a two-key study also draws "
     "heat maps of ma_eff over its grid at these angles (each axis's "
     "values must then be in increasing or decreasing order)"},
};

static const key_row sim_rows[] = {
    {"simulate.trials", "", "yes",
     "a list of 1 to 64 trial files (paths relative to the problem file): "
     "MATLAB `.mat` (one vector per channel) or `.csv` (a header naming "
     "each column and its unit, `NAME (UNIT)`; `#` comment lines); each "
     "trial is named by its file's base name"},
    {"simulate.sampling_rate", "Hz", "no",
     "sampling rate of the trials (default 100); a time column, when "
     "present, must step by 1/rate"},
    {"simulate.filter.cutoff", "Hz", "no",
     "cut-off of the zero-phase Butterworth low-pass run forward and "
     "backward on every channel (default 5; -6 dB there, as the two "
     "passes square the gain; 0: no filter)"},
    {"simulate.filter.order", "", "no",
     "the Butterworth filter's order, 1 to 10 (default 4)"},
    {"simulate.filter.padding", "", "no",
     "samples reflected oddly about each end before filtering (default "
     "3 * (order + 1), as scipy's filtfilt)"},
    {"simulate.calibration", "", "no",
     "factor applied to the measured quadriceps force (default 0.865779, "
     "the thesis's)"},
    {"simulate.stop_angle", "deg", "no",
     "frames are kept up to the first whose flexion exceeds it (default 90)"},
    {"simulate.stride", "", "no",
     "every stride-th of those frames is solved, from the first (default 5)"},
    {"simulate.variables.NAME", "", "no",
     "the .mat variable or CSV column of channel NAME: `theta` "
     "(theta_vec), `alpha` (alpha_vec), `Fq` (Fq_vec), `Fr` (PF_vec), "
     "`ma_pl` (PTMA_vec), `time` (time; optional unless named)"},
    {"simulate.units.NAME", "", "no",
     "the unit of channel NAME in .mat files (CSV headers give their "
     "own): angles deg or rad (default deg), forces N, kN, mN or lbf "
     "(N), ma_pl mm, cm, m or in (mm), time s or ms (s)"},
};

static const key_row design_rows[] = {
    {"design.variables", "", "yes",
     "a list of 1 to 32 `{key, lower, upper}`; `lower < upper`; the "
     "problem's own value is the nominal design"},
    {"design.variables[i].key", "", "yes",
     "a scalar key path (`hinge.x`, `femur.points[3][0]`, "
     "`quadriceps.force`) or `shape.NAME`"},
    {"design.variables[i].lower", "unit of key", "yes",
     "lower bound: a value the key may take (e.g. > 0 for a length)"},
    {"design.variables[i].upper", "unit of key", "yes",
     "upper bound: likewise"},
    {"design.shape_modes", "", "no",
     "a list of named shape modes, each driven by a variable "
     "`shape.NAME`"},
    {"design.shape_modes[i].name", "", "yes", "the mode's name"},
    {"design.shape_modes[i].surface", "", "yes",
     "the surface it shapes: a points key of the model "
     "(`femur.points`, `patella.points`)"},
    {"design.shape_modes[i].points", "", "yes",
     "indices (from 0) of the control points it moves"},
    {"design.shape_modes[i].weights", "", "no",
     "one weight per point (default 1)"},
    {"design.objectives", "", "yes", "a list of 1 to 4 objectives"},
    {"design.objectives[i].quantity", "", "yes",
     "a frame quantity: an unknown (`Fr`, `Fpl`, `alpha`, ...) or an "
     "output (`ma_eff`, `ma_pl`, ...); or, with a `simulate:` section, "
     "an RMSE against its trials (`kneeopt simulate`'s, mean over the "
     "trials; aggregate `mean`, sense `minimize`): `rmse_Fr` (N), "
     "`rmse_alpha` (deg), `rmse_ma_pl` (cm) or `rmse_total` = rmse_Fr / "
     "10 N + rmse_alpha / 1 deg + rmse_ma_pl / 0.1 cm (model calibration; "
     "no exact gradient: a derivative-free algorithm such as "
     "`nlopt:bobyqa`, or `gradient=differences`)"},
    {"design.objectives[i].aggregate", "", "yes",
     "`mean`, `max` or `min` over the frames, or `at` one angle"},
    {"design.objectives[i].angle", "deg", "with at",
     "the flexion angle of `at` (one of the sweep's)"},
    {"design.objectives[i].sense", "", "yes", "`maximize` or `minimize`"},
    {"design.objectives[i].per_fq", "", "no",
     "`true` divides the value by the quadriceps force"},
    {"design.objectives[i].name", "", "no",
     "column name (default QUANTITY_AGGREGATE)"},
    {"design.constraints.contact_margin", "", "no",
     "spline-parameter distance each contact point must keep from the "
     "ends of its surface, over all frames (default 0)"},
    {"design.constraints.patellar_angle.min", "deg", "no",
     "lowest patellar angle alpha allowed (with .max)"},
    {"design.constraints.patellar_angle.max", "deg", "no",
     "highest patellar angle alpha allowed"},
    {"design.constraints.curvature_sign", "", "no",
     "`true` (default): a shaped surface may not have more curvature "
     "sign changes than the nominal one"},
    {"design.constraints.overlap", "cm", "no",
     "how far the patellar surface may pass into the femoral one "
     "anywhere, checked every 30th frame and the last of a sweep that "
     "converged throughout (default 0.001; hinged model only): margin "
     "column overlap_margin, reason surfaces_overlap"},
    {"design.constraints.branch_jump", "", "no",
     "`infeasible` (default): a design whose equilibrium branch folds "
     "within the flexion range (the patella would jump to another "
     "branch, a clunk) is infeasible, reason branch_jump; `allowed`: "
     "the sweep jumps to the other branch and goes on"},
    {"design.reference_point.NAME", "unit of objective NAME", "no",
     "hypervolume reference for each objective (the worst value that "
     "still counts); default: 10 % worse than the nominal design, whose "
     "objectives must then be defined (every frame converges) and not "
     "0; the hypervolume is reported for two objectives only"},
    {"design.optimizer.algorithm", "", "no",
     "the search method `kneeopt optimize` uses when --algorithm is not "
     "given: grid, lhs, sobol, nlopt:NAME or ipopt (docs/optimizers.md)"},
    {"design.optimizer.options.KEY", "", "no",
     "an optimizer option, as --opt KEY=VALUE (which overrides it): "
     "subproblems, per_round, maxeval, gradient, scalarization, window, "
     "pad, min_gap, xtol_rel, ftol_rel, fd_step, population, max_iter, "
     "tol, warm_start"},
};

/* Keys the loader reads that the reference describes inside another row
 * (the mapping forms of study values and offsets). */
static const char *const hidden_keys[] = {
    "study.vary[i].values.start",  "study.vary[i].values.stop",
    "study.vary[i].values.step",   "study.vary[i].values.count",
    "study.vary[i].offsets.start", "study.vary[i].offsets.stop",
    "study.vary[i].offsets.step",  "study.vary[i].offsets.count",
};

#define NROWS(t) (sizeof(t) / sizeof((t)[0]))

static void rows(FILE *out, const key_row *t, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        if (t[i].doc) {
            row(out, t[i].key, t[i].unit, t[i].req, t[i].doc);
            continue;
        }
        const ko_model_class *const *mc = ko_model_classes();
        begin_row(out, t[i].key, t[i].unit, t[i].req);
        fputs("the model: ", out);
        for (size_t k = 0; mc[k]; k++)
            fprintf(out, "%s`%s`", k ? " or " : "", mc[k]->name);
        fputs(" (sections below)", out);
        end_row(out);
    }
}

void ko_problem_reference(FILE *out)
{
    fprintf(
        out,
        "# Problem-file reference\n"
        "\n"
        "A problem file is YAML (comments with `#`).  Units: cm, degrees, N.\n"
        "Every key below is checked: a missing required key, an unknown key,\n"
        "a value that is not a finite number, or a value out of range is an\n"
        "error that names the file, the line and the key; a misspelt key is\n"
        "named with the nearest valid one (``hinge.xx: unknown key ...; did\n"
        "you mean `hinge.x`?``).  Any scalar can be\n"
        "overridden from the command line with `--set KEY=VALUE`, e.g.\n"
        "`--set hinge.x=2.69853` or `--set femur.points[3][0]=-2.9`.\n"
        "\n"
        "A problem file, each of its base files and each CSV table it names\n"
        "must be a regular file (a device or FIFO is refused before it is\n"
        "read) of at most %u MiB (tables: %u MiB); lines may be of any\n"
        "length.\n"
        "\n"
        "This page is generated by `kneeopt help problem` from the tables\n"
        "the loader itself uses.\n"
        "\n"
        "## Common keys\n"
        "\n"
        "| key | unit | required | meaning |\n"
        "|---|---|---|---|\n",
        KO_MAX_PROBLEM_FILE_BYTES >> 20, KO_MAX_TABLE_FILE_BYTES >> 20);
    rows(out, common_rows, NROWS(common_rows));
    fprintf(out, "\n"
                 "## Load keys (every command)\n"
                 "\n"
                 "Without a `load:` section every frame is solved at "
                 "quadriceps.force.\n"
                 "\n"
                 "| key | unit | required | meaning |\n"
                 "|---|---|---|---|\n");
    rows(out, load_rows, NROWS(load_rows));
    fprintf(out, "\n"
                 "## Study keys (`kneeopt study`)\n"
                 "\n"
                 "| key | unit | required | meaning |\n"
                 "|---|---|---|---|\n");
    rows(out, study_rows, NROWS(study_rows));
    fprintf(out, "\n"
                 "## Simulator keys (`kneeopt simulate`)\n"
                 "\n"
                 "Trials measured on a knee simulator, each frame solved "
                 "with its\n"
                 "measured quadriceps force (docs/simulate.md).  Needs a "
                 "model with\n"
                 "`Fr`, `alpha` and `ma_pl` (`hinged`).\n"
                 "\n"
                 "| key | unit | required | meaning |\n"
                 "|---|---|---|---|\n");
    rows(out, sim_rows, NROWS(sim_rows));

    fprintf(
        out,
        "\n"
        "## Design keys (`kneeopt evaluate`, `kneeopt optimize`)\n"
        "\n"
        "A design problem is a problem file with a `design:` section.  A\n"
        "design variable is a scalar key path (as `--set` takes) or the\n"
        "amplitude of a shape mode, `shape.NAME`, which moves the mode's\n"
        "control points of a surface by amplitude * weight along the\n"
        "nominal surface's unit normal at each point, towards the opposing\n"
        "surface (cm).  That normal is the nominal spline's: the unit\n"
        "vector perpendicular to the tangent of the problem's own\n"
        "interpolating spline at the control point's knot (not the normal\n"
        "of the chords between neighbouring points, nor of the shaped\n"
        "surface), fixed once when the file is read.  The objectives are\n"
        "computed over every frame; a\n"
        "design is feasible when all its frames converge and every\n"
        "constraint margin is >= 0.\n"
        "\n"
        "| key | unit | required | meaning |\n"
        "|---|---|---|---|\n");
    rows(out, design_rows, NROWS(design_rows));

    const ko_model_class *const *c = ko_model_classes();
    for (size_t i = 0; c[i]; i++) {
        const ko_model_class *m = c[i];
        fprintf(out,
                "\n"
                "## Model `%s`: %s\n"
                "\n"
                "Unknowns (the NAMEs of `solver.*`):",
                m->name, m->title);
        for (int k = 0; k < m->nx; k++)
            fprintf(out, "%s `%s`%s%s%s", k ? "," : "", m->x_names[k],
                    *m->x_units[k] ? " (" : "", m->x_units[k],
                    *m->x_units[k] ? ")" : "");
        fprintf(out, ".\n\nOutputs per frame:");
        for (int k = 0; k < m->nout; k++)
            fprintf(out, "%s `%s`%s%s%s", k ? "," : "", m->out_names[k],
                    *m->out_units[k] ? " (" : "", m->out_units[k],
                    *m->out_units[k] ? ")" : "");
        fprintf(out, ".\n\n"
                     "| key | unit | required | meaning |\n"
                     "|---|---|---|---|\n");
        for (size_t k = 0; k < m->nparams; k++) {
            const ko_param_desc *d = &m->params[k];
            begin_row(out, d->path, d->unit, "yes");
            fputs(d->doc, out);
            if (d->kind == KO_PARAM_POINTS)
                fprintf(out, "; at least %zu points", d->min_count);
            else if (d->kind == KO_PARAM_TABLE)
                fprintf(out,
                        "; a CSV file (path relative to "
                        "the problem file) with columns `%s`, at least %zu "
                        "rows, the first column strictly increasing, the "
                        "second from %g to %g",
                        d->columns, d->min_count, d->min, d->max);
            end_row(out);
        }
    }
}

/* ------------------------------------------------------------ key lookup */

/* "design.objectives[0].name" -> "design.objectives[i].name". */
static void normalize(const char *path, char *out, size_t len)
{
    size_t o = 0;
    for (const char *s = path; *s && o + 4 < len; s++) {
        if (*s == '[' && s[1] >= '0' && s[1] <= '9') {
            const char *e = s + 1;
            while (*e >= '0' && *e <= '9')
                e++;
            if (*e == ']') {
                memcpy(out + o, "[i]", 3);
                o += 3;
                s = e;
                continue;
            }
        }
        out[o++] = *s;
    }
    out[o] = '\0';
}

typedef int (*key_fn)(const char *key, void *ctx);

/* Calls fn on every key a problem of class cls may have (cls NULL: the
 * common, study and design keys), the NAMEs of unknowns and objectives
 * written out; stops when fn returns nonzero and returns that. */
static int each_key(const ko_problem *p, const ko_model_class *cls, key_fn fn,
                    void *ctx)
{
    const key_row *t[5] = {common_rows, load_rows, study_rows, sim_rows,
                           design_rows};
    size_t n[5] = {NROWS(common_rows), NROWS(load_rows), NROWS(study_rows),
                   NROWS(sim_rows),
                   NROWS(design_rows)};
    char k[KO_KEY_MAX * 2];
    int r;
    for (int s = 0; s < 5; s++)
        for (size_t i = 0; i < n[s]; i++) {
            const char *key = t[s][i].key;
            size_t kl = strlen(key);
            if (kl > 5 && !strcmp(key + kl - 5, ".NAME")) {
                int solver = !strncmp(key, "solver.", 7);
                int sim = !strncmp(key, "simulate.", 9);
                const ko_design_def *d = p ? p->design : NULL;
                int m = sim      ? KO_NCH + 1
                        : solver ? (cls ? cls->nx : 0)
                                 : (d ? d->nobj : 0);
                for (int j = 0; j < m; j++) {
                    snprintf(k, sizeof k, "%.*s.%s", (int)(kl - 5), key,
                             sim ? (j == KO_NCH ? "time" : ko_channel_name(j))
                             : solver ? cls->x_names[j]
                                      : d->obj[j].name);
                    if ((r = fn(k, ctx)))
                        return r;
                }
            } else if ((r = fn(key, ctx))) {
                return r;
            }
        }
    for (size_t i = 0; i < NROWS(hidden_keys); i++)
        if ((r = fn(hidden_keys[i], ctx)))
            return r;
    for (size_t i = 0; cls && i < cls->nparams; i++)
        if ((r = fn(cls->params[i].path, ctx)))
            return r;
    return 0;
}

/* Is the normalized path `ctx` this key, a mapping or list on its way, or
 * a key of its KEY mapping? */
static int is_known(const char *key, void *ctx)
{
    const char *path = ctx;
    size_t pl = strlen(path), kl = strlen(key);
    if (!strncmp(key, path, pl) &&
        (key[pl] == '\0' || key[pl] == '.' || key[pl] == '['))
        return 1;
    return kl > 4 && !strcmp(key + kl - 4, ".KEY") &&
           !strncmp(path, key, kl - 3) && !strchr(path + kl - 3, '.');
}

int ko_ld_key_known(const ko_problem *p, const ko_model_class *cls,
                    const char *path)
{
    char norm[KO_KEY_MAX * 2];
    normalize(path, norm, sizeof norm);
    return each_key(p, cls, is_known, norm);
}

/* Edit distance with adjacent transpositions (the optimal string
 * alignment distance; Damerau 1964): "lenght" is 1 from "length". */
static size_t edit_distance(const char *a, size_t la, const char *b, size_t lb)
{
    size_t d[3][65];
    if (la > 64 || lb > 64)
        return (size_t)-1;
    for (size_t j = 0; j <= lb; j++)
        d[0][j] = j;
    for (size_t i = 1; i <= la; i++) {
        size_t *cur = d[i % 3], *prev = d[(i - 1) % 3], *pp = d[(i + 1) % 3];
        cur[0] = i;
        for (size_t j = 1; j <= lb; j++) {
            size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
            size_t v = prev[j - 1] + cost;
            if (prev[j] + 1 < v)
                v = prev[j] + 1;
            if (cur[j - 1] + 1 < v)
                v = cur[j - 1] + 1;
            if (i > 1 && j > 1 && a[i - 1] == b[j - 2] &&
                a[i - 2] == b[j - 1] && pp[j - 2] + 1 < v)
                v = pp[j - 2] + 1;
            cur[j] = v;
        }
    }
    return d[la % 3][lb];
}

/* Within reach: a third of the longer name, at most 3 edits, and never
 * the whole of it ("z" is no misspelling of "x"). */
static int close_enough(size_t d, size_t la, size_t lb)
{
    size_t m = la > lb ? la : lb;
    size_t lim = m <= 4 ? 1 : m <= 8 ? 2 : 3;
    return d <= lim && d < m;
}

typedef struct nearest_ctx {
    const char *parent; /* normalized, "" at the top level */
    const char *name;   /* the name that is not known */
    size_t best;
    char found[2][KO_KEY_MAX]; /* the best names, two when tied */
    int nfound;
} nearest_ctx;

/* Offers each step of key whose parent is c->parent. */
static int offer(const char *key, void *ctx)
{
    nearest_ctx *c = ctx;
    size_t plen = strlen(c->parent);
    if (plen && (strncmp(key, c->parent, plen) || key[plen] != '.'))
        return 0;
    const char *step = key + (plen ? plen + 1 : 0);
    size_t sl = strcspn(step, ".[");
    if (sl == 0 || sl >= KO_KEY_MAX || (sl == 3 && !strncmp(step, "KEY", 3)))
        return 0;
    size_t nl = strlen(c->name), d = edit_distance(c->name, nl, step, sl);
    if (!close_enough(d, nl, sl) || d > c->best)
        return 0;
    for (int i = 0; i < c->nfound; i++)
        if (strlen(c->found[i]) == sl && !strncmp(c->found[i], step, sl))
            return 0; /* one name, several keys below it */
    if (d < c->best) {
        c->best = d;
        c->nfound = 0;
    }
    if (c->nfound < 2) {
        memcpy(c->found[c->nfound], step, sl);
        c->found[c->nfound++][sl] = '\0';
    }
    return 0;
}

int ko_ld_key_nearest(const ko_problem *p, const ko_model_class *cls,
                      const char *path, char *out, size_t len)
{
    char norm[KO_KEY_MAX * 2];
    normalize(path, norm, sizeof norm);
    char *dot = strrchr(norm, '.');
    const char *odot = strrchr(path, '.');
    nearest_ctx c = {"", norm, (size_t)-1, {"", ""}, 0};
    if (dot) {
        *dot = '\0';
        c.parent = norm;
        c.name = dot + 1;
    }
    each_key(p, cls, offer, &c);
    if (c.nfound == 0)
        return 0;
    int pl = odot ? (int)(odot - path) + 1 : 0;
    if (c.nfound == 1)
        snprintf(out, len, "`%.*s%s`", pl, path, c.found[0]);
    else
        snprintf(out, len, "`%.*s%s` or `%.*s%s`", pl, path, c.found[0], pl,
                 path, c.found[1]);
    return 1;
}
