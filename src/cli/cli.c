/* cli.c - command dispatch, help, version and the option parser. */
#include "cli/cli.h"
#include "io/atomic.h"
#include "io/outdir.h"
#include "kneeopt/design.h"
#include "kneeopt/model.h"
#include "kneeopt/problem.h"
#include "kneeopt/status.h"
#include "kneeopt/version.h"

#include <errno.h>
#include <omp.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static const char usage_main[] =
    "Usage: kneeopt COMMAND [OPTIONS]\n"
    "\n"
    "Planar static-equilibrium knee models (a hinged total knee\n"
    "replacement and the natural knee of Yamaguchi & Zajac) for implant\n"
    "design: quadriceps leverage and patellofemoral contact force across\n"
    "the flexion range, sensitivity studies and Pareto design searches.\n"
    "\n"
    "Commands:\n"
    "  sweep PROBLEM      solve one flexion sweep; CSV of every frame\n"
    "  study PROBLEM      run the sensitivity study defined in the problem\n"
    "  evaluate DESIGN    one design of a design problem: objectives,\n"
    "                     constraint margins, feasibility\n"
    "  optimize DESIGN    search a design problem's space; Pareto front\n"
    "  simulate PROBLEM   the model driven by knee-simulator trials: predicted\n"
    "                     vs measured Fr, alpha, ma_pl and their RMSE\n"
    "  report DIR         an HTML report of a search or a study directory\n"
    "  animate PROBLEM    an HTML animation of one design in motion\n"
    "  help [TOPIC]       this text, a command's help, or a topic:\n"
    "                       problem  every key of a problem file\n"
    "                       reasons  the reasons a frame can fail\n"
    "\n"
    "Options:\n"
    "  -h, --help         show help (also after a command)\n"
    "  --version          print the version\n"
    "\n"
    "Exit status: 0 success; 1 the run finished but frames or cases failed\n"
    "or the design is infeasible, or a search found no feasible design (all\n"
    "output is still written, failures flagged), or an I/O failure; 2 a\n"
    "usage error, an invalid problem file or an output directory in use or\n"
    "holding another run; 130 a search stopped by Ctrl-C, SIGTERM or SIGHUP\n"
    "(outputs written, --resume continues).\n"
    "\n"
    "Examples:\n"
    "  kneeopt sweep problems/hinged_thesis.yaml --set hinge.x=2.69853 -o "
    "out.csv\n"
    "  kneeopt study problems/thesis_hinge_ap.yaml -o out/hinge_ap\n"
    "  kneeopt optimize problems/hinge_design.yaml -o out/search "
    "--budget 100000\n"
    "  kneeopt report out/search -o out/search/report.html\n"
    "  kneeopt animate problems/hinged_thesis.yaml -o knee.html\n";

static const char usage_report[] =
    "Usage: kneeopt report DIR [-o FILE.html] [--problem DESIGN_PROBLEM]\n"
    "                      [--quiet]\n"
    "\n"
    "Writes one self-contained HTML file (every script and style inside it;\n"
    "nothing is fetched, so it opens offline and can be mailed) about the\n"
    "output directory of `kneeopt optimize` or `kneeopt study`.\n"
    "\n"
    "For a search (run.json, pareto.csv; evaluations.csv when kept, else\n"
    "the store evaluations.bin, which every run has):\n"
    "  - the front in objective space with units, the nominal design\n"
    "    marked and labelled, a sample of the other feasible designs faint,\n"
    "    infeasible ones as crosses with a count per reason; hover a point\n"
    "    for its variables and objectives, click it to select it; with 3 or\n"
    "    more objectives a choice of the pair and a parallel-coordinates view;\n"
    "  - for the selected design ma_eff, Fr, Fpl and alpha against flexion\n"
    "    beside the nominal design's, failed frames and folds marked; its\n"
    "    variables against their bounds, the variables that sit on a bound\n"
    "    along the front called out; the knee in motion (as `animate`);\n"
    "  - the run: problem, algorithm, seed, evaluations, feasible share,\n"
    "    hypervolume, wall time, versions.\n"
    "Each Pareto design and the nominal are swept again with the problem\n"
    "file run.json names (looked up as written, then from DIR and its\n"
    "parents; --problem gives another): the curves and the animation come\n"
    "from that, and a design whose objectives differ from pareto.csv's is\n"
    "reported (the problem file changed since the run).\n"
    "Without evaluations.csv (a budget above 1000000, or --no-csv) the\n"
    "sample and the counts come from evaluations.bin, read in two streaming\n"
    "passes in bounded memory (progress on stderr for a long read); a\n"
    "sampler's designs are made again from their index as --resume does,\n"
    "and checked against pareto.csv's (if they differ, the bounds having\n"
    "changed since the run, they are left out and a warning says so).\n"
    "A last block cut short is the end of the store (a warning says so); a\n"
    "damaged block before it is exit status 2 naming the file, the block\n"
    "and its byte offset, and a store of another run than run.json's is\n"
    "exit status 2 saying what differs.\n"
    "For a study (summary.csv, case_NNN.csv): a selector over the cases\n"
    "(with their varied values) and the four curves of the selected case\n"
    "over the other cases' in grey.\n"
    "A `kneeopt simulate` directory (rmse.csv) is not reported yet: it is\n"
    "refused, and its TRIAL.svg plots show each trial.\n"
    "\n"
    "Options:\n"
    "  -o, --output FILE  the HTML file (default DIR/report.html); never\n"
    "                     one of DIR's other files nor the problem file\n"
    "  --problem FILE     the design problem of a search directory\n"
    "  -q, --quiet        no summary line, no progress\n"
    "\n"
    "Exit status 2 for a directory that is neither (naming what is\n"
    "missing), a damaged file (naming the file and line) or a problem file\n"
    "that cannot be found; 1 when the HTML cannot be written.\n"
    "See docs/report.md.\n";

