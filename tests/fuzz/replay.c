/* Replays fuzz inputs through a libFuzzer target as a cmocka test, one test
 * per file: the seed corpus (tests/fuzz/corpus/TARGET/) and every input a
 * fuzz run found crashing (tests/fuzz/regressions/TARGET/, each fixed since).
 * Linked with one fuzz_TARGET.c; the target aborts on a finding, and the
 * sanitized suite (build-asan) catches memory errors on the same inputs.
 *
 *   test_fuzz_TARGET DIR...
 *
 * Every folder named must exist and hold at least one input: a folder the
 * build names but that is gone (or empty) fails the test, so that no
 * replay is skipped silently. */
#include <dirent.h>
#include <errno.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerInitialize(int *argc, char ***argv) __attribute__((weak));

static void test_input_is_handled(void **state)
{
    const char *path = *state;
    FILE *fp = fopen(path, "rb");
    assert_non_null(fp);
    size_t cap = 1 << 16, n = 0;
    uint8_t *buf = malloc(cap);
    assert_non_null(buf);
    size_t got;
    while ((got = fread(buf + n, 1, cap - n, fp)) > 0) {
        n += got;
        if (n == cap) {
            cap *= 2;
            buf = realloc(buf, cap);
            assert_non_null(buf);
        }
    }
    fclose(fp);
    /* the exact size, so that ASan sees reads past the input */
    uint8_t *exact = malloc(n ? n : 1);
    assert_non_null(exact);
    memcpy(exact, buf, n);
    free(buf);
    assert_int_equal(0, LLVMFuzzerTestOneInput(exact, n));
    free(exact);
}

static int by_name(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

int main(int argc, char **argv)
{
    if (LLVMFuzzerInitialize)
        LLVMFuzzerInitialize(&argc, &argv);
    size_t n = 0, cap = 64;
    char **paths = malloc(cap * sizeof *paths);
    if (!paths)
        return 1;
    for (int i = 1; i < argc; i++) {
        DIR *d = opendir(argv[i]);
        if (!d) {
            fprintf(stderr, "replay: cannot open the folder %s: %s\n", argv[i], strerror(errno));
            return 1;
        }
        const size_t before = n;
        struct dirent *e;
        while ((e = readdir(d))) {
            if (e->d_name[0] == '.')
                continue;
            if (n == cap && !(paths = realloc(paths, (cap *= 2) * sizeof *paths)))
                return 1;
            size_t len = strlen(argv[i]) + strlen(e->d_name) + 2;
            if (!(paths[n] = malloc(len)))
                return 1;
            snprintf(paths[n++], len, "%s/%s", argv[i], e->d_name);
        }
        closedir(d);
        if (n == before) {
            fprintf(stderr, "replay: the folder %s holds no inputs\n", argv[i]);
            return 1;
        }
    }
    if (n == 0) {
        fprintf(stderr, "replay: no folders given\n");
        return 1;
    }
    qsort(paths, n, sizeof *paths, by_name);
    struct CMUnitTest *tests = calloc(n, sizeof *tests);
    if (!tests)
        return 1;
    for (size_t i = 0; i < n; i++) {
        tests[i].name = paths[i];
        tests[i].test_func = test_input_is_handled;
        tests[i].initial_state = paths[i];
    }
    int rc = _cmocka_run_group_tests("fuzz inputs", tests, n, NULL, NULL);
    for (size_t i = 0; i < n; i++)
        free(paths[i]);
    free(paths);
    free(tests);
    return rc;
}
