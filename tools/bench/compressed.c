/* compressed.c - the BC1 settings of a case and their compressed matrices: the settings
 * list, compression in a child process, and the cache files that hold the results. */
#include "bench_int.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void bench_bc1_free(bench_bc1 *c)
{
    free(c->blocks);
    free(c->perm);
    free(c->row_scale);
    free(c->outliers);
    c->blocks = NULL;
    c->perm = NULL;
    c->row_scale = NULL;
    c->outliers = NULL;
    c->ok = 0;
}

static int bc1_write(const char *path, const rad_matrix *m, const bench_bc1_header *h)
{
    const void *parts[5];
    size_t sizes[5];
    parts[0] = h, sizes[0] = sizeof *h;
    parts[1] = m->blocks, sizes[1] = m->block_bytes;
    parts[2] = m->perm, sizes[2] = (size_t)m->n * sizeof(uint32_t);
    parts[3] = m->row_scale, sizes[3] = m->row_scale ? (size_t)m->n * 3 * sizeof(float) : 0;
    parts[4] = m->outliers, sizes[4] = m->outlier_count * sizeof(rad_outlier);
    return bench_write_file_atomic(path, parts, sizes, 5);
}

void bench_bc1_view(bench_bc1 *c, const bench_bc1_header *h)
{
    memset(&c->m, 0, sizeof c->m);
    c->m.kind = RAD_MATRIX_BC1;
    c->m.n = h->n;
    c->m.blocks = c->blocks;
    c->m.block_bytes = (size_t)h->block_bytes;
    c->m.n4 = h->n4;
    c->m.perm = c->perm;
    c->m.shift = h->shift;
    memcpy(c->m.log_ref, h->log_ref, sizeof h->log_ref);
    c->m.zero_level = h->zero_level;
    c->m.row_scale = c->row_scale;
    c->m.outliers = c->outliers;
    c->m.outlier_count = (size_t)h->outlier_count;
    c->log_rmse = h->log_rmse;
    c->s_rel_rmse = h->s_rel_rmse;
    c->bytes_matrix = h->bytes_matrix;
    c->compress_s = h->compress_s;
    c->peak_kb = h->peak_kb;
    c->extra_kb = h->extra_kb;
    c->reorder_used = h->reorder_used;
    c->ok = 1;
}

static int bc1_read(const char *path, uint32_t n, bench_bc1 *c)
{
    bench_bc1_header h;
    FILE *f = fopen(path, "rb");
    int ok;
    if (!f) return 0;
    ok = bench_read_exact(f, &h, sizeof h) && memcmp(h.magic, "RADBBC1\0", 8) == 0 && h.version == BENCH_CACHE_VERSION &&
         h.n == n && h.n4 >= n && h.n4 % 4 == 0 && h.block_bytes == (uint64_t)(h.n4 / 4) * (h.n4 / 4) * 8 &&
         h.outlier_count <= (uint64_t)n * n;
    if (ok) {
        c->blocks = (uint8_t *)malloc((size_t)h.block_bytes);
        c->perm = (uint32_t *)malloc((size_t)n * sizeof(uint32_t));
        c->row_scale = h.has_row_scale ? (float *)malloc((size_t)n * 3 * sizeof(float)) : NULL;
        c->outliers = (rad_outlier *)malloc((size_t)(h.outlier_count ? h.outlier_count : 1) * sizeof(rad_outlier));
        ok = c->blocks && c->perm && c->outliers && (!h.has_row_scale || c->row_scale) &&
             bench_read_exact(f, c->blocks, (size_t)h.block_bytes) && bench_read_exact(f, c->perm, (size_t)n * sizeof(uint32_t)) &&
             (!h.has_row_scale || bench_read_exact(f, c->row_scale, (size_t)n * 3 * sizeof(float))) &&
             bench_read_exact(f, c->outliers, (size_t)h.outlier_count * sizeof(rad_outlier));
    }
    fclose(f);
    if (!ok) {
        bench_bc1_free(c);
        return 0;
    }
    bench_bc1_view(c, &h);
    return 1;
}