static const char usage_animate[] =
    "Usage: kneeopt animate PROBLEM [--set KEY=VALUE]... -o FILE.html\n"
    "                       [--quiet]\n"
    "\n"
    "Writes one self-contained HTML file that shows the knee in motion:\n"
    "the femoral and patellar surfaces, the hinge, the quadriceps and\n"
    "patellar-ligament lines, the contact point and the three forces on\n"
    "the patella (Fq, Fpl, Fr, drawn to one scale), in the true geometry of\n"
    "the tibial frame, frame by frame (at most 91 frames, every failed\n"
    "frame kept), with play/pause, a flexion slider and the frame's\n"
    "numbers; failed frames and folds are marked, and the curves of ma_eff,\n"
    "Fr, Fpl and alpha are shown below.\n"
    "With a design problem, --set on a design variable (a key path or\n"
    "shape.NAME) sets that variable as in `kneeopt evaluate`, so a row of\n"
    "pareto.csv can be animated; other --set keys override the file.\n"
    "The natural knee is drawn as its model has it: the condyle and groove\n"
    "ellipses of the femur, the tibial plateau, the rectangular patella.\n"
    "\n"
    "Options:\n"
    "  --set KEY=VALUE    override a key of the problem (repeatable)\n"
    "  -o, --output FILE  the HTML file (required)\n"
    "  -q, --quiet        no summary line\n"
    "See docs/report.md.\n";

static const char usage_sweep[] =
    "Usage: kneeopt sweep PROBLEM [--set KEY=VALUE]... [-o FILE] [--plot SVG]\n"
    "                     [--exact] [--quiet]\n"
    "\n"
    "Solves the problem's model at every flexion angle from flexion.start\n"
    "to flexion.stop, each frame warm-started from the ones before, and\n"
    "writes one CSV row per frame:\n"
    "  theta, <unknowns>, <moment arms>, residual, iterations, converged,\n"
    "  reason, <more outputs>\n"
    "Failed frames are written too, with converged = 0 and the reason\n"
    "(`kneeopt help reasons`); the exit status is then 1.  The quadriceps\n"
    "force of each frame (column Fq) is quadriceps.force, or under a\n"
    "`load:` section a measured table's or the one a virtual Oxford rig\n"
    "needs (docs/loads.md).\n"
    "On a design problem (one with a `design:` section) a --set of a design\n"
    "variable (shape.NAME, or a key of design.variables) sweeps that design\n"
    "as `kneeopt evaluate` and `kneeopt optimize` do: the same first\n"
    "assembly and frames as the search's curves/ (its sweep stops at its\n"
    "first failed frame), so a row of pareto.csv given as --set KEY=VALUE...\n"
    "is swept and plotted exactly.\n"
    "\n"
    "Options:\n"
    "  --set KEY=VALUE    override a scalar of the problem file, e.g.\n"
    "                     --set hinge.x=2.69853 --set flexion.step=1\n"
    "                     (repeatable; checked like the file's own values),\n"
    "                     or set a design variable (shape.NAME=0.05)\n"
    "  -o, --output FILE  write the CSV to FILE (atomically) instead of\n"
    "                     standard output ('-' is standard output)\n"
    "  --plot SVG         also draw the forces, moment arms and patellar\n"
    "                     angle against flexion into SVG (failed frames are\n"
    "                     gaps, marked and shaded; the title names the --set\n"
    "                     values); a file: '-' is refused\n"
    "  --exact            every number with the digits that read back to the\n"
    "                     same double (up to 17; default 12 significant)\n"
    "  -q, --quiet        no summary line on standard error\n"
    "  -h, --help         this help\n";

