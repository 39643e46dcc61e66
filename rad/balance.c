/* balance.c - raising form-factor rows that lose light to the clutter inside voxels.
 *
 * Why: the form factors see a patch's surroundings only through sample-to-sample rays
 * between patches. In a detailed model (columns, mouldings, furniture inside one 2-4 m
 * voxel) those rays are blocked by the patch's own clutter and its neighbours', and the light
 * that really lands on the blockers is dropped (F_ii = 0, and the blocker is not the patch
 * the ray aimed at). Rows then sum to much less than the fraction of the hemisphere that
 * really hits the scene (Sibenik: 0.47 against 0.65), and every bounce loses that light.
 *
 * What: each patch's closure c_i (the fraction of cosine-distributed rays from its samples
 * that hit any geometry) is measured with RAD__BALANCE_RAYS rays; its target row sum is
 * t_i = max(r_i, min(c_i - sigma_i, 1, RAD__BALANCE_GAIN r_i)), with r_i the row sum as
 * computed and sigma_i the binomial standard error (so sampling noise does not raise rows
 * that are right, and one badly sampled row cannot take over its neighbours). The symmetric
 * couplings K_ij = A_i F_ij are then scaled as d_i K_ij d_j by symmetric Sinkhorn iterations
 * d_i <- sqrt(d_i t_i / sum_j F_ij d_j) (over-relaxed) until the row sums are within
 * RAD__BALANCE_TOL of their targets on average (by area) and RAD__BALANCE_TOL_MAX each:
 * reciprocity A_i F_ij = A_j F_ji still holds, and the light goes where the patch's unblocked
 * rays already found its neighbours (no new couplings). Rows above 1 are scaled down
 * afterwards as before (rad/formfactor.c). */
#include "internal.h"

#include <math.h>
#include <string.h>

/* RAD__BALANCE_RAYS (internal.h): 512 gives sigma <= 0.022; Sibenik 1004 patches: 13.1 % with
 * 128 rays and 2 sigma, 12.8 % with 512 and 1 sigma, 12.7 % with 1024 and 0. */
#define RAD__BALANCE_SIGMAS 1.0
#define RAD__BALANCE_GAIN 4.0
/* The light is conserved to the mean; a few slowly converging rows (the iteration is linear,
 * and at 15 000 patches 400 sweeps did not bring every row to 1e-3) do not need more. */
#define RAD__BALANCE_TOL 1e-3
#define RAD__BALANCE_TOL_MAX 1e-2
#define RAD__BALANCE_SWEEPS 400u
/* After RAD__BALANCE_PLAIN plain sweeps, over-relaxed ones, d_i <- d_i (t_i / (d_i g_i))^(omega/2):
 * Sibenik at 4101 patches needs 66 sweeps with omega = 1.8 against 113 with plain sweeps only;
 * if the mean error ever grows, plain sweeps take over. */
#define RAD__BALANCE_OMEGA 1.8
#define RAD__BALANCE_PLAIN 8u
#define RAD__BALANCE_PI 3.14159265358979323846

typedef struct rad__bal_ctx {
    const rad__patches *p;
    rad_visibility_callback vis;
    float *F;         /* row i written only by the task that owns it */
    uint32_t n;
    float reach;      /* closure ray length: past the far side of the voxel grid */
    double *closure;  /* n: c_i */
    double *target;   /* n: t_i */
    double *d;        /* n: scale */
    double *g;        /* n: sum_j F_ij d_j */
} rad__bal_ctx;

static double rad__bal_radical2(uint32_t i)
{
    i = (i << 16) | (i >> 16);
    i = ((i & 0x55555555u) << 1) | ((i & 0xAAAAAAAAu) >> 1);
    i = ((i & 0x33333333u) << 2) | ((i & 0xCCCCCCCCu) >> 2);
    i = ((i & 0x0F0F0F0Fu) << 4) | ((i & 0xF0F0F0F0u) >> 4);
    i = ((i & 0x00FF00FFu) << 8) | ((i & 0xFF00FF00u) >> 8);
    return (double)i * (1.0 / 4294967296.0);
}

/* Closure of patches [begin, end): stratified over the samples by area and over the
 * cosine-weighted hemisphere (a Hammersley set rotated per patch). */
