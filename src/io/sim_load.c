/* sim_load.c - the `simulate:` section of a problem file: the trial files
 * of a knee simulator and how they are processed (thesis sec. 3.3).
 * Errors name the problem file, line and key, and the trial file with its
 * line or variable. */
#include "io/loader.h"
#include "io/trial_read.h"
#include "kneeopt/simulate.h"
#include "kneeopt/status.h"
#include "solve/frame_columns.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* A string at key (optional): copied to out (len bytes) when present. */
static int name_key(loader *L, const char *key, char *out, size_t len,
                    int *given)
{
    const char *s = NULL;
    int st = ko_ld_string(L, key, 0, &s);
    if (st != KO_OK || !s)
        return st;
    if (!s[0] || strlen(s) >= len)
        return ko_ld_fail_at(L, ko_ynode_get(L->root, key), key, KO_ERR_INPUT,
                             "expected a name of 1 to %zu characters", len - 1);
    snprintf(out, len, "%s", s);
    if (given)
        *given = 1;
    return KO_OK;
}

/* A trial's path: relative to the file that names it, as tables are. */
static int trial_path(loader *L, const ko_ynode *n, const char *key, char *out)
{
    if (n->kind != KO_YNODE_SCALAR || !n->value[0])
        return ko_ld_fail_at(L, n, key, KO_ERR_INPUT,
                             "expected the name of a trial file (.mat or "
                             ".csv)");
    const char *slash = strrchr(n->file, '/');
    int pl;
    if (n->value[0] == '/' || n->line == 0 || !slash)
        pl = snprintf(out, KO_PATH_MAX, "%s", n->value);
    else
        pl = snprintf(out, KO_PATH_MAX, "%.*s/%s", (int)(slash - n->file),
                      n->file, n->value);
    if (pl < 0 || pl >= KO_PATH_MAX)
        return ko_ld_fail_at(L, n, key, KO_ERR_INPUT,
                             "the path is %d bytes; at most %d are supported",
                             pl, KO_PATH_MAX - 1);
    return KO_OK;
}

static void base_name(const char *path, char *out, size_t len)
{
    const char *b = strrchr(path, '/');
    b = b ? b + 1 : path;
    const char *dot = strrchr(b, '.');
    int n = dot && dot > b ? (int)(dot - b) : (int)strlen(b);
    snprintf(out, len, "%.*s", n, b);
}