static const char usage_evaluate[] =
    "Usage: kneeopt evaluate DESIGN_PROBLEM [--set KEY=VALUE]... [--json]\n"
    "                        [-o FILE] [--curves FILE] [--plot SVG]\n"
    "\n"
    "Evaluates one design of a design problem (a problem file with a\n"
    "`design:` section): one flexion sweep, its objectives, its constraint\n"
    "margins (>= 0 means the constraint holds), and whether it is feasible\n"
    "with the reason when it is not.  Design variables not given keep the\n"
    "problem's nominal values.  CSV (a header and one row) by default.\n"
    "Exit status 0 if the design is feasible, 1 if not (the output is\n"
    "still written), 2 on bad input.\n"
    "\n"
    "Options:\n"
    "  --set KEY=VALUE    a design variable (hinge.x=3.7, shape.NAME=0.05)\n"
    "                     or any other scalar of the problem file\n"
    "  --json             one JSON object instead of CSV\n"
    "  -o, --output FILE  write to FILE instead of standard output ('-' is\n"
    "                     standard output)\n"
    "  --curves FILE      also write the design's sweep (as `kneeopt sweep`)\n"
    "                     to FILE ('-' is refused: standard output has the\n"
    "                     evaluation)\n"
    "  --plot SVG         also draw the design's sweep (as `kneeopt sweep\n"
    "                     --plot`, titled with the --set values) into SVG\n"
    "  -q, --quiet        no notes (such as a value outside its design\n"
    "                     range) on standard error\n"
    "  -h, --help         this help\n";

