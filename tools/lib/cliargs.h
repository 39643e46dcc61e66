/* cliargs.h - argument parsing shared by the CLI's commands (tools/cli/) and the bench
 * (tools/bench/): the whole string must be the value, nothing may overflow, no sign for
 * unsigned values. */
#ifndef RAD_CLIARGS_H
#define RAD_CLIARGS_H

#include "rad.h"
#include "render.h"

#include <stdint.h>

/* 1 and *out set when s is a decimal integer in [lo, hi]; 0 otherwise (*out untouched). */
int rad_cli_parse_u32(const char *s, uint32_t lo, uint32_t hi, uint32_t *out);
/* 1 and *out set when s is a finite number; 0 otherwise (*out untouched). */
int rad_cli_parse_double(const char *s, double *out);
/* A finite float (|v| <= 3e38). */
int rad_cli_parse_float(const char *s, float *out);
/* "a,b,c": exactly n floats. */
int rad_cli_parse_vec(const char *s, int n, float *out);
/* --threshold (bake, sweep): VALUE, entries:F, energy:F or none into c->outlier_mode and
 * c->outlier_value (1 ok, 0 malformed). */
int rad_cli_parse_threshold(const char *v, rad_compress_desc *c);
/* The --light syntax for every command's --help (units and meaning: rad_light in rad.h). */
#define RAD_CLI_LIGHT_HELP \
    "  --light point:X,Y,Z:R,G,B                 point light, intensity in W/sr (repeatable)\n" \
    "  --light spot:X,Y,Z:DX,DY,DZ:IN:OUT:R,G,B  spot light along D, cone half-angles in degrees\n" \
    "  --light sun:DX,DY,DZ:R,G,B                sun whose light travels along D, irradiance in\n" \
    "                                            W/m^2 on a surface facing it, with shadows\n" \
    "  --light rect:X,Y,Z:NX,NY,NZ[:TX,TY,TZ]:W,H:R,G,B\n" \
    "                                            one-sided rectangle: centre, normal of the side\n" \
    "                                            that emits, width axis (optional), width and\n" \
    "                                            height, radiance in W/(m^2 sr); soft shadows\n" \
    "  --light disk:X,Y,Z:NX,NY,NZ:RADIUS:R,G,B  one-sided disk, radiance in W/(m^2 sr)\n" \
    "                                            every light but a sun may end in :range=R: no\n" \
    "                                            light at distance >= R, (1-(d/R)^4)^2 fall-off\n"
#define RAD_CLI_LIGHT_ERROR "--light needs point:, spot:, sun:, rect: or disk: (see --help)"
/* --light per RAD_CLI_LIGHT_HELP (1 ok, 0 malformed; values are checked by the library). */
int rad_cli_parse_light(const char *arg, rad_light *light);
/* --shadows rays|map[:SIZE[:FILTER]]: dd's shadows, shadow_map_size (0..RAD_SHADOW_MAP_SIZE_MAX,
 * 0 = the default) and shadow_map_filter (0..3) (1 ok, 0 malformed or out of range). */
#define RAD_CLI_SHADOWS_ERROR "--shadows needs rays or map[:SIZE[:FILTER]] (SIZE 0..4096, 0 = 256; FILTER 0..3)"
int rad_cli_parse_shadows(const char *arg, rad_direct_desc *dd);
/* --camera: EX,EY,EZ:TX,TY,TZ:FOV, up = +y, 0 < FOV < 180 (1 ok, 0 malformed). */
int rad_cli_parse_camera(const char *arg, rad_camera *camera);
/* mkdir -p: creates dir and its parents (0 ok, -1 with errno set). */
int rad_cli_mkdir_p(const char *dir);

#endif
