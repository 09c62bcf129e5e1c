/* Torczon's multi-directional search (MDS).
 *
 * References:
 *   J. E. Dennis, Jr. and V. Torczon, "Direct search methods on parallel
 *   machines", SIAM J. Optim. 1 (1991) 448-474: the algorithm and its
 *   parallel (batch, speculative) evaluation.
 *   V. Torczon, "On the convergence of the multidirectional search
 *   algorithm", SIAM J. Optim. 1 (1991) 123-145: reflect / expand /
 *   contract about the best vertex, accept the reflection or expansion only
 *   on strict decrease, contract otherwise; convergence on the lattice.
 *
 * Layout: v0 is kept in row 0 of the simplex; rows 1..n are the other
 * vertices, an unordered set. The trial points of an iteration are the
 * blocks R (reflection), E (expansion) and C (contraction), contiguous, so
 * that the speculative mode hands all 3n points to the callback at once.
 * Nothing is allocated once the loop runs: every buffer is carved out of the
 * caller's workspace.
 *
 * Torczon's points lie on a lattice, and the search comes back to some of
 * them: once a reflection is kept, the next reflection of the old best
 * vertex is the expansion point just evaluated; once a contraction moves
 * the best vertex, the next reflection of the old one is a vertex of the
 * simplex before. With opt->reuse the last MDS_MEMO_PER_VERTEX * (n + 1)
 * points evaluated are remembered (the memo), and a point equal to one of
 * them bit for bit takes its value instead of a place in the batch.
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "util.h"

const char *ht_mds_stop_name(ht_mds_stop s)
{
    switch (s) {
    case HT_MDS_STOP_NONE: return "none";
    case HT_MDS_STOP_TARGET: return "target";
    case HT_MDS_STOP_SIZE: return "size";
    case HT_MDS_STOP_F_SPREAD: return "f_spread";
    case HT_MDS_STOP_MAX_ITERATIONS: return "max_iterations";
    case HT_MDS_STOP_MAX_EVALUATIONS: return "max_evaluations";
    }
    return "unknown";
}

void ht_mds_options_default(ht_mds_options *opt)
{
    if (!opt)
        return;
    memset(opt, 0, sizeof *opt);
    opt->mode = HT_MDS_SEQUENTIAL;
    opt->bounds = HT_MDS_BARRIER;
    opt->size_tol = 1e-8;
    opt->f_tol = 0.0;
    opt->f_target = -HUGE_VAL;
    opt->max_iterations = 0;
    opt->max_evaluations = 0;
    opt->max_restarts = 0;
    opt->mu = 2.0;
    opt->theta = 0.5;
    opt->reuse = 1;
}

/* a * b, or 0 with *ovf set when it overflows. */
static size_t mds_mul(size_t a, size_t b, int *ovf)
{
    if (a != 0 && b > SIZE_MAX / a) {
        *ovf = 1;
        return 0;
    }
    return a * b;
}

static size_t mds_add(size_t a, size_t b, int *ovf)
{
    if (b > SIZE_MAX - a) {
        *ovf = 1;
        return 0;
    }
    return a + b;
}

/* Workspace, in doubles unless said otherwise:
 *   V   (n+1) x n   simplex, v0 in row 0
 *   fV  n+1
 *   T   3n x n      trial blocks R, E, C
 *   fT  3n
 *   B   m x n       feasible points gathered for the callback (barrier mode),
 *                   m = n + 1 (sequential) or 3n (speculative); also the matrix
 *                   of the degeneracy test of a caller's simplex (n x n)
 *   fB  m
 *   xb  n           best point ever evaluated
 *   W   n x n       edges of the start simplex, for restarts
 *   MX  c x n       the memo's points (c = MDS_MEMO_PER_VERTEX * (n + 1)
 *                   with opt->reuse, else 0), a ring
 *   MF  c           their values
 *   MH  c uint64    their hashes
 *   BH  m uint64    the hashes of a batch's points
 *   idx m size_t    where each gathered point came from */