static const char usage_optimize[] =
    "Usage: kneeopt optimize DESIGN_PROBLEM -o DIR [--algorithm NAME]\n"
    "         [--budget N] [--opt KEY=VALUE]... [--threads N] [--seed S]\n"
    "         [--resume [--truncate-damaged] | --force] [--csv | --no-csv]\n"
    "         [--no-curves] [--set KEY=VALUE]... [--progress | --quiet]\n"
    "\n"
    "Searches the design space of a design problem for its Pareto front:\n"
    "the feasible designs that no other beats on all objectives.  Either\n"
    "samples the variables' bounds (grid, lhs, sobol: --budget designs), or\n"
    "traces the front with an optimizer (nlopt:NAME, ipopt: at most\n"
    "--budget designs) that solves single-objective subproblems - each\n"
    "objective alone, then epsilon-constraint or Chebyshev subproblems\n"
    "aimed into the largest gaps of the front so far - on exact gradients\n"
    "through the equilibrium (docs/optimizers.md).  Every design any\n"
    "method evaluates is stored and enters the front.\n"
    "Writes into DIR (each file atomically, but for the two evaluations\n"
    "files, which grow batch by batch):\n"
    "  pareto.csv        a row per Pareto design: index, every design\n"
    "                    variable by key path, objectives, constraint margins\n"
    "  evaluations.bin   the record --resume continues from: every design's\n"
    "                    results bit for bit in checksummed blocks (about 38\n"
    "                    bytes a design on problems/hinge_design.yaml)\n"
    "  evaluations.csv   every design evaluated, feasible or not, with the\n"
    "                    reason (about 230 bytes a design: kept when the\n"
    "                    budget is at most 1000000, or with --csv)\n"
    "  run.json          status (running, interrupted, complete), process\n"
    "                    id and time of writing, problem, hash, options,\n"
    "                    counts (and how many were resumed from the store),\n"
    "                    infeasible designs per reason, wall time, rate and\n"
    "                    time left of this process, hypervolume and its\n"
    "                    reference point, version; for\n"
    "                    an optimizer also the subproblems solved, gradients\n"
    "                    computed and the subproblems' exit codes\n"
    "  front.svg         the front in its first two objectives (units on the\n"
    "                    axes), a faint sample of feasible designs, and the\n"
    "                    nominal design labelled (with two or more\n"
    "                    objectives; with three or more a projection: points\n"
    "                    and a note; docs/plots.md)\n"
    "  curves/           each Pareto design's sweep (design_INDEX.csv)\n"
    "`kneeopt report DIR` makes one HTML page of them (docs/report.md).\n"
    "A row of pareto.csv or evaluations.csv re-evaluates exactly with\n"
    "`kneeopt evaluate DESIGN_PROBLEM --set KEY=VALUE...`.  Results are\n"
    "identical for any thread count, and a resumed run ends as an\n"
    "uninterrupted one (an optimizer's interrupted round starts again).\n"
    "While it runs, pareto.csv, front.svg, curves/ and run.json are\n"
    "written after the first batch and then about once a minute (between\n"
    "batches; KNEEOPT_REFRESH_SECONDS sets another interval), so a night\n"
    "can be watched and reported on from its first batch.\n"
    "Ctrl-C, SIGTERM or SIGHUP (a dropped terminal) stops after the current\n"
    "batch (an optimizer's round in progress is dropped, and solved again by\n"
    "--resume), writes the front so far (exit status 130) and prints the\n"
    "command that continues, with every option the run's fingerprint checks\n"
    "(--algorithm, --budget, --seed; --opt and --set as given).  After a\n"
    "kill -9 run.json still says running; the next run into DIR marks it\n"
    "interrupted.  The summary counts the infeasible designs by reason; a\n"
    "search without a feasible design says so and exits with status 1.\n"
    "One run at a time per DIR: a run holds DIR/.kneeopt.lock while it\n"
    "lasts, and a second run (or a --resume of a live one) stops with exit\n"
    "status 2 naming the process that holds it.  Temporary files a killed\n"
    "run left (NAME.tmp.XXXXXX) are removed when the next run starts.\n"
    "\n"
    "Options:\n"
    "  -o, --output DIR   output directory (created if missing); required\n"
    "  -a, --algorithm    a sampler: grid (full factorial), lhs (Latin\n"
    "                     hypercube), sobol (Sobol sequence; the default);\n"
    "                     an NLopt method: nlopt:slsqp, nlopt:mma,\n"
    "                     nlopt:ccsaq (gradients), nlopt:cobyla, nlopt:bobyqa\n"
    "                     (derivative-free), nlopt:direct-l, nlopt:isres,\n"
    "                     nlopt:mlsl (global); or ipopt (epsilon\n"
    "                     continuation, warm-started).  Best front for the\n"
    "                     cost on the shipped problem: nlopt:slsqp\n"
    "  -n, --budget N     designs to evaluate (default 10000 for a sampler;\n"
    "                     for an optimizer at most this many, default 5000):\n"
    "                     a whole number, also as 1e6 or 2.5e5.  Samplers:\n"
    "                     lhs at most 10000000 (1e7), sobol at most\n"
    "                     4294967295 (2^32 - 1); grid at least 2^variables,\n"
    "                     and it runs the largest full grid n^variables <= N\n"
    "                     (a note says how many fewer)\n"
    "  --opt KEY=VALUE    an optimizer option (repeatable; the last wins):\n"
    "                     subproblems (32), per_round (8, NLopt), maxeval\n"
    "                     (designs a subproblem, 0 = the budget shared out),\n"
    "                     gradient (exact | differences), scalarization\n"
    "                     (epsilon | chebyshev; epsilon for two\n"
    "                     objectives), window (0.2) and pad (5): the\n"
    "                     per-frame rows kept, xtol_rel (1e-6), ftol_rel\n"
    "                     (0), fd_step (1e-6), min_gap (1e-3), population\n"
    "                     (ISRES); Ipopt: max_iter (100), tol (1e-6),\n"
    "                     warm_start (yes | no).  See docs/optimizers.md\n"
    "  -j, --threads N    worker threads (default: OMP_NUM_THREADS, else all\n"
    "                     cores): designs of a batch, NLopt subproblems of a\n"
    "                     round; Ipopt itself runs on one thread\n"
    "  --seed S           sample seed (default 1): LHS permutations, Sobol\n"
    "                     digital shift (0 = the plain sequence), the\n"
    "                     stochastic NLopt methods' generators\n"
    "  --resume           continue the run in DIR (same problem and options;\n"
    "                     comments and formatting of the problem file may\n"
    "                     differ)\n"
    "  --truncate-damaged with --resume: when the store is damaged before\n"
    "                     its end (exit 2 without it), keep the designs\n"
    "                     before the damage and evaluate the rest again\n"
    "  --force            replace the outputs of an earlier run in DIR (its\n"
    "                     store, pareto.csv, run.json, front.svg, curves/);\n"
    "                     without --resume or --force a DIR holding any of\n"
    "                     them is refused.  Other files in DIR are kept;\n"
    "                     a study's or simulation's DIR is always refused\n"
    "  --csv, --no-csv    keep evaluations.csv or not (default: kept up to\n"
    "                     a budget of 1000000); --resume --csv on a finished\n"
    "                     run writes it from the store\n"
    "  --no-curves        do not write curves/ (and remove the design files\n"
    "                     an earlier write of this run left there)\n"
    "  --set KEY=VALUE    override a scalar of the problem file (repeatable)\n"
    "  --progress         progress on standard error even when it is not a\n"
    "                     terminal (a line every 10 s)\n"
    "  -q, --quiet        no progress and no summary\n"
    "  -h, --help         this help\n"
    "\n"
    "On a cluster (the MPI build, ./setup.sh --mpi; docs/mpi.md):\n"
    "  mpirun -n N build-mpi/kneeopt optimize ... spreads the batches and an\n"
    "  NLopt round's subproblems over N ranks of --threads threads each;\n"
    "  rank 0 alone writes DIR, the results are the same bytes as one\n"
    "  process's, and after a lost rank the same job with --resume goes on.\n";

