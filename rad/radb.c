/* radb.c - the .radb bake file: magic, version, a section table with sizes and CRC-32s.
 *
 * Layout (all integers and floats little-endian, IEEE-754 binary32):
 *   header  64 bytes: magic "RADB\r\n\x1a\n", u32 version, u32 header_size (64),
 *           u32 section_count, u32 flags (0), u64 file_size, u32 header_crc (CRC-32 of the
 *           64 header bytes with this field zeroed), u32 table_crc (CRC-32 of the section
 *           table), 24 bytes zero.
 *   Every byte is covered: header and table by their CRCs, sections by theirs, and the
 *   alignment padding between sections must be zero.
 *   table   section_count entries of 32 bytes: u32 type, u32 flags, u64 offset, u64 size,
 *           u32 crc32 (of the section bytes), u32 reserved (0).
 *   data    sections, each 8-byte aligned, in table order, non-overlapping.
 * Readers validate every size with overflow-checked arithmetic before use; unknown section
 * types are skipped (forward-compatible additions), a newer major version is refused. */
#include "bc1.h"
#include "internal.h"
#include "reorder.h"

#include <stdio.h>
#include <string.h>

#define RAD__RADB_VERSION ((uint32_t)RAD_FILE_VERSION)
#define RAD__RADB_HEADER 64u
#define RAD__RADB_ENTRY 32u
#define RAD__RADB_MAX_SECTIONS 64u

enum {
    RAD__SEC_INFO = 1,     /* bake info: fixed fields */
    RAD__SEC_SCENE = 2,    /* triangles, materials */
    RAD__SEC_PATCHES = 3,  /* per-patch arrays */
    RAD__SEC_SAMPLES = 4,  /* per-patch sample points */
    RAD__SEC_S_F32 = 5,    /* three n*n float planes */
    RAD__SEC_F_F32 = 6,    /* n*n float form factors (optional) */
    RAD__SEC_COMP = 7,     /* compression parameters and measured errors */
    RAD__SEC_PERM = 8,     /* n u32: perm[a] = original patch */
    RAD__SEC_BC1 = 9,      /* (n4/4)^2 BC1 blocks, 8 bytes each */
    RAD__SEC_OUTLIERS = 10,/* count x (u32 row, u32 col, 3 f32) */
    RAD__SEC_ROW_SCALE = 11,/* 3n f32: dense row sum corrections */
    RAD__SEC_TILES = 12,   /* block-sparse BC1: u32 tile_size, T, tile_count, 0, then the
                              T + 1 row starts and tile_count columns (u32); BC1 then holds only
                              the stored tiles. Absent: dense blocks (files before it). A reader
                              without it skips the section and refuses the block count. */
    RAD__SEC_NAMES = 13,   /* material names (optional; absent: all unnamed): u32 count (the
                              material count), then per material u32 length (<= RAD_NAME_MAX)
                              and its bytes (no NUL), zero-padded to 4. Readers before it skip
                              it: the names are lost, nothing else changes. */
    RAD__SEC_PATCH_MATS = 14,/* each patch's materials (optional; absent: files before it):
                              u32 pair count P, u32 begin[n + 1] (0 ... P, non-decreasing, at
                              least one pair per patch), then P pairs (u32 material, f32 area
                              fraction in [0, 1], a patch's summing to 1 within 1e-4) */
    RAD__SEC_UVS = 15      /* the scene's lightmap UVs (optional; absent: none, and files before
                              it): 6 f32 per SCENE triangle (u, v of its corners), finite. Readers
                              before it skip it: the UVs are lost, nothing else changes. */
};
#define RAD__SEC_MAX 15
#define RAD__TILES_HEAD 16u
#define RAD__COMP_WORDS 24u
/* COMP stores the reordering as 0 none, 1 curve, 2 chain, 3 sketch and the BC1 encoder level
 * 0..2: the method and level used, as files always have (the API's 0 is DEFAULT for both,
 * so the API values are these plus RAD_REORDER_NONE and RAD_QUALITY_FAST). */
#define RAD__FILE_REORDER_MAX 3u
typedef char rad__radb_reorder_codes[RAD_REORDER_SKETCH - RAD_REORDER_NONE == (int)RAD__FILE_REORDER_MAX ? 1 : -1];
typedef char rad__radb_quality_codes[RAD_QUALITY_BEST - RAD_QUALITY_FAST == RAD_BC1_LEVEL_MAX ? 1 : -1];

static const unsigned char rad__magic[8] = {'R', 'A', 'D', 'B', '\r', '\n', 0x1a, '\n'};

/* ------------------------------------------------------------ CRC-32 (IEEE, reflected) */
/* CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320) lookup table. */
static const uint32_t rad__crc_table[256] = {
    0x00000000u, 0x77073096u, 0xEE0E612Cu, 0x990951BAu, 0x076DC419u, 0x706AF48Fu,
    0xE963A535u, 0x9E6495A3u, 0x0EDB8832u, 0x79DCB8A4u, 0xE0D5E91Eu, 0x97D2D988u,
    0x09B64C2Bu, 0x7EB17CBDu, 0xE7B82D07u, 0x90BF1D91u, 0x1DB71064u, 0x6AB020F2u,
    0xF3B97148u, 0x84BE41DEu, 0x1ADAD47Du, 0x6DDDE4EBu, 0xF4D4B551u, 0x83D385C7u,
    0x136C9856u, 0x646BA8C0u, 0xFD62F97Au, 0x8A65C9ECu, 0x14015C4Fu, 0x63066CD9u,
    0xFA0F3D63u, 0x8D080DF5u, 0x3B6E20C8u, 0x4C69105Eu, 0xD56041E4u, 0xA2677172u,
    0x3C03E4D1u, 0x4B04D447u, 0xD20D85FDu, 0xA50AB56Bu, 0x35B5A8FAu, 0x42B2986Cu,
    0xDBBBC9D6u, 0xACBCF940u, 0x32D86CE3u, 0x45DF5C75u, 0xDCD60DCFu, 0xABD13D59u,
    0x26D930ACu, 0x51DE003Au, 0xC8D75180u, 0xBFD06116u, 0x21B4F4B5u, 0x56B3C423u,
    0xCFBA9599u, 0xB8BDA50Fu, 0x2802B89Eu, 0x5F058808u, 0xC60CD9B2u, 0xB10BE924u,
    0x2F6F7C87u, 0x58684C11u, 0xC1611DABu, 0xB6662D3Du, 0x76DC4190u, 0x01DB7106u,
    0x98D220BCu, 0xEFD5102Au, 0x71B18589u, 0x06B6B51Fu, 0x9FBFE4A5u, 0xE8B8D433u,
    0x7807C9A2u, 0x0F00F934u, 0x9609A88Eu, 0xE10E9818u, 0x7F6A0DBBu, 0x086D3D2Du,
    0x91646C97u, 0xE6635C01u, 0x6B6B51F4u, 0x1C6C6162u, 0x856530D8u, 0xF262004Eu,
    0x6C0695EDu, 0x1B01A57Bu, 0x8208F4C1u, 0xF50FC457u, 0x65B0D9C6u, 0x12B7E950u,
    0x8BBEB8EAu, 0xFCB9887Cu, 0x62DD1DDFu, 0x15DA2D49u, 0x8CD37CF3u, 0xFBD44C65u,
    0x4DB26158u, 0x3AB551CEu, 0xA3BC0074u, 0xD4BB30E2u, 0x4ADFA541u, 0x3DD895D7u,
    0xA4D1C46Du, 0xD3D6F4FBu, 0x4369E96Au, 0x346ED9FCu, 0xAD678846u, 0xDA60B8D0u,
    0x44042D73u, 0x33031DE5u, 0xAA0A4C5Fu, 0xDD0D7CC9u, 0x5005713Cu, 0x270241AAu,
    0xBE0B1010u, 0xC90C2086u, 0x5768B525u, 0x206F85B3u, 0xB966D409u, 0xCE61E49Fu,
    0x5EDEF90Eu, 0x29D9C998u, 0xB0D09822u, 0xC7D7A8B4u, 0x59B33D17u, 0x2EB40D81u,
    0xB7BD5C3Bu, 0xC0BA6CADu, 0xEDB88320u, 0x9ABFB3B6u, 0x03B6E20Cu, 0x74B1D29Au,
    0xEAD54739u, 0x9DD277AFu, 0x04DB2615u, 0x73DC1683u, 0xE3630B12u, 0x94643B84u,
    0x0D6D6A3Eu, 0x7A6A5AA8u, 0xE40ECF0Bu, 0x9309FF9Du, 0x0A00AE27u, 0x7D079EB1u,
    0xF00F9344u, 0x8708A3D2u, 0x1E01F268u, 0x6906C2FEu, 0xF762575Du, 0x806567CBu,
    0x196C3671u, 0x6E6B06E7u, 0xFED41B76u, 0x89D32BE0u, 0x10DA7A5Au, 0x67DD4ACCu,
    0xF9B9DF6Fu, 0x8EBEEFF9u, 0x17B7BE43u, 0x60B08ED5u, 0xD6D6A3E8u, 0xA1D1937Eu,
    0x38D8C2C4u, 0x4FDFF252u, 0xD1BB67F1u, 0xA6BC5767u, 0x3FB506DDu, 0x48B2364Bu,
    0xD80D2BDAu, 0xAF0A1B4Cu, 0x36034AF6u, 0x41047A60u, 0xDF60EFC3u, 0xA867DF55u,
    0x316E8EEFu, 0x4669BE79u, 0xCB61B38Cu, 0xBC66831Au, 0x256FD2A0u, 0x5268E236u,
    0xCC0C7795u, 0xBB0B4703u, 0x220216B9u, 0x5505262Fu, 0xC5BA3BBEu, 0xB2BD0B28u,
    0x2BB45A92u, 0x5CB36A04u, 0xC2D7FFA7u, 0xB5D0CF31u, 0x2CD99E8Bu, 0x5BDEAE1Du,
    0x9B64C2B0u, 0xEC63F226u, 0x756AA39Cu, 0x026D930Au, 0x9C0906A9u, 0xEB0E363Fu,
    0x72076785u, 0x05005713u, 0x95BF4A82u, 0xE2B87A14u, 0x7BB12BAEu, 0x0CB61B38u,
    0x92D28E9Bu, 0xE5D5BE0Du, 0x7CDCEFB7u, 0x0BDBDF21u, 0x86D3D2D4u, 0xF1D4E242u,
    0x68DDB3F8u, 0x1FDA836Eu, 0x81BE16CDu, 0xF6B9265Bu, 0x6FB077E1u, 0x18B74777u,
    0x88085AE6u, 0xFF0F6A70u, 0x66063BCAu, 0x11010B5Cu, 0x8F659EFFu, 0xF862AE69u,
    0x616BFFD3u, 0x166CCF45u, 0xA00AE278u, 0xD70DD2EEu, 0x4E048354u, 0x3903B3C2u,
    0xA7672661u, 0xD06016F7u, 0x4969474Du, 0x3E6E77DBu, 0xAED16A4Au, 0xD9D65ADCu,
    0x40DF0B66u, 0x37D83BF0u, 0xA9BCAE53u, 0xDEBB9EC5u, 0x47B2CF7Fu, 0x30B5FFE9u,
    0xBDBDF21Cu, 0xCABAC28Au, 0x53B39330u, 0x24B4A3A6u, 0xBAD03605u, 0xCDD70693u,
    0x54DE5729u, 0x23D967BFu, 0xB3667A2Eu, 0xC4614AB8u, 0x5D681B02u, 0x2A6F2B94u,
    0xB40BBE37u, 0xC30C8EA1u, 0x5A05DF1Bu, 0x2D02EF8Du
};

