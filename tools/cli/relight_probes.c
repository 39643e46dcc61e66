/* relight_probes.c - `rad relight`'s probe-set options (rad_probes in rad.h): --probes OUT.csv
 * writes the automatic probe set's SH, --probe-spheres R draws probes as spheres shaded by
 * them in --image renders. cmd_relight.c calls the hooks below. */
#include "cli.h"
#include "cliargs.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int rad_cli_probes_option(rad_cli_probes *st, const char *a, const char *v)
{
    if (strcmp(a, "--probes") == 0) {
        if (!v || !rad_cli_ends_with(v, ".csv")) {
            st->usage_rc = rad_cli_usage("relight", "--probes needs an OUT.csv path");
            return -1;
        }
        st->csv = v;
        return 1;
    }
    if (strcmp(a, "--probe-spacing") == 0) {
        if (!rad_cli_parse_float(v, &st->spacing) || !(st->spacing > 0.0f) || !(st->spacing < 3e38f)) {
            st->usage_rc = rad_cli_usage("relight", "--probe-spacing needs a positive number");
            return -1;
        }
        return 1;
    }
    if (strcmp(a, "--probe-spheres") == 0) {
        if (!rad_cli_parse_float(v, &st->radius) || !(st->radius > 0.0f) || !(st->radius < 3e38f)) {
            st->usage_rc = rad_cli_usage("relight", "--probe-spheres needs a positive radius");
            return -1;
        }
        return 1;
    }
    if (strcmp(a, "--probe-rays") == 0) {
        if (!rad_cli_parse_u32(v, 1, 1048576, &st->rays)) {
            st->usage_rc = rad_cli_usage("relight", "--probe-rays needs 1..1048576");
            return -1;
        }
        return 1;
    }
    if (strcmp(a, "--probe-basis") == 0) {
        if (v && strcmp(v, "sh2") == 0) st->basis = RAD_PROBE_SH2;
        else if (v && strcmp(v, "sh1") == 0) st->basis = RAD_PROBE_SH1;
        else if (v && strcmp(v, "cube") == 0) st->basis = RAD_PROBE_CUBE;
        else {
            st->usage_rc = rad_cli_usage("relight", "--probe-basis must be sh2, sh1 or cube");
            return -1;
        }
        st->basis_given = 1;
        return 1;
    }
    return 0;
}

static int probes_write_csv(const rad_cli_probes *st, const float *pos)
{
    static const char ch[3] = {'r', 'g', 'b'};
    char tmp[4096];
    FILE *f;
    size_t i, K = rad_probe_basis_size(st->basis), k;
    int c, ok;
    if (strlen(st->csv) + 5 > sizeof tmp) return rad_cli_fail("--probes: path too long");
    snprintf(tmp, sizeof tmp, "%s.tmp", st->csv);
    f = fopen(tmp, "w");
    if (!f) return rad_cli_fail("--probes: cannot write %s", tmp);
    fputs("x,y,z", f);
    for (k = 0; k < K; ++k)
        for (c = 0; c < 3; ++c) fprintf(f, ",%s%zu_%c", st->basis == RAD_PROBE_CUBE ? "cube" : "sh", k, ch[c]);
    fputc('\n', f);
    for (i = 0; i < st->count; ++i) {
        fprintf(f, "%.9g,%.9g,%.9g", pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]);
        for (k = 0; k < 3 * K; ++k) fprintf(f, ",%.9g", st->coeffs[i * 3 * K + k]);
        fputc('\n', f);
    }
    ok = !ferror(f);
    if (fclose(f) != 0) ok = 0;
    if (!ok || rename(tmp, st->csv) != 0) {
        remove(tmp);
        return rad_cli_fail("--probes: cannot write %s", st->csv);
    }
    return 0;
}