static const char usage_simulate[] =
    "Usage: kneeopt simulate PROBLEM -o DIR [--set KEY=VALUE]... [--threads N]\n"
    "                        [--no-plot] [--quiet]\n"
    "\n"
    "Drives the problem's model with the knee-simulator trials of its\n"
    "`simulate:` section (thesis sec. 3.3): every channel low-pass filtered\n"
    "without phase lag, the frames up to the first past simulate.stop_angle,\n"
    "every simulate.stride-th, Fq times simulate.calibration; each frame\n"
    "solved with its measured Fq, warm-started from the one before.  Prints\n"
    "the RMSE of predicted against measured Fr, alpha and ma_pl, mean and SD\n"
    "over the trials (the layout of the thesis's Table 5), and writes into\n"
    "DIR:\n"
    "  TRIAL.csv     a row per kept frame: sample, time, theta, Fq, measured,\n"
    "                predicted and error of Fr, alpha, ma_pl, Fpl, converged,\n"
    "                reason (failed frames are flagged and left out of the\n"
    "                RMSE)\n"
    "  TRIAL.svg     predicted and measured Fr, alpha, ma_pl against flexion\n"
    "  rmse.csv      a row per trial: frames, failed, the three RMSEs\n"
    "  summary.csv   a row per quantity: unit, RMSE mean and SD over trials\n"
    "  summary.json  the same, and the trials\n"
    "TRIAL is the trial file's base name.  Results are identical for any\n"
    "thread count.  DIR must be empty or an earlier simulation's; one run\n"
    "at a time per DIR.  See docs/simulate.md.\n"
    "\n"
    "Options:\n"
    "  -o, --output DIR   output directory (created if missing); required\n"
    "  --set KEY=VALUE    override a scalar of the problem file (repeatable)\n"
    "  -j, --threads N    worker threads, one trial each (default:\n"
    "                     OMP_NUM_THREADS, else all cores)\n"
    "  --no-plot          do not write the SVG plots\n"
    "  -q, --quiet        no summary line on standard error\n"
    "  -h, --help         this help\n"
    "\n"
    "Exit status: 0; 1 if any frame failed (all files still written); 2 a\n"
    "usage error or a bad problem or trial file (named with its line or\n"
    "variable).\n";

static const char usage_study[] =
    "Usage: kneeopt study PROBLEM -o DIR [--set KEY=VALUE]... [--threads N]\n"
    "                     [--no-plot] [--progress | --quiet]\n"
    "\n"
    "Runs the sensitivity study of the problem file's `study:` section: one\n"
    "or two keys varied over lists of values, a full sweep per combination,\n"
    "cases in parallel.  Writes into DIR:\n"
    "  summary.csv   a row per case: varied values, frames converged, Fr at\n"
    "                the first frame and its change from the nominal case\n"
    "                (%), Fr max and mean, ma_eff mean, max and peak angle,\n"
    "                the same for ma_eff_thesis\n"
    "  case_NNN.csv  every frame of case NNN, as `kneeopt sweep` writes it\n"
    "  curves.svg    Fr, ma_eff and ma_eff_thesis against flexion, a line\n"
    "                per case, the nominal case drawn thicker (more than 12\n"
    "                cases: coloured by the first study key, with a colour\n"
    "                bar instead of a legend; docs/plots.md)\n"
    "Results are identical for any thread count.  Every frame of every\n"
    "case is kept in memory, at most 2 GiB (some 7 million frames); a\n"
    "larger study is refused before it starts.  DIR must be empty or an\n"
    "earlier study's (then its files this study does not write, such as\n"
    "case files beyond its cases, are removed, and other files are kept);\n"
    "one run at a time per DIR, as for `kneeopt optimize`.\n"
    "\n"
    "Options:\n"
    "  -o, --output DIR   output directory (created if missing); required\n"
    "  --set KEY=VALUE    override a scalar of the problem file (repeatable)\n"
    "  -j, --threads N    worker threads (default: OMP_NUM_THREADS, else\n"
    "                     all cores)\n"
    "  --no-plot          do not write curves.svg\n"
    "  --progress         show progress on standard error even when it is\n"
    "                     not a terminal\n"
    "  -q, --quiet        no progress and no summary on standard error\n"
    "  -h, --help         this help\n"
    "\n"
    "On a cluster (the MPI build, ./setup.sh --mpi; docs/mpi.md):\n"
    "  mpirun -n N build-mpi/kneeopt study ... hands the cases out over N\n"
    "  ranks of --threads threads each; rank 0 alone writes DIR, the same\n"
    "  bytes as one process's (progress is then one line at the end).\n";

