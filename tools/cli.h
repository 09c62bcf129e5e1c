/* Shared pieces of the httrack command-line tool. Each subcommand lives in
 * its own tools/cmd_*.c and is a function `int cmd_NAME(int argc, char **argv)`
 * where argv[0] is the subcommand's name. It returns an exit code. */
#ifndef HT_CLI_H
#define HT_CLI_H

#include <stdint.h>
#include <stdio.h>

#include "handtrack.h"

enum { CLI_OK = 0, CLI_FAIL = 1, CLI_USAGE = 2 };

int cmd_synth(int argc, char **argv);
int cmd_render(int argc, char **argv);
int cmd_info(int argc, char **argv);
int cmd_volume(int argc, char **argv);
int cmd_bench(int argc, char **argv);
int cmd_track(int argc, char **argv);
int cmd_eval(int argc, char **argv);
int cmd_calibrate(int argc, char **argv);
int cmd_overlay(int argc, char **argv);

/* bench subcommands, dispatched by cmd_bench(): argv[0] is "edt", ... */
int bench_edt(int argc, char **argv);
int bench_mds(int argc, char **argv);
int bench_cost(int argc, char **argv);

/* Prints "httrack NAME: " and the message to stderr; returns CLI_FAIL. */
int cli_error(const char *cmd, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* Same, for misuse, with a hint to run --help; returns CLI_USAGE. */
int cli_usage_error(const char *cmd, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/* After getopt_long returned '?': "unknown option '--x', or it wants a
 * value" (the word it stopped at, argv[optind - 1]); returns CLI_USAGE. */
int cli_bad_option(const char *cmd, char **argv);

/* --renderer NAME (auto, opencl, osmesa, egl) into *out: CLI_OK, or the usage
 * error naming the three. */
int cli_parse_renderer(const char *cmd, const char *name, ht_renderer *out);

/* Strict number parsing: the whole string must be a finite number.
 * Return 0 on success, -1 otherwise. */
int cli_parse_double(const char *s, double *out);
int cli_parse_int(const char *s, int *out);

/* mkdir -p; returns 0 on success, else -1 with errno set. */
int cli_mkdir_p(const char *path);

/* Writes all n bytes of buf to fd, again after EINTR and short writes: 0,
 * or -1 with errno (ENOSPC when write() wrote nothing). */
int cli_write_all(int fd, const void *buf, size_t n);

/* --shape ARG: ARG is a hand-shape JSON file (a path with a '/' or a
 * ".json"), or the NAME of a shape that ships with handtrack: NAME.json
 * in the folders of $HANDTRACK_SHAPE_PATH (':'-separated), then
 * ../share/handtrack/shapes and ../shapes beside the httrack binary (an
 * installed prefix, the build tree), then the installed HT_SHAPES_DIR.
 * Reads it into *shape; an unknown name's message lists where it looked
 * and the names found there. */
ht_status cli_read_shape(const char *arg, ht_hand_shape *shape, char *err, size_t len);

/* splitmix64 on the state *s: small, deterministic, good enough for noise
 * and random candidates; cli_rng_uniform() is in [0, 1). */
uint64_t cli_rng_next(uint64_t *s);
double cli_rng_uniform(uint64_t *s);

#endif