#define MDS_MEMO_PER_VERTEX 4

static size_t mds_memo_cap(size_t n, const ht_mds_options *opt, int *ovf)
{
    return opt->reuse ? mds_mul(MDS_MEMO_PER_VERTEX, mds_add(n, 1, ovf), ovf) : 0;
}

static size_t mds_batch_cap(size_t n, ht_mds_mode mode, int *ovf)
{
    /* the largest batch: the start simplex (n + 1) or the 3n of a
     * speculative iteration */
    return mode == HT_MDS_SPECULATIVE ? mds_mul(3, n, ovf) : mds_add(n, 1, ovf);
}

size_t ht_mds_workspace_size(size_t n, const ht_mds_options *opt)
{
    ht_mds_options def;
    if (!opt) {
        ht_mds_options_default(&def);
        opt = &def;
    }
    if (n == 0)
        return 0;
    int ovf = 0;
    size_t n1 = mds_add(n, 1, &ovf);
    size_t n3 = mds_mul(3, n, &ovf);
    size_t m = mds_batch_cap(n, opt->mode, &ovf);
    size_t d = mds_mul(n1, n, &ovf);                 /* V  */
    d = mds_add(d, n1, &ovf);                        /* fV */
    d = mds_add(d, mds_mul(n3, n, &ovf), &ovf);      /* T  */
    d = mds_add(d, n3, &ovf);                        /* fT */
    d = mds_add(d, mds_mul(m, n, &ovf), &ovf);       /* B  */
    d = mds_add(d, m, &ovf);                         /* fB */
    d = mds_add(d, n, &ovf);                         /* xb */
    d = mds_add(d, mds_mul(n, n, &ovf), &ovf);       /* W  */
    size_t c = mds_memo_cap(n, opt, &ovf);
    d = mds_add(d, mds_mul(c, mds_add(n, 1, &ovf), &ovf), &ovf); /* MX, MF */
    size_t bytes = mds_mul(d, sizeof(double), &ovf);
    bytes = mds_add(bytes, mds_mul(mds_add(c, m, &ovf), sizeof(uint64_t), &ovf), &ovf);
    bytes = mds_add(bytes, mds_mul(m, sizeof(size_t), &ovf), &ovf);
    return ovf ? 0 : bytes;
}

/* State of one call; lives on the caller's stack, buffers in the workspace. */
typedef struct mds_run {
    const ht_mds_problem *prob;
    const ht_mds_options *opt;
    size_t n;
    double *V, *fV, *T, *fT, *B, *fB, *xb, *W, *MX, *MF;
    uint64_t *MH, *BH;
    size_t *idx;
    double f_best;
    int have_best;
    size_t evals, batches, reused;
    size_t memo_cap, memo_len, memo_next; /* the memo's ring */
} mds_run;

static void mds_carve(mds_run *r, void *work)
{
    size_t n = r->n;
    int ovf = 0;
    size_t m = mds_batch_cap(n, r->opt->mode, &ovf);
    double *p = work;
    r->V = p;
    p += (n + 1) * n;
    r->fV = p;
    p += n + 1;
    r->T = p;
    p += 3 * n * n;
    r->fT = p;
    p += 3 * n;
    r->B = p;
    p += m * n;
    r->fB = p;
    p += m;
    r->xb = p;
    p += n;
    r->W = p;
    p += n * n;
    r->memo_cap = mds_memo_cap(n, r->opt, &ovf);
    r->MX = p;
    p += r->memo_cap * n;
    r->MF = p;
    p += r->memo_cap;
    uint64_t *q = (uint64_t *)(void *)p;
    r->MH = q;
    q += r->memo_cap;
    r->BH = q;
    q += m;
    r->idx = (size_t *)(void *)q;
}

static int mds_has_bounds(const ht_mds_problem *p)
{
    return p->lower != NULL;
}

