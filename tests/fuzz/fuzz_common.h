/*
 * fuzz_common.h: shared by the libFuzzer targets of tests/fuzz. Each target defines
 * LLVMFuzzerTestOneInput (and may define LLVMFuzzerInitialize). Built with clang and
 * -fsanitize=fuzzer when GP_FUZZ is on; otherwise linked with replay_main.c, which feeds every
 * file of the seed corpus to the target, so the corpus is a regression test in every build.
 */
#ifndef GP_FUZZ_COMMON_H
#define GP_FUZZ_COMMON_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerInitialize(int *argc, char ***argv);

/* A finding: print and abort, so libFuzzer (and the replay driver) report a crash. */
#define FUZZ_CHECK(cond, ...)                                                                      \
    do {                                                                                           \
        if (!(cond)) {                                                                             \
            fprintf(stderr, "fuzz check failed: %s: ", #cond);                                     \
            fprintf(stderr, __VA_ARGS__);                                                          \
            fputc('\n', stderr);                                                                   \
            abort();                                                                               \
        }                                                                                          \
    } while (0)

/* A NUL-terminated copy of n bytes (strndup would read past a buffer with no NUL). */
#include <string.h>
static inline char *fuzz_strndup(const void *p, size_t n)
{
    char *s = malloc(n + 1);
    if (s) {
        memcpy(s, p, n);
        s[n] = '\0';
    }
    return s;
}

#endif
