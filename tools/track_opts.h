/* The options that `httrack track` and `httrack calibrate` share: the
 * tracker's cost, search and device settings, the hand shape and the start
 * pose, parsed into an ht_options and a little more, with one help text. */
#ifndef HT_CLI_TRACK_OPTS_H
#define HT_CLI_TRACK_OPTS_H

#include <getopt.h>
#include <stdio.h>

#include "handtrack.h"
#include "seq.h"

typedef struct track_cli {
    ht_options opt;
    const char *init;       /* --init CSV */
    const char *shape_path; /* --shape JSON */
    seq_source src;         /* --camera, --depth-scale, --depth-format */
    int range_given;        /* --depth-min or --depth-max: over the sequence's range */
    int segment;            /* --segment: -1 auto, 0 off, 1 on */
    int auto_init;          /* no start pose: ht_initialize() on the first frame */
} track_cli;

void track_cli_default(track_cli *tc);

/* The long options (each with a code >= 256), to be copied into a
 * subcommand's own table; TRACK_OPTS_COUNT entries, no terminator. */
#define TRACK_OPTS_COUNT 36
extern const struct option track_opts[TRACK_OPTS_COUNT];

/* Handles getopt_long's code c (with optarg): 0 when it was one of
 * track_opts and is valid, CLI_USAGE (after the message) when its value is
 * not, -1 when c is not one of them. */
int track_opts_handle(const char *cmd, int c, const char *arg, track_cli *tc);

/* The options' help lines. */
void track_opts_help(FILE *f);

/* After getopt: exactly one sequence folder left in argv, the output
 * (-o, named out_what in the message) given, and the options consistent.
 * CLI_OK, or CLI_USAGE after the message. */
int track_cli_check_args(const char *cmd, int argc, char **argv, const char *out,
                         const char *out_what, const track_cli *tc);

/* Checks the options, takes the sequence's depth range (camera.json's or
 * the preset's) unless --depth-min/--depth-max gave one, reads the shape
 * file and the start pose: --init's first row, else the sequence's first
 * ground-truth pose (gt, may be NULL), else none: tc->auto_init is set
 * (and --segment auto becomes on). Returns CLI_OK, or CLI_USAGE / CLI_FAIL
 * after the message. */
int track_cli_finish(const char *cmd, track_cli *tc, const seq_dir *seq, const ht_pose *gt,
                     ht_hand_shape *shape, ht_pose *start);

/* The tracker's slow fallbacks as warnings on stderr, one line each: no
 * OpenCL device (the plain-C backend; ht_tracker_device()), or the default
 * renderer without the OpenCL ray caster (ht_tracker_renderer_note()).
 * Opens the device and the renderer; says nothing when the renderer does
 * not open (the caller's next call reports that). */
void track_warn_fallbacks(const char *cmd, ht_tracker *t);

/* A cost's name as --cost spells it ("fd", "d2-model", ...). */
const char *track_cost_name(ht_cost c);

#endif
