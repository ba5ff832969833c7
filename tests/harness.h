/* Minimal test harness: every CHECK counts; a test fails if any of its checks fails. */
#ifndef ELASTORI_TEST_HARNESS_H
#define ELASTORI_TEST_HARNESS_H
#include <stdio.h>
#include <math.h>

extern int th_checks_failed_in_test;
extern int th_tests_passed, th_tests_failed, th_tests_skipped;

#define CHECK(cond)                                                                                    \
    do {                                                                                               \
        if (!(cond)) {                                                                                 \
            printf("    FAIL %s:%d: %s\n", __FILE__, __LINE__, #cond);                                 \
            th_checks_failed_in_test++;                                                                \
        }                                                                                              \
    } while (0)

/* |a - b| <= tol, printing both numbers on failure */
#define CHECK_NEAR(a, b, tol)                                                                          \
    do {                                                                                               \
        double th_a = (double)(a), th_b = (double)(b), th_t = (double)(tol);                           \
        if (!(fabs(th_a - th_b) <= th_t)) {                                                            \
            printf("    FAIL %s:%d: %s = %.17g, %s = %.17g, tolerance %.3g\n", __FILE__, __LINE__, #a,  \
                   th_a, #b, th_b, th_t);                                                              \
            th_checks_failed_in_test++;                                                                \
        }                                                                                              \
    } while (0)

#define CHECK_LE(a, b)                                                                                 \
    do {                                                                                               \
        double th_a = (double)(a), th_b = (double)(b);                                                 \
        if (!(th_a <= th_b)) {                                                                         \
            printf("    FAIL %s:%d: %s = %.6g > %s = %.6g\n", __FILE__, __LINE__, #a, th_a, #b, th_b); \
            th_checks_failed_in_test++;                                                                \
        }                                                                                              \
    } while (0)

#define CHECK_EQ_INT(a, b)                                                                             \
    do {                                                                                               \
        long th_a = (long)(a), th_b = (long)(b);                                                       \
        if (th_a != th_b) {                                                                            \
            printf("    FAIL %s:%d: %s = %ld, expected %s = %ld\n", __FILE__, __LINE__, #a, th_a, #b,   \
                   th_b);                                                                              \
            th_checks_failed_in_test++;                                                                \
        }                                                                                              \
    } while (0)

#define RUN(fn)                                                                                        \
    do {                                                                                               \
        th_checks_failed_in_test = 0;                                                                  \
        printf("  %s\n", #fn);                                                                         \
        fflush(stdout);                                                                                \
        fn();                                                                                          \
        if (th_checks_failed_in_test) th_tests_failed++;                                               \
        else th_tests_passed++;                                                                        \
    } while (0)

#define SKIP(why)                                                                                      \
    do {                                                                                               \
        printf("    skipped: %s\n", why);                                                          \
        th_tests_skipped++;                                                                            \
        th_tests_passed--;                                                                             \
        return;                                                                                        \
    } while (0)

#define HARNESS_STATE                                                                                  \
    int th_checks_failed_in_test, th_tests_passed, th_tests_failed, th_tests_skipped;

#define HARNESS_REPORT()                                                                               \
    (printf("%d passed, %d failed, %d skipped\n", th_tests_passed, th_tests_failed, th_tests_skipped), \
     th_tests_failed ? 1 : 0)

#endif
