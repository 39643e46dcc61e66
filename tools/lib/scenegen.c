/* scenegen.c - rooms joined by doors, as OBJ + MTL (see scenegen.h; `rad scene rooms`).
 * A scene whose light transport has structure: most room pairs exchange light only through a
 * few doors, so after reordering the transfer matrix is nearly block diagonal (docs/sparse.md). */
#include "scenegen.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Dimensions in millimetres. */
#define ROOM_W 4000L   /* x */
#define ROOM_D 4000L   /* z */
#define ROOM_H 2600L   /* y */
#define WALL_T 200L
#define DOOR_W 900L
#define DOOR_H 2100L
#define LIGHT_HALF 500L
#define MAX_ROOMS RAD_ROOMS_MAX

typedef struct text {
    char *p;
    size_t len, cap;
    int failed;
} text;

static void put(text *t, const char *fmt, ...)
{
    va_list ap;
    int need;
    if (t->failed) return;
    for (;;) {
        size_t room = t->cap - t->len;
        va_start(ap, fmt);
        need = vsnprintf(t->p ? t->p + t->len : NULL, t->p ? room : 0, fmt, ap);
        va_end(ap);
        if (need < 0) {
            t->failed = 1;
            return;
        }
        if (t->p && (size_t)need < room) {
            t->len += (size_t)need;
            return;
        }
        {
            size_t cap = t->cap ? t->cap * 2 : 65536;
            char *q;
            while (cap < t->len + (size_t)need + 1) cap *= 2;
            q = (char *)realloc(t->p, cap);
            if (!q) {
                t->failed = 1;
                return;
            }
            t->p = q;
            t->cap = cap;
        }
    }
}

/* millimetres as metres, exactly ("-1.250"), independent of the locale */
static void put_mm(text *t, long mm)
{
    long a = mm < 0 ? -mm : mm;
    put(t, " %s%ld.%03ld", mm < 0 ? "-" : "", a / 1000, a % 1000);
}

typedef struct gen {
    text obj;
    size_t vertices, triangles;
    const char *current; /* material of the last usemtl */
} gen;

/* An axis-aligned rectangle in the plane p[a] = lo[a] = hi[a], spanning [lo, hi] in the other two
 * axes, with normal sign * e_a: one quad, wound so the right-hand rule gives that normal. */
static void rect(gen *g, const char *material, int a, int sign, const long lo[3], const long hi[3])
{
    int b = (a + 1) % 3, d = (a + 2) % 3, i, k;
    long v[4][3];
    if (lo[b] >= hi[b] || lo[d] >= hi[d]) return; /* empty piece of a wall around a hole */
    for (i = 0; i < 4; ++i) {
        v[i][a] = lo[a];
        v[i][b] = (i == 1 || i == 2) ? hi[b] : lo[b];
        v[i][d] = (i >= 2) ? hi[d] : lo[d];
    }
    /* (v1 - v0) x (v3 - v0) = e_b x e_d (scaled) = +e_a: swap the winding for sign < 0 */
    if (!g->current || strcmp(g->current, material) != 0) {
        put(&g->obj, "usemtl %s\n", material);
        g->current = material;
    }
    for (i = 0; i < 4; ++i) {
        put(&g->obj, "v");
        for (k = 0; k < 3; ++k) put_mm(&g->obj, v[i][k]);
        put(&g->obj, "\n");
    }
    if (sign > 0)
        put(&g->obj, "f %lu %lu %lu %lu\n", (unsigned long)g->vertices + 1, (unsigned long)g->vertices + 2,
            (unsigned long)g->vertices + 3, (unsigned long)g->vertices + 4);
    else
        put(&g->obj, "f %lu %lu %lu %lu\n", (unsigned long)g->vertices + 1, (unsigned long)g->vertices + 4,
            (unsigned long)g->vertices + 3, (unsigned long)g->vertices + 2);
    g->vertices += 4;
    g->triangles += 2;
}

/* The same rectangle with a rectangular hole (hlo..hhi in the two in-plane axes, inside it):
 * up to four quads around the hole. */