/* Inside the box (and finite), for the barrier. */
static int mds_inside(const mds_run *r, const double *x)
{
    const double *lo = r->prob->lower, *hi = r->prob->upper;
    for (size_t j = 0; j < r->n; j++) {
        if (!isfinite(x[j]))
            return 0;
        if (lo && (x[j] < lo[j] || x[j] > hi[j]))
            return 0;
    }
    return 1;
}

static void mds_project(const mds_run *r, double *x)
{
    const double *lo = r->prob->lower, *hi = r->prob->upper;
    for (size_t j = 0; j < r->n; j++) {
        if (x[j] < lo[j])
            x[j] = lo[j];
        else if (x[j] > hi[j])
            x[j] = hi[j];
    }
}

enum { MDS_EVAL_OK = 0, MDS_EVAL_BUDGET = 1, MDS_EVAL_CALLBACK = 2 };

/* FNV-1a over the point's 64-bit words: a filter before the memo's memcmp. */
static uint64_t mds_hash(const double *x, size_t n)
{
    uint64_t h = 14695981039346656037u;
    for (size_t j = 0; j < n; j++) {
        uint64_t w;
        memcpy(&w, &x[j], sizeof w);
        h = (h ^ w) * 1099511628211u;
    }
    return h;
}

/* The memo's value of x (hash h) into *f: 1 when x is there bit for bit. */
static int mds_memo_find(const mds_run *r, const double *x, uint64_t h, double *f)
{
    const size_t n = r->n;
    for (size_t i = 0; i < r->memo_len; i++)
        if (r->MH[i] == h && memcmp(r->MX + i * n, x, n * sizeof(double)) == 0) {
            *f = r->MF[i];
            return 1;
        }
    return 0;
}

/* x (hash h) and its value f into the memo, over its oldest entry when full. */
static void mds_memo_put(mds_run *r, const double *x, uint64_t h, double f)
{
    const size_t i = r->memo_next;
    memcpy(r->MX + i * r->n, x, r->n * sizeof(double));
    r->MF[i] = f;
    r->MH[i] = h;
    r->memo_next = (i + 1) % r->memo_cap;
    if (r->memo_len < r->memo_cap)
        r->memo_len++;
}

/* Evaluates the k points pts (k x n) into f. Infeasible points (outside the
 * box in barrier mode, non-finite coordinates) get +inf without reaching the
 * callback; in projection mode points are first moved onto the box, in
 * place. A feasible point that the memo holds (opt->reuse) takes its value
 * from there, and only the others reach the callback. Returns
 * MDS_EVAL_BUDGET, without evaluating anything, when the feasible points
 * would take the count (evaluated and reused) past max_evaluations. */
static int mds_eval(mds_run *r, double *pts, size_t k, double *f)
{
    const size_t n = r->n;
    const ht_mds_problem *p = r->prob;
    const int project = mds_has_bounds(p) && r->opt->bounds == HT_MDS_PROJECT;
    size_t m = 0, known = 0;
    for (size_t i = 0; i < k; i++) {
        double *x = pts + i * n;
        if (project)
            mds_project(r, x);
        if (!mds_inside(r, x)) {
            f[i] = HUGE_VAL;
            continue;
        }
        if (r->memo_cap) {
            r->BH[i] = mds_hash(x, n);
            if (mds_memo_find(r, x, r->BH[i], &f[i])) {
                known++;
                continue;
            }
        }
        r->idx[m++] = i;
    }
    /* the budget counts the memo's points too: reuse changes what the
     * callback is asked, not the search */
    size_t maxe = r->opt->max_evaluations;
    if (maxe && m + known > maxe - (r->evals + r->reused))
        return MDS_EVAL_BUDGET;
    r->reused += known;
    if (m > 0) {
        int rc;
        r->batches++;
        r->evals += m;
        if (m == k) {
            rc = p->fn(p->user, pts, k, n, f);
        } else {
            for (size_t i = 0; i < m; i++)
                memcpy(r->B + i * n, pts + r->idx[i] * n, n * sizeof(double));
            rc = p->fn(p->user, r->B, m, n, r->fB);
            for (size_t i = 0; i < m; i++)
                f[r->idx[i]] = r->fB[i];
        }
        if (rc != 0)
            return MDS_EVAL_CALLBACK;
    }
    for (size_t i = 0; i < k; i++) {
        if (!isfinite(f[i]))
            f[i] = HUGE_VAL;
        /* Best ever: only finite values, the first one wins ties. */
        if (f[i] < HUGE_VAL && (!r->have_best || f[i] < r->f_best)) {
            r->f_best = f[i];
            r->have_best = 1;
            memcpy(r->xb, pts + i * n, n * sizeof(double));
        }
    }
    /* the callback's values (non-finite ones now +inf) into the memo */
    for (size_t i = 0; i < m && r->memo_cap; i++)
        mds_memo_put(r, pts + r->idx[i] * n, r->BH[r->idx[i]], f[r->idx[i]]);
    return MDS_EVAL_OK;
}

