/* Shared by the libFuzzer targets: the public readers take a path, so each
 * input is written to one temporary file per process and read back. */
#ifndef HT_FUZZ_COMMON_H
#define HT_FUZZ_COMMON_H

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* Writes data to the process's temporary file (under $TMPDIR, else /tmp)
 * and returns its path; aborts on I/O failure, which is the harness's own
 * fault, not a finding. */
static inline const char *fz_write_temp(const uint8_t *data, size_t size, const char *suffix)
{
    static char path[512];
    if (!path[0]) {
        const char *dir = getenv("TMPDIR");
        snprintf(path, sizeof path, "%s/htfuzz-%ld%s", dir && *dir ? dir : "/tmp",
                 (long)getpid(), suffix);
    }
    FILE *fp = fopen(path, "wb");
    if (!fp || (size && fwrite(data, 1, size, fp) != size) || fclose(fp) != 0)
        abort();
    return path;
}

/* A status out of the documented set is a finding. */
#define FZ_CHECK_STATUS(s)                                                   \
    do {                                                                     \
        if ((s) > 0 || (s) < HT_ERR_STATE)                                   \
            abort();                                                         \
    } while (0)

/* An error message must be NUL-terminated inside its buffer. */
static inline void fz_check_message(const char *err, size_t len)
{
    if (!memchr(err, '\0', len))
        abort();
}

#endif