static void rect_hole(gen *g, const char *material, int a, int sign, const long lo[3], const long hi[3],
                      const long hlo[3], const long hhi[3])
{
    int b = (a + 1) % 3, d = (a + 2) % 3;
    long l[3], h[3];
    memcpy(l, lo, sizeof l);
    memcpy(h, hi, sizeof h);
    h[b] = hlo[b]; /* before the hole along b, full extent along d */
    rect(g, material, a, sign, l, h);
    memcpy(l, lo, sizeof l);
    memcpy(h, hi, sizeof h);
    l[b] = hhi[b]; /* after the hole along b */
    rect(g, material, a, sign, l, h);
    memcpy(l, lo, sizeof l);
    memcpy(h, hi, sizeof h);
    l[b] = hlo[b];
    h[b] = hhi[b];
    h[d] = hlo[d]; /* below the hole along d */
    rect(g, material, a, sign, l, h);
    memcpy(l, lo, sizeof l);
    memcpy(h, hi, sizeof h);
    l[b] = hlo[b];
    h[b] = hhi[b];
    l[d] = hhi[d]; /* above */
    rect(g, material, a, sign, l, h);
}

/* Door position along its wall: alternating 1/4 and 3/4 so consecutive doors do not line up. */
static long door_centre(long wall_lo, long wall_len, uint32_t index)
{
    return wall_lo + (index % 2 ? 3 * wall_len / 4 : wall_len / 4);
}

/* The lining of a door through a wall of thickness WALL_T: the wall spans [w0, w0 + WALL_T] along
 * axis a (0 = x or 2 = z), the opening [c - DOOR_W/2, c + DOOR_W/2] along the other horizontal
 * axis o and [0, DOOR_H] in y. Jambs face into the opening, the lintel down, the threshold up. */
static void door_lining(gen *g, int a, long w0, long c)
{
    int o = a == 0 ? 2 : 0;
    long lo[3], hi[3];
    lo[a] = w0;
    hi[a] = w0 + WALL_T;
    lo[1] = 0;
    hi[1] = DOOR_H;
    lo[o] = hi[o] = c - DOOR_W / 2;
    rect(g, "door_lining", o, +1, lo, hi);
    lo[o] = hi[o] = c + DOOR_W / 2;
    rect(g, "door_lining", o, -1, lo, hi);
    lo[o] = c - DOOR_W / 2;
    hi[o] = c + DOOR_W / 2;
    lo[1] = hi[1] = DOOR_H;
    rect(g, "door_lining", 1, -1, lo, hi);
    lo[1] = hi[1] = 0;
    rect(g, "door_lining", 1, +1, lo, hi);
}

/* Deterministic wall colours: a small LCG from the seed, albedo in [0.35, 0.8). */
static uint32_t lcg(uint32_t *s)
{
    *s = *s * 1664525u + 1013904223u;
    return *s >> 8;
}