const char *ko_args_next(ko_args *a, const char *with_value)
{
    a->value = NULL;
    a->arg = NULL;
    a->opt = NULL;
    a->name[0] = '\0';
    a->opt_text[0] = '\0';
    if (a->i >= a->argc)
        return NULL;
    const char *s = a->argv[a->i++];
    a->arg = s;
    a->opt = s;
    if (a->only_positional || s[0] != '-' || s[1] == '\0') {
        a->value = s;
        return a->name; /* "" */
    }
    if (strcmp(s, "--") == 0) {
        a->only_positional = 1;
        return ko_args_next(a, with_value);
    }
    /* --name=value, --name value, -n value */
    const char *name = s + (s[1] == '-' ? 2 : 1);
    const char *eq = strchr(name, '=');
    size_t len = eq ? (size_t)(eq - name) : strlen(name);
    if (len >= sizeof a->name)
        len = sizeof a->name - 1;
    memcpy(a->name, name, len);
    a->name[len] = '\0';
    /* opt: the dashes and the name as written, without "=value" (else a
     * message "%s %s" of opt and value said "--threads=5000 5000") */
    snprintf(a->opt_text, sizeof a->opt_text, "%.*s%s",
             (int)(name - s), s, a->name);
    a->opt = a->opt_text;
    int takes = 0;
    for (const char *w = with_value; w && *w;) {
        size_t wl = strcspn(w, "|");
        if (wl == len && strncmp(w, name, len) == 0)
            takes = 1;
        w += wl + (w[wl] == '|');
    }
    if (eq)
        a->value = eq + 1; /* a flag given a value: the caller reports it */
    else if (takes && a->i < a->argc)
        a->value = a->argv[a->i++];
    return a->name;
}

/* A usage error's message after its prefix, and the hint: the exit
 * status of a usage error. */
static int usage_tail(FILE *err, const char *cmd, const char *fmt, va_list ap)
{
    vfprintf(err, fmt, ap);
    fprintf(err, "\nTry 'kneeopt %s%s--help' for more information.\n",
            cmd ? cmd : "", cmd ? " " : "");
    return KO_EXIT_USAGE;
}

int ko_cli_usage_error(FILE *err, const char *cmd, const char *fmt, ...)
{
    va_list ap;
    fprintf(err, "kneeopt: error: ");
    va_start(ap, fmt);
    int rc = usage_tail(err, cmd, fmt, ap);
    va_end(ap);
    return rc;
}

int ko_cli_value_error(FILE *err, const char *cmd, const char *opt,
                       const char *value, const char *fmt, ...)
{
    va_list ap;
    if (!value)
        fprintf(err, "kneeopt: error: %s (no value): ", opt);
    else
        fprintf(err, "kneeopt: error: %s %s: ", opt, *value ? value : "''");
    va_start(ap, fmt);
    int rc = usage_tail(err, cmd, fmt, ap);
    va_end(ap);
    return rc;
}

int ko_cli_common_opt(const ko_args *a, const char *o, ko_cli_common *c,
                      FILE *out, FILE *err)
{
    if (!*o) {
        if (c->problem) {
            c->exit = ko_cli_usage_error(err, c->cmd,
                                         "unexpected argument '%s'", a->value);
            return -1;
        }
        c->problem = a->value;
    } else if (!strcmp(o, "h") || !strcmp(o, "help")) {
        fputs(ko_cli_usage(c->cmd), out);
        c->exit = KO_EXIT_OK;
        return -1;
    } else if (!strcmp(o, "set")) {
        if (!a->value || !strchr(a->value, '=')) {
            c->exit = ko_cli_usage_error(err, c->cmd, "--set needs KEY=VALUE");
            return -1;
        }
        if (c->nsets == KO_CLI_MAX_SETS) {
            c->exit = ko_cli_usage_error(err, c->cmd, "too many --set");
            return -1;
        }
        c->sets[c->nsets++] = a->value;
    } else if (!strcmp(o, "o") || !strcmp(o, "output")) {
        if (!a->value) {
            c->exit =
                ko_cli_usage_error(err, c->cmd, "%s needs a value", a->opt);
            return -1;
        }
        c->output = a->value;
    } else if ((!strcmp(o, "q") || !strcmp(o, "quiet")) && !a->value) {
        c->quiet = 1;
    } else {
        return 0;
    }
    return 1;
}

int ko_cli_common_check(const ko_cli_common *c, int need_output,
                        const char *output_what, FILE *err)
{
    if (!c->problem)
        return ko_cli_usage_error(err, c->cmd, "no PROBLEM file given");
    if (need_output && !c->output)
        return ko_cli_usage_error(err, c->cmd, "no %s given (-o)", output_what);
    if (need_output && strcmp(c->output, "-") == 0)
        return ko_cli_usage_error(err, c->cmd, "-o -: standard output is no %s",
                                  output_what);
    return KO_EXIT_OK;
}

