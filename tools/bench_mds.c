/* httrack bench mds: Torczon's multi-directional search on the
 * More-Garbow-Hillstrom problems, as data-profile counts in the spirit of
 * More and Wild, "Benchmarking derivative-free optimization algorithms",
 * SIAM J. Optim. 20 (2009) 172-191: per problem, the evaluations (and
 * callback batches) until the first point with
 *     f <= f* + tau (f(x0) - f*),   tau = 1e-3 and 1e-6,
 * with f* the known minimum (stricter than More and Wild's best-found f_L).
 * tools/bench_mds.py runs this with --json and scipy's Nelder-Mead on the
 * same problems, starts and start simplices.
 *
 * The problem definitions repeat those of tests/test_mds.c (the test binary
 * and the CLI share no code); bench_mds.py evaluates f(x0) itself and checks
 * it against the "f0" printed here. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "mgh_problems.h"
#include "util.h" /* ht_now_s() */

#define BM_MAXN 20
#define BM_NTAU 2
static const double bm_taus[BM_NTAU] = {1e-3, 1e-6};

/* ---- More, Garbow and Hillstrom (1981) problems 1, 5, 7, 13, 14, 21, 22,
 * 26 ---- */

typedef enum { BM_START_ROSENBROCK, BM_START_POWELL, BM_START_LIST, BM_START_TRIG } bm_start;

typedef struct bm_problem {
    const char *name;
    size_t n;
    double (*f)(const double *, size_t);
    double fstar;
    bm_start start;
    double x0[4]; /* for BM_START_LIST */
} bm_problem;

/* f* = 0 for all but the trigonometric function, which has several minima
 * (f = 0 among them); from the standard start both our MDS and scipy's
 * least_squares reach the one at 2.79505612188e-5, the value used here. */
static const bm_problem bm_problems[] = {
    {"rosenbrock", 2, mgh_rosenbrock, 0.0, BM_START_ROSENBROCK, {0}},
    {"beale", 2, mgh_beale, 0.0, BM_START_LIST, {1.0, 1.0}},
    {"helical_valley", 3, mgh_helical, 0.0, BM_START_LIST, {-1.0, 0.0, 0.0}},
    {"powell_singular", 4, mgh_powell, 0.0, BM_START_POWELL, {0}},
    {"wood", 4, mgh_wood, 0.0, BM_START_LIST, {-3.0, -1.0, -3.0, -1.0}},
    {"ext_rosenbrock", 8, mgh_rosenbrock, 0.0, BM_START_ROSENBROCK, {0}},
    {"ext_rosenbrock", 20, mgh_rosenbrock, 0.0, BM_START_ROSENBROCK, {0}},
    {"ext_powell", 8, mgh_powell, 0.0, BM_START_POWELL, {0}},
    {"ext_powell", 20, mgh_powell, 0.0, BM_START_POWELL, {0}},
    {"trigonometric", 10, mgh_trigonometric, 2.7950561218799232e-05, BM_START_TRIG, {0}},
};
#define BM_NPROB (sizeof bm_problems / sizeof bm_problems[0])

static void bm_x0(const bm_problem *p, double *x)
{
    for (size_t i = 0; i < p->n; i++) {
        switch (p->start) {
        case BM_START_ROSENBROCK: x[i] = i % 2 ? 1.0 : -1.2; break;
        case BM_START_POWELL: {
            static const double b[4] = {3.0, -1.0, 0.0, 1.0};
            x[i] = b[i % 4];
            break;
        }
        case BM_START_LIST: x[i] = p->x0[i]; break;
        case BM_START_TRIG: x[i] = 1.0 / (double)p->n; break;
        }
    }
}

/* Steps of the right-angled start simplex: 10% of |x0_i|, at least 0.1. */
static void bm_steps(const double *x0, size_t n, double *steps)
{
    for (size_t i = 0; i < n; i++)
        steps[i] = 0.1 * (fabs(x0[i]) > 1.0 ? fabs(x0[i]) : 1.0);
}

/* Counts evaluations in callback order; records the first reaching each
 * level. */
typedef struct bm_ctx {
    const bm_problem *p;
    double level[BM_NTAU];
    size_t evals, batches;
    size_t hit_evals[BM_NTAU], hit_batches[BM_NTAU]; /* 0: not reached */
} bm_ctx;

static int bm_cb(void *user, const double *x, size_t k, size_t n, double *f)
{
    bm_ctx *c = user;
    c->batches++;
    for (size_t i = 0; i < k; i++) {
        f[i] = c->p->f(x + i * n, n);
        c->evals++;
        for (int t = 0; t < BM_NTAU; t++)
            if (!c->hit_evals[t] && f[i] <= c->level[t]) {
                c->hit_evals[t] = c->evals;
                c->hit_batches[t] = c->batches;
            }
    }
    return 0;
}

typedef struct bm_run {
    ht_mds_result res;
    size_t hit_evals[BM_NTAU], hit_batches[BM_NTAU];
    double seconds;
} bm_run;

static int bm_solve(const bm_problem *p, const double *x0, const double *steps,
                    double f0, ht_mds_mode mode, size_t budget, bm_run *out, char *err,
                    size_t err_len)
{
    bm_ctx c;
    memset(&c, 0, sizeof c);
    c.p = p;
    for (int t = 0; t < BM_NTAU; t++)
        c.level[t] = p->fstar + bm_taus[t] * (f0 - p->fstar);
    ht_mds_options o;
    ht_mds_options_default(&o);
    o.mode = mode;
    o.max_evaluations = budget;
    /* no early stop: the size test at 1e-8 still ends runs that have
     * converged */
    ht_mds_problem prob = {p->n, bm_cb, &c, NULL, NULL};
    double xb[BM_MAXN];
    double t0 = ht_now_s();
    ht_status s = ht_mds_minimize(&prob, x0, steps, &o, NULL, 0, xb, &out->res, err,
                                  err_len);
    out->seconds = ht_now_s() - t0;
    if (s != HT_OK)
        return -1;
    memcpy(out->hit_evals, c.hit_evals, sizeof c.hit_evals);
    memcpy(out->hit_batches, c.hit_batches, sizeof c.hit_batches);
    return 0;
}

