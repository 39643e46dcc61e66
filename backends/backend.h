/* backend.h - the interface every backend implements (one table of function pointers).
 * Backends are compiled in by the Makefile (BACKENDS="cpu gl vk cl") and chosen at run time
 * through rad_device_create. The matrix view (rad_matrix) is the only thing that crosses.
 *
 * Contract for every backend (tests/conformance/ checks it against the CPU reference):
 *  - upload_matrix accepts RAD_MATRIX_RGB_F32, RAD_MATRIX_FORM_FACTORS_F32 (naive k-bounce:
 *    y = sum_{i=1..bounces} t_i, t_1 = F (rho o x), t_{i+1} = F (rho o t_i)) and RAD_MATRIX_BC1
 *    (perm, row_scale, outliers, log table as documented in rad.h); it validates the view
 *    (RAD_ERROR_INVALID_ARGUMENT / RAD_ERROR_BAD_INDEX) and copies everything it needs, so
 *    the view may be freed after the call. A second upload replaces the first.
 *  - upload_vector takes 3n floats interleaved RGB in original patch order; read_back
 *    writes 3n floats the same way. multiply may be asynchronous; read_back waits.
 *  - create returns RAD_ERROR_UNAVAILABLE (and logs why) when there is no driver or device.
 *  - Exact zeros of S stay exact: a BC1 texel that decodes to level 0 contributes 0. */
#ifndef RAD_BACKEND_H
#define RAD_BACKEND_H

#include "rad.h"

typedef struct rad__backend {
    int kind;          /* RAD_BACKEND_* */
    const char *name;
    /* Creates the backend's state. RAD_ERROR_UNAVAILABLE when no driver/device is found. */
    rad_result (*create)(const rad_device_desc *desc, void **impl);
    void (*destroy)(void *impl);
    /* Copies the matrix to the device once; the view may be freed afterwards. */
    rad_result (*upload_matrix)(void *impl, const rad_matrix *matrix);
    rad_result (*upload_vector)(void *impl, const float *x);
    rad_result (*multiply)(void *impl);
    rad_result (*read_back)(void *impl, float *y);
    /* Fills name, max_tile, tiles and device_bytes (backend is set by the caller). */
    void (*get_info)(void *impl, rad_device_info *info);
} rad__backend;

/* The impl pointer of a device (NULL for NULL), for backend-specific public APIs. */
void *rad__device_impl(rad_device *device);

#ifdef RAD_WITH_CPU
extern const rad__backend rad__backend_cpu;
#endif
#ifdef RAD_WITH_GL
extern const rad__backend rad__backend_gl;
#endif
#ifdef RAD_WITH_VK
extern const rad__backend rad__backend_vk;
#endif
#ifdef RAD_WITH_CL
extern const rad__backend rad__backend_cl;
#endif

#endif