int ko_cli_load(FILE *err, const char *path, const char *const *sets,
                size_t nsets, int need_design, ko_problem **out)
{
    char msg[1024];
    int st = ko_problem_load(path, sets, nsets, out, msg, sizeof msg);
    if (st != KO_OK) {
        fprintf(err, "kneeopt: error: %s\n", msg);
        return st == KO_ERR_NOMEM ? KO_EXIT_FAILURE : KO_EXIT_USAGE;
    }
    if (need_design && !(*out)->design) {
        fprintf(err,
                "kneeopt: error: %s: no `design:` section; see "
                "`kneeopt help problem`\n",
                path);
        ko_problem_destroy(*out);
        *out = NULL;
        return KO_EXIT_USAGE;
    }
    return KO_EXIT_OK;
}

int ko_cli_refuse_problem_output(FILE *err, const char *cmd,
                                 const char *problem, const char *what,
                                 const char *path)
{
    struct stat sb;
    if (path && strcmp(path, "-") != 0 && stat(path, &sb) == 0 &&
        S_ISDIR(sb.st_mode))
        return ko_cli_usage_error(err, cmd,
                                  "%s %s is a directory; name a file (in it, "
                                  "for example %s/out)",
                                  what, path, path);
    if (!path || !ko_same_file(path, problem))
        return KO_EXIT_OK;
    return ko_cli_usage_error(err, cmd,
                              "%s %s is the problem file being read: it "
                              "would be overwritten; choose another file",
                              what, path);
}

int ko_cli_probe_output(FILE *err, const char *path)
{
    if (!path || !strcmp(path, "-"))
        return KO_EXIT_OK;
    /* A device or FIFO (/dev/null, /dev/stdout on a pipe, a named pipe)
     * is written in place (ko_afile_open): opening it now and closing it
     * again would hand a FIFO's reader an end of file, so that it exits
     * and the real write then blocks for ever.  Ask for write access
     * instead, which opens nothing. */
    struct stat sb;
    if (stat(path, &sb) == 0 && !S_ISREG(sb.st_mode) && !S_ISDIR(sb.st_mode)) {
        if (access(path, W_OK) != 0) {
            fprintf(err, "kneeopt: error: cannot open '%s' for writing: %s\n",
                    path, strerror(errno));
            return KO_EXIT_FAILURE;
        }
        return KO_EXIT_OK;
    }
    char msg[1024] = "";
    ko_afile *probe = NULL;
    if (ko_afile_open(path, &probe, msg, sizeof msg) != KO_OK) {
        fprintf(err, "kneeopt: error: %s\n", msg);
        return KO_EXIT_FAILURE;
    }
    ko_afile_abort(probe);
    return KO_EXIT_OK;
}

static const char *skip_dot_slash(const char *s)
{
    while (s[0] == '.' && s[1] == '/') {
        s += 2;
        while (*s == '/')
            s++;
    }
    return s;
}

int ko_cli_refuse_same_output(FILE *err, const char *cmd, const char *what_a,
                              const char *a, const char *what_b,
                              const char *b)
{
    if (!a || !b || !strcmp(a, "-") || !strcmp(b, "-"))
        return KO_EXIT_OK;
    if (strcmp(skip_dot_slash(a), skip_dot_slash(b)) != 0 &&
        !ko_same_file(a, b))
        return KO_EXIT_OK;
    return ko_cli_usage_error(err, cmd,
                              "%s %s and %s %s are the same file: one would "
                              "overwrite the other; name two files",
                              what_a, a, what_b, b);
}

int ko_cli_threads_value(FILE *err, const char *cmd, const char *opt,
                         const char *value, int *threads)
{
    char *end;
    long t = value ? strtol(value, &end, 10) : 0;
    if (!value || !*value || *end || t < 1 || t > 4096)
        return ko_cli_value_error(err, cmd, opt, value,
                                  "expected a whole number of threads "
                                  "from 1 to 4096");
    *threads = (int)t;
    return KO_EXIT_OK;
}

void ko_cli_note_threads(FILE *err, int threads, int quiet)
{
    int cores = omp_get_num_procs();
    if (quiet || threads <= cores)
        return;
    fprintf(err,
            "kneeopt: note: --threads %d is more than the %d cores this "
            "process may use: the extra threads only share them (the results "
            "are the same, the run is not faster)\n",
            threads, cores);
}

int ko_cli_show_progress(FILE *err, int forced, int quiet)
{
    if (quiet)
        return 0;
    if (forced)
        return 1;
    return isatty(fileno(err));
}