int ko_ld_simulate(loader *L, ko_problem *p)
{
    ko_ynode *s;
    int st = ko_ld_mapping_or_absent(L, "simulate", &s);
    if (st != KO_OK || !s)
        return st;
    static const char *const q[KO_SIM_NQ] = {"Fr", "alpha", "ma_pl"};
    for (int i = 0; i < KO_SIM_NQ; i++)
        if (ko_frames_column(p->cls, q[i]) < 0)
            return ko_ld_fail_at(L, s, "simulate", KO_ERR_INPUT,
                                 "a %s model has no '%s'; the simulator "
                                 "comparison needs a model with Fr, alpha "
                                 "and ma_pl (hinged)",
                                 p->cls->name, q[i]);
    ko_sim_def *d = calloc(1, sizeof *d);
    if (!d)
        return KO_ERR_NOMEM;
    p->sim = d;
    ko_sim_opts *o = &d->opts;
    ko_sim_opts_default(o);
    if ((st = ko_ld_number(L, "simulate.sampling_rate", "Hz", 0.0, 1, 1e9,
                           &o->fs, &o->fs)))
        return st;
    if ((st = ko_ld_mapping_or_absent(L, "simulate.filter", &s)))
        return st;
    if ((st = ko_ld_number(L, "simulate.filter.cutoff", "Hz", 0.0, 0, 1e9,
                           &o->cutoff, &o->cutoff)))
        return st;
    if (o->cutoff > 0.0 && !(o->cutoff < 0.5 * o->fs))
        return ko_ld_fail_at(L, ko_ynode_get(L->root, "simulate.filter.cutoff"),
                             "simulate.filter.cutoff", KO_ERR_RANGE,
                             "%g Hz; expected 0 (no filter) or below the "
                             "Nyquist frequency, %g Hz",
                             o->cutoff, 0.5 * o->fs);
    if ((st = ko_ld_integer(L, "simulate.filter.order", 1, KO_SIM_MAX_ORDER, 4,
                            &o->order)))
        return st;
    o->padlen = -1;
    if (ko_ynode_get(L->root, "simulate.filter.padding")) {
        if ((st = ko_ld_integer(L, "simulate.filter.padding", 0, 1000000, 0,
                                &o->padlen)))
            return st;
    }
    if ((st = ko_ld_number(L, "simulate.calibration", "", 0.0, 1, 1e12,
                           &o->calibration, &o->calibration)) ||
        (st = ko_ld_number(L, "simulate.stop_angle", "deg", -180.0, 0, 360.0,
                           &o->stop_angle, &o->stop_angle)) ||
        (st = ko_ld_integer(L, "simulate.stride", 1, 1000000, 5, &o->stride)))
        return st;
    /* channel names and the units of .mat files */
    ko_ynode *tmp;
    if ((st = ko_ld_mapping_or_absent(L, "simulate.variables", &tmp)) ||
        (st = ko_ld_mapping_or_absent(L, "simulate.units", &tmp)))
        return st;
    int time_given = 0;
    for (int c = 0; c <= KO_NCH; c++) {
        const char *ch = c == KO_NCH ? "time" : ko_channel_name(c);
        char k[96];
        snprintf(k, sizeof k, "simulate.variables.%s", ch);
        if ((st = name_key(L, k, o->var[c], sizeof o->var[c],
                           c == KO_NCH ? &time_given : NULL)))
            return st;
        snprintf(k, sizeof k, "simulate.units.%s", ch);
        if ((st = name_key(L, k, o->unit[c], sizeof o->unit[c], NULL)))
            return st;
        const char *dim = c == KO_NCH ? "time" : ko_channel_dimension(c);
        if (!ko_unit_parse(o->unit[c], dim, NULL))
            return ko_ld_fail_at(L, ko_ynode_get(L->root, k), k, KO_ERR_INPUT,
                                 "unknown unit '%s' for %s (%s); expected %s",
                                 o->unit[c], ch, dim,
                                 c == KO_NCH ? "s or ms"
                                 : !strcmp(dim, "angle") ? "deg or rad"
                                 : !strcmp(dim, "force") ? "N, kN, mN or lbf"
                                                         : "mm, cm, m or in");
    }
    if (!time_given)
        snprintf(o->var[KO_NCH], sizeof o->var[KO_NCH], "time");

    ko_ynode *tr = ko_ynode_use(L->root, "simulate.trials");
    if (!tr)
        return ko_ld_fail_missing(L, "simulate.trials",
                                  "a list of trial files (.mat or .csv)");
    if (tr->kind != KO_YNODE_SEQ || tr->n == 0 || tr->n > KO_SIM_MAX_TRIALS)
        return ko_ld_fail_at(L, tr, "simulate.trials", KO_ERR_INPUT,
                             "expected a list of 1 to %d trial files",
                             KO_SIM_MAX_TRIALS);
    for (size_t i = 0; i < tr->n; i++) {
        ko_ynode *n = tr->items[i];
        char key[64], msg[1024];
        n->used = 1;
        snprintf(key, sizeof key, "simulate.trials[%zu]", i);
        ko_trial *t = &d->trials[i];
        if ((st = trial_path(L, n, key, t->path)))
            return st;
        base_name(t->path, t->name, sizeof t->name);
        for (size_t j = 0; j < i; j++)
            if (!strcmp(d->trials[j].name, t->name))
                return ko_ld_fail_at(L, n, key, KO_ERR_INPUT,
                                     "trial name '%s' (the file's base "
                                     "name) repeats simulate.trials[%zu]; "
                                     "each trial writes DIR/NAME.csv",
                                     t->name, j);
        ko_trial_raw raw;
        st = ko_trial_read(t->path, o, time_given, &raw, msg, sizeof msg);
        if (st == KO_OK) {
            char pm[512];
            st = ko_trial_process(o, &raw, t, pm, sizeof pm);
            if (st == KO_ERR_INPUT)
                snprintf(msg, sizeof msg, "%s: %s", t->path, pm);
        }
        ko_trial_raw_free(&raw);
        d->ntrials = i + 1;
        for (size_t k = 0; st == KO_OK && k < t->n; k++)
            if (!(t->ch[KO_CH_FQ][k] > 0.0)) {
                snprintf(msg, sizeof msg,
                         "%s: sample %zu (kept frame %zu): filtered, "
                         "calibrated Fq = %g N; the model needs a pulling "
                         "quadriceps (> 0) at every kept frame",
                         t->path, t->sample[k] + 1, k + 1, t->ch[KO_CH_FQ][k]);
                st = KO_ERR_INPUT;
            }
        if (st == KO_ERR_NOMEM)
            return st;
        if (st != KO_OK)
            return ko_ld_fail_at(L, n, key, st == KO_ERR_IO ? KO_ERR_IO
                                                            : KO_ERR_INPUT,
                                 "%s", msg);
    }
    return KO_OK;
}