static void rad__bal_closure_task(void *vctx, size_t begin, size_t end)
{
    const rad__bal_ctx *c = (const rad__bal_ctx *)vctx;
    const rad__patches *p = c->p;
    float from[3 * RAD__BALANCE_RAYS], to[3 * RAD__BALANCE_RAYS];
    uint8_t blocked[RAD__BALANCE_RAYS];
    size_t i;
    for (i = begin; i < end; ++i) {
        uint32_t s0 = p->sample_begin[i], s1 = p->sample_begin[i + 1], s = s0, m, hits = 0;
        uint32_t h = rad__hash32((uint32_t)i * 2654435761u + 0x9e3779b9u);
        double rot1 = (double)(h & 0xFFFFu) / 65536.0, rot2 = (double)(h >> 16) / 65536.0;
        double area = 0.0, acc, cs;
        for (m = s0; m < s1; ++m) area += p->sample_area[m];
        if (s1 == s0 || !(area > 0.0)) {
            c->closure[i] = 0.0;
            continue;
        }
        acc = p->sample_area[s0];
        for (m = 0; m < RAD__BALANCE_RAYS; ++m) {
            double u = ((double)m + 0.5) / RAD__BALANCE_RAYS * area, u1, u2, r, phi, z;
            double t1[3], t2[3], dir[3];
            const float *x, *nf;
            double nn[3];
            int k;
            while (u > acc && s + 1 < s1) acc += p->sample_area[++s];
            x = p->sample_pos + 3 * (size_t)s;
            nf = p->sample_nrm + 3 * (size_t)s;
            nn[0] = nf[0];
            nn[1] = nf[1];
            nn[2] = nf[2];
            rad__frame(nn, t1, t2);
            u1 = rad__bal_radical2(m) + rot1;
            if (u1 >= 1.0) u1 -= 1.0;
            u2 = ((double)m + 0.5) / RAD__BALANCE_RAYS + rot2;
            if (u2 >= 1.0) u2 -= 1.0;
            r = sqrt(u1);
            phi = 2.0 * RAD__BALANCE_PI * u2;
            z = sqrt(1.0 - u1 > 0.0 ? 1.0 - u1 : 0.0);
            for (k = 0; k < 3; ++k) {
                dir[k] = r * cos(phi) * t1[k] + r * sin(phi) * t2[k] + z * nn[k];
                from[3 * m + k] = x[k];
                to[3 * m + k] = (float)((double)x[k] + (double)c->reach * dir[k]);
            }
        }
        c->vis.occluded(c->vis.user, RAD__BALANCE_RAYS, from, to, blocked);
        for (m = 0; m < RAD__BALANCE_RAYS; ++m) hits += blocked[m] != 0;
        cs = (double)hits / RAD__BALANCE_RAYS;
        c->closure[i] = cs;
    }
}

static void rad__bal_rowsum_task(void *vctx, size_t begin, size_t end)
{
    const rad__bal_ctx *c = (const rad__bal_ctx *)vctx;
    size_t i, j, n = c->n;
    for (i = begin; i < end; ++i) {
        const float *row = c->F + i * n;
        double s = 0.0;
        for (j = 0; j < n; ++j) s += (double)row[j] * c->d[j];
        c->g[i] = s;
    }
}

static void rad__bal_apply_task(void *vctx, size_t begin, size_t end)
{
    const rad__bal_ctx *c = (const rad__bal_ctx *)vctx;
    size_t i, j, n = c->n;
    for (i = begin; i < end; ++i) {
        float *row = c->F + i * n;
        double di = c->d[i];
        for (j = 0; j < n; ++j)
            if (row[j] != 0.0f) row[j] = (float)((double)row[j] * di * c->d[j]);
    }
}