/* rad_probes_create with a message naming the first refused --probe point and why. */
static int probes_create(const rad_probes_desc *pd, rad_probes **out, double *secs)
{
    static const char *why[6] = {"free", "outside the scene's bounds", "inside a wall or solid (most of its rays hit back faces)",
                                 "outside the scene (most of its rays leave it)", "on a surface", "far from every surface"};
    rad_result r;
    double t;
    size_t i;
    if (pd->positions) {
        uint8_t *st = malloc(pd->count);
        if (!st) return rad_cli_fail("out of memory");
        r = rad_bake_probe_test(pd->bake, pd->count, pd->positions, pd->spacing, 0, st);
        for (i = 0; r == RAD_OK && i < pd->count; ++i)
            if (st[i] != RAD_PROBE_FREE) {
                const float *x = pd->positions + 3 * i;
                int rc = rad_cli_fail("--probe %g,%g,%g: %s; a probe must be in free space inside the scene", x[0], x[1], x[2],
                                      why[st[i] < 6 ? st[i] : 0]);
                free(st);
                return rc;
            }
        free(st);
        if (r) return rad_cli_fail("--probe: %s", rad_result_string(r));
    }
    t = rad_cli_now();
    r = rad_probes_create(pd, out);
    *secs = rad_cli_now() - t;
    if (r) return rad_cli_fail("probe set: %s", rad_result_string(r));
    return 0;
}

