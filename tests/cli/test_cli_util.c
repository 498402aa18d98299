/* The shared CLI helpers (tools/paintbake/cli_*.c): strict number parsing,
 * the option scanner, cli_format_g9 against the C library's printf("%.9g"),
 * and the ordered writer's output being independent of the thread count. */
#define _POSIX_C_SOURCE 200809L
#include "cli_util.h"
#include "test_util.h"

#include <float.h>
#include <stdint.h>

static uint64_t rng_state = 88172645463325252ull;
static uint64_t next_random(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return rng_state;
}

static int g9_matches(double x)
{
    char want[64], got[64];
    snprintf(want, sizeof want, "%.9g", x);
    int n = cli_format_g9(got, x);
    if (strcmp(want, got) != 0 || n != (int)strlen(want)) {
        fprintf(stderr, "%a: printf gives '%s', cli_format_g9 '%s'\n", x, want, got);
        return 0;
    }
    return 1;
}

PB_TEST(format_g9_matches_printf)
{
    static const double special[] = {
        0.0,         1.0,          0.5,         0.1,           0.3,
        1.0 / 3.0,   2.0 / 3.0,    100.0,       1e8,           1e9,
        123456789.0, 1234567890.0, 999999999.5, 999999999.4,   99999999.95,
        9.999999995, 9.9999999949, 1e-4,        1e-5,          0.000123456789,
        1e15,        1e-15,        1e300,       1e-300,        DBL_MAX,
        DBL_MIN,     DBL_TRUE_MIN, 0.0625,      3.46944695e-18};
    int bad = 0;
    for (size_t i = 0; i < sizeof special / sizeof special[0]; i++)
        bad += !g9_matches(special[i]) + !g9_matches(-special[i]);
    bad += !g9_matches(INFINITY) + !g9_matches(-INFINITY) + !g9_matches(NAN);
    for (long i = 0; i < 2000000 && bad < 10; i++) {
        uint64_t r = next_random();
        double x;
        switch (i % 5) {
        case 0: /* any bit pattern */
            memcpy(&x, &r, sizeof x);
            break;
        case 1: /* [-2, 2), the range of most coordinates */
            x = ldexp((double)(r >> 11), -53) * 4.0 - 2.0;
            break;
        case 2: /* short decimals, where 9-digit ties happen */
            x = (double)((int64_t)(r % 2000000001u) - 1000000000) / pow(10.0, (double)(r >> 59));
            break;
        case 3: /* every magnitude */
            x = ldexp((double)(r >> 11), (int)(r % 120) - 113);
            break;
        default: /* dyadic grid coordinates */
            x = (double)(int64_t)(r % 20000u) / 16.0 - 600.0;
            break;
        }
        bad += !g9_matches(x);
    }
    PB_CHECK(bad == 0);
}

