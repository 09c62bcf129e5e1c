/* WIP: being written */
#include "cli.h"
int bench_cost(int argc, char **argv)
{
    (void)argc;
    return cli_error(argv[0], "not built yet");
}
