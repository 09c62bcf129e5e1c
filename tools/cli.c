#define _GNU_SOURCE
#include "cli.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <getopt.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

int cli_error(const char *cmd, const char *fmt, ...)
{
    va_list ap;
    fprintf(stderr, "httrack %s: ", cmd);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    return CLI_FAIL;
}

int cli_usage_error(const char *cmd, const char *fmt, ...)
{
    va_list ap;
    fprintf(stderr, "httrack %s: ", cmd);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, "\nTry 'httrack %s --help'.\n", cmd);
    return CLI_USAGE;
}

int cli_bad_option(const char *cmd, char **argv)
{
    /* getopt's own message is off (opterr = 0 in main), so this is the
     * only line: the word getopt stopped at */
    const char *word = optind > 0 ? argv[optind - 1] : "?";
    if (optopt > 0 && optopt < 256 && word[0] == '-' && word[1] != '-')
        return cli_usage_error(cmd, "unknown option '-%c', or it wants a value", optopt);
    return cli_usage_error(cmd, "unknown option '%s', or it wants a value", word);
}

int cli_parse_renderer(const char *cmd, const char *name, ht_renderer *out)
{
    if (!strcmp(name, "auto"))
        *out = HT_RENDERER_AUTO;
    else if (!strcmp(name, "opencl"))
        *out = HT_RENDERER_OPENCL;
    else if (!strcmp(name, "osmesa"))
        *out = HT_RENDERER_OSMESA;
    else if (!strcmp(name, "egl"))
        *out = HT_RENDERER_EGL;
    else
        return cli_usage_error(cmd, "--renderer is auto, opencl, osmesa or egl, not '%s'",
                               name);
    return CLI_OK;
}

int cli_parse_double(const char *s, double *out)
{
    char *end;
    if (!s || !*s)
        return -1;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || *end || !isfinite(v))
        return -1;
    *out = v;
    return 0;
}

int cli_parse_int(const char *s, int *out)
{
    char *end;
    if (!s || !*s)
        return -1;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (errno || *end || v < INT_MIN || v > INT_MAX)
        return -1;
    *out = (int)v;
    return 0;
}

int cli_write_all(int fd, const void *buf, size_t n)
{
    const char *p = buf;
    while (n > 0) {
        const ssize_t w = write(fd, p, n);
        if (w < 0) {
            if (errno == EINTR)
                continue;
            return -1;
        }
        if (w == 0) {
            errno = ENOSPC;
            return -1;
        }
        p += w;
        n -= (size_t)w;
    }
    return 0;
}

int cli_mkdir_p(const char *path)
{
    char buf[4096];
    size_t n = strlen(path);
    if (n == 0 || n >= sizeof buf) {
        errno = n ? ENAMETOOLONG : ENOENT;
        return -1;
    }
    memcpy(buf, path, n + 1);
    for (char *p = buf + 1; *p; p++) {
        if (*p != '/')
            continue;
        *p = '\0';
        if (mkdir(buf, 0777) != 0 && errno != EEXIST)
            return -1;
        *p = '/';
    }
    if (mkdir(buf, 0777) != 0 && errno != EEXIST)
        return -1;
    struct stat st;
    if (stat(buf, &st) == 0 && S_ISDIR(st.st_mode))
        return 0;
    errno = ENOTDIR; /* a file is in the way */
    return -1;
}

uint64_t cli_rng_next(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

double cli_rng_uniform(uint64_t *s)
{
    return (double)(cli_rng_next(s) >> 11) * (1.0 / 9007199254740992.0);
}

/* The folders where --shape NAME looks for NAME.json, in order, separated
 * by ':' in buf: $HANDTRACK_SHAPE_PATH, then beside the binary (an
 * installed prefix's share/handtrack/shapes, the build tree's shapes/),
 * then the folder the build installs to. */
static void shape_dirs(char *buf, size_t len)
{
    const char *env = getenv("HANDTRACK_SHAPE_PATH");
    char exe[4096];
    size_t n = (size_t)snprintf(buf, len, "%s", env && env[0] ? env : "");
    const ssize_t k = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (k > 0) {
        exe[k] = 0;
        /* the binary's folder's parent: PREFIX of PREFIX/bin/httrack, or
         * BUILD of BUILD/tools/httrack */
        for (int up = 0; up < 2; up++) {
            char *slash = strrchr(exe, '/');
            if (slash)
                *slash = 0;
        }
        if (exe[0])
            n += (size_t)snprintf(buf + (n < len ? n : len), n < len ? len - n : 0,
                                  "%s%s/share/handtrack/shapes:%s/shapes", n ? ":" : "", exe,
                                  exe);
    }
    snprintf(buf + (n < len ? n : len), n < len ? len - n : 0, "%s%s", n ? ":" : "",
             HT_SHAPES_DIR);
}

/* Whether name ends in ".json" after at least one character. */
static int is_json_name(const char *name)
{
    const size_t l = strlen(name);
    return l > 5 && !strcmp(name + l - 5, ".json");
}

/* The names of the shapes in the folders of dirs, ", "-separated, each once. */
static void shape_names(const char *dirs, char *out, size_t len)
{
    char list[8192];
    size_t n = 0;
    out[0] = 0;
    snprintf(list, sizeof list, "%s", dirs);
    for (char *save = NULL, *d = strtok_r(list, ":", &save); d; d = strtok_r(NULL, ":", &save)) {
        DIR *dp = opendir(d);
        for (struct dirent *e; dp && (e = readdir(dp));) {
            const size_t l = strlen(e->d_name);
            if (e->d_name[0] == '.' || !is_json_name(e->d_name))
                continue;
            char name[256];
            snprintf(name, sizeof name, "%.*s", (int)(l - 5), e->d_name);
            char key[260], have[2100];
            snprintf(key, sizeof key, ", %s,", name);
            snprintf(have, sizeof have, ", %s,", out);
            if (!strstr(have, key) && n < len)
                n += (size_t)snprintf(out + n, len - n, "%s%s", n ? ", " : "", name);
        }
        if (dp)
            closedir(dp);
    }
}

ht_status cli_read_shape(const char *arg, ht_hand_shape *shape, char *err, size_t len)
{
    struct stat st;
    if (strchr(arg, '/') || is_json_name(arg))
        return ht_hand_shape_read_json(arg, shape, err, len);
    char dirs[8192], list[8192], path[4400];
    shape_dirs(dirs, sizeof dirs);
    snprintf(list, sizeof list, "%s", dirs);
    for (char *save = NULL, *d = strtok_r(list, ":", &save); d; d = strtok_r(NULL, ":", &save)) {
        snprintf(path, sizeof path, "%s/%s.json", d, arg);
        if (stat(path, &st) == 0 && S_ISREG(st.st_mode))
            return ht_hand_shape_read_json(path, shape, err, len);
    }
    if (stat(arg, &st) == 0) /* a file of that name in this folder */
        return ht_hand_shape_read_json(arg, shape, err, len);
    char names[2048];
    shape_names(dirs, names, sizeof names);
    snprintf(err, len, "no hand shape '%s': not a file, and no %s.json where shapes are "
             "looked for (%s)%s%s", arg, arg, dirs, names[0] ? "; shapes there: " : "", names);
    return HT_ERR_IO;
}
