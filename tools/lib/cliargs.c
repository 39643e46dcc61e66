/* cliargs.c - see cliargs.h. */
#include "cliargs.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

int rad_cli_parse_u32(const char *s, uint32_t lo, uint32_t hi, uint32_t *out)
{
    char *end;
    unsigned long v;
    if (!s || !*s || *s == '-') return 0;
    errno = 0;
    v = strtoul(s, &end, 10);
    if (errno || *end || v < lo || v > hi) return 0;
    *out = (uint32_t)v;
    return 1;
}

int rad_cli_parse_double(const char *s, double *out)
{
    char *end;
    double v;
    if (!s || !*s) return 0;
    errno = 0;
    v = strtod(s, &end);
    if (errno || *end || !isfinite(v)) return 0;
    *out = v;
    return 1;
}

int rad_cli_parse_float(const char *s, float *out)
{
    char *end;
    double v;
    if (!s || !*s) return 0;
    errno = 0;
    v = strtod(s, &end);
    if (errno || *end || !isfinite(v) || fabs(v) > 3.0e38) return 0;
    *out = (float)v;
    return 1;
}

/* Parses "a,b,c" into n floats. */
int rad_cli_parse_vec(const char *s, int n, float *out)
{
    char buf[256];
    char *tok, *save = NULL;
    int i = 0;
    if (!s || strlen(s) >= sizeof buf) return 0;
    strcpy(buf, s);
    for (tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        if (i >= n || !rad_cli_parse_float(tok, &out[i])) return 0;
        i++;
    }
    return i == n;
}

/* Splits s at ':' into at most max fields (in place). */
/* --threshold: an absolute value, entries:F, energy:F or none. */
int rad_cli_parse_threshold(const char *v, rad_compress_desc *c)
{
    float f;
    if (!v) return 0;
    if (strcmp(v, "none") == 0) {
        c->outlier_mode = RAD_OUTLIERS_NONE;
        return 1;
    }
    if (strncmp(v, "entries:", 8) == 0 && rad_cli_parse_float(v + 8, &f) && f >= 0.0f && f <= 1.0f) {
        c->outlier_mode = RAD_OUTLIERS_ENTRIES;
        c->outlier_value = f;
        return 1;
    }
    if (strncmp(v, "energy:", 7) == 0 && rad_cli_parse_float(v + 7, &f) && f >= 0.0f && f <= 1.0f) {
        c->outlier_mode = RAD_OUTLIERS_ENERGY;
        c->outlier_value = f;
        return 1;
    }
    if (rad_cli_parse_float(v, &f) && f >= 0.0f) {
        c->outlier_mode = RAD_OUTLIERS_ABSOLUTE;
        c->outlier_value = f;
        return 1;
    }
    return 0;
}

static int split_colon(char *s, char **fields, int max)
{
    int n = 0;
    char *p = s;
    while (n < max) {
        fields[n++] = p;
        p = strchr(p, ':');
        if (!p) break;
        *p++ = '\0';
    }
    return p ? -1 : n;
}