/* Moves the best vertex to row 0; v0 stays on ties (it is row 0). */
static void mds_pivot(mds_run *r)
{
    const size_t n = r->n;
    size_t b = ht_argmin(r->fV, n + 1);
    if (b == 0)
        return;
    double *a = r->V, *c = r->V + b * n;
    for (size_t j = 0; j < n; j++) {
        double t = a[j];
        a[j] = c[j];
        c[j] = t;
    }
    double t = r->fV[0];
    r->fV[0] = r->fV[b];
    r->fV[b] = t;
}

static ht_status mds_check_options(const ht_mds_options *o, size_t n, char *err,
                                   size_t err_len)
{
    if (o->mode != HT_MDS_SEQUENTIAL && o->mode != HT_MDS_SPECULATIVE)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "mds: opt->mode is %d, not a ht_mds_mode", (int)o->mode);
    if (o->bounds != HT_MDS_BARRIER && o->bounds != HT_MDS_PROJECT)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "mds: opt->bounds is %d, not a ht_mds_bounds", (int)o->bounds);
    if (!(o->size_tol >= 0.0) || !isfinite(o->size_tol))
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "mds: opt->size_tol is %g, must be finite and >= 0",
                       o->size_tol);
    if (!(o->f_tol >= 0.0) || !isfinite(o->f_tol))
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "mds: opt->f_tol is %g, must be finite and >= 0", o->f_tol);
    if (isnan(o->f_target))
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "mds: opt->f_target is NaN");
    if (!(o->mu > 1.0) || !isfinite(o->mu))
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "mds: opt->mu is %g, must be finite and > 1", o->mu);
    if (!(o->theta > 0.0 && o->theta < 1.0))
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "mds: opt->theta is %g, must be in (0, 1)", o->theta);
    if (o->max_evaluations != 0 && o->max_evaluations < n + 1)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "mds: opt->max_evaluations is %zu, less than the %zu "
                       "vertices of the start simplex",
                       o->max_evaluations, n + 1);
    return HT_OK;
}

/* Checks the problem, options and workspace common to both entry points. */
static ht_status mds_check_common(const ht_mds_problem *prob, const ht_mds_options *opt,
                                  void *work, size_t work_size, const double *x_best,
                                  char *err, size_t err_len)
{
    if (!prob)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "mds: prob is NULL");
    if (prob->n == 0)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "mds: prob->n is 0");
    if (!prob->fn)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "mds: prob->fn (the callback) is NULL");
    if (!x_best)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "mds: x_best is NULL");
    if ((prob->lower == NULL) != (prob->upper == NULL))
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "mds: prob->%s is NULL but prob->%s is not; give both "
                       "bounds or neither",
                       prob->lower ? "upper" : "lower", prob->lower ? "lower" : "upper");
    if (prob->lower) {
        for (size_t j = 0; j < prob->n; j++) {
            double lo = prob->lower[j], hi = prob->upper[j];
            if (isnan(lo) || isnan(hi))
                return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                               "mds: bound %zu is NaN", j);
            if (lo > hi)
                return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                               "mds: lower[%zu] = %g > upper[%zu] = %g", j, lo, j, hi);
            if (lo == HUGE_VAL || hi == -HUGE_VAL)
                return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                               "mds: bound %zu leaves no finite point", j);
        }
    }
    ht_status s = mds_check_options(opt, prob->n, err, err_len);
    if (s != HT_OK)
        return s;
    size_t need = ht_mds_workspace_size(prob->n, opt);
    if (need == 0)
        return ht_fail(err, err_len, HT_ERR_SIZE,
                       "mds: the workspace for n = %zu overflows size_t", prob->n);
    if (work) {
        if (work_size < need)
            return ht_fail(err, err_len, HT_ERR_SIZE,
                           "mds: work_size is %zu bytes, n = %zu needs %zu",
                           work_size, prob->n, need);
        if ((uintptr_t)work % _Alignof(double) != 0)
            return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                           "mds: work is not aligned for double");
    }
    return HT_OK;
}

