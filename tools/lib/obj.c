/* obj.c - Wavefront OBJ + MTL loader (see obj.h for the accepted dialect and the choices).
 *
 * The whole file is read into one buffer and parsed in place with a hand-written,
 * locale-independent number parser; output arrays grow geometrically. Every read is bounded
 * by the line end, so malformed input can only produce an error, never an over-read. */
#include "obj.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define NO_INDEX UINT32_MAX
/* Names given when the file gives none (obj.h: faces before any usemtl / o / g). */
#define RAD__OBJ_DEFAULT_MATERIAL "(default)"
#define RAD__OBJ_DEFAULT_GROUP "default"

/* ---------------------------------------------------------------- messages */
static void set_err(char *err, size_t err_size, const char *fmt, ...)
{
    va_list ap;
    if (!err || err_size == 0)
        return;
    va_start(ap, fmt);
    vsnprintf(err, err_size, fmt, ap);
    va_end(ap);
}

/* ---------------------------------------------------------------- growable arrays */
/* Ensures *cap >= need elements of size elem; doubles so appends are amortised O(1). */
static int grow(void **ptr, size_t *cap, size_t need, size_t elem)
{
    size_t n;
    void *p;
    if (need <= *cap)
        return 0;
    n = *cap ? *cap : 16;
    while (n < need) {
        if (n > SIZE_MAX / 2)
            return -1;
        n *= 2;
    }
    if (n > SIZE_MAX / elem)
        return -1;
    p = realloc(*ptr, n * elem);
    if (!p)
        return -1;
    *ptr = p;
    *cap = n;
    return 0;
}

/* ---------------------------------------------------------------- string table */
/* Names -> dense indices, with an open-addressing hash so that files with many groups or
 * materials (sponza has 381 groups) do not go quadratic. */
typedef struct strtab {
    char **names;
    size_t count, cap;
    uint32_t *slots; /* index + 1, 0 = empty */
    size_t slot_cap; /* power of two */
} strtab;

static uint64_t hash_str(const char *s)
{
    uint64_t h = 1469598103934665603ull;
    while (*s) {
        h ^= (unsigned char)*s++;
        h *= 1099511628211ull;
    }
    return h;
}

static int strtab_find(const strtab *t, const char *s)
{
    size_t mask, i;
    if (!t->slot_cap)
        return -1;
    mask = t->slot_cap - 1;
    for (i = (size_t)hash_str(s) & mask;; i = (i + 1) & mask) {
        uint32_t v = t->slots[i];
        if (!v)
            return -1;
        if (strcmp(t->names[v - 1], s) == 0)
            return (int)(v - 1);
    }
}

static int strtab_rehash(strtab *t, size_t slot_cap)
{
    uint32_t *slots = (uint32_t *)calloc(slot_cap, sizeof *slots);
    size_t k;
    if (!slots)
        return -1;
    for (k = 0; k < t->count; k++) {
        size_t i = (size_t)hash_str(t->names[k]) & (slot_cap - 1);
        while (slots[i])
            i = (i + 1) & (slot_cap - 1);
        slots[i] = (uint32_t)(k + 1);
    }
    free(t->slots);
    t->slots = slots;
    t->slot_cap = slot_cap;
    return 0;
}

/* Finds or inserts s; *index gets its position, *added whether it is new. -1 = no memory. */
static int strtab_add(strtab *t, const char *s, uint32_t *index, int *added)
{
    int found = strtab_find(t, s);
    size_t len;
    char *copy;
    if (found >= 0) {
        *index = (uint32_t)found;
        if (added)
            *added = 0;
        return 0;
    }
    if (t->count >= UINT32_MAX - 1)
        return -1;
    if ((t->count + 1) * 2 > t->slot_cap &&
        strtab_rehash(t, t->slot_cap ? t->slot_cap * 2 : 64) != 0)
        return -1;
    if (grow((void **)&t->names, &t->cap, t->count + 1, sizeof *t->names) != 0)
        return -1;
    len = strlen(s);
    copy = (char *)malloc(len + 1);
    if (!copy)
        return -1;
    memcpy(copy, s, len + 1);
    t->names[t->count] = copy;
    {
        size_t i = (size_t)hash_str(s) & (t->slot_cap - 1);
        while (t->slots[i])
            i = (i + 1) & (t->slot_cap - 1);
        t->slots[i] = (uint32_t)(t->count + 1);
    }
    *index = (uint32_t)t->count++;
    if (added)
        *added = 1;
    return 0;
}

static void strtab_free(strtab *t)
{
    size_t k;
    if (t->names)
        for (k = 0; k < t->count; k++)
            free(t->names[k]);
    free(t->names);
    free(t->slots);
    memset(t, 0, sizeof *t);
}

/* ---------------------------------------------------------------- lexing */
static int is_ws(char c)
{
    return c == ' ' || c == '\t' || c == '\v' || c == '\f';
}

static char *skip_ws(char *p, const char *e)
{
    while (p < e && is_ws(*p))
        p++;
    return p;
}

/* End of statement: line end, or a comment token. */
static int at_end(const char *p, const char *e)
{
    return p >= e || *p == '#';
}

static int token_end(const char *p, const char *e)
{
    return p >= e || is_ws(*p);
}