/* RAD_CLI_LIGHT_SYNTAX (cliargs.h), each optionally followed by :range=R */
int rad_cli_parse_light(const char *arg, rad_light *l)
{
    char buf[512];
    char *f[9];
    int n;
    if (strlen(arg) >= sizeof buf) return 0;
    strcpy(buf, arg);
    n = split_colon(buf, f, 9);
    memset(l, 0, sizeof *l);
    if (n >= 2 && strncmp(f[n - 1], "range=", 6) == 0) {
        if (!rad_cli_parse_float(f[n - 1] + 6, &l->range) || !(l->range > 0.0f)) return 0;
        n--;
    }
    if (n == 3 && strcmp(f[0], "point") == 0) {
        l->type = RAD_LIGHT_POINT;
        return rad_cli_parse_vec(f[1], 3, l->position) && rad_cli_parse_vec(f[2], 3, l->intensity);
    }
    if (n == 6 && strcmp(f[0], "spot") == 0) {
        l->type = RAD_LIGHT_SPOT;
        return rad_cli_parse_vec(f[1], 3, l->position) && rad_cli_parse_vec(f[2], 3, l->direction) &&
               rad_cli_parse_float(f[3], &l->inner_angle_deg) && rad_cli_parse_float(f[4], &l->outer_angle_deg) &&
               rad_cli_parse_vec(f[5], 3, l->intensity);
    }
    if (n == 3 && strcmp(f[0], "sun") == 0) {
        l->type = RAD_LIGHT_SUN;
        return l->range == 0.0f && rad_cli_parse_vec(f[1], 3, l->direction) && rad_cli_parse_vec(f[2], 3, l->intensity);
    }
    if ((n == 5 || n == 6) && strcmp(f[0], "rect") == 0) {
        l->type = RAD_LIGHT_RECT;
        return rad_cli_parse_vec(f[1], 3, l->position) && rad_cli_parse_vec(f[2], 3, l->direction) &&
               (n == 5 || rad_cli_parse_vec(f[3], 3, l->tangent)) && rad_cli_parse_vec(f[n - 2], 2, l->size) &&
               rad_cli_parse_vec(f[n - 1], 3, l->intensity);
    }
    if (n == 5 && strcmp(f[0], "disk") == 0) {
        l->type = RAD_LIGHT_DISK;
        return rad_cli_parse_vec(f[1], 3, l->position) && rad_cli_parse_vec(f[2], 3, l->direction) &&
               rad_cli_parse_float(f[3], &l->size[0]) && rad_cli_parse_vec(f[4], 3, l->intensity);
    }
    return 0;
}

/* EX,EY,EZ:TX,TY,TZ:FOV */
int rad_cli_parse_camera(const char *arg, rad_camera *c)
{
    char buf[512];
    char *f[4];
    if (strlen(arg) >= sizeof buf) return 0;
    strcpy(buf, arg);
    if (split_colon(buf, f, 4) != 3) return 0;
    c->up[0] = 0.0f;
    c->up[1] = 1.0f;
    c->up[2] = 0.0f;
    return rad_cli_parse_vec(f[0], 3, c->eye) && rad_cli_parse_vec(f[1], 3, c->target) && rad_cli_parse_float(f[2], &c->fov_deg) &&
           c->fov_deg > 0.0f && c->fov_deg < 180.0f;
}

int rad_cli_mkdir_p(const char *dir)
{
    char buf[4096];
    size_t i, n = strlen(dir);
    if (n == 0 || n >= sizeof buf) return -1;
    strcpy(buf, dir);
    for (i = 1; i <= n; ++i)
        if (buf[i] == '/' || buf[i] == '\0') {
            char c = buf[i];
            buf[i] = '\0';
            if (mkdir(buf, 0777) != 0 && errno != EEXIST) return -1;
            buf[i] = c;
        }
    return 0;
}

int rad_cli_parse_shadows(const char *arg, rad_direct_desc *dd)
{
    char buf[64], *colon, *colon2;
    uint32_t size = 0, filter = 0;
    if (!arg) return 0;
    if (strcmp(arg, "rays") == 0) {
        dd->shadows = RAD_SHADOWS_RAYS;
        dd->shadow_map_size = dd->shadow_map_filter = 0;
        return 1;
    }
    if (strncmp(arg, "map", 3) != 0 || (arg[3] != 0 && arg[3] != ':') || strlen(arg) >= sizeof buf) return 0;
    strcpy(buf, arg);
    colon = strchr(buf, ':');
    if (colon) {
        colon2 = strchr(colon + 1, ':');
        if (colon2) {
            *colon2 = 0;
            if (!rad_cli_parse_u32(colon2 + 1, 0, 3, &filter)) return 0;
        }
        if (!rad_cli_parse_u32(colon + 1, 0, RAD_SHADOW_MAP_SIZE_MAX, &size)) return 0;
    }
    dd->shadows = RAD_SHADOWS_MAP;
    dd->shadow_map_size = size;
    dd->shadow_map_filter = filter;
    return 1;
}