int rad_cli_probes_run(rad_cli_probes *st, const rad_bake *bake, const float *direct, const float *indirect, uint32_t n,
                       const float *albedo, const float (*given)[3], int ngiven, float (*axes_out)[2][6][3])
{
    static const float axes[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    rad_probes_desc pd;
    rad_result r = RAD_OK;
    float *sum, *pos = NULL, *pc = NULL;
    size_t k, K;
    double t;
    int rc = 0, a, p;
    int want_auto = st->csv || (st->radius && !ngiven);
    if (!want_auto && !ngiven) return 0;
    sum = malloc((size_t)n * 3 * sizeof *sum);
    if (!sum) return rad_cli_fail("out of memory");
    for (k = 0; k < (size_t)n * 3; ++k) sum[k] = direct[k] + indirect[k];
    memset(&pd, 0, sizeof pd);
    pd.bake = bake;
    pd.albedo = albedo;
    pd.reference = sum; /* the gather's edge clamp as for this frame's light */
    pd.rays = st->rays;
    if (ngiven) {
        /* the --probe points: their own set, an ambient cube unless --probe-basis says otherwise
         * (facing an axis it is the final gather of those rays: docs/probes.md) */
        pd.positions = given[0];
        pd.count = (size_t)ngiven;
        pd.basis = (uint32_t)(st->basis_given ? st->basis : RAD_PROBE_CUBE);
        /* the gather's ray noise is the probes' largest error at the library's 4096 rays (up to
         * 5 % on the Cornell box); 65536 per direction take 0.2 s per probe: docs/probes.md */
        pd.rays = st->rays ? st->rays : 65536u;
        K = rad_probe_basis_size(pd.basis);
        rc = probes_create(&pd, &st->points, &t);
        if (!rc && !(pc = malloc((size_t)ngiven * 3 * K * sizeof *pc))) rc = rad_cli_fail("out of memory");
        if (!rc) r = rad_probes_update(st->points, sum, (size_t)n * 3, pc, (size_t)ngiven * 3 * K);
        if (!rc && r) rc = rad_cli_fail("probe update: %s", rad_result_string(r));
        for (p = 0; !rc && p < ngiven; ++p)
            for (a = 0; a < 6; ++a) rad_probe_irradiance(pd.basis, pc + (size_t)p * 3 * K, axes[a], axes_out[p][1][a]);
        st->points_basis = (int)pd.basis;
        st->points_coeffs = pc;
        pd.positions = NULL;
        pd.count = 0;
        pd.rays = st->rays;
    }
    if (!rc && want_auto) {
        pd.basis = (uint32_t)(st->basis_given ? st->basis : RAD_PROBE_SH2);
        pd.spacing = st->spacing;
        rc = probes_create(&pd, &st->set, &st->t_create);
        st->basis = (int)pd.basis;
        if (!rc) {
            K = rad_probe_basis_size(pd.basis);
            st->count = rad_probes_count(st->set);
            st->coeffs = malloc(st->count * 3 * K * sizeof *st->coeffs);
            pos = malloc(st->count * 3 * sizeof *pos);
            if (!st->coeffs || !pos) rc = rad_cli_fail("out of memory");
        }
        if (!rc) {
            t = rad_cli_now();
            r = rad_probes_update(st->set, sum, (size_t)n * 3, st->coeffs, st->count * 3 * K);
            st->t_update = rad_cli_now() - t;
            if (r) rc = rad_cli_fail("probe update: %s", rad_result_string(r));
        }
        if (!rc) rad_probes_get_positions(st->set, pos, st->count * 3);
        if (!rc && st->csv) rc = probes_write_csv(st, pos);
        st->written = !rc && st->csv;
    }
        free(pos);
    free(sum);
    return rc;
}

int rad_cli_probes_draw(const rad_cli_probes *st, const rad_bake *bake, const rad_direct_desc *dd, const rad_camera *cam,
                        int w, int h, int include_direct, float *rgb)
{
    const rad_scene *sc = rad_bake_scene(bake);
    /* the automatic set when there is one, else the --probe points */
    const rad_probes *set = st->set ? st->set : st->points;
    const float *coeffs = st->set ? st->coeffs : st->points_coeffs;
    uint32_t basis = (uint32_t)(st->set ? st->basis : st->points_basis);
    size_t K = rad_probe_basis_size(basis), npix = (size_t)w * h, i, m = 0, count = rad_probes_count(set);
    float fwd[3], right[3], up[3], tanh_, len, *pos = NULL, *pos_p = NULL, *nrm = NULL, *ed = NULL;
    size_t *pix = NULL, *which = NULL;
    rad_hit *hits = NULL;
    float *o = NULL, *dir = NULL;
    int k, x, y, rc = 0;
    const float albedo = 0.8f; /* a light grey diffuse ball */
    if (!st->radius || !set || !rgb) return 0;
    pos_p = malloc(count * 3 * sizeof *pos_p);
    o = malloc(npix * 3 * sizeof *o);
    dir = malloc(npix * 3 * sizeof *dir);
    hits = malloc(npix * sizeof *hits);
    pos = malloc(npix * 3 * sizeof *pos);
    nrm = malloc(npix * 3 * sizeof *nrm);
    ed = calloc(npix * 3, sizeof *ed);
    pix = malloc(npix * sizeof *pix);
    which = malloc(npix * sizeof *which);
    if (!pos_p || !o || !dir || !hits || !pos || !nrm || !ed || !pix || !which) {
        rc = rad_cli_fail("out of memory");
        goto done;
    }
    rad_probes_get_positions(set, pos_p, count * 3);
    /* the camera basis of rad_render (tools/lib/render.c), pixel centres */
    for (k = 0; k < 3; ++k) fwd[k] = cam->target[k] - cam->eye[k];
    len = sqrtf(fwd[0] * fwd[0] + fwd[1] * fwd[1] + fwd[2] * fwd[2]);
    for (k = 0; k < 3; ++k) fwd[k] /= len;
    right[0] = fwd[1] * cam->up[2] - fwd[2] * cam->up[1];
    right[1] = fwd[2] * cam->up[0] - fwd[0] * cam->up[2];
    right[2] = fwd[0] * cam->up[1] - fwd[1] * cam->up[0];
    len = sqrtf(right[0] * right[0] + right[1] * right[1] + right[2] * right[2]);
    for (k = 0; k < 3; ++k) right[k] /= len;
    up[0] = right[1] * fwd[2] - right[2] * fwd[1];
    up[1] = right[2] * fwd[0] - right[0] * fwd[2];
    up[2] = right[0] * fwd[1] - right[1] * fwd[0];
    tanh_ = tanf(0.5f * cam->fov_deg * 3.14159265f / 180.0f);
    for (y = 0; y < h; ++y)
        for (x = 0; x < w; ++x) {
            float px = (2.0f * (x + 0.5f) / w - 1.0f) * tanh_ * ((float)w / h), py = (1.0f - 2.0f * (y + 0.5f) / h) * tanh_;
            i = (size_t)y * w + (size_t)x;
            for (k = 0; k < 3; ++k) {
                o[3 * i + k] = cam->eye[k];
                dir[3 * i + k] = fwd[k] + px * right[k] + py * up[k];
            }
        }
    if (rad_scene_intersect(sc, npix, o, dir, NULL, hits) != RAD_OK) {
        rc = rad_cli_fail("probe spheres: ray query failed");
        goto done;
    }
    for (i = 0; i < npix; ++i) {
        const float *d = dir + 3 * i;
        double best = hits[i].triangle == UINT32_MAX ? HUGE_VAL : hits[i].t, dd = (double)d[0] * d[0] + (double)d[1] * d[1] + (double)d[2] * d[2];
        size_t p, bp = (size_t)-1;
        for (p = 0; p < count; ++p) {
            double oc[3], b, c, disc, t;
            for (k = 0; k < 3; ++k) oc[k] = (double)o[3 * i + k] - pos_p[3 * p + k];
            b = oc[0] * d[0] + oc[1] * d[1] + oc[2] * d[2];
            c = oc[0] * oc[0] + oc[1] * oc[1] + oc[2] * oc[2] - (double)st->radius * st->radius;
            disc = b * b - dd * c;
            if (disc < 0.0) continue;
            t = (-b - sqrt(disc)) / dd;
            if (t > 0.0 && t < best) {
                best = t;
                bp = p;
            }
        }
        if (bp == (size_t)-1) continue;
        for (k = 0; k < 3; ++k) {
            pos[3 * m + k] = (float)(o[3 * i + k] + best * d[k]);
            nrm[3 * m + k] = (pos[3 * m + k] - pos_p[3 * bp + k]) / st->radius;
        }
        pix[m] = i;
        which[m] = bp;
        m++;
    }
    /* the engine's part: direct light on the ball (shadowed by the scene, not by the balls) */
    if (m && include_direct && rad_scene_direct_at(sc, dd, m, pos, nrm, 3u, ed) != RAD_OK) {
        rc = rad_cli_fail("probe spheres: direct light failed");
        goto done;
    }
    for (i = 0; i < m; ++i) {
        float e[3];
        rad_probe_irradiance(basis, coeffs + which[i] * 3 * K, nrm + 3 * i, e);
        for (k = 0; k < 3; ++k) rgb[3 * pix[i] + k] = albedo / 3.14159265f * (e[k] + ed[3 * i + k]);
    }
done:
    free(pos_p);
    free(o);
    free(dir);
    free(hits);
    free(pos);
    free(nrm);
    free(ed);
    free(pix);
    free(which);
    return rc;
}

void rad_cli_probe_values_json(int count, const float (*pos)[3], const float (*out)[2][6][3])
{
    static const char *keys[6] = {"+x", "-x", "+y", "-y", "+z", "-z"};
    int i, k, part;
    printf(",\"probes\":[");
    for (i = 0; i < count; ++i) {
        printf("%s{\"position\":[%.9g,%.9g,%.9g]", i ? "," : "", pos[i][0], pos[i][1], pos[i][2]);
        for (part = 1; part >= 0; --part) {
            printf(",\"%s\":{", part ? "indirect" : "direct");
            for (k = 0; k < 6; ++k)
                printf("%s\"%s\":[%.9g,%.9g,%.9g]", k ? "," : "", keys[k], out[i][part][k][0], out[i][part][k][1],
                       out[i][part][k][2]);
            printf("}");
        }
        printf("}");
    }
    printf("]");
}

void rad_cli_probes_json(const rad_cli_probes *st)
{
    if (!st->set) return;
    printf(",\"probe_set\":{\"count\":%zu,\"basis\":\"%s\",\"spacing\":%.9g,\"nonzeros\":%zu,\"bytes\":%zu,"
           "\"create_s\":%.6f,\"update_s\":%.6f,\"csv\":",
           st->count, st->basis == RAD_PROBE_SH2 ? "sh2" : st->basis == RAD_PROBE_SH1 ? "sh1" : "cube",
           rad_probes_spacing(st->set), rad_probes_nonzeros(st->set), rad_probes_bytes(st->set), st->t_create, st->t_update);
    if (st->csv) rad_cli_json_string(st->csv);
    else printf("null");
    printf("}");
}

void rad_cli_probes_fail(rad_cli_probes *st)
{
    if (st->written) remove(st->csv);
    st->written = 0;
}

void rad_cli_probes_free(rad_cli_probes *st)
{
    rad_probes_destroy(st->set);
    rad_probes_destroy(st->points);
    free(st->coeffs);
    free(st->points_coeffs);
    st->set = st->points = NULL;
    st->coeffs = st->points_coeffs = NULL;
}