/* mu^ne * theta^nc, the simplex size relative to the start. For the
 * paper's mu = 2, theta = 1/2 it is exactly 2^(ne - nc), from the integer
 * counts; in general exp() of the log, which neither overflows nor
 * underflows halfway as the product of two pow()s would (2^16753 * 2^-16789
 * is inf * 0 in doubles, and such counts do occur on Rosenbrock). */
static double mds_size_rel(const ht_mds_options *o, size_t ne, size_t nc)
{
    if (o->mu == 2.0 && o->theta == 0.5) {
        double d = (double)ne - (double)nc;
        if (d > 4096.0)
            return HUGE_VAL;
        if (d < -4096.0)
            return 0.0;
        return ldexp(1.0, (int)d);
    }
    return exp((double)ne * log(o->mu) + (double)nc * log(o->theta));
}

/* Counts of one call; the size test uses those since the last (re)start. */
typedef struct mds_counts {
    size_t it, ne, nc, seg_ne, seg_nc, restarts;
} mds_counts;

static void mds_fill_result(const mds_run *r, const mds_counts *k, ht_mds_stop stop,
                            double *x_best, ht_mds_result *res)
{
    if (r->have_best)
        memcpy(x_best, r->xb, r->n * sizeof(double));
    if (!res)
        return;
    res->f_best = r->have_best ? r->f_best : HUGE_VAL;
    res->iterations = k->it;
    res->evaluations = r->evals;
    res->reused = r->reused;
    res->batches = r->batches;
    res->expansions = k->ne;
    res->contractions = k->nc;
    res->restarts = k->restarts;
    res->size_rel = mds_size_rel(r->opt, k->seg_ne, k->seg_nc);
    res->stop = stop;
}

/* x + w, or x - w when x + w is outside the box and x - w inside: the rule
 * of the start simplex, used again for restarts. */
static void mds_vertex(const mds_run *r, const double *x, const double *w, double *v)
{
    const size_t n = r->n;
    for (size_t j = 0; j < n; j++)
        v[j] = x[j] + w[j];
    if (!mds_has_bounds(r->prob) || mds_inside(r, v))
        return;
    for (size_t j = 0; j < n; j++)
        v[j] = x[j] - w[j];
    if (mds_inside(r, v))
        return;
    for (size_t j = 0; j < n; j++)
        v[j] = x[j] + w[j];
}

/* The search proper, from the simplex already in r->V (rows 0..n) and its
 * edges in r->W. */
