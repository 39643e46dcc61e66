/* cliargs.h - number parsing shared by the CLI's commands (tools/main.c, bench.c, scenegen.c):
 * the whole string must be the number, nothing may overflow, no sign for unsigned values. */
#ifndef RAD_CLIARGS_H
#define RAD_CLIARGS_H

#include <stdint.h>

/* 1 and *out set when s is a decimal integer in [lo, hi]; 0 otherwise (*out untouched). */
int rad_cli_parse_u32(const char *s, uint32_t lo, uint32_t hi, uint32_t *out);
/* 1 and *out set when s is a finite number; 0 otherwise (*out untouched). */
int rad_cli_parse_double(const char *s, double *out);

#endif
