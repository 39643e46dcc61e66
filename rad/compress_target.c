/* compress_target.c - the BC1 setting chosen per scene: the paper's defaults were tuned on one
 * scene, and scenes differ in how much they lose in 8 bits (a long nave, many small patches,
 * lights close to walls). The bake measures the relit error of each candidate against the
 * float S with a fixed set of probe lights (point lights in front of spread patches, plus the
 * scene's emitters when it has some) and keeps the first candidate that meets the target:
 * first other log ranges (shift) at the same size, then larger shares of entries kept exact
 * with the best range. If none meets it, the best one measured. */
#include "internal.h"

#include <math.h>
#include <string.h>

#define RAD__TARGET_DEFAULT 0.01f
#define RAD__TARGET_PROBES 6u
#define RAD__TARGET_DISTANCE 3.0f /* voxels off the wall: a lamp near it, not on it */

/* Log ranges (shift, e-folds) tried first, the default first: all the same size. A smaller
 * range quantises the large entries finer and clamps more small ones to the zero level; which
 * wins depends on the scene (docs/compression.md). */
static const float rad__target_shift[] = {8.0f, 6.0f, 11.0f};
#define RAD__TARGET_SHIFTS 3u
/* Then outlier shares (RAD_OUTLIERS_ENTRIES), the default first: 20 bytes per entry kept. */
static const float rad__target_share[] = {0.005f, 0.01f, 0.02f, 0.04f, 0.08f, 0.16f};
#define RAD__TARGET_SHARES 6u

typedef struct rad__target_probes {
    uint32_t count;
    float *direct;   /* count x 3n */
    double *ref;     /* count x 3n: float S times direct, in double */
    double *tmp;     /* 3n */
} rad__target_probes;

static void rad__target_probes_free(const rad_hooks *h, rad__target_probes *p)
{
    rad__free(h, p->direct);
    rad__free(h, p->ref);
    rad__free(h, p->tmp);
    memset(p, 0, sizeof *p);
}

static uint32_t rad__target_hash(uint32_t x)
{
    x ^= x >> 16;
    x *= 0x7feb352dU;
    x ^= x >> 15;
    x *= 0x846ca68bU;
    x ^= x >> 16;
    return x;
}

/* The probe lights' direct light on the patches and the float S's response to it. */
static rad_result rad__target_probes_make(rad_bake *b, rad__target_probes *p)
{
    const rad_hooks *h = &b->hooks;
    uint32_t n = b->patches.n, i, j;
    size_t n3 = (size_t)n * 3;
    rad_matrix m;
    rad_result r;
    memset(p, 0, sizeof *p);
    p->direct = (float *)rad__calloc(h, (size_t)(RAD__TARGET_PROBES + 1) * n3, sizeof(float));
    p->ref = (double *)rad__calloc(h, (size_t)(RAD__TARGET_PROBES + 1) * n3, sizeof(double));
    p->tmp = (double *)rad__calloc(h, n3, sizeof(double));
    if (!p->direct || !p->ref || !p->tmp) return RAD_ERROR_OUT_OF_MEMORY;
    /* Point lights in front of patches picked by hash (spread, fixed), kept only when their
     * own patch sees them: in front of a wall that faces a box, a light a few voxels out sits
     * inside the box and lights almost nothing. Then the scene's emitters. */
    for (j = 0; j < 8u * RAD__TARGET_PROBES + 1u && p->count <= RAD__TARGET_PROBES; ++j) {
        rad_direct_desc dd;
        rad_light L;
        float *d = p->direct + (size_t)p->count * n3;
        uint32_t pi = 0;
        double sum = 0.0;
        int emit = j == 8u * RAD__TARGET_PROBES || p->count == RAD__TARGET_PROBES;
        memset(&dd, 0, sizeof dd);
        memset(&L, 0, sizeof L);
        if (!emit) {
            int k;
            pi = rad__target_hash(0x9e3779b9U * (j + 1u)) % n;
            L.type = RAD_LIGHT_POINT;
            for (k = 0; k < 3; ++k) {
                L.position[k] = b->patches.pos[3 * (size_t)pi + k] + RAD__TARGET_DISTANCE * b->patches.h * b->patches.nrm[3 * (size_t)pi + k];
                L.intensity[k] = 1.0f;
            }
            dd.lights = &L;
            dd.light_count = 1;
            dd.skip_emitters = 1;
        } else if (b->scene->emissive_count == 0) {
            break;
        }
        r = rad_bake_direct(b, &dd, d);
        if (r) return r;
        for (i = 0; i < n3; ++i) sum += d[i];
        if (!(sum > 0.0) || (!emit && !(d[3 * (size_t)pi] > 0.0f))) continue;
        p->count++;
        if (emit) break;
    }
    r = rad_bake_get_matrix(b, RAD_MATRIX_RGB_F32, &m);
    for (j = 0; !r && j < p->count; ++j) r = rad_matrix_multiply_reference(&m, p->direct + (size_t)j * n3, p->ref + (size_t)j * n3);
    return r;
}

