/* httrack: the command-line face of libhandtrack. */
#include <getopt.h>
#include <stdio.h>
#include <string.h>

#include "cli.h"

static const struct {
    const char *name;
    int (*fn)(int, char **);
    const char *summary;
} commands[] = {
    {"synth", cmd_synth, "write the paper's synthetic benchmark sequence"},
    {"render", cmd_render, "render the depth image (PNG) and point cloud (PLY) of a pose"},
    {"track", cmd_track, "track a sequence folder, writing poses and keypoints"},
    {"calibrate", cmd_calibrate, "fit the hand model's size to a sequence's first frames"},
    {"eval", cmd_eval, "compare tracked poses with the ground truth"},
    {"overlay", cmd_overlay, "draw the tracked model on its frames, one PNG a frame"},
    {"volume", cmd_volume, "write the distance volume of a depth image as .npy"},
    {"info", cmd_info, "print the version and the OpenCL platform and device"},
    {"bench", cmd_bench, "run a benchmark (edt, cost, mds)"},
};

static void usage(FILE *f)
{
    fprintf(f, "usage: httrack [--version] [--help] COMMAND [ARGS]\n\n"
               "Track a 26-DOF hand model through depth images (libhandtrack %s).\n\n"
               "Commands:\n",
            ht_version_string());
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        fprintf(f, "  %-10s %s\n", commands[i].name, commands[i].summary);
    fprintf(f, "\nRun 'httrack COMMAND --help' for a command's options.\n"
               "Exit codes: 0 success, 1 failure, 2 misuse.\n"
               "\nExample:\n"
               "  httrack synth -o seq && httrack track seq -o out && httrack eval out seq\n");
}

int main(int argc, char **argv)
{
    opterr = 0; /* the subcommands report a bad option themselves, once */
    if (argc < 2) {
        usage(stderr);
        return CLI_USAGE;
    }
    if (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h") || !strcmp(argv[1], "help")) {
        usage(stdout);
        return CLI_OK;
    }
    if (!strcmp(argv[1], "--version")) {
        printf("httrack %s\n", ht_version_string());
        return CLI_OK;
    }
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        if (!strcmp(argv[1], commands[i].name))
            return commands[i].fn(argc - 1, argv + 1);
    fprintf(stderr, "httrack: unknown command '%s'\n\n", argv[1]);
    usage(stderr);
    return CLI_USAGE;
}