static ht_status mds_loop(mds_run *r, double *x_best, ht_mds_result *res, char *err,
                          size_t err_len)
{
    const size_t n = r->n;
    const ht_mds_options *o = r->opt;
    const double mu = o->mu, theta = o->theta;
    double *R = r->T, *E = r->T + n * n, *C = r->T + 2 * n * n;
    double *fR = r->fT, *fE = r->fT + n, *fC = r->fT + 2 * n;
    mds_counts k;
    ht_mds_stop stop = HT_MDS_STOP_NONE;
    int rc;

    memset(&k, 0, sizeof k);
    if (res)
        memset(res, 0, sizeof *res);
    r->evals = r->batches = r->reused = 0;
    r->memo_len = r->memo_next = 0;
    r->have_best = 0;
    r->f_best = HUGE_VAL;

    rc = mds_eval(r, r->V, n + 1, r->fV);
    if (rc == MDS_EVAL_CALLBACK)
        goto callback_failed;
    /* max_evaluations >= n + 1 was checked, so the budget cannot stop this. */
    if (!r->have_best) {
        mds_fill_result(r, &k, HT_MDS_STOP_NONE, x_best, res);
        return ht_fail(err, err_len, HT_ERR_INFEASIBLE,
                       "mds: no vertex of the start simplex has a finite value");
    }
    mds_pivot(r);
    double f_seg_start = r->f_best;

    for (;;) {
        double size_rel = mds_size_rel(o, k.seg_ne, k.seg_nc);
        double fmax = r->fV[0];
        for (size_t i = 1; i <= n; i++)
            if (r->fV[i] > fmax)
                fmax = r->fV[i];
        stop = HT_MDS_STOP_NONE;
        if (r->f_best <= o->f_target)
            stop = HT_MDS_STOP_TARGET;
        else if (size_rel <= o->size_tol)
            stop = HT_MDS_STOP_SIZE;
        else if (o->f_tol > 0.0 && fmax - r->fV[0] <= o->f_tol)
            stop = HT_MDS_STOP_F_SPREAD;
        else if (o->max_iterations && k.it >= o->max_iterations)
            stop = HT_MDS_STOP_MAX_ITERATIONS;

        if ((stop == HT_MDS_STOP_SIZE || stop == HT_MDS_STOP_F_SPREAD) &&
            k.restarts < o->max_restarts && r->f_best < f_seg_start) {
            /* Restart from the best point with the start edges, as long as
             * the last (re)start made progress. */
            k.restarts++;
            k.seg_ne = k.seg_nc = 0;
            f_seg_start = r->f_best;
            memcpy(r->V, r->xb, n * sizeof(double));
            r->fV[0] = r->f_best;
            for (size_t i = 0; i < n; i++)
                mds_vertex(r, r->xb, r->W + i * n, r->V + (i + 1) * n);
            rc = mds_eval(r, r->V + n, n, r->fV + 1);
            if (rc != MDS_EVAL_OK)
                goto eval_stopped;
            mds_pivot(r);
            continue;
        }
        if (stop != HT_MDS_STOP_NONE)
            break;

        const double *v0 = r->V;
        for (size_t i = 0; i < n; i++) {
            const double *vi = r->V + (i + 1) * n;
            for (size_t j = 0; j < n; j++) {
                double d = vi[j] - v0[j];
                R[i * n + j] = v0[j] - d;
                E[i * n + j] = v0[j] - mu * d;
                C[i * n + j] = v0[j] + theta * d;
            }
        }

        int accept; /* 0 contract, 1 reflect, 2 expand */
        if (o->mode == HT_MDS_SPECULATIVE) {
            rc = mds_eval(r, R, 3 * n, fR);
            if (rc != MDS_EVAL_OK)
                goto eval_stopped;
            double br = fR[ht_argmin(fR, n)];
            if (br < r->fV[0])
                accept = fE[ht_argmin(fE, n)] < br ? 2 : 1;
            else
                accept = 0;
        } else {
            rc = mds_eval(r, R, n, fR);
            if (rc != MDS_EVAL_OK)
                goto eval_stopped;
            double br = fR[ht_argmin(fR, n)];
            if (br < r->fV[0]) {
                rc = mds_eval(r, E, n, fE);
                if (rc != MDS_EVAL_OK)
                    goto eval_stopped;
                accept = fE[ht_argmin(fE, n)] < br ? 2 : 1;
            } else {
                rc = mds_eval(r, C, n, fC);
                if (rc != MDS_EVAL_OK)
                    goto eval_stopped;
                accept = 0;
            }
        }

        const double *src = accept == 2 ? E : accept == 1 ? R : C;
        const double *fsrc = accept == 2 ? fE : accept == 1 ? fR : fC;
        memcpy(r->V + n, src, n * n * sizeof(double));
        memcpy(r->fV + 1, fsrc, n * sizeof(double));
        if (accept == 2) {
            k.ne++;
            k.seg_ne++;
        } else if (accept == 0) {
            k.nc++;
            k.seg_nc++;
        }
        k.it++;
        mds_pivot(r);
    }
    mds_fill_result(r, &k, stop, x_best, res);
    return HT_OK;

eval_stopped:
    if (rc == MDS_EVAL_BUDGET) {
        mds_fill_result(r, &k, HT_MDS_STOP_MAX_EVALUATIONS, x_best, res);
        return HT_OK;
    }
callback_failed:
    mds_fill_result(r, &k, HT_MDS_STOP_NONE, x_best, res);
    return ht_fail(err, err_len, HT_ERR_CALLBACK,
                   "mds: the callback returned non-zero (batch %zu, after %zu "
                   "evaluations)",
                   r->batches, r->evals);
}