void bench_bc1_header_from(bench_bc1_header *h, const rad_matrix *m, const rad_bake_info *ci, double secs,
                           double peak_kb, double extra_kb)
{
    memset(h, 0, sizeof *h);
    memcpy(h->magic, "RADBBC1\0", 8);
    h->version = BENCH_CACHE_VERSION;
    h->n = m->n;
    h->n4 = m->n4;
    h->zero_level = m->zero_level;
    h->reorder_used = ci->reorder;
    h->quality = ci->quality;
    h->has_row_scale = m->row_scale != NULL;
    h->shift = m->shift;
    memcpy(h->log_ref, m->log_ref, sizeof h->log_ref);
    h->block_bytes = m->block_bytes;
    h->outlier_count = m->outlier_count;
    h->log_rmse = ci->log_rmse;
    h->s_rel_rmse = ci->s_rel_rmse;
    h->bytes_matrix = (double)ci->bytes_matrix;
    h->compress_s = secs;
    h->peak_kb = peak_kb;
    h->extra_kb = extra_kb;
}

void bench_setting_desc(const bench_setting *s, rad_compress_desc *cd)
{
    memset(cd, 0, sizeof *cd);
    cd->format = RAD_FORMAT_BC1;
    cd->shift = s->shift;
    cd->outlier_mode = s->outlier_mode;
    cd->outlier_value = s->outlier_value;
    cd->reorder = s->reorder;
    cd->quality = RAD_QUALITY_FAST + s->quality; /* s->quality is the encoder level */
    cd->dense = 1; /* the bench's BC1 cache files and views hold the dense block layout */
}

typedef struct compress_job {
    const rad_bake *bake;
    const bench_setting *set;
    const char *path;
    double rss_at_fork_kb;
} compress_job;

/* In a child: compress the inherited float bake one way and write the result to the cache. */
static int compress_child(const bench_ctx *cx, const void *a, const void *b)
{
    const compress_job *j = (const compress_job *)a;
    rad_compress_desc cd;
    rad_bake *cb = NULL;
    rad_bake_info ci;
    rad_matrix m;
    bench_bc1_header h;
    double t0, secs, peak;
    rad_result r;
    (void)b;
    bench_setting_desc(j->set, &cd);
    t0 = bench_now_s();
    r = rad_bake_compress(j->bake, &cd, &cb);
    secs = bench_now_s() - t0;
    if (r) {
        fprintf(stderr, "rad bench: compress %s: %s\n", j->set->label, rad_result_string(r));
        return 1;
    }
    peak = bench_peak_rss_kb();
    rad_bake_get_info(cb, &ci);
    rad_bake_get_matrix(cb, RAD_MATRIX_BC1, &m);
    bench_bc1_header_from(&h, &m, &ci, secs, peak, peak - j->rss_at_fork_kb);
    r = bc1_write(j->path, &m, &h) == 0 ? RAD_OK : RAD_ERROR_IO;
    rad_bake_destroy(cb);
    (void)cx;
    return r == RAD_OK ? 0 : 1;
}

const char *bench_threshold_text(const bench_setting *s, char *buf, size_t size)
{
    switch (s->outlier_mode) {
    case RAD_OUTLIERS_NONE: bench_sfmt(buf, size, "none"); break;
    case RAD_OUTLIERS_ENTRIES: bench_sfmt(buf, size, "entries:%g", s->outlier_value); break;
    case RAD_OUTLIERS_ENERGY: bench_sfmt(buf, size, "energy:%g", s->outlier_value); break;
    case RAD_OUTLIERS_ABSOLUTE: bench_sfmt(buf, size, "%g", s->outlier_value); break;
    default: bench_sfmt(buf, size, "default"); break;
    }
    return buf;
}

const char *bench_reorder_text(uint32_t r)
{
    switch (r) {
    case RAD_REORDER_NONE: return "none";
    case RAD_REORDER_CURVE: return "curve";
    case RAD_REORDER_CHAIN: return "chain";
    case RAD_REORDER_SKETCH: return "sketch";
    default: return "default";
    }
}

