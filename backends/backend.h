/* backend.h - the interface every backend implements (one table of function pointers).
 * Backends are compiled in by the Makefile (BACKENDS="cpu gl vk cl") and chosen at run time
 * through rad_device_create. The matrix view (rad_matrix) is the only thing that crosses. */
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
} rad__backend;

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
