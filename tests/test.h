/* test.h - a minimal test harness. Each test binary prints one line per check group:
 *   PASS <name> / FAIL <name>: <why> / SKIP <name>: <why>
 * and exits non-zero when anything failed. scripts/run-tests.sh counts the lines. */
#ifndef RAD_TEST_H
#define RAD_TEST_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int rad_test_failed_total = 0;
static int rad_test_current_failed = 0;
static const char *rad_test_current = "";

#define TEST_BEGIN(name) do { rad_test_current = (name); rad_test_current_failed = 0; } while (0)
#define TEST_END() do { \
    if (rad_test_current_failed) { rad_test_failed_total++; printf("FAIL %s\n", rad_test_current); } \
    else { printf("PASS %s\n", rad_test_current); } \
    fflush(stdout); } while (0)
/* Touches the state so that a binary that only SKIPs (backend not compiled in) still builds. */
#define TEST_SKIP(name, why) do { (void)rad_test_failed_total; (void)rad_test_current_failed; (void)rad_test_current; printf("SKIP %s: %s\n", (name), (why)); fflush(stdout); } while (0)

#define CHECK(cond, ...) do { if (!(cond)) { rad_test_current_failed = 1; \
    printf("  check failed %s:%d: %s: ", __FILE__, __LINE__, #cond); printf(__VA_ARGS__); printf("\n"); } } while (0)
#define CHECK_NEAR(a, b, tol) do { double a_ = (double)(a), b_ = (double)(b), t_ = (double)(tol); \
    if (!(fabs(a_ - b_) <= t_)) { rad_test_current_failed = 1; \
    printf("  check failed %s:%d: |%s - %s| = |%.9g - %.9g| = %.3g > %.3g\n", __FILE__, __LINE__, #a, #b, a_, b_, fabs(a_ - b_), t_); } } while (0)
#define CHECK_REL(a, b, rel) do { double a_ = (double)(a), b_ = (double)(b), r_ = (double)(rel); \
    if (!(fabs(a_ - b_) <= r_ * fabs(b_))) { rad_test_current_failed = 1; \
    printf("  check failed %s:%d: %s = %.9g vs %s = %.9g, rel err %.3g > %.3g\n", __FILE__, __LINE__, #a, a_, #b, b_, b_ != 0 ? fabs(a_ - b_) / fabs(b_) : fabs(a_), r_); } } while (0)
#define CHECK_RESULT(expr, expected) do { int r_ = (int)(expr); if (r_ != (int)(expected)) { rad_test_current_failed = 1; \
    printf("  check failed %s:%d: %s returned %d, expected %d (%s)\n", __FILE__, __LINE__, #expr, r_, (int)(expected), #expected); } } while (0)

#define TEST_EXIT() (rad_test_failed_total ? 1 : 0)

#endif
