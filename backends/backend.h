/* backend.h - the interface every backend implements (one table of function pointers).
 * The backends are the entries of RAD_BACKEND_LIST (rad/rad.h); each is compiled in by its
 * switch RAD_WITH_<ID> (below) and chosen at run time through rad_device_create. The matrix
 * view (rad_matrix) is the only thing that crosses, checked and prepared once for all backends
 * by backends/matrix.c.
 *
 * Contract for every backend (tests/conformance/ checks it against the CPU reference):
 *  - upload_matrix gets a view that rad__matrix_prepare accepted for the backend's caps:
 *    RAD_MATRIX_RGB_F32, RAD_MATRIX_FORM_FACTORS_F32 (naive k-bounce:
 *    y = sum_{i=1..bounces} t_i, t_1 = F (rho o x), t_{i+1} = F (rho o t_i)) and RAD_MATRIX_BC1
 *    (perm, row_scale, outliers, log table as documented in rad.h, optionally block-sparse),
 *    with the derived tables in the rad__prepared. It copies everything it needs, so the view
 *    may be freed after the call, and may take an array of the rad__prepared (set the pointer
 *    to NULL; free it with the device's hooks). A second upload replaces the first; a failed
 *    one leaves no matrix. Backend limits (sizes, bounces) are RAD_ERROR_LIMIT.
 *  - upload_vector takes 3n finite floats interleaved RGB in original patch order; read_back
 *    writes 3n floats the same way (backends.c checks sizes, values and the call order).
 *    multiply may be asynchronous; read_back waits.
 *  - create returns RAD_ERROR_UNAVAILABLE (and logs why) when there is no driver or device.
 *  - Exact zeros of S stay exact: a BC1 texel that decodes to level 0 contributes 0. */
#ifndef RAD_BACKEND_H
#define RAD_BACKEND_H

#include "matrix.h"
#include "rad.h"

typedef struct rad__backend {
    int kind;          /* RAD_BACKEND_* */
    const char *name;
    uint32_t caps;     /* RAD__CAP_* (matrix.h): the views it takes, and how AUTO treats it */
    /* Creates the backend's state. RAD_ERROR_UNAVAILABLE when no driver/device is found. */
    rad_result (*create)(const rad_device_desc *desc, void **impl);
    void (*destroy)(void *impl);
    /* Copies the matrix to the device once; the view may be freed afterwards. */
    rad_result (*upload_matrix)(void *impl, const rad_matrix *matrix, rad__prepared *prepared);
    rad_result (*upload_vector)(void *impl, const float *x);
    rad_result (*multiply)(void *impl);
    rad_result (*read_back)(void *impl, float *y);
    /* Fills name, max_tile, tiles, device_bytes and software (backend is set by the caller). */
    void (*get_info)(void *impl, rad_device_info *info);
} rad__backend;

/* The impl pointer of a device (NULL for NULL), for backend-specific public APIs. */
void *rad__device_impl(rad_device *device);

/* The caps of a compiled backend, 0 for one that is not (tests ask what a backend implements). */
uint32_t rad__backend_caps(int backend);

/* ---------------------------------------------------------------- compile switches
 * RAD_WITH_<ID>=1 compiles a backend in: the GPU backends are opt-in (they need their API's
 * headers and libraries), the CPU backend is in unless RAD_WITH_CPU=0, so that rad/ plus
 * backends/{backends.c,tiles.c,matrix.c,cpu/} compiled with no define give a working device.
 * RAD__WITH(ID) is 1 exactly when RAD_WITH_<ID> is defined as 1, for any ID of the list:
 * the registry needs no line per backend. */
#ifndef RAD_WITH_CPU
#define RAD_WITH_CPU 1
#endif

#define RAD__CAT(a, b) RAD__CAT_(a, b)
#define RAD__CAT_(a, b) a##b
/* The probe: RAD__ONE_1 expands to two arguments, any other value (or an undefined switch,
 * which stays an identifier) to one, so the second argument is 1 or 0. RAD__EXPAND makes
 * MSVC's traditional preprocessor split __VA_ARGS__ as the standard one does. */
#define RAD__EXPAND(x) x
#define RAD__SECOND(a, b, ...) b
#define RAD__SECOND_(...) RAD__EXPAND(RAD__SECOND(__VA_ARGS__))
#define RAD__ONE_1 ~, 1
#define RAD__IS_ONE(x) RAD__SECOND_(RAD__CAT(RAD__ONE_, x), 0, ~)
#define RAD__WITH(id) RAD__IS_ONE(RAD_WITH_##id)

/* RAD__IF_WITH(id, x): x when the backend is compiled in, else nothing. */
#define RAD__IF_0(x)
#define RAD__IF_1(x) x
#define RAD__IF_WITH(id, x) RAD__CAT(RAD__IF_, RAD__WITH(id))(x)

/* The tables of the compiled-in backends. */
#define RAD__BACKEND_EXTERN(id, name) RAD__IF_WITH(id, extern const rad__backend rad__backend_##name;)
RAD_BACKEND_LIST(RAD__BACKEND_EXTERN)
#undef RAD__BACKEND_EXTERN

#endif