static void bm_json_count(size_t v)
{
    if (v)
        printf("%zu", v);
    else
        printf("null");
}

static void bm_json_vec(const double *x, size_t n)
{
    printf("[");
    for (size_t i = 0; i < n; i++)
        printf("%s%.17g", i ? ", " : "", x[i]);
    printf("]");
}

static void bm_usage(FILE *f)
{
    fprintf(f,
            "usage: httrack bench mds [--json] [--budget K]\n\n"
            "Runs Torczon's multi-directional search (sequential and speculative\n"
            "modes) on the More-Garbow-Hillstrom problems from their standard\n"
            "starts (steps 0.1 max(|x0_i|, 1)) and prints the evaluations and\n"
            "callback batches to the first f <= f* + tau (f(x0) - f*), tau = 1e-3\n"
            "and 1e-6; '-' when not reached within the budget of K (n + 1)\n"
            "evaluations (default K = 20000).\n"
            "\n"
            "Example:\n"
            "  httrack bench mds --budget 2000\n"
            "  httrack bench mds --json > mds.json\n");
}

int bench_mds(int argc, char **argv)
{
    int json = 0, budget_k = 20000;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--json")) {
            json = 1;
        } else if (!strcmp(argv[i], "--budget") && i + 1 < argc) {
            if (cli_parse_int(argv[++i], &budget_k) != 0 || budget_k < 1)
                return cli_usage_error("bench mds", "--budget wants a positive integer, "
                                                    "got '%s'",
                                       argv[i]);
        } else if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
            bm_usage(stdout);
            return CLI_OK;
        } else {
            return cli_usage_error("bench mds", "unknown argument '%s'", argv[i]);
        }
    }

    if (json)
        printf("{\"bench\": \"mds\", \"budget_per_simplex\": %d, \"taus\": [%g, %g], "
               "\"step_rule\": \"0.1 max(|x0_i|, 1)\", \"problems\": [\n",
               budget_k, bm_taus[0], bm_taus[1]);
    else
        printf("%-16s %3s %9s | %-31s | %-31s\n%-16s %3s %9s | %15s %15s | %15s %15s\n",
               "problem", "n", "budget", "sequential: evals (batches)",
               "speculative: evals (batches)", "", "", "", "tau=1e-3", "tau=1e-6",
               "tau=1e-3", "tau=1e-6");

    for (size_t q = 0; q < BM_NPROB; q++) {
        const bm_problem *p = &bm_problems[q];
        double x0[BM_MAXN], steps[BM_MAXN];
        bm_x0(p, x0);
        bm_steps(x0, p->n, steps);
        double f0 = p->f(x0, p->n);
        size_t budget = (size_t)budget_k * (p->n + 1);
        bm_run run[2];
        char err[256];
        for (int m = 0; m < 2; m++)
            if (bm_solve(p, x0, steps, f0, m ? HT_MDS_SPECULATIVE : HT_MDS_SEQUENTIAL,
                         budget, &run[m], err, sizeof err) != 0)
                return cli_error("bench mds", "%s (n = %zu): %s", p->name, p->n, err);
        if (json) {
            printf("  {\"name\": \"%s\", \"n\": %zu, \"f0\": %.17g, \"fstar\": %.17g, "
                   "\"budget\": %zu,\n   \"x0\": ",
                   p->name, p->n, f0, p->fstar, budget);
            bm_json_vec(x0, p->n);
            printf(",\n   \"steps\": ");
            bm_json_vec(steps, p->n);
            printf(",\n   \"modes\": {");
            for (int m = 0; m < 2; m++) {
                const bm_run *r = &run[m];
                printf("%s\"%s\": {\"evals_to_tau\": [", m ? ", " : "",
                       m ? "speculative" : "sequential");
                for (int t = 0; t < BM_NTAU; t++) {
                    printf(t ? ", " : "");
                    bm_json_count(r->hit_evals[t]);
                }
                printf("], \"batches_to_tau\": [");
                for (int t = 0; t < BM_NTAU; t++) {
                    printf(t ? ", " : "");
                    bm_json_count(r->hit_batches[t]);
                }
                printf("], \"f_best\": %.17g, \"evaluations\": %zu, \"batches\": %zu, "
                       "\"iterations\": %zu, \"stop\": \"%s\", \"seconds\": %.6f}",
                       r->res.f_best, r->res.evaluations, r->res.batches,
                       r->res.iterations, ht_mds_stop_name(r->res.stop), r->seconds);
            }
            printf("}}%s\n", q + 1 < BM_NPROB ? "," : "");
        } else {
            printf("%-16s %3zu %9zu |", p->name, p->n, budget);
            for (int m = 0; m < 2; m++) {
                for (int t = 0; t < BM_NTAU; t++) {
                    char cell[40];
                    if (run[m].hit_evals[t])
                        snprintf(cell, sizeof cell, "%zu (%zu)", run[m].hit_evals[t],
                                 run[m].hit_batches[t]);
                    else
                        snprintf(cell, sizeof cell, "-");
                    printf(" %15s", cell);
                }
                printf(m ? "\n" : " |");
            }
        }
    }
    if (json)
        printf("]}\n");
    return CLI_OK;
}
