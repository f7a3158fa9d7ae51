/*
 * gp_test.h: the tiny unit-test harness every granpipe test program uses.
 *
 * A test program defines cases with GP_TEST(name) { ... } and lists them in
 * GP_TEST_MAIN(case1, case2, ...). Each case runs in order; an assertion that
 * fails prints file:line, both sides, and marks the case failed (the case
 * returns at once). main exits 0 only if every case passed, and prints the
 * plain closing line "N passed, N failed" that CI reads.
 *
 * Tolerances are explicit: GP_ASSERT_REL(x, ref, tol) checks |x-ref| <= tol*|ref|
 * (GSL's gsl_test_rel idea), GP_ASSERT_ABS(x, ref, tol) checks |x-ref| <= tol.
 * Header-only; not thread-safe (assertions must run on the test's main thread).
 */
#ifndef GP_TEST_H
#define GP_TEST_H

#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void (*gp_test_fn)(int *failed);

/* Append printf-style text to buf (cap bytes in all) at *len, which advances past it. A test
 * sizes buf for what it writes: text that does not fit aborts the program (a bug in the test). */
#if defined(__GNUC__)
__attribute__((format(printf, 4, 5)))
#endif
static inline void
gp_test_appendf(char *buf, size_t cap, size_t *len, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int n = *len < cap ? vsnprintf(buf + *len, cap - *len, fmt, ap) : -1;
    va_end(ap);
    if (n < 0 || (size_t)n >= cap - *len) {
        fprintf(stderr, "gp_test_appendf: text does not fit in %zu bytes\n", cap);
        abort();
    }
    *len += (size_t)n;
}

#define GP_TEST(name) static void name(int *gp_test_failed_)

#define GP_FAIL_(...)                                                                              \
    do {                                                                                           \
        fprintf(stderr, "%s:%d: ", __FILE__, __LINE__);                                            \
        fprintf(stderr, __VA_ARGS__);                                                              \
        fputc('\n', stderr);                                                                       \
        *gp_test_failed_ = 1;                                                                      \
        return;                                                                                    \
    } while (0)