/* The settings: the default everywhere; on sweep sizes one change at a time around it (all of
 * them up to 4096 patches; above, where one compression takes tens of seconds, the ones that
 * move the error or the time most: level 0, shift 6, 2 % outliers, curve order). */
int bench_settings(int sweep, int quick, uint32_t n, bench_setting *out)
{
    static const bench_setting all[] = {
        {"default", 8.0f, RAD_OUTLIERS_ENTRIES, 0.005f, RAD_REORDER_DEFAULT, 1},
        {"level0", 8.0f, RAD_OUTLIERS_ENTRIES, 0.005f, RAD_REORDER_DEFAULT, 0},
        {"level2", 8.0f, RAD_OUTLIERS_ENTRIES, 0.005f, RAD_REORDER_DEFAULT, 2},
        {"shift4", 4.0f, RAD_OUTLIERS_ENTRIES, 0.005f, RAD_REORDER_DEFAULT, 1},
        {"shift6", 6.0f, RAD_OUTLIERS_ENTRIES, 0.005f, RAD_REORDER_DEFAULT, 1},
        {"shift12", 12.0f, RAD_OUTLIERS_ENTRIES, 0.005f, RAD_REORDER_DEFAULT, 1},
        {"outliers-none", 8.0f, RAD_OUTLIERS_NONE, 0.0f, RAD_REORDER_DEFAULT, 1},
        {"outliers-0.1%", 8.0f, RAD_OUTLIERS_ENTRIES, 0.001f, RAD_REORDER_DEFAULT, 1},
        {"outliers-2%", 8.0f, RAD_OUTLIERS_ENTRIES, 0.02f, RAD_REORDER_DEFAULT, 1},
        {"reorder-none", 8.0f, RAD_OUTLIERS_ENTRIES, 0.005f, RAD_REORDER_NONE, 1},
        {"reorder-curve", 8.0f, RAD_OUTLIERS_ENTRIES, 0.005f, RAD_REORDER_CURVE, 1},
    };
    static const int large[] = {0, 1, 4, 8, 10};
    int count = sweep ? (quick ? 2 : (int)(sizeof all / sizeof all[0])) : 1, i;
    if (sweep && !quick && n > 4096) {
        count = (int)(sizeof large / sizeof large[0]);
        for (i = 0; i < count; ++i) out[i] = all[large[i]];
        return count;
    }
    memcpy(out, all, (size_t)count * sizeof all[0]);
    return count;
}

int bench_load_bc1_setting(bench_ctx *cx, const bench_case *bc, const rad_bake *bake, bench_synth *sy,
                           const bench_setting *set, bench_bc1 *out)
{
    char path[BENCH_PATH + 64];
    memset(out, 0, sizeof *out);
    out->set = *set;
    if (sy) return bench_synth_compress(sy, set, out);
    bench_sfmt(path, sizeof path, "%s/%s-bc1-%s.bin", cx->cache, bc->key, set->label);
    if (bc1_read(path, bc->n, out)) return 1;
    {
        compress_job j;
        int rc;
        double t0 = bench_now_s();
        bench_note(cx->o.quiet, "%s n=%u: compressing (%s)", bc->scene, bc->n, set->label);
        j.bake = bake;
        j.set = set;
        j.path = path;
        j.rss_at_fork_kb = bench_current_rss_kb();
        rc = bench_run_child(cx, compress_child, &j, NULL);
        if (rc != 0) {
            bench_sfmt(out->reason, sizeof out->reason, "compression failed (child exit %d)", rc);
            return 0;
        }
        bench_note(cx->o.quiet, "%s n=%u: compressed (%s) in %.1f s", bc->scene, bc->n, set->label, bench_now_s() - t0);
    }
    if (!bc1_read(path, bc->n, out)) {
        bench_sfmt(out->reason, sizeof out->reason, "cannot read back %s", path);
        return 0;
    }
    return 1;
}