/* Relative RMS of the stored BC1 S's response against the float S's, RMS over the probes. */
static rad_result rad__target_error(rad_bake *b, rad__target_probes *p, double *err)
{
    size_t n3 = (size_t)b->patches.n * 3, i;
    uint32_t j;
    double acc = 0.0;
    rad_matrix m;
    rad_result r = rad_bake_get_matrix(b, RAD_MATRIX_BC1, &m);
    for (j = 0; !r && j < p->count; ++j) {
        const double *ref = p->ref + (size_t)j * n3;
        double num = 0.0, den = 0.0;
        r = rad_matrix_multiply_reference(&m, p->direct + (size_t)j * n3, p->tmp);
        for (i = 0; i < n3; ++i) {
            num += (p->tmp[i] - ref[i]) * (p->tmp[i] - ref[i]);
            den += ref[i] * ref[i];
        }
        acc += den > 0.0 ? num / den : 0.0;
    }
    *err = p->count ? sqrt(acc / p->count) : 0.0;
    return r;
}

static void rad__target_drop_float(rad_bake *b)
{
    int k;
    for (k = 0; k < 3; ++k) {
        rad__free(&b->hooks, b->S[k]);
        b->S[k] = NULL;
    }
    b->info.bytes_s = 0;
}

rad_result rad__compress_target(rad_bake *b, const rad_compress_desc *d, rad_progress_fn progress, void *progress_user)
{
    rad_compress_desc c, best;
    rad__target_probes pr;
    double target, err = 0.0, best_err = 0.0;
    float base, shifts[RAD__TARGET_SHIFTS];
    uint32_t tried = 0, ns = 1, step;
    int search_share, met = 0, last_is_best = 0;
    rad_result r = RAD_OK;
    if (!d || d->format != RAD_FORMAT_BC1) return RAD_ERROR_INVALID_ARGUMENT;
    if (!(d->target_error == d->target_error) || d->target_error >= 1.0f) return RAD_ERROR_INVALID_ARGUMENT;
    /* Off: asked so, or settings given without a target (the caller's choice stands). */
    if (d->target_error < 0.0f || (d->target_error == 0.0f && (d->shift != 0.0f || d->outlier_mode != RAD_OUTLIERS_DEFAULT))) {
        r = rad__compress(b, d, progress, progress_user);
        b->info.target_error = 0.0;
        b->info.target_probe_error = 0.0;
        b->info.target_candidates = 0;
        return r;
    }
    if (!b->S[0]) return RAD_ERROR_NO_MATRIX;
    target = d->target_error > 0.0f ? d->target_error : RAD__TARGET_DEFAULT;
    r = rad__target_probes_make(b, &pr);
    if (r) {
        rad__target_probes_free(&b->hooks, &pr);
        return r;
    }
    c = *d;
    c.keep_float = 1;
    best = c;
    /* A shift the caller gave stands; so does an outlier rule other than a share of entries. */
    shifts[0] = d->shift != 0.0f ? d->shift : rad__target_shift[0];
    if (d->shift == 0.0f)
        for (ns = 1; ns < RAD__TARGET_SHIFTS; ++ns) shifts[ns] = rad__target_shift[ns];
    search_share = d->outlier_mode == RAD_OUTLIERS_DEFAULT || d->outlier_mode == RAD_OUTLIERS_ENTRIES;
    base = d->outlier_mode == RAD_OUTLIERS_ENTRIES ? d->outlier_value : rad__target_share[0];
    /* The shifts first, at the same size; then the best of them with more entries kept exact. */
    for (step = 0; !met && step < ns + RAD__TARGET_SHARES; ++step) {
        if (step < ns) {
            c.shift = shifts[step];
        } else {
            float share = rad__target_share[step - ns];
            if (!search_share || share <= base) continue;
            c.shift = best.shift;
            c.outlier_mode = RAD_OUTLIERS_ENTRIES;
            c.outlier_value = share;
        }
        r = rad__compress(b, &c, tried == 0 ? progress : NULL, progress_user);
        if (!r) r = rad__target_error(b, &pr, &err);
        if (r) break;
        tried++;
        last_is_best = tried == 1 || err < best_err;
        if (last_is_best) {
            best = c;
            best_err = err;
        }
        met = err <= target;
        if (!met && progress && progress("compress", 1.0, progress_user)) {
            r = RAD_ERROR_CANCELLED;
            break;
        }
    }
    if (!r && !last_is_best) {
        /* the last one tried is not the one to keep: the best measured (met or not) */
        r = rad__compress(b, &best, NULL, NULL);
    }
    rad__target_probes_free(&b->hooks, &pr);
    if (r) return r;
    b->info.target_error = target;
    b->info.target_probe_error = best_err;
    b->info.target_candidates = tried;
    if (!d->keep_float) rad__target_drop_float(b);
    return RAD_OK;
}