int rad_rooms_generate(const rad_rooms_desc *d, char **obj_out, size_t *obj_len, char **mtl_out, size_t *mtl_len,
                       size_t *triangles)
{
    gen g;
    text mtl;
    uint32_t cols, rows, i, seed;
    if (!d || !obj_out || !mtl_out || d->count < 1 || d->count > MAX_ROOMS) return -1;
    *obj_out = *mtl_out = NULL;
    memset(&g, 0, sizeof g);
    memset(&mtl, 0, sizeof mtl);
    if (d->grid) {
        for (cols = 1; cols * cols < d->count; ++cols) {
        }
    } else {
        cols = d->count;
    }
    rows = (d->count + cols - 1) / cols;
    put(&g.obj, "# rad scene rooms --count %u --seed %u%s%s\n", d->count, d->seed, d->grid ? " --grid" : "",
        d->light_first_only ? " --light first" : "");
    put(&g.obj, "# %u rooms (%u x %u), 4 x 4 x 2.6 m, walls 0.2 m, doors 0.9 x 2.1 m; metres\n", d->count, cols, rows);
    if (d->mtllib) put(&g.obj, "mtllib %s\n", d->mtllib);
    put(&mtl, "# rad scene rooms: materials (Kd = albedo, Ke = emitted radiance)\n");
    put(&mtl, "newmtl floor\nKd 0.55 0.45 0.35\n\nnewmtl ceiling\nKd 0.8 0.8 0.8\n\n");
    put(&mtl, "newmtl door_lining\nKd 0.7 0.7 0.7\n\nnewmtl light\nKd 0.8 0.8 0.8\nKe 10 10 10\n\n");
    seed = d->seed * 2654435761u + 12345u;
    for (i = 0; i < d->count; ++i) {
        uint32_t k, c[3];
        for (k = 0; k < 3; ++k) c[k] = 350 + lcg(&seed) % 450; /* thousandths */
        put(&mtl, "newmtl wall_%u\nKd 0.%03u 0.%03u 0.%03u\n\n", i, c[0], c[1], c[2]);
    }
    for (i = 0; i < d->count; ++i) {
        uint32_t cx = i % cols, cz = i / cols;
        long x0 = (long)cx * (ROOM_W + WALL_T), z0 = (long)cz * (ROOM_D + WALL_T);
        long xc = x0 + ROOM_W / 2, zc = z0 + ROOM_D / 2;
        long lo[3], hi[3], hlo[3], hhi[3];
        char wall[32];
        int lit = !d->light_first_only || i == 0;
        /* neighbours that exist: -x, +x in the same grid row, -z, +z in the same column */
        int nx0 = cx > 0, nx1 = cx + 1 < cols && i + 1 < d->count, nz0 = cz > 0, nz1 = i + cols < d->count;
        snprintf(wall, sizeof wall, "wall_%u", i);
        put(&g.obj, "o room%u\n", i);
        g.current = NULL;
        /* floor, facing up */
        lo[0] = x0; hi[0] = x0 + ROOM_W;
        lo[1] = hi[1] = 0;
        lo[2] = z0; hi[2] = z0 + ROOM_D;
        rect(&g, "floor", 1, +1, lo, hi);
        /* ceiling, facing down, with the light panel in its centre */
        lo[1] = hi[1] = ROOM_H;
        hlo[0] = xc - LIGHT_HALF; hhi[0] = xc + LIGHT_HALF;
        hlo[2] = zc - LIGHT_HALF; hhi[2] = zc + LIGHT_HALF;
        hlo[1] = hhi[1] = ROOM_H;
        if (lit) {
            rect_hole(&g, "ceiling", 1, -1, lo, hi, hlo, hhi);
            rect(&g, "light", 1, -1, hlo, hhi);
        } else {
            rect(&g, "ceiling", 1, -1, lo, hi);
        }
        /* walls at x = x0 (facing +x) and x = x0 + W (facing -x), spanning y and z */
        lo[1] = 0; hi[1] = ROOM_H;
        lo[2] = z0; hi[2] = z0 + ROOM_D;
        hlo[1] = 0; hhi[1] = DOOR_H;
        lo[0] = hi[0] = hlo[0] = hhi[0] = x0;
        hlo[2] = door_centre(z0, ROOM_D, cx - 1) - DOOR_W / 2;
        hhi[2] = hlo[2] + DOOR_W;
        if (nx0) rect_hole(&g, wall, 0, +1, lo, hi, hlo, hhi);
        else rect(&g, wall, 0, +1, lo, hi);
        lo[0] = hi[0] = hlo[0] = hhi[0] = x0 + ROOM_W;
        hlo[2] = door_centre(z0, ROOM_D, cx) - DOOR_W / 2;
        hhi[2] = hlo[2] + DOOR_W;
        if (nx1) {
            rect_hole(&g, wall, 0, -1, lo, hi, hlo, hhi);
            door_lining(&g, 0, x0 + ROOM_W, door_centre(z0, ROOM_D, cx));
            g.current = NULL;
        } else {
            rect(&g, wall, 0, -1, lo, hi);
        }
        /* walls at z = z0 (facing +z) and z = z0 + D (facing -z), spanning x and y */
        lo[0] = x0; hi[0] = x0 + ROOM_W;
        hlo[1] = 0; hhi[1] = DOOR_H;
        lo[2] = hi[2] = hlo[2] = hhi[2] = z0;
        hlo[0] = door_centre(x0, ROOM_W, cz - 1) - DOOR_W / 2;
        hhi[0] = hlo[0] + DOOR_W;
        if (nz0) rect_hole(&g, wall, 2, +1, lo, hi, hlo, hhi);
        else rect(&g, wall, 2, +1, lo, hi);
        lo[2] = hi[2] = hlo[2] = hhi[2] = z0 + ROOM_D;
        hlo[0] = door_centre(x0, ROOM_W, cz) - DOOR_W / 2;
        hhi[0] = hlo[0] + DOOR_W;
        if (nz1) {
            rect_hole(&g, wall, 2, -1, lo, hi, hlo, hhi);
            door_lining(&g, 2, z0 + ROOM_D, door_centre(x0, ROOM_W, cz));
            g.current = NULL;
        } else {
            rect(&g, wall, 2, -1, lo, hi);
        }
    }
    if (g.obj.failed || mtl.failed || !g.obj.p || !mtl.p) {
        free(g.obj.p);
        free(mtl.p);
        return -1;
    }
    *obj_out = g.obj.p;
    *mtl_out = mtl.p;
    if (obj_len) *obj_len = g.obj.len;
    if (mtl_len) *mtl_len = mtl.len;
    if (triangles) *triangles = g.triangles;
    return 0;
}
