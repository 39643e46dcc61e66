/* emitters.c - `rad relight --emitter NAME:R,G,B`: emitters whose radiance is set at relight time
 * through the library's per-material bases (rad_emitters), not by tracing them again. */
#include "cli.h"
#include "cliargs.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int rad_cli_parse_emitter(const char *arg, rad_cli_emitters *set)
{
    const char *colon = strrchr(arg, ':');
    size_t len;
    if (set->count >= RAD_CLI_MAX_EMITTERS || !colon) return 0;
    len = (size_t)(colon - arg);
    if (len == 0 || len > RAD_NAME_MAX) return 0;
    if (!rad_cli_parse_vec(colon + 1, 3, set->rgb[set->count])) return 0;
    memcpy(set->name[set->count], arg, len);
    set->name[set->count][len] = 0;
    set->count++;
    return 1;
}

/* Lists the scene's material names into buf (for an error message). */
static void material_list(const rad_scene *s, char *buf, size_t cap)
{
    rad_scene_info si;
    uint32_t m;
    size_t used = 0;
    buf[0] = 0;
    if (rad_scene_get_info(s, &si)) return;
    for (m = 0; m < si.material_count && used + 2 < cap; ++m) {
        const char *nm = "";
        int w;
        rad_scene_get_material(s, m, NULL, &nm);
        w = snprintf(buf + used, cap - used, "%s'%s'", m ? ", " : "", nm);
        if (w < 0 || (size_t)w >= cap - used) break;
        used += (size_t)w;
    }
}

int rad_cli_emitters_direct(const rad_bake *bake, const rad_cli_emitters *set, const rad_direct_desc *dd,
                            float **direct, float **emission, rad_cli_emitters_stats *st)
{
    const rad_scene *s = rad_bake_scene(bake);
    rad_scene_info si;
    rad_bake_info bi;
    rad_emitters_desc ed;
    rad_emitters *em = NULL;
    uint32_t mats[RAD_CLI_MAX_EMITTERS + 64], m, nm = 0;
    float *radiance = NULL;
    size_t g;
    rad_result r;
    double t = rad_cli_now();
    int i;
    *direct = *emission = NULL;
    memset(st, 0, sizeof *st);
    rad_scene_get_info(s, &si);
    rad_bake_get_info(bake, &bi);
    *emission = (float *)calloc(si.material_count * 3, sizeof(float));
    *direct = (float *)calloc((size_t)bi.patch_count * 3, sizeof(float));
    if (!*emission || !*direct) goto oom;
    /* every emitting material keeps its radiance unless named; the named ones get theirs */
    for (m = 0; m < si.material_count; ++m) {
        rad_material mv;
        rad_scene_get_material(s, m, &mv, NULL);
        memcpy(*emission + 3 * (size_t)m, mv.emission, sizeof mv.emission);
    }
    for (i = 0; i < set->count; ++i) {
        if (rad_scene_find_material(s, set->name[i], &m) != RAD_OK) {
            char list[1024];
            material_list(s, list, sizeof list);
            free(*emission);
            free(*direct);
            *direct = *emission = NULL;
            return rad_cli_fail("--emitter: no material '%s' in this bake (materials: %s)", set->name[i],
                                list[0] ? list : "none named");
        }
        memcpy(*emission + 3 * (size_t)m, set->rgb[i], 3 * sizeof(float));
    }
    for (m = 0; m < si.material_count && nm < sizeof mats / sizeof mats[0]; ++m) {
        const float *e = *emission + 3 * (size_t)m;
        rad_material mv;
        rad_scene_get_material(s, m, &mv, NULL);
        /* a basis for whatever emits now or did in the bake (switched off: radiance 0) */
        if (e[0] > 0.0f || e[1] > 0.0f || e[2] > 0.0f || mv.emission[0] > 0.0f || mv.emission[1] > 0.0f ||
            mv.emission[2] > 0.0f)
            mats[nm++] = m;
    }
    memset(&ed, 0, sizeof ed);
    ed.bake = bake;
    ed.materials = mats;
    ed.material_count = nm;
    ed.emitter_samples = dd->emitter_samples;
    ed.visibility = dd->visibility;
    ed.custom_visibility = dd->custom_visibility;
    r = rad_emitters_create(&ed, &em);
    if (r) {
        free(*emission);
        free(*direct);
        *direct = *emission = NULL;
        return rad_cli_fail("--emitter: emitter bases: %s", rad_result_string(r));
    }
    st->t_basis = rad_cli_now() - t;
    radiance = (float *)calloc(nm ? 3 * (size_t)nm : 1, sizeof(float));
    if (!radiance) goto oom;
    for (g = 0; g < nm; ++g) memcpy(radiance + 3 * g, *emission + 3 * (size_t)mats[g], 3 * sizeof(float));
    t = rad_cli_now();
    r = rad_emitters_apply(em, radiance, 3 * (size_t)nm, *direct, (size_t)bi.patch_count * 3, 0);
    st->t_apply = rad_cli_now() - t;
    st->count = (int)nm;
    st->bytes = rad_emitters_bytes(em);
    free(radiance);
    rad_emitters_destroy(em);
    if (r) {
        free(*emission);
        free(*direct);
        *direct = *emission = NULL;
        return rad_cli_fail("--emitter: %s", rad_result_string(r));
    }
    return 0;
oom:
    free(*emission);
    free(*direct);
    *direct = *emission = NULL;
    rad_emitters_destroy(em);
    return rad_cli_fail("out of memory");
}