/* Runs mds_loop() in the caller's workspace, or in one allocated for it. */
typedef ht_status (*mds_setup_fn)(mds_run *r, const void *arg, char *err,
                                  size_t err_len);

static ht_status mds_with_workspace(const ht_mds_problem *prob,
                                    const ht_mds_options *opt, void *work,
                                    double *x_best, ht_mds_result *res,
                                    mds_setup_fn setup, const void *arg, char *err,
                                    size_t err_len)
{
    void *own = NULL;
    if (!work) {
        own = malloc(ht_mds_workspace_size(prob->n, opt));
        if (!own)
            return ht_fail(err, err_len, HT_ERR_NO_MEMORY,
                           "mds: no memory for the workspace of n = %zu", prob->n);
        work = own;
    }
    mds_run r;
    memset(&r, 0, sizeof r);
    r.prob = prob;
    r.opt = opt;
    r.n = prob->n;
    mds_carve(&r, work);
    ht_status s = setup(&r, arg, err, err_len);
    if (s == HT_OK)
        s = mds_loop(&r, x_best, res, err, err_len);
    free(own);
    return s;
}

typedef struct mds_start_arg {
    const double *x0, *steps;
} mds_start_arg;

static ht_status mds_setup_right_angled(mds_run *r, const void *arg, char *err,
                                        size_t err_len)
{
    const mds_start_arg *a = arg;
    const size_t n = r->n;
    memset(r->W, 0, n * n * sizeof(double));
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(a->x0[i] + a->steps[i]))
            return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                           "mds: x0[%zu] + steps[%zu] overflows", i, i);
        r->W[i * n + i] = a->steps[i];
    }
    memcpy(r->V, a->x0, n * sizeof(double));
    for (size_t i = 0; i < n; i++)
        mds_vertex(r, a->x0, r->W + i * n, r->V + (i + 1) * n);
    return HT_OK;
}

ht_status ht_mds_minimize(const ht_mds_problem *prob, const double *x0,
                          const double *steps, const ht_mds_options *opt, void *work,
                          size_t work_size, double *x_best, ht_mds_result *res,
                          char *err, size_t err_len)
{
    ht_mds_options def;
    if (!opt) {
        ht_mds_options_default(&def);
        opt = &def;
    }
    ht_status s = mds_check_common(prob, opt, work, work_size, x_best, err, err_len);
    if (s != HT_OK)
        return s;
    const size_t n = prob->n;
    if (!x0)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "mds: x0 is NULL");
    if (!steps)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "mds: steps is NULL");
    for (size_t j = 0; j < n; j++) {
        if (!isfinite(x0[j]))
            return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                           "mds: x0[%zu] is %g, not finite", j, x0[j]);
        if (!isfinite(steps[j]) || steps[j] == 0.0)
            return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                           "mds: steps[%zu] is %g, must be finite and non-zero", j,
                           steps[j]);
        if (prob->lower && (x0[j] < prob->lower[j] || x0[j] > prob->upper[j]))
            return ht_fail(err, err_len, HT_ERR_INFEASIBLE,
                           "mds: x0[%zu] = %g is outside [%g, %g]", j, x0[j],
                           prob->lower[j], prob->upper[j]);
    }
    mds_start_arg a = {x0, steps};
    return mds_with_workspace(prob, opt, work, x_best, res, mds_setup_right_angled, &a,
                              err, err_len);
}

