/* image.h - image output/input for the rad tools (renders, error images, 'rad compare').
 *
 * Images are w*h pixels, row-major from the top row, RGB floats interleaved (3*w*h), linear
 * radiance/irradiance. The file formats come from stb_image_write / stb_image and are only
 * compiled in with RAD_HAVE_STB; without it every read/write returns RAD_ERROR_UNAVAILABLE
 * (rad_image_auto_exposure needs no library and always works).
 *
 * Writes are atomic: the data goes to "path.tmp", which is renamed over path only when every
 * byte was written and closed without error; on failure the temp file is removed and an old
 * file at path is left untouched.
 *
 * Errors: the functions return rad_result; rad_image_last_error() gives a one-line message for
 * the most recent failure in this module (a static buffer: not thread-safe, tools only).
 *   RAD_ERROR_INVALID_ARGUMENT  NULL pointer, w or h <= 0 or too large, NaN exposure
 *   RAD_ERROR_IO                cannot create/write/rename/open the file
 *   RAD_ERROR_FORMAT            rad_image_read_hdr: not a readable Radiance .hdr file
 *   RAD_ERROR_OUT_OF_MEMORY
 *   RAD_ERROR_UNAVAILABLE       built without RAD_HAVE_STB
 */
#ifndef RAD_IMAGE_H
#define RAD_IMAGE_H

#include "rad.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Linear Radiance RGBE .hdr (about 1% precision per channel). Negative and NaN values are
 * written as 0, values above 1e38 (and +Inf) as 1e38, the RGBE maximum. */
rad_result rad_image_write_hdr(const char *path, int w, int h, const float *rgb);

/* 8-bit sRGB PNG. Tone map per channel: v = 1 - exp(-exposure * L) (smooth, never clips;
 * per channel, so very bright saturated colours drift towards white), then the sRGB transfer
 * function, rounded to 8 bits. Negative/NaN L -> 0. exposure <= 0 means
 * rad_image_auto_exposure(). */
rad_result rad_image_write_png(const char *path, int w, int h, const float *rgb, float exposure);
/* 8-bit RGB written as it is (no tone mapping): data images such as the log-scaled matrix. */
rad_result rad_image_write_png_raw(const char *path, int w, int h, const uint8_t *rgb);

/* Exposure that maps the 95th-percentile luminance (Rec.709 Y) to 0.8 after the tone map
 * above: ln(5) / Y95. Falls back to the maximum luminance when Y95 is 0, and returns 1 for a
 * black, empty or invalid image. */
float rad_image_auto_exposure(int w, int h, const float *rgb);

/* Scalar image (w*h values) -> PNG through a viridis colour map (a polynomial fit of
 * matplotlib's viridis: perceptually uniform, readable in greyscale and by colour-blind
 * viewers). t = value / vmax clamped to [0,1] (negative -> the dark end). vmax <= 0 or
 * non-finite: the largest finite value is used. NaN/Inf pixels are drawn magenta, a colour
 * viridis never produces. */
rad_result rad_image_write_false_colour(const char *path, int w, int h, const float *values,
                                        float vmax);

/* Reads a Radiance .hdr into a malloc'd 3*w*h float array (linear, top row first); the caller
 * frees it with free(). Missing/unreadable file -> RAD_ERROR_IO, anything else that stb cannot
 * decode as .hdr -> RAD_ERROR_FORMAT. On error *rgb = NULL, *w = *h = 0. */
rad_result rad_image_read_hdr(const char *path, int *w, int *h, float **rgb);

/* Message for the last failure in this module ("" when none yet). */
const char *rad_image_last_error(void);

#ifdef __cplusplus
}
#endif
#endif /* RAD_IMAGE_H */
