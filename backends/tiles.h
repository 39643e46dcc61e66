/* tiles.h - the device-side layout of a block-sparse BC1 view, shared by the GPU backends
 * (GL texture arrays, Vulkan array images or buffers): API-independent host code. */
#ifndef RAD_BACKENDS_TILES_H
#define RAD_BACKENDS_TILES_H

#include "internal.h"

/* One device tile: sub-tile (sy, sx) of the view's stored tile k. */
typedef struct rad__tile_src {
    uint32_t k, sy, sx;
} rad__tile_src;

/* A run of device tiles that goes into one array/chunk: tiles k0 .. k0 + count - 1, block
 * rows row0 .. row0 + rows - 1, writing partial-sum slice `slice`. */
typedef struct rad__tile_range {
    uint32_t k0, count, row0, rows, slice;
} rad__tile_range;

/* The device's tile index for a (checked) sparse view. A view tile larger than max_side
 * texels is cut into r x r sub-tiles of side s, the largest multiple of 4 dividing tile_size
 * that fits; sub-tiles wholly in the padding past n4 are dropped (they are zero).
 * *idx_out: rows + 1 row starts, then the column of each device tile, in (row, ascending
 * column) order: what the shaders read. *side = s, *rows_out = device tile rows,
 * *count_out = device tiles. RAD_ERROR_LIMIT when the shaders' 32-bit int indexing would
 * overflow. Both arrays come from hooks (free with rad__free). */
rad_result rad__tiles_device_index(const rad_hooks *hooks, const rad_matrix *m, uint32_t max_side,
                                   uint32_t **idx_out, rad__tile_src **src_out, uint32_t *side,
                                   uint32_t *rows_out, uint32_t *count_out);

/* Packs the device tiles into runs of at most L layers, whole tile rows per run where a row
 * fits, so the runs' row ranges barely overlap. Each run writes the first partial-sum slice
 * whose earlier runs all end above its first row (interval colouring: no element is written
 * twice, so no atomics and a fixed summation order); row-aligned runs share one slice.
 * out == NULL only counts; else end[] (one per run) is scratch and *slices the slice count.
 * Row ranges come back in block rows (s / 4 per device tile row). Returns the run count. */
uint32_t rad__tiles_pack(const uint32_t *idx, uint32_t rows, uint32_t L, uint32_t s, rad__tile_range *out,
                         uint32_t *end, uint32_t *slices);

#endif