uint32_t rad__crc32(uint32_t crc, const void *data, size_t size)
{
    const unsigned char *p = (const unsigned char *)data;
    crc = ~crc;
    while (size--) crc = rad__crc_table[(crc ^ *p++) & 0xFFu] ^ (crc >> 8);
    return ~crc;
}

/* ------------------------------------------------------------ byte sinks */
typedef struct rad__sink {
    int (*write)(struct rad__sink *s, const void *p, size_t n); /* 0 = ok */
    FILE *file;
    unsigned char *buf;
    size_t cap, pos;
    uint32_t crc;
    int crc_only;
} rad__sink;

static int rad__sink_mem(rad__sink *s, const void *p, size_t n)
{
    if (s->crc_only) {
        s->crc = rad__crc32(s->crc, p, n);
        s->pos += n;
        return 0;
    }
    if (n > s->cap - s->pos) return 1;
    memcpy(s->buf + s->pos, p, n);
    s->pos += n;
    return 0;
}

static int rad__sink_file(rad__sink *s, const void *p, size_t n)
{
    if (fwrite(p, 1, n, s->file) != n) return 1;
    s->pos += n;
    return 0;
}

static void rad__le32(unsigned char *b, uint32_t v)
{
    b[0] = (unsigned char)v;
    b[1] = (unsigned char)(v >> 8);
    b[2] = (unsigned char)(v >> 16);
    b[3] = (unsigned char)(v >> 24);
}

static void rad__le64(unsigned char *b, uint64_t v)
{
    rad__le32(b, (uint32_t)v);
    rad__le32(b + 4, (uint32_t)(v >> 32));
}

static uint32_t rad__rd32(const unsigned char *b)
{
    return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 24);
}

static uint64_t rad__rd64(const unsigned char *b)
{
    return (uint64_t)rad__rd32(b) | ((uint64_t)rad__rd32(b + 4) << 32);
}

static float rad__f32_from_bits(uint32_t u)
{
    float f;
    memcpy(&f, &u, 4);
    return f;
}

static uint32_t rad__bits_from_f32(float f)
{
    uint32_t u;
    memcpy(&u, &f, 4);
    return u;
}

/* Writes count 32-bit words (float or uint32 storage) as little-endian, through a buffer. */
static int rad__put_words(rad__sink *s, const void *data, size_t count)
{
    unsigned char buf[4096];
    const unsigned char *src = (const unsigned char *)data;
    while (count) {
        size_t m = count < sizeof buf / 4 ? count : sizeof buf / 4, i;
        for (i = 0; i < m; ++i) {
            uint32_t w;
            memcpy(&w, src + 4 * i, 4);
            rad__le32(buf + 4 * i, w);
        }
        if (s->write(s, buf, 4 * m)) return 1;
        src += 4 * m;
        count -= m;
    }
    return 0;
}

static int rad__put_u32(rad__sink *s, uint32_t v)
{
    unsigned char b[4];
    rad__le32(b, v);
    return s->write(s, b, 4);
}

static int rad__put_f32(rad__sink *s, float v)
{
    return rad__put_u32(s, rad__bits_from_f32(v));
}

static int rad__put_u64(rad__sink *s, uint64_t v)
{
    unsigned char b[8];
    rad__le64(b, v);
    return s->write(s, b, 8);
}