static void print_reasons(FILE *out)
{
    fprintf(out, "Reasons in the `reason` column of a frame:\n\n");
    for (int r = 0; r < KO_REASON_COUNT; r++)
        fprintf(out, "  %-24s %s\n", ko_reason_token(r), ko_reason_message(r));
    fprintf(out, "\nReasons in the `reason` column of a design "
                 "(evaluate, optimize):\n\n");
    for (int r = 0; r < KO_DREASON_COUNT; r++)
        fprintf(out, "  %-24s %s\n", ko_dreason_token(r),
                ko_dreason_message(r));
    fprintf(out, "\nA fold is a limit point of the equilibrium: followed "
                 "from the first frame,\nthe solution branch turns back "
                 "at an angle (the frame's fold_theta column)\nand no "
                 "nearby equilibrium continues it, so the patella must jump "
                 "to another\nbranch: a clunk.  A sweep jumps and goes on, "
                 "marking the first frame on the\nnew branch branch_jump; "
                 "a design is then infeasible unless its problem file\nsays "
                 "design.constraints.branch_jump: allowed.  See "
                 "docs/verdicts.md.\n");
}

static int help(const char *topic, FILE *out, FILE *err)
{
    if (!topic) {
        fputs(usage_main, out);
    } else if (strcmp(topic, "sweep") == 0 || strcmp(topic, "study") == 0 ||
               strcmp(topic, "evaluate") == 0 ||
               strcmp(topic, "optimize") == 0 ||
               strcmp(topic, "simulate") == 0 ||
               strcmp(topic, "report") == 0 || strcmp(topic, "animate") == 0) {
        fputs(ko_cli_usage(topic), out);
    } else if (strcmp(topic, "problem") == 0) {
        ko_problem_reference(out);
    } else if (strcmp(topic, "reasons") == 0) {
        print_reasons(out);
    } else {
        return ko_cli_usage_error(err, NULL,
                                  "no help topic '%s' (try: sweep, study, "
                                  "evaluate, optimize, simulate, report, "
                                  "animate, problem, reasons)",
                                  topic);
    }
    return KO_EXIT_OK;
}

const char *ko_cli_usage(const char *cmd)
{
    if (strcmp(cmd, "sweep") == 0)
        return usage_sweep;
    if (strcmp(cmd, "study") == 0)
        return usage_study;
    if (strcmp(cmd, "evaluate") == 0)
        return usage_evaluate;
    if (strcmp(cmd, "optimize") == 0)
        return usage_optimize;
    if (strcmp(cmd, "simulate") == 0)
        return usage_simulate;
    if (strcmp(cmd, "report") == 0)
        return usage_report;
    if (strcmp(cmd, "animate") == 0)
        return usage_animate;
    return usage_main;
}

static int dispatch(int argc, char *const *argv, FILE *out, FILE *err);

int ko_cli_main(int argc, char *const *argv, FILE *out, FILE *err)
{
    int rc = dispatch(argc, argv, out, err);
    /* Whatever went to standard output must have arrived: a full disk or
     * a closed pipe is a failure, not a silent loss. */
    if (fflush(out) != 0 || ferror(out)) {
        fprintf(err, "kneeopt: error: writing standard output failed\n");
        if (rc == KO_EXIT_OK)
            rc = KO_EXIT_FAILURE;
    }
    return rc;
}

static int dispatch(int argc, char *const *argv, FILE *out, FILE *err)
{
    if (argc < 2)
        return ko_cli_usage_error(err, NULL, "no command given");
    const char *cmd = argv[1];
    if (strcmp(cmd, "-h") == 0 || strcmp(cmd, "--help") == 0) {
        fputs(usage_main, out);
        return KO_EXIT_OK;
    }
    if (strcmp(cmd, "--version") == 0 || strcmp(cmd, "version") == 0) {
        fprintf(out, "kneeopt %s\n", KO_VERSION_STRING);
        return KO_EXIT_OK;
    }
    if (strcmp(cmd, "help") == 0)
        return help(argc > 2 ? argv[2] : NULL, out, err);
    if (strcmp(cmd, "sweep") == 0)
        return ko_cmd_sweep(argc - 1, argv + 1, out, err);
    if (strcmp(cmd, "study") == 0)
        return ko_cmd_study(argc - 1, argv + 1, out, err);
    if (strcmp(cmd, "evaluate") == 0)
        return ko_cmd_evaluate(argc - 1, argv + 1, out, err);
    if (strcmp(cmd, "optimize") == 0)
        return ko_cmd_optimize(argc - 1, argv + 1, out, err);
    if (strcmp(cmd, "simulate") == 0)
        return ko_cmd_simulate(argc - 1, argv + 1, out, err);
    if (strcmp(cmd, "report") == 0)
        return ko_cmd_report(argc - 1, argv + 1, out, err);
    if (strcmp(cmd, "animate") == 0)
        return ko_cmd_animate(argc - 1, argv + 1, out, err);
    return ko_cli_usage_error(err, NULL, "unknown command '%s'", cmd);
}