typedef struct lines {
    char *p, *end;
    size_t next_line; /* physical line number of the next line */
    size_t bad_line;
} lines;

static void lines_init(lines *L, char *buf, size_t len)
{
    L->p = buf;
    L->end = buf + len;
    /* A UTF-8 byte order mark and a DOS end-of-file ^Z are harmless text-editor artefacts. */
    if (len >= 3 && (unsigned char)buf[0] == 0xEF && (unsigned char)buf[1] == 0xBB &&
        (unsigned char)buf[2] == 0xBF)
        L->p += 3;
    if (L->end > L->p && L->end[-1] == 0x1A)
        L->end--;
    L->next_line = 1;
    L->bad_line = 0;
}

/* Next logical line in [*ls, *le) starting at physical line *lineno. Returns 1, 0 at the
 * end, -1 on a control byte (binary data; L->bad_line says where). A trailing backslash joins
 * the next physical line (blanked in place, so the logical line stays contiguous). */
static int next_line(lines *L, char **ls, char **le, size_t *lineno)
{
    char *s = L->p, *q = s;
    if (L->p >= L->end)
        return 0;
    *lineno = L->next_line;
    for (;;) {
        char *e, *n;
        while (q < L->end) {
            unsigned char c = (unsigned char)*q;
            if (c == '\n' || c == '\r')
                break;
            if ((c < 0x20 && c != '\t' && c != '\v' && c != '\f') || c == 0x7F) {
                L->bad_line = L->next_line;
                return -1;
            }
            q++;
        }
        e = q;
        n = q;
        if (n < L->end) {
            if (*n == '\r') {
                n++;
                if (n < L->end && *n == '\n')
                    n++;
            } else {
                n++;
            }
            L->next_line++;
            if (e > s && e[-1] == '\\') {
                char *t;
                e[-1] = ' ';
                for (t = e; t < n; t++)
                    *t = ' ';
                q = n;
                continue;
            }
        }
        L->p = n;
        *ls = s;
        *le = e;
        return 1;
    }
}

