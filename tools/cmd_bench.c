/* httrack bench NAME: dispatch to the benchmarks. */
#include <stdio.h>
#include <string.h>

#include "cli.h"

static const struct {
    const char *name;
    int (*fn)(int, char **);
    const char *summary;
} benches[] = {
    {"edt", bench_edt, "voxelize + Meijster EDT on a synthetic hand frame"},
    {"mds", bench_mds, "Torczon's search on the More-Garbow-Hillstrom problems"},
    {"cost", bench_cost, "F (nearest, trilinear), d1 and d2 per evaluation"},
};

static void usage(FILE *f)
{
    fprintf(f, "usage: httrack bench NAME [--json] [OPTIONS]\n\nBenchmarks:\n");
    for (size_t i = 0; i < sizeof benches / sizeof benches[0]; i++)
        fprintf(f, "  %-6s %s\n", benches[i].name, benches[i].summary);
    fprintf(f, "\nRun 'httrack bench NAME --help' for its options.\n"
               "\nExample:\n"
               "  httrack bench edt --repeat 5\n"
               "  httrack bench mds --json > mds.json\n");
}

int cmd_bench(int argc, char **argv)
{
    if (argc < 2) {
        usage(stderr);
        return CLI_USAGE;
    }
    if (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
        usage(stdout);
        return CLI_OK;
    }
    for (size_t i = 0; i < sizeof benches / sizeof benches[0]; i++)
        if (!strcmp(argv[1], benches[i].name))
            return benches[i].fn(argc - 1, argv + 1);
    fprintf(stderr, "httrack bench: unknown benchmark '%s'\n", argv[1]);
    usage(stderr);
    return CLI_USAGE;
}