#define GP_ASSERT(cond)                                                                            \
    do {                                                                                           \
        if (!(cond)) GP_FAIL_("assertion failed: %s", #cond);                                      \
    } while (0)

#define GP_ASSERT_MSG(cond, ...)                                                                   \
    do {                                                                                           \
        if (!(cond)) GP_FAIL_(__VA_ARGS__);                                                        \
    } while (0)

#define GP_ASSERT_EQ_INT(a, b)                                                                     \
    do {                                                                                           \
        long long gp_a_ = (long long)(a), gp_b_ = (long long)(b);                                  \
        if (gp_a_ != gp_b_) GP_FAIL_("%s == %s: %lld != %lld", #a, #b, gp_a_, gp_b_);              \
    } while (0)

#define GP_ASSERT_STREQ(a, b)                                                                      \
    do {                                                                                           \
        const char *gp_a_ = (a), *gp_b_ = (b);                                                     \
        if (!gp_a_ || !gp_b_ || strcmp(gp_a_, gp_b_) != 0)                                         \
            GP_FAIL_("%s == %s: \"%s\" != \"%s\"", #a, #b, gp_a_ ? gp_a_ : "(null)",               \
                     gp_b_ ? gp_b_ : "(null)");                                                    \
    } while (0)

#define GP_ASSERT_CONTAINS(hay, needle)                                                            \
    do {                                                                                           \
        const char *gp_h_ = (hay), *gp_n_ = (needle);                                              \
        if (!gp_h_ || !strstr(gp_h_, gp_n_))                                                       \
            GP_FAIL_("%s does not contain \"%s\": \"%s\"", #hay, gp_n_, gp_h_ ? gp_h_ : "(null)"); \
    } while (0)

#define GP_ASSERT_REL(x, ref, tol)                                                                 \
    do {                                                                                           \
        double gp_x_ = (x), gp_r_ = (ref), gp_t_ = (tol);                                          \
        if (!(fabs(gp_x_ - gp_r_) <= gp_t_ * fabs(gp_r_)))                                         \
            GP_FAIL_("%s = %.12g, expected %.12g within relative %g (rel. error %.3g)", #x, gp_x_, \
                     gp_r_, gp_t_, fabs(gp_x_ - gp_r_) / fabs(gp_r_));                             \
    } while (0)

#define GP_ASSERT_ABS(x, ref, tol)                                                                 \
    do {                                                                                           \
        double gp_x_ = (x), gp_r_ = (ref), gp_t_ = (tol);                                          \
        if (!(fabs(gp_x_ - gp_r_) <= gp_t_))                                                       \
            GP_FAIL_("%s = %.12g, expected %.12g within %g (error %.3g)", #x, gp_x_, gp_r_, gp_t_, \
                     fabs(gp_x_ - gp_r_));                                                         \
    } while (0)

struct gp_test_case {
    const char *name;
    gp_test_fn fn;
};

static inline int gp_test_run_all(const struct gp_test_case *cases, size_t n, int argc, char **argv)
{
    int passed = 0, failed = 0;
    for (size_t i = 0; i < n; i++) {
        if (argc > 1 && !strstr(cases[i].name, argv[1])) continue;
        int f = 0;
        cases[i].fn(&f);
        printf("%s %s\n", f ? "FAIL" : "ok  ", cases[i].name);
        fflush(stdout);
        if (f)
            failed++;
        else
            passed++;
    }
    printf("%d passed, %d failed\n", passed, failed);
    return failed ? 1 : 0;
}

#define GP_TC_(fn) {#fn, fn},
#define GP_TEST_MAIN(...)                                                                          \
    int main(int argc, char **argv)                                                                \
    {                                                                                              \
        static const struct gp_test_case cases_[] = {GP_TEST_FOREACH_(GP_TC_, __VA_ARGS__)};       \
        return gp_test_run_all(cases_, sizeof cases_ / sizeof cases_[0], argc, argv);              \
    }

/* Up to 40 cases per program; split a larger file. */
#define GP_TEST_FOREACH_(M, ...) GP_TFE_N_(__VA_ARGS__, GP_TFE_SEQ_)(M, __VA_ARGS__)
#define GP_TFE_N_(...)           GP_TFE_PICK_(__VA_ARGS__)
#define GP_TFE_PICK_(_1, _2, _3, _4, _5, _6, _7, _8, _9, _10, _11, _12, _13, _14, _15, _16, _17,   \
                     _18, _19, _20, _21, _22, _23, _24, _25, _26, _27, _28, _29, _30, _31, _32,    \
                     _33, _34, _35, _36, _37, _38, _39, _40, N, ...)                               \
    GP_TFE_##N
#define GP_TFE_SEQ_                                                                                \
    40, 39, 38, 37, 36, 35, 34, 33, 32, 31, 30, 29, 28, 27, 26, 25, 24, 23, 22, 21, 20, 19, 18,    \
        17, 16, 15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1
#define GP_TFE_1(M, a)       M(a)
#define GP_TFE_2(M, a, ...)  M(a) GP_TFE_1(M, __VA_ARGS__)
#define GP_TFE_3(M, a, ...)  M(a) GP_TFE_2(M, __VA_ARGS__)
#define GP_TFE_4(M, a, ...)  M(a) GP_TFE_3(M, __VA_ARGS__)
#define GP_TFE_5(M, a, ...)  M(a) GP_TFE_4(M, __VA_ARGS__)
#define GP_TFE_6(M, a, ...)  M(a) GP_TFE_5(M, __VA_ARGS__)
#define GP_TFE_7(M, a, ...)  M(a) GP_TFE_6(M, __VA_ARGS__)
#define GP_TFE_8(M, a, ...)  M(a) GP_TFE_7(M, __VA_ARGS__)
#define GP_TFE_9(M, a, ...)  M(a) GP_TFE_8(M, __VA_ARGS__)
#define GP_TFE_10(M, a, ...) M(a) GP_TFE_9(M, __VA_ARGS__)
#define GP_TFE_11(M, a, ...) M(a) GP_TFE_10(M, __VA_ARGS__)
#define GP_TFE_12(M, a, ...) M(a) GP_TFE_11(M, __VA_ARGS__)
#define GP_TFE_13(M, a, ...) M(a) GP_TFE_12(M, __VA_ARGS__)
#define GP_TFE_14(M, a, ...) M(a) GP_TFE_13(M, __VA_ARGS__)
#define GP_TFE_15(M, a, ...) M(a) GP_TFE_14(M, __VA_ARGS__)
#define GP_TFE_16(M, a, ...) M(a) GP_TFE_15(M, __VA_ARGS__)
#define GP_TFE_17(M, a, ...) M(a) GP_TFE_16(M, __VA_ARGS__)
#define GP_TFE_18(M, a, ...) M(a) GP_TFE_17(M, __VA_ARGS__)
#define GP_TFE_19(M, a, ...) M(a) GP_TFE_18(M, __VA_ARGS__)
#define GP_TFE_20(M, a, ...) M(a) GP_TFE_19(M, __VA_ARGS__)
#define GP_TFE_21(M, a, ...) M(a) GP_TFE_20(M, __VA_ARGS__)
#define GP_TFE_22(M, a, ...) M(a) GP_TFE_21(M, __VA_ARGS__)
#define GP_TFE_23(M, a, ...) M(a) GP_TFE_22(M, __VA_ARGS__)
#define GP_TFE_24(M, a, ...) M(a) GP_TFE_23(M, __VA_ARGS__)
#define GP_TFE_25(M, a, ...) M(a) GP_TFE_24(M, __VA_ARGS__)
#define GP_TFE_26(M, a, ...) M(a) GP_TFE_25(M, __VA_ARGS__)
#define GP_TFE_27(M, a, ...) M(a) GP_TFE_26(M, __VA_ARGS__)
#define GP_TFE_28(M, a, ...) M(a) GP_TFE_27(M, __VA_ARGS__)
#define GP_TFE_29(M, a, ...) M(a) GP_TFE_28(M, __VA_ARGS__)
#define GP_TFE_30(M, a, ...) M(a) GP_TFE_29(M, __VA_ARGS__)
#define GP_TFE_31(M, a, ...) M(a) GP_TFE_30(M, __VA_ARGS__)
#define GP_TFE_32(M, a, ...) M(a) GP_TFE_31(M, __VA_ARGS__)
#define GP_TFE_33(M, a, ...) M(a) GP_TFE_32(M, __VA_ARGS__)
#define GP_TFE_34(M, a, ...) M(a) GP_TFE_33(M, __VA_ARGS__)
#define GP_TFE_35(M, a, ...) M(a) GP_TFE_34(M, __VA_ARGS__)
#define GP_TFE_36(M, a, ...) M(a) GP_TFE_35(M, __VA_ARGS__)
#define GP_TFE_37(M, a, ...) M(a) GP_TFE_36(M, __VA_ARGS__)
#define GP_TFE_38(M, a, ...) M(a) GP_TFE_37(M, __VA_ARGS__)
#define GP_TFE_39(M, a, ...) M(a) GP_TFE_38(M, __VA_ARGS__)
#define GP_TFE_40(M, a, ...) M(a) GP_TFE_39(M, __VA_ARGS__)

#endif /* GP_TEST_H */