/* ---------------------------------------------------------------- numbers */
static const double pow10_exact[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                       1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                       1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

static int match_word(const char *p, const char *e, const char *w)
{
    size_t n = strlen(w), i;
    if ((size_t)(e - p) < n)
        return 0;
    for (i = 0; i < n; i++)
        if ((p[i] | 0x20) != w[i])
            return 0;
    return 1;
}

/* A real number token at *pp: [+-] digits [. digits] [(e|E) [+-] digits], or inf/infinity/nan
 * (so that they can be reported as non-finite rather than malformed). 0 = ok, -1 = malformed.
 * Up to 19 significant digits are kept; with <= 15 digits and |exp| <= 22 the result is exact
 * (Clinger's fast path), otherwise within an ulp or so of double, far below float precision. */
static int parse_real(char **pp, const char *e, double *out)
{
    char *p = *pp;
    int neg = 0, any = 0, digits = 0;
    uint64_t mant = 0;
    long exp10 = 0;
    double v;
    if (p < e && (*p == '+' || *p == '-')) {
        neg = *p == '-';
        p++;
    }
    if (p < e && ((*p | 0x20) == 'i' || (*p | 0x20) == 'n')) {
        if (match_word(p, e, "infinity"))
            p += 8, v = HUGE_VAL;
        else if (match_word(p, e, "inf"))
            p += 3, v = HUGE_VAL;
        else if (match_word(p, e, "nan"))
            p += 3, v = NAN;
        else
            return -1;
        if (!token_end(p, e))
            return -1;
        *out = neg ? -v : v;
        *pp = p;
        return 0;
    }
    while (p < e && *p >= '0' && *p <= '9') {
        any = 1;
        if (digits < 19) {
            mant = mant * 10 + (uint64_t)(*p - '0');
            if (mant)
                digits++;
        } else {
            exp10++;
        }
        p++;
    }
    if (p < e && *p == '.') {
        p++;
        while (p < e && *p >= '0' && *p <= '9') {
            any = 1;
            if (digits < 19) {
                mant = mant * 10 + (uint64_t)(*p - '0');
                exp10--;
                if (mant)
                    digits++;
            }
            p++;
        }
    }
    if (!any)
        return -1;
    if (p < e && (*p == 'e' || *p == 'E')) {
        int eneg = 0, edig = 0;
        long ex = 0;
        p++;
        if (p < e && (*p == '+' || *p == '-')) {
            eneg = *p == '-';
            p++;
        }
        while (p < e && *p >= '0' && *p <= '9') {
            if (ex < 100000)
                ex = ex * 10 + (*p - '0');
            edig = 1;
            p++;
        }
        if (!edig)
            return -1;
        exp10 += eneg ? -ex : ex;
    }
    if (!token_end(p, e))
        return -1;
    if (mant == 0)
        v = 0.0;
    else if (digits <= 15 && exp10 >= -22 && exp10 <= 22)
        v = exp10 >= 0 ? (double)mant * pow10_exact[exp10] : (double)mant / pow10_exact[-exp10];
    else if (exp10 > 400)
        v = HUGE_VAL;
    else if (exp10 < -450)
        v = 0.0;
    else /* two factors so that neither under/overflows on its own */
        v = (double)mant * pow(10.0, (double)(exp10 / 2)) * pow(10.0, (double)(exp10 - exp10 / 2));
    *out = neg ? -v : v;
    *pp = p;
    return 0;
}

/* A signed integer index (saturating far above UINT32_MAX). 0 = ok, -1 = malformed. */
static int parse_int(char **pp, const char *e, int64_t *out)
{
    char *p = *pp;
    int neg = 0, any = 0;
    int64_t v = 0;
    if (p < e && (*p == '+' || *p == '-')) {
        neg = *p == '-';
        p++;
    }
    while (p < e && *p >= '0' && *p <= '9') {
        if (v < (int64_t)1 << 40)
            v = v * 10 + (*p - '0');
        any = 1;
        p++;
    }
    if (!any)
        return -1;
    *out = neg ? -v : v;
    *pp = p;
    return 0;
}

/* 1-based or negative (relative) index into count elements -> 0-based. */
static int resolve_index(int64_t idx, size_t count, uint32_t *out)
{
    if (idx > 0 && (uint64_t)idx <= (uint64_t)count) {
        *out = (uint32_t)(idx - 1);
        return 0;
    }
    if (idx < 0 && (uint64_t)(-idx) <= (uint64_t)count) {
        *out = (uint32_t)((int64_t)count + idx);
        return 0;
    }
    return -1;
}

/* ---------------------------------------------------------------- loader state */
typedef struct loader {
    float *pos;
    size_t nv, cap_pos; /* cap in floats */
    uint32_t *idx;
    size_t cap_idx;
    uint32_t *tmat, *tgrp;
    size_t nt, cap_tmat, cap_tgrp;
    size_t nvt, nvn;
    float *uv;           /* 2 per vt (u, v) */
    size_t cap_uv;       /* in floats */
    uint32_t *tuv;       /* 3 per triangle: its corners' vt, NO_INDEX where a corner has none */
    size_t cap_tuv;
    uint32_t *face_t;    /* the face's vt per corner */
    size_t cap_face_t;

    strtab groups;
    char *pending_group; /* name of the o/g in effect, added to groups at its first face */
    uint32_t cur_group;  /* NO_INDEX until the pending name gets a face */

    strtab used;         /* usemtl names, resolved against mats at the end */
    size_t *used_line;
    size_t cap_used_line;
    uint32_t cur_used;   /* NO_INDEX = built-in default material */
    int any_default;

    strtab mats;         /* MTL materials */
    rad_material *mat;
    size_t cap_mat;
    size_t mtl_files;

    uint32_t *face;
    size_t cap_face;
    char *scratch;
    size_t cap_scratch;

    char *obj_dir;       /* directory prefix for mtllib, "" = current; NULL in memory mode */
    int memory_mode;
    char *err;
    size_t err_size;
} loader;

static void loader_free(loader *L)
{
    free(L->pos);
    free(L->idx);
    free(L->tmat);
    free(L->tgrp);
    strtab_free(&L->groups);
    free(L->pending_group);
    strtab_free(&L->used);
    free(L->used_line);
    strtab_free(&L->mats);
    free(L->mat);
    free(L->face);
    free(L->uv);
    free(L->tuv);
    free(L->face_t);
    free(L->scratch);
    free(L->obj_dir);
    memset(L, 0, sizeof *L);
}

static rad_result oom(loader *L, const char *src, size_t line)
{
    if (line)
        set_err(L->err, L->err_size, "%s:%zu: out of memory", src, line);
    else
        set_err(L->err, L->err_size, "%s: out of memory", src);
    return RAD_ERROR_OUT_OF_MEMORY;
}

/* Copies the rest of the statement into L->scratch as a name: trimmed, whitespace runs
 * collapsed to one space, stopping at a token that starts with '#'. -1 = no memory. */
static int take_name(loader *L, char *p, const char *e, const char **name)
{
    size_t n = 0;
    if (grow((void **)&L->scratch, &L->cap_scratch, (size_t)(e - p) + 1, 1) != 0)
        return -1;
    p = skip_ws(p, e);
    while (!at_end(p, e)) {
        if (n)
            L->scratch[n++] = ' ';
        while (p < e && !is_ws(*p))
            L->scratch[n++] = *p++;
        p = skip_ws(p, e);
    }
    L->scratch[n] = '\0';
    *name = L->scratch;
    return 0;
}

/* Short printable copy of the token at p, for messages. */
static const char *token_text(const char *p, const char *e, char *buf, size_t size)
{
    size_t n = 0;
    while (p < e && !is_ws(*p) && n + 1 < size)
        buf[n++] = *p++;
    buf[n] = '\0';
    return buf;
}

/* ---------------------------------------------------------------- MTL */
static rad_result mtl_color(loader *L, char *p, const char *e, const char *src, size_t line,
                            const char *key, float out[3])
{
    double v[3];
    int n = 0, k;
    char tok[40];
    p = skip_ws(p, e);
    while (!at_end(p, e)) {
        char *t = p;
        if (n == 3 || parse_real(&p, e, &v[n]) != 0) {
            set_err(L->err, L->err_size, "%s:%zu: %s: %s '%s' (expected 1 or 3 numbers)", src,
                    line, key, n == 3 ? "extra value" : "malformed number",
                    token_text(t, e, tok, sizeof tok));
            return RAD_ERROR_FORMAT;
        }
        n++;
        p = skip_ws(p, e);
    }
    if (n != 1 && n != 3) {
        set_err(L->err, L->err_size, "%s:%zu: %s: expected 1 or 3 numbers, got %d", src, line,
                key, n);
        return RAD_ERROR_FORMAT;
    }
    if (n == 1)
        v[1] = v[2] = v[0];
    for (k = 0; k < 3; k++) {
        out[k] = (float)v[k];
        if (!isfinite(out[k])) {
            set_err(L->err, L->err_size, "%s:%zu: %s: non-finite value", src, line, key);
            return RAD_ERROR_NONFINITE;
        }
    }
    return RAD_OK;
}

static rad_result parse_mtl(loader *L, char *buf, size_t len, const char *src)
{
    lines lin;
    char *ls, *le;
    size_t line = 0;
    int r;
    long cur = -1;
    lines_init(&lin, buf, len);
    L->mtl_files++;
    while ((r = next_line(&lin, &ls, &le, &line)) > 0) {
        char *p = skip_ws(ls, le), *kw;
        size_t kl;
        rad_result rr;
        if (at_end(p, le))
            continue;
        kw = p;
        while (p < le && !is_ws(*p))
            p++;
        kl = (size_t)(p - kw);
        if (kl == 6 && memcmp(kw, "newmtl", 6) == 0) {
            const char *name;
            uint32_t index;
            int added;
            if (take_name(L, p, le, &name) != 0)
                return oom(L, src, line);
            if (!name[0]) {
                set_err(L->err, L->err_size, "%s:%zu: newmtl without a name", src, line);
                return RAD_ERROR_FORMAT;
            }
            if (strtab_add(&L->mats, name, &index, &added) != 0 ||
                grow((void **)&L->mat, &L->cap_mat, L->mats.count, sizeof *L->mat) != 0)
                return oom(L, src, line);
            /* Defaults; a redefinition starts afresh (last definition wins). */
            L->mat[index].albedo[0] = L->mat[index].albedo[1] = L->mat[index].albedo[2] = 0.8f;
            L->mat[index].emission[0] = L->mat[index].emission[1] = L->mat[index].emission[2] = 0.0f;
            cur = (long)index;
        } else if (kl == 2 && (memcmp(kw, "Kd", 2) == 0 || memcmp(kw, "Ke", 2) == 0)) {
            const char *key = kw[1] == 'd' ? "Kd" : "Ke";
            if (cur < 0) {
                set_err(L->err, L->err_size, "%s:%zu: %s before any newmtl", src, line, key);
                return RAD_ERROR_FORMAT;
            }
            rr = mtl_color(L, p, le, src, line, key,
                           kw[1] == 'd' ? L->mat[cur].albedo : L->mat[cur].emission);
            if (rr != RAD_OK)
                return rr;
        }
        /* Ka, Ks, Ns, Ni, d, Tr, illum, map_*, ... do not matter for diffuse radiosity. */
    }
    if (r < 0) {
        set_err(L->err, L->err_size, "%s:%zu: binary data (control byte) in MTL text", src,
                lin.bad_line);
        return RAD_ERROR_FORMAT;
    }
    return RAD_OK;
}

/* Reads a whole file into a malloc'd buffer. */
static rad_result read_file(const char *path, char **out, size_t *out_len, char *err,
                            size_t err_size, const char *who, size_t who_line)
{
    FILE *f = fopen(path, "rb");
    char *buf = NULL;
    size_t len = 0, cap = 0;
    struct stat st;
    if (!f) {
        if (who)
            set_err(err, err_size, "%s:%zu: cannot open mtllib '%s': %s", who, who_line, path,
                    strerror(errno));
        else
            set_err(err, err_size, "%s: cannot open: %s", path, strerror(errno));
        return RAD_ERROR_IO;
    }
    if (fstat(fileno(f), &st) == 0) {
        if (S_ISDIR(st.st_mode)) {
            fclose(f);
            set_err(err, err_size, "%s: is a directory", path);
            return RAD_ERROR_IO;
        }
        /* The size is only a hint (pipes, growing files): the loop reads until EOF. */
        if (S_ISREG(st.st_mode) && st.st_size > 0 && (uintmax_t)st.st_size < SIZE_MAX)
            cap = (size_t)st.st_size + 1;
    }
    if (cap == 0)
        cap = 65536;
    for (;;) {
        size_t n;
        if (len == cap && grow((void **)&buf, &cap, cap + 1, 1) != 0) {
            free(buf);
            fclose(f);
            set_err(err, err_size, "%s: out of memory", path);
            return RAD_ERROR_OUT_OF_MEMORY;
        }
        if (!buf) {
            buf = (char *)malloc(cap);
            if (!buf) {
                fclose(f);
                set_err(err, err_size, "%s: out of memory", path);
                return RAD_ERROR_OUT_OF_MEMORY;
            }
        }
        n = fread(buf + len, 1, cap - len, f);
        len += n;
        if (n == 0)
            break;
    }
    if (ferror(f)) {
        int e = errno;
        free(buf);
        fclose(f);
        set_err(err, err_size, "%s: read error: %s", path, strerror(e));
        return RAD_ERROR_IO;
    }
    fclose(f);
    *out = buf;
    *out_len = len;
    return RAD_OK;
}

static rad_result load_mtl_file(loader *L, const char *name, size_t namelen, const char *src,
                                size_t line)
{
    size_t dl = strlen(L->obj_dir);
    char *path;
    char *buf = NULL;
    size_t len = 0;
    rad_result r;
    int absolute = namelen > 0 && name[0] == '/';
    path = (char *)malloc(dl + namelen + 1);
    if (!path)
        return oom(L, src, line);
    if (absolute)
        dl = 0;
    memcpy(path, L->obj_dir, dl);
    memcpy(path + dl, name, namelen);
    path[dl + namelen] = '\0';
    r = read_file(path, &buf, &len, L->err, L->err_size, src, line);
    if (r == RAD_OK)
        r = parse_mtl(L, buf, len, path);
    free(buf);
    free(path);
    return r;
}

static rad_result do_mtllib(loader *L, char *p, char *e, const char *src, size_t line)
{
    const char *whole;
    rad_result r;
    if (L->memory_mode)
        return RAD_OK; /* the caller's mtl_text (if any) was parsed up front */
    if (take_name(L, p, e, &whole) != 0)
        return oom(L, src, line);
    /* Some exporters write one file name with spaces; prefer that when such a file exists. */
    if (strchr(whole, ' ')) {
        size_t dl = strlen(L->obj_dir), wl = strlen(whole);
        char *path = (char *)malloc(dl + wl + 1);
        FILE *f;
        if (!path)
            return oom(L, src, line);
        memcpy(path, L->obj_dir, dl);
        memcpy(path + dl, whole, wl + 1);
        f = fopen(whole[0] == '/' ? whole : path, "rb");
        free(path);
        if (f) {
            char *copy;
            fclose(f);
            copy = (char *)malloc(wl + 1);
            if (!copy)
                return oom(L, src, line);
            memcpy(copy, whole, wl + 1);
            r = load_mtl_file(L, copy, wl, src, line);
            free(copy);
            return r;
        }
    }
    p = skip_ws(p, e);
    while (!at_end(p, e)) {
        char *t = p;
        while (p < e && !is_ws(*p))
            p++;
        r = load_mtl_file(L, t, (size_t)(p - t), src, line);
        if (r != RAD_OK)
            return r;
        p = skip_ws(p, e);
    }
    return RAD_OK;
}

/* ---------------------------------------------------------------- OBJ statements */
static rad_result do_vertex(loader *L, char *p, char *e, const char *src, size_t line)
{
    double v[3];
    int n;
    char tok[40];
    if (L->nv >= UINT32_MAX) {
        set_err(L->err, L->err_size, "%s:%zu: more than %u vertices", src, line,
                (unsigned)UINT32_MAX);
        return RAD_ERROR_LIMIT;
    }
    for (n = 0;; n++) {
        char *t;
        double dummy;
        p = skip_ws(p, e);
        if (at_end(p, e))
            break;
        t = p;
        if (parse_real(&p, e, n < 3 ? &v[n] : &dummy) != 0) {
            set_err(L->err, L->err_size, "%s:%zu: malformed number '%s' in v", src, line,
                    token_text(t, e, tok, sizeof tok));
            return RAD_ERROR_FORMAT;
        }
    }
    if (n < 3) {
        set_err(L->err, L->err_size, "%s:%zu: v needs 3 coordinates, got %d", src, line, n);
        return RAD_ERROR_FORMAT;
    }
    if (grow((void **)&L->pos, &L->cap_pos, 3 * L->nv + 3, sizeof *L->pos) != 0)
        return oom(L, src, line);
    for (n = 0; n < 3; n++) {
        float f = (float)v[n];
        if (!isfinite(f)) {
            set_err(L->err, L->err_size, "%s:%zu: non-finite coordinate in v", src, line);
            return RAD_ERROR_NONFINITE;
        }
        L->pos[3 * L->nv + (size_t)n] = f;
    }
    L->nv++;
    return RAD_OK;
}

/* vt u [v [w]]: u and v kept (v = 0 when absent), w ignored. A non-finite value is kept as it
 * is (the CLI's scene loader then passes no UVs to the scene; rad_lightmap_create rejects it). */
static rad_result do_texcoord(loader *L, char *p, char *e, const char *src, size_t line)
{
    double v[2] = {0.0, 0.0}, dummy;
    int n;
    char tok[40];
    if (L->nvt >= UINT32_MAX) {
        set_err(L->err, L->err_size, "%s:%zu: more than %u texture coordinates", src, line,
                (unsigned)UINT32_MAX);
        return RAD_ERROR_LIMIT;
    }
    for (n = 0;; n++) {
        char *t;
        p = skip_ws(p, e);
        if (at_end(p, e))
            break;
        t = p;
        if (parse_real(&p, e, n < 2 ? &v[n] : &dummy) != 0) {
            set_err(L->err, L->err_size, "%s:%zu: malformed number '%s' in vt", src, line,
                    token_text(t, e, tok, sizeof tok));
            return RAD_ERROR_FORMAT;
        }
    }
    if (n < 1) {
        set_err(L->err, L->err_size, "%s:%zu: vt needs at least 1 coordinate", src, line);
        return RAD_ERROR_FORMAT;
    }
    if (grow((void **)&L->uv, &L->cap_uv, 2 * L->nvt + 2, sizeof *L->uv) != 0)
        return oom(L, src, line);
    L->uv[2 * L->nvt] = (float)v[0];
    L->uv[2 * L->nvt + 1] = (float)v[1];
    L->nvt++;
    return RAD_OK;
}

static rad_result face_index_error(loader *L, const char *src, size_t line, const char *what,
                                   int64_t idx, size_t count)
{
    set_err(L->err, L->err_size, "%s:%zu: %s index %lld %s (%zu defined so far)", src, line,
            what, (long long)idx, idx == 0 ? "is invalid (indices start at 1)" : "out of range",
            count);
    return RAD_ERROR_BAD_INDEX;
}

static rad_result do_face(loader *L, char *p, char *e, const char *src, size_t line)
{
    size_t n = 0, k, ntri;
    char tok[40];
    for (;;) {
        char *t;
        int64_t vi, ti = 0, ni = 0;
        int has_t = 0, has_n = 0;
        uint32_t resolved;
        p = skip_ws(p, e);
        if (at_end(p, e))
            break;
        t = p;
        if (parse_int(&p, e, &vi) != 0)
            goto malformed;
        if (p < e && *p == '/') {
            p++;
            if (p < e && *p == '/') { /* v//vn */
                p++;
                if (parse_int(&p, e, &ni) != 0)
                    goto malformed;
                has_n = 1;
            } else { /* v/vt or v/vt/vn */
                if (parse_int(&p, e, &ti) != 0)
                    goto malformed;
                has_t = 1;
                if (p < e && *p == '/') {
                    p++;
                    if (parse_int(&p, e, &ni) != 0)
                        goto malformed;
                    has_n = 1;
                }
            }
        }
        if (!token_end(p, e))
            goto malformed;
        if (resolve_index(vi, L->nv, &resolved) != 0)
            return face_index_error(L, src, line, "vertex", vi, L->nv);
        {
            uint32_t unused, tres = NO_INDEX;
            if (has_t && resolve_index(ti, L->nvt, &tres) != 0)
                return face_index_error(L, src, line, "texture coordinate", ti, L->nvt);
            if (has_n && resolve_index(ni, L->nvn, &unused) != 0)
                return face_index_error(L, src, line, "normal", ni, L->nvn);
            if (grow((void **)&L->face, &L->cap_face, n + 1, sizeof *L->face) != 0 ||
                grow((void **)&L->face_t, &L->cap_face_t, n + 1, sizeof *L->face_t) != 0)
                return oom(L, src, line);
            L->face_t[n] = tres;
        }
        L->face[n++] = resolved;
        continue;
    malformed:
        set_err(L->err, L->err_size, "%s:%zu: malformed face vertex '%s'", src, line,
                token_text(t, e, tok, sizeof tok));
        return RAD_ERROR_FORMAT;
    }
    if (n < 3) {
        set_err(L->err, L->err_size, "%s:%zu: face with %zu vertices (needs at least 3)", src,
                line, n);
        return RAD_ERROR_FORMAT;
    }
    ntri = n - 2;
    if (L->nt + ntri > UINT32_MAX) {
        set_err(L->err, L->err_size, "%s:%zu: more than %u triangles", src, line,
                (unsigned)UINT32_MAX);
        return RAD_ERROR_LIMIT;
    }
    if (L->cur_group == NO_INDEX) {
        if (strtab_add(&L->groups, L->pending_group ? L->pending_group : RAD__OBJ_DEFAULT_GROUP,
                       &L->cur_group, NULL) != 0)
            return oom(L, src, line);
    }
    if (grow((void **)&L->idx, &L->cap_idx, 3 * (L->nt + ntri), sizeof *L->idx) != 0 ||
        grow((void **)&L->tmat, &L->cap_tmat, L->nt + ntri, sizeof *L->tmat) != 0 ||
        grow((void **)&L->tgrp, &L->cap_tgrp, L->nt + ntri, sizeof *L->tgrp) != 0 ||
        grow((void **)&L->tuv, &L->cap_tuv, 3 * (L->nt + ntri), sizeof *L->tuv) != 0)
        return oom(L, src, line);
    if (L->cur_used == NO_INDEX)
        L->any_default = 1;
    for (k = 0; k < ntri; k++) { /* fan around the first vertex */
        uint32_t *tri = L->idx + 3 * L->nt;
        tri[0] = L->face[0];
        tri[1] = L->face[k + 1];
        tri[2] = L->face[k + 2];
        L->tuv[3 * L->nt] = L->face_t[0];
        L->tuv[3 * L->nt + 1] = L->face_t[k + 1];
        L->tuv[3 * L->nt + 2] = L->face_t[k + 2];
        L->tmat[L->nt] = L->cur_used;
        L->tgrp[L->nt] = L->cur_group;
        L->nt++;
    }
    return RAD_OK;
}

static rad_result parse_obj(loader *L, char *buf, size_t len, const char *src)
{
    lines lin;
    char *ls, *le;
    size_t line = 0;
    int r;
    lines_init(&lin, buf, len);
    while ((r = next_line(&lin, &ls, &le, &line)) > 0) {
        char *p = skip_ws(ls, le), *kw;
        size_t kl;
        rad_result rr = RAD_OK;
        if (at_end(p, le))
            continue;
        kw = p;
        while (p < le && !is_ws(*p))
            p++;
        kl = (size_t)(p - kw);
        if (kl == 1 && kw[0] == 'v') {
            rr = do_vertex(L, p, le, src, line);
        } else if ((kl == 1 && kw[0] == 'f') || (kl == 2 && kw[0] == 'f' && kw[1] == 'o')) {
            rr = do_face(L, p, le, src, line); /* "fo" is the old spelling of f */
        } else if (kl == 2 && kw[0] == 'v' && kw[1] == 't') {
            rr = do_texcoord(L, p, le, src, line);
        } else if (kl == 2 && kw[0] == 'v' && kw[1] == 'n') {
            L->nvn++;
        } else if (kl == 1 && (kw[0] == 'o' || kw[0] == 'g')) {
            const char *name;
            size_t nl;
            char *copy;
            if (take_name(L, p, le, &name) != 0)
                return oom(L, src, line);
            if (!name[0])
                name = RAD__OBJ_DEFAULT_GROUP;
            nl = strlen(name);
            copy = (char *)malloc(nl + 1);
            if (!copy)
                return oom(L, src, line);
            memcpy(copy, name, nl + 1);
            free(L->pending_group);
            L->pending_group = copy;
            L->cur_group = NO_INDEX;
        } else if (kl == 6 && memcmp(kw, "usemtl", 6) == 0) {
            const char *name;
            int added;
            if (take_name(L, p, le, &name) != 0)
                return oom(L, src, line);
            if (!name[0]) {
                set_err(L->err, L->err_size, "%s:%zu: usemtl without a name", src, line);
                return RAD_ERROR_FORMAT;
            }
            if (strtab_add(&L->used, name, &L->cur_used, &added) != 0 ||
                grow((void **)&L->used_line, &L->cap_used_line, L->used.count,
                     sizeof *L->used_line) != 0)
                return oom(L, src, line);
            if (added)
                L->used_line[L->cur_used] = line;
        } else if (kl == 6 && memcmp(kw, "mtllib", 6) == 0) {
            rr = do_mtllib(L, p, le, src, line);
        }
        /* vp, s, l, p, usemap, maplib, curv, surf, ... carry nothing a bake uses. */
        if (rr != RAD_OK)
            return rr;
    }
    if (r < 0) {
        set_err(L->err, L->err_size, "%s:%zu: binary data (control byte), not an OBJ text file",
                src, lin.bad_line);
        return RAD_ERROR_FORMAT;
    }
    return RAD_OK;
}

/* Resolves usemtl names, appends the built-in default if needed, and hands the arrays over. */
static rad_result finish(loader *L, const char *src, rad_obj *out)
{
    uint32_t *map = NULL;
    uint32_t def = NO_INDEX;
    size_t k;
    if (L->used.count) {
        map = (uint32_t *)malloc(L->used.count * sizeof *map);
        if (!map)
            return oom(L, src, 0);
    }
    for (k = 0; k < L->used.count; k++) {
        int m = strtab_find(&L->mats, L->used.names[k]);
        if (m < 0) {
            set_err(L->err, L->err_size, "%s:%zu: usemtl '%s': material not defined in %s", src,
                    L->used_line[k], L->used.names[k],
                    L->mtl_files ? "any loaded MTL" : "any MTL (none was loaded)");
            free(map);
            return RAD_ERROR_FORMAT;
        }
        map[k] = (uint32_t)m;
    }
    if (L->nt == 0) {
        free(map);
        set_err(L->err, L->err_size, "%s: no faces (empty scene)", src);
        return RAD_ERROR_EMPTY_SCENE;
    }
    if (L->any_default) {
        /* One name, one material: an MTL material called "(default)" IS the default (so its
         * Kd/Ke apply to the faces before any usemtl, and whoever addresses "(default)" by
         * name gets every face the listing attributes to it). Otherwise append the built-in
         * grey under that name. Appended without the hash: no lookups follow. */
        int m = strtab_find(&L->mats, RAD__OBJ_DEFAULT_MATERIAL);
        if (m >= 0) {
            def = (uint32_t)m;
        } else {
            char *name = (char *)malloc(sizeof RAD__OBJ_DEFAULT_MATERIAL);
            if (!name || grow((void **)&L->mats.names, &L->mats.cap, L->mats.count + 1,
                              sizeof *L->mats.names) != 0 ||
                grow((void **)&L->mat, &L->cap_mat, L->mats.count + 1, sizeof *L->mat) != 0) {
                free(name);
                free(map);
                return oom(L, src, 0);
            }
            memcpy(name, RAD__OBJ_DEFAULT_MATERIAL, sizeof RAD__OBJ_DEFAULT_MATERIAL);
            def = (uint32_t)L->mats.count;
            L->mats.names[L->mats.count++] = name;
            L->mat[def].albedo[0] = L->mat[def].albedo[1] = L->mat[def].albedo[2] = 0.8f;
            L->mat[def].emission[0] = L->mat[def].emission[1] = L->mat[def].emission[2] = 0.0f;
        }
    }
    for (k = 0; k < L->nt; k++)
        L->tmat[k] = L->tmat[k] == NO_INDEX ? def : map[L->tmat[k]];
    free(map);

    out->positions = L->pos;
    out->vertex_count = L->nv;
    out->indices = L->idx;
    out->triangle_count = L->nt;
    out->tri_material = L->tmat;
    out->materials = L->mat;
    out->material_names = L->mats.names;
    out->material_count = L->mats.count;
    out->tri_group = L->tgrp;
    out->group_names = L->groups.names;
    out->group_count = L->groups.count;
    out->uvs = L->uv;
    out->uv_count = L->nvt;
    out->uv_indices = L->tuv;
    L->uv = NULL;
    L->tuv = NULL;
    L->pos = NULL;
    L->idx = L->tmat = L->tgrp = NULL;
    L->mat = NULL;
    L->mats.names = NULL;
    L->mats.count = 0;
    L->groups.names = NULL;
    L->groups.count = 0;
    return RAD_OK;
}

static void loader_init(loader *L, char *err, size_t err_size)
{
    memset(L, 0, sizeof *L);
    L->cur_group = NO_INDEX;
    L->cur_used = NO_INDEX;
    L->err = err;
    L->err_size = err_size;
}

/* ---------------------------------------------------------------- public */
rad_result rad_obj_load_file(const char *path, rad_obj *out, char *err, size_t err_size)
{
    loader L;
    char *buf = NULL;
    size_t len = 0;
    const char *slash;
    rad_result r;
    if (err && err_size)
        err[0] = '\0';
    if (out)
        memset(out, 0, sizeof *out);
    if (!path || !out) {
        set_err(err, err_size, "rad_obj_load_file: NULL argument");
        return RAD_ERROR_INVALID_ARGUMENT;
    }
    loader_init(&L, err, err_size);
    slash = strrchr(path, '/');
    {
        size_t dl = slash ? (size_t)(slash - path) + 1 : 0;
        L.obj_dir = (char *)malloc(dl + 1);
        if (!L.obj_dir) {
            set_err(err, err_size, "%s: out of memory", path);
            return RAD_ERROR_OUT_OF_MEMORY;
        }
        memcpy(L.obj_dir, path, dl);
        L.obj_dir[dl] = '\0';
    }
    r = read_file(path, &buf, &len, err, err_size, NULL, 0);
    if (r == RAD_OK)
        r = parse_obj(&L, buf, len, path);
    free(buf);
    if (r == RAD_OK)
        r = finish(&L, path, out);
    loader_free(&L);
    return r;
}

rad_result rad_obj_load_memory(const char *obj_text, size_t obj_len, const char *mtl_text,
                               size_t mtl_len, rad_obj *out, char *err, size_t err_size)
{
    loader L;
    char *buf;
    rad_result r = RAD_OK;
    if (err && err_size)
        err[0] = '\0';
    if (out)
        memset(out, 0, sizeof *out);
    if (!out || (!obj_text && obj_len)) {
        set_err(err, err_size, "rad_obj_load_memory: NULL argument");
        return RAD_ERROR_INVALID_ARGUMENT;
    }
    loader_init(&L, err, err_size);
    L.memory_mode = 1;
    /* Parsing is in place (line continuations are blanked), so work on private copies. */
    if (mtl_text) {
        buf = (char *)malloc(mtl_len + 1);
        if (!buf) {
            set_err(err, err_size, "<mtl>: out of memory");
            return RAD_ERROR_OUT_OF_MEMORY;
        }
        memcpy(buf, mtl_text, mtl_len);
        r = parse_mtl(&L, buf, mtl_len, "<mtl>");
        free(buf);
    }
    if (r == RAD_OK) {
        buf = (char *)malloc(obj_len + 1);
        if (!buf) {
            loader_free(&L);
            set_err(err, err_size, "<obj>: out of memory");
            return RAD_ERROR_OUT_OF_MEMORY;
        }
        if (obj_len)
            memcpy(buf, obj_text, obj_len);
        r = parse_obj(&L, buf, obj_len, "<obj>");
        free(buf);
    }
    if (r == RAD_OK)
        r = finish(&L, "<obj>", out);
    loader_free(&L);
    return r;
}

void rad_obj_free(rad_obj *o)
{
    size_t k;
    if (!o)
        return;
    free(o->positions);
    free(o->indices);
    free(o->tri_material);
    free(o->materials);
    if (o->material_names)
        for (k = 0; k < o->material_count; k++)
            free(o->material_names[k]);
    free(o->material_names);
    free(o->tri_group);
    free(o->uvs);
    free(o->uv_indices);
    if (o->group_names)
        for (k = 0; k < o->group_count; k++)
            free(o->group_names[k]);
    free(o->group_names);
    memset(o, 0, sizeof *o);
}

int rad_obj_find_group(const rad_obj *o, const char *name)
{
    size_t k;
    if (!o || !name || !o->group_names)
        return -1;
    for (k = 0; k < o->group_count && k < (size_t)INT32_MAX; k++)
        if (strcmp(o->group_names[k], name) == 0)
            return (int)k;
    return -1;
}