/* Rank test of the edges v_i - v_0: Gaussian elimination with partial
 * pivoting on the edges scaled to unit max-norm, in the B buffer (n x n fits
 * in it in either mode). */
static int mds_degenerate(mds_run *r, const double *S)
{
    const size_t n = r->n;
    double *M = r->B;
    for (size_t i = 0; i < n; i++) {
        double mx = 0.0;
        for (size_t j = 0; j < n; j++) {
            double d = S[(i + 1) * n + j] - S[j];
            M[i * n + j] = d;
            if (fabs(d) > mx)
                mx = fabs(d);
        }
        if (mx == 0.0)
            return 1;
        for (size_t j = 0; j < n; j++)
            M[i * n + j] /= mx;
    }
    const double tiny = 1e-12;
    for (size_t c = 0; c < n; c++) {
        size_t p = c;
        for (size_t i = c + 1; i < n; i++)
            if (fabs(M[i * n + c]) > fabs(M[p * n + c]))
                p = i;
        if (fabs(M[p * n + c]) <= tiny)
            return 1;
        if (p != c)
            for (size_t j = 0; j < n; j++) {
                double t = M[c * n + j];
                M[c * n + j] = M[p * n + j];
                M[p * n + j] = t;
            }
        for (size_t i = c + 1; i < n; i++) {
            double g = M[i * n + c] / M[c * n + c];
            for (size_t j = c; j < n; j++)
                M[i * n + j] -= g * M[c * n + j];
        }
    }
    return 0;
}

static ht_status mds_setup_simplex(mds_run *r, const void *arg, char *err,
                                   size_t err_len)
{
    const double *S = arg;
    if (mds_degenerate(r, S))
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "mds: the simplex is degenerate: its edges v_i - v_0 are "
                       "linearly dependent");
    memcpy(r->V, S, (r->n + 1) * r->n * sizeof(double));
    for (size_t i = 0; i < r->n; i++)
        for (size_t j = 0; j < r->n; j++)
            r->W[i * r->n + j] = S[(i + 1) * r->n + j] - S[j];
    return HT_OK;
}

ht_status ht_mds_minimize_simplex(const ht_mds_problem *prob, const double *simplex,
                                  const ht_mds_options *opt, void *work,
                                  size_t work_size, double *x_best,
                                  ht_mds_result *res, char *err, size_t err_len)
{
    ht_mds_options def;
    if (!opt) {
        ht_mds_options_default(&def);
        opt = &def;
    }
    ht_status s = mds_check_common(prob, opt, work, work_size, x_best, err, err_len);
    if (s != HT_OK)
        return s;
    const size_t n = prob->n;
    if (!simplex)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "mds: simplex is NULL");
    for (size_t i = 0; i <= n; i++)
        for (size_t j = 0; j < n; j++) {
            double x = simplex[i * n + j];
            if (!isfinite(x))
                return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                               "mds: simplex vertex %zu, coordinate %zu is %g, "
                               "not finite",
                               i, j, x);
            if (prob->lower && (x < prob->lower[j] || x > prob->upper[j]))
                return ht_fail(err, err_len, HT_ERR_INFEASIBLE,
                               "mds: simplex vertex %zu, coordinate %zu = %g is "
                               "outside [%g, %g]",
                               i, j, x, prob->lower[j], prob->upper[j]);
        }
    return mds_with_workspace(prob, opt, work, x_best, res, mds_setup_simplex, simplex,
                              err, err_len);
}
