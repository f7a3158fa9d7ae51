/*
 * test_canon.c: canonical JSON (sorting, escapes, shortest round-trip doubles) and SHA-256
 * known vectors.
 */
#include "gp_pipeline.h"
#include "gp_sha256.h"
#include "gp_test.h"

GP_TEST(sorted_keys_no_whitespace)
{
    json_t *v = json_pack("{s:i, s:[i, s, b, n], s:{s:f, s:f}}", "b", 1, "a", 2, "x", 1, "c", "z",
                          2.0, "y", 0.5);
    char *t = gp_canon_json(v);
    GP_ASSERT_STREQ(t, "{\"a\":[2,\"x\",true,null],\"b\":1,\"c\":{\"y\":0.5,\"z\":2.0}}");
    free(t);
    json_decref(v);
}

GP_TEST(string_escapes)
{
    json_t *v = json_string("q\"b\\s/\n\t\x01\xc3\xa9");
    char *t = gp_canon_json(v);
    GP_ASSERT_STREQ(t, "\"q\\\"b\\\\s/\\n\\t\\u0001\xc3\xa9\"");
    free(t);
    json_decref(v);
}

GP_TEST(doubles_special)
{
    char b[64];
    gp_canon_double(0.1, b, sizeof b);
    GP_ASSERT_STREQ(b, "0.1");
    gp_canon_double(1e-300, b, sizeof b);
    GP_ASSERT_STREQ(b, "1e-300");
    gp_canon_double(-0.0, b, sizeof b);
    GP_ASSERT_STREQ(b, "-0.0");
    gp_canon_double(2, b, sizeof b);
    GP_ASSERT_STREQ(b, "2.0");
    gp_canon_double(0.1 + 0.2, b, sizeof b);
    GP_ASSERT_STREQ(b, "0.30000000000000004");
    gp_canon_double(1e21, b, sizeof b);
    GP_ASSERT_STREQ(b, "1e+21");
    json_t *i = json_integer(-42);
    char *t = gp_canon_json(i);
    GP_ASSERT_STREQ(t, "-42");
    free(t);
    json_decref(i);
}

GP_TEST(doubles_round_trip_random)
{
    uint64_t s = 88172645463325252ull;
    for (int k = 0; k < 200000; k++) {
        s ^= s << 13, s ^= s >> 7, s ^= s << 17;
        double x;
        memcpy(&x, &s, sizeof x);
        if (!isfinite(x)) continue;
        if (k % 2) x = (double)(s >> 11) * 0x1.0p-53 * pow(10, (int)(s % 40) - 20);
        char b[64];
        gp_canon_double(x, b, sizeof b);
        double back = strtod(b, NULL);
        GP_ASSERT_MSG(memcmp(&back, &x, sizeof x) == 0, "%.17g -> %s -> %.17g", x, b, back);
        GP_ASSERT_MSG(strpbrk(b, ".e"), "%s has neither '.' nor 'e'", b);
        /* shortest of 15/16/17 digits */
        char t[64];
        snprintf(t, sizeof t, "%.15g", x);
        if (strtod(t, NULL) == x) GP_ASSERT_MSG(strlen(b) <= strlen(t) + 2, "%s vs %s", b, t);
    }
}

GP_TEST(sha256_vectors)
{
    char hex[65];
    GP_ASSERT_EQ_INT(gp_sha256_hex("", 0, hex), 0);
    GP_ASSERT_STREQ(hex, "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
    GP_ASSERT_EQ_INT(gp_sha256_hex("abc", 3, hex), 0);
    GP_ASSERT_STREQ(hex, "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

GP_TEST_MAIN(sorted_keys_no_whitespace, string_escapes, doubles_special, doubles_round_trip_random,
             sha256_vectors)