rad_result rad__ff_balance(const rad_hooks *hooks, const rad__patches *p,
                           rad_visibility_callback vis, float *F, rad_progress_fn progress,
                           void *progress_user, double f0, double f1, rad__balance_stats *st,
                           uint64_t *rays)
{
    rad__bal_ctx c;
    rad_result res = RAD_OK;
    uint32_t n, i, sweep = 0;
    double area = 0.0, sum_c = 0.0, sum_r = 0.0, sum_t = 0.0, diag2 = 0.0;
    uint32_t raised = 0;
    int k;
    if (st) memset(st, 0, sizeof *st);
    if (!p || !F || !vis.occluded) return RAD_ERROR_INVALID_ARGUMENT;
    n = p->n;
    if (n == 0) return RAD_OK;
    memset(&c, 0, sizeof c);
    c.p = p;
    c.vis = vis;
    c.F = F;
    c.n = n;
    /* Past the voxel grid (which holds the whole scene) and the samples' own extent (patches
     * built without a grid). */
    {
        double lo[3], hi[3], s2 = 0.0;
        uint32_t m;
        for (k = 0; k < 3; ++k) {
            diag2 += (double)p->dims[k] * p->dims[k] * (double)p->h * p->h;
            lo[k] = hi[k] = p->sample_count ? p->sample_pos[k] : 0.0;
        }
        for (m = 0; m < p->sample_count; ++m)
            for (k = 0; k < 3; ++k) {
                double v = p->sample_pos[3 * (size_t)m + k];
                if (v < lo[k]) lo[k] = v;
                if (v > hi[k]) hi[k] = v;
            }
        for (k = 0; k < 3; ++k) s2 += (hi[k] - lo[k]) * (hi[k] - lo[k]);
        if (s2 > diag2) diag2 = s2;
        c.reach = (float)(1.01 * sqrt(diag2) + (double)p->h);
    }
    if (!(c.reach > 0.0f)) goto done; /* one point: nothing to measure */
    c.closure = (double *)rad__calloc(hooks, n, sizeof(double));
    c.target = (double *)rad__calloc(hooks, n, sizeof(double));
    c.d = (double *)rad__calloc(hooks, n, sizeof(double));
    c.g = (double *)rad__calloc(hooks, n, sizeof(double));
    if (!c.closure || !c.target || !c.d || !c.g) {
        res = RAD_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    rad__parallel_for(hooks, rad__bal_closure_task, &c, n);
    if (rays) *rays += (uint64_t)n * RAD__BALANCE_RAYS;
    for (i = 0; i < n; ++i) c.d[i] = 1.0;
    rad__parallel_for(hooks, rad__bal_rowsum_task, &c, n);
    for (i = 0; i < n; ++i) {
        double r = c.g[i], cl = c.closure[i], sg, t;
        double a = p->area[i];
        sg = sqrt(cl * (1.0 - cl) / RAD__BALANCE_RAYS);
        t = cl - RAD__BALANCE_SIGMAS * sg;
        if (t > 1.0) t = 1.0;
        if (t > RAD__BALANCE_GAIN * r) t = RAD__BALANCE_GAIN * r;
        if (!(t > r)) t = r; /* never lower a row here (rows above 1: formfactor.c) */
        else ++raised;
        c.target[i] = t;
        area += a;
        sum_c += a * cl;
        sum_r += a * r;
    }
    if (progress && progress("form_factors", f0 + 0.2 * (f1 - f0), progress_user)) {
        res = RAD_ERROR_CANCELLED;
        goto done;
    }
    if (raised) {
        double worst = 0.0, mean = 0.0, prev = HUGE_VAL, w = RAD__BALANCE_OMEGA, om;
        for (sweep = 0; sweep < RAD__BALANCE_SWEEPS; ++sweep) {
            double ea = 0.0, aa = 0.0;
            worst = 0.0;
            if (sweep) rad__parallel_for(hooks, rad__bal_rowsum_task, &c, n);
            for (i = 0; i < n; ++i) {
                double t = c.target[i], g = c.g[i], e;
                if (!(t > 0.0) || !(g > 0.0)) continue;
                e = fabs(c.d[i] * g / t - 1.0);
                if (e > worst) worst = e;
                ea += (double)p->area[i] * e;
                aa += (double)p->area[i];
            }
            mean = aa > 0.0 ? ea / aa : 0.0;
            if (mean < RAD__BALANCE_TOL && worst < RAD__BALANCE_TOL_MAX) break;
            /* plain sweeps first (they do the bulk), then over-relaxed ones for the slow tail;
             * if the mean error ever grows, plain sweeps to the end */
            if (mean > prev) w = 0.0;
            prev = mean;
            om = (sweep < RAD__BALANCE_PLAIN || w == 0.0) ? 1.0 : w;
            for (i = 0; i < n; ++i) {
                double t = c.target[i], g = c.g[i];
                if (t > 0.0 && g > 0.0)
                    c.d[i] = om == 1.0 ? sqrt(c.d[i] * t / g) : c.d[i] * pow(t / (c.d[i] * g), 0.5 * om);
            }
            if (progress && (sweep & 15u) == 15u &&
                progress("form_factors",
                         f0 + (f1 - f0) * (0.2 + 0.7 * (double)sweep / RAD__BALANCE_SWEEPS),
                         progress_user)) {
                res = RAD_ERROR_CANCELLED;
                goto done;
            }
        }
        if (sweep == RAD__BALANCE_SWEEPS)
            rad__log(hooks, RAD_LOG_WARN,
                     "form-factor row balancing stopped after %u sweeps: rows within %.1e of their "
                     "targets on average, %.1e at worst",
                     sweep, mean, worst);
        rad__parallel_for(hooks, rad__bal_apply_task, &c, n);
    }
    for (i = 0; i < n; ++i) sum_t += (double)p->area[i] * c.target[i];
    if (st && area > 0.0) {
        st->closure_mean = sum_c / area;
        st->row_sum_before = sum_r / area;
        st->row_sum_after = sum_t / area;
        st->rows_raised = raised;
        st->sweeps = sweep;
    }
done:
    rad__free(hooks, c.closure);
    rad__free(hooks, c.target);
    rad__free(hooks, c.d);
    rad__free(hooks, c.g);
    return res;
}