PB_TEST(parse_u64_strict)
{
    uint64_t v = 0;
    PB_CHECK(cli_parse_u64("0", 0, 10, &v) == CLI_NUMBER_OK && v == 0);
    PB_CHECK(cli_parse_u64("4096", 1, 4096, &v) == CLI_NUMBER_OK && v == 4096);
    PB_CHECK(cli_parse_u64("+7", 0, 10, &v) == CLI_NUMBER_OK && v == 7);
    PB_CHECK(cli_parse_u64("18446744073709551615", 0, UINT64_MAX, &v) == CLI_NUMBER_OK &&
             v == UINT64_MAX);
    PB_CHECK(cli_parse_u64("18446744073709551616", 0, UINT64_MAX, &v) == CLI_NUMBER_RANGE);
    PB_CHECK(cli_parse_u64("4097", 1, 4096, &v) == CLI_NUMBER_RANGE);
    PB_CHECK(cli_parse_u64("0", 1, 4096, &v) == CLI_NUMBER_RANGE);
    static const char *const bad[] = {"",    " 1",  "1 ", "-1",    "1e3", "0x10",
                                      "1.0", "++1", "+",  "1,000", "abc"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        PB_CHECK(cli_parse_u64(bad[i], 0, UINT64_MAX, &v) == CLI_NUMBER_SYNTAX);
    PB_CHECK(cli_parse_u64(NULL, 0, 1, &v) == CLI_NUMBER_SYNTAX);
}

PB_TEST(parse_i64_strict)
{
    int64_t v = 0;
    PB_CHECK(cli_parse_i64("-5", -10, 10, &v) == CLI_NUMBER_OK && v == -5);
    PB_CHECK(cli_parse_i64("-9223372036854775808", INT64_MIN, INT64_MAX, &v) == CLI_NUMBER_OK &&
             v == INT64_MIN);
    PB_CHECK(cli_parse_i64("9223372036854775807", INT64_MIN, INT64_MAX, &v) == CLI_NUMBER_OK &&
             v == INT64_MAX);
    PB_CHECK(cli_parse_i64("9223372036854775808", INT64_MIN, INT64_MAX, &v) == CLI_NUMBER_RANGE);
    PB_CHECK(cli_parse_i64("-9223372036854775809", INT64_MIN, INT64_MAX, &v) == CLI_NUMBER_RANGE);
    PB_CHECK(cli_parse_i64("-11", -10, 10, &v) == CLI_NUMBER_RANGE);
    PB_CHECK(cli_parse_i64("--1", -10, 10, &v) == CLI_NUMBER_SYNTAX);
    PB_CHECK(cli_parse_i64("-", -10, 10, &v) == CLI_NUMBER_SYNTAX);
}

PB_TEST(parse_double_strict)
{
    double v = 0;
    PB_CHECK(cli_parse_double("1.5", 0, 2, &v) == CLI_NUMBER_OK && v == 1.5);
    PB_CHECK(cli_parse_double("-2e-3", -1, 1, &v) == CLI_NUMBER_OK && v == -2e-3);
    PB_CHECK(cli_parse_double("2.5", 0, 2, &v) == CLI_NUMBER_RANGE);
    PB_CHECK(cli_parse_double("inf", -INFINITY, INFINITY, &v) == CLI_NUMBER_RANGE);
    PB_CHECK(cli_parse_double("nan", -INFINITY, INFINITY, &v) == CLI_NUMBER_RANGE);
    PB_CHECK(cli_parse_double("1e999", -INFINITY, INFINITY, &v) == CLI_NUMBER_RANGE);
    PB_CHECK(cli_parse_double("", 0, 1, &v) == CLI_NUMBER_SYNTAX);
    PB_CHECK(cli_parse_double(" 1", 0, 1, &v) == CLI_NUMBER_SYNTAX);
    PB_CHECK(cli_parse_double("1x", 0, 1, &v) == CLI_NUMBER_SYNTAX);
}

PB_TEST(args_forms)
{
    char a0[] = "cmd", a1[] = "--rate", a2[] = "8", a3[] = "--level=3", a4[] = "mesh.obj",
         a5[] = "--flag", a6[] = "--", a7[] = "--not-an-option", a8[] = "-";
    char *argv[] = {a0, a1, a2, a3, a4, a5, a6, a7, a8};
    cli_args args;
    cli_args_init(&args, "test", 9, argv);
    const char *value = NULL;
    int seen = 0;
    while (cli_args_next(&args)) {
        if (cli_args_value(&args, "--rate", &value)) {
            PB_CHECK(strcmp(value, "8") == 0);
            seen |= 1;
        } else if (cli_args_value(&args, "--level", &value)) {
            PB_CHECK(strcmp(value, "3") == 0);
            seen |= 2;
        } else if (cli_args_flag(&args, "--flag")) {
            seen |= 4;
        } else if (cli_args_is_positional(&args)) {
            if (strcmp(args.arg, "mesh.obj") == 0)
                seen |= 8;
            else if (strcmp(args.arg, "--not-an-option") == 0)
                seen |= 16;
            else if (strcmp(args.arg, "-") == 0)
                seen |= 32;
        } else {
            PB_CHECK(!"unexpected argument");
        }
        PB_CHECK(!args.failed);
    }
    PB_CHECK(seen == 63);

    /* A value option at the end without its value is a usage error. */
    char b1[] = "--rate";
    char *argv2[] = {a0, b1};
    cli_args_init(&args, "test", 2, argv2);
    PB_CHECK(cli_args_next(&args));
    PB_CHECK(cli_args_value(&args, "--rate", &value));
    PB_CHECK(args.failed && value == NULL);

    /* "--rate" does not match "--rates"; a flag given a value fails. */
    char c1[] = "--rates", c2[] = "--flag=1";
    char *argv3[] = {a0, c1, c2};
    cli_args_init(&args, "test", 3, argv3);
    PB_CHECK(cli_args_next(&args));
    PB_CHECK(!cli_args_value(&args, "--rate", &value));
    PB_CHECK(cli_args_next(&args));
    PB_CHECK(cli_args_flag(&args, "--flag") && args.failed);
}

/* Unit u's text: "u" repeated a pseudo-random number of times; unit 57 may fail. */
typedef struct writer_test {
    int fail_at;
} writer_test;

static pb_result format_test_unit(void *user, void *state, size_t unit, cli_text *text,
                                  pb_error *err)
{
    (void)state;
    const writer_test *t = user;
    if ((int)unit == t->fail_at)
        return pb_error_set(err, PB_ERR_INVALID_INPUT, "unit", (long)unit, "unit fails");
    size_t repeat = (unit * 2654435761u) % 97 + 1;
    for (size_t i = 0; i < repeat; i++) {
        cli_text_u32(text, (uint32_t)unit);
        cli_text_append(text, " ", 1);
        cli_text_g9(text, (double)unit / 7.0);
        cli_text_append(text, "\n", 1);
    }
    return PB_OK;
}

static char *write_to_memory(size_t units, unsigned threads, int fail_at, pb_result *result,
                             size_t *size)
{
    char *data = NULL;
    FILE *f = open_memstream(&data, size);
    writer_test t = {fail_at};
    pb_error err;
    pb_error_clear(&err);
    *result = cli_write_units_ordered(f, units, threads, format_test_unit, &t, NULL, &err);
    fclose(f);
    if (*result != PB_OK)
        PB_CHECK(err.line == fail_at && strstr(err.message, "unit fails") != NULL);
    return data;
}

PB_TEST(ordered_writer_independent_of_threads)
{
    pb_result r1, r;
    size_t size1 = 0, size = 0;
    char *one = write_to_memory(1000, 1, -1, &r1, &size1);
    PB_CHECK(r1 == PB_OK && size1 > 0);
    for (unsigned threads = 2; threads <= 8; threads *= 2) {
        char *many = write_to_memory(1000, threads, -1, &r, &size);
        PB_CHECK(r == PB_OK && size == size1 && memcmp(one, many, size) == 0);
        free(many);
    }
    /* A failing unit: everything before it is written, nothing after it. */
    char *head = write_to_memory(57, 1, -1, &r, &size);
    for (unsigned threads = 1; threads <= 4; threads++) {
        size_t failed_size = 0;
        char *failed = write_to_memory(1000, threads, 57, &r, &failed_size);
        PB_CHECK(r == PB_ERR_INVALID_INPUT);
        PB_CHECK(failed_size == size && memcmp(failed, head, size) == 0);
        free(failed);
    }
    free(head);
    free(one);
}

int main(int argc, char **argv)
{
    return pb_test_main(argc, argv);
}