static int rad__put_zeros(rad__sink *s, size_t n)
{
    static const unsigned char z[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    while (n) {
        size_t m = n < 8 ? n : 8;
        if (s->write(s, z, m)) return 1;
        n -= m;
    }
    return 0;
}

/* ------------------------------------------------------------ section writers */
#define RAD__INFO_WORDS 32u

static int rad__write_section(rad__sink *s, const rad_bake *b, int type)
{
    const rad__patches *p = &b->patches;
    size_t n = p->n, nn = n * n;
    uint32_t i;
    int k;
    switch (type) {
    case RAD__SEC_INFO: {
        const rad_bake_info *in = &b->info;
        int e = 0;
        e |= rad__put_u32(s, in->patch_count);
        e |= rad__put_f32(s, p->h);
        for (k = 0; k < 3; ++k) e |= rad__put_u32(s, p->dims[k]);
        for (k = 0; k < 3; ++k) e |= rad__put_f32(s, p->origin[k]);
        e |= rad__put_u32(s, in->bounces);
        e |= rad__put_u32(s, p->sample_count);
        e |= rad__put_u64(s, in->rays_traced);
        e |= rad__put_f32(s, (float)in->max_row_sum);
        e |= rad__put_f32(s, (float)in->spectral_radius);
        for (k = 0; k < 3; ++k) e |= rad__put_f32(s, in->camera.eye[k]);
        for (k = 0; k < 3; ++k) e |= rad__put_f32(s, in->camera.target[k]);
        e |= rad__put_f32(s, in->camera.fov_deg);
        e |= rad__put_u32(s, (uint32_t)in->has_camera);
        e |= rad__put_u32(s, b->F ? 1u : 0u);
        e |= rad__put_u32(s, b->S[0] ? 1u : 0u);
        /* Words 24..26: the camera's up, written as zeros when it is +y (what files from before
         * it was stored mean by their zeros, so old and new files read the same). */
        if (in->camera.up[0] == 0.0f && in->camera.up[1] == 1.0f && in->camera.up[2] == 0.0f)
            e |= rad__put_zeros(s, 12);
        else
            for (k = 0; k < 3; ++k) e |= rad__put_f32(s, in->camera.up[k]);
        /* Words 27, 28: duplicate triangles dropped when the scene was made, and their area
         * (zeros in files from before them: none counted). */
        e |= rad__put_u32(s, b->scene->duplicate_count > 0xffffffffu ? 0xffffffffu : (uint32_t)b->scene->duplicate_count);
        e |= rad__put_f32(s, (float)b->scene->duplicate_area);
        /* Words 29..31: the BC1 compression target, the relit error of the setting kept and
         * the settings tried (zeros: no target, and in files from before it). */
        if (b->comp.format == RAD_FORMAT_BC1) {
            e |= rad__put_f32(s, (float)in->target_error);
            e |= rad__put_f32(s, (float)in->target_probe_error);
            e |= rad__put_u32(s, in->target_candidates);
        } else {
            e |= rad__put_zeros(s, 12); /* no COMP section: no target to describe */
        }
        return e;
    }
    case RAD__SEC_COMP: {
        const rad__compressed *c = &b->comp;
        const rad_bake_info *in = &b->info;
        int e = 0;
        e |= rad__put_u32(s, c->format);
        e |= rad__put_u32(s, c->n4);
        e |= rad__put_u32(s, c->zero_level);
        e |= rad__put_u32(s, c->outlier_mode);
        e |= rad__put_f32(s, c->outlier_value);
        e |= rad__put_f32(s, in->shift);
        for (k = 0; k < 3; ++k) e |= rad__put_f32(s, in->log_ref[k]);
        e |= rad__put_u32(s, in->reorder - RAD_REORDER_NONE);
        e |= rad__put_u32(s, in->quality - RAD_QUALITY_FAST);
        e |= rad__put_f32(s, (float)in->log_rmse);
        e |= rad__put_f32(s, (float)in->s_rel_rmse);
        e |= rad__put_u64(s, c->outlier_count);
        e |= rad__put_u64(s, c->block_bytes);
        e |= rad__put_u32(s, c->floor_tile); /* 0 in files from before the rule; readers ignored it */
        e |= rad__put_zeros(s, 4 * (RAD__COMP_WORDS - 18)); /* 18 words written above */
        return e;
    }
    case RAD__SEC_PERM:
        return rad__put_words(s, b->comp.perm, n);
    case RAD__SEC_ROW_SCALE:
        return rad__put_words(s, b->comp.row_scale, 3 * n);
    case RAD__SEC_BC1:
        return s->write(s, b->comp.blocks, b->comp.block_bytes);
    case RAD__SEC_TILES: {
        const rad__compressed *c = &b->comp;
        uint32_t T = rad__tiles_side(c->n4, c->tile_size);
        int e = 0;
        e |= rad__put_u32(s, c->tile_size);
        e |= rad__put_u32(s, T);
        e |= rad__put_u32(s, c->tile_count);
        e |= rad__put_u32(s, 0);
        e |= rad__put_words(s, c->tile_row_start, (size_t)T + 1u);
        e |= rad__put_words(s, c->tile_col, c->tile_count);
        return e;
    }
    case RAD__SEC_OUTLIERS: {
        size_t o;
        for (o = 0; o < b->comp.outlier_count; ++o) {
            const rad_outlier *ol = &b->comp.outliers[o];
            if (rad__put_u32(s, ol->row) || rad__put_u32(s, ol->col) || rad__put_words(s, ol->rgb, 3)) return 1;
        }
        return 0;
    }
    case RAD__SEC_SCENE: {
        const rad_scene *sc = b->scene;
        int e = 0;
        e |= rad__put_u32(s, sc->tri_count);
        e |= rad__put_u32(s, sc->material_count);
        e |= rad__put_words(s, sc->tri_verts, (size_t)sc->tri_count * 9);
        e |= rad__put_words(s, sc->tri_material, sc->tri_count);
        for (i = 0; i < sc->material_count; ++i) {
            e |= rad__put_words(s, sc->materials[i].albedo, 3);
            e |= rad__put_words(s, sc->materials[i].emission, 3);
        }
        return e;
    }
    case RAD__SEC_NAMES: {
        const rad_scene *sc = b->scene;
        int e = rad__put_u32(s, sc->material_count);
        for (i = 0; i < sc->material_count; ++i) {
            const char *nm = rad__scene_name(sc, i);
            size_t len = strlen(nm);
            e |= rad__put_u32(s, (uint32_t)len);
            if (len) e |= s->write(s, nm, len);
            e |= rad__put_zeros(s, (4u - len % 4u) % 4u);
        }
        return e;
    }
    case RAD__SEC_PATCH_MATS: {
        uint32_t q, np = p->mat_begin[n];
        int e = rad__put_u32(s, np);
        e |= rad__put_words(s, p->mat_begin, n + 1);
        for (q = 0; q < np && !e; ++q) e |= rad__put_u32(s, p->mat_id[q]) || rad__put_f32(s, p->mat_frac[q]);
        return e;
    }
    case RAD__SEC_UVS:
        return rad__put_words(s, b->scene->tri_uv, (size_t)b->scene->tri_count * 6);
    case RAD__SEC_PATCHES: {
        int e = 0;
        e |= rad__put_u32(s, p->n);
        e |= rad__put_words(s, p->pos, 3 * n);
        e |= rad__put_words(s, p->nrm, 3 * n);
        e |= rad__put_words(s, p->area, n);
        e |= rad__put_words(s, p->albedo, 3 * n);
        e |= rad__put_words(s, p->emission, 3 * n);
        e |= rad__put_words(s, p->cell, n);
        for (i = 0; i < p->n; ++i) e |= rad__put_u32(s, p->axis[i]);
        return e;
    }
    case RAD__SEC_SAMPLES: {
        int e = 0;
        e |= rad__put_u32(s, p->sample_count);
        e |= rad__put_words(s, p->sample_begin, n + 1);
        e |= rad__put_words(s, p->sample_pos, 3 * (size_t)p->sample_count);
        e |= rad__put_words(s, p->sample_nrm, 3 * (size_t)p->sample_count);
        e |= rad__put_words(s, p->sample_area, p->sample_count);
        return e;
    }
    case RAD__SEC_S_F32:
        for (k = 0; k < 3; ++k)
            if (rad__put_words(s, b->S[k], nn)) return 1;
        return 0;
    case RAD__SEC_F_F32:
        return rad__put_words(s, b->F, nn);
    default:
        return 1;
    }
}

static uint64_t rad__section_size(const rad_bake *b, int type)
{
    const rad__patches *p = &b->patches;
    uint64_t n = p->n, ns = p->sample_count;
    switch (type) {
    case RAD__SEC_INFO: return 4u * RAD__INFO_WORDS;
    case RAD__SEC_SCENE: return 8u + (uint64_t)b->scene->tri_count * 40u + (uint64_t)b->scene->material_count * 24u;
    case RAD__SEC_PATCH_MATS: return 4u + 4u * (n + 1) + 8u * (uint64_t)p->mat_begin[n];
    case RAD__SEC_UVS: return 24u * (uint64_t)b->scene->tri_count;
    case RAD__SEC_NAMES: {
        uint64_t sz = 4u;
        uint32_t m;
        for (m = 0; m < b->scene->material_count; ++m) sz += 4u + ((strlen(rad__scene_name(b->scene, m)) + 3u) & ~(uint64_t)3u);
        return sz;
    }
    case RAD__SEC_PATCHES: return 4u + n * 4u * (3 + 3 + 1 + 3 + 3 + 1 + 1);
    case RAD__SEC_SAMPLES: return 4u + (n + 1) * 4u + ns * 28u;
    case RAD__SEC_S_F32: return 12u * n * n;
    case RAD__SEC_F_F32: return 4u * n * n;
    case RAD__SEC_COMP: return 4u * RAD__COMP_WORDS;
    case RAD__SEC_PERM: return 4u * n;
    case RAD__SEC_ROW_SCALE: return 12u * n;
    case RAD__SEC_BC1: return b->comp.block_bytes;
    case RAD__SEC_OUTLIERS: return 20u * (uint64_t)b->comp.outlier_count;
    case RAD__SEC_TILES:
        return RAD__TILES_HEAD + 4u * ((uint64_t)rad__tiles_side(b->comp.n4, b->comp.tile_size) + 1u) +
               4u * (uint64_t)b->comp.tile_count;
    default: return 0;
    }
}

typedef struct rad__layout {
    int count;
    int type[16];
    uint64_t offset[16], size[16];
    uint32_t crc[16];
    uint64_t total;
} rad__layout;

static rad_result rad__plan(const rad_bake *b, rad__layout *L)
{
    /* the small optional sections early: files keep ending with the matrix sections */
    static const int order[] = {RAD__SEC_INFO, RAD__SEC_SCENE, RAD__SEC_NAMES, RAD__SEC_UVS, RAD__SEC_PATCHES,
                                RAD__SEC_PATCH_MATS, RAD__SEC_SAMPLES, RAD__SEC_S_F32, RAD__SEC_F_F32,
                                RAD__SEC_COMP, RAD__SEC_PERM, RAD__SEC_ROW_SCALE, RAD__SEC_BC1,
                                RAD__SEC_OUTLIERS, RAD__SEC_TILES};
    uint64_t off;
    int i;
    memset(L, 0, sizeof *L);
    for (i = 0; i < (int)(sizeof order / sizeof order[0]); ++i) {
        if (order[i] == RAD__SEC_F_F32 && !b->F) continue;
        if (order[i] == RAD__SEC_S_F32 && !b->S[0]) continue;
        if (order[i] >= RAD__SEC_COMP && order[i] <= RAD__SEC_TILES && b->comp.format == RAD_FORMAT_FLOAT) continue;
        if (order[i] == RAD__SEC_TILES && !b->comp.tile_row_start) continue; /* dense blocks */
        if (order[i] == RAD__SEC_NAMES && !b->scene->names) continue;       /* all unnamed */
        if (order[i] == RAD__SEC_UVS && !b->scene->tri_uv) continue;        /* no lightmap UVs */
        if (order[i] == RAD__SEC_PATCH_MATS && !b->patches.mat_begin) continue; /* an old file's */
        L->type[L->count++] = order[i];
    }
    if (!b->S[0] && b->comp.format == RAD_FORMAT_FLOAT) return RAD_ERROR_NO_MATRIX;
    off = RAD__RADB_HEADER + (uint64_t)L->count * RAD__RADB_ENTRY;
    for (i = 0; i < L->count; ++i) {
        rad__sink crc;
        memset(&crc, 0, sizeof crc);
        crc.write = rad__sink_mem;
        crc.crc_only = 1;
        off = (off + 7u) & ~(uint64_t)7u;
        L->offset[i] = off;
        L->size[i] = rad__section_size(b, L->type[i]);
        if (rad__write_section(&crc, b, L->type[i])) return RAD_ERROR_INVALID_ARGUMENT;
        if (crc.pos != L->size[i]) return RAD_ERROR_FORMAT; /* writer and size table disagree */
        L->crc[i] = crc.crc;
        off += L->size[i];
    }
    L->total = off;
    return RAD_OK;
}

static int rad__write_file(rad__sink *s, const rad_bake *b, const rad__layout *L)
{
    unsigned char h[RAD__RADB_HEADER];
    int i;
    memset(h, 0, sizeof h);
    memcpy(h, rad__magic, 8);
    rad__le32(h + 8, RAD__RADB_VERSION);
    rad__le32(h + 12, RAD__RADB_HEADER);
    rad__le32(h + 16, (uint32_t)L->count);
    rad__le32(h + 20, 0);
    unsigned char table[16 * RAD__RADB_ENTRY];
    memset(table, 0, sizeof table);
    for (i = 0; i < L->count; ++i) {
        unsigned char *e = table + (size_t)i * RAD__RADB_ENTRY;
        rad__le32(e, (uint32_t)L->type[i]);
        rad__le64(e + 8, L->offset[i]);
        rad__le64(e + 16, L->size[i]);
        rad__le32(e + 24, L->crc[i]);
    }
    rad__le64(h + 24, L->total);
    rad__le32(h + 36, rad__crc32(0, table, (size_t)L->count * RAD__RADB_ENTRY));
    rad__le32(h + 32, rad__crc32(0, h, sizeof h));
    if (s->write(s, h, sizeof h)) return 1;
    if (s->write(s, table, (size_t)L->count * RAD__RADB_ENTRY)) return 1;
    for (i = 0; i < L->count; ++i) {
        if (rad__put_zeros(s, (size_t)(L->offset[i] - s->pos))) return 1;
        if (rad__write_section(s, b, L->type[i])) return 1;
    }
    return 0;
}

rad_result rad_bake_save_memory(const rad_bake *b, void *buffer, size_t capacity, size_t *size)
{
    rad__layout L;
    rad__sink s;
    rad_result r;
    if (!b || !size) return RAD_ERROR_INVALID_ARGUMENT;
    r = rad__plan(b, &L);
    if (r) return r;
    if (L.total > (uint64_t)(size_t)-1) return RAD_ERROR_LIMIT;
    *size = (size_t)L.total;
    if (!buffer) return RAD_OK;
    if (capacity < L.total) return RAD_ERROR_SIZE_MISMATCH;
    memset(&s, 0, sizeof s);
    s.write = rad__sink_mem;
    s.buf = (unsigned char *)buffer;
    s.cap = capacity;
    return rad__write_file(&s, b, &L) ? RAD_ERROR_IO : RAD_OK;
}

rad_result rad_bake_save(const rad_bake *b, const char *path)
{
    rad__layout L;
    rad__sink s;
    rad_result r;
    char tmp[4096];
    size_t len;
    FILE *f;
    int bad;
    if (!b || !path) return RAD_ERROR_INVALID_ARGUMENT;
    len = strlen(path);
    if (len == 0 || len + 8 >= sizeof tmp) return RAD_ERROR_INVALID_ARGUMENT;
    r = rad__plan(b, &L);
    if (r) return r;
    memcpy(tmp, path, len);
    memcpy(tmp + len, ".tmp", 5);
    f = fopen(tmp, "wb");
    if (!f) return RAD_ERROR_IO;
    memset(&s, 0, sizeof s);
    s.write = rad__sink_file;
    s.file = f;
    bad = rad__write_file(&s, b, &L);
    bad |= fflush(f) != 0;
    bad |= ferror(f) != 0;
    bad |= fclose(f) != 0;
    if (bad) {
        remove(tmp);
        return RAD_ERROR_IO;
    }
#ifdef _WIN32
    remove(path); /* rename does not replace on Windows */
#endif
    if (rename(tmp, path) != 0) {
        remove(tmp);
        return RAD_ERROR_IO;
    }
    return RAD_OK;
}

/* ------------------------------------------------------------ reading */
typedef struct rad__cursor {
    const unsigned char *p;
    uint64_t left;
} rad__cursor;

static int rad__take(rad__cursor *c, uint64_t bytes, const unsigned char **out)
{
    if (bytes > c->left) return 0;
    *out = c->p;
    c->p += bytes;
    c->left -= bytes;
    return 1;
}

static int rad__get_u32(rad__cursor *c, uint32_t *v)
{
    const unsigned char *b;
    if (!rad__take(c, 4, &b)) return 0;
    *v = rad__rd32(b);
    return 1;
}

static int rad__get_f32(rad__cursor *c, float *v)
{
    uint32_t u;
    if (!rad__get_u32(c, &u)) return 0;
    *v = rad__f32_from_bits(u);
    return 1;
}

/* Allocates and reads count 32-bit words. */
static rad_result rad__get_words(const rad_hooks *hooks, rad__cursor *c, uint64_t count, void **out)
{
    const unsigned char *b;
    unsigned char *dst;
    uint64_t i;
    size_t bytes;
    if (count > ((uint64_t)(size_t)-1) / 4u) return RAD_ERROR_LIMIT;
    if (!rad__take(c, count * 4u, &b)) return RAD_ERROR_FORMAT;
    if (!rad__mul_size((size_t)count, 4, &bytes)) return RAD_ERROR_LIMIT;
    dst = (unsigned char *)rad__alloc(hooks, bytes);
    if (!dst) return RAD_ERROR_OUT_OF_MEMORY;
    for (i = 0; i < count; ++i) {
        uint32_t w = rad__rd32(b + 4 * i);
        memcpy(dst + 4 * i, &w, 4);
    }
    *out = dst;
    return RAD_OK;
}

/* Finite and >= 0: transfer and form-factor entries are energies. */
static int rad__all_nonneg(const float *v, uint64_t count)
{
    uint64_t i;
    for (i = 0; i < count; ++i)
        if (!(v[i] >= 0.0f) || !rad__isfinite(v[i])) return 0;
    return 1;
}

/* count 3-vectors of unit length (the writer stores normalised normals; a crafted huge one would
 * overflow direct light and the gather's weights to Inf). */
static int rad__all_unit(const float *v, uint64_t count)
{
    uint64_t i;
    for (i = 0; i < count; ++i) {
        double l = (double)v[3 * i] * v[3 * i] + (double)v[3 * i + 1] * v[3 * i + 1] + (double)v[3 * i + 2] * v[3 * i + 2];
        if (!(l > 0.99 && l < 1.01)) return 0;
    }
    return 1;
}

static int rad__all_finite(const float *v, uint64_t count)
{
    uint64_t i;
    for (i = 0; i < count; ++i)
        if (!rad__isfinite(v[i])) return 0;
    return 1;
}

/* ------------------------------------------------------------ the reader, part by part */
/* What the header, the section table and INFO say, for the section readers after them. */
typedef struct rad__radb_file {
    const unsigned char *d;
    uint64_t fsize;
    uint32_t version, count;
    const unsigned char *sec[RAD__SEC_MAX + 1]; /* known sections by type; NULL = absent */
    uint64_t secsize[RAD__SEC_MAX + 1];
    uint32_t n, has_s, has_f;                   /* from INFO */
    uint32_t dup_count;                         /* from INFO: duplicates dropped at the bake */
    float dup_area;
} rad__radb_file;

static void rad__open_section(const rad__radb_file *f, int type, rad__cursor *c)
{
    c->p = f->sec[type];
    c->left = f->secsize[type];
}

/* Header: magic, version, sizes, flags, the header and table CRCs, reserved bytes. */
static rad_result rad__read_header(const unsigned char *d, size_t size, rad__radb_file *f)
{
    unsigned char h[RAD__RADB_HEADER];
    uint32_t version, hsize, count, i;
    uint64_t fsize;
    if (size < 8 || memcmp(d, rad__magic, 8) != 0) return size < 8 ? RAD_ERROR_TRUNCATED : RAD_ERROR_FORMAT;
    if (size < RAD__RADB_HEADER) return RAD_ERROR_TRUNCATED;
    memcpy(h, d, sizeof h);
    version = rad__rd32(h + 8);
    hsize = rad__rd32(h + 12);
    count = rad__rd32(h + 16);
    fsize = rad__rd64(h + 24);
    /* The version word's place is fixed forever: a newer file is named as such even if
     * its header is laid out (and checksummed) differently. */
    if (version > RAD__RADB_VERSION) return RAD_ERROR_VERSION;
    rad__le32(h + 32, 0);
    if (rad__crc32(0, h, sizeof h) != rad__rd32(d + 32)) return RAD_ERROR_CRC;
    if (version == 0 || hsize != RAD__RADB_HEADER || rad__rd32(h + 20) != 0) return RAD_ERROR_FORMAT;
    if (count == 0 || count > RAD__RADB_MAX_SECTIONS) return RAD_ERROR_FORMAT;
    if (fsize > size) return RAD_ERROR_TRUNCATED;
    if (fsize < size) return RAD_ERROR_FORMAT; /* trailing bytes: not what we wrote */
    if ((uint64_t)RAD__RADB_HEADER + (uint64_t)count * RAD__RADB_ENTRY > fsize) return RAD_ERROR_TRUNCATED;
    if (rad__crc32(0, d + RAD__RADB_HEADER, (size_t)count * RAD__RADB_ENTRY) != rad__rd32(h + 36)) return RAD_ERROR_CRC;
    for (i = 40; i < RAD__RADB_HEADER; ++i)
        if (h[i] != 0) return RAD_ERROR_FORMAT;
    f->d = d;
    f->fsize = fsize;
    f->version = version;
    f->count = count;
    return RAD_OK;
}

/* Bytes between sections (alignment) must be zero, so every byte is checked. Zero-size
 * sections are passed over: one at pos would end at pos and the scan would never advance. */
static rad_result rad__check_padding(const rad__radb_file *f, const uint64_t *off, const uint64_t *end)
{
    uint64_t pos = (uint64_t)RAD__RADB_HEADER + (uint64_t)f->count * RAD__RADB_ENTRY;
    for (;;) {
        uint64_t next = f->fsize, next_end = f->fsize;
        uint32_t j;
        for (j = 0; j < f->count; ++j)
            if (end[j] > off[j] && off[j] >= pos && off[j] < next) {
                next = off[j];
                next_end = end[j];
            }
        for (; pos < next; ++pos)
            if (f->d[pos] != 0) return RAD_ERROR_FORMAT;
        if (next == f->fsize) break;
        pos = next_end;
    }
    return RAD_OK;
}

/* Section table: bounds, alignment, no overlap, CRCs, no duplicate known type; the required
 * sections; then the padding. Unknown types are skipped. */
static rad_result rad__read_table(rad__radb_file *f)
{
    uint64_t order_off[RAD__RADB_MAX_SECTIONS];
    uint64_t order_end[RAD__RADB_MAX_SECTIONS];
    uint64_t first = (uint64_t)RAD__RADB_HEADER + (uint64_t)f->count * RAD__RADB_ENTRY;
    uint32_t i;
    int k;
    for (i = 0; i < f->count; ++i) {
        const unsigned char *e = f->d + RAD__RADB_HEADER + (size_t)i * RAD__RADB_ENTRY;
        uint32_t type = rad__rd32(e);
        uint64_t off = rad__rd64(e + 8), sz = rad__rd64(e + 16);
        uint32_t j;
        if (rad__rd32(e + 4) != 0 || rad__rd32(e + 28) != 0) return RAD_ERROR_FORMAT;
        if (off < first) return RAD_ERROR_FORMAT;
        if (off > f->fsize || sz > f->fsize - off) return RAD_ERROR_TRUNCATED;
        for (j = 0; j < i; ++j)
            if (off < order_end[j] && order_off[j] < off + sz) return RAD_ERROR_FORMAT;
        order_off[i] = off;
        order_end[i] = off + sz;
        if (rad__crc32(0, f->d + off, (size_t)sz) != rad__rd32(e + 24)) return RAD_ERROR_CRC;
        if (type >= 1 && type <= RAD__SEC_MAX) {
            if (f->sec[type]) return RAD_ERROR_FORMAT; /* duplicate */
            f->sec[type] = f->d + off;
            f->secsize[type] = sz;
        }
    }
    for (k = RAD__SEC_INFO; k <= RAD__SEC_SAMPLES; ++k)
        if (!f->sec[k]) return RAD_ERROR_FORMAT;
    return rad__check_padding(f, order_off, order_end);
}

/* INFO: the grid, bounce count, camera and which matrices the file holds; checked against
 * the sections present. */
static rad_result rad__read_info(rad__radb_file *f, rad_bake *b)
{
    rad__patches *p = &b->patches;
    rad_bake_info *in = &b->info;
    const unsigned char *q;
    float mrs = 0.0f, sr = 0.0f, tgt = 0.0f, tgt_err = 0.0f;
    uint32_t has_cam = 0, rays_lo = 0, rays_hi = 0, n = 0, has_f = 0, has_s = 0;
    rad__cursor c;
    int k;
    rad__open_section(f, RAD__SEC_INFO, &c);
    if (c.left != 4u * RAD__INFO_WORDS) return RAD_ERROR_FORMAT;
    rad__get_u32(&c, &n);
    rad__get_f32(&c, &p->h);
    for (k = 0; k < 3; ++k) rad__get_u32(&c, &p->dims[k]);
    for (k = 0; k < 3; ++k) rad__get_f32(&c, &p->origin[k]);
    rad__get_u32(&c, &in->bounces);
    rad__get_u32(&c, &p->sample_count);
    rad__get_u32(&c, &rays_lo);
    rad__get_u32(&c, &rays_hi);
    rad__get_f32(&c, &mrs);
    rad__get_f32(&c, &sr);
    for (k = 0; k < 3; ++k) rad__get_f32(&c, &in->camera.eye[k]);
    for (k = 0; k < 3; ++k) rad__get_f32(&c, &in->camera.target[k]);
    rad__get_f32(&c, &in->camera.fov_deg);
    rad__get_u32(&c, &has_cam);
    rad__get_u32(&c, &has_f);
    rad__get_u32(&c, &has_s);
    for (k = 0; k < 3; ++k) rad__get_f32(&c, &in->camera.up[k]);
    if (in->camera.up[0] == 0.0f && in->camera.up[1] == 0.0f && in->camera.up[2] == 0.0f)
        in->camera.up[1] = 1.0f; /* +y: zeros in every file written before up was stored */
    rad__get_u32(&c, &f->dup_count);
    rad__get_f32(&c, &f->dup_area);
    if (!rad__isfinite(f->dup_area) || f->dup_area < 0.0f) return RAD_ERROR_FORMAT;
    rad__get_f32(&c, &tgt);
    rad__get_f32(&c, &tgt_err);
    rad__get_u32(&c, &in->target_candidates);
    /* a target is a BC1 setting: none without COMP, and at most the 8 settings of the search */
    if (!rad__isfinite(tgt) || !rad__isfinite(tgt_err) || tgt < 0.0f || tgt >= 1.0f || tgt_err < 0.0f ||
        in->target_candidates > 8u || ((tgt != 0.0f || tgt_err != 0.0f || in->target_candidates) && !f->sec[RAD__SEC_COMP]))
        return RAD_ERROR_FORMAT;
    in->target_error = tgt;
    in->target_probe_error = tgt_err;
    if (!rad__take(&c, c.left, &q)) return RAD_ERROR_FORMAT;
    in->rays_traced = (uint64_t)rays_lo | ((uint64_t)rays_hi << 32);
    in->max_row_sum = mrs;
    in->spectral_radius = sr;
    in->has_camera = has_cam ? 1 : 0;
    if (n == 0 || n > 0x7fffffffu || has_f > 1 || has_cam > 1 || has_s > 1) return RAD_ERROR_FORMAT;
    /* n <= 2^30 keeps every n*n*12 product below 2^64; no real bake comes near it. */
    if (n > 0x40000000u) return RAD_ERROR_LIMIT;
    if (!(p->h > 0.0f) || !rad__isfinite(p->h) || !rad__all_finite(p->origin, 3) ||
        !rad__all_finite(in->camera.eye, 3) || !rad__all_finite(in->camera.target, 3) ||
        !rad__all_finite(in->camera.up, 3) || !rad__isfinite(in->camera.fov_deg))
        return RAD_ERROR_FORMAT;
    if (p->dims[0] == 0 || p->dims[1] == 0 || p->dims[2] == 0 ||
        (uint64_t)p->dims[0] * p->dims[1] * p->dims[2] > 0x7fffffffu / 6u)
        return RAD_ERROR_FORMAT;
    /* k is bounded like the CLI's --bounces: a huge k would make the naive view loop. */
    if (in->bounces == 0 || (in->bounces > 1000000u && in->bounces != RAD_BOUNCES_INFINITE)) return RAD_ERROR_FORMAT;
    if (has_s ? (!f->sec[RAD__SEC_S_F32] || (uint64_t)n * n * 12u != f->secsize[RAD__SEC_S_F32])
              : f->sec[RAD__SEC_S_F32] != NULL)
        return RAD_ERROR_FORMAT;
    if (!has_s && !f->sec[RAD__SEC_COMP]) return RAD_ERROR_FORMAT; /* no matrix at all */
    if (!f->sec[RAD__SEC_COMP] && (f->sec[RAD__SEC_PERM] || f->sec[RAD__SEC_BC1] || f->sec[RAD__SEC_OUTLIERS] ||
                                   f->sec[RAD__SEC_ROW_SCALE] || f->sec[RAD__SEC_TILES]))
        return RAD_ERROR_FORMAT;
    if (has_f ? (!f->sec[RAD__SEC_F_F32] || (uint64_t)n * n * 4u != f->secsize[RAD__SEC_F_F32])
              : f->sec[RAD__SEC_F_F32] != NULL)
        return RAD_ERROR_FORMAT;
    p->n = n;
    f->n = n;
    f->has_s = has_s;
    f->has_f = has_f;
    return RAD_OK;
}

/* SCENE: triangles and materials, rebuilt through the validating scene constructor. */
static rad_result rad__read_scene(const rad__radb_file *f, rad_bake *b)
{
    const rad_hooks *hooks = &b->hooks;
    rad_scene *s, *v = NULL;
    uint32_t tc, mc, i;
    uint64_t need;
    rad_result r;
    rad__cursor c;
    rad__open_section(f, RAD__SEC_SCENE, &c);
    if (!rad__get_u32(&c, &tc) || !rad__get_u32(&c, &mc)) return RAD_ERROR_FORMAT;
    if (tc == 0 || mc == 0 || tc > 0x7fffffffu || mc > 0x7fffffffu) return RAD_ERROR_FORMAT;
    need = (uint64_t)tc * 40u + (uint64_t)mc * 24u;
    if (need != c.left) return RAD_ERROR_FORMAT;
    s = (rad_scene *)rad__calloc(hooks, 1, sizeof *s);
    if (!s) return RAD_ERROR_OUT_OF_MEMORY;
    b->scene = s;
    s->hooks = *hooks;
    s->tri_count = tc;
    s->material_count = mc;
    if ((r = rad__get_words(hooks, &c, (uint64_t)tc * 9u, (void **)&s->tri_verts))) return r;
    if ((r = rad__get_words(hooks, &c, tc, (void **)&s->tri_material))) return r;
    if ((r = rad__get_words(hooks, &c, (uint64_t)mc * 6u, (void **)&s->materials))) return r;
    if (!rad__all_finite(s->tri_verts, (uint64_t)tc * 9u)) return RAD_ERROR_FORMAT;
    if (!rad__all_finite((const float *)s->materials, (uint64_t)mc * 6u)) return RAD_ERROR_FORMAT;
    for (i = 0; i < tc; ++i)
        if (s->tri_material[i] >= mc) return RAD_ERROR_FORMAT;
    /* Re-derive normals, areas, emitters and the BVH through the validating constructor. */
    r = rad__scene_clone(s, hooks, &v);
    if (r == RAD_ERROR_OUT_OF_MEMORY) return r;
    if (r) return RAD_ERROR_FORMAT;
    if (v->tri_count != tc) {
        rad_scene_destroy(v);
        return RAD_ERROR_FORMAT;
    }
    rad_scene_destroy(s);
    b->scene = v;
    return RAD_OK;
}

/* NAMES (optional): one name per material, each at most RAD_NAME_MAX bytes without a NUL, the
 * padding zero, nothing left over. */
static rad_result rad__read_names(const rad__radb_file *f, rad_bake *b)
{
    rad_scene *sc = b->scene;
    const char **nm;
    char *text;
    uint32_t count, m, len;
    rad_result r = RAD_OK;
    rad__cursor c;
    const unsigned char *bytes;
    size_t total = 0;
    if (!f->sec[RAD__SEC_NAMES]) return RAD_OK;
    rad__open_section(f, RAD__SEC_NAMES, &c);
    if (!rad__get_u32(&c, &count) || count != sc->material_count) return RAD_ERROR_FORMAT;
    if (c.left > (uint64_t)count * (4u + RAD_NAME_MAX + 3u)) return RAD_ERROR_FORMAT;
    nm = (const char **)rad__calloc(&b->hooks, count ? count : 1, sizeof *nm);
    text = (char *)rad__alloc(&b->hooks, (size_t)c.left + count + 1);
    if (!nm || !text) r = RAD_ERROR_OUT_OF_MEMORY;
    for (m = 0; !r && m < count; ++m) {
        uint32_t pad, k;
        if (!rad__get_u32(&c, &len) || len > RAD_NAME_MAX) { r = RAD_ERROR_FORMAT; break; }
        pad = (4u - len % 4u) % 4u;
        if (!rad__take(&c, (uint64_t)len + pad, &bytes)) { r = RAD_ERROR_FORMAT; break; }
        if (memchr(bytes, 0, len)) { r = RAD_ERROR_FORMAT; break; }
        for (k = 0; k < pad; ++k)
            if (bytes[len + k]) r = RAD_ERROR_FORMAT;
        memcpy(text + total, bytes, len);
        text[total + len] = 0;
        nm[m] = text + total;
        total += (size_t)len + 1;
    }
    if (!r && c.left) r = RAD_ERROR_FORMAT;
    if (!r) r = rad__scene_copy_names(sc, nm);
    rad__free(&b->hooks, (void *)nm);
    rad__free(&b->hooks, text);
    return r;
}

/* UVS (optional): 6 finite floats per SCENE triangle, nothing left over. Any finite value is
 * taken, as rad_scene_create takes it: [0,1] is the lightmap's check. */
static rad_result rad__read_uvs(const rad__radb_file *f, rad_bake *b)
{
    rad_scene *sc = b->scene;
    uint64_t words;
    rad__cursor c;
    rad_result r;
    if (!f->sec[RAD__SEC_UVS]) return RAD_OK;
    rad__open_section(f, RAD__SEC_UVS, &c);
    words = (uint64_t)sc->tri_count * 6u; /* tri_count < 2^31: no overflow */
    if (c.left / 4u != words || c.left % 4u) return RAD_ERROR_FORMAT;
    if ((r = rad__get_words(&b->hooks, &c, words, (void **)&sc->tri_uv))) return r;
    if (!rad__all_finite(sc->tri_uv, words)) return RAD_ERROR_FORMAT;
    return RAD_OK;
}

/* PATCH_MATS (optional): the ranges, the material indices and fractions that sum to 1. */
static rad_result rad__read_patch_mats(const rad__radb_file *f, rad_bake *b)
{
    rad__patches *p = &b->patches;
    uint32_t np, i, q, n = f->n;
    rad__cursor c;
    rad_result r;
    if (!f->sec[RAD__SEC_PATCH_MATS]) return RAD_OK;
    rad__open_section(f, RAD__SEC_PATCH_MATS, &c);
    if (!rad__get_u32(&c, &np)) return RAD_ERROR_FORMAT;
    if (c.left != 4u * ((uint64_t)n + 1u) + 8u * (uint64_t)np) return RAD_ERROR_FORMAT;
    if ((r = rad__get_words(&b->hooks, &c, (uint64_t)n + 1u, (void **)&p->mat_begin))) return r;
    p->mat_id = (uint32_t *)rad__calloc(&b->hooks, np ? np : 1, sizeof(uint32_t));
    p->mat_frac = (float *)rad__calloc(&b->hooks, np ? np : 1, sizeof(float));
    if (!p->mat_id || !p->mat_frac) return RAD_ERROR_OUT_OF_MEMORY;
    for (q = 0; q < np; ++q)
        if (!rad__get_u32(&c, &p->mat_id[q]) || !rad__get_f32(&c, &p->mat_frac[q]) ||
            p->mat_id[q] >= b->scene->material_count || !(p->mat_frac[q] >= 0.0f && p->mat_frac[q] <= 1.0f))
            return RAD_ERROR_FORMAT;
    if (p->mat_begin[0] != 0 || p->mat_begin[n] != np) return RAD_ERROR_FORMAT;
    for (i = 0; i < n; ++i) {
        double sum = 0.0;
        if (p->mat_begin[i + 1] <= p->mat_begin[i] || p->mat_begin[i + 1] > np) return RAD_ERROR_FORMAT;
        for (q = p->mat_begin[i]; q < p->mat_begin[i + 1]; ++q) sum += p->mat_frac[q];
        /* Earlier writers summed many pieces' areas in float and stored sums up to
         * ~1e-4 off: take sums within 1e-3 and make them exact. */
        if (!(sum >= 1.0 - 1e-3 && sum <= 1.0 + 1e-3)) return RAD_ERROR_FORMAT;
        for (q = p->mat_begin[i]; q < p->mat_begin[i + 1]; ++q) p->mat_frac[q] = (float)(p->mat_frac[q] / sum);
    }
    return RAD_OK;
}

/* PATCHES: per-patch arrays, their ranges, and the (cell, axis) index rebuilt from them. */
static rad_result rad__read_patches(const rad__radb_file *f, rad_bake *b)
{
    const rad_hooks *hooks = &b->hooks;
    rad__patches *p = &b->patches;
    uint32_t n = f->n, n2, *ax = NULL, i;
    uint64_t ncells = (uint64_t)p->dims[0] * p->dims[1] * p->dims[2];
    rad_result r;
    rad__cursor c;
    rad__open_section(f, RAD__SEC_PATCHES, &c);
    if (!rad__get_u32(&c, &n2) || n2 != n) return RAD_ERROR_FORMAT;
    if (c.left != (uint64_t)n * 4u * 15u) return RAD_ERROR_FORMAT;
    if ((r = rad__get_words(hooks, &c, 3u * (uint64_t)n, (void **)&p->pos))) return r;
    if ((r = rad__get_words(hooks, &c, 3u * (uint64_t)n, (void **)&p->nrm))) return r;
    if ((r = rad__get_words(hooks, &c, n, (void **)&p->area))) return r;
    if ((r = rad__get_words(hooks, &c, 3u * (uint64_t)n, (void **)&p->albedo))) return r;
    if ((r = rad__get_words(hooks, &c, 3u * (uint64_t)n, (void **)&p->emission))) return r;
    if ((r = rad__get_words(hooks, &c, n, (void **)&p->cell))) return r;
    if ((r = rad__get_words(hooks, &c, n, (void **)&ax))) return r;
    p->axis = (uint8_t *)rad__calloc(hooks, n, 1);
    if (!p->axis) {
        rad__free(hooks, ax);
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    for (i = 0; i < n; ++i) {
        if (ax[i] > 5 || p->cell[i] >= ncells) {
            rad__free(hooks, ax);
            return RAD_ERROR_FORMAT;
        }
        p->axis[i] = (uint8_t)ax[i];
    }
    rad__free(hooks, ax);
    if (!rad__all_finite(p->pos, 3u * (uint64_t)n) || !rad__all_finite(p->nrm, 3u * (uint64_t)n) ||
        !rad__all_finite(p->area, n) || !rad__all_finite(p->albedo, 3u * (uint64_t)n) ||
        !rad__all_finite(p->emission, 3u * (uint64_t)n) || !rad__all_unit(p->nrm, n))
        return RAD_ERROR_FORMAT;
    for (i = 0; i < 3 * n; ++i)
        if (p->albedo[i] < 0.0f || p->albedo[i] >= 1.0f || p->emission[i] < 0.0f) return RAD_ERROR_FORMAT;
    for (i = 0; i < n; ++i)
        if (!(p->area[i] > 0.0f)) return RAD_ERROR_FORMAT;
    r = rad__patches_index(hooks, p);
    if (r == RAD_ERROR_OUT_OF_MEMORY) return r;
    if (r) return RAD_ERROR_FORMAT;
    b->rho = (float *)rad__calloc(hooks, n, 3 * sizeof(float));
    if (!b->rho) return RAD_ERROR_OUT_OF_MEMORY;
    memcpy(b->rho, p->albedo, (size_t)n * 3 * sizeof(float));
    return RAD_OK;
}

/* SAMPLES: the sample points, grouped by patch (ranges from 0, non-decreasing, to the count). */
static rad_result rad__read_samples(const rad__radb_file *f, rad_bake *b)
{
    const rad_hooks *hooks = &b->hooks;
    rad__patches *p = &b->patches;
    uint32_t n = f->n, ns, i;
    rad_result r;
    rad__cursor c;
    rad__open_section(f, RAD__SEC_SAMPLES, &c);
    if (!rad__get_u32(&c, &ns) || ns != p->sample_count || ns == 0 || ns > 0x7fffffffu) return RAD_ERROR_FORMAT;
    if (c.left != ((uint64_t)n + 1u) * 4u + (uint64_t)ns * 28u) return RAD_ERROR_FORMAT;
    if ((r = rad__get_words(hooks, &c, (uint64_t)n + 1u, (void **)&p->sample_begin))) return r;
    if ((r = rad__get_words(hooks, &c, 3u * (uint64_t)ns, (void **)&p->sample_pos))) return r;
    if ((r = rad__get_words(hooks, &c, 3u * (uint64_t)ns, (void **)&p->sample_nrm))) return r;
    if ((r = rad__get_words(hooks, &c, ns, (void **)&p->sample_area))) return r;
    if (p->sample_begin[0] != 0 || p->sample_begin[n] != ns) return RAD_ERROR_FORMAT;
    for (i = 0; i < n; ++i)
        if (p->sample_begin[i + 1] < p->sample_begin[i]) return RAD_ERROR_FORMAT;
    if (!rad__all_finite(p->sample_pos, 3u * (uint64_t)ns) ||
        !rad__all_finite(p->sample_nrm, 3u * (uint64_t)ns) || !rad__all_finite(p->sample_area, ns) ||
        !rad__all_unit(p->sample_nrm, ns))
        return RAD_ERROR_FORMAT;
    return RAD_OK;
}

/* S_F32 and F_F32 (sizes already checked against INFO): finite, non-negative entries. */
static rad_result rad__read_float_matrices(const rad__radb_file *f, rad_bake *b)
{
    const rad_hooks *hooks = &b->hooks;
    size_t nn = (size_t)f->n * f->n;
    rad_result r;
    rad__cursor c;
    int k;
    if (f->has_s) {
        rad__open_section(f, RAD__SEC_S_F32, &c);
        for (k = 0; k < 3; ++k) {
            if ((r = rad__get_words(hooks, &c, nn, (void **)&b->S[k]))) return r;
            if (!rad__all_nonneg(b->S[k], nn)) return RAD_ERROR_FORMAT;
        }
    }
    if (f->has_f) {
        rad__open_section(f, RAD__SEC_F_F32, &c);
        if ((r = rad__get_words(hooks, &c, nn, (void **)&b->F))) return r;
        if (!rad__all_nonneg(b->F, nn)) return RAD_ERROR_FORMAT;
    }
    b->info.patch_count = f->n;
    b->info.voxel_size = b->patches.h;
    for (k = 0; k < 3; ++k) {
        b->info.grid[k] = b->patches.dims[k];
        b->info.grid_origin[k] = b->patches.origin[k];
    }
    b->info.samples_total = b->patches.sample_count;
    b->info.bytes_s = f->has_s ? (uint64_t)nn * 12u : 0u;
    b->info.bytes_f = f->has_f ? (uint64_t)nn * 4u : 0u;
    b->info.bytes_matrix = b->info.bytes_s;
    return RAD_OK;
}

/* TILES (block-sparse BC1): the index's sizes first (64-bit, each bounded before the next
 * product), then its values through the same check the backends use. bbytes: the block bytes
 * COMP claims. */
static rad_result rad__read_tiles(const rad__radb_file *f, rad_bake *b, uint32_t n4, uint64_t bbytes)
{
    rad__compressed *cp = &b->comp;
    rad_bake_info *in = &b->info;
    uint32_t ts = 0, T = 0, tc = 0, zero = 1;
    uint64_t per;
    rad_result r;
    rad__cursor c;
    rad__open_section(f, RAD__SEC_TILES, &c);
    if (!rad__get_u32(&c, &ts) || !rad__get_u32(&c, &T) || !rad__get_u32(&c, &tc) || !rad__get_u32(&c, &zero))
        return RAD_ERROR_FORMAT;
    if (zero != 0 || ts < 4u || ts % 4u || ts > RAD__TILE_MAX || T != rad__tiles_side(n4, ts)) return RAD_ERROR_FORMAT;
    if ((uint64_t)tc > (uint64_t)T * T) return RAD_ERROR_FORMAT;
    if (f->secsize[RAD__SEC_TILES] != RAD__TILES_HEAD + 4u * ((uint64_t)T + 1u) + 4u * (uint64_t)tc)
        return RAD_ERROR_FORMAT;
    per = (uint64_t)(ts / 4u) * (ts / 4u) * 8u; /* <= 2^31; tc < 2^32: the product fits */
    if (bbytes != per * tc) return RAD_ERROR_FORMAT;
    if (bbytes > (uint64_t)(size_t)-1) return RAD_ERROR_LIMIT;
    if ((r = rad__get_words(&b->hooks, &c, (uint64_t)T + 1u, (void **)&cp->tile_row_start))) return r;
    if ((r = rad__get_words(&b->hooks, &c, tc, (void **)&cp->tile_col))) return r;
    if (rad__tiles_check(n4, ts, tc, cp->tile_row_start, cp->tile_col, (size_t)bbytes) != RAD_OK)
        return RAD_ERROR_FORMAT;
    cp->tile_size = ts;
    cp->tile_count = tc;
    in->tile_size = ts;
    in->tiles_stored = tc;
    in->tiles_total = (uint64_t)T * T > 0xffffffffu ? 0xffffffffu : T * T; /* info only: saturates */
    return RAD_OK;
}

/* OUTLIERS: count entries (row, col, RGB), in range, finite and non-negative. */
static rad_result rad__read_outliers(const rad__radb_file *f, rad_bake *b, uint64_t ocount)
{
    rad__compressed *cp = &b->comp;
    uint32_t n = f->n;
    size_t o;
    rad__cursor c;
    int k;
    rad__open_section(f, RAD__SEC_OUTLIERS, &c);
    for (o = 0; o < (size_t)ocount; ++o) {
        rad_outlier *ol = &cp->outliers[o];
        rad__get_u32(&c, &ol->row);
        rad__get_u32(&c, &ol->col);
        for (k = 0; k < 3; ++k) rad__get_f32(&c, &ol->rgb[k]);
        if (ol->row >= n || ol->col >= n) return RAD_ERROR_FORMAT;
        for (k = 0; k < 3; ++k)
            if (!rad__isfinite(ol->rgb[k]) || ol->rgb[k] < 0.0f) return RAD_ERROR_FORMAT;
    }
    cp->outlier_count = (size_t)ocount;
    return RAD_OK;
}

/* COMP and the sections of compressed S it implies: TILES (optional), PERM, BC1, OUTLIERS,
 * ROW_SCALE. */
static rad_result rad__read_compressed(const rad__radb_file *f, rad_bake *b)
{
    const rad_hooks *hooks = &b->hooks;
    rad__compressed *cp = &b->comp;
    rad_bake_info *in = &b->info;
    uint32_t n = f->n, fmt = 0, n4 = 0, zl = 0, om = 0, reo = 0, qual = 0, lo = 0, hi = 0, floor_tile = 0;
    float ov = 0, sh = 0, lr = 0, sr = 0;
    uint64_t ocount, bbytes;
    size_t o;
    rad_result r;
    rad__cursor c;
    int k;
    rad__open_section(f, RAD__SEC_COMP, &c);
    if (c.left != 4u * RAD__COMP_WORDS) return RAD_ERROR_FORMAT;
    rad__get_u32(&c, &fmt);
    rad__get_u32(&c, &n4);
    rad__get_u32(&c, &zl);
    rad__get_u32(&c, &om);
    rad__get_f32(&c, &ov);
    rad__get_f32(&c, &sh);
    for (k = 0; k < 3; ++k) rad__get_f32(&c, &in->log_ref[k]);
    rad__get_u32(&c, &reo);
    rad__get_u32(&c, &qual);
    rad__get_f32(&c, &lr);
    rad__get_f32(&c, &sr);
    rad__get_u32(&c, &lo);
    rad__get_u32(&c, &hi);
    ocount = (uint64_t)lo | ((uint64_t)hi << 32);
    rad__get_u32(&c, &lo);
    rad__get_u32(&c, &hi);
    bbytes = (uint64_t)lo | ((uint64_t)hi << 32);
    rad__get_u32(&c, &floor_tile);
    if (floor_tile && (floor_tile < 4u || floor_tile % 4u || floor_tile > RAD__TILE_MAX)) return RAD_ERROR_FORMAT;
    if (fmt != RAD_FORMAT_BC1 || n4 != ((n + 3u) & ~3u) || zl == 0 || zl >= 255u || om > RAD_OUTLIERS_NONE ||
        !rad__isfinite(ov) || !(sh > 0.0f && sh <= 80.0f) || reo > RAD__FILE_REORDER_MAX ||
        qual > RAD_BC1_LEVEL_MAX || !rad__isfinite(lr) || !rad__isfinite(sr))
        return RAD_ERROR_FORMAT;
    for (k = 0; k < 3; ++k)
        if (!(in->log_ref[k] > 0.0f) || !rad__isfinite(in->log_ref[k])) return RAD_ERROR_FORMAT;
    if (f->sec[RAD__SEC_TILES]) {
        if ((r = rad__read_tiles(f, b, n4, bbytes))) return r;
    } else if (bbytes != (uint64_t)(n4 / 4) * (n4 / 4) * 8u) {
        return RAD_ERROR_FORMAT;
    }
    if (!f->sec[RAD__SEC_PERM] || f->secsize[RAD__SEC_PERM] != 4u * (uint64_t)n) return RAD_ERROR_FORMAT;
    if (!f->sec[RAD__SEC_BC1] || f->secsize[RAD__SEC_BC1] != bbytes) return RAD_ERROR_FORMAT;
    if (!f->sec[RAD__SEC_OUTLIERS] || ocount > (uint64_t)n * n || f->secsize[RAD__SEC_OUTLIERS] != 20u * ocount)
        return RAD_ERROR_FORMAT;
    if (bbytes > (uint64_t)(size_t)-1) return RAD_ERROR_LIMIT;
    rad__open_section(f, RAD__SEC_PERM, &c);
    if ((r = rad__get_words(hooks, &c, n, (void **)&cp->perm))) return r;
    if (!rad__perm_valid(n, cp->perm)) return RAD_ERROR_FORMAT;
    if (!f->sec[RAD__SEC_ROW_SCALE] || f->secsize[RAD__SEC_ROW_SCALE] != 12u * (uint64_t)n) return RAD_ERROR_FORMAT;
    rad__open_section(f, RAD__SEC_ROW_SCALE, &c);
    if ((r = rad__get_words(hooks, &c, 3u * (uint64_t)n, (void **)&cp->row_scale))) return r;
    for (o = 0; o < 3u * (size_t)n; ++o)
        if (!(cp->row_scale[o] >= 0.0f) || !rad__isfinite(cp->row_scale[o])) return RAD_ERROR_FORMAT; /* 0: an all-zero row */
    cp->blocks = (uint8_t *)rad__alloc(hooks, bbytes ? (size_t)bbytes : 1u); /* 0: no tile stored */
    cp->outliers = (rad_outlier *)rad__calloc(hooks, ocount ? (size_t)ocount : 1u, sizeof(rad_outlier));
    if (!cp->blocks || !cp->outliers) return RAD_ERROR_OUT_OF_MEMORY;
    memcpy(cp->blocks, f->sec[RAD__SEC_BC1], (size_t)bbytes);
    cp->block_bytes = (size_t)bbytes;
    if ((r = rad__read_outliers(f, b, ocount))) return r;
    cp->floor_tile = floor_tile;
    cp->format = fmt;
    cp->n4 = n4;
    cp->zero_level = zl;
    cp->outlier_mode = om;
    cp->outlier_value = ov;
    in->format = fmt;
    in->shift = sh;
    in->reorder = reo + RAD_REORDER_NONE;
    in->quality = qual + RAD_QUALITY_FAST;
    in->log_rmse = lr;
    in->s_rel_rmse = sr;
    in->outlier_count = ocount;
    in->bytes_matrix = rad__compressed_bytes(n, cp);
    return RAD_OK;
}

rad_result rad_bake_load_memory(const void *data, size_t size, const rad_hooks *hooks_in,
                                rad_bake **out)
{
    rad__radb_file f;
    rad_hooks hooks;
    rad_bake *b;
    rad_result r;
    if (!out || (!data && size)) return RAD_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    memset(&hooks, 0, sizeof hooks);
    if (hooks_in) hooks = *hooks_in;
    memset(&f, 0, sizeof f);
    r = rad__read_header((const unsigned char *)data, size, &f);
    if (!r) r = rad__read_table(&f);
    if (r) return r;

    b = (rad_bake *)rad__calloc(&hooks, 1, sizeof *b);
    if (!b) return RAD_ERROR_OUT_OF_MEMORY;
    b->hooks = hooks;
    r = rad__read_info(&f, b);
    if (!r) r = rad__read_scene(&f, b);
    if (!r) {
        b->scene->duplicate_count = f.dup_count;
        b->scene->duplicate_area = f.dup_area;
    }
    if (!r) r = rad__read_names(&f, b);
    if (!r) r = rad__read_uvs(&f, b);
    if (!r) r = rad__read_patches(&f, b);
    if (!r) r = rad__read_samples(&f, b);
    if (!r) r = rad__read_patch_mats(&f, b);
    if (!r) r = rad__read_float_matrices(&f, b);
    if (!r && f.sec[RAD__SEC_COMP]) r = rad__read_compressed(&f, b);
    if (r) {
        rad_bake_destroy(b);
        return r;
    }
    b->info.file_version = f.version;
    *out = b;
    return RAD_OK;
}

rad_result rad_bake_load(const char *path, const rad_hooks *hooks_in, rad_bake **out)
{
    rad_hooks hooks;
    FILE *f;
    long len;
    unsigned char *buf;
    rad_result r;
    size_t got;
    if (!path || !out) return RAD_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    memset(&hooks, 0, sizeof hooks);
    if (hooks_in) hooks = *hooks_in;
    f = fopen(path, "rb");
    if (!f) return RAD_ERROR_IO;
    /* A directory opens on some systems and reports an absurd length: read one byte first. */
    {
        int c0 = fgetc(f);
        if (c0 == EOF && ferror(f)) {
            fclose(f);
            return RAD_ERROR_IO;
        }
    }
    if (fseek(f, 0, SEEK_END) != 0 || (len = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0) {
        fclose(f);
        return RAD_ERROR_IO;
    }
    buf = (unsigned char *)rad__alloc(&hooks, (size_t)len + 1u);
    if (!buf) {
        fclose(f);
        return RAD_ERROR_OUT_OF_MEMORY;
    }
    got = fread(buf, 1, (size_t)len, f);
    fclose(f);
    if (got != (size_t)len) {
        rad__free(&hooks, buf);
        return RAD_ERROR_IO;
    }
    r = rad_bake_load_memory(buf, got, &hooks, out);
    rad__free(&hooks, buf);
    return r;
}
